"""Scalar building blocks of the RK4 integrator: the piecewise mesh force, the statistics of one piece of
a step, and the refinement of a step at the switching instants of the contact-loss force law.

One source for both integrators: the numba kernel (:mod:`._dynamics_kernel`) compiles these functions
(``numba.extending.register_jitable``), and the numpy path (:mod:`._dynamics_numpy`) calls them as
plain Python for the few (sample, sub-step) pairs that need them. They work on Python floats, tuples
and small arrays, and address every array through the named indices of :mod:`._dynamics_layout`.

The force law with contact loss (spec 6) has three pieces, each an analytic function of the state:

* DRIVE: F = k delta + c delta', where delta > 0 and k delta + c delta' > 0;
* BACK: F = k delta_b + c delta_b' with delta_b = delta + backlash + e_w, where delta_b < 0 and
  k delta_b + c delta_b' < 0 (the back flank is not worn: the worn drive flank opens the gap, so the
  free play is backlash + e_w);
* FREE: F = 0 everywhere else.

A state is in DRIVE exactly when g_A = min(delta, delta + (c/k) delta') > 0 and in BACK exactly when
g_D = max(delta_b, delta_b + (c/k) delta_b') < 0; g_A and g_D are continuous functions of the state,
and their zeros are the switching instants: a zero crossing of delta entering contact (where the
damping force switches on with a jump c delta'), the instant where k delta + c delta' falls to 0 on
leaving it (the force is continuous there, its slope is not), and the same two on the back flank.

:func:`refine_substep` integrates a sub-step of the common step grid piece by piece: a trial RK4 step
with the law of the current piece, the first sign change of the switching function on the step's
cubic Hermite interpolant (scanned, then bisected), then Newton's method on the RK4 flow itself, so
that the switching instant is found to rounding; the state is advanced to it, the law switched, and
the rest of the sub-step integrated the same way. Each piece keeps the step's end time, so the
common grid (and the record) is the same for every sample.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from ._dynamics_layout import (
    BACK,
    BACK_CONTACT_TIME,
    BACKLASH,
    CONTACT_SWITCHES,
    DAMPING,
    DAMPING_RATE,
    DEFLECTION_CUBE_INTEGRAL,
    DEFLECTION_FOURTH_INTEGRAL,
    DEFLECTION_INTEGRAL,
    DEFLECTION_MAX,
    DEFLECTION_MIN,
    DEFLECTION_SQUARE_INTEGRAL,
    DRIVE,
    ERROR,
    ERROR_ACCELERATION,
    ERROR_RATE,
    FORCE_INTEGRAL,
    FORCE_MAX,
    FORCE_MIN,
    FORCE_SQUARE_INTEGRAL,
    FREE,
    FRICTION_COEFFICIENT,
    FRICTION_SHARE,
    GEAR_ANGULAR_FREQUENCY,
    INVERSE_EQUIVALENT_MASS,
    INVERSE_MASS_GEAR,
    INVERSE_MASS_PINION,
    LINEAR,
    LONG_COS_GEAR,
    LONG_COS_PINION,
    LONG_SIN_GEAR,
    LONG_SIN_PINION,
    N_STATE,
    NEGATIVE_TIME,
    PINION_ABS_MAX,
    PINION_ANGULAR_FREQUENCY,
    PINION_SQUARE_INTEGRAL,
    PINION_X_SQUARE_INTEGRAL,
    STATIC_FORCE,
    STIFFNESS,
    STIFFNESS_RATE,
    SUPPORT_DAMPING_GEAR,
    SUPPORT_DAMPING_PINION,
    SUPPORT_STIFFNESS,
    TEETH_GEAR,
    TEETH_PINION,
    TRANSMISSION_ERROR_MAX,
    TRANSMISSION_ERROR_MIN,
    VP,
    VX1,
    VX2,
    VY1,
    VY2,
    WEAR_ERROR,
    WEAR_ERROR_ACCELERATION,
    WEAR_ERROR_RATE,
    X1,
    X2,
    Y1,
    Y2,
    P,
)

_F = TypeVar("_F", bound=Callable[..., Any])
try:
    from numba.extending import register_jitable as _register_jitable

    # error_model 'numpy': a division by zero gives inf/nan instead of raising, which keeps the loops free of
    # exception branches (every division here is guarded or has a non-zero denominator by construction).
    def _inline(func: _F) -> _F:
        """Compiled into the calling kernel (numba IR inlining): the small functions of the common step."""
        return _register_jitable(inline="always", error_model="numpy")(func)  # type: ignore[no-any-return]

    def _jitable(func: _F) -> _F:
        """Compiled as a function of its own: the refinement, called for a few sub-steps only."""
        return _register_jitable(error_model="numpy")(func)  # type: ignore[no-any-return]
except ImportError:  # pragma: no cover - numba is a dependency; the numpy path runs without it

    def _inline(func: _F) -> _F:
        return func

    def _jitable(func: _F) -> _F:
        return func


__all__ = [
    "hermite_extrema",
    "negative_fraction",
    "force",
    "force_rate",
    "mode_of",
    "accumulate_piece",
    "refine_substep",
    "WORK_ROWS",
]

#: Points per (remaining) step at which the switching functions are evaluated on the interpolant. A
#: contact or a flight shorter than 1/8 of a step (2 us at the defaults) between two of them is not seen.
N_SCAN = 8
#: Bisections of the interpolant's bracket before Newton's method takes over on the RK4 flow.
N_BISECT = 30
#: Newton iterations on the flow at most, and the update (in fractions of a sub-step) below which the last one
#: is applied to the state to first order instead of by another RK4 piece.
NEWTON_ITERATIONS = 8
NEWTON_TOLERANCE = 1e-6
#: Pieces per sub-step at most (a grazing contact cannot make the refinement loop forever).
MAX_PIECES = 16
#: Rows of the work array of :func:`refine_substep`, shape (WORK_ROWS, N_STATE).
WORK_ROWS = 8
_NO_SWITCH = 0
_SWITCH_DRIVE = 1  # a zero of g_A
_SWITCH_BACK = 2  # a zero of g_D


@_jitable
def hermite_extrema(d0: float, v0: float, d1: float, v1: float, h: float) -> tuple[float, float]:
    """min and max over [0, h] of the cubic Hermite interpolant of (d0, v0) -> (d1, v1) (v: time derivatives)."""
    lo = d0 if d0 < d1 else d1
    hi = d0 if d0 > d1 else d1
    if v0 * v1 < 0.0:
        # p(s) = a s^3 + b s^2 + c s + d0 on s in [0, 1], with derivatives scaled by h
        m0 = v0 * h
        m1 = v1 * h
        a = 2.0 * d0 + m0 - 2.0 * d1 + m1
        b = -3.0 * d0 - 2.0 * m0 + 3.0 * d1 - m1
        c = m0
        # p'(s) = 3a s^2 + 2b s + c = 0 has exactly one root in (0, 1) (sign change of p')
        A = 3.0 * a
        B = 2.0 * b
        if abs(A) < 1e-300:
            s = -c / B
        else:
            disc = B * B - 4.0 * A * c
            if disc < 0.0:
                disc = 0.0
            sq = math.sqrt(disc)
            q = -0.5 * (B + (sq if B >= 0.0 else -sq))
            s1 = q / A
            s2 = c / q if q != 0.0 else -1.0
            s = s1 if (s1 > 0.0 and s1 < 1.0) else s2
        if s > 0.0 and s < 1.0:
            val = ((a * s + b) * s + c) * s + d0
            if val < lo:
                lo = val
            if val > hi:
                hi = val
    return lo, hi


@_jitable
def _cubic(a: float, b: float, c: float, d: float, s: float) -> float:
    return ((a * s + b) * s + c) * s + d


@_jitable
def _monotone_root(a: float, b: float, c: float, d: float, lo: float, hi: float, p_lo: float) -> float:
    """The root of a * s^3 + b * s^2 + c * s + d on [lo, hi], where it is monotone and changes sign (bisection)."""
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        p_mid = _cubic(a, b, c, d, mid)
        if (p_mid < 0.0) == (p_lo < 0.0):
            lo = mid
            p_lo = p_mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@_jitable
def negative_fraction(d0: float, m0: float, d1: float, m1: float, lo: float, hi: float) -> float:
    """Share of [0, 1] where the cubic Hermite interpolant of (d0, m0) -> (d1, m1) is negative.

    ``m0``, ``m1`` are the end slopes per unit of the normalised time (derivative x step);
    ``lo``, ``hi`` its extrema (:func:`hermite_extrema`), which decide the common cases at once.
    """
    if lo >= 0.0:
        return 0.0
    if hi < 0.0:
        return 1.0
    a = 2.0 * d0 + m0 - 2.0 * d1 + m1
    b = -3.0 * d0 - 2.0 * m0 + 3.0 * d1 - m1
    c = m0
    # split [0, 1] at the critical points (roots of 3a s^2 + 2b s + c) into monotone intervals
    c1 = 2.0
    c2 = 2.0
    A = 3.0 * a
    B = 2.0 * b
    if abs(A) < 1e-300:
        if B != 0.0:
            c1 = -c / B
    else:
        disc = B * B - 4.0 * A * c
        if disc >= 0.0:
            sq = math.sqrt(disc)
            q = -0.5 * (B + (sq if B >= 0.0 else -sq))
            c1 = q / A
            c2 = c / q if q != 0.0 else 2.0
    if c1 > c2:
        c1, c2 = c2, c1
    share = 0.0
    left = 0.0
    p_left = d0
    for k in range(3):
        right = c1 if k == 0 else (c2 if k == 1 else 1.0)
        if right <= left or right > 1.0:
            if k < 2:
                continue
            right = 1.0
        p_right = d1 if right == 1.0 else _cubic(a, b, c, d0, right)
        if p_left < 0.0 and p_right < 0.0:
            share += right - left
        elif (p_left < 0.0) != (p_right < 0.0):
            root = _monotone_root(a, b, c, d0, left, right, p_left)
            share += (root - left) if p_left < 0.0 else (right - root)
        left = right
        p_left = p_right
        if left >= 1.0:
            break
    return share


@_inline
def force(mode: int, k: float, c: float, d: float, dd: float, db: float, ddb: float) -> float:
    """Mesh force [N] of the piece ``mode`` at deflection ``d``, rate ``dd`` (back flank: ``db``, ``ddb``)."""
    if mode == DRIVE or mode == LINEAR:
        return k * d + c * dd
    if mode == BACK:
        return k * db + c * ddb
    return 0.0


@_inline
def force_rate(mode: int, k: float, kd: float, c: float, cd: float, d: float, dd: float, ddd: float, db: float,
               ddb: float, dddb: float) -> float:
    """Time derivative of :func:`force` on the piece ``mode`` [N/s] (k and c vary in time too)."""
    if mode == DRIVE or mode == LINEAR:
        return kd * d + (k + cd) * dd + c * ddd
    if mode == BACK:
        return kd * db + (k + cd) * ddb + c * dddb
    return 0.0


@_inline
def mode_of(d: float, dd: float, db: float, ddb: float, k: float, c: float) -> int:
    """The piece of the contact-loss force law that the state is in (DRIVE, BACK or FREE)."""
    if d > 0.0 and k * d + c * dd > 0.0:
        return DRIVE
    if db < 0.0 and k * db + c * ddb < 0.0:
        return BACK
    return FREE


@_jitable
def accumulate_piece(st: NDArray[np.float64], h: float, mode: int,
                     d_a: float, dd_a: float, F_a: float, Fd_a: float, y1_a: float, vy1_a: float, x1_a: float,
                     vx1_a: float, p_a: float, vp_a: float,
                     d_b: float, dd_b: float, F_b: float, Fd_b: float, y1_b: float, vy1_b: float, x1_b: float,
                     vx1_b: float, p_b: float, vp_b: float) -> None:
    """Add one piece of duration ``h`` [s] on which the force law is ``mode`` to the record statistics ``st``.

    Values (suffix _a at the start, _b at the end, one-sided at jumps and switches) with their time
    derivatives: maxima and minima from the cubic Hermite interpolant, integrals by the trapezoid rule
    with the end-derivative correction (exact for cubics). The force keeps its sign on each piece of
    the contact-loss law, so its extrema are taken piece by piece: exactly 0 in free flight, never
    below 0 in drive-flank contact, never above 0 in back-flank contact.
    """
    lo, hi = hermite_extrema(d_a, dd_a, d_b, dd_b, h)
    if hi > st[DEFLECTION_MAX]:
        st[DEFLECTION_MAX] = hi
    if lo < st[DEFLECTION_MIN]:
        st[DEFLECTION_MIN] = lo
    hh = h * h / 12.0
    st[DEFLECTION_INTEGRAL] += 0.5 * h * (d_a + d_b) + hh * (dd_a - dd_b)
    sq_a = d_a * d_a
    sq_b = d_b * d_b
    st[DEFLECTION_SQUARE_INTEGRAL] += 0.5 * h * (sq_a + sq_b) + hh * 2.0 * (d_a * dd_a - d_b * dd_b)
    st[DEFLECTION_CUBE_INTEGRAL] += 0.5 * h * (sq_a * d_a + sq_b * d_b) + hh * 3.0 * (sq_a * dd_a - sq_b * dd_b)
    st[DEFLECTION_FOURTH_INTEGRAL] += (0.5 * h * (sq_a * sq_a + sq_b * sq_b)
                                       + hh * 4.0 * (sq_a * d_a * dd_a - sq_b * d_b * dd_b))
    if mode == BACK:
        st[NEGATIVE_TIME] += h
        st[BACK_CONTACT_TIME] += h
    elif hi < 0.0:
        st[NEGATIVE_TIME] += h
    elif lo < 0.0:  # a zero crossing in the piece: roots of its cubic
        st[NEGATIVE_TIME] += h * negative_fraction(d_a, dd_a * h, d_b, dd_b * h, lo, hi)
    if mode == FREE:
        lo = 0.0
        hi = 0.0
    else:
        lo, hi = hermite_extrema(F_a, Fd_a, F_b, Fd_b, h)
        if mode == DRIVE and lo < 0.0:
            lo = 0.0
        elif mode == BACK and hi > 0.0:
            hi = 0.0
        st[FORCE_INTEGRAL] += 0.5 * h * (F_a + F_b) + hh * (Fd_a - Fd_b)
        st[FORCE_SQUARE_INTEGRAL] += 0.5 * h * (F_a * F_a + F_b * F_b) + hh * 2.0 * (F_a * Fd_a - F_b * Fd_b)
    if hi > st[FORCE_MAX]:
        st[FORCE_MAX] = hi
    if lo < st[FORCE_MIN]:
        st[FORCE_MIN] = lo
    lo, hi = hermite_extrema(y1_a, vy1_a, y1_b, vy1_b, h)
    ay = hi if hi > -lo else -lo
    if ay > st[PINION_ABS_MAX]:
        st[PINION_ABS_MAX] = ay
    st[PINION_SQUARE_INTEGRAL] += 0.5 * h * (y1_a * y1_a + y1_b * y1_b) + hh * 2.0 * (y1_a * vy1_a - y1_b * vy1_b)
    st[PINION_X_SQUARE_INTEGRAL] += 0.5 * h * (x1_a * x1_a + x1_b * x1_b) + hh * 2.0 * (x1_a * vx1_a - x1_b * vx1_b)
    lo, hi = hermite_extrema(p_a, vp_a, p_b, vp_b, h)
    if hi > st[TRANSMISSION_ERROR_MAX]:
        st[TRANSMISSION_ERROR_MAX] = hi
    if lo < st[TRANSMISSION_ERROR_MIN]:
        st[TRANSMISSION_ERROR_MIN] = lo


# ---------------------------------------------------------------------------------------------------------------
# the refinement of one sub-step at the switching instants


@_jitable
def _inputs_at(tab: NDArray[np.float64], i: int, q0: int, s: float) -> tuple[float, ...]:
    """Tabulated inputs at the fraction ``s`` of sub-step ``q0 // 3``: the quadratic through its three nodes
    (exact at s = 0, 1/2, 1), the interpolation the table's derivatives assume."""
    l0 = 2.0 * (s - 0.5) * (s - 1.0)
    l1 = -4.0 * s * (s - 1.0)
    l2 = 2.0 * s * (s - 0.5)
    return (l0 * tab[i, q0, STIFFNESS] + l1 * tab[i, q0 + 1, STIFFNESS] + l2 * tab[i, q0 + 2, STIFFNESS],
            l0 * tab[i, q0, STIFFNESS_RATE] + l1 * tab[i, q0 + 1, STIFFNESS_RATE] + l2 * tab[i, q0 + 2, STIFFNESS_RATE],
            l0 * tab[i, q0, DAMPING] + l1 * tab[i, q0 + 1, DAMPING] + l2 * tab[i, q0 + 2, DAMPING],
            l0 * tab[i, q0, DAMPING_RATE] + l1 * tab[i, q0 + 1, DAMPING_RATE] + l2 * tab[i, q0 + 2, DAMPING_RATE],
            l0 * tab[i, q0, ERROR] + l1 * tab[i, q0 + 1, ERROR] + l2 * tab[i, q0 + 2, ERROR],
            l0 * tab[i, q0, ERROR_RATE] + l1 * tab[i, q0 + 1, ERROR_RATE] + l2 * tab[i, q0 + 2, ERROR_RATE],
            l0 * tab[i, q0, ERROR_ACCELERATION] + l1 * tab[i, q0 + 1, ERROR_ACCELERATION] + l2 * tab[i, q0 + 2, ERROR_ACCELERATION],
            l0 * tab[i, q0, FRICTION_SHARE] + l1 * tab[i, q0 + 1, FRICTION_SHARE] + l2 * tab[i, q0 + 2, FRICTION_SHARE],
            l0 * tab[i, q0, WEAR_ERROR] + l1 * tab[i, q0 + 1, WEAR_ERROR] + l2 * tab[i, q0 + 2, WEAR_ERROR],
            l0 * tab[i, q0, WEAR_ERROR_RATE] + l1 * tab[i, q0 + 1, WEAR_ERROR_RATE] + l2 * tab[i, q0 + 2, WEAR_ERROR_RATE],
            l0 * tab[i, q0, WEAR_ERROR_ACCELERATION] + l1 * tab[i, q0 + 1, WEAR_ERROR_ACCELERATION] + l2 * tab[i, q0 + 2, WEAR_ERROR_ACCELERATION])


