"""The progress line of a run: samples done, rate, time left (on stderr, or any stream)."""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["Progress"]


class Progress:
    """A one-line progress bar on stderr: samples done, rate, time left."""

    def __init__(self, total: int, quiet: bool, stream: TextIO | None = None) -> None:
        self.total = max(total, 1)
        self.quiet = quiet
        self.stream = stream or sys.stderr
        self.done = 0
        self.t0 = time.perf_counter()
        self.last = 0.0
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()

    def update(self, n: int) -> None:
        self.done += n
        now = time.perf_counter()
        if self.quiet or (now - self.last < (0.2 if self.tty else 2.0) and self.done < self.total):
            return
        self.last = now
        elapsed = now - self.t0
        rate = self.done / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else float("inf")
        width = 30
        fill = int(width * self.done / self.total)
        bar = "#" * fill + "." * (width - fill)
        line = (f"[{bar}] {self.done}/{self.total} samples  {rate:,.0f}/s  "
                f"{'left ' + _dur(left) if self.done < self.total else 'done in ' + _dur(elapsed)}")
        end = "\r" if self.tty and self.done < self.total else "\n"
        print(line, end=end, file=self.stream, flush=True)

    def message(self, text: str) -> None:
        if not self.quiet:
            print(text, file=self.stream, flush=True)


def _dur(s: float) -> str:
    if s == float("inf"):
        return "?"
    return f"{s:.0f} s" if s < 120 else f"{s / 60:.1f} min"
