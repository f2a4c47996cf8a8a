"""Reading the shipped networks' weights files: one npz without pickles, a format name and a version, arrays
checked by name and shape. Every problem is one line naming the file and the field."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def read_npz(path: str | Path, what: str, error: type[ValueError]) -> dict[str, np.ndarray]:
    """Every array of an npz file; `error` with one line when it is missing or unreadable. what: e.g. 'policy'."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except FileNotFoundError:
        raise error(f"{path}: no such {what} weights file") from None
    except Exception as exc:  # noqa: BLE001 (any unreadable file gets the same one line)
        raise error(f"{path}: not a readable npz {what} weights file ({type(exc).__name__})") from None


def check_header(content: dict[str, np.ndarray], source: str, fmt: str, version: int, error: type[ValueError]) -> None:
    """Refuse a file whose 'format' or 'version' field is not `fmt` / `version`."""
    found = str(content.get("format", ""))
    if found != fmt:
        raise error(f"{source}: field 'format' is {found!r}, not {fmt!r}")
    found_version = int(content.get("version", -1))
    if found_version != version:
        raise error(f"{source}: field 'version' is {found_version}, this code reads version {version}")


def checked_arrays(content: dict[str, np.ndarray], shapes: dict[str, tuple[int, ...]], source: str,
                   error: type[ValueError]) -> dict[str, np.ndarray]:
    """The named arrays as float32, each present, of its shape and finite."""
    arrays = {}
    for name, shape in shapes.items():
        if name not in content:
            raise error(f"{source}: field {name!r} is missing")
        a = np.asarray(content[name])
        if a.shape != shape:
            raise error(f"{source}: field {name!r} has shape {a.shape}, the architecture needs {shape}")
        if a.dtype.kind != "f" or not np.all(np.isfinite(a)):
            raise error(f"{source}: field {name!r} is not finite floating point")
        arrays[name] = a.astype(np.float32)
    return arrays


def json_field(content: dict[str, np.ndarray], name: str, source: str, error: type[ValueError],
               required: bool = True) -> dict:
    """A JSON object stored as a 0-d string array; {} when absent and not required."""
    if name not in content:
        if required:
            raise error(f"{source}: field {name!r} is missing")
        return {}
    try:
        value = json.loads(str(content[name]))
    except ValueError:
        raise error(f"{source}: field {name!r} is not JSON") from None
    if not isinstance(value, dict):
        raise error(f"{source}: field {name!r} is not a JSON object")
    return value


def file_arrays(fmt: str, version: int, architecture: dict, training: dict,
                arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Everything a weights file holds: the header fields, then the arrays as float32."""
    out = {"format": np.array(fmt), "version": np.array(version),
           "architecture": np.array(json.dumps(architecture)), "training": np.array(json.dumps(training))}
    out.update({k: np.asarray(v, dtype=np.float32) for k, v in arrays.items()})
    return out
