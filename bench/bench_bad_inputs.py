"""The bad-input table: what every command does with broken, hostile or absurd inputs.

Every case is built in a temporary folder from valid base files that the command line itself makes
(``retarget`` of the shipped CMU walk, ``synth`` in the office with a random camera, one ``estimate``),
then broken on purpose. Each case's command runs as a subprocess (``embodied-pose ...``, a timeout of
120 s) in its own folder: ``base/`` (a link to the shared base files), ``in/`` (the case's own inputs) and
``out/`` (where it writes). Interrupt cases start the command, watch its progress bar on stderr and send
SIGINT at a given percentage (100 %: as the save begins; racy by nature, the row says when the signal
arrived after the command had finished).

Recorded per case: the command, exit code, whether the output holds a Python traceback or a warning, the
message (the last non-empty line of stderr when the command failed, of stdout when it succeeded, or the
line that names the problem), the files left in the watched folder (size, readable or not, new / changed /
unchanged) and a verdict:

- ``ok``: a control case (valid input) that succeeded;
- ``clear error``: exit code != 0, no traceback, one clear line;
- ``unclear error``: exit code != 0, no traceback, but no message (or, for an interrupt, a message that
  does not say what was kept: "partial", "nothing", "saved", "not written"; or that says no frame was
  estimated when the progress bar had counted some);
- ``late error``: a clear error that came only after the estimator or detector had run (read-only output);
- ``flagged``: exit code 0 and a line that names the problem (the case's pattern, e.g. ``fps``);
- ``silent``: exit code 0 and no mention of the problem;
- ``traceback``: a Python traceback in the output;
- ``partial file``: an unreadable, empty or temporary file left behind;
- ``crash/timeout``: killed by a signal, or still running at the timeout;
- ``skipped``: the case could not be set up here (named in the message).

Usage::

    python bench/bench_bad_inputs.py [--cases PATTERN] [--json out/bad_inputs.json] [--jobs 2] [--keep DIR]
    python bench/bench_bad_inputs.py --list

PATTERN: comma-separated globs or substrings matched against the case ids and groups
(e.g. ``--cases 'kpj_*,camera'``). The markdown table goes to stdout, with a count per verdict.
"""

from __future__ import annotations

import argparse
import copy
import fnmatch
import json
import math
import os
import re
import shlex
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
import zlib
from collections import Counter
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
WALK_BVH = REPO / "embodied_pose" / "data" / "mocap" / "cmu_02_01_walk.bvh"
TIMEOUT_S = 120.0
LONG_FRAMES = 600  # interrupt cases: a few seconds of estimation to interrupt
PERSON_FRAMES = 60  # `run` cases with a (faked, cached) person
NOBODY = 65534  # running as root, read-only folders are tested as this user

VERDICTS = ("ok", "clear error", "unclear error", "late error", "flagged", "silent", "traceback", "partial file",
            "crash/timeout", "skipped")
TRACEBACK = "Traceback (most recent call last)"
_BAR = re.compile(r"(\w[\w ]*?):\s+(\d+)%\|[^|\r\n]*\|\s*(\d+)/(\d+)")
_NOISE = (re.compile(r"^[IWEF]\d{4} "),  # glog lines of mediapipe / TensorFlow Lite
          re.compile(r"\d+%\|.*\|\s*\d+/\d+"),  # tqdm bars
          re.compile(r"^(INFO|WARNING): (Created TensorFlow Lite|All log messages before absl)"),
          re.compile(r"^\s*$"))


# --------------------------------------------------------------------------------------------
# output analysis
# --------------------------------------------------------------------------------------------


def output_lines(text: str) -> list[str]:
    """Meaningful lines of a command's output: split on newlines and carriage returns, without progress bars,
    glog lines and blanks. -> [line]"""
    lines = []
    for raw in re.split(r"[\r\n]+", text):
        line = raw.strip()
        if line and not any(p.search(line) for p in _NOISE):
            lines.append(line)
    return lines


def progress_seen(text: str) -> dict[str, int]:
    """The highest frame count each progress bar reached. -> {bar name: frames}"""
    seen: dict[str, int] = {}
    for m in _BAR.finditer(text):
        name = m.group(1).strip()
        seen[name] = max(seen.get(name, 0), int(m.group(3)))
    return seen


def _trim(text: str, n: int = 160) -> str:
    return text if len(text) <= n else text[: n - 1] + "…"


# --------------------------------------------------------------------------------------------
# files left behind
# --------------------------------------------------------------------------------------------


def check_file(path: Path) -> str:
    """Whether a file left behind is whole: "ok", or why not ("empty", "temporary file", "unreadable: ...")."""
    name = path.name
    if name.endswith(".part") or ".partial." in name or name.endswith(".tmp"):
        return "temporary file"
    size = path.stat().st_size
    if size == 0:
        return "empty"
    suffix = path.suffix.lower()
    try:
        if suffix == ".npz":
            with np.load(path, allow_pickle=False) as data:
                arrays = {key: data[key] for key in data.files}  # reading every member is the check
            if "partial" in arrays and arrays["partial"].size == 1 and bool(arrays["partial"]):
                return f"ok, marked partial, {len(arrays['pose']) if 'pose' in arrays else '?'} frames"
        elif suffix == ".json":
            def no_constants(token: str) -> float:
                raise ValueError(f"non-standard JSON constant {token}")

            text = path.read_text(encoding="utf-8")
            try:
                json.loads(text, parse_constant=no_constants)
            except ValueError as exc:
                json.loads(text)  # readable by Python, not by a strict JSON reader
                return f"ok ({exc})"
        elif suffix in (".mp4", ".mov", ".m4v"):
            if b"ftyp" not in path.read_bytes()[:64]:
                return "unreadable: no mp4 header"
        elif suffix == ".png":
            if path.read_bytes()[:8] != b"\x89PNG\r\n\x1a\n":
                return "unreadable: not a PNG"
        elif suffix == ".glb":
            if path.read_bytes()[:4] != b"glTF":
                return "unreadable: not a glTF binary"
        elif suffix == ".bvh":
            if not path.read_text(errors="replace").lstrip().startswith("HIERARCHY"):
                return "unreadable: not a BVH"
        elif suffix in (".html", ".csv", ".trc", ".txt", ".js"):
            path.read_text(encoding="utf-8")
    except Exception as exc:  # any reader failure means the file is not whole
        return _trim(f"unreadable: {type(exc).__name__}: {exc}", 80)
    return "ok"


def snapshot(folder: Path) -> dict[str, tuple[int, int]]:
    """{relative path: (size, mtime_ns)} of every file under folder (links not followed)."""
    if not folder.is_dir():
        return {}
    out = {}
    for p in sorted(folder.rglob("*")):
        if p.is_file() and not p.is_symlink():
            st = p.stat()
            out[p.relative_to(folder).as_posix()] = (st.st_size, st.st_mtime_ns)
    return out


def files_left(folder: Path, before: dict[str, tuple[int, int]]) -> list[dict]:
    """Every file under folder: path, bytes, state (new / changed / unchanged) and check_file's verdict."""
    rows = []
    for rel, (size, mtime) in snapshot(folder).items():
        old = before.get(rel)
        state = "new" if old is None else ("unchanged" if old == (size, mtime) else "changed")
        rows.append({"path": rel, "bytes": size, "state": state, "check": check_file(folder / rel)})
    return rows


def _size(n: int) -> str:
    return f"{n} B" if n < 1024 else (f"{n / 1024:.0f} kB" if n < 1 << 20 else f"{n / (1 << 20):.1f} MB")


def describe_files(rows: list[dict] | None, exists: bool) -> str:
    """The 'files left' cell: files of the top folder one by one, sub-folders summarised."""
    if not exists:
        return "no folder"
    if not rows:
        return "empty folder"
    parts, folders = [], {}
    for r in rows:
        top, _, rest = r["path"].partition("/")
        if rest:
            folders.setdefault(top, []).append(r)
            continue
        note = "" if r["state"] == "new" else f", {r['state']}"
        parts.append(f"{r['path']} ({_size(r['bytes'])}, {r['check']}{note})")
    for top, items in folders.items():
        bad = [f"{i['path']}: {i['check']}" for i in items if not i["check"].startswith("ok")]
        parts.append(f"{top}/ ({len(items)} files{', ' + '; '.join(bad) if bad else ', ok'})")
    return "; ".join(parts)


# --------------------------------------------------------------------------------------------
# cases
# --------------------------------------------------------------------------------------------


