"""Body shape, skeleton, forward kinematics with its Jacobian, and keypoint sets."""

from embodied_pose.body.keypoints import KEYPOINT_NAMES, KEYPOINT_WEIGHTS, NUM_KEYPOINTS, to_ep12
from embodied_pose.body.kinematics import (
    Kinematics,
    PoseError,
    check_pose,
    forward_kinematics,
    joint_positions,
    joints_jacobian,
    keypoint_positions,
    keypoints_from_joints,
    keypoints_jacobian,
)
from embodied_pose.body.skeleton import JOINT_NAMES, NUM_JOINTS, PARENTS, POSE_DIM, Body, BodyError

__all__ = [
    "JOINT_NAMES", "KEYPOINT_NAMES", "KEYPOINT_WEIGHTS", "NUM_JOINTS", "NUM_KEYPOINTS", "PARENTS",
    "POSE_DIM", "Body", "BodyError", "Kinematics", "PoseError", "check_pose", "forward_kinematics",
    "joint_positions", "joints_jacobian", "keypoint_positions", "keypoints_from_joints",
    "keypoints_jacobian", "to_ep12",
]
