"""The whole chain on the paper's grid (spec 9 checks 8-10) and the chain's contract."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gearuq.physics.chain import DEFAULT_OUTPUTS, OUTPUTS, SERIES, evaluate_chain, paper_grid_inputs
from gearuq.physics.params import preset

RA = (0.4, 0.8, 1.6, 3.2)
N = (0.0, 0.5e8, 1.0e8, 1.5e8)


@pytest.fixture(scope="module")
def paper():
    return evaluate_chain(paper_grid_inputs(), preset("paper"), series=("spectrum",))


def grid(result, name):
    return result[name].reshape(4, 4)  # rows: Ra, columns: N


def test_paper_grid_inputs():
    inp = paper_grid_inputs()
    assert inp["Ra"].tolist() == [r for r in RA for _ in N]
    assert inp["meshing_count"].tolist() == list(N) * 4


def test_response_grows_with_roughness_and_wear(paper):
    """Spec 9 check 9 (P Fig 18): max|delta| and RMS non-decreasing in N and in Ra."""
    vmax, vrms = grid(paper, "vibration_max"), grid(paper, "vibration_rms")
    assert np.all(np.diff(vmax, axis=1) >= 0) and np.all(np.diff(vmax[1:], axis=1) > 0)
    assert np.all(np.diff(vrms, axis=1) >= -1e-3 * vrms[:, 1:])
    assert np.all(np.diff(vmax, axis=0) >= 0) and np.all(np.diff(vrms, axis=0) >= 0)
    for j in (0, 1):  # "little difference below Ra1.6"
        assert abs(vmax[1, j] / vmax[0, j] - 1) < 0.03
    assert vmax[3, 3] >= 2 * vmax[0, 1]
    # the spec prototype's magnitudes, loosely
    assert vmax[0, 0] == pytest.approx(13.3e-6, rel=0.05)
    assert vmax[3, 3] == pytest.approx(44.9e-6, rel=0.10)


def test_spectrum_peaks_at_mesh_harmonics(paper):
    """Spec 9 check 8: the spectrum of delta - mean peaks at 800 Hz or a harmonic (bin 120 of the 6.667 Hz grid)."""
    f = paper.coords["frequency"]
    assert f[1] == pytest.approx(800.0 / 120.0, rel=1e-12)
    peak = f[np.argmax(paper["deflection_spectrum"], axis=1)]
    assert_allclose(peak / 800.0, np.round(peak / 800.0), atol=1e-9)
    assert np.all(peak >= 800.0)
    h = paper["mesh_harmonic_amplitude"]
    assert h.shape == (16, 3) and np.all(h[:, 0] > 0)


def test_wear_outputs_follow_the_wear_stage(paper):
    w = grid(paper, "wear_depth_max_pinion")
    assert np.all(w[:, 0] == 0.0)
    assert_allclose(w[:, 3] / w[:, 1], 3.0, rtol=1e-9)
    assert 0.03e-3 <= w[3, 2] <= 0.06e-3
    assert np.all(grid(paper, "wear_depth_max") >= w)


def test_tvms_outputs(paper):
    t = grid(paper, "tvms_mean")
    assert_allclose(t[:, 0], [3.875e8, 3.851e8, 3.768e8, 2.962e8], rtol=3e-3)
    assert np.all(np.ptp(t, axis=1) == 0.0)  # wear does not feed back into the stiffness (paper's model)
    assert np.all(grid(paper, "tvms_min") < t) and np.all(grid(paper, "tvms_max") > t)


def test_contact_loss_fraction_flags_the_worn_samples(paper):
    c = grid(paper, "contact_loss_fraction")
    assert np.all(c[:3] == 0.0)
    assert c[3, 0] == 0.0 and c[3, 3] > 0.1


def test_outputs_have_units_and_dims():
    for name, info in OUTPUTS.items():
        assert info.unit and info.long_name, name
    r = evaluate_chain({"Ra": [0.8, 1.6]}, outputs=["vibration_max", "imf_centre_frequency", "sideband_amplitude"],
                       series=SERIES)
    assert r.units["vibration_max"] == "m"
    assert r["sideband_amplitude"].shape == (2, 3, 4) and r.dims("sideband_amplitude") == ("sample", "harmonic",
                                                                                           "sideband")
    assert r["imf"].shape[:2] == (2, 4) and r.coords["vmd_time"].size == r["imf"].shape[2]
    assert r["deflection"].shape == (2, r.coords["time"].size)
    assert r["wear_pinion"].shape == (2, r.coords["position"].size)
    assert r["mesh_stiffness"].shape == (2, r.coords["phase"].size)
    assert np.all(np.diff(r.coords["position"]) >= 0) and np.all(np.diff(r.coords["phase"]) >= 0)
    assert set(DEFAULT_OUTPUTS) <= set(evaluate_chain({"Ra": [0.8]}).outputs)


def test_outputs_do_not_depend_on_batch_mates():
    rng = np.random.default_rng(11)
    n = 6
    inp = {"D": rng.uniform(1.40, 1.60, n), "G": rng.uniform(3e-12, 1.1e-11, n),
           "torque": rng.uniform(35, 65, n), "meshing_count": rng.uniform(0.5e8, 1.5e8, n)}
    outs = ["vibration_max", "vibration_rms", "imf1_max", "wear_depth_max", "tvms_mean", "mesh_harmonic_amplitude"]
    full = evaluate_chain(inp, outputs=outs)
    perm = rng.permutation(n)
    shuffled = evaluate_chain({k: v[perm] for k, v in inp.items()}, outputs=outs)
    alone = evaluate_chain({k: v[2:3] for k, v in inp.items()}, outputs=outs)
    for name in outs:
        assert np.array_equal(full[name][perm], shuffled[name]), name  # same batch size: bitwise
        assert_allclose(alone[name][0], full[name][2], rtol=1e-12, err_msg=name)


def test_ra_input_equals_table2_fractal_parameters():
    a = evaluate_chain({"Ra": [1.6]}, outputs=["vibration_rms", "fractal_dimension", "fractal_scale"])
    b = evaluate_chain({"D": [1.498], "G": [0.696e-11]}, outputs=["vibration_rms"])
    assert a["fractal_dimension"][0] == pytest.approx(1.498, abs=1e-14)
    assert a["vibration_rms"][0] == pytest.approx(b["vibration_rms"][0], rel=1e-12)


def test_roughness_realisation_options():
    inp = {"Ra": [3.2]}
    closed = evaluate_chain(inp, outputs=["rms_roughness", "wear_depth_max_pinion"])
    one = evaluate_chain(inp, preset("paper", roughness_realisation="study", surface_seed=7),
                         outputs=["rms_roughness", "wear_depth_max_pinion"])
    assert one["rms_roughness"][0] != closed["rms_roughness"][0]
    assert one["rms_roughness"][0] == pytest.approx(closed["rms_roughness"][0], rel=0.5)
    # the median of 20 seeds passes check 7's window, as the closed form does
    depths = [evaluate_chain(inp, preset("paper", roughness_realisation="study", surface_seed=s),
                             outputs=["wear_depth_max_pinion"])["wear_depth_max_pinion"][0] for s in range(20)]
    assert 0.03e-3 <= np.median(depths) <= 0.06e-3
    per = evaluate_chain({"Ra": [3.2, 3.2], "surface_seed": [1, 2]},
                         preset("paper", roughness_realisation="per_sample"), outputs=["rms_roughness"])
    assert per["rms_roughness"][0] != per["rms_roughness"][1]
    with pytest.raises(ValueError, match="per-sample 'surface_seed'"):
        evaluate_chain(inp, preset("paper", roughness_realisation="per_sample"), outputs=["rms_roughness"])
    ra = evaluate_chain(inp, preset("paper", rrms_source="ra"), outputs=["rms_roughness"])
    assert ra["rms_roughness"][0] == pytest.approx(np.sqrt(np.pi / 2) * 3.2e-6, rel=1e-12)


def test_chain_rejects_bad_requests():
    with pytest.raises(ValueError, match="unknown output 'vibration_peak'"):
        evaluate_chain({"Ra": [0.8]}, outputs=["vibration_peak"])
    with pytest.raises(ValueError, match="series must be among"):
        evaluate_chain({"Ra": [0.8]}, series=("waveform",))
    with pytest.raises(ValueError, match="D must satisfy 1 < D < 2"):
        evaluate_chain({"D": [2.0]})
    with pytest.raises(ValueError, match="same number of samples"):
        evaluate_chain({"D": [1.5, 1.6], "torque": [50.0, 60.0, 70.0]})


def test_imf1_more_sensitive_to_roughness_than_to_wear():
    """Spec 9 check 10 (P Fig 21), paper preset: IMF1_max grows with Ra at each N, and its relative spread across
    Ra (at fixed N) exceeds its spread across N (at fixed Ra)."""
    r = evaluate_chain(paper_grid_inputs(), preset("paper"),
                       outputs=["imf1_max", "imf_centre_frequency", "vmd_reconstruction_error"])
    g = r["imf1_max"].reshape(4, 4)
    assert np.all(np.diff(g, axis=0) > 0)
    spread_over_ra = (g.max(axis=0) - g.min(axis=0)) / g.min(axis=0)
    spread_over_n = (g.max(axis=1) - g.min(axis=1)) / g.min(axis=1)
    assert spread_over_ra.min() > spread_over_n.max()
    f = r["imf_centre_frequency"]
    assert np.all(np.diff(f, axis=1) > 0)  # 4 modes, ascending
    assert np.all(np.abs(f[:, 1] - 800.0) < 0.1 * 800.0) or np.any(np.abs(f - 800.0) < 10.0)
    # reported, not asserted tightly: K = 4 cannot hold the >= 8 in-band mesh harmonics (spec 9 check 10)
    assert np.all((r["vmd_reconstruction_error"] > 0.0) & (r["vmd_reconstruction_error"] < 1.0))


def test_output_coords_match_the_evaluated_coords():
    from gearuq.physics.chain import output_coords

    cfg = preset("paper")
    r = evaluate_chain({"Ra": [1.6]}, cfg, series=SERIES)
    expected = output_coords(cfg)
    for dim, values in r.coords.items():
        assert np.array_equal(values, expected[dim]), dim
    for name in r.outputs:
        for axis, dim in enumerate(r.dims(name)[1:], start=1):
            assert r[name].shape[axis] == expected[dim].size, (name, dim)


def test_the_physics_package_exports_the_chain_and_every_stage():
    import gearuq.physics as physics
    from gearuq.physics import chain, dynamics, outputs, stiffness, wear

    assert physics.evaluate_chain is chain.evaluate_chain and physics.OUTPUTS is outputs.OUTPUTS
    for name in physics.__all__:
        assert getattr(physics, name) is not None, name
    for stage in (stiffness.mesh_stiffness, stiffness.tvms, wear.tooth_wear, wear.profile_error, dynamics.simulate,
                  dynamics.dynamic_tables):
        assert getattr(physics, stage.__name__) is stage
