"""Hardening: outputs checked before the work, bad input flagged or refused in one line, interrupts keep the
frames done. Real files through the real command line (the shipped walk, synthesised keypoints)."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from embodied_pose.body.skeleton import Body, neutral_pose
from embodied_pose.cli import main
from embodied_pose.input_checks import keypoint_warnings, motion_warnings, start_pose_penetration
from embodied_pose.output_paths import OutputPathError, check_output_file, check_output_folder
from embodied_pose.result import load_result
from embodied_pose.scene import Box, Scene


@pytest.fixture(scope="module")
def observed(tmp_path_factory):
    """(folder, keypoints JSON document) of the shipped walk placed in the office and observed (seed 0)."""
    from embodied_pose.demo import demo_clip_path

    folder = tmp_path_factory.mktemp("observed")
    runner = CliRunner()
    assert runner.invoke(main, ["retarget", str(demo_clip_path()), "--out", str(folder / "walk.npz")]).exit_code == 0
    res = runner.invoke(main, ["synth", "--motion", str(folder / "walk.npz"), "--scene", "office", "--place",
                               "--random-camera", "--out", str(folder / "kp.json")])
    assert res.exit_code == 0, res.output
    return folder, json.loads((folder / "kp.json").read_text())


def _estimate(folder: Path, keypoints: Path, out: Path, *extra: str):
    return CliRunner().invoke(main, ["estimate", "--keypoints", str(keypoints), "--camera",
                                     str(folder / "kp.camera.json"), "--scene", "office", "--no-physics",
                                     "--out", str(out), *extra])


def _variant(observed, tmp_path, name, change):
    folder, doc = observed
    doc = json.loads(json.dumps(doc))
    change(doc)
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(doc))
    return folder, path


# ----------------------------------------------------------------------------------------- output paths
def test_output_checks_refuse_before_any_work(tmp_path):
    afile = tmp_path / "a.txt"
    afile.write_text("x")
    with pytest.raises(OutputPathError, match="is a file, not a folder"):
        check_output_file(afile / "out.npz", "--out")
    with pytest.raises(OutputPathError, match="is an input of this command"):
        check_output_file(tmp_path / "." / "a.txt", "--out", (afile,))
    with pytest.raises(OutputPathError, match="is a folder, expected a file"):
        check_output_file(tmp_path, "--out")
    assert "will be replaced" in check_output_file(afile, "--out")
    assert check_output_file(tmp_path / "new" / "deeper" / "r.npz", "--out") is None
    with pytest.raises(OutputPathError, match="is a file, expected a folder"):
        check_output_folder(afile, "--out")
    with pytest.raises(OutputPathError, match="is an input"):
        check_output_folder(tmp_path, "--out", (tmp_path,))


def test_estimate_refuses_an_out_that_is_its_input_and_says_when_it_replaces(observed, tmp_path):
    folder, _ = observed
    res = _estimate(folder, folder / "kp.json", folder / "kp.camera.json")
    assert res.exit_code == 2 and "must end in .npz" in res.output
    (tmp_path / "k.npz").write_bytes((folder / "walk.npz").read_bytes())
    res = CliRunner().invoke(main, ["estimate", "--keypoints", str(folder / "kp.json"), "--camera",
                                    str(folder / "kp.camera.json"), "--body", str(tmp_path / "k.npz"),
                                    "--out", str(tmp_path / "k.npz")])
    assert res.exit_code == 1 and "is an input of this command" in res.output
    out = tmp_path / "r.npz"
    assert _estimate(folder, folder / "kp.json", out).exit_code == 0
    res = _estimate(folder, folder / "kp.json", out)
    assert res.exit_code == 0 and "exists and will be replaced" in res.output


def test_run_refuses_a_file_as_out_folder_before_detecting(tmp_path):
    (tmp_path / "frames").mkdir()
    (tmp_path / "out.txt").write_text("x")
    res = CliRunner().invoke(main, ["run", str(tmp_path / "frames"), "--out", str(tmp_path / "out.txt")])
    assert res.exit_code == 2 and "is a file" in res.output and "Traceback" not in res.output


def test_a_failed_run_leaves_no_empty_folder(tmp_path):
    from embodied_pose.run import RunOptions, run_video
    from embodied_pose.video.frames import VideoError

    (tmp_path / "frames").mkdir()  # no images: fails before anything is written
    with pytest.raises(VideoError):
        run_video(tmp_path / "frames", tmp_path / "out", RunOptions(progress=False), echo=lambda s: None)
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------------------- tracebacks left
@pytest.mark.parametrize("pose, message", [
    (np.zeros((10, 74)), r"must be \(75,\) or \(T, 75\), got \(10, 74\)"),
    (np.zeros((0, 75)), r"has no frames \(shape \(0, 75\)\)"),
    (np.full(75, np.nan), "non-finite values"),
])
def test_a_bad_init_pose_is_one_line(observed, tmp_path, pose, message):
    folder, _ = observed
    np.savez(tmp_path / "init.npz", pose=pose)
    res = _estimate(folder, folder / "kp.json", tmp_path / "r.npz", "--init", str(tmp_path / "init.npz"))
    assert res.exit_code == 1 and "Traceback" not in res.output, res.output
    assert re.search(message, res.output)
    assert not (tmp_path / "r.npz").exists()


def test_a_single_frame_gives_no_numpy_warning_and_no_zero_speed(observed, tmp_path):
    folder, path = _variant(observed, tmp_path, "one", lambda d: d.update(keypoints=d["keypoints"][:1]))
    with _no_warnings():
        res = _estimate(folder, path, tmp_path / "one.npz")
    assert res.exit_code == 0, res.output
    assert "1 frames" in res.output and "0 frames/s" not in res.output
    assert load_result(tmp_path / "one.npz").joints.shape == (1, 24, 3)


class _no_warnings:  # noqa: N801 - used as a context manager like pytest's
    def __enter__(self):
        import warnings

        self._ctx = warnings.catch_warnings()
        self._ctx.__enter__()
        warnings.simplefilter("error", RuntimeWarning)

    def __exit__(self, *exc):
        return self._ctx.__exit__(*exc)


# ----------------------------------------------------------------------------------------- silent garbage
def test_keypoints_far_outside_the_image_are_left_out_and_said(observed, tmp_path):
    def huge(doc):
        for frame in doc["keypoints"][:20]:
            for point in frame:
                if point:
                    point[0] = 1e300

    folder, path = _variant(observed, tmp_path, "huge", huge)
    res = _estimate(folder, path, tmp_path / "h.npz", "--json", str(tmp_path / "h.json"))
    assert res.exit_code == 0 and "Traceback" not in res.output, res.output
    assert "lie far outside the" in res.output and "frames 0-19" in res.output
    assert "far outside" in json.loads((tmp_path / "h.json").read_text())["warnings"][0]


def test_infinite_coordinates_and_far_points_are_named():
    from embodied_pose.observe.keypoint_file import KeypointSequence

    kp = np.full((5, 12, 3), 100.0)
    kp[..., 2] = 1.0
    kp[2, 3, 0] = np.inf
    kp[4, 0, 1] = -np.inf
    kp[1, 5, 0] = 5000.0  # 640 px wide: far outside
    clean, lines = keypoint_warnings(KeypointSequence(kp, "ep12", 30.0, 640, 480), 640, 480, "k.json")
    assert len(lines) == 2
    assert "2 keypoints in 2 frames have NaN or infinite" in lines[0] and "frames 2, 4" in lines[0]
    assert "1 keypoints in 1 frames lie far outside" in lines[1] and "frames 1" in lines[1]
    assert np.isnan(clean[2, 3, 0]) and clean[2, 3, 2] == 0.0 and clean[1, 5, 2] == 0.0 and clean[0, 0, 2] == 1.0


@pytest.mark.parametrize("fps", [1e6, 0.01])
def test_an_absurd_frame_rate_is_refused(observed, tmp_path, fps):
    folder, path = _variant(observed, tmp_path, "fps", lambda d: d.update(fps=fps))
    res = _estimate(folder, path, tmp_path / "f.npz")
    assert res.exit_code == 1 and "outside 1-480 fps" in res.output
    assert not (tmp_path / "f.npz").exists()


def test_a_start_pose_inside_furniture_is_reported():
    body = Body(1.75)
    pose = neutral_pose(body)
    scene = Scene(primitives=(Box(center=(0.0, 0.0, 0.3), half_size=(0.3, 0.3, 0.3), name="crate"),))
    line = start_pose_penetration(body, pose, scene)
    assert line is not None and "inside box 'crate'" in line
    pose[:2] = [3.0, 0.0]
    assert start_pose_penetration(body, pose, scene) is None
    pose[2] -= 0.3
    assert "under the floor" in start_pose_penetration(body, pose, scene)


def test_a_root_that_travels_kilometres_is_flagged():
    T = 90
    joints = np.zeros((T, 24, 3))
    joints[:, 0, 0] = np.arange(T) * 0.04  # 1.2 m/s
    assert motion_warnings(joints, 30.0, "walk.bvh") == []
    joints[:, 0, 0] *= 1000
    lines = motion_warnings(joints, 30.0, "walk.bvh")
    assert "faster than 12 m/s in 89 frames" in lines[0] and "km" in lines[1]


# ----------------------------------------------------------------------------------------- interrupts
def _interrupted(cmd: list[str], after_frames: int) -> tuple[int, str]:
    """Run cmd, send SIGINT once its progress bar has passed `after_frames` frames. -> (exit code, stderr)"""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    seen: list[str] = []
    sent = threading.Event()

    def watch() -> None:
        buf = ""
        for char in iter(lambda: proc.stderr.read(1), ""):
            buf += char
            seen.append(char)
            if char in "\r\n":
                if buf.startswith("estimate:") or buf.strip().startswith("estimate:"):
                    done = buf.split("|")[-1].strip().split("/")[0] if "|" in buf else "0"
                    if done.isdigit() and int(done) >= after_frames and not sent.is_set() and proc.poll() is None:
                        sent.set()  # once: a second Ctrl-C would interrupt the saving of the first
                        proc.send_signal(signal.SIGINT)
                buf = ""

    thread = threading.Thread(target=watch)
    thread.start()
    proc.wait(timeout=300)
    thread.join()
    return proc.returncode, "".join(seen)


def test_an_interrupted_estimate_saves_the_frames_done_marked_partial(observed, tmp_path):
    folder, doc = observed
    doc = dict(doc, keypoints=doc["keypoints"] * 30)  # 2580 frames: long enough to interrupt
    (tmp_path / "long.json").write_text(json.dumps(doc))
    cli = str(Path(sys.executable).with_name("embodied-pose"))
    out = tmp_path / "long.npz"
    code, err = _interrupted([cli, "estimate", "--keypoints", str(tmp_path / "long.json"), "--camera",
                              str(folder / "kp.camera.json"), "--scene", "office", "--no-physics", "--out", str(out)],
                             after_frames=50)
    assert code == 130, err[-2000:]
    assert "Traceback" not in err and "marked partial" in err
    result = load_result(out)
    assert result.partial and 50 <= len(result) < 2580
    assert np.isfinite(result.joints).all()


def test_a_camera_that_looks_away_is_flagged(observed, tmp_path):
    from embodied_pose.camera import Camera, load_camera, save_camera

    folder, _ = observed
    cam = load_camera(folder / "kp.camera.json")
    turned = np.diag([-1.0, 1.0, -1.0]) @ cam.R  # turned about its image's vertical: it looks the other way
    save_camera(Camera(K=cam.K, R=turned, t=-turned @ cam.center, width=cam.width, height=cam.height),
                tmp_path / "away.json")
    res = CliRunner().invoke(main, ["estimate", "--keypoints", str(folder / "kp.json"), "--camera",
                                    str(tmp_path / "away.json"), "--scene", "office", "--no-physics",
                                    "--out", str(tmp_path / "a.npz"), "--json", str(tmp_path / "a.json")])
    assert res.exit_code == 0 and "does not fit the keypoints" in res.output, res.output
    assert any("does not fit" in w for w in json.loads((tmp_path / "a.json").read_text())["warnings"])
    right = _estimate(folder, folder / "kp.json", tmp_path / "b.npz")
    assert "does not fit" not in right.output


def test_a_calibration_with_several_cameras_needs_a_name(observed, tmp_path):
    from embodied_pose.camera import load_camera, save_cameras

    folder, _ = observed
    cam = load_camera(folder / "kp.camera.json")
    save_cameras({"cam_01": cam, "cam_02": cam}, tmp_path / "rig.toml")
    args = ["estimate", "--keypoints", str(folder / "kp.json"), "--camera", str(tmp_path / "rig.toml"),
            "--no-physics", "--out", str(tmp_path / "r.npz")]
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 1 and "holds 2 cameras (cam_01, cam_02): pick one with --camera-name" in res.output
    res = CliRunner().invoke(main, [*args, "--camera-name", "cam_03"])
    assert res.exit_code == 1 and "no camera named 'cam_03'" in res.output
    assert CliRunner().invoke(main, [*args, "--camera-name", "cam_02"]).exit_code == 0
