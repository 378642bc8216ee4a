"""Issue 13, item 6: a study of 1,048,576 evaluations on one machine (memory, archive streaming, analysis, plan).

    python benchmarks/scale.py            # N = 16384: 131,072 evaluations of the cheap model (about a minute)
    python benchmarks/scale.py --full     # N = 131072: 1,048,576 evaluations (the issue's size)
    python benchmarks/scale.py --chain 512  # the gear chain itself at N = 512 (4,096 evaluations), as a check
    python benchmarks/scale.py --samples 16384 --chunk 32 --delay 0.05  # 4096 chunks that take 50 ms each

The study is ``studies/sobol.toml``'s inputs (Ra over Table 2's grades with D and G from the calibration, torque,
meshing_count) in a second-order Sobol' design (8 evaluations per base sample: N = 131072 gives 1,048,576), one
round at a fixed N, S1, ST and S2 with 1000 bootstrap resamples and the PAWN second opinion. The model is
``benchmarks/scale_model.py:surrogate`` (microseconds per sample: what is measured is the study layer), or with
``--chain N`` the gear chain at a smaller N. It prints, for one run (``--runs`` for the median of several):

* ``gearuq plan``'s prediction (with its pilot) and the measured wall time of ``gearuq run`` end to end;
* the run's phases from its run record (setup and design, archive template, cluster start, evaluation, writes,
  analysis) and its peak memory summed over all its processes (the run, the scheduler, the workers), and the run
  process's own peak and CPU seconds (it hosts the client and the local cluster's scheduler);
* the analysis alone (``gearuq analyse``: S1, ST, S2, 1000 resamples, convergence, PAWN) with its peak memory;
* the archive on disk (files, bytes).

The machine is shared with other jobs: timings are noisy (the load average is printed with them).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

from _memory import watched  # benchmarks/ (the script's folder is on sys.path)

ROOT = Path(__file__).resolve().parents[1]
GIB = 2**30


def study_text(samples: int, chunk: int, name: str) -> str:
    """studies/sobol.toml with N = samples, second order, one round (no budget), 1000 resamples, chunks of chunk."""
    text = (ROOT / "studies" / "sobol.toml").read_text()
    text = re.sub(r'(?m)^name = "[^"]+"', f'name = "{name}"', text, count=1)
    text = re.sub(r"(?m)^samples = \d+", f"samples = {samples}", text, count=1)
    text = re.sub(r"(?m)^second_order = \w+", "second_order = true", text, count=1)
    text = re.sub(r"(?m)^chunk_size = \d+", f"chunk_size = {chunk}", text, count=1)
    text = re.sub(r"(?m)^resamples = \d+", "resamples = 1000", text, count=1)
    text = re.sub(r"(?m)^(target_halfwidth|max_evaluations|max_wall_time) = .*$", "", text)
    text = text.replace("[execution]\n", f"[execution]\nmax_evaluations = {8 * samples}\n", 1)
    return text


def use_surrogate() -> None:
    """Evaluate studies of the gear chain with benchmarks.scale_model.SurrogateChain in this process (run, plan)."""
    import gearuq.study.plan
    import gearuq.study.run
    from benchmarks.scale_model import surrogate_for

    gearuq.study.run.model_for = surrogate_for  # type: ignore[assignment]
    gearuq.study.plan.model_for = surrogate_for  # type: ignore[assignment]


def drive(argv: list[str]) -> int:
    """``gearuq ARGV`` in this process, with the surrogate in place of the chain (the run process of the benchmark)."""
    sys.path.insert(0, str(ROOT))
    use_surrogate()
    from gearuq.cli import main as gearuq_main

    return gearuq_main(argv)


def main() -> int:
    if sys.argv[1:2] == ["--drive"]:
        return drive(sys.argv[2:])
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="N = 131072: 1,048,576 evaluations")
    parser.add_argument("--samples", type=int, help="base samples N (default 16384, or 131072 with --full)")
    parser.add_argument("--chain", type=int, metavar="N", help="the gear chain at base samples N instead")
    parser.add_argument("--chunk", type=int, help="[execution] chunk_size (default 8192; 256 with --chain)")
    parser.add_argument("--delay", type=float, default=0.0, metavar="S",
                        help="the cheap model sleeps S seconds per chunk (a chunk as long as the chain's, without its "
                             "CPU: what the run process does while chunks are in flight)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--runs", type=int, default=1, help="runs of the study (median of the wall times)")
    parser.add_argument("--keep", action="store_true", help="keep the archives (printed path)")
    args = parser.parse_args()
    chain = args.chain is not None
    n = args.chain if chain else (args.samples or (131072 if args.full else 16384))
    chunk = args.chunk or (256 if chain else 8192)
    sys.path.insert(0, str(ROOT))
    from gearuq.study.plan import plan_study
    from gearuq.study.schema import parse_study

    tmp = Path(tempfile.mkdtemp(prefix="gearuq-scale-"))
    name = "scale_chain" if chain else "scale"
    path = tmp / f"{name}.toml"
    path.write_text(study_text(n, chunk, name))
    study = parse_study(path.read_text(), path)
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
           "GEARUQ_SURROGATE_DELAY": str(args.delay)}
    print(f"# scale: N = {n}, {study.n_evaluations:,} evaluations ({'gear chain' if chain else 'cheap model'}), "
          f"chunks of {chunk}, {args.workers} workers; load average {os.getloadavg()}")
    sys.path.insert(0, str(ROOT))
    if not chain:
        use_surrogate()
    t0 = time.perf_counter()
    plan = plan_study(study, pilot=0, workers=args.workers)
    plan_s = time.perf_counter() - t0
    for line in plan.lines():
        print(f"  plan: {line}")
    walls, peaks, owns = [], [], []
    out = tmp / "res"
    for k in range(args.runs):
        if out.exists():
            shutil.rmtree(out)
        how = ["-m", "gearuq"] if chain else [str(Path(__file__).resolve()), "--drive"]
        own: dict[str, float] = {}
        wall, peak, _ = watched([sys.executable, *how, "run", str(path), "--out", str(out), "--quiet",
                                 "--workers", str(args.workers)], env, ROOT, own)
        walls.append(wall)
        peaks.append(peak)
        owns.append(own)
        print(f"  run {k + 1}: {wall:.1f} s end to end, peak memory {peak / GIB:.2f} GiB over all processes; the run "
              f"process (client and scheduler) {own['peak'] / GIB:.2f} GiB, {own['cpu']:.0f} s of CPU "
              f"(load average {os.getloadavg()[0]:.2f})")
    archive = out / f"{name}.zarr"
    import zarr

    attrs = zarr.open_group(zarr.storage.LocalStore(archive, read_only=True), mode="r").attrs.asdict()
    record = attrs["runs"][-1]
    wall = statistics.median(walls)
    print(f"run: median {wall:.1f} s; plan predicted {plan.wall_s:.1f} s ({100 * (plan.wall_s / wall - 1):+.0f} %;"
          f" the plan itself took {plan_s:.1f} s); peak memory {max(peaks) / GIB:.2f} GiB")
    print("  phases [s]: " + ", ".join(f"{k} {v:.1f}" for k, v in record["timing"].items())
          + f"; cluster starts {record.get('cluster_starts')}")
    a_wall, a_peak, _ = watched([sys.executable, "-m", "gearuq", "analyse", str(archive)], env, ROOT)
    print(f"analysis alone (gearuq analyse: S1, ST, S2, 1000 resamples, convergence, PAWN): {a_wall:.1f} s end to "
          f"end, peak memory {a_peak / GIB:.2f} GiB")
    files = sum(len(f) for _, _, f in os.walk(archive))
    size = sum((Path(d) / x).stat().st_size for d, _, f in os.walk(archive) for x in f)
    print(f"archive: {files:,} files, {size / 2**20:.0f} MiB on disk")
    print(json.dumps({"samples": n, "evaluations": study.n_evaluations, "chunk": chunk, "wall_s": wall,
                      "plan_s": plan.wall_s, "peak_gib": max(peaks) / GIB,
                      "run_process_peak_gib": max(o["peak"] for o in owns) / GIB,
                      "run_process_cpu_s": statistics.median(o["cpu"] for o in owns), "analysis_s": a_wall,
                      "analysis_peak_gib": a_peak / GIB, "timing": record["timing"], "files": files,
                      "bytes": size}))
    if args.keep:
        print(f"kept: {tmp}")
    else:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
