"""The report's analysis section: the Sobol' ranking with intervals, P(first), S2 and convergence; Morris mu*
against sigma; or the moments, quantiles and Spearman correlations of a Monte Carlo or LHS study."""

from __future__ import annotations

import numpy as np

from ..factors import factor_inputs
from .figures.study import moments_figures, morris_figure, sobol_figures, sobol_overview
from .html import escape as _e
from .html import figure_html as _figure_html
from .html import table as _table
from .labels import format_value
from .page import Page

__all__ = ["section"]


def section(p: Page) -> str | None:
    """The sensitivity analysis: Sobol' indices and their ranking, Morris screening, or moments and correlations."""
    ds, analysis = p.ds, p.a.get("analysis", "")
    units = {o: p.unit(o) for o in p.analysed}
    out: list[str] = []
    if analysis == "sobol" and "ST" in ds:
        level = float(p.a.get("confidence_level") or 0.95)
        level = float(ds["ST"].attrs.get("confidence_level", level))
        outputs = [str(o) for o in ds["output"].values]
        group_inputs = factor_inputs(p.ds)
        out.append(f"<p>Sobol' indices over the factors {', '.join(_e(f) for f in ds['factor'].values)}; "
                   f"intervals are {level:.0%} bootstrap percentile intervals (S1_low/S1_high, ST_low/ST_high); "
                   f"P(first) is the share of bootstrap resamples in which the factor has the largest ST. The "
                   f"convergence plots use the nested prefixes of the design (N/8 to N).</p>")
        p.say("sobol overview")
        out.append("<h3>Ranking at a glance</h3>" + _glance(p, outputs, units))
        out.append(_figure_html(sobol_overview(ds, p.figs)))
        for o in outputs:
            p.say(f"sobol {o}")
            recs = sobol_figures(ds, p.figs, o, level)
            out.append(f'<h3 id="sobol-{_e(o)}">{_e(o)} [{_e(units.get(o) or "-")}]: '
                       f'{_e(ds[o].attrs.get("long_name", "") if o in ds else "")}</h3>')
            out.append(_ranking_table(p, o, group_inputs))
            for key in ("indices", "s2", "convergence"):
                if key in recs:
                    out.append(_figure_html(recs[key]))
        return "".join(out)
    if analysis == "morris" and "mu_star" in ds:
        out.append("<p>Morris screening on the unit cube: μ* is the mean absolute elementary effect (in the "
                   "output's unit per full range of the factor), σ the standard deviation of the effects.</p>")
        for o in [str(v) for v in ds["output"].values]:
            rows = []
            for f in ds["factor"].values:
                sel = {"output": o, "factor": f}
                rows.append([f, format_value(float(ds["mu_star"].sel(sel)), units.get(o, "")),
                             format_value(float(ds["mu_star_conf"].sel(sel)), units.get(o, "")),
                             format_value(float(ds["mu"].sel(sel)), units.get(o, "")),
                             format_value(float(ds["sigma"].sel(sel)), units.get(o, ""))])
            rows.sort(key=lambda r: -float(ds["mu_star"].sel(output=o, factor=r[0])))
            out.append(f"<h3>{_e(o)}</h3>" + _table(["factor", "μ*", "± interval", "μ", "σ"], rows, "num"))
            out.append(_figure_html(morris_figure(ds, p.figs, o, units.get(o, ""))))
        return "".join(out)
    if "quantiles" in ds and "mean" in ds and "spearman" in ds:
        qs = [float(q) for q in ds["quantile"].values]
        rows = []
        for o in [str(v) for v in ds["output"].values]:
            q = ds["quantiles"].sel(output=o).values
            rows.append([o, format_value(float(ds["mean"].sel(output=o)), units.get(o, "")),
                         format_value(float(ds["std"].sel(output=o)), units.get(o, ""))]
                        + [format_value(float(v), units.get(o, "")) for v in q])
        out.append("<p>Moments and quantiles of each analysed output over the usable samples, and the "
                   "Spearman rank correlation with each input.</p>")
        out.append(_table(["output", "mean", "std"] + [f"q {p:g}" for p in qs], rows, "num"))
        for rec in moments_figures(ds, p.figs, units):
            out.append(_figure_html(rec))
        return "".join(out)
    return None


def _glance(p: Page, outputs: list[str], units: dict[str, str]) -> str:
    """One row per output: factors by decreasing ST, P(first) of the leader, and a warning on wide intervals."""
    ds = p.ds
    rows, noisy = [], []
    for o in outputs:
        st = np.asarray(ds["ST"].sel(output=o).values, dtype=float)
        if not np.isfinite(st).any():
            rows.append([o, "no indices (see the notes)", "", ""])
            continue
        order = np.argsort(-np.nan_to_num(st, nan=-np.inf))
        f = [str(ds["factor"].values[j]) for j in order]
        p1 = float(ds["rank_probability"].sel(output=o, factor=f[0]))
        ranked = " > ".join(f"{name} ({st[j]:.2f})" for name, j in zip(f, order, strict=True))
        rows.append([o, ranked, f"{f[0]}: {p1:.2f}", f"{float(np.nansum(ds['S1'].sel(output=o).values)):.2f}"])
        hi = np.asarray(ds["ST_high"].sel(output=o).values, dtype=float)
        lo = np.asarray(ds["S1_low"].sel(output=o).values, dtype=float)
        if np.nanmax(hi) > 1.0 or np.nanmin(lo) < 0.0:
            noisy.append(o)
    text = _table(["output", "factors by total index ST", "P(first) of the leader", "sum of S1"], rows, "num")
    if noisy:
        text += (f'<div class="note">Intervals reaching outside [0, 1] ({_e(", ".join(noisy))}) show the '
                 f"estimator's sampling noise at this N (heavy-tailed outputs); the ranking is still settled "
                 f"where P(first) is close to 1. <code>gearuq run --extend</code> doubles N.</div>")
    return text


def _ranking_table(p: Page, output: str, group_inputs: dict[str, list[str]]) -> str:
    ds = p.ds
    st = np.asarray(ds["ST"].sel(output=output).values, dtype=float)
    order = np.argsort(-np.nan_to_num(st, nan=-np.inf))
    rows = []
    for rank, j in enumerate(order, start=1):
        f = str(ds["factor"].values[j])
        sel = {"output": output, "factor": f}
        v = {k: float(ds[k].sel(sel)) for k in ("S1", "S1_low", "S1_high", "ST", "ST_low", "ST_high",
                                                 "rank_probability")}
        rows.append([rank, f, ", ".join(group_inputs.get(f, [f])), f"{v['ST']:.3f}",
                     f"[{v['ST_low']:.3f}, {v['ST_high']:.3f}]", f"{v['S1']:.3f}",
                     f"[{v['S1_low']:.3f}, {v['S1_high']:.3f}]", f"{v['rank_probability']:.2f}"])
    s1sum = float(np.nansum(ds["S1"].sel(output=output).values))
    return (_table(["rank", "factor", "inputs", "ST", "ST interval", "S1", "S1 interval", "P(first)"], rows, "num")
            + f"<p>Sum of S1 = {s1sum:.3f} (1 − sum: share of the variance due to interactions).</p>")
