"""Shared test set-up. Importing the package first lets it choose MuJoCo's offscreen OpenGL backend (EGL on a
display-less Linux) before any test module imports mujoco."""

import importlib.util
import os
import sys
from pathlib import Path

import pytest

import embodied_pose  # noqa: F401

# Ray (tests/ray_cluster.py) binds to 127.0.0.1 only when this is set before it is imported
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")


@pytest.fixture(scope="session")
def ray_address():
    """The address of a local Ray head on 127.0.0.1, started once for the session (skips without Ray)."""
    if importlib.util.find_spec("ray") is None:
        pytest.skip("Ray is not installed (the [scale] extra)")
    sys.path.insert(0, str(Path(__file__).parent))
    from ray_cluster import local_ray_head

    with local_ray_head() as address:
        yield address


@pytest.fixture(scope="session")
def office_walk():
    """(scene, motion, camera, keypoints (T, 12, 3)): the shipped CMU walk in the office, seen by a sampled camera
    with the default synthetic corruption (seed 2)."""
    import numpy as np

    from embodied_pose.demo import demo_clip_path
    from embodied_pose.motion.placement import place_in_scene
    from embodied_pose.motion.retarget import retarget_file
    from embodied_pose.observe.synthetic import sample_camera, synthesize
    from embodied_pose.scene import builtin_scene

    scene = builtin_scene("office")
    motion = place_in_scene(retarget_file(demo_clip_path()), scene)
    camera, _ = sample_camera(motion, np.random.default_rng(2), scene)
    kp = synthesize(motion, camera, scene, seed=2).keypoints.ep12()
    return scene, motion, camera, kp


@pytest.fixture(scope="session")
def office_result(office_walk):
    """(scene, camera, result): the estimator's result (auto init, physics, default policy) on `office_walk`'s
    keypoints, with only the height given; what `export` and the report's 3D view get from a run."""
    from embodied_pose.body.skeleton import Body
    from embodied_pose.estimator import estimate_sequence

    scene, motion, camera, kp = office_walk
    result = estimate_sequence(kp, camera, scene, Body(motion.body.height), fps=motion.fps, init="auto")
    return scene, camera, result


@pytest.fixture(scope="session")
def chromium_executable():
    """The Debian chromium's path (skips without it; fails under EMBODIED_POSE_REQUIRE_TOOLS=1, see tests/tools.py)."""
    sys.path.insert(0, str(Path(__file__).parent))
    from tools import chromium_path

    return chromium_path()


@pytest.fixture(scope="session")
def gltf_validator():
    """(node, the gltf-validator package folder) from web/ (skips or fails like `chromium_executable`)."""
    sys.path.insert(0, str(Path(__file__).parent))
    from tools import node_with_gltf_validator

    return node_with_gltf_validator()


@pytest.fixture(scope="session")
def walk_library(tmp_path_factory):
    """A motion library of four copies of the shipped CMU walk (people 'anna' ... 'dan'), built once."""
    import shutil

    from embodied_pose.dataset.library import MotionLibrary, build_library
    from embodied_pose.parallel import ExecutorConfig

    walk = Path(embodied_pose.__file__).parent / "data" / "mocap" / "cmu_02_01_walk.bvh"
    root = tmp_path_factory.mktemp("mocap")
    (root / "mine").mkdir()
    for name in ("anna_walk.bvh", "ben_walk.bvh", "cleo_walk.bvh", "dan_walk.bvh"):
        shutil.copy(walk, root / "mine" / name)
    lib = tmp_path_factory.mktemp("lib")
    build_library([root / "mine"], lib, executor=ExecutorConfig(workers=1), progress=False)
    library = MotionLibrary(lib)
    assert library.clips("train")
    return library
