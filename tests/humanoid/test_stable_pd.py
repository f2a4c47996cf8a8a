"""Stable PD: the formula, purity, stability where plain PD fails, tracking, standing on a floor."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from embodied_pose.body import Body, forward_kinematics
from embodied_pose.humanoid import (
    default_gains,
    make_humanoid,
    make_workspace,
    pd_step,
    pd_torques,
    pose_to_qpos,
    qpos_to_pose,
    root_gains,
    stable_pd_torques,
    stable_pd_torques_dense,
)

SECONDS = 450  # steps per second


@pytest.fixture(scope="module")
def free():
    return make_humanoid(Body(1.75))


@pytest.fixture(scope="module")
def welded():
    return make_humanoid(Body(1.75), free_root=False)


def _random_state(hum, seed: int) -> mujoco.MjData:
    rng = np.random.default_rng(seed)
    d = mujoco.MjData(hum.model)
    pose = rng.normal(size=75) * 0.4
    pose[:3] = hum.body.offsets[0] + rng.normal(size=3) * 0.1
    d.qpos[:] = pose_to_qpos(pose, hum.indices)
    d.qvel[:] = rng.normal(size=hum.model.nv)
    mujoco.mj_forward(hum.model, d)
    return d


def test_matches_the_formula(free):
    """Sparse MuJoCo factorisation == dense Cholesky of M + dt Kd == the closed form, root included."""
    m, idx = free.model, free.indices
    kp, kd = default_gains(m, idx, free.body)
    kr, dr = root_gains(m, idx)
    kp, kd = kp + kr, kd + dr
    d = _random_state(free, 0)
    rng = np.random.default_rng(1)
    target = pose_to_qpos(rng.normal(size=75) * 0.3 + np.r_[free.body.offsets[0], np.zeros(72)], idx)
    dt = m.opt.timestep
    extra = rng.normal(size=m.nv) * 10
    vel = rng.normal(size=m.nv)
    for kwargs in ({}, {"qfrc_extra": extra, "target_qvel": vel}):
        tau = stable_pd_torques(m, d, target, kp, kd, **kwargs)
        np.testing.assert_allclose(tau, stable_pd_torques_dense(m, d, target, kp, kd, **kwargs), rtol=1e-9, atol=1e-7)
    # closed form with an explicit position error (hinges: differences; root: body-frame quaternion log)
    err = np.zeros(m.nv)
    mujoco.mj_differentiatePos(m, err, 1.0, target, d.qpos)  # q (-) q^
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    np.testing.assert_allclose(err[idx.hinge_dofs], (d.qpos - target)[idx.hinge_qpos.reshape(-1)], atol=1e-12)
    p = -kp * (err + dt * d.qvel) - kd * d.qvel
    qacc = np.linalg.solve(M + dt * np.diag(kd), p - d.qfrc_bias + d.qfrc_passive)
    np.testing.assert_allclose(stable_pd_torques(m, d, target, kp, kd), p - dt * kd * qacc, rtol=1e-8, atol=1e-6)
    # implicit-spring variant: M + dt Kd + dt^2 Kp
    qacc2 = np.linalg.solve(M + np.diag(dt * kd + dt * dt * kp), p - d.qfrc_bias + d.qfrc_passive)
    np.testing.assert_allclose(stable_pd_torques(m, d, target, kp, kd, implicit_spring=True),
                               p - (dt * kd + dt * dt * kp) * qacc2, rtol=1e-8, atol=1e-6)


def test_pure_and_unactuated_root(free):
    m, idx = free.model, free.indices
    kp, kd = default_gains(m, idx, free.body)
    d = _random_state(free, 2)
    before = {k: np.array(getattr(d, k)) for k in ("M", "qLD", "qpos", "qvel", "qfrc_applied", "qacc")}
    ws = make_workspace(m)
    tau = stable_pd_torques(m, d, m.qpos0, kp, kd, workspace=ws)
    for k, v in before.items():
        np.testing.assert_array_equal(getattr(d, k), v, err_msg=k)
    np.testing.assert_array_equal(tau[idx.root_dofs], 0.0)  # zero gains: the root stays unactuated
    assert np.all(tau[idx.hinge_dofs] != 0.0)
    np.testing.assert_array_equal(tau, stable_pd_torques(m, d, m.qpos0, kp, kd))  # cached workspace
    mask = idx.actuated_mask()
    assert mask.sum() == 69 and not mask[idx.root_dofs].any()


def test_default_gains(free):
    m, idx = free.model, free.indices
    kp, kd = default_gains(m, idx, free.body)
    assert np.all(kp[idx.root_dofs] == 0) and np.all(kd[idx.root_dofs] == 0)
    assert np.all(kp[idx.hinge_dofs] > 0) and np.all(kd[idx.hinge_dofs] > 0)
    hinge = kp[idx.hinge_dof]  # (23, 3) in SMPL joint order
    distal, _ = default_gains(m, idx, free.body, stance=False)
    distal = distal[idx.hinge_dof]
    assert distal[0, 1] > distal[3, 1] > distal[6, 1]  # hip > knee > ankle flexion, swing leg
    stance_load = free.body.mass * 9.81 * np.linalg.norm(free.body.offsets[10]) / 0.05
    assert hinge[6, 1] > 0.9 * stance_load > 10 * distal[6, 1]  # the ankle carries the body in stance
    assert hinge[15, 0] > hinge[17, 0] > hinge[19, 0] > hinge[21, 0]  # shoulder > elbow > wrist > hand
    heavy = make_humanoid(Body(1.75, 110.0))
    kp_heavy, _ = default_gains(heavy.model, heavy.indices, heavy.body)
    assert np.all(kp_heavy[idx.hinge_dofs] >= kp[idx.hinge_dofs] * 0.999)
    kr, dr = root_gains(m, idx)
    assert np.count_nonzero(kr) == 6 and np.count_nonzero(dr) == 6
    assert kr[0] == pytest.approx(20.0**2 * free.body.mass, rel=1e-6)


def test_knee_omega_stiffens_the_knees_only(free):
    """knee_omega sets the bandwidth rule's frequency of the two knees (kp = omega^2 I where that rule wins,
    the knee flexion); every other hinge keeps its gains."""
    m, idx = free.model, free.indices
    kp, kd = default_gains(m, idx, free.body, max_sag=0.3)
    stiff, stiff_d = default_gains(m, idx, free.body, max_sag=0.3, knee_omega=80.0)
    knees = idx.hinge_dof[[3, 4]].ravel()  # SMPL joints 4, 5 (L_knee, R_knee) are hinge rows 3, 4
    others = np.setdiff1d(idx.hinge_dofs, knees)
    np.testing.assert_array_equal(stiff[others], kp[others])
    np.testing.assert_array_equal(stiff_d[others], kd[others])
    flexion = idx.hinge_dof[[3, 4], 1]
    np.testing.assert_allclose(stiff[flexion], 4.0 * kp[flexion], rtol=1e-9)  # (80 / 40)^2, bandwidth-bound
    assert np.all(stiff[knees] >= kp[knees])


def _hold(hum, target, kp, kd, seconds: float, *, stable: bool, **kwargs) -> float:
    """Largest |q - target| over the run (inf once non-finite or beyond 10 rad)."""
    m = hum.model
    d = mujoco.MjData(m)
    d.qpos[:] = target
    worst = 0.0
    for _ in range(int(seconds * SECONDS)):
        pd_step(m, d, target, kp, kd, stable=stable, **kwargs)
        err = float(np.abs(d.qpos - target).max())
        if not np.isfinite(err) or err > 10.0:
            return float("inf")
        worst = max(worst, err)
    return worst


def test_stable_pd_holds_where_plain_pd_blows_up(welded):
    m, idx, body = welded.model, welded.indices, welded.body
    target = m.qpos0.copy()  # rest pose, arms out horizontally against gravity
    kp, kd = default_gains(m, idx, body)
    assert _hold(welded, target, kp, kd, 5.0, stable=True) < 0.05
    kp_hi, kd_hi = default_gains(m, idx, body, omega=300.0)
    assert _hold(welded, target, kp_hi, kd_hi, 5.0, stable=True) < 0.005
    # plain PD with the same gains diverges within a fraction of a second (a few steps in practice)
    assert _hold(welded, target, kp_hi, kd_hi, 0.5, stable=False) == float("inf")
    assert _hold(welded, target, kp, kd, 0.5, stable=False) == float("inf")
    # a random moderate pose inside the joint ranges is held too
    rng = np.random.default_rng(3)
    target = m.qpos0.copy()
    for jid in range(m.njnt):
        lo, hi = m.jnt_range[jid]
        target[m.jnt_qposadr[jid]] = rng.uniform(0.4 * lo, 0.4 * hi)
    assert _hold(welded, target, kp, kd, 5.0, stable=True) < 0.05
    # extreme gains: Tan et al.'s form needs the implicit spring under MuJoCo's semi-implicit Euler
    kp_x, kd_x = default_gains(m, idx, body, omega=3000.0)
    assert _hold(welded, target, kp_x, kd_x, 1.0, stable=True, implicit_spring=True) < 1e-3


def test_tracks_a_step_target(welded):
    m, idx, body = welded.model, welded.indices, welded.body
    kp, kd = default_gains(m, idx, body)
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    goal = {"L_knee_y": 60, "R_knee_y": 30, "L_hip_y": -45, "L_elbow_z": -90, "R_shoulder_x": 60,
            "spine2_y": 20, "neck_z": 30, "R_wrist_x": 30}
    target = m.qpos0.copy()
    for name, deg in goal.items():
        target[m.jnt_qposadr[m.joint(name).id]] = np.deg2rad(deg)
    pd_step(m, d, target, kp, kd, nsteps=int(0.2 * SECONDS))
    assert np.abs(d.qpos - target).max() > 0.02  # still on its way
    pd_step(m, d, target, kp, kd, nsteps=int(1.3 * SECONDS))
    assert np.abs(d.qpos - target).max() < 0.05
    assert np.abs(d.qvel).max() < 0.05
    kin = forward_kinematics(body, qpos_to_pose(d.qpos, idx))
    assert np.isfinite(kin.joints).all()


def test_standing_on_a_floor(free):
    """Hinge PD plus a stable PD hold on the root's rotation and horizontal position (its height is free,
    the legs carry the weight) keeps the humanoid upright for 2 s, feet on the floor."""
    hum = make_humanoid(free.body, floor=True)
    m, idx = hum.model, hum.indices
    kp, kd = default_gains(m, idx, hum.body)
    kr, dr = root_gains(m, idx)
    kr[idx.root_dof + 2] = dr[idx.root_dof + 2] = 0.0  # vertical root translation unheld
    kp, kd = kp + kr, kd + dr
    target = m.qpos0.copy()
    d = mujoco.MjData(m)
    d.qpos[:] = target
    deepest = 0.0
    ws = make_workspace(m)
    for _ in range(2 * SECONDS):
        pd_step(m, d, target, kp, kd, workspace=ws)
        if d.ncon:
            deepest = min(deepest, min(c.dist for c in d.contact[: d.ncon]))
    kin = forward_kinematics(hum.body, qpos_to_pose(d.qpos, idx))
    assert kin.rotations[0][2, 2] > np.cos(np.deg2rad(5.0))  # pelvis upright
    assert abs(d.qpos[2] - target[2]) < 0.02  # pelvis height held by the legs
    assert kin.joints[15, 2] > 0.85 * hum.body.rest_joints[15, 2]  # head up
    assert deepest > -0.005  # feet do not sink
    assert np.abs(d.qpos[7:] - target[7:]).max() < 0.05
    assert d.ncon >= 2 and all(m.geom_bodyid[c.geom1] == 0 or m.geom_bodyid[c.geom2] == 0 for c in d.contact[: d.ncon])
    # the root forces used are small next to body weight: the legs do the standing
    root_force = np.abs(d.qfrc_applied[idx.root_dofs[:3]]).max()
    assert root_force < 0.05 * hum.body.mass * 9.81


def test_uncontrolled_fall_stays_finite():
    hum = make_humanoid(Body(1.7, 60.0), floor=True)
    m = hum.model
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    d.qvel[3:6] = [0.5, 0.8, 0.0]
    mujoco.mj_step(m, d, nstep=2 * SECONDS)
    assert np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()
    assert 0.0 < d.qpos[2] < 0.5  # on the floor, not through it
    assert d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number == 0


def test_plain_pd_torques(free):
    m, idx = free.model, free.indices
    kp, kd = default_gains(m, idx, free.body)
    d = _random_state(free, 4)
    err = np.zeros(m.nv)
    mujoco.mj_differentiatePos(m, err, 1.0, m.qpos0, d.qpos)
    np.testing.assert_allclose(pd_torques(m, d, m.qpos0, kp, kd), -kp * err - kd * d.qvel, atol=1e-9)
