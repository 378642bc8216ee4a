"""The refinement of an RK4 sub-step at the switching instants of the contact-loss force law.

:func:`refine_substep` integrates a sub-step of the common step grid piece by piece: a trial RK4 step
with the law of the current piece (:mod:`._dynamics_scalar`), the first sign change of the switching
function g_A or g_D on the step's cubic Hermite interpolant (scanned, then Illinois' regula falsi), then Newton's
method on the RK4 flow itself, so that the switching instant is found to rounding; the state is
advanced to it, the law switched, and the rest of the sub-step integrated the same way. Each piece
keeps the step's end time, so the common grid (and the record) is the same for every sample.

The switching instants are: a zero crossing of delta entering contact (where the damping force
switches on with a jump c delta'), the instant where k delta + c delta' falls to 0 on leaving it (the
force is continuous there, its slope is not), and the same two on the back flank. Like the rest of the
scalar code, compiled in the kernel and run as plain Python by the numpy path.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ._dynamics_layout import (
    BACK,
    BACKLASH,
    CONTACT_SWITCHES,
    DAMPING,
    DAMPING_RATE,
    DRIVE,
    ERROR,
    ERROR_ACCELERATION,
    ERROR_RATE,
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
    PINION_ANGULAR_FREQUENCY,
    STATIC_FORCE,
    STIFFNESS,
    STIFFNESS_RATE,
    SUPPORT_DAMPING_GEAR,
    SUPPORT_DAMPING_PINION,
    SUPPORT_STIFFNESS,
    TEETH_GEAR,
    TEETH_PINION,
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
from ._dynamics_scalar import accumulate_piece, force, force_rate, jitable

__all__ = ["refine_substep", "WORK_ROWS"]

#: Points per (remaining) step at which the switching functions are evaluated on the interpolant. A
#: contact or a flight shorter than 1/8 of a step (2 us at the defaults) between two of them is not seen.
N_SCAN = 8
#: Iterations on the interpolant's bracket at most, and its tolerance (the interpolant is itself only
#: about 1e-5 of the step away from the RK4 flow, where Newton's method takes over).
INTERPOLANT_ITERATIONS = 12
INTERPOLANT_TOLERANCE = 1e-7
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



@jitable
def _inputs_at(tab: NDArray[np.float64], i: int, q0: int, s: float) -> tuple[float, ...]:
    """Tabulated inputs at the fraction ``s`` of sub-step ``q0 // 3``: the quadratic through its three nodes
    (exact at s = 0, 1/2, 1), the interpolation the table's derivatives assume."""
    l0 = 2.0 * (s - 0.5) * (s - 1.0)
    l1 = -4.0 * s * (s - 1.0)
    l2 = 2.0 * s * (s - 0.5)
    a = q0
    b = q0 + 1
    c = q0 + 2
    return (l0 * tab[i, a, STIFFNESS] + l1 * tab[i, b, STIFFNESS] + l2 * tab[i, c, STIFFNESS],
            l0 * tab[i, a, STIFFNESS_RATE] + l1 * tab[i, b, STIFFNESS_RATE] + l2 * tab[i, c, STIFFNESS_RATE],
            l0 * tab[i, a, DAMPING] + l1 * tab[i, b, DAMPING] + l2 * tab[i, c, DAMPING],
            l0 * tab[i, a, DAMPING_RATE] + l1 * tab[i, b, DAMPING_RATE] + l2 * tab[i, c, DAMPING_RATE],
            l0 * tab[i, a, ERROR] + l1 * tab[i, b, ERROR] + l2 * tab[i, c, ERROR],
            l0 * tab[i, a, ERROR_RATE] + l1 * tab[i, b, ERROR_RATE] + l2 * tab[i, c, ERROR_RATE],
            l0 * tab[i, a, ERROR_ACCELERATION]
            + l1 * tab[i, b, ERROR_ACCELERATION] + l2 * tab[i, c, ERROR_ACCELERATION],
            l0 * tab[i, a, FRICTION_SHARE] + l1 * tab[i, b, FRICTION_SHARE] + l2 * tab[i, c, FRICTION_SHARE],
            l0 * tab[i, a, WEAR_ERROR] + l1 * tab[i, b, WEAR_ERROR] + l2 * tab[i, c, WEAR_ERROR],
            l0 * tab[i, a, WEAR_ERROR_RATE]
            + l1 * tab[i, b, WEAR_ERROR_RATE] + l2 * tab[i, c, WEAR_ERROR_RATE],
            l0 * tab[i, a, WEAR_ERROR_ACCELERATION]
            + l1 * tab[i, b, WEAR_ERROR_ACCELERATION] + l2 * tab[i, c, WEAR_ERROR_ACCELERATION])


