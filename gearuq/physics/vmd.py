"""Batched Variational Mode Decomposition (VMD) of real signals.

VMD [1]_ splits a signal f into K band-limited modes u_k, each compact around
a centre frequency omega_k, by minimising the summed bandwidths
sum_k || d_t[(delta + j/(pi t)) * u_k] e^{-j omega_k t} ||^2 subject to
sum_k u_k = f. The augmented Lagrangian is minimised by ADMM in the Fourier
domain; this module follows the discrete form of the authors' reference code
(as also ported by vmdpy [2]_), which differs from the continuous derivation
of [1]_ in the points listed under *Algorithm* in :func:`vmd`.

Two backends compute the same iteration: a numpy path vectorised across the
batch (Python loops over iterations and modes only) and a numba kernel that
loops per signal over the one-sided spectrum. The FFTs stay in numpy for both.
Each signal is iterated until its own stopping test is met, so a signal's
result does not depend on the other signals of the batch.

References
----------
.. [1] K. Dragomiretskiy, D. Zosso, "Variational mode decomposition",
   IEEE Trans. Signal Process. 62(3) (2014) 531-544, doi:10.1109/TSP.2013.2288675.
.. [2] V. R. Carvalho et al., "Evaluating five different adaptive decomposition
   methods for EEG signal seizure detection and classification",
   Biomed. Signal Process. Control 62 (2020) 102073 (vmdpy).

The module is longer than the house's 500 lines because both backends and the argument checks
belong to one algorithm and are tested against each other and against vmdpy.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.fft as sfft  # the batched transforms run about 5x faster than numpy.fft's here
from numpy.typing import ArrayLike, NDArray

from ._validation import as_float_array, require_choice, require_in_range, require_positive

__all__ = ["VMDResult", "vmd", "numba_available"]

_BACKENDS = ("auto", "numpy", "numba")
_INITS = ("uniform", "zero")
_MIN_SAMPLES = 8
_EPS = float(np.finfo(float).eps)


@dataclass(frozen=True)
class VMDResult:
    """Modes and centre frequencies of a batch of VMD decompositions.

    Attributes
    ----------
    modes : ndarray, shape (n_signals, n_modes, n_time)
        The modes u_k in the signal's own unit, sorted by ascending centre
        frequency; their sum approximates the signal (exactly so only for
        ``alpha`` -> 0 or ``tau`` > 0 at convergence).
    centre_frequency : ndarray, shape (n_signals, n_modes)
        Centre frequency omega_k of each mode, normalised [cycles per sample]
        (multiply by the sampling rate for Hz), ascending, in [0, 0.5).
    iterations : ndarray of int64, shape (n_signals,)
        ADMM iterations used per signal (1 <= iterations <= max_iter).
    converged : ndarray of bool, shape (n_signals,)
        True where the stopping test was met within ``max_iter`` iterations.
    """

    modes: NDArray[np.float64]
    centre_frequency: NDArray[np.float64]
    iterations: NDArray[np.int64]
    converged: NDArray[np.bool_]


def _admm_loops(
    f_re: NDArray[np.float64],
    f_im: NDArray[np.float64],
    freq: NDArray[np.float64],
    scale: NDArray[np.float64],
    omega_init: NDArray[np.float64],
    alpha: float,
    tau: float,
    tol: float,
    max_iter: int,
    hold: NDArray[np.bool_],
    eps: float,
    u_re: NDArray[np.float64],
    u_im: NDArray[np.float64],
    omega: NDArray[np.float64],
    iterations: NDArray[np.int64],
    converged: NDArray[np.bool_],
) -> None:  # pragma: no cover - compiled by numba; the numpy path is its reference
    """ADMM iterations, one signal after the other; the body of the numba backend.

    Inputs: the one-sided spectrum ``f_re + j f_im`` (n_signals, n_bins), the
    bin frequencies ``freq`` (n_bins,) [cycles per sample], the stopping-test
    scale 1 / (T var f) per signal, the initial centre frequencies
    (n_modes,). Writes ``u_re``, ``u_im`` (n_signals, n_modes, n_bins, zero on
    entry), ``omega`` (n_signals, n_modes), ``iterations`` and ``converged``
    (n_signals,) in place.

    Bin by bin the arithmetic is that of :func:`_admm_numpy`; only the order
    of the three sums over bins (frequency-weighted power, power, update
    size) differs. The state is the residual r = f_hat - sum_k u_hat_k, so
    that f_hat - sum_{i != k} u_hat_i = r + u_hat_k needs no further sum; the
    Wiener-filter gain 1 / (1 + alpha (freq - omega_k)^2) is computed in the
    loop over bins, which vectorises (see :func:`_numba_kernel`).
    """
    n_signals, n_bins = f_re.shape
    n_modes = omega_init.shape[0]
    r_re = np.empty(n_bins)  # residual f_hat - sum_k u_hat_k (latest modes)
    r_im = np.empty(n_bins)
    lam_re = np.empty(n_bins)  # dual variable lambda_hat
    lam_im = np.empty(n_bins)
    for b in range(n_signals):
        om = omega[b]
        for k in range(n_modes):
            om[k] = omega_init[k]
        for m in range(n_bins):
            r_re[m] = f_re[b, m]
            r_im[m] = f_im[b, m]
            lam_re[m] = 0.0
            lam_im[m] = 0.0
        n_iter = 0
        done = False
        while n_iter < max_iter:
            n_iter += 1
            diff = 0.0
            for k in range(n_modes):
                ur = u_re[b, k]
                ui = u_im[b, k]
                wk = om[k]
                num = 0.0
                den = 0.0
                if tau == 0.0:
                    for m in range(n_bins):
                        d = freq[m] - wk
                        gain = 1.0 / (1.0 + alpha * d * d)
                        old_re = ur[m]
                        old_im = ui[m]
                        a_re = r_re[m] + old_re
                        a_im = r_im[m] + old_im
                        new_re = a_re * gain
                        new_im = a_im * gain
                        r_re[m] = a_re - new_re
                        r_im[m] = a_im - new_im
                        ur[m] = new_re
                        ui[m] = new_im
                        dre = new_re - old_re
                        dim = new_im - old_im
                        diff += dre * dre + dim * dim
                        p = new_re * new_re + new_im * new_im
                        num += freq[m] * p
                        den += p
                else:
                    for m in range(n_bins):
                        d = freq[m] - wk
                        gain = 1.0 / (1.0 + alpha * d * d)
                        old_re = ur[m]
                        old_im = ui[m]
                        a_re = r_re[m] + old_re
                        a_im = r_im[m] + old_im
                        new_re = (a_re - 0.5 * lam_re[m]) * gain
                        new_im = (a_im - 0.5 * lam_im[m]) * gain
                        r_re[m] = a_re - new_re
                        r_im[m] = a_im - new_im
                        ur[m] = new_re
                        ui[m] = new_im
                        dre = new_re - old_re
                        dim = new_im - old_im
                        diff += dre * dre + dim * dim
                        p = new_re * new_re + new_im * new_im
                        num += freq[m] * p
                        den += p
                if den > 0.0 and not hold[k]:
                    om[k] = num / den
            if tau != 0.0:
                for m in range(n_bins):  # lambda += tau (sum_k u_hat_k - f_hat) = lambda - tau r
                    lam_re[m] = lam_re[m] - tau * r_re[m]
                    lam_im[m] = lam_im[m] - tau * r_im[m]
            if eps + diff * scale[b] <= tol:
                done = True
                break
        iterations[b] = n_iter
        converged[b] = done


def _admm_numpy(
    f_re: NDArray[np.float64],
    f_im: NDArray[np.float64],
    freq: NDArray[np.float64],
    scale: NDArray[np.float64],
    omega_init: NDArray[np.float64],
    alpha: float,
    tau: float,
    tol: float,
    max_iter: int,
    hold: NDArray[np.bool_],
    eps: float,
    u_re: NDArray[np.float64],
    u_im: NDArray[np.float64],
    omega: NDArray[np.float64],
    iterations: NDArray[np.int64],
    converged: NDArray[np.bool_],
) -> None:
    """ADMM iterations vectorised across the signals still iterating (same contract as :func:`_admm_loops`).

    The arrays of the active signals are kept compact, shape (n_active, ...):
    a signal that meets its stopping test is written out and dropped. Every
    operation is elementwise or a sum along the contiguous bin axis of one
    signal, so the result of a signal does not depend on the batch.
    """
    n_signals, n_bins = f_re.shape
    n_modes = omega_init.shape[0]
    active = np.arange(n_signals)
    sc = scale
    ur = np.zeros((n_signals, n_modes, n_bins))
    ui = np.zeros((n_signals, n_modes, n_bins))
    r_re = f_re.copy()
    r_im = f_im.copy()
    lam_re = np.zeros((n_signals, n_bins))
    lam_im = np.zeros((n_signals, n_bins))
    om = np.tile(omega_init, (n_signals, 1))
    for n_iter in range(1, max_iter + 1):
        diff = np.zeros(active.size)
        for k in range(n_modes):
            d = freq - om[:, k, None]
            gain = 1.0 / (1.0 + alpha * d * d)
            old_re = ur[:, k]
            old_im = ui[:, k]
            a_re = r_re + old_re
            a_im = r_im + old_im
            if tau == 0.0:
                new_re = a_re * gain
                new_im = a_im * gain
            else:
                new_re = (a_re - 0.5 * lam_re) * gain
                new_im = (a_im - 0.5 * lam_im) * gain
            r_re = a_re - new_re
            r_im = a_im - new_im
            dre = new_re - old_re
            dim = new_im - old_im
            diff += np.sum(dre * dre + dim * dim, axis=-1)
            ur[:, k] = new_re
            ui[:, k] = new_im
            if not hold[k]:
                p = new_re * new_re + new_im * new_im
                num = np.sum(freq * p, axis=-1)
                den = np.sum(p, axis=-1)
                np.divide(num, den, out=om[:, k], where=den > 0.0)
        if tau != 0.0:
            lam_re = lam_re - tau * r_re
            lam_im = lam_im - tau * r_im
        met = eps + diff * sc <= tol
        leaving = np.ones_like(met) if n_iter == max_iter else met
        if not leaving.any():
            continue
        out = active[leaving]
        u_re[out] = ur[leaving]
        u_im[out] = ui[leaving]
        omega[out] = om[leaving]
        iterations[out] = n_iter
        converged[out] = met[leaving]
        keep = ~leaving
        if not keep.any():
            break
        active = active[keep]
        sc, om, ur, ui, r_re, r_im = sc[keep], om[keep], ur[keep], ui[keep], r_re[keep], r_im[keep]
        if tau != 0.0:
            lam_re, lam_im = lam_re[keep], lam_im[keep]


@functools.cache
def _numba_kernel() -> Callable[..., None] | None:
    """The compiled :func:`_admm_loops` (numba imported and compiled on first use), or None without numba."""
    try:
        import numba
    except ImportError:
        return None
    # Single-threaded on purpose (no parallel=True): each Dask worker is one
    # single-threaded process. error_model='numpy' drops the ZeroDivisionError
    # check of the gain's division, which would keep the loop over bins scalar
    # (the denominator is >= 1; the centre-frequency division is guarded);
    # 'reassoc' lets the sums over bins vectorise (their order then differs
    # from numpy's pairwise sums by rounding only, and is the same for every
    # signal of any batch). Together 4.5 -> 0.65 ns per bin and mode.
    return numba.njit(cache=True, nogil=True, error_model="numpy", fastmath={"reassoc", "nsz"})(_admm_loops)


def numba_available() -> bool:
    """True if the numba backend can be used (numba importable)."""
    return _numba_kernel() is not None


def _require_int(name: str, value: object, lower: int) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer >= {lower}; got {value!r}")
    if value < lower:
        raise ValueError(f"{name} must satisfy {name} >= {lower}; got {value!r}")
    return int(value)


def _require_scalar(name: str, value: Any) -> None:
    if np.ndim(value) != 0:
        raise ValueError(f"{name} must be a scalar; got an array of shape {np.shape(value)}")


def _resolve_backend(backend: str) -> Callable[..., None]:
    require_choice("backend", backend, _BACKENDS)
    if backend == "numpy":
        return _admm_numpy
    kernel = _numba_kernel()
    if kernel is not None:
        return kernel
    if backend == "auto":
        return _admm_numpy
    raise ImportError("backend='numba' needs numba, which cannot be imported; use backend='numpy' or 'auto'")


def vmd(
    signals: ArrayLike,
    *,
    n_modes: int = 4,
    alpha: float = 2000.0,
    tau: float = 0.0,
    tol: float = 1e-7,
    max_iter: int = 500,
    dc: bool = False,
    init: str | ArrayLike = "uniform",
    periodic: bool = False,
    hold: ArrayLike | None = None,
    reconstruct: int | None = None,
    backend: str = "auto",
) -> VMDResult:
    r"""Variational Mode Decomposition of a batch of real signals [1]_.

    Parameters
    ----------
    signals : array_like, shape (n_signals, n_time) or (n_time,)
        Real, finite samples in any unit, n_time >= 8 (odd or even). A 1-D
        input is one signal (the result still has n_signals = 1).
    n_modes : int
        Number of modes K >= 1.
    alpha : float
        Bandwidth penalty alpha > 0 [-], on the normalised frequency grid
        (cycles per sample); larger alpha gives narrower modes.
    tau : float
        Dual-ascent step tau >= 0 [-]; 0 (the default) drops the exact
        reconstruction constraint, which tolerates noise.
    tol : float
        Stopping tolerance tol > 0 on the variance-scaled update size (below).
    max_iter : int
        Maximum number of ADMM iterations per signal, >= 1.
    dc : bool
        If True, mode 0 is kept at centre frequency 0 (it carries the mean and
        the low-frequency content).
    init : {'uniform', 'zero'} or array_like of shape (n_modes,)
        Initial centre frequencies: omega_k = 0.5 k / K (k = 0..K-1), all 0, or
        the given values [cycles per sample] in [0, 0.5) (for a deterministic
        start on known spectral lines, e.g. the mesh harmonics).
    hold : array_like of bool, shape (n_modes,), optional
        Modes whose centre frequency stays at its initial value (``dc`` holds
        mode 0 at 0; this holds any mode, e.g. at a known spectral line).
    periodic : bool
        If True, the signal is one period of a periodic signal and is decomposed
        as it is, with periodic boundaries; the mirror extension of step 1
        (below) is for a record that is not periodic, and would add edge effects
        to one that is. A decomposition of a periodic signal commutes with
        circular shifts of it.
    reconstruct : int, optional
        Transform only this many modes, those of the lowest centre frequencies,
        back to the time domain (``modes`` then has that many); default all.
        The inverse FFTs of the modes cost more than the iterations on this
        package's signals, and IMF1 alone is often all that is wanted.
    backend : {'auto', 'numpy', 'numba'}
        ``'numba'``: compiled single-threaded kernel (compiled and cached on
        first use); ``'numpy'``: pure numpy, vectorised across the batch;
        ``'auto'``: numba if importable, else numpy. The two agree to rounding.

    Returns
    -------
    VMDResult
        ``modes`` (n_signals, n_modes or ``reconstruct``, n_time) in the signal's unit and
        ``centre_frequency`` (n_signals, n_modes) [cycles per sample], both
        sorted by ascending centre frequency; ``iterations`` and
        ``converged`` (n_signals,).

    Raises
    ------
    ValueError
        For a non-finite or badly shaped signal, or an argument out of range.
    ImportError
        For ``backend='numba'`` without numba.

    Notes
    -----
    *Algorithm* (the discrete scheme of the authors' reference code, as in
    vmdpy [2]_):

    1. Each signal of length N is mirror-extended by h = floor(N/2) samples on
       each side, f_m = [f[h-1::-1], f, f[:N-h-1:-1]], length T = N + 2h,
       which suppresses the boundary effects of the periodic FFT (with
       ``periodic``: h = 0, T = N, the signal as it is).
    2. Only the one-sided spectrum f_hat(m), bins m = 0 .. ceil(T/2) - 1 at
       frequencies m / T [cycles per sample] (DC included, the Nyquist bin of
       an even T excluded), is iterated.
    3. Per iteration, Gauss-Seidel over the modes k (the others at their
       latest values):

       .. math:: \hat u_k \leftarrow \frac{\hat f - \sum_{i\ne k}\hat u_i - \hat\lambda/2}
                 {1 + \alpha(\omega - \omega_k)^2}, \qquad
                 \omega_k \leftarrow \frac{\sum_\omega \omega |\hat u_k|^2}{\sum_\omega |\hat u_k|^2}

       (omega_0 stays 0 if ``dc``, and a ``hold`` mode at its start), then the dual ascent
       :math:`\hat\lambda \leftarrow \hat\lambda + \tau(\sum_k \hat u_k - \hat f)`.
       The algorithm as printed in [1]_ has 2 alpha in the denominator and
       the opposite sign convention for lambda (the latter is equivalent).
    4. Stopping test: eps + sum_k sum_m |u_hat_k^new - u_hat_k^old|^2 / (T var f) <= tol,
       with eps the float64 machine epsilon and var f the variance of the
       original signal (1 if it is 0, or constant to rounding:
       var f <= (N eps max|f|)^2). For a standardised signal this is the
       test of the reference code; the scaling makes the iteration count and
       the centre frequencies independent of the signal's unit, which is not
       otherwise scaled or demeaned. ([1]_ prints a test relative to the
       modes' norms instead.)
    5. Each mode's Hermitian spectrum (Nyquist bin 0) is inverse-transformed
       to length T and cropped to the N original samples.

    Memory is O(n_signals T K): no iterate history is stored. vmdpy differs
    in that it drops the last sample of an odd-length signal, returns the
    modes and centre frequencies of the iterate before the last, fills the
    Nyquist bin of the reconstruction with the conjugate of the highest bin,
    and stops after at most 499 iterations.

    Examples
    --------
    >>> fs = 12_800.0
    >>> t = np.arange(1920) / fs
    >>> x = np.cos(2 * np.pi * 800 * t) + 0.5 * np.cos(2 * np.pi * 3200 * t)
    >>> res = vmd(x, n_modes=2)
    >>> np.round(res.centre_frequency[0] * fs)
    array([ 800., 3200.])
    """
    try:
        is_complex = np.iscomplexobj(signals)
    except ValueError:  # ragged nesting: refused by as_float_array below
        is_complex = False
    if is_complex:
        raise ValueError("signals must be real; got complex values")
    x = as_float_array("signals", signals)
    if x.ndim == 1:
        x = x[None, :]
    if x.ndim != 2:
        raise ValueError(f"signals must have shape (n_signals, n_time) or (n_time,); got shape {x.shape}")
    n_signals, n_time = x.shape
    if n_time < _MIN_SAMPLES:
        raise ValueError(f"signals must have n_time >= {_MIN_SAMPLES} samples; got n_time = {n_time}")
    n_modes = _require_int("n_modes", n_modes, 1)
    max_iter = _require_int("max_iter", max_iter, 1)
    n_out = n_modes if reconstruct is None else _require_int("reconstruct", reconstruct, 1)
    if n_out > n_modes:
        raise ValueError(f"reconstruct must be at most n_modes = {n_modes}; got {n_out}")
    for name, value in (("alpha", alpha), ("tau", tau), ("tol", tol)):
        _require_scalar(name, value)
    alpha = float(require_positive("alpha", alpha))
    tau = float(require_in_range("tau", tau, 0.0))
    tol = float(require_positive("tol", tol))
    if not isinstance(dc, (bool, np.bool_)):
        raise ValueError(f"dc must be True or False; got {dc!r}")
    if isinstance(init, str):
        require_choice("init", init, _INITS)
        omega_init = 0.5 * np.arange(n_modes) / n_modes if init == "uniform" else np.zeros(n_modes)
    else:
        omega_init = np.array(as_float_array("init", init), dtype=float)
        if omega_init.shape != (n_modes,):
            raise ValueError(f"init must be 'uniform', 'zero' or {n_modes} centre frequencies; "
                             f"got shape {omega_init.shape}")
        require_in_range("init", omega_init, 0.0, 0.5, upper_open=True)
    kernel = _resolve_backend(backend)

    if dc:
        omega_init[0] = 0.0
    held = np.zeros(n_modes, dtype=np.bool_)
    if hold is not None:
        held = np.array(np.broadcast_to(np.asarray(hold), (n_modes,)), dtype=np.bool_)
    held[0] |= bool(dc)

    # 1. Mirror extension and one-sided spectrum.
    if not isinstance(periodic, (bool, np.bool_)):
        raise ValueError(f"periodic must be True or False; got {periodic!r}")
    half = 0 if periodic else n_time // 2
    mirrored = x if periodic else np.concatenate((x[:, :half][:, ::-1], x, x[:, n_time - half:][:, ::-1]), axis=1)
    n_mirror = mirrored.shape[1]
    n_bins = (n_mirror + 1) // 2  # bins 0 .. ceil(T/2) - 1: no Nyquist bin
    f_hat = sfft.rfft(mirrored, axis=-1)[:, :n_bins]
    f_re = np.ascontiguousarray(f_hat.real)
    f_im = np.ascontiguousarray(f_hat.imag)
    freq = np.arange(n_bins) / n_mirror
    # Stopping-test scale 1 / (T var f). A signal constant to rounding (its
    # variance no more than that of a rounding error of its largest sample,
    # e.g. 2e-34 for a constant 0.1) counts as constant: var f := 1.
    var = np.var(x, axis=-1)
    constant = var <= (n_time * _EPS * np.max(np.abs(x), axis=-1, initial=0.0)) ** 2
    scale = 1.0 / (n_mirror * np.where(constant, 1.0, var))

    # 2.-4. ADMM iterations.
    u_re = np.zeros((n_signals, n_modes, n_bins))
    u_im = np.zeros((n_signals, n_modes, n_bins))
    omega = np.zeros((n_signals, n_modes))
    iterations = np.zeros(n_signals, dtype=np.int64)
    converged = np.zeros(n_signals, dtype=np.bool_)
    if n_signals:
        kernel(
            f_re, f_im, freq, scale, omega_init, alpha, tau, tol, max_iter, held, _EPS,
            u_re, u_im, omega, iterations, converged,
        )

    # 5. Sort by centre frequency (stable: a held DC mode stays first; most signals are already in order, so
    # only the others are permuted), then the Hermitian spectrum (Nyquist bin 0) of the modes wanted, inverse
    # FFT, crop the mirror.
    order = np.argsort(omega, axis=1, kind="stable")
    unsorted = np.nonzero(np.any(order != np.arange(n_modes), axis=1))[0]
    if unsorted.size:
        perm = order[unsorted]
        omega[unsorted] = np.take_along_axis(omega[unsorted], perm, axis=1)
        u_re[unsorted] = np.take_along_axis(u_re[unsorted], perm[:, :, None], axis=1)
        u_im[unsorted] = np.take_along_axis(u_im[unsorted], perm[:, :, None], axis=1)
    spectrum = np.empty((n_signals, n_out, n_mirror // 2 + 1), dtype=np.complex128)
    spectrum.real[..., :n_bins] = u_re[:, :n_out]
    spectrum.imag[..., :n_bins] = u_im[:, :n_out]
    spectrum[..., n_bins:] = 0.0
    del u_re, u_im
    modes = np.ascontiguousarray(sfft.irfft(spectrum, n=n_mirror, axis=-1)[..., half : half + n_time])
    return VMDResult(
        modes=modes,
        centre_frequency=omega,
        iterations=iterations,
        converged=converged,
    )
