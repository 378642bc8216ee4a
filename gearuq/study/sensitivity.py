"""Sensitivity analysis of an archive's outputs: Sobol' (SALib), Morris (SALib), moments and quantiles.

Failed and invalid samples are handled by the study's ``[analysis] on_failure``
policy before SALib sees anything (SALib silently returns zeros on one NaN):

* ``drop`` (default): drop every Saltelli block (or Morris trajectory) with a
  failed, invalid or pending sample, and say how many;
* ``keep_invalid``: as ``drop`` for failed samples, but analyse invalid ones
  (finite outputs of a questionable model state, e.g. the paper's linear mesh
  in tension);
* ``refuse``: no indices at all while any sample is not ok.

Sobol' confidence intervals: SALib's normal-approximation half-width
(``*_conf``) and bootstrap percentile intervals (``*_low``, ``*_high``) from the
same seeded resamples; ``rank_probability`` is the share of resamples in which
each factor has the largest total index. Convergence: the indices of the nested
prefixes N/8, N/4, N/2, N of the design (each a valid Sobol' design).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .sampling import bootstrap_seed, salib_problem
from .schema import Study
from .status import Status, status_counts

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["analyse", "AnalysisResult", "usable_rows", "QUANTILES"]

QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)
#: Every variable (and dimension) the analysis may write into an archive; run replaces them, verify recomputes them.
ANALYSIS_VARIABLES = ("S1", "S1_conf", "S1_low", "S1_high", "ST", "ST_conf", "ST_low", "ST_high", "rank_probability",
                      "S2", "S2_conf", "S1_convergence", "ST_convergence", "convergence_base_samples",
                      "convergence_blocks", "mu", "mu_star", "sigma", "mu_star_conf", "mean", "std", "quantiles",
                      "spearman")
ANALYSIS_DIMS = ("output", "factor", "factor_b", "level", "quantile")
CONVERGENCE_RESAMPLES = 200
MIN_BLOCKS = 4


@dataclass
class AnalysisResult:
    """The analysis as an xarray Dataset (``dataset``) and human-readable notes on what was done."""

    dataset: xr.Dataset
    notes: list[str] = field(default_factory=list)


def usable_rows(status: NDArray[np.int8], block: NDArray[np.int64], policy: str, by_block: bool
                ) -> tuple[NDArray[np.bool_], int, int]:
    """Rows the analysis may use, the number of blocks kept and dropped."""
    ok = status == Status.OK
    if policy == "keep_invalid":
        ok = ok | (status == Status.INVALID)
    if not by_block:
        return ok, int(ok.sum()), int((~ok).sum())
    blocks = np.unique(block)
    bad_blocks = np.unique(block[~ok])
    keep = ~np.isin(block, bad_blocks)
    return keep, int(blocks.size - bad_blocks.size), int(bad_blocks.size)


def analyse(study: Study, *, unit: NDArray[np.float64], block: NDArray[np.int64], status: NDArray[np.int8],
            outputs: dict[str, NDArray[np.float64]], inputs: dict[str, NDArray[np.float64]]) -> AnalysisResult:
    """Analyse the stored outputs of ``study`` (scalar outputs only)."""
    import xarray as xr

    notes: list[str] = []
    names = [n for n in study.outputs if n in outputs and outputs[n].ndim == 1]
    skipped = [n for n in study.outputs if n in outputs and outputs[n].ndim > 1]
    if skipped:
        notes.append(f"vector outputs stored but not analysed: {', '.join(skipped)}")
    n_total = status.size
    counts = status_counts(status)
    not_ok = n_total - counts["ok"]
    policy = study.analysis.on_failure
    if study.design == "grid" or not names:
        if not names:
            notes.append("no scalar outputs to analyse")
        return AnalysisResult(xr.Dataset(attrs={"analysis_notes": "\n".join(notes)}), notes)
    if not_ok and policy == "refuse":
        notes.append(f"analysis refused ([analysis] on_failure = 'refuse'): {counts['failed']} failed, "
                     f"{counts['invalid']} invalid, {counts['pending']} pending of {n_total} samples")
        return AnalysisResult(xr.Dataset(attrs={"analysis_notes": "\n".join(notes)}), notes)
    by_block = study.design in ("sobol", "morris")
    keep, kept, dropped = usable_rows(status, block, policy, by_block)
    unit_name = {"sobol": "Saltelli blocks", "morris": "trajectories"}.get(study.design, "samples")
    if dropped:
        why = f"{counts['failed']} failed, {counts['invalid']} invalid, {counts['pending']} pending sample(s)"
        extra = " (invalid samples kept: on_failure = 'keep_invalid')" if policy == "keep_invalid" else ""
        notes.append(f"dropped {dropped} of {kept + dropped} {unit_name} with {why}{extra}; analysed {kept}")
    elif policy == "keep_invalid" and counts["invalid"]:
        notes.append(f"{counts['invalid']} invalid sample(s) analysed as they are (on_failure = 'keep_invalid')")
    if study.design == "sobol":
        ds = _sobol(study, names, outputs, keep, block, notes)
    elif study.design == "morris":
        ds = _morris(study, names, outputs, keep, unit, notes)
    else:
        ds = _moments(study, names, outputs, inputs, keep)
    ds.attrs["analysis_notes"] = "\n".join(notes)
    ds.attrs["analysis_rows"] = int(keep.sum())
    return AnalysisResult(ds, notes)


def _sobol_one(problem: dict[str, Any], Y: NDArray[np.float64], second: bool, resamples: int, level: float, seed: int,
               keep_resamples: bool) -> dict[str, Any]:
    from SALib.analyze import sobol as salib_sobol

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return salib_sobol.analyze(problem, Y, calc_second_order=second, num_resamples=resamples, conf_level=level,
                                   seed=seed, keep_resamples=keep_resamples, print_to_console=False)


def _sobol(study: Study, names: list[str], outputs: dict[str, NDArray[np.float64]], keep: NDArray[np.bool_],
           block: NDArray[np.int64], notes: list[str]) -> xr.Dataset:
    import xarray as xr

    problem = salib_problem(study)
    factors = list(study.factors)
    F = len(factors)
    second = study.second_order
    seed = bootstrap_seed(study)
    level = study.analysis.confidence_level
    R = study.analysis.resamples
    size = 2 * F + 2 if second else F + 2
    lo_q, hi_q = (1.0 - level) / 2.0, (1.0 + level) / 2.0
    shape = (len(names), F)
    res = {k: np.full(shape, np.nan) for k in ("S1", "S1_conf", "S1_low", "S1_high", "ST", "ST_conf", "ST_low",
                                                "ST_high", "rank_probability")}
    s2 = np.full((len(names), F, F), np.nan)
    s2c = np.full((len(names), F, F), np.nan)
    n_base = int(study.samples or 0)
    levels = [n for n in (n_base // 8, n_base // 4, n_base // 2, n_base) if n >= MIN_BLOCKS]
    conv_s1 = np.full((len(names), len(levels), F), np.nan)
    conv_st = np.full((len(names), len(levels), F), np.nan)
    conv_blocks = np.zeros(len(levels), dtype=np.int64)
    for o, name in enumerate(names):
        Y_all = outputs[name]
        rows = keep & np.isfinite(Y_all)
        Y = Y_all[rows]
        if Y.size < MIN_BLOCKS * size:
            notes.append(f"{name}: too few complete blocks for Sobol' indices")
            continue
        if np.std(Y) == 0.0:
            notes.append(f"{name}: constant over the design, Sobol' indices undefined")
            continue
        r = _sobol_one(problem, Y, second, R, level, seed, True)
        res["S1"][o], res["S1_conf"][o] = r["S1"], r["S1_conf"]
        res["ST"][o], res["ST_conf"][o] = r["ST"], r["ST_conf"]
        res["S1_low"][o], res["S1_high"][o] = np.quantile(r["S1_conf_all"], [lo_q, hi_q], axis=0)
        res["ST_low"][o], res["ST_high"][o] = np.quantile(r["ST_conf_all"], [lo_q, hi_q], axis=0)
        first = np.argmax(r["ST_conf_all"], axis=1)
        res["rank_probability"][o] = np.bincount(first, minlength=F) / first.size
        if second:
            s2[o], s2c[o] = r["S2"], r["S2_conf"]
        if study.analysis.convergence:
            for li, nb in enumerate(levels):
                prefix = rows & (block < nb)
                Yp = Y_all[prefix]
                conv_blocks[li] = Yp.size // size
                if Yp.size < MIN_BLOCKS * size or np.std(Yp) == 0.0:
                    continue
                rp = _sobol_one(problem, Yp, second, min(R, CONVERGENCE_RESAMPLES), level, seed, False)
                conv_s1[o, li], conv_st[o, li] = rp["S1"], rp["ST"]
    coords = {"output": np.array(names, dtype=object), "factor": np.array(factors, dtype=object)}
    data: dict[str, tuple[tuple[str, ...], NDArray[Any]]] = {k: (("output", "factor"), v) for k, v in res.items()}
    if second:
        coords["factor_b"] = np.array(factors, dtype=object)
        data["S2"] = (("output", "factor", "factor_b"), s2)
        data["S2_conf"] = (("output", "factor", "factor_b"), s2c)
    if levels and study.analysis.convergence:
        coords["level"] = np.arange(len(levels))
        data["S1_convergence"] = (("output", "level", "factor"), conv_s1)
        data["ST_convergence"] = (("output", "level", "factor"), conv_st)
        data["convergence_base_samples"] = (("level",), np.array(levels, dtype=np.int64))
        data["convergence_blocks"] = (("level",), conv_blocks)
    ds = xr.Dataset(data, coords=coords)
    attrs = {
        "S1": "first-order Sobol' index (Saltelli 2010 estimator, SALib)",
        "ST": "total Sobol' index (Jansen/Saltelli 2010 estimator, SALib)",
        "S1_conf": f"half-width of the {level:.0%} interval, normal approximation of the bootstrap (SALib)",
        "ST_conf": f"half-width of the {level:.0%} interval, normal approximation of the bootstrap (SALib)",
        "S1_low": f"{lo_q:.3g} bootstrap percentile", "S1_high": f"{hi_q:.3g} bootstrap percentile",
        "ST_low": f"{lo_q:.3g} bootstrap percentile", "ST_high": f"{hi_q:.3g} bootstrap percentile",
        "rank_probability": "share of bootstrap resamples in which the factor has the largest total index",
        "S2": "second-order Sobol' index (upper triangle)", "S2_conf": "half-width of the S2 interval",
        "S1_convergence": "S1 of the nested prefix of the design", "ST_convergence": "ST of the nested prefix",
        "convergence_base_samples": "base samples N of the prefix", "convergence_blocks": "complete blocks used",
    }
    for k, v in attrs.items():
        if k in ds:
            ds[k].attrs["long_name"] = v
            if k not in ("convergence_base_samples", "convergence_blocks"):
                ds[k].attrs["units"] = "1"
    ds.attrs.update({"analysis": "sobol", "confidence_level": level, "resamples": R,
                     "bootstrap_seed": seed, "blocks_analysed": int(keep.sum()) // size})
    return ds


def _morris(study: Study, names: list[str], outputs: dict[str, NDArray[np.float64]], keep: NDArray[np.bool_],
            unit: NDArray[np.float64], notes: list[str]) -> xr.Dataset:
    import xarray as xr
    from SALib.analyze import morris as salib_morris

    problem = salib_problem(study)
    factors = list(study.factors)
    res = {k: np.full((len(names), len(factors)), np.nan) for k in ("mu", "mu_star", "sigma", "mu_star_conf")}
    for o, name in enumerate(names):
        Y = outputs[name]
        rows = keep & np.isfinite(Y)
        if rows.sum() < 2 * (len(factors) + 1):
            notes.append(f"{name}: too few complete trajectories for Morris")
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            r = salib_morris.analyze(problem, unit[rows], Y[rows], num_resamples=study.analysis.resamples,
                                     conf_level=study.analysis.confidence_level, num_levels=study.levels,
                                     seed=bootstrap_seed(study))
        for k in res:
            res[k][o] = np.asarray(r[k], dtype=float)
    ds = xr.Dataset({k: (("output", "factor"), v) for k, v in res.items()},
                    coords={"output": np.array(names, dtype=object), "factor": np.array(factors, dtype=object)})
    long = {"mu": "mean elementary effect on the unit cube (Morris)",
            "mu_star": "mean absolute elementary effect on the unit cube (Morris, Campolongo)",
            "sigma": "standard deviation of the elementary effects (NaN for a group of several inputs: SALib)",
            "mu_star_conf": f"half-width of the {study.analysis.confidence_level:.0%} bootstrap interval of mu_star"}
    for k, text in long.items():
        ds[k].attrs.update({"long_name": text, "units": "output units (per unit-cube step)"})
    ds.attrs["analysis"] = "morris"
    return ds


def _moments(study: Study, names: list[str], outputs: dict[str, NDArray[np.float64]],
             inputs: dict[str, NDArray[np.float64]], keep: NDArray[np.bool_]) -> xr.Dataset:
    import xarray as xr
    from scipy import stats

    varying = [i.name for i in study.varying]
    mean = np.full(len(names), np.nan)
    std = np.full(len(names), np.nan)
    quant = np.full((len(names), len(QUANTILES)), np.nan)
    rho = np.full((len(names), len(varying)), np.nan)
    for o, name in enumerate(names):
        Y = outputs[name]
        rows = keep & np.isfinite(Y)
        if rows.sum() < 2:
            continue
        y = Y[rows]
        mean[o], std[o] = y.mean(), y.std(ddof=1)
        quant[o] = np.quantile(y, QUANTILES)
        for j, inp in enumerate(varying):
            x = inputs[inp][rows]
            if np.ptp(x) > 0 and np.ptp(y) > 0:
                rho[o, j] = stats.spearmanr(x, y).statistic
    ds = xr.Dataset(
        {"mean": (("output",), mean), "std": (("output",), std), "quantiles": (("output", "quantile"), quant),
         "spearman": (("output", "input"), rho)},
        coords={"output": np.array(names, dtype=object), "quantile": np.array(QUANTILES),
                "input": np.array(varying, dtype=object)},
    )
    ds["spearman"].attrs.update({"long_name": "Spearman rank correlation of the output with the input", "units": "1"})
    ds["mean"].attrs.update({"long_name": "mean of the output over the usable samples", "units": "output units"})
    ds["std"].attrs.update({"long_name": "standard deviation (ddof = 1) of the output", "units": "output units"})
    ds["quantiles"].attrs.update({"long_name": "quantiles of the output", "units": "output units"})
    ds["quantile"].attrs.update({"long_name": "probability of the quantile", "units": "1"})
    ds.attrs["analysis"] = "moments"
    return ds
