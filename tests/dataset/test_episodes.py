import dataclasses
import json
import math
import os

import numpy as np
import pytest

from embodied_pose.body import Body, keypoints_from_joints
from embodied_pose.camera import Camera
from embodied_pose.dataset import episodes as ep
from embodied_pose.dataset.augment import MIRROR_PERMUTATION, change_speed
from embodied_pose.dataset.episodes import (
    CameraConfig,
    EpisodeConfig,
    ObservationConfig,
    ShardError,
    config_from_dict,
    config_to_dict,
    corrupt_keypoints,
    episodes_to_arrays,
    generate_episodes,
    generate_shard,
    iter_episodes,
    make_episode,
    read_manifest,
    read_shard,
    sample_episode_camera,
    write_shards,
)
from embodied_pose.demo import demo_clip_path
from embodied_pose.motion.retarget import retarget_file
from embodied_pose.scene import Box, Scene, scene_sdf_without_floor

FIELDS = [f.name for f in dataclasses.fields(ep.Episode)]
QUIET = ObservationConfig(pixel_noise=0.0, noise_fraction=0.0, outlier_rate=0.0, swap_rate=0.0, burst_rate=0.0,
                          confidence="beta", confidence_beta=(50.0, 1.0))


@pytest.fixture(scope="module")
def clips():
    walk = retarget_file(demo_clip_path())  # the CMU walk the package ships: 86 frames at 30 fps
    return [("cmu_02_01", walk), ("cmu_02_01_slow", change_speed(walk, 0.6))]


@pytest.fixture(scope="module")
def episodes(clips):
    return list(generate_episodes(clips, 12, seed=11))


def _same(a: ep.Episode, b: ep.Episode) -> None:
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, np.ndarray):
            assert x.dtype == np.asarray(y).dtype, name
            np.testing.assert_array_equal(x, y, err_msg=name)
        else:
            assert x == y, name


def test_same_seed_same_arrays_and_episodes_differ(clips, episodes):
    again = list(generate_episodes(clips, 12, seed=11))
    a, b = episodes_to_arrays(episodes), episodes_to_arrays(again)
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    other = list(generate_episodes(clips, 2, seed=12))
    assert not np.array_equal(other[0].camera_R, episodes[0].camera_R)
    for first, second in zip(episodes, episodes[1:], strict=False):
        assert not np.array_equal(first.camera_t, second.camera_t)
        assert first.heading != second.heading
    assert [e.index for e in episodes] == list(range(12))
    assert {e.clip for e in episodes} == {"cmu_02_01", "cmu_02_01_slow"}


def test_any_episode_regenerates_alone(clips, episodes):
    alone = list(generate_episodes(clips, 2, seed=11, first_index=5))
    _same(alone[0], episodes[5])
    _same(alone[1], episodes[6])
    arrays = generate_shard(clips, 11, 3, 4)
    expected = episodes_to_arrays(episodes[3:7])
    for key in expected:
        np.testing.assert_array_equal(arrays[key], expected[key], err_msg=key)


def test_episode_contents_and_ranges(episodes):
    cfg = EpisodeConfig()
    sizes = set(cfg.camera.image_sizes)
    for e in episodes:
        T = len(e)
        assert 1 < T <= cfg.frames
        assert e.pose.shape == (T, 75) and e.pose.dtype == np.float32
        assert e.joints.shape == (T, 24, 3) and e.keypoints.shape == (T, 12, 3) and e.clean.shape == (T, 12, 2)
        assert e.occluded.shape == (T, 12) and e.occluded.dtype == bool
        assert e.segment_scale.shape == (24,)
        assert 1.45 <= e.body_height <= 2.0 or e.body_height == pytest.approx(1.5766, abs=1e-3)
        assert 0.8 <= e.speed <= 1.25 and 0.0 <= e.heading < 2 * math.pi
        cam = e.camera()
        assert (cam.width, cam.height) in sizes
        assert 500.0 <= cam.K[0, 0] <= 2000.0 and cam.K[0, 0] == cam.K[1, 1]
        assert 0.5 <= cam.center[2] <= 3.0
        # roll: the image x axis stays within 10 degrees (plus the aim jitter) of horizontal
        assert abs(math.degrees(math.asin(cam.R[0, 2]))) <= 10.0 + 4.0 + 1e-6
        # the ground truth is consistent: joints from the pose on the body
        np.testing.assert_allclose(e.motion().joints(), e.joints, atol=1e-4)
        # exact projections of the 12 keypoints
        clean, _ = cam.project(keypoints_from_joints(e.joints.astype(np.float64)))
        np.testing.assert_allclose(e.clean, clean, atol=1e-2)
        assert e.fps == 30.0
    assert any(e.mirrored for e in episodes) and not all(e.mirrored for e in episodes)


