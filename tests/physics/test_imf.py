"""IMF1 as a stable statistic (issue 11 item 4): both readings continuous in every input of the main study.

``imf1_max`` is IMF1 of the deflection as it is (mode 0 held at zero frequency: the low band that carries
the mean); ``imf1_ac_max`` / ``imf1_ac_frequency`` that of the demeaned deflection (its lowest oscillatory
mode, the modes above it held at the mesh harmonics). See gearuq.physics.features.imf_decomposition.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gearuq.physics.chain import evaluate_chain, paper_grid_inputs
from gearuq.physics.features import imf_decomposition
from gearuq.physics.params import preset

MAIN = preset("paper", contact_loss=True)
RANGES = {"D": np.linspace(1.40, 1.60, 200), "G": np.geomspace(3e-12, 1.1e-11, 200),
          "torque": np.linspace(35.0, 65.0, 200), "meshing_count": np.linspace(0.5e8, 1.5e8, 200)}
BASES = {
    "centre": {"D": 1.50, "G": float(np.sqrt(3e-12 * 1.1e-11)), "torque": 50.0, "meshing_count": 1.0e8},
    "separating": {"D": 1.44, "G": 8e-12, "torque": 50.0, "meshing_count": 1.2e8},
}


@pytest.mark.parametrize("base", list(BASES))
@pytest.mark.parametrize("name", list(RANGES))
def test_imf1_has_no_jump_that_the_response_does_not_have(name, base):
    """200 points over the input's range in the main study, the others fixed: between neighbouring points
    neither IMF1 reading moves by more than vibration_max does (in metres). Under the spec's VMD (uniform
    start, mirror extension) imf1_max moved up to 12 times as much, where its modes changed branch."""
    inputs = {k: np.full(200, v) for k, v in BASES[base].items()}
    inputs[name] = RANGES[name]
    r = evaluate_chain(inputs, MAIN, outputs=["vibration_max", "imf1_max", "imf1_ac_max", "contact_loss_fraction"])
    step_max = np.abs(np.diff(r["vibration_max"]))
    for out in ("imf1_max", "imf1_ac_max"):
        step = np.abs(np.diff(r[out]))
        assert np.all(step <= step_max), (out, int(np.argmax(step / step_max)), float(np.max(step / step_max)))
    if base == "separating":
        assert np.mean(r["contact_loss_fraction"] > 0.0) > 0.25


def test_imf1_readings_are_what_they_say():
    r = evaluate_chain({"Ra": [0.4, 3.2], "meshing_count": [0.5e8, 1.5e8]}, MAIN,
                       outputs=["imf1_max", "imf1_rms", "imf1_ac_max", "imf1_ac_frequency", "imf_centre_frequency",
                                "vibration_mean", "vibration_max"], series=("modes",))
    f = r["imf_centre_frequency"]
    assert np.all(f[:, 0] == 0.0) and np.all(np.diff(f, axis=1) > 0.0)  # IMF1 held at zero frequency
    assert_allclose(np.mean(r["imf"][:, 0], axis=-1), r["vibration_mean"], rtol=1e-3)  # it carries the mean
    assert np.all(np.abs(r["imf1_ac_frequency"] - 800.0) < 20.0)  # the lowest oscillatory mode: the f_m line
    assert np.all(r["imf1_ac_max"] < r["vibration_max"])


def test_imf1_readings_are_invariant_under_a_circular_shift_of_the_record():
    """The record is one period of a periodic response (a hunting period), and is decomposed as such:
    a response that lands on the same periodic orbit shifted in time (coexisting subharmonic phases do)
    gives the same IMF1 statistics."""
    r = evaluate_chain({"Ra": [3.2], "meshing_count": [1.5e8]}, MAIN, outputs=["imf1_max"], series=("time",))
    fs = MAIN.settings.vmd_sample_rate
    from gearuq.physics.features import vmd_signal

    coefficients = np.fft.rfft(r["deflection"], axis=-1) / r["deflection"].shape[1]
    signal = vmd_signal(coefficients, int(round(0.15 * fs)))
    shifted = np.roll(signal, 317, axis=-1)
    for demeaned in (False, True):
        a = imf_decomposition(signal, MAIN.settings, 800.0, demeaned=demeaned)
        b = imf_decomposition(shifted, MAIN.settings, 800.0, demeaned=demeaned)
        assert_allclose(b.modes, np.roll(a.modes, 317, axis=-1), atol=1e-9 * np.abs(signal).max())
        assert_allclose(b.centre_frequency, a.centre_frequency, rtol=1e-9, atol=1e-12)


def test_the_demeaned_imf1_follows_the_paper_fig20_text():
    """P Fig 20 (Ra 0.4, N = 0.5e8): 'IMF1 ... similar to the original signal curve with a decrease in amplitude'.
    The lowest oscillatory mode of the demeaned deflection is (correlation with delta - mean 0.89, half its
    amplitude); IMF1 of the deflection as it is is the mean, flat to 0.1 % (correlation 0.27), not the signal's
    shape."""
    r = evaluate_chain({"Ra": [0.4], "meshing_count": [0.5e8]}, preset("paper"), outputs=["imf1_max"],
                       series=("time",))
    from gearuq.physics.features import vmd_signal

    c = np.fft.rfft(r["deflection"], axis=-1) / r["deflection"].shape[1]
    signal = vmd_signal(c, 1920)[0]
    ac = signal - signal.mean()
    as_is = imf_decomposition(signal[None], preset("paper").settings, 800.0, demeaned=False).modes[0, 0]
    demeaned = imf_decomposition(signal[None], preset("paper").settings, 800.0, demeaned=True).modes[0, 0]
    corr_ac = np.corrcoef(demeaned, ac)[0, 1]
    corr_as_is = np.corrcoef(as_is - as_is.mean(), ac)[0, 1]
    assert corr_ac > 0.85 and 0.3 < np.abs(demeaned).max() / np.abs(ac).max() < 0.7
    assert abs(corr_as_is) < 0.4
    assert np.std(as_is) < 0.01 * np.abs(as_is.mean())


def test_imf1_as_is_on_the_paper_grid_tracks_the_mean():
    """Why the second reading exists: over the paper's grid (linear mesh) imf1_max correlates with the mean
    deflection above 0.95 (the issue measured 0.974 with the spec's VMD)."""
    r = evaluate_chain(paper_grid_inputs(), preset("paper"), outputs=["imf1_max", "vibration_mean", "imf1_ac_max"])
    assert np.corrcoef(r["imf1_max"], r["vibration_mean"])[0, 1] > 0.95
