"""The main job in seconds, measured against the naive way: the performance benchmark of gearuq.

Run: python benchmarks/run.py [--repeats 3] [--naive 3] [--no-cold]

In one run, on the current machine, it measures and prints:
- the machine: cores and the floating-point rate of a dgemm, on all cores and on one;
- the main job (studies/sobol.toml, 8192 evaluations) end to end as a user runs it
  (`python -m gearuq run`, start-up, cluster, evaluation, archive writing, analysis):
  a cold run with an empty numba cache, then ``--repeats`` warm runs (median), with the
  peak memory summed over all its processes and the phases from the archive's run record;
- the whole chain's evaluations per second across both cores (the main job's evaluation phase)
  and Dask's overhead (evaluation wall time not spent in the model, cluster start excluded);
- each stage's evaluations per second on one core (stiffness tables, wear, dynamics, VMD,
  features) with its floating-point work against the machine's rate;
- the naive way on a few samples (scipy solve_ivp RK45 per sample, rtol 1e-6, plus vmdpy's
  VMD, on one core) and the speed ratio;
- PASS or FAIL for each target of the performance issue.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from _memory import watched  # benchmarks/ (the script's folder is on sys.path)

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

# the physics layer's targets of issue 13 (whole chain, naive ratio, dynamics against its FLOP bound, VMD); the
# end-to-end, cold-run and Dask ones are the study layer's and stay as they were (issue 13: <= 5 s warm, <= 12 s
# cold), printed beside them
TARGETS = {"wall_s": 30.0, "chain_eps": 5000.0, "naive_ratio": 10000.0, "memory_gib": 2.0, "dask_share": 0.10,
           "dynamics_flop_fraction": 1.0 / 3.0, "vmd_ms_per_signal": 0.1}
ISSUE_WALL_S = {"warm": 5.0, "cold": 12.0}
STUDY = ROOT / "studies" / "sobol.toml"

# Floating-point operations, counted from the kernels (adds and multiplies; a division or sqrt as one)
FLOP_RK4_SUBSTEP = 280  # 4 stages x ~67 (error terms, deflection, force, 3 accelerations, RK sums) + update; the
# DOFs off the line of action (~28 more per stage) are integrated only for an output that needs them, not here
FLOP_STATS_SUBSTEP = 90  # record only: end-of-step deflections ~10, Hermite extrema ~29, 4 corrected trapezoids ~45,
# time shares ~6; the main study asks for no output of the force or the motion, whose statistics (~70 more) the
# kernel then leaves out
FLOP_STEADY_SUBSTEP = 32  # a synthesised step of the deflection alone: 4 values of 5 parts (4 products, 4 sums)
FLOP_VMD_BIN_MODE_ITER = 20  # one Wiener-filter update of one bin of one mode, and its share of the sums


def dgemm_rate(threads: int | None) -> float:
    """GFLOP/s of a 2048 x 2048 matrix product (in a subprocess to set the thread count)."""
    code = ("import numpy as np, time; n=2048; a=np.random.rand(n,n); b=np.random.rand(n,n); a@b;"
            "t=time.perf_counter(); [a@b for _ in range(3)]; print(3*2*n**3/(time.perf_counter()-t)/1e9)")
    env = dict(os.environ)
    if threads:
        env.update({"OPENBLAS_NUM_THREADS": str(threads), "OMP_NUM_THREADS": str(threads),
                    "MKL_NUM_THREADS": str(threads)})
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.strip())


def main_job(out: pathlib.Path, env: dict[str, str]) -> dict:
    """One end-to-end run of the main job as a user runs it; wall time, peak memory, phases."""
    cmd = [sys.executable, "-m", "gearuq", "run", str(STUDY), "--out", str(out), "--quiet", "--force"]
    wall, peak, _ = watched(cmd, env, ROOT)
    import zarr

    g = zarr.open_group(out / "sobol.zarr", mode="r")
    record = g.attrs["runs"][-1]
    return {"wall": wall, "memory": peak, "timing": record["timing"], "evaluated": record["evaluated"],
            "workers": record["workers"] or os.cpu_count()}


def stage_rates(n: int, repeats: int) -> dict[str, float]:
    """Median seconds per stage on one core for ``n`` samples of the main study's ranges."""
    from benchmarks.chain import sobol_like_inputs
    from gearuq.physics.chain import evaluate_chain
    from gearuq.physics.params import preset

    cfg = preset("paper", contact_loss=True)
    outputs = ["vibration_max", "vibration_rms", "imf1_max", "wear_depth_max", "tvms_mean"]
    inputs = sobol_like_inputs(n)
    evaluate_chain(sobol_like_inputs(8), cfg, outputs=outputs)
    runs = []
    for _ in range(repeats):
        t: dict[str, float] = {}
        t0 = time.perf_counter()
        evaluate_chain(inputs, cfg, outputs=outputs, timings=t)
        t["total"] = time.perf_counter() - t0
        runs.append(t)
    return {k: statistics.median(r[k] for r in runs) for k in runs[0]}


