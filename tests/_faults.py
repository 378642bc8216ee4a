"""The fault hook of the reliability tests: kill a gearuq run at a named point, and trace the archive's state.

``python -m tests._faults ARGS...`` is ``python -m gearuq ARGS...`` with a hook on the run's checkpoints
(:mod:`gearuq.study.checkpoints`), configured by the environment:

* ``GEARUQ_FAULT=POINT:N``: SIGKILL the process the N-th time it reaches POINT (a key of ``checkpoints.POINTS``);
* ``GEARUQ_FAULT_MARK=FILE``: written just before that kill: ``POINT:N STATE``;
* ``GEARUQ_FAULT_TRACE=FILE``: one line ``TIME POINT STATE`` per point reached (TIME: ``time.monotonic()``, one
  clock for every process), appended as it happens, so that a test that freezes the process (SIGSTOP) reads the
  archive's state at that moment from the last line.

The hook only exists in processes started this way: gearuq itself installs none.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path

from gearuq.study import checkpoints

#: States a kill can be tagged with; 'start-up' (the interpreter had not reached the run yet) is not one of the
#: archive's states and proves nothing about recovery.
START_UP = "start-up"


def command(*args: str) -> list[str]:
    """The command line that runs ``gearuq ARGS`` with this hook."""
    return [sys.executable, "-m", "tests._faults", *args]


def state_at(point: str, archive: Path) -> str:
    """The archive's state once ``point`` is reached."""
    state = checkpoints.POINTS[point]
    if state is None:  # the start of a run: whether there is an archive yet decides
        return "between chunks" if (archive / "zarr.json").is_file() else "no archive"
    return state


def read_trace(trace: Path) -> list[tuple[float, str, str]]:
    """(time, point, state) of every line of a trace (none when the run reached no point yet)."""
    if not trace.is_file():
        return []
    rows = []
    for line in trace.read_text().splitlines():
        if line.strip():
            when, point, state = line.split(" ", 2)
            rows.append((float(when), point, state))
    return rows


def last_state(trace: Path) -> str:
    """The state in the last line of a trace, or :data:`START_UP` when the run reached no point yet."""
    rows = read_trace(trace)
    return rows[-1][2] if rows else START_UP


class Hook:
    """Counts the points reached; traces them; kills at the configured one."""

    def __init__(self, environ: dict[str, str]) -> None:
        point, _, n = environ.get("GEARUQ_FAULT", "").partition(":")
        if point and point not in checkpoints.POINTS:
            raise SystemExit(f"GEARUQ_FAULT: unknown point {point!r}; known: {', '.join(checkpoints.POINTS)}")
        self.point = point
        self.n = int(n) if n.isdigit() else 1
        self.seen = 0
        self.mark = environ.get("GEARUQ_FAULT_MARK")
        self.trace = environ.get("GEARUQ_FAULT_TRACE")

    def __call__(self, point: str, archive: Path) -> None:
        state = state_at(point, archive)
        if self.trace:
            with open(self.trace, "a") as f:
                f.write(f"{time.monotonic():.6f} {point} {state}\n")
        if point != self.point:
            return
        self.seen += 1
        if self.seen == self.n:
            if self.mark:
                Path(self.mark).write_text(f"{point}:{self.n} {state}\n")
            os.kill(os.getpid(), signal.SIGKILL)


if __name__ == "__main__":
    from gearuq.cli import main

    checkpoints.install(Hook(dict(os.environ)))
    raise SystemExit(main(sys.argv[1:]))
