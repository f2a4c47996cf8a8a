"""The motion library: every mocap clip retargeted once onto our skeleton, indexed, split by subject.

Layout of a library folder ``LIB``::

    LIB/index.json                      the index (format below), written last and atomically
    LIB/clips/<source>/<stem>-<key>.npz one motion npz per clip (``Motion`` fields + ``joints`` (T, 24, 3)
                                        + ``entry_json``: the clip's index entry), <key> = its cache key

A clip's cache key is the sha256 of its file's bytes (and its ASF skeleton's), the retarget settings and
the landmark map: a re-run retargets only new or changed files, and a clip npz whose index entry was lost
(an interrupt between the two writes) is found again by its key. ``index.json``: ``format``
("embodied-pose-motion-library"), ``version``, ``settings``, ``sources`` (name -> licence, use, folder),
``splits`` (subject -> split, fixed once: a re-run keeps every subject where it was), ``clips`` (entries:
``id``, ``file``, ``input``, ``sha256``, ``key``, ``source``, ``subject``, ``trial``, ``split``, ``category``,
``description``, ``fps``, ``frames``, ``seconds``, ``height``, ``mass``, ``segment_scale``, ``family``,
``landmark_error_mean``), ``failures`` (input, key, reason: one line), ``duplicates`` (input, kept: the copy of
the same CMU trial that was used instead; the original ASF/AMC capture is preferred).

Sources and what they may be used for are in :mod:`embodied_pose.dataset.sources`. The retarget work runs
through :class:`embodied_pose.parallel.ParallelExecutor`; a task gets the file's bytes (not its path) and
returns the npz bytes, so Ray workers on other machines need no shared file system.
"""

from __future__ import annotations

import hashlib
import json
import re
import tempfile
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from embodied_pose.atomic_io import npz_bytes, write_bytes_atomic, write_json_atomic
from embodied_pose.body.skeleton import Body
from embodied_pose.dataset.sources import SPLITS, SourceInfo, source_info
from embodied_pose.motion.motion import Motion, MotionError, load_motion
from embodied_pose.parallel import ExecutorConfig, ParallelExecutor, TaskFailure

__all__ = [
    "LIBRARY_FORMAT",
    "BuildReport",
    "ClipFile",
    "LibraryError",
    "MotionLibrary",
    "RetargetSettings",
    "build_library",
    "discover_clips",
]

LIBRARY_FORMAT = "embodied-pose-motion-library"
LIBRARY_VERSION = 1
#: Bumped when the retargeting code changes what it writes: part of every cache key.
RETARGET_CODE_VERSION = "retarget-2026-12-18b"  # b: any-rig maps, BVH channels that replace offsets
MOCAP_SUFFIXES = (".bvh", ".amc", ".npz")


class LibraryError(ValueError):
    """A library folder or index that cannot be read (the message names the file)."""


class ClipError(ValueError):
    """One clip that cannot be retargeted (the message names its file; the build reports it and goes on)."""


@dataclass(frozen=True)
class RetargetSettings:
    """How every clip is retargeted: output frame rate (Hz), and an optional landmark map file's text."""

    fps_out: float = 30.0
    landmark_map: str | None = None


@dataclass(frozen=True)
class ClipFile:
    """One mocap clip found on disk.

    source: the source folder's name; folder: that folder; path: the clip (BVH, AMC or AMASS npz);
    asf: the ASF skeleton of an AMC clip; description: a text found next to it (a SOURCES table row).
    """

    source: str
    folder: Path
    path: Path
    asf: Path | None = None
    description: str = ""

    @property
    def input(self) -> str:
        """'<source>/<path inside the source folder>': the clip's name in reports and the index."""
        return f"{self.source}/{self.path.relative_to(self.folder).as_posix()}"

    @property
    def stem(self) -> str:
        return self.path.stem


# ----------------------------------------------------------------------------- discovery


def _is_mocap(f: Path) -> bool:
    """A BVH or AMC file, or an AMASS npz."""
    suffix = f.suffix.lower()
    return f.is_file() and (suffix in (".bvh", ".amc") or (suffix == ".npz" and _looks_like_amass(f)))


