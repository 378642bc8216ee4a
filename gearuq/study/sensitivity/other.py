"""Morris screening (SALib) and the moments, quantiles and Spearman correlations of an LHS or Monte Carlo study."""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..sampling import bootstrap_seed, salib_problem
from ..schema import Study
from .verdicts import level_text

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["morris_indices", "moments", "QUANTILES"]

QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)


def morris_indices(study: Study, names: list[str], outputs: dict[str, NDArray[np.float64]], keep: NDArray[np.bool_],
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
            "mu_star_conf": f"half-width of the {level_text(study.analysis.confidence_level)} bootstrap interval of "
                            "mu_star"}
    settings = {"confidence_level": study.analysis.confidence_level, "resamples": study.analysis.resamples,
                "estimator": "SALib.analyze.morris", "base_samples": int(study.samples or 0),
                "levels": study.levels, "on_failure": study.analysis.on_failure}
    for k, text in long.items():
        ds[k].attrs.update({"long_name": text, "units": "output units (per unit-cube step)", **settings})
    ds.attrs["analysis"] = "morris"
    return ds


def moments(study: Study, names: list[str], outputs: dict[str, NDArray[np.float64]],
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
