"""One parallel executor, two backends: local processes (default, no extra dependency) or a Ray cluster.

The same task function runs either way, so a library build or an episode job is the same on a laptop and
on a cluster (`--ray-address auto|HOST:PORT`, the ``[scale]`` extra). A task is ``fn(shared, item)``:
``shared`` is sent once per worker (a process pool's initializer, or one ``ray.put``), the items one by one.
Results come back as they finish, each with its item's index, and a task that raises is returned as a
:class:`TaskFailure` instead of stopping the others: a long build reports and skips its bad inputs.

Workers run with one BLAS thread each (``OMP_NUM_THREADS=1`` etc., as Ray's own workers do), so results are
the same bytes on every backend and worker count.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import traceback
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

__all__ = ["ExecutorConfig", "ParallelExecutor", "TaskFailure", "SINGLE_THREAD_ENV", "temporary_environ"]

#: Seconds between checks that a Ray cluster still answers while its tasks run (ray.wait has no such check).
LIVENESS_CHECK_S = 30.0

#: Environment of every worker process: one thread per BLAS / OpenMP library.
SINGLE_THREAD_ENV: dict[str, str] = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
}


@dataclass(frozen=True)
class ExecutorConfig:
    """workers: parallel tasks (local processes, or Ray tasks in flight; None: the machine's cores);
    ray_address: None for local processes, else passed to ``ray.init(address=...)`` ('auto' joins the
    cluster this machine belongs to, 'HOST:PORT' a head node)."""

    workers: int | None = None
    ray_address: str | None = None

    def __post_init__(self) -> None:
        if self.workers is not None and self.workers < 1:
            raise ValueError(f"workers must be at least 1, got {self.workers}")

    @property
    def backend(self) -> str:
        """'ray' or 'local'."""
        return "ray" if self.ray_address else "local"


@dataclass(frozen=True)
class TaskFailure:
    """A task that raised: its exception type and message (one line) and the worker's traceback text."""

    error: str
    message: str
    traceback: str

    def line(self) -> str:
        """One line for a report: 'ErrorType: message'."""
        first = self.message.strip().splitlines()[0] if self.message.strip() else ""
        return f"{self.error}: {first}" if first else self.error


@contextmanager
def temporary_environ(values: dict[str, str]) -> Iterator[None]:
    """Set environment variables for the block, then put back what was there (or nothing)."""
    saved = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _is_loopback(address: str) -> bool:
    """Whether a Ray address 'HOST:PORT' names this machine's loopback interface."""
    host = address.rsplit(":", 1)[0].strip("[]").lower()
    return host in ("localhost", "::1") or host.startswith("127.")


def _resolved_address(address: str) -> str | None:
    """HOST:PORT of a Ray address ('auto': the cluster Ray's own files or RAY_ADDRESS name), None if unknown."""
    if address != "auto":
        return address
    try:  # Ray's own lookup of 'auto' (not public API: without it the probe is skipped)
        from ray._private.services import canonicalize_bootstrap_address

        return canonicalize_bootstrap_address(address)
    except Exception:
        return None


def _answers(resolved: str, timeout: float) -> bool:
    """Whether a TCP connection to HOST:PORT opens within ``timeout`` seconds."""
    import socket

    host, _, port = resolved.rpartition(":")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout):
            return True
    except (OSError, ValueError):
        return False


def _check_cluster_answers(address: str, timeout: float = 5.0) -> str | None:
    """ValueError in one line unless something listens at the Ray address (ray.init retries a dead or wrong
    address for minutes, and 'auto' may name a cluster that has stopped). -> the HOST:PORT probed, or None"""
    resolved = _resolved_address(address)
    if resolved is None:
        if address == "auto":
            raise ValueError("--ray-address auto: no running Ray cluster found on this machine "
                             "(start one with `ray start --head`, or pass HOST:PORT)")
        return None
    if not _answers(resolved, timeout):
        shown = f"{address} ({resolved})" if resolved != address else address
        raise ValueError(f"--ray-address {shown}: no Ray cluster answers there (start one with "
                         "`ray start --head --port PORT`, or check the address)")
    return resolved


