"""numba-compiled RK4 kernel of :mod:`gearuq.physics.dynamics` (blocks of LANES samples, one per SIMD lane).

:func:`gearuq.physics._dynamics_numpy.simulate_numpy` is the plain numpy mirror of this kernel; a
test compares the two. Every array is addressed by the named indices of :mod:`._dynamics_layout`;
the statistics of a piece and the refinement of a sub-step at the switching instants of the
contact-loss force law are the shared scalar functions of :mod:`._dynamics_scalar` and
:mod:`._dynamics_events`, compiled here.

The common step of a sub-step is integrated for a block of LANES samples at once, structure of
arrays: each RK4 stage is one loop over the block's lanes, written in the kernel itself (vectorised
by LLVM across the lanes; the loops as functions of their own cost call overhead or much compile time),
each lane with the force law of its own piece and the arithmetic of the numpy path in its order. The
small helpers the loops call are numba functions of their own, which LLVM inlines (numba's IR inlining
gave the same results, bit for bit and as fast, for some 10 s more compile).
With contact loss the step is checked at its end and on the cubic interpolant of the deflection between
its ends (a contact or a flight shorter than the step); only a sub-step that leaves its piece is
handed to :func:`refine_substep`, which redoes it piece by piece. The step grid is the same for
every sample. (Checking the RK4 stages too found no switch more on 200 main-study samples and made
the kernel 2 times slower.)
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from . import _dynamics_events, _dynamics_layout, _dynamics_scalar, _numba_cache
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
    N_PARAMETERS,
    N_RECORDS,
    N_STATE,
    N_STATS,
    N_STEADY,
    N_STEADY_DEFLECTION,
    N_TABLE_FIELDS,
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
from ._dynamics_scalar import force, force_rate, inline_jitable, jitable, mode_of, negative_fraction

Array = NDArray[np.float64]


#: Samples integrated together, one per SIMD lane: each RK4 stage of a sub-step is one loop over the lanes of a
#: block with the arithmetic of one sample in its body, which LLVM vectorises across the lanes; short loops of
#: independent iterations keep the core's pipelines full (one sample's step is a chain of dependent operations).
LANES = 16

# Rows of the lane work vector ``W``: row r of lane l is W[r * LANES + l] (a constant stride, so that the
# compiler proves the rows distinct and vectorises the loops over the lanes without run-time alias checks).
_Z = 0  # the state at the start of the sub-step (N_STATE rows)
_S = _Z + N_STATE  # the state of the current RK4 stage
_K = _S + N_STATE  # the weighted sum of the stage derivatives
_T = _K + N_STATE  # the common step's end state, handed to the refinement where a lane leaves its piece
_MODE = _T + N_STATE  # the piece of the force law (a float holding FREE, DRIVE, BACK or LINEAR)
_ST = _MODE + 1  # the record statistics (N_STATS rows)
_D_A = _ST + N_STATS  # deflection, its rate, the force and its rate at the start of the sub-step
_DD_A = _D_A + 1
_F_A = _DD_A + 1
_FD_A = _F_A + 1
_LEAVES = _FD_A + 1  # 1.0 where the lane leaves its piece in this sub-step (refined after the lane loops)
_CROSSES = _LEAVES + 1  # 1.0 where the deflection crosses zero inside the step (its share found after the loops)
_CROSS_D0 = _CROSSES + 1  # the crossing step's deflection, slopes per normalised time and extrema
_CROSS_M0 = _CROSS_D0 + 1
_CROSS_D1 = _CROSS_M0 + 1
_CROSS_M1 = _CROSS_D1 + 1
_CROSS_LO = _CROSS_M1 + 1
_CROSS_HI = _CROSS_LO + 1
_REC = _CROSS_HI + 1  # the values recorded at the sub-step start (N_RECORDS rows)
_F_STAGE = _REC + N_RECORDS  # the mesh force at the current RK4 stage, for the DOFs off the line of action
_D_B = _F_STAGE + 1  # deflection, its rate and the back-flank ones at the common step's end (one-sided there)
_DD_B = _D_B + 1
_DB_B = _DD_B + 1
_DDB_B = _DB_B + 1
_ROWS = _DDB_B + 1


@jitable
def _long_period_error(a1: float, b1: float, a2: float, b2: float, S1: float, C1: float, S2: float, C2: float,
                       w1: float, w2: float) -> tuple[float, float, float]:
    """e_l = A_l1 sin(omega1 t + phi1) + A_l2 sin(omega2 t + phi2), its rate and acceleration, from the sines
    and cosines of both shaft angles (S, C) and the coefficients a = A cos(phi), b = A sin(phi)."""
    el1 = a1 * S1 + b1 * C1
    el2 = a2 * S2 + b2 * C2
    return el1 + el2, w1 * (a1 * C1 - b1 * S1) + w2 * (a2 * C2 - b2 * S2), -(w1 * w1 * el1 + w2 * w2 * el2)


@jitable
def _deflections(p: float, y1: float, y2: float, vp: float, vy1: float, vy2: float, e: float, ed: float, el: float,
                 eld: float, bl: float, ew: float, ewd: float) -> tuple[float, float, float, float]:
    """delta, delta' and the back-flank delta_b = delta + backlash + e_w, delta_b' at a stage state."""
    d = p + y1 - y2 - (e + el)
    dd = vp + vy1 - vy2 - (ed + eld)
    return d, dd, d + (bl + ew), dd + ewd


@jitable
def _accelerations(mode: float, k: float, c: float, d: float, dd: float, db: float, ddb: float, kb: float,
                   cb1: float, cb2: float, Fs: float, im1: float, im2: float, ime: float, y1: float, y2: float,
                   vy1: float, vy2: float) -> tuple[float, float, float, float]:
    """The mesh force of the piece ``mode`` and the three line-of-action accelerations [spec 6]."""
    F = force(mode, k, c, d, dd, db, ddb)
    return F, (-cb1 * vy1 - kb * y1 - F) * im1, (-cb2 * vy2 - kb * y2 + F) * im2, (Fs - F) * ime


@jitable
def _lateral_accelerations(F: float, mu: float, phi: float, kb: float, cb1: float, cb2: float, im1: float,
                           im2: float, x1: float, x2: float, vx1: float, vx2: float) -> tuple[float, float]:
    """The accelerations off the line of action, driven by the friction force F_f = mu phi F [spec 6]."""
    Ff = mu * phi * F
    return (-cb1 * vx1 - kb * x1 - Ff) * im1, (-cb2 * vx2 - kb * x2 + Ff) * im2


@jitable
def _lane_parameters(pl: Array, l: int) -> tuple[float, ...]:
    """Lane ``l``'s parameters: k_b, c_b1, c_b2, F_s, mu, backlash, the long-period coefficients a1, b1, a2, b2 and
    the inverse masses 1/m1, 1/m2, 1/m_e (the loads of unused ones are removed by the compiler)."""
    return (pl[SUPPORT_STIFFNESS * LANES + l], pl[SUPPORT_DAMPING_PINION * LANES + l],
            pl[SUPPORT_DAMPING_GEAR * LANES + l], pl[STATIC_FORCE * LANES + l], pl[FRICTION_COEFFICIENT * LANES + l],
            pl[BACKLASH * LANES + l], pl[LONG_SIN_PINION * LANES + l], pl[LONG_COS_PINION * LANES + l],
            pl[LONG_SIN_GEAR * LANES + l], pl[LONG_COS_GEAR * LANES + l], pl[INVERSE_MASS_PINION * LANES + l],
            pl[INVERSE_MASS_GEAR * LANES + l], pl[INVERSE_EQUIVALENT_MASS * LANES + l])


@jitable
def _node_values(tl: Array, t: int) -> tuple[float, ...]:
    """The table fields of one lane at one node (``t`` = its offset in the block): k_m, k_m', c_m, c_m', e, e',
    e'', the friction share, e_w, e_w', e_w''."""
    return (tl[t + STIFFNESS * LANES], tl[t + STIFFNESS_RATE * LANES], tl[t + DAMPING * LANES],
            tl[t + DAMPING_RATE * LANES], tl[t + ERROR * LANES], tl[t + ERROR_RATE * LANES],
            tl[t + ERROR_ACCELERATION * LANES], tl[t + FRICTION_SHARE * LANES], tl[t + WEAR_ERROR * LANES],
            tl[t + WEAR_ERROR_RATE * LANES], tl[t + WEAR_ERROR_ACCELERATION * LANES])