@_jitable
def _rotate(s0: float, c0: float, angle: float) -> tuple[float, float]:
    """sin and cos of (a + angle) from s0 = sin a, c0 = cos a, for |angle| <= 0.04 (Taylor to rounding)."""
    a2 = angle * angle
    sd = angle * (1.0 - a2 / 6.0 * (1.0 - a2 / 20.0 * (1.0 - a2 / 42.0 * (1.0 - a2 / 72.0))))
    cd = 1.0 - a2 / 2.0 * (1.0 - a2 / 12.0 * (1.0 - a2 / 30.0 * (1.0 - a2 / 56.0)))
    return s0 * cd + c0 * sd, c0 * cd - s0 * sd


@_jitable
def _long_period(par: NDArray[np.float64], basis: tuple[float, float, float, float], du: float,
                 s: float) -> tuple[float, float, float]:
    """Long-period error e_l, its rate and acceleration at the fraction ``s`` of a sub-step spanning ``du`` of the
    mesh phase, from sin and cos of both shaft angles at the sub-step start (``basis``)."""
    s1, c1 = _rotate(basis[0], basis[1], 2.0 * math.pi * s * du / par[TEETH_PINION])
    s2, c2 = _rotate(basis[2], basis[3], 2.0 * math.pi * s * du / par[TEETH_GEAR])
    w1 = par[PINION_ANGULAR_FREQUENCY]
    w2 = par[GEAR_ANGULAR_FREQUENCY]
    el1 = par[LONG_SIN_PINION] * s1 + par[LONG_COS_PINION] * c1
    el2 = par[LONG_SIN_GEAR] * s2 + par[LONG_COS_GEAR] * c2
    eld = (w1 * (par[LONG_SIN_PINION] * c1 - par[LONG_COS_PINION] * s1)
           + w2 * (par[LONG_SIN_GEAR] * c2 - par[LONG_COS_GEAR] * s2))
    return el1 + el2, eld, -(w1 * w1 * el1 + w2 * w2 * el2)


