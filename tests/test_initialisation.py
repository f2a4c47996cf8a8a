import numpy as np
import pytest

from embodied_pose.body import joint_positions
from embodied_pose.body.skeleton import neutral_pose
from embodied_pose.demo import demo_clip_path
from embodied_pose.initialisation import InitConfig, InitialisationError, auto_initialise, first_usable_frame
from embodied_pose.motion.motion import Motion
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


def test_auto_init_places_a_body_with_spread_arms(walk):
    """Arms held out for balance (the shoulder and elbow rotations of the rest pose: a T) must not buy a wrong
    depth: the neutral body's arms hang, so the placement ignores elbows and wrists (`place_without_arms`)."""
    pose = walk.pose.copy()
    for j in (13, 14, 16, 17, 18, 19):  # collars, shoulders, elbows
        pose[:, 3 * j + 3: 3 * j + 6] = 0.0
    spread = Motion(pose, walk.fps, walk.body, "arms spread")
    errors = {True: [], False: []}
    for seed in (0, 2, 5):
        camera, _ = sample_camera(spread, np.random.default_rng(seed))
        kp = synthesize(spread, camera, None, seed=seed).keypoints.keypoints
        for without_arms in (True, False):
            config = InitConfig(place_without_arms=without_arms)
            res = auto_initialise(kp, camera, walk.body, fps=walk.fps, config=config)
            errors[without_arms].append(np.linalg.norm(res.pose[:3] - pose[res.frame, :3]))
    assert max(errors[True]) < 0.25
    assert np.mean(errors[False]) > 3 * np.mean(errors[True])  # what fitting the hanging arms did
