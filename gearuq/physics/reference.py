"""Independent reference solution of the dynamics with scipy's ``solve_ivp`` (slow; for tests and benchmarks).

It integrates the literal 12-state 6-DOF form of [P Eq 33] (x, y, theta of both
gears, with the torques T1 and T2 = T1 z2/z1, rigid-body rotation included),
one sample at a time, piece by piece between the stiffness switching instants
and the pitch-point crossings. The mesh stiffness, load shares and wear
profile error come from cubic splines per contact zone through a fine phase
grid of their own (not the RK4 stage nodes of :mod:`gearuq.physics.dynamics`).

With contact loss, the force law of :mod:`gearuq.physics._dynamics_scalar` (drive
flank, free flight, back flank beyond backlash + e_w) is switched at terminal
``solve_ivp`` events on the same switching functions g_A and g_D, located by the
solver's root finding on its own dense output, and the integration restarts
there with the new law; the zero crossings of the deflection in free flight are
non-terminal events, which give the time with negative deflection exactly.

This is also "the naive way" a researcher would write (``method='RK45'``,
``rtol=1e-6``) against which the benchmarks measure the batched solver.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq

from ._dynamics_layout import BACK, DRIVE, FREE, LINEAR
from .dynamics import equivalent_mass
from .geometry import MeshGeometry, mesh_geometry
from .inputs import resolve_inputs
from .params import ModelConfig
from .stiffness import mesh_stiffness, phase_grid
from .surface import wear_roughness
from .wear import tooth_wear

__all__ = ["ReferenceResponse", "reference_response"]

#: Dense-output points per mesh period at which the extrema of the record are sampled (0.6 us at 800 Hz).
DENSE_POINTS_PER_MESH = 2048
#: Switches of the force law within one piece between table jumps at most (a grazing contact ends the loop).
MAX_SWITCHES_PER_PIECE = 64


@dataclass(frozen=True)
class ReferenceResponse:
    """Deflection delta(t) [m] and mesh force [N] at the requested times [s], and statistics of the record.

    ``max_abs``, ``mean`` and ``rms`` of delta over the record window are continuous-time values: the
    integrals are extra states of the ODE, the maxima come from the dense output (``DENSE_POINTS_PER_MESH``
    per mesh period plus both one-sided ends of every piece). ``negative_fraction`` is the share of the
    record with delta < 0, ``back_contact_fraction`` the share in back-flank contact, ``switches`` the
    number of switches of the force law in the record (both 0 for the linear mesh).
    """

    time: NDArray[np.float64]
    deflection: NDArray[np.float64]
    mesh_force: NDArray[np.float64]
    max_abs: float
    mean: float
    rms: float
    force_max: float
    force_min: float
    negative_fraction: float
    back_contact_fraction: float
    switches: int
    rhs_evaluations: int


def _wear_model(config: ModelConfig, values: Mapping[str, NDArray[np.float64]], geo: MeshGeometry,
                phase: NDArray[np.float64], pairs: int) -> tuple[Any, NDArray[np.float64]]:
    """Mesh stiffness and the total wear depth of each pair in contact (n_phase, 2) at the given phases."""
    s = config.settings
    grid = phase_grid(geo, phase, np.full(phase.size, pairs))
    mesh = mesh_stiffness(geo, grid, torque=values["torque"], D=values["D"], G=values["G"],
                          hardness=values["hardness"], kappa_c=values["kappa_c"],
                          coupling_factor=values["coupling_factor"], contact_mode=s.contact_mode,
                          coupling=s.coupling, gamma=s.wm_gamma)
    wear = tooth_wear(geo, mesh, meshing_count=values["meshing_count"], rms_roughness=wear_roughness(config, values),
                      pressure_viscosity=values["pressure_viscosity"], gear_meshing=s.gear_meshing,
                      update_steps=s.wear_update_steps)
    return mesh, wear.total_depth[0]


def _least_worn_switches(config: ModelConfig, values: Mapping[str, NDArray[np.float64]], geo: MeshGeometry,
                         n_fine: int) -> list[float]:
    """Phases in the double zone where the least-worn pair changes: e_w = min over the pairs has a kink there."""
    u_e = geo.double_zone_end
    u = np.linspace(0.0, u_e, n_fine)
    diff = np.diff(_wear_model(config, values, geo, u, 2)[1], axis=-1)[:, 0]
    roots = []
    for j in np.nonzero(np.sign(diff[:-1]) * np.sign(diff[1:]) < 0.0)[0]:
        def gap(x: float) -> float:
            return float(np.diff(_wear_model(config, values, geo, np.array([x]), 2)[1], axis=-1)[0, 0])

        roots.append(float(brentq(gap, u[j], u[j + 1], xtol=1e-15)))
    return roots


def _piece_splines(config: ModelConfig, values: Mapping[str, NDArray[np.float64]],
                   n_fine: int) -> tuple[MeshGeometry, list[float], list[tuple[float, float, int, Any, Any]]]:
    """Cubic splines of (k_m, e_w, load shares) over each piece of the mesh period between the cuts: the zone
    edge, the pitch point (the sliding, hence the wear, has a kink there) and the phases where the least-worn
    pair changes (e_w = min over pairs has a kink there), so that every spline is of a smooth function."""
    geo = mesh_geometry(config.pair)
    u_e = geo.double_zone_end
    cuts = sorted({0.0, u_e, geo.pitch_phase, 1.0, *_least_worn_switches(config, values, geo, n_fine)})
    pieces = []
    for lo, hi in zip(cuts[:-1], cuts[1:], strict=True):
        pairs = 2 if 0.5 * (lo + hi) < u_e else 1
        n = max(16, int(math.ceil(2 * n_fine * (hi - lo))))
        u = np.linspace(lo, hi, n)
        mesh, depth = _wear_model(config, values, geo, u, pairs)
        share = np.nan_to_num(mesh.load_share[0])
        ys = np.stack([mesh.stiffness[0], np.nanmin(depth, axis=-1), share[:, 0], share[:, 1]], axis=-1)
        spline = CubicSpline(u, ys, axis=0)
        pieces.append((lo, hi, pairs, spline, spline.derivative()))
    return geo, cuts, pieces


def _event(func: Callable[..., float], terminal: bool, direction: float) -> Callable[..., float]:
    """``func`` marked as a ``solve_ivp`` event (its ``terminal`` and ``direction`` attributes)."""
    func.__dict__.update(terminal=terminal, direction=direction)
    return func


def _deflection_on(kinematics: Callable[..., tuple[Any, ...]], zone: tuple[Any, ...], period: int, sol: Any,
                   t: NDArray[np.float64]) -> NDArray[np.float64]:
    """delta at the times ``t`` on the dense output ``sol.sol`` of one solve_ivp segment."""
    return np.asarray(kinematics(zone, period, t, sol.sol(t))[0])


def _segment_negative_time(t_start: float, t_end: float, crossings: NDArray[np.float64],
                           deflection_at: Callable[[NDArray[np.float64]], NDArray[np.float64]]) -> float:
    """Time with delta < 0 on [t_start, t_end], from its zero crossings and the sign between them."""
    edges = np.unique(np.concatenate([[t_start], crossings[(crossings > t_start) & (crossings < t_end)], [t_end]]))
    if edges.size < 2:
        return 0.0
    mids = 0.5 * (edges[:-1] + edges[1:])
    return float(np.sum(np.diff(edges)[deflection_at(mids) < 0.0]))


def _first_switch_on_dense_output(sol: Any, mode: int, t_start: float, t_end: float, density: float,
                                  kinematics: Callable[[Any, Any], tuple[Any, ...]]) -> tuple[float, bool] | None:
    """The first instant in (t_start, t_end) where the state leaves the piece ``mode`` of the force law, on the
    dense output sampled ``density`` times per second and refined by Brent's method; None if there is none.
    Returns (instant, True if the switch is into drive-flank contact)."""
    tt = np.linspace(t_start, t_end, max(3, int(math.ceil((t_end - t_start) * density)) + 1))

    def switching(s: Any) -> tuple[Any, Any]:
        d, dd, db, ddb, k, c, _, _ = kinematics(s, sol.sol(s))
        return np.minimum(d, d + c / k * dd), np.maximum(db, db + c / k * ddb)

    g_drive, g_back = switching(tt)
    if mode == FREE:
        leave = (g_drive > 0.0) | (g_back < 0.0)
    elif mode == DRIVE:
        leave = g_drive <= 0.0
    else:
        leave = g_back >= 0.0
    leave[0] = leave[-1] = False  # the start is a switch or a piece boundary, the end is solve_ivp's own event
    if not leave.any():
        return None
    j = int(np.argmax(leave))
    into_drive = bool(mode == FREE and g_drive[j] > 0.0)
    use_drive = into_drive or mode == DRIVE
    def g(s: float) -> float:
        return float(switching(np.array([s]))[0 if use_drive else 1][0])

    g_left = g(tt[j - 1])
    if (g_left > 0.0) == (g(tt[j]) > 0.0):  # only at the start, by rounding (|g| ~ 1e-19 m): switch there
        return float(tt[j - 1]), into_drive
    return float(brentq(g, tt[j - 1], tt[j], xtol=1e-20, rtol=4.0 * np.finfo(float).eps)), into_drive


def reference_response(
    config: ModelConfig,
    inputs: Mapping[str, Any],
    *,
    times: NDArray[np.float64] | None = None,
    method: str = "DOP853",
    rtol: float = 1e-10,
    atol: float = 1e-12,
    n_fine: int = 401,
    dense_points: int = DENSE_POINTS_PER_MESH,
) -> ReferenceResponse:
    """Integrate one sample (``inputs`` of length 1) with ``solve_ivp``.

    The model is that of :func:`gearuq.physics.chain.evaluate_chain`, linear mesh or contact loss
    as ``config.settings.contact_loss`` says, with its transient and record lengths. Starts from the
    same static equilibrium at t = 0; delta and the mesh force are also sampled at ``times``
    (increasing, within the simulated span). ``atol`` is the absolute tolerance on displacements
    [m]; rotations, velocities and the running integrals get tolerances scaled from it.
    ``dense_points`` per mesh period sample the extrema.
    """
    values = resolve_inputs(config, inputs)
    if values["torque"].size != 1:
        raise ValueError("reference_response integrates one sample at a time")
    contact_loss = config.settings.contact_loss
    geo, cuts, zones = _piece_splines(config, values, n_fine)
    pair = config.pair
    v = {k: float(a[0]) for k, a in values.items() if np.ndim(a) and a.dtype.kind == "f"}
    rb1, rb2 = geo.pinion.base_radius, geo.gear.base_radius
    m1, m2, J1, J2 = pair.mass_pinion, pair.mass_gear, pair.inertia_pinion, pair.inertia_gear
    m_e = equivalent_mass(J1, J2, rb1, rb2)
    kb = v["support_stiffness"]
    cb1 = 2.0 * v["support_damping_ratio"] * math.sqrt(kb * m1)
    cb2 = 2.0 * v["support_damping_ratio"] * math.sqrt(kb * m2)
    T1 = v["torque"]
    T2 = T1 * geo.gear.teeth / geo.pinion.teeth
    F_static = T1 / rb1
    fm, w1, w2 = geo.mesh_frequency, 2 * math.pi * geo.pinion_frequency, 2 * math.pi * geo.gear_frequency
    zeta = v["mesh_damping_ratio"]
    A_s, ph_s = v["short_period_error"], v["short_period_error_phase"]
    A1, A2 = v["long_period_error_pinion"], v["long_period_error_gear"]
    p1, p2 = v["long_period_error_phase_pinion"], v["long_period_error_phase_gear"]
    mu = v["friction_coefficient"]
    backlash = v["backlash"]
    constant_damping = config.settings.mesh_damping == "constant"
    k_mean = sum(float(sp.integrate(lo, hi)[0]) for lo, hi, _, sp, _ in zones)
    c_const = 2.0 * zeta * math.sqrt(k_mean * m_e)

    def kinematics(zone: tuple[Any, ...], period: int, t: Any, z: Any) -> tuple[Any, ...]:
        """(d, dd, db, ddb, k, c, friction shares) at the times t (array), states z (14, n)."""
        lo, hi, _, sp, dsp = zone
        u = np.clip(fm * t - period, lo, hi)
        k, ew, sh1, sh2 = np.moveaxis(sp(u), -1, 0)
        ew_rate = dsp(u)[..., 1] * fm
        arg = 2.0 * math.pi * fm * t + ph_s
        e = A_s * np.sin(arg) + A1 * np.sin(w1 * t + p1) + A2 * np.sin(w2 * t + p2) + ew
        ed = (2.0 * math.pi * fm * A_s * np.cos(arg) + w1 * A1 * np.cos(w1 * t + p1)
              + w2 * A2 * np.cos(w2 * t + p2) + ew_rate)
        d = rb1 * z[2] - rb2 * z[5] + z[1] - z[4] - e
        dd = rb1 * z[8] - rb2 * z[11] + z[7] - z[10] - ed
        c = c_const if constant_damping else 2.0 * zeta * np.sqrt(k * m_e)
        return d, dd, d + (backlash + ew), dd + ew_rate, k, c, sh1, sh2

    def kinematics_at(zone: tuple[Any, ...], period: int, t: float, z: NDArray[np.float64]) -> tuple[float, ...]:
        """:func:`kinematics` at one time, in scalar arithmetic (the right-hand side's hot path)."""
        lo, hi, _, sp, dsp = zone
        u = min(max(fm * t - period, lo), hi)
        k, ew, sh1, sh2 = (float(x) for x in sp(u))
        ew_rate = float(dsp(u)[1]) * fm
        arg = 2.0 * math.pi * fm * t + ph_s
        e = A_s * math.sin(arg) + A1 * math.sin(w1 * t + p1) + A2 * math.sin(w2 * t + p2) + ew
        ed = (2.0 * math.pi * fm * A_s * math.cos(arg) + w1 * A1 * math.cos(w1 * t + p1)
              + w2 * A2 * math.cos(w2 * t + p2) + ew_rate)
        d = rb1 * z[2] - rb2 * z[5] + z[1] - z[4] - e
        dd = rb1 * z[8] - rb2 * z[11] + z[7] - z[10] - ed
        c = c_const if constant_damping else 2.0 * zeta * math.sqrt(k * m_e)
        return d, dd, d + (backlash + ew), dd + ew_rate, k, c, sh1, sh2

    def force(mode: int, k: Any, c: Any, d: Any, dd: Any, db: Any, ddb: Any) -> Any:
        if mode in (LINEAR, DRIVE):
            return k * d + c * dd
        if mode == BACK:
            return k * db + c * ddb
        return 0.0 * d

    def mode_of(d: float, dd: float, db: float, ddb: float, k: float, c: float) -> int:
        if d > 0.0 and k * d + c * dd > 0.0:
            return DRIVE
        if db < 0.0 and k * db + c * ddb < 0.0:
            return BACK
        return FREE

    counter = [0]

    def make_rhs(mode: int, period: int, zone: tuple[Any, ...],
                 signs: tuple[float, float]) -> Callable[[float, NDArray[np.float64]], list[float]]:
        def rhs(t: float, z: NDArray[np.float64]) -> list[float]:
            counter[0] += 1
            d, dd, db, ddb, k, c, sh1, sh2 = kinematics_at(zone, period, t, z)
            F = force(mode, k, c, d, dd, db, ddb)
            Ff = mu * F * (signs[0] * sh1 + signs[1] * sh2)
            _, _, _, _, _, _, vx1, vy1, vth1, vx2, vy2, vth2 = z[:12]
            return [vx1, vy1, vth1, vx2, vy2, vth2,
                    (-cb1 * vx1 - kb * z[0] - Ff) / m1,
                    (-cb1 * vy1 - kb * z[1] - F) / m1,
                    (T1 - rb1 * F) / J1,
                    (-cb2 * vx2 - kb * z[3] + Ff) / m2,
                    (-cb2 * vy2 - kb * z[4] + F) / m2,
                    (-T2 + rb2 * F) / J2,
                    d * 1e6, (d * 1e6) ** 2]  # running integrals (scaled to um) of delta and delta^2

        return rhs

    def make_events(mode: int, period: int, zone: tuple[Any, ...]) -> list[Callable[..., float]]:
        """Terminal events on g_A / g_D that leave the piece ``mode``, then a non-terminal one on delta."""

        def g_drive(t: float, z: NDArray[np.float64]) -> float:
            d, dd, _, _, k, c, _, _ = kinematics_at(zone, period, t, z)
            return min(d, d + c / k * dd)

        def g_back(t: float, z: NDArray[np.float64]) -> float:
            _, _, db, ddb, k, c, _, _ = kinematics_at(zone, period, t, z)
            return max(db, db + c / k * ddb)

        def crossing(t: float, z: NDArray[np.float64]) -> float:
            return kinematics_at(zone, period, t, z)[0]

        if mode == FREE:
            return [_event(g_drive, True, 1.0), _event(g_back, True, -1.0), _event(crossing, False, 0.0)]
        if mode == DRIVE:
            return [_event(g_drive, True, -1.0), _event(crossing, False, 0.0)]
        if mode == BACK:
            return [_event(g_back, True, 1.0), _event(crossing, False, 0.0)]
        return [_event(crossing, False, 0.0)]

    # static equilibrium start, as the batched solver
    d0 = kinematics_at(zones[0], 0, 0.0, np.zeros(14))[0]  # = -e(0) for a zero state
    y1, y2 = -F_static / kb, F_static / kb
    z = np.zeros(14)
    z[1], z[4] = y1, y2
    z[2] = (F_static / k_mean - d0 - y1 + y2) / rb1
    n_tr = config.settings.transient_meshes
    n_total = n_tr + geo.hunting_meshes * config.settings.record_hunting_periods
    times = np.zeros(0) if times is None else np.asarray(times, dtype=float)
    out_d = np.full(times.size, np.nan)
    out_f = np.full(times.size, np.nan)
    # displacements [m], rotations [rad] ~ displacement / r_b, velocities ~ displacement x 1e4 1/s,
    # running integrals in um s and um^2 s
    atol_vector = atol * np.array([1.0, 1.0, 100.0, 1.0, 1.0, 100.0, 1e4, 1e4, 1e6, 1e4, 1e4, 1e6, 1e3, 1e3])
    peak, f_max, f_min, negative, back, switches = 0.0, -math.inf, math.inf, 0.0, 0.0, 0
    mode = DRIVE if contact_loss else LINEAR
    for period in range(n_total):
        keep = period >= n_tr
        if period == n_tr:
            z[12:] = 0.0  # start the record's integrals
        for zone in zones:
            a, b = zone[0], zone[1]
            t, t1 = (period + a) / fm, (period + b) / fm
            mid = 0.5 * (a + b)
            s_mid = geo.s_start + mid * geo.base_pitch
            signs = (math.copysign(1.0, s_mid - geo.s_pitch),
                     math.copysign(1.0, s_mid + geo.base_pitch - geo.s_pitch) if zone[2] == 2 else 0.0)
            if contact_loss:  # the tables may jump here: which piece of the law is the state in?
                new = mode_of(*kinematics_at(zone, period, t, z)[:6])
                switches += int(keep and new != mode)
                mode = new
            for _ in range(MAX_SWITCHES_PER_PIECE):
                sol = solve_ivp(make_rhs(mode, period, zone, signs), (t, t1), z, method=method, rtol=rtol,
                                atol=atol_vector, dense_output=True, events=make_events(mode, period, zone))
                if sol.status < 0:
                    raise RuntimeError(f"solve_ivp failed at t = {t}: {sol.message}")
                t_end = float(sol.t[-1])
                z_end = sol.y[:, -1]
                switched = sol.status == 1
                to_drive = switched and mode == FREE and sol.t_events[0].size > 0
                if mode != LINEAR and t_end > t:
                    # solve_ivp sees a sign change only between its own steps: a contact or a flight shorter
                    # than a step (and starting at a switch) is found on the dense output instead
                    missed = _first_switch_on_dense_output(sol, mode, t, t_end, fm * dense_points,
                                                           functools.partial(kinematics, zone, period))
                    if missed is not None:
                        t_end, to_drive = missed
                        z_end = sol.sol(t_end)
                        switched = True
                if keep and t_end > t:
                    n_pts = max(2, int(math.ceil((t_end - t) * fm * dense_points)) + 1)
                    tt = np.linspace(t, t_end, n_pts)
                    zz = sol.sol(tt)
                    zz[:, 0], zz[:, -1] = sol.y[:, 0], z_end
                    d, dd, db, ddb, k, c, _, _ = kinematics(zone, period, tt, zz)
                    F = force(mode, k, c, d, dd, db, ddb)
                    peak = max(peak, float(np.max(np.abs(d))))
                    f_max, f_min = max(f_max, float(np.max(F))), min(f_min, float(np.min(F)))
                    if mode == BACK:
                        negative += t_end - t
                        back += t_end - t
                    elif mode != DRIVE:
                        negative += _segment_negative_time(t, t_end, sol.t_events[-1],
                                                           functools.partial(_deflection_on, kinematics, zone,
                                                                             period, sol))
                sel = (times >= t) & (times < t_end)
                if sel.any():
                    zs = sol.sol(times[sel])
                    d, dd, db, ddb, k, c, _, _ = kinematics(zone, period, times[sel], zs)
                    out_d[sel], out_f[sel] = d, force(mode, k, c, d, dd, db, ddb)
                z = z_end
                t = t_end
                if not switched:  # reached t1
                    break
                switches += int(keep)
                mode = FREE if mode != FREE else (DRIVE if to_drive else BACK)
    duration = (n_total - n_tr) / fm
    mean = z[12] * 1e-6 / duration
    mean_square = z[13] * 1e-12 / duration
    return ReferenceResponse(times, out_d, out_f, peak, mean, math.sqrt(mean_square), f_max, f_min,
                             negative / duration, back / duration, switches, counter[0])
