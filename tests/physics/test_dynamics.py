"""6-DOF dynamics (spec 6; spec 9 check 8): solver accuracy, natural frequencies, contact loss, regressions."""

import functools

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gearuq.physics.chain import evaluate_chain
from gearuq.physics.dynamics import (
    STATS,
    DynamicParameters,
    DynamicTables,
    equivalent_mass,
    integration_grid,
    natural_frequencies,
    simulate,
)
from gearuq.physics.features import deflection_fourier
from gearuq.physics.geometry import mesh_geometry
from gearuq.physics.outputs import OUTPUTS
from gearuq.physics.params import preset
from gearuq.physics.reference import reference_response

CFG = preset("paper")
GEO = mesh_geometry(CFG.pair)
PAIR = CFG.pair
M_E = equivalent_mass(PAIR.inertia_pinion, PAIR.inertia_gear, GEO.pinion.base_radius, GEO.gear.base_radius)


def test_natural_frequencies_of_the_spec():
    f = natural_frequencies(PAIR.mass_pinion, PAIR.mass_gear, M_E, 3.618e8, 1e8)[0]
    assert_allclose(f, [770.0, 1594.0, 5250.0], rtol=0.01)
    rigid = natural_frequencies(PAIR.mass_pinion, PAIR.mass_gear, M_E, 3.618e8, 1e16)[0, 0]
    assert rigid == pytest.approx(2494.0, rel=1e-3)  # torsional mode sqrt(k / m_e) / 2 pi
    free = natural_frequencies(PAIR.mass_pinion, PAIR.mass_gear, M_E, 0.0, 1e8)[0]
    assert_allclose(free[1:], [1453.0, 1769.0], rtol=1e-3)  # bearing modes sqrt(k_b / m) / 2 pi
    alt = natural_frequencies(PAIR.mass_pinion, PAIR.mass_gear, M_E / 10, 3.618e8, 1e16)[0, 0]
    assert alt == pytest.approx(7885.0, rel=2e-3)  # the alternative inertia reading


def test_integration_grid_splits_at_the_jumps():
    grid = integration_grid(GEO, 80)
    for cut in (GEO.double_zone_end, GEO.pitch_phase):
        assert np.any(np.isclose(grid.start, cut, atol=1e-14))  # a sub-step starts exactly at each jump
    mid = 0.5 * (grid.start + grid.end)
    assert np.all((mid < GEO.double_zone_end) == (grid.pairs == 2))
    assert np.sum(grid.record >= 0) == 80 and grid.n_sub == 82
    assert_allclose(np.sum(grid.end - grid.start), 1.0, rtol=1e-14)


def test_integration_grid_records_every_uniform_node_for_any_step_count():
    """Each uniform node starts exactly one sub-step (once a float-rounding mismatch lost 4 of 74 nodes, and the
    record had NaN there)."""
    for M in range(16, 400):
        grid = integration_grid(GEO, M)
        assert sorted(grid.record[grid.record >= 0].tolist()) == list(range(M)), M
        assert np.all(np.diff(grid.start) > 0.0) and grid.n_sub <= M + 2, M
        assert_allclose(grid.start[grid.record >= 0], np.arange(M) / M, rtol=0.0, atol=1e-15)


def _constant_tables(n, n_sub, k, e=0.0):
    shape = (n, n_sub, 3)
    zero = np.zeros(shape)
    return DynamicTables(np.full(shape, k), zero, np.full(shape, 2 * 0.07 * np.sqrt(k * M_E)), zero,
                         np.full(shape, e), zero, zero, zero, zero, zero, zero)


def _params(n, F=2217.0, A_l=0.0):
    one = np.ones(n)
    return DynamicParameters(PAIR.mass_pinion, PAIR.mass_gear, M_E, 1e8 * one, 900 * one, 1095 * one, F * one,
                             0.1 * one, 1e-4 * one, A_l * one, 0 * one, 0 * one, 0 * one)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_static_response_without_excitation(backend):
    """No errors and constant stiffness: the static equilibrium start is the steady state (solver regression)."""
    grid = integration_grid(GEO, 32)
    tables = _constant_tables(2, grid.n_sub, 3.6e8, e=5e-6)
    res = simulate(GEO, grid, tables, _params(2), transient_meshes=2, record_meshes=24, backend=backend)
    assert_allclose(res.deflection, 2217.0 / 3.6e8, rtol=1e-12)
    assert res.stats["deflection_abs_max"] == pytest.approx(2217.0 / 3.6e8, rel=1e-12)
    assert_allclose(res.stats["force_integral"] / res.duration, 2217.0, rtol=1e-12)


