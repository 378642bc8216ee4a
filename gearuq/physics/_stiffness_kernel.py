"""numba-compiled rough-contact load sharing of :mod:`gearuq.physics.stiffness` (its ``_solve_rough``).

One compiled entry, :func:`solve_rough_kernel`, does what the numpy path does in passes over temporaries, element
by element without temporaries: the largest-spot solve of each sample's total load (``contact._solve_single``), the
one-pair nodes, and the Newton iteration on both spots at each (sample, two-pair node) element
(``stiffness._newton_pair``), each element iterating to its own convergence. The arithmetic is the numpy path's,
operation for operation, with the per-sample constants (logarithms of the critical areas, the coefficients of the
elastic pieces, ln F) computed by numpy beforehand; only the transcendental functions inside the iteration differ
(libm here, numpy's own SIMD versions there, both within an ulp), so the two agree to rounding. The numpy path is
the reference the tests compare this with.

Failures are returned, not raised (the caller raises the numpy path's errors with their texts): the first one
the numpy path would meet, in its order (the largest-spot solve of every sample, then the zero stiffness of a
sample's one-pair contact, then the pair iteration by iteration: a zero stiffness of the first pair, of the
second, a residual that is not finite, and after the last iteration no convergence).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba.extending import register_jitable
from numpy.typing import NDArray

from . import _numba_cache, contact
from .contact import _EP1_EXP, _EP1_LOAD, _EP1_STIFF, _EP2_EXP, _EP2_LOAD, _EP2_STIFF

Array = NDArray[np.float64]

# status codes of solve_rough_kernel: (code, sample)
OK = 0
SINGLE_NOT_CONVERGED = 1  # the largest-spot solve of a sample's total load did not converge
ZERO_STIFFNESS = 2  # every spot fully plastic (at the one-pair load or in the pair iteration)
NOT_FINITE = 3  # the pair iteration's residual is not finite
PAIR_NOT_CONVERGED = 4  # the pair iteration did not converge within its iterations

# how an element's pair iteration ended
CONVERGED = 0
FAILED = 1  # a failure, or stopped after an earlier element's failure (which the caller raises)
EXHAUSTED = 2  # every iteration done without convergence

PAIR_MAX_ITER = 60  # stiffness._newton_pair's max_iter
SINGLE_MAX_ITER = 100  # contact._solve_single's max_iter



_jit = register_jitable(error_model="numpy")  # a division by zero gives inf/nan, as in numpy


@_jit
def _fmin(a: float, b: float) -> float:
    """np.minimum of two floats (NaN if either is)."""
    return a if (a <= b or a != a) else b


@_jit
def _fmax(a: float, b: float) -> float:
    """np.maximum of two floats (NaN if either is)."""
    return a if (a >= b or a != a) else b


@_jit
def _expm1_over_x(x: float) -> float:
    if abs(x) < 1e-8:
        return 1.0 + 0.5 * x
    return math.expm1(x) / x


@_jit
def _power_integral(log_lo: float, log_hi: float, q: float) -> float:
    p = q + 1.0
    width = _fmax(log_hi - log_lo, 0.0)
    return math.exp(p * log_lo) * width * _expm1_over_x(p * width)


@_jit
def _load_integral(D: float, la_ec: float, la_epc: float, la_pc: float, H: float, c_e: float,
                   log_aL: float) -> float:
    """contact._load_integral of one element."""
    top_pl = _fmin(la_pc, log_aL)
    plastic = (2.0 * H / math.pi) * math.exp((1.0 - D / 2.0) * top_pl) / (1.0 - D / 2.0)
    q_e = (1.0 - 2.0 * D) / 2.0
    ep2 = _EP2_LOAD * c_e * math.exp(_EP2_EXP * (D - 1.0) * la_ec) * _power_integral(
        la_pc, _fmin(la_epc, log_aL), q_e - _EP2_EXP * (D - 1.0))
    ep1 = _EP1_LOAD * c_e * math.exp(_EP1_EXP * (D - 1.0) * la_ec) * _power_integral(
        la_epc, _fmin(la_ec, log_aL), q_e - _EP1_EXP * (D - 1.0))
    elastic = c_e * _power_integral(la_ec, log_aL, q_e)
    return plastic + ep2 + ep1 + elastic


@_jit
def _stiffness_integral(D: float, la_ec: float, la_epc: float, la_pc: float, E_star: float, log_aL: float) -> float:
    """contact._stiffness_integral of one element."""
    q_k = -(D + 1.0) / 2.0
    e_pi = E_star / math.pi
    ep2 = _EP2_STIFF * e_pi * math.exp(_EP2_EXP * (D - 1.0) * la_ec) * _power_integral(
        la_pc, _fmin(la_epc, log_aL), q_k - _EP2_EXP * (D - 1.0))
    ep1 = _EP1_STIFF * e_pi * math.exp(_EP1_EXP * (D - 1.0) * la_ec) * _power_integral(
        la_epc, _fmin(la_ec, log_aL), q_k - _EP1_EXP * (D - 1.0))
    elastic = 2.0 * e_pi * _power_integral(la_ec, log_aL, q_k)
    return ep2 + ep1 + elastic


@_jit
def _rough_state(cs: Array, s: int, E_star: float, u: float) -> tuple[float, float, float, float]:
    """contact._rough_state of sample ``s`` at u = ln a_L: (F, dF/du, K, dK/du). ``cs`` holds the per-sample
    constants, row by row (see :func:`solve_rough_kernel`)."""
    D, la_ec, la_epc, la_pc = cs[0, s], cs[1, s], cs[2, s], cs[3, s]
    H, c_e, c_n = cs[4, s], cs[5, s], cs[6, s]
    w = _fmax(u - la_ec, 0.0)
    pf = (3.0 - 2.0 * D) / 2.0
    pk = (1.0 - D) / 2.0
    scale = c_n * math.exp(0.5 * D * u)
    if u >= la_ec:
        xf, xk = pf * w, pk * w
        ef, ek = math.expm1(xf), math.expm1(xk)
        i_f = cs[7, s] + cs[9, s] * w * (1.0 + 0.5 * xf if abs(xf) < 1e-8 else ef / xf)  # _expm1_over_x
        i_k = cs[8, s] + cs[10, s] * w * (1.0 + 0.5 * xk if abs(xk) < 1e-8 else ek / xk)
        F = scale * i_f
        K = scale * i_k
        # the spot load and stiffness at a_L times c_n (the numpy path's c_n P(a_L) = c_n C_e a_L^((3-D)/2) and
        # c_n 2 (E*/pi) a_L^(1/2)) from the powers at hand, without two more exponentials: they enter only the
        # derivatives, i.e. the Newton steps, not the equations solved
        dF = 0.5 * D * F + scale * cs[9, s] * (1.0 + ef)
        dK = 0.5 * D * K + scale * cs[10, s] * (1.0 + ek)
        return F, dF, K, dK
    top = _fmin(u, la_ec)
    i_f = _load_integral(D, la_ec, la_epc, la_pc, H, c_e, top)
    i_k = _stiffness_integral(D, la_ec, la_epc, la_pc, E_star, top)
    F = scale * i_f
    K = scale * i_k
    # the spot load and stiffness at a_L (contact._spot_load, contact._spot_stiffness)
    pe = c_e * math.exp((3.0 - D) / 2.0 * u)
    ke_half = (E_star / math.pi) * math.exp(0.5 * u)
    omega_log = (D - 1.0) * (la_ec - u)
    if u >= la_epc:
        p_spot = _EP1_LOAD * pe * math.exp(_EP1_EXP * omega_log)
        k_spot = _EP1_STIFF * ke_half * math.exp(_EP1_EXP * omega_log)
    elif u >= la_pc:
        p_spot = _EP2_LOAD * pe * math.exp(_EP2_EXP * omega_log)
        k_spot = _EP2_STIFF * ke_half * math.exp(_EP2_EXP * omega_log)
    else:  # fully plastic (and NaN, as in the numpy path, whose regime tests all fail)
        p_spot = 2.0 * H * math.exp(u) / math.pi
        k_spot = 0.0
    dF = 0.5 * D * F + c_n * p_spot
    dK = 0.5 * D * K + c_n * k_spot
    return F, dF, K, dK


@_jit
def _curvature(F: float, r1: float, r2: float, E_star: float) -> float:
    """contact.curvature_coefficient of one element."""
    a_c = np.cbrt(3.0 * F * r1 * r2 / (4.0 * E_star * (r1 + r2)))
    return 1.0 + a_c * a_c / (4.0 * (r1 * r1 + r2 * r2))


@_jit
def _compliance(K: float, dK: float, kappa: float, lam: float, series: bool, k_h: float) -> tuple[float, float]:
    """stiffness._contact_from_state of one element: 1/k_c and its derivative in u."""
    rough = kappa * lam * K
    d_rough = kappa * lam * dK
    comp = 1.0 / rough
    dcomp = -d_rough / (rough * rough)
    if series:
        comp = comp + 1.0 / k_h
    return comp, dcomp


@_jit
def _solve_single(cs: Array, s: int, E_star: float, log_t: float, u0: float, rtol: float) -> tuple[float, bool]:
    """contact._solve_single of sample ``s``: (ln a_L with F(a_L) = exp(log_t), converged)."""
    u = u0
    lo = -np.inf
    hi = np.inf
    for _ in range(SINGLE_MAX_ITER):
        F, dF, _K, _dK = _rough_state(cs, s, E_star, u)
        g = math.log(F) - log_t
        slope = dF / F
        lo_a = u if g < 0.0 else lo
        hi_a = u if g > 0.0 else hi
        step = -g / slope
        if step < -20.0:
            step = -20.0
        elif step > 20.0:
            step = 20.0
        new = u + step
        if np.isfinite(lo_a) and np.isfinite(hi_a) and (new <= lo_a or new >= hi_a):
            new = 0.5 * (lo_a + hi_a)
        done = (abs(new - u) <= rtol * _fmax(1.0, abs(u))) or g == 0.0
        if g != 0.0:
            u = new
        lo, hi = lo_a, hi_a
        if done:
            return u, True
    return u, False


@numba.njit(cache=True, error_model="numpy")
def solve_rough_kernel(cs: Array, log_F: Array, u0: Array, F_tot: Array, kappa: Array, coup: Array, c_s: Array,
                       rho1: Array, rho2: Array, double: NDArray[np.bool_], E_star: float, k_h: float,
                       series: bool, rtol: float, pair_force: Array, contact_k: Array,
                       log_spot: Array) -> tuple[int, int]:  # pragma: no cover - compiled (numpy path: reference)
    """Pair loads, contact stiffnesses and ln a_L of every (sample, node) into ``pair_force``, ``contact_k`` and
    ``log_spot`` (n_samples, n_phase, 2; filled where a pair is in contact, untouched elsewhere); returns (status,
    sample) with the status codes of this module (OK, or the first failure in the numpy path's order).

    ``cs`` (11, n_samples): D, ln a_ec, ln a_epc, ln a_pc, H, C_e, c_n, the load and stiffness integrals below
    a_ec, and the coefficients C_e a_ec^((3-2D)/2) and (2 E*/pi) a_ec^((1-D)/2) of the elastic pieces above it.
    ``log_F``, ``u0``: ln F and the start of its largest-spot solve, per sample.
    """
    n_samples = F_tot.size
    n_phase = double.size
    u_single = np.empty(n_samples)
    for s in range(n_samples):
        u, ok = _solve_single(cs, s, E_star, log_F[s], u0[s], rtol)
        if not ok:
            return SINGLE_NOT_CONVERGED, s
        u_single[s] = u
    slope_single = np.empty(n_samples)
    K_single = np.empty(n_samples)
    for s in range(n_samples):
        F, dF, K, _dK = _rough_state(cs, s, E_star, u_single[s])
        if K == 0.0:
            return ZERO_STIFFNESS, s
        slope_single[s] = dF / F
        K_single[s] = K
    # the first failure of the pair iteration, as the numpy path meets it: the earliest iteration, then the kind
    # (zero stiffness of the first pair, of the second, a residual that is not finite), then the element
    best_it, best_kind, best_s = PAIR_MAX_ITER + 1, 0, -1
    for s in range(n_samples):
        Ft = F_tot[s]
        kap = kappa[s]
        # the previous two-pair node's correction of its start: the nodes are in phase order, along which the rough
        # sharing departs smoothly from the Hertz one, so the start is about 1e-4 off instead of 1e-2 (one Newton
        # iteration fewer of four); the converged spots are those of the numpy path to rounding all the same
        shift1 = shift2 = 0.0
        for n in range(n_phase):
            if not double[n]:
                lam = _curvature(Ft, rho1[n, 0], rho2[n, 0], E_star)
                comp, _dc = _compliance(K_single[s], 0.0, kap, lam, series, k_h)
                pair_force[s, n, 0] = Ft
                contact_k[s, n, 0] = 1.0 / comp
                log_spot[s, n, 0] = u_single[s]
                continue
            # two pairs: start from the Hertz sharing, then Newton on both spots (stiffness._solve_rough)
            cs1, cs2 = c_s[n, 0], c_s[n, 1]
            hz1 = cs1 + 1.0 / k_h
            hz2 = cs2 + 1.0 / k_h
            b = coup[s, n]
            share = (hz2 - b) / (hz1 + hz2 - 2.0 * b)
            g1 = u_single[s] + math.log(share) / slope_single[s]
            g2 = u_single[s] + math.log1p(-share) / slope_single[s]
            u1 = g1 + shift1
            u2 = g2 + shift2
            state = EXHAUSTED
            for it in range(PAIR_MAX_ITER):
                if it > best_it:  # an earlier failure is known: this element cannot come first any more
                    state = FAILED
                    break
                F1, dF1, K1, dK1 = _rough_state(cs, s, E_star, u1)
                F2, dF2, K2, dK2 = _rough_state(cs, s, E_star, u2)
                kind = -1
                if K1 == 0.0:
                    kind = 0
                elif K2 == 0.0:
                    kind = 1
                else:
                    lam1 = _curvature(F1, rho1[n, 0], rho2[n, 0], E_star)
                    lam2 = _curvature(F2, rho1[n, 1], rho2[n, 1], E_star)
                    comp1, dcomp1 = _compliance(K1, dK1, kap, lam1, series, k_h)
                    comp2, dcomp2 = _compliance(K2, dK2, kap, lam2, series, k_h)
                    c1 = cs1 + comp1
                    c2 = cs2 + comp2
                    delta1 = c1 * F1 + b * F2
                    delta2 = b * F1 + c2 * F2
                    ref = 0.5 * (delta1 + delta2)
                    r1 = (F1 + F2 - Ft) / Ft
                    r2 = (delta1 - delta2) / ref
                    if not (np.isfinite(r1) and np.isfinite(r2)):
                        kind = 2
                if kind >= 0:
                    if it < best_it or (it == best_it and kind < best_kind):
                        best_it, best_kind, best_s = it, kind, s
                    state = FAILED
                    break
                j11, j12 = dF1 / Ft, dF2 / Ft
                j21 = (c1 * dF1 + dcomp1 * F1 - b * dF1) / ref
                j22 = (b * dF2 - c2 * dF2 - dcomp2 * F2) / ref
                det = j11 * j22 - j12 * j21
                du1 = -(r1 * j22 - r2 * j12) / det
                du2 = -(j11 * r2 - j21 * r1) / det
                big = _fmax(abs(du1), abs(du2))
                fac = 5.0 / _fmax(big, 5.0)  # at most 5 e-folds of a_L per step
                a1 = u1
                u1 = a1 + du1 * fac
                u2 = u2 + du2 * fac
                if big <= rtol * _fmax(1.0, abs(a1)):
                    state = CONVERGED
                    break
            if state != CONVERGED:
                if state == EXHAUSTED and best_it > PAIR_MAX_ITER:  # ranks after every failure of an iteration
                    best_it, best_kind, best_s = PAIR_MAX_ITER, 0, s
                continue
            shift1 = u1 - g1
            shift2 = u2 - g2
            # loads from the converged spots, rescaled so that they sum to F to the last bit
            F1, _dF1, K1, _dK1 = _rough_state(cs, s, E_star, u1)
            F2, _dF2, K2, _dK2 = _rough_state(cs, s, E_star, u2)
            tot = F1 + F2
            P1 = Ft * (F1 / tot)
            P2 = Ft * (F2 / tot)
            pair_force[s, n, 0] = P1
            pair_force[s, n, 1] = P2
            comp1, _dc = _compliance(K1, 0.0, kap, _curvature(P1, rho1[n, 0], rho2[n, 0], E_star), series, k_h)
            comp2, _dc = _compliance(K2, 0.0, kap, _curvature(P2, rho1[n, 1], rho2[n, 1], E_star), series, k_h)
            contact_k[s, n, 0] = 1.0 / comp1
            contact_k[s, n, 1] = 1.0 / comp2
            log_spot[s, n, 0] = u1
            log_spot[s, n, 1] = u2
    if best_s >= 0:
        if best_it == PAIR_MAX_ITER:
            return PAIR_NOT_CONVERGED, best_s
        return (ZERO_STIFFNESS if best_kind < 2 else NOT_FINITE), best_s
    return OK, -1


# the compiled kernel also holds the Kogut-Etsion constants of contact.py
_numba_cache.bind(solve_rough_kernel, (contact,))


def kernel_cached() -> bool:
    """Whether numba's on-disk cache holds :func:`solve_rough_kernel` compiled from this source file."""
    return _numba_cache.holds(solve_rough_kernel)
