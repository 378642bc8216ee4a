"""Scalar building blocks of the RK4 integrator: the piecewise mesh force and the statistics of one piece of
a step.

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
and their zeros are the switching instants (:mod:`._dynamics_events` finds them).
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
    DEFLECTION_CUBE_INTEGRAL,
    DEFLECTION_FOURTH_INTEGRAL,
    DEFLECTION_INTEGRAL,
    DEFLECTION_MAX,
    DEFLECTION_MIN,
    DEFLECTION_SQUARE_INTEGRAL,
    DRIVE,
    FORCE_INTEGRAL,
    FORCE_MAX,
    FORCE_MIN,
    FORCE_SQUARE_INTEGRAL,
    FREE,
    LINEAR,
    NEGATIVE_TIME,
    PINION_ABS_MAX,
    PINION_SQUARE_INTEGRAL,
    PINION_X_SQUARE_INTEGRAL,
    TRANSMISSION_ERROR_MAX,
    TRANSMISSION_ERROR_MIN,
)

_F = TypeVar("_F", bound=Callable[..., Any])
try:
    from numba.extending import register_jitable as _register_jitable

    # error_model 'numpy': a division by zero gives inf/nan instead of raising, which keeps the loops free of
    # exception branches (every division here is guarded or has a non-zero denominator by construction).
    def jitable(func: _F) -> _F:
        """Compiled as a function of its own, which LLVM inlines into its caller where it is small (the helpers of
        the common step): the same results as numba's IR inlining, bit for bit and as fast (measured), with some 10 s
        less compile of the kernel."""
        return _register_jitable(error_model="numpy")(func)

    def inline_jitable(func: _F) -> _F:
        """Compiled into the calling kernel by numba (IR inlining), which costs compile time at every call site: only
        where it measured faster than :func:`jitable`."""
        return _register_jitable(inline="always", error_model="numpy")(func)
except ImportError:  # pragma: no cover - numba is a dependency; the numpy path runs without it

    def jitable(func: _F) -> _F:
        return func

    def inline_jitable(func: _F) -> _F:
        return func


__all__ = [
    "hermite_extrema",
    "negative_fraction",
    "force",
    "force_rate",
    "mode_of",
    "accumulate_piece",
    "jitable",
    "inline_jitable",
]

@jitable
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


@jitable
def _cubic(a: float, b: float, c: float, d: float, s: float) -> float:
    return ((a * s + b) * s + c) * s + d


@jitable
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


@jitable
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


@jitable
def force(mode: float, k: float, c: float, d: float, dd: float, db: float, ddb: float) -> float:
    """Mesh force [N] of the piece ``mode`` at deflection ``d``, rate ``dd`` (back flank: ``db``, ``ddb``)."""
    if mode == DRIVE or mode == LINEAR:
        return k * d + c * dd
    if mode == BACK:
        return k * db + c * ddb
    return 0.0


@jitable
def force_rate(mode: float, k: float, kd: float, c: float, cd: float, d: float, dd: float, ddd: float, db: float,
               ddb: float, dddb: float) -> float:
    """Time derivative of :func:`force` on the piece ``mode`` [N/s] (k and c vary in time too)."""
    if mode == DRIVE or mode == LINEAR:
        return kd * d + (k + cd) * dd + c * ddd
    if mode == BACK:
        return kd * db + (k + cd) * ddb + c * dddb
    return 0.0


@jitable
def mode_of(d: float, dd: float, db: float, ddb: float, k: float, c: float) -> int:
    """The piece of the contact-loss force law that the state is in (DRIVE, BACK or FREE)."""
    if d > 0.0 and k * d + c * dd > 0.0:
        return DRIVE
    if db < 0.0 and k * db + c * ddb < 0.0:
        return BACK
    return FREE


@jitable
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
