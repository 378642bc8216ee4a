"""Throughput of the model chain per stage and as a whole, against the naive way (solve_ivp + vmdpy).

Run: python benchmarks/chain.py [--samples 1024] [--workers 2] [--naive 3]

Prints, on this machine, with the compiled caches warm (the cold first call is
timed separately), for the main study's model (preset 'paper' with contact loss,
studies/sobol.toml) and samples over its ranges:
- evaluations per second of each stage (stiffness tables, wear, dynamics, VMD,
  features) on one core, and of the whole chain on one core and on ``--workers``
  worker processes;
- the cost of resolving the switches of the contact-loss force law: the dynamics
  stage on the same samples with contact loss and with the linear mesh (which has
  no switches), at the earlier defaults (80 steps, 60 transient meshes), and with
  every sample started static (the periodic start off), in the same run, with the
  switches and refined sub-steps per sample;
- the accuracy settings in use (steps per mesh, transient and record lengths);
- the naive way on a few samples (scipy solve_ivp RK45 per sample, rtol 1e-6,
  plus vmdpy's VMD) and the speed ratio;
- the peak memory of one 1024-sample batch;
- PASS or FAIL for each target of the dynamics/features issue.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import os
import statistics
import subprocess
import sys
import time

import numpy as np

from gearuq.physics.chain import evaluate_chain
from gearuq.physics.params import ModelConfig, preset

TARGETS = {"dynamics_eps": 1000.0, "vmd_ms_per_signal": 0.1, "chain_eps": 5000.0, "memory_gib": 2.0}
OUTPUTS = ["vibration_max", "vibration_rms", "imf1_max", "wear_depth_max", "tvms_mean", "contact_loss_fraction"]


def sobol_like_inputs(n: int, seed: int = 3) -> dict[str, np.ndarray]:
    """Inputs spread over the main study's ranges (D, G, torque, meshing count)."""
    rng = np.random.default_rng(seed)
    return {
        "D": rng.uniform(1.40, 1.60, n),
        "G": np.exp(rng.uniform(np.log(3e-12), np.log(1.1e-11), n)),
        "torque": np.clip(rng.normal(50.0, 5.0, n), 35.0, 65.0),
        "meshing_count": rng.uniform(0.5e8, 1.5e8, n),
    }


MAIN_STUDY = preset("paper", contact_loss=True)


def _chunk(args: tuple[dict[str, np.ndarray], list[str]]) -> int:
    inputs, outputs = args
    evaluate_chain(inputs, MAIN_STUDY, outputs=outputs)
    return len(next(iter(inputs.values())))


def _warm(_: int) -> int:
    evaluate_chain(sobol_like_inputs(4), MAIN_STUDY, outputs=OUTPUTS)
    return os.getpid()


def parallel_throughput(inputs: dict[str, np.ndarray], workers: int, chunk: int) -> float:
    n = len(inputs["D"])
    with cf.ProcessPoolExecutor(workers) as pool:
        list(pool.map(_warm, range(workers)))  # compiled kernels loaded once per worker
        jobs = [({k: v[i:i + chunk] for k, v in inputs.items()}, OUTPUTS) for i in range(0, n, chunk)]
        t0 = time.perf_counter()
        done = sum(pool.map(_chunk, jobs))
        return done / (time.perf_counter() - t0)


def naive(n: int) -> tuple[float, float]:
    """Seconds per evaluation of the naive way: solve_ivp RK45 (rtol 1e-6) per sample, then vmdpy."""
    from gearuq.physics.reference import reference_response

    try:
        from vmdpy import VMD
    except ImportError:  # pragma: no cover - vmdpy is a test extra
        VMD = None
    cfg = preset("paper")
    inputs = sobol_like_inputs(n, seed=9)
    fm = 800.0
    times = (cfg.settings.transient_meshes + np.arange(120 * 16) / 16) / fm  # 12.8 kHz over the kept period
    t_ivp = t_vmd = 0.0
    for i in range(n):
        t0 = time.perf_counter()
        ref = reference_response(cfg, {k: v[i:i + 1] for k, v in inputs.items()}, times=times, method="RK45",
                                 rtol=1e-6, atol=1e-9, dense_points=8)
        t1 = time.perf_counter()
        if VMD is not None:
            sig = (ref.deflection - ref.deflection.mean()) / ref.deflection.std()
            VMD(sig, 2000.0, 0.0, 4, False, 1, 1e-7)
        t_ivp += t1 - t0
        t_vmd += time.perf_counter() - t1
    return t_ivp / n, t_vmd / n


