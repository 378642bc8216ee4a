"""A Dask worker preload for the tests: the first worker to start (one per marker file) is closed while it starts.

Loaded with ``DASK_DISTRIBUTED__WORKER__PRELOAD='["tests.study.worker_race"]'`` and ``GEARUQ_TEST_RACE_MARK=FILE``. The
worker that creates FILE closes itself from its preload setup (its start is not finished: it has not registered with
the scheduler yet), then lets its start go on, as did a worker its nanny had restarted after a kill in CI: the
registration sets it running again, and the second close at the end of its start meets the connection pool the first
one shut (Dask's shutdown race, distributed 2026.11). FILE gets one line per stage reached, so that a test proves the
fault landed: ``closed-while-starting PID``, then ``running-again PID`` when the worker, revived by its registration,
is closed again.
"""

from __future__ import annotations

import os
from typing import Any


def _mark(path: str, line: str) -> None:
    with open(path, "a") as f:
        f.write(line + "\n")


async def dask_setup(worker: Any) -> None:
    path = os.environ.get("GEARUQ_TEST_RACE_MARK")
    if not path:
        return
    try:
        os.close(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL))
    except FileExistsError:  # another worker took the fault
        return
    from distributed.core import Status

    await worker.close(nanny=False, reason="test: closed while it starts")
    _mark(path, f"closed-while-starting {os.getpid()}")
    close = worker.close

    async def close_again(*args: Any, **kwargs: Any) -> Any:  # what leaving ``async with worker`` calls
        if worker.status == Status.running:
            _mark(path, f"running-again {os.getpid()}")
        return await close(*args, **kwargs)

    worker.close = close_again
