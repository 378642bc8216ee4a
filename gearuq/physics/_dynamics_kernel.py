"""numba-compiled RK4 kernel of :mod:`gearuq.physics.dynamics` (one sample at a time, state in registers).

:func:`gearuq.physics._dynamics_numpy.simulate_numpy` is the plain numpy mirror of this kernel; a
test compares the two. Every array is addressed by the named indices of :mod:`._dynamics_layout`;
the statistics of a piece and the refinement of a sub-step at the switching instants of the
contact-loss force law are the shared scalar functions of :mod:`._dynamics_scalar` and
:mod:`._dynamics_events`, compiled here.

The common step of a sub-step is integrated in registers with the force law of the current piece.
With contact loss it is checked at its end and on the cubic interpolant of the deflection between
its ends (a contact or a flight shorter than the step); only a sub-step that leaves its piece is
handed to :func:`refine_substep`, which redoes it piece by piece. The step grid is the same for
every sample. (Checking the RK4 stages too found no switch more on 200 main-study samples and made
the kernel 2 times slower.)
"""

from __future__ import annotations

import os

import numba
import numpy as np
from numpy.typing import NDArray

from . import _dynamics_events, _dynamics_layout, _dynamics_scalar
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
from ._dynamics_scalar import force, force_rate, hermite_extrema, mode_of, negative_fraction


def _invalidate_stale_cache() -> None:
    """numba's on-disk cache of the kernel is keyed on this file's modification time only, but the compiled
    kernel also contains the functions of the modules it calls: if one of them is newer, make this file as
    new (where it can be written), so that numba compiles the kernel again instead of loading a stale one."""
    try:
        newest = max(os.stat(str(m.__file__)).st_mtime for m in (_dynamics_events, _dynamics_layout, _dynamics_scalar))
        if newest > os.stat(__file__).st_mtime:
            os.utime(__file__, (newest, newest))
    except OSError:  # a read-only installation: its files do not change under it
        pass


_invalidate_stale_cache()

Array = NDArray[np.float64]


