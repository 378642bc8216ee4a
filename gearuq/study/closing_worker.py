"""The Dask worker preload of the local cluster: a worker's process stops writing to the run's stderr once it closes.

The worker processes of a LocalCluster inherit the run's stderr. While a worker lives, ``silence_logs`` keeps Dask's
records off it (its ERROR records come with tracebacks; what they mean, a result computed again or a sample recorded
failed with the reason, the run handles and records itself). Two things escape that setting once the worker closes:

* Dask undoes ``silence_logs`` at the end of ``Worker.close``, so whatever the process logs afterwards is printed at
  INFO level again;
* a worker closed while it is still starting (seen with a worker its nanny had restarted after a kill) goes on
  registering with the scheduler, which sets it running again; leaving its ``async with worker`` block then closes it
  a second time, on the connection pool the first close shut: ``RuntimeError: ConnectionPool is closed`` escapes the
  process, and multiprocessing itself prints "Process Dask Worker process (from Nanny):" and the traceback (no
  logging setting reaches that; distributed 2026.11).

A closing worker evaluates nothing more: all it can print from then on is its own shutdown. So :func:`dask_teardown`,
which Dask runs when a worker's close begins (after its last task), points the process's stderr, the file descriptor
that logging's handlers, multiprocessing's report and C code all write to, at the null device. Only worker processes
spawned by a nanny are touched; the run process's stderr, where its own errors go, never is.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from typing import Any

__all__ = ["PRELOAD", "dask_teardown", "silence_stderr"]

#: The name under which the workers import this module as a Dask preload.
PRELOAD = __name__


def dask_teardown(worker: Any) -> None:
    """Dask's preload hook, run as ``worker`` starts closing: silence its process's stderr (a nanny's child only)."""
    if getattr(worker, "nanny", None) and multiprocessing.parent_process() is not None:
        silence_stderr()


def silence_stderr() -> None:
    """Point this process's stderr (file descriptor 2, and so ``sys.stderr``) at the null device, from now on."""
    try:
        sys.stderr.flush()  # what was written before the close still goes where it was going
    except (AttributeError, OSError, ValueError):
        pass
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
    finally:
        os.close(null)
