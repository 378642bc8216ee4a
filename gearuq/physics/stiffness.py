"""Time-varying mesh stiffness (TVMS) by the potential-energy method (spec section 4; paper Eqs 25-32).

Structure of the computation:

1. Per tooth, at the force angle beta of a contact position: bending, shear and
   axial compressive compliances of the involute tooth (Yang & Lin 1987, Tian
   2004) plus the straight root segment below the base circle (Chen & Shao
   2011), and the fillet-foundation compliance of Sainsot, Velex & Duverger
   (2004). These depend on geometry and elasticity only: computed once per pair.
2. Per pair in contact: 1/K_i = 1/k_c,i + sum of the pinion and gear compliances
   ([P Eq 31], printed as K_i = sum 1/k: a typo), with the contact stiffness
   k_c,i of the selected mode (Hertz, rough 'replace' or 'series', spec 3.4).
3. Mesh: one pair in the single-contact zone; two pairs in the double zone,
   combined by [P Eq 32] (with optional inter-tooth coupling), with the load
   shared so that both pairs deflect equally ([P Eq 7]). The rough contact
   stiffness depends on the pair load, so the two loads are solved together
   by Newton's method on the largest-spot areas (vectorised over samples and
   positions, each element converging on its own).

(Longer than the house's 500 lines on purpose: the three steps above are one computation, whose
Newton solve needs the compliances of step 1 and the contact laws at every iteration.)
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validation import require_choice, require_in_range, require_positive
from .contact import (
    FractalContactConstants,
    _active_constants,
    _below_elastic,
    _rough_state,
    _RoughState,
    _solve_single,
    _take_constants,
    curvature_coefficient,
    fractal_contact_constants,
    real_contact_area,
)
from .geometry import MeshGeometry, ToothGeometry, mesh_geometry
from .params import ModelConfig

Array = NDArray[np.float64]

__all__ = [
    "ToothCompliance",
    "tooth_compliance",
    "fillet_foundation_coefficients",
    "StructuralCompliance",
    "structural_compliance",
    "PhaseGrid",
    "phase_grid",
    "uniform_phase_grid",
    "MeshStiffness",
    "mesh_stiffness",
    "tvms",
    "CONTACT_MODES",
    "COUPLING_MODES",
]

CONTACT_MODES = ("replace", "series", "hertz")
BACKENDS = ("auto", "numba", "numpy")
COUPLING_MODES = ("off", "surrogate")

# Sainsot, Velex & Duverger (2004), Table 2:
# X*(h_f, theta_f) = A/theta_f^2 + B h_f^2 + C h_f/theta_f + D/theta_f + E h_f + F
_SAINSOT = {
    "L": (-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045),
    "M": (60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086),
    "P": (-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236),
    "Q": (-6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904),
}
_SAINSOT_RANGE = {"h_f": (1.4, 7.0), "theta_f": (0.01, 0.12)}


@dataclass(frozen=True)
class ToothCompliance:
    """Compliances of one tooth at a set of contact positions [m/N], arrays of the positions' shape."""

    bending: NDArray[np.float64]
    shear: NDArray[np.float64]
    axial: NDArray[np.float64]
    foundation: NDArray[np.float64]

    @property
    def total(self) -> NDArray[np.float64]:
        """1/k_b + 1/k_s + 1/k_a + 1/k_f [m/N]."""
        return self.bending + self.shear + self.axial + self.foundation


def fillet_foundation_coefficients(tooth: ToothGeometry) -> tuple[float, float, float, float]:
    """Sainsot's L*, M*, P*, Q* for the tooth's h_f = r_f / r_int and theta_f (warns outside their fit range)."""
    h_f = tooth.root_radius / tooth.hub_radius
    th = tooth.fillet_half_angle
    for name, value in (("h_f", h_f), ("theta_f", th)):
        lo, hi = _SAINSOT_RANGE[name]
        if not lo <= value <= hi:
            warnings.warn(
                f"fillet-foundation {name} = {value:.4g} is outside the range [{lo}, {hi}] of Sainsot's fit "
                f"({tooth.teeth}-tooth gear); the foundation compliance is extrapolated",
                stacklevel=3,
            )
    out = []
    for key in "LMPQ":
        a, b, c, d, e, f = _SAINSOT[key]
        out.append(a / th**2 + b * h_f**2 + c * h_f / th + d / th + e * h_f + f)
    return tuple(out)  # type: ignore[return-value]


