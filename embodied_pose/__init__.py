"""embodied-pose: global 3D human pose from one calibrated camera by steering a simulated humanoid.

Conventions (see docs/DESIGN.md): world z-up metres, floor z = 0; OpenCV pinhole cameras;
SMPL 24-joint order; pose vector of 75 numbers = root translation (3) + root axis-angle (3) +
23 local joint axis-angles (69); 12 observation keypoints.
"""

__version__ = "0.1.0"

import os as _os
import sys as _sys

# MuJoCo picks its OpenGL backend when it is first imported. Offscreen rendering (scene.mp4, tests) on a
# Linux machine without a display needs EGL; a user's own MUJOCO_GL always wins.
if _sys.platform.startswith("linux") and not (_os.environ.get("DISPLAY") or _os.environ.get("WAYLAND_DISPLAY")):
    _os.environ.setdefault("MUJOCO_GL", "egl")
