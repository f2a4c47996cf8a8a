"""Writing figures as strict JSON: NaN and infinities become null, numpy scalars and arrays plain numbers."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np


def json_ready(value: Any) -> Any:
    """A copy of nested dicts/lists/tuples/numpy values that `json.dumps(allow_nan=False)` accepts."""
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_ready(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_ready(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json(path: str | Path, data: Any) -> None:
    """Write `data` as indented strict JSON (NaN -> null), creating the parent folder; whole or not at all."""
    from embodied_pose.atomic_io import write_text_atomic

    write_text_atomic(path, json.dumps(json_ready(data), indent=2, allow_nan=False))