@dataclass
class Case:
    """One bad input. argv: the command after ``embodied-pose``, paths relative to the case folder (``base/``,
    ``in/``, ``out/``); setup(case_dir, base) writes ``in/`` (and may seed ``out/``); control: a valid input;
    flag: regex (case-insensitive) of a line that names the problem; sigint_at: percent of the ``estimate``
    bar at which SIGINT is sent; watch: the folder whose files are reported; readonly: a folder made read-only
    before the command; early: the error should come before the estimator or detector runs; needs: base
    resources (see Base)."""

    id: str
    group: str
    desc: str
    argv: list[str]
    setup: Callable[[Path, Base], None] | None = None
    control: bool = False
    flag: str | None = None
    sigint_at: float | None = None
    watch: str = "out"
    readonly: str | None = None
    early: bool = False
    needs: tuple[str, ...] = ()
    timeout: float = TIMEOUT_S


@dataclass
class Row:
    """One line of the table (and of --json)."""

    id: str
    group: str
    desc: str
    command: str
    rc: int | None = None
    timed_out: bool = False
    seconds: float = 0.0
    traceback: bool = False
    warnings: bool = False
    message: str = ""
    last_line: str = ""
    files: list[dict] = field(default_factory=list)
    watch_exists: bool = False
    files_left: str = ""
    verdict: str = ""
    progress: dict = field(default_factory=dict)
    sigint: dict | None = None
    mujoco_log: bool = False
    stdout_tail: str = ""
    stderr_tail: str = ""


def classify(case: Case, rc: int | None, timed_out: bool, stdout: str, stderr: str,
             files: list[dict]) -> tuple[str, str]:
    """-> (verdict, message) of one finished case (see the module docstring)."""
    text = stdout + "\n" + stderr
    err_lines, out_lines = output_lines(stderr), output_lines(stdout)
    last = (err_lines or out_lines) if rc not in (0, None) else (out_lines or err_lines)
    message = last[-1] if last else ""
    if timed_out or rc is None:
        return "crash/timeout", message or "(still running at the timeout)"
    if rc < 0 and not (case.sigint_at is not None and rc == -signal.SIGINT):
        return "crash/timeout", message or f"(killed by signal {-rc})"
    if rc in (134, 137, 139):
        return "crash/timeout", message or f"(exit {rc})"
    if TRACEBACK in text:
        return "traceback", message
    if any(not f["check"].startswith("ok") and f["state"] != "unchanged" for f in files):
        return "partial file", message
    if rc != 0:
        if not message:
            return "unclear error", "(no message)"
        work = progress_seen(stderr)
        if case.sigint_at is not None:
            if not re.search(r"partial|nothing|not written|saved|no result", message, re.IGNORECASE):
                return "unclear error", message
            if work.get("estimate", 0) > 0 and re.search(r"before the first frame|no frame (was )?estimated", message,
                                                          re.IGNORECASE):
                return "unclear error", message  # it says no frame was done, the progress bar says otherwise
        if case.early and (work.get("estimate", 0) > 0 or work.get("detect", 0) > 0):
            return "late error", message
        return "clear error", message
    if case.control:
        return "ok", message
    pattern = case.flag or r"warning|note:"
    named = [line for line in err_lines + out_lines
             if re.search(pattern, line, re.IGNORECASE) and not _PY_WARNING.search(line)]
    if named:
        return "flagged", named[0]
    return "silent", message


# --------------------------------------------------------------------------------------------
# base files and writers of broken variants
# --------------------------------------------------------------------------------------------


def blank_png(width: int, height: int) -> bytes:
    """A black RGB PNG. -> bytes"""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    rows = b"".join(b"\x00" + bytes(3 * width) for _ in range(height))
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(rows, 9)) + chunk(b"IEND", b"")


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """Axis-angle of a rotation matrix. (3, 3) -> (3,)"""
    R = np.asarray(R, dtype=float)
    angle = math.acos(max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0)))
    if angle < 1e-12:
        return np.zeros(3)
    if math.pi - angle < 1e-6:
        w, v = np.linalg.eigh(0.5 * (R + R.T))
        return v[:, int(np.argmax(w))] * angle
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (2.0 * math.sin(angle))
    return axis * angle


def _nums(values: object) -> str:
    return ", ".join(repr(float(v)) for v in np.asarray(values, dtype=float).ravel())


def camera_toml(cam: dict, *, matrix: object = None, rotation: object = None, drop: tuple[str, ...] = ()) -> str:
    """A Pose2Sim / Sports2D calibration TOML of a camera dict (K, R, t, width, height)."""
    K = np.asarray(cam["K"] if matrix is None else matrix, dtype=float)
    rvec = rotation_vector(np.asarray(cam["R"])) if rotation is None else np.asarray(rotation, dtype=float)
    fields = {
        "name": '"cam01"',
        "size": f"[ {cam['width']}, {cam['height']}]",
        "matrix": "[ " + ", ".join(f"[ {_nums(row)}]" for row in K) + "]",
        "distortions": "[ 0.0, 0.0, 0.0, 0.0]",
        "rotation": f"[ {_nums(rvec)}]",
        "translation": f"[ {_nums(cam['t'])}]",
        "fisheye": "false",
    }
    lines = ["[cam01]"] + [f"{k} = {v}" for k, v in fields.items() if k not in drop]
    return "\n".join(lines + ["", "[metadata]", "adjusted = false", "error = 0.0", ""])


def camera_yaml(cam: dict, *, K: object = None, R: object = None, drop: tuple[str, ...] = ()) -> str:
    """An OpenCV FileStorage YAML of a camera dict (K, R, t, width, height)."""
    def matrix(name: str, arr: object) -> list[str]:
        a = np.atleast_2d(np.asarray(arr, dtype=float))
        data = ", ".join(".nan" if not math.isfinite(v) else repr(float(v)) for v in a.ravel())
        return [f"{name}: !!opencv-matrix", f"   rows: {a.shape[0]}", f"   cols: {a.shape[1]}", "   dt: d",
                f"   data: [ {data} ]"]

    lines = ["%YAML:1.0", "---", f"image_width: {cam['width']}", f"image_height: {cam['height']}"]
    if "camera_matrix" not in drop:
        lines += matrix("camera_matrix", cam["K"] if K is None else K)
    lines += matrix("R", cam["R"] if R is None else R)
    lines += matrix("T", np.asarray(cam["t"], dtype=float)[:, None])
    return "\n".join(lines) + "\n"


def ep12_to_blazepose(frames: list) -> list:
    """ep12 frames ([x, y, c] or None per point) -> BlazePose-33 frames (hips both at the mid-hip)."""
    target = {1: (12,), 2: (11,), 3: (14,), 4: (13,), 5: (16,), 6: (15,), 7: (23, 24), 8: (26,), 9: (25,),
              10: (28,), 11: (27,)}
    out = []
    for frame in frames:
        pts: list = [None] * 33
        for k, dst in target.items():
            for j in dst:
                pts[j] = frame[k] if frame else None
        out.append(pts)
    return out


def palindrome(frames: list, n: int) -> list:
    """frames, then backwards, then forwards ... to n frames (a long sequence without jumps)."""
    out: list = []
    forward = True
    while len(out) < n:
        out += frames if forward else frames[::-1]
        forward = not forward
    return out[:n]


