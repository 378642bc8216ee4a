"""Sobol' indices of the stored outputs (SALib's estimators), with intervals, verdicts and a second opinion.

For each analysed output: S1 and ST (Saltelli 2010 / Jansen, ``SALib.analyze.sobol``) of the analysed quantity
(the output, or its ``log`` or ``rank``), SALib's normal-approximation half-widths (``*_conf``) and the bootstrap
percentile intervals (``*_low``, ``*_high``) of the same seeded resamples, the probability of each factor ranking
first and of each pair's order, the convergence over the nested designs N/8 ... N (each a valid Sobol' design),
the verdict on every index (:mod:`~gearuq.study.sensitivity.verdicts`) and, when asked, a moment-independent
second opinion (:mod:`~gearuq.study.sensitivity.second`). The analysis settings sit on every index variable as
attributes, so a reader of the archive (gearuq or plain xarray) finds them next to the numbers.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..sampling import bootstrap_seed, salib_problem, second_opinion_seed
from ..schema import Study
from . import second
from .bootstrap import resample_counts, sobol_analyze
from .rows import quantity, ranks, transformed
from .verdicts import (
    AGREEMENT_FLAGS,
    ASYMPTOTIC_SLOPES,
    HALFWIDTH_DEFINITION,
    VERDICT_FLAGS,
    Agreement,
    agreement,
    halfwidth_slope,
    level_text,
    needed_samples,
    verdicts,
)

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["sobol_indices", "second_opinion", "CONVERGENCE_RESAMPLES", "SECOND_OPINION_RESAMPLES", "MIN_BLOCKS",
           "ESTIMATOR", "SECOND_OPINION_MAX_BLOCKS"]

CONVERGENCE_RESAMPLES = 200  # bootstrap of the nested designs below N (their half-widths give the slope)
SECOND_OPINION_RESAMPLES = 200  # the order probabilities to about +-0.03, at a fraction of the cost
#: The second opinion is computed on the nested prefix of at most this many analysed Saltelli blocks (the first
#: blocks: a Sobol' design of its own): PAWN's bootstrap over the 2N A and B rows takes about 45 s per output at
#: N = 131072 (1M evaluations) and its ranking verdict is long settled at 16384 blocks (32768 rows, KS threshold
#: 0.025); ``second_opinion`` records the blocks used (attribute ``blocks``).
SECOND_OPINION_MAX_BLOCKS = 16384
MIN_BLOCKS = 4
ESTIMATOR = "SALib.analyze.sobol (S1: Saltelli 2010; ST: Jansen 1999 / Saltelli 2010)"

_PER_FACTOR = ("S1", "S1_conf", "S1_low", "S1_high", "ST", "ST_conf", "ST_low", "ST_high", "rank_probability",
               "S1_halfwidth", "ST_halfwidth", "S1_halfwidth_slope", "ST_halfwidth_slope")


def _salib(problem: dict[str, Any], Y: NDArray[np.float64], second_order: bool, resamples: int, level: float,
           seed: int, counts: dict[tuple[int, int], NDArray[Any]]) -> dict[str, Any]:
    """SALib's ``sobol.analyze`` (keep_resamples, seeded) in bounded memory (:mod:`.bootstrap`); ``counts`` caches
    the resample counts by (N, resamples): the outputs of one design share them."""
    from SALib.util import extract_group_names

    _, D = extract_group_names(problem)
    n = Y.size // (2 * D + 2 if second_order else D + 2)
    if (n, resamples) not in counts:
        counts[(n, resamples)] = resample_counts(n, resamples, seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return sobol_analyze(problem, Y, calc_second_order=second_order, num_resamples=resamples, conf_level=level,
                             seed=seed, counts=counts[(n, resamples)])


def _quantiles(samples: NDArray[np.float64], level: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    lo, hi = np.quantile(samples, [(1.0 - level) / 2.0, (1.0 + level) / 2.0], axis=0)
    return lo, hi


def _analysed(study: Study, y: NDArray[np.float64], rows: NDArray[np.bool_], name: str) -> NDArray[np.float64]:
    """The analysed values of the rows ``rows`` (ranks are those among these rows)."""
    v = y[rows]
    return ranks(v) if study.analysis.transform_of(name) == "rank" else v


def sobol_indices(study: Study, names: list[str], outputs: dict[str, NDArray[np.float64]], keep: NDArray[np.bool_],
                  block: NDArray[np.int64], unit: NDArray[np.float64], notes: list[str], *,
                  with_second_opinion: bool = True) -> tuple[xr.Dataset, Callable[[], None] | None]:
    """The Sobol' analysis of ``names`` (see the module docstring) as a Dataset over ``output`` and ``factor``;
    without ``with_second_opinion``, also the function that adds it to the Dataset later (None when done)."""
    import xarray as xr

    a = study.analysis
    problem = salib_problem(study)
    factors = list(study.factors)
    F = len(factors)
    second_order = study.second_order
    seed = bootstrap_seed(study)
    level, R, target = a.confidence_level, a.resamples, a.target_halfwidth
    size = study.evaluations_per_base_sample
    n_base = int(study.samples or 0)
    levels = [n for n in (n_base // 8, n_base // 4, n_base // 2, n_base) if n >= MIN_BLOCKS]
    shape = (len(names), F)
    res = {k: np.full(shape, np.nan) for k in _PER_FACTOR}
    order = np.full((len(names), F, F), np.nan)
    s2 = np.full((len(names), F, F), np.nan)
    s2c = np.full((len(names), F, F), np.nan)
    conv = {k: np.full((len(names), len(levels), F), np.nan) for k in ("S1", "ST", "S1_hw", "ST_hw")}
    conv_blocks = np.zeros(len(levels), dtype=np.int64)
    blocks_used = np.zeros(len(names), dtype=np.int64)
    analysed_rows: dict[str, NDArray[np.bool_]] = {}
    analysed_values: dict[str, NDArray[np.float64]] = {}
    counts: dict[tuple[int, int], NDArray[Any]] = {}
    for o, name in enumerate(names):
        y_raw = outputs[name]
        y, rows = transformed(study, name, y_raw, keep & np.isfinite(y_raw), block, notes)
        Y = _analysed(study, y, rows, name)
        if Y.size < MIN_BLOCKS * size:
            notes.append(f"{name}: too few complete blocks for Sobol' indices")
            continue
        if np.std(Y) == 0.0:
            notes.append(f"{name}: constant over the design, Sobol' indices undefined")
            continue
        analysed_rows[name], analysed_values[name] = rows, Y
        blocks_used[o] = Y.size // size
        r = _salib(problem, Y, second_order, R, level, seed, counts)
        res["S1"][o], res["S1_conf"][o] = r["S1"], r["S1_conf"]
        res["ST"][o], res["ST_conf"][o] = r["ST"], r["ST_conf"]
        res["S1_low"][o], res["S1_high"][o] = _quantiles(r["S1_conf_all"], level)
        res["ST_low"][o], res["ST_high"][o] = _quantiles(r["ST_conf_all"], level)
        st_all = np.asarray(r["ST_conf_all"], dtype=float)
        first = np.argmax(st_all, axis=1)
        res["rank_probability"][o] = np.bincount(first, minlength=F) / first.size
        d = st_all[:, :, None] - st_all[:, None, :]
        order[o] = np.mean((d > 0) + 0.5 * (d == 0), axis=0)
        for k in ("S1", "ST"):
            res[f"{k}_halfwidth"][o] = (res[f"{k}_high"][o] - res[f"{k}_low"][o]) / 2.0
        if second_order:
            s2[o], s2c[o] = r["S2"], r["S2_conf"]
        if a.convergence:
            for li, nb in enumerate(levels):
                if nb == n_base:  # the full design: the analysis above, with its own resamples
                    conv["S1"][o, li], conv["ST"][o, li] = res["S1"][o], res["ST"][o]
                    conv["S1_hw"][o, li], conv["ST_hw"][o, li] = res["S1_halfwidth"][o], res["ST_halfwidth"][o]
                    conv_blocks[li] = Y.size // size
                    continue
                prefix = rows & (block < nb)
                Yp = _analysed(study, y, prefix, name)
                conv_blocks[li] = Yp.size // size
                if Yp.size < MIN_BLOCKS * size or np.std(Yp) == 0.0:
                    continue
                rp = _salib(problem, Yp, second_order, min(R, CONVERGENCE_RESAMPLES), level, seed, counts)
                conv["S1"][o, li], conv["ST"][o, li] = rp["S1"], rp["ST"]
                for k in ("S1", "ST"):
                    lo, hi = _quantiles(rp[f"{k}_conf_all"], level)
                    conv[f"{k}_hw"][o, li] = (hi - lo) / 2.0
            for k in ("S1", "ST"):
                res[f"{k}_halfwidth_slope"][o] = halfwidth_slope(np.array(levels, dtype=float), conv[f"{k}_hw"][o])
    coords: dict[str, Any] = {"output": np.array(names, dtype=object), "factor": np.array(factors, dtype=object)}
    coords["quantity"] = ("output", np.array([quantity(n, a.transform_of(n)) for n in names], dtype=object))
    data: dict[str, Any] = {k: (("output", "factor"), v) for k, v in res.items()}
    data["order_probability"] = (("output", "factor", "factor_b"), order)
    coords["factor_b"] = np.array(factors, dtype=object)
    for k in ("S1", "ST"):
        data[f"{k}_verdict"] = (("output", "factor"), verdicts(res[f"{k}_low"], res[f"{k}_high"], res[k], target))
        data[f"{k}_needed_samples"] = (("output", "factor"), needed_samples(n_base, res[f"{k}_halfwidth"], target))
    data["blocks_analysed"] = (("output",), blocks_used)
    if second_order:
        data["S2"] = (("output", "factor", "factor_b"), s2)
        data["S2_conf"] = (("output", "factor", "factor_b"), s2c)
    if levels and a.convergence:
        coords["level"] = np.arange(len(levels))
        data["S1_convergence"] = (("output", "level", "factor"), conv["S1"])
        data["ST_convergence"] = (("output", "level", "factor"), conv["ST"])
        data["S1_convergence_halfwidth"] = (("output", "level", "factor"), conv["S1_hw"])
        data["ST_convergence_halfwidth"] = (("output", "level", "factor"), conv["ST_hw"])
        data["convergence_base_samples"] = (("level",), np.array(levels, dtype=np.int64))
        data["convergence_blocks"] = (("level",), conv_blocks)
    ds = xr.Dataset(data, coords=coords)
    _label(ds, study, n_base, seed)
    if a.second_opinion == "none":
        return ds, None

    def add() -> None:
        second_opinion(ds, study, analysed_rows, analysed_values, block, unit)

    if with_second_opinion:
        add()
        return ds, None
    return ds, add


def second_opinion(ds: xr.Dataset, study: Study, rows: dict[str, NDArray[np.bool_]],
                   values: dict[str, NDArray[np.float64]], block: NDArray[np.int64], unit: NDArray[np.float64]
                   ) -> None:
    """Add the second opinion (``[analysis] second_opinion``) to a Sobol' Dataset, in place."""
    a = study.analysis
    method = a.second_opinion
    names = [str(o) for o in ds["output"].values]
    factors = list(study.factors)
    F = len(factors)
    size = study.evaluations_per_base_sample
    level = a.confidence_level
    resamples = min(a.resamples, SECOND_OPINION_RESAMPLES)
    column = {spec.name: j for j, spec in enumerate(study.varying)}
    members = study.factor_inputs
    shape = (len(names), F)
    value, low, high = (np.full(shape, np.nan) for _ in range(3))
    order = np.full((len(names), F, F), np.nan)
    threshold = np.full(len(names), np.nan)
    agree = np.full(len(names), int(Agreement.UNDEFINED), dtype=np.int8)
    seed = second_opinion_seed(study)
    blocks_used = 0
    for o, name in enumerate(names):
        if name not in rows:
            continue
        Y = values[name].reshape(-1, size)[:SECOND_OPINION_MAX_BLOCKS]  # one row per analysed Saltelli block (A,
        # AB0 .., [BA0 ..], B), the first ones: the nested prefix
        blocks_used = max(blocks_used, Y.shape[0])
        if method == "pawn":
            U = unit[rows[name]].reshape(-1, size, unit.shape[1])[:Y.shape[0]]
            ab_rows = np.concatenate([U[:, 0], U[:, -1]])  # the A and B rows: 2N independent draws
            keys = np.stack([second.group_key(ab_rows[:, [column[i] for i in members[f]]]) for f in factors])
            res = second.pawn(np.concatenate([Y[:, 0], Y[:, -1]]), keys, resamples=resamples, level=level,
                              seed=seed)
        else:
            res = second.cvm(Y[:, -1], Y[:, 1:1 + F].T, resamples=resamples, level=level, seed=seed)
        value[o], low[o], high[o], order[o], threshold[o] = res.value, res.low, res.high, res.order, res.threshold
        st = np.asarray(ds["ST"].values[o], dtype=float)
        agree[o] = agreement(st, np.asarray(ds["order_probability"].values[o]), res.value, res.order, level)
    ds["second_opinion"] = (("output", "factor"), value)
    ds["second_opinion_low"] = (("output", "factor"), low)
    ds["second_opinion_high"] = (("output", "factor"), high)
    ds["second_opinion_order_probability"] = (("output", "factor", "factor_b"), order)
    ds["second_opinion_threshold"] = (("output",), threshold)
    ds["second_opinion_agreement"] = (("output",), agree)
    what = {"pawn": f"PAWN index (median over {second.SLIDES} slides of the KS distance between the conditional and "
                    "the unconditional output distribution; Pianosi & Wagener 2015, SALib's statistic), groups "
                    "conditioned on cells of their joint space",
            "cvm": "Cramér-von Mises index (pick-freeze, Gamboa, Klein & Lagnoux 2018)"}[method]
    interval = {"pawn": "bootstrap percentile interval of the A and B rows, shifted by the bootstrap's bias",
                "cvm": "bootstrap percentile interval of the (B, AB) pairs"}[method]
    common = {"method": method, "confidence_level": level, "resamples": resamples, "units": "1",
              "bootstrap_seed": seed, "base_samples": int(study.samples or 0), "blocks": blocks_used,
              "max_blocks": SECOND_OPINION_MAX_BLOCKS}
    ds["second_opinion"].attrs.update({"long_name": f"moment-independent second opinion: {what}", **common,
                                       "slides": second.SLIDES if method == "pawn" else 0,
                                       "rows": ("A and B rows" if method == "pawn" else "(B, AB) pairs")
                                       + f" of the first {blocks_used} analysed Saltelli blocks (the nested prefix, "
                                       f"at most {SECOND_OPINION_MAX_BLOCKS})"})
    for k in ("low", "high"):
        ds[f"second_opinion_{k}"].attrs.update({"long_name": f"{k} end of the {level_text(level)} {interval}",
                                                **common})
    ds["second_opinion_order_probability"].attrs.update(
        {"long_name": "bootstrap probability that the second opinion ranks factor above factor_b", **common})
    ds["second_opinion_threshold"].attrs.update(
        {"long_name": "PAWN values below it cannot be told from zero (two-sample KS critical value at "
                      "confidence_level for a slide against all rows); NaN for cvm", **common})
    ds["second_opinion_agreement"].attrs.update(
        {"long_name": "whether the second opinion ranks the factors as ST does: same_order (the same ranking), "
                      "compatible (they differ only on pairs one of them cannot separate at confidence_level), "
                      "different (a pair separated by both, in opposite orders)", **AGREEMENT_FLAGS, **common})