def _has_mocap(folder: Path) -> bool:
    return any(_is_mocap(f) for f in folder.iterdir())


def _source_folders(root: Path) -> list[tuple[str, Path]]:
    """The sources under a --mocap folder: the folder itself when it holds mocap files or is a known source
    (HDM05 keeps its files in sub-folders), else each sub-folder that holds mocap anywhere below it."""
    from embodied_pose.dataset.sources import KNOWN_SOURCES

    if root.name in KNOWN_SOURCES or _has_mocap(root):
        return [(root.name, root)]
    out = []
    for sub in sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".")):
        if any(_is_mocap(f) for f in sub.rglob("*")):
            out.append((sub.name, sub))
    return out


def _asf_for(amc: Path) -> Path | None:
    """The ASF skeleton of an AMC clip in its folder: '<stem up to the last _NN>.asf' (CMU '01_02' -> '01',
    HDM05 'HDM_bd_squat1Reps_001_120' -> 'HDM_bd'), else the folder's only ASF."""
    asfs = sorted(amc.parent.glob("*.asf")) + sorted(amc.parent.glob("*.ASF"))
    by_stem = {a.stem.lower(): a for a in asfs}
    parts = amc.stem.split("_")
    for k in range(len(parts) - 1, 0, -1):
        hit = by_stem.get("_".join(parts[:k]).lower())
        if hit is not None:
            return hit
    return asfs[0] if len(asfs) == 1 else None


def _descriptions(folder: Path) -> dict[str, str]:
    """File name -> description from markdown tables in the folder's *.md files (a 'file' column and a
    'description' column, as shared/data/mocap/cmu/SOURCES.md has)."""
    out: dict[str, str] = {}
    for md in sorted(folder.glob("*.md")):
        header: list[str] | None = None
        for line in md.read_text(errors="replace").splitlines():
            if not line.startswith("|"):
                header = None
                continue
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if header is None:
                header = [c.lower() for c in cells]
                continue
            if set("".join(cells)) <= set("-: "):
                continue
            try:
                fi = header.index("file")
                di = next(i for i, h in enumerate(header) if "description" in h)
            except (ValueError, StopIteration):
                continue
            if fi < len(cells) and di < len(cells):
                out[cells[fi].strip("`")] = cells[di]
    return out


def discover_clips(mocap_dirs: Sequence[str | Path]) -> list[ClipFile]:
    """Every clip under the given folders (BVH, AMC with its ASF, AMASS npz), sorted by input name.

    Raises LibraryError for a folder that does not exist or holds no mocap.
    """
    clips: list[ClipFile] = []
    seen: dict[str, Path] = {}  # source name -> its folder
    for d in mocap_dirs:
        root = Path(d)
        if not root.is_dir():
            raise LibraryError(f"{root}: no such folder (--mocap takes folders of BVH, ASF/AMC or AMASS files)")
        sources = _source_folders(root)
        if not sources:
            raise LibraryError(f"{root}: no BVH, AMC or AMASS npz files in it or its sub-folders")
        for name, folder in sources:
            if name in seen and seen[name] != folder.resolve():
                raise LibraryError(f"two source folders are both named {name!r} ({seen[name]} and {folder}): a "
                                   "source is named by its folder, so rename one")
            seen[name] = folder.resolve()
            notes = _descriptions(folder)
            for f in sorted(folder.rglob("*")):
                if not f.is_file() or f.suffix.lower() not in MOCAP_SUFFIXES or f.name.startswith("."):
                    continue
                if f.suffix.lower() == ".npz" and not _looks_like_amass(f):
                    continue
                asf = _asf_for(f) if f.suffix.lower() == ".amc" else None
                clips.append(ClipFile(name, folder, f, asf, notes.get(f.name, "")))
    return sorted(clips, key=lambda c: c.input)


def _looks_like_amass(path: Path) -> bool:
    try:
        with np.load(path, allow_pickle=False) as data:
            return "poses" in data.files and "trans" in data.files
    except Exception:
        return False


