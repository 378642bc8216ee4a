"""Batched Variational Mode Decomposition (Dragomiretskiy & Zosso 2014): accuracy, vmdpy oracle, backends, batching."""

import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

import gearuq.physics.vmd as vmd_module
from gearuq.physics.vmd import VMDResult, numba_available, vmd

FS = 12_800.0  # sampling rate [Hz]
N_TIME = 1920  # 0.15 s
T = np.arange(N_TIME) / FS
TONES_HZ = np.array([120.0, 800.0, 1600.0, 3200.0])
AMPLITUDES = np.array([1.0, 0.7, 0.5, 0.3])

needs_numba = pytest.mark.skipif(not numba_available(), reason="numba not importable")
BACKENDS = ["numpy", pytest.param("numba", marks=needs_numba)]


def four_tones(noise: float = 0.05, seed: int = 0) -> np.ndarray:
    # Cosines with a whole number of periods in 0.15 s: the mirror extension is
    # then smooth at both ends. (A sine's slope flips at the mirror; the kink
    # leaks power towards DC and pulls the 120 Hz mode about 2 % low, vmdpy alike.)
    x = sum(a * np.cos(2 * np.pi * f * T) for a, f in zip(AMPLITUDES, TONES_HZ, strict=True))
    return x + noise * np.random.default_rng(seed).standard_normal(N_TIME)


def gear_deflection(rng: np.random.Generator, noise: float = 0.02e-6, n_time: int = N_TIME) -> np.ndarray:
    """Mesh deflection [m]: mean 6 um, harmonics of 800 Hz, +-33.3 Hz and +-20 Hz sidebands, noise."""
    t = np.arange(n_time) / FS
    x = np.full(n_time, 6e-6)
    for h, a in ((1, 1e-6), (2, 0.5e-6), (3, 0.2e-6)):
        x += a * np.cos(2 * np.pi * 800 * h * t + rng.uniform(0, 2 * np.pi))
    for df, a in ((33.3, 0.1e-6), (20.0, 0.05e-6)):
        for sign in (-1, 1):
            x += a * np.cos(2 * np.pi * (800 + sign * df) * t + rng.uniform(0, 2 * np.pi))
    return x + noise * rng.standard_normal(n_time)


def gear_batch(n: int, seed: int = 11) -> np.ndarray:
    """Gear signals with noise from 0.02 to 0.3 um: they converge after very different numbers of iterations."""
    rng = np.random.default_rng(seed)
    return np.array([gear_deflection(rng, noise) for noise in np.geomspace(0.02e-6, 0.3e-6, n)])


@pytest.mark.parametrize("backend", BACKENDS)
def test_four_noisy_tones_give_centre_frequencies_within_half_a_percent(backend):
    res = vmd(four_tones(), n_modes=4, backend=backend)
    assert isinstance(res, VMDResult)
    assert res.modes.shape == (1, 4, N_TIME)
    assert res.converged.all() and 1 < res.iterations[0] < 500
    assert_allclose(res.centre_frequency[0] * FS, TONES_HZ, rtol=5e-3)
    # each mode is its tone: amplitude of the mode ~ amplitude of the tone
    assert_allclose(np.sqrt(2) * res.modes[0].std(axis=-1), AMPLITUDES, rtol=0.05)


