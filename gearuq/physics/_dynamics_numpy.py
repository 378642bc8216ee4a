"""Plain numpy path of the RK4 integrator: the kernel of :mod:`._dynamics_kernel`, vectorised over samples.

The same steps, the same arithmetic in the same order and the same statistics as the compiled
kernel (a test compares the two to rounding); the common step of every sample is one numpy
expression per stage. The few (sample, sub-step) pairs that leave their piece of the contact-loss
force law, and the few steps whose deflection crosses zero, go to the shared scalar functions of
:mod:`._dynamics_scalar` and :mod:`._dynamics_events`, run here as plain Python.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ._dynamics_events import WORK_ROWS, refine_substep
from ._dynamics_layout import (
    BACK,
    BACK_CONTACT_TIME,
    BACKLASH,
    CONTACT_SWITCHES,
    DAMPING,
    DAMPING_RATE,
    DEFLECTION_ABS_MAX,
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
    N_STATS,
    N_STEADY,
    NEGATIVE_TIME,
    PINION_ABS_MAX,
    PINION_ANGULAR_FREQUENCY,
    PINION_SQUARE_INTEGRAL,
    PINION_X_SQUARE_INTEGRAL,
    RECORD_DEFLECTION,
    RECORD_MESH_FORCE,
    RECORD_PINION_DISPLACEMENT,
    STATIC_FORCE,
    STATS_MAXIMA,
    STATS_MINIMA,
    STEADY_DEFLECTION_END,
    STEADY_DEFLECTION_RATE_END,
    STEADY_DEFLECTION_RATE_START,
    STEADY_DEFLECTION_START,
    STEADY_GEAR_IMAGINARY,
    STEADY_GEAR_REAL,
    STEADY_ORBIT,
    STEADY_PINION_IMAGINARY,
    STEADY_PINION_REAL,
    STIFFNESS,
    STIFFNESS_RATE,
    SUPPORT_DAMPING_GEAR,
    SUPPORT_DAMPING_PINION,
    SUPPORT_STIFFNESS,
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
from ._dynamics_scalar import negative_fraction

__all__ = ["simulate_numpy", "hermite_extrema"]

Array = NDArray[np.float64]


def hermite_extrema(d0: Array, v0: Array, d1: Array, v1: Array, h: float) -> tuple[Array, Array]:
    """Vectorised min and max over [0, h] of the cubic Hermite interpolant (mirror of the scalar one)."""
    lo, hi = np.minimum(d0, d1), np.maximum(d0, d1)
    m0, m1 = v0 * h, v1 * h
    a = 2.0 * d0 + m0 - 2.0 * d1 + m1
    b = -3.0 * d0 - 2.0 * m0 + 3.0 * d1 - m1
    c = m0
    A, B = 3.0 * a, 2.0 * b
    disc = np.maximum(B * B - 4.0 * A * c, 0.0)
    sq = np.sqrt(disc)
    qq = -0.5 * (B + np.where(B >= 0.0, sq, -sq))
    with np.errstate(divide="ignore", invalid="ignore"):
        s1 = np.where(np.abs(A) < 1e-300, -c / B, qq / A)
        s2 = np.where(qq != 0.0, c / qq, -1.0)
    s = np.where((s1 > 0.0) & (s1 < 1.0), s1, s2)
    inside = (v0 * v1 < 0.0) & (s > 0.0) & (s < 1.0)
    val = ((a * s + b) * s + c) * s + d0
    return np.where(inside, np.minimum(lo, val), lo), np.where(inside, np.maximum(hi, val), hi)


def _force(mode: NDArray[np.int64], k: Array, c: Array, d: Array, dd: Array, db: Array, ddb: Array) -> Array:
    drive = (mode == DRIVE) | (mode == LINEAR)
    return np.where(drive, k * d + c * dd, np.where(mode == BACK, k * db + c * ddb, 0.0))


def _force_rate(mode: NDArray[np.int64], k: Array, kd: Array, c: Array, cd: Array, d: Array, dd: Array, ddd: Array,
                db: Array, ddb: Array, dddb: Array) -> Array:
    drive = (mode == DRIVE) | (mode == LINEAR)
    return np.where(drive, kd * d + (k + cd) * dd + c * ddd,
                    np.where(mode == BACK, kd * db + (k + cd) * ddb + c * dddb, 0.0))


def _mode_of(d: Array, dd: Array, db: Array, ddb: Array, k: Array, c: Array) -> NDArray[np.int64]:
    drive = (d > 0.0) & (k * d + c * dd > 0.0)
    back = (db < 0.0) & (k * db + c * ddb < 0.0)
    return np.where(drive, DRIVE, np.where(back, BACK, FREE))


def _update_max(st: Array, index: int, value: Array, ok: NDArray[np.bool_]) -> None:
    st[index] = np.where(ok & (value > st[index]), value, st[index])


def _update_min(st: Array, index: int, value: Array, ok: NDArray[np.bool_]) -> None:
    st[index] = np.where(ok & (value < st[index]), value, st[index])


def _accumulate(st: Array, h: float, mode: NDArray[np.int64], ok: NDArray[np.bool_], a: tuple[Array, ...],
                b: tuple[Array, ...]) -> None:
    """Vectorised mirror of :func:`._dynamics_scalar.accumulate_piece` for the samples where ``ok``."""
    d_a, dd_a, F_a, Fd_a, y1_a, vy1_a, x1_a, vx1_a, p_a, vp_a = a
    d_b, dd_b, F_b, Fd_b, y1_b, vy1_b, x1_b, vx1_b, p_b, vp_b = b

    def add(index: int, increment: Array) -> None:
        st[index] += np.where(ok, increment, 0.0)

    lo, hi = hermite_extrema(d_a, dd_a, d_b, dd_b, h)
    _update_max(st, DEFLECTION_MAX, hi, ok)
    _update_min(st, DEFLECTION_MIN, lo, ok)
    hh = h * h / 12.0
    add(DEFLECTION_INTEGRAL, 0.5 * h * (d_a + d_b) + hh * (dd_a - dd_b))
    sq_a, sq_b = d_a * d_a, d_b * d_b
    add(DEFLECTION_SQUARE_INTEGRAL, 0.5 * h * (sq_a + sq_b) + hh * 2.0 * (d_a * dd_a - d_b * dd_b))
    add(DEFLECTION_CUBE_INTEGRAL, 0.5 * h * (sq_a * d_a + sq_b * d_b) + hh * 3.0 * (sq_a * dd_a - sq_b * dd_b))
    add(DEFLECTION_FOURTH_INTEGRAL,
        0.5 * h * (sq_a * sq_a + sq_b * sq_b) + hh * 4.0 * (sq_a * d_a * dd_a - sq_b * d_b * dd_b))
    back = mode == BACK
    share = np.where(lo >= 0.0, 0.0, np.where(hi < 0.0, 1.0, np.nan))
    for i in np.nonzero(np.isnan(share) & ok & ~back)[0]:  # a zero crossing in this step: roots of the cubic
        share[i] = negative_fraction(d_a[i], dd_a[i] * h, d_b[i], dd_b[i] * h, lo[i], hi[i])
    add(NEGATIVE_TIME, np.where(back, h, h * np.nan_to_num(share)))
    add(BACK_CONTACT_TIME, np.where(back, h, 0.0))
    free = mode == FREE
    lo, hi = hermite_extrema(F_a, Fd_a, F_b, Fd_b, h)
    lo = np.where(free, 0.0, np.where((mode == DRIVE) & (lo < 0.0), 0.0, lo))
    hi = np.where(free, 0.0, np.where(back & (hi > 0.0), 0.0, hi))
    add(FORCE_INTEGRAL, np.where(free, 0.0, 0.5 * h * (F_a + F_b) + hh * (Fd_a - Fd_b)))
    add(FORCE_SQUARE_INTEGRAL, np.where(free, 0.0, 0.5 * h * (F_a * F_a + F_b * F_b)
                                        + hh * 2.0 * (F_a * Fd_a - F_b * Fd_b)))
    _update_max(st, FORCE_MAX, hi, ok)
    _update_min(st, FORCE_MIN, lo, ok)
    lo, hi = hermite_extrema(y1_a, vy1_a, y1_b, vy1_b, h)
    _update_max(st, PINION_ABS_MAX, np.where(hi > -lo, hi, -lo), ok)
    add(PINION_SQUARE_INTEGRAL, 0.5 * h * (y1_a * y1_a + y1_b * y1_b) + hh * 2.0 * (y1_a * vy1_a - y1_b * vy1_b))
    add(PINION_X_SQUARE_INTEGRAL, 0.5 * h * (x1_a * x1_a + x1_b * x1_b) + hh * 2.0 * (x1_a * vx1_a - x1_b * vx1_b))
    lo, hi = hermite_extrema(p_a, vp_a, p_b, vp_b, h)
    _update_max(st, TRANSMISSION_ERROR_MAX, hi, ok)
    _update_min(st, TRANSMISSION_ERROR_MIN, lo, ok)


def simulate_numpy(tab: Array, sin1: Array, cos1: Array, sin2: Array, cos2: Array, h_sub: Array, phase_span: Array,
                   record: NDArray[np.int64], jump: NDArray[np.bool_], par: Array, z0: Array, first: int,
                   n_tr: int, n_rec: int, M: int, contact_loss: bool, keep_series: bool, lateral: bool,
                   force_stats: bool, motion_stats: bool, out_rows: NDArray[np.int64], uniform: Array, stats: Array,
                   z_end: Array, node_states: Array, steady: Array, steady_rows: NDArray[np.int64]) -> None:
    """Integrate every sample from mesh period ``first`` (z0 the state at its start) to ``n_tr + n_rec``; fill
    rows ``out_rows`` (n,) of ``uniform`` (3 or 1, n_out, n_rec M), ``stats`` (n, N_STATS) and the end state
    ``z_end`` (n, N_STATE) in place (the record goes straight to the caller's rows: a copy of it costs as much as a
    quarter of the record's integration).

    ``lateral``, ``force_stats`` and ``motion_stats`` are accepted for the kernel's signature: this reference path
    always integrates the DOFs off the line of action and accumulates every statistic (they feed nothing back, so
    every other output is the same either way).

    ``tab`` (n, 3 n_sub, N_TABLE_FIELDS): the tables at the (start, mid, end) node of each sub-step;
    ``sin1``.. ``cos2`` (z, 3 n_sub): the long-period basis for each mesh period of a revolution;
    ``h_sub``, ``phase_span``, ``record``, ``jump`` (n_sub,): duration [s], span of the mesh phase,
    index of the uniform node at the start (or -1) and whether the tables jump at the start of each
    sub-step; ``par`` (n, N_PARAMETERS); ``z0`` (n, N_STATE) the initial state.

    ``node_states`` (n, n_sub, N_STATE), when it has rows: filled with the state at the start of each sub-step of
    mesh period ``first``. ``steady`` (n, n_sub, len(steady_rows) x N_STEADY), when its last axis is not empty: the
    steady orbit of each sample on the linear mesh (:data:`._dynamics_layout.STEADY`, row-major) of the state rows
    ``steady_rows``, from which every sub-step's end state is synthesised instead of integrated (RK4 stages 2 to 4
    skipped; the linear law only; the other rows keep their start values). With no ``steady_rows``, ``steady`` (n,
    n_sub, N_STEADY_DEFLECTION x N_STEADY) holds the deflection and its rate at both ends of each sub-step instead,
    and the state is not advanced (a record of the deflection alone).
    """
    n = tab.shape[0]
    z = np.ascontiguousarray(z0.T)  # (N_STATE, n)
    st = np.zeros((N_STATS, n))
    st[list(STATS_MAXIMA)] = -np.inf
    st[list(STATS_MINIMA)] = np.inf
    mode = np.full(n, DRIVE if contact_loss else LINEAR, dtype=np.int64)
    work = np.empty((WORK_ROWS, N_STATE))
    pr = par.T
    kb, cb1, cb2, Fs = pr[SUPPORT_STIFFNESS], pr[SUPPORT_DAMPING_PINION], pr[SUPPORT_DAMPING_GEAR], pr[STATIC_FORCE]
    mu, bl = pr[FRICTION_COEFFICIENT], pr[BACKLASH]
    a1, b1, a2, b2 = pr[LONG_SIN_PINION], pr[LONG_COS_PINION], pr[LONG_SIN_GEAR], pr[LONG_COS_GEAR]
    im1, im2, ime = pr[INVERSE_MASS_PINION], pr[INVERSE_MASS_GEAR], pr[INVERSE_EQUIVALENT_MASS]
    w1, w2 = pr[PINION_ANGULAR_FREQUENCY], pr[GEAR_ANGULAR_FREQUENCY]

    def long_period(q: int, r1: int, r2: int) -> tuple[Array, Array, Array]:
        el1 = a1 * sin1[r1, q] + b1 * cos1[r1, q]
        el2 = a2 * sin2[r2, q] + b2 * cos2[r2, q]
        eld = w1 * (a1 * cos1[r1, q] - b1 * sin1[r1, q]) + w2 * (a2 * cos2[r2, q] - b2 * sin2[r2, q])
        return el1 + el2, eld, -(w1 * w1 * el1 + w2 * w2 * el2)

    def deflections(zs: Array, row: Array, el: Array, eld: Array) -> tuple[Array, Array, Array, Array]:
        d = zs[P] + zs[Y1] - zs[Y2] - (row[:, ERROR] + el)
        dd = zs[VP] + zs[VY1] - zs[VY2] - (row[:, ERROR_RATE] + eld)
        if not contact_loss:
            return d, dd, d, dd
        return d, dd, d + (bl + row[:, WEAR_ERROR]), dd + row[:, WEAR_ERROR_RATE]

    def derivative(zs: Array, row: Array, F: Array) -> Array:
        Ff = mu * row[:, FRICTION_SHARE] * F
        out = np.empty_like(zs)
        out[Y1], out[Y2], out[P], out[X1], out[X2] = zs[VY1], zs[VY2], zs[VP], zs[VX1], zs[VX2]
        out[VY1] = (-cb1 * zs[VY1] - kb * zs[Y1] - F) * im1
        out[VY2] = (-cb2 * zs[VY2] - kb * zs[Y2] + F) * im2
        out[VP] = (Fs - F) * ime
        out[VX1] = (-cb1 * zs[VX1] - kb * zs[X1] - Ff) * im1
        out[VX2] = (-cb2 * zs[VX2] - kb * zs[X2] + Ff) * im2
        return out

    def force_rate(row: Array, dz: Array, F: Array, el_acc: Array, d: Array, dd: Array, db: Array,
                   ddb: Array) -> Array:
        ddd = dz[VP] + dz[VY1] - dz[VY2] - (row[:, ERROR_ACCELERATION] + el_acc)
        return _force_rate(mode, row[:, STIFFNESS], row[:, STIFFNESS_RATE], row[:, DAMPING], row[:, DAMPING_RATE],
                           d, dd, ddd, db, ddb, ddd + row[:, WEAR_ERROR_ACCELERATION])

    synthesize = steady.shape[-1] > 0
    deflection_table = synthesize and steady_rows.size == 0
    orbit = steady.reshape(steady.shape[0], steady.shape[1], steady.shape[2] // N_STEADY, N_STEADY)

    def steady_value(period: int, node: int, row: int) -> Array:
        """Row ``row`` of the table's rows at ``node`` of mesh period ``period``, (n,)."""
        turn1 = 2.0 * np.pi * (period % sin1.shape[0]) / sin1.shape[0]
        turn2 = 2.0 * np.pi * (period % sin2.shape[0]) / sin2.shape[0]
        o = orbit[:, node, row].T  # (N_STEADY, n)
        return (o[STEADY_ORBIT] + np.cos(turn1) * o[STEADY_PINION_REAL] - np.sin(turn1) * o[STEADY_PINION_IMAGINARY]
                + np.cos(turn2) * o[STEADY_GEAR_REAL] - np.sin(turn2) * o[STEADY_GEAR_IMAGINARY])

    def steady_state(period: int, node: int) -> Array:
        """The state (N_STATE, n) at ``node`` of mesh period ``period`` on the steady orbit."""
        out = z.copy()
        for k, m in enumerate(steady_rows):
            out[m] = steady_value(period, node, k)
        return out

    for period in range(first, n_tr + n_rec):
        r1, r2 = period % sin1.shape[0], period % sin2.shape[0]
        keep = period >= n_tr
        for j, h in enumerate(h_sub):
            q0 = 3 * j
            if node_states.shape[0] and period == first:
                node_states[:, j] = z.T
            leaves = np.zeros(n, dtype=bool)
            row = tab[:, q0]
            el, eld, eldd = long_period(q0, r1, r2)
            d_a, dd_a, db_a, ddb_a = deflections(z, row, el, eld)
            if deflection_table:
                d_a = steady_value(period, j, STEADY_DEFLECTION_START)
                dd_a = steady_value(period, j, STEADY_DEFLECTION_RATE_START)
            if contact_loss and jump[j]:  # the tables jump here (tooth pairs in contact change): which piece now?
                new = _mode_of(d_a, dd_a, db_a, ddb_a, row[:, STIFFNESS], row[:, DAMPING])
                if keep:
                    st[CONTACT_SWITCHES] += new != mode
                mode = new
            F_a = _force(mode, row[:, STIFFNESS], row[:, DAMPING], d_a, dd_a, db_a, ddb_a)
            f1 = derivative(z, row, F_a)
            if keep and record[j] >= 0:
                col = (period - n_tr) * M + record[j]
                uniform[RECORD_DEFLECTION, out_rows, col] = d_a
                if keep_series:
                    uniform[RECORD_MESH_FORCE, out_rows, col] = F_a
                    uniform[RECORD_PINION_DISPLACEMENT, out_rows, col] = z[Y1]
            if synthesize:  # the end node's long-period values, as the stages leave them
                el, eld, eldd = long_period(q0 + 2, r1, r2)
                z_new = steady_state(period, j + 1) if j + 1 < h_sub.size else steady_state(period + 1, 0)
            else:
                stages = []
                zs, ks = z, f1
                for stage, (node, f) in enumerate(((1, 0.5 * h), (1, 0.5 * h), (2, h))):
                    q = q0 + node
                    row = tab[:, q]
                    if stage != 1:  # stages 2 and 3 share the mid node
                        el, eld, eldd = long_period(q, r1, r2)
                    zs = z + f * ks
                    d, dd, db, ddb = deflections(zs, row, el, eld)
                    ks = derivative(zs, row, _force(mode, row[:, STIFFNESS], row[:, DAMPING], d, dd, db, ddb))
                    stages.append(ks)
                f2, f3, f4 = stages
                z_new = z + (h / 6.0) * (f1 + 2.0 * f2 + 2.0 * f3 + f4)
            if not (contact_loss or keep):
                z = z_new
                continue
            row = tab[:, q0 + 2]  # the end node (one-sided before a jump); el, eld, eldd evaluated there
            d_b, dd_b, db_b, ddb_b = deflections(z_new, row, el, eld)
            if deflection_table:
                d_b = steady_value(period, j, STEADY_DEFLECTION_END)
                dd_b = steady_value(period, j, STEADY_DEFLECTION_RATE_END)
            if contact_loss:
                leaves |= _mode_of(d_b, dd_b, db_b, ddb_b, row[:, STIFFNESS], row[:, DAMPING]) != mode
                # in between, on the cubic interpolant: a flight or a contact shorter than the step
                free = mode == FREE
                lo, hi = hermite_extrema(d_a, dd_a, d_b, dd_b, h)
                leaves |= (mode == DRIVE) & (lo < 0.0)
                leaves |= free & (hi > 0.0) & (d_a <= 0.0) & (d_b <= 0.0)
                lo, _ = hermite_extrema(db_a, ddb_a, db_b, ddb_b, h)
                leaves |= free & (lo < 0.0) & (db_a >= 0.0) & (db_b >= 0.0)
                for i in np.nonzero(leaves)[0]:
                    zi = np.ascontiguousarray(z[:, i])
                    basis = (sin1[r1, q0], cos1[r1, q0], sin2[r2, q0], cos2[r2, q0])
                    mode[i] = refine_substep(zi, np.ascontiguousarray(z_new[:, i]), int(mode[i]), tab, int(i), q0,
                                             float(h), float(phase_span[j]), basis, par[i], keep, st[:, i], work)
                    z_new[:, i] = zi
            if keep:
                ok = ~leaves
                F_b = _force(mode, row[:, STIFFNESS], row[:, DAMPING], d_b, dd_b, db_b, ddb_b)
                Fd_b = force_rate(row, derivative(z_new, row, F_b), F_b, eldd, d_b, dd_b, db_b, ddb_b)
                row_a = tab[:, q0]
                el_a, _, eldd_a = long_period(q0, r1, r2)
                Fd_a = force_rate(row_a, f1, F_a, eldd_a, d_a, dd_a, db_a, ddb_a)
                _accumulate(st, float(h), mode, ok, (d_a, dd_a, F_a, Fd_a, z[Y1], z[VY1], z[X1], z[VX1], z[P], z[VP]),
                            (d_b, dd_b, F_b, Fd_b, z_new[Y1], z_new[VY1], z_new[X1], z_new[VX1], z_new[P],
                             z_new[VP]))
            z = z_new
    st[DEFLECTION_ABS_MAX] = np.maximum(st[DEFLECTION_MAX], -st[DEFLECTION_MIN])
    stats[:] = st.T
    z_end[:] = z.T