def test_numba_kernel_matches_numpy_path():
    inputs = {"Ra": [3.2, 0.8], "meshing_count": [1.5e8, 0.5e8], "short_period_error_phase": [0.3, 1.0]}
    outs = ["vibration_max", "vibration_rms", "kurtosis", "crest_factor", "mesh_force_min", "mesh_force_rms",
            "pinion_displacement_max", "pinion_displacement_x_rms", "transmission_error_pp", "mesh_harmonic_amplitude"]
    cfg = preset("paper", transient_meshes=4)
    a = evaluate_chain(inputs, cfg, outputs=outs, backend="numba")
    b = evaluate_chain(inputs, cfg, outputs=outs, backend="numpy")
    for name in outs:
        assert_allclose(a[name], b[name], rtol=1e-12, err_msg=name)


def test_numba_kernel_matches_numpy_path_with_contact_loss():
    # Impacts amplify rounding-level differences over time (both paths are valid integrations), so the
    # nonlinear mesh is compared over the first periods, where the paths must still agree closely.
    inputs = {"Ra": [3.2], "meshing_count": [1.5e8]}
    cfg = preset("paper", transient_meshes=0, contact_loss=True)
    a = evaluate_chain(inputs, cfg, outputs=["vibration_max"], series=("time",), backend="numba")
    b = evaluate_chain(inputs, cfg, outputs=["vibration_max"], series=("time",), backend="numpy")
    first = slice(0, 8 * cfg.settings.steps_per_mesh)
    scale = np.max(np.abs(a["deflection"][0, first]))
    assert np.max(np.abs(a["deflection"][0, first] - b["deflection"][0, first])) < 1e-12 * scale
    assert np.min(b["mesh_force"]) >= 0.0 and np.min(a["mesh_force"]) >= 0.0


@pytest.mark.slow
def test_batched_rk4_against_solve_ivp_dop853():
    """Three samples with wear error and time-varying stiffness: max and RMS within 0.1 % of DOP853 (rtol 1e-10)
    integrated piece by piece between the switching instants, on the literal 12-state model. Both start from static
    equilibrium and integrate the same 20 transient meshes (the integrator is under test here, not the start)."""
    cfg = preset("paper", transient_meshes=20, initial_state="static")
    samples = [
        {"Ra": [3.2], "meshing_count": [1.5e8]},
        {"Ra": [1.6], "meshing_count": [1.0e8], "torque": [40.0]},
        {"D": [1.42], "G": [9e-12], "meshing_count": [0.7e8], "mesh_damping_ratio": [0.04]},
    ]
    for inputs in samples:
        ours = evaluate_chain(inputs, cfg, outputs=["vibration_max", "vibration_rms", "vibration_mean"])
        ref = reference_response(cfg, inputs)
        assert ours["vibration_max"][0] == pytest.approx(ref.max_abs, rel=1e-3), inputs
        assert ours["vibration_rms"][0] == pytest.approx(ref.rms, rel=1e-3), inputs
        assert ours["vibration_mean"][0] == pytest.approx(ref.mean, rel=1e-3), inputs


PERIODIC_OUTPUTS = ["vibration_max", "vibration_rms", "vibration_mean", "transmission_error_pp", "mesh_force_max",
                    "pinion_displacement_max", "pinion_displacement_x_rms", "mesh_harmonic_amplitude",
                    "sideband_amplitude", "imf1_max", "imf1_ac_max"]


