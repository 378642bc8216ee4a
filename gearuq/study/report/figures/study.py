"""The figures of a study's analysis and samples: Sobol' indices (with S2 and convergence), Morris screening,
quantiles and Spearman correlations, every output against every input, and the output histograms."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ...ranking import METHOD_NAMES, fmt, level_text
from ...status import Status
from ..labels import quantity_label, short_name, unit_scale
from .style import COLORS, RASTER_POINTS, STATUS_COLORS, FigureRecord, FigureSet, errorbar, log_axis, new_figure

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["sobol_figures", "sobol_overview", "morris_figure", "moments_figures", "scatter_figure",
           "histogram_figure", "roughness_figure"]


def _values(ds: xr.Dataset, name: str, **sel: Any) -> NDArray[np.float64]:
    return np.asarray(ds[name].sel(sel).values, dtype=np.float64)


def _quantity(ds: xr.Dataset, output: str) -> str:
    if "quantity" in ds.coords:
        return str(ds["quantity"].sel(output=output).values)
    return output


def sobol_figures(ds: xr.Dataset, figs: FigureSet, output: str, level: float) -> dict[str, FigureRecord]:
    """Figures of one output of a Sobol' analysis: indices with intervals, P(first) and the second opinion; S2;
    convergence (indices and half-widths against N)."""
    factors = [str(f) for f in ds["factor"].values]
    x = np.arange(len(factors))
    sel = {"output": output}
    pct = level_text(level)
    quantity = _quantity(ds, output)
    s1, st = _values(ds, "S1", **sel), _values(ds, "ST", **sel)
    out: dict[str, FigureRecord] = {}
    second = "second_opinion" in ds
    method = METHOD_NAMES.get(str(ds["second_opinion"].attrs.get("method", "")), "") if second else ""
    ncols = 3 if method else 2
    fig, axes = new_figure(1, ncols, width=7.2 if ncols == 2 else 9.6, height=3.3,
                           gridspec_kw={"width_ratios": [3, 2] + ([2] if method else [])})
    ax = axes[0, 0]
    w = 0.38
    ax.bar(x - w / 2, np.nan_to_num(s1), w, yerr=errorbar(s1, _values(ds, "S1_low", **sel),
                                                           _values(ds, "S1_high", **sel)),
           capsize=3, label="S1 (first order)", color=COLORS[0])
    ax.bar(x + w / 2, np.nan_to_num(st), w, yerr=errorbar(st, _values(ds, "ST_low", **sel),
                                                           _values(ds, "ST_high", **sel)),
           capsize=3, label="ST (total)", color=COLORS[1])
    order = np.argsort(-np.nan_to_num(st, nan=-np.inf))
    top = np.nanmax(np.append(_values(ds, "ST_high", **sel), 1e-9))
    for rank, j in enumerate(order, start=1):
        ax.annotate(f"#{rank}", (x[j] + w / 2, np.nan_to_num(_values(ds, "ST_high", **sel)[j], nan=0.0)),
                    xytext=(0, 3), textcoords="offset points", ha="center", fontsize=7.5)
    for k, shift in (("S1", -w / 2), ("ST", w / 2)):  # an index that is noise is no result: crossed out
        if f"{k}_verdict" in ds:
            for j in np.nonzero(_values(ds, f"{k}_verdict", **sel) == 2)[0]:
                ax.annotate("noise", (x[j] + shift, 0.0), xytext=(0, -12), textcoords="offset points",
                            ha="center", fontsize=7, color=COLORS[3])
                ax.plot([x[j] + shift - w / 2, x[j] + shift + w / 2], [0, np.nan_to_num(s1[j] if k == "S1" else st[j])],
                        color=COLORS[3], lw=1.2)
    ax.set_xticks(x, factors)
    ax.set_ylim(min(0.0, float(np.nanmin(np.append(_values(ds, "S1_low", **sel), 0.0)))) - 0.02, top * 1.15 + 0.02)
    ax.axhline(0.0, color="black", lw=0.6)
    ax.axhline(1.0, color="grey", lw=0.6, ls=":")
    ax.set_xlabel("factor")
    ax.set_ylabel("Sobol' index [-]")
    ax.set_title(f"S1 and ST, {pct} bootstrap percentile intervals")
    ax.legend(loc="upper right")
    ax = axes[0, 1]
    p = _values(ds, "rank_probability", **sel)
    ax.bar(x, np.nan_to_num(p), 0.6, color=[COLORS[2]] * len(x))
    for j in range(len(x)):
        ax.annotate(f"{np.nan_to_num(p[j]):.2f}", (x[j], np.nan_to_num(p[j])), xytext=(0, 2),
                    textcoords="offset points", ha="center", fontsize=7.5)
    ax.set_xticks(x, factors)
    ax.set_ylim(0.0, 1.12)
    ax.set_xlabel("factor")
    ax.set_ylabel("P(ranked first by ST) [-]")
    ax.set_title("probability of ranking first")
    if method:
        ax = axes[0, 2]
        v = _values(ds, "second_opinion", **sel)
        ax.bar(x, np.nan_to_num(v), 0.6, color=[COLORS[4]] * len(x),
               yerr=errorbar(v, _values(ds, "second_opinion_low", **sel), _values(ds, "second_opinion_high", **sel)),
               capsize=3)
        threshold = float(ds["second_opinion_threshold"].sel(sel))
        if np.isfinite(threshold):
            ax.axhline(threshold, color="grey", lw=0.8, ls="--", label="cannot be told from 0 below")
            ax.legend(loc="upper right")
        ax.set_xticks(x, factors)
        ax.set_ylim(0.0, max(1.3 * float(np.nanmax(np.append(_values(ds, "second_opinion_high", **sel), 0.1))),
                             0.1))  # room for the legend above the bars
        ax.set_xlabel("factor")
        ax.set_ylabel(f"{method} index [-]")
        ax.set_title(f"second opinion: {method}")
    fig.suptitle(f"Sobol' indices of {quantity} ({short_name(output)})")
    caption = (f"First-order (S1) and total (ST) Sobol' indices of {quantity} for each factor, with {pct} bootstrap "
               f"percentile intervals (#k: rank by ST; dotted: 1, the largest a true index can be); middle: share of "
               f"bootstrap resamples in which each factor has the largest ST")
    if method:
        caption += f"; right: the moment-independent {method} index of each factor, with its {pct} interval"
    out["indices"] = figs.save(fig, f"sobol_{output}", caption + ".")
    if "S2" in ds:
        s2 = np.asarray(ds["S2"].sel(sel).values, dtype=np.float64)
        s2c = np.asarray(ds["S2_conf"].sel(sel).values, dtype=np.float64)
        upper = np.triu(np.ones_like(s2, dtype=bool), k=1)
        shown = np.where(upper, s2, np.nan)
        fig, axes = new_figure(1, 1, width=4.6, height=3.8)
        ax = axes[0, 0]
        lim = max(float(np.nanmax(np.abs(shown))) if np.isfinite(shown).any() else 0.0, 0.05)
        im = ax.imshow(shown, cmap="RdBu_r", vmin=-lim, vmax=lim)
        for i in range(len(factors)):
            for j in range(len(factors)):
                if upper[i, j] and np.isfinite(s2[i, j]):
                    ax.text(j, i, f"{s2[i, j]:.3f}\n±{s2c[i, j]:.3f}", ha="center", va="center", fontsize=7.5,
                            color="white" if abs(s2[i, j]) > 0.6 * lim else "black")
        ax.set_xticks(range(len(factors)), factors)
        ax.set_yticks(range(len(factors)), factors)
        ax.grid(False)
        ax.set_xlabel("factor")
        ax.set_ylabel("factor")
        ax.set_title(f"second-order indices S2 of {quantity}")
        fig.colorbar(im, ax=ax, label="S2 [-]", shrink=0.85)
        out["s2"] = figs.save(fig, f"sobol_s2_{output}",
                              f"Second-order Sobol' indices S2 of {quantity} for each pair of factors (upper "
                              f"triangle; ± the half-width of SALib's {pct} normal-approximation interval).")
    if "S1_convergence" in ds and "convergence_base_samples" in ds:
        out["convergence"] = _convergence_figure(ds, figs, output, factors, pct, quantity)
    return out


def _convergence_figure(ds: xr.Dataset, figs: FigureSet, output: str, factors: list[str], pct: str,
                        quantity: str) -> FigureRecord:
    sel = {"output": output}
    n = np.asarray(ds["convergence_base_samples"].values, dtype=float)
    target = float(ds["ST"].attrs.get("target_halfwidth", 0.05))
    fig, axes = new_figure(1, 3, width=9.6, height=3.2)
    for k, (name, ax) in enumerate(zip(("S1", "ST"), axes[0][:2], strict=True)):
        conv = np.asarray(ds[f"{name}_convergence"].sel(sel).values, dtype=np.float64)
        est = _values(ds, name, **sel)
        bars = errorbar(est, _values(ds, f"{name}_low", **sel), _values(ds, f"{name}_high", **sel))
        for j, f in enumerate(factors):
            c = COLORS[j % len(COLORS)]
            ax.plot(n, conv[:, j], "o-", color=c, label=f)
            ax.errorbar([n[-1] * (1.06 + 0.05 * j)], [est[j]], yerr=bars[:, j:j + 1], fmt="none", ecolor=c,
                        capsize=3, lw=1.0)
        ax.set_xscale("log", base=2)
        ax.set_xticks(n, [f"{int(v)}" for v in n])
        ax.minorticks_off()
        ax.set_xlabel("base samples N of the nested prefix")
        ax.set_ylabel(f"{name} [-]")
        ax.set_title(f"{name} against N" + (" (bars: interval at full N)" if k == 0 else ""))
    axes[0, 0].legend(loc="best")
    ax = axes[0, 2]
    for name, marker in (("S1", "s--"), ("ST", "o-")):
        key = f"{name}_convergence_halfwidth"
        if key not in ds:
            continue
        hw = np.asarray(ds[key].sel(sel).values, dtype=np.float64)
        for j, f in enumerate(factors):
            if np.isfinite(hw[:, j]).any() and np.nanmax(hw[:, j]) > 0:
                ax.plot(n, hw[:, j], marker, color=COLORS[j % len(COLORS)], label=f"{name} {f}", ms=3)
    worst = float(np.nanmax(np.concatenate([np.asarray(ds[f"{k}_halfwidth"].sel(sel).values, dtype=float)
                                            for k in ("S1", "ST")])))
    if np.isfinite(worst) and worst > 0:
        grid = np.array([n[0], max(n[-1], n[-1] * (worst / target) ** 2)])
        ax.plot(grid, worst * np.sqrt(n[-1] / grid), color="black", lw=0.8, ls=":", label="N^-1/2 from the last")
    ax.axhline(target, color=COLORS[3], lw=1.0, label=f"target {fmt(target)}")
    ax.set_xscale("log", base=2)
    ax.set_xticks(n, [f"{int(v)}" for v in n])
    ax.minorticks_off()
    log_axis(ax, "y")
    ax.set_xlabel("base samples N")
    ax.set_ylabel(f"half-width of the {pct} interval [-]")
    ax.set_title("half-widths against N")
    ax.legend(loc="best", fontsize=6.5, ncol=2)
    fig.suptitle(f"Convergence of the Sobol' indices of {quantity}")
    return figs.save(fig, f"sobol_convergence_{output}",
                     f"S1 and ST of {quantity} computed from the nested prefixes of the design (N/8 ... N base "
                     f"samples; the bars beside the last point are the {pct} percentile intervals at full N); right: "
                     f"the half-width of each index's {pct} interval against N, with the target and the N^-1/2 line "
                     f"through the largest one at full N, which gives the N an index needs.")


def sobol_overview(ds: xr.Dataset, figs: FigureSet) -> FigureRecord:
    """Heat map of ST (with P(first)) for every analysed output and factor: the ranking at a glance."""
    outputs = [str(o) for o in ds["output"].values]
    factors = [str(f) for f in ds["factor"].values]
    st = np.asarray(ds["ST"].values, dtype=float)
    p = np.asarray(ds["rank_probability"].values, dtype=float)
    fig, axes = new_figure(1, 1, width=1.6 + 1.2 * len(factors), height=1.2 + 0.45 * len(outputs))
    ax = axes[0, 0]
    im = ax.imshow(np.clip(np.nan_to_num(st), 0, 1), cmap="viridis", vmin=0, vmax=1, aspect="auto")
    for i in range(len(outputs)):
        for j in range(len(factors)):
            dark = np.nan_to_num(st[i, j]) > 0.6
            ax.text(j, i, f"{st[i, j]:.2f}\nP1 {p[i, j]:.2f}", ha="center", va="center", fontsize=7,
                    color="black" if dark else "white")
    ax.set_xticks(range(len(factors)), factors)
    ax.grid(False)
    ax.set_xlabel("factor")
    ax.set_ylabel("output")
    ax.set_yticks(range(len(outputs)), [_quantity(ds, o) for o in outputs])
    ax.set_title("total Sobol' index ST (P1: probability of ranking first)")
    fig.colorbar(im, ax=ax, label="ST [-]")
    return figs.save(fig, "sobol_overview", "Total Sobol' index ST of each factor for each analysed output, with "
                                            "the bootstrap probability that the factor ranks first (P1).")


def morris_figure(ds: xr.Dataset, figs: FigureSet, output: str, unit: str) -> FigureRecord:
    """mu* against sigma of one output (Morris screening), with the mu* interval."""
    factors = [str(f) for f in ds["factor"].values]
    sel = {"output": output}
    ms, sg, conf = _values(ds, "mu_star", **sel), _values(ds, "sigma", **sel), _values(ds, "mu_star_conf", **sel)
    sc = unit_scale(unit, np.concatenate([ms, sg]))
    fig, axes = new_figure(1, 1, width=5.0, height=3.8)
    ax = axes[0, 0]
    for j, f in enumerate(factors):
        ax.errorbar(sc(ms[j]), sc(sg[j]), xerr=np.nan_to_num(sc(conf[j])), fmt="o", color=COLORS[j % len(COLORS)],
                    capsize=3, label=f)
        ax.annotate(f, (sc(ms[j]), sc(sg[j])), xytext=(4, 4), textcoords="offset points", fontsize=8)
    lim = float(np.nanmax(np.append(sc(np.concatenate([ms + np.nan_to_num(conf), sg])), 1e-12)))
    ax.plot([0, lim], [0, lim], color="grey", lw=0.7, ls="--", label="σ = μ*")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.set_xlabel(f"μ* of {output}{sc.bracket()}")
    ax.set_ylabel(f"σ of {output}{sc.bracket()}")
    ax.set_title(f"Morris screening of {output}")
    ax.legend(loc="upper left")
    return figs.save(fig, f"morris_{output}",
                     f"Morris elementary effects of {output} on the unit cube: mean absolute effect μ* (with its "
                     f"bootstrap interval) against the standard deviation σ; far right = influential, high σ = "
                     f"non-linear or interacting.")


def moments_figures(ds: xr.Dataset, figs: FigureSet, units: dict[str, str]) -> list[FigureRecord]:
    """Quantiles (box from the stored 5-95 % quantiles, mean marker) per output, and the Spearman heat map."""
    outputs = [str(o) for o in ds["output"].values]
    qs = np.asarray(ds["quantile"].values, dtype=float)
    n = len(outputs)
    ncols = min(n, 3)
    nrows = -(-n // ncols)
    fig, axes = new_figure(nrows, ncols, width=min(7.2, 1.2 + 2.4 * ncols), height=1.0 + 2.4 * nrows)
    for k, out in enumerate(outputs):
        ax = axes.flat[k]
        q = np.asarray(ds["quantiles"].sel(output=out).values, dtype=float)
        mean = float(ds["mean"].sel(output=out))
        sc = unit_scale(units.get(out, ""), np.append(q, mean))
        ax.bxp([{"whislo": sc(q[0]).item(), "q1": sc(q[1]).item(), "med": sc(q[2]).item(), "q3": sc(q[3]).item(),
                 "whishi": sc(q[-1]).item(), "fliers": [], "mean": sc(mean).item(), "label": out}],
               showmeans=True, widths=0.5)
        ax.set_xlabel("output")
        ax.set_ylabel(short_name(out) + sc.bracket())
        ax.set_title(f"{out}: {qs[0]:g}-{qs[-1]:g}")
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    fig.suptitle("Quantiles of the outputs")
    recs = [figs.save(fig, "quantiles", "Quantiles of each analysed output over the usable samples: box from the "
                                         "25 % to the 75 % quantile, whiskers at 5 % and 95 %, median line and "
                                         "mean marker.")]
    rho = np.asarray(ds["spearman"].values, dtype=float)
    inputs = [str(i) for i in ds["input"].values]
    fig, axes = new_figure(1, 1, width=1.8 + 1.1 * len(inputs), height=1.2 + 0.45 * n)
    ax = axes[0, 0]
    im = ax.imshow(rho, cmap="RdBu_r", vmin=-1, vmax=1, aspect="auto")
    for i in range(n):
        for j in range(len(inputs)):
            ax.text(j, i, "n/a" if not np.isfinite(rho[i, j]) else f"{rho[i, j]:+.2f}", ha="center", va="center",
                    fontsize=7.5)
    ax.set_xticks(range(len(inputs)), inputs)
    ax.set_yticks(range(n), outputs)
    ax.grid(False)
    ax.set_xlabel("input")
    ax.set_ylabel("output")
    ax.set_title("Spearman rank correlation of each output with each input")
    fig.colorbar(im, ax=ax, label="Spearman ρ [-]")
    recs.append(figs.save(fig, "spearman", "Spearman rank correlation between each analysed output and each "
                                           "sampled input (usable samples only)."))
    return recs


def _status_masks(status: NDArray[np.int8]) -> dict[str, NDArray[np.bool_]]:
    return {s.meaning: status == s for s in (Status.OK, Status.INVALID, Status.FAILED)}


def scatter_figure(figs: FigureSet, output: str, y: NDArray[np.float64], y_unit: str,
                   inputs: dict[str, NDArray[np.float64]], input_units: dict[str, str], log_inputs: set[str],
                   status: NDArray[np.int8]) -> FigureRecord:
    """One output against every input, coloured by sample status; dense point clouds rasterised in the SVG."""
    names = list(inputs)
    ncols = min(len(names), 2 if len(names) <= 4 else 3)
    nrows = -(-len(names) // ncols)
    fig, axes = new_figure(nrows, ncols, width=6.4, height=0.7 + 2.4 * nrows, sharey=True)
    ys = unit_scale(y_unit, y)
    n = y.size
    size = 3.0 if n > 2000 else (8.0 if n > 200 else 22.0)
    masks = _status_masks(status)
    for k, name in enumerate(names):
        ax = axes.flat[k]
        xs = unit_scale(input_units.get(name, ""), inputs[name])
        if name in log_inputs:
            log_axis(ax)
        for st, m in masks.items():
            if not m.any():
                continue
            ax.scatter(xs(inputs[name][m]), ys(y[m]), s=size, color=STATUS_COLORS[st], alpha=0.55 if n > 200 else 0.9,
                       linewidths=0, rasterized=n > RASTER_POINTS, label=f"{st} ({int(m.sum())})")
        ax.set_xlabel(quantity_label(name, xs))
        ax.set_ylabel(quantity_label(output, ys))
        if k % ncols:
            ax.yaxis.label.set_visible(False)  # shared with the first panel of the row
        ax.set_title(f"vs {name}")
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    if masks["invalid"].any() or masks["failed"].any():
        axes.flat[0].legend(loc="best", markerscale=2.0)
    fig.suptitle(f"{short_name(output)} ({output}) against each input")
    return figs.save(fig, f"scatter_{output}",
                     f"{output} of every evaluated sample against each sampled input"
                     + (" (orange: invalid samples, shown with their stored outputs)" if masks["invalid"].any() else "")
                     + ".")


def histogram_figure(figs: FigureSet, outputs: dict[str, NDArray[np.float64]], units: dict[str, str],
                     status: NDArray[np.int8]) -> FigureRecord:
    """Histogram of every scalar output (ok and invalid samples stacked)."""
    names = list(outputs)
    ncols = min(len(names), 3)
    nrows = -(-len(names) // ncols)
    fig, axes = new_figure(nrows, ncols, width=7.2, height=0.7 + 2.2 * nrows)
    masks = _status_masks(status)
    for k, name in enumerate(names):
        ax = axes.flat[k]
        y = outputs[name]
        sc = unit_scale(units.get(name, ""), y)
        finite = np.isfinite(y)
        bins = int(np.clip(np.sqrt(max(finite.sum(), 1)), 5, 50))
        data, colors, labels = [], [], []
        for st in ("ok", "invalid"):
            m = finite & masks[st]
            if m.any():
                data.append(sc(y[m]))
                colors.append(STATUS_COLORS[st])
                labels.append(f"{st} ({int(m.sum())})")
        heavy = False
        if data:
            allv = np.concatenate(data)
            lo, hi = float(allv.min()), float(allv.max())
            if hi <= lo:
                lo, hi = lo - 0.5 * max(abs(lo), 1e-12), hi + 0.5 * max(abs(hi), 1e-12)
            # a heavy tail (1 % of the samples spread wider than the other 99 %) gets a log count axis
            q01, q99 = np.quantile(allv, [0.01, 0.99])
            heavy = allv.size >= 50 and (hi - q99 > q99 - lo or q01 - lo > hi - q01)
            ax.hist(data, bins=np.linspace(lo, hi, bins + 1), stacked=True, color=colors, label=labels, log=heavy)
        ax.set_xlabel(quantity_label(name, sc))
        ax.set_ylabel("samples (log scale)" if heavy else "samples")
        ax.set_title(name)
        if len(data) > 1:
            ax.legend(loc="best")
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    fig.suptitle("Distributions of the scalar outputs over the evaluated samples")
    return figs.save(fig, "histograms", "Histograms of the scalar outputs over every evaluated sample with finite "
                                        "outputs (ok and invalid stacked; for Sobol' designs these include the "
                                        "A, B and AB matrices of the Saltelli scheme).")


def roughness_figure(figs: FigureSet, D: NDArray[np.float64], G: NDArray[np.float64], status: NDArray[np.int8],
                     ra_extrapolation: bool = False) -> FigureRecord:
    """The sampled roughness (D, G) over the Table 2 calibration curve, and the RMS roughness it implies against
    Table 2's grades: where the samples lie relative to real surfaces."""
    from ....physics.params import TABLE2_D, TABLE2_G, TABLE2_RA_UM
    from ....physics.surface import fractal_parameters_from_ra, wm_rms_closed_form

    ok = np.isfinite(D) & np.isfinite(G)
    D, G, status = D[ok], G[ok], status[ok]
    rq = wm_rms_closed_form(D, G) * 1e6
    rq_rows = wm_rms_closed_form(np.array(TABLE2_D), np.array(TABLE2_G)) * 1e6
    fig, axes = new_figure(1, 2, width=7.6, height=3.4)
    ax = axes[0, 0]
    n = D.size
    masks = _status_masks(status)
    for st, m in masks.items():
        if m.any():
            ax.scatter(D[m], G[m], s=3.0 if n > 2000 else 8.0, color=STATUS_COLORS[st], alpha=0.4, linewidths=0,
                       rasterized=n > RASTER_POINTS, label=f"samples, {st} ({int(m.sum())})")
    ra = np.geomspace(TABLE2_RA_UM[0], TABLE2_RA_UM[-1], 200)
    d_cal, g_cal = fractal_parameters_from_ra(ra)
    ax.plot(d_cal, g_cal, color="black", lw=1.2, label="Table 2 calibration, Ra 0.4 ... 3.2 µm")
    ax.plot(TABLE2_D, TABLE2_G, "D", color="black", ms=5, label="Table 2 rows")
    for d, g, r in zip(TABLE2_D, TABLE2_G, TABLE2_RA_UM, strict=True):
        ax.annotate(f"Ra {r:g}", (d, g), xytext=(5, 3), textcoords="offset points", fontsize=7.5)
    log_axis(ax, "y")
    ax.set_xlabel("fractal dimension D [-]")
    ax.set_ylabel("fractal scale G [m]")
    ax.set_title("sampled (D, G) over the Table 2 calibration")
    ax.legend(loc="upper right", fontsize=6.5)
    ax = axes[0, 1]
    bins = np.geomspace(max(float(rq.min()), 1e-4) * 0.9, float(rq.max()) * 1.1, 40)
    ax.hist(rq, bins=bins, color=COLORS[0], alpha=0.8, label=f"samples ({n})")
    for r_row, ra_row in zip(rq_rows, TABLE2_RA_UM, strict=True):
        ax.axvline(r_row, color="black", lw=0.8, ls="--")
        ax.annotate(f"Ra {ra_row:g}", (r_row, 1.0), xycoords=("data", "axes fraction"), xytext=(2, -10),
                    textcoords="offset points", fontsize=7.5)
    log_axis(ax, "x")
    rough = float(np.mean(rq > rq_rows[-1]))
    smooth = float(np.mean(rq < rq_rows[0]))
    ax.set_xlabel("RMS roughness R_q (phase average, closed form) [µm]")
    ax.set_ylabel("samples")
    ax.set_title(f"{100 * rough:.1f} % rougher than Ra 3.2, {100 * smooth:.1f} % smoother than Ra 0.4")
    fig.suptitle("Sampled surface roughness against the paper's Table 2 grades")
    return figs.save(fig, "roughness_samples",
                     "Left: the fractal parameters (D, G) of every evaluated sample over the Table 2 calibration "
                     "curve (D and log G piecewise linear in log Ra, exact at the four rows); right: the RMS "
                     "roughness those samples imply (closed-form phase average of the W-M profile) against that of "
                     f"the four Table 2 grades (dashed): {100 * rough:.1f} % of the samples are rougher than the "
                     f"roughest grade (Ra 3.2 µm, R_q {rq_rows[-1]:.3f} µm), {100 * smooth:.1f} % smoother than the "
                     "smoothest (Ra 0.4 µm)" + (" (the calibration is extrapolated beyond 0.4-3.2 µm)"
                                                  if ra_extrapolation else "") + ".")
