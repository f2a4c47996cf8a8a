"""The simulated humanoid: MJCF builder for a body shape, pose <-> qpos conversion, stable PD."""

from embodied_pose.humanoid.mjcf import (
    GRAVITY,
    HINGE_ORDER,
    JOINT_RANGES_DEG,
    LEG_CROSSING_BODIES,
    LIMB_BODIES,
    TIMESTEP,
    Humanoid,
    HumanoidIndices,
    add_floor,
    build_humanoid_xml,
    humanoid_indices,
    joint_ranges_deg,
    make_humanoid,
)
from embodied_pose.humanoid.qpos import (
    hinges_to_local_rotations,
    local_rotations_to_hinges,
    matrix_to_euler,
    pose_to_qpos,
    poses_to_qvel,
    qpos_to_pose,
)
from embodied_pose.humanoid.stable_pd import (
    StablePDWorkspace,
    default_gains,
    make_workspace,
    pd_step,
    pd_torques,
    root_gains,
    stable_pd_torques,
    stable_pd_torques_dense,
)

__all__ = [
    "GRAVITY", "HINGE_ORDER", "JOINT_RANGES_DEG", "LEG_CROSSING_BODIES", "LIMB_BODIES", "TIMESTEP", "Humanoid",
    "HumanoidIndices",
    "StablePDWorkspace", "add_floor", "build_humanoid_xml", "default_gains", "hinges_to_local_rotations",
    "humanoid_indices", "joint_ranges_deg", "local_rotations_to_hinges", "make_humanoid", "make_workspace",
    "matrix_to_euler", "pd_step", "pd_torques", "pose_to_qpos", "poses_to_qvel", "qpos_to_pose",
    "root_gains", "stable_pd_torques", "stable_pd_torques_dense",
]
