"""Issue 17, item 4: the two roughness designs of the main study on the main job's outputs, at the same N.

    python benchmarks/designs.py [N] [--workers W]      # default N = 2048 (first order: 5 N evaluations each)

Runs ``studies/sobol_box.toml`` (D and G independent, the box) and ``studies/sobol.toml`` (Ra over Table 2's
grades, D and G from the calibration with its declared scatter) at the same base sample count N, without rounds
(each at a fixed N), with ``contact_loss_fraction`` as an extra output, then prints per design: the share of
samples with contact loss, the samples rougher than Table 2's roughest row (Ra 3.2) and smoother than its smoothest
(Ra 0.4) by their closed-form RMS roughness, the largest wear depth, the kurtosis of each output over all rows, and
each output's ST with its interval and the largest half-width of any S1/ST. The archives go to
``results/designs/`` (their ``show`` has the rest). Timings are those of a shared machine: noisy.
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUTPUTS = ["vibration_max", "vibration_rms", "imf1_max", "wear_depth_max", "tvms_mean"]


def variant(path: Path, n: int, name: str) -> str:
    """The study file at ``path`` with N = n, no rounds, another name, and contact_loss_fraction stored."""
    text = path.read_text()
    text = re.sub(r"(?m)^name = \"[^\"]+\"", f'name = "{name}"', text, count=1)
    text = re.sub(r"(?m)^samples = \d+", f"samples = {n}", text, count=1)
    text = re.sub(r"(?m)^(max_evaluations|max_wall_time) = .*$", "", text)
    text = text.replace('"tvms_mean"]', '"tvms_mean", "contact_loss_fraction"]', 1)
    return text


def kurtosis(y: np.ndarray) -> float:
    d = y - y.mean()
    return float(np.mean(d**4) / np.mean(d**2) ** 2)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("samples", nargs="?", type=int, default=2048)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default=str(ROOT / "results" / "designs"))
    args = parser.parse_args()
    sys.path.insert(0, str(ROOT))
    import gearuq
    from gearuq.physics.params import TABLE2_D, TABLE2_G
    from gearuq.physics.surface import wm_rms_closed_form
    from gearuq.study.schema import parse_study

    rq_rows = wm_rms_closed_form(np.array(TABLE2_D), np.array(TABLE2_G))
    results = {}
    for label, file in (("box (D, G independent)", "sobol_box.toml"), ("calibrated (Ra, Table 2)", "sobol.toml")):
        name = f"design_{file.removesuffix('.toml')}_{args.samples}"
        study = parse_study(variant(ROOT / "studies" / file, args.samples, name), ROOT / "studies" / file)
        t0 = time.perf_counter()
        ds = gearuq.run_study(study, out=args.out, workers=args.workers, quiet=True, force=True)
        seconds = time.perf_counter() - t0
        rq = wm_rms_closed_form(ds["D"].values, ds["G"].values)
        loss = ds["contact_loss_fraction"].values
        results[label] = (ds, seconds, rq, loss)
    print(f"# Issue 17: the roughness designs at N = {args.samples} ({5 * args.samples} evaluations each, first order, "
          f"{args.workers} workers; shared machine, timings noisy)\n")
    print("| measure | " + " | ".join(results) + " |")
    print("|---|" + "---|" * len(results))

    def row(title: str, cells: list[str]) -> None:
        print(f"| {title} | " + " | ".join(cells) + " |")

    row("wall time of the run [s]", [f"{r[1]:.0f}" for r in results.values()])
    row("samples with contact loss", [f"{100 * np.mean(r[3] > 0):.1f} % (mean {100 * r[3].mean():.1f} % of the record)"
                                      for r in results.values()])
    row("rougher than the Ra 3.2 row (R_q > %.3f um)" % (1e6 * rq_rows[-1]),
        [f"{100 * np.mean(r[2] > rq_rows[-1]):.1f} %" for r in results.values()])
    row("smoother than the Ra 0.4 row (R_q < %.4f um)" % (1e6 * rq_rows[0]),
        [f"{100 * np.mean(r[2] < rq_rows[0]):.1f} %" for r in results.values()])
    row("R_q range [um]", [f"{1e6 * r[2].min():.4f} .. {1e6 * r[2].max():.3f}" for r in results.values()])
    row("largest wear depth [um]", [f"{1e6 * np.nanmax(r[0]['wear_depth_max'].values):.1f}" for r in results.values()])
    for o in OUTPUTS:
        row(f"kurtosis of {o}", [f"{kurtosis(r[0][o].values):.1f}" for r in results.values()])
    for o in OUTPUTS:
        cells = []
        for ds, *_ in results.values():
            hw = float(np.nanmax(np.concatenate([ds["S1_halfwidth"].sel(output=o).values,
                                                 ds["ST_halfwidth"].sel(output=o).values])))
            st = ", ".join(f"{f} {float(ds['ST'].sel(output=o, factor=f)):.3g} "
                           f"[{float(ds['ST_low'].sel(output=o, factor=f)):.3g}, "
                           f"{float(ds['ST_high'].sel(output=o, factor=f)):.3g}]" for f in ds["factor"].values)
            cells.append(f"max hw {hw:.3g}; ST {st}")
        row(f"{o}: largest S1/ST half-width; ST", cells)
    return 0


if __name__ == "__main__":
    sys.exit(main())
