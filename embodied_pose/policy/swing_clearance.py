"""Swing clearance: a simulated foot that must travel to its target is lifted over the floor on the way.

The MPG cannot see a swing foot's height (one view: lifted or farther away), so the target's swing
ankle stays at its rest height, on the floor, while it moves forwards. A simulated foot that tracks it
drags on the floor (friction), lands early behind the target and holds the body back. A walker lifts
the foot instead. `swing_clearance` raises the target's ankle of a leg whose simulated ankle is
horizontally more than `min_distance` from the target's, by `gain` times the distance beyond that (at
most `max_lift`), with the same analytic two-bone IK as the foot lock (hip and knee turned, the ankle
put straight above the target's, over the highest support on the straight way there: a step up onto
a block clears its edge); the lift falls to zero as the simulated foot arrives, so it lands
where the target's does. One foot at a time (the one with further to go), and only while the other
simulated foot stands on its support (it carries the body); a foot the 2D contact cue calls still
(standing), or that the foot lock holds, is not lifted.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from embodied_pose.body.skeleton import Body
from embodied_pose.policy.foot_lock import LEGS, two_bone_ik

#: points along the simulated ankle's way to the target's at which the support is looked up
PATH_SAMPLES = 5


@dataclass(frozen=True)
class SwingClearanceConfig:
    """gain: metres of lift per metre the simulated ankle still has to travel beyond min_distance (m);
    max_lift (m) caps it; support_height (m): how near its rest height over the support the other
    simulated ankle must be (standing) for the lift."""

    enabled: bool = True
    gain: float = 0.5
    min_distance: float = 0.05
    max_lift: float = 0.1
    support_height: float = 0.03


def swing_clearance(body: Body, pose: np.ndarray, joints: np.ndarray, rotations: np.ndarray,
                    simulated_ankles: np.ndarray, support: Callable[[np.ndarray], np.ndarray],
                    still: np.ndarray | None = None, config: SwingClearanceConfig | None = None,
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The target with its travelling feet lifted (module docstring).

    pose (75,); joints (24, 3), rotations (24, 3, 3) its forward kinematics; simulated_ankles (2, 3) the
    simulated body's left and right ankles (SMPL 7, 8); support: points (N, 3) -> height (N,) of the
    surface under them; still (2,) bool per leg (left, right): the foot stands (the estimator: the 2D
    contact cue sees it still, or the foot lock holds it), so it is not lifted.
    -> (pose (75,), joints (24, 3), rotations (24, 3, 3)), the joints below a lifted ankle not moved
    (recompute them, e.g. with `flat_feet`)
    """
    cfg = config or SwingClearanceConfig()
    rest = float(body.rest_joints[7, 2])
    ankles = joints[[leg[2] for leg in LEGS]]
    simulated = np.asarray(simulated_ankles, dtype=float)
    travel = np.linalg.norm(simulated[:, :2] - ankles[:, :2], axis=1)
    side = int(np.argmax(travel))  # one foot at a time, the one with further to go
    other = 1 - side
    carried = simulated[other, 2] - float(support(simulated[other][None])[0]) - rest < cfg.support_height
    if (still is not None and still[side]) or not carried:
        return pose, joints, rotations
    lift = min(cfg.gain * (travel[side] - cfg.min_distance), cfg.max_lift)
    if lift <= 0.0:
        return pose, joints, rotations
    # over the highest support on the way (a step up onto a block), sampled along the straight path
    path = simulated[side] + np.linspace(0.0, 1.0, PATH_SAMPLES)[:, None] * (ankles[side] - simulated[side])
    floor = float(np.max(support(path))) + rest
    if ankles[side, 2] >= floor + lift:
        return pose, joints, rotations
    goal = np.array([ankles[side, 0], ankles[side, 1], floor + lift])
    solved = two_bone_ik(pose, joints, rotations, LEGS[side], goal)
    return (pose, joints, rotations) if solved is None else solved
