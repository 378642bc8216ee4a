"""The report's analysis section: the Sobol' ranking with intervals, P(first), S2 and convergence; Morris mu*
against sigma; or the moments, quantiles and Spearman correlations of a Monte Carlo or LHS study."""

from __future__ import annotations

import numpy as np

from ..ranking import METHOD_NAMES, OutputRanking, fmt, level_text, ranking, rounds_lines
from ..sensitivity.sobol import transforms_from_attribute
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
        return _sobol(p)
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


def _settings_text(p: Page) -> str:
    """The analysis settings, read from the index variables' attributes."""
    a = p.ds["ST"].attrs
    level = float(a.get("confidence_level", 0.95))
    changed = {o: t for o, t in transforms_from_attribute(a.get("transform")).items() if t != "raw"}
    transform = ("the outputs themselves (raw scale)" if not changed else
                 "the outputs, except " + ", ".join(f"{t}({o})" for o, t in changed.items()))
    method = str(p.ds["second_opinion"].attrs.get("method", "")) if "second_opinion" in p.ds else ""
    second = ""
    if method in METHOD_NAMES:
        so = p.ds["second_opinion"].attrs
        second = (f" The {_e(so.get('long_name', ''))}, with its {level_text(level)} interval "
                  f"({int(so.get('resamples', 0))} resamples), is printed beside ST ({METHOD_NAMES[method]}).")
    factors = ", ".join(str(f) for f in p.ds["factor"].values)
    estimator = _e(a.get("estimator", "SALib"))
    target = fmt(float(a.get("target_halfwidth", 0.05)))
    return (f"<p>Sobol' indices of {_e(transform)} over the factors {_e(factors)}, estimated by {estimator} from "
            f"N = {int(a.get('base_samples', 0))} base samples; intervals are {level_text(level)} bootstrap "
            f"percentile intervals ({int(a.get('resamples', 0))} resamples of the Saltelli blocks); P(first) is the "
            f"share of resamples in which the factor has the largest ST. Verdicts: <em>converged</em> when the "
            f"half-width of the interval is at most the target {target}; otherwise the base samples N that the "
            f"N<sup>-1/2</sup> law of the index's own convergence needs (* provisional: its half-width does not yet "
            f"fall as N<sup>-1/2</sup>); <em>noise</em> when the whole interval lies outside [0, 1] (no "
            f"result).{second}</p>")


def _sobol(p: Page) -> str:
    ds = p.ds
    out = [_settings_text(p)]
    rounds = rounds_lines(p.a)
    if rounds:
        out.append("<h3>Convergence rounds</h3><pre>" + _e("\n".join(rounds)) + "</pre>")
    rankings = ranking(ds)
    p.say("sobol overview")
    out.append("<h3>Ranking at a glance</h3>" + _glance(rankings))
    out.append(_figure_html(sobol_overview(ds, p.figs)))
    level = float(ds["ST"].attrs.get("confidence_level", 0.95))
    for r in rankings:
        o = r.output
        p.say(f"sobol {o}")
        recs = sobol_figures(ds, p.figs, o, level)
        out.append(f'<h3 id="sobol-{_e(o)}">{_e(o)} [{_e(r.unit or "-")}]: '
                   f'{_e(ds[o].attrs.get("long_name", "") if o in ds else "")}</h3>')
        out.append(f"<p>{_e(r.title)}.</p>")
        header = r.header()
        header.insert(2, "inputs")
        rows = []
        for row, cells in zip(r.rows, r.table(), strict=True):
            cells.insert(2, ", ".join(row.inputs))
            rows.append(cells)
        out.append('<div class="wide">' + _table(header, rows, "num") + "</div>")
        out.append("<ul>" + "".join(f"<li>{_e(n)}</li>" for n in r.notes) + "</ul>")
        for key in ("indices", "s2", "convergence"):
            if key in recs:
                out.append(_figure_html(recs[key]))
    return "".join(out)


def _glance(rankings: list[OutputRanking]) -> str:
    """One row per output: factors by decreasing ST, P(first) of the leader, the verdict, the second opinion."""
    rows, outside = [], []
    for r in rankings:
        if not r.rows or not np.isfinite(r.rows[0].st):
            rows.append([r.quantity, "no indices (see the notes)", "", "", ""])
            continue
        ranked = " > ".join(f"{row.factor} ({'noise' if row.st_verdict == 'noise' else fmt(row.st)})"
                            for row in r.rows)
        verdict = next((n for n in r.notes if n.startswith(("converged", "not converged"))), "")
        second = next((n.split(";")[0].removeprefix("second opinion: ") for n in r.notes
                       if n.startswith("second opinion")), "-")
        rows.append([r.quantity, ranked, f"{r.rows[0].factor}: {fmt(r.rows[0].p_first)}",
                     verdict.split(":")[0], second])
        outside += [f"{r.quantity}: {n.split(': ', 1)[1]}" for n in r.notes if n.startswith("outside [0, 1]")]
    text = _table(["analysed quantity", "factors by total index ST", "P(first) of the leader", "verdict",
                   "second opinion"], rows, "num")
    if outside:
        text += ('<div class="note">Indices outside [0, 1] (a true index lies inside): '
                 + _e("; ".join(outside)) + ". An estimate outside [0, 1] whose interval still reaches into it is "
                 "sampling noise at this N; one whose whole interval lies outside is marked noise and not ranked. "
                 "The verdicts say what N would settle them.</div>")
    return text
