"""The deflection's record on a steady orbit, in closed form (for :func:`.dynamics.simulate`).

On the linear mesh in its steady state, the deflection at a node s of mesh period r is

    delta(r, s) = o(s) + Re(e^(i alpha_r) p(s)) + Re(e^(i beta_r) g(s)),   alpha_r = 2 pi r / z1,  beta_r = 2 pi r / z2

with the orbit o and each shaft's long-period response p, g over one mesh period (:func:`.dynamics._steady_orbit`).
Over a record of R mesh periods that spans whole hunting periods, the sums over r of e^(i (m alpha_r + n beta_r))
are R for (m, n) = (0, 0) and 0 for every other (m, n) with |m| + |n| <= 4, unless m z2 + n z1 is a multiple of
z1 z2 (:func:`closed_form` checks it in integers). The record's statistics, polynomials of degree <= 4 in delta
and its rate at each sub-step's ends, are then R times their averages over two independent uniform phases
(:func:`deflection_integrals`), and its Fourier coefficients are non-zero only at the bins k = 0, +-R/z1,
+-R/z2 (mod R), each an M-point DFT of one part (:meth:`SteadyRecord.fourier`). The extrema are searched
exactly, in the sub-steps whose bound can reach the running extremum (:func:`deflection_extrema`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft
from numpy.typing import NDArray

from ._dynamics_numpy import hermite_extrema

__all__ = ["closed_form", "deflection_extrema", "deflection_integrals", "long_period_spread", "record_minimum",
           "SteadyRecord"]

Array = NDArray[np.float64]
Complex = NDArray[np.complex128]

#: The highest power of the deflection in the record's statistics (its fourth moment).
_ORDER = 4
#: Slack on the extrema's bound, relative to the sample's largest value: far above the rounding of the bound
#: and of the Hermite extrema (a few ulp), far below the long-period parts that the bound adds (about 1e-4).
_BOUND_SLACK = 1e-10


def closed_form(teeth: tuple[int, int], meshes: int) -> bool:
    """Whether a record of ``meshes`` mesh periods of a pair with ``teeth`` (z1, z2) has the closed forms of this
    module: it spans whole revolutions of both shafts, and no phase sum up to the fourth power resonates."""
    z1, z2 = teeth
    if meshes % z1 or meshes % z2:
        return False
    return all((m * z2 + n * z1) % (z1 * z2) != 0
               for m in range(-_ORDER, _ORDER + 1) for n in range(abs(m) - _ORDER, _ORDER - abs(m) + 1)
               if (m, n) != (0, 0))


def turns(first: int, meshes: int, teeth: int) -> tuple[Array, Array]:
    """cos and sin of 2 pi (r mod z) / z for the mesh periods r = first .. first + meshes - 1, computed as the
    kernel computes them (the same libm calls), so that the values of the record are its values bit for bit."""
    angles = [2.0 * math.pi * (r % teeth) / teeth for r in range(first, first + meshes)]
    return np.array([math.cos(a) for a in angles]), np.array([math.sin(a) for a in angles])


def _values(part: Complex, c1: Array, s1: Array, c2: Array, s2: Array) -> Array:
    """o + Re(e^(i alpha) p) + Re(e^(i beta) g) of parts (..., 3) at the phases' cos and sin (broadcast against
    them), in the kernel's order of operations (:func:`._dynamics_kernel._steady_value`)."""
    o, p, g = part[..., 0].real, part[..., 1], part[..., 2]
    return o + c1 * p.real - s1 * p.imag + c2 * g.real - s2 * g.imag


def long_period_spread(nodes: Complex) -> Array:
    """|p| + |g| of parts (k, 3, m) at m nodes, (k, m): the most that the long-period parts move the quantity at a
    node from its orbit in any mesh period."""
    return np.asarray(np.abs(nodes[:, 1]) + np.abs(nodes[:, 2]), dtype=float)


