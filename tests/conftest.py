"""Shared test set-up. Importing the package first lets it choose MuJoCo's offscreen OpenGL backend (EGL on a
display-less Linux) before any test module imports mujoco."""

import embodied_pose  # noqa: F401
