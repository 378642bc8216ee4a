"""TVMS by the potential-energy method (spec 4; spec 9 checks 2, 3 and 5) and an ISO 6336 cross-check."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad

from gearuq.physics.geometry import mesh_geometry
from gearuq.physics.params import TABLE2_RA_UM, GearPair, preset
from gearuq.physics.stiffness import (
    fillet_foundation_coefficients,
    mesh_stiffness,
    phase_grid,
    structural_compliance,
    tooth_compliance,
    tvms,
    uniform_phase_grid,
)

GEO = mesh_geometry(GearPair())
RA = np.asarray(TABLE2_RA_UM)


def test_hertz_stiffness():
    assert GEO.hertz_stiffness == pytest.approx(3.2003e9, rel=1e-3)


def test_sainsot_coefficients():
    assert_allclose(fillet_foundation_coefficients(GEO.pinion), (6.886, 1.195, 2.819, 0.470), atol=1e-3)
    assert_allclose(fillet_foundation_coefficients(GEO.gear), (6.908, 1.175, 3.458, 0.463), atol=1e-3)


def test_gauss_legendre_compliance_matches_adaptive_quadrature():
    tooth, E, nu, L = GEO.pinion, GEO.youngs_modulus, GEO.poisson_ratio, GEO.face_width
    beta = 0.3
    tc = tooth_compliance(tooth, np.array([beta]), youngs_modulus=E, poisson_ratio=nu, face_width=L)
    ab = tooth.base_half_angle

    def phi(a):
        return math.sin(a) + (ab - a) * math.cos(a)

    def bend(a):
        M = 1 + math.cos(beta) * ((ab - a) * math.sin(a) - math.cos(a))
        return 3 * M**2 * (ab - a) * math.cos(a) / (2 * E * L * phi(a) ** 3)

    involute = quad(bend, -beta, ab, epsabs=0, epsrel=1e-13)[0]
    # root segment by quadrature too
    rb, rf, d1, hr = tooth.base_radius, tooth.root_radius, tooth.root_segment_length, tooth.root_half_thickness
    y_c = rb * ((beta + ab) * math.sin(beta) + math.cos(beta))
    h_c = rb * ((beta + ab) * math.cos(beta) - math.sin(beta))
    d = y_c - rf * math.cos(tooth.root_segment_angle)
    root = quad(lambda x: ((d - x) * math.cos(beta) - h_c * math.sin(beta)) ** 2 / (E * 2 * hr**3 * L / 3), 0, d1)[0]
    assert tc.bending[0] == pytest.approx(involute + root, rel=1e-11)


def test_component_magnitudes_at_mid_path():
    sc = structural_compliance(GEO, np.array([8.04e-3]))
    assert 1 / sc.pinion.bending[0] == pytest.approx(5.7e9, rel=0.02)
    assert 1 / sc.pinion.shear[0] == pytest.approx(1.8e9, rel=0.02)
    assert 1 / sc.pinion.axial[0] == pytest.approx(7.1e10, rel=0.02)
    assert 1 / sc.pinion.foundation[0] == pytest.approx(9.1e8, rel=0.02)
    assert 1 / sc.gear.foundation[0] == pytest.approx(8.1e8, rel=0.02)


@pytest.fixture(scope="module")
def hertz():
    return tvms(preset("paper", contact_mode="hertz"), n_phase=481)


def test_single_pair_stiffness_shape(hertz):
    s = np.linspace(GEO.s_start, GEO.s_end, 801)
    k = 1 / (structural_compliance(GEO, s).total + 1 / GEO.hertz_stiffness)
    i = int(np.argmax(k))
    assert abs(s[i] - GEO.s_pitch) < 0.5e-3  # maximum within 0.5 mm of the pitch point
    assert np.all(np.diff(k[: i + 1]) > 0) and np.all(np.diff(k[i:]) < 0)  # unimodal
    assert k.min() >= 1.6e8 and k.max() <= 2.5e8
    assert k[0] == pytest.approx(1.685e8, rel=5e-3) and k[-1] == pytest.approx(1.675e8, rel=5e-3)


def iso6336_stiffness(z1, z2, eps):
    """ISO 6336-1 method B, basic rack, x = 0, solid gears: single stiffness c' and mesh stiffness c_gamma_alpha."""
    q = 0.04723 + 0.15551 / z1 + 0.25791 / z2  # mm um / N
    c_th = 1.0 / q
    c_single = 0.8 * c_th  # C_M = 0.8, C_R = C_B = 1, cos(beta) = 1
    c_mesh = c_single * (0.75 * eps + 0.25)
    return c_single, c_mesh  # N / (mm um)