@jitable
def _rotate(s0: float, c0: float, angle: float) -> tuple[float, float]:
    """sin and cos of (a + angle) from s0 = sin a, c0 = cos a, for |angle| <= 0.04 (Taylor to rounding)."""
    a2 = angle * angle
    sd = angle * (1.0 - a2 / 6.0 * (1.0 - a2 / 20.0 * (1.0 - a2 / 42.0 * (1.0 - a2 / 72.0))))
    cd = 1.0 - a2 / 2.0 * (1.0 - a2 / 12.0 * (1.0 - a2 / 30.0 * (1.0 - a2 / 56.0)))
    return s0 * cd + c0 * sd, c0 * cd - s0 * sd


@jitable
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


# The state, its stage derivatives and the pieces' end states are rows of one work array (WORK_ROWS,
# N_STATE): rows of it, not views of it, are passed around, because a view is a new array for numba, with
# a reference count to raise and lower on every call (that made a sub-step's refinement 5 times slower).
_K1 = 0
_K2 = 1
_K3 = 2
_K4 = 3
_STAGE = 4  # the RK4 stage state, and scratch for one derivative
_START = 5  # the state at the start of the current piece
_TRIAL = 6  # the trial end state of the current piece (end of the sub-step)
_ROOT = 7  # the state at the switch being located


@jitable
def _derivative(w: NDArray[np.float64], z: int, out: int, inp: tuple[float, ...], el: tuple[float, float, float],
                mode: int, par: NDArray[np.float64]) -> tuple[float, ...]:
    """State derivative of row ``z`` of ``w`` into row ``out``; returns (d, dd, ddd, db, ddb, dddb, F, Fd, k, kd,
    c, cd) at that state."""
    k, kd, c, cd, e, ed, edd, phi, ew, ewd, ewdd = inp
    d = w[z, P] + w[z, Y1] - w[z, Y2] - (e + el[0])
    dd = w[z, VP] + w[z, VY1] - w[z, VY2] - (ed + el[1])
    bl = par[BACKLASH]
    db = d + (bl + ew)
    ddb = dd + ewd
    F = force(mode, k, c, d, dd, db, ddb)
    Ff = par[FRICTION_COEFFICIENT] * phi * F
    kb = par[SUPPORT_STIFFNESS]
    cb1 = par[SUPPORT_DAMPING_PINION]
    cb2 = par[SUPPORT_DAMPING_GEAR]
    ay1 = (-cb1 * w[z, VY1] - kb * w[z, Y1] - F) * par[INVERSE_MASS_PINION]
    ay2 = (-cb2 * w[z, VY2] - kb * w[z, Y2] + F) * par[INVERSE_MASS_GEAR]
    ap = (par[STATIC_FORCE] - F) * par[INVERSE_EQUIVALENT_MASS]
    ax1 = (-cb1 * w[z, VX1] - kb * w[z, X1] - Ff) * par[INVERSE_MASS_PINION]
    ax2 = (-cb2 * w[z, VX2] - kb * w[z, X2] + Ff) * par[INVERSE_MASS_GEAR]
    w[out, Y1] = w[z, VY1]
    w[out, Y2] = w[z, VY2]
    w[out, P] = w[z, VP]
    w[out, X1] = w[z, VX1]
    w[out, X2] = w[z, VX2]
    w[out, VY1] = ay1
    w[out, VY2] = ay2
    w[out, VP] = ap
    w[out, VX1] = ax1
    w[out, VX2] = ax2
    ddd = ap + ay1 - ay2 - (edd + el[2])
    dddb = ddd + ewdd
    Fd = force_rate(mode, k, kd, c, cd, d, dd, ddd, db, ddb, dddb)
    return d, dd, ddd, db, ddb, dddb, F, Fd, k, kd, c, cd


