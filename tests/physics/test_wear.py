"""Archard wear (spec 5; spec 9 check 7)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gearuq.physics.geometry import mesh_geometry
from gearuq.physics.params import TABLE2_RA_UM, preset
from gearuq.physics.stiffness import mesh_stiffness, phase_grid, tvms
from gearuq.physics.surface import fractal_parameters_from_ra, wm_rms_closed_form
from gearuq.physics.wear import (
    hertz_half_width,
    profile_error,
    sliding_distances,
    tooth_wear,
    wear_coefficient,
)

CFG = preset("paper")
GEO = mesh_geometry(CFG.pair)
RA = np.asarray(TABLE2_RA_UM)
D, G = fractal_parameters_from_ra(RA)
RQ = wm_rms_closed_form(D, G)


@pytest.fixture(scope="module")
def mesh():
    return tvms(CFG, {"Ra": RA}, n_phase=481)


def wear(mesh, N=1e8, **kw):
    return tooth_wear(GEO, mesh, meshing_count=N, rms_roughness=RQ, pressure_viscosity=2.2e-8, **kw)


def test_hertz_half_width_and_pressure_at_pitch_point():
    F = 50.0 / GEO.pinion.base_radius
    a = hertz_half_width(F, GEO.effective_radius(GEO.s_pitch), face_width=GEO.face_width,
                         plane_strain_modulus=GEO.plane_strain_modulus)
    assert a == pytest.approx(84.3e-6, rel=2e-3)
    assert 2 * F / (np.pi * a * GEO.face_width) == pytest.approx(0.93e9, rel=5e-3)


def test_sliding_vanishes_at_pitch_point_and_is_flodin_per_body():
    s = np.array([GEO.s_start, GEO.s_pitch, GEO.s_end])
    S1, S2 = sliding_distances(GEO, s, np.ones(3))
    assert S1[1] < 1e-14 and S2[1] < 1e-14
    v1, v2 = GEO.rolling_speeds(s)
    assert_allclose(S1, 2 * np.abs(1 - v2 / v1))
    assert_allclose(S2, 2 * np.abs(1 - v1 / v2))
    assert S1[0] > S2[0]  # the pinion root slides most


def test_wear_coefficient_scaling():
    k = wear_coefficient(1000.0, 5e-3, 1e-7, 2.2e-8, plane_strain_modulus=GEO.plane_strain_modulus)
    assert wear_coefficient(2000.0, 5e-3, 1e-7, 2.2e-8, plane_strain_modulus=GEO.plane_strain_modulus) == \
        pytest.approx(k * 2**1.219, rel=1e-12)
    assert wear_coefficient(1000.0, 5e-3, 2e-7, 2.2e-8, plane_strain_modulus=GEO.plane_strain_modulus) == \
        pytest.approx(k * 2**1.589, rel=1e-12)
    # +10 % on the pressure-viscosity coefficient halves k_w (G_w^-7.377)
    k_hi = wear_coefficient(1000.0, 5e-3, 1e-7, 2.2e-8 * 1.1, plane_strain_modulus=GEO.plane_strain_modulus)
    assert k / k_hi == pytest.approx(1.1**7.377, rel=1e-12)


def test_wear_exactly_linear_in_n(mesh):
    h1 = wear(mesh, 0.5e8).max_depth()[0]
    h3 = wear(mesh, 1.5e8).max_depth()[0]
    assert_allclose(h3 / h1, 3.0, rtol=1e-9)
    assert np.all(wear(mesh, 0.0).max_depth()[0] == 0.0)


def test_wear_zero_at_pitch_point_and_max_at_pinion_root():
    grid = phase_grid(GEO, np.array([0.0, GEO.pitch_phase, 0.5]), np.array([2, 1, 1]))
    m = mesh_stiffness(GEO, grid, torque=[50.0], contact_mode="hertz")
    w = tooth_wear(GEO, m, meshing_count=1e8, rms_roughness=RQ[3:], pressure_viscosity=2.2e-8)
    pinion = w.pinion_depth[0, :, 0]
    assert pinion[1] / np.nanmax(w.pinion_depth) < 1e-12
    s, hp, _ = wear(tvms(CFG, {"Ra": RA}, n_phase=481)).profile()
    assert np.all(s[np.argmax(hp, axis=1)] == pytest.approx(GEO.s_start, abs=1e-12))


def test_fig7_magnitudes(mesh):
    """P Fig 7 at N = 1e8: Ra3.2 close to 0.04 mm, Ra1.6 below 0.02 mm, an almost multiple increase."""
    pinion, gear = wear(mesh).max_depth()
    assert 0.03e-3 <= pinion[3] <= 0.06e-3
    assert pinion[2] < 0.02e-3
    assert pinion[3] / pinion[2] >= 2.0
    assert np.all(np.diff(pinion) > 0)  # grows with roughness
    assert_allclose(pinion, [0.0001e-3, 0.0007e-3, 0.0034e-3, 0.0436e-3], rtol=0.35)
    # Hertz sharing reproduces the spec's prototype to 3 digits
    hz = wear(tvms(preset("paper", contact_mode="hertz"), {"Ra": RA}, n_phase=481)).max_depth()
    assert hz[0][3] == pytest.approx(0.0436e-3, rel=5e-3)
    assert hz[1][3] == pytest.approx(0.0129e-3, rel=2e-2)


def test_gear_meshing_rule(mesh):
    ratio = wear(mesh).max_depth()[1]
    equal = wear(mesh, gear_meshing="equal").max_depth()[1]
    assert_allclose(equal / ratio, GEO.gear.teeth / GEO.pinion.teeth, rtol=1e-12)


def test_profile_error_is_least_worn_pair(mesh):
    w = wear(mesh)
    e = profile_error(w)
    tot = w.total_depth
    double = mesh.grid.pairs == 2
    assert_allclose(e[:, double], np.minimum(tot[:, double, 0], tot[:, double, 1]))
    assert_allclose(e[:, ~double], tot[:, ~double, 0])
    assert np.ptp(e[3]) == pytest.approx(40e-6, rel=0.05)  # spec 6: the Ra3.2, N = 1e8 ripple is ~40 um


def test_wear_update_switch_changes_the_profile_but_not_without_it(mesh):
    base = wear(mesh, 1.5e8)
    updated = wear(mesh, 1.5e8, update_steps=20)
    one = wear(mesh, 1.5e8, update_steps=1)
    assert_allclose(one.pinion_depth, base.pinion_depth, rtol=1e-12, equal_nan=True)  # one step = no update
    # re-sharing moves load away from the more worn pair: the double-zone maximum drops
    assert np.nanmax(updated.pinion_depth[3]) < np.nanmax(base.pinion_depth[3])
    assert_allclose(np.nansum(updated.pair_force, axis=-1), mesh.total_force[:, None] * np.ones(len(mesh.grid)),
                    rtol=1e-12)


def test_wear_inputs_are_validated(mesh):
    with pytest.raises(ValueError, match="meshing_count must satisfy meshing_count >= 0"):
        wear(mesh, -1.0)
    with pytest.raises(ValueError, match="gear_meshing must be one of"):
        wear(mesh, gear_meshing="both")


def test_the_wear_difference_to_the_spec_prototype_is_the_load_sharing_alone():
    """Ra 3.2, N = 1e8: 0.0436 mm with Hertz contact in the load sharing (the spec's prototype), 0.0428 mm with the
    rough contact's stiffness in it (P Eq 7 with K_i of the rough pair). Swapping only the pair loads between the
    two stiffness models swaps the wear exactly, so their 1.8 % difference is the load sharing and nothing else.
    Both readings of P Eq 7 (K_total = K_1 + K_2, or the mesh stiffness of Eq 32) give the same loads without
    inter-tooth coupling, hence 0.0428 mm: the spec's 0.0411 mm for rough sharing (4 % below) was wrong."""
    import dataclasses

    ra = {"Ra": [3.2]}
    rough = tvms(CFG, ra, n_phase=481)
    hertz = tvms(preset("paper", contact_mode="hertz"), ra, n_phase=481)
    rq = RQ[3:]

    def depth(m):
        return tooth_wear(GEO, m, meshing_count=1e8, rms_roughness=rq, pressure_viscosity=2.2e-8).max_depth()[0][0]

    assert depth(hertz) == pytest.approx(0.0436e-3, rel=2e-3)
    assert depth(rough) == pytest.approx(0.0428e-3, rel=2e-3)
    assert depth(dataclasses.replace(hertz, pair_force=rough.pair_force)) == pytest.approx(depth(rough), rel=1e-12)
    assert depth(dataclasses.replace(rough, pair_force=hertz.pair_force)) == pytest.approx(depth(hertz), rel=1e-12)
    # P Eq 7, both readings of K_total, with the rough pair stiffnesses K_i
    K = np.nan_to_num(rough.pair_stiffness)
    for K_total in (K.sum(axis=-1), rough.stiffness):
        loads = rough.total_force[:, None, None] * K / K_total[..., None]
        np.testing.assert_allclose(loads, rough.pair_force, rtol=1e-9, atol=1e-9)
        assert depth(dataclasses.replace(rough, pair_force=loads)) == pytest.approx(0.0428e-3, rel=2e-3)
