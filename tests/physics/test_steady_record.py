"""The closed forms of a steady record (gearuq.physics._steady_record) against the record itself, period by period."""

import numpy as np
import pytest

from gearuq.physics import _steady_record as sr
from gearuq.physics._dynamics_numpy import hermite_extrema

TEETH = (24, 40)  # the paper's pair: a record of one hunting period is 120 mesh periods
MESHES = 120
FIRST = 100


def _parts(n, n_sub, seed, spread=1e-3):
    """Random steady parts (n, 4, 3, n_sub) of a positive deflection: an orbit about 1 with a ripple, and pinion and
    gear parts ``spread`` of it (the main study's are about 1e-4); the end of each sub-step the start of the next."""
    rng = np.random.default_rng(seed)
    phase = np.linspace(0.0, 1.0, n_sub + 1)
    orbit = 1.0 + 0.1 * np.sin(2 * np.pi * (phase[None] + rng.uniform(size=(n, 1)))) \
        + 0.02 * rng.standard_normal((n, n_sub + 1))
    orbit_rate = 2e3 * rng.standard_normal((n, n_sub + 1))
    shafts = spread * (rng.standard_normal((n, 2, n_sub + 1)) + 1j * rng.standard_normal((n, 2, n_sub + 1)))
    shaft_rates = 1e3 * spread * (rng.standard_normal((n, 2, n_sub + 1)) + 1j * rng.standard_normal((n, 2, n_sub + 1)))
    value = np.concatenate([orbit[:, None] + 0j, shafts], axis=1)  # (n, 3, n_sub + 1)
    rate = np.concatenate([orbit_rate[:, None] + 0j, shaft_rates], axis=1)
    return np.stack([value[..., :-1], rate[..., :-1], value[..., 1:], rate[..., 1:]], axis=1)


def _period_by_period(parts, h_sub, teeth=TEETH, meshes=MESHES):
    """Every sub-step of every mesh period evaluated: the kernel's extrema and integral rule, summed in order."""
    (c1, s1), (c2, s2) = (sr.turns(FIRST, meshes, z) for z in teeth)
    at = [sr._values(np.moveaxis(parts[:, f], 1, -1)[:, :, None, :], c1[None, None, :], s1[None, None, :],
                     c2[None, None, :], s2[None, None, :]) for f in range(4)]  # each (n, n_sub, meshes)
    h = h_sub[None, :, None]
    lo, hi = hermite_extrema(at[0], at[1], at[2], at[3], h)
    hh = h * h / 12.0
    integrals = np.stack([(0.5 * h * (at[0] ** k + at[2] ** k)
                           + hh * k * (at[0] ** (k - 1) * at[1] - at[2] ** (k - 1) * at[3])).sum(axis=(1, 2))
                          for k in range(1, 5)], axis=1)
    return lo.min(axis=(1, 2)), hi.max(axis=(1, 2)), integrals


def test_closed_form_holds_for_the_paper_pair_and_not_where_phase_sums_resonate():
    assert sr.closed_form((24, 40), 120) and sr.closed_form((24, 40), 240) and sr.closed_form((17, 53), 17 * 53)
    assert not sr.closed_form((24, 40), 60)  # not whole revolutions of the gear
    assert not sr.closed_form((30, 30), 30)  # z1 = z2: the sums of e^(i (alpha - beta)) are R
    assert not sr.closed_form((12, 36), 36)  # z2 = 3 z1: e^(i (3 alpha - beta)) resonates
    assert not sr.closed_form((3, 40), 120)  # e^(3 i alpha) is 1 every period


def test_the_integrals_in_closed_form_are_the_period_by_period_sums():
    """Sums over 120 periods against the closed form: the same to rounding, the fourth moment included."""
    n_sub = 37
    h_sub = np.full(n_sub, 1.0 / n_sub) * 1e-4
    parts = _parts(6, n_sub, seed=1, spread=0.05)  # large long-period parts: the quartic terms count
    _, _, direct = _period_by_period(parts, h_sub)
    closed = sr.deflection_integrals(parts, h_sub, MESHES)
    np.testing.assert_allclose(closed, direct, rtol=2e-13)
    orbit_only = parts.copy()
    orbit_only[:, :, 1:] = 0.0
    assert np.max(np.abs(sr.deflection_integrals(orbit_only, h_sub, MESHES) / closed - 1.0)) > 1e-4  # they count