def test_hertz_tvms_against_iso_6336(hertz):
    c_single, c_mesh = iso6336_stiffness(24, 40, GEO.contact_ratio)
    b_mm = GEO.face_width * 1e3
    assert hertz.mean()[0] == pytest.approx(c_mesh * b_mm * 1e6, rel=0.15)  # 3.57e8 N/m
    single_max = hertz.stiffness[0, hertz.grid.pairs == 1].max()
    assert single_max == pytest.approx(c_single * b_mm * 1e6, rel=0.15)  # 2.39e8 N/m
    # and the spec's prototype magnitudes
    assert hertz.mean()[0] == pytest.approx(3.62e8, rel=0.01)
    assert hertz.stiffness.min() == pytest.approx(2.41e8, rel=0.01)
    assert hertz.stiffness.max() == pytest.approx(4.30e8, rel=0.01)


def test_double_zone_stiffer_than_single_zone(hertz):
    k = hertz.stiffness[0]
    double = hertz.grid.pairs == 2
    assert k[double].min() > k[~double].max()
    # period 1/f_m: the value entering at phase 1 (single side) equals phase 0 of the next
    # cycle only after the new pair engages: stiffness at u = 1 (single) < u = 0 (double)
    assert k[-1] < k[0]
    assert np.mean(double[:-1]) == pytest.approx(GEO.contact_ratio - 1, abs=0.01)


def test_period_is_one_mesh():
    grid = phase_grid(GEO, np.array([0.1, 0.1, 0.7, 0.7]), np.array([2, 2, 1, 1]))
    m = mesh_stiffness(GEO, grid, torque=[50.0], contact_mode="hertz")
    assert m.stiffness[0, 0] == m.stiffness[0, 1] and m.stiffness[0, 2] == m.stiffness[0, 3]


def test_load_sharing_conserves_force_and_equalises_deflection():
    cfg = preset("paper")
    m = tvms(cfg, {"Ra": RA})
    assert_allclose(m.pair_force.sum(axis=-1), np.broadcast_to(m.total_force[:, None], (4, len(m.grid))), rtol=1e-13)
    double = m.grid.pairs == 2
    defl = m.pair_force / m.pair_stiffness
    assert_allclose(defl[:, double, 0], defl[:, double, 1], rtol=1e-10)
    # single zone: one pair, all the load
    assert_allclose(m.pair_force[:, ~double, 0], np.broadcast_to(m.total_force[:, None], (4, (~double).sum())),
                    rtol=1e-15)


def test_a_fully_plastic_rough_contact_fails_at_once_and_says_why():
    """D close to 1 puts the critical elastic spot area far above any spot (a_ec ~ 1e42 m^2 at D = 1.05): every spot
    is fully plastic, the fractal contact stiffness is zero, and the load sharing has no solution. The error says
    so instead of iterating on NaN; D = 1.1 at the same G and hardness still solves."""
    grid = uniform_phase_grid(GEO, 41)
    args = {"torque": np.array([50.0]), "G": np.array([7e-12]), "hardness": np.array([6e9])}
    with pytest.raises(RuntimeError, match=r"zero stiffness at D = 1\.05:.*fully plastic"):
        mesh_stiffness(GEO, grid, D=np.array([1.05]), **args)
    assert np.all(np.isfinite(mesh_stiffness(GEO, grid, D=np.array([1.1]), **args).stiffness))