@jitable
def _values(w: NDArray[np.float64], z: int, s: float, mode: int, tab: NDArray[np.float64], i: int, q0: int, du: float,
            basis: tuple[float, float, float, float], par: NDArray[np.float64]) -> tuple[float, ...]:
    """(d, dd, ddd, db, ddb, dddb, F, Fd, k, kd, c, cd) at state row ``z``, fraction ``s`` of the sub-step, law
    ``mode``."""
    return _derivative(w, z, _STAGE, _inputs_at(tab, i, q0, s), _long_period(par, basis, du, s), mode, par)


@jitable
def _start_values(w: NDArray[np.float64], z: int, s: float, mode: int, tab: NDArray[np.float64], i: int, q0: int,
                  du: float, basis: tuple[float, float, float, float], par: NDArray[np.float64]) -> tuple[float, ...]:
    """:func:`_values` at the start of a piece, its derivative kept in row _K1: the first RK4 stage of every
    :func:`_rk4_piece` from that state (the root's trials and the rest of the sub-step), computed once."""
    return _derivative(w, z, _K1, _inputs_at(tab, i, q0, s), _long_period(par, basis, du, s), mode, par)


@jitable
def _rk4_piece(w: NDArray[np.float64], z: int, out: int, sa: float, sb: float, mode: int, tab: NDArray[np.float64],
               i: int, q0: int, h: float, du: float, basis: tuple[float, float, float, float],
               par: NDArray[np.float64]) -> tuple[float, ...]:
    """One RK4 step with the law ``mode`` from the fraction ``sa`` to ``sb`` of the sub-step (duration ``h``), from
    state row ``z`` of ``w`` into row ``out``, its first stage the derivative in row _K1 (:func:`_start_values` of
    row ``z`` at ``sa``). Returns :func:`_values` at the end, whose derivative is left in row _STAGE."""
    hp = (sb - sa) * h
    sm = 0.5 * (sa + sb)
    inp_b = _inputs_at(tab, i, q0, sb)
    inp_m = _inputs_at(tab, i, q0, sm)
    el_b = _long_period(par, basis, du, sb)
    el_m = _long_period(par, basis, du, sm)
    for m in range(N_STATE):
        w[_STAGE, m] = w[z, m] + 0.5 * hp * w[_K1, m]
    _derivative(w, _STAGE, _K2, inp_m, el_m, mode, par)
    for m in range(N_STATE):
        w[_STAGE, m] = w[z, m] + 0.5 * hp * w[_K2, m]
    _derivative(w, _STAGE, _K3, inp_m, el_m, mode, par)
    for m in range(N_STATE):
        w[_STAGE, m] = w[z, m] + hp * w[_K3, m]
    _derivative(w, _STAGE, _K4, inp_b, el_b, mode, par)
    h6 = hp / 6.0
    for m in range(N_STATE):
        w[out, m] = w[z, m] + h6 * (w[_K1, m] + 2.0 * w[_K2, m] + 2.0 * w[_K3, m] + w[_K4, m])
    return _derivative(w, out, _STAGE, inp_b, el_b, mode, par)


@jitable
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


@jitable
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


@jitable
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


@jitable
def _interpolant_root(which: int, lo: float, hi: float, va: tuple[float, ...], vb: tuple[float, ...],
                      H: float) -> float:
    """The zero of g_A (``which`` = drive) or g_D on the interpolant in [lo, hi], where it changes sign
    (Illinois' modification of the regula falsi, to INTERPOLANT_TOLERANCE); ``lo`` if it has no sign change
    there (the state left the piece at its very start, by rounding)."""
    g_lo = _interpolated(lo, va, vb, H)[0 if which == _SWITCH_DRIVE else 1]
    g_hi = _interpolated(hi, va, vb, H)[0 if which == _SWITCH_DRIVE else 1]
    if (g_lo > 0.0) == (g_hi > 0.0):
        return lo
    side = 0
    for _ in range(INTERPOLANT_ITERATIONS):
        x = hi - g_hi * (hi - lo) / (g_hi - g_lo) if g_hi != g_lo else 0.5 * (lo + hi)
        g = _interpolated(x, va, vb, H)[0 if which == _SWITCH_DRIVE else 1]
        if (g > 0.0) == (g_hi > 0.0):
            hi, g_hi = x, g
            if side == 1:
                g_lo *= 0.5
            side = 1
        else:
            lo, g_lo = x, g
            if side == -1:
                g_hi *= 0.5
            side = -1
        if hi - lo < INTERPOLANT_TOLERANCE or g == 0.0:
            break
    return hi if abs(g_hi) < abs(g_lo) else lo


