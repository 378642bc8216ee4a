"""Issue 13: where the gear chain's time per evaluation goes inside Dask workers, against one process.

    python benchmarks/dask_overhead.py [--repeats 3] [--chunks 12] [--chunk 256]

Evaluates the same chunks of the main study's design (studies/sobol.toml) four ways, interleaved, ``--repeats``
times (medians printed), and prints the model's milliseconds per evaluation (the ChunkResult's wall time, what
``benchmarks/run.py`` reports as "model compute") and the throughput:

1. ``one``: one process, the chunks one after the other (the other core idle);
2. ``two``: two plain processes (fork, no Dask) evaluating half the chunks each, at the same time;
3. ``dask``: a local Dask cluster of two single-threaded workers (gearuq's :class:`~gearuq.study.schedulers.Session`,
   as ``run`` uses it), cluster start excluded;
4. ``dask1``: the same with one worker (Dask's own cost without a second process competing for the machine).

Comparing ``two`` with ``one`` measures what two processes sharing this machine cost each other (caches, memory
bandwidth, the host's other jobs); ``dask`` against ``two`` what Dask adds. The machine is shared: noisy.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _tasks(chunks: int, chunk: int) -> tuple[Any, list[Any]]:
    from gearuq.study.models import model_for
    from gearuq.study.sampling import build_design
    from gearuq.study.schedulers import Task
    from gearuq.study.schema import load_study

    study = load_study(ROOT / "studies" / "sobol.toml")
    design = build_design(study.with_samples(max(study.samples or 0, 1 << (chunks * chunk // 5).bit_length())))
    tasks = []
    for c in range(chunks):
        idx = np.arange(c * chunk, (c + 1) * chunk)
        tasks.append(Task(c, idx, {k: v[idx] for k, v in design.values.items()}))
    return model_for(study), tasks


def _plain(model: Any, tasks: list[Any], queue: Any = None) -> list[float]:
    from gearuq.study.execute import evaluate_chunk

    model.warm()
    first = tasks[0]
    evaluate_chunk(model, first.index[:8], {k: v[:8] for k, v in first.inputs.items()})
    per_eval = [float(np.mean(evaluate_chunk(model, t.index, t.inputs).wall_time)) for t in tasks]
    if queue is not None:
        queue.put(per_eval)
    return per_eval


def measure(way: str, chunks: int, chunk: int) -> tuple[float, float]:
    """(median ms per evaluation inside the model call, evaluations per second overall)."""
    model, tasks = _tasks(chunks, chunk)
    n = chunks * chunk
    if way == "one":
        half = tasks[: chunks // 2]
        t0 = time.perf_counter()
        per = _plain(model, half)
        return 1e3 * statistics.median(per), len(half) * chunk / (time.perf_counter() - t0)
    if way == "two":
        ctx = mp.get_context("fork")
        queue = ctx.Queue()
        procs = [ctx.Process(target=_plain, args=(model, tasks[i::2], queue)) for i in range(2)]
        t0 = time.perf_counter()
        for p in procs:
            p.start()
        per = queue.get() + queue.get()
        for p in procs:
            p.join()
        return 1e3 * statistics.median(per), n / (time.perf_counter() - t0)
    from gearuq.study.schedulers import Session

    with Session("local", 2 if way == "dask" else 1) as session:
        timings: dict[str, float] = {}
        t0 = time.perf_counter()
        per = [float(np.mean(r.wall_time)) for _, r in session.run(model, tasks, timings)]
        took = time.perf_counter() - t0 - timings.get("cluster_start", 0.0)
    return 1e3 * statistics.median(per), n / took


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--chunks", type=int, default=12)
    parser.add_argument("--chunk", type=int, default=256)
    parser.add_argument("--ways", default="one,two,dask,dask1")
    args = parser.parse_args()
    ways = args.ways.split(",")
    results: dict[str, list[tuple[float, float]]] = {w: [] for w in ways}
    print(f"# model time per evaluation, {args.chunks} chunks of {args.chunk}, {args.repeats} interleaved repeats; "
          f"load average {os.getloadavg()}")
    for r in range(args.repeats):
        for way in ways:
            results[way].append(measure(way, args.chunks, args.chunk))
            print(f"  repeat {r + 1} {way:<6} {results[way][-1][0]:7.3f} ms/eval in the model, "
                  f"{results[way][-1][1]:6.0f} evals/s (load {os.getloadavg()[0]:.2f})", flush=True)
    print("\n| way | ms per evaluation in the model (median) | evaluations per second (median) |\n|---|---|---|")
    for way in ways:
        print(f"| {way} | {statistics.median(x[0] for x in results[way]):.3f} | "
              f"{statistics.median(x[1] for x in results[way]):.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