def deflection_extrema(parts: Complex, h_sub: Array, phases: tuple[tuple[Array, Array], tuple[Array, Array]]
                       ) -> tuple[Array, Array]:
    """min and max of delta over the record (n,), of ``parts`` (n, 4, 3, n_sub): per sub-step, the parts
    (orbit, pinion, gear) of delta and its rate at the start and of both at the end; ``h_sub`` the sub-steps [s];
    ``phases`` each shaft's (cos, sin) per mesh period of the record (:func:`turns`).

    The same values bit for bit as the min and max of the cubic Hermite extrema of every sub-step of every mesh
    period, without evaluating most of them: on a sub-step, the interpolant of a period differs from the orbit's
    by at most max(|p| + |g|) at the ends plus 4/27 h (|p'| + |g'|) at both ends (the Hermite basis' bounds), so
    only the sub-steps whose orbit extremum comes within that bound of the extremum of the record's first period
    are searched over every period.
    """
    (c1, s1), (c2, s2) = phases
    start, rate_start, end, rate_end = (parts[:, f] for f in range(4))  # each (n, 3, n_sub)
    lo_orbit, hi_orbit = hermite_extrema(start[:, 0].real, rate_start[:, 0].real, end[:, 0].real,
                                         rate_end[:, 0].real, h_sub)  # type: ignore[arg-type]

    spread = long_period_spread
    bound = np.maximum(spread(start), spread(end)) + 4.0 / 27.0 * h_sub * (spread(rate_start) + spread(rate_end))
    slack = _BOUND_SLACK * np.max(np.abs(np.stack([lo_orbit, hi_orbit])) + bound, axis=(0, 2))

    def first_period(v: Complex) -> Array:
        return _values(np.moveaxis(v, 1, -1), c1[0], s1[0], c2[0], s2[0])  # (n, n_sub)

    lo_first, hi_first = hermite_extrema(first_period(start), first_period(rate_start), first_period(end),
                                         first_period(rate_end), h_sub)  # type: ignore[arg-type]
    lo, hi = lo_first.min(axis=1), hi_first.max(axis=1)
    near = ((hi_orbit + bound + slack[:, None] >= hi[:, None])
            | (lo_orbit - bound - slack[:, None] <= lo[:, None]))
    i, j = np.nonzero(near)
    cs = tuple(a[None, 1:] for a in (c1, s1, c2, s2))  # the other periods
    at = [_values(v[i, :, j][:, None, :], *cs) for v in (start, rate_start, end, rate_end)]  # v[i, :, j]: (k, 3)
    lo_near, hi_near = hermite_extrema(at[0], at[1], at[2], at[3], h_sub[j][:, None])  # type: ignore[arg-type]
    np.minimum.at(lo, i, lo_near.min(axis=1, initial=np.inf))
    np.maximum.at(hi, i, hi_near.max(axis=1, initial=-np.inf))
    return lo, hi


def record_minimum(nodes: Complex, phases: tuple[tuple[Array, Array], tuple[Array, Array]]) -> Array:
    """The least value over the record's mesh periods and the nodes of ``nodes`` (k, 3, m): the parts (orbit, pinion,
    gear) of a quantity at m nodes of a mesh period; ``phases`` as :func:`deflection_extrema`. Every period and
    node evaluated, (k,)."""
    (c1, s1), (c2, s2) = phases
    values = _values(np.moveaxis(nodes, 1, -1)[:, :, None, :], c1[None, None, :], s1[None, None, :],
                     c2[None, None, :], s2[None, None, :])  # (k, m, periods)
    return np.asarray(values.min(axis=(1, 2)), dtype=float)


def _moments(value: Complex, rate: Complex) -> tuple[list[Array], list[Array]]:
    """E[x^k] and E[x^(k-1) y], k = 1 .. 4, of x = o + Re(e^(i a) p) + Re(e^(i b) g) and y likewise (the parts
    (..., 3) of ``value`` and ``rate``), over independent uniform phases a and b: with u = Re(e^(i a) p),
    E[u^2] = |p|^2 / 2, E[u^4] = 3 |p|^4 / 8, E[u u'] = Re(p conj(p')) / 2 and E[u^3 u'] = 3/8 |p|^2 Re(p conj(p')),
    every odd power averaging to zero."""
    o, p, g = value[..., 0].real, value[..., 1], value[..., 2]
    od, pd, gd = rate[..., 0].real, rate[..., 1], rate[..., 2]
    pp, gg = np.abs(p) ** 2, np.abs(g) ** 2
    ppd, ggd = (p * pd.conj()).real, (g * gd.conj()).real
    w2 = 0.5 * (pp + gg)  # E[w^2], w = x - o
    w4 = 0.375 * (pp * pp + gg * gg) + 1.5 * pp * gg
    ww = 0.5 * (ppd + ggd)  # E[w w']
    w3w = 0.375 * (pp * ppd + gg * ggd) + 0.75 * (pp * ggd + gg * ppd)
    o2 = o * o
    powers = [o, o2 + w2, o * (o2 + 3.0 * w2), o2 * o2 + 6.0 * o2 * w2 + w4]
    crossed = [od, o * od + ww, o2 * od + 2.0 * o * ww + w2 * od, o2 * o * od + 3.0 * o2 * ww + 3.0 * o * w2 * od + w3w]
    return powers, crossed