class Base:
    """The valid base files, made with the command line itself in root/base, and parsed copies of them.

    Resources (Case.needs): "core" (walk.npz, kp.json, kp.camera.json, kp.motion.npz, kp.npz, result.npz),
    "long" (long.json: LONG_FRAMES frames), "person" (person/: PERSON_FRAMES black frames whose detection cache
    holds the synthetic person, person_cache*.json), "person_long" (the same, LONG_FRAMES frames), "blank"
    (blank/: 40 black frames, no cache).
    """

    def __init__(self, root: Path, cli: str) -> None:
        self.root = root
        self.dir = root / "base"
        self.dir.mkdir(parents=True, exist_ok=True)
        self.cli = cli
        self.made: dict[str, str | None] = {}  # resource -> None (made) or why not
        self.lock = threading.Lock()
        self.kp_doc: dict = {}
        self.cam: dict = {}

    def _cli(self, *args: str) -> None:
        proc = subprocess.run([self.cli, *args], cwd=self.dir, capture_output=True, text=True, timeout=TIMEOUT_S)
        if proc.returncode != 0:
            raise RuntimeError(f"base files: `embodied-pose {shlex.join(args)}` failed ({proc.returncode}):\n"
                               f"{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}")

    def require(self, names: tuple[str, ...]) -> str | None:
        """Make the resources; -> None, or why one could not be made (the case is then skipped)."""
        with self.lock:
            for name in ("core", *names):
                if name not in self.made:
                    try:
                        getattr(self, f"_make_{name}")()
                        self.made[name] = None
                    except Exception as exc:  # a resource that cannot be made skips its cases, not the run
                        if name == "core":
                            raise
                        self.made[name] = f"{type(exc).__name__}: {exc}"
                if self.made[name] is not None:
                    return f"{name}: {self.made[name]}"
        return None

    def _make_core(self) -> None:
        self._cli("retarget", str(WALK_BVH), "--out", "walk.npz")
        self._cli("synth", "--motion", "walk.npz", "--scene", "office", "--place", "--random-camera", "--seed", "0",
                  "--out", "kp.json")
        self.kp_doc = json.loads((self.dir / "kp.json").read_text())
        self.cam = json.loads((self.dir / "kp.camera.json").read_text())
        np.savez(self.dir / "kp.npz", **self.kp_arrays())
        self._cli("estimate", "--keypoints", "kp.json", "--camera", "kp.camera.json", "--scene", "office",
                  "--out", "result.npz")

    def kp_arrays(self, doc: dict | None = None) -> dict:
        """The npz fields of a keypoints JSON document (NaN x, y for missing points)."""
        doc = doc or self.kp_doc
        n = len(next(f for f in doc["keypoints"] if f))
        arr = np.full((len(doc["keypoints"]), n, 3), np.nan)
        arr[..., 2] = 0.0
        for t, frame in enumerate(doc["keypoints"]):
            for k, pt in enumerate(frame or []):
                if pt is not None:
                    arr[t, k] = pt
        return {"keypoints": arr, "format": np.array(doc["format"]), "fps": np.array(float(doc["fps"])),
                "width": np.array(doc["width"]), "height": np.array(doc["height"])}

    def kp(self) -> dict:
        """A deep copy of the base keypoints JSON document."""
        return copy.deepcopy(self.kp_doc)

    def camera(self) -> dict:
        """A deep copy of the base camera JSON document."""
        return copy.deepcopy(self.cam)

    def _make_long(self) -> None:
        doc = self.kp()
        doc["keypoints"] = palindrome(doc["keypoints"], LONG_FRAMES)
        (self.dir / "long.json").write_text(json.dumps(doc))

    def _frames_folder(self, name: str, n: int) -> Path:
        folder = self.dir / name
        folder.mkdir(exist_ok=True)
        png = blank_png(int(self.cam["width"]), int(self.cam["height"]))
        for i in range(n):
            (folder / f"frame_{i:05d}.png").write_bytes(png)
        return folder

    def _person_cache(self, folder: Path, frames: list, fps: float | None, name: str) -> None:
        """A detection cache for folder whose detections are the synthetic person: `run` reads it and skips
        the detector (the identity comes from the package's own cache code)."""
        from embodied_pose.detect.cache import cache_identity
        from embodied_pose.detect.mediapipe_pose import DetectorSettings
        from embodied_pose.video.frames import open_frames

        source = open_frames(folder, fps=fps)
        identity = cache_identity(source, DetectorSettings(), None)
        doc = {"format": "blazepose33", "fps": source.fps, "width": source.width, "height": source.height,
               "keypoints": ep12_to_blazepose(frames), "meta": {"cache_identity": identity, "detector_fps": 10.0}}
        (self.dir / name).write_text(json.dumps(doc))

    def _make_person(self) -> None:
        folder = self._frames_folder("person", PERSON_FRAMES)
        frames = self.kp_doc["keypoints"][:PERSON_FRAMES]
        self._person_cache(folder, frames, None, "person_cache.json")
        self._person_cache(folder, frames, 1e6, "person_cache_fps1e6.json")
        self._person_cache(folder, frames, 0.01, "person_cache_fps0.01.json")

    def _make_person_long(self) -> None:
        folder = self._frames_folder("person_long", LONG_FRAMES)
        self._person_cache(folder, palindrome(self.kp_doc["keypoints"], LONG_FRAMES), None, "person_long_cache.json")

    def _make_blank(self) -> None:
        self._frames_folder("blank", 40)


# ---- setup helpers (each returns a setup function) -------------------------------------------


def _in(d: Path, name: str) -> Path:
    p = d / "in" / name
    p.parent.mkdir(parents=True, exist_ok=True)
    return p


def kp_json(mutate: Callable[[dict], object], name: str = "kp.json") -> Callable[[Path, Base], None]:
    """in/<name>: the base keypoints document changed by mutate(doc) (JSON NaN / Infinity allowed)."""
    def setup(d: Path, b: Base) -> None:
        doc = b.kp()
        mutate(doc)
        _in(d, name).write_text(json.dumps(doc))
    return setup


def kp_points(fn: Callable[[int, int, list], object]) -> Callable[[dict], None]:
    """A mutate for kp_json: pt = fn(t, k, [x, y, c]) for every present point (None keeps it)."""
    def mutate(doc: dict) -> None:
        for t, frame in enumerate(doc["keypoints"]):
            for k, pt in enumerate(frame or []):
                if pt is not None:
                    new = fn(t, k, pt)
                    if new is not None:
                        frame[k] = new
    return mutate


def kp_npz(change: Callable[[dict], object], name: str = "kp.npz") -> Callable[[Path, Base], None]:
    """in/<name>: the base keypoints as npz fields changed by change(fields)."""
    def setup(d: Path, b: Base) -> None:
        fields = b.kp_arrays()
        change(fields)
        np.savez(_in(d, name), **fields)
    return setup


def text_file(name: str, make: Callable[[Base], str | bytes]) -> Callable[[Path, Base], None]:
    """in/<name> with the text or bytes make(base)."""
    def setup(d: Path, b: Base) -> None:
        data = make(b)
        p = _in(d, name)
        p.write_bytes(data) if isinstance(data, bytes) else p.write_text(data)
    return setup


def cam_json(mutate: Callable[[dict], object], name: str = "cam.json",
             allow_nan: bool = True) -> Callable[[Path, Base], None]:
    """in/<name>: the base camera changed by mutate(cam)."""
    def setup(d: Path, b: Base) -> None:
        cam = b.camera()
        mutate(cam)
        _in(d, name).write_text(json.dumps(cam, allow_nan=allow_nan))
    return setup


def npz_file(name: str, make: Callable[[Base], dict]) -> Callable[[Path, Base], None]:
    """in/<name>: np.savez of make(base)."""
    def setup(d: Path, b: Base) -> None:
        np.savez(_in(d, name), **make(b))
    return setup


def npz_fields(path: Path) -> dict:
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def base_npz_variant(name: str, change: Callable[[dict], object]) -> Callable[[Base], dict]:
    """The fields of the base npz file `name`, changed by change(fields)."""
    def make(b: Base) -> dict:
        fields = npz_fields(b.dir / name)
        change(fields)
        return fields
    return make


def result_variant(change: Callable[[dict], object]) -> Callable[[Base], dict]:
    """The base result npz's fields, changed by change(fields)."""
    return base_npz_variant("result.npz", change)


def copy_base(src: str, dst: str) -> Callable[[Path, Base], None]:
    """Copy base/<src> (file or folder) to <dst> in the case folder."""
    def setup(d: Path, b: Base) -> None:
        target = d / dst
        target.parent.mkdir(parents=True, exist_ok=True)
        if (b.dir / src).is_dir():
            shutil.copytree(b.dir / src, target)
        else:
            shutil.copy2(b.dir / src, target)
    return setup


def steps(*setups: Callable[[Path, Base], None]) -> Callable[[Path, Base], None]:
    def setup(d: Path, b: Base) -> None:
        for s in setups:
            s(d, b)
    return setup


def bvh_text(change: Callable[[list[str], list[str]], str]) -> Callable[[Base], str]:
    """The shipped BVH as (header lines up to and including 'Frame Time', motion lines) -> change(...) text."""
    def make(_: Base) -> str:
        lines = WALK_BVH.read_text().splitlines()
        k = next(i for i, line in enumerate(lines) if line.strip().startswith("Frame Time")) + 1
        return change(lines[:k], lines[k:])
    return make


def _join(header: list[str], motion: list[str]) -> str:
    return "\n".join(header + motion) + "\n"


def _bvh_drift(header: list[str], motion: list[str]) -> str:
    """Root Xposition drifting ~68 km over the clip (CMU units: 1/0.45 inch = 0.0564 m)."""
    step = 68_000.0 / 0.0564 / max(1, len(motion) - 1)
    out = []
    for i, line in enumerate(motion):
        v = line.split()
        if v:
            v[0] = f"{float(v[0]) + i * step:.4f}"
        out.append(" ".join(v))
    return _join(header, out)


def _bvh_frames(header: list[str], n: int) -> list[str]:
    return [f"Frames: {n}" if line.strip().startswith("Frames:") else line for line in header]


def _rot_y180(cam: dict) -> None:
    """Turn the camera half round about its own vertical axis (same centre): it looks away from the person."""
    R = np.asarray(cam["R"], dtype=float)
    t = np.asarray(cam["t"], dtype=float)
    centre = -R.T @ t
    R2 = np.diag([-1.0, 1.0, -1.0]) @ R
    cam["R"] = R2.tolist()
    cam["t"] = (-R2 @ centre).tolist()


def _init_inside_desk(b: Base) -> dict:
    """The motion's first pose moved into the office desk (centre x = 2 m, y = 0, top at 0.75 m): feet on the
    floor, hips and legs through the desk."""
    pose = npz_fields(b.dir / "kp.motion.npz")["pose"][0].copy()
    pose[:2] = [2.0, 0.0]  # the pelvis at its standing height, in the middle of the desk
    return {"pose": pose}