def dynamics_work(n: int) -> tuple[float, float, float, float]:
    """The work the dynamics stage does per evaluation, counted from its integrator runs on the stage samples: mesh
    periods stepped with RK4, mesh periods synthesised from a steady orbit, mesh periods recorded (each with the
    statistics), and the share of samples that start static (they separate, or come near the flank's edge)."""
    from benchmarks.chain import OUTPUTS, sobol_like_inputs
    from gearuq.physics import dynamics
    from gearuq.physics.chain import evaluate_chain
    from gearuq.physics.params import preset

    count = {"stepped": 0, "steady": 0, "recorded": 0, "static": 0}
    original = dynamics._Integrator.run

    def counted(self, tables, rows, par, z0, first, n_tr, n_rec, *args, **kwargs):  # type: ignore[no-untyped-def]
        periods = rows.size * (n_tr + n_rec - first)
        count["steady" if kwargs.get("steady") is not None else "stepped"] += periods
        count["recorded"] += rows.size * n_rec
        count["static"] += rows.size if first == 0 and n_rec > 1 else 0
        return original(self, tables, rows, par, z0, first, n_tr, n_rec, *args, **kwargs)

    dynamics._Integrator.run = counted  # type: ignore[method-assign]
    try:
        evaluate_chain(sobol_like_inputs(n), preset("paper", contact_loss=True),
                       outputs=[o for o in OUTPUTS if o != "contact_loss_fraction"])
    finally:
        dynamics._Integrator.run = original  # type: ignore[method-assign]
    return count["stepped"] / n, count["steady"] / n, count["recorded"] / n, count["static"] / n


