"""The contact-loss force law (spec 6; issue 11): switching instants resolved, back-flank clearance, sign of the force.

Samples of the main study are drawn here from its distributions (studies/sobol.toml: D uniform [1.40, 1.60],
G log-uniform [3e-12, 1.1e-11] m, torque truncated normal 50 +- 5 on [35, 65] N m, meshing count uniform
[0.5e8, 1.5e8], preset 'paper' with contact_loss = true) with a fixed numpy seed, not by its Sobol' design:
the physics tests do not use the study layer.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import stats

from gearuq.physics.chain import evaluate_chain
from gearuq.physics.geometry import mesh_geometry
from gearuq.physics.params import preset
from gearuq.physics.reference import reference_response

from ._halving import assert_halving_within_a_tenth_of_a_percent

MAIN = preset("paper", contact_loss=True)
HEAVY = {"D": [1.4124907825721806], "G": [6.832080168374365e-12], "torque": [49.299395925669515],
         "meshing_count": [141248488.01439628]}  # separates 37 % of the record, 10 switches per mesh period
BACK_FLANK = {"Ra": [3.2], "meshing_count": [1.5e8], "backlash": [20e-6]}


def main_study_draw(n: int, seed: int) -> dict[str, np.ndarray]:
    """n samples from the main study's input distributions (fixed numpy seed)."""
    rng = np.random.default_rng(seed)
    return {
        "D": rng.uniform(1.40, 1.60, n),
        "G": np.exp(rng.uniform(np.log(3e-12), np.log(1.1e-11), n)),
        "torque": stats.truncnorm(-3.0, 3.0, loc=50.0, scale=5.0).rvs(n, random_state=rng),
        "meshing_count": rng.uniform(0.5e8, 1.5e8, n),
    }


@pytest.fixture(scope="module")
def separating():
    """The samples of a 200-sample draw that separate (59 of them), at the default step and at half of it."""
    inputs = main_study_draw(200, seed=11)
    outs = ["vibration_max", "vibration_rms", "vibration_mean", "imf1_max", "imf1_ac_max", "imf1_ac_frequency",
            "mesh_force_min", "mesh_force_max", "contact_loss_fraction"]
    first = evaluate_chain(inputs, MAIN, outputs=["contact_loss_fraction"])
    sep = first["contact_loss_fraction"] > 0.0
    chosen = {k: v[sep] for k, v in inputs.items()}
    base = evaluate_chain(chosen, MAIN, outputs=outs)
    fine = evaluate_chain(chosen, MAIN.replace(steps_per_mesh=2 * MAIN.settings.steps_per_mesh), outputs=outs)
    return base, fine, chosen


def test_step_halving_changes_the_outputs_of_separating_samples_by_at_most_a_tenth_of_a_percent(separating):
    base, fine, _ = separating
    assert base["vibration_max"].size >= 40
    for name in ("vibration_max", "vibration_rms", "mesh_force_max", "imf1_ac_max"):
        assert_allclose(fine[name], base[name], rtol=1e-3, atol=0.0, err_msg=name)
    # the force minimum is exactly 0 while the mesh is separated (no back flank here)
    assert np.array_equal(base["mesh_force_min"] == 0.0, fine["mesh_force_min"] == 0.0)
    assert_allclose(fine["mesh_force_min"], base["mesh_force_min"], rtol=1e-3, atol=0.0)
    # quantities that can be near zero: 0.1 % of the record, and of the deflection's RMS for the mean and for
    # IMF1, which carries the mean (about 1 um in the heaviest separations, against a maximum of 50 um)
    assert np.all(np.abs(fine["contact_loss_fraction"] - base["contact_loss_fraction"]) <= 1e-3)
    for name in ("vibration_mean", "imf1_max"):
        assert np.all(np.abs(fine[name] - base[name]) <= 1e-3 * np.maximum(np.abs(base[name]),
                                                                           base["vibration_rms"])), name
    # the lowest oscillatory mode stays on its branch (the f_m line)
    assert_allclose(fine["imf1_ac_frequency"], base["imf1_ac_frequency"], rtol=1e-3)
    assert np.all(np.abs(base["imf1_ac_frequency"] - 800.0) < 0.1 * 800.0)


def test_step_halving_changes_no_output_by_more_than_a_tenth_of_a_percent_with_contact_loss():
    """Every feature, on 40 samples of the main study's distributions (separating and not)."""
    inputs = main_study_draw(40, seed=5)
    base = evaluate_chain(inputs, MAIN)
    fine = evaluate_chain(inputs, MAIN.replace(steps_per_mesh=2 * MAIN.settings.steps_per_mesh))
    assert (base["contact_loss_fraction"] > 0.0).sum() >= 8
    static = inputs["torque"] / mesh_geometry(MAIN.pair).pinion.base_radius
    assert len(assert_halving_within_a_tenth_of_a_percent(base, fine, static)) >= 35