def tooth_compliance(
    tooth: ToothGeometry,
    beta: ArrayLike,
    *,
    youngs_modulus: float,
    poisson_ratio: float,
    face_width: float,
    quadrature_points: int = 48,
) -> ToothCompliance:
    r"""Bending, shear, axial and fillet-foundation compliances of one tooth [m/N] (spec 4.1-4.2).

    With :math:`\Phi(\alpha) = \sin\alpha + (\alpha_b - \alpha)\cos\alpha` and
    :math:`M = 1 + \cos\beta[(\alpha_b - \alpha)\sin\alpha - \cos\alpha]` ([P Eq 28]):

    .. math::
        1/k_b = \int_{-\beta}^{\alpha_b} \frac{3 M^2 (\alpha_b-\alpha)\cos\alpha}{2 E L \Phi^3} d\alpha
                + \int_0^{d_1} \frac{[(d-x)\cos\beta - h\sin\beta]^2}{E I_r} dx \\
        1/k_s = \int \frac{1.2(1+\nu)(\alpha_b-\alpha)\cos\alpha\cos^2\beta}{E L \Phi} d\alpha
                + \frac{1.2\cos^2\beta\, d_1}{G_s A_r},\quad
        1/k_a = \int \frac{(\alpha_b-\alpha)\cos\alpha\sin^2\beta}{2 E L \Phi} d\alpha + \frac{\sin^2\beta\, d_1}{E A_r}

    ([P Eqs 25-27] with their typos corrected: one M^2 in Eq 25, E I instead of
    E L in its root term, 2EL in Eq 27) and Sainsot's foundation term
    :math:`1/k_f = \cos^2\beta/(E L)[L^*(u_f/S_f)^2 + M^*(u_f/S_f) + P^*(1 + Q^*\tan^2\beta)]`.
    The involute integrals use Gauss-Legendre quadrature (48 points: the
    integrands are smooth, and the result is converged to about 1e-14).

    Parameters
    ----------
    tooth : ToothGeometry
        Geometry of the tooth's gear.
    beta : array_like
        Force angle at the contact point [rad].
    youngs_modulus, poisson_ratio, face_width : float
        E [Pa], nu [-], L [m].
    """
    beta = np.asarray(beta, dtype=float)
    E, nu, L = youngs_modulus, poisson_ratio, face_width
    G_s = E / (2.0 * (1.0 + nu))
    ab = tooth.base_half_angle
    lim = tooth.involute_limit
    if np.any(beta <= -lim):
        raise ValueError("contact point below the start of the involute (beta <= -alpha_limit)")
    t, w = np.polynomial.legendre.leggauss(quadrature_points)
    half = 0.5 * (lim + beta)[..., None]
    alpha = half * t + 0.5 * (lim - beta)[..., None]
    weight = half * w
    cb = np.cos(beta)[..., None]
    ca, sa = np.cos(alpha), np.sin(alpha)
    arm = (ab - alpha) * ca
    phi = sa + arm
    M = 1.0 + cb * ((ab - alpha) * sa - ca)
    bending = np.sum(weight * 3.0 * M**2 * arm / phi**3, axis=-1) / (2.0 * E * L)
    shear = np.sum(weight * arm / phi, axis=-1) * 1.2 * (1.0 + nu) * np.cos(beta) ** 2 / (E * L)
    axial = np.sum(weight * arm / phi, axis=-1) * np.sin(beta) ** 2 / (2.0 * E * L)
    rb, rf = tooth.base_radius, tooth.root_radius
    d1 = tooth.root_segment_length
    if d1 > 0.0:
        h_r = tooth.root_half_thickness
        area = 2.0 * h_r * L
        inertia = 2.0 * h_r**3 * L / 3.0
        y_c = rb * ((beta + ab) * np.sin(beta) + np.cos(beta))
        h_c = rb * ((beta + ab) * np.cos(beta) - np.sin(beta))
        d = y_c - rf * math.cos(tooth.root_segment_angle)
        A = d * np.cos(beta) - h_c * np.sin(beta)
        c = np.cos(beta)
        # int_0^d1 (A - x cos(beta))^2 dx, expanded
        bending = bending + (A**2 * d1 - A * d1**2 * c + d1**3 * c**2 / 3.0) / (E * inertia)
        shear = shear + 1.2 * np.cos(beta) ** 2 * d1 / (G_s * area)
        axial = axial + np.sin(beta) ** 2 * d1 / (E * area)
    Ls, Ms, Ps, Qs = fillet_foundation_coefficients(tooth)
    u_f = rb / np.cos(beta) - rf
    S_f = 2.0 * rf * tooth.fillet_half_angle
    ratio = u_f / S_f
    foundation = np.cos(beta) ** 2 / (E * L) * (Ls * ratio**2 + Ms * ratio + Ps * (1.0 + Qs * np.tan(beta) ** 2))
    return ToothCompliance(bending, shear, axial, foundation)