def _init_inside_bookshelf(b: Base) -> dict:
    """The motion's first pose moved into the middle bookshelf of the library (x = -2.6 m, y = 0, 2 m tall)."""
    pose = npz_fields(b.dir / "kp.motion.npz")["pose"][0].copy()
    pose[:2] = [-2.6, 0.0]
    return {"pose": pose}


def _motion_variant(change: Callable[[dict], object]) -> Callable[[Base], dict]:
    return base_npz_variant("kp.motion.npz", change)


def _truncate(src: str, fraction: float = 0.5) -> Callable[[Base], bytes]:
    def make(b: Base) -> bytes:
        data = (b.dir / src).read_bytes()
        return data[: int(len(data) * fraction)]
    return make


def _setitem(key: str, value: object) -> Callable[[dict], None]:
    def mutate(d: dict) -> None:
        d[key] = value
    return mutate


def _delitem(key: str) -> Callable[[dict], None]:
    def mutate(d: dict) -> None:
        del d[key]
    return mutate


def _frames(sl: slice) -> Callable[[dict], None]:
    def mutate(doc: dict) -> None:
        doc["keypoints"] = doc["keypoints"][sl]
    return mutate


def _file_at(rel: str) -> Callable[[Path, Base], None]:
    """A plain file at rel (to stand where a folder is expected)."""
    def setup(d: Path, b: Base) -> None:
        (d / rel).parent.mkdir(parents=True, exist_ok=True)
        (d / rel).write_text("not a folder\n")
    return setup


def _blank_frames(name: str, n: int) -> Callable[[Path, Base], None]:
    """in/<name>/: the first n black frames of base/blank."""
    def setup(d: Path, b: Base) -> None:
        for p in sorted((b.dir / "blank").iterdir())[:n]:
            shutil.copy2(p, _in(d, f"{name}/{p.name}"))
    return setup


def _seed_cache(name: str = "person_cache.json") -> Callable[[Path, Base], None]:
    return copy_base(name, "out/keypoints.json")


# ---- the cases ---------------------------------------------------------------------------------


KP, CAM, OUT = "base/kp.json", "base/kp.camera.json", "out/result.npz"
_FPS = r"(warn|note|caution)\w*:.*(fps|frame rate|frames per second)"
_PY_WARNING = re.compile(r"\b\w+Warning: ")  # a Python warning does not name the problem for the user
_OVERWRITE = r"overwr|replac|exist|already|previous|stale"


def est(kp: str = KP, cam: str = CAM, *extra: str, physics: bool = False, out: str = OUT,
        scene: str = "office") -> list[str]:
    """argv of an `estimate` with the base inputs unless given."""
    return ["estimate", "--keypoints", kp, "--camera", cam, "--scene", scene,
            *([] if physics else ["--no-physics"]), "--out", out, *extra]


def run_argv(video: str = "base/person", *extra: str, cam: str = CAM, out: str = "out") -> list[str]:
    return ["run", video, "--camera", cam, "--no-renders", "--out", out, *extra]


