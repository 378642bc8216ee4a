"""Weierstrass-Mandelbrot rough tooth surfaces and the Ra <-> (D, G) calibration.

Implements Eqs (1), (2) and (9) of Mo, Wang et al. (2023) in the form of the
physics spec, section 2, and the Table 2 calibration between the roughness
grade Ra and the fractal parameters (D, G).

References
----------
.. [1] S. Mo, L. Wang et al., "Coupling failure dynamics of tooth surface
   morphology and wear based on fractal theory", Nonlinear Dyn. (2023).
.. [2] W. Yan, K. Komvopoulos, "Contact analysis of elastic-plastic fractal
   surfaces", J. Appl. Phys. 84 (1998) 3617 (W-M form, frequency cut-off).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validation import require_in_range, require_positive
from .params import TABLE2_D, TABLE2_G, TABLE2_RA_UM, ModelConfig

__all__ = [
    "wm_term_count",
    "wm_phases",
    "wm_profile",
    "wm_surface",
    "rms_roughness",
    "wm_rms_closed_form",
    "fractal_parameters_from_ra",
    "ra_from_fractal_dimension",
    "ra_from_roughness_scale",
    "wear_roughness",
    "RA_TABLE_RANGE_UM",
]

RA_TABLE_RANGE_UM = (TABLE2_RA_UM[0], TABLE2_RA_UM[-1])
_LOG_RA = np.log10(np.asarray(TABLE2_RA_UM))
_D = np.asarray(TABLE2_D)
_LOG_G = np.log10(np.asarray(TABLE2_G))


def wm_term_count(n_points: int, gamma: float = 1.5) -> int:
    """Number of W-M series terms n_max + 1, with n_max = floor(ln(L_r / L_s) / ln gamma), L_s = 2 dx.

    With ``n_points`` samples over L_r, L_r / L_s = n_points / 2 (Yan & Komvopoulos 1998).
    4096 points and gamma = 1.5 give n_max = 18, i.e. 19 terms.
    """
    if n_points < 4:
        raise ValueError(f"n_points must be >= 4; got {n_points!r}")
    return int(math.floor(math.log(n_points / 2.0) / math.log(gamma))) + 1


def wm_phases(seed: int | np.random.Generator | np.random.SeedSequence, n_samples: int,
              n_terms: int) -> NDArray[np.float64]:
    """Random phases Phi_n ~ U[0, 2 pi), shape (n_samples, n_terms), from an explicit seed or generator."""
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    return rng.uniform(0.0, 2.0 * np.pi, size=(n_samples, n_terms))


def _amplitude(D: NDArray[np.float64], G: NDArray[np.float64], length_scale: float,
               gamma: float) -> NDArray[np.float64]:
    # L_r (G/L_r)^(D-1) (ln gamma)^(1/2) = G^(D-1) L_r^(2-D) (ln gamma)^(1/2)
    return length_scale * (G / length_scale) ** (D - 1.0) * math.sqrt(math.log(gamma))


def wm_profile(
    x: ArrayLike,
    D: ArrayLike,
    G: ArrayLike,
    phases: ArrayLike,
    *,
    length_scale: float = 1.0e-3,
    gamma: float = 1.5,
) -> NDArray[np.float64]:
    r"""Height of a Weierstrass-Mandelbrot rough profile, Eq. (1) of [1]_.

    .. math:: z(x) = L_r (G/L_r)^{D-1} (\ln\gamma)^{1/2} \sum_{n=0}^{n_{max}} \gamma^{(D-2)n}
              [\cos\Phi_n - \cos(2\pi\gamma^n x / L_r + \Phi_n)]

    (the paper prints ``-Phi`` inside the second cosine; with uniform phases
    the sign does not matter).

    Parameters
    ----------
    x : array_like, shape (n_x,)
        Coordinate along the profile [m].
    D : array_like, shape (n_samples,) or scalar
        Fractal dimension, 1 < D < 2 [-].
    G : array_like, shape (n_samples,) or scalar
        Characteristic scale [m].
    phases : array_like, shape (n_samples, n_terms) or (n_terms,)
        Random phases in [0, 2 pi) [rad], e.g. from :func:`wm_phases`.
    length_scale : float
        Sample length L_r [m].
    gamma : float
        Frequency density gamma > 1 [-].

    Returns
    -------
    ndarray, shape (n_samples, n_x)
        Profile height [m].
    """
    x = np.asarray(x, dtype=float)
    D = np.atleast_1d(require_in_range("D", D, 1.0, 2.0, lower_open=True, upper_open=True))
    G = np.atleast_1d(require_positive("G", G))
    phi = np.atleast_2d(np.asarray(phases, dtype=float))
    n_samples = max(D.size, G.size, phi.shape[0])
    D = np.broadcast_to(D, (n_samples,))[:, None]
    G = np.broadcast_to(G, (n_samples,))[:, None]
    phi = np.broadcast_to(phi, (n_samples, phi.shape[1]))
    z = np.zeros((n_samples, x.size))
    # ~20 series terms: a loop over terms, never over samples or x.
    for n in range(phi.shape[1]):
        p = phi[:, n, None]
        z += gamma ** ((D - 2.0) * n) * (np.cos(p) - np.cos(2.0 * np.pi * gamma**n * x / length_scale + p))
    return _amplitude(D, G, length_scale, gamma) * z


def wm_surface(
    x: ArrayLike,
    y: ArrayLike,
    D: tuple[float, float],
    G: tuple[float, float],
    phases: tuple[ArrayLike, ArrayLike],
    *,
    length_scale: tuple[float, float] = (1.0e-3, 1.0e-3),
    gamma: float = 1.5,
) -> NDArray[np.float64]:
    """Three-dimensional rough surface z(x, y) of Eq. (2) of [1]_: the sum of a W-M profile in x and one in y.

    Each direction has its own (D, G, L_r) and phases (the paper mixes L_x and
    L_rx; L_r is used consistently). Returns shape (n_y, n_x) [m].
    """
    zx = wm_profile(x, D[0], G[0], phases[0], length_scale=length_scale[0], gamma=gamma)[0]
    zy = wm_profile(y, D[1], G[1], phases[1], length_scale=length_scale[1], gamma=gamma)[0]
    return zy[:, None] + zx[None, :]


def rms_roughness(z: ArrayLike) -> NDArray[np.float64]:
    """RMS roughness of profiles along the last axis, Eq. (9) of [1]_ read as the RMS of the demeaned profile.

    The paper prints Eq. (9) without the square; the RMS is meant [m].
    """
    z = np.asarray(z, dtype=float)
    return np.sqrt(np.mean((z - z.mean(axis=-1, keepdims=True)) ** 2, axis=-1))


def wm_rms_closed_form(
    D: ArrayLike,
    G: ArrayLike,
    *,
    length_scale: float = 1.0e-3,
    gamma: float = 1.5,
    n_terms: int = 19,
) -> NDArray[np.float64]:
    r"""Phase-averaged RMS roughness of the W-M profile (spec section 2) [m].

    .. math:: R_q^2 = G^{2(D-1)} L_r^{2(2-D)} \ln\gamma \; \tfrac12 \sum_{n=0}^{n_{max}} \gamma^{2(D-2)n}

    Deterministic: a sensitivity study that uses it sees no hidden noise from the
    random phases (a single realisation scatters about +-15 % around it).
    """
    D = require_in_range("D", D, 1.0, 2.0, lower_open=True, upper_open=True)
    G = require_positive("G", G)
    n = np.arange(n_terms)
    series = np.sum(gamma ** (2.0 * (np.asarray(D)[..., None] - 2.0) * n), axis=-1)
    return _amplitude(D, G, length_scale, gamma) * np.sqrt(0.5 * series)


def _check_ra(Ra_um: ArrayLike, extrapolate: bool) -> NDArray[np.float64]:
    if extrapolate:
        return require_positive("Ra", Ra_um)
    lo, hi = RA_TABLE_RANGE_UM
    try:
        return require_in_range("Ra", Ra_um, lo, hi)
    except ValueError as err:
        raise ValueError(f"{err} [um] (the range of Table 2; pass extrapolate=True to extend it linearly)") from None


def _interp_extrap(x: NDArray[np.float64], xp: NDArray[np.float64], fp: NDArray[np.float64]) -> NDArray[np.float64]:
    """Piecewise-linear interpolation, extended linearly beyond the end nodes."""
    y = np.interp(x, xp, fp)
    lo, hi = x < xp[0], x > xp[-1]
    y = np.where(lo, fp[0] + (x - xp[0]) * (fp[1] - fp[0]) / (xp[1] - xp[0]), y)
    y = np.where(hi, fp[-1] + (x - xp[-1]) * (fp[-1] - fp[-2]) / (xp[-1] - xp[-2]), y)
    return y


def fractal_parameters_from_ra(Ra_um: ArrayLike, *,
                               extrapolate: bool = False) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Fractal dimension D [-] and scale G [m] for roughness grade Ra [um] (Table 2 of [1]_).

    Exact at the four table rows (Ra 0.4, 0.8, 1.6, 3.2 um) and continuous between
    them: D and log10 G are piecewise linear in log10 Ra. Ra outside 0.4-3.2 um
    raises ValueError unless ``extrapolate`` is True (then the end segments are
    extended linearly; D is clipped to the open interval (1, 2)).
    """
    Ra = _check_ra(Ra_um, extrapolate)
    x = np.log10(Ra)
    D = _interp_extrap(x, _LOG_RA, _D)
    log_g = _interp_extrap(x, _LOG_RA, _LOG_G)
    if extrapolate and (np.any(D <= 1.0) or np.any(D >= 2.0)):
        raise ValueError("Ra extrapolates the calibration to D outside (1, 2); Ra must stay within about 0.03-60 um")
    return D, 10.0**log_g