@dataclass(frozen=True)
class StructuralCompliance:
    """Pinion and gear tooth compliances of a pair in contact at LOA positions ``s`` [m/N]."""

    s: NDArray[np.float64]
    pinion: ToothCompliance
    gear: ToothCompliance

    @property
    def total(self) -> NDArray[np.float64]:
        """Sum of all structural compliances of the pair (everything but contact) [m/N]."""
        return self.pinion.total + self.gear.total

    @property
    def foundation(self) -> NDArray[np.float64]:
        """Pinion plus gear fillet-foundation compliance [m/N] (the coupling surrogate scales with it)."""
        return self.pinion.foundation + self.gear.foundation


def structural_compliance(geometry: MeshGeometry, s: ArrayLike) -> StructuralCompliance:
    """Structural compliances of a tooth pair in contact at LOA position ``s`` [m] (NaN positions pass through)."""
    s = np.asarray(s, dtype=float)
    valid = np.isfinite(s)
    s_eval = np.where(valid, s, geometry.s_pitch)
    beta1, beta2 = geometry.force_angles(s_eval)
    p = tooth_compliance(geometry.pinion, beta1, youngs_modulus=geometry.youngs_modulus,
                         poisson_ratio=geometry.poisson_ratio, face_width=geometry.face_width)
    g = tooth_compliance(geometry.gear, beta2, youngs_modulus=geometry.youngs_modulus,
                         poisson_ratio=geometry.poisson_ratio, face_width=geometry.face_width)

    def mask(tc: ToothCompliance) -> ToothCompliance:
        return ToothCompliance(*(np.where(valid, getattr(tc, n), np.nan)
                                 for n in ("bending", "shear", "axial", "foundation")))

    return StructuralCompliance(s, mask(p), mask(g))


@dataclass(frozen=True)
class PhaseGrid:
    """Mesh-phase nodes with the tooth pairs in contact at each (one-sided at the zone edges).

    ``phase`` in [0, 1]; ``pairs`` is 2 in the double-contact zone, 1 in the single zone
    (a node at a zone edge carries the value of the side it belongs to);
    ``positions`` (n, 2) holds the LOA positions of the new and old pair [m]
    (NaN when the old pair is out of contact).
    """

    phase: NDArray[np.float64]
    pairs: NDArray[np.int8]
    positions: NDArray[np.float64]

    def __len__(self) -> int:
        return self.phase.size


def phase_grid(geometry: MeshGeometry, phase: ArrayLike, pairs: ArrayLike) -> PhaseGrid:
    """Build a :class:`PhaseGrid` from phases and pair counts (1 or 2)."""
    u = require_in_range("phase", phase, 0.0, 1.0)
    n = np.asarray(pairs, dtype=np.int8)
    if np.any((n != 1) & (n != 2)):
        raise ValueError("pairs must be 1 or 2 at every node")
    s_new = geometry.s_start + u * geometry.base_pitch
    s_old = np.where(n == 2, s_new + geometry.base_pitch, np.nan)
    return PhaseGrid(u, n, np.stack([s_new, s_old], axis=-1))


