import numpy as np
import pytest

from embodied_pose.body import Body, joint_positions
from embodied_pose.body.keypoints import (
    FORMAT_SIZES,
    FORMAT_SOURCES,
    KEYPOINT_NAMES,
    KeypointFormatError,
    canonical_format,
    to_ep12,
)

# index of each source point's name, per format, for the checks below
_NAMED = {
    "coco17": {"L_shoulder": 5, "R_shoulder": 6, "R_wrist": 10, "L_hip": 11, "R_hip": 12, "L_ankle": 15},
    "body25": {"L_shoulder": 5, "R_shoulder": 2, "R_wrist": 4, "mid_hip": 8, "L_ankle": 14},
    "blazepose33": {"L_shoulder": 11, "R_shoulder": 12, "R_wrist": 16, "L_hip": 23, "R_hip": 24, "L_ankle": 27},
    "h36m17": {"L_shoulder": 11, "R_shoulder": 14, "R_wrist": 16, "pelvis": 0, "R_hip": 1, "L_hip": 4, "L_ankle": 6},
}


@pytest.mark.parametrize("fmt", sorted(_NAMED))
def test_formats_map_onto_the_12(fmt):
    n = FORMAT_SIZES[fmt]
    rng = np.random.default_rng(0)
    kp = np.concatenate([rng.uniform(0, 500, (4, n, 2)), rng.uniform(0.2, 1.0, (4, n, 1))], axis=-1)
    out = to_ep12(kp, fmt)
    idx = _NAMED[fmt]
    neck = KEYPOINT_NAMES.index("neck")
    np.testing.assert_allclose(out[:, neck, :2], 0.5 * (kp[:, idx["L_shoulder"], :2] + kp[:, idx["R_shoulder"], :2]))
    np.testing.assert_allclose(out[:, neck, 2], np.minimum(kp[:, idx["L_shoulder"], 2], kp[:, idx["R_shoulder"], 2]))
    np.testing.assert_allclose(out[:, KEYPOINT_NAMES.index("R_wrist")], kp[:, idx["R_wrist"]])
    np.testing.assert_allclose(out[:, KEYPOINT_NAMES.index("L_ankle")], kp[:, idx["L_ankle"]])
    mid = KEYPOINT_NAMES.index("mid_hip")
    if "mid_hip" in idx:
        np.testing.assert_allclose(out[:, mid], kp[:, idx["mid_hip"]])
    else:
        srcs = [idx[k] for k in ("pelvis", "L_hip", "R_hip") if k in idx]
        np.testing.assert_allclose(out[:, mid, :2], kp[:, srcs, :2].mean(axis=1))


def test_missing_source_makes_the_target_missing():
    kp = np.ones((17, 3))
    kp[5] = [np.nan, np.nan, 0.9]  # left shoulder lost
    kp[10, 2] = 0.05  # right wrist below the 0.1 confidence threshold
    out = to_ep12(kp, "coco")
    assert np.isnan(out[0, 0]) and out[0, 2] == 0.0  # neck needs both shoulders
    assert np.isnan(out[2, 0]) and out[2, 2] == 0.0  # L_shoulder
    assert out[5, 2] == 0.0  # R_wrist
    assert out[1, 2] == 1.0  # R_shoulder kept


def test_ep12_is_identity_and_two_column_input_means_confident():
    xy = np.arange(24.0).reshape(12, 2)
    out = to_ep12(xy, "ep12")
    np.testing.assert_array_equal(out[:, :2], xy)
    np.testing.assert_array_equal(out[:, 2], 1.0)


def test_h36m_mid_hip_equals_our_definition_on_projected_joints():
    body = Body()
    joints = joint_positions(body, np.r_[0, 0, 1.0, np.zeros(72)])
    h36m = np.zeros((17, 3))
    h36m[0, :2], h36m[1, :2], h36m[4, :2] = joints[0, :2], joints[2, :2], joints[1, :2]
    h36m[:, 2] = 1.0
    np.testing.assert_allclose(to_ep12(h36m, "h36m17")[7, :2], joints[[0, 1, 2], :2].mean(axis=0))


def test_errors():
    with pytest.raises(KeypointFormatError, match="unknown keypoint format 'coco99'"):
        canonical_format("coco99")
    with pytest.raises(KeypointFormatError, match="expects"):
        to_ep12(np.zeros((5, 18, 3)), "coco17")
    assert set(FORMAT_SOURCES) == set(FORMAT_SIZES)