def ra_from_fractal_dimension(D: ArrayLike, *, extrapolate: bool = False) -> NDArray[np.float64]:
    """Roughness grade Ra [um] implied by D alone (inverse of the Table 2 calibration)."""
    D = np.asarray(D, dtype=float)
    if not extrapolate and (np.any(D > _D[0]) or np.any(D < _D[-1])):
        raise ValueError(f"D must satisfy {_D[-1]} <= D <= {_D[0]} (Table 2) unless extrapolate=True; got {D!r}")
    return 10.0 ** _interp_extrap(D, _D[::-1], _LOG_RA[::-1])


def ra_from_roughness_scale(G: ArrayLike, *, extrapolate: bool = False) -> NDArray[np.float64]:
    """Roughness grade Ra [um] implied by G alone (inverse of the Table 2 calibration)."""
    log_g = np.log10(require_positive("G", G))
    if not extrapolate and (np.any(log_g < _LOG_G[0] - 1e-12) or np.any(log_g > _LOG_G[-1] + 1e-12)):
        raise ValueError(f"G must satisfy {TABLE2_G[0]:g} <= G <= {TABLE2_G[-1]:g} m (Table 2) unless extrapolate=True")
    return 10.0 ** _interp_extrap(log_g, _LOG_G, _LOG_RA)