def uniform_phase_grid(geometry: MeshGeometry, n_phase: int = 241) -> PhaseGrid:
    """About ``n_phase`` nodes over one mesh period, evenly spread, with both sides of each zone edge.

    The double zone [0, eps-1] and the single zone [eps-1, 1] each get nodes at
    both ends, so the stiffness jump at eps - 1 (and at 1 -> 0) is resolved exactly.
    """
    if n_phase < 8:
        raise ValueError(f"n_phase must be >= 8; got {n_phase}")
    u_e = geometry.double_zone_end
    n_d = max(3, int(round(n_phase * u_e)))
    n_s = max(3, n_phase - n_d)
    u = np.concatenate([np.linspace(0.0, u_e, n_d), np.linspace(u_e, 1.0, n_s)])
    pairs = np.concatenate([np.full(n_d, 2), np.full(n_s, 1)])
    return phase_grid(geometry, u, pairs)


@dataclass(frozen=True)
class MeshStiffness:
    """TVMS over a phase grid for a batch of samples.

    Attributes
    ----------
    grid : PhaseGrid
    stiffness : (n_samples, n_phase) mesh stiffness K_mesh [N/m]
    pair_stiffness : (n_samples, n_phase, 2) K_i of the new and old pair [N/m] (NaN when out of contact)
    contact_stiffness : (n_samples, n_phase, 2) k_c,i [N/m]
    pair_force : (n_samples, n_phase, 2) normal load F_i of each pair [N] (0 when out of contact)
    total_force : (n_samples,) static normal mesh force F = T1 / r_b1 [N]
    largest_spot : (n_samples, n_phase, 2) a_L of the rough contact [m^2] (NaN in Hertz mode)
    real_area : (n_samples, n_phase, 2) real contact area A_r [m^2] (NaN in Hertz mode)
    """

    grid: PhaseGrid
    stiffness: NDArray[np.float64]
    pair_stiffness: NDArray[np.float64]
    contact_stiffness: NDArray[np.float64]
    pair_force: NDArray[np.float64]
    total_force: NDArray[np.float64]
    largest_spot: NDArray[np.float64]
    real_area: NDArray[np.float64]

    @property
    def phase(self) -> NDArray[np.float64]:
        """Mesh phase of each node [-] (multiply by 1/f_m for time)."""
        return self.grid.phase

    @property
    def load_share(self) -> NDArray[np.float64]:
        """F_i / F of each pair, (n_samples, n_phase, 2) [-]."""
        return self.pair_force / self.total_force[:, None, None]

    def mean(self) -> NDArray[np.float64]:
        """Time-average of K_mesh over the mesh period, (n_samples,) [N/m] (trapezoid per zone)."""
        u, k = self.grid.phase, self.stiffness
        du = np.diff(u)
        seg = 0.5 * (k[:, 1:] + k[:, :-1]) * du
        seg = np.where(du > 0.0, seg, 0.0)
        return seg.sum(axis=-1) / (u[-1] - u[0])


