"""SALib's Sobol' analysis (``SALib.analyze.sobol.analyze``) with its bootstrap in bounded memory.

SALib draws its resamples as one ``(N, R)`` array of row indices ``r`` (``default_rng(seed).integers(N, size=(N,
R))``) and evaluates its estimators on ``A[r]``, ``AB[r, j]``, ``B[r]``: at N = 131072 and R = 1000 every such array
takes 1 GiB, and one output's analysis several. Here the same indices are drawn, row block by row block (the
generator's stream is the same whatever the blocks), and turned into counts ``W[j, k]`` (how often resample j drew
row k; R x N bytes); every estimator SALib computes is a ratio of means over the resampled rows, so each resample's
estimates follow from weighted sums ``W @ Q`` of a few per-row quantities ``Q`` (A, B, their squares, B (AB_j - A),
(A - AB_j)^2, BA_j AB_k - A B), computed for a batch of resamples at a time by one matrix product. The point
estimates are SALib's own functions on the full arrays. The values equal SALib's to rounding (the sums are taken
in another order; ``tests/study/test_sensitivity.py`` compares them to 1e-12 on small cases); the memory is R x N
bytes for the counts plus a batch, instead of several R x N x 8 bytes.

The counting runs in a compiled kernel (numba, cached on disk) beside a plain numpy path (``np.add.at``) that the
tests compare it with.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["sobol_analyze", "resample_counts", "ROW_BLOCK", "RESAMPLE_BATCH"]

ROW_BLOCK = 2048  # rows of SALib's index array drawn at once (ROW_BLOCK x R int64)
RESAMPLE_BATCH = 64  # resamples whose weighted sums are computed by one matrix product (RESAMPLE_BATCH x N floats)

_kernel: Any = None


def _count_kernel() -> Any:
    """The compiled counting kernel (None without numba)."""
    global _kernel
    if _kernel is None:
        try:
            import numba
        except ImportError:  # pragma: no cover - numba is a dependency
            _kernel = False
            return None

        @numba.njit(cache=True, nogil=True)
        def count(rows: Any, counts: Any) -> int:  # pragma: no cover - compiled
            top = 0
            for i in range(rows.shape[0]):
                for j in range(rows.shape[1]):
                    k = rows[i, j]
                    v = counts[j, k] + 1
                    counts[j, k] = v
                    if v > top:
                        top = v
            return top

        _kernel = count
    return _kernel or None


def resample_counts(n: int, resamples: int, seed: int, *, backend: str = "auto") -> NDArray[np.integer[Any]]:
    """Counts ``W`` (resamples, n): ``W[j, k]`` = how often SALib's resample j of a Sobol' analysis with ``seed``
    draws row k (the columns of ``default_rng(seed).integers(n, size=(n, resamples))``), drawn in row blocks.

    ``backend``: 'numba' (the compiled kernel), 'numpy' (``np.add.at``) or 'auto'. uint8 counts, or uint16 when a
    count exceeds 255 (the draw is then repeated with more bits)."""
    kernel = _count_kernel() if backend != "numpy" else None
    if backend == "numba" and kernel is None:  # pragma: no cover - numba is a dependency
        raise ImportError("backend='numba' needs numba")
    widths: tuple[type[np.unsignedinteger[Any]], ...] = (np.uint8, np.uint16, np.uint32)
    if kernel is None:  # np.add.at wraps silently: a width no count can exceed (a count is at most n)
        widths = tuple(d for d in widths if np.iinfo(d).max >= n)[:1] or (np.uint32,)
    offsets = (np.arange(resamples, dtype=np.int64) * n)[None, :]
    for dtype in widths:
        counts = np.zeros((resamples, n), dtype=dtype)
        limit = int(np.iinfo(dtype).max)
        rng = np.random.default_rng(seed)
        for start in range(0, n, ROW_BLOCK):
            rows = rng.integers(n, size=(min(ROW_BLOCK, n - start), resamples))
            if kernel is None:
                np.add.at(counts.reshape(-1), (rows + offsets).ravel(), 1)
            elif int(kernel(rows, counts)) > limit:  # a count wrapped (about never above n = 255): more bits
                break
        else:
            return counts
    raise AssertionError("unreachable: a count cannot exceed n")  # pragma: no cover


def _ratio(num: NDArray[np.float64], var: NDArray[np.float64]) -> NDArray[np.float64]:
    """SALib's ``np.divide(num, var, out=zeros, where=var > eps)``."""
    eps = np.finfo(float).eps
    var = np.broadcast_to(var, num.shape)
    return np.divide(num, var, out=np.zeros(num.shape), where=var > eps)


