"""Figures of a study report: one style, unit scaling, a registry of saved figures, the study plots.

Every figure is drawn under :data:`STYLE` (set here and nowhere else), saved as
PNG (print resolution) and SVG by :meth:`FigureSet.save`, which refuses a
figure whose axes lack labels and records each figure with its axis labels so
the report and its tests can check them. Dense scatter and long time series
are rasterised inside the SVG, which keeps the files small.

This module and :mod:`gearuq.study.paper_figures` are the only matplotlib code
of gearuq. Figures are drawn on the Agg canvas without pyplot: no display is
needed, and the caller's pyplot backend and figure list are left alone.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import ArrayLike, NDArray

from .status import Status

__all__ = [
    "STYLE", "COLORS", "STATUS_COLORS", "style", "FigureRecord", "FigureSet", "UnitScale", "unit_scale",
    "quantity_label", "short_name", "format_value", "agg_figure", "new_figure", "log_axis", "sobol_figures",
    "sobol_overview", "morris_figure", "moments_figures", "scatter_figure", "histogram_figure",
]

#: Okabe-Ito colours (colour-blind safe), in the order of the property cycle.
COLORS = ("#0072B2", "#E69F00", "#009E73", "#D55E00", "#CC79A7", "#56B4E9", "#F0E442", "#000000")
STATUS_COLORS = {Status.OK.meaning: "#0072B2", Status.INVALID.meaning: "#D55E00", Status.FAILED.meaning: "#7F7F7F",
                 Status.PENDING.meaning: "#BBBBBB"}

#: The one style of every report figure.
STYLE: dict[str, Any] = {
    "figure.figsize": (6.4, 4.0),
    "figure.dpi": 100,
    "savefig.dpi": 200,
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.05,
    "font.size": 9.0,
    "axes.titlesize": 9.5,
    "axes.labelsize": 9.0,
    "axes.titleweight": "bold",
    "xtick.labelsize": 8.0,
    "ytick.labelsize": 8.0,
    "legend.fontsize": 7.5,
    "legend.frameon": False,
    "figure.titlesize": 10.5,
    "figure.titleweight": "bold",
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.5,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.prop_cycle": matplotlib.cycler(color=list(COLORS)),
    "lines.linewidth": 1.2,
    "lines.markersize": 4.0,
    "image.cmap": "viridis",
    "svg.fonttype": "none",  # text stays text in the SVG (smaller, searchable)
    # plain tick labels over the range unit_scale leaves unscaled, and no offsets that would contradict the labels
    "axes.formatter.limits": (-3, 5),
    "axes.formatter.useoffset": False,
}

PNG_DPI = 200
#: Above this many points a scatter is rasterised in the SVG.
RASTER_POINTS = 400


@contextlib.contextmanager
def style() -> Iterator[None]:
    """Context in which every report figure is drawn (:data:`STYLE`)."""
    with matplotlib.rc_context(STYLE):
        yield


def new_figure(nrows: int = 1, ncols: int = 1, *, width: float = 6.4, height: float | None = None,
               **kwargs: Any) -> tuple[Figure, NDArray[Any]]:
    """A figure with a grid of axes (always returned as a 2-D array) under the report style; size in inches."""
    height = height if height is not None else 2.6 * nrows + 0.6
    fig = agg_figure(figsize=(width, height), layout="constrained")
    return fig, fig.subplots(nrows, ncols, squeeze=False, **kwargs)


def agg_figure(**kwargs: Any) -> Figure:
    """A matplotlib Figure on an Agg canvas (no pyplot, no display)."""
    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


# -- units ---------------------------------------------------------------------------------------------------------

_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")
_LENGTHS = ((1e-10, 1e12, "pm"), (1e-6, 1e9, "nm"), (1e-3, 1e6, "µm"), (1.0, 1e3, "mm"))


@dataclass(frozen=True)
class UnitScale:
    """How to show values of a unit: multiply by ``factor``, label with ``label`` ('' for a pure number)."""

    factor: float
    label: str

    def __call__(self, values: ArrayLike) -> NDArray[np.float64]:
        return np.asarray(values, dtype=float) * self.factor

    def bracket(self) -> str:
        return f" [{self.label}]" if self.label else " [-]"


def unit_scale(unit: str, values: ArrayLike | None = None) -> UnitScale:
    """Display scaling of ``unit`` (UDUNITS string) for ``values``.

    Lengths in m go to pm / nm / µm / mm by magnitude; ``um`` is shown as µm;
    any other unit (or a pure number) whose values are outside [1e-2, 1e5) gets a
    power of ten, e.g. N/m values near 4e8 are shown in units of 10⁸ N/m.
    """
    unit = (unit or "").strip()
    top = 0.0
    if values is not None:
        v = np.abs(np.asarray(values, dtype=float))
        v = v[np.isfinite(v) & (v > 0)]
        top = float(v.max()) if v.size else 0.0
    if unit == "um":
        return UnitScale(1.0, "µm")
    if unit == "m":
        if top == 0.0:
            return UnitScale(1e6, "µm")
        for limit, factor, label in _LENGTHS:
            if top < limit:
                return UnitScale(factor, label)
        return UnitScale(1.0, "m")
    base = "" if unit in ("1", "-", "") else unit
    if top == 0.0 or 1e-2 <= top < 1e5:
        return UnitScale(1.0, base)
    exp = int(math.floor(math.log10(top)))
    power = "10" + str(exp).translate(_SUPERSCRIPT)
    return UnitScale(10.0**-exp, f"{power} {base}".strip())


#: Short display names of the chain's inputs and outputs (labels stay readable; the HTML gives long names).
SHORT_NAMES = {
    "D": "fractal dimension D", "G": "fractal scale G", "Ra": "roughness grade Ra", "torque": "pinion torque T1",
    "meshing_count": "meshing count N", "hardness": "hardness H", "pressure_viscosity": "pressure-viscosity α_pv",
    "kappa_c": "contact scale κ_c",
    "vibration_max": "max |mesh deflection|", "vibration_rms": "RMS mesh deflection",
    "vibration_rms_ac": "std of mesh deflection", "vibration_mean": "mean mesh deflection",
    "imf1_max": "max |IMF1|", "imf1_rms": "RMS of IMF1", "wear_depth_max": "max wear depth",
    "wear_depth_max_pinion": "max pinion wear depth", "wear_depth_max_gear": "max gear wear depth",
    "tvms_mean": "mean mesh stiffness", "tvms_min": "min mesh stiffness", "tvms_max": "max mesh stiffness",
    "contact_stiffness_mean": "mean contact stiffness", "rms_roughness": "RMS roughness R_rms",
    "profile_error_max": "max profile error e_w", "contact_loss_fraction": "contact-loss fraction",
    "mesh_force_max": "max mesh force", "mesh_force_min": "min mesh force", "dynamic_factor": "dynamic factor",
    "transmission_error_pp": "peak-to-peak transmission error", "kurtosis": "kurtosis",
    "crest_factor": "crest factor", "wear_coefficient_max": "max wear coefficient k_w",
}


def short_name(name: str) -> str:
    """Readable short name of an input or output."""
    return SHORT_NAMES.get(name, name.replace("_", " "))


def quantity_label(name: str, scale: UnitScale) -> str:
    """Axis label 'short name [unit]'."""
    return short_name(name) + scale.bracket()


def format_value(value: float, unit: str = "", digits: int = 4) -> str:
    """A value with its display unit, e.g. ``format_value(4.28e-5, 'm')`` -> '42.84 µm'."""
    if value is None or not np.isfinite(value):
        return "n/a"
    s = unit_scale(unit, [value])
    text = f"{s(value).item():.{digits}g}"
    if s.label.startswith("10") and s.factor != 1.0:  # a power of ten: 3.87×10⁸ N/m
        return f"{text}×{s.label}"
    return f"{text} {s.label}".strip()


# -- registry --------------------------------------------------------------------------------------------------------

@dataclass
class FigureRecord:
    """A saved figure: file names (relative to the report folder), title, caption and each axes' labels."""

    name: str
    png: str
    svg: str
    title: str
    caption: str
    axes: list[dict[str, str]] = field(default_factory=list)
    width: int = 0  # PNG size [px]
    height: int = 0