@pytest.mark.parametrize(
    ("n_modes", "dc", "init", "tau"),
    [(4, False, "uniform", 0.0), (3, True, "uniform", 0.0), (3, False, "zero", 0.0), (3, False, "uniform", 0.1)],
)
def test_matches_vmdpy_on_a_standardised_signal(n_modes, dc, init, tau):
    vmdpy = pytest.importorskip("vmdpy")
    n = np.arange(512)
    rng = np.random.default_rng(3)
    x = (np.cos(2 * np.pi * 0.02 * n) + 0.6 * np.cos(2 * np.pi * 0.11 * n + 0.4)
         + 0.4 * np.sin(2 * np.pi * 0.27 * n + 1.0) + 0.1 * rng.standard_normal(n.size))
    x = (x - x.mean()) / x.std()
    u, _, omega_hist = vmdpy.VMD(x, 2000.0, tau, n_modes, int(dc), 1 if init == "uniform" else 0, 1e-7)
    res = vmd(x, n_modes=n_modes, alpha=2000.0, tau=tau, tol=1e-7, dc=dc, init=init)
    order = np.argsort(omega_hist[-1], kind="stable")
    ref = omega_hist[-1][order]  # vmdpy returns the iterate before the last
    assert_allclose(res.centre_frequency[0], ref, rtol=1e-3, atol=1e-12)
    assert_allclose(res.modes[0], u[order], atol=1e-2)  # unit-variance signal
    # same stopping test: vmdpy's history has one row per iteration, and it gives up after 499
    n_ref = omega_hist.shape[0]
    if n_ref < 499:
        assert abs(int(res.iterations[0]) - n_ref) <= 1 and res.converged[0]
    else:
        assert res.iterations[0] >= 499


def test_stopping_test_is_vmdpys_on_the_signal_scaled_to_unit_variance():
    vmdpy = pytest.importorskip("vmdpy")
    x = gear_deflection(np.random.default_rng(9), noise=0.1e-6)[:600]  # in metres, 6 um mean: not standardised
    _, _, omega_hist = vmdpy.VMD(x / x.std(), 2000.0, 0.0, 4, 0, 1, 1e-7)
    res = vmd(x)
    assert 20 < omega_hist.shape[0] < 499
    assert abs(int(res.iterations[0]) - omega_hist.shape[0]) <= 1
    ref = np.sort(omega_hist[-1])
    assert_allclose(res.centre_frequency[0, 1:], ref[1:], rtol=1e-3)
    assert res.centre_frequency[0, 0] == pytest.approx(ref[0], abs=1e-6)  # the DC mode


@needs_numba
@pytest.mark.parametrize(
    ("dc", "init", "tau"),
    [(False, "uniform", 0.0), (True, "uniform", 0.0), (False, "zero", 0.0), (False, "uniform", 0.05)],
)
def test_numba_and_numpy_backends_agree(dc, init, tau):
    x = gear_batch(6)
    kw = dict(n_modes=4, dc=dc, init=init, tau=tau, max_iter=300)
    a = vmd(x, backend="numpy", **kw)
    b = vmd(x, backend="numba", **kw)
    assert_array_equal(a.iterations, b.iterations)
    assert_array_equal(a.converged, b.converged)
    assert_allclose(b.centre_frequency, a.centre_frequency, rtol=1e-10, atol=1e-14)
    assert_allclose(b.modes, a.modes, rtol=0, atol=1e-9 * np.abs(x).max())


@pytest.mark.parametrize("n_time", [1920, 1917])  # 1917: rows not 64-byte aligned, so SIMD peeling would show
@pytest.mark.parametrize("backend", BACKENDS)
def test_result_of_a_signal_does_not_depend_on_the_batch(backend, n_time):
    x = gear_batch(7)[:, :n_time] * np.logspace(-3, 3, 7)[:, None]  # and of very different variances
    batch = vmd(x, backend=backend, max_iter=200)
    assert len(set(batch.iterations.tolist())) >= 3  # signals leave the active set at different iterations
    for i in (0, 3, 6):
        alone = vmd(x[i], backend=backend, max_iter=200)
        assert_array_equal(alone.modes[0], batch.modes[i])
        assert_array_equal(alone.centre_frequency[0], batch.centre_frequency[i])
        assert alone.iterations[0] == batch.iterations[i] and alone.converged[0] == batch.converged[i]
    reordered = vmd(x[[5, 3, 1]], backend=backend, max_iter=200)
    assert_array_equal(reordered.modes[1], batch.modes[3])


