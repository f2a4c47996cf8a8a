"""Batch runs: several videos in parallel, one folder each, skipped when done, failures reported, one index.

The videos are image folders of blank frames whose detection cache (keypoints.json, made here from the synthetic
observation of the shipped walk, with the identity `load_or_detect` checks) is already in place, so the real
pipeline runs from the cache onwards without a person on screen; a broken file is the failure."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from click.testing import CliRunner

from embodied_pose.batch import batch_inputs, folder_names, run_batch
from embodied_pose.parallel import ExecutorConfig
from embodied_pose.run import RunError, RunOptions

cv2 = pytest.importorskip("cv2")

FRAMES = 24
# BlazePose-33 index of each ep12 keypoint (both hips get the mid-hip: the format's mid-hip is their mean)
_BLAZEPOSE = {1: (12,), 2: (11,), 3: (14,), 4: (13,), 5: (16,), 6: (15,), 7: (23, 24), 8: (26,), 9: (25,),
              10: (28,), 11: (27,)}


def _video_with_cache(root, out, name, camera, kp12, fps):
    """An image folder `root/name` of blank frames and its detection cache in `out/name/keypoints.json`."""
    from embodied_pose.detect.cache import cache_identity
    from embodied_pose.detect.mediapipe_pose import DetectorSettings
    from embodied_pose.observe.keypoint_file import KeypointSequence, save_keypoints
    from embodied_pose.video.frames import open_frames

    folder = root / name
    folder.mkdir(parents=True)
    blank = np.full((camera.height, camera.width, 3), 90, np.uint8)
    for t in range(len(kp12)):
        cv2.imwrite(str(folder / f"{t:04d}.png"), blank)
    kp33 = np.zeros((len(kp12), 33, 3))
    kp33[..., :2] = np.nan
    for k, targets in _BLAZEPOSE.items():
        for j in targets:
            kp33[:, j] = kp12[:, k]
    identity = cache_identity(open_frames(folder), DetectorSettings(), None)
    seq = KeypointSequence(kp33, "blazepose33", fps, camera.width, camera.height, meta={"cache_identity": identity})
    save_keypoints(seq, out / name / "keypoints.json")
    return folder


@pytest.fixture()
def batch(office_walk, tmp_path):
    from embodied_pose.camera import save_camera

    scene, motion, camera, kp = office_walk
    out = tmp_path / "out"
    videos = [_video_with_cache(tmp_path / "videos", out, name, camera, kp[start:start + FRAMES], motion.fps)
              for name, start in (("walk_a", 0), ("walk_b", 40))]
    broken = tmp_path / "videos" / "broken.mp4"
    broken.write_bytes(b"not a video" * 100)
    save_camera(camera, tmp_path / "camera.json")
    options = RunOptions(camera=str(tmp_path / "camera.json"), scene="office", height=motion.body.height,
                         renders=False, exports=("bvh", "smpl"))
    return [*videos, broken], out, options


def test_a_batch_runs_each_video_reports_the_failure_and_skips_finished_ones_on_a_rerun(batch):
    videos, out, options = batch
    first = run_batch(videos, out, options, executor=ExecutorConfig(workers=2), progress=False, echo=lambda s: None)
    assert [r["status"] for r in first.rows] == ["done", "done", "failed"]
    assert "broken.mp4" in first.rows[2]["message"]
    for name in ("walk_a", "walk_b"):
        for file in ("result.npz", "metrics.json", "report.html", "result.bvh", "result.smpl.npz", "run.json",
                     "run.log"):
            assert (out / name / file).is_file(), (name, file)
    assert first.rows[0]["frames"] == FRAMES and first.rows[0]["detected_frames"] == FRAMES
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert [r["status"] for r in rows] == ["done", "done", "failed"] and rows[0]["report"] == "walk_a/report.html"
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["done"], summary["failed"]) == (2, 1)
    index = (out / "index.html").read_text()
    assert index.count("report.html") == 2 and "broken.mp4" in index

    result_time = (out / "walk_a" / "result.npz").stat().st_mtime_ns
    again = run_batch(videos, out, options, executor=ExecutorConfig(workers=1), progress=False, echo=lambda s: None)
    assert [r["status"] for r in again.rows] == ["skipped", "skipped", "failed"]
    assert (out / "walk_a" / "result.npz").stat().st_mtime_ns == result_time
    assert again.rows[0]["frames"] == FRAMES

    taller = RunOptions(**{**options.__dict__, "height": options.height + 0.05})
    third = run_batch(videos[:1], out, taller, executor=ExecutorConfig(workers=1), progress=False,
                      echo=lambda s: None)
    assert [r["status"] for r in third.rows] == ["done"]  # other options: run again


def test_a_batch_on_a_ray_cluster_gives_the_local_result(batch, ray_address):
    import shutil

    from embodied_pose.result import load_result

    videos, out, options = batch
    (out / "local" / "walk_b").mkdir(parents=True)
    shutil.copy(out / "walk_b" / "keypoints.json", out / "local" / "walk_b" / "keypoints.json")
    summary = run_batch(videos[1:], out, options, executor=ExecutorConfig(workers=2, ray_address=ray_address),
                        progress=False, echo=lambda s: None)
    assert [r["status"] for r in summary.rows] == ["done", "failed"]
    local = run_batch(videos[1:2], out / "local", options, executor=ExecutorConfig(workers=1), progress=False,
                      echo=lambda s: None)
    assert local.rows[0]["status"] == "done"
    np.testing.assert_array_equal(load_result(out / "walk_b" / "result.npz").joints,
                                  load_result(out / "local" / "walk_b" / "result.npz").joints)


def test_cli_batch_exits_1_when_a_video_failed(batch, tmp_path):
    from embodied_pose.cli import main

    videos, out, options = batch
    res = CliRunner().invoke(main, ["run", str(videos[0]), str(videos[2]), "--out", str(out), "--camera",
                                    options.camera, "--scene", "office", "--height", str(options.height),
                                    "--no-renders", "--workers", "1", "--json", str(tmp_path / "b.json")])
    assert res.exit_code == 1, res.output
    assert "1 done, 0 skipped (already done), 1 failed" in res.output and "failed: " in res.output
    assert json.loads((tmp_path / "b.json").read_text())["failed"] == 1


def test_which_inputs_make_a_batch(tmp_path):
    assert batch_inputs([str(tmp_path / "a.mp4")]) is None
    videos = tmp_path / "videos"
    videos.mkdir()
    for name in ("b.mp4", "a.MOV", "notes.txt"):
        (videos / name).write_bytes(b"x")
    assert [p.name for p in batch_inputs([str(videos)])] == ["a.MOV", "b.mp4"]
    frames = tmp_path / "frames"
    frames.mkdir()
    (frames / "0001.png").write_bytes(b"x")
    assert batch_inputs([str(frames)]) is None
    assert len(batch_inputs([str(frames), str(videos / "b.mp4")])) == 2
    (frames / "clip.mp4").write_bytes(b"x")
    with pytest.raises(RunError, match="both videos"):
        batch_inputs([str(frames)])


def test_folder_names_are_unique(tmp_path):
    a, b = tmp_path / "x" / "walk.mp4", tmp_path / "y" / "walk.mp4"
    assert folder_names([a, b, tmp_path / "walk.avi"]) == ["walk", "walk-2", "walk-3"]
