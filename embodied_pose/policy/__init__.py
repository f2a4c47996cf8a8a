"""Kinematic policies: from the simulated state, the MPG increment and the occupancy to a target pose."""

from embodied_pose.policy.kinematic import KinematicPolicy, ModelBasedPolicy, PolicyConfig

__all__ = ["KinematicPolicy", "ModelBasedPolicy", "PolicyConfig"]