def build_cases() -> list[Case]:
    """Every case, in table order."""
    C = Case
    cam_ok = cam_json(lambda c: None)
    cases = [
        # ---- controls: valid inputs, which also check the harness's own writers ---------------
        C("ok_estimate", "control", "valid keypoints JSON, camera, office", est(), control=True),
        C("ok_estimate_npz", "control", "valid keypoints npz", est("base/kp.npz"), control=True),
        C("ok_camera_toml", "control", "valid Pose2Sim TOML camera", est(KP, "in/cam.toml"), control=True,
          setup=text_file("cam.toml", lambda b: camera_toml(b.cam))),
        C("ok_camera_yaml", "control", "valid OpenCV YAML camera", est(KP, "in/cam.yml"), control=True,
          setup=text_file("cam.yml", lambda b: camera_yaml(b.cam))),
        C("ok_scene_json", "control", "valid scene JSON (one box)", est(KP, CAM, scene="in/scene.json"),
          control=True, setup=text_file("scene.json", lambda b: json.dumps(
              {"primitives": [{"type": "box", "center": [-3, -3, 0.4], "half_size": [0.3, 0.3, 0.4]}]}))),
        C("ok_run", "control", "`run` with cached detections of the synthetic person", run_argv(), control=True,
          setup=_seed_cache(), needs=("person",)),
        C("ok_export", "control", "export a valid result to TRC", ["export", "base/result.npz", "--to", "trc",
                                                                    "--out", "out/result.trc"], control=True),
        C("ok_eval", "control", "eval a valid result", ["eval", "--pred", "base/result.npz", "--gt",
                                                        "base/kp.motion.npz", "--json", "out/metrics.json"],
          control=True),

        # ---- outputs ------------------------------------------------------------------------------
        C("out_sigint_estimate", "outputs", f"SIGINT at 25 % of a {LONG_FRAMES}-frame `estimate` (physics)",
          est("base/long.json", physics=True), sigint_at=25, needs=("long",)),
        C("out_sigint_save", "outputs", "SIGINT as the save begins (estimate bar at 100 %)",
          est("base/long.json", physics=True), sigint_at=100, needs=("long",)),
        C("out_sigint_run", "outputs", f"SIGINT at 25 % of `run`'s estimate ({LONG_FRAMES} frames, cached detections)",
          run_argv("base/person_long"), sigint_at=25, setup=_seed_cache("person_long_cache.json"),
          needs=("person_long",)),
        C("out_readonly_estimate", "outputs", "`estimate --out` in a read-only folder", est(out="out/ro/result.npz"),
          readonly="out/ro", early=True),
        C("out_readonly_run", "outputs", "`run --out` a read-only folder (detector runs on 60 black frames)",
          run_argv(out="out/ro"), readonly="out/ro", early=True, needs=("person",)),
        C("out_parent_is_file", "outputs", "`estimate --out` under a path whose parent is a file",
          est(out="out/afile/result.npz"), early=True,
          setup=_file_at("out/afile")),
        C("out_is_input_keypoints", "outputs", "`estimate --out` names the keypoints npz it reads",
          est("in/kp.npz", out="in/kp.npz"), watch="in", setup=copy_base("kp.npz", "in/kp.npz"),
          flag=r"same file|is the input|overwrit"),
        C("out_json_is_input", "outputs", "`estimate --json` names the keypoints JSON it reads",
          est("in/kp.json", CAM, "--json", "in/kp.json"), watch="in", setup=copy_base("kp.json", "in/kp.json"),
          flag=r"same file|is the input|overwrit"),
        C("out_is_input_synth", "outputs", "`synth --out` names the motion npz it reads",
          ["synth", "--motion", "in/m.npz", "--random-camera", "--out", "in/m.npz"], watch="in",
          setup=copy_base("kp.motion.npz", "in/m.npz"), flag=r"same file|is the input|overwrit"),
        C("out_is_input_export", "outputs", "`export --out` names the result it reads (guarded)",
          ["export", "in/r.npz", "--to", "smpl", "--out", "in/r.npz"], watch="in",
          setup=copy_base("result.npz", "in/r.npz")),
        C("out_is_input_run", "outputs", "`run --out` is the image folder it reads (5 black frames)",
          run_argv("in/frames", out="in/frames"), watch="in/frames", needs=("blank",),
          setup=_blank_frames("frames", 5)),
        C("out_overwrite_estimate", "outputs", "`estimate --out` an existing result", est(),
          setup=copy_base("result.npz", OUT), flag=_OVERWRITE),
        C("out_overwrite_run", "outputs", "`run --out` a folder holding an earlier run's result and report",
          run_argv(), needs=("person",), flag=_OVERWRITE,
          setup=steps(_seed_cache(), copy_base("result.npz", OUT),
                      lambda d, b: (d / "out" / "report.html").write_text("<html>earlier run</html>\n"))),
        C("out_failed_run_camera", "outputs", "`run --camera` a missing file: the folder made for nothing",
          run_argv(cam="in/missing.json"), needs=("person",)),
        C("out_failed_run_noperson", "outputs", "`run` on 40 black frames (no person)",
          run_argv("base/blank"), needs=("blank",)),
        C("out_wrong_suffix", "outputs", "`estimate --out result.txt` (guarded)", est(out="out/result.txt")),

        # ---- tracebacks listed in the issue -------------------------------------------------------
        C("init_wrong_shape", "traceback", "`--init` npz with pose of shape (10,)", est(KP, CAM, "--init",
                                                                                      "in/init.npz"),
          setup=npz_file("init.npz", lambda b: {"pose": np.zeros(10)})),
        C("init_zero_frames", "traceback", "`--init` npz with pose of shape (0, 75)",
          est(KP, CAM, "--init", "in/init.npz"), setup=npz_file("init.npz", lambda b: {"pose": np.zeros((0, 75))})),
        C("init_missing_pose", "traceback", "`--init` npz without 'pose'", est(KP, CAM, "--init", "in/init.npz"),
          setup=npz_file("init.npz", lambda b: {"foo": np.zeros(75)})),
        C("init_not_npz", "traceback", "`--init` a text file named .npz", est(KP, CAM, "--init", "in/init.npz"),
          setup=text_file("init.npz", lambda b: "pose = 0\n")),
        C("init_truncated", "traceback", "`--init` a result npz cut in half", est(KP, CAM, "--init", "in/init.npz"),
          setup=text_file("init.npz", _truncate("result.npz"))),
        C("body_truncated", "traceback", "`--body` a result npz cut in half", est(KP, CAM, "--body", "in/body.npz"),
          setup=text_file("body.npz", _truncate("result.npz"))),
        C("init_nan", "garbage", "`--init` pose of NaN", est(KP, CAM, "--init", "in/init.npz"),
          setup=npz_file("init.npz", lambda b: {"pose": np.full(75, np.nan)}), flag=r"nan|finite"),
        C("kp_1e300", "traceback", "keypoints of 1e300 in frames 10-12",
          est("in/kp.json"), setup=kp_json(kp_points(lambda t, k, p: [1e300, 1e300, p[2]] if 10 <= t <= 12 else None)),
          flag=r"1e\+?300|too large|outside|finite"),
        C("kp_single_frame", "traceback", "a keypoint file of one frame", est("in/kp.json"),
          setup=kp_json(_frames(slice(0, 1))), flag=r"one frame|single frame|too short|at least"),
        C("kp_zero_frames", "traceback", "a keypoint file of zero frames", est("in/kp.json"),
          setup=kp_json(_frames(slice(0, 0)))),

        # ---- silent garbage -------------------------------------------------------------------------
        C("kp_far_outside", "garbage", "keypoints 40 000 px right of the image",
          est("in/kp.json"), setup=kp_json(kp_points(lambda t, k, p: [p[0] + 40000.0, p[1], p[2]])),
          flag=r"outside|reprojection|off the image|beyond"),
        C("cam_looks_away", "garbage", "camera turned 180 deg about its vertical axis, `--init auto`",
          est(KP, "in/cam.json"), setup=cam_json(_rot_y180), flag=r"behind|away|not in front|facing"),
        C("kp_fps_1e6", "garbage", "keypoint file fps 1e6", est("in/kp.json"), setup=kp_json(_setitem("fps", 1e6)),
          flag=_FPS),
        C("kp_fps_0.01", "garbage", "keypoint file fps 0.01", est("in/kp.json"),
          setup=kp_json(_setitem("fps", 0.01)), flag=_FPS),
        C("run_fps_1e6", "garbage", "`run --fps 1e6` (cached detections)", run_argv("base/person", "--fps", "1e6"),
          setup=_seed_cache("person_cache_fps1e6.json"), needs=("person",), flag=_FPS),
        C("run_fps_0.01", "garbage", "`run --fps 0.01` (cached detections)", run_argv("base/person", "--fps", "0.01"),
          setup=_seed_cache("person_cache_fps0.01.json"), needs=("person",), flag=_FPS),
        C("eval_all_nan", "garbage", "`eval` of a result whose joints and pose are all NaN",
          ["eval", "--pred", "in/r.npz", "--gt", "base/kp.motion.npz"],
          setup=npz_file("r.npz", result_variant(lambda f: [f.__setitem__(k, np.full_like(f[k], np.nan))
                                                            for k in ("joints", "pose", "keypoints3d")])),
          flag=r"non-finite|not finite|no valid|all[- ]nan|(warn|note|caution)\w*:.*nan"),
        C("export_nan", "garbage", "`export --to bvh` of an all-NaN result",
          ["export", "in/r.npz", "--to", "bvh", "--out", "out/r.bvh"],
          setup=npz_file("r.npz", result_variant(lambda f: [f.__setitem__(k, np.full_like(f[k], np.nan))
                                                            for k in ("joints", "pose", "keypoints3d")])),
          flag=r"nan|finite"),
        C("bvh_68km", "garbage", "BVH whose root travels ~68 km (`retarget`)",
          ["retarget", "in/far.bvh", "--out", "out/m.npz"], setup=text_file("far.bvh", bvh_text(_bvh_drift)),
          flag=r"\bkm\b|travel|speed|implausib|too fast|too far"),
        C("init_inside_furniture", "garbage",
          "`--init` pose moved into the office desk (thighs through its 3 cm top, no joint inside; physics)",
          est(KP, CAM, "--init", "in/init.npz", physics=True), setup=npz_file("init.npz", _init_inside_desk),
          flag=r"inside|penetrat|furniture|collid|intersect"),
        C("init_inside_bookshelf", "garbage", "`--init` pose inside a library bookshelf (2 m tall, solid; physics)",
          est(KP, CAM, "--init", "in/init.npz", physics=True, scene="library"),
          setup=npz_file("init.npz", _init_inside_bookshelf), flag=r"inside|penetrat|furniture|collid|intersect"),
        C("kp_nan_frames", "garbage", "JSON NaN coordinates in frames 20-40", est("in/kp.json"),
          setup=kp_json(kp_points(lambda t, k, p: [math.nan, math.nan, p[2]] if 20 <= t <= 40 else None)),
          flag=r"nan|finite"),
        C("kp_inf_npz", "garbage", "npz Inf coordinates in frames 20-40", est("in/kp.npz"),
          setup=kp_npz(lambda f: f["keypoints"].__setitem__((slice(20, 41), slice(None), 0), np.inf)),
          flag=r"\binf|finite"),
        C("kp_all_missing", "garbage", "every keypoint null", est("in/kp.json"),
          setup=kp_json(lambda doc: doc.__setitem__("keypoints", [[None] * 12 for _ in doc["keypoints"]]))),
        C("scene_engulfing", "garbage", "a scene box that fills the room (person inside it throughout, physics)",
          est(KP, CAM, physics=True, scene="in/scene.json"), flag=r"inside|penetrat|furniture|collid",
          setup=text_file("scene.json", lambda b: json.dumps(
              {"primitives": [{"type": "box", "center": [0, 0, 1], "half_size": [20, 20, 1]}]}))),

        # ---- keypoint files -----------------------------------------------------------------------
        C("kpj_missing_file", "keypoints", "keypoint file does not exist", est("in/nothere.json")),
        C("kpj_format_name", "keypoints", "format 'coco18'", est("in/kp.json"),
          setup=kp_json(_setitem("format", "coco18"))),
        C("kpj_format_mismatch", "keypoints", "format 'coco17' with 12 points a frame", est("in/kp.json"),
          setup=kp_json(_setitem("format", "coco17"))),
        C("kpj_wrong_points", "keypoints", "frame 5 has 11 points", est("in/kp.json"),
          setup=kp_json(lambda doc: doc["keypoints"][5].pop())),
        C("kpj_point_len", "keypoints", "a point of 4 numbers", est("in/kp.json"),
          setup=kp_json(lambda doc: doc["keypoints"][3].__setitem__(2, [1.0, 2.0, 0.5, 7.0]))),
        C("kpj_truncated", "keypoints", "JSON cut in half", est("in/kp.json"),
          setup=text_file("kp.json", _truncate("kp.json"))),
        C("kpj_strings", "keypoints", "coordinates as strings", est("in/kp.json"),
          setup=kp_json(kp_points(lambda t, k, p: [str(p[0]), str(p[1]), p[2]]))),
        C("kpj_neg_width", "keypoints", "width -1280", est("in/kp.json"), setup=kp_json(_setitem("width", -1280))),
        C("kpj_width_string", "keypoints", "width \"1280\"", est("in/kp.json"),
          setup=kp_json(_setitem("width", "1280"))),
        C("kpj_missing_fps", "keypoints", "no 'fps'", est("in/kp.json"), setup=kp_json(_delitem("fps"))),
        C("kpj_missing_keypoints", "keypoints", "no 'keypoints'", est("in/kp.json"),
          setup=kp_json(_delitem("keypoints"))),
        C("kpj_keypoints_object", "keypoints", "'keypoints' is an object", est("in/kp.json"),
          setup=kp_json(_setitem("keypoints", {}))),
        C("kpj_conf_2", "keypoints", "a confidence of 2", est("in/kp.json"),
          setup=kp_json(lambda doc: doc["keypoints"][0].__setitem__(0, [600.0, 300.0, 2.0]))),
        C("kpj_fps_0", "keypoints", "fps 0", est("in/kp.json"), setup=kp_json(_setitem("fps", 0))),
        C("kpj_fps_nan", "keypoints", "fps NaN", est("in/kp.json"), setup=kp_json(_setitem("fps", math.nan))),
        C("kpj_top_array", "keypoints", "a JSON list at the top level", est("in/kp.json"),
          setup=text_file("kp.json", lambda b: json.dumps(b.kp_doc["keypoints"]))),
        C("kpj_empty_file", "keypoints", "an empty file", est("in/kp.json"), setup=text_file("kp.json", lambda b: "")),
        C("kpj_binary", "keypoints", "random bytes named .json", est("in/kp.json"),
          setup=text_file("kp.json", lambda b: np.random.default_rng(0).bytes(4096))),
        C("kpj_size_mismatch", "keypoints", "keypoints for 1920x1080, camera 1280x720", est("in/kp.json"),
          setup=kp_json(lambda doc: doc.update(width=1920, height=1080)), flag=r"1920|image size|warning"),
        C("kpn_format_name", "keypoints", "npz format 'coco18'", est("in/kp.npz"),
          setup=kp_npz(_setitem("format", np.array("coco18")))),
        C("kpn_shape_2d", "keypoints", "npz keypoints (T, 12, 2)", est("in/kp.npz"),
          setup=kp_npz(lambda f: f.__setitem__("keypoints", f["keypoints"][..., :2]))),
        C("kpn_shape_1d", "keypoints", "npz keypoints flattened (T*36,)", est("in/kp.npz"),
          setup=kp_npz(lambda f: f.__setitem__("keypoints", f["keypoints"].ravel()))),
        C("kpn_missing_field", "keypoints", "npz without 'fps'", est("in/kp.npz"), setup=kp_npz(_delitem("fps"))),
        C("kpn_fps_vector", "keypoints", "npz fps of shape (2,)", est("in/kp.npz"),
          setup=kp_npz(_setitem("fps", np.array([30.0, 30.0])))),
        C("kpn_string_keypoints", "keypoints", "npz keypoints of strings", est("in/kp.npz"),
          setup=kp_npz(lambda f: f.__setitem__("keypoints", np.full(f["keypoints"].shape, "abc")))),
        C("kpn_not_zip", "keypoints", "a text file named .npz", est("in/kp.npz"),
          setup=text_file("kp.npz", lambda b: "keypoints\n")),
        C("kpn_truncated", "keypoints", "npz cut in half", est("in/kp.npz"),
          setup=text_file("kp.npz", _truncate("kp.npz"))),

        # ---- cameras --------------------------------------------------------------------------------
        C("camj_missing_file", "camera", "camera file does not exist", est(KP, "in/nothere.json")),
        C("camj_nonortho", "camera", "R scaled by 1.1", est(KP, "in/cam.json"),
          setup=cam_json(lambda c: c.__setitem__("R", (1.1 * np.asarray(c["R"])).tolist()))),
        C("camj_reflection", "camera", "R with det -1", est(KP, "in/cam.json"),
          setup=cam_json(lambda c: c.__setitem__("R", (-np.asarray(c["R"])).tolist()))),
        C("camj_zero_focal", "camera", "focal length 0", est(KP, "in/cam.json"),
          setup=cam_json(lambda c: c["K"][0].__setitem__(0, 0.0))),
        C("camj_missing_K", "camera", "no 'K'", est(KP, "in/cam.json"), setup=cam_json(_delitem("K"))),
        C("camj_nan_t", "camera", "t = [NaN, NaN, NaN]", est(KP, "in/cam.json"),
          setup=cam_json(_setitem("t", [math.nan] * 3))),
        C("camj_nan_K", "camera", "cx NaN", est(KP, "in/cam.json"),
          setup=cam_json(lambda c: c["K"][0].__setitem__(2, math.nan))),
        C("camj_inf_t", "camera", "t z = Infinity", est(KP, "in/cam.json"),
          setup=cam_json(lambda c: c["t"].__setitem__(2, math.inf))),
        C("camj_R_strings", "camera", "R of strings", est(KP, "in/cam.json"),
          setup=cam_json(lambda c: c.__setitem__("R", [[str(v) + "x" for v in row] for row in c["R"]]))),
        C("camj_truncated", "camera", "camera JSON cut in half", est(KP, "in/cam.json"),
          setup=steps(cam_ok, text_file("cam.json", _truncate("kp.camera.json")))),
        C("camj_wrong_aspect", "camera", "camera for 640x640 images, keypoints 1280x720", est(KP, "in/cam.json"),
          setup=cam_json(lambda c: c.update(width=640, height=640)), flag=r"640|image|warning"),
        C("camt_zero_focal", "camera", "TOML focal length 0", est(KP, "in/cam.toml"),
          setup=text_file("cam.toml", lambda b: camera_toml(b.cam, matrix=[[0, 0, 640], [0, 0, 360], [0, 0, 1]]))),
        C("camt_missing_matrix", "camera", "TOML without 'matrix'", est(KP, "in/cam.toml"),
          setup=text_file("cam.toml", lambda b: camera_toml(b.cam, drop=("matrix",)))),
        C("camt_nan_rotation", "camera", "TOML rotation nan", est(KP, "in/cam.toml"),
          setup=text_file("cam.toml", lambda b: camera_toml(b.cam, rotation=[math.nan] * 3))),
        C("camt_truncated", "camera", "TOML cut in half", est(KP, "in/cam.toml"),
          setup=text_file("cam.toml", lambda b: camera_toml(b.cam)[:200])),
        C("camy_nonortho", "camera", "YAML R scaled by 1.1", est(KP, "in/cam.yml"),
          setup=text_file("cam.yml", lambda b: camera_yaml(b.cam, R=1.1 * np.asarray(b.cam["R"])))),
        C("camy_zero_focal", "camera", "YAML focal length 0", est(KP, "in/cam.yml"),
          setup=text_file("cam.yml", lambda b: camera_yaml(b.cam, K=[[0, 0, 640], [0, 0, 360], [0, 0, 1]]))),
        C("camy_missing_K", "camera", "YAML without camera_matrix", est(KP, "in/cam.yml"),
          setup=text_file("cam.yml", lambda b: camera_yaml(b.cam, drop=("camera_matrix",)))),
        C("camy_nan", "camera", "YAML R of .nan", est(KP, "in/cam.yml"),
          setup=text_file("cam.yml", lambda b: camera_yaml(b.cam, R=np.full((3, 3), np.nan)))),

        # ---- scenes ---------------------------------------------------------------------------------
        C("scene_neg_size", "scene", "box half_size -0.3", est(KP, CAM, scene="in/scene.json"),
          setup=text_file("scene.json", lambda b: json.dumps(
              {"primitives": [{"type": "box", "center": [3, 3, 0.4], "half_size": [-0.3, 0.3, 0.4]}]}))),
        C("scene_unknown_type", "scene", "primitive type 'cone'", est(KP, CAM, scene="in/scene.json"),
          setup=text_file("scene.json", lambda b: json.dumps(
              {"primitives": [{"type": "cone", "center": [3, 3, 0.4], "radius": 0.3}]}))),
        C("scene_nan_center", "scene", "sphere centre NaN", est(KP, CAM, scene="in/scene.json"),
          setup=text_file("scene.json", lambda b: json.dumps(
              {"primitives": [{"type": "sphere", "center": [math.nan, 3, 0.4], "radius": 0.3}]}))),
        C("scene_unknown_key", "scene", "unknown top-level key", est(KP, CAM, scene="in/scene.json"),
          setup=text_file("scene.json", lambda b: json.dumps({"primitives": [], "floor": False}))),
        C("scene_truncated", "scene", "scene JSON cut short", est(KP, CAM, scene="in/scene.json"),
          setup=text_file("scene.json", lambda b: '{"primitives": [{"type": "box", "cen')),
        C("scene_missing_file", "scene", "scene file does not exist", est(KP, CAM, scene="in/nothere.json")),
        C("scene_unknown_name", "scene", "built-in scene 'kitchen'", est(KP, CAM, scene="kitchen")),
        C("mjcf_malformed", "scene", "MJCF cut short", est(KP, CAM, scene="in/scene.xml"),
          setup=text_file("scene.xml", lambda b: '<mujoco><worldbody><geom type="box" size="1 1')),
        C("mjcf_mesh", "scene", "MJCF with an ellipsoid geom", est(KP, CAM, scene="in/scene.xml"),
          setup=text_file("scene.xml", lambda b: '<mujoco><worldbody><geom type="ellipsoid" size="0.1 0.2 0.3" '
                                                 'pos="3 3 1"/></worldbody></mujoco>')),

        # ---- mocap ---------------------------------------------------------------------------------
        C("bvh_empty", "mocap", "an empty BVH", ["retarget", "in/x.bvh", "--out", "out/m.npz"],
          setup=text_file("x.bvh", lambda b: "")),
        C("bvh_channels", "mocap", "every motion line one value short", ["retarget", "in/x.bvh", "--out", "out/m.npz"],
          setup=text_file("x.bvh", bvh_text(lambda h, m: _join(h, [" ".join(line.split()[:-1]) for line in m])))),
        C("bvh_truncated", "mocap", "BVH cut inside the hierarchy", ["retarget", "in/x.bvh", "--out", "out/m.npz"],
          setup=text_file("x.bvh", lambda b: WALK_BVH.read_text()[:2000])),
        C("bvh_frames_zero", "mocap", "BVH 'Frames: 0' and no motion lines",
          ["retarget", "in/x.bvh", "--out", "out/m.npz"],
          setup=text_file("x.bvh", bvh_text(lambda h, m: _join(_bvh_frames(h, 0), [])))),
        C("bvh_fewer_lines", "mocap", "BVH 'Frames: 343' with 100 motion lines",
          ["retarget", "in/x.bvh", "--out", "out/m.npz"],
          setup=text_file("x.bvh", bvh_text(lambda h, m: _join(h, m[:100])))),
        C("bvh_nan", "mocap", "a BVH channel value 'nan'", ["retarget", "in/x.bvh", "--out", "out/m.npz"],
          setup=text_file("x.bvh", bvh_text(lambda h, m: _join(h, m[:10] + ["nan " + " ".join(m[10].split()[1:])]
                                                                 + m[11:])))),
        C("amc_no_asf", "mocap", "an AMC without its ASF", ["retarget", "in/x.amc", "--out", "out/m.npz"],
          setup=text_file("x.amc", lambda b: ":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 0\n")),
        C("asf_no_amc", "mocap", "an ASF without --amc", ["retarget", "in/x.asf", "--out", "out/m.npz"],
          setup=text_file("x.asf", lambda b: ":version 1.10\n:name x\n:units\n  mass 1.0\n  length 0.45\n"
                                             "  angle deg\n:root\n  order TX TY TZ RX RY RZ\n  axis XYZ\n"
                                             "  position 0 0 0\n  orientation 0 0 0\n:bonedata\n:hierarchy\n"
                                             "begin\nend\n")),
        C("npz_keypoints_as_mocap", "mocap", "`retarget` a keypoints npz", ["retarget", "base/kp.npz", "--out",
                                                                            "out/m.npz"]),
        C("npz_foreign", "mocap", "`retarget` an npz of unrelated arrays", ["retarget", "in/x.npz", "--out",
                                                                            "out/m.npz"],
          setup=npz_file("x.npz", lambda b: {"foo": np.arange(3)})),
        C("retarget_fps_0", "mocap", "`retarget --fps 0`", ["retarget", str(WALK_BVH), "--fps", "0", "--out",
                                                            "out/m.npz"]),
        C("retarget_fps_in_1e6", "mocap", "`retarget --fps-in 1e6`", ["retarget", str(WALK_BVH), "--fps-in", "1e6",
                                                                      "--out", "out/m.npz"], flag=_FPS),
        C("retarget_unit_bad", "mocap", "`retarget --unit banana`", ["retarget", str(WALK_BVH), "--unit", "banana",
                                                                     "--out", "out/m.npz"]),
        C("synth_not_motion", "mocap", "`synth --motion` a keypoints npz",
          ["synth", "--motion", "base/kp.npz", "--random-camera", "--out", "out/kp.json"]),
        C("synth_motion_nan", "mocap", "`synth --motion` a motion npz of NaN poses",
          ["synth", "--motion", "in/m.npz", "--random-camera", "--out", "out/kp.json"],
          setup=npz_file("m.npz", _motion_variant(lambda f: [f.__setitem__(k, np.full_like(f[k], np.nan))
                                                              for k in ("pose", "joints")])), flag=r"nan|finite"),
        C("synth_result_as_motion", "mocap", "`synth --motion` an estimator result npz (its fps is compute speed)",
          ["synth", "--motion", "base/result.npz", "--random-camera", "--out", "out/kp.json"],
          flag=r"result|compute|fps_input|(warn|note)\w*:.*fps"),
        C("est_body_keypoints", "mocap", "`estimate --body` a keypoints npz", est(KP, CAM, "--body", "base/kp.npz")),

        # ---- results for export / eval ----------------------------------------------------------
        C("export_missing_key", "results", "result npz without 'joints'",
          ["export", "in/r.npz", "--to", "bvh", "--out", "out/r.bvh"],
          setup=npz_file("r.npz", result_variant(_delitem("joints")))),
        C("export_motion_npz", "results", "`export` a motion npz", ["export", "base/walk.npz", "--to", "bvh", "--out",
                                                                   "out/r.bvh"]),
        C("export_wrong_shape", "results", "result pose (T, 74)", ["export", "in/r.npz", "--to", "gltf", "--out",
                                                                  "out/r.glb"],
          setup=npz_file("r.npz", result_variant(lambda f: f.__setitem__("pose", f["pose"][:, :74])))),
        C("export_newer_version", "results", "result version 99", ["export", "in/r.npz", "--to", "trc", "--out",
                                                                  "out/r.trc"],
          setup=npz_file("r.npz", result_variant(_setitem("version", np.array(99))))),
        C("export_not_zip", "results", "a text file named .npz", ["export", "in/r.npz", "--to", "trc", "--out",
                                                                 "out/r.trc"],
          setup=text_file("r.npz", lambda b: "result\n")),
        C("export_truncated", "results", "result npz cut in half", ["export", "in/r.npz", "--to", "trc", "--out",
                                                                   "out/r.trc"],
          setup=text_file("r.npz", _truncate("result.npz"))),
        C("eval_missing_key", "results", "`eval --pred` a result without 'joints'",
          ["eval", "--pred", "in/r.npz", "--gt", "base/kp.motion.npz"],
          setup=npz_file("r.npz", result_variant(_delitem("joints")))),
        C("eval_gt_result", "results", "`eval --gt` a result npz", ["eval", "--pred", "base/result.npz", "--gt",
                                                                   "base/result.npz"]),
        C("eval_gt_keypoints", "results", "`eval --gt` a keypoints npz", ["eval", "--pred", "base/result.npz",
                                                                          "--gt", "base/kp.npz"]),
        C("eval_frames_mismatch", "results", "`eval` with a 40-frame ground truth",
          ["eval", "--pred", "base/result.npz", "--gt", "in/gt.npz"],
          setup=npz_file("gt.npz", _motion_variant(lambda f: [f.__setitem__(k, f[k][:40])
                                                               for k in ("pose", "joints")]))),

        # ---- options ---------------------------------------------------------------------------------
        C("est_height_0", "options", "`estimate --height 0`", est(KP, CAM, "--height", "0")),
        C("est_height_neg", "options", "`estimate --height -1.7`", est(KP, CAM, "--height", "-1.7")),
        C("est_height_100", "options", "`estimate --height 100`", est(KP, CAM, "--height", "100"),
          flag=r"height"),
        C("est_mass_neg", "options", "`estimate --mass -5`", est(KP, CAM, "--mass", "-5")),
        C("est_policy_missing", "options", "`estimate --policy missing.npz`", est(KP, CAM, "--policy",
                                                                                 "in/missing.npz")),
        C("est_orientation_bad", "options", "`estimate --orientation banana`", est(KP, CAM, "--orientation",
                                                                                  "banana")),
        C("run_single_image", "options", "`run` a folder of one image", run_argv("in/one"),
          setup=lambda d, b: _in(d, "one/f0.png").write_bytes(blank_png(64, 36))),
        C("run_empty_folder", "options", "`run` an empty folder", run_argv("in/none"),
          setup=lambda d, b: _in(d, "none/x").parent.mkdir(parents=True, exist_ok=True)),
        C("run_video_garbage", "options", "`run` random bytes named .mp4", run_argv("in/v.mp4"),
          setup=text_file("v.mp4", lambda b: np.random.default_rng(1).bytes(50_000))),
        C("run_camera_aspect", "options", "`run --camera` for 640x640 images, frames 1280x720",
          run_argv(cam="in/cam.json"), needs=("person",), setup=steps(
              _seed_cache(), cam_json(lambda c: c.update(width=640, height=640))), early=True),
    ]
    ids = [c.id for c in cases]
    assert len(ids) == len(set(ids)), "duplicate case ids"
    return cases