@_jitable
def _derivative(z: NDArray[np.float64], out: NDArray[np.float64], inp: tuple[float, ...],
                el: tuple[float, float, float], mode: int, par: NDArray[np.float64]) -> tuple[float, ...]:
    """State derivative into ``out``; returns (d, dd, ddd, db, ddb, dddb, F, Fd, k, kd, c, cd) at that state."""
    k, kd, c, cd, e, ed, edd, phi, ew, ewd, ewdd = inp
    d = z[P] + z[Y1] - z[Y2] - (e + el[0])
    dd = z[VP] + z[VY1] - z[VY2] - (ed + el[1])
    bl = par[BACKLASH]
    db = d + (bl + ew)
    ddb = dd + ewd
    F = force(mode, k, c, d, dd, db, ddb)
    Ff = par[FRICTION_COEFFICIENT] * phi * F
    kb = par[SUPPORT_STIFFNESS]
    cb1 = par[SUPPORT_DAMPING_PINION]
    cb2 = par[SUPPORT_DAMPING_GEAR]
    out[Y1] = z[VY1]
    out[Y2] = z[VY2]
    out[P] = z[VP]
    out[X1] = z[VX1]
    out[X2] = z[VX2]
    out[VY1] = (-cb1 * z[VY1] - kb * z[Y1] - F) * par[INVERSE_MASS_PINION]
    out[VY2] = (-cb2 * z[VY2] - kb * z[Y2] + F) * par[INVERSE_MASS_GEAR]
    out[VP] = (par[STATIC_FORCE] - F) * par[INVERSE_EQUIVALENT_MASS]
    out[VX1] = (-cb1 * z[VX1] - kb * z[X1] - Ff) * par[INVERSE_MASS_PINION]
    out[VX2] = (-cb2 * z[VX2] - kb * z[X2] + Ff) * par[INVERSE_MASS_GEAR]
    ddd = out[VP] + out[VY1] - out[VY2] - (edd + el[2])
    dddb = ddd + ewdd
    Fd = force_rate(mode, k, kd, c, cd, d, dd, ddd, db, ddb, dddb)
    return d, dd, ddd, db, ddb, dddb, F, Fd, k, kd, c, cd