@numba.njit(cache=True, error_model="numpy")
def simulate_kernel(tab: Array, sin1: Array, cos1: Array, sin2: Array, cos2: Array, h_sub: Array, phase_span: Array,
                    record: NDArray[np.int64], jump: NDArray[np.bool_], par: Array, z0: Array, n_tr: int, n_rec: int,
                    M: int, contact_loss: bool, keep_series: bool, uniform: Array,
                    stats: Array) -> None:  # pragma: no cover - compiled; mirrored in numpy
    """Arguments as :func:`gearuq.physics._dynamics_numpy.simulate_numpy`; fills ``uniform`` and ``stats``."""
    n = tab.shape[0]
    n_sub = h_sub.shape[0]
    z1n = sin1.shape[0]
    z2n = sin2.shape[0]
    work = np.empty((WORK_ROWS, N_STATE))
    zbuf = np.empty(N_STATE)
    ztrial = np.empty(N_STATE)
    for i in range(n):
        pr = par[i]
        kb = pr[SUPPORT_STIFFNESS]
        cb1 = pr[SUPPORT_DAMPING_PINION]
        cb2 = pr[SUPPORT_DAMPING_GEAR]
        Fs = pr[STATIC_FORCE]
        mu = pr[FRICTION_COEFFICIENT]
        bl = pr[BACKLASH]
        a1 = pr[LONG_SIN_PINION]
        b1 = pr[LONG_COS_PINION]
        a2 = pr[LONG_SIN_GEAR]
        b2 = pr[LONG_COS_GEAR]
        im1 = pr[INVERSE_MASS_PINION]  # multiplications instead of 20 divisions per step
        im2 = pr[INVERSE_MASS_GEAR]
        ime = pr[INVERSE_EQUIVALENT_MASS]
        w1 = pr[PINION_ANGULAR_FREQUENCY]
        w2 = pr[GEAR_ANGULAR_FREQUENCY]
        w1s = w1 * w1
        w2s = w2 * w2
        y1 = z0[i, Y1]
        y2 = z0[i, Y2]
        p = z0[i, P]
        x1 = z0[i, X1]
        x2 = z0[i, X2]
        vy1 = z0[i, VY1]
        vy2 = z0[i, VY2]
        vp = z0[i, VP]
        vx1 = z0[i, VX1]
        vx2 = z0[i, VX2]
        st = np.zeros(N_STATS)
        for m in STATS_MAXIMA:
            st[m] = -np.inf
        for m in STATS_MINIMA:
            st[m] = np.inf
        mode = DRIVE if contact_loss else LINEAR  # static equilibrium start; re-evaluated at the first node
        for period in range(n_tr + n_rec):
            r1 = period % z1n
            r2 = period % z2n
            keep = period >= n_tr
            rec_base = (period - n_tr) * M
            for j in range(n_sub):
                h = h_sub[j]
                ky1 = 0.0
                ky2 = 0.0
                kp = 0.0
                kx1 = 0.0
                kx2 = 0.0
                kvy1 = 0.0
                kvy2 = 0.0
                kvp = 0.0
                kvx1 = 0.0
                kvx2 = 0.0
                sy1 = y1
                sy2 = y2
                sp = p
                sx1 = x1
                sx2 = x2
                svy1 = vy1
                svy2 = vy2
                svp = vp
                svx1 = vx1
                svx2 = vx2
                d_a = 0.0
                dd_a = 0.0
                F_a = 0.0
                Fd_a = 0.0
                el = 0.0
                eld = 0.0
                eldd = 0.0
                leaves = False
                q = 0
                for stage in range(4):
                    node = 0 if stage == 0 else (1 if stage < 3 else 2)
                    q = 3 * j + node
                    if stage != 2:  # stages 2 and 3 share the mid node
                        el1 = a1 * sin1[r1, q] + b1 * cos1[r1, q]
                        el2 = a2 * sin2[r2, q] + b2 * cos2[r2, q]
                        el = el1 + el2
                        eld = w1 * (a1 * cos1[r1, q] - b1 * sin1[r1, q]) + w2 * (a2 * cos2[r2, q] - b2 * sin2[r2, q])
                        eldd = -(w1s * el1 + w2s * el2)
                    k = tab[i, q, STIFFNESS]
                    c = tab[i, q, DAMPING]
                    d = sp + sy1 - sy2 - (tab[i, q, ERROR] + el)
                    dd = svp + svy1 - svy2 - (tab[i, q, ERROR_RATE] + eld)
                    db = d
                    ddb = dd
                    if contact_loss:
                        db = d + (bl + tab[i, q, WEAR_ERROR])
                        ddb = dd + tab[i, q, WEAR_ERROR_RATE]
                        if stage == 0 and jump[j]:  # the tables jump here (pairs in contact change): which piece?
                            new = mode_of(d, dd, db, ddb, k, c)
                            if new != mode:
                                mode = new
                                if keep:
                                    st[CONTACT_SWITCHES] += 1.0
                    F = force(mode, k, c, d, dd, db, ddb)
                    Ff = mu * tab[i, q, FRICTION_SHARE] * F
                    ay1 = (-cb1 * svy1 - kb * sy1 - F) * im1
                    ay2 = (-cb2 * svy2 - kb * sy2 + F) * im2
                    ap = (Fs - F) * ime
                    ax1 = (-cb1 * svx1 - kb * sx1 - Ff) * im1
                    ax2 = (-cb2 * svx2 - kb * sx2 + Ff) * im2
                    if stage == 0:
                        d_a = d
                        dd_a = dd
                        F_a = F
                        if keep:
                            ddd = ap + ay1 - ay2 - (tab[i, q, ERROR_ACCELERATION] + eldd)
                            Fd_a = force_rate(mode, k, tab[i, q, STIFFNESS_RATE], c, tab[i, q, DAMPING_RATE], d, dd,
                                              ddd, db, ddb, ddd + tab[i, q, WEAR_ERROR_ACCELERATION])
                            if record[j] >= 0:
                                col = rec_base + record[j]
                                uniform[RECORD_DEFLECTION, i, col] = d
                                if keep_series:
                                    uniform[RECORD_MESH_FORCE, i, col] = F
                                    uniform[RECORD_PINION_DISPLACEMENT, i, col] = y1
                    wgt = 1.0 if (stage == 0 or stage == 3) else 2.0
                    ky1 += wgt * svy1
                    ky2 += wgt * svy2
                    kp += wgt * svp
                    kx1 += wgt * svx1
                    kx2 += wgt * svx2
                    kvy1 += wgt * ay1
                    kvy2 += wgt * ay2
                    kvp += wgt * ap
                    kvx1 += wgt * ax1
                    kvx2 += wgt * ax2
                    if stage < 3:
                        f = 0.5 * h if stage < 2 else h
                        sy1 = y1 + f * svy1
                        sy2 = y2 + f * svy2
                        sp = p + f * svp
                        sx1 = x1 + f * svx1
                        sx2 = x2 + f * svx2
                        svy1 = vy1 + f * ay1
                        svy2 = vy2 + f * ay2
                        svp = vp + f * ap
                        svx1 = vx1 + f * ax1
                        svx2 = vx2 + f * ax2
                h6 = h / 6.0
                n_y1 = y1 + h6 * ky1
                n_y2 = y2 + h6 * ky2
                n_p = p + h6 * kp
                n_x1 = x1 + h6 * kx1
                n_x2 = x2 + h6 * kx2
                n_vy1 = vy1 + h6 * kvy1
                n_vy2 = vy2 + h6 * kvy2
                n_vp = vp + h6 * kvp
                n_vx1 = vx1 + h6 * kvx1
                n_vx2 = vx2 + h6 * kvx2
                if contact_loss or keep:
                    # end of the sub-step (one-sided before a jump): q is the end node, el/eld/eldd evaluated there
                    k = tab[i, q, STIFFNESS]
                    c = tab[i, q, DAMPING]
                    d_b = n_p + n_y1 - n_y2 - (tab[i, q, ERROR] + el)
                    dd_b = n_vp + n_vy1 - n_vy2 - (tab[i, q, ERROR_RATE] + eld)
                    db_b = d_b
                    ddb_b = dd_b
                    if contact_loss:
                        db_b = d_b + (bl + tab[i, q, WEAR_ERROR])
                        ddb_b = dd_b + tab[i, q, WEAR_ERROR_RATE]
                        # left the piece by the end, or in between on the step's cubic interpolant (a contact
                        # or a flight shorter than the step)?
                        if mode_of(d_b, dd_b, db_b, ddb_b, k, c) != mode:
                            leaves = True
                        elif mode == DRIVE:
                            lo, hi = hermite_extrema(d_a, dd_a, d_b, dd_b, h)
                            leaves = lo < 0.0
                        elif mode == FREE:
                            lo, hi = hermite_extrema(d_a, dd_a, d_b, dd_b, h)
                            if hi > 0.0 and d_a <= 0.0 and d_b <= 0.0:
                                leaves = True
                            db_a = d_a + (bl + tab[i, 3 * j, WEAR_ERROR])
                            ddb_a = dd_a + tab[i, 3 * j, WEAR_ERROR_RATE]
                            lo, hi = hermite_extrema(db_a, ddb_a, db_b, ddb_b, h)
                            if lo < 0.0 and db_a >= 0.0 and db_b >= 0.0:
                                leaves = True
                    if leaves:
                        zbuf[Y1] = y1
                        zbuf[Y2] = y2
                        zbuf[P] = p
                        zbuf[X1] = x1
                        zbuf[X2] = x2
                        zbuf[VY1] = vy1
                        zbuf[VY2] = vy2
                        zbuf[VP] = vp
                        zbuf[VX1] = vx1
                        zbuf[VX2] = vx2
                        ztrial[Y1] = n_y1
                        ztrial[Y2] = n_y2
                        ztrial[P] = n_p
                        ztrial[X1] = n_x1
                        ztrial[X2] = n_x2
                        ztrial[VY1] = n_vy1
                        ztrial[VY2] = n_vy2
                        ztrial[VP] = n_vp
                        ztrial[VX1] = n_vx1
                        ztrial[VX2] = n_vx2
                        q0 = 3 * j
                        basis = (sin1[r1, q0], cos1[r1, q0], sin2[r2, q0], cos2[r2, q0])
                        mode = refine_substep(zbuf, ztrial, mode, tab, i, q0, h, phase_span[j], basis, pr, keep, st,
                                              work)
                        y1 = zbuf[Y1]
                        y2 = zbuf[Y2]
                        p = zbuf[P]
                        x1 = zbuf[X1]
                        x2 = zbuf[X2]
                        vy1 = zbuf[VY1]
                        vy2 = zbuf[VY2]
                        vp = zbuf[VP]
                        vx1 = zbuf[VX1]
                        vx2 = zbuf[VX2]
                        continue
                    if keep:
                        F_b = force(mode, k, c, d_b, dd_b, db_b, ddb_b)
                        ap_b = (Fs - F_b) * ime
                        ay1_b = (-cb1 * n_vy1 - kb * n_y1 - F_b) * im1
                        ay2_b = (-cb2 * n_vy2 - kb * n_y2 + F_b) * im2
                        ddd_b = ap_b + ay1_b - ay2_b - (tab[i, q, ERROR_ACCELERATION] + eldd)
                        Fd_b = force_rate(mode, k, tab[i, q, STIFFNESS_RATE], c, tab[i, q, DAMPING_RATE], d_b, dd_b,
                                          ddd_b, db_b, ddb_b, ddd_b + tab[i, q, WEAR_ERROR_ACCELERATION])
                        # the statistics of the step: _dynamics_scalar.accumulate_piece written out, because
                        # calling it here costs 16 % of the kernel's time (numba does not inline it as well)
                        lo, hi = hermite_extrema(d_a, dd_a, d_b, dd_b, h)
                        if hi > st[DEFLECTION_MAX]:
                            st[DEFLECTION_MAX] = hi
                        if lo < st[DEFLECTION_MIN]:
                            st[DEFLECTION_MIN] = lo
                        hh = h * h / 12.0
                        st[DEFLECTION_INTEGRAL] += 0.5 * h * (d_a + d_b) + hh * (dd_a - dd_b)
                        sq_a = d_a * d_a
                        sq_b = d_b * d_b
                        st[DEFLECTION_SQUARE_INTEGRAL] += (0.5 * h * (sq_a + sq_b)
                                                           + hh * 2.0 * (d_a * dd_a - d_b * dd_b))
                        st[DEFLECTION_CUBE_INTEGRAL] += (0.5 * h * (sq_a * d_a + sq_b * d_b)
                                                         + hh * 3.0 * (sq_a * dd_a - sq_b * dd_b))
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
                            st[FORCE_SQUARE_INTEGRAL] += (0.5 * h * (F_a * F_a + F_b * F_b)
                                                          + hh * 2.0 * (F_a * Fd_a - F_b * Fd_b))
                        if hi > st[FORCE_MAX]:
                            st[FORCE_MAX] = hi
                        if lo < st[FORCE_MIN]:
                            st[FORCE_MIN] = lo
                        lo, hi = hermite_extrema(y1, vy1, n_y1, n_vy1, h)
                        ay = hi if hi > -lo else -lo
                        if ay > st[PINION_ABS_MAX]:
                            st[PINION_ABS_MAX] = ay
                        st[PINION_SQUARE_INTEGRAL] += (0.5 * h * (y1 * y1 + n_y1 * n_y1)
                                                       + hh * 2.0 * (y1 * vy1 - n_y1 * n_vy1))
                        st[PINION_X_SQUARE_INTEGRAL] += (0.5 * h * (x1 * x1 + n_x1 * n_x1)
                                                         + hh * 2.0 * (x1 * vx1 - n_x1 * n_vx1))
                        lo, hi = hermite_extrema(p, vp, n_p, n_vp, h)
                        if hi > st[TRANSMISSION_ERROR_MAX]:
                            st[TRANSMISSION_ERROR_MAX] = hi
                        if lo < st[TRANSMISSION_ERROR_MIN]:
                            st[TRANSMISSION_ERROR_MIN] = lo
                y1 = n_y1
                y2 = n_y2
                p = n_p
                x1 = n_x1
                x2 = n_x2
                vy1 = n_vy1
                vy2 = n_vy2
                vp = n_vp
                vx1 = n_vx1
                vx2 = n_vx2
        st[DEFLECTION_ABS_MAX] = st[DEFLECTION_MAX] if st[DEFLECTION_MAX] > -st[DEFLECTION_MIN] else -st[DEFLECTION_MIN]
        for m in range(N_STATS):
            stats[i, m] = st[m]


__all__ = ["simulate_kernel"]