@pytest.mark.parametrize("n_time", [1001, 1000, 8, 9])
def test_every_length_is_kept_and_one_d_input_is_one_signal(n_time):
    rng = np.random.default_rng(5)
    x = gear_deflection(rng, n_time=n_time)
    res = vmd(x, n_modes=4)
    assert res.modes.shape == (1, 4, n_time)
    assert res.centre_frequency.shape == (1, 4) and res.iterations.shape == (1,) and res.converged.shape == (1,)
    assert res.modes.dtype == np.float64 and res.iterations.dtype == np.int64 and res.converged.dtype == np.bool_
    assert np.all(np.diff(res.centre_frequency, axis=1) >= 0)
    assert np.all((res.centre_frequency >= 0) & (res.centre_frequency < 0.5))
    if n_time > 100:  # 1/16 cycle per sample: the 800 Hz mesh harmonic
        assert np.abs(res.centre_frequency[0] - 800 / FS).min() < 2e-3
        # RMS, not max: VMD's edge error (the first and last ~15 samples) reaches 0.4 std
        assert np.sqrt(np.mean((res.modes[0].sum(axis=0) - x) ** 2)) < 0.08 * x.std()


def test_odd_length_keeps_the_last_sample_and_agrees_with_the_even_neighbour():
    rng = np.random.default_rng(8)
    x = gear_deflection(rng, n_time=1201)
    odd, even = vmd(x), vmd(x[:-1])
    assert odd.modes.shape[-1] == 1201
    assert_allclose(odd.centre_frequency, even.centre_frequency, rtol=5e-3, atol=1e-4)
    assert np.abs(odd.modes[0, :, -1].sum() - x[-1]) < 0.5 * x.std()  # the edge error of VMD
    assert_allclose(odd.modes[0, :, 300:900], even.modes[0, :, 300:900], rtol=0, atol=0.05 * x.std())


@pytest.mark.parametrize("backend", BACKENDS)
def test_modes_are_in_the_signals_unit(backend):
    x = four_tones()
    a = vmd(x, backend=backend)
    b = vmd(1e-6 * x, backend=backend)
    assert a.iterations[0] == b.iterations[0]
    assert_allclose(b.centre_frequency, a.centre_frequency, rtol=1e-9)
    assert_allclose(b.modes, 1e-6 * a.modes, rtol=0, atol=1e-9 * 1e-6 * np.abs(x).max())


def test_an_offset_is_not_removed_but_carried_by_mode_zero():
    x = 50.0 + np.cos(2 * np.pi * 800 * T) + 0.5 * np.cos(2 * np.pi * 3200 * T)
    x += 0.01 * np.random.default_rng(4).standard_normal(N_TIME)
    for dc in (False, True):
        res = vmd(x, n_modes=3, dc=dc)
        assert res.centre_frequency[0, 0] < 1e-4  # the DC mode (held at 0 with dc=True)
        assert (res.centre_frequency[0, 0] == 0.0) == dc
        assert res.modes[0, 0].mean() == pytest.approx(x.mean(), rel=1e-6)
        assert_allclose(res.modes[0, 1:].mean(axis=-1), 0.0, atol=1e-3)
        assert_allclose(res.centre_frequency[0, 1:] * FS, [800.0, 3200.0], rtol=1e-3)
        assert_allclose(np.sqrt(2) * res.modes[0, 1:].std(axis=-1), [1.0, 0.5], rtol=0.02)


def test_sum_of_modes_reconstructs_well_separated_tones():
    x = four_tones(noise=0.0)
    res = vmd(x)
    err = np.sqrt(np.mean((res.modes[0].sum(axis=0) - x) ** 2) / np.mean(x**2))
    assert err < 0.03
    # a gear signal (6 um mean, 0.8 um std, noise 0.02 um = 2.5 % of the std) as well
    g = gear_deflection(np.random.default_rng(2))
    res = vmd(g)
    assert np.sqrt(np.mean((res.modes[0].sum(axis=0) - g) ** 2)) < 0.05 * g.std()