class FigureSet:
    """Saves figures into ``folder`` (PNG at :data:`PNG_DPI` and SVG) and records them.

    Parameters
    ----------
    folder : Path
        Where the image files go.
    prefix : str
        Path of ``folder`` relative to the report page (e.g. ``'figures/'``).
    """

    def __init__(self, folder: Path, prefix: str = "") -> None:
        self.folder = Path(folder)
        self.prefix = prefix
        self.records: list[FigureRecord] = []
        self.folder.mkdir(parents=True, exist_ok=True)

    def save(self, fig: Figure, name: str, caption: str) -> FigureRecord:
        """Check the labels, write ``name.png`` and ``name.svg``, close the figure, return its record.

        Raises
        ------
        ValueError
            When an axes with content has no x or y label (or a 3-D axes no z label), or
            when the figure has no title, or when ``name`` was already used.
        """
        if any(r.name == name for r in self.records):
            raise ValueError(f"figure name {name!r} used twice in one report")
        title = fig.get_suptitle() or ""
        labels = axes_labels(fig)
        if not title and len(labels) == 1:
            title = labels[0]["title"]
        if not title:
            raise ValueError(f"figure {name!r} has no title (suptitle, or the title of its single axes)")
        for lab in labels:
            missing = [k for k in ("xlabel", "ylabel") + (("zlabel",) if "zlabel" in lab else ()) if not lab[k]]
            if missing:
                raise ValueError(f"figure {name!r}: axes {lab['title']!r} has no {' or '.join(missing)}")
        png, svg = f"{name}.png", f"{name}.svg"
        fig.savefig(self.folder / png, dpi=PNG_DPI)
        fig.savefig(self.folder / svg)
        from PIL import Image

        with Image.open(self.folder / png) as im:
            width, height = im.size
        record = FigureRecord(name, self.prefix + png, self.prefix + svg, title, caption, labels, width, height)
        self.records.append(record)
        return record


