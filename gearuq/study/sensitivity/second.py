"""A second opinion on the Sobol' ranking: a moment-independent index of each factor from the same samples.

Variance-based indices rank factors by their share of the output's variance, which a heavy tail can dominate;
a moment-independent index compares whole output distributions instead. Two are offered, both computed per
factor (a group as one factor, its inputs dependent or not) with a bootstrap interval and pairwise order
probabilities, so that :func:`~gearuq.study.sensitivity.verdicts.agreement` can say whether they rank the factors
as ST does.

**PAWN** (Pianosi & Wagener 2015, EMS 67:1; 2018, EMS 108:197): the median over S conditioning slides of the
Kolmogorov-Smirnov distance between the output's distribution in the slide and its unconditional one. The statistic
is SALib's (``SALib.analyze.pawn``: slides between equal-count quantiles, ``ks_2samp`` of the slide's outputs
against all of them; ``tests/study/test_sensitivity.py`` checks it against SALib to 1e-12); it is computed here, for
all bootstrap replicates at once as row weights and at the slides' own values only, because SALib's call costs a
p-value it throws away (2 s per output at 10,000 rows) and offers no interval. SALib's groups are averages of their
members' indices, which is not a group index; here a group is conditioned on as one factor, on cells of its joint
space: its unit-cube columns (the independent ones, before any joint distribution) are mapped to one *group key*
whose rank order walks an equal-probability grid in a serpentine (s = ceil(S^(1/m)) cells along each of the first m
- 1 columns, the last one continuous), so the S equal-count slides of the key are compact cells of the group's
space. Every factor is then conditioned on S slides of n / S rows, so the statistic's bias under no influence is the
same for all of them: :func:`ks_threshold` (the two-sample KS critical value for n / S against n rows) is the value
below which an index cannot be told from zero. The rows are the A and B rows of the analysed Saltelli blocks (2N
independent draws; the AB rows repeat A's other columns and would make the row bootstrap treat dependent rows as
independent). The bootstrap of a KS statistic is biased upwards (resampled rows repeat), so the interval is the
percentile interval of the replicates shifted by their bias (mean of the replicates - estimate): it is centred on
SALib's estimate.

**CvM** (Gamboa, Klein & Lagnoux 2018, SIAM/ASA JUQ 6:522): the Cramér-von Mises index of a factor u,
int E[(F(t) - F(t | X_u))^2] dF(t) / int F (1 - F) dF, a group-native index estimated by pick-freeze from pairs of
samples sharing only u: in Saltelli's scheme the rows B and AB^(u) of each block. It is rank based and costs
O(N log N); its interval is the percentile bootstrap over the pairs.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["group_key", "pawn_statistic", "pawn", "cvm", "ks_threshold", "SLIDES", "SecondOpinion"]

SLIDES = 10  # PAWN's conditioning slides (SALib's default S)
_BATCH = 64  # bootstrap replicates computed at once (memory: _BATCH x rows floats per array)


def group_key(unit: NDArray[np.float64], slides: int = SLIDES) -> NDArray[np.float64]:
    """One column in [0, 1] whose equal-count slides are compact cells of the group's unit block ``unit`` (n, m).

    For m = 1 it is the column itself. Otherwise the first m - 1 columns are cut into s = ceil(slides^(1/m))
    equal-probability bins, the cells are numbered in a serpentine (boustrophedon) order so that consecutive cells
    are neighbours, and the last column, reversed in every other cell, places a row within its cell.
    """
    u = np.asarray(unit, dtype=float)
    if u.ndim == 1 or u.shape[1] == 1:
        return u.reshape(len(u))
    m = u.shape[1]
    s = math.ceil(slides ** (1.0 / m) - 1e-12)
    bins = np.minimum((u[:, :-1] * s).astype(np.int64), s - 1)
    cell = np.zeros(len(u), dtype=np.int64)
    parity = np.zeros(len(u), dtype=np.int64)
    for j in range(m - 1):
        b = np.where(parity % 2 == 0, bins[:, j], s - 1 - bins[:, j])
        cell = cell * s + b
        parity = parity + b
    last = np.where(parity % 2 == 0, u[:, -1], 1.0 - u[:, -1])
    return (cell + last) / float(s ** (m - 1))


def ks_threshold(rows: int, slides: int, level: float) -> float:
    """Two-sample KS critical value at ``level`` for a slide of rows / slides against all ``rows``: a PAWN index
    below it cannot be told from zero (asymptotic Kolmogorov distribution)."""
    n1, n2 = rows / slides, float(rows)
    c = math.sqrt(-0.5 * math.log((1.0 - level) / 2.0))
    return c * math.sqrt((n1 + n2) / (n1 * n2))


def _pawn_weighted(y: NDArray[np.float64], keys: NDArray[np.float64], weights: NDArray[np.float64],
                   slides: int) -> NDArray[np.float64]:
    """PAWN medians of each key column (``keys``: (F, n)) for outputs ``y`` (n,) under row weights (R, n) -> (R, F).

    Weights 1 give SALib's statistic; bootstrap replicates are multinomial weights (a row drawn k times weighs k),
    with the slides of the estimate (the keys are uniform by construction, so their quantiles hardly move). The KS
    distance between a slide's empirical CDF F_s and the whole one F is attained at the slide's own values: F_s - F
    at a member (the CDFs are right-continuous), F - F_s just before one; ties of y count once, at their last row.
    That is n evaluations per factor instead of n per slide.
    """
    n = y.size
    order = np.argsort(y, kind="stable")
    ys = y[order]
    new_value = np.ones(n, dtype=bool)
    new_value[1:] = ys[1:] != ys[:-1]
    run_start = np.maximum.accumulate(np.where(new_value, np.arange(n), 0))
    end_mark = np.append(new_value[1:], True)
    run_end = np.minimum.accumulate(np.where(end_mark, np.arange(n), n)[::-1])[::-1]
    w = weights[:, order]
    total = w.sum(axis=1, keepdims=True)
    cum = np.cumsum(w, axis=1) / total  # F at the end of each row
    before = np.concatenate([np.zeros((len(w), 1)), cum[:, :-1]], axis=1)  # F just before each row
    edges = np.linspace(0.0, 1.0, slides + 1)
    out = np.full((len(w), keys.shape[0]), np.nan)
    for f in range(keys.shape[0]):
        k = keys[f][order]
        q = np.quantile(keys[f], edges)  # as SALib: np.nanquantile of the column
        slide = np.searchsorted(q, k, side="right") - 1  # the last edge (the maximum) belongs to no slide
        stats = np.full((len(w), slides), np.nan)
        for s in range(slides):
            members = np.nonzero(slide == s)[0]
            if members.size == 0:
                continue
            wm = w[:, members]
            size = wm.sum(axis=1, keepdims=True)
            cm = np.cumsum(wm, axis=1)
            ends = run_end[members]
            last = np.append(ends[1:] != ends[:-1], True)  # the last member of a run of equal y
            starts = run_start[members]
            first = np.insert(starts[1:] != starts[:-1], 0, True)
            with np.errstate(invalid="ignore", divide="ignore"):
                above = (cm[:, last] / size) - cum[:, ends[last]]
                below = before[:, starts[first]] - (cm[:, first] - wm[:, first]) / size
                d = np.maximum(above.max(axis=1), below.max(axis=1))
            stats[:, s] = np.where(size[:, 0] > 0, d, np.nan)
        with np.errstate(invalid="ignore"):
            out[:, f] = np.nanmedian(stats, axis=1) if np.isfinite(stats).any() else np.nan
    return out


def pawn_statistic(y: NDArray[np.float64], keys: NDArray[np.float64], slides: int = SLIDES) -> NDArray[np.float64]:
    """PAWN median statistic of each key column of ``keys`` (F, n) for outputs ``y`` (n,): SALib's."""
    y = np.asarray(y, dtype=float)
    return _pawn_weighted(y, np.asarray(keys, dtype=float), np.ones((1, y.size)), slides)[0]


