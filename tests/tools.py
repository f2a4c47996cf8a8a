"""External tools some tests need: the Debian chromium (the report's 3D view) and web/'s glTF validator.

Where a tool is missing the test is skipped, except under ``EMBODIED_POSE_REQUIRE_TOOLS=1`` (set by
``.ci/run``, which installs them), where it fails: CI must not pass by skipping them.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
GLTF_VALIDATOR = ROOT / "web" / "node_modules" / "gltf-validator"


def require(available: bool, what: str) -> None:
    """Skip (locally) or fail (in CI) a test whose tool is missing."""
    if available:
        return
    if os.environ.get("EMBODIED_POSE_REQUIRE_TOOLS") == "1":
        pytest.fail(f"{what} is required here (EMBODIED_POSE_REQUIRE_TOOLS=1) but missing")
    pytest.skip(f"{what} is not installed")


def chromium_path() -> str:
    """The chromium executable (skip or fail when there is none)."""
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    require(path is not None, "chromium (Debian package 'chromium')")
    return str(path)


def node_with_gltf_validator() -> tuple[str, Path]:
    """(node executable, the gltf-validator package folder) (skip or fail when either is missing)."""
    node = shutil.which("node")
    require(node is not None and GLTF_VALIDATOR.is_dir(), "node with web/'s gltf-validator (npm ci in web/)")
    return str(node), GLTF_VALIDATOR