def test_the_person_is_in_view(episodes):
    for e in episodes:
        cam = e.camera()
        inside = cam.in_image(e.clean.astype(np.float64))
        assert inside.mean() >= 0.99
        assert e.in_view == 1.0
        depth = cam.to_camera(e.joints.astype(np.float64))[..., 2]
        assert depth.min() > 0.5


def test_dropout_rule_and_missing_convention(episodes):
    kp = np.concatenate([e.keypoints for e in episodes])
    missing = np.isnan(kp[..., 0])
    assert np.all(np.isnan(kp[..., 1]) == missing)
    assert np.all(kp[missing][:, 2] == 0.0)
    kept = kp[~missing][:, 2]
    assert kept.min() >= 0.1 and kept.max() <= 1.0
    # U[0, 1] confidences: about 10 % dropped by the rule, kept ones uniform above 0.1
    assert 0.09 < missing.mean() < 0.3
    assert abs(np.mean(kept) - 0.55) < 0.03


def test_rooms_in_about_half_and_never_walked_through(clips):
    eps = list(generate_episodes(clips, 30, seed=2, config=EpisodeConfig(frames=40)))
    furnished = [e for e in eps if json.loads(e.scene_json)["primitives"]]
    assert 8 <= len(furnished) <= 22
    for e in furnished:
        scene = e.scene()
        assert len(scene) > 0
        assert scene_sdf_without_floor(scene, e.joints.astype(np.float64)).min() > 0.0
        assert scene_sdf_without_floor(scene, e.camera().center) >= 0.3
    assert all(e.scene() == Scene((), name="empty") for e in eps if e not in furnished)


def test_make_episode_from_a_seed_and_options(clips):
    walk = clips[0][1]
    a = make_episode(walk, 4)
    b = make_episode(walk, 4)
    _same(a, b)
    assert a.seed == 4 and a.index == -1 and a.clip == walk.name
    cfg = EpisodeConfig(frames=20, mirror_probability=1.0, reshape_probability=0.0, room_probability=1.0,
                        speed=(1.0, 1.0), fps=None)
    e = make_episode(walk, 1, cfg, clip_id="x")
    assert len(e) == 20 and e.mirrored and e.clip == "x" and e.speed == 1.0
    assert e.body_height == pytest.approx(walk.body.height)
    np.testing.assert_array_equal(e.segment_scale, walk.body.segment_scale[MIRROR_PERMUTATION])
    assert len(e.scene()) > 0
    long = make_episode(walk, 1, EpisodeConfig(frames=1000, speed=(1.0, 1.0)))
    assert len(long) == len(walk)  # clipped to the clip
    body = Body(1.9, segment_scale=np.full(24, 1.05))
    shaped = make_episode(walk, 3, EpisodeConfig(reshape_probability=1.0, height_range=(1.6, 1.6)), [body])
    assert shaped.body_height == pytest.approx(1.6)
    np.testing.assert_allclose(shaped.segment_scale[1:], 1.05)