def test_a_longer_transient_changes_no_output_of_separating_samples_by_more_than_a_tenth_of_a_percent(separating):
    """The record starts in the steady state: twice the transient changes nothing beyond the halving tolerances.
    (With 60 transient meshes, the earlier default, separating samples still moved by up to 0.6 % in the VMD
    mode maxima and 0.2 % in the transmission error.)"""
    chosen = separating[2]
    base = evaluate_chain(chosen, MAIN)
    longer = evaluate_chain(chosen, MAIN.replace(transient_meshes=2 * MAIN.settings.transient_meshes))
    static = chosen["torque"] / mesh_geometry(MAIN.pair).pinion.base_radius
    assert len(assert_halving_within_a_tenth_of_a_percent(base, longer, static)) >= 35


@pytest.mark.slow
@pytest.mark.parametrize("inputs", [{"Ra": [3.2], "meshing_count": [1.5e8]}, HEAVY, BACK_FLANK],
                         ids=["Ra3.2_N1.5e8", "heavy_main_study_sample", "back_flank_20um"])
def test_chain_at_its_defaults_against_solve_ivp_dop853_with_events(inputs, monkeypatch):
    """The literal 12-state model by DOP853 (rtol 1e-10), its force law switched at terminal events located on
    its dense output: max and RMS within 0.1 %, the same number of switches."""
    import gearuq.physics.chain as chain

    switches = []
    simulate = chain.simulate

    def spy(*args, **kwargs):
        response = simulate(*args, **kwargs)
        switches.append(response.stats["contact_switches"][0])
        return response

    monkeypatch.setattr(chain, "simulate", spy)
    outs = ["vibration_max", "vibration_rms", "contact_loss_fraction", "back_flank_contact_fraction",
            "mesh_force_max", "mesh_force_min"]
    ours = evaluate_chain(inputs, MAIN, outputs=outs)
    ref = reference_response(MAIN, inputs)
    assert ref.switches > 500  # these samples separate every mesh period
    assert switches == [ref.switches]  # every switch of the reference, and no other
    assert ours["vibration_max"][0] == pytest.approx(ref.max_abs, rel=1e-3)
    assert ours["vibration_rms"][0] == pytest.approx(ref.rms, rel=1e-3)
    assert ours["mesh_force_max"][0] == pytest.approx(ref.force_max, rel=1e-3)
    assert ours["contact_loss_fraction"][0] == pytest.approx(ref.negative_fraction, abs=1e-3)
    assert ours["back_flank_contact_fraction"][0] == pytest.approx(ref.back_contact_fraction, abs=1e-3)
    if ref.back_contact_fraction > 0.0:
        # back-flank contact with the clearance backlash + e_w: about -1245 N at Ra 3.2, N = 1.5e8, 20 um
        assert ours["mesh_force_min"][0] == pytest.approx(ref.force_min, rel=1e-2)
        assert -1400.0 < ours["mesh_force_min"][0] < -1100.0
    else:
        assert ours["mesh_force_min"][0] == 0.0


def test_the_back_flank_clearance_is_the_backlash_plus_the_wear_error():
    """The back flank is not worn: it engages where delta < -(backlash + e_w), never at delta = -backlash alone.
    With e_w up to 61 um at Ra 3.2, N = 1.5e8, a 20 um backlash lets the back flank touch only briefly."""
    r = evaluate_chain(BACK_FLANK, MAIN, outputs=["mesh_force_min", "back_flank_contact_fraction",
                                                   "profile_error_max"], series=("time", "tvms"))
    assert r["profile_error_max"][0] > 50e-6
    assert 0.0 < r["back_flank_contact_fraction"][0] < 0.05
    d, F = r["deflection"][0], r["mesh_force"][0]
    # e_w at each recorded instant, from the TVMS series over one mesh cycle (phase of the record's nodes)
    phase = np.mod(r.coords["time"] * 800.0, 1.0)
    e_w = np.interp(phase, r.coords["phase"], r["profile_error"][0])
    back = F < 0.0
    assert back.any()
    assert np.all(d[back] < -(20e-6 + e_w[back]) + 0.5e-6)  # in back contact only beyond the clearance
    # a clearance of the backlash alone would have the back flank engaged wherever delta < -20 um
    assert np.sum(d < -20e-6) > 3 * np.sum(back)


