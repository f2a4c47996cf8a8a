"""The command line end to end on the CMU walk shipped in the package (real retargeting, real files)."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from embodied_pose.camera import load_camera
from embodied_pose.cli import main
from embodied_pose.demo import demo_clip_path, run_demo
from embodied_pose.motion.motion import load_motion
from embodied_pose.observe.keypoint_file import load_keypoints
from embodied_pose.result import load_result
from embodied_pose.scene import BUILTIN_SCENES


@pytest.fixture(scope="module")
def walk_npz(tmp_path_factory):
    out = tmp_path_factory.mktemp("walk") / "walk.npz"
    result = CliRunner().invoke(main, ["retarget", str(demo_clip_path()), "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out


def test_retarget_writes_a_motion(walk_npz):
    motion = load_motion(walk_npz)
    assert motion.fps == 30.0 and len(motion) > 60
    assert 1.5 < motion.body.height < 1.9
    # the walker moves about 1.2 m/s
    speed = np.linalg.norm(motion.pose[-1, :2] - motion.pose[0, :2]) / motion.duration
    assert 0.8 < speed < 1.6


@pytest.mark.parametrize("scene", BUILTIN_SCENES)
def test_synth_in_every_builtin_scene_round_trips_exactly(walk_npz, tmp_path, scene):
    kp_path = tmp_path / "kp.json"
    result = CliRunner().invoke(main, ["synth", "--motion", str(walk_npz), "--scene", scene, "--place",
                                       "--random-camera", "--seed", "2", "--out", str(kp_path)])
    assert result.exit_code == 0, result.output
    seq = load_keypoints(kp_path)
    camera = load_camera(tmp_path / "kp.camera.json")
    placed = load_motion(tmp_path / "kp.motion.npz")
    assert len(seq) == len(placed) and seq.format == "ep12"
    assert (seq.width, seq.height) == (camera.width, camera.height)
    # the visible keypoints lie near the projection of the placed ground truth
    clean, _ = camera.project(placed.keypoints())
    kp = seq.keypoints
    vis = kp[..., 2] > 0.3
    assert np.median(np.linalg.norm(kp[..., :2] - clean, axis=-1)[vis]) < 5.0
    # the estimator runs on what synth wrote, in every scene
    out = tmp_path / "res.npz"
    est = CliRunner().invoke(main, ["estimate", "--keypoints", str(kp_path), "--camera",
                                    str(tmp_path / "kp.camera.json"), "--scene", scene, "--body",
                                    str(tmp_path / "kp.motion.npz"), "--out", str(out)])
    assert est.exit_code == 0, est.output
    assert load_result(out).joints.shape == (len(placed), 24, 3)
    # the same seed gives the same file
    again = tmp_path / "again.json"
    CliRunner().invoke(main, ["synth", "--motion", str(walk_npz), "--scene", scene, "--place", "--random-camera",
                              "--seed", "2", "--out", str(again)])
    assert again.read_text() == kp_path.read_text()


def test_eval_of_a_motion_against_itself_is_zero(walk_npz, tmp_path):
    out = tmp_path / "m.json"
    result = CliRunner().invoke(main, ["eval", "--pred", str(walk_npz), "--gt", str(walk_npz), "--scene", "office",
                                       "--json", str(out)])
    assert result.exit_code == 0, result.output
    metrics = json.loads(out.read_text())
    for key in ("MPJPE", "PA-MPJPE", "A-MPJPE", "MPJPE-24", "PA-MPJPE-24", "A-MPJPE-24", "accel_err"):
        assert metrics[key] == 0.0, key
    assert "MPJPE [mm]" in result.output


@pytest.mark.parametrize(
    "args, message",
    [
        (["synth", "--motion", "{walk}", "--out", "{tmp}/x.json"], "exactly one of --camera"),
        (["synth", "--motion", "{walk}", "--scene", "attic", "--random-camera", "--out", "{tmp}/x.json"],
         "valid names: empty"),
        (["eval", "--pred", "{tmp}/not.npz", "--gt", "{walk}"], "not.npz: not an npz archive"),
        (["retarget", "{tmp}/not.npz", "--out", "{tmp}/y.npz"], "not.npz"),
    ],
)
def test_bad_input_gives_one_clear_line(walk_npz, tmp_path, args, message):
    (tmp_path / "not.npz").write_text("{}")
    args = [a.format(walk=walk_npz, tmp=tmp_path) for a in args]
    result = CliRunner().invoke(main, args)
    assert result.exit_code != 0
    assert message in result.output
    assert "Traceback" not in result.output


def test_demo_writes_its_files_and_round_trips(tmp_path):
    lines: list[str] = []
    result = run_demo(tmp_path, scene_name="office", seed=0, echo=lines.append)
    for name in ("motion.npz", "keypoints.json", "camera.json", "result.npz", "metrics.json", "report.html",
                 "result.glb", "viewer/three.js", "viewer/viewer.js"):
        assert (tmp_path / name).is_file(), name
    assert 'id="ep-view-data"' in (tmp_path / "report.html").read_text()
    assert result["round_trip_exact"] is True
    saved = json.loads((tmp_path / "metrics.json").read_text())  # strict JSON: NaN written as null
    rows = saved["metrics"]
    assert rows["ground truth (mocap)"]["MPJPE"] == 0.0
    assert rows["ground truth (mocap)"]["scene_pen_freq"] == 0.0  # placed clear of the furniture
    embodied, baseline = rows["embodied (physics)"], rows["kinematic baseline"]
    assert embodied["A-MPJPE"] < 400 and embodied["ground_pen_freq"] == 0.0
    assert np.isfinite(baseline["accel"]) and baseline["residual_force"] is None  # no physics, no residual
    assert 0.0 <= embodied["residual_force"] <= 0.5 + 1e-9
    assert 1.0 < saved["observations"]["kp2d_err_px"] < 10.0
    assert any("A-MPJPE [mm]" in line for line in lines)


def test_estimate_command_writes_a_result(walk_npz, tmp_path):
    runner = CliRunner()
    kp_path = tmp_path / "kp.json"
    assert runner.invoke(main, ["synth", "--motion", str(walk_npz), "--scene", "office", "--place", "--random-camera",
                                "--out", str(kp_path)]).exit_code == 0
    out = tmp_path / "res.npz"
    result = runner.invoke(main, ["estimate", "--keypoints", str(kp_path), "--camera",
                                  str(tmp_path / "kp.camera.json"), "--scene", "office", "--body",
                                  str(tmp_path / "kp.motion.npz"), "--out", str(out),
                                  "--json", str(tmp_path / "s.json")])
    assert result.exit_code == 0, result.output
    assert "frames/s" in result.output
    ev = runner.invoke(main, ["eval", "--pred", str(out), "--gt", str(tmp_path / "kp.motion.npz"), "--scene", "office",
                              "--json", str(tmp_path / "m.json")])
    assert ev.exit_code == 0, ev.output
    metrics = json.loads((tmp_path / "m.json").read_text())
    assert metrics["A-MPJPE"] < 400 and metrics["FPS"] > 0
    bad = runner.invoke(main, ["estimate", "--keypoints", str(kp_path), "--camera", str(kp_path), "--out", str(out)])
    assert bad.exit_code != 0 and "Traceback" not in bad.output
    np.savez(tmp_path / "not_a_policy.npz", format=np.array("something"))
    for option in ("--policy", "--controller", "--orientation"):
        wrong = runner.invoke(main, ["estimate", "--keypoints", str(kp_path), "--camera",
                                     str(tmp_path / "kp.camera.json"), option, str(tmp_path / "not_a_policy.npz"),
                                     "--out", str(tmp_path / "x.npz")])
        assert wrong.exit_code == 1 and "not_a_policy.npz: field 'format'" in wrong.output, wrong.output
        assert len(wrong.output.strip().splitlines()) == 1 and not (tmp_path / "x.npz").exists()
    tcn = runner.invoke(main, ["estimate", "--keypoints", str(kp_path), "--camera", str(tmp_path / "kp.camera.json"),
                               "--scene", "office", "--orientation", "learned", "--out", str(tmp_path / "tcn.npz")])
    assert tcn.exit_code == 0, tcn.output
