import numpy as np
import pytest

from embodied_pose.body import joint_positions
from embodied_pose.body.skeleton import neutral_pose
from embodied_pose.demo import demo_clip_path
from embodied_pose.initialisation import InitialisationError, auto_initialise, first_usable_frame
from embodied_pose.motion.retarget import retarget_file
from embodied_pose.observe.synthetic import sample_camera, synthesize


@pytest.fixture(scope="module")
def walk():
    return retarget_file(demo_clip_path())


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_auto_init_lands_near_the_truth(walk, seed):
    camera, _ = sample_camera(walk, np.random.default_rng(seed))
    kp = synthesize(walk, camera, None, seed=seed).keypoints.keypoints
    res = auto_initialise(kp, camera, walk.body, fps=walk.fps)
    truth = joint_positions(walk.body, walk.pose[res.frame])
    got = joint_positions(walk.body, res.pose)
    assert np.linalg.norm(got - truth, axis=1).mean() < 0.3
    assert res.reprojection_px < 10.0  # the joints stay near the upright prior, so a few px remain


def test_neutral_pose_stands_with_arms_down(walk):
    j = joint_positions(walk.body, neutral_pose(walk.body, heading=0.7))
    assert j[20, 2] < j[16, 2] - 0.3 and j[21, 2] < j[17, 2] - 0.3  # wrists well below the shoulders


def test_first_usable_frame_and_error():
    kp = np.full((5, 12, 3), np.nan)
    kp[3] = 1.0
    assert first_usable_frame(kp, 8) == 3
    with pytest.raises(InitialisationError, match="no frame has 8"):
        first_usable_frame(np.full((5, 12, 3), np.nan), 8)