# --------------------------------------------------------------------------------------------
# running
# --------------------------------------------------------------------------------------------


def _read_into(fd: int, chunks: list[str]) -> None:
    while True:
        data = os.read(fd, 65536)
        if not data:
            return
        chunks.append(data.decode("utf-8", errors="replace"))


def _demote(case_dir: Path, ro: Path) -> tuple[list[str] | None, str]:
    """The command prefix under which ro is really read-only: none for a normal user; for root (who ignores
    folder permissions) setpriv to NOBODY, with the case folder opened to it. -> (prefix or None, why not)"""
    if os.geteuid() != 0:
        prefix: list[str] = []
    else:
        setpriv = shutil.which("setpriv")
        if setpriv is None:
            return None, "running as root without setpriv: a read-only folder cannot be made here"
        prefix = [setpriv, f"--reuid={NOBODY}", f"--regid={NOBODY}", "--clear-groups"]
        (case_dir / "home").mkdir(exist_ok=True)
        for p in (case_dir, *(q for q in case_dir.rglob("*") if q.is_dir() and q != ro)):
            if not p.is_symlink():
                p.chmod(0o777)
    if subprocess.run([*prefix, "test", "-w", str(ro)]).returncode == 0:
        return None, f"{ro.name} stays writable for this user: a read-only folder cannot be made here"
    return prefix, ""