@jitable
def _state_deflections(W: Array, z: int, pl: Array, tl: Array, q: int, l: int, S1: float, C1: float, S2: float,
                       C2: float, w1: float, w2: float) -> tuple[float, float, float, float]:
    """delta, delta', delta_b, delta_b' of lane ``l``'s state in the rows from ``z`` (_Z or _T) with the tables at
    node ``q`` and the long-period basis (S1, C1, S2, C2) there."""
    kb, cb1, cb2, Fs, mu, bl, a1, b1, a2, b2, im1, im2, ime = _lane_parameters(pl, l)
    k, kd, c, cd, e, ed, edd, phi, ew, ewd, ewdd = _node_values(tl, q * N_TABLE_FIELDS * LANES + l)
    el, eld, _ = _long_period_error(a1, b1, a2, b2, S1, C1, S2, C2, w1, w2)
    return _deflections(W[(z + P) * LANES + l], W[(z + Y1) * LANES + l], W[(z + Y2) * LANES + l],
                        W[(z + VP) * LANES + l], W[(z + VY1) * LANES + l], W[(z + VY2) * LANES + l], e, ed, el, eld,
                        bl, ew, ewd)


@jitable
def _step_ends(W: Array, l: int) -> tuple[float, ...]:
    """Lane ``l``'s piece and deflections at both ends of the common step: mode, delta_a, delta_a', delta_b,
    delta_b', and the back-flank delta_b, delta_b' at the end."""
    return (W[_MODE * LANES + l], W[_D_A * LANES + l], W[_DD_A * LANES + l], W[_D_B * LANES + l],
            W[_DD_B * LANES + l], W[_DB_B * LANES + l], W[_DDB_B * LANES + l])


@jitable
def _lane_hermite_extrema(d0: float, v0: float, d1: float, v1: float, h: float) -> tuple[float, float]:
    """:func:`hermite_extrema` without branches, for the lane loops (which a call or a branch keeps scalar): every
    candidate computed and the right one selected, the same arithmetic, so the same values bit for bit."""
    lo = d0 if d0 < d1 else d1
    hi = d0 if d0 > d1 else d1
    m0 = v0 * h
    m1 = v1 * h
    a = 2.0 * d0 + m0 - 2.0 * d1 + m1
    b = -3.0 * d0 - 2.0 * m0 + 3.0 * d1 - m1
    c = m0
    A = 3.0 * a
    B = 2.0 * b
    disc = B * B - 4.0 * A * c
    disc = 0.0 if disc < 0.0 else disc
    sq = np.sqrt(disc)
    q = -0.5 * (B + (sq if B >= 0.0 else -sq))
    s1 = q / A
    s2 = c / q if q != 0.0 else -1.0
    s = s1 if ((s1 > 0.0) & (s1 < 1.0)) else s2
    s = -c / B if abs(A) < 1e-300 else s
    inside = (v0 * v1 < 0.0) & (s > 0.0) & (s < 1.0)
    val = ((a * s + b) * s + c) * s + d0
    return (val if (inside and val < lo) else lo), (val if (inside and val > hi) else hi)


@inline_jitable  # as a function of its own, the periodic orbit's run took about 1.5 times as long
def _steady_value(sl: Array, o: int, rc1: float, rs1: float, rc2: float, rs2: float) -> float:
    """orbit + Re(e^(i theta1) u1) + Re(e^(i theta2) u2) of the parts (:data:`STEADY`) from ``sl[o]`` on, LANES
    apart, with (rc, rs) the cosine and sine of each shaft's phase in this mesh period."""
    return (sl[o + STEADY_ORBIT * LANES] + rc1 * sl[o + STEADY_PINION_REAL * LANES]
            - rs1 * sl[o + STEADY_PINION_IMAGINARY * LANES] + rc2 * sl[o + STEADY_GEAR_REAL * LANES]
            - rs2 * sl[o + STEADY_GEAR_IMAGINARY * LANES])


def kernel_cached() -> bool:
    """Whether numba's on-disk cache holds :func:`simulate_kernel` compiled from this source file: its first call in
    a process then loads it (about 0.3 s) instead of compiling it (about 17 s). False when it cannot tell."""
    return _numba_cache.holds(simulate_kernel)