# ----------------------------------------------------------------------------- the retarget task


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _cache_key(sha: str, asf_sha: str | None, settings: RetargetSettings) -> str:
    text = json.dumps({"clip": sha, "asf": asf_sha, "settings": asdict(settings), "code": RETARGET_CODE_VERSION},
                      sort_keys=True)
    return _sha256(text.encode())[:16]


def retarget_task(settings: RetargetSettings, job: dict[str, Any]) -> dict[str, Any]:
    """Worker: retarget one clip from its bytes. job: name, data (bytes), asf_name, asf_data (bytes or None),
    entry (the index fields known before retargeting). -> {'npz': bytes, 'entry': the full index entry}

    The files are written under their own names in a temporary folder (readers use names: rig families,
    the AMC's skeleton).
    """
    from embodied_pose.motion.retarget import retarget_file

    with tempfile.TemporaryDirectory(prefix="ep-retarget-") as tmp:
        path = Path(tmp) / job["name"]
        path.write_bytes(job["data"])
        amc = None
        if job.get("asf_data") is not None:
            asf = Path(tmp) / job["asf_name"]
            asf.write_bytes(job["asf_data"])
            path, amc = asf, path
        kwargs: dict[str, Any] = {}
        if settings.landmark_map is not None:
            map_path = Path(tmp) / "landmark_map.json"
            map_path.write_text(settings.landmark_map)
            kwargs["landmark_map"] = map_path
        try:
            motion = retarget_file(path, amc=amc, fps_out=settings.fps_out, **kwargs)
        except Exception as exc:  # name the user's file, not the temporary copy
            message = str(exc).replace(str(Path(tmp)), job.get("folder", "")).replace("//", "/")
            raise ClipError(message) from None
    meta = motion.meta
    entry = dict(job["entry"])
    entry.update(
        fps=motion.fps, frames=len(motion), seconds=round(motion.duration, 6), height=motion.body.height,
        mass=motion.body.mass,
        segment_scale=None if motion.body.segment_scale is None else [float(s) for s in motion.body.segment_scale],
        family=str(meta.get("family", "")),
        landmark_error_mean=float(meta.get("landmark_error_mean", float("nan"))),
        frames_in=int(meta.get("frames_in", 0)), fps_in=float(meta.get("fps_in", 0.0)),
    )
    fields = motion.npz_fields()
    fields["name"] = np.array(entry["id"])
    fields["entry_json"] = np.array(json.dumps(entry, sort_keys=True, allow_nan=True))
    return {"npz": npz_bytes(fields), "entry": entry}


# ----------------------------------------------------------------------------- build


@dataclass
class BuildReport:
    """What a build did: per source its clips, minutes and failures; totals; wall time and workers."""

    library: Path
    retargeted: int = 0
    cached: int = 0
    failed: list[dict[str, str]] = field(default_factory=list)
    duplicates: list[dict[str, str]] = field(default_factory=list)
    seconds: float = 0.0
    workers: int = 1
    backend: str = "local"
    interrupted: bool = False

    def to_dict(self, index: dict[str, Any] | None = None) -> dict[str, Any]:
        out = {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(self).items()}
        if index is not None:
            out["summary"] = library_summary(index)
        return out


def library_summary(index: dict[str, Any]) -> dict[str, Any]:
    """Per source and per split: clips, subjects, minutes, frames; failures per source."""
    per_source: dict[str, dict[str, Any]] = {}
    per_split: dict[str, dict[str, Any]] = {s: {"clips": 0, "minutes": 0.0, "subjects": set()} for s in SPLITS}
    for c in index["clips"]:
        s = per_source.setdefault(c["source"], {"clips": 0, "minutes": 0.0, "failures": 0,
                                                 **{f"{sp}_minutes": 0.0 for sp in SPLITS}})
        s["clips"] += 1
        s["minutes"] += c["seconds"] / 60.0
        s[f"{c['split']}_minutes"] += c["seconds"] / 60.0
        sp = per_split[c["split"]]
        sp["clips"] += 1
        sp["minutes"] += c["seconds"] / 60.0
        sp["subjects"].add(c["subject"])
    for f in index.get("failures", []):
        per_source.setdefault(f["source"], {"clips": 0, "minutes": 0.0, "failures": 0,
                                            **{f"{sp}_minutes": 0.0 for sp in SPLITS}})["failures"] += 1
    for sp in per_split.values():
        sp["subjects"] = sorted(sp["subjects"])
    return {"sources": per_source, "splits": per_split,
            "clips": len(index["clips"]), "minutes": sum(c["seconds"] for c in index["clips"]) / 60.0}