class SecondOpinion:
    """The index of each factor, its interval, the bootstrap order probabilities, and what was computed."""

    def __init__(self, method: str, value: NDArray[np.float64], low: NDArray[np.float64], high: NDArray[np.float64],
                 order: NDArray[np.float64], threshold: float, rows: int) -> None:
        self.method = method
        self.value = value
        self.low = low
        self.high = high
        self.order = order  # order[f, g] = P(index f > index g) over the bootstrap
        self.threshold = threshold
        self.rows = rows


def _order_probability(reps: NDArray[np.float64]) -> NDArray[np.float64]:
    """P(rep[:, f] > rep[:, g]) for each pair (ties count half), from bootstrap replicates (R, F)."""
    d = reps[:, :, None] - reps[:, None, :]
    return np.asarray(np.mean((d > 0) + 0.5 * (d == 0), axis=0), dtype=float)


def pawn(y: NDArray[np.float64], keys: NDArray[np.float64], *, resamples: int, level: float, seed: int,
         slides: int = SLIDES) -> SecondOpinion:
    """PAWN of each factor (``keys``: (F, n) group keys of the A and B rows, ``y``: their outputs)."""
    y = np.asarray(y, dtype=float)
    keys = np.asarray(keys, dtype=float)
    n = y.size
    est = pawn_statistic(y, keys, slides)
    rng = np.random.default_rng(seed)
    reps = np.empty((resamples, keys.shape[0]))
    for start in range(0, resamples, _BATCH):
        weights = rng.multinomial(n, np.full(n, 1.0 / n), size=min(_BATCH, resamples - start)).astype(float)
        reps[start:start + len(weights)] = _pawn_weighted(y, keys, weights, slides)
    lo_q, hi_q = np.quantile(reps, [(1.0 - level) / 2.0, (1.0 + level) / 2.0], axis=0)
    bias = reps.mean(axis=0) - est
    low, high = np.clip(lo_q - bias, 0.0, 1.0), np.clip(hi_q - bias, 0.0, 1.0)
    return SecondOpinion("pawn", est, low, high, _order_probability(reps), ks_threshold(n, slides, level), n)