def lane_blocks(fields: list[Array]) -> Array:
    """Per-sample fields as ceil(n / LANES) lane blocks, written in one pass: ``fields`` are F arrays of shape
    (n, n_nodes); block b is the C-order flattening of (n_nodes, F, LANES), the last block padded with copies of
    the last sample (integrated alongside, never stored)."""
    n, nodes = fields[0].shape
    blocks = -(-n // LANES)
    full = n // LANES
    out = np.empty((blocks, nodes, len(fields), LANES))
    tail = np.minimum(np.arange(full * LANES, blocks * LANES), n - 1)  # the last block, padded with the last sample
    for f, values in enumerate(fields):
        out[:full, :, f, :] = values[:full * LANES].reshape(full, LANES, nodes).transpose(0, 2, 1)
        if blocks > full:
            out[full, :, f, :] = values[tail].T
    return out.reshape(blocks, -1)


@numba.njit(cache=True)
def gather_lane_blocks(blocks: Array, samples: NDArray[np.int64]) -> Array:  # pragma: no cover - compiled
    """The lane blocks of ``samples`` (indices of the samples of ``blocks``, a :func:`lane_blocks` layout), in one
    pass: what :func:`lane_blocks` of those samples' fields gives, the last block padded with the last sample."""
    n = samples.shape[0]
    width = blocks.shape[1] // LANES
    out = np.empty((-(-n // LANES), blocks.shape[1]))
    source = np.empty(LANES, dtype=np.int64)
    lane = np.empty(LANES, dtype=np.int64)
    for b in range(out.shape[0]):
        for to in range(LANES):
            s = samples[min(b * LANES + to, n - 1)]
            source[to] = s // LANES
            lane[to] = s % LANES
        dst = out[b]
        # row by row, the lanes innermost: each row of the block written whole, its lanes read from the source blocks
        # of its samples (one or two for consecutive samples; a lane-by-lane copy strides the whole block both sides)
        for r in range(width):
            for to in range(LANES):
                dst[r * LANES + to] = blocks[source[to], r * LANES + lane[to]]
    return out


@numba.njit(cache=True, error_model="numpy")
def simulate_kernel(n: int, tab_lanes: Array, table_block: NDArray[np.int64], par_lanes: Array, sin1: Array,
                    cos1: Array, sin2: Array, cos2: Array, h_sub: Array, phase_span: Array, record: NDArray[np.int64],
                    jump: NDArray[np.bool_], par: Array, z0: Array, first: int, n_tr: int, n_rec: int, M: int,
                    contact_loss: bool, keep_series: bool, lateral: bool, force_stats: bool, motion_stats: bool,
                    out_rows: NDArray[np.int64], uniform: Array, stats: Array, z_end: Array, node_states: Array,
                    steady_lanes: Array, steady_rows: NDArray[np.int64]) -> None:  # pragma: no cover - compiled
    """Arguments as :func:`gearuq.physics._dynamics_numpy.simulate_numpy`, with the number of samples ``n`` in
    place of ``tab``, and the tables and ``par`` also as lane blocks: ``tab_lanes`` (table blocks, 3 n_sub x
    N_TABLE_FIELDS x LANES) and ``par_lanes`` (blocks, N_PARAMETERS x LANES), both :func:`lane_blocks`; block b
    integrates samples b LANES ... with the tables of block ``table_block[b]`` (several blocks may share one: the
    start states of the monodromy matrix). Fills ``uniform``, ``stats`` and ``z_end`` (and ``node_states`` when it
    has rows). ``steady_lanes``: the ``steady`` tables as lane blocks of the run's blocks (len(steady_rows) x
    N_STEADY fields per node; with no ``steady_rows``, N_STEADY_DEFLECTION x N_STEADY per sub-step), or one empty
    row.

    Per sub-step, four loops over the lanes of a block do the RK4 stages of every lane (each followed by a loop
    for the DOFs off the line of action, which runs over no lanes without ``lateral``), the next check for a
    switch and add the statistics (those of the force only with ``force_stats``, of the pinion and the
    transmission error only with ``motion_stats``); then the lanes that leave their piece are refined one by one
    (:func:`refine_substep`, the scalar code), and the few steps whose deflection crosses zero get their
    share of negative time. Each lane does the arithmetic of the numpy path, in the same order.
    """
    n_sub = h_sub.shape[0]
    z1n = sin1.shape[0]
    z2n = sin2.shape[0]
    nl = par_lanes.shape[1] // N_PARAMETERS  # == LANES, not a compile-time constant: loops vectorised, not unrolled
    n_lateral = nl if lateral else 0  # a loop of its own, not a branch in the lane loops (which stop vectorising)
    record_nodes = node_states.shape[0] > 0
    synthesize = steady_lanes.shape[1] > 0
    # a synthesised step skips RK4 stages 2 to 4: their loops run over no lanes (a branch around them would do too,
    # but so they stay as they are)
    n_stages = 0 if synthesize else 2
    n_rk = 0 if synthesize else nl
    n_rk_lateral = 0 if synthesize else n_lateral
    # a table of the deflection alone (no state rows) also replaces stage 1 and the deflections at the step's end
    deflection_table = synthesize and steady_rows.shape[0] == 0
    n_stage1 = 0 if deflection_table else nl
    n_stage1_lateral = 0 if deflection_table else n_lateral
    n_ends = 0 if deflection_table else nl
    n_table = nl if deflection_table else 0
    w1 = par[0, PINION_ANGULAR_FREQUENCY]
    w2 = par[0, GEAR_ANGULAR_FREQUENCY]
    W = np.zeros(_ROWS * LANES)  # zeros: without ``lateral`` the x rows are never written, only copied
    work = np.empty((WORK_ROWS, N_STATE))
    zbuf = np.empty(N_STATE)
    ztrial = np.empty(N_STATE)
    st = np.empty(N_STATS)
    tab3 = np.empty((1, 3, N_TABLE_FIELDS))  # the three nodes of a sub-step of one lane, for the refinement
    for b in range(par_lanes.shape[0]):
        tl = tab_lanes[table_block[b]]
        pl = par_lanes[b]
        sl = steady_lanes[b if synthesize else 0]
        for l in range(LANES):
            i = min(b * LANES + l, n - 1)
            for m in range(N_STATE):
                W[(_Z + m) * LANES + l] = z0[i, m]
            for m in range(N_STATS):
                W[(_ST + m) * LANES + l] = 0.0
            for m in STATS_MAXIMA:
                W[(_ST + m) * LANES + l] = -np.inf
            for m in STATS_MINIMA:
                W[(_ST + m) * LANES + l] = np.inf
            W[_MODE * LANES + l] = DRIVE if contact_loss else LINEAR  # static equilibrium start
        for period in range(first, n_tr + n_rec):
            r1 = period % z1n
            r2 = period % z2n
            keep = period >= n_tr
            rec_base = (period - n_tr) * M
            check = contact_loss or keep
            # e^(2 pi i r / z) of both shafts for this mesh period and the next (the end of its last sub-step)
            turn1 = 2.0 * np.pi * r1 / z1n
            turn2 = 2.0 * np.pi * r2 / z2n
            next1 = 2.0 * np.pi * ((period + 1) % z1n) / z1n
            next2 = 2.0 * np.pi * ((period + 1) % z2n) / z2n
            now = (np.cos(turn1), np.sin(turn1), np.cos(turn2), np.sin(turn2))
            after = (np.cos(next1), np.sin(next1), np.cos(next2), np.sin(next2))
            for j in range(n_sub):
                h = h_sub[j]
                q0 = 3 * j
                # the long-period basis at the three nodes (the same for every sample)
                basis0 = (sin1[r1, q0], cos1[r1, q0], sin2[r2, q0], cos2[r2, q0])
                basis1 = (sin1[r1, q0 + 1], cos1[r1, q0 + 1], sin2[r2, q0 + 1], cos2[r2, q0 + 1])
                basis2 = (sin1[r1, q0 + 2], cos1[r1, q0 + 2], sin2[r2, q0 + 2], cos2[r2, q0 + 2])
                # RK4 stage 1 of every lane at the start node: the piece after a jump of the tables, the values
                # at the sub-step start (and the record), the first derivative and the state of stage 2
                q = q0
                S1, C1, S2, C2 = basis0
                if record_nodes and period == first:
                    for l in range(min(LANES, n - b * LANES)):
                        for m in range(N_STATE):
                            node_states[b * LANES + l, j, m] = W[(_Z + m) * LANES + l]
                if contact_loss and jump[j]:
                    # the tables jump here (pairs in contact change): which piece? A loop of its own, for the two
                    # jumps of a mesh period: the branch in the stage loop below would stop it vectorising
                    for l in range(nl):
                        d, dd, db, ddb = _state_deflections(W, _Z, pl, tl, q, l, S1, C1, S2, C2, w1, w2)
                        mode = W[_MODE * LANES + l]
                        new = mode_of(d, dd, db, ddb, tl[(q * N_TABLE_FIELDS + STIFFNESS) * LANES + l],
                                      tl[(q * N_TABLE_FIELDS + DAMPING) * LANES + l])
                        if new != mode:
                            W[_MODE * LANES + l] = new
                            if keep:
                                W[(_ST + CONTACT_SWITCHES) * LANES + l] += 1.0
                for l in range(n_stage1):
                    kb, cb1, cb2, Fs, mu, bl, a1, b1, a2, b2, im1, im2, ime = _lane_parameters(pl, l)
                    k, kd, c, cd, e, ed, edd, phi, ew, ewd, ewdd = _node_values(tl, q * N_TABLE_FIELDS * LANES + l)
                    y1 = W[(_Z + Y1) * LANES + l]
                    y2 = W[(_Z + Y2) * LANES + l]
                    p = W[(_Z + P) * LANES + l]
                    vy1 = W[(_Z + VY1) * LANES + l]
                    vy2 = W[(_Z + VY2) * LANES + l]
                    vp = W[(_Z + VP) * LANES + l]
                    mode = W[_MODE * LANES + l]
                    el, eld, eldd = _long_period_error(a1, b1, a2, b2, S1, C1, S2, C2, w1, w2)
                    d, dd, db, ddb = _deflections(p, y1, y2, vp, vy1, vy2, e, ed, el, eld, bl, ew, ewd)
                    F, ay1, ay2, ap = _accelerations(mode, k, c, d, dd, db, ddb, kb, cb1, cb2, Fs, im1, im2, ime,
                                                     y1, y2, vy1, vy2)
                    W[_D_A * LANES + l] = d
                    W[_DD_A * LANES + l] = dd
                    W[_F_A * LANES + l] = F
                    if keep and force_stats:
                        ddd = ap + ay1 - ay2 - (edd + eldd)
                        W[_FD_A * LANES + l] = force_rate(mode, k, kd, c, cd, d, dd, ddd, db, ddb, ddd + ewdd)
                    if keep:
                        W[(_REC + RECORD_DEFLECTION) * LANES + l] = d
                        W[(_REC + RECORD_MESH_FORCE) * LANES + l] = F
                        W[(_REC + RECORD_PINION_DISPLACEMENT) * LANES + l] = y1
                    W[(_K + Y1) * LANES + l] = 0.0 + 1.0 * vy1
                    W[(_K + Y2) * LANES + l] = 0.0 + 1.0 * vy2
                    W[(_K + P) * LANES + l] = 0.0 + 1.0 * vp
                    W[(_K + VY1) * LANES + l] = 0.0 + 1.0 * ay1
                    W[(_K + VY2) * LANES + l] = 0.0 + 1.0 * ay2
                    W[(_K + VP) * LANES + l] = 0.0 + 1.0 * ap
                    f = 0.5 * h
                    W[(_S + Y1) * LANES + l] = y1 + f * vy1
                    W[(_S + Y2) * LANES + l] = y2 + f * vy2
                    W[(_S + P) * LANES + l] = p + f * vp
                    W[(_S + VY1) * LANES + l] = vy1 + f * ay1
                    W[(_S + VY2) * LANES + l] = vy2 + f * ay2
                    W[(_S + VP) * LANES + l] = vp + f * ap
                    W[_F_STAGE * LANES + l] = F
                f = 0.5 * h
                for l in range(n_stage1_lateral):  # the DOFs off the line of action (no lanes without lateral)
                    kb, cb1, cb2, Fs, mu, bl, a1, b1, a2, b2, im1, im2, ime = _lane_parameters(pl, l)
                    phi = tl[(q * N_TABLE_FIELDS + FRICTION_SHARE) * LANES + l]
                    F = W[_F_STAGE * LANES + l]
                    x1 = W[(_Z + X1) * LANES + l]
                    x2 = W[(_Z + X2) * LANES + l]
                    vx1 = W[(_Z + VX1) * LANES + l]
                    vx2 = W[(_Z + VX2) * LANES + l]
                    ax1, ax2 = _lateral_accelerations(F, mu, phi, kb, cb1, cb2, im1, im2, x1, x2, vx1, vx2)
                    W[(_K + X1) * LANES + l] = 0.0 + 1.0 * vx1
                    W[(_K + X2) * LANES + l] = 0.0 + 1.0 * vx2
                    W[(_K + VX1) * LANES + l] = 0.0 + 1.0 * ax1
                    W[(_K + VX2) * LANES + l] = 0.0 + 1.0 * ax2
                    W[(_S + X1) * LANES + l] = x1 + f * vx1
                    W[(_S + X2) * LANES + l] = x2 + f * vx2
                    W[(_S + VX1) * LANES + l] = vx1 + f * ax1
                    W[(_S + VX2) * LANES + l] = vx2 + f * ax2
                for stage in range(n_stages):
                    # RK4 stages 2 and 3 at the mid node: the derivative into the weighted sum, then the state
                    # of the next stage
                    q = q0 + 1
                    basis = basis1
                    weight = 2.0
                    f = 0.5 * h if stage == 0 else h
                    S1, C1, S2, C2 = basis
                    for l in range(nl):
                        kb, cb1, cb2, Fs, mu, bl, a1, b1, a2, b2, im1, im2, ime = _lane_parameters(pl, l)
                        k, kd, c, cd, e, ed, edd, phi, ew, ewd, ewdd = _node_values(tl, q * N_TABLE_FIELDS * LANES + l)
                        sy1 = W[(_S + Y1) * LANES + l]
                        sy2 = W[(_S + Y2) * LANES + l]
                        sp = W[(_S + P) * LANES + l]
                        svy1 = W[(_S + VY1) * LANES + l]
                        svy2 = W[(_S + VY2) * LANES + l]
                        svp = W[(_S + VP) * LANES + l]
                        mode = W[_MODE * LANES + l]
                        el, eld, _ = _long_period_error(a1, b1, a2, b2, S1, C1, S2, C2, w1, w2)
                        d, dd, db, ddb = _deflections(sp, sy1, sy2, svp, svy1, svy2, e, ed, el, eld, bl, ew, ewd)
                        F, ay1, ay2, ap = _accelerations(mode, k, c, d, dd, db, ddb, kb, cb1, cb2, Fs, im1, im2,
                                                         ime, sy1, sy2, svy1, svy2)
                        ky1 = W[(_K + Y1) * LANES + l] + weight * svy1
                        ky2 = W[(_K + Y2) * LANES + l] + weight * svy2
                        kp = W[(_K + P) * LANES + l] + weight * svp
                        kvy1 = W[(_K + VY1) * LANES + l] + weight * ay1
                        kvy2 = W[(_K + VY2) * LANES + l] + weight * ay2
                        kvp = W[(_K + VP) * LANES + l] + weight * ap
                        y1 = W[(_Z + Y1) * LANES + l]
                        y2 = W[(_Z + Y2) * LANES + l]
                        p = W[(_Z + P) * LANES + l]
                        vy1 = W[(_Z + VY1) * LANES + l]
                        vy2 = W[(_Z + VY2) * LANES + l]
                        vp = W[(_Z + VP) * LANES + l]
                        W[(_K + Y1) * LANES + l] = ky1
                        W[(_K + Y2) * LANES + l] = ky2
                        W[(_K + P) * LANES + l] = kp
                        W[(_K + VY1) * LANES + l] = kvy1
                        W[(_K + VY2) * LANES + l] = kvy2
                        W[(_K + VP) * LANES + l] = kvp
                        W[(_S + Y1) * LANES + l] = y1 + f * svy1
                        W[(_S + Y2) * LANES + l] = y2 + f * svy2
                        W[(_S + P) * LANES + l] = p + f * svp
                        W[(_S + VY1) * LANES + l] = vy1 + f * ay1
                        W[(_S + VY2) * LANES + l] = vy2 + f * ay2
                        W[(_S + VP) * LANES + l] = vp + f * ap
                        W[_F_STAGE * LANES + l] = F
                    for l in range(n_lateral):  # the DOFs off the line of action (no lanes without lateral)
                        kb, cb1, cb2, Fs, mu, bl, a1, b1, a2, b2, im1, im2, ime = _lane_parameters(pl, l)
                        phi = tl[(q * N_TABLE_FIELDS + FRICTION_SHARE) * LANES + l]
                        F = W[_F_STAGE * LANES + l]
                        sx1 = W[(_S + X1) * LANES + l]
                        sx2 = W[(_S + X2) * LANES + l]
                        svx1 = W[(_S + VX1) * LANES + l]
                        svx2 = W[(_S + VX2) * LANES + l]
                        ax1, ax2 = _lateral_accelerations(F, mu, phi, kb, cb1, cb2, im1, im2, sx1, sx2, svx1,
                                                          svx2)
                        kx1 = W[(_K + X1) * LANES + l] + weight * svx1
                        kx2 = W[(_K + X2) * LANES + l] + weight * svx2
                        kvx1 = W[(_K + VX1) * LANES + l] + weight * ax1
                        kvx2 = W[(_K + VX2) * LANES + l] + weight * ax2
                        x1 = W[(_Z + X1) * LANES + l]
                        x2 = W[(_Z + X2) * LANES + l]
                        vx1 = W[(_Z + VX1) * LANES + l]
                        vx2 = W[(_Z + VX2) * LANES + l]
                        W[(_K + X1) * LANES + l] = kx1
                        W[(_K + X2) * LANES + l] = kx2
                        W[(_K + VX1) * LANES + l] = kvx1
                        W[(_K + VX2) * LANES + l] = kvx2
                        W[(_S + X1) * LANES + l] = x1 + f * svx1
                        W[(_S + X2) * LANES + l] = x2 + f * svx2
                        W[(_S + VX1) * LANES + l] = vx1 + f * ax1
                        W[(_S + VX2) * LANES + l] = vx2 + f * ax2
                # RK4 stage 4 at the end node, and the step's end state (trial rows)
                q = q0 + 2
                basis = basis2
                weight = 1.0
                S1, C1, S2, C2 = basis
                for l in range(n_rk):
                    kb, cb1, cb2, Fs, mu, bl, a1, b1, a2, b2, im1, im2, ime = _lane_parameters(pl, l)
                    k, kd, c, cd, e, ed, edd, phi, ew, ewd, ewdd = _node_values(tl, q * N_TABLE_FIELDS * LANES + l)
                    sy1 = W[(_S + Y1) * LANES + l]
                    sy2 = W[(_S + Y2) * LANES + l]
                    sp = W[(_S + P) * LANES + l]
                    svy1 = W[(_S + VY1) * LANES + l]
                    svy2 = W[(_S + VY2) * LANES + l]
                    svp = W[(_S + VP) * LANES + l]
                    mode = W[_MODE * LANES + l]
                    el, eld, _ = _long_period_error(a1, b1, a2, b2, S1, C1, S2, C2, w1, w2)
                    d, dd, db, ddb = _deflections(sp, sy1, sy2, svp, svy1, svy2, e, ed, el, eld, bl, ew, ewd)
                    F, ay1, ay2, ap = _accelerations(mode, k, c, d, dd, db, ddb, kb, cb1, cb2, Fs, im1, im2, ime,
                                                     sy1, sy2, svy1, svy2)
                    ky1 = W[(_K + Y1) * LANES + l] + weight * svy1
                    ky2 = W[(_K + Y2) * LANES + l] + weight * svy2
                    kp = W[(_K + P) * LANES + l] + weight * svp
                    kvy1 = W[(_K + VY1) * LANES + l] + weight * ay1
                    kvy2 = W[(_K + VY2) * LANES + l] + weight * ay2
                    kvp = W[(_K + VP) * LANES + l] + weight * ap
                    y1 = W[(_Z + Y1) * LANES + l]
                    y2 = W[(_Z + Y2) * LANES + l]
                    p = W[(_Z + P) * LANES + l]
                    vy1 = W[(_Z + VY1) * LANES + l]
                    vy2 = W[(_Z + VY2) * LANES + l]
                    vp = W[(_Z + VP) * LANES + l]
                    h6 = h / 6.0
                    W[(_T + Y1) * LANES + l] = y1 + h6 * ky1
                    W[(_T + Y2) * LANES + l] = y2 + h6 * ky2
                    W[(_T + P) * LANES + l] = p + h6 * kp
                    W[(_T + VY1) * LANES + l] = vy1 + h6 * kvy1
                    W[(_T + VY2) * LANES + l] = vy2 + h6 * kvy2
                    W[(_T + VP) * LANES + l] = vp + h6 * kvp
                    W[_F_STAGE * LANES + l] = F
                h6 = h / 6.0
                for l in range(n_rk_lateral):  # the DOFs off the line of action (no lanes without lateral)
                    kb, cb1, cb2, Fs, mu, bl, a1, b1, a2, b2, im1, im2, ime = _lane_parameters(pl, l)
                    phi = tl[(q * N_TABLE_FIELDS + FRICTION_SHARE) * LANES + l]
                    F = W[_F_STAGE * LANES + l]
                    sx1 = W[(_S + X1) * LANES + l]
                    sx2 = W[(_S + X2) * LANES + l]
                    svx1 = W[(_S + VX1) * LANES + l]
                    svx2 = W[(_S + VX2) * LANES + l]
                    ax1, ax2 = _lateral_accelerations(F, mu, phi, kb, cb1, cb2, im1, im2, sx1, sx2, svx1, svx2)
                    kx1 = W[(_K + X1) * LANES + l] + weight * svx1
                    kx2 = W[(_K + X2) * LANES + l] + weight * svx2
                    kvx1 = W[(_K + VX1) * LANES + l] + weight * ax1
                    kvx2 = W[(_K + VX2) * LANES + l] + weight * ax2
                    x1 = W[(_Z + X1) * LANES + l]
                    x2 = W[(_Z + X2) * LANES + l]
                    vx1 = W[(_Z + VX1) * LANES + l]
                    vx2 = W[(_Z + VX2) * LANES + l]
                    W[(_T + X1) * LANES + l] = x1 + h6 * kx1
                    W[(_T + X2) * LANES + l] = x2 + h6 * kx2
                    W[(_T + VX1) * LANES + l] = vx1 + h6 * kvx1
                    W[(_T + VX2) * LANES + l] = vx2 + h6 * kvx2
                if synthesize:
                    # the step's end state from the steady orbit: node j + 1, or node 0 of the next mesh period
                    node = j + 1 if j + 1 < n_sub else 0
                    rc1, rs1, rc2, rs2 = now if j + 1 < n_sub else after
                    for k in range(steady_rows.shape[0]):
                        m = steady_rows[k]
                        base = (node * steady_rows.shape[0] + k) * N_STEADY * LANES
                        for l in range(nl):
                            W[(_T + m) * LANES + l] = _steady_value(sl, base + l, rc1, rs1, rc2, rs2)
                    # or, for the deflection alone, its values at both ends of the step from the table
                    rc1, rs1, rc2, rs2 = now
                    base = j * N_STEADY_DEFLECTION * N_STEADY * LANES
                    for l in range(n_table):
                        o = base + l
                        d_a = _steady_value(sl, o + STEADY_DEFLECTION_START * N_STEADY * LANES, rc1, rs1, rc2, rs2)
                        W[_D_A * LANES + l] = d_a
                        W[(_REC + RECORD_DEFLECTION) * LANES + l] = d_a
                        W[_DD_A * LANES + l] = _steady_value(sl, o + STEADY_DEFLECTION_RATE_START * N_STEADY * LANES,
                                                             rc1, rs1, rc2, rs2)
                        W[_D_B * LANES + l] = _steady_value(sl, o + STEADY_DEFLECTION_END * N_STEADY * LANES, rc1,
                                                            rs1, rc2, rs2)
                        W[_DD_B * LANES + l] = _steady_value(sl, o + STEADY_DEFLECTION_RATE_END * N_STEADY * LANES,
                                                             rc1, rs1, rc2, rs2)
                if keep and record[j] >= 0:
                    col = rec_base + record[j]
                    for l in range(LANES):
                        i = b * LANES + l
                        if i < n:
                            o = out_rows[i]
                            uniform[RECORD_DEFLECTION, o, col] = W[(_REC + RECORD_DEFLECTION) * LANES + l]
                            if keep_series:
                                uniform[RECORD_MESH_FORCE, o, col] = W[(_REC + RECORD_MESH_FORCE) * LANES + l]
                                uniform[RECORD_PINION_DISPLACEMENT, o, col] = W[(_REC + RECORD_PINION_DISPLACEMENT)
                                                                                * LANES + l]
                if not check:
                    for m in range(N_STATE * LANES):
                        W[_Z * LANES + m] = W[_T * LANES + m]
                    continue
                q = q0 + 2  # the end node: the values below are one-sided there, before a jump
                S1, C1, S2, C2 = basis2
                # after the common step of every lane, loops over the lanes (each vectorised, which one loop doing
                # it all is not): the deflections at the step's end; whether the lane left its piece (at the end,
                # or in between on the step's cubic interpolant); the statistics of the step for the lanes that
                # did not (by group); their new state
                for l in range(n_ends):
                    d_b, dd_b, db_b, ddb_b = _state_deflections(W, _T, pl, tl, q, l, S1, C1, S2, C2, w1, w2)
                    W[_D_B * LANES + l] = d_b
                    W[_DD_B * LANES + l] = dd_b
                    W[_DB_B * LANES + l] = db_b
                    W[_DDB_B * LANES + l] = ddb_b
                if contact_loss:
                    for l in range(nl):
                        k = tl[(q * N_TABLE_FIELDS + STIFFNESS) * LANES + l]
                        c = tl[(q * N_TABLE_FIELDS + DAMPING) * LANES + l]
                        bl = pl[BACKLASH * LANES + l]
                        ew0 = tl[(q0 * N_TABLE_FIELDS + WEAR_ERROR) * LANES + l]  # e_w and its rate at the start node
                        ewd0 = tl[(q0 * N_TABLE_FIELDS + WEAR_ERROR_RATE) * LANES + l]
                        mode, d_a, dd_a, d_b, dd_b, db_b, ddb_b = _step_ends(W, l)
                        # left the piece by the end, or in between on the step's cubic interpolant (a contact or a
                        # flight shorter than the step)? Every candidate is computed and the piece's one selected:
                        # branches on the piece would keep the loop scalar
                        lo, hi = _lane_hermite_extrema(d_a, dd_a, d_b, dd_b, h)
                        db_a = d_a + (bl + ew0)
                        ddb_a = dd_a + ewd0
                        lo_b, _ = _lane_hermite_extrema(db_a, ddb_a, db_b, ddb_b, h)
                        in_flight = (((hi > 0.0) & (d_a <= 0.0) & (d_b <= 0.0))
                                     | ((lo_b < 0.0) & (db_a >= 0.0) & (db_b >= 0.0)))
                        leaves = ((mode_of(d_b, dd_b, db_b, ddb_b, k, c) != mode) | ((mode == DRIVE) & (lo < 0.0))
                                  | ((mode == FREE) & in_flight))
                        W[_LEAVES * LANES + l] = 1.0 if leaves else 0.0
                if keep:
                    for l in range(nl):
                        mode, d_a, dd_a, d_b, dd_b, db_b, ddb_b = _step_ends(W, l)
                        ok = W[_LEAVES * LANES + l] == 0.0
                        # the statistics of the step: _dynamics_scalar.accumulate_piece written out for the lanes
                        # that stay in their piece (the others are accumulated by the refinement)
                        lo, hi = _lane_hermite_extrema(d_a, dd_a, d_b, dd_b, h)
                        r = (_ST + DEFLECTION_MAX) * LANES + l
                        W[r] = hi if (ok and hi > W[r]) else W[r]
                        r = (_ST + DEFLECTION_MIN) * LANES + l
                        W[r] = lo if (ok and lo < W[r]) else W[r]
                        hh = h * h / 12.0
                        r = (_ST + DEFLECTION_INTEGRAL) * LANES + l
                        W[r] = W[r] + (0.5 * h * (d_a + d_b) + hh * (dd_a - dd_b)) if ok else W[r]
                        sq_a = d_a * d_a
                        sq_b = d_b * d_b
                        r = (_ST + DEFLECTION_SQUARE_INTEGRAL) * LANES + l
                        W[r] = W[r] + (0.5 * h * (sq_a + sq_b) + hh * 2.0 * (d_a * dd_a - d_b * dd_b)) if ok else W[r]
                        r = (_ST + DEFLECTION_CUBE_INTEGRAL) * LANES + l
                        W[r] = (W[r] + (0.5 * h * (sq_a * d_a + sq_b * d_b) + hh * 3.0 * (sq_a * dd_a - sq_b * dd_b))
                                if ok else W[r])
                        r = (_ST + DEFLECTION_FOURTH_INTEGRAL) * LANES + l
                        W[r] = (W[r] + (0.5 * h * (sq_a * sq_a + sq_b * sq_b)
                                         + hh * 4.0 * (sq_a * d_a * dd_a - sq_b * d_b * dd_b))
                                if ok else W[r])
                        back = mode == BACK
                        r = (_ST + NEGATIVE_TIME) * LANES + l
                        W[r] = W[r] + h if (ok and (back or hi < 0.0)) else W[r]
                        r = (_ST + BACK_CONTACT_TIME) * LANES + l
                        W[r] = W[r] + h if (ok and back) else W[r]
                        crosses = ok and not back and not (hi < 0.0) and lo < 0.0  # roots of the cubic, after the loops
                        W[_CROSS_D0 * LANES + l] = d_a
                        W[_CROSS_M0 * LANES + l] = dd_a * h
                        W[_CROSS_D1 * LANES + l] = d_b
                        W[_CROSS_M1 * LANES + l] = dd_b * h
                        W[_CROSS_LO * LANES + l] = lo
                        W[_CROSS_HI * LANES + l] = hi
                        W[_CROSSES * LANES + l] = 1.0 if crosses else 0.0
                if keep and force_stats:
                    for l in range(nl):
                        kb, cb1, cb2, Fs, mu, bl, a1, b1, a2, b2, im1, im2, ime = _lane_parameters(pl, l)
                        k, kd, c, cd, e, ed, edd, phi, ew, ewd, ewdd = _node_values(tl, q * N_TABLE_FIELDS * LANES + l)
                        _, _, eldd = _long_period_error(a1, b1, a2, b2, S1, C1, S2, C2, w1, w2)
                        n_y1 = W[(_T + Y1) * LANES + l]
                        n_y2 = W[(_T + Y2) * LANES + l]
                        n_p = W[(_T + P) * LANES + l]
                        n_vy1 = W[(_T + VY1) * LANES + l]
                        n_vy2 = W[(_T + VY2) * LANES + l]
                        n_vp = W[(_T + VP) * LANES + l]
                        mode, d_a, dd_a, d_b, dd_b, db_b, ddb_b = _step_ends(W, l)
                        ok = W[_LEAVES * LANES + l] == 0.0
                        F_a = W[_F_A * LANES + l]
                        Fd_a = W[_FD_A * LANES + l]
                        F_b = force(mode, k, c, d_b, dd_b, db_b, ddb_b)
                        ap_b = (Fs - F_b) * ime
                        ay1_b = (-cb1 * n_vy1 - kb * n_y1 - F_b) * im1
                        ay2_b = (-cb2 * n_vy2 - kb * n_y2 + F_b) * im2
                        ddd_b = ap_b + ay1_b - ay2_b - (edd + eldd)
                        Fd_b = force_rate(mode, k, kd, c, cd, d_b, dd_b, ddd_b, db_b, ddb_b, ddd_b + ewdd)
                        hh = h * h / 12.0
                        back = mode == BACK
                        free = mode == FREE
                        lo, hi = _lane_hermite_extrema(F_a, Fd_a, F_b, Fd_b, h)
                        if free:
                            lo = 0.0
                            hi = 0.0
                        elif mode == DRIVE and lo < 0.0:
                            lo = 0.0
                        elif back and hi > 0.0:
                            hi = 0.0
                        on = ok and not free
                        r = (_ST + FORCE_INTEGRAL) * LANES + l
                        W[r] = W[r] + (0.5 * h * (F_a + F_b) + hh * (Fd_a - Fd_b)) if on else W[r]
                        r = (_ST + FORCE_SQUARE_INTEGRAL) * LANES + l
                        W[r] = (W[r] + (0.5 * h * (F_a * F_a + F_b * F_b)
                                         + hh * 2.0 * (F_a * Fd_a - F_b * Fd_b)) if on else W[r])
                        r = (_ST + FORCE_MAX) * LANES + l
                        W[r] = hi if (ok and hi > W[r]) else W[r]
                        r = (_ST + FORCE_MIN) * LANES + l
                        W[r] = lo if (ok and lo < W[r]) else W[r]
                if keep and motion_stats:
                    for l in range(nl):
                        y1 = W[(_Z + Y1) * LANES + l]
                        p = W[(_Z + P) * LANES + l]
                        vy1 = W[(_Z + VY1) * LANES + l]
                        vp = W[(_Z + VP) * LANES + l]
                        n_y1 = W[(_T + Y1) * LANES + l]
                        n_p = W[(_T + P) * LANES + l]
                        n_vy1 = W[(_T + VY1) * LANES + l]
                        n_vp = W[(_T + VP) * LANES + l]
                        ok = W[_LEAVES * LANES + l] == 0.0
                        hh = h * h / 12.0
                        lo, hi = _lane_hermite_extrema(y1, vy1, n_y1, n_vy1, h)
                        ay = hi if hi > -lo else -lo
                        r = (_ST + PINION_ABS_MAX) * LANES + l
                        W[r] = ay if (ok and ay > W[r]) else W[r]
                        r = (_ST + PINION_SQUARE_INTEGRAL) * LANES + l
                        W[r] = (W[r] + (0.5 * h * (y1 * y1 + n_y1 * n_y1)
                                         + hh * 2.0 * (y1 * vy1 - n_y1 * n_vy1)) if ok else W[r])
                        lo, hi = _lane_hermite_extrema(p, vp, n_p, n_vp, h)
                        r = (_ST + TRANSMISSION_ERROR_MAX) * LANES + l
                        W[r] = hi if (ok and hi > W[r]) else W[r]
                        r = (_ST + TRANSMISSION_ERROR_MIN) * LANES + l
                        W[r] = lo if (ok and lo < W[r]) else W[r]
                if keep:
                    for l in range(n_lateral):
                        x1 = W[(_Z + X1) * LANES + l]
                        vx1 = W[(_Z + VX1) * LANES + l]
                        n_x1 = W[(_T + X1) * LANES + l]
                        n_vx1 = W[(_T + VX1) * LANES + l]
                        ok = W[_LEAVES * LANES + l] == 0.0
                        hh = h * h / 12.0
                        r = (_ST + PINION_X_SQUARE_INTEGRAL) * LANES + l
                        W[r] = (W[r] + (0.5 * h * (x1 * x1 + n_x1 * n_x1)
                                         + hh * 2.0 * (x1 * vx1 - n_x1 * n_vx1)) if ok else W[r])
                for m in range(N_STATE):  # the new state of the lanes that stay in their piece
                    for l in range(nl):
                        r = (_Z + m) * LANES + l
                        W[r] = W[(_T + m) * LANES + l] if W[_LEAVES * LANES + l] == 0.0 else W[r]
                # the lanes of real samples: those that pad the last block (copies of its last sample, discarded)
                # are not refined, which would repeat the scalar work of that sample up to LANES - 1 times
                for l in range(min(LANES, n - b * LANES)):
                    if W[_LEAVES * LANES + l] != 0.0:
                        # this lane leaves its piece in the sub-step: redo the sub-step piece by piece (scalar code)
                        i = b * LANES + l
                        for m in range(N_STATE):
                            zbuf[m] = W[(_Z + m) * LANES + l]
                            ztrial[m] = W[(_T + m) * LANES + l]
                        for m in range(N_STATS):
                            st[m] = W[(_ST + m) * LANES + l]
                        for node in range(3):
                            for m in range(N_TABLE_FIELDS):
                                tab3[0, node, m] = tl[((q0 + node) * N_TABLE_FIELDS + m) * LANES + l]
                        mode = refine_substep(zbuf, ztrial, int(W[_MODE * LANES + l]), tab3, 0, 0, h, phase_span[j],
                                              basis0, par[i], keep, st, work)
                        W[_MODE * LANES + l] = mode
                        for m in range(N_STATE):
                            W[(_Z + m) * LANES + l] = zbuf[m]
                        for m in range(N_STATS):
                            W[(_ST + m) * LANES + l] = st[m]
                    elif keep and W[_CROSSES * LANES + l] != 0.0:  # a zero crossing in the step: roots of its cubic
                        r = (_ST + NEGATIVE_TIME) * LANES + l
                        W[r] += h * negative_fraction(W[_CROSS_D0 * LANES + l], W[_CROSS_M0 * LANES + l],
                                                      W[_CROSS_D1 * LANES + l], W[_CROSS_M1 * LANES + l],
                                                      W[_CROSS_LO * LANES + l], W[_CROSS_HI * LANES + l])
        for l in range(LANES):
            i = b * LANES + l
            if i < n:
                hi = W[(_ST + DEFLECTION_MAX) * LANES + l]
                lo = W[(_ST + DEFLECTION_MIN) * LANES + l]
                W[(_ST + DEFLECTION_ABS_MAX) * LANES + l] = hi if hi > -lo else -lo
                for m in range(N_STATS):
                    stats[i, m] = W[(_ST + m) * LANES + l]
                for m in range(N_STATE):
                    z_end[i, m] = W[(_Z + m) * LANES + l]


__all__ = ["simulate_kernel", "lane_blocks", "gather_lane_blocks", "LANES"]


# the compiled kernel also contains the functions and constants of the modules it calls
_numba_cache.bind(simulate_kernel, (_dynamics_events, _dynamics_layout, _dynamics_scalar))