def _long_static(cfg):
    """Static start and three hunting periods more of transient: the record covers the same phases of both shafts."""
    s = cfg.settings
    return cfg.replace(initial_state="static", transient_meshes=s.transient_meshes + 3 * GEO.hunting_meshes)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_the_periodic_start_is_the_steady_state_that_a_long_static_transient_reaches(backend):
    """Linear mesh, with the long-period errors and the lateral DOFs: the record from the periodic start (monodromy
    over one mesh period, no transient) against static starts with 460 transient meshes, where every transient
    has decayed below rounding. The default static 100 are up to 2e-9 off in the RMS; the periodic start must be
    within 5e-11 in every output."""
    inputs = {"Ra": [3.2, 0.4, 1.6], "meshing_count": [1.5e8, 0.5e8, 1.0e8], "torque": [50.0, 35.0, 65.0]}
    if backend == "numpy":  # the numpy path loops over time steps in Python: one sample
        inputs = {k: v[:1] for k, v in inputs.items()}
    cfg = preset("paper")
    assert cfg.settings.initial_state == "periodic"
    periodic = evaluate_chain(inputs, cfg, outputs=PERIODIC_OUTPUTS, series=("time",), backend=backend)
    settled = evaluate_chain(inputs, _long_static(cfg), outputs=PERIODIC_OUTPUTS, series=("time",), backend=backend)
    scale = np.max(np.abs(settled["deflection"]), axis=1, keepdims=True)
    assert np.max(np.abs(periodic["deflection"] - settled["deflection"]) / scale) < 1e-10
    for name in PERIODIC_OUTPUTS:
        assert_allclose(periodic[name], settled[name], rtol=5e-11, atol=1e-10 * float(np.max(scale)), err_msg=name)
    if backend == "numba":  # what the periodic start removes: the residual of the static start's 100 meshes
        short = evaluate_chain(inputs, cfg.replace(initial_state="static"), outputs=["vibration_rms"])
        assert np.max(np.abs(short["vibration_rms"] / settled["vibration_rms"] - 1.0)) > 1e-9


def test_with_contact_loss_samples_that_separate_start_static_and_those_in_contact_start_periodic():
    """Main-study samples, some separating: the separating ones (by the deflection, or by the force alone) take
    the static start, bit for bit; the others match the long static transient as the linear mesh does."""
    rng = np.random.default_rng(7)
    inputs = {"D": rng.uniform(1.40, 1.60, 32), "G": np.exp(rng.uniform(np.log(3e-12), np.log(1.1e-11), 32)),
              "torque": rng.uniform(35.0, 65.0, 32), "meshing_count": rng.uniform(0.5e8, 1.5e8, 32)}
    cfg = preset("paper", contact_loss=True)
    outs = ["vibration_max", "vibration_rms", "contact_loss_fraction", "imf1_max", "mesh_force_min"]
    periodic = evaluate_chain(inputs, cfg, outputs=outs)
    static = evaluate_chain(inputs, cfg.replace(initial_state="static"), outputs=outs)
    settled = evaluate_chain(inputs, _long_static(cfg), outputs=outs)
    started_static = np.all([periodic[name] == static[name] for name in outs], axis=0)
    separating = periodic["contact_loss_fraction"] > 0.0
    assert 4 <= separating.sum() <= 28
    assert np.all(started_static[separating]) and 4 <= (~started_static).sum()
    for name in outs:
        assert_allclose(periodic[name][~started_static], settled[name][~started_static], rtol=5e-11, atol=1e-16,
                        err_msg=name)


@pytest.mark.parametrize("contact_loss", [False, True])
def test_without_damping_there_is_no_periodic_state_to_start_from_and_the_start_is_static(contact_loss):
    """No damping at all, or undamped supports (the motion off the line of action, whether integrated or not, is
    then undamped), put a spectral radius of the monodromy matrix at 1: no state that the motion tends to (its
    fixed point would hide a free vibration that never decays). Every sample then starts static, bit for bit.
    Damped supports alone damp every mode of the line of action too (each moves the bearings): periodic."""
    inputs = {"Ra": [3.2, 0.8, 1.6], "meshing_count": [1.5e8, 0.5e8, 1.0e8]}
    outs = ["vibration_max", "vibration_rms", "pinion_displacement_x_rms"]
    for mesh, support, periodic_start in ((0.0, 0.0, False), (0.07, 0.0, False), (0.0, 0.05, True),
                                          (0.07, 0.05, True)):
        cfg = preset("paper", contact_loss=contact_loss, mesh_damping_ratio=mesh, support_damping_ratio=support)
        periodic = evaluate_chain(inputs, cfg, outputs=outs, series=("time",))
        static = evaluate_chain(inputs, cfg.replace(initial_state="static"), outputs=outs, series=("time",))
        same = all(np.array_equal(periodic[n], static[n]) for n in ["deflection", *outs])
        assert same is not periodic_start, (mesh, support)


