"""Issue 12, item 5: is the main job's answer settled within 60 s, and what budget fits 60 s on this machine?

    python benchmarks/main_job.py [--runs 3] [--study studies/sobol.toml] [--target-seconds 60]

Runs the main job as the README does (``python -m gearuq run studies/sobol.toml``, a local cluster of 2 workers)
once to warm numba's cache, then ``--runs`` times warm, each into a fresh archive, and prints:

* the wall time of each warm run (median), its phases (setup, cluster starts, evaluation, analysis) and the
  evaluation rate (evaluations per second on both workers);
* the convergence rounds of the last run and why they stopped;
* per output: the largest half-width of any S1 / ST at the final N, whether it is within the target, and the N the
  N^-1/2 law says it needs;
* the largest budget (``[analysis] max_evaluations``, a power-of-two N of the first-order design) that the measured
  rate and overheads fit into ``--target-seconds``: what to declare in ``studies/sobol.toml`` (and to write in the
  README) after the physics or the performance of the chain changes.

The machine is shared: timings are noisy (quote the median, and the load average printed with them).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_once(study: Path, out: Path) -> float:
    if out.exists():
        shutil.rmtree(out)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "gearuq", "run", str(study), "--out", str(out), "--quiet"], cwd=ROOT,
                   check=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    return time.perf_counter() - t0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--study", default=str(ROOT / "studies" / "sobol.toml"))
    parser.add_argument("--target-seconds", type=float, default=60.0)
    args = parser.parse_args()
    sys.path.insert(0, str(ROOT))
    import numpy as np
    import xarray as xr

    from gearuq.study.schema import load_study

    study = load_study(args.study)
    tmp = Path(tempfile.mkdtemp(prefix="gearuq-main-job-"))
    print(f"# the main job ({args.study}), {args.runs} warm runs; load average {os.getloadavg()}")
    run_once(Path(args.study), tmp / "warm-up")
    walls = [run_once(Path(args.study), tmp / f"run{k}") for k in range(args.runs)]
    ds = xr.open_zarr(tmp / f"run{args.runs - 1}" / f"{study.name}.zarr", consolidated=False)
    timing = ds.attrs["runs"][-1]["timing"]
    evaluations = int(ds.sizes["sample"])
    rate = evaluations / timing["evaluation"]
    print(f"wall time: median {statistics.median(walls):.1f} s (runs: {', '.join(f'{w:.1f}' for w in walls)}); "
          f"load average now {os.getloadavg()}")
    print("phases of the last run [s]: " + ", ".join(f"{k} {v:.1f}" for k, v in timing.items()))
    print(f"evaluation rate: {rate:.0f} evaluations/s on the workers ({evaluations} evaluations)")
    stop = ds.attrs.get("convergence_stop", {})
    for r in ds.attrs.get("convergence_rounds", []):
        print(f"  round N = {r['samples']}: {r['evaluations']} evaluations, largest half-width {r['max_halfwidth']}"
              f" ({r['worst']}); converged: {', '.join(r['converged_outputs']) or 'none'}")
    print(f"  stopped: {stop.get('reason')} ({stop.get('text')})")
    target = float(ds["ST"].attrs["target_halfwidth"])
    n = int(ds.attrs["samples"])
    print(f"\n| output | largest half-width of S1/ST at N = {n} | within {target:g}? | N needed (N^-1/2 law) |")
    print("|---|---|---|---|")
    for o in ds["output"].values:
        hw = float(np.nanmax(np.concatenate([ds[f"{k}_halfwidth"].sel(output=o).values for k in ("S1", "ST")])))
        need = int(np.max(np.concatenate([ds[f"{k}_needed_samples"].sel(output=o).values for k in ("S1", "ST")])))
        print(f"| {o} | {hw:.3g} | {'yes' if hw <= target else 'no'} | {max(need, 1) if hw > target else n} |")
    # what fits the target time: the measured run, plus each further round's new evaluations at the measured rate
    # and its analysis (which grows about linearly with N); the rounds share one cluster (started once per run)
    per_base = study.evaluations_per_base_sample
    rounds = ds.attrs.get("convergence_rounds", []) or [{"samples": n}]
    analysis_per_base = timing["analysis"] / sum(int(r["samples"]) for r in rounds)
    print(f"cluster starts in the last run: {ds.attrs['runs'][-1].get('cluster_starts')} ({len(rounds)} rounds)")
    best, n_try, cost = n, n, statistics.median(walls)
    while cost <= args.target_seconds:
        best = n_try
        n_try *= 2
        cost += per_base * (n_try - n_try // 2) / rate + analysis_per_base * n_try
    first = int(study.samples or 0)
    if statistics.median(walls) > args.target_seconds:
        print(f"\nthe main job as declared takes longer than {args.target_seconds:g} s: lower max_evaluations")
    else:
        print(f"\nat {rate:.0f} evaluations/s, rounds from N = {first} up to N = {best} fit {args.target_seconds:g} s: "
              f"declare [analysis] max_evaluations = {per_base * best} (now {study.analysis.max_evaluations})")
    print(json.dumps({"median_wall_s": statistics.median(walls), "rate": rate, "final_N": n,
                      "suggested_max_evaluations": None if best is None else per_base * best}))
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