def wear_roughness(config: ModelConfig, values: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
    """The RMS roughness R_rms that feeds the wear coefficient (P Eq 8), per sample [m].

    ``rrms_source = 'ra'``: the Gaussian sqrt(pi/2) Ra; ``'wm'``: the RMS of the W-M profile (Eq 9) of
    (D, G) in ``values``, phase-averaged in closed form (``roughness_realisation = 'closed_form'``), or
    one realisation for the whole study (``'study'``, seeded by ``surface_seed``), or one per sample
    (``'per_sample'``, seeded by a per-sample ``surface_seed`` input).
    """
    s = config.settings
    if s.rrms_source == "ra":
        if "Ra" not in values:
            raise ValueError("rrms_source 'ra' needs Ra (a sampled input or a default)")
        return math.sqrt(math.pi / 2.0) * values["Ra"] * 1e-6
    n_terms = wm_term_count(s.wm_points, s.wm_gamma)
    D, G = values["D"], values["G"]
    if s.roughness_realisation == "closed_form":
        return wm_rms_closed_form(D, G, length_scale=s.wm_length_scale, gamma=s.wm_gamma, n_terms=n_terms)
    x = np.arange(s.wm_points) / s.wm_points * s.wm_length_scale
    if s.roughness_realisation == "study":
        phases = wm_phases(s.surface_seed, 1, n_terms)
    else:
        if "surface_seed" not in values:
            raise ValueError("roughness_realisation 'per_sample' needs a per-sample 'surface_seed' input")
        phases = np.concatenate([wm_phases(int(seed), 1, n_terms) for seed in values["surface_seed"]])
    return rms_roughness(wm_profile(x, D, G, phases, length_scale=s.wm_length_scale, gamma=s.wm_gamma))