def test_the_periodic_state_returns_to_itself_over_a_hunting_period():
    """The shooting condition itself: from the periodic state at the record's start (with the long-period errors),
    one hunting period of the kernel ends in the same state, within 1e-12 of each state's size."""
    import gearuq.physics.chain as chain
    import gearuq.physics.dynamics as dynamics

    seen = {}

    def spy(*args, **kwargs):
        seen["args"] = args
        return simulate(*args, **kwargs)

    chain_simulate, chain.simulate = chain.simulate, spy
    try:
        evaluate_chain({"Ra": np.geomspace(0.4, 3.2, 20), "meshing_count": np.linspace(0.5e8, 1.5e8, 20)},
                       CFG, outputs=["vibration_max"])
    finally:
        chain.simulate = chain_simulate
    geometry, grid, tables, params = seen["args"]
    run, par, z_static = dynamics._batch_integrator(geometry, grid, tables, params, "auto", lateral=True)
    n_tr = CFG.settings.transient_meshes
    teeth = (geometry.pinion.teeth, geometry.gear.teeth)
    _, start, attracting, _ = dynamics._periodic_state(run, run.tables(), par, z_static, teeth, n_tr)
    assert attracting.all()
    _, _, end = run.run(run.tables(), np.arange(20), par, start, n_tr, n_tr, geometry.hunting_meshes, False, False)
    size = np.max(np.abs(start), axis=0)
    assert np.max(np.abs(end - start) / size) < 1e-12


def test_samples_far_from_the_flanks_edge_skip_the_switch_checks_bit_for_bit(monkeypatch):
    """A sample whose periodic orbit keeps its deflection and force above 1 % of their maxima is recorded with the
    linear law (the drive flank's, without the checks for a switch): every output the same as with the checks."""
    import gearuq.physics.chain as chain
    import gearuq.physics.dynamics as dynamics

    rng = np.random.default_rng(3)
    inputs = {"D": rng.uniform(1.40, 1.60, 24), "G": np.exp(rng.uniform(np.log(3e-12), np.log(1.1e-11), 24)),
              "torque": rng.uniform(35.0, 65.0, 24), "meshing_count": rng.uniform(0.5e8, 1.5e8, 24)}
    cfg = preset("paper", contact_loss=True)
    calls = []
    run = dynamics._Integrator.run

    def spy(self, *args, **kwargs):
        calls.append((args[1].size, bool(args[7])))  # (samples, contact_loss) of each integration
        return run(self, *args, **kwargs)

    monkeypatch.setattr(dynamics._Integrator, "run", spy)
    # both records integrated step by step (the steady record would differ from the checked one by rounding)
    monkeypatch.setattr(chain, "simulate", functools.partial(simulate, record="integrated"))
    fast = evaluate_chain(inputs, cfg, series=("time",))
    records = calls[2:]  # after the monodromy and the orbit
    assert records[0][1] is False and records[0][0] >= 12  # most skip the checks
    monkeypatch.setattr(dynamics, "_CLEARANCE", np.inf)  # every sample with the checks
    checked = evaluate_chain(inputs, cfg, series=("time",))
    for name in fast.outputs:
        assert np.array_equal(fast[name], checked[name], equal_nan=True), name


