"""Archard wear of the tooth flanks, incremental over meshing cycles (spec section 5; paper Eqs 3-9).

Per contact passage the local wear depth of body j at LOA position s grows by
k_w(s) F_i(s) S_j(s) ([P Eq 4], with the pair normal force F_i in N: only this
reading reproduces the paper's Fig. 7), where

* S_j is the sliding distance of a flank point of body j through the Hertz
  contact band (Flodin & Andersson 1997; [P Eq 5] prints the body-2 form for
  both bodies): S_1 = 2 a_H |1 - v2/v1|, S_2 = 2 a_H |1 - v1/v2|;
* k_w is the time-varying wear coefficient of [P Eq 6],
  k_w = 3.987e29 / E' F_i^1.219 G_w^-7.377 S_w^1.589 [1/N], with the EHL material
  parameter G_w = alpha_pv E' and S_w = R_rms / R_e ([P Eq 8]);
* F_i follows from the load sharing of [P Eq 7] (the TVMS stage).

Without updating the load sharing for the worn profile (the paper's model,
default) the depth after N cycles is exactly N times the per-pass increment.
With ``update_steps > 0`` the double-zone load sharing is recomputed from the
worn profile ``update_steps`` times over the N cycles (Flodin-style loop).

References
----------
Archard, J. Appl. Phys. 24 (1953) 981; Flodin & Andersson, Wear 207 (1997) 16;
Johnson, Contact Mechanics (1985) (Hertz half-width); Mo, Wang et al. (2023).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validation import require_in_range, require_positive
from .geometry import MeshGeometry
from .stiffness import MeshStiffness

Array = NDArray[np.float64]

__all__ = [
    "WEAR_REGRESSION",
    "hertz_half_width",
    "sliding_distances",
    "wear_coefficient",
    "WearResult",
    "tooth_wear",
    "profile_error",
]

# [P Eq 6]: k_w = C / E' * F^a * G_w^b * S_w^c
WEAR_REGRESSION = {"C": 3.987e29, "load": 1.219, "material": -7.377, "surface": 1.589}


def hertz_half_width(load: ArrayLike, effective_radius: ArrayLike, *, face_width: float,
                     plane_strain_modulus: float) -> NDArray[np.float64]:
    """Hertz half-width of a line contact a_H = sqrt(8 (F/b) R_e / (pi E')) [m] (Johnson 1985)."""
    F = np.asarray(load, dtype=float)
    R = np.asarray(effective_radius, dtype=float)
    return np.sqrt(8.0 * np.maximum(F, 0.0) / face_width * R / (math.pi * plane_strain_modulus))


def sliding_distances(geometry: MeshGeometry, s: ArrayLike,
                      half_width: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Sliding distance of a pinion and of a gear flank point through the contact band at ``s`` [m].

    S_1 = 2 a_H |1 - v2/v1| (pinion), S_2 = 2 a_H |1 - v1/v2| (gear), v_j the rolling
    speeds; both vanish at the pitch point (pure rolling).
    """
    v1, v2 = geometry.rolling_speeds(s)
    a = np.asarray(half_width, dtype=float)
    return 2.0 * a * np.abs(1.0 - v2 / v1), 2.0 * a * np.abs(1.0 - v1 / v2)


def wear_coefficient(load: ArrayLike, effective_radius: ArrayLike, rms_roughness: ArrayLike,
                     pressure_viscosity: ArrayLike, *, plane_strain_modulus: float) -> NDArray[np.float64]:
    r"""Time-varying wear coefficient of [P Eq 6] [1/N].

    .. math:: k_w = \frac{3.987\times10^{29}}{E'} F^{1.219} G_w^{-7.377} S_w^{1.589},\quad
              G_w = \alpha_{pv} E',\; S_w = R_{rms}/R_e

    SI inputs: load F [N], R_e [m], R_rms [m], alpha_pv [1/Pa], E' [Pa]. The
    regression's source is not recoverable; its constants are used as printed.
    Note k_w is proportional to G_w^-7.4: +10 % on alpha_pv halves it.
    """
    F = np.maximum(np.asarray(load, dtype=float), 0.0)
    G_w = np.asarray(pressure_viscosity, dtype=float) * plane_strain_modulus
    S_w = np.asarray(rms_roughness, dtype=float) / np.asarray(effective_radius, dtype=float)
    r = WEAR_REGRESSION
    return r["C"] / plane_strain_modulus * F ** r["load"] * G_w ** r["material"] * S_w ** r["surface"]


@dataclass(frozen=True)
class WearResult:
    """Wear of the flank points in contact at each node of a TVMS phase grid.

    Arrays (n_samples, n_phase, 2) follow the layout of :class:`MeshStiffness`
    (new pair, old pair); entries of pairs out of contact are NaN. Depths in m.

    Attributes
    ----------
    positions : (n_phase, 2) LOA position of each pair [m]
    pinion_depth, gear_depth : wear depth of the pinion / gear flank point in contact [m]
    coefficient : wear coefficient k_w at the (unworn) pair load [1/N]
    half_width : Hertz half-width [m]
    pinion_sliding, gear_sliding : sliding distance per passage [m]
    pair_force : pair load used for the last wear increment [N]
    """

    positions: NDArray[np.float64]
    pinion_depth: NDArray[np.float64]
    gear_depth: NDArray[np.float64]
    coefficient: NDArray[np.float64]
    half_width: NDArray[np.float64]
    pinion_sliding: NDArray[np.float64]
    gear_sliding: NDArray[np.float64]
    pair_force: NDArray[np.float64]

    @property
    def total_depth(self) -> NDArray[np.float64]:
        """Material removed along the line of action, pinion + gear [m]."""
        return self.pinion_depth + self.gear_depth

    def max_depth(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Maximum pinion and gear depth over the profile, each (n_samples,) [m]."""
        return np.nanmax(self.pinion_depth, axis=(1, 2)), np.nanmax(self.gear_depth, axis=(1, 2))

    def profile(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Depth along the path: (s (n_pos,), pinion (n_samples, n_pos), gear (n_samples, n_pos)), sorted by s.

        Positions where the load share jumps appear twice (one value from each side).
        """
        pos = self.positions.reshape(-1)
        valid = np.isfinite(pos)
        order = np.argsort(pos[valid], kind="stable")
        flat = lambda a: a.reshape(a.shape[0], -1)[:, valid][:, order]  # noqa: E731
        return pos[valid][order], flat(self.pinion_depth), flat(self.gear_depth)


def tooth_wear(
    geometry: MeshGeometry,
    mesh: MeshStiffness,
    *,
    meshing_count: ArrayLike,
    rms_roughness: ArrayLike,
    pressure_viscosity: ArrayLike,
    gear_meshing: str = "ratio",
    update_steps: int = 0,
) -> WearResult:
    """Wear depth of pinion and gear flanks after N meshing cycles (spec 5; [P Eqs 3-8]).

    Parameters
    ----------
    geometry : MeshGeometry
    mesh : MeshStiffness
        TVMS result on a phase grid (gives the pair loads F_i and pair stiffnesses).
    meshing_count : array_like, (n_samples,)
        N, meshing cycles of a pinion tooth [-]. A gear tooth meshes N z1/z2 times
        (``gear_meshing='ratio'``) or N times (``'equal'``).
    rms_roughness : array_like, (n_samples,)
        R_rms of the contacting surfaces [m].
    pressure_viscosity : array_like, (n_samples,)
        alpha_pv [1/Pa].
    update_steps : int
        0 (paper): loads of the unworn profile, depth exactly linear in N.
        n > 0: n equal increments of N, re-sharing the double-zone load after each
        from the worn profile (pair i carries K_i (delta - w_i), w_i its removed depth).
    """
    if gear_meshing not in ("ratio", "equal"):
        raise ValueError(f"gear_meshing must be one of 'ratio', 'equal'; got {gear_meshing!r}")
    n_samples = mesh.stiffness.shape[0]
    N = np.broadcast_to(require_in_range("meshing_count", meshing_count, 0.0, None), (n_samples,))
    R_rms = np.broadcast_to(require_positive("rms_roughness", rms_roughness), (n_samples,))
    alpha_pv = np.broadcast_to(require_positive("pressure_viscosity", pressure_viscosity), (n_samples,))
    ratio = geometry.pinion.teeth / geometry.gear.teeth if gear_meshing == "ratio" else 1.0
    pos = mesh.grid.positions  # (n_phase, 2)
    in_contact = np.isfinite(pos)[None]
    R_e = geometry.effective_radius(pos)[None]
    E_p = geometry.plane_strain_modulus

    def increment(F: Array) -> tuple[Array, Array, Array, Array, Array, Array]:
        a_H = hertz_half_width(F, R_e, face_width=geometry.face_width, plane_strain_modulus=E_p)
        S1, S2 = sliding_distances(geometry, pos[None], a_H)
        k_w = wear_coefficient(F, R_e, R_rms[:, None, None], alpha_pv[:, None, None], plane_strain_modulus=E_p)
        return k_w, a_H, S1, S2, k_w * F * S1, k_w * F * S2

    F0 = np.where(in_contact, mesh.pair_force, np.nan)
    k_w, a_H, S1, S2, d1, d2 = increment(F0)
    if update_steps <= 0:
        pinion = N[:, None, None] * d1
        gear = (ratio * N)[:, None, None] * d2
        F_last = F0
    else:
        pinion = np.zeros_like(F0)
        gear = np.zeros_like(F0)
        dN = N / update_steps
        K = mesh.pair_stiffness
        double = (mesh.grid.pairs == 2)[None, :]
        F = F0
        for _ in range(update_steps):
            _, _, _, _, d1, d2 = increment(F)
            pinion = pinion + dN[:, None, None] * d1
            gear = gear + (ratio * dN)[:, None, None] * d2
            F = _worn_sharing(F0, K, pinion + gear, double, mesh.total_force)
        F_last = F
    nan = ~in_contact
    for arr in (pinion, gear):
        arr[np.broadcast_to(nan, arr.shape)] = np.nan
    return WearResult(pos, pinion, gear, k_w, a_H, S1, S2, F_last)


def _worn_sharing(F0: Array, K: Array, removed: Array, double: NDArray[np.bool_],
                  F_total: Array) -> Array:
    """Double-zone loads when pair i is set back by ``removed`` depth w_i: F_i = K_i (delta - w_i), both >= 0."""
    K1, K2 = K[..., 0], K[..., 1]
    w1, w2 = removed[..., 0], removed[..., 1]
    F = F_total[:, None]
    delta = (F + K1 * w1 + K2 * w2) / (K1 + K2)
    F1 = K1 * (delta - w1)
    F1 = np.clip(F1, 0.0, F)  # a pair set back by more than the other's deflection carries nothing
    F1 = np.where(double, F1, F)
    out = F0.copy()
    out[..., 0] = F1
    out[..., 1] = np.where(double, F - F1, np.nan)
    return out


def profile_error(wear: WearResult) -> NDArray[np.float64]:
    """Wear-induced profile error e_w at each phase node, (n_samples, n_phase) [m] ([P Eq 36]).

    e_w = min over the pairs in contact of (E_p + E_g): material removal opens the
    mesh, and the least-worn pair engages first.
    """
    return np.nanmin(wear.total_depth, axis=-1)
