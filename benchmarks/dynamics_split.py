"""Where the dynamics stage's time goes: each integrator run of one chunk of the main study, timed.

Run: python benchmarks/dynamics_split.py [--samples 256] [--repeats 3] [--seed 3]

For the main study's model (preset 'paper' with contact loss) and samples over its ranges, in one
process with warm caches, :func:`gearuq.physics.dynamics.simulate` integrates a chunk in up to six
runs of the compiled kernel: the monodromy matrices of the periodic start (11 start states per
sample, one mesh period), the mesh-periodic orbit (one period), the steady orbits of the samples that
keep clear of the flank's edge (5 one-period runs each) and their record's statistics in closed form from
them (no kernel run: ``_closed_form_statistics``, timed as a run of its own; or, where the closed form does
not hold, the record synthesised from them in the kernel, with no RK4 stages and no checks for a switch
of the force law), the record of those near
it (with the checks), and the transient and record of the samples that separate, from static
equilibrium (with the checks and the refinement of every sub-step that switches the law). The
script prints, per run (median over ``--repeats`` evaluations of the same chunk): its samples, mesh
periods, whether the law is checked, its time, its time per sample and mesh period, and its share
of the dynamics stage, with the rest of the stage (tables, lane blocks, the periodic start's
solves) and the contact switches per separating sample. Levers show up here before they are
measured A/B.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.chain import OUTPUTS, sobol_like_inputs  # noqa: E402
from gearuq.physics import _dynamics_layout as layout  # noqa: E402
from gearuq.physics import dynamics  # noqa: E402
from gearuq.physics.chain import evaluate_chain  # noqa: E402
from gearuq.physics.params import preset  # noqa: E402


def _label(periods: int, first: int, contact_loss: bool, force_stats: bool | None, kw: dict) -> str:
    if kw.get("node_states") is not None:
        return "steady orbit (5 per sample)"
    if kw.get("steady") is not None:
        return "record, clear (synthesised)"
    if periods == 1 and not contact_loss:
        return "periodic orbit" if force_stats else "monodromy"
    if first == 0:
        return "separating (static start)"
    return "record, near the edge" if contact_loss else "record, clear"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=256, help="samples of the chunk (the main study's chunk size)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=3)
    args = ap.parse_args()
    cfg = preset("paper", contact_loss=True)
    outputs = [o for o in OUTPUTS if o != "contact_loss_fraction"]
    inputs = sobol_like_inputs(args.samples, seed=args.seed)
    evaluate_chain(sobol_like_inputs(8), cfg, outputs=outputs)  # compiled kernels loaded

    original = dynamics._Integrator.run
    log: list[tuple[str, int, int, bool, float, float]] = []

    def timed(self, tables, rows, par, z0, first, n_tr, n_rec, contact_loss, keep_series, **kw):  # type: ignore[no-untyped-def]
        t0 = time.perf_counter()
        out = original(self, tables, rows, par, z0, first, n_tr, n_rec, contact_loss, keep_series, **kw)
        seconds = time.perf_counter() - t0
        periods = n_tr + n_rec - first
        switches = (float(np.mean(out[1][:, layout.CONTACT_SWITCHES])) / max(n_rec, 1)
                    if contact_loss and len(rows) else 0.0)
        log.append((_label(periods, first, contact_loss, kw.get("force_stats"), kw), len(rows), periods,
                    bool(contact_loss), seconds, switches))
        return out

    closed_form = dynamics._closed_form_statistics

    def timed_closed_form(parts, h_sub, first, meshes, teeth, drive):  # type: ignore[no-untyped-def]
        t0 = time.perf_counter()
        out = closed_form(parts, h_sub, first, meshes, teeth, drive)
        log.append(("record, clear (closed form)", parts.shape[0], meshes, False, time.perf_counter() - t0, 0.0))
        return out

    dynamics._Integrator.run = timed  # type: ignore[method-assign]
    dynamics._closed_form_statistics = timed_closed_form
    runs, stage = [], []
    try:
        for _ in range(args.repeats):
            log.clear()
            t: dict[str, float] = {}
            evaluate_chain(inputs, cfg, outputs=outputs, timings=t)
            runs.append(list(log))
            stage.append(t["dynamics"])
    finally:
        dynamics._Integrator.run = original  # type: ignore[method-assign]
        dynamics._closed_form_statistics = closed_form
    n = args.samples
    dyn = statistics.median(stage)
    print(f"dynamics stage: {1e3 * dyn / n:.3f} ms per evaluation on one core ({n} samples, median of "
          f"{args.repeats}; the main study's model, contact loss on)")
    print(f"  {'run':<28}{'samples':>8}{'periods':>8}{'checks':>7}{'ms':>9}{'us/sample/period':>18}"
          f"{'ms/eval':>9}{'share':>7}")
    total = 0.0
    for k, (label, rows, periods, checks, _, switches) in enumerate(runs[0]):
        sec = statistics.median(r[k][4] for r in runs)
        total += sec
        per = f"{1e6 * sec / (rows * periods):18.2f}" if rows * periods else f"{'-':>18}"
        print(f"  {label:<28}{rows:8d}{periods:8d}{'yes' if checks else 'no':>7}{1e3 * sec:9.1f}{per}"
              f"{1e3 * sec / n:9.3f}{sec / dyn:7.0%}")
        if label.startswith("separating"):
            print(f"  {'':<28}{'':8}{'':8}{'':7}  {switches:.2f} contact switches per sample and record mesh period")
    print(f"  {'the rest (tables, lane blocks, solves)':<58}{1e3 * (dyn - total):9.1f}{'':18}"
          f"{1e3 * (dyn - total) / n:9.3f}{(dyn - total) / dyn:7.0%}")


if __name__ == "__main__":
    main()
