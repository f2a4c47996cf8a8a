"""The episode preview: one row per episode, the camera view and the room from above."""

from __future__ import annotations

import numpy as np
import pytest

from embodied_pose.dataset.episodes import EpisodeConfig, generate_episodes
from embodied_pose.demo import demo_clip_path
from embodied_pose.motion.retarget import retarget_file
from embodied_pose.render.episode_preview import PREVIEW_DPI, write_episode_preview

matplotlib_image = pytest.importorskip("matplotlib.image")


@pytest.fixture(scope="module")
def episodes():
    walk = retarget_file(demo_clip_path())
    config = EpisodeConfig(frames=40, room_probability=1.0)
    return list(generate_episodes([("walk", walk)], 2, seed=5, config=config))


def test_preview_draws_a_row_per_episode(episodes, tmp_path):
    path = write_episode_preview(episodes, tmp_path / "preview.png")
    img = matplotlib_image.imread(path)
    assert img.shape[0] == pytest.approx(2 * 1.1 * 4.2 * PREVIEW_DPI, abs=2)
    assert img.shape[1] == pytest.approx(2.3 * 4.2 * PREVIEW_DPI, abs=2)
    # the furniture's brown and the keypoints' colours are on the page, not a blank figure
    rgb = img[..., :3]
    brown = (np.abs(rgb - np.array([0xC8, 0xA2, 0x7A]) / 255).max(axis=-1) < 0.08).mean()
    assert brown > 0.002
    one = write_episode_preview(episodes[:1], tmp_path / "one.png")
    assert matplotlib_image.imread(one).shape[0] < img.shape[0]
    assert not list(tmp_path.glob("*.part"))


def test_no_episodes_is_an_error(tmp_path):
    with pytest.raises(ValueError, match="no episodes"):
        write_episode_preview([], tmp_path / "x.png")
