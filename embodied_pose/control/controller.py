"""Controllers: advance a `Simulation` by one video frame towards a target pose.

Interface (`Controller`): ``act(sim, target, body) -> ControlInfo`` runs all physics substeps of one
frame; ``reset()`` forgets the controller's memory of earlier frames (call it whenever the simulation
is reset to a pose that does not continue the previous frame, e.g. after a balance failure). The learned
controller (PPO, later) implements the same two methods.

`ModelBasedController`, per substep, all generalized forces summed into ``qfrc_applied``:

1. **Joints**: stable PD (Tan, Liu & Turk 2011; `humanoid.stable_pd_torques`) on every hinge towards the
   target pose's hinge angles, with the target hinge velocity the finite difference of the previous and
   the current target over one frame. Within the frame the target moves along that velocity, from the
   previous target (substep 0 aims 1/substeps of the way) to the target itself at the last substep
   (``interpolate_target``): a target held at the end-of-frame pose for the whole frame makes the stiff
   stance leg push the pelvis half a frame ahead of the motion (~2 cm at walking speed). Gains:
   `humanoid.default_gains` (each hinge stiff enough for its inertia, the gravity load of its subtree and,
   for the legs, the weight above it in stance: they scale with the body's mass and size).
2. **Gravity compensation** (``gravity_compensation``): ``qfrc_bias`` on the hinges, the torque that holds
   each hinge's distal subtree against gravity (and Coriolis forces), so the PD needs no error to carry
   an arm or a swing leg.
3. **Support** (``support_forces``): the supporting contacts (feet on the floor, the seat under a sitting
   body: humanoid-environment contacts with an upward normal, at the start of the frame, on a point the
   target does not lift off, ``support_lift``) carry the body weight m g plus a stiff PD force towards the
   target root position (``support_omega``), limited to a friction cone (``support_friction``), delivered
   by hinge torques tau = -J^T S (Jacobian transpose of the contact points, virtual model control): the
   legs push the ground, the ground pushes the body.
   With (2) this is the exact static equilibrium tau = g(q) - J^T f of a body standing on its contacts.
   These are physical forces, not residual: without them the stance leg sags under the body's weight (a PD
   hinge needs an error to make torque) and the residual would hold the body up (~0.2 m g on the CMU walk).
4. **Residual wrench** (residual force control, Yuan & Kitani 2020) on the free joint: a soft PD pulling
   the pelvis towards the target root position and orientation (``root_omega``, ``root_rot_omega``), less
   what the support cone delivers of it (so all of it in flight, a horizontal push beyond the cone, the
   whole torque), clipped in magnitude to ``max_force * m g`` and ``max_torque * m g h`` (h the body
   height). The only non-physical force; its size is reported in `ControlInfo`. The force is a
   world-frame force at the pelvis joint (the free joint's linear dofs); the torque acts on the free
   joint's rotational dofs, which MuJoCo expresses in the pelvis **body frame**: the orientation error is
   ``mj_differentiatePos``'s body-frame rotation vector and the target angular velocity is rotated into
   the current body frame. PD gains from `humanoid.root_gains` (kp = omega^2 I, kd = 2 zeta omega I, with
   I the total mass for forces, the whole-body rotational inertia about the pelvis for the torque).

(2)-(4) are passed to stable PD as ``qfrc_extra``, so its acceleration prediction includes them. On the
first frame after `reset` (no previous target) the simulation's own configuration stands in for the
previous target. The target qpos (one `pose_to_qpos`), the target velocity, the substep targets, the
support Jacobian and every gain are computed once per frame; the substep loop only does a handful of
3-vector operations, one (3, nv) product, stable PD and the MuJoCo step (bench/bench_controller.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import mujoco
import numpy as np
import scipy.optimize

from embodied_pose.body.kinematics import check_pose
from embodied_pose.body.skeleton import POSE_DIM, Body
from embodied_pose.control.simulation import Simulation
from embodied_pose.humanoid.qpos import pose_to_qpos
from embodied_pose.humanoid.stable_pd import (
    StablePDWorkspace,
    default_gains,
    make_workspace,
    root_gains,
    stable_pd_torques,
)


@dataclass(frozen=True)
class ControlInfo:
    """What one frame of control cost.

    residual_force: magnitude of the root residual force as a fraction of the body weight m g, mean over
    the substeps; residual_force_max: its maximum over the substeps; residual_torque /
    residual_torque_max: magnitude of the root residual torque (N m), mean / max over the substeps;
    joint_torque_rms: RMS of the 69 hinge torques (PD + support) over the substeps (N m); substeps:
    physics steps run; supported: whether the body had a supporting contact at the start of the frame.
    """

    residual_force: float
    residual_force_max: float
    residual_torque: float
    residual_torque_max: float
    joint_torque_rms: float
    substeps: int
    supported: bool = False


@dataclass(frozen=True, eq=False)
class ControlCorrection:
    """A learned controller's correction of `ModelBasedController` for one frame (zero: no change).

    hinge_offset: (23, 3) rad added to every substep's hinge targets (axis order, as
    `HumanoidIndices.hinge_qpos`), not to the target velocity, or None; force: (3,) N (world) and torque: (3,)
    N m (pelvis body frame) added to the residual wrench before its bounds clip it; gain_scale: (23,) factors on
    the PD gains (kp and kd) of each joint's three hinges, or None.
    """

    hinge_offset: np.ndarray | None
    force: np.ndarray
    torque: np.ndarray
    gain_scale: np.ndarray | None = None


@runtime_checkable
class Controller(Protocol):
    """Advances a simulation by one video frame towards a target pose."""

    def act(self, sim: Simulation, target: np.ndarray, body: Body) -> ControlInfo:
        """Run ``sim.substeps`` physics steps towards target (75,) for `body` (the body `sim` was built
        for). Raises `SimulationError` if the state blows up."""
        ...

    def reset(self) -> None:
        """Forget earlier frames (after the simulation was reset)."""
        ...


@dataclass(frozen=True)
class ControllerConfig:
    """Every hyper-parameter of `ModelBasedController` (see its module docstring for the terms).

    Joints (`humanoid.default_gains`): joint_omega (rad/s), knee_omega (rad/s, the knees' bandwidth),
    joint_zeta, joint_max_sag (rad), stance_gains; joint_gain_scale multiplies the resulting kp and kd.
    implicit_spring: `stable_pd_torques`' variant that evaluates the spring where the semi-implicit step
    lands; unconditionally stable, but it softens stiff joints by about 1 / (1 + (omega dt)^2), which for the
    stance gains (omega dt ~ 2 on the light distal dofs) loses the walk: off, Tan et al.'s form is stable
    with these gains.
    knee_omega 55 (40, as the other hinges, before): with the estimator's targets the simulated knees stood
    3-4 deg more flexed than the target's (late swing: the knee extends fast; stance: it sags under the
    body), and the swing foot landed 6 cm short of the target's (pelvis 5 mm off), so the stance ankle stood
    79 mm from the target's. Accuracy bench's seeds 3-5 (bench/RESULTS.md), knee_omega 40 / 55 / 70 / 90:
    MPJPE 80.6 / 78.9 / 79.1 / 79.2 mm, SR 0.98 each; the hips and ankles stiffer as well lost balance more
    often on subject 03's stones (SR 0.94).
    target_velocity: track the finite-difference target velocity (False: damp towards zero velocity).
    interpolate_target: move the target along the target velocity within the frame (False: every substep
    aims at the end-of-frame target). gravity_compensation: add ``qfrc_bias`` on the hinges.

    Residual root PD (`humanoid.root_gains`): root_omega / root_zeta for the position (kp = omega^2 m),
    root_rot_omega / root_rot_zeta for the orientation (kp = omega^2 I).

    Support: support_forces (deliver weight + PD force through the supporting contacts); support_omega /
    support_zeta: the stiffer position PD whose force the contacts deliver; support_normal_z: a contact
    supports when its normal's z component is at least this (0.7: surfaces tilted up to 45 deg);
    support_friction: friction cone of the delivered force, below the contacts' friction 1.0 so the feet
    do not slip; support_max_force: cap of the delivered vertical force (in m g); support_cop_tolerance:
    metres of centre-of-pressure error worth a unit change of a contact's share (see `_support_shares`);
    support_lift (m, 0: off): a contact point that the target places more than this above where it is (the
    target lifts that foot off), measured from the least lifted contact when the target lifts that one too,
    does not support. Without it the toe of a push-off that the target lifts keeps carrying the body (its
    share pushes it into the floor) and sticks: tracking the shipped CMU walk, the left toe stayed down for
    20 frames (mean joint error 0.3 m). From the least lifted contact: a target floating as a whole (a real
    video's depth error) keeps its support; on the Sports2D video the target floated 15-20 cm, every contact
    lost its support and balance was lost in 4 frames (1 with the reference alone, 0 with knee_omega 55; the
    accuracy bench's SR 0.963 -> 0.98). A target that sinks a contact does not move the reference below
    the contacts (a foot it hardly lifts keeps supporting). The least lifted contact always supports, even
    alone. 4 cm: the MPG's stance ankles stand up to 5 cm high (`FootLockConfig.still_height`); 2 cm
    withdrew their support and lost balance (SR 0.89 on the accuracy bench's seeds 3-5, bench/RESULTS.md),
    6 cm let the toe stick again.

    Residual bounds: max_force as a fraction of the body weight m g, max_torque as a fraction of m g h
    (body weight times height; 0.6 m g h is ~700 N m for 1.75 m / 69 kg).

    Why these defaults: tuned on 20 CMU walks of ../shared/data/mocap/cmu (02_01, 02_02, 02_04, 02_06,
    05_01, 06_01, 06_02, 01_01, 07_01-12: 3032 frames), counting balance failures (mean joint distance
    > 0.3 m, then reset to the target). With the defaults: 0 failures, mean joint error 2.5 cm, residual
    force 0.05 m g and torque 155 N m on average. Changing one value at a time:
    - joint_max_sag 0.2 (0.05: 2 failures, 3.3 cm): gravity compensation and support carry the loads, and
      softer hinges let a swing foot that scuffs the floor give way instead of sticking; stance_gains off:
      7 failures. With the estimator's targets (the accuracy bench, bench/RESULTS.md) 0.3 is the default:
      a simulated foot that meets a stone's edge gives way instead of tipping the body (SR 0.926 with 0.1
      and 0.2, 0.963 / 0.981 / 0.963 with 0.25 / 0.3 / 0.4; MPJPE 83.2, 82.7, 82.6, 83.3, 83.8 mm);
    - residual PD soft (root_omega 10 rad/s, a 0.1 s time constant: it corrects drift, the legs do the
      walking), orientation 20 rad/s (10: 4.3 cm); support PD stiff, 60 rad/s (40: 2.8 cm), it is physical;
      without support forces 36 failures and a residual of 0.36 m g;
    - interpolate_target off: residual torque 207 N m, 3.3 cm; gravity_compensation: standing in the
      T-pose, mean joint error 1 mm instead of 6 mm (the outstretched arms);
    - max_force = 0.5 m g: the walks need ~0.05 m g on average (the shipped one ~0); a floating or sunk
      target saturates it, and half the weight can neither hold the body up off the floor nor push it
      through furniture;
    - max_torque = 0.3 m g h (0.2: 2 failures, 0.1: 29): the humanoid's foot capsules lie on one line
      along each foot, so a foot resists no roll and little pitch, and balance in single support leans on
      the residual torque. The default is 0.6 m g h: with the estimator's noisy targets (not the true
      walk) 0.3 let the body tip over slowly (pelvis 20-30 deg off the target's) and lose balance about
      twice as often on the accuracy bench (bench/RESULTS.md).
    """

    joint_omega: float = 40.0
    knee_omega: float = 55.0
    joint_zeta: float = 1.0
    joint_max_sag: float = 0.3
    stance_gains: bool = True
    joint_gain_scale: float = 1.0
    implicit_spring: bool = False
    target_velocity: bool = True
    interpolate_target: bool = True
    root_omega: float = 10.0
    root_zeta: float = 1.0
    root_rot_omega: float = 20.0
    root_rot_zeta: float = 1.0
    gravity_compensation: bool = True
    support_forces: bool = True
    support_omega: float = 60.0
    support_zeta: float = 1.0
    support_normal_z: float = 0.7
    support_friction: float = 0.5
    support_max_force: float = 3.0
    support_cop_tolerance: float = 0.01
    support_lift: float = 0.04
    max_force: float = 0.5
    max_torque: float = 0.6

    def __post_init__(self) -> None:
        for name in ("joint_omega", "knee_omega", "joint_zeta", "joint_max_sag", "joint_gain_scale"):
            if not getattr(self, name) > 0:
                raise ValueError(f"ControllerConfig.{name} must be positive, got {getattr(self, name)}")
        for name in ("root_omega", "root_zeta", "root_rot_omega", "root_rot_zeta", "support_omega", "support_zeta",
                     "support_friction", "support_max_force", "max_force", "max_torque"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"ControllerConfig.{name} must be >= 0, got {getattr(self, name)}")
        if not self.support_cop_tolerance > 0:
            raise ValueError(f"ControllerConfig.support_cop_tolerance must be > 0, got {self.support_cop_tolerance}")
        if not -1.0 <= self.support_normal_z <= 1.0:
            raise ValueError(f"ControllerConfig.support_normal_z must be in [-1, 1], got {self.support_normal_z}")


@dataclass(eq=False)
class _ModelSetup:
    """Per-(model, body) constants and scratch memory of the controller.

    kp, kd: (nv,) hinge gains (zero on the root); root_kp, root_kd: (6,) residual PD gains (force,
    torque); support_kp, support_kd: (3,) support PD gains; max_force (N), max_torque (N m): residual
    bounds; max_support (N): support cap; weight: m g (N); workspace: stable PD scratch; err, extra,
    target_qvel: (nv,) buffers; targets: (substeps, nq) the substep targets; support_jac: (3, nv) weighted
    support Jacobian; jacp: (3, nv) scratch for `mj_jac`.
    """

    model: mujoco.MjModel
    body: Body
    kp: np.ndarray
    kd: np.ndarray
    root_kp: np.ndarray
    root_kd: np.ndarray
    support_kp: np.ndarray
    support_kd: np.ndarray
    max_force: float
    max_torque: float
    max_support: float
    weight: float
    workspace: StablePDWorkspace
    err: np.ndarray
    extra: np.ndarray
    target_qvel: np.ndarray
    targets: np.ndarray
    support_jac: np.ndarray
    jacp: np.ndarray
    target_data: mujoco.MjData


def _support_cone(force: np.ndarray, weight: float, mu: float, max_support: float, out: np.ndarray) -> None:
    """The part of weight + force (3,) (N, world) that supporting contacts can deliver: vertical component
    clipped to [0, max_support], horizontal to a friction cone of coefficient mu. -> written into out (3,)"""
    fx, fy = float(force[0]), float(force[1])
    fz = min(max(float(force[2]) + weight, 0.0), max_support)
    horizontal = math.hypot(fx, fy)
    scale = 1.0 if horizontal <= mu * fz else mu * fz / horizontal
    out[0], out[1], out[2] = scale * fx, scale * fy, fz


def _clip_norm(v: np.ndarray, bound: float) -> float:
    """Scale v (3,) in place to magnitude <= bound. -> the resulting magnitude"""
    norm = math.sqrt(float(v @ v))
    if norm > bound:
        v *= bound / norm
        return bound
    return norm


class ModelBasedController:
    """Stable PD on the hinges, support forces through the contacts and a bounded residual root wrench
    (see the module docstring)."""

    def __init__(self, config: ControllerConfig | None = None) -> None:
        self.config = config if config is not None else ControllerConfig()
        self._setup: _ModelSetup | None = None
        self._previous_target: np.ndarray | None = None  # qpos (nq,) of the previous frame's target

    def reset(self) -> None:
        """Forget the previous target (the next frame starts from the simulation's configuration)."""
        self._previous_target = None

    def limits(self, sim: Simulation) -> tuple[float, float]:
        """The residual bounds for `sim`'s body: (max force in N, max torque in N m)."""
        c = self.config
        return c.max_force * sim.weight, c.max_torque * sim.weight * sim.body.height

    # ------------------------------------------------------------------ per model / per frame
    def _prepare(self, sim: Simulation, body: Body) -> _ModelSetup:
        s = self._setup
        if s is not None and s.model is sim.model and s.body is body:
            return s
        c = self.config
        model, idx = sim.model, sim.indices
        kp, kd = default_gains(model, idx, body, omega=c.joint_omega, knee_omega=c.knee_omega, zeta=c.joint_zeta,
                               max_sag=c.joint_max_sag, stance=c.stance_gains)
        kp *= c.joint_gain_scale
        kd *= c.joint_gain_scale
        dofs = idx.root_dofs
        kp_lin, kd_lin = root_gains(model, idx, omega=c.root_omega, zeta=c.root_zeta)
        kp_rot, kd_rot = root_gains(model, idx, omega=c.root_rot_omega, zeta=c.root_rot_zeta)
        kp_sup, kd_sup = root_gains(model, idx, omega=c.support_omega, zeta=c.support_zeta)
        nv = model.nv
        max_force, max_torque = self.limits(sim)
        self._setup = s = _ModelSetup(
            model=model,
            body=body,
            kp=kp,
            kd=kd,
            root_kp=np.concatenate([kp_lin[dofs[:3]], kp_rot[dofs[3:]]]),
            root_kd=np.concatenate([kd_lin[dofs[:3]], kd_rot[dofs[3:]]]),
            support_kp=kp_sup[dofs[:3]].copy(),
            support_kd=kd_sup[dofs[:3]].copy(),
            max_force=max_force,
            max_torque=max_torque,
            max_support=c.support_max_force * sim.weight,
            weight=sim.weight,
            workspace=make_workspace(model),
            err=np.zeros(nv),
            extra=np.zeros(nv),
            target_qvel=np.zeros(nv),
            targets=np.zeros((sim.substeps, model.nq)),
            support_jac=np.zeros((3, nv)),
            jacp=np.zeros((3, nv)),
            target_data=mujoco.MjData(model),
        )
        self._previous_target = None
        return s

    def _frame_targets(self, sim: Simulation, s: _ModelSetup, target_qpos: np.ndarray) -> np.ndarray:
        """Target velocity and the per-substep target configurations of one frame.

        The target velocity is the finite difference previous target -> target over one frame (hinges
        wrapped to [-pi, pi)); the previous target is the simulation's own qpos on the first frame after
        `reset`. With ``interpolate_target`` substep k (0-based) aims at the previous target advanced by
        (k + 1) / substeps of that motion (`mj_integratePos`), so the last substep aims at the target
        itself; otherwise every substep aims at the target. target_qpos: (nq,) -> the target velocity
        (nv,), zero when ``target_velocity`` is off; ``s.targets`` (substeps, nq) is filled in place.
        """
        c = self.config
        tv = s.target_qvel
        previous = self._previous_target if self._previous_target is not None else sim.data.qpos
        mujoco.mj_differentiatePos(s.model, tv, 1.0, previous, target_qpos)
        h = sim.indices.hinge_dofs
        tv[h] = (tv[h] + np.pi) % (2.0 * np.pi) - np.pi
        tv *= sim.fps
        n = sim.substeps
        targets = s.targets
        targets[n - 1] = target_qpos
        if c.interpolate_target:
            for k in range(n - 1):
                targets[k] = previous
                mujoco.mj_integratePos(s.model, targets[k], tv, (k + 1) * sim.timestep)
        else:
            targets[: n - 1] = target_qpos
        if not c.target_velocity:
            tv[:] = 0.0
        return tv

    def _support_jacobian(self, sim: Simulation, s: _ModelSetup, target_qpos: np.ndarray) -> bool:
        """Weighted Jacobian of the current supporting contacts into ``s.support_jac`` (3, nv).

        Supporting contacts: humanoid-environment contacts whose normal (pointing into the humanoid) has a
        z component >= ``support_normal_z`` and whose point the target (target_qpos (nq,), one
        `mj_kinematics`) lifts by at most ``support_lift`` more than the least lifted one. Contact i gets the
        share w_i of the support, proportional to its penetration depth (MuJoCo's soft contacts: the normal
        force grows with the depth); the result is sum_i w_i J_i with J_i the (3, nv) Jacobian of contact
        point i on its body, root columns zeroed (hinge torques -J^T S push the contact points into the
        ground with S; the ground's reaction then pushes the body with S). A contact on the pelvis itself
        contributes no torque (no hinge moves it).
        -> True if there is a supporting contact.
        """
        jbar = s.support_jac
        jbar[:] = 0.0
        if not self.config.support_forces:
            return False
        data, model = sim.data, sim.model
        n = int(data.ncon)
        if n == 0:
            return False
        geom = data.contact.geom[:n]
        joint = sim.geom_joint[geom]
        env = sim.geom_environment[geom]
        first_human = (joint[:, 0] >= 0) & env[:, 1]
        second_human = (joint[:, 1] >= 0) & env[:, 0]
        normal_z = data.contact.frame[:n, 2]  # the normal points from geom1 to geom2
        normal_z = np.where(first_human, -normal_z, normal_z)  # into the humanoid
        rows = np.flatnonzero((first_human | second_human) & (normal_z >= self.config.support_normal_z))
        if rows.size == 0:
            return False
        bodies = model.geom_bodyid[np.where(first_human[rows], geom[rows, 0], geom[rows, 1])]
        pos = data.contact.pos[rows]
        if self.config.support_lift > 0:
            # a contact point that the target lifts off (its body's target places it higher) does not support
            td = s.target_data
            td.qpos[:] = target_qpos
            mujoco.mj_kinematics(model, td)
            local = np.einsum("nji,nj->ni", data.xmat[bodies].reshape(-1, 3, 3), pos - data.xpos[bodies])
            lifted = np.einsum("nj,nj->n", td.xmat[bodies].reshape(-1, 3, 3)[:, 2], local) + td.xpos[bodies, 2]
            # relative to the least lifted contact (when the target lifts it): a target that floats as a
            # whole (a real video's depth error) lifts every contact alike and keeps its support, a target
            # that sinks a contact keeps the old reference (the contact where it is)
            lift = lifted - pos[:, 2]
            keep = lift - max(float(lift.min()), 0.0) <= self.config.support_lift
            rows, bodies, pos = rows[keep], bodies[keep], pos[keep]
            if rows.size == 0:  # only with a non-finite target or state
                return False
        share = self._support_shares(sim, rows)
        jac = s.jacp
        # a point Jacobian is affine in the point: sum_i w_i J(p_i) on one body = W J(sum_i w_i p_i / W)
        for b in np.unique(bodies):
            on = bodies == b
            w = float(share[on].sum())
            if w > 0.0:
                mujoco.mj_jac(model, data, jac, None, share[on] @ pos[on] / w, int(b))
                jbar += w * jac
        jbar[:, sim.indices.root_dofs] = 0.0
        return True

    def _support_shares(self, sim: Simulation, rows: np.ndarray) -> np.ndarray:
        """Share of the support carried by each supporting contact: non-negative, summing to 1, with the
        centre of pressure sum_i w_i p_i as close as possible (horizontally) to the centre of mass (the
        weight then makes no moment about it), and otherwise close to shares proportional to the
        penetration depths. rows: (m,) contact indices -> (m,) shares"""
        data = sim.data
        depth = np.maximum(-data.contact.dist[rows], 0.0) + 1e-4
        prior = depth / depth.sum()
        m = rows.size
        if m == 1:
            return prior
        scale = 1.0 / self.config.support_cop_tolerance
        com = data.subtree_com[int(sim.indices.body_ids[0]), :2]
        a = np.zeros((3 + m, m))
        b = np.zeros(3 + m)
        a[:2] = data.contact.pos[rows, :2].T * scale
        b[:2] = com * scale
        a[2] = b[2] = 1e3  # sum to one
        a[3:] = np.eye(m)
        b[3:] = prior
        w = scipy.optimize.nnls(a, b)[0]
        total = w.sum()
        return w / total if total > 0 else prior

    # ------------------------------------------------------------------ one frame
    def act(self, sim: Simulation, target: np.ndarray, body: Body,
            correction: ControlCorrection | None = None, target_qpos: np.ndarray | None = None) -> ControlInfo:
        """Advance `sim` by one frame (``sim.substeps`` physics steps) towards target (75,).

        body: the body `sim` was built for (gains are derived from it once and cached); correction: a
        learned controller's offsets of the hinge targets and the residual wrench (None: none); target_qpos:
        the target's `pose_to_qpos` (nq,) when the caller has it already.
        -> ControlInfo; raises `SimulationError` if the state blew up during the frame.
        """
        target = check_pose(target, "target")
        if target.shape != (POSE_DIM,):
            raise ValueError(f"target must be ({POSE_DIM},), got {target.shape}")
        s = self._prepare(sim, body)
        c = self.config
        model, data, idx = sim.model, sim.data, sim.indices
        if target_qpos is None:
            target_qpos = pose_to_qpos(target, idx)
        tv = self._frame_targets(sim, s, target_qpos)
        supported = self._support_jacobian(sim, s, target_qpos)
        extra_force = extra_torque = None
        kp, kd = s.kp, s.kd
        if correction is not None:
            if correction.hinge_offset is not None:
                s.targets[:, idx.hinge_qpos] += correction.hinge_offset
            if correction.gain_scale is not None:
                kp, kd = kp.copy(), kd.copy()
                kp[idx.hinge_dof] *= correction.gain_scale[:, None]
                kd[idx.hinge_dof] *= correction.gain_scale[:, None]
            extra_force, extra_torque = correction.force, correction.torque

        d = idx.root_dof
        pelvis_mat = sim.data.xmat[int(idx.body_ids[0])]  # (9,) view, updated by every substep
        # target root velocity: world linear (6-vector with the angular part filled per substep in the
        # current body frame); the angular velocity from the target's body frame to the world
        root_tv = tv[d:d + 6].copy()
        r_target = np.empty(9)
        mujoco.mju_quat2Mat(r_target, target_qpos[idx.root_qpos + 3:idx.root_qpos + 7])
        w_target_world = r_target.reshape(3, 3) @ tv[d + 3:d + 6]
        w_target = root_tv[3:]
        root_kp, root_kd = s.root_kp, s.root_kd
        err, extra, ws, jbar, weight = s.err, s.extra, s.workspace, s.support_jac, s.weight
        dt, implicit = sim.timestep, c.implicit_spring
        mu, max_support, max_force, max_torque = c.support_friction, s.max_support, s.max_force, s.max_torque
        targets, qvel = s.targets, data.qvel
        push = np.zeros(3)
        vel_err = np.zeros(3)
        support_kp, support_kd = s.support_kp, s.support_kd
        compensate = c.gravity_compensation

        n = sim.substeps
        forces = np.empty(n)
        torques = np.empty(n)
        tau_sq = 0.0
        for k in range(n):
            goal = targets[k]
            # root PD wrench; err = goal (-) current: world translation, body-frame rotation vector
            mujoco.mj_differentiatePos(model, err, 1.0, data.qpos, goal)
            mujoco.mju_mulMatTVec3(w_target, pelvis_mat, w_target_world)
            wrench = root_kp * err[d:d + 6]
            wrench += root_kd * (root_tv - qvel[d:d + 6])
            force, torque = wrench[:3], wrench[3:]
            if supported:
                # the contacts carry the weight plus what their cone allows of the stiff support PD force ...
                np.subtract(root_tv[:3], qvel[d:d + 3], out=vel_err)
                demand = support_kp * err[d:d + 3]
                demand += support_kd * vel_err
                _support_cone(demand, weight, mu, max_support, push)
                np.dot(push, jbar, out=extra)
                np.negative(extra, out=extra)
                # ... and the residual is what the soft root PD force needs beyond that cone
                _support_cone(force, weight, mu, max_support, push)
                force[2] += weight
                force -= push
            else:
                extra[:] = 0.0
            if compensate:
                extra += data.qfrc_bias  # gravity and Coriolis of every hinge's subtree (root part overwritten)
            if extra_force is not None:  # the learned correction acts on the residual itself
                force += extra_force
                torque += extra_torque
            fn = _clip_norm(force, max_force)
            tn = _clip_norm(torque, max_torque)
            extra[d:d + 6] = wrench
            tau = stable_pd_torques(model, data, goal, kp, kd, dt, target_qvel=tv, qfrc_extra=extra,
                                    implicit_spring=implicit, workspace=ws)
            tau += extra
            tau_sq += float(tau @ tau) - fn * fn - tn * tn  # the hinge part (the root holds the residual)
            sim.substep(tau)
            forces[k] = fn
            torques[k] = tn
        self._previous_target = target_qpos
        sim.check()
        return ControlInfo(
            residual_force=float(forces.mean()) / sim.weight,
            residual_force_max=float(forces.max()) / sim.weight,
            residual_torque=float(torques.mean()),
            residual_torque_max=float(torques.max()),
            joint_torque_rms=math.sqrt(max(tau_sq, 0.0) / (n * idx.hinge_dofs.size)),
            substeps=n,
            supported=supported,
        )