def test_weights_pick_the_clip(clips):
    eps = list(generate_episodes(clips, 6, seed=0, config=EpisodeConfig(frames=10), weights=[0.0, 1.0]))
    assert {e.clip for e in eps} == {"cmu_02_01_slow"}
    with pytest.raises(ValueError, match="weights"):
        list(generate_episodes(clips, 1, seed=0, weights=[1.0]))
    with pytest.raises(ValueError, match="no clips"):
        list(generate_episodes([], 1, seed=0))


def test_camera_sampler_keeps_a_long_walk_in_view(clips):
    walk = clips[1][1]
    for seed in range(5):
        cam, frac = sample_episode_camera(walk, np.random.default_rng(seed), None, CameraConfig())
        assert frac == 1.0
        px, depth = cam.project(walk.keypoints())
        assert np.all(cam.in_image(px)) and np.all(depth > 0)


def test_corruption_parts():
    rng = np.random.default_rng(0)
    T = 300
    kp3d = np.zeros((T, 12, 3))
    kp3d[..., 0] = np.linspace(-0.3, 0.3, 12)
    kp3d[..., 2] = np.linspace(0.1, 1.6, 12)
    cam = Camera.look_at([0.0, -5.0, 1.0], [0.0, 0.0, 0.9], 60.0, 1280, 720)
    exact, _ = cam.project(kp3d)
    out, clean, occluded = corrupt_keypoints(kp3d, cam, None, rng, QUIET, 30.0, 1.7)
    np.testing.assert_allclose(clean, exact)
    np.testing.assert_allclose(out[..., :2], exact, atol=1e-9)
    assert not occluded.any()
    # outliers are displaced by 20-200 px
    out, _, _ = corrupt_keypoints(kp3d, cam, None, rng, dataclasses.replace(QUIET, outlier_rate=1.0), 30.0, 1.7)
    d = np.linalg.norm(out[..., :2] - exact, axis=-1)
    assert d.min() >= 20.0 - 1e-6 and d.max() <= 200.0 + 1e-6
    # left/right swaps: some frames show the right wrist where the left one is
    out, _, _ = corrupt_keypoints(kp3d, cam, None, rng, dataclasses.replace(QUIET, swap_rate=2.0), 30.0, 1.7)
    swapped = np.all(np.isclose(out[:, 5, :2], exact[:, 6]), axis=-1)
    assert 0 < swapped.sum() < T
    # bursts remove limbs for a few frames
    out, _, _ = corrupt_keypoints(kp3d, cam, None, rng, dataclasses.replace(QUIET, burst_rate=3.0), 30.0, 1.7)
    assert 0 < np.isnan(out[..., 0]).mean() < 0.5
    # a wall between the camera and the person hides the lower points; most are dropped
    wall = Scene((Box((0.0, -2.5, 0.4), (2.0, 0.05, 0.4)),))
    out, _, occluded = corrupt_keypoints(kp3d, cam, wall, rng, ObservationConfig(), 30.0, 1.7)
    assert occluded[:, 0].all() and not occluded[:, -1].any()
    assert np.isnan(out[occluded][:, 0]).mean() > 0.6
    assert np.isnan(out[~occluded][:, 0]).mean() < 0.3
    # noise grows with the person's size in the image and with low confidence
    noisy, _, _ = corrupt_keypoints(kp3d, cam, None, rng, ObservationConfig(outlier_rate=0.0, swap_rate=0.0), 30.0, 1.7)
    kept = np.isfinite(noisy[..., 0])
    err = np.linalg.norm(noisy[..., :2] - exact, axis=-1)
    low, high = kept & (noisy[..., 2] < 0.4), kept & (noisy[..., 2] > 0.8)
    assert err[low].mean() > 1.3 * err[high].mean()


