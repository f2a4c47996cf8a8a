"""Module-level task functions for tests/test_parallel.py (worker processes import them by name)."""

from __future__ import annotations

import os


def scaled(shared: dict, item: int) -> tuple[int, int]:
    """item * shared['factor'], and the worker's BLAS thread setting."""
    if item < 0:
        raise ValueError(f"negative item {item}")
    return item * shared["factor"], int(os.environ.get("OPENBLAS_NUM_THREADS", "0"))