@pytest.mark.parametrize(("contact_loss", "outputs", "backend", "n"), [
    (True, ["vibration_max", "vibration_rms", "contact_loss_fraction", "imf1_max"], "numba", 48),  # deflection alone
    (True, ["deflection", "mesh_force_max", "pinion_displacement_rms", "pinion_displacement_x_rms",
            "transmission_error_pp"], "numba", 48),  # every state, the series and every group
    (False, ["deflection", "vibration_max", "mesh_force_rms", "kurtosis"], "numba", 48),
    (False, ["vibration_max", "vibration_rms", "kurtosis"], "numpy", 3),
    (False, ["deflection", "mesh_force_max", "pinion_displacement_x_rms", "transmission_error_pp"], "numpy", 3),
])
def test_the_steady_record_is_the_integrated_record_to_rounding(contact_loss, outputs, backend, n, monkeypatch):
    """A sample clear of the flank's edge has its record synthesised from its steady orbit over one mesh period
    (five one-period runs) instead of 120 integrated mesh periods: every statistic and the record itself agree with
    the integrated ones to rounding, for the deflection alone (a table of it, no state; by default in closed form,
    the record formed only when read) and with every state. The closed form and the kernel's synthesis of the
    same tables give the same extrema and record bit for bit, and the same spectrum to rounding."""
    import gearuq.physics.chain as chain
    import gearuq.physics.dynamics as dynamics

    rng = np.random.default_rng(11)
    inputs = {"D": rng.uniform(1.40, 1.60, n), "G": np.exp(rng.uniform(np.log(3e-12), np.log(1.1e-11), n)),
              "torque": rng.uniform(35.0, 65.0, n), "meshing_count": rng.uniform(0.5e8, 1.5e8, n)}
    cfg = preset("paper", contact_loss=contact_loss)
    responses, synthesised, spectra, synthesised_rows = {}, {}, {}, {}
    run = dynamics._Integrator.run
    record = "integrated"

    def spy(self, *args, **kwargs):
        if kwargs.get("steady") is not None:
            synthesised.setdefault(record, []).append((args[1].size, kwargs["steady"][1].size))  # (samples, rows)
            synthesised_rows[record] = kwargs["into"][1].copy()  # which samples of the response
        return run(self, *args, **kwargs)

    def fourier(grid, response, *args):
        spectra[record] = deflection_fourier(grid, response, *args)
        return spectra[record]

    monkeypatch.setattr(dynamics._Integrator, "run", spy)
    monkeypatch.setattr(chain, "deflection_fourier", fourier)
    # the numpy path's synthesis steps 120 mesh periods in Python, as slow as integrating: compared with numba's
    records = ("closed", "synthesised", "integrated") if backend == "numba" else ("closed", "integrated")
    for record in records:
        def keep(*args, record=record, **kwargs):
            responses[record] = simulate(*args, record=record, **kwargs)
            return responses[record]
        monkeypatch.setattr(chain, "simulate", keep)
        evaluate_chain(inputs, cfg, outputs=outputs, backend=backend)
    deflection_alone = not any(o == "deflection" or OUTPUTS[o].statistics != "deflection" for o in outputs)
    closed = responses["closed"].steady
    in_closed_form = 0 if closed is None else closed.rows.size
    by_kernel = synthesised.get("closed", [])  # the kernel's synthesis of the others' tables
    assert sum(samples for samples, _ in by_kernel) + in_closed_form >= n // 2  # most are not integrated
    if deflection_alone:  # in closed form, bar those whose deflection does not stay positive
        assert in_closed_form >= n // 3 and all(rows == 0 for _, rows in by_kernel)
        stays_positive = responses["closed"].stats["deflection_min"] > 0.0
        assert np.all(stays_positive[closed.rows]) and sum(s for s, _ in by_kernel) <= np.sum(~stays_positive)
    else:  # the state's rows
        assert closed is None and len(by_kernel) == 1 and by_kernel[0][1] > 0
    if "synthesised" in responses:  # with contact loss, the closed form also takes samples near the edge
        (samples, rows), = synthesised["synthesised"]
        assert rows == (by_kernel[0][1] if by_kernel else 0)
        assert samples <= sum(s for s, _ in by_kernel) + in_closed_form and (contact_loss or samples == sum(
            s for s, _ in by_kernel) + in_closed_form)
    for record in records[:-1]:
        a, b = responses[record], responses["integrated"]
        for name in a.stats:
            x, y = a.stats[name], b.stats[name]
            assert np.array_equal(np.isnan(x), np.isnan(y)), name
            scale = np.nanmax(np.abs(y)) if np.any(np.isfinite(y)) else 1.0
            assert np.nanmax(np.abs(x - y), initial=0.0) <= 1e-11 * max(scale, 1e-300), name
            assert not np.array_equal(x, y) or name in ("contact_switches", "back_contact_time", "negative_time") \
                or np.all(np.isnan(x))  # the two routes really differ, by rounding
        for series in ("deflection", "mesh_force", "pinion_displacement"):
            x, y = getattr(a, series), getattr(b, series)
            if y is not None:
                assert np.max(np.abs(x - y)) <= 1e-11 * np.max(np.abs(y)), series
    if "synthesised" in responses:
        a, b = responses["closed"], responses["synthesised"]
        both = synthesised_rows["synthesised"]  # synthesised there, and here in closed form or synthesised too
        assert closed is None or np.isin(both, closed.rows).all()
        for name in ("deflection_max", "deflection_min", "deflection_abs_max"):
            assert np.array_equal(a.stats[name][both], b.stats[name][both]), name
        assert np.array_equal(a.deflection[both], b.deflection[both])
        if deflection_alone:
            x, y = spectra["closed"][both], spectra["synthesised"][both]
            assert np.max(np.abs(x - y)) <= 1e-13 * np.max(np.abs(y)) and not np.array_equal(x, y)