def run_case(case: Case, base: Base, root: Path, cli: str) -> Row:
    """Set up and run one case. -> Row"""
    command = "embodied-pose " + shlex.join(case.argv)
    row = Row(case.id, case.group, case.desc, command)
    why = base.require(case.needs)
    d = root / "cases" / case.id
    if d.exists():
        shutil.rmtree(d)
    d.mkdir(parents=True)
    (d / "base").symlink_to(base.dir)
    if why is not None:
        row.verdict, row.message = "skipped", _trim(why)
        return row
    if case.setup is not None:
        case.setup(d, base)
    env = {**os.environ, "PYTHONUNBUFFERED": "1", "COLUMNS": "100"}
    prefix: list[str] = []
    if case.readonly:
        ro = d / case.readonly
        ro.mkdir(parents=True, exist_ok=True)
        ro.chmod(0o555)
        demoted, why = _demote(d, ro)
        if demoted is None:
            row.verdict, row.message = "skipped", _trim(why)
            return row
        prefix = demoted
        if prefix:
            env["HOME"] = str(d / "home")
    watch = d / case.watch
    before = snapshot(watch)
    start = time.perf_counter()
    proc = subprocess.Popen([*prefix, cli, *case.argv], cwd=d, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, stdin=subprocess.DEVNULL)
    out_chunks: list[str] = []
    err_chunks: list[str] = []
    readers = [threading.Thread(target=_read_into, args=(proc.stdout.fileno(), out_chunks), daemon=True),
               threading.Thread(target=_read_into, args=(proc.stderr.fileno(), err_chunks), daemon=True)]
    for t in readers:
        t.start()
    deadline = start + case.timeout
    if case.sigint_at is not None:
        row.sigint = {"at_percent": case.sigint_at, "sent": False, "bar_frames": None, "after_s": None}
        while proc.poll() is None and time.perf_counter() < deadline:
            bars = [m for m in _BAR.finditer("".join(err_chunks)) if m.group(1).strip() == "estimate"]
            if bars and int(bars[-1].group(4)) > 0 and \
                    100.0 * int(bars[-1].group(3)) / int(bars[-1].group(4)) >= case.sigint_at:
                proc.send_signal(signal.SIGINT)
                row.sigint.update(sent=True, bar_frames=f"{bars[-1].group(3)}/{bars[-1].group(4)}",
                                  after_s=round(time.perf_counter() - start, 2))
                break
            time.sleep(0.02)
    try:
        proc.wait(timeout=max(0.1, deadline - time.perf_counter()))
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        row.timed_out = True
    for t in readers:
        t.join(timeout=10)
    proc.stdout.close()
    proc.stderr.close()
    row.seconds = round(time.perf_counter() - start, 2)
    stdout, stderr = "".join(out_chunks), "".join(err_chunks)
    row.rc = None if row.timed_out else proc.returncode
    if case.readonly:
        (d / case.readonly).chmod(0o755)
    row.watch_exists = watch.is_dir()
    row.files = files_left(watch, before)
    row.files_left = describe_files(row.files, row.watch_exists)
    text = stdout + stderr
    row.traceback = TRACEBACK in text
    row.warnings = re.search(r"warn", text, re.IGNORECASE) is not None
    lines = output_lines(stderr if row.rc else stdout) or output_lines(stdout + "\n" + stderr)
    row.last_line = _trim(lines[-1]) if lines else ""
    row.verdict, message = classify(case, row.rc, row.timed_out, stdout, stderr, row.files)
    row.message = _trim(message)
    if row.sigint is not None:
        when = (f"[SIGINT at {row.sigint['bar_frames']}, {row.sigint['after_s']} s] " if row.sigint["sent"]
                else "[SIGINT not sent: the command ended first] ")
        row.message = _trim(when + message, 240)
    row.progress = progress_seen(stderr)
    row.mujoco_log = (d / "MUJOCO_LOG.TXT").exists()
    row.stdout_tail = "\n".join(output_lines(stdout)[-15:])
    row.stderr_tail = "\n".join(output_lines(stderr)[-15:])
    return row