def test_config_round_trip():
    cfg = EpisodeConfig(frames=90, camera=CameraConfig(image_sizes=((640, 480),)), room_probability=0.3)
    back = config_from_dict(json.loads(json.dumps(config_to_dict(cfg))))
    assert back == cfg
    assert config_from_dict(config_to_dict(EpisodeConfig())) == EpisodeConfig()
    with pytest.raises(ValueError, match="unknown field"):
        config_from_dict({"frame": 3})
    with pytest.raises(ValueError, match="confidence"):
        EpisodeConfig(observation=ObservationConfig(confidence="normal"))


def test_shards_round_trip_exactly(tmp_path, episodes):
    cfg = EpisodeConfig()
    paths = write_shards(episodes, tmp_path / "eps", shard_size=5, config=cfg, seed=11, extra={"split": "train"})
    assert [p.name for p in paths] == ["shard_00000.npz", "shard_00001.npz", "shard_00002.npz"]
    manifest = read_manifest(tmp_path / "eps")
    assert manifest["count"] == 12 and manifest["frames"] == sum(len(e) for e in episodes)
    assert [s["count"] for s in manifest["shards"]] == [5, 5, 2]
    assert [s["first_index"] for s in manifest["shards"]] == [0, 5, 10]
    assert manifest["seed"] == 11 and manifest["split"] == "train"
    assert config_from_dict(manifest["config"]) == cfg
    back = list(iter_episodes(tmp_path / "eps"))
    assert len(back) == 12
    for a, b in zip(episodes, back, strict=True):
        _same(a, b)
    assert [p.name for p in (tmp_path / "eps").iterdir() if p.name.startswith(".")] == []  # no temporary files
    with np.load(paths[0], allow_pickle=False) as data:  # plain arrays, no pickle
        assert data["episode_start"].tolist()[0] == 0 and len(data["episode_start"]) == 6
    # the same episodes give the same bytes (what split work across processes relies on)
    again = write_shards(episodes, tmp_path / "again", shard_size=5, config=cfg, seed=11)
    assert [p.read_bytes() for p in again] == [p.read_bytes() for p in paths]
    assert [s["sha256"] for s in read_manifest(tmp_path / "again")["shards"]] == [
        s["sha256"] for s in manifest["shards"]]


def test_manifest_is_written_last_and_only_when_complete(tmp_path, episodes, monkeypatch):
    out = tmp_path / "eps"
    replaced: list[str] = []
    real_replace = os.replace

    def recording_replace(src, dst):
        replaced.append(os.path.basename(dst))
        real_replace(src, dst)

    monkeypatch.setattr(os, "replace", recording_replace)
    write_shards(episodes[:4], out, shard_size=2)
    assert replaced == ["shard_00000.npz", "shard_00001.npz", "manifest.json"]

    def interrupted():
        yield from episodes[:3]
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_shards(interrupted(), out, shard_size=2)  # rewriting the folder, interrupted
    assert not (out / "manifest.json").exists()
    with pytest.raises(ShardError, match="no manifest"):
        list(iter_episodes(out))


def test_truncated_or_foreign_shard_names_the_file(tmp_path, episodes):
    paths = write_shards(episodes[:3], tmp_path / "eps", shard_size=3)
    data = paths[0].read_bytes()
    paths[0].write_bytes(data[: len(data) // 2])
    with pytest.raises(ShardError, match="shard_00000.npz.*truncated or corrupt"):
        read_shard(paths[0])
    with pytest.raises(ShardError, match="shard_00000.npz"):
        list(iter_episodes(tmp_path / "eps"))
    other = tmp_path / "other.npz"
    np.savez(other, pose=np.zeros((2, 75)))
    with pytest.raises(ShardError, match="other.npz: not an episode shard"):
        read_shard(other)
    with pytest.raises(ShardError, match="no such episode shard"):
        read_shard(tmp_path / "missing.npz")


def test_episode_helpers(episodes):
    e = episodes[0]
    seq = e.keypoint_sequence()
    assert seq.format == "ep12" and seq.fps == e.fps and (seq.width, seq.height) == e.image_size
    body = e.body()
    assert body.height == e.body_height and body.mass == e.body_mass
    assert isinstance(e.camera(), Camera)
