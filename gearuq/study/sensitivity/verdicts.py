"""Verdicts on Sobol' indices: converged, not converged (with the N it needs), or noise; and whether two rankings
agree.

Every rule works on the printed interval [low, high] of an index (the bootstrap percentile interval at the study's
confidence level) and its half-width ``hw = (high - low) / 2``, one definition everywhere (stored as the
``halfwidth_definition`` attribute of the index variables):

1. **noise**: the interval lies entirely outside [0, 1] (``high < 0`` or ``low > 1``): the estimate is outside the
   range of a true index by more than its own uncertainty, so it is no result at all;
2. **converged**: ``hw <= target``;
3. **not converged**: otherwise. Estimates outside [0, 1] whose interval still reaches into it (e.g. ST 1.07
   [0.72, 1.68]) are printed as they are, never clipped.

The base sample count an index needs follows the N^-1/2 law from its last level: ``N (hw / target)^2``, rounded up
to a power of two (a Sobol' design needs one). The law holds once the estimator is in its asymptotic regime; the
free log-log slope of the half-width over the last three nested levels says whether it is
(:data:`ASYMPTOTIC_SLOPES`): outside that range the prediction is flagged *provisional*. Measured on the main job
(findings of issues 12/17): from N = 1024 on, the last-level predictions were within a factor 2.6 of the value at
N = 16384 for every output, within 1.5 for the smooth ones; a fit with the slope fixed at -1/2 over three levels
was worse for the heavy-tailed outputs.
"""

from __future__ import annotations

import enum
import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["Verdict", "Agreement", "VERDICT_FLAGS", "AGREEMENT_FLAGS", "ASYMPTOTIC_SLOPES", "verdicts",
           "needed_samples", "halfwidth_slope", "agreement", "HALFWIDTH_DEFINITION", "level_text"]

#: the range of log-log slopes of half-width against N within which the N^-1/2 prediction is trusted
ASYMPTOTIC_SLOPES = (-0.7, -0.3)
HALFWIDTH_DEFINITION = "(high - low) / 2 of the bootstrap percentile interval at confidence_level"


class Verdict(enum.IntEnum):
    """The verdict on one index, stored as an int8 CF flag variable (``S1_verdict``, ``ST_verdict``)."""

    CONVERGED = 0
    NOT_CONVERGED = 1
    NOISE = 2
    UNDEFINED = 3  # no estimate (constant output, too few blocks)

    @property
    def meaning(self) -> str:
        return self.name.lower()


class Agreement(enum.IntEnum):
    """Whether the second opinion ranks the factors as ST does (``second_opinion_agreement``)."""

    SAME_ORDER = 0  # the point estimates rank the factors identically
    COMPATIBLE = 1  # they differ only on pairs that one of the two cannot separate at the confidence level
    DIFFERENT = 2  # a pair is separated by both, in opposite orders
    UNDEFINED = 3

    @property
    def meaning(self) -> str:
        return self.name.lower()


VERDICT_FLAGS = {"flag_values": [int(v) for v in Verdict], "flag_meanings": " ".join(v.meaning for v in Verdict)}
AGREEMENT_FLAGS = {"flag_values": [int(v) for v in Agreement],
                   "flag_meanings": " ".join(v.meaning for v in Agreement)}


def level_text(level: float) -> str:
    """A confidence level as every label writes it: ``0.8`` -> ``'80 %'``, ``0.95`` -> ``'95 %'``."""
    return f"{100 * level:.4g} %"


def needed_samples(n: int, halfwidth: NDArray[np.float64], target: float) -> NDArray[np.int64]:
    """Base samples the N^-1/2 law predicts for ``halfwidth`` (at N = ``n``) to shrink to ``target``: a power of
    two; 0 where the half-width is not finite."""
    hw = np.asarray(halfwidth, dtype=float)
    out = np.zeros(hw.shape, dtype=np.int64)
    ok = np.isfinite(hw)
    raw = np.maximum(n * (hw[ok] / target) ** 2, 1.0)
    out[ok] = [1 << max(0, math.ceil(math.log2(x) - 1e-12)) for x in raw]
    return out


def verdicts(low: NDArray[np.float64], high: NDArray[np.float64], estimate: NDArray[np.float64],
             target: float) -> NDArray[np.int8]:
    """The :class:`Verdict` of each index from its interval and estimate."""
    low, high, est = (np.asarray(a, dtype=float) for a in (low, high, estimate))
    hw = (high - low) / 2.0
    out = np.full(est.shape, Verdict.NOT_CONVERGED, dtype=np.int8)
    out[hw <= target] = Verdict.CONVERGED
    out[(high < 0.0) | (low > 1.0)] = Verdict.NOISE
    out[~(np.isfinite(est) & np.isfinite(low) & np.isfinite(high))] = Verdict.UNDEFINED
    return out


def halfwidth_slope(base_samples: NDArray[np.float64], halfwidth: NDArray[np.float64]) -> NDArray[np.float64]:
    """Free log-log slope of the half-width against N over the last three levels (NaN with fewer, or where a
    half-width is 0 or missing); ``halfwidth`` has the levels on its first axis."""
    n = np.asarray(base_samples, dtype=float)
    hw = np.asarray(halfwidth, dtype=float)
    out = np.full(hw.shape[1:], np.nan)
    if n.size < 3:
        return out
    x = np.log(n[-3:])
    y = hw[-3:]
    ok = np.all(np.isfinite(y) & (y > 0), axis=0)
    if not ok.any():
        return out
    ly = np.log(np.where(ok, y, 1.0))
    xc = x - x.mean()
    slope = np.tensordot(xc, ly - ly.mean(axis=0), axes=(0, 0)) / float(np.sum(xc**2))
    out[ok] = slope[ok]
    return out


def agreement(st: NDArray[np.float64], st_order: NDArray[np.float64], other: NDArray[np.float64],
              other_order: NDArray[np.float64], level: float) -> int:
    """:class:`Agreement` of two rankings of the factors of one output.

    ``st``, ``other``: the point estimates (F,); ``*_order[f, g]``: the bootstrap probability that factor f ranks
    above g. A pair is *separated* by a method when that probability is at least ``level`` either way.
    """
    st, other = np.asarray(st, dtype=float), np.asarray(other, dtype=float)
    if not (np.isfinite(st).all() and np.isfinite(other).all()) or st.size < 2:
        return int(Agreement.UNDEFINED)
    F = st.size
    different = False
    same_points = True
    for f in range(F):
        for g in range(f + 1, F):
            a = np.sign(st[f] - st[g])
            b = np.sign(other[f] - other[g])
            if a != b:
                same_points = False
            sep_a = st_order[f, g] >= level or st_order[g, f] >= level
            sep_b = other_order[f, g] >= level or other_order[g, f] >= level
            if sep_a and sep_b and (st_order[f, g] >= level) != (other_order[f, g] >= level):
                different = True
    if different:
        return int(Agreement.DIFFERENT)
    return int(Agreement.SAME_ORDER if same_points else Agreement.COMPATIBLE)