def _read_index(lib: Path) -> dict[str, Any] | None:
    path = lib / "index.json"
    if not path.is_file():
        return None
    try:
        index = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise LibraryError(f"{path}: not a readable library index ({exc})") from None
    if not isinstance(index, dict) or index.get("format") != LIBRARY_FORMAT:
        raise LibraryError(f"{path}: not a motion library index (format {LIBRARY_FORMAT!r} expected)")
    return index


def _entry_from_npz(path: Path) -> dict[str, Any] | None:
    """The index entry stored inside a clip npz (None when the file is unreadable)."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return json.loads(str(data["entry_json"]))
    except Exception:
        return None


def _clip_file_name(clip: ClipFile, key: str) -> str:
    rel = clip.path.relative_to(clip.folder).with_suffix("")
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", rel.as_posix().replace("/", "__"))
    return f"clips/{clip.source}/{safe}-{key}.npz"


def _select_duplicates(clips: list[ClipFile], infos: dict[str, SourceInfo]) -> tuple[list[ClipFile], list[dict]]:
    """One copy per trial id (the lowest ``prefer`` rank, ASF/AMC before BVH): -> (kept, duplicates)."""
    best: dict[str, ClipFile] = {}

    def rank(c: ClipFile) -> tuple:
        return (infos[c.source].prefer, 0 if c.path.suffix.lower() == ".amc" else 1, c.input)

    for c in clips:
        trial = infos[c.source].trial_of(c.stem)
        if trial is None or (c.path.suffix.lower() == ".amc" and c.asf is None):  # cannot be read: not a choice
            continue
        if trial not in best or rank(c) < rank(best[trial]):
            best[trial] = c
    kept, dups = [], []
    for c in clips:
        trial = infos[c.source].trial_of(c.stem)
        if trial is not None and trial in best and best[trial] is not c:
            dups.append({"input": c.input, "trial": trial, "kept": best[trial].input})
        else:
            kept.append(c)
    return kept, dups


def build_library(
    mocap_dirs: Sequence[str | Path],
    out: str | Path,
    *,
    settings: RetargetSettings | None = None,
    executor: ExecutorConfig | None = None,
    progress: bool = True,
    echo: Callable[[str], None] | None = None,
    checkpoint_seconds: float = 30.0,
) -> BuildReport:
    """Retarget every clip under ``mocap_dirs`` into the library ``out`` (see the module docstring).

    Cached clips (same key, npz present) are not redone; failures are recorded with one line each and
    the build goes on (a re-run tries them again); the index is rewritten atomically every
    ``checkpoint_seconds``, at the end and on an interrupt (KeyboardInterrupt, re-raised after the index is
    written), so the library is always consistent. -> BuildReport (``interrupted`` True when stopped early)
    """
    settings = settings or RetargetSettings()
    executor = executor or ExecutorConfig()
    lib = Path(out)
    lib.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    old = _read_index(lib)
    if old is not None and old.get("settings") not in (None, asdict(settings)):
        (echo or print)(f"note: {lib}: retarget settings changed, every clip is redone")
    clips_found = discover_clips(mocap_dirs)
    infos = {c.source: source_info(c.source, c.folder) for c in clips_found}
    clips, duplicates = _select_duplicates(clips_found, infos)
    # a trial described in one source (cmu/SOURCES.md) is described for its copies in the others too
    trial_notes = {infos[c.source].trial_of(c.stem): c.description for c in clips_found
                   if c.description and infos[c.source].trial_of(c.stem)}

    splits: dict[str, str] = dict(old.get("splits", {})) if old else {}  # subject -> split
    old_clips = {(c["input"], c["key"]): c for c in old["clips"]} if old else {}
    entries: dict[str, dict[str, Any]] = {}  # input -> entry
    failures: dict[str, dict[str, Any]] = {}
    jobs: list[dict[str, Any]] = []
    report = BuildReport(lib, duplicates=duplicates, backend=executor.backend)
    for clip in clips:
        info = infos[clip.source]
        try:
            data = clip.path.read_bytes()
            asf_data = clip.asf.read_bytes() if clip.asf is not None else None
        except OSError as exc:
            failures[clip.input] = {"input": clip.input, "source": clip.source, "key": "", "reason": str(exc)}
            continue
        sha = _sha256(data)
        key = _cache_key(sha, _sha256(asf_data) if asf_data is not None else None, settings)
        subject = info.subject_of(clip.stem)
        split = splits.setdefault(subject, info.split_of(subject))
        if info.use == "validation" and split == "train":  # its terms: never trained on, whatever the table says
            split = "validation"
        folders = clip.path.relative_to(clip.folder).parent.as_posix()
        description = clip.description or trial_notes.get(info.trial_of(clip.stem), "")
        entry = {
            "id": clip.input.rsplit(".", 1)[0], "file": _clip_file_name(clip, key), "input": clip.input,
            "sha256": sha, "key": key, "source": clip.source, "subject": subject,
            "trial": info.trial_of(clip.stem), "split": split,
            "category": info.category_of(clip.stem, folders if folders != "." else "", description),
            "description": description,
        }
        if clip.path.suffix.lower() == ".amc" and clip.asf is None:
            failures[clip.input] = {"input": clip.input, "source": clip.source, "key": key,
                                    "reason": "no ASF skeleton for this AMC in its folder (name it <subject>.asf)"}
            continue
        cached = old_clips.get((clip.input, key))
        if cached is not None and (lib / cached["file"]).is_file():
            entries[clip.input] = {**cached, **{k: entry[k] for k in ("input", "split", "category", "description")}}
            report.cached += 1
            continue
        if (lib / entry["file"]).is_file():  # written before an interrupt lost the index entry
            found = _entry_from_npz(lib / entry["file"])
            if found is not None and found.get("key") == key:
                entries[clip.input] = {**found, "split": split}
                report.cached += 1
                continue
        jobs.append({"name": clip.path.name, "data": data, "folder": str(clip.path.parent),
                     "asf_name": clip.asf.name if clip.asf is not None else None, "asf_data": asf_data,
                     "entry": entry})

    kept_splits = set(old.get("splits", {})) if old else set()

    def write_index() -> dict[str, Any]:
        ordered = sorted(entries.values(), key=lambda e: e["input"])
        # a subject's split is fixed from its first clip on; one whose clips all failed is not recorded
        recorded = kept_splits | {e["subject"] for e in ordered}
        index = {
            "format": LIBRARY_FORMAT, "version": LIBRARY_VERSION, "settings": asdict(settings),
            "retarget_code": RETARGET_CODE_VERSION,
            "sources": {n: {"licence": i.licence, "use": i.use, "subject_bodies": i.subject_bodies, "folder": str(next(
                c.folder for c in clips_found if c.source == n))} for n, i in sorted(infos.items())},
            "splits": {k: v for k, v in sorted(splits.items()) if k in recorded},
            "clips": ordered,
            "failures": sorted(failures.values(), key=lambda f: f["input"]),
            "duplicates": duplicates,
        }
        write_json_atomic(lib / "index.json", index)
        return index

    bar = None
    last_write = time.perf_counter()
    try:
        with ParallelExecutor(executor) as ex:  # connects first: a wrong --ray-address fails before the bar
            report.workers = min(ex.workers, max(1, len(jobs)))
            if progress and jobs:
                from tqdm import tqdm

                bar = tqdm(total=sum(len(j["data"]) for j in jobs), unit="B", unit_scale=True,
                           desc="retarget (input bytes)", dynamic_ncols=True)
            for i, result in ex.map_unordered(retarget_task, jobs, shared=settings):
                job = jobs[i]
                e = job["entry"]
                if isinstance(result, TaskFailure):
                    failures[e["input"]] = {"input": e["input"], "source": e["source"], "key": e["key"],
                                            "reason": (result.message.strip().splitlines() or [result.error])[0]
                                            if result.error == "ClipError" else result.line()}
                else:
                    write_bytes_atomic(lib / e["file"], result["npz"])
                    entries[e["input"]] = result["entry"]
                    report.retargeted += 1
                if bar is not None:
                    bar.update(len(job["data"]))
                    bar.set_postfix_str(f"{e['source']} ok {report.retargeted} failed {len(failures)}")
                if time.perf_counter() - last_write > checkpoint_seconds:
                    write_index()
                    last_write = time.perf_counter()
    except KeyboardInterrupt:
        report.interrupted = True
    finally:
        if bar is not None:
            bar.close()
        index = write_index()
        _remove_stale(lib, index)
    report.failed = index["failures"]
    report.seconds = time.perf_counter() - t0
    if report.interrupted:
        raise KeyboardInterrupt(report)
    return report


def _remove_stale(lib: Path, index: dict[str, Any]) -> None:
    """Delete clip npz files no entry names (a changed file's old version) and leftover temporary files."""
    keep = {lib / c["file"] for c in index["clips"]}
    clips_dir = lib / "clips"
    if not clips_dir.is_dir():
        return
    for f in clips_dir.rglob("*"):
        if f.is_file() and (f.suffix == ".part" or (f.suffix == ".npz" and f not in keep)):
            f.unlink(missing_ok=True)


# ----------------------------------------------------------------------------- reading


class MotionLibrary:
    """A built library: its index entries, filtered by split / source / category, and their motions."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        index = _read_index(self.path)
        if index is None:
            raise LibraryError(f"{self.path}: no index.json (build one with `embodied-pose dataset build`)")
        self.index = index

    @property
    def entries(self) -> list[dict[str, Any]]:
        return list(self.index["clips"])

    def clips(self, split: str | None = None, *, source: str | None = None,
              category: str | None = None) -> list[dict[str, Any]]:
        """Index entries of one split (None: all), optionally one source or category."""
        if split is not None and split not in SPLITS:
            raise LibraryError(f"unknown split {split!r} (one of {', '.join(SPLITS)})")
        return [c for c in self.index["clips"]
                if (split is None or c["split"] == split) and (source is None or c["source"] == source)
                and (category is None or c["category"] == category)]

    def load(self, entry: dict[str, Any] | str) -> Motion:
        """The motion of an entry (or clip id); meta carries the entry."""
        if isinstance(entry, str):
            found = [c for c in self.index["clips"] if c["id"] == entry]
            if not found:
                raise LibraryError(f"{self.path}: no clip {entry!r}")
            entry = found[0]
        path = self.path / entry["file"]
        try:
            motion = load_motion(path)
        except MotionError as exc:
            raise LibraryError(f"{exc} (re-run `embodied-pose dataset build` to redo it)") from None
        return Motion(motion.pose, motion.fps, motion.body, entry["id"], {"entry": entry})

    def bodies(self, split: str | None = "train", *, subject_bodies_only: bool = True) -> list[Body]:
        """The fitted bodies of a split's clips (height, mass, segment scales): the span augmentation samples.

        subject_bodies_only: only sources whose rigs carry the captured person's proportions (not clips
        retargeted upstream onto one character or a generic rig: ``SourceInfo.subject_bodies``)."""
        sources = self.index.get("sources", {})
        out = []
        for c in self.clips(split):
            if subject_bodies_only and not sources.get(c["source"], {}).get("subject_bodies", True):
                continue
            scale = np.asarray(c["segment_scale"]) if c.get("segment_scale") is not None else None
            out.append(Body(float(c["height"]), float(c["mass"]), segment_scale=scale))
        return out

    def summary(self) -> dict[str, Any]:
        return library_summary(self.index)


def iter_motions(library: MotionLibrary, entries: Iterable[dict[str, Any]]) -> Iterable[tuple[str, Motion]]:
    """(clip id, Motion) for the entries, loaded one by one."""
    for e in entries:
        yield e["id"], library.load(e)