def test_tvms_decreases_with_roughness_paper_preset():
    """Spec 9 check 5: 'replace' mode, kappa_c = 1e-3 (P Fig 12)."""
    mean = tvms(preset("paper"), {"Ra": RA}).mean()
    assert np.all(np.diff(mean) < 0)
    assert abs(mean[1] / mean[0] - 1) < 0.02
    assert 1 - mean[3] / mean[2] > 0.10
    assert_allclose(mean, [3.875e8, 3.851e8, 3.768e8, 2.962e8], rtol=3e-3)


def test_tvms_decreases_with_roughness_any_kappa():
    for kappa in (1.0, 1e-2, 1e-4):
        mean = tvms(preset("paper", kappa_c=kappa), {"Ra": RA}).mean()
        assert np.all(np.diff(mean) < 0), kappa


def test_options_change_named_results():
    ra = {"Ra": np.array([3.2])}
    replace = tvms(preset("paper"), ra).mean()[0]
    series = tvms(preset("paper", contact_mode="series"), ra).mean()[0]
    hertz = tvms(preset("paper", contact_mode="hertz"), ra).mean()[0]
    pure = tvms(preset("pure"), ra).mean()[0]
    coupled = tvms(preset("paper", coupling="surrogate", coupling_factor=0.3), ra).mean()[0]
    assert series < replace  # Hertz compliance added in series
    assert hertz == pytest.approx(3.618e8, rel=1e-3)  # independent of roughness
    assert pure == pytest.approx(3.885e8, rel=2e-3) and pure > replace  # kappa_c = 1: contact nearly rigid
    assert coupled < replace  # coupling compliance softens the double zone
    # hertz mode: no roughness dependence at all
    h = tvms(preset("paper", contact_mode="hertz"), {"Ra": RA}).mean()
    assert np.ptp(h) == 0.0


def test_pure_preset_tvms_insensitive_to_roughness():
    mean = tvms(preset("pure"), {"Ra": RA}).mean()
    assert np.ptp(mean) / mean[0] < 1e-3


def test_fractal_stiffness_grows_with_load():
    cfg = preset("paper")
    low = tvms(cfg, {"Ra": [3.2], "torque": [30.0]}).mean()[0]
    high = tvms(cfg, {"Ra": [3.2], "torque": [70.0]}).mean()[0]
    assert high > low
    h_low = tvms(preset("paper", contact_mode="hertz"), {"torque": [30.0]}).mean()[0]
    h_high = tvms(preset("paper", contact_mode="hertz"), {"torque": [70.0]}).mean()[0]
    assert h_low == pytest.approx(h_high, rel=1e-14)  # Hertz stiffness is load-independent


def test_batch_results_do_not_depend_on_batch_mates():
    rng = np.random.default_rng(5)
    n = 16
    inp = {"D": rng.uniform(1.4, 1.6, n), "G": rng.uniform(3e-12, 1.1e-11, n), "torque": rng.uniform(35, 65, n)}
    full = tvms(preset("paper"), inp, n_phase=61)
    perm = rng.permutation(n)
    shuffled = tvms(preset("paper"), {k: v[perm] for k, v in inp.items()}, n_phase=61)
    assert np.array_equal(full.stiffness[perm], shuffled.stiffness)  # same batch size: bitwise
    alone = tvms(preset("paper"), {k: v[3:4] for k, v in inp.items()}, n_phase=61)
    assert_allclose(alone.stiffness[0], full.stiffness[3], rtol=1e-12)


def test_uniform_grid_resolves_both_sides_of_the_jumps():
    grid = uniform_phase_grid(GEO, 121)
    edge = GEO.double_zone_end
    at_edge = np.nonzero(np.isclose(grid.phase, edge))[0]
    assert set(grid.pairs[at_edge]) == {1, 2}
    assert grid.phase[0] == 0.0 and grid.phase[-1] == 1.0 and len(grid) >= 121


def test_invalid_tvms_inputs():
    with pytest.raises(ValueError, match=r"torque must satisfy torque > 0 \[N m\]; got -1.0"):
        tvms(preset("paper"), {"torque": [-1.0]})
    with pytest.raises(ValueError, match="either Ra or D and G"):
        tvms(preset("paper"), {"Ra": [0.8], "D": [1.5]})
    with pytest.raises(ValueError, match="fixed gear-pair parameter"):
        tvms(preset("paper"), {"module": [2e-3]})
    with pytest.raises(ValueError, match="contact_mode must be one of"):
        mesh_stiffness(GEO, uniform_phase_grid(GEO, 21), torque=[50.0], contact_mode="rough")