def vmd_iterations(n: int) -> float:
    from benchmarks.chain import sobol_like_inputs
    from gearuq.physics.chain import evaluate_chain
    from gearuq.physics.params import preset

    r = evaluate_chain(sobol_like_inputs(n), preset("paper", contact_loss=True), outputs=["vmd_iterations"])
    return float(np.mean(r["vmd_iterations"]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="warm runs of the main job (median reported)")
    ap.add_argument("--naive", type=int, default=3, help="samples for the naive way (about 2 s each)")
    ap.add_argument("--no-cold", action="store_true", help="skip the cold run (empty numba cache)")
    ap.add_argument("--stage-samples", type=int, default=256, help="samples per stage timing (the study's chunk size)")
    args = ap.parse_args()

    from gearuq.physics.dynamics import integration_grid
    from gearuq.physics.geometry import mesh_geometry
    from gearuq.physics.params import preset

    cores = os.cpu_count() or 1
    print(f"machine: {cores} cores, Python {sys.version.split()[0]}, numpy {np.__version__}")
    rate_all, rate_one = dgemm_rate(None), dgemm_rate(1)
    print(f"dgemm: {rate_all:.1f} GFLOP/s on all cores, {rate_one:.1f} GFLOP/s on one core")

    tmp = pathlib.Path(tempfile.mkdtemp(prefix="gearuq-bench-"))
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    if not args.no_cold:
        cold_env = dict(env, NUMBA_CACHE_DIR=str(tmp / "numba-cold"))
        cold = main_job(tmp / "cold", cold_env)
        print(f"\nmain job, cold (empty numba cache: every kernel compiled): {cold['wall']:.1f} s end to end")
    # warm: make sure the regular cache is populated, then time
    main_job(tmp / "warmup", env)
    warm = [main_job(tmp / f"warm{i}", env) for i in range(args.repeats)]
    wall = statistics.median(w["wall"] for w in warm)
    mem = statistics.median(w["memory"] for w in warm) / 2**30
    t = {k: statistics.median(w["timing"][k] for w in warm) for k in warm[0]["timing"]}
    n_eval = warm[0]["evaluated"]
    workers = int(warm[0]["workers"])
    chain_eps = n_eval / t["evaluation"]
    dask_overhead = max(t["evaluation"] - t["model_compute"] / workers, 0.0)
    share = dask_overhead / wall
    each = ", ".join(f"{w['wall']:.1f}" for w in warm)
    print(f"\nmain job, warm, median of {args.repeats} (each: {each} s):")
    print(f"  end to end            {wall:8.2f} s   ({n_eval} evaluations, {workers} workers)")
    print(f"  start-up and design   {t['setup']:8.2f} s")
    print(f"  cluster start         {t.get('cluster_start', 0.0):8.2f} s   (excluded from Dask's overhead)")
    print(f"  evaluation            {t['evaluation']:8.2f} s   -> whole chain {chain_eps:.0f} evals/s on "
          f"{workers} cores")
    print(f"  model compute         {t['model_compute']:8.2f} s   summed over workers "
          f"({1e3 * t['model_compute'] / n_eval:.2f} ms per evaluation per core)")
    print(f"  archive writes        {t['archive_writes']:8.2f} s   (in the run process, overlapping the evaluation)")
    print(f"  analysis              {t['analysis']:8.2f} s   (Sobol' with S2 and 1000 resamples, 5 outputs, "
          "convergence)")
    print(f"  Dask overhead         {dask_overhead:8.2f} s   = evaluation - model compute / workers "
          f"({share:.1%} of the wall time)")
    print(f"  peak memory           {mem:8.2f} GiB summed over all processes")

    st = stage_rates(args.stage_samples, 3)
    n = args.stage_samples
    cfg = preset("paper", contact_loss=True)
    geo = mesh_geometry(cfg.pair)
    grid = integration_grid(geo, cfg.settings.steps_per_mesh)
    # the work actually done per evaluation, counted from the integrator runs: every sample integrates 11 mesh periods
    # for the periodic start (the base run, 6 perturbed states, 2 x 2 long-period runs) and one of its orbit; one
    # clear of the flank's edge then 5 one-period runs of its steady orbit, from which its record's statistics and
    # spectrum follow in closed form (no pass over the record: not counted; a synthesised record, where the closed
    # form does not hold, is); one that separates integrates the transient and the record from static equilibrium
    # (the refinements not counted)
    stepped, steady, recorded, separating = dynamics_work(n)
    dyn_flop = grid.n_sub * (stepped * FLOP_RK4_SUBSTEP + steady * FLOP_STEADY_SUBSTEP
                             + recorded * FLOP_STATS_SUBSTEP)
    iters = vmd_iterations(256)
    n_vmd = int(round(geo.hunting_meshes / geo.mesh_frequency * cfg.settings.vmd_sample_rate))
    vmd_flop = iters * cfg.settings.vmd_modes * n_vmd * FLOP_VMD_BIN_MODE_ITER
    print(f"\nstages on one core, {n} samples, median of 3 ({separating:.0%} of them start static; per evaluation "
          f"{stepped:.0f} mesh periods stepped with RK4 on average, the periodic start's 12 included, and {steady:.0f}"
          f" synthesised from a steady orbit):")
    print(f"  {'stage':<12}{'ms/eval':>9}{'evals/s':>9}{'MFLOP/eval':>12}{'GFLOP/s':>9}{'of 1-core dgemm':>17}")
    fraction: dict[str, float] = {}
    for stage, flop in (("stiffness", None), ("wear", None), ("dynamics", dyn_flop), ("vmd", vmd_flop),
                        ("features", None), ("total", None)):
        sec = st[stage] / n
        if flop:
            g = flop / sec / 1e9
            fraction[stage] = g / rate_one
            extra = f"{flop / 1e6:12.1f}{g:9.2f}{g / rate_one:17.1%}"
        else:
            extra = ""
        print(f"  {stage:<12}{1e3 * sec:9.3f}{1 / sec:9.0f}{extra}")
    print("  why the dynamics stage is below the dgemm rate: the kernel runs the RK4 stages of 16 samples at once,")
    print("  vectorised across them (4 doubles per instruction), but with loads and stores of the stage states, the")
    print("  piecewise force law as selects, no fused multiply-adds (the numpy path's rounding is kept), and, with")
    print("  contact loss, the per-sample refinement of every sub-step in which a sample switches (scalar code).")
    print(f"  VMD is reduction-bound (one pass over 4 x 960 bins per iteration, {iters:.0f} iterations on average).")

    # what the compiled kernels buy: the same stages on the plain numpy path (kept in the tree as the reference)
    from benchmarks.chain import sobol_like_inputs
    from gearuq.physics.chain import evaluate_chain

    t_np: dict[str, float] = {}
    evaluate_chain(sobol_like_inputs(n), cfg, outputs=["imf1_max", "vibration_max"], backend="numpy", timings=t_np)
    print(f"\nplain numpy path (the reference kept beside the numba kernels), {n} samples:")
    for stage in ("dynamics", "vmd"):
        print(f"  {stage:<12}{1e3 * t_np[stage] / n:9.3f} ms/eval, {t_np[stage] / st[stage]:5.1f} times the compiled "
              "kernel")

    naive_eps = None
    if args.naive:
        from benchmarks.chain import naive

        ivp, vm = naive(args.naive)
        naive_eps = 1.0 / (ivp + vm)
        ours_core = n / st["total"]
        print(f"\nnaive way on {args.naive} samples, one core: solve_ivp RK45 {ivp:.2f} s + vmdpy {1e3 * vm:.1f} ms "
              f"= {naive_eps:.3f} evals/s")
        print(f"  ours: {ours_core:.0f} evals/s on one core ({ours_core / naive_eps:.0f}x), {chain_eps:.0f} evals/s on "
              f"{workers} cores ({chain_eps / naive_eps:.0f}x the naive way on one core)")

    print("\ntargets:")
    rows = [
        (f"main job end to end < {TARGETS['wall_s']:.0f} s (warm)", wall < TARGETS["wall_s"], f"{wall:.1f} s"),
        (f"whole chain >= {TARGETS['chain_eps']:.0f} evals/s on both cores", chain_eps >= TARGETS["chain_eps"],
         f"{chain_eps:.0f}"),
        (f"peak memory < {TARGETS['memory_gib']:.0f} GiB (all processes)", mem < TARGETS["memory_gib"],
         f"{mem:.2f} GiB"),
        (f"Dask overhead < {TARGETS['dask_share']:.0%} of the wall time", share < TARGETS["dask_share"],
         f"{share:.1%}"),
    ]
    if naive_eps:
        rows.append((f">= {TARGETS['naive_ratio']:.0f}x the naive way's throughput",
                     chain_eps / naive_eps >= TARGETS["naive_ratio"], f"{chain_eps / naive_eps:.0f}x"))
    frac = fraction.get("dynamics", 0.0)
    rows.append((f"dynamics >= {TARGETS['dynamics_flop_fraction']:.0%} of the 1-core dgemm rate",
                 frac >= TARGETS["dynamics_flop_fraction"], f"{frac:.1%}"))
    vmd_ms = 1e3 * st["vmd"] / n
    rows.append((f"VMD <= {TARGETS['vmd_ms_per_signal']} ms per signal per core",
                 vmd_ms <= TARGETS["vmd_ms_per_signal"], f"{vmd_ms:.3f} ms"))
    rows.append((f"(issue 13, study layer) main job <= {ISSUE_WALL_S['warm']:.0f} s warm", wall <= ISSUE_WALL_S["warm"],
                 f"{wall:.1f} s"))
    if not args.no_cold:
        rows.append((f"(issue 13, study layer) main job <= {ISSUE_WALL_S['cold']:.0f} s cold",
                     cold["wall"] <= ISSUE_WALL_S["cold"], f"{cold['wall']:.1f} s"))
    for label, ok, value in rows:
        print(f"  {'PASS' if ok else 'FAIL'}  {label:<48} {value}")
    print(json.dumps({"wall_s": wall, "chain_eps": chain_eps, "memory_gib": mem, "dask_share": share,
                      "naive_ratio": (chain_eps / naive_eps) if naive_eps else None}))
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
