import re

import numpy as np
import pytest

from embodied_pose.body import Body
from embodied_pose.dataset.rooms import FURNITURE, Footprint, RoomConfig, build_piece, motion_footprint, random_room
from embodied_pose.motion.motion import Motion
from embodied_pose.scene import Box, Cylinder, Scene, scene_sdf_without_floor


def _walk(T: int = 90, fps: float = 30.0) -> Motion:
    """Walks 3.6 m along +x with the arms swinging, turning a little."""
    body = Body(1.8)
    t = np.arange(T) / fps
    pose = np.zeros((T, 75))
    pose[:, 0] = 1.2 * t - 1.8
    pose[:, 1] = 0.3 * np.sin(t)
    pose[:, 2] = body.offsets[0, 2]
    pose[:, 5] = 0.2 * np.sin(t)
    pose[:, 6 + 3 * 15 + 0] = -1.2  # arms lowered
    pose[:, 6 + 3 * 16 + 0] = 1.2
    pose[:, 6 + 3 * 15 + 1] = 0.5 * np.sin(2 * np.pi * t)
    pose[:, 6 + 3 * 0 + 1] = 0.4 * np.sin(2 * np.pi * t)
    pose[:, 6 + 3 * 1 + 1] = -0.4 * np.sin(2 * np.pi * t)
    return Motion(pose, fps, body, "walk")


def _piece_of(name: str) -> str:
    """'dining_chair0_seat' -> 'dining_chair0'"""
    return re.match(r"(.*?\d+)_", name).group(1)


def _box_samples(prim) -> np.ndarray:
    """Points filling a primitive (a 5 x 5 x 5 grid in its local frame). -> (125, 3)"""
    g = np.linspace(-1.0, 1.0, 5)
    local = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    if isinstance(prim, Box):
        local = local * np.asarray(prim.half_size)
    else:
        local = local * np.array([prim.radius / np.sqrt(2), prim.radius / np.sqrt(2), prim.half_height])
    return local @ prim.rotation().T + np.asarray(prim.center)


def test_same_rng_same_room_and_rooms_differ():
    a = random_room(np.random.default_rng(5))
    b = random_room(np.random.default_rng(5))
    c = random_room(np.random.default_rng(6))
    assert a == b
    assert a != c
    assert a.floor and len(a) > 0


def test_every_kind_builds_on_the_floor_at_realistic_heights():
    rng = np.random.default_rng(0)
    for kind in FURNITURE:
        piece = build_piece(kind, rng, (1.0, -2.0), 0.7, index=3)
        assert piece.primitives and all(p.name.startswith(f"{kind}3_") for p in piece.primitives)
        lo = np.min([p.aabb()[0] for p in piece.primitives], axis=0)
        hi = np.max([p.aabb()[1] for p in piece.primitives], axis=0)
        assert lo[2] >= -1e-9 and abs(lo[2]) < 1e-9, kind  # stands on the floor
        assert 0.2 <= hi[2] <= 2.05, kind
        assert np.all(hi[:2] - lo[:2] < 2.6), kind
        centre = 0.5 * (lo[:2] + hi[:2])
        assert np.linalg.norm(centre - [1.0, -2.0]) < 0.3, kind
    assert isinstance(build_piece("stool", rng, (0, 0), 0.0).primitives[0], Cylinder)
    with pytest.raises(ValueError, match="unknown furniture kind"):
        build_piece("piano", rng, (0, 0), 0.0)
    with pytest.raises(ValueError, match="unknown furniture kind"):
        random_room(rng, RoomConfig(kinds=("chair",)))


def test_pieces_do_not_overlap():
    for seed in range(10):
        scene = random_room(np.random.default_rng(seed), RoomConfig(pieces=(6, 6), extent=2.5))
        names = sorted({_piece_of(p.name) for p in scene.primitives})
        for name in names:
            mine = [p for p in scene.primitives if _piece_of(p.name) == name]
            others = Scene(tuple(p for p in scene.primitives if _piece_of(p.name) != name))
            if not len(others):
                continue
            points = np.concatenate([_box_samples(p) for p in mine])
            assert scene_sdf_without_floor(others, points).min() > 0.2, (seed, name)