def _cvm_rows(y: NDArray[np.float64], y_shared: NDArray[np.float64]) -> NDArray[np.float64]:
    """Pick-freeze Cramér-von Mises index for each row of the pairs ``y``, ``y_shared`` (R, N) -> (R,)."""
    R, N = y.shape
    pooled = np.sort(np.concatenate([y, y_shared], axis=1), axis=1)
    both = np.sort(np.maximum(y, y_shared), axis=1)
    out = np.empty(R)
    for r in range(R):
        F = np.searchsorted(pooled[r], pooled[r], side="right") / (2.0 * N)  # pooled empirical CDF at each point
        G = np.searchsorted(both[r], pooled[r], side="right") / float(N)  # P(Y <= t, Y' <= t)
        denominator = float(np.mean(F * (1.0 - F)))
        out[r] = float(np.mean(G - F**2)) / denominator if denominator > 0 else np.nan
    return out


def cvm(y_b: NDArray[np.float64], y_ab: NDArray[np.float64], *, resamples: int, level: float,
        seed: int) -> SecondOpinion:
    """Cramér-von Mises index of each factor from the pairs (B, AB^(f)): ``y_b`` (N,), ``y_ab`` (F, N)."""
    y_b = np.asarray(y_b, dtype=float)
    y_ab = np.asarray(y_ab, dtype=float)
    F, N = y_ab.shape
    est = np.array([_cvm_rows(y_b[None, :], y_ab[f][None, :])[0] for f in range(F)])
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, N, size=(resamples, N))
    reps = np.column_stack([_cvm_rows(y_b[idx], y_ab[f][idx]) for f in range(F)])
    low, high = np.quantile(reps, [(1.0 - level) / 2.0, (1.0 + level) / 2.0], axis=0)
    return SecondOpinion("cvm", est, low, high, _order_probability(reps), float("nan"), N)
