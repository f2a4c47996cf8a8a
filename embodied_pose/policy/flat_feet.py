"""Flat feet: the rotations no keypoint observes, ankle and toes, set so each foot lies level.

The 12 keypoints end at the ankles, so the MPG only pulls the ankle and toe rotations towards the
neutral pose (zero relative to the shank). With the shank leaning, as it does through most of a stride,
a foot held at zero relative to the shank points its toes into the floor (4 cm below their rest height
on the CMU walks, median) or, lifted out of the floor, makes the ankles float 4 cm above it, where
neither the stance anchor nor the simulated foot finds the ground. A person's stance foot lies flat, so
the kinematic step sets each ankle so that the foot keeps its rest orientation relative to the world,
turned only about the vertical to the shank's heading (pitch and roll removed), and the toes to rest;
the humanoid's ankle limits clip what the shank cannot reach.
"""

from __future__ import annotations

import numpy as np

from embodied_pose.body.rotations import elementary_rotation, heading_angle, matrix_to_axis_angle
from embodied_pose.body.skeleton import Body

# (ankle, its parent the knee, toes) for the left and the right leg, SMPL joint indices
FEET = ((7, 4, 10), (8, 5, 11))


def flat_feet(body: Body, pose: np.ndarray, joints: np.ndarray, rotations: np.ndarray,
              ) -> tuple[np.ndarray, np.ndarray]:
    """The pose with level feet (module docstring) and its joints.

    pose (75,); joints (24, 3) and global rotations (24, 3, 3) of the pose (`forward_kinematics`; only
    the ankles' positions and the knees' rotations are read).
    -> (pose (75,), joints (24, 3)); only the ankle and toe rotations and the toe joints change (the toes
    are leaves of the skeleton, the ankles do not move).
    """
    out = np.array(pose, dtype=float)
    joints = np.array(joints, dtype=float)
    for ankle, knee, toes in FEET:
        shank = rotations[knee]
        level = elementary_rotation("z", heading_angle(shank))  # the foot's rest frame faces body x
        out[3 + 3 * ankle : 6 + 3 * ankle] = matrix_to_axis_angle(shank.T @ level)
        out[3 + 3 * toes : 6 + 3 * toes] = 0.0
        joints[toes] = joints[ankle] + level @ body.offsets[toes]
    return out, joints
