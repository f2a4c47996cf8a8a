"""Model-based controller: standing, tracking the shipped CMU walk, furniture, bounds, torque frame."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from embodied_pose.body import Body, forward_kinematics
from embodied_pose.body.rotations import axis_angle_to_matrix, matrix_to_axis_angle
from embodied_pose.control import (
    ControlInfo,
    Controller,
    ControllerConfig,
    ModelBasedController,
    Simulation,
    SimulationError,
)
from embodied_pose.demo import demo_clip_path
from embodied_pose.humanoid.qpos import pose_to_qpos
from embodied_pose.motion.retarget import retarget_file
from embodied_pose.scene import Box, Scene, builtin_scene, scene_sdf_without_floor

BODY = Body(1.75)
TOL = 1e-9


def rest_pose(body: Body = BODY) -> np.ndarray:
    pose = np.zeros(75)
    pose[2] = body.offsets[0, 2]
    return pose


def mean_joint_error(sim: Simulation, target: np.ndarray) -> float:
    return float(np.linalg.norm(sim.joints() - forward_kinematics(sim.body, target).joints, axis=-1).mean())


@pytest.fixture(scope="module")
def walk():
    return retarget_file(demo_clip_path())


@pytest.fixture(scope="module")
def walk_run(walk):
    """Track the CMU walk from its second frame (velocity from the first). -> per-frame records"""
    sim = Simulation(walk.body, builtin_scene("empty"), fps=walk.fps)
    ctl = ModelBasedController()
    poses = walk.pose
    sim.reset(poses[1], previous_pose=poses[0])
    records = []
    for target in poses[2:]:
        info = ctl.act(sim, target, walk.body)
        records.append((info, mean_joint_error(sim, target), sim.lowest_point(), sim.contacts()))
    return sim, ctl, records


def test_controller_protocol_and_config():
    ctl = ModelBasedController()
    assert isinstance(ctl, Controller)
    assert ctl.config == ControllerConfig()
    with pytest.raises(ValueError):
        ControllerConfig(max_force=-1.0)
    with pytest.raises(ValueError):
        ControllerConfig(joint_omega=0.0)
    with pytest.raises(ValueError):
        ControllerConfig(support_normal_z=2.0)
    sim = Simulation(BODY, builtin_scene("empty"))
    f, t = ctl.limits(sim)
    assert f == pytest.approx(ctl.config.max_force * BODY.mass * 9.81, rel=1e-6)
    assert t == pytest.approx(ctl.config.max_torque * BODY.mass * 9.81 * BODY.height, rel=1e-6)
    with pytest.raises(ValueError):
        ctl.act(sim, np.zeros(72), BODY)


def test_standing_still_for_three_seconds():
    sim = Simulation(BODY, builtin_scene("empty"))
    ctl = ModelBasedController()
    pose = rest_pose()
    sim.reset(pose)
    start = sim.joints()
    worst = np.zeros(24)
    infos: list[ControlInfo] = []
    for _ in range(90):
        infos.append(ctl.act(sim, pose, BODY))
        worst = np.maximum(worst, np.linalg.norm(sim.joints() - start, axis=-1))
    assert sim.time == pytest.approx(3.0)
    assert all(i.substeps == 15 for i in infos)
    assert worst[:16].max() < 0.01  # legs, trunk and head within 1 cm for the whole 3 s
    assert worst.max() < 0.04  # the outstretched T-pose arms sag by up to ~3 cm under gravity
    assert mean_joint_error(sim, pose) < 0.01
    assert max(i.residual_force_max for i in infos) < 0.05  # well below the 0.5 m g bound
    assert np.mean([i.residual_torque for i in infos]) < 0.1 * ctl.limits(sim)[1]
    assert all(i.supported for i in infos)
    assert sim.contacts().floor[[7, 8]].all()
    assert sim.lowest_point() > -0.005


def test_standing_at_25_fps_runs_18_substeps():
    sim = Simulation(BODY, builtin_scene("empty"), fps=25.0)
    ctl = ModelBasedController()
    pose = rest_pose()
    sim.reset(pose)
    for _ in range(25):
        info = ctl.act(sim, pose, BODY)
    assert info.substeps == 18
    assert sim.time == pytest.approx(1.0)
    assert mean_joint_error(sim, pose) < 0.01


def test_tracks_the_cmu_walk_without_losing_balance(walk, walk_run):
    sim, ctl, records = walk_run
    assert len(walk) == 86 and walk.fps == 30.0
    errors = np.array([r[1] for r in records])
    lowest = np.array([r[2] for r in records])
    force = np.array([r[0].residual_force for r in records])
    force_max = np.array([r[0].residual_force_max for r in records])
    torque_max = np.array([r[0].residual_torque_max for r in records])
    assert errors.max() < 0.15  # far from the 0.3 m balance failure, in every frame
    assert errors.mean() < 0.05
    assert lowest.min() > -0.02  # the feet do not go through the floor
    assert np.all(np.isfinite(force)) and np.all(force >= 0.0)
    bound_f, bound_t = ctl.limits(sim)
    assert force_max.max() <= ctl.config.max_force + TOL
    assert torque_max.max() <= bound_t * (1 + TOL)
    assert force.mean() < 0.1  # the legs carry the body, the residual only corrects
    # the body walked: the pelvis went where the target went
    np.testing.assert_allclose(sim.pose()[:2], walk.pose[-1, :2], atol=0.1)
    # feet alternate on the floor
    left = np.array([r[3].floor[[7, 10]].any() for r in records])
    right = np.array([r[3].floor[[8, 11]].any() for r in records])
    assert left.any() and right.any() and (left != right).any()


def test_walk_is_deterministic(walk, walk_run):
    _, _, records = walk_run
    sim = Simulation(walk.body, builtin_scene("empty"), fps=walk.fps)
    ctl = ModelBasedController()
    sim.reset(walk.pose[1], previous_pose=walk.pose[0])
    for target in walk.pose[2:12]:
        ctl.act(sim, target, walk.body)
    assert mean_joint_error(sim, walk.pose[11]) == records[9][1]


def test_target_inside_a_box_is_not_reached():
    """The target slides the body 0.6 m forward into a 2 m tall cupboard whose face is 0.3 m ahead: the
    simulated body stops at the face (contact), the residual force saturates at its bound and no further."""
    box = Box((0.5, 0.0, 1.0), (0.2, 1.0, 1.0), name="cupboard")
    scene = Scene((box,), name="cupboard")
    sim = Simulation(BODY, scene)
    ctl = ModelBasedController()
    rest = rest_pose()
    sim.reset(rest)
    touched = False
    for t in range(60):
        target = rest.copy()
        target[0] = min(t / 30.0, 1.0) * 0.6
        info = ctl.act(sim, target, BODY)
        assert info.residual_force_max <= ctl.config.max_force + TOL
        contacts = sim.contacts()
        assert contacts.scene_penetration < 0.01
        # no joint centre inside the cupboard (joints sit inside the capsules, a radius from the surface)
        assert scene_sdf_without_floor(scene, sim.joints()).min() > 0.0
        touched |= bool(contacts.scene.any())
    assert touched
    target_joints = forward_kinematics(BODY, target).joints
    assert (scene_sdf_without_floor(scene, target_joints) < 0).sum() >= 22  # all but the toes inside
    assert sim.pose()[0] < 0.3  # the pelvis stays in front of the face
    assert info.residual_force == pytest.approx(ctl.config.max_force, rel=1e-3)  # pushing, bounded


@pytest.mark.parametrize("dz", [0.3, -0.2])
def test_residual_cannot_hold_the_body_off_or_into_the_floor(dz):
    sim = Simulation(BODY, builtin_scene("empty"))
    ctl = ModelBasedController(replace(ControllerConfig(), max_force=0.3))
    rest = rest_pose()
    sim.reset(rest)
    target = rest.copy()
    target[2] += dz
    for _ in range(30):
        info = ctl.act(sim, target, BODY)
        assert info.residual_force_max <= 0.3 + TOL
        assert -0.01 < sim.lowest_point() < 0.01
    assert info.residual_force == pytest.approx(0.3, rel=1e-6)


def test_root_torque_acts_in_the_body_frame():
    """Floating without gravity, lying on its side (root rotated 90 deg about world x); the target is the
    same pose yawed 0.2 rad about the WORLD z axis. The residual torque must turn the body about world z
    (MuJoCo's free-joint angular dofs are body-frame: a torque applied in the wrong frame would turn it
    about world y, the body z axis)."""
    sim = Simulation(BODY, builtin_scene("empty"))
    sim.model.opt.gravity[:] = 0.0
    ctl = ModelBasedController()
    r0 = axis_angle_to_matrix(np.array([np.pi / 2, 0.0, 0.0]))
    start = np.zeros(75)
    start[:3] = [0.0, 0.0, 3.0]
    start[3:6] = matrix_to_axis_angle(r0)
    target = start.copy()
    target[3:6] = matrix_to_axis_angle(axis_angle_to_matrix(np.array([0.0, 0.0, 0.2])) @ r0)
    sim.reset(start)
    angles = []
    for _ in range(3):
        info = ctl.act(sim, target, BODY)
        assert not info.supported and info.residual_torque > 0.0
        turn = matrix_to_axis_angle(axis_angle_to_matrix(sim.pose()[3:6]) @ r0.T)
        np.testing.assert_allclose(turn[:2], 0.0, atol=1e-6)
        angles.append(turn[2])
    assert 0.0 < angles[0] < angles[1] < angles[2] < 0.2


def test_reset_forgets_the_previous_target():
    sim = Simulation(BODY, builtin_scene("empty"))
    sim.model.opt.gravity[:] = 0.0
    ctl = ModelBasedController()
    start = rest_pose()
    start[2] = 3.0
    moved = start.copy()
    moved[0] += 0.05
    sim.reset(start)
    ctl.act(sim, start, BODY)
    ctl.act(sim, moved, BODY)  # target velocity 1.5 m/s
    sim.reset(start)
    ctl.reset()
    info = ctl.act(sim, start, BODY)  # no previous target: starts from the simulation, nothing moves
    assert info.residual_force < 1e-6
    assert np.abs(sim.qvel).max() < 1e-6


def test_blow_up_raises_simulation_error():
    sim = Simulation(BODY, builtin_scene("empty"))
    ctl = ModelBasedController()
    sim.reset(rest_pose())
    sim.data.qvel[10] = 1e12
    with pytest.raises(SimulationError):
        ctl.act(sim, rest_pose(), BODY)


def test_a_contact_the_target_lifts_does_not_support():
    """Standing on both feet with a target that lifts the left foot 10 cm: only the right foot's contacts
    carry the weight (support_lift); with the rule off the left foot is pushed into the floor as well."""
    pose = rest_pose()
    lifted = pose.copy()
    lifted[3 + 3 * 1:6 + 3 * 1] = [0.0, -0.8, 0.0]  # left hip flexed
    lifted[3 + 3 * 4:6 + 3 * 4] = [0.0, 1.2, 0.0]  # left knee flexed: heel 18 cm, toe tip 10 cm up
    rise = forward_kinematics(BODY, lifted).joints[[7, 10], 2] - forward_kinematics(BODY, pose).joints[[7, 10], 2]
    assert rise.min() > 0.1
    left_leg, right_leg = [], []
    for lift in (0.04, 0.0):
        sim = Simulation(BODY, builtin_scene("empty"))
        sim.reset(pose)
        assert sim.contacts().floor[[7, 8]].all()
        ctl = ModelBasedController(ControllerConfig(support_lift=lift))
        setup = ctl._prepare(sim, BODY)
        assert ctl._support_jacobian(sim, setup, pose_to_qpos(lifted, sim.indices))
        jac = setup.support_jac
        left_leg.append(np.abs(jac[:, sim.indices.hinge_dof[[0, 3, 6, 9]].ravel()]).sum())  # L hip, knee, ankle, foot
        right_leg.append(np.abs(jac[:, sim.indices.hinge_dof[[1, 4, 7, 10]].ravel()]).sum())
    assert left_leg[0] == 0.0 and right_leg[0] > 0.1
    assert left_leg[1] > 0.1 and right_leg[1] > 0.1


def test_a_target_floating_as_a_whole_keeps_both_feet_supporting():
    """A target 15 cm above the floor (a real video's depth error) lifts every contact alike: the lift is
    measured from the least lifted contact, so both feet keep carrying the weight; lifting the left foot
    10-18 cm more still takes it out of the support."""
    pose = rest_pose()
    floating = pose.copy()
    floating[2] += 0.15
    lifted = floating.copy()
    lifted[3 + 3 * 1:6 + 3 * 1] = [0.0, -0.8, 0.0]  # left hip flexed
    lifted[3 + 3 * 4:6 + 3 * 4] = [0.0, 1.2, 0.0]  # left knee flexed
    sim = Simulation(BODY, builtin_scene("empty"))
    sim.reset(pose)
    ctl = ModelBasedController(ControllerConfig(support_lift=0.04))
    setup = ctl._prepare(sim, BODY)
    legs = []
    for target in (floating, lifted):
        assert ctl._support_jacobian(sim, setup, pose_to_qpos(target, sim.indices))
        jac = setup.support_jac
        legs.append([np.abs(jac[:, sim.indices.hinge_dof[leg].ravel()]).sum() for leg in ([0, 3, 6, 9], [1, 4, 7, 10])])
    assert min(legs[0]) > 0.1
    assert legs[1][0] == 0.0 and legs[1][1] > 0.1


def test_a_target_sinking_one_foot_keeps_the_other_that_it_hardly_lifts():
    """The lift is measured from the least lifted contact only when the target lifts that one: a target
    6 cm into the floor that raises the left foot 8.5 cm off its right foot leaves the left foot 2.5 cm
    above where it stands (within support_lift), so both feet keep supporting."""
    pose = rest_pose()
    standing = forward_kinematics(BODY, pose).joints[[7, 10], 2]

    def bent(angle: float) -> np.ndarray:
        p = pose.copy()
        p[2] -= 0.06
        p[3 + 3 * 1:6 + 3 * 1] = [0.0, -angle, 0.0]  # left hip flexed
        p[3 + 3 * 4:6 + 3 * 4] = [0.0, 2.0 * angle, 0.0]  # left knee flexed twice as much
        return p

    lo, hi = 0.0, 1.0
    for _ in range(40):  # the flexion that raises the left ankle and toe at least 8.5 cm above the sunk root's
        mid = 0.5 * (lo + hi)
        rise = (forward_kinematics(BODY, bent(mid)).joints[[7, 10], 2] - standing).min() + 0.06
        lo, hi = (mid, hi) if rise < 0.085 else (lo, mid)
    target = bent(hi)
    sim = Simulation(BODY, builtin_scene("empty"))
    sim.reset(pose)
    ctl = ModelBasedController(ControllerConfig(support_lift=0.04))
    setup = ctl._prepare(sim, BODY)
    assert ctl._support_jacobian(sim, setup, pose_to_qpos(target, sim.indices))
    jac = setup.support_jac
    left, right = (np.abs(jac[:, sim.indices.hinge_dof[leg].ravel()]).sum() for leg in ([0, 3, 6, 9], [1, 4, 7, 10]))
    assert left > 0.1 and right > 0.1