def test_mesh_force_is_never_negative_unless_the_back_flank_engages():
    """1024 samples of the main study's distributions (fixed numpy seed), and the sample that reported -1.34 N."""
    inputs = main_study_draw(1024, seed=1)
    for key, value in {"D": 1.4307468261569738, "G": 3.7088017360866855e-12, "torque": 50.13525818292309,
                       "meshing_count": 63003907.35268593}.items():
        inputs[key][0] = value
    r = evaluate_chain(inputs, MAIN, outputs=["mesh_force_min", "back_flank_contact_fraction",
                                              "contact_loss_fraction"])
    no_back = r["back_flank_contact_fraction"] == 0.0
    assert no_back.sum() >= 1000 and (r["contact_loss_fraction"] > 0).sum() > 200
    assert np.all(r["mesh_force_min"][no_back] >= 0.0)
    assert np.all(r["mesh_force_min"][~no_back] < 0.0)
    assert r["contact_loss_fraction"][0] == 0.0 and r["mesh_force_min"][0] >= 0.0


def test_numba_kernel_and_numpy_path_agree_with_switches_and_back_flank_contact():
    """The whole record, to rounding: the switching instants are the same in both (1e-12 relative)."""
    inputs = {"Ra": [3.2, 3.2], "meshing_count": [1.5e8, 1.5e8], "backlash": [1e-4, 20e-6]}
    cfg = MAIN.replace(transient_meshes=10)
    outs = ["vibration_max", "vibration_rms", "kurtosis", "mesh_force_min", "mesh_force_max", "contact_loss_fraction",
            "back_flank_contact_fraction", "pinion_displacement_x_rms", "transmission_error_pp"]
    a = evaluate_chain(inputs, cfg, outputs=outs, series=("time",), backend="numba")
    b = evaluate_chain(inputs, cfg, outputs=outs, series=("time",), backend="numpy")
    assert a["back_flank_contact_fraction"][1] > 0.0 and a["contact_loss_fraction"][0] > 0.4
    for name in outs:
        assert_allclose(a[name], b[name], rtol=1e-12, atol=0.0, err_msg=name)
    assert_allclose(a["deflection"], b["deflection"], rtol=0.0, atol=1e-12 * np.abs(a["deflection"]).max())


def test_each_statistics_group_is_accumulated_only_for_the_outputs_that_need_it():
    """The kernel accumulates the force's and the motion's statistics, and integrates the DOFs off the line of
    action (x1, x2, which feed nothing back), only for an output that needs them: leaving a group out changes no
    other output by a bit, on separating and back-flank samples, and the group's statistics are then NaN. (The
    numpy path always does everything; the kernel's full-state agreement with it is the test above.)"""
    backend = "numba"
    import gearuq.physics.chain as chain
    from gearuq.physics._dynamics_layout import STATISTIC_GROUPS
    from gearuq.physics.outputs import OUTPUTS

    inputs = {"Ra": [3.2, 3.2, 0.8], "meshing_count": [1.5e8, 1.5e8, 0.5e8], "backlash": [1e-4, 20e-6, 1e-4]}
    cfg = MAIN.replace(transient_meshes=10)
    deflection = ["vibration_max", "vibration_rms", "kurtosis", "contact_loss_fraction", "back_flank_contact_fraction",
                  "imf1_max"]
    extra = {"force": ["mesh_force_min", "mesh_force_max", "mesh_force_rms", "dynamic_factor"],
             "motion": ["transmission_error_pp", "pinion_displacement_rms", "pinion_displacement_max"],
             "lateral": ["pinion_displacement_x_rms"]}
    assert {OUTPUTS[n].statistics for names in extra.values() for n in names} == set(extra)
    seen: list[tuple[frozenset[str], frozenset[str]]] = []
    simulate = chain.simulate

    def spy(*args, **kwargs):
        response = simulate(*args, **kwargs)
        nan = frozenset(g for g, names in STATISTIC_GROUPS.items()
                        if all(np.isnan(response.stats[name]).all() for name in names))
        seen.append((frozenset(kwargs["statistics"]), nan))
        return response

    chain.simulate = spy
    try:
        alone = evaluate_chain(inputs, cfg, outputs=deflection, series=("time",), backend=backend)
        every = evaluate_chain(inputs, cfg, outputs=deflection + sum(extra.values(), []), series=("time",),
                               backend=backend)
    finally:
        chain.simulate = simulate
    # asked for: accumulated, finite; not asked for: left out, NaN
    assert seen == [(frozenset({"deflection"}), frozenset(extra)), (frozenset(STATISTIC_GROUPS), frozenset())]
    assert every["back_flank_contact_fraction"][1] > 0.0 and every["contact_loss_fraction"][0] > 0.4
    assert np.all(every["pinion_displacement_x_rms"] > 0.0) and np.all(every["mesh_force_max"] > 0.0)
    for name in deflection + ["deflection", "mesh_force", "pinion_displacement"]:
        np.testing.assert_array_equal(alone[name], every[name], err_msg=name)