@_jitable
def _values(z: NDArray[np.float64], scratch: NDArray[np.float64], s: float, mode: int, tab: NDArray[np.float64],
            i: int, q0: int, du: float, basis: tuple[float, float, float, float],
            par: NDArray[np.float64]) -> tuple[float, ...]:
    """(d, dd, ddd, db, ddb, dddb, F, Fd, k, kd, c, cd) at state ``z``, fraction ``s`` of the sub-step, law ``mode``."""
    return _derivative(z, scratch, _inputs_at(tab, i, q0, s), _long_period(par, basis, du, s), mode, par)


@_jitable
def _rk4_piece(z: NDArray[np.float64], out: NDArray[np.float64], work: NDArray[np.float64], sa: float, sb: float,
               mode: int, tab: NDArray[np.float64], i: int, q0: int, h: float, du: float,
               basis: tuple[float, float, float, float], par: NDArray[np.float64]) -> tuple[float, ...]:
    """One RK4 step with the law ``mode`` from the fraction ``sa`` to ``sb`` of the sub-step (duration ``h``)
    into ``out``; ``work`` holds 5 rows of scratch. Returns :func:`_values` at the end."""
    hp = (sb - sa) * h
    sm = 0.5 * (sa + sb)
    inp_b = _inputs_at(tab, i, q0, sb)
    inp_m = _inputs_at(tab, i, q0, sm)
    el_b = _long_period(par, basis, du, sb)
    el_m = _long_period(par, basis, du, sm)
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    zs = work[4]
    _derivative(z, k1, _inputs_at(tab, i, q0, sa), _long_period(par, basis, du, sa), mode, par)
    for m in range(N_STATE):
        zs[m] = z[m] + 0.5 * hp * k1[m]
    _derivative(zs, k2, inp_m, el_m, mode, par)
    for m in range(N_STATE):
        zs[m] = z[m] + 0.5 * hp * k2[m]
    _derivative(zs, k3, inp_m, el_m, mode, par)
    for m in range(N_STATE):
        zs[m] = z[m] + hp * k3[m]
    _derivative(zs, k4, inp_b, el_b, mode, par)
    h6 = hp / 6.0
    for m in range(N_STATE):
        out[m] = z[m] + h6 * (k1[m] + 2.0 * k2[m] + 2.0 * k3[m] + k4[m])
    return _derivative(out, zs, inp_b, el_b, mode, par)


