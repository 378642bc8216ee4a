"""Fractal contact stiffness of the rough tooth surface (spec section 3; paper Eqs 10-24).

The paper combines Majumdar-Bhushan (MB) fractal asperities, the
Wang-Komvopoulos (W-K) spot-size distribution and the Kogut-Etsion (K-E)
elastic / elastic-plastic / plastic regimes, with garbled exponents and
limits. This module implements the consistent MB-W-K-K-E model of the spec,
in which large spots are elastic and small spots plastic:

* spot-size distribution n(a) = (D/2) psi^((2-D)/2) a_L^(D/2) a^(-(D+2)/2), 0 < a <= a_L;
* domain-extension factor psi from the W-K equation;
* per-spot load P(a) and stiffness k(a) in four regimes split at the critical
  areas a_ec > a_epc > a_pc (interference ratios 1, 6, 110);
* load balance F = int P n da for the largest spot a_L, then
  K = lambda int k n da, scaled by kappa_c (spec 3.4).

Every per-spot law is a power of ``a``, so both integrals are closed forms.
Everything is vectorised: per-sample constants have shape (n_samples,), loads
and positions broadcast against them, e.g. (n_samples, n_positions).

References
----------
Majumdar & Bhushan, J. Tribol. 113 (1991) 1; Wang & Komvopoulos, J. Tribol.
116 (1994) 812; Kogut & Etsion, J. Appl. Mech. 69 (2002) 657; Jiang, Zheng &
Zhu, J. Tribol. 132 (2010) 011401; Mo, Wang et al., Nonlinear Dyn. (2023).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validation import require_in_range, require_positive

__all__ = [
    "domain_extension_factor",
    "FractalContactConstants",
    "fractal_contact_constants",
    "largest_spot_area",
    "contact_load",
    "contact_stiffness_from_spot",
    "fractal_contact_stiffness",
    "FractalContactResult",
    "curvature_coefficient",
    "real_contact_area",
    "KE_EP1_RATIO",
    "KE_EP2_RATIO",
]

KE_EP1_RATIO = 6.0  # interference ratio at the end of the 1st elastic-plastic regime (Kogut-Etsion 2002)
KE_EP2_RATIO = 110.0  # ... and of the 2nd (onset of fully plastic)
# K-E fits: P/P_c = 1.03 w^1.425 and 1.40 w^1.263, i.e. P = c P_e w^(e - 3/2); k = dP/d(delta) at fixed R.
_EP1_LOAD, _EP1_EXP = 1.03, 1.425 - 1.5  # -0.075
_EP2_LOAD, _EP2_EXP = 1.40, 1.263 - 1.5  # -0.237
_EP1_STIFF = 1.03 * 1.425 * 4.0 / 3.0  # 1.957: k = 1.957 (E*/pi) a^(1/2) w^(-0.075)
_EP2_STIFF = 1.40 * 1.263 * 4.0 / 3.0  # 2.3576


def _expm1_over_x(x: NDArray[np.float64]) -> NDArray[np.float64]:
    small = np.abs(x) < 1e-8
    safe = np.where(small, 1.0, x)
    return np.where(small, 1.0 + 0.5 * x, np.expm1(safe) / safe)


def _power_integral(log_lo: NDArray[np.float64], log_hi: NDArray[np.float64],
                    q: NDArray[np.float64]) -> NDArray[np.float64]:
    """int_lo^hi a^q da for lo = exp(log_lo), hi = exp(log_hi); 0 when hi <= lo. Stable as q -> -1."""
    p = q + 1.0
    width = np.maximum(log_hi - log_lo, 0.0)
    return np.exp(p * log_lo) * width * _expm1_over_x(p * width)


def domain_extension_factor(D: ArrayLike) -> NDArray[np.float64]:
    r"""Domain-extension factor psi(D) > 1 of Wang & Komvopoulos (1994), vectorised.

    Root of :math:`\left(\psi^{(2-D)/2} - (1 + \psi^{-D/2})^{-(2-D)/D}\right) / ((2-D)/D) = 1`
    (the paper's Eq. 11 is garbled). E.g. psi(1.588) = 1.93646.
    """
    D = require_in_range("D", D, 1.0, 2.0, lower_open=True, upper_open=True)
    e = (2.0 - D) / D

    def residual(log_psi: NDArray[np.float64]) -> NDArray[np.float64]:
        psi = np.exp(log_psi)
        return (psi ** ((2.0 - D) / 2.0) - (1.0 + psi ** (-D / 2.0)) ** (-e)) / e - 1.0

    lo = np.zeros_like(D)
    hi = np.full_like(D, math.log(1e6))
    if np.any(residual(lo) >= 0.0) or np.any(residual(hi) <= 0.0):
        raise ValueError("psi equation has no root in (1, 1e6) for some D")
    # Bisection in log psi: 64 halvings of a width of 13.8 reach below double precision.
    for _ in range(64):
        mid = 0.5 * (lo + hi)
        neg = residual(mid) < 0.0
        lo = np.where(neg, mid, lo)
        hi = np.where(neg, hi, mid)
    return np.exp(0.5 * (lo + hi))


@dataclass(frozen=True)
class FractalContactConstants:
    """Per-sample constants of the fractal contact model (arrays of shape (n_samples,) or broadcastable)."""

    D: NDArray[np.float64]
    G: NDArray[np.float64]
    psi: NDArray[np.float64]
    area_elastic: NDArray[np.float64]  # a_ec [m^2]
    area_ep1: NDArray[np.float64]  # a_epc [m^2]
    area_plastic: NDArray[np.float64]  # a_pc [m^2]
    hardness: NDArray[np.float64]  # H [Pa]
    contact_modulus: float  # E* [Pa]
    load_coefficient: NDArray[np.float64]  # C_e: P_e(a) = C_e a^((3-D)/2) [N m^(D-3)]
    density_coefficient: NDArray[np.float64]  # c_n = (D/2) psi^((2-D)/2)

    def expand(self, ndim: int) -> FractalContactConstants:
        """View with trailing singleton axes, to broadcast against (n_samples, ...) arrays."""
        shape = (-1,) + (1,) * (ndim - 1)
        return self.map(lambda a: np.reshape(a, shape))

    def map(self, func: Callable[[NDArray[np.float64]], NDArray[np.float64]]) -> FractalContactConstants:
        """The constants with ``func`` applied to every per-sample array (the scalar modulus kept)."""
        arrays: dict[str, Any] = {n: func(getattr(self, n)) for n in self.__dataclass_fields__
                                  if n != "contact_modulus"}
        return dataclasses.replace(self, **arrays)


def fractal_contact_constants(
    D: ArrayLike,
    G: ArrayLike,
    hardness: ArrayLike,
    *,
    contact_modulus: float,
    hardness_coefficient: float,
    gamma: float = 1.5,
) -> FractalContactConstants:
    r"""Critical areas and coefficients of the MB-W-K-K-E model (spec 3.1-3.2).

    .. math:: a_{ec} = G^2 (\ln\gamma)^{1/(D-1)} (2E^*/(K_v H))^{2/(D-1)},\quad
              a_{epc} = 6^{-1/(D-1)} a_{ec},\quad a_{pc} = 110^{-1/(D-1)} a_{ec}

    Parameters
    ----------
    D, G, hardness : array_like, shape (n_samples,)
        Fractal dimension [-], scale [m] and hardness [Pa].
    contact_modulus : float
        Composite modulus E* [Pa].
    hardness_coefficient : float
        K_v [-].
    gamma : float
        W-M frequency density [-].
    """
    D = np.atleast_1d(require_in_range("D", D, 1.0, 2.0, lower_open=True, upper_open=True))
    G = np.atleast_1d(require_positive("G", G))
    H = np.atleast_1d(require_positive("hardness", hardness))
    D, G, H = np.broadcast_arrays(D, G, H)
    ln_gamma = math.log(gamma)
    psi = domain_extension_factor(D)
    log_a_ec = 2.0 * np.log(G) + (math.log(ln_gamma)
                                  + 2.0 * np.log(2.0 * contact_modulus / (hardness_coefficient * H))) / (D - 1.0)
    a_ec = np.exp(log_a_ec)
    a_epc = np.exp(log_a_ec - math.log(KE_EP1_RATIO) / (D - 1.0))
    a_pc = np.exp(log_a_ec - math.log(KE_EP2_RATIO) / (D - 1.0))
    c_e = 4.0 * contact_modulus * G ** (D - 1.0) * math.sqrt(ln_gamma) / (3.0 * math.pi)
    c_n = 0.5 * D * psi ** ((2.0 - D) / 2.0)
    return FractalContactConstants(D.copy(), G.copy(), psi, a_ec, a_epc, a_pc, H.copy(), float(contact_modulus), c_e,
                                   c_n)


def _load_integral(c: FractalContactConstants, log_aL: NDArray[np.float64]) -> NDArray[np.float64]:
    """int_0^{a_L} P(a) a^(-(D+2)/2) da (the load integral without the c_n a_L^(D/2) factor)."""
    D = c.D
    la_ec, la_epc, la_pc = np.log(c.area_elastic), np.log(c.area_ep1), np.log(c.area_plastic)
    top_pl = np.minimum(la_pc, log_aL)
    plastic = (2.0 * c.hardness / math.pi) * np.exp((1.0 - D / 2.0) * top_pl) / (1.0 - D / 2.0)
    q_e = (1.0 - 2.0 * D) / 2.0
    ep2 = _EP2_LOAD * c.load_coefficient * np.exp(_EP2_EXP * (D - 1.0) * la_ec) * _power_integral(
        la_pc, np.minimum(la_epc, log_aL), q_e - _EP2_EXP * (D - 1.0))
    ep1 = _EP1_LOAD * c.load_coefficient * np.exp(_EP1_EXP * (D - 1.0) * la_ec) * _power_integral(
        la_epc, np.minimum(la_ec, log_aL), q_e - _EP1_EXP * (D - 1.0))
    elastic = c.load_coefficient * _power_integral(la_ec, log_aL, q_e)
    return plastic + ep2 + ep1 + elastic


def _stiffness_integral(c: FractalContactConstants, log_aL: NDArray[np.float64]) -> NDArray[np.float64]:
    """int_0^{a_L} k(a) a^(-(D+2)/2) da (fully plastic spots carry no stiffness)."""
    D = c.D
    la_ec, la_epc, la_pc = np.log(c.area_elastic), np.log(c.area_ep1), np.log(c.area_plastic)
    q_k = -(D + 1.0) / 2.0
    e_pi = c.contact_modulus / math.pi
    ep2 = _EP2_STIFF * e_pi * np.exp(_EP2_EXP * (D - 1.0) * la_ec) * _power_integral(
        la_pc, np.minimum(la_epc, log_aL), q_k - _EP2_EXP * (D - 1.0))
    ep1 = _EP1_STIFF * e_pi * np.exp(_EP1_EXP * (D - 1.0) * la_ec) * _power_integral(
        la_epc, np.minimum(la_ec, log_aL), q_k - _EP1_EXP * (D - 1.0))
    elastic = 2.0 * e_pi * _power_integral(la_ec, log_aL, q_k)
    return ep2 + ep1 + elastic


def _spot_load(c: FractalContactConstants, log_a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Load P(a) on a single spot of area a (regime by a against the critical areas) [N]."""
    D = c.D
    pe = c.load_coefficient * np.exp((3.0 - D) / 2.0 * log_a)
    la_ec = np.log(c.area_elastic)
    if np.all(log_a >= la_ec):  # the usual case at the largest spot: the other regimes' powers are not needed
        return pe
    a = np.exp(log_a)
    omega_log = (D - 1.0) * (la_ec - log_a)  # ln(delta / delta_c)
    return np.where(
        log_a >= la_ec, pe,
        np.where(log_a >= np.log(c.area_ep1), _EP1_LOAD * pe * np.exp(_EP1_EXP * omega_log),
                 np.where(log_a >= np.log(c.area_plastic), _EP2_LOAD * pe * np.exp(_EP2_EXP * omega_log),
                          2.0 * c.hardness * a / math.pi)))


def contact_load(c: FractalContactConstants, largest_spot: ArrayLike) -> NDArray[np.float64]:
    """Total load F(a_L) = int_0^{a_L} P(a) n(a) da carried by the rough contact [N] ([P Eq 22] load balance)."""
    log_aL = np.log(np.asarray(largest_spot, dtype=float))
    c = _broadcast_constants(c, np.broadcast_shapes(log_aL.shape, c.expand(max(log_aL.ndim, 1)).D.shape))
    return c.density_coefficient * np.exp(0.5 * c.D * log_aL) * _load_integral(c, log_aL)


def contact_stiffness_from_spot(c: FractalContactConstants, largest_spot: ArrayLike) -> NDArray[np.float64]:
    """Un-scaled fractal stiffness K_frac(a_L) = int_0^{a_L} k(a) n(a) da = K_re + K_rep1 + K_rep2 [N/m]."""
    log_aL = np.log(np.asarray(largest_spot, dtype=float))
    c = _broadcast_constants(c, np.broadcast_shapes(log_aL.shape, c.expand(max(log_aL.ndim, 1)).D.shape))
    return c.density_coefficient * np.exp(0.5 * c.D * log_aL) * _stiffness_integral(c, log_aL)


def largest_spot_area(
    c: FractalContactConstants,
    load: ArrayLike,
    *,
    initial: ArrayLike | None = None,
    rtol: float = 1e-13,
    max_iter: int = 100,
) -> NDArray[np.float64]:
    """Largest contact spot a_L [m^2] that carries ``load`` [N]: root of F(a_L) = load.

    Safeguarded Newton on ln a_L with ln F as the residual (nearly linear in
    ln a_L), per element: converged elements are frozen, so an element's result
    does not depend on the other elements of the batch. ``initial`` is an optional
    warm start for a_L.
    """
    F = require_positive("load", load)
    ndim = max(F.ndim, c.D.ndim)
    shape = np.broadcast_shapes(F.shape, c.expand(ndim).D.shape)
    cb = _broadcast_constants(c, shape)
    cf = cb.map(np.ravel)
    u0 = (np.log(np.broadcast_to(initial, shape)).astype(float).ravel() if initial is not None
          else np.log(cf.area_elastic) + 10.0)
    u = _solve_single(cf, _below_elastic(cf), np.broadcast_to(F, shape).ravel(), u0, rtol=rtol, max_iter=max_iter)
    return np.exp(u).reshape(shape)


def _broadcast_constants(c: FractalContactConstants, shape: tuple[int, ...]) -> FractalContactConstants:
    if c.D.shape == shape:
        return c
    return c.expand(len(shape)).map(lambda a: np.broadcast_to(a, shape))


def _take_constants(c: FractalContactConstants,
                    idx: NDArray[np.intp] | tuple[NDArray[np.intp], ...]) -> FractalContactConstants:
    return c.map(lambda a: a[idx])


def _active_constants(c: FractalContactConstants, below: tuple[NDArray[np.float64], NDArray[np.float64]],
                      active: NDArray[np.intp], size: int
                      ) -> tuple[FractalContactConstants, tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """The constants and below-elastic integrals of the still active elements of a Newton loop over ``size``
    elements (``active`` only shrinks and stays sorted: at full size it is every element, and nothing is copied)."""
    if active.size == size:
        return c, below
    return _take_constants(c, active), (below[0][active], below[1][active])


# --- the rough-contact state of one pair as a function of u = ln a_L, and the largest-spot solve ---------------

@dataclass(frozen=True)
class _RoughState:
    F: NDArray[np.float64]
    dF: NDArray[np.float64]
    K: NDArray[np.float64]
    dK: NDArray[np.float64]


def _rough_state(c: FractalContactConstants, below: tuple[NDArray[np.float64], NDArray[np.float64]],
                 u: NDArray[np.float64]) -> _RoughState:
    """F(a_L), K_frac(a_L) and d/du of both at u = ln a_L; ``below`` holds the integrals up to a_ec."""
    D = c.D
    la_ec = np.log(c.area_elastic)
    elastic = u >= la_ec
    # Above a_ec only the elastic piece depends on a_L: I(a_L) = I(a_ec) + int_{a_ec}^{a_L} (closed form).
    w = np.maximum(u - la_ec, 0.0)
    pf = (3.0 - 2.0 * D) / 2.0
    pk = (1.0 - D) / 2.0
    i_f_el = below[0] + c.load_coefficient * np.exp(pf * la_ec) * w * _expm1_over_x(pf * w)
    i_k_el = below[1] + (2.0 * c.contact_modulus / math.pi) * np.exp(pk * la_ec) * w * _expm1_over_x(pk * w)
    if np.all(elastic):
        i_f, i_k = i_f_el, i_k_el
    else:
        i_f = np.where(elastic, i_f_el, _load_integral(c, np.minimum(u, la_ec)))
        i_k = np.where(elastic, i_k_el, _stiffness_integral(c, np.minimum(u, la_ec)))
    scale = c.density_coefficient * np.exp(0.5 * D * u)
    F = scale * i_f
    K = scale * i_k
    top = c.density_coefficient  # d/du int = x(a_L) a_L^(-D/2); times c_n a_L^(D/2) -> c_n x(a_L)
    dF = 0.5 * D * F + top * _spot_load(c, u)
    dK = 0.5 * D * K + top * _spot_stiffness(c, u)
    return _RoughState(F, dF, K, dK)


def _solve_single(c: FractalContactConstants, below: tuple[NDArray[np.float64], NDArray[np.float64]],
                  F_target: NDArray[np.float64],
                  u0: NDArray[np.float64], rtol: float = 1e-14, max_iter: int = 100) -> NDArray[np.float64]:
    """ln a_L with F(a_L) = F_target, flat arrays; safeguarded Newton per element."""
    u = u0.copy()
    lo = np.full(u.shape, -np.inf)
    hi = np.full(u.shape, np.inf)
    active = np.arange(u.size)
    log_t = np.log(F_target)
    for _ in range(max_iter):
        if active.size == 0:
            return u
        ca, ba = _active_constants(c, below, active, u.size)
        ua = u[active]
        st = _rough_state(ca, ba, ua)
        g = np.log(st.F) - log_t[active]
        slope = st.dF / st.F
        lo_a = np.where(g < 0.0, ua, lo[active])
        hi_a = np.where(g > 0.0, ua, hi[active])
        step = np.clip(-g / slope, -20.0, 20.0)
        new = ua + step
        bracketed = np.isfinite(lo_a) & np.isfinite(hi_a)
        new = np.where(bracketed & ((new <= lo_a) | (new >= hi_a)), 0.5 * (lo_a + hi_a), new)
        done = (np.abs(new - ua) <= rtol * np.maximum(1.0, np.abs(ua))) | (g == 0.0)
        u[active] = np.where(g == 0.0, ua, new)
        lo[active], hi[active] = lo_a, hi_a
        active = active[~done]
    raise RuntimeError("largest-spot solve did not converge")


def _below_elastic(c: FractalContactConstants) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Load and stiffness integrals up to a_ec: constant once a_L is elastic (the usual case)."""
    la_ec = np.log(c.area_elastic)
    return _load_integral(c, la_ec), _stiffness_integral(c, la_ec)


def real_contact_area(c: FractalContactConstants, largest_spot: ArrayLike) -> NDArray[np.float64]:
    """Real contact area A_r = D/(2-D) psi^((2-D)/2) a_L [m^2] (the paper's Eq. 12 has a^2 and D/(4-D): typos)."""
    return c.D / (2.0 - c.D) * c.psi ** ((2.0 - c.D) / 2.0) * np.asarray(largest_spot, dtype=float)


def curvature_coefficient(
    load: ArrayLike, rho1: ArrayLike, rho2: ArrayLike, *, contact_modulus: float
) -> NDArray[np.float64]:
    """Curved-surface coefficient lambda = 1 + a_c^2 / (4 (rho1^2 + rho2^2)) [-] (spec 3.3).

    a_c = [3 F rho1 rho2 / (4 E* (rho1 + rho2))]^(1/3) is the numerator of the
    paper's Eq. (23), whose printed exponent 2/R_p + 2/R_g has units 1/m and
    cannot be right. lambda exceeds 1 by about 1e-4 for the baseline pair.
    """
    F = np.asarray(load, dtype=float)
    r1 = np.asarray(rho1, dtype=float)
    r2 = np.asarray(rho2, dtype=float)
    a_c = np.cbrt(3.0 * F * r1 * r2 / (4.0 * contact_modulus * (r1 + r2)))
    return 1.0 + a_c**2 / (4.0 * (r1**2 + r2**2))


@dataclass(frozen=True)
class FractalContactResult:
    """Rough-contact stiffness and its diagnostics; arrays broadcast to the load's shape."""

    stiffness: NDArray[np.float64]  # kappa_c lambda K_frac [N/m]
    unscaled_stiffness: NDArray[np.float64]  # K_frac [N/m]
    largest_spot: NDArray[np.float64]  # a_L [m^2]
    real_area: NDArray[np.float64]  # A_r [m^2]
    load_exponent: NDArray[np.float64]  # d ln K / d ln F [-]


def fractal_contact_stiffness(
    c: FractalContactConstants,
    load: ArrayLike,
    rho1: ArrayLike,
    rho2: ArrayLike,
    *,
    kappa_c: ArrayLike = 1.0,
    initial_spot: ArrayLike | None = None,
) -> FractalContactResult:
    """Fractal normal contact stiffness K_h,rough = kappa_c lambda K_frac of a tooth pair (spec 3.3-3.4).

    Parameters
    ----------
    c : FractalContactConstants
        From :func:`fractal_contact_constants`, shape (n_samples,).
    load : array_like, shape (n_samples, ...) or broadcastable
        Normal load on the pair [N].
    rho1, rho2 : array_like
        Radii of curvature of the two flanks at the contact point [m] (for lambda).
    kappa_c : array_like, shape (n_samples,) or scalar
        Scale factor (spec 3.4): 1e-3 in preset 'paper', 1 in 'pure' [-].
    initial_spot : array_like, optional
        Warm start for the largest-spot solve [m^2].
    """
    F = require_positive("load", load)
    a_L = largest_spot_area(c, F, initial=initial_spot)
    shape = a_L.shape
    cb = _broadcast_constants(c, shape)
    log_aL = np.log(a_L)
    k_int = _stiffness_integral(cb, log_aL)
    K = cb.density_coefficient * np.exp(0.5 * cb.D * log_aL) * k_int
    f_int = _load_integral(cb, log_aL)
    # d ln X / d ln a_L = D/2 + x(a_L) a_L^(-D/2) / I_X for X = K (x = k) and X = F (x = P), by Leibniz' rule.
    scale = np.exp(-0.5 * cb.D * log_aL)
    stiff_slope = 0.5 * cb.D + _spot_stiffness(cb, log_aL) * scale / k_int
    load_slope = 0.5 * cb.D + _spot_load(cb, log_aL) * scale / f_int
    lam = curvature_coefficient(F, rho1, rho2, contact_modulus=c.contact_modulus)
    kappa = (np.reshape(np.asarray(kappa_c, dtype=float), (-1,) + (1,) * (len(shape) - 1)) if np.ndim(kappa_c)
             else float(np.asarray(kappa_c)))
    return FractalContactResult(
        stiffness=kappa * lam * K,
        unscaled_stiffness=K,
        largest_spot=a_L,
        real_area=real_contact_area(cb, a_L),
        load_exponent=stiff_slope / load_slope,
    )


def _spot_stiffness(c: FractalContactConstants, log_a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Stiffness k(a) of a single spot of area a [N/m]."""
    D = c.D
    ke_half = (c.contact_modulus / math.pi) * np.exp(0.5 * log_a)
    la_ec = np.log(c.area_elastic)
    if np.all(log_a >= la_ec):  # the usual case at the largest spot
        return 2.0 * ke_half
    omega_log = (D - 1.0) * (la_ec - log_a)
    return np.where(
        log_a >= la_ec, 2.0 * ke_half,
        np.where(log_a >= np.log(c.area_ep1), _EP1_STIFF * ke_half * np.exp(_EP1_EXP * omega_log),
                 np.where(log_a >= np.log(c.area_plastic), _EP2_STIFF * ke_half * np.exp(_EP2_EXP * omega_log), 0.0)))
