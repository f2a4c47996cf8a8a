"""Fuzz: seeded random corruptions of valid files fed to every reader. A reader either reads the file or raises
one of the errors the command line turns into one line (ValueError or OSError subclasses) with a one-line
message naming the file; never another exception (a traceback for the user), never a hang."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from embodied_pose.camera import Camera, load_cameras, save_camera, save_cameras
from embodied_pose.demo import demo_clip_path
from embodied_pose.motion.bvh import read_bvh
from embodied_pose.motion.motion import load_motion
from embodied_pose.observe.keypoint_file import KeypointSequence, load_keypoints, save_keypoints
from embodied_pose.result import load_result
from embodied_pose.scene import load_scene, save_scene

ROUNDS = 60
ODD_VALUES = (None, "x", -1, 0, 1e308, -1e308, math.nan, math.inf, [], {}, [1, 2], True, "", 12345678901234567890)


def _mutate_json(doc: object, rng: np.random.Generator) -> object:
    """A copy of a JSON document with one node replaced, deleted or duplicated."""
    doc = json.loads(json.dumps(doc))
    paths: list[tuple[object, object]] = []

    def walk(node: object) -> None:
        if isinstance(node, dict):
            for key in list(node):
                paths.append((node, key))
                walk(node[key])
        elif isinstance(node, list):
            for i in range(len(node)):
                paths.append((node, i))
                walk(node[i])

    walk(doc)
    if not paths:
        return rng.choice(ODD_VALUES)
    parent, key = paths[int(rng.integers(len(paths)))]
    action = rng.integers(3)
    if action == 0 and isinstance(parent, dict):
        del parent[key]
    elif action == 1 and isinstance(parent, list) and parent:
        del parent[key]
    else:
        parent[key] = ODD_VALUES[int(rng.integers(len(ODD_VALUES)))]
    return doc


def _mutate_bytes(data: bytes, rng: np.random.Generator) -> bytes:
    """Truncated, or a few bytes overwritten, or a slice deleted."""
    n = len(data)
    action = rng.integers(3)
    if action == 0:
        return data[: int(rng.integers(n))]
    out = bytearray(data)
    if action == 1:
        for _ in range(int(rng.integers(1, 8))):
            out[int(rng.integers(n))] = int(rng.integers(256))
        return bytes(out)
    i = int(rng.integers(n))
    return bytes(out[:i] + out[i + int(rng.integers(1, 200)):])


def _mutate_lines(text: str, rng: np.random.Generator) -> str:
    """A line deleted or duplicated, or one number turned into junk."""
    lines = text.split("\n")
    i = int(rng.integers(len(lines)))
    action = rng.integers(3)
    if action == 0:
        del lines[i]
    elif action == 1:
        lines.insert(i, lines[i])
    else:
        words = lines[i].split()
        if words:
            words[int(rng.integers(len(words)))] = str(rng.choice(["nan", "abc", "1e999", "-", "{", "}", ""]))
        lines[i] = " ".join(words)
    return "\n".join(lines)


def _assert_clean(read: Callable[[Path], object], path: Path) -> None:
    try:
        read(path)
    except (ValueError, OSError) as exc:
        message = str(exc)
        assert message and "\n" not in message.strip(), f"{path.name}: a message of several lines: {message!r}"
    except Exception as exc:  # noqa: BLE001 - the point: any other type is a traceback for the user
        pytest.fail(f"{path.name}: {type(exc).__name__} escaped the reader: {exc}")


@pytest.fixture(scope="module")
def valid(tmp_path_factory, office_walk):
    """Valid files of every kind, made by the project's own writers."""
    folder = tmp_path_factory.mktemp("valid")
    scene, motion, camera, kp = office_walk
    seq = KeypointSequence(kp[:20], "ep12", motion.fps, camera.width, camera.height)
    save_keypoints(seq, folder / "kp.json")
    save_keypoints(seq, folder / "kp.npz")
    save_camera(camera, folder / "cam.json")
    save_cameras({"cam_01": camera, "cam_02": Camera.look_at((3, 1, 1.5), (0, 0, 1), 60, 640, 480)},
                 folder / "cam.toml")
    save_camera(camera, folder / "cam.yml")
    save_scene(scene, folder / "scene.json")
    motion.save(folder / "motion.npz")
    return folder


@pytest.mark.parametrize("name, read", [
    ("kp.json", load_keypoints), ("cam.json", load_cameras), ("scene.json", load_scene),
])
def test_json_readers_survive_node_mutations(valid, tmp_path, name, read):
    doc = json.loads((valid / name).read_text())
    rng = np.random.default_rng(0)
    for k in range(ROUNDS):
        path = tmp_path / f"{k}_{name}"
        path.write_text(json.dumps(_mutate_json(doc, rng)))
        _assert_clean(read, path)


@pytest.mark.parametrize("name, read", [
    ("kp.json", load_keypoints), ("kp.npz", load_keypoints), ("cam.json", load_cameras),
    ("cam.toml", load_cameras), ("cam.yml", load_cameras), ("scene.json", load_scene),
    ("motion.npz", load_motion), ("motion.npz", load_result),
])
def test_readers_survive_byte_corruption(valid, tmp_path, name, read):
    data = (valid / name).read_bytes()
    rng = np.random.default_rng(1)
    for k in range(ROUNDS):
        path = tmp_path / f"{k}_{name}"
        path.write_bytes(_mutate_bytes(data, rng))
        _assert_clean(read, path)


@pytest.mark.parametrize("name, read", [("cam.toml", load_cameras), ("cam.yml", load_cameras)])
def test_text_camera_formats_survive_line_mutations(valid, tmp_path, name, read):
    text = (valid / name).read_text()
    rng = np.random.default_rng(2)
    for k in range(ROUNDS):
        path = tmp_path / f"{k}_{name}"
        path.write_text(_mutate_lines(text, rng))
        _assert_clean(read, path)


def test_bvh_reader_survives_line_mutations(tmp_path):
    lines = demo_clip_path().read_text().split("\n")
    motion_at = next(i for i, line in enumerate(lines) if line.startswith("Frame Time")) + 1
    text = "\n".join(lines[: motion_at + 40]).replace(f"Frames: {len(lines) - motion_at - 1}", "Frames: 40")
    text = "\n".join(line if not line.startswith("Frames:") else "Frames: 40" for line in text.split("\n"))
    rng = np.random.default_rng(3)
    for k in range(ROUNDS):
        path = tmp_path / f"{k}.bvh"
        path.write_text(_mutate_lines(text, rng))
        _assert_clean(read_bvh, path)


def test_npz_field_mutations_of_results_and_motions(office_result, valid, tmp_path):
    _, _, result = office_result
    result.save(tmp_path / "result.npz")
    rng = np.random.default_rng(4)
    odd = (np.array("x"), np.zeros(0), np.zeros((2, 2)), np.array(np.nan), np.array([1.0, 2.0]),
           np.full(3, np.inf), np.array(True))
    for source, read in ((tmp_path / "result.npz", load_result), (valid / "motion.npz", load_motion),
                         (valid / "kp.npz", load_keypoints)):
        with np.load(source) as data:
            fields = {k: data[k] for k in data.files}
        for k in range(ROUNDS):
            changed = dict(fields)
            key = list(changed)[int(rng.integers(len(changed)))]
            if rng.integers(4) == 0:
                del changed[key]
            else:
                changed[key] = odd[int(rng.integers(len(odd)))]
            path = tmp_path / f"{k}_{source.name}"
            np.savez(path, **changed)
            _assert_clean(read, path)