def test_iteration_limit_and_convergence_flags():
    x = gear_batch(3)
    capped = vmd(x, max_iter=3)
    assert_array_equal(capped.iterations, 3)
    assert not capped.converged.any()
    loose = vmd(x, tol=1e9)  # the first update is ~1e5 variances (the 6 um mean)
    assert_array_equal(loose.iterations, 1)
    assert loose.converged.all()
    full = vmd(x)
    assert full.converged.all() and np.all(full.iterations > 3)


@pytest.mark.parametrize("backend", BACKENDS)
def test_zero_signal_and_empty_batch(backend):
    res = vmd(np.zeros((2, 64)), backend=backend)
    assert np.all(res.modes == 0.0) and res.converged.all() and np.all(np.isfinite(res.centre_frequency))
    empty = vmd(np.zeros((0, 64)), n_modes=3, backend=backend)
    assert empty.modes.shape == (0, 3, 64) and empty.centre_frequency.shape == (0, 3) and empty.iterations.shape == (0,)


@pytest.mark.parametrize("backend", BACKENDS)
def test_constant_signals_converge_at_once_into_mode_zero(backend):
    # np.var of a constant 0.1 is 2e-34, not 0: the stopping test must still treat it as constant
    c = np.array([0.1, 6e-6, -3.0, 1e6])
    res = vmd(np.repeat(c[:, None], 961, axis=1), backend=backend)
    assert res.converged.all() and np.all(res.iterations <= 3)
    assert_allclose(res.modes[:, 0], np.repeat(c[:, None], 961, axis=1), rtol=1e-12)
    assert_allclose(res.modes[:, 1:], 0.0, atol=1e-12 * np.abs(c).max())


def test_memory_does_not_grow_with_max_iter():
    x = gear_batch(4)[:, :512]

    def peak(max_iter: int) -> int:
        tracemalloc.start()
        try:
            res = vmd(x, tol=1e-300, max_iter=max_iter, backend="numpy")  # never converges
            assert_array_equal(res.iterations, max_iter)
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    assert peak(200) < 1.2 * peak(10)


def test_numba_backend_without_numba(monkeypatch):
    monkeypatch.setattr(vmd_module, "_numba_kernel", lambda: None)
    x = four_tones()
    with pytest.raises(ImportError, match="numba"):
        vmd(x, backend="numba")
    assert_array_equal(vmd(x, backend="auto").modes, vmd(x, backend="numpy").modes)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_modes": 0}, "n_modes"),
        ({"n_modes": 2.5}, "n_modes"),
        ({"n_modes": True}, "n_modes"),
        ({"alpha": 0.0}, "alpha"),
        ({"alpha": -5.0}, "alpha"),
        ({"alpha": float("nan")}, "alpha"),
        ({"alpha": [1.0, 2.0]}, "alpha"),
        ({"tau": -0.1}, "tau"),
        ({"tau": float("inf")}, "tau"),
        ({"tol": 0.0}, "tol"),
        ({"max_iter": 0}, "max_iter"),
        ({"max_iter": 10.0}, "max_iter"),
        ({"dc": "yes"}, "dc"),
        ({"init": "random"}, "init"),
        ({"init": [0.1, 0.2]}, "init"),
        ({"init": [0.1, 0.2, 0.3, 0.5]}, "init"),
        ({"init": [0.1, 0.2, -0.3, 0.4]}, "init"),
        ({"periodic": 1}, "periodic"),
        ({"reconstruct": 0}, "reconstruct"),
        ({"reconstruct": 5}, "reconstruct"),
        ({"reconstruct": 1.0}, "reconstruct"),
        ({"backend": "gpu"}, "backend"),
    ],
)
def test_arguments_are_validated(kwargs, match):
    with pytest.raises(ValueError, match=match):
        vmd(four_tones(), **kwargs)


@pytest.mark.parametrize(
    "signals",
    [np.r_[np.zeros(20), np.nan], np.r_[np.zeros(20), np.inf], np.zeros(7), np.zeros((2, 3, 16)), "abc",
     [[1.0, 2.0], [3.0]], np.ones(16) * (1 + 1j)],
)
def test_bad_signals_are_refused(signals):
    with pytest.raises(ValueError, match="signals"):
        vmd(signals)


