"""One simulated humanoid in one scene: the MuJoCo model, its state, and cheap read-outs.

`Simulation` owns the compiled model (scene + humanoid of one `Body`) and its `MjData` for one sequence.
Controllers advance it one physics substep at a time with `Simulation.substep` and call
`Simulation.check` once per video frame; everything else reads the state.

Frame rate and physics rate: a video frame of ``1 / fps`` seconds is split into
``substeps = max(1, round(physics_hz / fps))`` physics steps and the model timestep is set to
``1 / (fps * substeps)`` exactly, so the substeps tile the frame without remainder. The physics rate is
therefore only *near* ``physics_hz``: 30 fps -> 15 substeps of 1/450 s; 25 fps -> 18 of 1/450 s;
60 fps -> 8 of 1/480 s; 24 fps -> 19 of 1/456 s.

Invariant: between calls the data holds the position and velocity stages of the current state
(kinematics, collision detection, inertia, bias forces): `reset` ends with `mj_forward`, `substep` runs
``mj_step2`` (forces, acceleration, integration) followed by ``mj_step1`` of the new state. So `joints`
(``data.xpos``) and `contacts` always describe the current ``qpos``, and a controller may use
``data.M`` / ``data.qfrc_bias`` directly (stable PD needs them) without a redundant ``mj_step1``.

Failure: MuJoCo quietly *resets* the data to the model's reference pose when a position, velocity or
acceleration becomes NaN, Inf or huge (warnings ``mjWARN_BADQPOS/BADQVEL/BADQACC``), which would look
like a finite state. `check` looks at those warning counters as well as the finiteness of ``qpos`` and
``qvel`` and raises `SimulationError`; the caller should `reset` (e.g. to the target pose).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import mujoco
import numpy as np

from embodied_pose.body.kinematics import PoseError, check_pose
from embodied_pose.body.skeleton import NUM_JOINTS, Body
from embodied_pose.humanoid.mjcf import HumanoidIndices, build_humanoid_xml, humanoid_indices
from embodied_pose.humanoid.qpos import pose_to_qpos, poses_to_qvel, qpos_to_pose
from embodied_pose.scene.mujoco_scene import assemble_model_xml
from embodied_pose.scene.primitives import Scene

LOG = logging.getLogger(__name__)


def _log_mujoco_warning(message: str) -> None:
    """MuJoCo's warnings (an unstable step the balance check already handles, say) to this module's logger,
    not to a MUJOCO_LOG.TXT in whatever folder the user runs from."""
    LOG.info("MuJoCo: %s", message.strip())


def route_mujoco_warnings() -> None:
    """Install `_log_mujoco_warning` as MuJoCo's warning handler (process-wide in MuJoCo; a handler the user
    installed is left alone)."""
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_log_mujoco_warning)

#: MuJoCo warnings that mean the state blew up (MuJoCo resets the data when they fire).
_BAD_STATE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
)


class SimulationError(RuntimeError):
    """The simulated state became non-finite (or MuJoCo reset it after an instability), or an input
    state is invalid."""


@dataclass(frozen=True)
class ContactSummary:
    """Contacts of the humanoid with its environment at one instant.

    floor: (24,) bool, SMPL body j touches the floor plane; scene: (24,) bool, body j touches a scene
    geom (furniture); ncon: number of MuJoCo contacts of the whole model (self-contacts included);
    nfloor / nscene: contacts between the humanoid and the floor / the scene geoms; nself: contacts
    between two humanoid bodies; max_penetration: deepest humanoid-environment penetration (m, >= 0,
    ``-min(dist)`` over those contacts, 0 without any), floor_penetration / scene_penetration the same
    for the floor / the scene geoms alone.
    """

    floor: np.ndarray
    scene: np.ndarray
    ncon: int
    nfloor: int
    nscene: int
    nself: int
    max_penetration: float
    floor_penetration: float
    scene_penetration: float

    @property
    def touching(self) -> np.ndarray:
        """(24,) bool: body j touches the floor or the scene."""
        return self.floor | self.scene


def substeps_for(fps: float, physics_hz: float) -> tuple[int, float]:
    """Physics substeps per video frame and the exact timestep (s) that tiles the frame.

    fps, physics_hz > 0 -> (substeps = max(1, round(physics_hz / fps)), 1 / (fps * substeps))
    """
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be positive, got {fps}")
    if not (np.isfinite(physics_hz) and physics_hz > 0):
        raise ValueError(f"physics_hz must be positive, got {physics_hz}")
    n = max(1, round(physics_hz / fps))
    return n, 1.0 / (fps * n)


class Simulation:
    """The humanoid of `body` inside `scene`, stepped at ``fps * substeps`` Hz (see the module docstring).

    Attributes: body, scene, fps, substeps, timestep (physics step, s), frame_dt (1 / fps), model, data,
    indices (`HumanoidIndices`), mass (kg, the humanoid's total in the model), weight (m g, N); per geom
    of the model (ngeom,): geom_joint (SMPL joint index of a humanoid geom, -1 otherwise), geom_floor,
    geom_scene (static scene geoms other than the floor) and geom_environment (either) as bools.
    """

    def __init__(self, body: Body, scene: Scene, *, fps: float = 30.0, physics_hz: float = 450.0) -> None:
        route_mujoco_warnings()
        self.body = body
        self.scene = scene
        self.fps = float(fps)
        self.substeps, self.timestep = substeps_for(self.fps, float(physics_hz))
        self.frame_dt = 1.0 / self.fps
        self.model = mujoco.MjModel.from_xml_string(assemble_model_xml(scene, build_humanoid_xml(body)))
        self.model.opt.timestep = self.timestep
        self.data = mujoco.MjData(self.model)
        self.indices: HumanoidIndices = humanoid_indices(self.model)
        if not self.indices.has_root:
            raise SimulationError("the humanoid needs a free root joint")
        model, ids = self.model, self.indices
        self.mass = float(model.body_mass[ids.body_ids].sum())
        self.weight = self.mass * float(np.linalg.norm(model.opt.gravity))
        # geom -> SMPL joint index (-1: not a humanoid geom); environment geoms: static world geoms
        body_to_joint = np.full(model.nbody, -1, dtype=int)
        body_to_joint[ids.body_ids] = np.arange(NUM_JOINTS)
        self.geom_joint = body_to_joint[model.geom_bodyid]
        floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        self.geom_floor = np.zeros(model.ngeom, dtype=bool)
        if floor >= 0:
            self.geom_floor[floor] = True
        self.geom_scene = (model.geom_bodyid == 0) & ~self.geom_floor
        self.geom_environment = self.geom_floor | self.geom_scene
        self._human_geoms = np.flatnonzero(self.geom_joint >= 0)
        self.reset(np.concatenate([body.offsets[0], np.zeros(72)]))

    # ------------------------------------------------------------------ state
    def reset(
        self,
        pose: np.ndarray,
        velocity: np.ndarray | None = None,
        previous_pose: np.ndarray | None = None,
    ) -> None:
        """Set the state (no model rebuild; one `mj_forward`) and the clock to 0.

        pose: (75,); velocity: (nv,) MuJoCo qvel (root: world linear, body-frame angular), or None;
        previous_pose: (75,) the pose one video frame earlier: qvel is then the finite difference
        previous_pose -> pose over 1 / fps (`poses_to_qvel`); neither: zero velocity. Giving both is an error.
        """
        try:
            pose = check_pose(pose)
            if pose.shape != (75,):
                raise PoseError(f"pose must be (75,), got {pose.shape}")
            qpos = pose_to_qpos(pose, self.indices)
            if velocity is not None and previous_pose is not None:
                raise SimulationError("give velocity or previous_pose, not both")
            if previous_pose is not None:
                qvel = poses_to_qvel(check_pose(previous_pose, "previous_pose"), pose, self.frame_dt, self.indices)
            elif velocity is not None:
                qvel = np.asarray(velocity, dtype=float)
                if qvel.shape != (self.model.nv,) or not np.all(np.isfinite(qvel)):
                    raise SimulationError(f"velocity must be a finite ({self.model.nv},) array, got shape {qvel.shape}")
            else:
                qvel = None
        except PoseError as exc:
            raise SimulationError(str(exc)) from None
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = qpos
        if qvel is not None:
            self.data.qvel[:] = qvel
        mujoco.mj_forward(self.model, self.data)
        self.check()

    def substep(self, qfrc_applied: np.ndarray | None = None) -> None:
        """One physics step with generalized forces qfrc_applied (nv,) (None: zero), which stay in
        ``data.qfrc_applied`` afterwards. Requires (and restores) the invariant of the module docstring.
        Does not check the state: call `check` once per frame."""
        if qfrc_applied is None:
            self.data.qfrc_applied[:] = 0.0
        else:
            self.data.qfrc_applied[:] = qfrc_applied
        mujoco.mj_step2(self.model, self.data)
        mujoco.mj_step1(self.model, self.data)

    def check(self) -> None:
        """Raise `SimulationError` if the state is non-finite or MuJoCo flagged (and reset) a bad
        position, velocity or acceleration since the last `reset`."""
        d = self.data
        for w in _BAD_STATE_WARNINGS:
            if d.warning[w].number:
                raise SimulationError(
                    f"simulation unstable at t = {d.time:.4f} s: MuJoCo {mujoco.mjtWarning(w).name} "
                    f"(dof {d.warning[w].lastinfo}); the state was reset by MuJoCo, reset the simulation")
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            raise SimulationError(f"non-finite state at t = {d.time:.4f} s")

    # ------------------------------------------------------------------ read-outs
    @property
    def time(self) -> float:
        """Simulated time since the last `reset` (s)."""
        return float(self.data.time)

    @property
    def qpos(self) -> np.ndarray:
        """Copy of MuJoCo's qpos. -> (nq,)"""
        return self.data.qpos.copy()

    @property
    def qvel(self) -> np.ndarray:
        """Copy of MuJoCo's qvel (root: world linear, body-frame angular velocity). -> (nv,)"""
        return self.data.qvel.copy()

    def pose(self) -> np.ndarray:
        """The current pose. -> (75,)"""
        return qpos_to_pose(self.data.qpos, self.indices)

    def joints(self) -> np.ndarray:
        """World positions of the 24 joints (MuJoCo body origins, SMPL order; equal to
        ``forward_kinematics(body, pose()).joints``). -> (24, 3)"""
        return self.data.xpos[self.indices.body_ids].copy()

    def lowest_point(self) -> float:
        """Height (m) of the lowest point of the humanoid's capsules (negative: below the floor)."""
        d, m, g = self.data, self.model, self._human_geoms
        zaxis_z = d.geom_xmat[g, 8]  # z component of each capsule's axis
        return float(np.min(d.geom_xpos[g, 2] - np.abs(zaxis_z) * m.geom_size[g, 1] - m.geom_size[g, 0]))

    def contacts(self) -> ContactSummary:
        """Summary of the current contacts (see `ContactSummary`)."""
        d = self.data
        n = int(d.ncon)
        floor = np.zeros(NUM_JOINTS, dtype=bool)
        scene = np.zeros(NUM_JOINTS, dtype=bool)
        if n == 0:
            return ContactSummary(floor, scene, 0, 0, 0, 0, 0.0, 0.0, 0.0)
        geoms = d.contact.geom[:n]
        dist = d.contact.dist[:n]
        joint = self.geom_joint[geoms]  # (n, 2)
        human = joint >= 0
        on_floor = self.geom_floor[geoms]
        on_scene = self.geom_scene[geoms]
        # a contact pair is (humanoid geom, environment geom) in either order
        hf = (human[:, 0] & on_floor[:, 1]) | (human[:, 1] & on_floor[:, 0])
        hs = (human[:, 0] & on_scene[:, 1]) | (human[:, 1] & on_scene[:, 0])
        hj = np.where(human[:, 0], joint[:, 0], joint[:, 1])
        floor[hj[hf]] = True
        scene[hj[hs]] = True

        def depth(mask: np.ndarray) -> float:
            return float(max(0.0, -dist[mask].min())) if mask.any() else 0.0

        return ContactSummary(
            floor=floor,
            scene=scene,
            ncon=n,
            nfloor=int(hf.sum()),
            nscene=int(hs.sum()),
            nself=int((human[:, 0] & human[:, 1]).sum()),
            max_penetration=depth(hf | hs),
            floor_penetration=depth(hf),
            scene_penetration=depth(hs),
        )
