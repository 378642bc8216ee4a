"""The paper's claims as pure functions: each verdict on both sides of its named threshold, without matplotlib."""

import subprocess
import sys
from pathlib import Path

import pytest

from gearuq.study.report.paper import claims as c

ROOT = Path(__file__).resolve().parents[2]


def test_the_claims_need_no_matplotlib_and_no_archive():
    code = ("import sys; from gearuq.study.report.paper import claims as c; "
            "r = c.wear_depth_ra32(0.0428e-3, 1e8, 1e8); "
            "print(r.verdict, 'matplotlib' in sys.modules, 'xarray' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT).stdout
    assert out.split() == ["by", "construction", "False", "False"]


def test_every_threshold_is_named_with_a_source():
    thresholds = [v for v in vars(c).values() if isinstance(v, c.Threshold)]
    assert len(thresholds) >= 12
    assert len({t.name for t in thresholds}) == len(thresholds)
    assert all(t.source and t.unit for t in thresholds)


def test_a_claim_refuses_an_unknown_verdict():
    with pytest.raises(ValueError, match="verdict must be one of"):
        c.Claim("Fig 1", "x", "y", "confirmed")


def test_fig7_depths_against_the_papers_numbers():
    lo, hi = c.FIG7_RA32_DEPTH_LOW.value, c.FIG7_RA32_DEPTH_HIGH.value
    # issue 11: the magnitude is matched by the calibrated constants, so it is 'by construction', and says which
    calibrated = c.wear_depth_ra32(0.0428e-3, 1e8, 1e8, "pinion torque T1 = 50 N·m, α_pv = 2.2e-08 1/Pa")
    assert calibrated.verdict == "by construction"
    assert calibrated.ours == "0.0428 mm (pinion root, N = 1×10⁸)"
    assert "matched by calibration" in calibrated.note and "T1 = 50 N·m, α_pv = 2.2e-08 1/Pa" in calibrated.note
    assert c.wear_depth_ra32(lo * 0.99, 1e8, 1e8).verdict == "not reproduced"
    assert c.wear_depth_ra32(hi * 1.01, 1e8, 1e8).verdict == "not reproduced"
    assert c.wear_depth_ra32(None, 1e8, 1e8).verdict == "not in this archive"
    assert c.wear_depth_ra32(3e-5, 0.5e8, 1e8).note.endswith("The archive has no N = 1e8; N = 0.5×10⁸ is used.")
    bound = c.FIG7_RA16_DEPTH.value
    assert c.wear_depth_ra16(bound * 0.99, 1e8, 1e8).verdict == "reproduced"
    assert c.wear_depth_ra16(bound * 1.01, 1e8, 1e8).verdict == "not reproduced"
    assert "Far below" in c.wear_depth_ra16(0.0032e-3, 1e8, 1e8).note
    assert "Far below" not in c.wear_depth_ra16(0.015e-3, 1e8, 1e8).note


def test_fig7_ratios():
    assert c.wear_depth_ratios([(0.4, 1.0)]) is None
    assert c.wear_depth_ratios([(0.4, 1.0), (0.8, 2.5), (1.6, 5.0)]).verdict == "reproduced"
    steep = c.wear_depth_ratios([(0.4, 1.0), (0.8, 5.3), (1.6, 25.0)])
    assert steep.verdict == "partly reproduced" and "Ra0.8/Ra0.4 = 5.3" in steep.ours
    assert c.wear_depth_ratios([(0.4, 2.0), (0.8, 1.0)]).verdict == "not reproduced"


def test_fig12_drop_and_convergence():
    means = [(0.4, 3.871e8), (0.8, 3.847e8), (1.6, 3.764e8), (3.2, 2.959e8)]
    trend, drop, converged = c.tvms_against_roughness(means)
    assert (trend.verdict, drop.verdict, converged.verdict) == ("reproduced", "reproduced", "reproduced")
    assert drop.ours == "Ra1.6 → Ra3.2: -21.4 %; Ra0.4 → Ra3.2: -23.6 %."
    mild = c.tvms_against_roughness([(0.4, 3.87e8), (1.6, 3.76e8), (3.2, 3.76e8 * (c.FIG12_OBVIOUS_DROP.value + 0.01))])
    assert mild[1].verdict == "not reproduced"
    spread = c.tvms_against_roughness([(0.4, 3.87e8), (0.8, 3.87e8 * (1 - c.FIG12_CONVERGED.value - 0.01)),
                                       (1.6, 3.5e8)])
    assert spread[-1].verdict == "partly reproduced"
    assert c.tvms_against_roughness([(0.4, 1.0), (0.8, 2.0)])[0].verdict == "not reproduced"


def test_fig18_monotone_and_the_contrast_at_ra16():
    assert c.monotone([1.0, 1.0 - 0.5 * c.FIG18_MONOTONE_RTOL.value, 2.0])
    assert not c.monotone([1.0, 1.0 - 2.0 * c.FIG18_MONOTONE_RTOL.value])
    claim = c.vibration_indices("max", True, True, 13.62e-6, 42.83e-6, (0.4, 0.0, 3.2, 1.5e8))
    assert claim.ours == ("non-decreasing in Ra at every N: yes; in N at every Ra: yes (relative tolerance 1e-3); "
                          "max 13.62 µm at (Ra 0.4, N = 0) → 42.83 µm at (Ra 3.2, N = 1.5×10⁸).")
    assert c.vibration_indices("RMS", True, False, 1.0, 2.0, (0.4, 0.0, 3.2, 1.5e8)).verdict == "partly reproduced"
    assert c.vibration_contrast_at_ra16(1e8, 14.0e-6, 15.2e-6, 31.7e-6).verdict == "reproduced"
    assert c.vibration_contrast_at_ra16(1e8, 14.0e-6, 16.0e-6, 31.7e-6).verdict == "partly reproduced"  # +14 %
    assert c.vibration_contrast_at_ra16(1e8, 14.0e-6, 15.2e-6, 19.0e-6).verdict == "partly reproduced"  # +25 %


def test_fig19_dominant_line_and_sidebands():
    fm, f1, f2, df = 800.0, 33.3, 20.0, 6.667
    line = {fm: 3.56e-6, 2 * fm: 1.05e-6, 3 * fm: 4.25e-7}
    side = {"−f1": 5.55e-10, "+f1": 1.78e-10, "−f2": 1.34e-10, "+f2": 5.9e-11}
    peaks = dict.fromkeys(c.PAPER_PEAKS_HZ, 1e-12)
    dominant, sidebands, papers = c.spectrum("Ra 0.4, N = 0.5×10⁸", fm, f1, f2, df, 800.0, line, side, peaks)
    # issue 11: sidebands at ~2e-4 of the f_m line are negligible in this model: 'not reproduced', with the reason
    assert dominant.verdict == "reproduced" and sidebands.verdict == "not reproduced"
    assert "1.6e-04 of the f_m line, negligible in this model" in sidebands.ours
    assert "every tooth wears alike" in sidebands.note and "quasi-statically" in sidebands.note
    assert papers.verdict == "not reproduced"
    visible = {k: v * 1.01 * c.FIG19_SIDEBAND_NEGLIGIBLE.value / 1.56e-4 for k, v in side.items()}
    assert c.spectrum("s", fm, f1, f2, df, 800.0, line, visible, peaks)[1].verdict == "reproduced"
    assert c.spectrum("s", fm, f1, f2, df, 1600.0, line, side, peaks)[0].verdict == "reproduced"  # a harmonic
    assert c.spectrum("s", fm, f1, f2, df, 441.0, line, side, peaks)[0].verdict == "not reproduced"
    silent = dict.fromkeys(side, 0.0)
    assert c.spectrum("s", fm, f1, f2, df, 800.0, line, silent, peaks)[1].verdict == "not reproduced"


def test_fig20_and_fig21():
    modes = c.vmd_modes("Ra 0.4, N = 0.5×10⁸", [0.0, 800.3, 3207.0, 4779.1], 0.13, "study output", 6.154e-6,
                        6.154e-6, 7.169e-6, 13.62e-6, 0.031, shown_instead=False)
    # issue 11: four modes is a setting ('by construction'); without the demeaned reading IMF1 is only the mean
    assert [m.verdict for m in modes] == ["by construction", "partly reproduced", "not reproduced"]
    three = c.vmd_modes("Ra 0.8, N = 0", [0.0, 800.0, 3200.0], 0.2, "x", 1.0, 1.0, 1.0, 1.0, 0.1, shown_instead=True)
    assert three[0].verdict == "partly reproduced" and "Ra 0.8, N = 0 is shown" in three[0].note
    follows = c.vmd_modes("s", [0.0, 800.0, 1600.0, 3200.0], 0.1, "x", 1.0, 1.0, 1.0, 1.0, 0.03, False,
                          demeaned=(c.FIG20_RESEMBLES.value + 0.01, 0.5, 800.0))
    assert follows[1].verdict == "reproduced" and "imf1_ac_max" in follows[1].ours and "demeaned" in follows[1].note
    flat = c.vmd_modes("s", [0.0, 800.0, 1600.0, 3200.0], 0.1, "x", 1.0, 1.0, 1.0, 1.0, 0.03, False,
                       demeaned=(c.FIG20_RESEMBLES.value - 0.01, 0.5, 800.0))
    assert flat[1].verdict == "partly reproduced"

    def variant(main: bool, ra: list[float], n: list[float]) -> c.IMF1Spreads:
        return c.IMF1Spreads("x", main, {0.0: ra}, {0.4: n})

    wide_ra, wide_n = ([1.0, 1.3], [1.0, 1.1]), ([1.0, 1.1], [1.0, 1.3])
    # 'reproduced' only where it holds under the main study's settings (contact loss on)
    assert c.imf1_roughness_against_wear([variant(True, *wide_ra)]).verdict == "reproduced"
    linear_only = c.imf1_roughness_against_wear([variant(False, *wide_ra), variant(True, *wide_n)])
    assert linear_only.verdict == "not reproduced"
    assert "holds" in linear_only.ours and "fails" in linear_only.ours and "contact law" in linear_only.note
    assert c.imf1_roughness_against_wear([variant(True, *wide_ra), variant(True, *wide_n)]).verdict == \
        "partly reproduced"
    assert c.imf1_roughness_against_wear([variant(False, *wide_ra)]).verdict == "partly reproduced"
    assert c.imf1_roughness_against_wear([variant(True, [1.0], [1.0, 1.3])]) is None


def test_response_stiffness_and_wear_trends():
    grew = c.vibration_response("Fig 16", {0.4: [(0.0, 13.60e-6), (1.5e8, 13.66e-6)]}, [])
    assert grew.verdict == "reproduced" and grew.ours.startswith("Ra 0.4: max|δ| 13.60 µm at N = 0 → 13.66 µm")
    assert c.vibration_response("Fig 16", {0.4: [(0.0, 2.0), (1.5e8, 1.0)]}, []).verdict == "not reproduced"
    assert c.vibration_response("Fig 16", {0.4: [(0.0, 2.0)]}, []) is None
    stiff = c.contact_stiffness([0.4, 0.8, 1.6, 3.2], 2217.0, [1.02e11, 3.9e10, 1.22e10, 1.21e9], [])
    assert stiff[0].verdict == "reproduced" and "(Ra0.4/Ra3.2 = 84)" in stiff[0].ours
    assert c.contact_stiffness([0.4, 3.2], 2217.0, [1.0e9, 2.0e9], [])[0].verdict == "not reproduced"
    falls = c.wear_coefficient_trends([1.4, 1.5, 1.6], [3.67e-12, 1e-13, 1.22e-14], [3e-12, 1.1e-11],
                                      [1.13e-13, 3.17e-13], [5.86e-14, 2.08e-13], 1.5)
    assert falls[0].verdict == "reproduced" and "as D goes 1.40 → 1.60" in falls[0].ours
    assert falls[2].verdict == "reproduced"
    flat = c.wear_coefficient_trends([1.4, 1.6], [1.0, 1.0], [3e-12, 1.1e-11], [1.0, 2.0], [1.0, 1.05], 1.5)
    assert flat[0].verdict == "not reproduced" and flat[2].verdict == "not reproduced"
    rising = c.profile_error(3.2, 166, [(0.5e8, 20.27e-6), (1e8, 40.54e-6)])
    assert [r.verdict for r in rising] == ["by construction", "reproduced"]
    assert c.profile_error(3.2, 166, [(0.5e8, 2.0), (1e8, 1.0)])[1].verdict == "not reproduced"