def axes_labels(fig: Figure) -> list[dict[str, str]]:
    """Title and axis labels of every content axes of ``fig`` (colour bars and hidden axes left out)."""
    out = []
    for ax in fig.get_axes():
        if not ax.get_visible() or not ax.axison or ax.get_label() == "<colorbar>":
            continue
        lab = {"title": ax.get_title() or ax.get_title(loc="left"), "xlabel": ax.get_xlabel(),
               "ylabel": ax.get_ylabel()}
        if hasattr(ax, "get_zlabel"):
            lab["zlabel"] = ax.get_zlabel()
        out.append(lab)
    return out


# -- study figures --------------------------------------------------------------------------------------------------

def log_axis(ax: Axes, which: str = "x") -> None:
    """Log scale with plain tick labels at 1, 2, 5 x 10^k (no crowded minor labels)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    axis = ax.xaxis if which == "x" else ax.yaxis
    (ax.set_xscale if which == "x" else ax.set_yscale)("log")
    axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def _values(ds, name: str, **sel: Any) -> NDArray[np.float64]:
    return np.asarray(ds[name].sel(**sel).values, dtype=float)


def _errorbar(est: NDArray[np.float64], low: NDArray[np.float64], high: NDArray[np.float64]) -> NDArray[np.float64]:
    """Asymmetric error bar lengths (2, n) from a percentile interval; never negative, NaN -> 0."""
    lo = np.nan_to_num(est - low, nan=0.0)
    hi = np.nan_to_num(high - est, nan=0.0)
    return np.vstack([np.maximum(lo, 0.0), np.maximum(hi, 0.0)])


def sobol_figures(ds, figs: FigureSet, output: str, level: float) -> dict[str, FigureRecord]:
    """Figures of one output of a Sobol' analysis: indices with intervals and P(first), S2, convergence."""
    factors = [str(f) for f in ds["factor"].values]
    x = np.arange(len(factors))
    sel = {"output": output}
    s1, st = _values(ds, "S1", **sel), _values(ds, "ST", **sel)
    out: dict[str, FigureRecord] = {}
    fig, axes = new_figure(1, 2, width=7.2, height=3.3, gridspec_kw={"width_ratios": [3, 2]})
    ax = axes[0, 0]
    w = 0.38
    ax.bar(x - w / 2, np.nan_to_num(s1), w, yerr=_errorbar(s1, _values(ds, "S1_low", **sel),
                                                           _values(ds, "S1_high", **sel)),
           capsize=3, label="S1 (first order)", color=COLORS[0])
    ax.bar(x + w / 2, np.nan_to_num(st), w, yerr=_errorbar(st, _values(ds, "ST_low", **sel),
                                                           _values(ds, "ST_high", **sel)),
           capsize=3, label="ST (total)", color=COLORS[1])
    order = np.argsort(-np.nan_to_num(st, nan=-np.inf))
    top = np.nanmax(np.append(_values(ds, "ST_high", **sel), 1e-9))
    for rank, j in enumerate(order, start=1):
        ax.annotate(f"#{rank}", (x[j] + w / 2, np.nan_to_num(_values(ds, "ST_high", **sel)[j], nan=0.0)),
                    xytext=(0, 3), textcoords="offset points", ha="center", fontsize=7.5)
    ax.set_xticks(x, factors)
    ax.set_ylim(min(0.0, float(np.nanmin(np.append(_values(ds, "S1_low", **sel), 0.0)))) - 0.02, top * 1.15 + 0.02)
    ax.axhline(0.0, color="black", lw=0.6)
    ax.set_xlabel("factor")
    ax.set_ylabel("Sobol' index [-]")
    ax.set_title(f"S1 and ST, {level:.0%} bootstrap percentile intervals")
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
    fig.suptitle(f"Sobol' indices of {short_name(output)} ({output})")
    out["indices"] = figs.save(fig, f"sobol_{output}",
                               f"First-order (S1) and total (ST) Sobol' indices of {output} for each factor, with "
                               f"{level:.0%} bootstrap percentile intervals (#k: rank by ST); right: share of "
                               f"bootstrap resamples in which each factor has the largest ST.")
    if "S2" in ds:
        s2 = np.asarray(ds["S2"].sel(**sel).values, dtype=float)
        s2c = np.asarray(ds["S2_conf"].sel(**sel).values, dtype=float)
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
        ax.set_title(f"second-order indices S2 of {output}")
        fig.colorbar(im, ax=ax, label="S2 [-]", shrink=0.85)
        out["s2"] = figs.save(fig, f"sobol_s2_{output}",
                              f"Second-order Sobol' indices S2 of {output} for each pair of factors (upper "
                              f"triangle; ± the half-width of the normal-approximation interval).")
    if "S1_convergence" in ds and "convergence_base_samples" in ds:
        n = np.asarray(ds["convergence_base_samples"].values, dtype=float)
        fig, axes = new_figure(1, 2, width=7.2, height=3.2, sharey=True)
        for k, (name, ax) in enumerate(zip(("S1", "ST"), axes[0])):
            conv = np.asarray(ds[f"{name}_convergence"].sel(**sel).values, dtype=float)
            est = _values(ds, name, **sel)
            bars = _errorbar(est, _values(ds, f"{name}_low", **sel), _values(ds, f"{name}_high", **sel))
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
        fig.suptitle(f"Convergence of the Sobol' indices of {output}")
        out["convergence"] = figs.save(fig, f"sobol_convergence_{output}",
                                       f"S1 and ST of {output} computed from the nested prefixes of the design "
                                       f"(N/8 ... N base samples); the bars beside the last point are the "
                                       f"{level:.0%} percentile intervals at full N.")
    return out


def sobol_overview(ds, figs: FigureSet) -> FigureRecord:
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
    ax.set_yticks(range(len(outputs)), outputs)
    ax.grid(False)
    ax.set_xlabel("factor")
    ax.set_ylabel("output")
    ax.set_title("total Sobol' index ST (P1: probability of ranking first)")
    fig.colorbar(im, ax=ax, label="ST [-]")
    return figs.save(fig, "sobol_overview", "Total Sobol' index ST of each factor for each analysed output, with "
                                            "the bootstrap probability that the factor ranks first (P1).")


def morris_figure(ds, figs: FigureSet, output: str, unit: str) -> FigureRecord:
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


def moments_figures(ds, figs: FigureSet, units: dict[str, str]) -> list[FigureRecord]:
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