# --- the compiled load sharing (gearuq.physics._stiffness_kernel) against the numpy path, its reference ---------

def _wide_inputs(n: int, seed: int) -> dict[str, np.ndarray]:
    """Samples over a wide range (D 1.2-1.95, G 1e-13-1e-9 m, T 1-1000 N m, H 1-10 GPa, kappa_c 1e-5-0.1; below
    D = 1.2 some samples are fully plastic, which the next test covers)."""
    rng = np.random.default_rng(seed)
    return {"D": rng.uniform(1.2, 1.95, n), "G": np.exp(rng.uniform(np.log(1e-13), np.log(1e-9), n)),
            "torque": np.exp(rng.uniform(0.0, np.log(1000.0), n)), "hardness": rng.uniform(1e9, 10e9, n),
            "kappa_c": np.exp(rng.uniform(np.log(1e-5), np.log(0.1), n)), "coupling_factor": rng.uniform(0.0, 0.3, n)}


@pytest.mark.parametrize("n", [1, 17, 37])
@pytest.mark.parametrize("mode", ["replace", "series"])
@pytest.mark.parametrize("coupling", ["off", "surrogate"])
def test_compiled_load_sharing_matches_the_numpy_path(n, mode, coupling):
    """Every result of the two backends within 1e-13 relative (both solve to rtol 1e-13 with the same arithmetic;
    only the transcendental functions' last bits differ, libm against numpy's), NaN at the same places."""
    inputs = _wide_inputs(n, seed=n)
    grid = uniform_phase_grid(GEO, 61)
    a, b = (mesh_stiffness(GEO, grid, contact_mode=mode, coupling=coupling, backend=backend, **inputs)
            for backend in ("numba", "numpy"))
    assert (b.grid.pairs == 2).any() and (b.grid.pairs == 1).any()
    for name in ("stiffness", "pair_stiffness", "contact_stiffness", "pair_force", "largest_spot", "real_area"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.array_equal(np.isnan(x), np.isnan(y)), name
        assert np.all(np.isfinite(y[..., 0])), name
        assert_allclose(x, y, rtol=1e-13, atol=0.0, err_msg=name)
    assert_allclose(a.pair_force.sum(axis=-1), np.broadcast_to(a.total_force[:, None], (n, len(grid))), rtol=1e-15)


def test_compiled_load_sharing_fails_as_the_numpy_path_does():
    """The same errors with the same texts: the first zero-stiffness sample of a batch (D close to 1) is named by
    both; with rtol < 0 no iteration can converge (only an exactly zero residual of the largest-spot solve stops
    it, which depends on rounding): both fail saying which solve did not converge."""
    grid = uniform_phase_grid(GEO, 41)
    args = {"torque": np.full(4, 50.0), "G": np.full(4, 7e-12), "hardness": np.full(4, 6e9)}
    D = np.array([1.5, 1.07, 1.05, 1.4])
    messages: dict[str, list[str]] = {"numba": [], "numpy": []}
    for backend, seen in messages.items():
        with pytest.raises(RuntimeError, match=r"zero stiffness at D = 1\.07:.*fully plastic") as err:
            mesh_stiffness(GEO, grid, D=D, backend=backend, **args)
        seen.append(str(err.value))
        for batch in ([0, 3], [0], [3]):
            with pytest.raises(RuntimeError, match="(largest-spot solve|load-sharing Newton iteration) did not "
                                                   "converge$") as err:
                mesh_stiffness(GEO, grid, D=D[batch], rtol=-1.0, backend=backend,
                               **{k: v[batch] for k, v in args.items()})
            seen.append(str(err.value))
    assert messages["numba"] == messages["numpy"]
    with pytest.raises(ValueError, match="backend"):
        mesh_stiffness(GEO, grid, D=D[:1], backend="fortran", **{k: v[:1] for k, v in args.items()})
