"""Tests for retargeting: IK on our own skeleton, joint limits, floor, AMASS axes, real CMU clips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from embodied_pose.body import JOINT_NAMES, PARENTS, Body, joint_positions
from embodied_pose.body.rotations import axis_angle_to_matrix, elementary_rotation, heading_angle, matrix_to_axis_angle
from embodied_pose.motion.landmarks import LANDMARK_JOINTS, LANDMARK_TABLES, find_table
from embodied_pose.motion.resample import resample_axis_angle, resample_linear, sample_times
from embodied_pose.motion.retarget import (
    IKConfig,
    RetargetError,
    clamp_to_limits,
    estimate_body,
    level_floor,
    limit_violation,
    lowest_foot_points,
    retarget,
    retarget_error,
    retarget_file,
    settle_feet,
    source_landmarks,
    stance_ankle_height,
)
from embodied_pose.motion.skeletal import SkeletalMotion

CMU = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "mocap" / "cmu"
needs_cmu = pytest.mark.skipif(not CMU.is_dir(), reason="shared CMU data not available")


# ----------------------------------------------------------------------------- synthetic motion


def smooth_motion(T: int = 45, fps: float = 30.0, seed: int = 0, amplitude: float = 0.35) -> np.ndarray:
    """A smooth random pose sequence strictly inside the humanoid's limits: a walk-like root path,
    a slow turn, and every joint a sum of two random sinusoids (the amplitudes of a joint that would
    leave its limits are shrunk until it does not). -> (T, 75)"""
    rng = np.random.default_rng(seed)
    t = np.arange(T) / fps
    pose = np.zeros((T, 75))
    pose[:, 0] = 0.9 * t
    pose[:, 1] = 0.2 * np.sin(t)
    pose[:, 2] = 0.95 + 0.02 * np.sin(6 * t)
    yaw = 0.4 + 0.5 * t
    tilt = 0.1 * np.sin(2 * t)
    R = elementary_rotation("z", yaw) @ elementary_rotation("y", tilt)
    pose[:, 3:6] = matrix_to_axis_angle(R)
    freq = rng.uniform(0.3, 1.5, size=(2, 23, 3))
    phase = rng.uniform(0, 2 * np.pi, size=(2, 23, 3))
    amp = rng.uniform(0.3, 1.0, size=(2, 23, 3)) * amplitude / 2
    offset = np.zeros((23, 3))
    offset[[3, 4], 1] = 0.6  # knees bent (L_knee = joint 4 -> slot 3)
    offset[[15, 16], 0] = [-1.2, 1.2]  # arms down from the T-pose
    waves = np.sin(2 * np.pi * freq[:, None] * t[None, :, None, None] + phase[:, None])  # (2, T, 23, 3)
    for _ in range(30):
        pose[:, 6:] = (offset + (amp[:, None] * waves).sum(axis=0)).reshape(T, 69)
        inside = limit_violation(pose).max(axis=0) == 0  # (23,)
        if np.all(inside):
            break
        amp[:, ~inside] *= 0.7
    assert limit_violation(pose).max() == 0
    return pose


def own_skeletal(body: Body, pose: np.ndarray, fps: float = 30.0) -> SkeletalMotion:
    """Our own joints written as a source motion (the 'smpl' landmark table)."""
    return SkeletalMotion(
        names=JOINT_NAMES, parents=PARENTS, positions=joint_positions(body, pose), fps=fps,
        source="synthetic", meta={"family": "smpl"},
    )


def test_ik_recovers_own_motion_exactly() -> None:
    body = Body(1.72)
    pose = smooth_motion()
    assert limit_violation(pose).max() < 1e-9
    sk = own_skeletal(body, pose)
    # the IK machinery itself (analytic Jacobian, warm starts, limits): with the anatomical priors
    # turned down to nothing (the unobservable dofs keep theirs), the landmarks are recovered exactly
    weak = np.full((24, 3), 1e-7)
    weak[[10, 11, 15, 22, 23]] = 1e-2
    exact = IKConfig(iterations=10, tolerance=1e-9, prev_weight=1e-7, zero_weight=weak)
    motion = retarget(sk, body=body, fps_out=30.0, level=False, config=exact)
    assert len(motion) == len(pose)
    err = retarget_error(sk, motion)
    assert err["landmark_error_max"] < 1e-3, err
    got = motion.joints()[:, list(LANDMARK_JOINTS)]
    want = sk.positions[:, list(LANDMARK_JOINTS)] + [0.0, 0.0, motion.meta["floor_shift"]]
    assert np.abs(got - want).max() < 1e-3
    # with the default priors (which prefer e.g. hip twist to knee abduction) the random motion,
    # whose every dof wanders, is followed within a few millimetres
    default = retarget_error(sk, retarget(sk, body=body, level=False))
    assert default["landmark_error_mean"] < 5e-3 and default["landmark_error_max"] < 2e-2, default


def test_estimated_body_matches_own_skeleton() -> None:
    truth = Body(1.68)
    sk = own_skeletal(truth, smooth_motion(seed=3))
    lm, _ = source_landmarks(sk, LANDMARK_TABLES["smpl"])
    body = estimate_body(lm)
    assert body.height == pytest.approx(1.68, abs=0.02)
    scale = body.segment_scale
    limbs = [4, 5, 7, 8, 10, 11, 18, 19, 20, 21, 22, 23]
    np.testing.assert_allclose(scale[limbs], 1.0, atol=0.02)
    np.testing.assert_allclose(scale[1:], 1.0, atol=0.05)


def test_joint_limits_respected() -> None:
    body = Body(1.75)
    pose = smooth_motion(seed=5)
    bad = pose.copy()
    bad[:, 6 + 3 * 3 + 1] = -0.7  # left knee hyperextended by 40 degrees
    bad[:, 6 + 3 * 17 : 6 + 3 * 18] = [0.0, 0.0, 1.2]  # left elbow bent backwards
    assert limit_violation(bad).max() > 0.3
    motion = retarget(own_skeletal(body, bad), body=body, level=False)
    assert limit_violation(motion.pose).max() < 1e-6
    # clamping leaves poses inside the limits untouched and puts others inside
    np.testing.assert_array_equal(clamp_to_limits(pose), pose)
    fixed = clamp_to_limits(bad)
    assert limit_violation(fixed).max() < 1e-6
    assert limit_violation(clamp_to_limits(bad, "axis_angle"), "axis_angle").max() < 1e-12
    rng = np.random.default_rng(0)
    wild = rng.normal(scale=1.0, size=(200, 75))
    assert limit_violation(clamp_to_limits(wild)).max() < 1e-6


def test_hinge_limit_groups_follow_the_humanoid() -> None:
    from embodied_pose.humanoid.mjcf import HINGE_ORDER, joint_ranges_deg
    from embodied_pose.humanoid.qpos import hinge_order_groups
    from embodied_pose.motion.retarget import _hinge_limits

    groups = hinge_order_groups([HINGE_ORDER[n] for n in JOINT_NAMES[1:]])
    got = _hinge_limits().groups
    assert [g[0] for g in got] == list(groups)
    for (order, idx, lo, hi), want in zip(got, groups.values(), strict=True):
        np.testing.assert_array_equal(idx, want)
        assert all(HINGE_ORDER[JOINT_NAMES[j + 1]] == order for j in idx)
        perm = ["xyz".index(c) for c in order]
        box = np.deg2rad([joint_ranges_deg(JOINT_NAMES[j + 1]) for j in idx])[:, perm]
        np.testing.assert_array_equal(lo[:, [0, 2]], box[:, [0, 2], 0])
        np.testing.assert_array_equal(hi[:, [0, 2]], box[:, [0, 2], 1])


def test_resample_linear_and_slerp() -> None:
    times = sample_times(121, 120.0, 30.0)
    np.testing.assert_allclose(times, np.arange(31) / 30.0)
    values = np.arange(121, dtype=float)[:, None] * [1.0, 2.0]
    np.testing.assert_allclose(resample_linear(values, 120.0, [0.5 / 120, 0.25]), [[0.5, 1.0], [30.0, 60.0]])
    aa = np.zeros((2, 1, 3))
    aa[1, 0] = [0.0, 0.0, 1.0]
    mid = resample_axis_angle(aa, 1.0, np.array([0.5]))
    np.testing.assert_allclose(mid[0, 0], [0.0, 0.0, 0.5], atol=1e-12)


@pytest.mark.parametrize("fps_out", [np.inf, -np.inf, np.nan, 0.0, -30.0, 1e9, 1000.5])
def test_fps_out_must_be_finite_and_at_most_1000(tmp_path: Path, fps_out: float) -> None:
    body = Body(1.7)
    sk = own_skeletal(body, smooth_motion(T=5))
    pattern = r"fps_out must be a finite frame rate in \(0, 1000\]"
    with pytest.raises(ValueError, match=pattern):
        sample_times(121, 120.0, fps_out)
    with pytest.raises(ValueError, match=pattern):
        retarget(sk, body=body, fps_out=fps_out)
    with pytest.raises(ValueError, match=pattern):  # checked before the file is read
        retarget_file(tmp_path / "missing.bvh", fps_out=fps_out)
    assert len(sample_times(121, 120.0, 1000.0)) == 1001
    with pytest.raises(ValueError, match="fps_in must be a finite positive"):
        sample_times(121, np.inf, 30.0)


def test_non_finite_source_positions_are_rejected() -> None:
    body = Body(1.7)
    sk = own_skeletal(body, smooth_motion(T=12))
    sk.positions[7, 4, 1] = np.nan
    sk.positions[9, 0, 2] = np.inf
    with pytest.raises(RetargetError, match=r"^synthetic: non-finite joint position in frame 7 .*'L_knee'"):
        retarget(sk, body=body, level=False)
    sk.meta["first_frame_number"] = 1
    with pytest.raises(RetargetError, match=r"frame 7 \(0-based, numbered 8 in the file\).*2 of 12 frames"):
        retarget(sk, body=body, level=False)


def test_landmark_tables_resolve_both_sides() -> None:
    cmu = LANDMARK_TABLES["cmu31"]
    assert cmu.sources[2] == ("RightUpLeg",) and cmu.sources[23] == ("RFingers|RightHandIndex1",)
    asf = LANDMARK_TABLES["cmu_asf"]
    assert asf.sources[5] == ("rfemur",) and asf.sources[17] == ("rclavicle",)
    mocap = LANDMARK_TABLES["mocapnet"]
    assert mocap.sources[11][0] == "toe1-1.r" and mocap.sources[17] == ("rshoulder",)
    names = [n for names in LANDMARK_TABLES["smpl"].sources.values() for n in names]
    assert find_table(names).family == "smpl"
    with pytest.raises(KeyError, match="no landmark table"):
        find_table(["a", "b"])


def test_level_floor_removes_a_tilt() -> None:
    body = Body(1.7)
    T = 90
    pose = np.zeros((T, 75))
    pose[:, 2] = body.offsets[0, 2]
    pose[:, 0] = np.repeat(np.linspace(0.0, 3.0, 9), 10)  # standing still, hopping 37.5 cm every 10 frames
    R = elementary_rotation("y", np.array(np.deg2rad(1.0)))  # the capture floor tilted by 1 degree
    joints = joint_positions(body, pose) @ R.T
    sk = SkeletalMotion(JOINT_NAMES, PARENTS, joints, 30.0, "tilted", {"family": "smpl"})
    lm, _ = source_landmarks(sk, LANDMARK_TABLES["smpl"])
    Rl, centre, deg = level_floor(lm, 30.0)
    assert deg == pytest.approx(1.0, abs=0.05)
    level = (lm - centre) @ Rl.T + centre
    toes = level[:, [7, 8], 2]  # landmark rows of L_foot, R_foot
    assert np.ptp(toes) < 1e-3
    motion = retarget(sk, body=body)
    assert motion.meta["floor_tilt_deg"] == pytest.approx(1.0, abs=0.05)
    assert np.ptp(lowest_foot_points(body, motion.pose)) < 2e-3
    assert retarget_error(sk, motion)["foot_floor_distance"] < 2e-3


def _rig_feet(drop_deg: np.ndarray) -> tuple[Body, SkeletalMotion]:
    """Our body standing flat and hopping forwards (as above), written as a source whose toe base
    is turned down by ``drop_deg`` (T,) about the ankle, like a rig with a deeper toe base."""
    body = Body(1.7)
    T = len(drop_deg)
    pose = np.zeros((T, 75))
    pose[:, 2] = body.offsets[0, 2]
    pose[:, 0] = np.repeat(np.linspace(0.0, 3.0, 9), 10)[:T]
    joints = joint_positions(body, pose)
    R = elementary_rotation("y", np.deg2rad(drop_deg))  # +y turns x (forwards) down
    for ankle, toe in ((7, 10), (8, 11)):
        joints[:, toe] = joints[:, ankle] + np.einsum("tij,tj->ti", R, joints[:, toe] - joints[:, ankle])
    return body, SkeletalMotion(JOINT_NAMES, PARENTS, joints, 30.0, "rig", {"family": "smpl"})


def test_toe_calibration_stands_a_rig_foot_flat() -> None:
    # a rig whose standing toe base is 20 degrees deeper than our ball of foot: matched as it is,
    # our feet stand on tiptoe; calibrated, the offset is found and the feet are flat
    body, sk = _rig_feet(np.full(90, 20.0))
    tiptoe = retarget(sk, body=body, calibrate_toes=False)
    assert tiptoe.meta["stance_ankle_height"] > 0.04
    flat = retarget(sk, body=body, calibrate_toes=True)
    np.testing.assert_allclose(flat.meta["toe_pitch_offset_deg"], [20.0, 20.0], atol=0.1)
    assert abs(flat.meta["stance_ankle_height"]) < 1e-3
    assert np.abs(flat.joints()[:, [7, 8], 2] - body.rest_joints[[7, 8], 2]).max() < 1e-3
    assert np.abs(lowest_foot_points(body, flat.pose)).max() < 1e-3
    err = retarget_error(sk, flat)
    assert err["stance_ankle_height"] == pytest.approx(flat.meta["stance_ankle_height"])
    assert err["per_landmark"]["L_foot"] == pytest.approx(2 * np.sin(np.deg2rad(10.0)) * 0.0718 * 1.7, rel=0.05)
    # a toe base that switches between 20 and 50 degrees deeper within the clip, the ankle at the
    # same height (as 05_06 does): the stance check keeps both halves flat within a centimetre
    body, sk = _rig_feet(np.where(np.arange(90) < 45, 20.0, 50.0))
    assert retarget(sk, body=body, calibrate_toes=False).meta["stance_ankle_height"] > 0.06
    flat = retarget(sk, body=body, calibrate_toes=True)
    assert min(flat.meta["toe_stance_clamped_fraction"]) > 0.5
    ankle = flat.joints()[:, [7, 8], 2] - body.rest_joints[[7, 8], 2]
    assert np.abs(ankle).max() < 0.01
    assert np.abs(lowest_foot_points(body, flat.pose)).max() < 0.01
    # our own skeleton's toe is ours: the 'smpl' table does not calibrate
    assert retarget(sk, body=body).meta["toe_pitch_offset_deg"] == [0.0, 0.0]


def test_stance_ankle_height_of_flat_and_raised_feet() -> None:
    body = Body(1.7)
    pose = np.zeros((10, 75))
    pose[:, 2] = body.offsets[0, 2]
    got = stance_ankle_height(body, pose, 30.0)
    assert got["mean"] == pytest.approx(0.0, abs=1e-12) and got["samples"] == 20  # both feet at the same height
    pose[:, 2] += 0.03  # floating 3 cm
    pose[:, 6 + 3 * 6 + 1] = -0.3  # L_ankle (joint 7) dorsiflexed: toes up, the heel lower
    got = stance_ankle_height(body, pose, 30.0)  # only the lower foot stands
    assert got["samples"] == 10 and got["left"] == pytest.approx(0.03) and np.isnan(got["right"])


def test_settle_feet_lifts_dipping_feet_about_the_ankle() -> None:
    body = Body(1.7)
    pose = np.zeros((4, 75))
    pose[:, 2] = body.offsets[0, 2]  # standing flat on z = 0
    ankle_y = {7: 3 + 3 * 7 + 1, 8: 3 + 3 * 8 + 1}
    pose[1, ankle_y[7]] = 0.5  # left toes down: its ball and toes 7 cm into the floor
    pose[2, ankle_y[7]] = -0.4  # left toes up: its heel 1 cm into the floor
    pose[3, 2] += 0.04  # rolling off both balls, heels up, toes into the floor
    pose[3, [ankle_y[7], ankle_y[8]]] = 0.75
    assert lowest_foot_points(body, pose)[1:].min(axis=1).max() < -0.01
    out, info = settle_feet(body, pose, ramp=0)  # frame by frame
    assert np.abs(lowest_foot_points(body, out)).max() < 0.0021  # within the 2 mm tolerance
    np.testing.assert_array_equal(out[0], pose[0])  # a foot on the floor is left alone
    np.testing.assert_allclose(joint_positions(body, out)[:, :10], joint_positions(body, pose)[:, :10], atol=1e-12)
    assert np.all(out[3, [3 + 3 * 10 + 1, 3 + 3 * 11 + 1]] < -0.1)  # toes bent up (extension is -y)
    assert info["toes_bent"] > 0 and info["feet_turned"] > 0 and info["depth_after"] < 0.0021
    assert limit_violation(out).max() < 1e-9
    # as a sequence (the default), the toes bent in frame 3 straighten out over the frames around it
    eased, _ = settle_feet(body, pose[[0, 0, 0, 0, 3, 0, 0, 0, 0]])  # ramp: 3 frames
    toe = eased[:, 3 + 3 * 10 + 1]
    assert toe[4] < -0.1 and np.all(np.diff(toe[:5]) < 0) and np.all(np.diff(toe[4:]) > 0)
    assert toe[0] == 0.0 and toe[-1] == 0.0
    assert np.abs(lowest_foot_points(body, eased)).max() < 0.0021


# ----------------------------------------------------------------------------- AMASS


def _amass_npz(tmp_path: Path, root_orient: np.ndarray, body_pose: np.ndarray | None = None) -> Path:
    T = len(root_orient)
    poses = np.zeros((T, 72))
    poses[:, :3] = root_orient
    if body_pose is not None:
        poses[:, 3:] = body_pose.reshape(T, 69)
    trans = np.column_stack([np.zeros(T), np.zeros(T), np.full(T, 0.92)])
    path = tmp_path / "amass.npz"
    np.savez(path, poses=poses, trans=trans, betas=np.zeros(10), gender="neutral", mocap_framerate=60.0)
    return path


def test_amass_root_yaw_gives_heading(tmp_path: Path) -> None:
    # AMASS stands the Y-up SMPL body up with +90 deg about x (it then faces -y); then a yaw psi.
    yaws = np.deg2rad([0.0, 30.0, 90.0, 170.0, -120.0])
    upright = elementary_rotation("x", np.array(np.pi / 2))
    root = matrix_to_axis_angle(elementary_rotation("z", yaws) @ upright)
    motion = retarget_file(_amass_npz(tmp_path, np.repeat(root, 6, axis=0)), fps_out=60.0)
    heading = heading_angle(axis_angle_to_matrix(motion.pose[::6, 3:6]))
    expected = yaws - np.pi / 2
    np.testing.assert_allclose(np.angle(np.exp(1j * (heading - expected))), 0.0, atol=1e-9)
    # upright: our body's up axis is the world's z, the feet are on the floor
    up = axis_angle_to_matrix(motion.pose[:, 3:6])[:, :, 2]
    np.testing.assert_allclose(up, np.broadcast_to([0.0, 0.0, 1.0], up.shape), atol=1e-9)
    assert abs(np.median(lowest_foot_points(motion.body, motion.pose))) < 1e-3


def test_amass_local_rotations_are_conjugated(tmp_path: Path) -> None:
    # SMPL flexes the knee about its +x (the body's left) axis: ours about +y (left)
    T = 4
    body_pose = np.zeros((T, 23, 3))
    body_pose[:, 3] = [0.8, 0.0, 0.0]  # SMPL L_knee (joint 4 -> slot 3)
    root = np.repeat(matrix_to_axis_angle(elementary_rotation("x", np.array(np.pi / 2)))[None], T, axis=0)
    motion = retarget_file(_amass_npz(tmp_path, root, body_pose), fps_out=60.0)
    np.testing.assert_allclose(motion.pose[:, 6 + 9 : 6 + 12], np.tile([0.0, 0.8, 0.0], (T, 1)), atol=1e-9)
    j = motion.joints()[0]
    shank = j[7] - j[4]
    facing = axis_angle_to_matrix(motion.pose[0, 3:6])[:, 0]
    assert shank @ facing < -0.1  # the ankle went backwards: a real knee flexion


# ----------------------------------------------------------------------------- real CMU clips


def _clip(name: str, frames: slice | None = None) -> SkeletalMotion:
    from embodied_pose.motion.asf_amc import read_asf_amc
    from embodied_pose.motion.bvh import read_bvh

    if name.endswith(".amc"):
        sk = read_asf_amc(CMU / f"{name[:2]}.asf", CMU / name)
    else:
        sk = read_bvh(CMU / name)
        if sk.meta.get("fps_suggested"):
            sk.fps = float(sk.meta["fps_suggested"])
    return sk.subset(frames) if frames is not None else sk


@needs_cmu
@pytest.mark.parametrize(
    ("name", "frames"),
    [
        ("01_01.bvh", slice(0, 600)),
        ("02_01.bvh", None),
        ("05_06.bvh", slice(300, 885)),
        ("01_01.amc", slice(1200, 1800)),
        ("11_01.amc", None),
    ],
)
def test_clean_cmu_clips(name: str, frames: slice | None) -> None:
    sk = _clip(name, frames)
    motion = retarget(sk)
    err = retarget_error(sk, motion)
    assert err["landmark_error_mean"] < 0.03, err
    assert err["foot_floor_distance"] < 0.03, err
    assert abs(err["stance_ankle_height"]) < 0.015, err  # flat stance feet, not tiptoe
    assert motion.meta["landmark_error_mean"] == pytest.approx(err["landmark_error_mean"])
    assert 1.5 < motion.body.height < 1.8
    assert limit_violation(motion.pose).max() < 1e-6


@needs_cmu
@pytest.mark.parametrize("name", ["02_01.bvh", "07_01.bvh"])
def test_stance_feet_are_flat(name: str) -> None:
    # 02_01 (the shipped demo walk): the cgspeed skeleton stands subject 02 with its toe base 29-35
    # degrees below the ankle (ours: 13.7); matched as it is, the walk stands on tiptoe (the lower
    # ankle 11.5-14.3 cm above the floor, rest 6.65 cm). 07_01: an iClone CC_Base walk.
    sk = _clip(name)
    motion = retarget(sk)
    err = retarget_error(sk, motion)
    stance = err["stance_ankle"]
    assert stance["samples"] >= 30
    for side in ("left", "right"):
        assert abs(stance[side]) < 0.015, (name, stance)
    assert err["landmark_error_mean"] < 0.03 and err["foot_floor_distance"] < 0.03, err
    lower_ankle = motion.joints()[:, [7, 8], 2].min(axis=1)
    assert abs(np.median(lower_ankle) - motion.body.rest_joints[7, 2]) < 0.015
    if name == "02_01.bvh":
        assert min(motion.meta["toe_pitch_offset_deg"]) > 10.0
        assert retarget(sk, calibrate_toes=False).meta["stance_ankle_height"] > 0.04  # the tiptoe it fixes
        assert lower_ankle.max() < 0.10
        assert lowest_foot_points(motion.body, motion.pose).min() > -0.005  # no toe dug in at roll-off


@needs_cmu
def test_cc_base_and_mocapnet_clips() -> None:
    cc = retarget_file(CMU / "07_03.bvh")  # iClone CC_Base rig, 60 fps, prepended T-pose
    assert cc.meta["family"] == "cc_base" and cc.meta["frames_dropped"] == [0]
    net = retarget_file(CMU / "05_01.bvh")  # MocapNET 165 joints, header says 25 fps, really 120
    assert net.meta["family"] == "mocapnet" and net.meta["fps_in"] == 120.0
    assert len(net.meta["frames_dropped"]) >= 1
    for motion in (cc, net):
        assert 1.5 < motion.body.height < 2.0
        xy = motion.pose[:, :2]
        speed = np.linalg.norm(xy[-1] - xy[0]) / motion.duration
        assert 0.6 < speed < 2.0, (motion.name, speed)  # a walk
        err = retarget_error(_clip(Path(motion.meta["source"]).name), motion)
        assert err["landmark_error_mean"] < 0.03
        assert abs(err["stance_ankle_height"]) < 0.015, (motion.name, err["stance_ankle"])


@needs_cmu
@pytest.mark.parametrize("path", sorted(CMU.glob("*.bvh")) if CMU.is_dir() else [], ids=lambda p: p.stem)
def test_every_bvh_retargets(path: Path) -> None:
    sk = _clip(path.name, slice(0, 90))
    motion = retarget(sk)
    assert np.all(np.isfinite(motion.pose)) and len(motion) >= 5
    assert 1.4 < motion.meta["stature"] < 2.1
    assert motion.meta["landmark_error_mean"] < 0.05
