"""A local Ray head on loopback for the tests that run work through Ray (`ray start --head`, stopped after)."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from embodied_pose.parallel import temporary_environ

#: Makes Ray use 127.0.0.1 as the node address (by default it picks the machine's outward interface).
LOOPBACK_ENV = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", "RAY_USAGE_STATS_ENABLED": "0"}


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _ray_cli() -> str:
    exe = Path(sys.executable).with_name("ray")
    return str(exe) if exe.exists() else (shutil.which("ray") or "ray")


#: the `ray start --block` process of each running head, by address (stop_head ends one early)
_HEADS: dict[str, subprocess.Popen] = {}


def _end_group(proc: subprocess.Popen) -> None:
    for sig, wait_s in ((signal.SIGTERM, 3), (signal.SIGKILL, 10)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=wait_s)
            return
        except subprocess.TimeoutExpired:
            continue


def stop_head(address: str) -> None:
    """End a head of local_ray_head before its block closes (as a cluster that dies under a run)."""
    proc = _HEADS.pop(address, None)
    if proc is not None:
        _end_group(proc)


def _wait_for_port(port: int, proc: subprocess.Popen, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"ray start exited with {proc.returncode} before the head came up")
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.2)
    raise RuntimeError(f"the Ray head did not listen on 127.0.0.1:{port} within {timeout:.0f} s")


@contextmanager
def local_ray_head(num_cpus: int = 2) -> Iterator[str]:
    """Start a Ray head bound to 127.0.0.1 and yield its address 'HOST:PORT'; stop it afterwards.

    `ray start --block` runs in its own process group, which is ended at the close: only this head's
    processes stop (`ray stop` would stop every Ray cluster on the machine)."""
    port = _free_port()
    # the workers import the tests' task modules (tests/parallel_tasks.py) by name
    tests_dir = str(Path(__file__).parent)
    env = {**os.environ, **LOOPBACK_ENV,
           "PYTHONPATH": os.pathsep.join(p for p in (tests_dir, os.environ.get("PYTHONPATH", "")) if p)}
    # its own temp folder: the machine's /tmp/ray/ray_current_cluster (what `--ray-address auto` reads) is
    # left alone, and nothing of this head outlives it
    temp_dir = tempfile.mkdtemp(prefix="ray")
    cmd = [_ray_cli(), "start", "--head", "--block", f"--port={port}", "--node-ip-address=127.0.0.1",
           f"--num-cpus={num_cpus}", "--include-dashboard=false", "--disable-usage-stats",
           "--object-store-memory=200000000", f"--temp-dir={temp_dir}"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        _wait_for_port(port, proc, 120.0)
        _HEADS[f"127.0.0.1:{port}"] = proc
        with temporary_environ(LOOPBACK_ENV):
            yield f"127.0.0.1:{port}"
    finally:
        _HEADS.pop(f"127.0.0.1:{port}", None)
        _end_group(proc)
        shutil.rmtree(temp_dir, ignore_errors=True)
