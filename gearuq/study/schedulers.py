"""Where the chunks of a run are evaluated: in this process, on a local Dask cluster, or on an existing one.

Schedulers: ``synchronous`` (in this process), ``local`` (a Dask LocalCluster of
single-threaded worker processes, one per core, kept warm for the whole run), or
the address of an existing Dask scheduler. Results come back in completion
order; the caller writes them (it is the archive's only writer).
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .execute import ChunkResult, evaluate_chunk, worker_name
from .models import Model
from .status import Status

__all__ = ["Task", "run_chunks"]



@dataclass(frozen=True)
class Task:
    """A unit of work: the sample indices of one archive chunk still to evaluate, and their inputs."""

    chunk: int
    index: NDArray[np.int64]
    inputs: dict[str, NDArray[np.float64]]


def _lost(task: Task, reason: str) -> ChunkResult:
    n = len(task.index)
    return ChunkResult(task.index, {}, np.full(n, Status.FAILED, dtype=np.int8), [reason[:2000]] * n,
                       np.full(n, np.nan), "", 0)


def _warm(model: Model) -> str:
    """Load the compiled kernels once per worker (numba's on-disk cache) before the real work."""
    model.warm()
    return worker_name()


def run_chunks(model: Model, tasks: Sequence[Task], *, scheduler: str, workers: int | None,
               timings: dict[str, float] | None = None) -> Iterator[tuple[Task, ChunkResult]]:
    """Evaluate ``tasks`` and yield (task, result) as each finishes (in completion order).

    A chunk whose worker dies is retried sample by sample on the cluster, so a sample that kills its worker
    every time is recorded failed (with the reason) while the others of its chunk complete; a run whose
    cluster has no worker left for a while records what remains as failed. It never hangs.
    """
    if scheduler == "synchronous":
        for task in tasks:
            yield task, evaluate_chunk(model, task.index, task.inputs)
        return
    import dask
    from dask.distributed import Client, LocalCluster, wait

    t_start = time.perf_counter()
    n_workers = workers or os.cpu_count() or 1
    cluster = None
    if scheduler == "local":
        # worker-saturation 1.0: a worker holds only the task it runs, so a dying worker is blamed for that
        # task alone; death_timeout: workers of a killed run process close themselves instead of lingering.
        # No MALLOC_TRIM_THRESHOLD_ for the workers: setting any glibc malloc threshold disables the dynamic
        # mmap threshold, so every large temporary array of the chain was mmapped and page-faulted afresh
        # (2.3 times slower evaluation, measured).
        environ = {k: v for k, v in dask.config.get("distributed.nanny.pre-spawn-environ", {}).items()
                   if k != "MALLOC_TRIM_THRESHOLD_"}
        # The workers' statistical profiler samples every thread's stack every 10 ms: not needed here.
        with dask.config.set({"distributed.scheduler.worker-saturation": 1.0,
                              "distributed.nanny.pre-spawn-environ": environ,
                              "distributed.worker.profile.enabled": False}):
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                   dashboard_address=":0",  # any free port: never collides with another cluster
                                   silence_logs=logging.ERROR, memory_limit=0, death_timeout=15)
        client = Client(cluster)
    else:
        client = Client(scheduler, timeout="30s")
    try:
        try:
            client.run(_warm, model)
        except Exception:  # noqa: BLE001 - warm-up is an optimisation; the tasks report real errors
            pass
        if timings is not None:  # cluster start and warm-up: not part of the evaluation phase
            timings["cluster_start"] = time.perf_counter() - t_start
        tag = f"{os.getpid()}-{time.monotonic_ns()}"
        futures: dict[Any, tuple[Task, int | None]] = {}  # future -> (task, sample position or None)
        for task in tasks:
            fut = client.submit(evaluate_chunk, model, task.index, task.inputs, pure=False,
                                key=f"gearuq-chunk-{task.chunk}-{tag}")
            futures[fut] = (task, None)
        singles: dict[int, dict[int, ChunkResult]] = {}  # chunk -> position -> result of a lone retry
        pending = set(futures)
        no_workers_since: float | None = None
        patience = float(os.environ.get("GEARUQ_NO_WORKER_TIMEOUT", "300"))
        while pending:
            try:
                done, pending = wait(pending, timeout=2.0, return_when="FIRST_COMPLETED")
            except TimeoutError:  # distributed raises instead of returning nothing done
                done = set()
            for fut in done:
                task, pos = futures.pop(fut)
                try:
                    result = fut.result()
                except Exception as err:  # noqa: BLE001 - worker lost or task error: record, never hang
                    result = _lost(task if pos is None else _one(task, pos),
                                   f"lost on the cluster: {type(err).__name__}: {err}")
                    if pos is None and len(task.index) > 1:
                        singles[task.chunk] = {}
                        for i in range(len(task.index)):
                            one = _one(task, i)
                            sub = client.submit(evaluate_chunk, model, one.index, one.inputs, pure=False,
                                                key=f"gearuq-chunk-{task.chunk}-{i}-{tag}")
                            futures[sub] = (task, i)
                            pending.add(sub)
                        fut.release()
                        continue
                fut.release()
                if pos is None:
                    yield task, result
                    continue
                singles[task.chunk][pos] = result
                if len(singles[task.chunk]) == len(task.index):
                    yield task, _assemble(task, singles.pop(task.chunk))
            if done or not pending:
                no_workers_since = None
                continue
            # nothing finished: a cluster with no workers left would wait forever
            if client.scheduler_info().get("workers"):
                no_workers_since = None
            elif no_workers_since is None:
                no_workers_since = time.monotonic()
            elif time.monotonic() - no_workers_since > patience:
                reason = f"no Dask worker for {patience:.0f} s; the cluster lost every worker"
                for fut in list(pending):
                    fut.cancel()
                    task, pos = futures.pop(fut)
                    if pos is None:
                        yield task, _lost(task, reason)
                    else:
                        singles[task.chunk][pos] = _lost(_one(task, pos), reason)
                by_chunk = {t.chunk: t for t in tasks}
                for chunk, parts in list(singles.items()):
                    task = by_chunk[chunk]
                    for i in range(len(task.index)):
                        parts.setdefault(i, _lost(_one(task, i), reason))
                    yield task, _assemble(task, singles.pop(chunk))
                pending = set()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _one(task: Task, i: int) -> Task:
    return Task(task.chunk, task.index[i:i + 1], {k: v[i:i + 1] for k, v in task.inputs.items()})


def _assemble(task: Task, parts: Mapping[int, ChunkResult]) -> ChunkResult:
    """One chunk result from the results of its samples evaluated alone."""
    n = len(task.index)
    shapes = next((r.outputs for r in parts.values() if r.outputs), {})
    outputs = {k: np.full((n,) + v.shape[1:], np.nan) for k, v in shapes.items()}
    status = np.empty(n, dtype=np.int8)
    error, wall, workers = [""] * n, np.full(n, np.nan), set()
    for i, r in parts.items():
        for k in outputs:
            if k in r.outputs:
                outputs[k][i] = r.outputs[k][0]
        status[i], error[i], wall[i] = r.status[0], r.error[0], r.wall_time[0]
        if r.worker:
            workers.add(r.worker)
    return ChunkResult(task.index, outputs, status, error, wall, ",".join(sorted(workers)),
                       sum(r.model_calls for r in parts.values()))
