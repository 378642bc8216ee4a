"""The fault hook of the reliability tests: kill a gearuq run at a named point, and trace the archive's state.

``python -m tests._faults ARGS...`` is ``python -m gearuq ARGS...`` with a hook on the run's checkpoints
(:mod:`gearuq.study.checkpoints`), configured by the environment:

* ``GEARUQ_FAULT=POINT:N``: SIGKILL the process the N-th time it reaches POINT (a key of ``checkpoints.POINTS``);
* ``GEARUQ_FAULT=write:K``: signal the process just before its K-th write step (a zarr store put, which writes a
  chunk or a metadata document, an ``os.rename``/``os.replace``, a tree removal) after it reached the point
  ``GEARUQ_FAULT_ARM`` (default ``analysis``); ``GEARUQ_FAULT_SIGNAL=INT`` sends SIGINT (Ctrl-C) instead of
  SIGKILL; ``GEARUQ_FAULT_MID=1`` first leaves the half-written temporary file a kill during a put leaves;
* ``GEARUQ_FAULT_COUNT=FILE``: written at exit: one line ``WHAT TARGET`` per write step seen after the arm point;
* ``GEARUQ_FAULT_MARK=FILE``: written just before a kill: ``POINT:N STATE`` (``write:K STATE WHAT`` for writes);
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
    """Counts the points reached; traces them; kills at the configured one (or arms the write-step counter)."""

    def __init__(self, environ: dict[str, str]) -> None:
        point, _, n = environ.get("GEARUQ_FAULT", "").partition(":")
        self.writes = WriteSteps(environ) if point == "write" else None
        self.arm = environ.get("GEARUQ_FAULT_ARM", "analysis")
        if point == "write":
            point = ""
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
        if self.writes is not None:
            self.writes.state = state
            if point == self.arm:
                self.writes.armed = True
        if point != self.point:
            return
        self.seen += 1
        if self.seen == self.n:
            if self.mark:
                Path(self.mark).write_text(f"{point}:{self.n} {state}\n")
            os.kill(os.getpid(), signal.SIGKILL)


class WriteSteps:
    """Counts the write steps of the process once armed, and signals it at the K-th (``GEARUQ_FAULT=write:K``)."""

    def __init__(self, environ: dict[str, str]) -> None:
        self.k = int(environ.get("GEARUQ_FAULT", "write:0").partition(":")[2] or 0)
        self.signal = signal.SIGINT if environ.get("GEARUQ_FAULT_SIGNAL", "KILL").upper() == "INT" else signal.SIGKILL
        self.mid = environ.get("GEARUQ_FAULT_MID") == "1"
        self.mark = environ.get("GEARUQ_FAULT_MARK")
        self.count_file = environ.get("GEARUQ_FAULT_COUNT")
        self.armed = False
        self.state = START_UP
        self.seen = 0
        self.fired = False
        self.steps: list[str] = []  # "what target" of every step seen (for GEARUQ_FAULT_COUNT)
        self._install()

    def step(self, what: str, target: object) -> None:
        if not self.armed or self.fired:
            return
        self.seen += 1
        if self.count_file:
            self.steps.append(f"{what} {target}")
        if self.seen != self.k:
            return
        self.fired = True
        if self.mark:
            Path(self.mark).write_text(f"write:{self.k} {self.state} {what} {target}\n")
        if self.mid and what == "put":  # a kill during a put: zarr's temporary file exists, half written
            tmp = Path(str(target)).with_suffix(f".{'ab' * 16}.partial")
            tmp.parent.mkdir(parents=True, exist_ok=True)
            tmp.write_text('{"zarr_format": 3, "node_ty')
        os.kill(os.getpid(), self.signal)

    def _install(self) -> None:
        import atexit
        import shutil

        import zarr.storage._local as local

        put, rename, replace, rmtree = local._put, os.rename, os.replace, shutil.rmtree

        def counted_put(path: Path, value: object, exclusive: bool = False) -> int:
            self.step("put", path)
            return put(path, value, exclusive)  # type: ignore[arg-type]

        def counted_rename(a: object, b: object, *args: object, **kw: object) -> None:
            self.step("rename", b)
            rename(a, b, *args, **kw)  # type: ignore[arg-type]

        def counted_replace(a: object, b: object, *args: object, **kw: object) -> None:
            self.step("replace", b)
            replace(a, b, *args, **kw)  # type: ignore[arg-type]

        def counted_rmtree(p: object, *args: object, **kw: object) -> None:
            if Path(str(p)).exists():
                self.step("rmtree", p)
            rmtree(p, *args, **kw)  # type: ignore[arg-type]

        local._put = counted_put  # type: ignore[assignment]
        os.rename, os.replace, shutil.rmtree = counted_rename, counted_replace, counted_rmtree  # type: ignore
        if self.count_file:
            atexit.register(lambda: Path(self.count_file).write_text("\n".join(self.steps) + "\n"))  # type: ignore


if __name__ == "__main__":
    from gearuq.cli import main

    checkpoints.install(Hook(dict(os.environ)))
    raise SystemExit(main(sys.argv[1:]))
