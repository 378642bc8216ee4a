"""6-DOF lateral-torsional dynamics of the gear pair (spec section 6; paper Eqs 33-36).

Model (spec 6, the consistent reading of [P Eq 33]): y along the line of action,
x perpendicular to it, theta_j vibratory rotations, base radii r_bj.

    delta = r_b1 theta1 - r_b2 theta2 + y1 - y2 - e(t),   F_m = k_m(t) delta + c_m(t) d(delta)/dt
    m1 y1'' + c_b1 y1' + k_b y1 = -F_m,   m2 y2'' + c_b2 y2' + k_b y2 = +F_m
    J1 theta1'' = T1 - r_b1 F_m,          J2 theta2'' = -T2 + r_b2 F_m
    m1 x1'' + c_b1 x1' + k_b x1 = -F_f,   m2 x2'' + c_b2 x2' + k_b x2 = +F_f,  F_f = mu F_m sum_i sgn(s_i - s_P) F_i/F

With T2 = T1 z2/z1 (static balance) the two rotations enter only through
p = r_b1 theta1 - r_b2 theta2, and m_e p'' = T1/r_b1 - F_m with
m_e = J1 J2 / (J1 r_b2^2 + J2 r_b1^2): the rigid-body rotation (zero stiffness)
drops out exactly. The solver integrates (y1, y2, p, x1, x2) and their
velocities; the literal 12-state form is what the solve_ivp cross-check
(:mod:`gearuq.physics.reference`) integrates.

Contact loss (``contact_loss=True``, spec 6 option): the force law has three
pieces (:mod:`._dynamics_scalar`): drive-flank contact F = k delta + c delta' > 0
with delta > 0; free flight F = 0; back-flank contact beyond the clearance
backlash + e_w (the wear removes drive-flank material only, so it widens the
free play), F = k delta_b + c delta_b' < 0 with delta_b = delta + backlash + e_w.
The same k_m(t) and c_m(t) act on both flanks.

Integration: classic RK4 on a grid common to all samples: ``steps_per_mesh``
uniform steps per mesh period, each step that contains a stiffness jump (end
of the double zone) or the pitch-point crossing (friction reversal) split
there, so that no step straddles a discontinuity of the tables (plain RK4
across a jump is only first order). With contact loss, each sub-step of a
sample that switches the force law (a zero crossing of the deflection into
contact, the force reaching zero out of it, the same on the back flank) is
refined for that sample only: split at the switching instants, found to
rounding by Newton's method on the RK4 flow from a bracket on the step's
interpolant, with the force law and damping switched exactly there. All inputs
that are periodic in the mesh phase (k_m, c_m, short-period and wear errors,
friction share) are tabulated at the RK4 stage nodes of one mesh period (and
interpolated quadratically inside a sub-step where an event splits it); the
long-period errors use exact sines. The record starts after ``transient_meshes``
periods: in the linear mesh's exact periodic steady state (:func:`_periodic_state`)
for a sample that keeps contact, else after integrating them from static
equilibrium with the mean stiffness (``initial_state`` of :func:`simulate`). The
record of a sample that keeps clear of the flank's edge is not stepped: it follows
from the steady orbit over one mesh period (:func:`_steady_orbit`), the same to
rounding; for the deflection alone its statistics and spectrum in closed form
(:mod:`._steady_record`), else synthesised by the kernel without RK4 stages.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import Any

import numpy as np
import scipy.fft as sfft
from numpy.typing import ArrayLike, NDArray

from . import _dynamics_layout as layout
from ._dynamics_layout import STATS
from ._steady_record import (
    SteadyRecord,
    closed_form,
    deflection_extrema,
    deflection_integrals,
    long_period_spread,
    record_minimum,
    turns,
)
from .geometry import MeshGeometry
from .params import GearPair, ModelSettings
from .stiffness import MeshStiffness, PhaseGrid, phase_grid

__all__ = [
    "IntegrationGrid",
    "integration_grid",
    "DynamicTables",
    "dynamic_tables",
    "DynamicParameters",
    "dynamic_parameters",
    "DynamicResponse",
    "simulate",
    "natural_frequencies",
    "equivalent_mass",
    "STATS",
]


@dataclass(frozen=True)
class IntegrationGrid:
    """Sub-steps of one mesh period and their RK4 stage nodes.

    Attributes
    ----------
    start, end : (n_sub,) phase at the start and end of each sub-step
    pairs : (n_sub,) tooth pairs in contact during the sub-step (1 or 2)
    friction_sign : (n_sub, 2) sgn(s_i - s_P) of the new / old pair during the sub-step (0 out of contact)
    record : (n_sub,) index of the uniform node at the sub-step start (0..M-1), or -1
    nodes : PhaseGrid of the unique stage nodes
    node_index : (n_sub, 3) index into ``nodes`` of the start, mid and end node of each sub-step
    steps_per_mesh : M
    """

    start: NDArray[np.float64]
    end: NDArray[np.float64]
    pairs: NDArray[np.int8]
    friction_sign: NDArray[np.float64]
    record: NDArray[np.int64]
    nodes: PhaseGrid
    node_index: NDArray[np.int64]
    steps_per_mesh: int

    @property
    def n_sub(self) -> int:
        return self.start.size

    @property
    def uniform_substeps(self) -> NDArray[np.int64]:
        """The sub-step that starts at each uniform node of a mesh period (M,): the record takes its start value."""
        recorded = np.flatnonzero(self.record >= 0)
        out = np.empty(self.steps_per_mesh, dtype=np.int64)
        out[self.record[recorded]] = recorded
        return out


@lru_cache(maxsize=32)
def integration_grid(geometry: MeshGeometry, steps_per_mesh: int) -> IntegrationGrid:
    """Sub-steps of one mesh period: M uniform steps, split at eps - 1 and at the pitch-point crossing."""
    M = int(steps_per_mesh)
    if M < 4:
        raise ValueError(f"steps_per_mesh must be >= 4; got {steps_per_mesh}")
    uniform = np.arange(M + 1) / M
    tol = 1e-12
    cuts: list[float] = []
    for c in (geometry.double_zone_end, geometry.pitch_phase):
        if np.all(np.abs(uniform - c) > tol) and all(abs(c - other) > tol for other in cuts):
            cuts.append(c)
    edges = np.concatenate([uniform, cuts])
    index = np.concatenate([np.arange(M + 1), np.full(len(cuts), -1)])  # uniform node number, -1 for a cut
    order = np.argsort(edges, kind="stable")
    edges, index = edges[order], index[order]
    start = edges[:-1]
    end = edges[1:]
    record = index[:-1].astype(np.int64)
    mid = 0.5 * (start + end)
    pairs = np.where(mid < geometry.double_zone_end, 2, 1).astype(np.int8)
    s_mid = geometry.s_start + mid * geometry.base_pitch
    sign = np.stack([np.sign(s_mid - geometry.s_pitch),
                     np.where(pairs == 2, np.sign(s_mid + geometry.base_pitch - geometry.s_pitch), 0.0)], axis=-1)
    # stage nodes (start, mid, end) per sub-step, de-duplicated by (phase, pairs)
    phases = np.stack([start, mid, end], axis=-1)
    zone = np.repeat(pairs[:, None], 3, axis=1)
    keys = np.stack([np.round(phases, 14).ravel(), zone.ravel().astype(float)], axis=-1)
    uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    first = np.zeros(uniq.shape[0], dtype=np.int64)
    first[inverse[::-1]] = np.arange(inverse.size)[::-1]
    nodes = phase_grid(geometry, np.clip(phases.ravel()[first], 0.0, 1.0), zone.ravel()[first])
    return IntegrationGrid(start, end, pairs, sign, record, nodes, inverse.reshape(-1, 3).astype(np.int64), M)


def equivalent_mass(inertia_pinion: float, inertia_gear: float, base_radius_pinion: float,
                    base_radius_gear: float) -> float:
    """Equivalent torsional mass m_e = J1 J2 / (J1 r_b2^2 + J2 r_b1^2) [kg]."""
    return inertia_pinion * inertia_gear / (inertia_pinion * base_radius_gear**2 + inertia_gear * base_radius_pinion**2)


@dataclass(frozen=True)
class DynamicTables:
    """Per-sample tables over the stage nodes of one mesh period, each (n_samples, n_sub, 3).

    stiffness k_m [N/m] and its time derivative [N/(m s)], damping c_m [N s/m] and its
    derivative, error e_s + e_w [m] with its first and second time derivatives, the
    friction share sum_i sgn(s_i - s_P) F_i / F [-], and the wear error e_w [m] alone
    with its derivatives (the back-flank clearance is backlash + e_w). The derivatives
    serve the integration (error rate) and the cubic Hermite statistics of the record.
    The field names are :data:`gearuq.physics._dynamics_layout.TABLE_FIELDS`.
    """

    stiffness: NDArray[np.float64]
    stiffness_rate: NDArray[np.float64]
    damping: NDArray[np.float64]
    damping_rate: NDArray[np.float64]
    error: NDArray[np.float64]
    error_rate: NDArray[np.float64]
    error_acceleration: NDArray[np.float64]
    friction_share: NDArray[np.float64]
    wear_error: NDArray[np.float64]
    wear_error_rate: NDArray[np.float64]
    wear_error_acceleration: NDArray[np.float64]

    def mean_stiffness(self, grid: IntegrationGrid) -> NDArray[np.float64]:
        """Time average of k_m over the mesh period (Simpson per sub-step), (n_samples,) [N/m]."""
        w = (grid.end - grid.start)[None, :]
        k = self.stiffness
        return np.sum(w * (k[..., 0] + 4.0 * k[..., 1] + k[..., 2]) / 6.0, axis=1)


@dataclass(frozen=True)
class DynamicParameters:
    """Per-sample dynamic parameters, arrays (n_samples,) in SI units."""

    mass_pinion: float
    mass_gear: float
    equivalent_mass: float
    support_stiffness: NDArray[np.float64]
    support_damping_pinion: NDArray[np.float64]
    support_damping_gear: NDArray[np.float64]
    static_force: NDArray[np.float64]  # T1 / r_b1 [N]
    friction_coefficient: NDArray[np.float64]
    backlash: NDArray[np.float64]
    long_sin_pinion: NDArray[np.float64]  # A_l1 cos(phi_1): coefficient of sin(omega1 t)
    long_cos_pinion: NDArray[np.float64]  # A_l1 sin(phi_1)
    long_sin_gear: NDArray[np.float64]
    long_cos_gear: NDArray[np.float64]


def _substep_rate(values: NDArray[np.float64], h: NDArray[np.float64]) -> NDArray[np.float64]:
    """Time derivative at the (start, mid, end) nodes of each sub-step from the quadratic through them (exact for
    quadratics); ``values`` (n, n_sub, 3), ``h`` (n_sub,) sub-step durations [s]."""
    v0, v1, v2 = values[..., 0], values[..., 1], values[..., 2]
    first = np.empty(values.shape)
    first[..., 0] = (-3.0 * v0 + 4.0 * v1 - v2) / h
    first[..., 1] = (v2 - v0) / h
    first[..., 2] = (v0 - 4.0 * v1 + 3.0 * v2) / h
    return first


def _substep_acceleration(values: NDArray[np.float64], h: NDArray[np.float64]) -> NDArray[np.float64]:
    """Second time derivative of that quadratic, the same at the three nodes of a sub-step (a broadcast view)."""
    v0, v1, v2 = values[..., 0], values[..., 1], values[..., 2]
    return np.broadcast_to((4.0 * (v0 - 2.0 * v1 + v2) / h**2)[..., None], values.shape)


def dynamic_tables(geometry: MeshGeometry, grid: IntegrationGrid, mesh: MeshStiffness, wear_error: NDArray[np.float64],
                   values: Mapping[str, NDArray[np.float64]], settings: ModelSettings,
                   equivalent_mass: float) -> DynamicTables:
    """The per-sample tables of the integrator from the TVMS and the wear error at the grid's nodes.

    ``mesh`` and ``wear_error`` (n, n_nodes) [m] are evaluated on ``grid.nodes``; ``values`` holds the
    per-sample ``mesh_damping_ratio``, ``short_period_error`` [m] and ``short_period_error_phase``
    [rad]. Mesh damping c_m = 2 zeta_m sqrt(k_m m_e) with k_m(t) ('time_varying') or its mean
    ('constant') [spec 6]; e_s = A_s sin(2 pi u + phi_s) [P Eq 34].
    """
    idx = grid.node_index
    h = (grid.end - grid.start) / geometry.mesh_frequency
    k = mesh.stiffness[:, idx]  # (n, n_sub, 3)
    k_rate = _substep_rate(k, h)
    zeta = values["mesh_damping_ratio"][:, None, None]
    if settings.mesh_damping == "constant":
        w = (grid.end - grid.start)[None, :]
        k_mean = np.sum(w * (k[..., 0] + 4.0 * k[..., 1] + k[..., 2]) / 6.0, axis=1)
        c = np.broadcast_to(2.0 * zeta * np.sqrt(k_mean * equivalent_mass)[:, None, None], k.shape)
        c_rate = np.zeros_like(k)
    else:
        c = 2.0 * zeta * np.sqrt(k * equivalent_mass)
        c_rate = zeta * np.sqrt(equivalent_mass / k) * k_rate
    u = np.stack([grid.start, 0.5 * (grid.start + grid.end), grid.end], axis=-1)[None]
    A_s = values["short_period_error"][:, None, None]
    phase = 2.0 * np.pi * u + values["short_period_error_phase"][:, None, None]
    sin_phase = np.sin(phase)
    w_m = 2.0 * np.pi * geometry.mesh_frequency
    ew = wear_error[:, idx]
    ew_rate = _substep_rate(ew, h)
    ew_acc = _substep_acceleration(ew, h)
    # the friction share sum_p sign_p * share_p at the nodes of each sub-step (the nodes' shares, NaN where a pair is
    # out of contact, are zeros there), the two pairs added as a sum over them would
    share = np.nan_to_num(mesh.load_share)  # (n, n_nodes, 2)
    sign = grid.friction_sign[None, :, None, :]  # (1, n_sub, 1, 2)
    phi = share[:, idx, 0] * sign[..., 0] + share[:, idx, 1] * sign[..., 1]
    return DynamicTables(
        stiffness=k, stiffness_rate=k_rate, damping=c, damping_rate=c_rate,
        error=A_s * sin_phase + ew,
        error_rate=w_m * A_s * np.cos(phase) + ew_rate,
        error_acceleration=-(w_m**2) * A_s * sin_phase + ew_acc,
        friction_share=phi,
        wear_error=ew, wear_error_rate=ew_rate, wear_error_acceleration=ew_acc,
    )


def dynamic_parameters(pair: GearPair, geometry: MeshGeometry, values: Mapping[str, NDArray[np.float64]],
                       static_force: NDArray[np.float64]) -> DynamicParameters:
    """The per-sample dynamic parameters: support stiffness and damping c_b = 2 zeta_b sqrt(k_b m) [spec 0],
    friction, backlash and the long-period errors e_lj = A_lj sin(omega_j t + phi_j) [P Eq 35]."""
    kb = values["support_stiffness"]
    zb = values["support_damping_ratio"]
    A1, A2 = values["long_period_error_pinion"], values["long_period_error_gear"]
    p1, p2 = values["long_period_error_phase_pinion"], values["long_period_error_phase_gear"]
    return DynamicParameters(
        mass_pinion=pair.mass_pinion, mass_gear=pair.mass_gear,
        equivalent_mass=equivalent_mass(pair.inertia_pinion, pair.inertia_gear, geometry.pinion.base_radius,
                                        geometry.gear.base_radius),
        support_stiffness=kb,
        support_damping_pinion=2.0 * zb * np.sqrt(kb * pair.mass_pinion),
        support_damping_gear=2.0 * zb * np.sqrt(kb * pair.mass_gear),
        static_force=static_force, friction_coefficient=values["friction_coefficient"],
        backlash=values["backlash"], long_sin_pinion=A1 * np.cos(p1), long_cos_pinion=A1 * np.sin(p1),
        long_sin_gear=A2 * np.cos(p2), long_cos_gear=A2 * np.sin(p2),
    )


#: Rows of the record transformed at a time in :meth:`DynamicResponse.fourier`.
_FFT_ROWS = 64


@dataclass(frozen=True)
class DynamicResponse:
    """What the integrator returns for the kept window.

    time : (n_time,) times of the uniform record [s] (M per mesh period)
    deflection : (n_samples, n_time) mesh deflection delta at the uniform nodes [m]
        (at a jump instant, the value just after the jump); the rows of ``steady`` are synthesised when it is
        first read
    mesh_force, pinion_displacement : (n_samples, n_time) or None (only when series are kept)
    stats : dict name -> (n_samples,) continuous-time statistics of the record (names: :data:`STATS`)
    duration : length of the kept window [s]
    sample_rate : M f_m [Hz]
    record : (n_samples, n_time) the deflection as integrated: the rows of ``steady`` are not written
    steady : the samples whose record is held in closed form (:func:`simulate`'s ``record='closed'``), or None
    """

    time: NDArray[np.float64]
    record: NDArray[np.float64] = field(repr=False)
    mesh_force: NDArray[np.float64] | None
    pinion_displacement: NDArray[np.float64] | None
    stats: dict[str, NDArray[np.float64]]
    duration: float
    sample_rate: float
    steady: SteadyRecord | None = None

    @cached_property
    def deflection(self) -> NDArray[np.float64]:
        """The whole record (n_samples, n_time) [m]: ``record`` with the rows of ``steady`` synthesised into it."""
        if self.steady is not None and self.steady.rows.size:
            self.record[self.steady.rows] = self.steady.values()
        return self.record

    def fourier(self, n_bins: int) -> NDArray[np.complex128]:
        """The deflection's Fourier coefficients over the record, c_k = 1/N sum_t delta_t e^(-2 pi i k t / N),
        k = 0 .. n_bins - 1 (bin k <-> k / duration), (n_samples, n_bins): by FFT of the integrated rows, and
        in closed form for those of ``steady`` (:meth:`SteadyRecord.fourier`), whose record is never formed."""
        n, n_time = self.record.shape
        c = np.empty((n, n_bins), dtype=complex)
        rows = np.arange(n)
        if self.steady is not None:
            rows = np.setdiff1d(rows, self.steady.rows)
            c[self.steady.rows] = self.steady.fourier(n_bins)
        for lo in range(0, rows.size, _FFT_ROWS):  # rows at a time: each transform is several times the bins kept
            block = rows[lo:lo + _FFT_ROWS]
            c[block] = sfft.rfft(self.record[block], axis=-1)[:, :n_bins] / n_time
        return c


def _long_period_basis(grid: IntegrationGrid, geometry: MeshGeometry, teeth: int,
                       periods: int | None = None) -> tuple[NDArray, NDArray]:
    """sin and cos of 2 pi (j + u) / z at every stage node for the z mesh periods of one revolution (or the first
    ``periods`` of them), (z or periods, n_sub, 3)."""
    phases = np.stack([grid.start, 0.5 * (grid.start + grid.end), grid.end], axis=-1)
    ang = 2.0 * np.pi * (np.arange(teeth if periods is None else periods)[:, None, None] + phases[None]) / teeth
    return np.sin(ang), np.cos(ang)


def _initial_state(tables: DynamicTables, grid: IntegrationGrid, params: DynamicParameters) -> NDArray[np.float64]:
    """Static equilibrium with the mean mesh stiffness: (n_samples, N_STATE), velocities zero."""
    k_mean = tables.mean_stiffness(grid)
    F = params.static_force
    kb = params.support_stiffness
    delta0 = F / k_mean
    e0 = tables.error[:, 0, 0] + params.long_cos_pinion + params.long_cos_gear  # e_l(0): sin terms vanish
    y1, y2 = -F / kb, F / kb
    z = np.zeros((F.size, layout.N_STATE))
    z[:, layout.Y1], z[:, layout.Y2] = y1, y2
    z[:, layout.P] = delta0 + e0 - y1 + y2
    return z


def _parameter_rows(params: DynamicParameters, geometry: MeshGeometry, n: int) -> NDArray[np.float64]:
    """The per-sample parameter rows (n, N_PARAMETERS) in the order of :data:`._dynamics_layout.PARAMETERS`."""
    constants = {
        "inverse_mass_pinion": 1.0 / params.mass_pinion,
        "inverse_mass_gear": 1.0 / params.mass_gear,
        "inverse_equivalent_mass": 1.0 / params.equivalent_mass,
        "pinion_angular_frequency": 2.0 * np.pi * geometry.pinion_frequency,
        "gear_angular_frequency": 2.0 * np.pi * geometry.gear_frequency,
        "teeth_pinion": float(geometry.pinion.teeth),
        "teeth_gear": float(geometry.gear.teeth),
    }
    rows = np.empty((n, layout.N_PARAMETERS))
    for m, name in enumerate(layout.PARAMETERS):
        value = constants[name] if name in constants else getattr(params, name)
        rows[:, m] = np.broadcast_to(np.asarray(value, dtype=float), (n,))
    return rows


class _Integrator:
    """The integrator (compiled kernel or numpy path) with the batch's grid: ``tables(samples)`` lays out the tables
    of some of the batch's samples, and ``run(tables, rows, par, z0, first, n_tr, n_rec, contact_loss, keep_series)``
    integrates mesh periods ``first`` .. ``n_tr + n_rec`` of one start state per row of ``z0``, with the tables of
    sample ``rows[i]`` of that layout and parameter row ``par[i]``. It returns the record (``into=(uniform,
    out_rows)``: written into those rows of ``uniform`` and returned), the statistics and the end states.
    ``node_states`` (rows, n_sub, N_STATE) is filled with the states at the sub-step starts of mesh period
    ``first``; ``steady`` (:func:`_steady_orbit`'s fields, one row per run row, and the state rows they fill)
    synthesises the steps on the linear mesh instead of integrating them. For the
    kernel, rows must come in blocks of LANES that each repeat a block of the layout's samples (``_replicated``):
    the tables are then shared by the blocks, not copied."""

    def __init__(self, backend: str, fields: list[NDArray[np.float64]], grid_args: tuple[Any, ...], M: int,
                 mesh_period: float, lateral: bool, force_stats: bool, motion_stats: bool) -> None:
        from ._dynamics_numpy import simulate_numpy

        self.fields, self.grid_args, self.M, self.mesh_period = fields, grid_args, M, mesh_period
        self.lateral, self.force_stats, self.motion_stats = lateral, force_stats, motion_stats
        self.integrate: Callable[..., None] = simulate_numpy
        self.lane_blocks: Callable[[list[NDArray[np.float64]]], NDArray[np.float64]] | None = None
        self.gather: Callable[[NDArray[np.float64], NDArray[np.int64]], NDArray[np.float64]] | None = None
        self.lanes = 1
        if backend != "numpy":
            try:
                from ._dynamics_kernel import LANES, gather_lane_blocks, lane_blocks, simulate_kernel
            except ImportError:
                if backend == "numba":
                    raise
            else:  # the kernel takes the number of samples, and the tables and parameters as lane blocks
                self.integrate, self.lane_blocks, self.lanes = simulate_kernel, lane_blocks, LANES
                self.gather = gather_lane_blocks
        self._every: NDArray[np.float64] | None = None
        self.n_sub = int(grid_args[4].shape[0])  # the sub-steps of a mesh period (h_sub's length)

    def tables(self, samples: NDArray[np.int64] | None = None) -> NDArray[np.float64]:
        """The tables of ``samples`` (all, in order, when None): lane blocks for the kernel (those of a subset
        gathered from the batch's in one pass), stacked for numpy."""
        if samples is not None and samples.size == 0:
            return np.empty((0, 0))
        if samples is not None and np.array_equal(samples, np.arange(self.fields[0].shape[0])):
            samples = None  # the whole batch in order: its own layout, not a copy
        if self.lane_blocks is None:
            return np.stack(self.fields if samples is None else [f[samples] for f in self.fields], axis=-1)
        if self._every is None:
            self._every = self.lane_blocks(self.fields)
        if samples is None:
            return self._every
        assert self.gather is not None
        return self.gather(self._every, np.ascontiguousarray(samples, dtype=np.int64))

    def run(self, tables: NDArray[np.float64], rows: NDArray[np.int64], par: NDArray[np.float64],
            z0: NDArray[np.float64], first: int, n_tr: int, n_rec: int, contact_loss: bool, keep_series: bool, *,
            force_stats: bool | None = None,
            into: tuple[NDArray[np.float64], NDArray[np.int64]] | None = None,
            node_states: NDArray[np.float64] | None = None,
            steady: tuple[list[NDArray[np.float64]], NDArray[np.int64]] | None = None) -> tuple[
                NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        n = rows.size
        if into is None:
            uniform, out_rows = np.empty((layout.N_RECORDS if keep_series else 1, n, n_rec * self.M)), np.arange(n)
        else:  # the record of row i straight into row out_rows[i] of the caller's array
            uniform, out_rows = into[0], np.ascontiguousarray(into[1], dtype=np.int64)
        stats = np.full((n, layout.N_STATS), np.nan)
        z_end = np.empty((n, layout.N_STATE))
        if n == 0:
            return uniform, stats, z_end
        nodes = np.empty((0, 1, layout.N_STATE)) if node_states is None else node_states
        if self.lane_blocks is not None:
            tables_in: tuple[Any, ...] = (n, tables, np.ascontiguousarray(rows[::self.lanes] // self.lanes),
                                          self.lane_blocks([column[:, None] for column in par.T]))
            orbit = np.zeros((1, 0)) if steady is None else self.lane_blocks(steady[0])
        else:
            tables_in = (tables[rows],)
            orbit = np.zeros((1, 1, 0)) if steady is None else np.stack(steady[0], axis=-1)
        steady_rows = np.zeros(0, dtype=np.int64) if steady is None else np.ascontiguousarray(steady[1], dtype=np.int64)
        self.integrate(*tables_in, *self.grid_args, np.ascontiguousarray(par), np.ascontiguousarray(z0), int(first),
                       int(n_tr), int(n_rec), self.M, bool(contact_loss), bool(keep_series), self.lateral,
                       self.force_stats if force_stats is None else force_stats, self.motion_stats, out_rows, uniform,
                       stats, z_end, nodes, orbit, steady_rows)
        return uniform, stats, z_end


def _replicated(n: int, copies: int, lanes: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Rows of ``copies`` start states per sample, laid out as the kernel shares tables: for each block of ``lanes``
    samples (the last padded with the last sample), ``copies`` consecutive blocks of them. Returns the sample of each
    row and the copy it is."""
    blocks = -(-n // lanes)
    sample = np.minimum(np.arange(blocks * lanes), n - 1).reshape(blocks, 1, lanes)
    rows = np.broadcast_to(sample, (blocks, copies, lanes)).reshape(-1)
    copy = np.broadcast_to(np.arange(copies)[None, :, None], (blocks, copies, lanes)).reshape(-1)
    return rows, copy


#: The states perturbed for the monodromy matrix: those of the line of action, and those off it when integrated.
_LINE_OF_ACTION = (layout.Y1, layout.Y2, layout.P, layout.VY1, layout.VY2, layout.VP)
_OFF_THE_LINE = (layout.X1, layout.X2, layout.VX1, layout.VX2)
_VELOCITIES = (layout.VY1, layout.VY2, layout.VP, layout.VX1, layout.VX2)
#: A monodromy matrix whose spectral radius is within this of 1 (an undamped mesh: 1 to rounding) has no attracting
#: periodic state to start from.
_MARGINAL = 1e-6
#: Share of its own maximum that a sample's deflection and force keep on its mesh-periodic orbit, above which the
#: record is integrated with the linear law (no checks for a switch of the contact-loss law).
_CLEARANCE = 0.01
#: A record in closed form with contact loss: how far (of its largest value) the deflection and the force must stay
#: above zero for it to be proved never to leave the drive flank.
_NO_SWITCH_MARGIN = 1e-8
#: The statistics of the integrals of delta^k, k = 1 .. 4, and of time and switches off the drive flank.
_DEFLECTION_POWERS = [layout.DEFLECTION_INTEGRAL, layout.DEFLECTION_SQUARE_INTEGRAL, layout.DEFLECTION_CUBE_INTEGRAL,
                      layout.DEFLECTION_FOURTH_INTEGRAL]
_OFF_THE_DRIVE_FLANK = [layout.NEGATIVE_TIME, layout.BACK_CONTACT_TIME, layout.CONTACT_SWITCHES]
_LONG_PERIOD = [layout.LONG_SIN_PINION, layout.LONG_COS_PINION, layout.LONG_SIN_GEAR, layout.LONG_COS_GEAR]
#: The long-period errors' responses are found as differences of one-period runs with and without them, with the
#: errors scaled by this power of two (exact, and undone exactly): the difference is then far larger than the
#: rounding of the states, so the response has its own relative precision. Unscaled, the states' rounding (of the
#: size of the static deflection) would be a fixed pattern of every mesh period of a synthesised record, at the
#: sidebands' very frequencies (a 1-ulp change of the torque moved sidebands by 5e-10, against 1e-10 stepped).
_LONG_PERIOD_GAIN = 2.0 ** 20


def _solve_shifted(phi: NDArray[Any], shift: complex, rhs: NDArray[Any]) -> NDArray[np.complex128]:
    """x with (shift I - Phi) x = rhs per sample, Phi (n, k, k), rhs (n, k): the line-of-action block first and the
    states off it after (they do not act back on it), so that the line of action's values do not depend on whether
    the states off it are integrated (bit for bit)."""
    m = len(_LINE_OF_ACTION)
    a = shift * np.eye(phi.shape[1]) - phi
    x = np.empty(rhs.shape, dtype=complex)
    x[:, :m] = np.linalg.solve(a[:, :m, :m], rhs[:, :m, None])[:, :, 0]
    if phi.shape[1] > m:
        coupled = rhs[:, m:] - (a[:, m:, :m] @ x[:, :m, None])[:, :, 0]
        x[:, m:] = np.linalg.solve(a[:, m:, m:], coupled[:, :, None])[:, :, 0]
    return x


def _lateral_radius(par: NDArray[np.float64], mesh_period: float) -> NDArray[np.float64]:
    """The spectral radius over one mesh period of the motion off the line of action, (n,): two oscillators
    m x'' + c_b x' + k_b x = forcing, each decaying as exp(Re(lambda) T) with the slower root lambda of
    m lambda^2 + c_b lambda + k_b = 0 (1 without support damping)."""
    kb = par[:, layout.SUPPORT_STIFFNESS]
    out = np.zeros(par.shape[0])
    for damping, inverse_mass in ((layout.SUPPORT_DAMPING_PINION, layout.INVERSE_MASS_PINION),
                                  (layout.SUPPORT_DAMPING_GEAR, layout.INVERSE_MASS_GEAR)):
        half = 0.5 * par[:, damping] * par[:, inverse_mass]
        slower = -half + np.sqrt(np.maximum(half * half - kb * par[:, inverse_mass], 0.0))
        out = np.maximum(out, np.exp(slower * mesh_period))
    return out


def _long_period_forcings(par: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    """The long-period coefficients (rows, 4: :data:`_LONG_PERIOD`) of each shaft's error alone and of its quadrature
    (a sin + b cos -> b sin - a cos), the other shaft's zero, for parameter rows ``par``: pinion, pinion quadrature,
    gear, gear quadrature, the order of the one-period runs of :func:`_periodic_state` and :func:`_steady_orbit`."""
    a1, b1, a2, b2 = (par[:, m] for m in _LONG_PERIOD)
    zero = np.zeros(par.shape[0])
    return tuple(np.stack(values, axis=1) for values in ((a1, b1, zero, zero), (b1, -a1, zero, zero),
                                                         (zero, zero, a2, b2), (zero, zero, b2, -a2)))


def _periodic_state(run: _Integrator, tables: NDArray[np.float64], par: NDArray[np.float64],
                    z_static: NDArray[np.float64], teeth: tuple[int, int],
                    record_start: int) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_],
                                                NDArray[np.complex128]]:
    """The linear mesh's exact steady state of the RK4 scheme (n, N_STATE): at the start of a mesh period without
    the long-period errors, and with them at the start of mesh period ``record_start``; whether each sample has
    one that its motion tends to (the spectral radius of the line of action's monodromy matrix below 1: an
    undamped or parametrically unstable mesh has no such state, and starts static); and the amplitudes c(0) of
    the long-period errors' responses of both shafts (n, 2, N_STATE), zero for the samples without one.

    Every input but the long-period errors is periodic in the mesh phase, so one mesh period of the scheme is an
    affine map z -> Phi z + r. Its fixed point follows from one mesh period integrated from the static start z_s
    and one from each perturbed state (the columns of the monodromy matrix Phi): (I - Phi)(z* - z_s) = z(T; z_s) -
    z_s, one small solve per sample (Farkas, Periodic Motions, 1994, ch. 2; Nayfeh & Balachandran, Applied
    Nonlinear Dynamics, 1995, sec. 3.2). A long-period error a sin(w t) + b cos(w t) of a shaft with z teeth is the
    real part of (b - i a) e^(i w t), and w T = 2 pi / z: its steady response is the real part of e^(i w t) c(t)
    with c mesh-periodic, so c(0) = (e^(2 pi i / z) - Phi)^-1 r_w, where r_w is the response over one mesh period
    (from the same start) to that forcing and to its quadrature, less the base run's.
    """
    n = z_static.shape[0]
    states = np.asarray(_LINE_OF_ACTION + (_OFF_THE_LINE if run.lateral else ()))
    k = states.size
    # perturbations of the size of the static displacements (velocities: that per 1/(2 pi f_m)); the map is
    # affine, so the size only sets the rounding
    scale = np.maximum(np.abs(z_static[:, layout.Y1]) + np.abs(z_static[:, layout.P]), 1e-12)
    sizes = scale[:, None] * np.where(np.isin(states, _VELOCITIES), 2.0 * math.pi / run.mesh_period, 1.0)
    copies = 1 + k + 4  # the base, the perturbations, and each shaft's error with its quadrature
    rows, copy = _replicated(n, copies, run.lanes)
    z0 = z_static[rows].copy()
    perturbed = (copy >= 1) & (copy <= k)
    z0[perturbed, states[copy[perturbed] - 1]] += sizes[rows[perturbed], copy[perturbed] - 1]
    long_period = np.zeros((rows.size, 4))
    for c, values in enumerate(_long_period_forcings(par[rows])):
        mine = copy == 1 + k + c
        long_period[mine] = _LONG_PERIOD_GAIN * values[mine]
    p = par[rows].copy()
    p[:, _LONG_PERIOD] = long_period
    _, _, ends = run.run(tables, rows, p, z0, 0, 1, 0, False, False, force_stats=False)
    end = np.empty((n, copies, k))
    end[rows, copy] = ends[:, states]  # the padded lanes repeat the last sample, with the same values
    phi = np.swapaxes(end[:, 1:1 + k] - end[:, :1], 1, 2) / sizes[:, None, :]  # column j: Phi e_j
    m = len(_LINE_OF_ACTION)
    finite = np.all(np.isfinite(phi[:, :m, :m]), axis=(1, 2))
    radius = np.full(n, np.inf)
    radius[finite] = np.max(np.abs(np.linalg.eigvals(phi[finite, :m, :m])), axis=1)
    # the states off the line of action do not act back on it: their radius, that of two damped oscillators, is
    # computed from the parameters, so that the choice is the same whether they are integrated or not
    radius = np.maximum(radius, _lateral_radius(par, run.mesh_period))
    attracting = radius < 1.0 - _MARGINAL
    a = np.flatnonzero(attracting)  # the others keep the static state (I - Phi may be singular for them)
    phi, end = phi[a], end[a]
    z_mesh = z_static.copy()
    z_mesh[a[:, None], states[None, :]] += _solve_shifted(phi, 1.0, end[:, 0] - z_static[a][:, states]).real
    z_record = z_mesh.copy()
    amplitudes = np.zeros((n, 2, layout.N_STATE), dtype=complex)
    for c, z in enumerate(teeth):
        r = ((end[:, 1 + k + 2 * c] - end[:, 0]) + 1j * (end[:, 2 + k + 2 * c] - end[:, 0])) / _LONG_PERIOD_GAIN
        amplitude = _solve_shifted(phi, np.exp(2j * math.pi / z), r)
        amplitudes[a[:, None], c, states[None, :]] = amplitude
        z_record[a[:, None], states[None, :]] += (np.exp(2j * math.pi * (record_start % z) / z) * amplitude).real
    return z_mesh, z_record, attracting, amplitudes


def _relative_coordinate(z: NDArray[np.float64]) -> NDArray[np.float64]:
    """p + y1 - y2 and its rate, (..., 2), of states (..., N_STATE): what the mesh deflection takes of the state."""
    return np.stack([z[..., layout.P] + z[..., layout.Y1] - z[..., layout.Y2],
                     z[..., layout.VP] + z[..., layout.VY1] - z[..., layout.VY2]], axis=-1)


def _steady_orbit(run: _Integrator, tables: NDArray[np.float64], par: NDArray[np.float64],
                  z_mesh: NDArray[np.float64], amplitudes: NDArray[np.complex128],
                  quantities: Callable[[NDArray[np.float64]], NDArray[np.float64]]) -> NDArray[np.float64]:
    """The steady orbit of some samples on the linear mesh, at the start of every sub-step of one mesh period:
    (n, N_STEADY, n_sub, k), the parts of :data:`._dynamics_layout.STEADY` of the k ``quantities`` of the state
    (linear in it; ``tables`` the run's layout of those samples; ``par``, ``z_mesh`` and ``amplitudes`` from
    :func:`_periodic_state`, theirs).

    The scheme is linear on the linear mesh, and every input but the long-period errors is mesh-periodic. So the
    state at node s of mesh period r in the steady state is orbit(s) + Re(e^(2 pi i r / z1) u1(s)) +
    Re(e^(2 pi i r / z2) u2(s)): orbit is one mesh period from the periodic state without the long-period errors,
    and Re u (Im u) one mesh period from it plus Re c(0) (Im c(0)) with a shaft's error (its quadrature), less
    the orbit (both scaled by :data:`_LONG_PERIOD_GAIN`). Five one-period runs give the whole record, which then
    costs the statistics' arithmetic and no RK4 stages: the same record as stepping 120 mesh periods, to rounding
    (Farkas, Periodic Motions, 1994, ch. 2).
    """
    n = z_mesh.shape[0]
    rows, copy = _replicated(n, layout.N_STEADY, run.lanes)
    z0 = z_mesh[rows].copy()
    long_period = np.zeros((rows.size, 4))
    for (part, shaft, imaginary), values in zip(
            ((layout.STEADY_PINION_REAL, 0, False), (layout.STEADY_PINION_IMAGINARY, 0, True),
             (layout.STEADY_GEAR_REAL, 1, False), (layout.STEADY_GEAR_IMAGINARY, 1, True)),
            _long_period_forcings(par[rows]), strict=True):
        mine = copy == part
        c = amplitudes[rows[mine], shaft]
        z0[mine] += _LONG_PERIOD_GAIN * (c.imag if imaginary else c.real)
        long_period[mine] = _LONG_PERIOD_GAIN * values[mine]
    p = par[rows].copy()
    p[:, _LONG_PERIOD] = long_period
    nodes = np.empty((rows.size, run.n_sub, layout.N_STATE))
    run.run(tables, rows, p, z0, 0, 1, 0, False, False, force_stats=False, node_states=nodes)
    measured = quantities(nodes)
    parts = np.empty((n, layout.N_STEADY) + measured.shape[1:])
    parts[rows, copy] = measured  # the padded lanes repeat the last sample, with the same values
    orbit = parts[:, layout.STEADY_ORBIT].copy()
    parts -= orbit[:, None]
    parts /= _LONG_PERIOD_GAIN
    parts[:, layout.STEADY_ORBIT] = orbit
    return parts


def _state_table(parts: NDArray[np.float64], fill: NDArray[np.int64]) -> list[NDArray[np.float64]]:
    """The steady tables that synthesise the state rows ``fill`` from their parts (n, N_STEADY, n_sub, len(fill)):
    the fields (n, n_sub), row-major."""
    return [parts[:, c, :, k] for k in range(fill.size) for c in range(layout.N_STEADY)]


def _deflection_parts(parts: NDArray[np.float64], error: NDArray[np.float64], error_rate: NDArray[np.float64],
                      par: NDArray[np.float64], phases: tuple[NDArray[np.complex128], NDArray[np.complex128]],
                      teeth: tuple[int, int]) -> NDArray[np.complex128]:
    """The steady parts of a record of the deflection alone: per sub-step, the parts (orbit, pinion, gear) of
    delta and delta' at its start and at its end, (n, N_STEADY_DEFLECTION, 3, n_sub) in the order of
    :data:`._dynamics_layout.STEADY_DEFLECTION` (the orbit's real), from the parts of p + y1 - y2 and its rate
    (n, N_STEADY, n_sub, 2: :func:`_relative_coordinate`).

    delta = p + y1 - y2 - (e + e_l), with the error e (and its rate) at the sub-step's start and end nodes of the
    tables (one-sided at a jump) and e_l = Re((b - i a) e^(i omega t)) of each shaft, whose rate is
    Re(i omega (b - i a) e^(i omega t)): at the nodes of the first mesh period that is (b - i a) e^(i phi) with
    ``phases`` e^(i phi) (n_sub, 3) of each shaft with z ``teeth``. The end of the last sub-step is node 0 of the
    next mesh period: the orbit's node 0 and each shaft's response turned by e^(2 pi i / z)."""
    def node_values(which: int) -> NDArray[np.complex128]:
        q = parts[..., which]  # (n, N_STEADY, n_sub)
        nodal = np.empty((q.shape[0], 3, q.shape[2] + 1), dtype=complex)  # orbit, pinion, gear at nodes 0 .. n_sub
        nodal[:, 0, :-1] = q[:, layout.STEADY_ORBIT]
        nodal[:, 1, :-1] = q[:, layout.STEADY_PINION_REAL] + 1j * q[:, layout.STEADY_PINION_IMAGINARY]
        nodal[:, 2, :-1] = q[:, layout.STEADY_GEAR_REAL] + 1j * q[:, layout.STEADY_GEAR_IMAGINARY]
        nodal[:, 0, -1] = nodal[:, 0, 0]
        for shaft, z in ((1, teeth[0]), (2, teeth[1])):
            nodal[:, shaft, -1] = nodal[:, shaft, 0] * np.exp(2j * math.pi / z)
        return nodal

    position, rate = node_values(0), node_values(1)
    a1, b1, a2, b2 = (par[:, m] for m in _LONG_PERIOD)
    w = (par[:, layout.PINION_ANGULAR_FREQUENCY], par[:, layout.GEAR_ANGULAR_FREQUENCY])
    coefficient = ((b1 - 1j * a1)[:, None, None] * phases[0][None],
                   (b2 - 1j * a2)[:, None, None] * phases[1][None])  # e_l's parts at the nodes (n, n_sub, 3)
    fields: dict[int, NDArray[np.complex128]] = {}
    for f, node, end, values, table in (
            (layout.STEADY_DEFLECTION_START, slice(None, -1), 0, position, error),
            (layout.STEADY_DEFLECTION_RATE_START, slice(None, -1), 0, rate, error_rate),
            (layout.STEADY_DEFLECTION_END, slice(1, None), 2, position, error),
            (layout.STEADY_DEFLECTION_RATE_END, slice(1, None), 2, rate, error_rate)):
        rated = f in (layout.STEADY_DEFLECTION_RATE_START, layout.STEADY_DEFLECTION_RATE_END)
        v = values[:, :, node].copy()  # (n, 3, n_sub)
        v[:, 0] -= table[:, :, end]
        for shaft in (1, 2):
            el = coefficient[shaft - 1][:, :, end]
            v[:, shaft] -= 1j * w[shaft - 1][:, None] * el if rated else el
        fields[f] = v
    return np.stack([fields[f] for f in range(layout.N_STEADY_DEFLECTION)], axis=1)


def _deflection_table(parts: NDArray[np.complex128]) -> list[NDArray[np.float64]]:
    """The kernel's steady tables of :func:`_deflection_parts`: the fields (n, n_sub), row-major."""
    table_fields: list[NDArray[np.float64]] = []
    for f in range(layout.N_STEADY_DEFLECTION):
        v = parts[:, f]
        by_part = {layout.STEADY_ORBIT: v[:, 0].real, layout.STEADY_PINION_REAL: v[:, 1].real,
                   layout.STEADY_PINION_IMAGINARY: v[:, 1].imag, layout.STEADY_GEAR_REAL: v[:, 2].real,
                   layout.STEADY_GEAR_IMAGINARY: v[:, 2].imag}
        table_fields.extend(np.ascontiguousarray(by_part[c]) for c in range(layout.N_STEADY))
    return table_fields


def _closed_form_statistics(parts: NDArray[np.complex128], h_sub: NDArray[np.float64], first: int, meshes: int,
                            teeth: tuple[int, int],
                            drive: tuple[NDArray[np.float64], NDArray[np.float64]] | None
                            ) -> tuple[NDArray[np.bool_], NDArray[np.bool_], NDArray[np.float64]]:
    """The deflection's statistics over the record of the samples of ``parts`` (:func:`_deflection_parts`) in
    closed form (:mod:`._steady_record`): which samples it holds for, which are certain to switch the contact-loss
    law, and the statistics (k, N_STATS) of the first, those of the other groups NaN. ``h_sub`` the sub-steps [s],
    as the kernel's.

    On the linear mesh (``drive`` None) it holds where the deflection stays positive: no time in tension. With
    contact loss, ``drive`` the stiffness and damping tables (n, n_sub, 3) of the samples, where it is proved that
    the record never leaves the drive flank, as the kernel's checks would find it (:func:`._dynamics_scalar.mode_of`
    at every sub-step's ends, the deflection's interpolant in between): the record's minimum of the deflection,
    and a lower bound of k delta + c delta' at every node (the orbit's, less |p| + |g| of the force's parts), both
    above :data:`_NO_SWITCH_MARGIN` of their largest values, a margin far above the rounding by which the integrated
    record differs from this one (1e-11). Then the linear law is the drive flank's, and the time off it and the
    switches are zero, as the kernel leaves them. Conversely, a sample whose record on the linear law has the
    deflection's minimum, or the force at a node (every node of every period evaluated), below minus that margin
    leaves the drive flank in it for certain: the checks would find a switch (the integration is the linear law's
    until its first switch)."""
    phases = (turns(first, meshes, teeth[0]), turns(first, meshes, teeth[1]))
    lo, hi = deflection_extrema(parts, h_sub, phases)
    switching = np.zeros(lo.shape, dtype=bool)
    if drive is None:
        done = lo > 0.0
    else:
        stiffness, damping = drive
        ends = ((layout.STEADY_DEFLECTION_START, layout.STEADY_DEFLECTION_RATE_START, 0),
                (layout.STEADY_DEFLECTION_END, layout.STEADY_DEFLECTION_RATE_END, 2))
        # (n, 3, 2 n_sub): the orbit, pinion and gear parts of k delta + c delta' at both ends of every sub-step
        force = np.concatenate([stiffness[:, None, :, node] * parts[:, value]
                                + damping[:, None, :, node] * parts[:, rate] for value, rate, node in ends], axis=-1)
        spread = long_period_spread(force)
        force_low = np.min(force[:, 0].real - spread, axis=1)
        force_scale = np.max(np.abs(force[:, 0].real) + spread, axis=1)
        done = (lo > _NO_SWITCH_MARGIN * hi) & (force_low > _NO_SWITCH_MARGIN * force_scale)
        unproved = np.flatnonzero(~done)
        switching[unproved] = ((lo[unproved] < -_NO_SWITCH_MARGIN * hi[unproved])
                               | (record_minimum(force[unproved], phases)
                                  < -_NO_SWITCH_MARGIN * force_scale[unproved]))
    st = np.full((int(done.sum()), layout.N_STATS), np.nan)
    st[:, layout.DEFLECTION_MAX], st[:, layout.DEFLECTION_MIN] = hi[done], lo[done]
    st[:, layout.DEFLECTION_ABS_MAX] = np.where(hi[done] > -lo[done], hi[done], -lo[done])
    st[:, _DEFLECTION_POWERS] = deflection_integrals(parts[done], h_sub, meshes)
    st[:, _OFF_THE_DRIVE_FLANK] = 0.0
    return done, switching, st


def _batch_integrator(geometry: MeshGeometry, grid: IntegrationGrid, tables: DynamicTables,
                      params: DynamicParameters, backend: str, *, lateral: bool, force_stats: bool = False,
                      motion_stats: bool = False) -> tuple[_Integrator, NDArray[np.float64], NDArray[np.float64]]:
    """The integrator of a batch (its tables and grid), its parameter rows and its static start states."""
    n = tables.stiffness.shape[0]
    fm = geometry.mesh_frequency
    s1, c1 = _long_period_basis(grid, geometry, geometry.pinion.teeth)
    s2, c2 = _long_period_basis(grid, geometry, geometry.gear.teeth)
    shape = tables.stiffness.shape
    fields = [np.broadcast_to(np.asarray(getattr(tables, f), dtype=float), shape).reshape(n, -1)
              for f in layout.TABLE_FIELDS]
    # the tables jump at the start of a sub-step whose start node is not the previous sub-step's end node
    jump = grid.node_index[:, 0] != np.roll(grid.node_index[:, 2], 1)
    run = _Integrator(
        backend, fields,
        (np.ascontiguousarray(s1.reshape(s1.shape[0], -1)), np.ascontiguousarray(c1.reshape(c1.shape[0], -1)),
         np.ascontiguousarray(s2.reshape(s2.shape[0], -1)), np.ascontiguousarray(c2.reshape(c2.shape[0], -1)),
         np.ascontiguousarray((grid.end - grid.start) / fm), np.ascontiguousarray(grid.end - grid.start),
         np.ascontiguousarray(grid.record), np.ascontiguousarray(jump)),
        grid.steps_per_mesh, 1.0 / fm, lateral, force_stats, motion_stats,
    )
    return run, _parameter_rows(params, geometry, n), _initial_state(tables, grid, params)


def simulate(
    geometry: MeshGeometry,
    grid: IntegrationGrid,
    tables: DynamicTables,
    params: DynamicParameters,
    *,
    transient_meshes: int,
    record_meshes: int,
    contact_loss: bool = False,
    keep_series: bool = False,
    statistics: Collection[str] | None = None,
    backend: str = "auto",
    initial_state: str = "periodic",
    record: str = "closed",
) -> DynamicResponse:
    """Integrate the dynamic model for a batch of samples and record the kept window.

    Parameters
    ----------
    geometry, grid : the pair's geometry and the integration grid (:func:`integration_grid`)
    tables : DynamicTables, per-sample tables at the stage nodes
    params : DynamicParameters
    transient_meshes, record_meshes : mesh periods discarded / recorded
    contact_loss : bool
        False (paper): linear mesh, F_m may become negative (tension). True: the
        three-piece law of the module docstring (drive flank, free flight, back
        flank beyond backlash + e_w); the force is never tensile on the drive flank.
    keep_series : bool
        Also record the mesh force and pinion displacement at the uniform nodes.
    statistics : the groups of :data:`._dynamics_layout.STATISTIC_GROUPS` to accumulate (None: every group)
        The deflection's group is always accumulated; the others only when named, and NaN when not (the
        compiled kernel then runs up to 20 % faster). ``lateral`` also integrates the displacements off the
        line of action (x1, x2), driven by the friction force; they feed nothing back into the line of action.
        Leaving a group out leaves every other result bit for bit the same.
    backend : {'auto', 'numba', 'numpy'}
        The compiled kernel, or the plain numpy path vectorised over samples (reference, slow).
    initial_state : {'periodic', 'static'}
        'static': every sample starts from static equilibrium at t = 0 and the record follows
        ``transient_meshes`` periods. 'periodic': a sample whose linear-mesh steady state keeps contact
        starts the record in it (:func:`_periodic_state`, the long-period errors' steady response
        included), which removes the transient's cost and its residual; the others (their periodic orbit
        leaves the flank, their record switches the force law, or they have no attracting periodic state)
        start static, as above. The record is the same window of time either way.
    record : {'closed', 'synthesised', 'integrated'}
        How the record of a sample clear of the flank's edge (with the periodic start; the linear law throughout)
        is made. 'synthesised': from its steady orbit over one mesh period (:func:`_steady_orbit`), step by step
        in the kernel without RK4 stages; 'integrated': RK4 step by step (a cross-check). 'closed' (default): for
        the deflection alone (no series, no other group), its statistics and Fourier coefficients in closed form
        from that orbit (:mod:`._steady_record`; the record itself only when ``deflection`` is read) when the
        pair's phase sums allow it and the deflection stays positive (above 0.5 % of its maximum with contact
        loss), else as 'synthesised'. All three give the same record and statistics to rounding; 'closed' and
        'synthesised' give the same extrema and record bit for bit.
    """
    if backend not in ("auto", "numba", "numpy"):
        raise ValueError(f"backend must be one of 'auto', 'numba', 'numpy'; got {backend!r}")
    if record not in ("closed", "synthesised", "integrated"):
        raise ValueError(f"record must be one of 'closed', 'synthesised', 'integrated'; got {record!r}")
    if initial_state not in ("periodic", "static"):
        raise ValueError(f"initial_state must be 'periodic' or 'static'; got {initial_state!r}")
    if transient_meshes < 0 or record_meshes < 1:
        raise ValueError("transient_meshes must be >= 0 and record_meshes >= 1")
    groups = set(layout.STATISTIC_GROUPS) if statistics is None else {"deflection", *statistics}
    if not groups <= set(layout.STATISTIC_GROUPS):
        raise ValueError(f"statistics must name groups of {sorted(layout.STATISTIC_GROUPS)}; got {sorted(groups)}")
    n = tables.stiffness.shape[0]
    M = grid.steps_per_mesh
    fm = geometry.mesh_frequency
    n_time = record_meshes * M
    uniform = np.empty((layout.N_RECORDS if keep_series else 1, n, n_time))  # every column is written
    stats = np.full((n, layout.N_STATS), np.nan)
    run, par, z_static = _batch_integrator(geometry, grid, tables, params, backend, lateral="lateral" in groups,
                                           force_stats="force" in groups, motion_stats="motion" in groups)
    everyone = np.arange(n)
    static = everyone
    synthesised: SteadyRecord | None = None
    if initial_state == "periodic":
        batch = run.tables()
        teeth = (geometry.pinion.teeth, geometry.gear.teeth)
        z_mesh, z_record, attracting, amplitudes = _periodic_state(run, batch, par, z_static, teeth, transient_meshes)
        lasting = clear = np.flatnonzero(attracting)
        deflection_alone = groups == {"deflection"} and not keep_series
        # the deflection alone: its record's statistics and spectrum in closed form from the steady orbit
        in_closed_form = record == "closed" and deflection_alone and closed_form(teeth, record_meshes)
        if contact_loss:  # the samples whose mesh-periodic orbit (linear mesh) keeps a positive deflection
            quiet = par.copy()
            quiet[:, _LONG_PERIOD] = 0.0
            orbit = run.run(batch, everyone, quiet, z_mesh, 0, 0, 1, False, False, force_stats=True)[1]
            lasting = np.flatnonzero(attracting & (orbit[:, layout.DEFLECTION_MIN] > 0.0))
            # those far from the flank's edge (the long-period errors move delta by about 1e-4 of it) cannot switch
            # the law in the record: they skip the checks, with the linear law, which is the drive flank's
            o = orbit[lasting]
            far = ((o[:, layout.DEFLECTION_MIN] > _CLEARANCE * o[:, layout.DEFLECTION_MAX])
                   & (o[:, layout.FORCE_MIN] > _CLEARANCE * o[:, layout.FORCE_MAX]))
            clear = lasting[far]
            if in_closed_form:  # near the edge too: each is proved free of a switch in closed form, or checked below
                clear = lasting
        # each run writes its records straight into the samples' rows of ``uniform``; a sample that a later run
        # takes over (it came near the edge, or switched the law) is written again there, and the static run is last
        closed = np.zeros(0, dtype=np.int64)  # the samples whose record is in closed form
        if clear.size:
            steady = None
            if record != "integrated":
                at = (run, run.tables(clear), par[clear], z_mesh[clear], amplitudes[clear])  # their steady orbits
                if deflection_alone:  # a table of the deflection alone
                    # e^(i phi) at the stage nodes of the first mesh period (the kernel's basis has every period)
                    phases = tuple(c[0] + 1j * s[0] for s, c in (_long_period_basis(grid, geometry, z, periods=1)
                                                                for z in teeth))
                    error = np.broadcast_to(tables.error, tables.stiffness.shape)[clear]
                    error_rate = np.broadcast_to(tables.error_rate, tables.stiffness.shape)[clear]
                    parts = _deflection_parts(_steady_orbit(*at, _relative_coordinate), error, error_rate,
                                              par[clear], (phases[0], phases[1]), teeth)
                    if in_closed_form:
                        drive = ((tables.stiffness[clear],
                                  np.broadcast_to(tables.damping, tables.stiffness.shape)[clear])
                                 if contact_loss else None)
                        done, switching, st = _closed_form_statistics(parts, (grid.end - grid.start) / fm,
                                                                      transient_meshes, record_meshes, teeth, drive)
                        # certain to switch the law in the record: no checked run from the periodic start (its
                        # switch would send them to the static start below anyway, bit for bit as now)
                        lasting = np.setdiff1d(lasting, clear[switching])
                        stats[clear[done]] = st
                        closed = clear[done]
                        synthesised = SteadyRecord(closed, parts[done][:, layout.STEADY_DEFLECTION_START][
                            ..., grid.uniform_substeps], transient_meshes, record_meshes, teeth)
                        # with contact loss, the others may switch the law: integrated with the checks, below
                        keep_clear = np.zeros(clear.size, dtype=bool) if contact_loss else ~done
                        parts, clear = parts[keep_clear], clear[keep_clear]
                    steady = (_deflection_table(parts), np.zeros(0, dtype=np.int64))
                else:
                    fill = np.asarray(_LINE_OF_ACTION + (_OFF_THE_LINE if run.lateral else ()))
                    steady = (_state_table(_steady_orbit(*at, lambda z: z[..., fill]), fill), fill)
        if clear.size:
            st = run.run(run.tables(clear), np.arange(clear.size), par[clear], z_record[clear], transient_meshes,
                         transient_meshes, record_meshes, False, keep_series, into=(uniform, clear),
                         steady=steady)[1]
            inside = np.ones(clear.size, dtype=bool)
            if contact_loss:  # a sample that came near the edge after all is integrated with the checks below
                inside = st[:, layout.DEFLECTION_MIN] > 0.5 * _CLEARANCE * st[:, layout.DEFLECTION_MAX]
            stats[clear[inside]] = st[inside]
            clear = clear[inside]
        clear = np.concatenate([closed, clear])
        if contact_loss:
            lasting = np.setdiff1d(lasting, clear)
            st = run.run(run.tables(lasting), np.arange(lasting.size), par[lasting], z_record[lasting],
                         transient_meshes, transient_meshes, record_meshes, True, keep_series,
                         into=(uniform, lasting))[1]
            # the long-period errors could still take a sample off its flank in the record: it starts static, below
            kept = st[:, layout.CONTACT_SWITCHES] == 0
            stats[lasting[kept]] = st[kept]
            lasting = np.concatenate([clear, lasting[kept]])
        else:
            lasting = clear
        static = np.setdiff1d(everyone, lasting)
    if static.size:
        stats[static] = run.run(run.tables(static), np.arange(static.size), par[static], z_static[static], 0,
                                transient_meshes, record_meshes, contact_loss, keep_series, into=(uniform, static))[1]
    for group, names in layout.STATISTIC_GROUPS.items():
        if group not in groups:
            stats[:, [STATS.index(name) for name in names]] = np.nan
    time = (transient_meshes + np.arange(n_time) / M) / fm
    return DynamicResponse(
        time=time,
        record=uniform[layout.RECORD_DEFLECTION],
        mesh_force=uniform[layout.RECORD_MESH_FORCE] if keep_series else None,
        pinion_displacement=uniform[layout.RECORD_PINION_DISPLACEMENT] if keep_series else None,
        stats={name: stats[:, m] for m, name in enumerate(STATS)},
        duration=record_meshes / fm,
        sample_rate=M * fm,
        steady=synthesised,
    )


def natural_frequencies(mass_pinion: float, mass_gear: float, equivalent_mass: float, mesh_stiffness: ArrayLike,
                        support_stiffness: ArrayLike) -> NDArray[np.float64]:
    """Undamped natural frequencies of the (y1, y2, p) subsystem with a constant mesh stiffness [Hz], ascending.

    Returns (n_samples, 3). The x modes are sqrt(k_b/m_j)/(2 pi); the rigid-body
    rotation has been removed by the p coordinate.
    """
    k = np.atleast_1d(np.asarray(mesh_stiffness, dtype=float))
    kb = np.broadcast_to(np.asarray(support_stiffness, dtype=float), k.shape)
    Mi = np.array([1.0 / mass_pinion, 1.0 / mass_gear, 1.0 / equivalent_mass])
    K = np.zeros(k.shape + (3, 3))
    # F_m = k (p + y1 - y2): force -F_m on y1, +F_m on y2, -F_m on p
    c = np.array([1.0, -1.0, 1.0])
    K[:] = k[:, None, None] * np.outer(c, c)
    K[:, 0, 0] += kb
    K[:, 1, 1] += kb
    Msq = np.sqrt(Mi)
    A = Msq[:, None] * K * Msq[None, :]
    w2 = np.linalg.eigvalsh(A)
    return np.sqrt(np.maximum(w2, 0.0)) / (2.0 * math.pi)
