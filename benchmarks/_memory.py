"""Peak memory of a benchmarked process and its descendants, and a command run under that watch (run.py, scale.py)."""

from __future__ import annotations

import subprocess
import threading
import time
from pathlib import Path


class MemoryWatch:
    """Peak of the summed resident memory of a process and all its descendants (sampled at 20 Hz); the process's own
    peak and its CPU seconds (user + system, at the last sample)."""

    def __init__(self, pid: int) -> None:
        import psutil

        self.proc = psutil.Process(pid)
        self.peak = 0
        self.own_peak = 0
        self.own_cpu = 0.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        import psutil

        while not self._stop.is_set():
            try:
                own = self.proc.memory_info().rss
                cpu = self.proc.cpu_times()
                self.own_peak = max(self.own_peak, own)
                self.own_cpu = cpu.user + cpu.system
                procs = [self.proc] + self.proc.children(recursive=True)
                total = 0
                for p in procs:
                    try:
                        total += p.memory_info().rss
                    except psutil.Error:
                        pass
                self.peak = max(self.peak, total)
            except psutil.Error:
                pass
            time.sleep(0.05)

    def stop(self) -> int:
        self._stop.set()
        self._thread.join()
        return self.peak


def watched(cmd: list[str], env: dict[str, str], cwd: Path, own: dict[str, float] | None = None
            ) -> tuple[float, int, str]:
    """Run ``cmd`` in ``cwd``: its wall time [s], the peak memory of it and its descendants [bytes], its stdout
    (RuntimeError unless it exits 0 or 3, gearuq's "some samples not ok"). ``own`` receives the process's own
    figures: ``peak`` [bytes] and ``cpu`` [s] (the run process: the client and the local cluster's scheduler)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    watch = MemoryWatch(proc.pid)
    out, err = proc.communicate()
    wall = time.perf_counter() - t0
    peak = watch.stop()
    if own is not None:
        own.update(peak=watch.own_peak, cpu=watch.own_cpu)
    if proc.returncode not in (0, 3):
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}): {err[-3000:]}")
    return wall, peak, out