def test_furniture_stays_out_of_the_footprint():
    motion = _walk()
    joints = motion.joints()
    footprint = motion_footprint(motion)
    assert footprint.points.shape == (47 * 46, 2)
    counts = []
    for seed in range(12):
        scene = random_room(np.random.default_rng(seed), keep_out=footprint)
        counts.append(len(scene))
        if len(scene):
            # every joint of every frame (feet included) is outside the furniture, by the body radius
            assert scene_sdf_without_floor(scene, joints).min() > footprint.radius[0], seed
            # and the furniture is near the path, where it matters
            d = np.linalg.norm(np.array([p.center for p in scene.primitives])[:, None, :2]
                               - joints[None, :, 0, :2], axis=-1).min(axis=1)
            assert np.median(d) < 3.5
    assert np.mean(counts) > 5  # rooms are furnished, not emptied by the footprint


def test_a_crowded_footprint_keeps_pieces_outside_it():
    # a person standing everywhere in an 8 m square: pieces only fit around its edge
    g = np.linspace(-4, 4, 41)
    points = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    scene = random_room(np.random.default_rng(0), RoomConfig(spread=(0.0, 0.5)),
                        keep_out=Footprint(points, np.full(len(points), 0.2)))
    assert len(scene) > 0
    inside = np.array([[x, y, 0.3] for x in g[1:-1:3] for y in g[1:-1:3]])
    assert scene_sdf_without_floor(scene, inside).min() > 0.3
    for prim in scene.primitives:
        lo, hi = prim.aabb()
        assert max(abs(lo[0]), abs(lo[1]), abs(hi[0]), abs(hi[1])) > 4.2


def test_without_footprint_pieces_lie_in_the_extent():
    scene = random_room(np.random.default_rng(2), RoomConfig(extent=2.0, pieces=(4, 4)))
    lo, hi = scene.bounds()
    assert np.all(lo[:2] > -4.0) and np.all(hi[:2] < 4.0)


def _stool_file() -> Scene:
    """A furniture file as MuJoCo MPC writes them: off the origin, its cylinder half sunk into the floor."""
    return Scene((Cylinder((0.4, -0.3, 0.0), radius=0.2, half_height=0.3, name="seat"),
                  Box((0.4, -0.3, 0.35), (0.25, 0.1, 0.05), name="rail")), name="stool file")


def test_furniture_files_are_centred_stood_on_the_floor_and_placed_turned():
    from embodied_pose.dataset.rooms import furniture_json, place_furniture

    text = furniture_json(_stool_file())
    piece = place_furniture(text, (2.0, 1.0), np.pi / 2, index=3)
    assert [p.name for p in piece.primitives] == ["stool_file3_0", "stool_file3_1"]
    seat, rail = piece.primitives
    np.testing.assert_allclose(seat.center, [2.0, 1.0, 0.3], atol=1e-12)  # lifted by the 0.3 m it was sunk
    lo, hi = rail.aabb()
    np.testing.assert_allclose([hi[0] - lo[0], hi[1] - lo[1]], [0.2, 0.5], atol=1e-9)  # turned by 90 deg
    assert piece.half == pytest.approx((0.25, 0.2))
    with pytest.raises(ValueError, match="no primitives"):
        furniture_json(Scene((), name="empty"))


def test_rooms_of_furniture_files_keep_off_the_path():
    from embodied_pose.dataset.rooms import furniture_json

    walk = _walk()
    fp = motion_footprint(walk)
    cfg = RoomConfig(kinds=(), furniture=(furniture_json(_stool_file()),), pieces=(4, 4))
    scene = random_room(np.random.default_rng(2), cfg, keep_out=fp)
    assert len(scene.primitives) >= 4 and all(p.name.startswith("stool_file") for p in scene.primitives)
    joints = walk.joints()
    assert scene_sdf_without_floor(scene, joints.reshape(-1, 3)).min() > 0.0
    with pytest.raises(ValueError, match="needs 1 entries"):
        random_room(np.random.default_rng(0), RoomConfig(kinds=(), furniture=cfg.furniture, weights=(1.0, 2.0)))
