"""W-M profiles and surfaces, RMS roughness and the Table 2 calibration (spec 2; spec 9 check 6)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gearuq.physics.params import TABLE2_D, TABLE2_G, TABLE2_RA_UM
from gearuq.physics.surface import (
    fractal_parameters_from_ra,
    ra_from_fractal_dimension,
    ra_from_roughness_scale,
    rms_roughness,
    wm_phases,
    wm_profile,
    wm_rms_closed_form,
    wm_surface,
    wm_term_count,
)

L_R = 1.0e-3
X = np.arange(4096) / 4096 * L_R


def test_term_count_cutoff_rule():
    assert wm_term_count(4096, 1.5) == 19  # n_max = floor(ln 2048 / ln 1.5) = 18


def test_profile_scales_exactly_as_g_to_the_d_minus_1():
    phases = wm_phases(7, 1, 19)
    for D in (1.2, 1.5, 1.8):
        z1 = wm_profile(X, D, 5e-12, phases)
        z2 = wm_profile(X, D, 5e-12 * 3.7, phases)
        assert_allclose(z2, 3.7 ** (D - 1) * z1, rtol=1e-12)


def test_profile_is_vectorised_over_samples():
    phases = wm_phases(3, 5, 19)
    D = np.linspace(1.3, 1.7, 5)
    G = np.linspace(3e-12, 1e-11, 5)
    batch = wm_profile(X, D, G, phases)
    assert batch.shape == (5, X.size)
    for i in range(5):
        assert_allclose(batch[i], wm_profile(X, D[i], G[i], phases[i])[0], rtol=0, atol=0)


def test_profile_starts_at_zero_and_phases_are_seeded():
    z = wm_profile(X, 1.5, 7e-12, wm_phases(11, 1, 19))
    assert z[0, 0] == pytest.approx(0.0, abs=1e-20)  # cos(phi) - cos(0 + phi) at x = 0
    assert_allclose(wm_phases(11, 2, 19), wm_phases(11, 2, 19))
    assert not np.allclose(wm_phases(11, 2, 19), wm_phases(12, 2, 19))


def test_numeric_rms_over_20_draws_matches_closed_form():
    D, G = fractal_parameters_from_ra(np.asarray(TABLE2_RA_UM))
    phases = wm_phases(2023, 20, 19)
    for d, g in zip(D, G, strict=True):
        numeric = rms_roughness(wm_profile(X, d, g, phases)).mean()
        assert numeric == pytest.approx(float(wm_rms_closed_form(d, g)), rel=0.10)


def test_closed_form_values_of_the_spec():
    D, G = fractal_parameters_from_ra(np.asarray(TABLE2_RA_UM))
    assert_allclose(wm_rms_closed_form(D, G) * 1e6, [0.0089, 0.0253, 0.0674, 0.338], rtol=1e-2)


def test_rms_trends_in_ra_d_and_g():
    D, G = fractal_parameters_from_ra(np.asarray(TABLE2_RA_UM))
    r = wm_rms_closed_form(D, G)
    assert np.all(np.diff(r) > 0)  # increasing through Table 2
    assert wm_rms_closed_form(1.51, 7e-12) < wm_rms_closed_form(1.50, 7e-12)  # dR/dD < 0
    assert wm_rms_closed_form(1.50, 7.1e-12) > wm_rms_closed_form(1.50, 7e-12)  # dR/dG > 0


def test_rms_of_a_known_signal():
    t = np.linspace(0, 1, 1000, endpoint=False)
    assert rms_roughness(3.0 + 2.0 * np.sin(2 * np.pi * 5 * t)) == pytest.approx(np.sqrt(2.0), rel=1e-12)


def test_surface_is_the_sum_of_two_profiles():
    px, py = wm_phases(1, 1, 19)[0], wm_phases(2, 1, 19)[0]
    y = X[:64]
    z = wm_surface(X[:128], y, (1.5, 1.6), (7e-12, 5e-12), (px, py))
    assert z.shape == (64, 128)
    zx = wm_profile(X[:128], 1.5, 7e-12, px)[0]
    zy = wm_profile(y, 1.6, 5e-12, py)[0]
    assert_allclose(z, zy[:, None] + zx[None, :], rtol=1e-14)


def test_calibration_exact_at_table_rows():
    D, G = fractal_parameters_from_ra(np.asarray(TABLE2_RA_UM))
    assert_allclose(D, TABLE2_D, rtol=0, atol=1e-14)
    assert_allclose(G, TABLE2_G, rtol=1e-13)


def test_calibration_is_continuous_and_monotone():
    ra = np.geomspace(0.4, 3.2, 2001)
    D, G = fractal_parameters_from_ra(ra)
    assert np.all(np.diff(D) < 0) and np.all(np.diff(G) > 0)
    assert np.max(np.abs(np.diff(D))) < 1e-3  # no jump at the nodes
    # piecewise linear in log Ra: midpoint in log between rows 0.4 and 0.8
    Dm, Gm = fractal_parameters_from_ra(np.sqrt(0.4 * 0.8))
    assert Dm == pytest.approx(0.5 * (1.588 + 1.542), abs=1e-12)
    assert Gm == pytest.approx(np.sqrt(0.342e-11 * 0.490e-11), rel=1e-12)


def test_calibration_refuses_outside_table_unless_asked():
    with pytest.raises(ValueError, match=r"Ra must satisfy 0.4 <= Ra <= 3.2.*extrapolate=True"):
        fractal_parameters_from_ra(6.3)
    with pytest.raises(ValueError, match="Ra must satisfy"):
        fractal_parameters_from_ra([0.8, 0.2])
    D, G = fractal_parameters_from_ra(6.3, extrapolate=True)
    assert D < 1.417 and G > 0.997e-11


def test_inverse_calibration_round_trips():
    ra = np.array([0.5, 1.0, 2.5])
    D, G = fractal_parameters_from_ra(ra)
    assert_allclose(ra_from_fractal_dimension(D), ra, rtol=1e-12)
    assert_allclose(ra_from_roughness_scale(G), ra, rtol=1e-12)


def test_invalid_fractal_parameters():
    with pytest.raises(ValueError, match="1 < D < 2"):
        wm_profile(X, 2.0, 1e-11, wm_phases(0, 1, 19))
    with pytest.raises(ValueError, match="G must satisfy G > 0"):
        wm_rms_closed_form(1.5, -1e-12)
