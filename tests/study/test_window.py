"""The Dask loop holds a bounded window of chunks whatever their number (issue 13, item 6).

A run of 4096 chunks of the gear chain grew its run process (client and in-process scheduler) to 12.6 GB: every
chunk was submitted up front, and each pass of the loop waited on every pending future with
``distributed.wait(FIRST_COMPLETED)``, which leaves one waiting task per other future behind it. These tests count
what is held, not how long anything takes: the tasks read ahead of the results, the futures submitted ahead of
them, and the tasks of the run process's event loop.
"""

from __future__ import annotations

import asyncio

import numpy as np

from gearuq.study.models import EntryPointModel
from gearuq.study.schedulers import IN_FLIGHT_PER_THREAD, Session, Task

CHUNKS = 80
WORKERS = 2
WINDOW = IN_FLIGHT_PER_THREAD * WORKERS  # the local cluster's workers have one thread each


class CountingClient:
    """The session's Dask client, counting the futures submitted through it."""

    def __init__(self, client):
        self._client = client
        self.submitted = 0

    def submit(self, *args, **kwargs):
        fut = self._client.submit(*args, **kwargs)
        self.submitted += 1
        return fut

    def __getattr__(self, name):
        return getattr(self._client, name)


async def _event_loop_tasks() -> int:
    return len(asyncio.all_tasks())


def test_a_run_of_many_chunks_holds_a_bounded_window_and_leaves_nothing_behind(monkeypatch):
    monkeypatch.setenv("GEARUQ_TEST_DELAY", "0.02")  # read by the workers: chunks finish one by one
    monkeypatch.delenv("GEARUQ_TEST_CALLS", raising=False)
    model = EntryPointModel("tests.study.models:slow_counting", ("y", "z"))
    read: set[int] = set()

    class Tasks:  # the chunks, each made when it is read
        def __iter__(self):
            for c in range(CHUNKS):
                read.add(c)
                x = np.array([0.01 * c, 0.01 * c + 0.005])
                yield Task(c, np.array([2 * c, 2 * c + 1]), {"x1": x, "x2": np.full(2, 0.5)})

    with Session("local", WORKERS) as session:
        session._start()
        client = session._client = CountingClient(session._client)
        baseline = client.sync(_event_loop_tasks)
        ahead_read, ahead_submitted, loop_tasks, results = [], [], [], {}
        for task, result in session.run(model, Tasks()):
            handed = len(results) + 1  # this one included
            ahead_read.append(len(read) - handed)  # tasks taken from the generator and not yet handed back
            ahead_submitted.append(client.submitted - handed)  # futures in flight (no fault: one per chunk)
            loop_tasks.append(client.sync(_event_loop_tasks))
            results[task.chunk] = result
    # every chunk once, with the model's numbers
    assert sorted(results) == list(range(CHUNKS))
    for c, r in results.items():
        x = np.array([0.01 * c, 0.01 * c + 0.005])
        np.testing.assert_allclose(r.outputs["y"], 2.0 * x + 0.5)
        np.testing.assert_array_equal(r.index, [2 * c, 2 * c + 1])
    assert client.submitted == CHUNKS
    # the window: never more than WINDOW chunks read or in flight ahead of the results (79 before the fix)
    assert max(ahead_read) <= WINDOW, ahead_read[:10]
    assert max(ahead_submitted) <= WINDOW, ahead_submitted[:10]
    assert max(ahead_submitted) == WINDOW  # and it is used: the workers are kept busy
    # the run process's event loop: no waiting task piles up per pass (hundreds, growing, before the fix); the
    # last pass's waits may still be cancelling when it is counted
    assert max(loop_tasks) <= baseline + 2 * WINDOW + 4, (baseline, loop_tasks[:10])