def connect_ray(address: str) -> tuple[Any, bool, str | None]:
    """Join the Ray cluster at `address` ('auto' or HOST:PORT) unless this process is connected already; one-line
    ValueError without Ray or without a cluster there. -> (the ray module, whether this call connected (the
    caller then disconnects), the HOST:PORT probed or None)"""
    if _is_loopback(address):
        # Ray otherwise resolves 127.0.0.1 to the machine's outward interface; read at Ray's import
        os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    try:
        import ray
    except ImportError:
        raise ValueError("--ray-address needs Ray: pip install 'embodied-pose[scale]'") from None
    if ray.is_initialized():
        return ray, False, None
    head = _check_cluster_answers(address)
    ray.init(address=address, log_to_driver=False, runtime_env={"env_vars": dict(SINGLE_THREAD_ENV)})
    return ray, True, head


# the shared object of a local worker process (set once by the pool's initializer; one per process)
_WORKER_SHARED: dict[str, Any] = {}


def _init_local_worker(shared: Any) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the driver's to handle
    _WORKER_SHARED["shared"] = shared


def _result_of(future: Future) -> Any:
    """A finished local task's result, or a TaskFailure for what went wrong outside the task (e.g. a result
    that could not be pickled back)."""
    exc = future.exception()
    if exc is None:
        return future.result()
    return TaskFailure(type(exc).__name__, str(exc), "".join(traceback.format_exception(exc)))


def _stop_pool(pool: ProcessPoolExecutor) -> None:
    """Shut a pool down without waiting for running tasks (an interrupt must not wait a minute)."""
    processes = list(getattr(pool, "_processes", {}).values())  # the pool has no public kill
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        if proc.is_alive():
            proc.terminate()
    for proc in processes:
        proc.join(timeout=5)


def _call(fn: Callable[[Any, Any], Any], shared: Any, item: Any) -> Any:
    try:
        return fn(shared, item)
    except Exception as exc:  # a task's failure is data for the report, not the end of the run
        return TaskFailure(type(exc).__name__, str(exc), traceback.format_exc())


def _run_local_task(fn: Callable[[Any, Any], Any], item: Any) -> Any:
    return _call(fn, _WORKER_SHARED.get("shared"), item)


