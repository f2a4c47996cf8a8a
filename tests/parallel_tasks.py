"""Module-level task functions for tests/test_parallel.py (worker processes import them by name)."""

from __future__ import annotations

import os


def scaled(shared: dict, item: int) -> tuple[int, int]:
    """item * shared['factor'], and the worker's BLAS thread setting."""
    if item < 0:
        raise ValueError(f"negative item {item}")
    return item * shared["factor"], int(os.environ.get("OPENBLAS_NUM_THREADS", "0"))


def dies_on_13(shared: dict, item: int) -> int:
    """Kills its own worker process on item 13 (as an out-of-memory kill would); else item + 1."""
    if item == 13:
        os._exit(3)
    return item + 1


def sleeps(shared: dict, item: float) -> float:
    """Sleeps ``item`` seconds (a long task for a cluster to die under)."""
    import time

    time.sleep(item)
    return item
