"""TRC export: OpenSim's header, markers in OpenSim's axes, unobserved frames as missing markers."""

from __future__ import annotations

import numpy as np

from embodied_pose.export.axes import Z_UP_TO_Y_UP
from embodied_pose.export.trc import TRC_MARKERS, trc_text


def _read_trc(text: str) -> tuple[list[list[str]], np.ndarray]:
    """A reader by OpenSim's rules: 5 header lines, data after them (blank lines skipped), empty field = NaN."""
    lines = text.split("\n")
    header = [line.split("\t") for line in lines[:5]]
    rows = [line.split("\t") for line in lines[5:] if line.strip()]
    data = np.array([[float(v) if v else np.nan for v in row] for row in rows])
    return header, data


def test_header_fields_and_marker_positions(office_result):
    _, _, result = office_result
    header, data = _read_trc(trc_text(result.joints, result.keypoints3d, result.fps_input, name="walk.trc"))
    assert header[0][:3] == ["PathFileType", "4", "(X/Y/Z)"] and header[0][3] == "walk.trc"
    fields = dict(zip(header[1], header[2], strict=True))
    assert fields["NumFrames"] == str(len(result)) and fields["NumMarkers"] == str(len(TRC_MARKERS))
    assert fields["Units"] == "m" and float(fields["DataRate"]) == result.fps_input
    assert fields["OrigDataStartFrame"] == "1"
    names = [n for n in header[3][2:] if n]
    assert names == list(TRC_MARKERS) and header[4][2:5] == ["X1", "Y1", "Z1"]
    assert data.shape == (len(result), 2 + 3 * len(TRC_MARKERS))
    np.testing.assert_array_equal(data[:, 0], np.arange(1, len(result) + 1))
    np.testing.assert_allclose(data[:, 1], np.arange(len(result)) / result.fps_input, atol=1e-6)
    markers = data[:, 2:].reshape(len(result), -1, 3)
    want = np.concatenate([result.joints, result.keypoints3d], axis=1) @ Z_UP_TO_Y_UP.T
    np.testing.assert_allclose(markers, want, atol=1e-6)
    assert markers[:, :, 1].min() > -0.1  # y up: the body stands on the floor


def test_unobserved_frames_are_missing_markers(office_result):
    _, _, result = office_result
    missing = np.zeros(len(result), bool)
    missing[[3, 4, 40]] = True
    _, data = _read_trc(trc_text(result.joints, result.keypoints3d, result.fps_input, missing=missing))
    assert len(data) == len(result)  # the frames stay, numbered, with their time
    empty = np.isnan(data[:, 2:]).all(axis=1)
    np.testing.assert_array_equal(empty, missing)
    assert not np.isnan(data[:, :2]).any()