class ParallelExecutor:
    """Runs ``fn(shared, item)`` over items on the configured backend.

    Use as a context manager (a Ray connection made here is closed on exit)::

        with ParallelExecutor(ExecutorConfig(workers=2)) as ex:
            for index, result in ex.map_unordered(task, items, shared=clips):
                ...

    ``fn`` must be a module-level function (it is pickled by name); ``shared`` and the items must pickle.
    """

    def __init__(self, config: ExecutorConfig | None = None) -> None:
        self.config = config or ExecutorConfig()
        self._ray: Any = None
        self._owns_ray = False
        self._head: str | None = None  # the cluster's HOST:PORT, probed while waiting on its tasks

    @property
    def workers(self) -> int:
        """Parallel tasks: the configured count, else the cluster's CPUs (Ray) or this machine's cores."""
        if self.config.workers is not None:
            return self.config.workers
        if self._ray is not None:
            return max(1, int(self._ray.cluster_resources().get("CPU", 1)))
        return max(1, os.cpu_count() or 1)

    def __enter__(self) -> ParallelExecutor:
        if self.config.backend == "ray":
            self._ray, self._owns_ray, self._head = connect_ray(self.config.ray_address or "")
        return self

    def __exit__(self, *exc: object) -> None:
        if self._ray is not None and self._owns_ray:
            self._ray.shutdown()
        self._ray = None
        self._owns_ray = False

    def map_unordered(
        self, fn: Callable[[Any, Any], Any], items: Iterable[Any], *, shared: Any = None
    ) -> Iterator[tuple[int, Any]]:
        """(index, result or TaskFailure) for every item, in the order tasks finish.

        At most ``workers`` tasks are in flight, so a long item list is not all submitted at once.
        """
        items = list(items)
        if not items:
            return
        if self.config.backend == "ray":
            if self._ray is None:
                raise RuntimeError("use ParallelExecutor as a context manager for the Ray backend")
            yield from self._map_ray(fn, items, shared)
        else:
            yield from self._map_local(fn, items, shared)

    def _start_pool(self, workers: int, shared: Any) -> ProcessPoolExecutor:
        """A pool of ``workers`` spawned processes with one BLAS thread each, all started now."""
        context = multiprocessing.get_context("spawn")  # fork would copy a parent's threads and MuJoCo state
        with temporary_environ(SINGLE_THREAD_ENV):  # inherited by the workers spawned here
            pool = ProcessPoolExecutor(workers, mp_context=context, initializer=_init_local_worker,
                                       initargs=(shared,))
            wait([pool.submit(os.getpid) for _ in range(workers)])
        return pool

    def _map_local(self, fn: Callable[[Any, Any], Any], items: list[Any], shared: Any) -> Iterator[tuple[int, Any]]:
        """A worker that dies (out of memory, a crash) breaks the pool and takes every task in flight with it, the
        innocent ones too. Those tasks become suspects: once the fresh pool is idle, each runs again alone, so a
        task that breaks the pool while alone is the one that kills workers (WorkerDied) and the others finish;
        then the queue goes on in parallel. Finished results are kept. On an interrupt the workers are stopped
        at once (they ignore SIGINT: the driver decides)."""
        workers = min(self.workers, len(items))
        pool = self._start_pool(workers, shared)
        queue = deque(range(len(items)))
        suspects: deque[int] = deque()
        pending: dict[Future, int] = {}
        try:
            while queue or suspects or pending:
                broken = False
                while not broken:  # submit: a suspect alone once the pool is idle, else the queue in parallel
                    if suspects:
                        if pending:
                            break
                        source = suspects
                    elif queue and len(pending) < workers and not any(i < 0 for i in pending.values()):
                        source = queue
                    else:
                        break
                    index = source.popleft()
                    try:
                        future = pool.submit(_run_local_task, fn, items[index])
                    except BrokenProcessPool:  # it broke since the last wait
                        source.appendleft(index)
                        broken = True
                        break
                    pending[future] = index if source is queue else -1 - index  # < 0: a suspect, alone
                    if source is suspects:
                        break
                if pending and not broken:
                    done, _ = wait(pending, return_when=FIRST_COMPLETED)
                    for future in done:
                        if isinstance(future.exception(), BrokenProcessPool):
                            broken = True
                            continue
                        code = pending.pop(future)
                        yield (code if code >= 0 else -1 - code), _result_of(future)
                if broken:
                    lost = []
                    for future, code in list(pending.items()):
                        index = code if code >= 0 else -1 - code
                        if future.done() and not isinstance(future.exception(), BrokenProcessPool):
                            yield index, _result_of(future)
                        elif code < 0:  # it ran alone: it is the one that kills workers
                            yield index, TaskFailure("WorkerDied", "a worker process died while this task ran "
                                                     "(alone: out of memory, or a crash in native code)", "")
                        else:
                            lost.append(index)
                    pending.clear()
                    suspects.extend(lost)
                    _stop_pool(pool)
                    pool = self._start_pool(workers, shared)
        finally:
            _stop_pool(pool)

    def _map_ray(self, fn: Callable[[Any, Any], Any], items: list[Any], shared: Any) -> Iterator[tuple[int, Any]]:
        ray = self._ray
        remote = ray.remote(num_cpus=1, max_retries=0)(_call)
        shared_ref = ray.put(shared)
        workers = self.workers
        pending: dict[Any, int] = {}
        next_item = 0
        try:
            while next_item < len(items) or pending:
                while next_item < len(items) and len(pending) < workers:
                    pending[remote.remote(fn, shared_ref, items[next_item])] = next_item
                    next_item += 1
                done, _ = ray.wait(list(pending), num_returns=1, timeout=LIVENESS_CHECK_S)
                if not done and self._head is not None and not _answers(self._head, 5.0):
                    raise ConnectionError(f"the Ray cluster at {self._head} stopped answering with "
                                          f"{len(pending) + len(items) - next_item} tasks left")
                for ref in done:
                    index = pending.pop(ref)
                    try:
                        result = ray.get(ref)
                    except Exception as exc:  # the worker died, or the result could not be fetched
                        result = TaskFailure(type(exc).__name__, str(exc), traceback.format_exc())
                    yield index, result
        finally:
            for ref in pending:
                try:
                    ray.cancel(ref, force=True)
                except Exception:  # a cluster that stopped answering cannot cancel
                    break
