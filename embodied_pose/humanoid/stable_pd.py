"""Stable proportional-derivative control (Tan, Liu & Turk 2011) on MuJoCo's own dynamics.

Plain PD, tau = -Kp (q - q^) - Kd q', is explicit in the gains: at 450 Hz it diverges once
Kd dt / I or Kp dt^2 / I of the lightest dofs (the hands, I ~ 0.01 kg m^2 with armature) passes about 2.
Stable PD evaluates the spring at the next step's position and the damper at the next step's velocity:

    tau = -Kp (q + dt q' - q^) - Kd (q' + dt q'' - q'^)
    q'' = (M + dt Kd)^-1 (-Kp (q + dt q' - q^) - Kd (q' - q'^) - C + f_passive + f_extra)

with M the joint-space inertia (armature included) and C = ``data.qfrc_bias`` (gravity, Coriolis,
centrifugal). M + dt Kd is factorised with MuJoCo's tree-sparse LDL^T (`mj_factorM` on a scratch
`MjData` whose ``M`` is the model's plus dt Kd on the diagonal), so the cost is a few microseconds for
the 75-dof humanoid; `stable_pd_torques_dense` is the same formula with a dense Cholesky, for reference.

Position errors come from `mj_differentiatePos`: hinges are plain differences, the free joint's rotation
is the quaternion difference expressed in the body frame (3 rotational dofs), matching its qvel. The root
is unactuated by default (zero gains on its 6 dofs, see `HumanoidIndices.actuated_mask`); `root_gains`
gives gains that hold it, for tests; the estimator adds its bounded residual root wrench separately
(pass it as ``qfrc_extra`` so the prediction of q'' accounts for it).

The data must hold the position and velocity stages of the current state (`mj_step1` or `mj_forward`
called after the state was last changed); `pd_step` shows the loop: step1, torques, qfrc_applied, step2.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import mujoco
import numpy as np
import scipy.linalg

from embodied_pose.body.skeleton import JOINT_NAMES, NUM_JOINTS, POSE_DIM, Body, ancestor_mask
from embodied_pose.humanoid.mjcf import HumanoidIndices
from embodied_pose.humanoid.qpos import pose_to_qpos


@dataclass(eq=False)
class StablePDWorkspace:
    """Scratch memory of `stable_pd_torques` for one model: an `MjData` for the factorisation, the
    addresses of the diagonal of the CSR inertia matrix ``data.M`` (nv,), and (nv,) / (1, nv) buffers."""

    scratch: mujoco.MjData
    diag: np.ndarray
    err: np.ndarray
    rhs: np.ndarray
    qacc: np.ndarray


def make_workspace(model: mujoco.MjModel) -> StablePDWorkspace:
    """Allocate the scratch memory for `model` (~1 ms; reuse it for every call)."""
    nv = model.nv
    return StablePDWorkspace(
        scratch=mujoco.MjData(model),
        diag=np.asarray(model.M_rowadr + model.M_rownnz - 1, dtype=np.intp),
        err=np.zeros(nv),
        rhs=np.zeros((1, nv)),
        qacc=np.zeros((1, nv)),
    )


_WORKSPACES: weakref.WeakKeyDictionary[mujoco.MjModel, StablePDWorkspace] = weakref.WeakKeyDictionary()


def _workspace(model: mujoco.MjModel, workspace: StablePDWorkspace | None) -> StablePDWorkspace:
    if workspace is not None:
        return workspace
    ws = _WORKSPACES.get(model)
    if ws is None:
        ws = _WORKSPACES[model] = make_workspace(model)
    return ws


def _pd_terms(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    target_qpos: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
    dt: float,
    target_qvel: np.ndarray | None,
    err: np.ndarray,
) -> np.ndarray:
    """f = -Kp (q + dt q' - q^) - Kd (q' - q'^). -> (nv,)"""
    mujoco.mj_differentiatePos(model, err, 1.0, data.qpos, target_qpos)  # err = q^ (-) q
    qvel = data.qvel
    f = kp * (err - dt * qvel)
    if target_qvel is None:
        f -= kd * qvel
    else:
        f -= kd * (qvel - target_qvel)
    return f


def stable_pd_torques(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    target_qpos: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
    dt: float | None = None,
    *,
    target_qvel: np.ndarray | None = None,
    qfrc_extra: np.ndarray | None = None,
    implicit_spring: bool = False,
    workspace: StablePDWorkspace | None = None,
) -> np.ndarray:
    """Stable PD generalized forces towards a target configuration.

    target_qpos: (nq,); kp, kd: (nv,) gains per dof (zero on unactuated dofs); dt: the physics step
    (default ``model.opt.timestep``); target_qvel: (nv,) target velocity (default zero); qfrc_extra:
    (nv,) other generalized forces that act during the step (e.g. a residual root wrench), used only in
    the acceleration prediction; implicit_spring: evaluate the spring at q + dt (q' + dt q''), the position
    MuJoCo's semi-implicit Euler step actually reaches (adds dt^2 Kp to M + dt Kd): Tan et al.'s form
    (False) diverges once omega dt of the stiffest coupled mode is large (e.g. gains of omega = 1000 rad/s
    in `default_gains`), this form does not; workspace: from `make_workspace` (default: one cached per
    model). data must have the position and velocity stages computed. -> tau (nv,), zero where kp = kd = 0.
    """
    ws = _workspace(model, workspace)
    dt = model.opt.timestep if dt is None else dt
    f = _pd_terms(model, data, target_qpos, kp, kd, dt, target_qvel, ws.err)
    dtkd = dt * kd
    if implicit_spring:
        dtkd += (dt * dt) * kp
    s = ws.scratch
    s.M[:] = data.M
    s.M[ws.diag] += dtkd
    mujoco.mj_factorM(model, s)
    rhs = ws.rhs[0]
    np.subtract(f, data.qfrc_bias, out=rhs)
    rhs += data.qfrc_passive
    if qfrc_extra is not None:
        rhs += qfrc_extra
    mujoco.mj_solveM(model, s, ws.qacc, ws.rhs)
    f -= dtkd * ws.qacc[0]
    return f


def stable_pd_torques_dense(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    target_qpos: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
    dt: float | None = None,
    *,
    target_qvel: np.ndarray | None = None,
    qfrc_extra: np.ndarray | None = None,
) -> np.ndarray:
    """`stable_pd_torques` with the dense M from `mj_fullM` and scipy's Cholesky (reference; slower).
    Same arguments and result (nv,)."""
    dt = model.opt.timestep if dt is None else dt
    f = _pd_terms(model, data, target_qpos, kp, kd, dt, target_qvel, np.zeros(model.nv))
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    M[np.diag_indices(model.nv)] += dt * kd
    rhs = f - data.qfrc_bias + data.qfrc_passive
    if qfrc_extra is not None:
        rhs = rhs + qfrc_extra
    qacc = scipy.linalg.cho_solve(scipy.linalg.cho_factor(M, lower=True, check_finite=False), rhs)
    return f - dt * kd * qacc


def pd_torques(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    target_qpos: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
    *,
    target_qvel: np.ndarray | None = None,
) -> np.ndarray:
    """Plain (explicit) PD, tau = -Kp (q - q^) - Kd (q' - q'^), for comparison. -> (nv,)"""
    return _pd_terms(model, data, target_qpos, kp, kd, 0.0, target_qvel, np.zeros(model.nv))


def pd_step(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    target_qpos: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
    *,
    nsteps: int = 1,
    target_qvel: np.ndarray | None = None,
    qfrc_extra: np.ndarray | None = None,
    stable: bool = True,
    implicit_spring: bool = False,
    workspace: StablePDWorkspace | None = None,
) -> None:
    """Advance `nsteps` physics steps under PD control towards a fixed target: each step runs
    `mj_step1`, computes the torques (stable PD, or plain PD with ``stable=False``), writes
    ``data.qfrc_applied = tau + qfrc_extra`` (overwriting it) and runs `mj_step2`.
    target_qpos: (nq,); kp, kd, target_qvel, qfrc_extra: (nv,)."""
    for _ in range(nsteps):
        mujoco.mj_step1(model, data)
        if stable:
            tau = stable_pd_torques(model, data, target_qpos, kp, kd, target_qvel=target_qvel,
                                    qfrc_extra=qfrc_extra, implicit_spring=implicit_spring, workspace=workspace)
        else:
            tau = pd_torques(model, data, target_qpos, kp, kd, target_qvel=target_qvel)
        if qfrc_extra is not None:
            tau += qfrc_extra
        data.qfrc_applied[:] = tau
        mujoco.mj_step2(model, data)


# ------------------------------------------------------------------ gains
#: stance lever of the leg joints, in foot lengths (see `default_gains`)
_STANCE_LEVER = {"hip": 1.0, "knee": 1.0, "ankle": 1.0, "foot": 0.25}


def _rest_inertia_diagonal(model: mujoco.MjModel, indices: HumanoidIndices) -> np.ndarray:
    """Diagonal of the joint-space inertia at the rest pose (armature included). -> (nv,)"""
    data = mujoco.MjData(model)
    data.qpos[:] = pose_to_qpos(np.zeros(POSE_DIM), indices)
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    return np.diag(M).copy()


def default_gains(
    model: mujoco.MjModel,
    indices: HumanoidIndices,
    body: Body,
    *,
    omega: float = 40.0,
    zeta: float = 1.0,
    max_sag: float = 0.05,
    stance: bool = True,
    knee_omega: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """PD gains for the 69 hinges; zero on the root and on every other dof of the model.

    Each hinge (joint j, axis a) gets the stiffest of three rules:
    - bandwidth: kp = omega^2 I, with I the rest-pose inertia the hinge drives (diagonal of MuJoCo's
      joint-space inertia: the distal subtree about the axis, plus armature); omega (rad/s) is the
      natural frequency of the joint taken alone;
    - gravity load: kp = m_sub g |r| / max_sag, with m_sub the body's subtree mass below the joint and
      r the offset of the subtree's centre of mass from the joint at rest (from `body`'s segment masses
      and CoMs), so holding the subtree out horizontally sags by at most max_sag (rad). It applies to all
      three hinges of the joint: an axis that only twists the segment at rest becomes a swing axis once
      the other hinges turn (the forearm's twist hinge with the elbow flexed 90 deg);
    - stance (leg joints, when `stance`): in stance a hip, knee or ankle carries the mass above it,
      (body mass - m_sub), with a lever of up to a foot length (ankle to ball): kp = (M - m_sub) g l / max_sag,
      a quarter of that lever for the toes;
    and kd = 2 zeta sqrt(kp I) (zeta = 1: critical damping of the single joint). knee_omega (rad/s, default
    omega): the bandwidth rule's natural frequency for the two knees.
    For a 1.75 m / 69 kg body: hip and spine flexion ~4-8e3, knees and ankles ~1.5e3, shoulders ~8e2,
    elbows ~1.5e2, hands ~17 N m/rad.
    -> kp (nv,), kd (nv,)
    """
    inertia = _rest_inertia_diagonal(model, indices)
    masses = body.segment_masses
    com_world = body.rest_joints + body.segment_coms
    below = ancestor_mask()  # [d, i]: i is d or an ancestor of d, i.e. d is in the subtree of i
    kp = np.zeros(model.nv)
    kd = np.zeros(model.nv)
    g = float(np.linalg.norm(model.opt.gravity)) or 9.81
    foot_length = float(np.linalg.norm(body.offsets[JOINT_NAMES.index("L_foot")]))
    for j in range(1, NUM_JOINTS):
        sub = below[:, j]
        m_sub = masses[sub].sum()
        r = (masses[sub, None] * com_world[sub]).sum(axis=0) / m_sub - body.rest_joints[j]
        load = m_sub * g * float(np.linalg.norm(r)) / max_sag
        kind = JOINT_NAMES[j].removeprefix("L_").removeprefix("R_")
        lever = _STANCE_LEVER.get(kind, 0.0) * foot_length if stance else 0.0
        load = max(load, (body.mass - m_sub) * g * lever / max_sag)
        w = knee_omega if knee_omega is not None and kind == "knee" else omega
        for k in range(3):
            dof = indices.hinge_dof[j - 1, k]
            kp[dof] = max(w**2 * inertia[dof], load)
            kd[dof] = 2.0 * zeta * np.sqrt(kp[dof] * inertia[dof])
    return kp, kd


def root_gains(
    model: mujoco.MjModel,
    indices: HumanoidIndices,
    *,
    omega: float = 20.0,
    zeta: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Gains on the 6 root dofs only (zero elsewhere) that hold the pelvis like a spring of natural
    frequency omega: kp = omega^2 I, kd = 2 zeta omega I, with I the rest-pose inertia diagonal (the total
    mass for the 3 translations, the whole-body rotational inertia about the pelvis for the rotations).
    Not a physical actuator: for tests, debugging and as a stand-in for a residual root wrench.
    -> kp (nv,), kd (nv,)"""
    kp = np.zeros(model.nv)
    kd = np.zeros(model.nv)
    if indices.has_root:
        inertia = _rest_inertia_diagonal(model, indices)
        dofs = indices.root_dofs
        kp[dofs] = omega**2 * inertia[dofs]
        kd[dofs] = 2.0 * zeta * omega * inertia[dofs]
    return kp, kd