def transform_attribute(transforms: Mapping[str, str]) -> str:
    """The per-output transforms as one netCDF-safe text attribute, ``"y: raw, z: log"`` (in the style of CF's
    ``cell_methods``); :func:`transforms_from_attribute` reads it back."""
    return ", ".join(f"{name}: {how}" for name, how in transforms.items())


def transforms_from_attribute(text: Any) -> dict[str, str]:
    """The mapping output -> transform of a ``transform`` attribute (text as written, or a mapping)."""
    if isinstance(text, Mapping):
        return {str(k): str(v) for k, v in text.items()}
    pairs = [item.split(":", 1) for item in str(text or "").split(",") if ":" in item]
    return {name.strip(): how.strip() for name, how in pairs}


def _label(ds: xr.Dataset, study: Study, n_base: int, seed: int) -> None:
    """``long_name``, ``units`` and the analysis settings on every variable."""
    a = study.analysis
    level = a.confidence_level
    pct = level_text(level)
    lo_q, hi_q = (1.0 - level) / 2.0, (1.0 + level) / 2.0
    # every value netCDF can store (text, numbers): plain xarray writes the indices to netCDF as they are
    settings: dict[str, Any] = {
        "confidence_level": level, "resamples": a.resamples, "estimator": ESTIMATOR,
        "transform": transform_attribute({str(o): a.transform_of(str(o)) for o in ds["output"].values}),
        "base_samples": n_base, "bootstrap_seed": seed, "halfwidth_definition": HALFWIDTH_DEFINITION,
        "on_failure": a.on_failure, "second_order": int(study.second_order), "target_halfwidth": a.target_halfwidth}
    text = {
        "S1": "first-order Sobol' index of the analysed quantity (coordinate quantity)",
        "ST": "total Sobol' index of the analysed quantity (coordinate quantity)",
        "S1_conf": f"half-width of the {pct} interval of S1, normal approximation of the bootstrap (SALib)",
        "ST_conf": f"half-width of the {pct} interval of ST, normal approximation of the bootstrap (SALib)",
        "S1_low": f"{lo_q:.3g} bootstrap percentile of S1 (low end of its {pct} interval)",
        "S1_high": f"{hi_q:.3g} bootstrap percentile of S1 (high end of its {pct} interval)",
        "ST_low": f"{lo_q:.3g} bootstrap percentile of ST (low end of its {pct} interval)",
        "ST_high": f"{hi_q:.3g} bootstrap percentile of ST (high end of its {pct} interval)",
        "S1_halfwidth": f"half-width of the {pct} percentile interval of S1", "ST_halfwidth":
            f"half-width of the {pct} percentile interval of ST",
        "S1_halfwidth_slope": "log-log slope of the S1 half-width against N over the last three nested designs",
        "ST_halfwidth_slope": "log-log slope of the ST half-width against N over the last three nested designs",
        "rank_probability": "share of bootstrap resamples in which the factor has the largest total index",
        "order_probability": "share of bootstrap resamples in which factor has a larger total index than factor_b",
        "S1_verdict": "verdict on S1: converged (half-width <= target_halfwidth), not_converged, noise (the "
                      "interval lies outside [0, 1]) or undefined",
        "ST_verdict": "verdict on ST: converged (half-width <= target_halfwidth), not_converged, noise (the "
                      "interval lies outside [0, 1]) or undefined",
        "S1_needed_samples": "base samples N the N^-1/2 law predicts for the S1 half-width to reach "
                             "target_halfwidth (a power of two)",
        "ST_needed_samples": "base samples N the N^-1/2 law predicts for the ST half-width to reach "
                             "target_halfwidth (a power of two)",
        "blocks_analysed": "complete Saltelli blocks analysed",
        "S2": "second-order Sobol' index (upper triangle)", "S2_conf": "half-width of the S2 interval (SALib)",
        "S1_convergence": "S1 of the nested prefix of the design", "ST_convergence": "ST of the nested prefix",
        "S1_convergence_halfwidth": f"half-width of the {pct} percentile interval of S1 of the nested prefix",
        "ST_convergence_halfwidth": f"half-width of the {pct} percentile interval of ST of the nested prefix",
        "convergence_base_samples": "base samples N of the prefix", "convergence_blocks": "complete blocks used",
    }
    dimensionless = {k for k in text if k not in ("convergence_base_samples", "convergence_blocks",
                                                   "blocks_analysed", "S1_verdict", "ST_verdict",
                                                   "S1_needed_samples", "ST_needed_samples")}
    for k, v in text.items():
        if k not in ds:
            continue
        ds[k].attrs["long_name"] = v
        if k in dimensionless:
            ds[k].attrs["units"] = "1"
        if k not in ("convergence_base_samples", "convergence_blocks"):
            ds[k].attrs.update(settings)
    for k in ("S1_verdict", "ST_verdict"):
        ds[k].attrs.update(VERDICT_FLAGS)
    for k in ("S1_halfwidth_slope", "ST_halfwidth_slope"):
        if k in ds:
            ds[k].attrs["asymptotic_range"] = list(ASYMPTOTIC_SLOPES)
    ds["quantity"].attrs["long_name"] = "the analysed quantity of each output: the output, log(output) or rank(output)"
