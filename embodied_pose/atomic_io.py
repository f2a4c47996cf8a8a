"""Files written whole or not at all, and npz archives whose bytes depend only on their arrays.

`interrupts_deferred` holds Ctrl-C back while a finished result is written, so a late interrupt cannot lose it.

Every writer goes to a temporary name in the target's folder and renames it when complete
(``os.replace`` is atomic on one file system), so a reader, an interrupt or a full disk leaves the old
file or the new one, never half of one. ``npz_bytes`` fixes the zip entries' timestamps, so the same
arrays give the same bytes on every machine and backend (numpy's own ``savez`` stamps the current time).
"""

from __future__ import annotations

import io
import json
import os
import signal
import tempfile
import zipfile
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["interrupts_deferred", "new_file_mode", "npz_bytes", "write_bytes_atomic", "write_npz_atomic",
           "write_text_atomic", "write_json_atomic"]

_EPOCH = (1980, 1, 1, 0, 0, 0)  # the earliest date a zip entry can carry


def npz_bytes(arrays: Mapping[str, Any], *, compress: bool = True) -> bytes:
    """An npz archive (readable by ``np.load``) of ``arrays`` with fixed timestamps. -> bytes"""
    buf = io.BytesIO()
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(buf, "w", compression=method) as zf:
        for name, value in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_EPOCH)
            info.compress_type = method
            info.external_attr = 0o644 << 16
            member = io.BytesIO()
            np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)
            zf.writestr(info, member.getvalue())
    return buf.getvalue()


def _umask() -> int:
    """The process's umask (reading it means setting it, so it is set straight back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def new_file_mode() -> int:
    """The permissions a newly created file gets here (0o666 less the umask); mkstemp's files need them."""
    return 0o666 & ~_umask()


def write_bytes_atomic(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder (created if needed). -> path"""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        os.fchmod(fd, new_file_mode())  # mkstemp makes 0600; a written file gets the usual permissions
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_text_atomic(path: str | Path, text: str) -> Path:
    """UTF-8 text, written atomically. -> path"""
    return write_bytes_atomic(path, text.encode("utf-8"))


def write_json_atomic(path: str | Path, data: Any) -> Path:
    """Indented strict JSON (NaN and infinities as null), written atomically. -> path"""
    from embodied_pose.json_output import json_ready

    return write_text_atomic(path, json.dumps(json_ready(data), indent=2, allow_nan=False) + "\n")


def write_npz_atomic(path: str | Path, arrays: Mapping[str, Any], *, compress: bool = True) -> Path:
    """An npz archive of ``arrays`` (see :func:`npz_bytes`), written atomically. -> path"""
    return write_bytes_atomic(path, npz_bytes(arrays, compress=compress))


@contextmanager
def interrupts_deferred() -> Iterator[list[int]]:
    """Hold Ctrl-C back while a result is saved (the work is done: losing it to a late interrupt helps nobody);
    the list it yields holds the signals that came, for the caller to act on afterwards."""
    came: list[int] = []
    try:
        previous = signal.signal(signal.SIGINT, lambda signum, frame: came.append(signum))
    except ValueError:  # not the main thread: nothing to hold back
        yield came
        return
    try:
        yield came
    finally:
        signal.signal(signal.SIGINT, previous)