def test_near_the_flanks_edge_a_record_proved_never_to_switch_is_in_closed_form_and_one_sure_to_starts_static(
        monkeypatch):
    """With contact loss, a sample whose orbit comes within 1 % of the flank's edge was integrated with the checks
    for a switch, and started static when it switched. In closed form it is proved free of one instead (the
    record's deflection minimum, and a lower bound of the force at every node, above 1e-8 of their maxima): then its
    statistics are those of the checked integration to rounding. One whose record on the linear law takes the force
    below -1e-8 of its maximum at a node is sure to switch: it starts static at once, bit for bit as before."""
    import gearuq.physics.chain as chain
    import gearuq.physics.dynamics as dynamics

    rng = np.random.default_rng(2)
    n = 64
    inputs = {"Ra": np.exp(rng.uniform(np.log(0.4), np.log(3.2), n)), "torque": rng.uniform(35.0, 65.0, n),
              "meshing_count": rng.uniform(0.5e8, 1.5e8, n)}
    cfg = preset("paper", contact_loss=True)
    run = dynamics._Integrator.run
    responses, checked, near_rows = {}, {}, {}
    for record in ("closed", "synthesised", "integrated"):
        rows = checked.setdefault(record, [])

        def spy(self, *args, rows=rows, record=record, **kwargs):
            if args[7] and args[4] > 0:  # with the checks, from the periodic start: near the edge
                rows.append(args[1].size)
                near_rows.setdefault(record, kwargs["into"][1].copy())
            return run(self, *args, **kwargs)

        def keep(*args, record=record, **kwargs):
            responses[record] = simulate(*args, record=record, **kwargs)
            return responses[record]

        monkeypatch.setattr(dynamics._Integrator, "run", spy)
        monkeypatch.setattr(chain, "simulate", keep)
        evaluate_chain(inputs, cfg, outputs=["vibration_max", "vibration_rms", "contact_loss_fraction"])
    near = checked["synthesised"][0]
    assert near == checked["integrated"][0] == 3 and checked["closed"] == [0]  # two proved, one sure to switch
    closed = responses["closed"].steady
    assert closed is not None
    sure = np.setdiff1d(near_rows["synthesised"], closed.rows)
    assert sure.size == 1 and responses["synthesised"].stats["contact_switches"][sure[0]] > 0  # it did switch
    assert closed.rows.size >= n // 2
    a, b = responses["closed"].stats, responses["integrated"].stats
    for name in STATS[:STATS.index("force_max")]:
        scale = np.max(np.abs(b[name])) or 1.0
        assert np.max(np.abs(a[name] - b[name])) <= 1e-11 * scale, name
    others = np.setdiff1d(np.arange(n), closed.rows)  # integrated in both: the same runs, bit for bit
    for name in a:
        assert np.array_equal(a[name][others], responses["synthesised"].stats[name][others], equal_nan=True), name