def cold_compile_seconds() -> float:
    """Seconds of the first chain call in a fresh process with an empty numba cache (every kernel compiled)."""
    import tempfile

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    code = (
        f"import sys, time; sys.path.insert(0, {root!r});"
        "from benchmarks.chain import sobol_like_inputs, OUTPUTS, MAIN_STUDY;"
        "from gearuq.physics.chain import evaluate_chain; t = time.perf_counter();"
        "evaluate_chain(sobol_like_inputs(4), MAIN_STUDY, outputs=OUTPUTS); print(time.perf_counter() - t)"
    )
    with tempfile.TemporaryDirectory(prefix="gearuq-numba-cold-") as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def peak_memory_gib(n: int) -> float:
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    code = (
        f"import resource, numpy as np, sys; sys.path.insert(0, {root!r});"
        "from benchmarks.chain import sobol_like_inputs, OUTPUTS;"
        "from gearuq.physics.chain import evaluate_chain; from gearuq.physics.params import preset;"
        f"evaluate_chain(sobol_like_inputs({n}), preset('paper', contact_loss=True), outputs=OUTPUTS);"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    return int(out.strip().splitlines()[-1]) / 2**20  # ru_maxrss is in KiB on Linux


def dynamics_rates(inputs: dict[str, np.ndarray], configs: list[ModelConfig],
                   repeats: int) -> list[tuple[float, float, float]]:
    """For each configuration: dynamics-stage evaluations per second on one core (median of ``repeats``, the
    configurations interleaved so that a change of load on a shared machine touches them alike), the switches
    of the force law per sample in the record, and the share of sub-steps in which a sample switches (from the
    kernel's statistics)."""
    import gearuq.physics.chain as chain

    seen: dict[int, np.ndarray] = {}
    simulate = chain.simulate
    rates: dict[int, list[float]] = {m: [] for m in range(len(configs))}
    current = [0]

    def spy(*a: object, **k: object) -> object:
        response = simulate(*a, **k)  # type: ignore[arg-type]
        seen[current[0]] = response.stats["contact_switches"]
        return response

    chain.simulate = spy  # type: ignore[assignment]
    try:
        for _ in range(repeats):
            for m, config in enumerate(configs):
                current[0] = m
                t: dict[str, float] = {}
                evaluate_chain(inputs, config, outputs=["vibration_max"], timings=t)
                rates[m].append(len(inputs["D"]) / t["dynamics"])
    finally:
        chain.simulate = simulate
    out = []
    for m, config in enumerate(configs):
        s = config.settings
        record_substeps = 120 * s.record_hunting_periods * (s.steps_per_mesh + 2)
        switches = float(np.mean(seen[m]))
        out.append((statistics.median(rates[m]), switches, switches / record_substeps))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1024)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--chunk", type=int, default=256)
    ap.add_argument("--naive", type=int, default=3, help="samples for the naive way (about 2 s each)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cold", action="store_true", help="also time the first call with an empty numba cache")
    args = ap.parse_args()
    cfg = MAIN_STUDY
    s = cfg.settings
    print(f"model: preset 'paper' with contact loss (the main study); accuracy settings: {s.steps_per_mesh} RK4 "
          f"steps per mesh (split at the jumps, and per sample at every switch of the force law), "
          f"{s.transient_meshes} transient meshes, {120 * s.record_hunting_periods} recorded meshes")

    t0 = time.perf_counter()
    evaluate_chain(sobol_like_inputs(4), cfg, outputs=OUTPUTS)
    print(f"first call (numba compile or cache load): {time.perf_counter() - t0:.2f} s")
    if args.cold:
        print(f"cold first call with an empty numba cache (every kernel compiled): {cold_compile_seconds():.1f} s")

    inputs = sobol_like_inputs(args.samples)
    n = args.samples
    runs = []
    for _ in range(args.repeats):
        t: dict[str, float] = {}
        t0 = time.perf_counter()
        evaluate_chain(inputs, cfg, outputs=OUTPUTS, timings=t)
        t["total"] = time.perf_counter() - t0
        runs.append(t)
    med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    print(f"\none core, {n} samples, median of {args.repeats}:")
    print(f"  {'stage':<12}{'ms/sample':>10}{'evals/s':>10}")
    for stage in ("stiffness", "wear", "dynamics", "vmd", "features", "total"):
        print(f"  {stage:<12}{1e3 * med[stage] / n:>10.3f}{n / med[stage]:>10.0f}")

    sub = {k: v[:256] for k, v in inputs.items()}
    configs = [("contact loss, switches resolved (default)", cfg),
            ("linear mesh, no switches", cfg.replace(contact_loss=False)),
            ("contact loss at the earlier defaults (80 steps, 60 transient)",
             cfg.replace(steps_per_mesh=80, transient_meshes=60, initial_state="static")),
            ("linear mesh at the earlier defaults", cfg.replace(contact_loss=False, steps_per_mesh=80,
                                                                 transient_meshes=60, initial_state="static")),
            ("contact loss, every sample from the static start (until stop 23)", cfg.replace(initial_state="static"))]
    repeats = 2 * args.repeats + 1
    print(f"\ndynamics stage, one core, the same {len(sub['D'])} samples, median of {repeats} (interleaved):")
    results = dynamics_rates(sub, [c for _, c in configs], repeats)
    for (label, _), (rate, switches, share) in zip(configs, results, strict=True):
        print(f"  {label:<64}{rate:>7.0f} evals/s   {switches:7.1f} switches per sample "
              f"({100 * share:.2f} % of the sub-steps)")
    for default, earlier in ((0, 1), (2, 3)):
        print(f"  cost of the switch handling ({configs[default][0].split(' ', 2)[-1] if default else 'defaults'}): "
              f"{results[earlier][0] / results[default][0]:.2f}x the time of the linear mesh on the same samples")
    print(f"  the periodic start of the samples that keep contact: {results[4][0] / results[0][0]:.2f}x the time of "
          "the static start with its 100 transient meshes")

    par = parallel_throughput(inputs, args.workers, args.chunk)
    per_core_dyn = n / med["dynamics"]
    dyn_machine = per_core_dyn * args.workers * (par / (n / med["total"]) / args.workers)
    print(f"\nwhole chain on {args.workers} worker processes: {par:.0f} evals/s "
          f"(parallel efficiency {par / (args.workers * n / med['total']):.0%})")

    mem = peak_memory_gib(1024)
    print(f"peak memory of one 1024-sample batch: {mem:.2f} GiB")

    if args.naive:
        ivp, vm = naive(args.naive)
        naive_eps = 1.0 / (ivp + vm)
        print(f"\nnaive way on {args.naive} samples (one core): solve_ivp RK45 {ivp:.2f} s + vmdpy {1e3 * vm:.1f} ms "
              f"per evaluation = {naive_eps:.2f} evals/s")
        print(f"speed ratio: {par / naive_eps:.0f}x (ours on {args.workers} cores), "
              f"{(n / med['total']) / naive_eps:.0f}x per core")

    vmd_ms = 1e3 * med["vmd"] / n
    print("\ntargets:")
    rows = [
        (f"dynamics >= {TARGETS['dynamics_eps']:.0f} evals/s (machine)", dyn_machine >= TARGETS["dynamics_eps"],
         f"{dyn_machine:.0f}"),
        (f"VMD <= {TARGETS['vmd_ms_per_signal']} ms per signal per core", vmd_ms <= TARGETS["vmd_ms_per_signal"],
         f"{vmd_ms:.2f} ms"),
        (f"whole chain >= {TARGETS['chain_eps']:.0f} evals/s (machine)", par >= TARGETS["chain_eps"], f"{par:.0f}"),
        (f"1024-sample batch < {TARGETS['memory_gib']} GiB", mem < TARGETS["memory_gib"], f"{mem:.2f} GiB"),
    ]
    for label, ok, value in rows:
        print(f"  {'PASS' if ok else 'FAIL'}  {label:<48} {value}")


if __name__ == "__main__":
    main()
