"""The parallel executor: local processes and a real Ray head on loopback run the same tasks."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from embodied_pose.parallel import ExecutorConfig, ParallelExecutor, TaskFailure

sys.path.insert(0, str(Path(__file__).parent))
from parallel_tasks import dies_on_13, scaled, sleeps  # noqa: E402


def _run(config: ExecutorConfig, items: list[int]) -> dict[int, object]:
    with ParallelExecutor(config) as ex:
        return dict(ex.map_unordered(scaled, items, shared={"factor": 3}))


def test_local_processes_return_every_result_with_its_index():
    out = _run(ExecutorConfig(workers=2), [4, 1, 7, 2, 9])
    assert sorted(out) == [0, 1, 2, 3, 4]
    assert [out[i][0] for i in range(5)] == [12, 3, 21, 6, 27]
    assert all(threads == 1 for _, threads in out.values())  # one BLAS thread per worker


def test_a_failing_task_is_reported_and_the_others_finish():
    out = _run(ExecutorConfig(workers=2), [1, -5, 2])
    assert out[0][0] == 3 and out[2][0] == 6
    assert isinstance(out[1], TaskFailure)
    assert out[1].line() == "ValueError: negative item -5"
    assert "Traceback" in out[1].traceback


def test_a_dead_worker_fails_only_the_task_that_kills_it_and_a_fresh_pool_runs_the_rest():
    """The tasks in flight when a worker dies are retried alone: the innocent ones finish (they used to be charged
    with the death when it broke the pool under them twice, about one run in three)."""
    items = [1, 13, 2, 3, 13, 4, 5, 6]
    with ParallelExecutor(ExecutorConfig(workers=2)) as ex:
        out = dict(ex.map_unordered(dies_on_13, items))
    assert sorted(out) == list(range(len(items)))
    failed = sorted(i for i, r in out.items() if isinstance(r, TaskFailure))
    assert failed == [1, 4] and all(out[i].error == "WorkerDied" for i in failed)
    assert all(out[i] == item + 1 for i, item in enumerate(items) if item != 13)


def test_no_items_no_work():
    assert _run(ExecutorConfig(workers=2), []) == {}


def test_workers_must_be_positive():
    with pytest.raises(ValueError, match="at least 1"):
        ExecutorConfig(workers=0)


def test_a_ray_address_where_no_cluster_answers_is_one_clear_error():
    if importlib.util.find_spec("ray") is None:
        pytest.skip("Ray is not installed (the [scale] extra)")
    with pytest.raises(ValueError, match=r"--ray-address 127.0.0.1:1: no Ray cluster answers there"):
        with ParallelExecutor(ExecutorConfig(ray_address="127.0.0.1:1")):
            pass


def test_ray_head_on_loopback_runs_the_same_tasks(ray_address):
    out = _run(ExecutorConfig(workers=2, ray_address=ray_address), [4, -1, 7])
    assert out[0] == (12, 1) and out[2] == (21, 1)
    assert isinstance(out[1], TaskFailure) and "negative item -1" in out[1].line()


def test_a_ray_cluster_that_dies_under_a_run_is_reported_not_waited_for(monkeypatch):
    if importlib.util.find_spec("ray") is None:
        pytest.skip("Ray is not installed (the [scale] extra)")
    import threading

    from ray_cluster import local_ray_head, stop_head

    from embodied_pose import parallel

    monkeypatch.setattr(parallel, "LIVENESS_CHECK_S", 1.0)
    with local_ray_head() as address:
        with ParallelExecutor(ExecutorConfig(workers=2, ray_address=address)) as ex:
            threading.Timer(4.0, stop_head, args=(address,)).start()
            with pytest.raises(ConnectionError, match=f"the Ray cluster at {address} stopped answering"):
                list(ex.map_unordered(sleeps, [120.0, 120.0, 120.0]))