@jitable
def _accumulate(st: NDArray[np.float64], h: float, mode: int, w: NDArray[np.float64], za: int, va: tuple[float, ...],
                zb: int, vb: tuple[float, ...]) -> None:
    d_a, dd_a, _, _, _, _, F_a, Fd_a, _, _, _, _ = va
    d_b, dd_b, _, _, _, _, F_b, Fd_b, _, _, _, _ = vb
    accumulate_piece(st, h, mode, d_a, dd_a, F_a, Fd_a, w[za, Y1], w[za, VY1], w[za, X1], w[za, VX1], w[za, P],
                     w[za, VP], d_b, dd_b, F_b, Fd_b, w[zb, Y1], w[zb, VY1], w[zb, X1], w[zb, VX1], w[zb, P],
                     w[zb, VP])


@jitable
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
    w = work
    for m in range(N_STATE):
        w[_START, m] = z[m]
        w[_TRIAL, m] = z_trial[m]
    sa = 0.0
    pieces = 0
    va = _start_values(w, _START, sa, mode, tab, i, q0, du, basis, par)
    vb = _values(w, _TRIAL, 1.0, mode, tab, i, q0, du, basis, par)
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
                _accumulate(st, H, mode, w, _START, va, _TRIAL, vb)
            for m in range(N_STATE):
                z[m] = w[_TRIAL, m]
            return mode
        # the first switch on the interpolant (Illinois' regula falsi in the scan's bracket), then Newton's
        # method on the RK4 flow
        s = sa + _interpolant_root(which, lo, hi, va, vb, H) * (1.0 - sa)
        vr = _rk4_piece(w, _START, _ROOT, sa, s, mode, tab, i, q0, h, du, basis, par)
        for _ in range(NEWTON_ITERATIONS):
            g, g_rate = _switching(which, vr)
            if g_rate == 0.0:
                break
            step = -g / (g_rate * h)
            if abs(step) < NEWTON_TOLERANCE:
                # the last update applied to the state to first order, z(s + step) = z(s) + step h z'(s): it
                # leaves the instant within about 0.5 step^2 (< 1e-12 of the sub-step, 2e-17 s at the defaults)
                if sa < s + step <= 1.0:
                    for m in range(N_STATE):  # row _STAGE: the derivative at the root, from the last piece
                        w[_ROOT, m] += step * h * w[_STAGE, m]
                    s += step
                    vr = _values(w, _ROOT, s, mode, tab, i, q0, du, basis, par)
                break
            s_new = s + step
            if s_new <= sa:
                s_new = 0.5 * (sa + s)
            elif s_new > 1.0:
                s_new = 1.0
            if s_new == s:
                break
            s = s_new
            vr = _rk4_piece(w, _START, _ROOT, sa, s, mode, tab, i, q0, h, du, basis, par)
        if keep:
            _accumulate(st, (s - sa) * h, mode, w, _START, va, _ROOT, vr)
            st[CONTACT_SWITCHES] += 1.0
        if mode == FREE:
            mode = DRIVE if which == _SWITCH_DRIVE else BACK
        else:
            mode = FREE
        for m in range(N_STATE):
            w[_START, m] = w[_ROOT, m]
        sa = s
        pieces += 1
        va = _start_values(w, _START, sa, mode, tab, i, q0, du, basis, par)
        if sa >= 1.0:
            if keep:  # the new law's values at the end of the sub-step (a switch exactly there)
                _accumulate(st, 0.0, mode, w, _START, va, _START, va)
            for m in range(N_STATE):
                z[m] = w[_START, m]
            return mode
        vb = _rk4_piece(w, _START, _TRIAL, sa, 1.0, mode, tab, i, q0, h, du, basis, par)
