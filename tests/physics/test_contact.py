"""Fractal contact stiffness (spec 3; spec 9 check 4) with an independent quadrature cross-check."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad

from gearuq.physics.contact import (
    _spot_load,
    _spot_stiffness,
    contact_load,
    contact_stiffness_from_spot,
    curvature_coefficient,
    domain_extension_factor,
    fractal_contact_constants,
    fractal_contact_stiffness,
    largest_spot_area,
)
from gearuq.physics.geometry import mesh_geometry
from gearuq.physics.params import TABLE2_RA_UM, GearPair
from gearuq.physics.surface import fractal_parameters_from_ra

GEO = mesh_geometry(GearPair())
H = 6.0e9
F0 = 50.0 / GEO.pinion.base_radius  # 2217 N


def constants(D, G, hardness=H):
    return fractal_contact_constants(D, G, hardness, contact_modulus=GEO.contact_modulus,
                                     hardness_coefficient=GEO.hardness_coefficient)


def table2():
    return fractal_parameters_from_ra(np.asarray(TABLE2_RA_UM))


def test_psi_values():
    D = np.array([1.588, 1.542, 1.498, 1.417])
    assert_allclose(domain_extension_factor(D), [1.93646, 1.96902, 2.00227, 2.06960], atol=1e-4)


def test_psi_solves_the_wk_equation():
    D = np.linspace(1.05, 1.95, 19)
    psi = domain_extension_factor(D)
    e = (2 - D) / D
    assert_allclose((psi ** ((2 - D) / 2) - (1 + psi ** (-D / 2)) ** (-e)) / e, 1.0, atol=1e-12)


def test_critical_areas_of_the_spec():
    c = constants(*table2())
    assert_allclose(c.area_elastic, [3.77e-18, 2.27e-17, 1.55e-16, 5.82e-15], rtol=5e-3)
    assert np.all(c.area_elastic > c.area_ep1) and np.all(c.area_ep1 > c.area_plastic)


def test_load_balance_and_stiffness_match_an_independent_quadrature():
    """Integrate n(a) P(a) and n(a) k(a) numerically from the K-E laws written in (delta, R)."""
    D, G = table2()
    c = constants(D, G)
    aL = largest_spot_area(c, np.full(4, F0))
    assert_allclose(contact_load(c, aL), F0, rtol=1e-12)
    Es, lg = GEO.contact_modulus, math.log(1.5)
    Kv = GEO.hardness_coefficient
    for i in range(4):
        d, g, psi = D[i], G[i], c.psi[i]

        def n(a, d=d, psi=psi, a_L=aL[i]):
            return d / 2 * psi ** ((2 - d) / 2) * a_L ** (d / 2) * a ** (-(d + 2) / 2)

        def laws(a, d=d, g=g):
            delta = g ** (d - 1) * lg**0.5 * a ** ((2 - d) / 2)
            R = a ** (d / 2) / (math.pi**2 * g ** (d - 1) * lg**0.5)
            dc = (math.pi * Kv * H / (2 * Es)) ** 2 * R
            w = delta / dc
            Pc = 4 / 3 * Es * R**0.5 * dc**1.5
            if w <= 1:
                return 4 / 3 * Es * R**0.5 * delta**1.5, 2 * Es * (R * delta) ** 0.5
            if w <= 6:
                return 1.03 * Pc * w**1.425, 1.03 * 1.425 * Pc / dc * w**0.425
            if w <= 110:
                return 1.40 * Pc * w**1.263, 1.40 * 1.263 * Pc / dc * w**0.263
            return H * 2 * math.pi * R * delta, 0.0

        cuts = [-200.0] + sorted(math.log(x) for x in (c.area_plastic[i], c.area_ep1[i], c.area_elastic[i]))
        cuts.append(math.log(aL[i]))
        F = K = 0.0
        for lo, hi in zip(cuts[:-1], cuts[1:], strict=True):
            F += quad(lambda u: laws(math.exp(u))[0] * n(math.exp(u)) * math.exp(u), lo, hi, epsrel=1e-12, limit=200)[0]
            K += quad(lambda u: laws(math.exp(u))[1] * n(math.exp(u)) * math.exp(u), lo, hi, epsrel=1e-12, limit=200)[0]
        assert F == pytest.approx(F0, rel=1e-9)
        assert contact_stiffness_from_spot(c, aL)[i] == pytest.approx(K, rel=1e-9)


def test_pure_model_magnitudes_and_trends():
    D, G = table2()
    c = constants(D, G)
    r1, r2 = GEO.curvature_radii(GEO.s_pitch)
    res = fractal_contact_stiffness(c, np.full(4, F0), r1, r2, kappa_c=1.0)
    # spec 3.3 [X]: 1.02e14, 3.90e13, 1.23e13, 1.21e12 N/m
    assert_allclose(res.stiffness, [1.02e14, 3.90e13, 1.23e13, 1.21e12], rtol=1.5e-2)
    assert np.all(np.diff(res.stiffness) < 0)  # strictly decreasing in Ra at fixed load
    assert np.all((res.load_exponent >= 0.8) & (res.load_exponent <= 1.05))
    # spec 3.4: saturated MB model, A_r / A_a = 110, 121, 93, 33
    assert_allclose(res.real_area / 3.0e-6, [110, 121, 93, 33], rtol=0.05)


def test_load_exponent_matches_finite_difference():
    D, G = table2()
    c = constants(D, G)
    r1, r2 = GEO.curvature_radii(GEO.s_pitch)
    h = 1e-5
    lo = fractal_contact_stiffness(c, np.full(4, F0 * (1 - h)), r1, r2).unscaled_stiffness
    hi = fractal_contact_stiffness(c, np.full(4, F0 * (1 + h)), r1, r2).unscaled_stiffness
    fd = (np.log(hi) - np.log(lo)) / (np.log1p(h) - np.log1p(-h))
    exact = fractal_contact_stiffness(c, np.full(4, F0), r1, r2).load_exponent
    assert_allclose(exact, fd, rtol=1e-6)


def test_regime_laws_are_nearly_continuous_at_the_elastic_plastic_boundaries():
    c = constants(np.array([1.45]), np.array([7e-12]))
    for boundary in (c.area_elastic, c.area_ep1):
        below = np.log(boundary) - 1e-9
        above = np.log(boundary) + 1e-9
        for law in (_spot_load, _spot_stiffness):
            ratio = law(c, below) / law(c, above)
            assert 0.8 < ratio[0] < 1.2


def test_elastic_part_matches_the_jiang_closed_form():
    D, G = np.array([1.42]), np.array([1e-11])
    c = constants(D, G)
    aL = np.array([3e-5])
    # hardness so high that the whole distribution above a tiny a_ec is elastic
    c_el = constants(D, G, hardness=1e15)
    K = contact_stiffness_from_spot(c_el, aL)
    Es = GEO.contact_modulus
    d = D[0]
    closed = (2 * Es / math.pi) * d / (d - 1) * c_el.psi[0] ** ((2 - d) / 2) * aL[0] ** (d / 2) * (
        c_el.area_elastic[0] ** ((1 - d) / 2) - aL[0] ** ((1 - d) / 2))
    plastic_share = contact_stiffness_from_spot(c_el, c_el.area_elastic)[0]
    assert K[0] == pytest.approx(closed + plastic_share * (aL[0] / c_el.area_elastic[0]) ** (d / 2), rel=1e-10)
    assert c.area_elastic[0] > c_el.area_elastic[0]


def test_largest_spot_is_independent_of_batch_mates():
    D, G = table2()
    c = constants(D, G)
    loads = np.array([[100.0, 2217.0, 5000.0]] * 4)
    full = largest_spot_area(c, loads)
    one = largest_spot_area(constants(D[2:3], G[2:3]), loads[2:3])
    assert np.array_equal(full[2], one[0])


def test_curvature_coefficient_is_a_tiny_correction():
    r1, r2 = GEO.curvature_radii(GEO.s_pitch)
    lam = curvature_coefficient(F0, r1, r2, contact_modulus=GEO.contact_modulus)
    assert 1.0 < lam < 1.001


def test_invalid_contact_inputs():
    with pytest.raises(ValueError, match="1 < D < 2"):
        constants(np.array([2.1]), np.array([1e-11]))
    with pytest.raises(ValueError, match="load must satisfy load > 0"):
        largest_spot_area(constants(np.array([1.5]), np.array([7e-12])), np.array([-1.0]))
