"""Checks of the files and folders a command will write, made before any work starts.

A read-only folder, an output that would overwrite one of the command's inputs, or a folder where a file is
expected are refused at once (one line naming the option and the path), not after minutes of estimating.
An output that exists and will be replaced is reported, so nobody loses a result without a word.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

__all__ = ["OutputPathError", "check_output_file", "check_output_folder"]


class OutputPathError(ValueError):
    """An output path cannot be written; the message names the option and the path."""


def _same(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve()
    except OSError:
        return False


def _writable_folder(folder: Path, option: str, path: Path) -> None:
    """The nearest existing ancestor of `folder` must be a writable folder (the rest is created later)."""
    probe = folder
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise OutputPathError(f"{option} {path}: {probe} is a file, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise OutputPathError(f"{option} {path}: cannot write into {probe} (permission denied)")


def check_output_file(path: str | Path, option: str, inputs: Iterable[str | Path | None] = ()) -> str | None:
    """Refuse an output file that cannot be written or that names an input.

    -> a note when the file exists and will be replaced, else None. Raises OutputPathError.
    """
    path = Path(path)
    for given in inputs:
        if given is not None and _same(path, Path(given)):
            raise OutputPathError(f"{option} {path}: that is an input of this command; choose another file")
    if path.is_dir():
        raise OutputPathError(f"{option} {path}: is a folder, expected a file")
    _writable_folder(path.parent if str(path.parent) else Path("."), option, path)
    if path.exists():
        if not os.access(path, os.W_OK) and not os.access(path.parent, os.W_OK):
            raise OutputPathError(f"{option} {path}: exists and cannot be replaced (permission denied)")
        return f"{path} exists and will be replaced"
    return None


def check_output_folder(path: str | Path, option: str, inputs: Iterable[str | Path | None] = ()) -> None:
    """Refuse an output folder that is a file, cannot be written, or is (or holds) an input. Raises OutputPathError."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputPathError(f"{option} {path}: is a file, expected a folder")
    for given in inputs:
        if given is not None and _same(path, Path(given)):
            raise OutputPathError(f"{option} {path}: that is an input of this command; choose another folder")
    _writable_folder(path, option, path)
    if path.is_dir() and not os.access(path, os.W_OK | os.X_OK):
        raise OutputPathError(f"{option} {path}: cannot write into it (permission denied)")