def test_where_the_phase_sums_resonate_the_closed_form_would_be_wrong():
    """The check of closed_form is needed: with z1 = z2 the record's sums differ from the closed form."""
    n_sub = 11
    h_sub = np.full(n_sub, 1e-5)
    parts = _parts(3, n_sub, seed=2, spread=0.05)
    _, _, direct = _period_by_period(parts, h_sub, teeth=(30, 30), meshes=30)
    closed = sr.deflection_integrals(parts, h_sub, 30)
    assert np.max(np.abs(closed[:, 1] / direct[:, 1] - 1.0)) > 1e-6


@pytest.mark.parametrize("spread", [1e-4, 3e-2])
def test_the_pruned_extrema_are_those_of_every_period_bit_for_bit(spread):
    """Few sub-steps searched when the long-period parts are small (the main study's case), most when they are
    large; the extrema are those of every sub-step of every period, bit for bit, either way."""
    n_sub = 64
    h_sub = np.full(n_sub, 2e-6)
    parts = _parts(20, n_sub, seed=3, spread=spread)
    lo_direct, hi_direct, _ = _period_by_period(parts, h_sub)
    searched = []
    original = sr.hermite_extrema

    def spy(*args):
        searched.append(np.shape(args[0]))
        return original(*args)

    sr.hermite_extrema = spy
    try:
        lo, hi = sr.deflection_extrema(parts, h_sub, tuple(sr.turns(FIRST, MESHES, z) for z in TEETH))
    finally:
        sr.hermite_extrema = original
    assert np.array_equal(lo, lo_direct) and np.array_equal(hi, hi_direct)
    lo_first, hi_first = (x.min(axis=1) if k == 0 else x.max(axis=1) for k, x in enumerate(original(
        *(sr._values(np.moveaxis(parts[:, f], 1, -1), *(c[0] for c in sr.turns(FIRST, 1, TEETH[0])),
                     *(c[0] for c in sr.turns(FIRST, 1, TEETH[1]))) for f in range(4)), h_sub)))
    assert np.sum(hi > hi_first) >= 15 and np.sum(lo < lo_first) >= 15  # found in later periods
    candidates = searched[-1][0]
    if spread < 1e-3:
        assert candidates <= 0.1 * parts.shape[0] * n_sub
    else:
        assert candidates >= 0.3 * parts.shape[0] * n_sub


def test_the_fourier_coefficients_in_closed_form_are_the_records_fft():
    """The sparse coefficients against an FFT of the record itself (values(), formed period by period): the same
    to rounding at every bin, and exactly zero off the bins 0, +-R/z1 and +-R/z2 (mod R)."""
    M = 32
    rng = np.random.default_rng(4)
    nodes = rng.standard_normal((5, 3, M)) + 1j * rng.standard_normal((5, 3, M))
    nodes[:, 0] = nodes[:, 0].real
    record = sr.SteadyRecord(np.arange(5), nodes, FIRST, MESHES, TEETH)
    x = record.values()
    assert x.shape == (5, MESHES * M)
    n_bins = MESHES * M // 2 + 1
    fft = np.fft.rfft(x, axis=-1) / x.shape[-1]
    closed = record.fourier(n_bins)
    scale = np.max(np.abs(fft))
    assert np.max(np.abs(closed - fft)) < 1e-13 * scale
    residue = np.arange(n_bins) % MESHES
    on = np.isin(residue, [0, 5, MESHES - 5, 3, MESHES - 3])
    assert np.all(closed[:, ~on] == 0.0) and np.max(np.abs(fft[:, ~on])) < 1e-14 * scale
    assert np.min(np.abs(closed[:, on][:, 1:])) > 1e-6 * scale  # every such bin carries a part


def test_the_records_minimum_is_that_of_every_node_of_every_period():
    rng = np.random.default_rng(5)
    nodes = rng.standard_normal((4, 3, 9)) + 1j * rng.standard_normal((4, 3, 9))
    phases = tuple(sr.turns(FIRST, MESHES, z) for z in TEETH)
    x = sr.SteadyRecord(np.arange(4), nodes, FIRST, MESHES, TEETH).values()  # the record, period by period
    assert np.array_equal(sr.record_minimum(nodes, phases), x.min(axis=1))
    assert np.all(sr.record_minimum(nodes, phases) < nodes[:, 0].real.min(axis=1))  # below the orbit's own least