@_jitable
def _switching(which: int, v: tuple[float, ...]) -> tuple[float, float]:
    """g_A (``which`` = drive) or g_D (back) and its time derivative at the values ``v`` of :func:`_values`."""
    d, dd, ddd, db, ddb, dddb, F, Fd, k, kd, c, cd = v
    tau = c / k
    tau_rate = (cd * k - c * kd) / (k * k)
    if which == _SWITCH_DRIVE:
        if dd >= 0.0:
            return d, dd
        return d + tau * dd, dd + tau_rate * dd + tau * ddd
    if ddb <= 0.0:
        return db, ddb
    return db + tau * ddb, ddb + tau_rate * ddb + tau * dddb


@_jitable
def _leaves(mode: int, g_drive: float, g_back: float) -> int:
    """Which switching function (if any) says that the state has left the piece ``mode``."""
    if mode == FREE:
        if g_drive > 0.0:
            return _SWITCH_DRIVE
        if g_back < 0.0:
            return _SWITCH_BACK
    elif mode == DRIVE:
        if g_drive <= 0.0:
            return _SWITCH_DRIVE
    elif mode == BACK:
        if g_back >= 0.0:
            return _SWITCH_BACK
    return _NO_SWITCH


@_jitable
def _interpolated(sigma: float, va: tuple[float, ...], vb: tuple[float, ...], H: float) -> tuple[float, float]:
    """g_A and g_D at the fraction ``sigma`` of a piece of duration ``H`` on the cubic Hermite interpolants of
    delta, delta', delta_b and delta_b' (values and derivatives at both ends); c/k varies linearly."""
    d_a, dd_a, ddd_a, db_a, ddb_a, dddb_a, _, _, k_a, _, c_a, _ = va
    d_b, dd_b, ddd_b, db_b, ddb_b, dddb_b, _, _, k_b, _, c_b, _ = vb
    s2 = sigma * sigma
    s3 = s2 * sigma
    h00 = 2.0 * s3 - 3.0 * s2 + 1.0
    h10 = s3 - 2.0 * s2 + sigma
    h01 = -2.0 * s3 + 3.0 * s2
    h11 = s3 - s2
    d = h00 * d_a + h10 * H * dd_a + h01 * d_b + h11 * H * dd_b
    dd = h00 * dd_a + h10 * H * ddd_a + h01 * dd_b + h11 * H * ddd_b
    db = h00 * db_a + h10 * H * ddb_a + h01 * db_b + h11 * H * ddb_b
    ddb = h00 * ddb_a + h10 * H * dddb_a + h01 * ddb_b + h11 * H * dddb_b
    tau = (1.0 - sigma) * c_a / k_a + sigma * c_b / k_b
    g_drive = d + tau * dd if dd < 0.0 else d
    g_back = db + tau * ddb if ddb > 0.0 else db
    return g_drive, g_back