@pytest.mark.slow
def test_step_halving_changes_outputs_by_less_than_a_tenth_of_a_percent():
    inputs = {"Ra": [3.2, 3.2, 0.4], "meshing_count": [1.5e8, 0.5e8, 1.0e8]}
    outs = ["vibration_max", "vibration_rms", "mesh_harmonic_amplitude", "imf1_max", "mesh_force_max"]
    base = evaluate_chain(inputs, CFG, outputs=outs)
    fine = evaluate_chain(inputs, CFG.replace(steps_per_mesh=2 * CFG.settings.steps_per_mesh), outputs=outs)
    for name in outs:
        assert_allclose(base[name], fine[name], rtol=1e-3, err_msg=name)


@pytest.mark.slow
def test_step_halving_changes_no_output_by_more_than_a_tenth_of_a_percent_on_the_paper_grid():
    """Every feature of the linear mesh on the paper's 16 samples (the meaning of 0.1 %: tests/physics/_halving.py)."""
    from gearuq.physics.chain import paper_grid_inputs

    from ._halving import assert_halving_within_a_tenth_of_a_percent

    base = evaluate_chain(paper_grid_inputs(), CFG)
    fine = evaluate_chain(paper_grid_inputs(), CFG.replace(steps_per_mesh=2 * CFG.settings.steps_per_mesh))
    static = np.full(16, 50.0 / GEO.pinion.base_radius)
    assert len(assert_halving_within_a_tenth_of_a_percent(base, fine, static)) >= 35


def test_longer_transient_changes_outputs_by_less_than_a_tenth_of_a_percent():
    inputs = {"Ra": [3.2, 0.4], "meshing_count": [1.5e8, 0.0]}
    outs = ["vibration_max", "vibration_rms", "mesh_harmonic_amplitude"]
    base = evaluate_chain(inputs, CFG, outputs=outs)
    longer = evaluate_chain(inputs, CFG.replace(transient_meshes=4 * CFG.settings.transient_meshes), outputs=outs)
    for name in outs:
        assert_allclose(base[name], longer[name], rtol=1e-3, err_msg=name)


def test_torque_balance_and_mean_deflection_without_wear():
    r = evaluate_chain({"meshing_count": [0.0], "Ra": [0.8]}, CFG,
                       outputs=["vibration_mean", "tvms_mean"], series=("time",))
    F = 50.0 / GEO.pinion.base_radius
    assert np.mean(r["mesh_force"][0]) == pytest.approx(F, rel=0.01)
    assert r["vibration_mean"][0] == pytest.approx(F / r["tvms_mean"][0], rel=0.15)


def test_contact_loss_switch():
    inputs = {"Ra": [3.2], "meshing_count": [1.5e8]}
    linear = evaluate_chain(inputs, CFG, outputs=["mesh_force_min", "contact_loss_fraction"])
    assert linear["mesh_force_min"][0] < 0.0  # the paper's linear mesh goes into tension
    assert linear["contact_loss_fraction"][0] > 0.1
    nonlinear = evaluate_chain(inputs, CFG.replace(contact_loss=True),
                               outputs=["mesh_force_min", "contact_loss_fraction"], series=("time",))
    assert nonlinear["mesh_force_min"][0] >= 0.0  # never below zero with contact loss on
    assert np.all(nonlinear["mesh_force"] >= 0.0)
    assert nonlinear["contact_loss_fraction"][0] > 0.0


def test_the_lane_blocks_of_a_subset_gathered_from_the_batchs_are_those_of_its_fields():
    from gearuq.physics._dynamics_kernel import LANES, gather_lane_blocks, lane_blocks

    rng = np.random.default_rng(0)
    fields = [rng.standard_normal((37, 9)) for _ in range(3)]
    every = lane_blocks(fields)
    for samples in (np.array([5]), np.arange(37), np.array([36, 0, 17, 17, 3] * 5), rng.permutation(37)[:LANES + 1]):
        assert np.array_equal(gather_lane_blocks(every, samples), lane_blocks([f[samples] for f in fields]))