def select(cases: list[Case], pattern: str | None) -> list[Case]:
    """Cases whose id or group matches one of the comma-separated globs (or substrings) of pattern."""
    if not pattern:
        return cases
    parts = [p.strip() for p in pattern.split(",") if p.strip()]

    def hit(c: Case, p: str) -> bool:
        if any(ch in p for ch in "*?["):
            return fnmatch.fnmatchcase(c.id, p) or fnmatch.fnmatchcase(c.group, p)
        return p in c.id or p == c.group

    return [c for c in cases if any(hit(c, p) for p in parts)]


def find_cli() -> str:
    """The `embodied-pose` entry point beside this Python, else on PATH."""
    here = Path(sys.executable).with_name("embodied-pose")
    if here.is_file():
        return str(here)
    found = shutil.which("embodied-pose")
    if found is None:
        raise SystemExit("embodied-pose is not installed here (pip install -e .)")
    return found


def run_cases(cases: list[Case], root: Path, *, cli: str | None = None, jobs: int = 1,
              echo: Callable[[str], None] | None = None) -> list[Row]:
    """Build the base files in root and run the cases (interrupt cases one at a time, after the others).
    -> rows in the cases' order"""
    cli = cli or find_cli()
    root.mkdir(parents=True, exist_ok=True)
    root.chmod(0o755)  # the read-only cases may run as another user
    base = Base(root, cli)
    base.require(())
    done: dict[str, Row] = {}

    def one(case: Case) -> None:
        row = run_case(case, base, root, cli)
        done[case.id] = row
        if echo:
            echo(f"{case.id:<26} rc={row.rc!s:<5} {row.seconds:6.1f} s  {row.verdict}")

    plain = [c for c in cases if c.sigint_at is None]
    timed = [c for c in cases if c.sigint_at is not None]
    if jobs > 1:
        with ThreadPoolExecutor(max_workers=jobs) as pool:
            list(pool.map(one, plain))
    else:
        for c in plain:
            one(c)
    for c in timed:
        one(c)
    return [done[c.id] for c in cases]


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def markdown_table(rows: list[Row], *, commands: bool = False) -> str:
    """The bad-input table: input | exit code | message | files left | verdict (| command)."""
    head = ["input", "exit code", "message", "files left", "verdict"] + (["command"] if commands else [])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        rc = "timeout" if r.timed_out else ("-" if r.rc is None else str(r.rc))
        cells = [f"`{r.id}`: {r.desc}", rc, r.message or "-", r.files_left or "-", r.verdict]
        if commands:
            cells.append(f"`{r.command}`")
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    return "\n".join(lines)


def verdict_counts(rows: list[Row]) -> dict[str, int]:
    counts = Counter(r.verdict for r in rows)
    return {v: counts[v] for v in VERDICTS if counts[v]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cases", help="comma-separated globs or substrings of case ids or groups")
    parser.add_argument("--json", dest="json_out", help="write every row (with output tails) as JSON here")
    parser.add_argument("--jobs", type=int, default=1, help="cases run in parallel (interrupt cases always alone)")
    parser.add_argument("--keep", help="build everything in this folder and keep it (default: a temporary one)")
    parser.add_argument("--commands", action="store_true", help="add the command column to the table")
    parser.add_argument("--list", action="store_true", help="list the cases and exit")
    args = parser.parse_args(argv)
    cases = select(build_cases(), args.cases)
    if args.list:
        for c in cases:
            print(f"{c.id:<26} {c.group:<10} {c.desc}")
        return 0
    if not cases:
        print(f"no case matches {args.cases!r}", file=sys.stderr)
        return 2
    start = time.perf_counter()

    def echo(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    if args.keep:
        root = Path(args.keep).resolve()
        if root.exists():
            shutil.rmtree(root)
        rows = run_cases(cases, root, jobs=args.jobs, echo=echo)
    else:
        with tempfile.TemporaryDirectory(prefix="bad_inputs_") as tmp:
            rows = run_cases(cases, Path(tmp), jobs=args.jobs, echo=echo)
    seconds = time.perf_counter() - start
    print(markdown_table(rows, commands=args.commands))
    print()
    counts = verdict_counts(rows)
    print("verdicts: " + ", ".join(f"{v} {n}" for v, n in counts.items()) + f" ({len(rows)} cases, {seconds:.0f} s)")
    if args.json_out:
        out = Path(args.json_out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps({"cases": len(rows), "seconds": round(seconds, 1), "verdicts": counts,
                                   "rows": [asdict(r) for r in rows]}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
