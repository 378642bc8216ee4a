"""The progress line of a run: samples done, rate, time left (on stderr, or any stream).

The first chunks include the warm-up (starting the workers, loading or compiling the kernels), so they say
nothing about the rate: the line shows ``warming up`` until every worker has returned a chunk, and the rate and
the time left are measured from then on, from the chunks completed since.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["Progress"]


class Progress:
    """A one-line progress bar on stderr: samples done, rate (after the warm-up), time left."""

    def __init__(self, total: int, quiet: bool, stream: TextIO | None = None, *, workers: int = 1) -> None:
        self.total = max(total, 1)
        self.quiet = quiet
        self.stream = stream or sys.stderr
        self.done = 0
        self.updates = 0
        self.workers = max(int(workers), 1)
        self.t0 = time.perf_counter()
        self.base: tuple[float, int] | None = None  # (time, samples done) when the warm-up was over
        self.last = 0.0
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()

    def rate(self, now: float) -> float | None:
        """Samples per second since the warm-up (None while warming up or without a completion since)."""
        if self.base is None:
            return None
        seconds, samples = now - self.base[0], self.done - self.base[1]
        return samples / seconds if seconds > 0 and samples > 0 else None

    def update(self, n: int) -> None:
        self.done += n
        self.updates += 1
        now = time.perf_counter()
        if self.base is None and self.updates >= self.workers:
            self.base = (now, self.done)  # every worker has returned a chunk: the warm-up is over
        if self.quiet or (now - self.last < (0.2 if self.tty else 2.0) and self.done < self.total):
            return
        self.last = now
        elapsed = now - self.t0
        rate = self.rate(now)
        if self.done >= self.total:
            tail = f"done in {_dur(elapsed)}"
        elif self.base is None:
            tail = "warming up"
        elif rate is None:
            tail = "left ?"
        else:
            tail = f"{rate:,.1f}/s  left {_dur((self.total - self.done) / rate)}"
        width = 30
        fill = int(width * self.done / self.total)
        bar = "#" * fill + "." * (width - fill)
        line = f"[{bar}] {self.done}/{self.total} samples  {tail}"
        end = "\r" if self.tty and self.done < self.total else "\n"
        print(line, end=end, file=self.stream, flush=True)

    def message(self, text: str) -> None:
        if not self.quiet:
            print(text, file=self.stream, flush=True)


def _dur(s: float) -> str:
    if s == float("inf"):
        return "?"
    return f"{s:.0f} s" if s < 120 else f"{s / 60:.1f} min"