def _contact_from_state(mode: str, st: _RoughState, kappa: NDArray[np.float64], lam: NDArray[np.float64],
                        k_h: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Contact compliance 1/k_c and its derivative in u (lambda held fixed) for the rough modes."""
    rough = kappa * lam * st.K
    d_rough = kappa * lam * st.dK
    comp = 1.0 / rough
    dcomp = -d_rough / rough**2
    if mode == "series":
        comp = comp + 1.0 / k_h
    return comp, dcomp


def mesh_stiffness(
    geometry: MeshGeometry,
    grid: PhaseGrid,
    *,
    torque: ArrayLike,
    D: ArrayLike | None = None,
    G: ArrayLike | None = None,
    hardness: ArrayLike | None = None,
    kappa_c: ArrayLike = 1.0e-3,
    coupling_factor: ArrayLike = 0.0,
    contact_mode: str = "replace",
    coupling: str = "off",
    gamma: float = 1.5,
    structural: StructuralCompliance | None = None,
    rtol: float = 1e-13,
    backend: str = "auto",
) -> MeshStiffness:
    """TVMS of the pair over ``grid`` for a batch of samples (spec 4.3; [P Eqs 7, 31, 32]).

    Parameters
    ----------
    geometry : MeshGeometry
    grid : PhaseGrid
        Phase nodes, e.g. :func:`uniform_phase_grid`.
    torque : array_like, (n_samples,)
        Pinion torque T1 [N m]; F = T1 / r_b1.
    D, G, hardness : array_like, (n_samples,)
        Fractal dimension [-], scale [m], hardness [Pa]; needed unless ``contact_mode == 'hertz'``.
    kappa_c : array_like, (n_samples,) or scalar
        Scale of the fractal contact stiffness [-] (spec 3.4).
    coupling_factor : array_like
        kappa_x of the surrogate coupling, 1/k_f12 = 1/k_f21 = kappa_x sqrt(c_f1 c_f2) [-].
    contact_mode : {'replace', 'series', 'hertz'}
    coupling : {'off', 'surrogate'}
    structural : StructuralCompliance, optional
        Precomputed structural compliance at ``grid.positions`` (reused across batches).
    backend : {'auto', 'numba', 'numpy'}
        The rough modes' load sharing by the compiled kernel (:mod:`._stiffness_kernel`; 'auto' when numba is
        importable) or by the plain numpy path vectorised over samples and nodes (the reference); the two agree
        to rounding (1e-13 relative) and fail alike.
    """
    require_choice("contact_mode", contact_mode, CONTACT_MODES)
    require_choice("coupling", coupling, COUPLING_MODES)
    require_choice("backend", backend, BACKENDS)
    T = np.atleast_1d(require_positive("torque", torque))
    n_samples = T.size
    F_tot = T / geometry.pinion.base_radius
    pos = grid.positions
    if structural is None:
        structural = structural_compliance(geometry, pos)
    c_s = structural.total  # (n_phase, 2)
    k_h = geometry.hertz_stiffness
    n_phase = len(grid)
    double = grid.pairs == 2
    if coupling == "surrogate":
        kx = np.broadcast_to(require_in_range("coupling_factor", coupling_factor, 0.0, 0.5), (n_samples,))
        cf = structural.foundation
        coup = kx[:, None] * np.sqrt(np.where(double, cf[:, 0] * cf[:, 1], 0.0))[None, :]
    else:
        coup = np.zeros((n_samples, n_phase))

    pair_force = np.zeros((n_samples, n_phase, 2))
    contact_k = np.full((n_samples, n_phase, 2), np.nan)
    spot = np.full((n_samples, n_phase, 2), np.nan)
    rho1, rho2 = geometry.curvature_radii(pos)

    if contact_mode == "hertz":
        comp = np.broadcast_to(c_s + 1.0 / k_h, (n_samples, n_phase, 2))
        a, d = comp[..., 0], np.where(double, comp[..., 1], 0.0)
        f1 = np.where(double, (d - coup) / np.where(double, a + d - 2.0 * coup, 1.0), 1.0)
        pair_force[..., 0] = F_tot[:, None] * f1
        pair_force[..., 1] = np.where(double, F_tot[:, None] * (1.0 - f1), 0.0)
        contact_k[..., 0] = k_h
        contact_k[..., 1] = np.where(double, k_h, np.nan)
    else:
        if D is None or G is None or hardness is None:
            raise ValueError(f"contact_mode {contact_mode!r} needs D, G and hardness")
        consts = fractal_contact_constants(D, G, hardness, contact_modulus=geometry.contact_modulus,
                                           hardness_coefficient=geometry.hardness_coefficient, gamma=gamma)
        if consts.D.size not in (1, n_samples):
            raise ValueError("D, G, hardness and torque must have the same number of samples")
        consts = _take_constants(consts, np.zeros(n_samples, dtype=np.intp)) if consts.D.size == 1 else consts
        kappa = np.broadcast_to(require_positive("kappa_c", kappa_c), (n_samples,))
        below = _below_elastic(consts)
        solve = _rough_solver(backend)
        pair_force, contact_k, spot = solve(geometry, grid, consts, below, F_tot, kappa, coup, c_s,
                                            rho1, rho2, contact_mode, k_h, rtol)
    comp_pair = c_s[None] + 1.0 / contact_k
    pair_k = 1.0 / comp_pair
    pair_k[..., 1] = np.where(double[None], pair_k[..., 1], np.nan)
    K1 = pair_k[..., 0]
    K2 = np.where(double[None], pair_k[..., 1], 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        k_mesh = np.where(double[None], (K1 + K2 - 2.0 * K1 * K2 * coup) / (1.0 - K1 * K2 * coup**2), K1)
    if contact_mode == "hertz":
        area = np.full_like(spot, np.nan)
    else:
        area = real_contact_area(consts.expand(3), spot)
    return MeshStiffness(grid, k_mesh, pair_k, contact_k, pair_force, F_tot, spot, area)


_RoughSolver = Callable[[MeshGeometry, PhaseGrid, FractalContactConstants, tuple[Array, Array], Array, Array, Array,
                         Array, Array, Array, str, float, float], tuple[Array, Array, Array]]


def _rough_solver(backend: str) -> _RoughSolver:
    """The load sharing of the rough modes for ``backend``: the compiled kernel's, or the numpy path's."""
    if backend != "numpy":
        try:
            from . import _stiffness_kernel  # noqa: F401 - numba imported here, on first use
        except ImportError:
            if backend == "numba":
                raise
        else:
            return _solve_rough_compiled
    return _solve_rough


def _solve_rough_compiled(geometry: MeshGeometry, grid: PhaseGrid, consts: FractalContactConstants,
                          below: tuple[Array, Array], F_tot: Array, kappa: Array, coup: Array,
                          c_s: Array, rho1: Array, rho2: Array, mode: str, k_h: float,
                          rtol: float) -> tuple[Array, Array, Array]:
    """:func:`_solve_rough` by the compiled kernel: the same results to rounding, the same errors."""
    from . import _stiffness_kernel as kern

    n_samples, n_phase = F_tot.size, len(grid)
    D = consts.D
    la_ec = np.log(consts.area_elastic)
    # the per-sample constants, computed as the numpy path computes them (contact._rough_state)
    cs = np.stack([D, la_ec, np.log(consts.area_ep1), np.log(consts.area_plastic), consts.hardness,
                   consts.load_coefficient, consts.density_coefficient, below[0], below[1],
                   consts.load_coefficient * np.exp((3.0 - 2.0 * D) / 2.0 * la_ec),
                   (2.0 * consts.contact_modulus / math.pi) * np.exp((1.0 - D) / 2.0 * la_ec)]).astype(float)
    pair_force = np.zeros((n_samples, n_phase, 2))
    contact_k = np.full((n_samples, n_phase, 2), np.nan)
    log_spot = np.full((n_samples, n_phase, 2), np.nan)

    def c64(a: ArrayLike) -> Array:
        return np.ascontiguousarray(a, dtype=np.float64)

    status, e = kern.solve_rough_kernel(
        cs, c64(np.log(F_tot)), c64(la_ec + 20.0), c64(F_tot), c64(kappa),
        c64(np.broadcast_to(coup, (n_samples, n_phase))), c64(c_s), c64(rho1), c64(rho2),
        np.ascontiguousarray(grid.pairs == 2), float(geometry.contact_modulus), float(k_h), mode == "series",
        float(rtol), pair_force, contact_k, log_spot)
    if status == kern.SINGLE_NOT_CONVERGED:
        raise RuntimeError("largest-spot solve did not converge")
    if status == kern.ZERO_STIFFNESS:
        raise _zero_stiffness(consts, e)
    if status == kern.NOT_FINITE:
        raise _not_finite(consts, e)
    if status == kern.PAIR_NOT_CONVERGED:
        raise RuntimeError("load-sharing Newton iteration did not converge")
    return pair_force, contact_k, np.exp(log_spot)


def _solve_rough(geometry: MeshGeometry, grid: PhaseGrid, consts: FractalContactConstants,
                 below: tuple[Array, Array], F_tot: Array, kappa: Array, coup: Array,
                 c_s: Array, rho1: Array, rho2: Array, mode: str, k_h: float,
                 rtol: float) -> tuple[Array, Array, Array]:
    """Pair loads with a load-dependent rough contact; returns (pair_force, contact_k, largest_spot)."""
    n_samples, n_phase = F_tot.size, len(grid)
    double = grid.pairs == 2
    pair_force = np.zeros((n_samples, n_phase, 2))
    contact_k = np.full((n_samples, n_phase, 2), np.nan)
    spot = np.full((n_samples, n_phase, 2), np.nan)
    smp, node = (a.ravel() for a in np.meshgrid(np.arange(n_samples), np.arange(n_phase), indexing="ij"))
    E_star = geometry.contact_modulus

    def contact(st: _RoughState, sm: NDArray[np.intp], nd: NDArray[np.intp], j: int, F: Array) -> Array:
        lam = curvature_coefficient(F, rho1[nd, j], rho2[nd, j], contact_modulus=E_star)
        return 1.0 / _contact_from_state(mode, st, kappa[sm], lam, k_h)[0]

    single = ~double[node]
    # one pair carrying F: the same load at every such node, so one solve per sample
    u_sample = _solve_single(consts, below, F_tot, np.log(consts.area_elastic) + 20.0, rtol=rtol)
    st = _rough_state(consts, below, u_sample)
    _require_stiffness(consts, st.K)
    if single.any():
        sm, nd = smp[single], node[single]
        pair_force[sm, nd, 0] = F_tot[sm]
        contact_k[sm, nd, 0] = contact(_RoughState(st.F[sm], st.dF[sm], st.K[sm], st.dK[sm]), sm, nd, 0, F_tot[sm])
        spot[sm, nd, 0] = np.exp(u_sample)[sm]
    if (~single).any():  # two pairs: start from the Hertz sharing, then Newton on both spots
        sm, nd = smp[~single], node[~single]
        ca = _take_constants(consts, sm)
        ba = (below[0][sm], below[1][sm])
        F = F_tot[sm]
        hz = c_s[nd] + 1.0 / k_h
        b = coup[sm, nd]
        share = (hz[:, 1] - b) / (hz[:, 0] + hz[:, 1] - 2.0 * b)
        # the spots of the Hertz shares from the one-pair spot by the local power law F ~ a_L^s, s = d ln F / d ln a_L
        # (the Hertz sharing is itself some 1e-2 off the rough one, which the Newton iteration below corrects)
        slope = (st.dF / st.F)[sm]
        u1 = u_sample[sm] + np.log(share) / slope
        u2 = u_sample[sm] + np.log1p(-share) / slope
        u1, u2 = _newton_pair(ca, ba, F, kappa[sm], b, c_s[nd, 0], c_s[nd, 1], rho1[nd], rho2[nd],
                              u1, u2, mode, k_h, E_star, rtol)
        st1, st2 = _rough_state(ca, ba, u1), _rough_state(ca, ba, u2)
        # loads from the converged spots, rescaled so that they sum to F to the last bit
        tot = st1.F + st2.F
        F1, F2 = F * (st1.F / tot), F * (st2.F / tot)
        pair_force[sm, nd, 0], pair_force[sm, nd, 1] = F1, F2
        contact_k[sm, nd, 0] = contact(st1, sm, nd, 0, F1)
        contact_k[sm, nd, 1] = contact(st2, sm, nd, 1, F2)
        spot[sm, nd, 0], spot[sm, nd, 1] = np.exp(u1), np.exp(u2)
    return pair_force, contact_k, spot


def _require_stiffness(c: FractalContactConstants, K: Array) -> None:
    """RuntimeError, saying why, where the rough contact has no stiffness: every spot fully plastic."""
    plastic = K == 0.0
    if plastic.any():
        e = np.flatnonzero(plastic)[0]
        raise _zero_stiffness(c, e)


def _zero_stiffness(c: FractalContactConstants, e: int) -> RuntimeError:
    return RuntimeError(
        f"the rough contact has zero stiffness at D = {c.D[e]:.4g}: its critical elastic spot area a_ec = "
        f"{c.area_elastic[e]:.3g} m^2 is far above the largest spot, so every spot is fully plastic and the "
        "contact compliance is infinite (D this close to 1 is outside what the fractal contact model describes)")


def _not_finite(c: FractalContactConstants, e: int) -> RuntimeError:
    return RuntimeError(f"load-sharing Newton iteration cannot converge: its residual is not finite at "
                        f"D = {c.D[e]:.4g}")


def _newton_pair(c: FractalContactConstants, below: tuple[Array, Array], F: Array,
                 kappa: Array, coup: Array, cs1: Array, cs2: Array,
                 rho1: Array, rho2: Array, u1: Array, u2: Array, mode: str,
                 k_h: float, E_star: float, rtol: float, max_iter: int = 60) -> tuple[Array, Array]:
    """Solve F1 + F2 = F and delta1 = delta2 for (u1, u2) = (ln a_L1, ln a_L2); flat arrays.

    delta_i = c_i F_i + b F_j with c_i the pair compliance (structural + contact at its own load) and b the
    coupling compliance. Each element stops on its own convergence (frozen afterwards).
    """
    u1, u2 = u1.copy(), u2.copy()
    active = np.arange(u1.size)
    for _ in range(max_iter):
        if active.size == 0:
            return u1, u2
        ca, ba = _active_constants(c, below, active, u1.size)
        a1, a2 = u1[active], u2[active]
        s1, s2 = _rough_state(ca, ba, a1), _rough_state(ca, ba, a2)
        _require_stiffness(ca, s1.K)
        _require_stiffness(ca, s2.K)
        Fa, kap, b = F[active], kappa[active], coup[active]
        lam1 = curvature_coefficient(s1.F, rho1[active, 0], rho2[active, 0], contact_modulus=E_star)
        lam2 = curvature_coefficient(s2.F, rho1[active, 1], rho2[active, 1], contact_modulus=E_star)
        comp1, dcomp1 = _contact_from_state(mode, s1, kap, lam1, k_h)
        comp2, dcomp2 = _contact_from_state(mode, s2, kap, lam2, k_h)
        c1 = cs1[active] + comp1
        c2 = cs2[active] + comp2
        delta1 = c1 * s1.F + b * s2.F
        delta2 = b * s1.F + c2 * s2.F
        ref = 0.5 * (delta1 + delta2)
        r1 = (s1.F + s2.F - Fa) / Fa
        r2 = (delta1 - delta2) / ref
        stuck = ~(np.isfinite(r1) & np.isfinite(r2))
        if stuck.any():  # no Newton step can mend a residual that is not finite: say so at once
            raise _not_finite(ca, int(np.flatnonzero(stuck)[0]))
        j11, j12 = s1.dF / Fa, s2.dF / Fa
        j21 = (c1 * s1.dF + dcomp1 * s1.F - b * s1.dF) / ref
        j22 = (b * s2.dF - c2 * s2.dF - dcomp2 * s2.F) / ref
        det = j11 * j22 - j12 * j21
        du1 = -(r1 * j22 - r2 * j12) / det
        du2 = -(j11 * r2 - j21 * r1) / det
        big = np.maximum(np.abs(du1), np.abs(du2))
        fac = 5.0 / np.maximum(big, 5.0)  # at most 5 e-folds of a_L per step
        u1[active] = a1 + du1 * fac
        u2[active] = a2 + du2 * fac
        done = big <= rtol * np.maximum(1.0, np.abs(a1))
        active = active[~done]
    raise RuntimeError("load-sharing Newton iteration did not converge")


def tvms(config: ModelConfig, inputs: Mapping[str, ArrayLike] | None = None, *,
         n_phase: int = 241, backend: str = "auto") -> MeshStiffness:
    """TVMS of a model configuration for a batch of inputs (convenience wrapper of :func:`mesh_stiffness`).

    Parameters
    ----------
    config : gearuq.physics.params.ModelConfig
        E.g. ``preset('paper')``.
    inputs : mapping of name -> array, optional
        Per-sample parameters (``D``, ``G`` or ``Ra``, ``torque``, ``hardness``, ``kappa_c``,
        ``coupling_factor``); missing ones take the configuration's defaults.
    n_phase : int
        Nodes over one mesh period (both sides of each zone edge are included).
    backend : {'auto', 'numba', 'numpy'}
        Of the rough modes' load sharing (:func:`mesh_stiffness`).

    Returns
    -------
    MeshStiffness
        ``.phase`` (n_phase,) and ``.stiffness`` (n_samples, n_phase) [N/m], plus pair loads and stiffnesses.
    """
    from .inputs import resolve_inputs

    values = resolve_inputs(config, inputs or {})
    geometry = mesh_geometry(config.pair)
    grid = uniform_phase_grid(geometry, n_phase)
    s = config.settings
    return mesh_stiffness(
        geometry, grid, torque=values["torque"], D=values["D"], G=values["G"], hardness=values["hardness"],
        kappa_c=values["kappa_c"], coupling_factor=values["coupling_factor"], contact_mode=s.contact_mode,
        coupling=s.coupling, gamma=s.wm_gamma, backend=backend,
    )
