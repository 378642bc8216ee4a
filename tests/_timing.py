"""Wall-clock bounds for tests, scaled from a pilot measured on the machine as it is now.

No test assumes an idle machine. A bound is a number of *paces*; a pace is the time this machine takes, now, to
start Python and import the study stack (:data:`PILOT`: the work every subprocess of the tests begins with),
the median of three runs, measured again when the last measurement is more than five minutes old. On the idle
2-core reference machine a pace is about 1.5 s, so ``bound(100)`` is about 150 s there and grows with the
load. Bounds only catch hangs; timings belong in ``benchmarks/``.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time

_MAX_AGE_S = 300.0
#: gearuq imports xarray, zarr, dask and SALib lazily: the pilot imports them as a run does
PILOT = "import gearuq.study.run, xarray, zarr, dask.distributed, SALib.analyze.sobol"
_measured: tuple[float, float] | None = None  # (when, pace)


def pace() -> float:
    """Seconds to start Python and import the study stack, on this machine now."""
    global _measured
    now = time.monotonic()
    if _measured is None or now - _measured[0] > _MAX_AGE_S:
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", PILOT], check=True, capture_output=True)
            times.append(time.perf_counter() - t0)
        _measured = (time.monotonic(), statistics.median(times))
    return _measured[1]


def bound(paces: float) -> float:
    """A wall-clock limit [s] of ``paces`` paces."""
    return paces * pace()


def cpu_speed() -> float:
    """CPU seconds of a fixed numpy kernel (the fastest of five): how fast this machine computes right now. On a
    shared machine this changes from one second to the next; a test comparing timings divides by it."""
    import numpy as np

    grid = np.linspace(0.0, 1.0, 200_000)
    best = float("inf")
    for _ in range(5):
        t0 = time.process_time()
        float(np.sin(grid * 1.1).sum() + np.sin(grid * 1.3).sum())
        best = min(best, time.process_time() - t0)
    return best
