"""Built-in scenes: names, realistic placement, a free origin region."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from embodied_pose.scene import (
    BUILTIN_SCENES,
    Box,
    SceneError,
    builtin_scene,
    load_scene,
    save_scene,
    scene_sdf_without_floor,
)

FURNISHED = [name for name in BUILTIN_SCENES if name != "empty"]


def test_names() -> None:
    assert BUILTIN_SCENES == ("empty", "office", "living_room", "library", "step")
    for name in BUILTIN_SCENES:
        scene = builtin_scene(name)
        assert scene.name == name and scene.floor
        assert load_scene(name) == scene
    assert builtin_scene("empty").primitives == ()
    with pytest.raises(SceneError, match=r"unknown built-in scene 'attic'; valid names: empty, office, living_room"):
        builtin_scene("attic")


@pytest.mark.parametrize("name", FURNISHED)
def test_origin_region_is_free(name: str) -> None:
    # every point of the vertical axis up to 2.5 m is at least 1 m from all furniture, i.e. the
    # cylinder of radius 1 m around (0, 0) is free
    z = np.arange(0.0, 2.5001, 0.01)
    axis = np.stack([np.zeros_like(z), np.zeros_like(z), z], axis=1)
    assert scene_sdf_without_floor(builtin_scene(name), axis).min() >= 1.0


@pytest.mark.parametrize("name", FURNISHED)
def test_furniture_is_near_and_on_the_floor(name: str) -> None:
    scene = builtin_scene(name)
    lo, hi = scene.bounds()
    assert np.all(np.abs(lo[:2]) <= 3.0) and np.all(np.abs(hi[:2]) <= 3.0)
    assert lo[2] == pytest.approx(0.0, abs=1e-9)  # something stands on the floor
    assert hi[2] <= 2.2
    for prim in scene.primitives:
        assert prim.aabb()[0][2] >= -1e-9, prim.name  # nothing sinks into the floor
        assert prim.name  # every part is labelled


def named(name: str, prefix: str) -> list[Box]:
    return [p for p in builtin_scene(name).primitives if p.name and p.name.startswith(prefix)]  # type: ignore[misc]


def test_realistic_dimensions() -> None:
    (desk_top,) = named("office", "desk_top")
    assert desk_top.aabb()[1][2] == pytest.approx(0.75)
    (seat,) = named("office", "chair_seat")
    assert 0.42 <= seat.aabb()[1][2] <= 0.5
    (sofa_seat,) = named("living_room", "sofa_seat")
    assert 0.38 <= sofa_seat.aabb()[1][2] <= 0.48
    (coffee,) = named("living_room", "coffee_table_top")
    assert 0.35 <= coffee.aabb()[1][2] <= 0.5
    shelves = named("library", "bookshelf")
    assert len(shelves) == 3 and all(1.8 <= s.aabb()[1][2] <= 2.2 for s in shelves)
    assert len(named("library", "table_top")) == 1
    assert len({p.name.split("_")[0] for p in named("library", "chair")}) == 3  # three chairs


def test_step_can_be_stood_on() -> None:
    (step,) = builtin_scene("step").primitives
    assert isinstance(step, Box)
    lo, hi = step.aabb()
    assert 0.15 <= hi[2] <= 0.20 and lo[2] == pytest.approx(0.0)
    assert hi[0] - lo[0] >= 0.6 and hi[1] - lo[1] >= 0.6  # room for both feet


@pytest.mark.parametrize("name", BUILTIN_SCENES)
def test_builtins_round_trip_through_json(tmp_path: Path, name: str) -> None:
    path = tmp_path / f"{name}.json"
    save_scene(builtin_scene(name), path)
    assert load_scene(path) == builtin_scene(name)


def test_rotated_furniture_parts_follow_the_yaw_matrix():
    from embodied_pose.scene import builtin, yaw_matrix

    assert not hasattr(builtin, "_rotate_xy")  # the yaw rotation is written once, in primitives
    yaw = 0.7
    box = builtin._placed_box((1.0, -2.0), yaw, (0.3, 0.1, 0.4), (0.1, 0.1, 0.1), "part")
    # a rotation about z keeps the height: the centre is the origin plus the rotated local offset
    np.testing.assert_allclose(box.center, np.array([1.0, -2.0, 0.0]) + yaw_matrix(yaw) @ [0.3, 0.1, 0.4], atol=1e-15)
    assert box.yaw == yaw
