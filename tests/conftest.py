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
