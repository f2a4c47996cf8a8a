"""embodied-pose: global 3D human pose from one calibrated camera by steering a simulated humanoid.

Conventions (see docs/DESIGN.md): world z-up metres, floor z = 0; OpenCV pinhole cameras;
SMPL 24-joint order; pose vector of 75 numbers = root translation (3) + root axis-angle (3) +
23 local joint axis-angles (69); 12 observation keypoints.
"""

__version__ = "0.1.0"
