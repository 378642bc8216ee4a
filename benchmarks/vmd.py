"""Time per signal of the batched VMD (target: numba backend <= 2 ms per 1920-sample signal on one core).

Run: python benchmarks/vmd.py [--signals 256] [--vmdpy 8] [--repeats 3]

Signals: gear mesh deflections sampled at 12.8 kHz over 0.15 s (1920 samples):
mean 6 um, harmonics of the 800 Hz mesh frequency (1, 0.5, 0.2 um, amplitudes
+-20 %, random phases), sidebands at 800 +- 33.3 Hz (0.1 um) and 800 +- 20 Hz
(0.05 um), white noise of 0.02-0.3 um (log-uniform), so that the number of
iterations is heavy-tailed as in a study. VMD with K = 4, alpha = 2000,
tau = 0, tol = 1e-7, uniform init. Prints, per backend and batch size, the
median over repeats of the wall time per signal with warm caches (the numba
compile time is reported separately), the iterations, and vmdpy on a few of
the same signals (scaled to unit variance, so that its unscaled stopping test
is ours) with the speed ratio and the largest centre-frequency difference.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from gearuq.physics import vmd as vmd_module
from gearuq.physics.vmd import vmd

FS = 12_800.0
N_TIME = 1920
TARGET_MS = 2.0
SETTINGS = dict(n_modes=4, alpha=2000.0, tau=0.0, tol=1e-7, init="uniform")


def gear_signals(n: int, seed: int = 2024) -> np.ndarray:
    """Mesh deflection [m], shape (n, 1920)."""
    rng = np.random.default_rng(seed)
    t = np.arange(N_TIME) / FS
    x = np.full((n, N_TIME), 6e-6)
    for h, a in ((1, 1e-6), (2, 0.5e-6), (3, 0.2e-6)):
        amp = a * rng.uniform(0.8, 1.2, (n, 1))
        x += amp * np.cos(2 * np.pi * 800.0 * h * t + rng.uniform(0, 2 * np.pi, (n, 1)))
    for df, a in ((33.3, 0.1e-6), (20.0, 0.05e-6)):
        for sign in (-1.0, 1.0):
            x += a * np.cos(2 * np.pi * (800.0 + sign * df) * t + rng.uniform(0, 2 * np.pi, (n, 1)))
    noise = np.exp(rng.uniform(np.log(0.02e-6), np.log(0.3e-6), (n, 1)))
    return x + noise * rng.standard_normal((n, N_TIME))


def time_per_signal(x: np.ndarray, backend: str, batch: int, repeats: int) -> tuple[float, np.ndarray, np.ndarray]:
    """Median over repeats of the wall time per signal [ms] for x processed in batches of ``batch``."""
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = [vmd(x[i : i + batch], backend=backend, **SETTINGS) for i in range(0, len(x), batch)]
        runs.append((time.perf_counter() - t0) / len(x) * 1e3)
    iterations = np.concatenate([r.iterations for r in res])
    converged = np.concatenate([r.converged for r in res])
    return statistics.median(runs), iterations, converged


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--signals", type=int, default=256, help="signals per measurement (a multiple of 256)")
    ap.add_argument("--vmdpy", type=int, default=8, help="signals for the vmdpy comparison (0: skip)")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):  # one core, as a single-threaded Dask worker
        cpu = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
        print(f"pinned to CPU {cpu}")
    x = gear_signals(args.signals)

    # Compile (or load from numba's cache) first; then a from-scratch compile of the same kernel.
    t0 = time.perf_counter()
    vmd(x[:1], backend="numba", **SETTINGS)
    first_call = time.perf_counter() - t0
    import numba

    kernel = vmd_module._numba_kernel()
    fresh = numba.njit(nogil=True, error_model="numpy", fastmath={"reassoc", "nsz"})(vmd_module._admm_loops)
    t0 = time.perf_counter()
    fresh.compile(kernel.signatures[0])
    compile_s = time.perf_counter() - t0
    vmd(x[:1], backend="numpy", **SETTINGS)
    print(f"numba {numba.__version__}: first call {first_call:.2f} s (import + compile or cache load); "
          f"compile from scratch {compile_s:.2f} s")
    print(f"{len(x)} gear signals x {N_TIME} samples, K=4, alpha=2000, tau=0, tol=1e-7; median of {args.repeats} runs")
    print(f"{'backend':<8}{'batch':>6}{'ms/signal':>11}{'iter mean':>11}{'median':>8}{'max':>6}{'conv %':>8}  target")
    results: dict[tuple[str, int], float] = {}
    for backend in ("numba", "numpy"):
        for batch in (1, 16, 256):
            ms, its, conv = time_per_signal(x, backend, batch, args.repeats if backend == "numba" else 1)
            results[backend, batch] = ms
            verdict = ("PASS" if ms <= TARGET_MS else "FAIL") if backend == "numba" else ""
            stats = f"{its.mean():>11.1f}{np.median(its):>8.0f}{its.max():>6d}{100 * conv.mean():>8.1f}"
            print(f"{backend:<8}{batch:>6}{ms:>11.3f}{stats}  {verdict}")
    ok = all(results["numba", b] <= TARGET_MS for b in (1, 16, 256))
    print(f"target numba <= {TARGET_MS:g} ms per signal (single thread): {'PASS' if ok else 'FAIL'}")

    if args.vmdpy <= 0:
        return
    try:
        from vmdpy import VMD
    except ImportError:
        print("vmdpy not installed: comparison skipped")
        return
    sub = x[: args.vmdpy]
    scaled = sub / sub.std(axis=1, keepdims=True)  # unit variance: vmdpy's stopping test is ours
    t0 = time.perf_counter()
    ref = [VMD(s, SETTINGS["alpha"], SETTINGS["tau"], SETTINGS["n_modes"], 0, 1, SETTINGS["tol"]) for s in scaled]
    vmdpy_ms = (time.perf_counter() - t0) / len(sub) * 1e3
    t0 = time.perf_counter()
    ours = [vmd(s, backend="numba", **SETTINGS) for s in sub]
    ours_ms = (time.perf_counter() - t0) / len(sub) * 1e3
    ref_omega = np.array([np.sort(r[2][-1]) for r in ref])
    ref_iter = np.array([r[2].shape[0] for r in ref])
    our_omega = np.concatenate([r.centre_frequency for r in ours])
    our_iter = np.concatenate([r.iterations for r in ours])
    above = ref_omega > 1e-4  # relative differences of the DC modes mean nothing
    rel = np.max(np.abs(our_omega - ref_omega)[above] / ref_omega[above])
    print(f"\nvmdpy on {len(sub)} of the signals (one at a time, scaled to unit variance):")
    print(f"{'':<8}{'ms/signal':>11}{'iter mean':>11}{'us/iter':>9}")
    for name, ms, its in (("vmdpy", vmdpy_ms, ref_iter), ("numba", ours_ms, our_iter)):
        print(f"{name:<8}{ms:>11.3f}{its.mean():>11.1f}{1e3 * ms / its.mean():>9.1f}")
    # mode shapes: vmdpy's modes in the order of its centre frequencies, ours (sorted) on the scaled signal
    shape_err = 0.0
    for r, o, sd in zip(ref, ours, sub.std(axis=1), strict=True):
        ref_modes = r[0][np.argsort(r[2][-1])]
        our_modes = o.modes[0, :, : ref_modes.shape[1]] / sd
        norms = np.linalg.norm(ref_modes, axis=1)
        big = norms > 1e-3 * norms.max()  # modes that carry the signal
        err = np.linalg.norm(our_modes - ref_modes, axis=1)[big] / norms[big]
        shape_err = max(shape_err, float(err.max()))
    print(f"speed-up numba / vmdpy on the same signals: {vmdpy_ms / ours_ms:.0f}x; "
          f"largest relative centre-frequency difference {rel:.1e} (modes above 1e-4 cycles/sample), "
          f"largest relative L2 difference of a mode shape {shape_err:.1e} (targets 1e-3 and 1e-3)")

if __name__ == "__main__":
    main()