def sobol_analyze(problem: dict[str, Any], Y: NDArray[np.float64], *, calc_second_order: bool, num_resamples: int,
                  conf_level: float, seed: int, backend: str = "auto",
                  counts: NDArray[np.integer[Any]] | None = None) -> dict[str, Any]:
    """``SALib.analyze.sobol.analyze(problem, Y, calc_second_order, num_resamples, conf_level, seed=seed,
    keep_resamples=True)`` in bounded memory (module docstring): the keys S1, S1_conf, ST, ST_conf, S1_conf_all,
    ST_conf_all and, with ``calc_second_order``, S2 and S2_conf. ``counts``: :func:`resample_counts` of the same
    N, resamples and seed, when the caller analyses several outputs of one design (they share the resamples)."""
    from SALib.analyze.sobol import first_order, second_order, separate_output_values, total_order
    from SALib.util import extract_group_names
    from scipy.stats import norm

    if not seed:
        raise ValueError("sobol_analyze reproduces SALib's seeded bootstrap: give a seed other than 0")
    _, D = extract_group_names(problem)
    step = 2 * D + 2 if calc_second_order else D + 2
    if Y.size % step:
        raise RuntimeError("Incorrect number of samples in model output file: it is not a multiple of "
                           f"{step} (calc_second_order = {calc_second_order}, {D} factors)")
    N = Y.size // step
    if not 0 < conf_level < 1:
        raise RuntimeError("Confidence level must be between 0-1.")
    Y = (Y - Y.mean()) / Y.std()
    A, B, AB, BA = separate_output_values(Y, D, N, calc_second_order)
    Z = norm.ppf(0.5 + conf_level / 2)
    R = num_resamples
    S: dict[str, Any] = {k: np.zeros(D) for k in ("S1", "S1_conf", "ST", "ST_conf")}
    S["S1_conf_all"] = np.zeros((R, D))
    S["ST_conf_all"] = np.zeros((R, D))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # SALib's "constant values" warning: the zeros it implies
        for j in range(D):
            S["S1"][j] = first_order(A, AB[:, j], B)
            S["ST"][j] = total_order(A, AB[:, j], B)
        pairs = [(j, k) for j in range(D) for k in range(j + 1, D)] if calc_second_order else []
        if calc_second_order:
            S["S2"] = np.full((D, D), np.nan)
            S["S2_conf"] = np.full((D, D), np.nan)
            for j, k in pairs:
                S["S2"][j, k] = second_order(A, AB[:, j], AB[:, k], BA[:, j], B)
    W = counts if counts is not None else resample_counts(N, R, seed, backend=backend)
    if W.shape != (R, N):
        raise ValueError(f"counts of shape {W.shape}; expected ({R}, {N})")
    # per-row quantities whose weighted means give every estimator: A, B, A^2, B^2, B (AB_j - A), (A - AB_j)^2,
    # BA_j AB_k - A B
    columns = [A, B, A * A, B * B] + [B * (AB[:, j] - A) for j in range(D)] + [(A - AB[:, j]) ** 2 for j in range(D)]
    columns += [BA[:, j] * AB[:, k] - A * B for j, k in pairs]
    Q = np.column_stack(columns)
    sums = np.empty((R, Q.shape[1]))
    weights = np.empty((min(RESAMPLE_BATCH, R), N))  # one buffer: a fresh 64 x N array each batch page-faults
    for start in range(0, R, RESAMPLE_BATCH):
        batch = W[start:start + RESAMPLE_BATCH]
        np.copyto(weights[:len(batch)], batch)
        sums[start:start + len(batch)] = weights[:len(batch)] @ Q
    means = sums / N
    drawn = W.any(axis=0)
    spread = float(np.ptp(np.r_[A[drawn], B[drawn]]))  # np.ptp of np.r_[A[r], B[r]], SALib's constant check
    constant = spread <= np.finfo(float).eps
    mean_y = (means[:, 0] + means[:, 1]) / 2.0
    var_y = (means[:, 2] + means[:, 3]) / 2.0 - mean_y**2
    s1 = _ratio(means[:, 4:4 + D], var_y[:, None])
    st = _ratio(0.5 * means[:, 4 + D:4 + 2 * D], var_y[:, None])
    if constant:
        s1[:] = 0.0
        st[:] = 0.0
    S["S1_conf_all"][:] = s1
    S["ST_conf_all"][:] = st
    if spread != 0.0:
        S["S1_conf"][:] = Z * s1.std(axis=0, ddof=1)
        S["ST_conf"][:] = Z * st.std(axis=0, ddof=1)
    for p, (j, k) in enumerate(pairs):
        s2 = _ratio(means[:, 4 + 2 * D + p], var_y) - s1[:, j] - s1[:, k]
        S["S2_conf"][j, k] = Z * (np.zeros(R) if constant else s2).std(ddof=1)
    return S