@settings(max_examples=25, deadline=None)
@given(n_time=st.integers(8, 300), n_modes=st.integers(1, 5), seed=st.integers(0, 2**32 - 1))
def test_shapes_and_ranges_for_any_length(n_time, n_modes, seed):
    x = np.random.default_rng(seed).standard_normal((2, n_time))
    res = vmd(x, n_modes=n_modes, max_iter=40)
    assert res.modes.shape == (2, n_modes, n_time)
    assert np.all(np.isfinite(res.modes))
    assert np.all((res.centre_frequency >= 0) & (res.centre_frequency < 0.5))
    assert np.all(np.diff(res.centre_frequency, axis=1) >= 0)
    assert np.all((res.iterations >= 1) & (res.iterations <= 40))


def test_explicit_start_and_held_modes():
    """A held mode keeps its initial centre frequency exactly; the others adapt from their given start."""
    x = four_tones()
    for backend in ("numpy", "numba"):
        res = vmd(x, n_modes=4, init=[0.02, 0.1, 0.2, 0.3], hold=[False, True, False, True], backend=backend)
        assert res.centre_frequency[0, 1] == 0.1 and res.centre_frequency[0, 3] == 0.3
        assert res.centre_frequency[0, 0] != 0.02 and res.centre_frequency[0, 2] != 0.2
    a = vmd(x, n_modes=4, init=[0.02, 0.1, 0.2, 0.3], hold=[False, True, False, True], backend="numpy")
    b = vmd(x, n_modes=4, init=[0.02, 0.1, 0.2, 0.3], hold=[False, True, False, True], backend="numba")
    assert_allclose(a.modes, b.modes, rtol=0, atol=1e-10 * np.abs(x).max())
    dc = vmd(x, n_modes=4, dc=True)
    held = vmd(x, n_modes=4, init=0.5 * np.arange(4) / 4, hold=[True, False, False, False])
    assert_array_equal(dc.modes, held.modes)  # dc is holding mode 0 at its start, 0


def test_a_periodic_signal_decomposes_as_such_and_commutes_with_circular_shifts():
    x = four_tones()
    n = x.shape[-1]
    res = vmd(x, n_modes=4, periodic=True)
    shifted = vmd(np.roll(x, 123, axis=-1), n_modes=4, periodic=True)
    assert_allclose(shifted.modes, np.roll(res.modes, 123, axis=-1), atol=1e-10 * np.abs(x).max())
    assert_allclose(shifted.centre_frequency, res.centre_frequency, rtol=1e-10)
    mirrored = vmd(np.roll(x, 123, axis=-1), n_modes=4)
    assert np.abs(mirrored.modes - np.roll(vmd(x, n_modes=4).modes, 123, axis=-1)).max() > 1e-3 * np.abs(x).max()
    assert res.modes.shape == (1, 4, n)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("periodic", [False, True])
def test_reconstructing_fewer_modes_returns_the_lowest_ones_bit_for_bit(backend, periodic):
    """``reconstruct=k`` transforms back only the k modes of the lowest centre frequencies: exactly the first k of
    the full result, also for signals whose modes end out of their start order (sorted before the transform)."""
    signals = np.vstack([gear_batch(6), four_tones()[None, :]])
    init = [0.3, 0.2, 0.1, 0.0]  # the reverse of the order they end in: every signal is sorted
    full = vmd(signals, n_modes=4, init=init, periodic=periodic, backend=backend)
    assert np.all(np.diff(full.centre_frequency, axis=1) >= 0.0)
    for k in (1, 3):
        part = vmd(signals, n_modes=4, init=init, periodic=periodic, reconstruct=k, backend=backend)
        assert part.modes.shape == (7, k, N_TIME)
        assert_array_equal(part.modes, full.modes[:, :k])
        assert_array_equal(part.centre_frequency, full.centre_frequency)
        assert_array_equal(part.iterations, full.iterations)