@_jitable
def _accumulate(st: NDArray[np.float64], h: float, mode: int, za: NDArray[np.float64], va: tuple[float, ...],
                zb: NDArray[np.float64], vb: tuple[float, ...]) -> None:
    d_a, dd_a, _, _, _, _, F_a, Fd_a, _, _, _, _ = va
    d_b, dd_b, _, _, _, _, F_b, Fd_b, _, _, _, _ = vb
    accumulate_piece(st, h, mode, d_a, dd_a, F_a, Fd_a, za[Y1], za[VY1], za[X1], za[VX1], za[P], za[VP],
                     d_b, dd_b, F_b, Fd_b, zb[Y1], zb[VY1], zb[X1], zb[VX1], zb[P], zb[VP])


@_jitable
def refine_substep(z: NDArray[np.float64], z_trial: NDArray[np.float64], mode: int, tab: NDArray[np.float64],
                   i: int, q0: int, h: float, du: float, basis: tuple[float, float, float, float],
                   par: NDArray[np.float64], keep: bool, st: NDArray[np.float64], work: NDArray[np.float64]) -> int:
    """Integrate one sub-step of sample ``i`` piece by piece, switching the force law at each switching instant.

    ``z`` (N_STATE,) is the state at the sub-step start on entry and at its end on return; ``z_trial``
    the end state of the common RK4 step over the whole sub-step with the law ``mode`` of its start
    (the first trial). The sub-step is nodes ``q0 .. q0 + 2`` of ``tab`` (n, n_nodes,
    N_TABLE_FIELDS), ``h`` [s] long, spanning ``du`` of the mesh phase; ``basis`` holds sin and cos
    of the pinion and the gear shaft angle at its start. ``par`` is the sample's parameter row. With
    ``keep``, the pieces are added to the statistics ``st``. ``work`` is scratch of shape
    (WORK_ROWS, N_STATE). Returns the law at the end.
    """
    za = work[5]
    zt = work[6]
    zr = work[7]
    scratch = work[4]
    for m in range(N_STATE):
        za[m] = z[m]
        zt[m] = z_trial[m]
    sa = 0.0
    pieces = 0
    va = _values(za, scratch, sa, mode, tab, i, q0, du, basis, par)
    vb = _values(zt, scratch, 1.0, mode, tab, i, q0, du, basis, par)
    while True:
        H = (1.0 - sa) * h
        which = _NO_SWITCH
        lo = 0.0
        hi = 1.0
        if mode != LINEAR and pieces < MAX_PIECES:
            for n in range(1, N_SCAN + 1):
                sigma = n / N_SCAN
                g_drive, g_back = _interpolated(sigma, va, vb, H)
                which = _leaves(mode, g_drive, g_back)
                if which != _NO_SWITCH:
                    lo = (n - 1) / N_SCAN
                    hi = sigma
                    break
        if which == _NO_SWITCH:
            if keep:
                _accumulate(st, H, mode, za, va, zt, vb)
            for m in range(N_STATE):
                z[m] = zt[m]
            return mode
        # bracket the first switch on the interpolant, then Newton's method on the RK4 flow
        for _ in range(N_BISECT):
            mid = 0.5 * (lo + hi)
            g_drive, g_back = _interpolated(mid, va, vb, H)
            if _leaves(mode, g_drive, g_back) == which:
                hi = mid
            else:
                lo = mid
        s = sa + hi * (1.0 - sa)
        vr = _rk4_piece(za, zr, work, sa, s, mode, tab, i, q0, h, du, basis, par)
        for _ in range(NEWTON_ITERATIONS):
            g, g_rate = _switching(which, vr)
            if g_rate == 0.0:
                break
            step = -g / (g_rate * h)
            if abs(step) < NEWTON_TOLERANCE:
                # the last update applied to the state to first order, z(s + step) = z(s) + step h z'(s): it
                # leaves the instant within about 0.5 step^2 (< 1e-12 of the sub-step, 2e-17 s at the defaults)
                if sa < s + step <= 1.0:
                    _derivative(zr, scratch, _inputs_at(tab, i, q0, s), _long_period(par, basis, du, s), mode, par)
                    for m in range(N_STATE):
                        zr[m] += step * h * scratch[m]
                    s += step
                    vr = _values(zr, scratch, s, mode, tab, i, q0, du, basis, par)
                break
            s_new = s + step
            if s_new <= sa:
                s_new = 0.5 * (sa + s)
            elif s_new > 1.0:
                s_new = 1.0
            if s_new == s:
                break
            s = s_new
            vr = _rk4_piece(za, zr, work, sa, s, mode, tab, i, q0, h, du, basis, par)
        if keep:
            _accumulate(st, (s - sa) * h, mode, za, va, zr, vr)
            st[CONTACT_SWITCHES] += 1.0
        if mode == FREE:
            mode = DRIVE if which == _SWITCH_DRIVE else BACK
        else:
            mode = FREE
        for m in range(N_STATE):
            za[m] = zr[m]
        sa = s
        pieces += 1
        va = _values(za, scratch, sa, mode, tab, i, q0, du, basis, par)
        if sa >= 1.0:
            if keep:  # the new law's values at the end of the sub-step (a switch exactly there)
                _accumulate(st, 0.0, mode, za, va, za, va)
            for m in range(N_STATE):
                z[m] = za[m]
            return mode
        vb = _rk4_piece(za, zt, work, sa, 1.0, mode, tab, i, q0, h, du, basis, par)
