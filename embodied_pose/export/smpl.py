"""SMPL-style npz in the AMASS layout: SMPL topology and joint order on this project's own body (not SMPL shape).

Fields (T frames; world z up, metres, like AMASS):
- ``trans`` (T, 3): the pelvis joint's world position (SMPL's J0 taken as the origin: to drive an SMPL model of
  shape betas, subtract its J0(betas)),
- ``root_orient`` (T, 3): axis-angle of the pelvis, mapping SMPL's canonical frame (x left, y up, z forward) to
  the world, as AMASS's ``root_orient``,
- ``pose_body`` (T, 63): joints 1-21 (hips to wrists), local axis-angles in SMPL's canonical frame,
- ``poses`` (T, 72): root + 23 joints, the SMPL (not SMPL-H) layout, hands (22, 23) included,
- ``mocap_framerate``, ``gender`` ("neutral"), ``surface_model`` (which body this is),
- ``joint_offsets`` (24, 3): this body's rest offsets in SMPL's canonical frame (row 0: the pelvis's rest
  position), so forward kinematics G_j = G_parent R(pose_j), p_j = p_parent + G_parent offset_j reproduces
  ``joints`` (T, 24, 3) exactly,
- ``height``, ``mass``, ``coasted``, ``failed`` (T,) bool, ``observed`` (T,) bool = not coasted or failed.
No ``betas``: the body is this project's capsule skeleton scaled to the person's height, not an SMPL shape.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from embodied_pose.atomic_io import write_npz_atomic
from embodied_pose.body.kinematics import check_pose
from embodied_pose.body.rotations import axis_angle_to_matrix, matrix_to_axis_angle
from embodied_pose.body.skeleton import NUM_JOINTS, Body

__all__ = ["TO_SMPL_CANONICAL", "smpl_arrays", "write_smpl_npz"]

#: (3, 3) rotation from the project's rest frame (x forward, y left, z up) to SMPL's canonical frame
#: (x left, y up, z forward)
TO_SMPL_CANONICAL: np.ndarray = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
TO_SMPL_CANONICAL.setflags(write=False)

SURFACE_MODEL = "embodied-pose capsule body (SMPL topology and joint order, not SMPL shape)"


def smpl_arrays(pose: np.ndarray, joints: np.ndarray, body: Body, fps: float, coasted: np.ndarray,
                failed: np.ndarray) -> dict[str, np.ndarray]:
    """The npz's arrays (see the module docstring). pose (T, 75), joints (T, 24, 3). -> {name: array}"""
    pose = check_pose(pose)
    T = len(pose)
    C = TO_SMPL_CANONICAL
    aa = pose[:, 3:].reshape(T, NUM_JOINTS, 3)
    local = C @ aa[:, 1:, :, None]  # a local rotation R becomes C R C^T: its axis turns by C
    root = matrix_to_axis_angle(axis_angle_to_matrix(aa[:, 0]) @ C.T)  # world <- canonical
    poses = np.concatenate([root[:, None], local[..., 0]], axis=1).reshape(T, 72)
    observed = ~(np.asarray(coasted, bool) | np.asarray(failed, bool))
    return {
        "trans": pose[:, :3].copy(), "root_orient": root, "pose_body": poses[:, 3:66].copy(), "poses": poses,
        "mocap_framerate": np.array(float(fps)), "gender": np.array("neutral"),
        "surface_model": np.array(SURFACE_MODEL), "joint_offsets": body.offsets @ C.T,
        "joints": np.asarray(joints, float), "height": np.array(body.height), "mass": np.array(body.mass),
        "coasted": np.asarray(coasted, bool), "failed": np.asarray(failed, bool), "observed": observed,
    }


def write_smpl_npz(path: str | Path, pose: np.ndarray, joints: np.ndarray, body: Body, fps: float,
                   coasted: np.ndarray, failed: np.ndarray) -> Path:
    """Write `smpl_arrays` to path (whole or not at all). -> path"""
    return write_npz_atomic(path, smpl_arrays(pose, joints, body, fps, coasted, failed))