def deflection_integrals(parts: Complex, h_sub: Array, meshes: int) -> Array:
    """The integrals of delta^k over a record of ``meshes`` mesh periods, k = 1 .. 4, (n, 4) [m^k s], of ``parts``
    as :func:`deflection_extrema`: the kernel's rule per sub-step (trapezoid with the end-derivative correction,
    h/2 (x_a^k + x_b^k) + h^2/12 k (x_a^(k-1) x_a' - x_b^(k-1) x_b')), summed over the record in closed form
    (valid when :func:`closed_form` holds)."""
    start, rate_start, end, rate_end = (np.moveaxis(parts[:, f], 1, -1) for f in range(4))  # (n, n_sub, 3)
    (pa, ca), (pb, cb) = _moments(start, rate_start), _moments(end, rate_end)
    half, twelfth = 0.5 * h_sub, h_sub * h_sub / 12.0
    out = np.empty((parts.shape[0], _ORDER))
    for k in range(_ORDER):
        step = half * (pa[k] + pb[k]) + twelfth * (k + 1) * (ca[k] - cb[k])
        out[:, k] = meshes * step.sum(axis=1)
    return out


@dataclass(frozen=True)
class SteadyRecord:
    """The record of some samples on their steady orbits, held as its parts over one mesh period.

    rows : (k,) the samples' rows in the response
    nodes : (k, 3, M) the parts (orbit, pinion, gear) of delta at the M uniform nodes of a mesh period [m]
    first : the record's first mesh period; meshes : its length in mesh periods; teeth : (z1, z2)
    """

    rows: NDArray[np.int64]
    nodes: Complex
    first: int
    meshes: int
    teeth: tuple[int, int]

    def values(self) -> Array:
        """The record (k, meshes M) [m]: the kernel's synthesised record, bit for bit."""
        (c1, s1), (c2, s2) = (turns(self.first, self.meshes, z) for z in self.teeth)
        x = _values(np.moveaxis(self.nodes, 1, -1)[:, None], *(a[None, :, None] for a in (c1, s1, c2, s2)))
        return x.reshape(x.shape[0], -1)

    def fourier(self, n_bins: int) -> Complex:
        """The record's Fourier coefficients c_k = 1/N sum_t delta_t e^(-2 pi i k t / N), k = 0 .. n_bins - 1
        (N = meshes M), (k, n_bins): with e^(i alpha_r) = e^(2 pi i first / z1) e^(2 pi i r' (R / z1) / R) over the
        record's periods r', the orbit lands on the bins k = 0 (mod R), the pinion's part and its conjugate on
        k = +-R/z1 (mod R) and the gear's on k = +-R/z2, each k = q R + rho the M-point DFT at q of the part times
        e^(-2 pi i rho s / N)."""
        k_rows, _, M = self.nodes.shape
        R = self.meshes
        N = R * M
        s = np.arange(M)
        c = np.zeros((k_rows, n_bins), dtype=complex)
        parts: list[tuple[Complex, int, complex]] = [(self.nodes[:, 0], 0, 1.0)]
        for which, z in ((1, self.teeth[0]), (2, self.teeth[1])):
            turn = np.exp(2j * math.pi * (self.first % z) / z)
            y = self.nodes[:, which]
            parts += [(y, R // z, 0.5 * turn), (y.conj(), R - R // z, 0.5 * turn.conjugate())]
        for y, rho, weight in parts:
            bins = np.arange(rho, n_bins, R)
            if bins.size:
                dft = sfft.fft(y * np.exp(-2j * math.pi * rho * s / N), axis=-1)
                c[:, bins] += (weight / M) * dft[:, (bins // R) % M]
        return c
