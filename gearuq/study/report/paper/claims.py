"""The paper's claims about its figures, judged against our numbers: pure functions, no archive, no matplotlib.

Each function takes the numbers a figure shows (read from the archive, or computed at report time, by the
drawing modules) and returns :class:`Claim` objects: the paper's claim, our number in words, the number the
verdict rests on, the :class:`Threshold` it is compared with (named, with where the limit comes from) and the
verdict, one of :data:`VERDICTS`. Changing a claim's wording, a threshold or a verdict is an edit here, in one
place, and ``tests/study/test_claims.py`` checks each verdict at both sides of its threshold.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from ..labels import format_value

__all__ = [
    "VERDICTS", "MAIN_STUDY_CONTACT_LOSS", "Threshold", "Claim", "n_text", "um", "mm", "length", "pct",
    "FIG7_RA32_DEPTH_LOW", "FIG7_RA32_DEPTH_HIGH", "FIG7_RA16_DEPTH", "FIG7_FAR_BELOW", "FIG7_MULTIPLE",
    "FIG5_POSITION_VARIATION", "FIG12_OBVIOUS_DROP", "FIG12_CONVERGED", "FIG18_MONOTONE_RTOL", "FIG18_LITTLE",
    "FIG18_SIGNIFICANT", "FIG19_SIDEBAND_NEGLIGIBLE", "FIG20_MODES", "FIG20_RESEMBLES", "PAPER_PEAKS_HZ",
    "PAPER_GRID_HZ",
    "wm_roughness", "wear_coefficient_trends", "wear_depth_ra32", "wear_depth_ra16", "wear_depth_ratios",
    "wear_against_meshing_count", "contact_stiffness", "tvms_against_roughness", "tvms_against_wear",
    "profile_error", "vibration_response", "vibration_indices", "vibration_contrast_at_ra16", "spectrum",
    "vmd_modes", "IMF1Spreads", "imf1_roughness_against_wear",
]

#: Verdicts, from best to worst (the report colours them).
VERDICTS = ("reproduced", "by construction", "partly reproduced", "illustration", "paper contradicts itself",
            "not reproduced", "not in this archive")
#: The main study's contact law (studies/sobol.toml: [model] contact_loss = true): claims about what our users'
#: answer shows are judged under it.
MAIN_STUDY_CONTACT_LOSS = True
#: The peaks of the paper's Fig 19 [Hz], and the frequency grid they sit on [Hz].
PAPER_PEAKS_HZ = (120.6, 200.7, 441.0, 1083.0, 1484.0)
PAPER_GRID_HZ = 6.685


@dataclass(frozen=True)
class Threshold:
    """A limit a verdict compares a number with: its name, value, unit and where the limit comes from."""

    name: str
    value: float
    unit: str
    source: str


@dataclass
class Claim:
    """One claim of the paper about a figure, our number, and a verdict (one of :data:`VERDICTS`).

    ``value`` is the number the verdict rests on (None when the verdict is a judgement on several numbers or
    on the model itself), ``thresholds`` what it was compared with.
    """

    figure: str
    claim: str
    ours: str
    verdict: str
    note: str = ""
    value: float | None = None
    thresholds: tuple[Threshold, ...] = field(default=())

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict must be one of {', '.join(VERDICTS)}; got {self.verdict!r}")


# -- thresholds ----------------------------------------------------------------------------------------------------

FIG5_POSITION_VARIATION = Threshold("fig5_position_variation", 1.1, "1", "our reading of 'changes with the meshing "
                                    "position': max/min of k_w along the path above 1.1")
FIG7_RA32_DEPTH_LOW = Threshold("fig7_ra32_depth_low", 0.03e-3, "m", "paper Fig 7 text, 'close to 0.04 mm', read "
                                "as 0.03 to 0.06 mm (our tolerance)")
FIG7_RA32_DEPTH_HIGH = Threshold("fig7_ra32_depth_high", 0.06e-3, "m", FIG7_RA32_DEPTH_LOW.source)
FIG7_RA16_DEPTH = Threshold("fig7_ra16_depth", 0.02e-3, "m", "paper Fig 7 text, 'below 0.02 mm'")
FIG7_FAR_BELOW = Threshold("fig7_far_below", 0.01e-3, "m", "half the paper's 0.02 mm: 'far below' it (our note)")
FIG7_MULTIPLE = Threshold("fig7_multiple", 3.0, "1", "paper Fig 7 text, 'almost a multiple increase' between "
                          "grades, read as at most 3 times per grade (our reading)")
FIG12_OBVIOUS_DROP = Threshold("fig12_obvious_drop", 0.9, "1", "paper Fig 12 text, 'an obvious drop at Ra3.2', read "
                               "as a mean TVMS below 0.9 of Ra1.6's (our reading)")
FIG12_CONVERGED = Threshold("fig12_converged", 0.05, "1", "paper Fig 12 text, 'converges' below Ra1.6, read as "
                            "within 5 % of Ra0.4 (our reading)")
FIG18_MONOTONE_RTOL = Threshold("fig18_monotone_rtol", 1e-3, "1", "relative tolerance of 'grows' (numerical noise "
                                "of the statistics; our choice)")
FIG18_LITTLE = Threshold("fig18_little", 0.1, "1", "Conclusion 2, 'little difference' below Ra1.6, read as a change "
                         "under 10 % (our reading)")
FIG18_SIGNIFICANT = Threshold("fig18_significant", 0.3, "1", "Conclusion 2, 'significant differences' after Ra1.6, "
                              "read as a change above 30 % (our reading)")
FIG19_SIDEBAND_NEGLIGIBLE = Threshold("fig19_sideband_negligible", 1e-3, "1", "a sideband below 1e-3 of the f_m "
                                      "line cannot be seen on the paper's linear amplitude axes: negligible (our "
                                      "reading)")
FIG20_MODES = Threshold("fig20_modes", 4, "1", "paper Fig 20: four modes IMF1-IMF4")
FIG20_RESEMBLES = Threshold("fig20_resembles", 0.7, "1", "paper Fig 20 text, IMF1 'similar to the original signal "
                            "curve', read as a correlation above 0.7 with δ − mean (our reading)")


# -- number formats ------------------------------------------------------------------------------------------------

def n_text(n: float) -> str:
    """A meshing count as the paper writes it: 0, 0.5×10⁸, 1×10⁸, ..."""
    return "0" if n == 0 else f"{n / 1e8:g}×10⁸"


def um(v: float, digits: int = 4) -> str:
    return f"{v * 1e6:.{digits}g} µm"


def mm(v: float) -> str:
    return f"{v * 1e3:.4f} mm"


def length(v: float) -> str:
    """A length with an automatic unit (nm, µm, mm)."""
    return format_value(v, "m", 3)


def pct(a: float, b: float) -> str:
    """Relative change from a to b in percent, signed."""
    return f"{(b - a) / a * 100.0:+.1f} %" if a else "n/a"


def _sci(v: float) -> str:
    """1e-3 rather than 0.001 or 1e-03."""
    mantissa, exponent = f"{v:.0e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def _spread(v: Sequence[float]) -> float:
    return (max(v) - min(v)) / min(v) if v and min(v) > 0 else float("nan")


def _decreasing(v: Sequence[float]) -> bool:
    return all(b < a for a, b in zip(v[:-1], v[1:], strict=True))


def _increasing(v: Sequence[float]) -> bool:
    return all(b > a for a, b in zip(v[:-1], v[1:], strict=True))


def monotone(v: Sequence[float], rtol: float = FIG18_MONOTONE_RTOL.value) -> bool:
    """Non-decreasing within a relative tolerance."""
    return all(b >= a * (1.0 - rtol) for a, b in zip(v[:-1], v[1:], strict=True))


# -- Fig 1 ---------------------------------------------------------------------------------------------------------

def wm_roughness(ras: Sequence[float], rq: Sequence[float], closed: Sequence[float]) -> list[Claim]:
    """Fig 1: R_q of one W-M profile per Table 2 row [m], and the phase-averaged closed form [m]."""
    return [Claim(
        "Fig 1", "Tooth-surface roughness is modelled by the W-M fractal function (Eqs 1-2).",
        f"W-M profiles of the Table 2 rows: R_q = {', '.join(f'{v * 1e9:.1f}' for v in rq)} nm for "
        f"Ra {', '.join(f'{r:g}' for r in ras)} µm (phase-averaged closed form "
        f"{', '.join(f'{v * 1e9:.1f}' for v in closed)} nm).",
        "illustration",
        "Table 2's (D, G) give R_q far below the Ra grades (R_q ≈ 1.25 Ra for a Gaussian surface): Table 2 is "
        "not self-consistent with the W-M form (physics spec §2). The wear coefficient uses this W-M R_q, "
        "which is what reproduces the wear magnitudes of Fig 7.")]


# -- Fig 5 ---------------------------------------------------------------------------------------------------------

def wear_coefficient_trends(D: Sequence[float], max_kw_D: Sequence[float], G: Sequence[float],
                            max_kw_G: Sequence[float], kw_path: Sequence[float], D_path: float) -> list[Claim]:
    """Fig 5: the largest k_w along the path [1/N] for each D (fixed G) and each G [m] (fixed D), and k_w along
    the path at D = ``D_path``."""
    mD, mG = list(max_kw_D), list(max_kw_G)
    lo, hi = min(kw_path), max(kw_path)
    ratio = hi / lo
    falls_with_D, rises_with_G = mD[-1] < mD[0], mG[-1] > mG[0]
    return [
        Claim("Fig 5", "Fig 5 text: as D increases (and G decreases) the wear coefficient decreases.",
              f"max k_w along the path falls from {mD[0]:.3g} to {mD[-1]:.3g} 1/N as D goes {D[0]:.2f} → "
              f"{D[-1]:.2f} (×{mD[-1] / mD[0]:.2g}); it rises from {mG[0]:.3g} to {mG[-1]:.3g} 1/N as G goes "
              f"{G[0] * 1e12:g} → {G[-1] * 1e12:g} pm (×{mG[-1] / mG[0]:.3g}).",
              "reproduced" if falls_with_D and rises_with_G else "not reproduced",
              "Eq 6 with the W-M R_rms: k_w ∝ R_rms^1.589, and R_rms falls with D and rises with G.",
              value=mD[-1] / mD[0]),
        Claim("Fig 5", "Conclusion (1): with increasing D and decreasing G the wear coefficient increases.",
              "Opposite of the paper's own Fig 5 text and of Eq 6 + W-M (row above).",
              "paper contradicts itself",
              "We follow Eq 6 (physics spec §5 and §8); Conclusion (1) reads as a typo."),
        Claim("Fig 5", "k_w changes with the meshing position (contact load and curvature radius vary).",
              f"At D = {D_path:.2f}: k_w from {lo:.3g} to {hi:.3g} 1/N along the path (×{ratio:.2g}), with jumps "
              f"where the load share jumps.",
              "reproduced" if ratio > FIG5_POSITION_VARIATION.value else "not reproduced",
              value=ratio, thresholds=(FIG5_POSITION_VARIATION,)),
    ]


# -- Figs 7, 8 and 15 ----------------------------------------------------------------------------------------------

def _n_note(n_used: float, n_target: float) -> str:
    return ("N = 1e8 is our reading of the unstated N of Fig 7." if math.isclose(n_used, n_target)
            else f"The archive has no N = 1e8; N = {n_text(n_used)} is used.")


def wear_depth_ra32(depth: float | None, n_used: float, n_target: float, calibration: str = "") -> Claim:
    """Fig 7: the deepest pinion wear of Ra 3.2 [m] at the meshing count ``n_used`` (None: no such sample).

    ``calibration`` names the constants chosen so that Eq 6 gives the paper's magnitude (with their values):
    within the paper's range the magnitude is matched by construction, not predicted.
    """
    lo, hi = FIG7_RA32_DEPTH_LOW, FIG7_RA32_DEPTH_HIGH
    if depth is None:
        return Claim("Fig 7", "Max wear depth of Ra3.2 is close to 0.04 mm.", "not in this archive",
                     "not in this archive", _n_note(n_used, n_target))
    note = ("The magnitude is matched by calibration, not predicted: the constants the paper does not give "
            f"({calibration or 'the pinion torque, the pressure-viscosity coefficient and the W-M sample length'}) "
            "were chosen so that Eq 6 gives it ([C], physics spec §0 and §5); k_w ∝ G_w^-7.377, so 10 % more "
            "α_pv halves the wear. " + _n_note(n_used, n_target))
    return Claim("Fig 7", "Max wear depth of Ra3.2 is close to 0.04 mm.",
                 f"{mm(depth)} (pinion root, N = {n_text(n_used)})",
                 "by construction" if lo.value <= depth <= hi.value else "not reproduced", note,
                 value=depth, thresholds=(lo, hi))


def wear_depth_ra16(depth: float | None, n_used: float, n_target: float) -> Claim:
    """Fig 7: the deepest pinion wear of Ra 1.6 [m] at ``n_used`` (None: no such sample)."""
    note = _n_note(n_used, n_target)
    if depth is None:
        return Claim("Fig 7", "Max wear depth of Ra1.6 is below 0.02 mm.", "not in this archive",
                     "not in this archive", note)
    if depth < FIG7_FAR_BELOW.value:
        note += (" Far below: the paper's 'almost a multiple increase' suggests its Ra1.6 curve is not far under "
                 "0.02 mm; ours is smaller because the W-M R_rms of Table 2 grows steeply with the grade (next row).")
    return Claim("Fig 7", "Max wear depth of Ra1.6 is below 0.02 mm.", mm(depth),
                 "reproduced" if depth < FIG7_RA16_DEPTH.value else "not reproduced", note, value=depth,
                 thresholds=(FIG7_RA16_DEPTH, FIG7_FAR_BELOW))


def wear_depth_ratios(maxes: Sequence[tuple[float, float]]) -> Claim | None:
    """Fig 7: (Ra, deepest pinion wear [m]) of each grade, ascending Ra; None with fewer than two grades."""
    if len(maxes) < 2:
        return None
    ratios = [b[1] / a[1] for a, b in zip(maxes[:-1], maxes[1:], strict=True)]
    text = ", ".join(f"Ra{b[0]:g}/Ra{a[0]:g} = {r:.1f}" for a, b, r in zip(maxes[:-1], maxes[1:], ratios, strict=True))
    grows = all(r > 1.0 for r in ratios)
    verdict = ("reproduced" if all(r <= FIG7_MULTIPLE.value for r in ratios) else "partly reproduced") if grows \
        else "not reproduced"
    return Claim("Fig 7", "The wear depth increases with roughness, 'almost a multiple increase' between grades.",
                 f"max pinion depth ratios: {text}.", verdict,
                 "Wear grows steeply with the grade, more than a doubling: k_w ∝ R_rms^1.589 and the W-M R_rms of "
                 "Table 2 grows 3-5 times per grade (with R_q ∝ Ra the ratio would be 3.0).",
                 value=max(ratios), thresholds=(FIG7_MULTIPLE,))


def wear_against_meshing_count(ra: float, depths: Sequence[tuple[float, float]]) -> Claim | None:
    """Fig 8: (N, deepest pinion wear [m]) at grade ``ra``, N > 0 ascending; None without any."""
    if not depths:
        return None
    text = ", ".join(f"{mm(v)} at N = {n_text(n)}" for n, v in depths)
    ratio = depths[-1][1] / depths[0][1] if depths[0][1] else float("nan")
    return Claim("Fig 8", "The wear depth increases with the number of meshing cycles.",
                 f"Ra {ra:g}: {text}; ratio {ratio:.4f} for N ratio {depths[-1][0] / depths[0][0]:.4f}.",
                 "by construction",
                 "Exactly proportional to N: as in the paper, the load sharing is not updated with the worn profile "
                 "(wear_update_steps = 0).", value=ratio)


def profile_error(ra: float, phase_nodes: int, maxima: Sequence[tuple[float, float]]) -> list[Claim]:
    """Fig 15: the profile error's nodes per mesh cycle, and (N, its maximum [m]) at grade ``ra``, N > 0."""
    claims = [Claim("Fig 15", "The profile error is periodic.",
                    f"periodic at the mesh frequency: one mesh cycle repeats (every tooth wears alike); "
                    f"{phase_nodes} phase nodes per cycle.", "by construction")]
    if maxima:
        claims.append(Claim("Fig 15", "The profile error increases with the number of meshing cycles.",
                            f"Ra {ra:g}: max e_w " + ", ".join(f"{um(v)} at N = {n_text(n)}" for n, v in maxima)
                            + ".",
                            "reproduced" if _increasing([v for _, v in maxima]) else "not reproduced",
                            "Linear in N, like the wear depth."))
    return claims


# -- Fig 10 --------------------------------------------------------------------------------------------------------

def contact_stiffness(ras: Sequence[float], static_load: float, at_load: Sequence[float],
                      study_means: Sequence[float]) -> list[Claim]:
    """Fig 10: the contact stiffness [N/m] of each Table 2 grade at the static load [N], and the study's mean
    contact stiffness over the path of the grades in the archive (empty: not stored)."""
    K0 = list(at_load)
    return [
        Claim("Fig 10", "The contact stiffness decreases greatly with increasing roughness.",
              f"at F = {static_load:.0f} N: {', '.join(f'{v:.3g}' for v in K0)} N/m for Ra "
              f"{', '.join(f'{r:g}' for r in ras)} (Ra0.4/Ra3.2 = {K0[0] / K0[-1]:.0f})"
              + (f"; study mean over the path {', '.join(f'{v:.3g}' for v in study_means)} N/m" if study_means
                 else "") + ".",
              "reproduced" if _decreasing(K0) else "not reproduced",
              "The trend is the model's; the magnitude needs the calibration κ_c = 1e-3 ([C], physics spec §3.4): "
              "the literal MB model gives 1e12-1e14 N/m.", value=K0[0] / K0[-1]),
        Claim("Fig 10", "Conclusion (2): as the surface roughness increased, the contact stiffness continued to "
                        "increase.",
              "Opposite of the paper's Fig 10 text and of the model (row above).", "paper contradicts itself",
              "We follow the Fig 10 text (physics spec §8)."),
    ]


# -- Figs 12 and 13 ------------------------------------------------------------------------------------------------

def tvms_against_roughness(means: Sequence[tuple[float, float]]) -> list[Claim]:
    """Fig 12: (Ra, mean TVMS [N/m]) at the smallest meshing count, ascending Ra."""
    if not means:
        return []
    base = means[0][1]
    claims = [Claim("Fig 12", "The mesh stiffness decreases as the surface roughness increases.",
                    "mean TVMS " + ", ".join(f"{v:.4g}" for _, v in means) + " N/m for Ra "
                    + ", ".join(f"{r:g}" for r, _ in means) + ".",
                    "reproduced" if _decreasing([v for _, v in means]) else "not reproduced")]
    m = dict(means)
    if 3.2 in m and 1.6 in m:
        claims.append(Claim("Fig 12", "An obvious drop at Ra3.2.",
                            f"Ra1.6 → Ra3.2: {pct(m[1.6], m[3.2])}; Ra0.4 → Ra3.2: {pct(base, m[3.2])}.",
                            "reproduced" if m[3.2] < FIG12_OBVIOUS_DROP.value * m[1.6] else "not reproduced",
                            "The size of the drop follows from the calibration κ_c = 1e-3 (spec §3.4).",
                            value=m[3.2] / m[1.6], thresholds=(FIG12_OBVIOUS_DROP,)))
    low = [(r, v) for r, v in means if r <= 1.6]
    if len(low) >= 2:
        worst = max(abs(v / low[0][1] - 1) for _, v in low)
        claims.append(Claim("Fig 12", "Below Ra1.6 the TVMS converges (hardly changes).",
                            "relative to Ra0.4: " + ", ".join(f"Ra{r:g} {pct(low[0][1], v)}" for r, v in low[1:])
                            + ".",
                            "reproduced" if worst < FIG12_CONVERGED.value else "partly reproduced",
                            value=worst, thresholds=(FIG12_CONVERGED,)))
    return claims


def tvms_against_wear(n0: float, largest_difference: float) -> list[Claim]:
    """Fig 13: the largest |K(N) - K(n0)| over the meshing counts [N/m], at the roughest grade."""
    return [
        Claim("Fig 13", "Tooth wear has a relatively small effect on the TVMS (and can be ignored in the dynamics).",
              f"max |K(N) − K(N = {n_text(n0)})| = {largest_difference:.3g} N/m: no effect at all.",
              "by construction",
              "The paper's model, like ours, does not update the stiffness with wear (wear enters the dynamics only "
              "as the profile error e_w of Fig 15), so we cannot reproduce its small non-zero effect.",
              value=largest_difference),
        Claim("Fig 13", "Because of the rough contact surface the TVMS shows obvious fluctuations.",
              "Our TVMS is smooth within each contact zone.", "not reproduced",
              "The contact stiffness uses the deterministic phase-averaged W-M roughness, not a random asperity field "
              "along the path, so it has no roughness ripple."),
    ]


# -- Figs 16 to 18 -------------------------------------------------------------------------------------------------

def vibration_response(key: str, maxima: Mapping[float, Sequence[tuple[float, float]]],
                       not_ok: Sequence[str]) -> Claim | None:
    """Figs 16, 17: for each grade Ra, (N, max |δ| [m]) over the meshing counts, ascending N (grades with fewer
    than two counts are left out); ``not_ok``: labels of the samples that are not ok."""
    parts, grew = [], True
    for ra, pts in maxima.items():
        if len(pts) < 2:
            continue
        a, b = pts[0], pts[-1]
        grew = grew and b[1] > a[1]
        parts.append(f"Ra {ra:g}: max|δ| {a[1] * 1e6:.2f} µm at N = {n_text(a[0])} → {b[1] * 1e6:.2f} µm at "
                     f"N = {n_text(b[0])} ({pct(a[1], b[1])})")
    if not parts:
        return None
    return Claim(key, "Wear exacerbates the vibration of the gear transmission.", "; ".join(parts) + ".",
                 "reproduced" if grew else "not reproduced",
                 ("Invalid samples (linear mesh in tension): " + "; ".join(not_ok) + ".") if not_ok else "")


def vibration_indices(word: str, in_ra: bool, in_n: bool, low: float | None, high: float | None,
                      corners: tuple[float, float, float, float]) -> Claim:
    """Fig 18: whether the ``word`` ('max' or 'RMS') statistic is non-decreasing in Ra at every N and in N at
    every Ra (:func:`monotone`), and its values [m] at the (Ra, N) corners ``corners`` = (Ra_min, N_min,
    Ra_max, N_max)."""
    ra0, n0, ra1, n1 = corners
    return Claim("Fig 18", f"The {word} of the response grows with roughness and with the meshing count.",
                 f"non-decreasing in Ra at every N: {'yes' if in_ra else 'no'}; in N at every Ra: "
                 f"{'yes' if in_n else 'no'} (relative tolerance {_sci(FIG18_MONOTONE_RTOL.value)}); {word} "
                 f"{um(low) if low is not None else 'n/a'} at (Ra {ra0:g}, N = {n_text(n0)}) → "
                 f"{um(high) if high is not None else 'n/a'} at (Ra {ra1:g}, N = {n_text(n1)}).",
                 "reproduced" if in_ra and in_n else "partly reproduced",
                 "At small Ra the RMS hardly moves with N (changes below 0.1 %)." if word == "RMS" else "",
                 thresholds=(FIG18_MONOTONE_RTOL,))


def vibration_contrast_at_ra16(n: float, ra04: float, ra16: float, ra32: float) -> Claim:
    """Fig 18 / Conclusion 2: max |δ| [m] of Ra 0.4, 1.6 and 3.2 at the meshing count ``n``."""
    below, above = abs(ra16 - ra04) / ra04, (ra32 - ra16) / ra16
    ok = below < FIG18_LITTLE.value and above > FIG18_SIGNIFICANT.value
    return Claim("Fig 18", "Little difference between the responses below Ra1.6; significant differences before "
                           "and after Ra1.6 (Conclusion 2).",
                 f"max|δ| at N = {n_text(n)}: Ra0.4 → Ra1.6 {pct(ra04, ra16)}, Ra1.6 → Ra3.2 {pct(ra16, ra32)}.",
                 "reproduced" if ok else "partly reproduced",
                 "The Ra3.2 samples with wear are invalid (the paper's linear mesh is in tension).",
                 value=above, thresholds=(FIG18_LITTLE, FIG18_SIGNIFICANT))


# -- Figs 19 to 21 -------------------------------------------------------------------------------------------------

def spectrum(sample: str, fm: float, f1: float, f2: float, df: float, top_frequency: float,
             line: Mapping[float, float], sidebands: Mapping[str, float],
             at_paper_peaks: Mapping[float, float]) -> list[Claim]:
    """Fig 19: of one sample's spectrum of δ − mean (resolution ``df`` [Hz]): the frequency of its largest line,
    the amplitudes [m] at f_m, 2 f_m and 3 f_m (``line``), at f_m ∓ f1, f2 (``sidebands``, keys '−f1', '+f1',
    '−f2', '+f2') and at the paper's peaks (``at_paper_peaks``)."""
    a_fm = line[fm]
    on_harmonic = abs(top_frequency - fm) < df / 2 or abs(top_frequency / fm - round(top_frequency / fm)) * fm < df / 2
    strongest = max(sidebands.values()) / a_fm
    rel = ", ".join(f"{p:g} Hz: {a / a_fm:.1e}" for p, a in at_paper_peaks.items())
    return [
        Claim("Fig 19", "(Not stated by the paper; expected from its Table 1 speeds, physics spec §7.) The "
                        f"spectrum is dominated by the mesh frequency f_m = {fm:g} Hz and its harmonics.",
              f"largest line at {top_frequency:.1f} Hz ({sample}), amplitude {length(a_fm)}; harmonics "
              f"{2 * fm:g} Hz {length(line[2 * fm])}, {3 * fm:g} Hz {length(line[3 * fm])}.",
              "reproduced" if on_harmonic else "not reproduced",
              "The paper does not state its mesh frequency; f_m = z1 n1 / 60 with n1 = 2000 rpm (spec §8).",
              value=top_frequency),
        Claim("Fig 19", "Sidebands at the shaft frequencies around the mesh harmonics (the paper's Fig 19 shows "
                        "sideband lines; physics spec §7 expects them from the long-period errors).",
              f"around f_m: {fm - f1:.1f} / {fm + f1:.1f} Hz (∓f1 = {f1:.1f} Hz) amplitudes {length(sidebands['−f1'])} "
              f"/ {length(sidebands['+f1'])}; {fm - f2:.1f} / {fm + f2:.1f} Hz (∓f2 = {f2:.1f} Hz) "
              f"{length(sidebands['−f2'])} / {length(sidebands['+f2'])}: the largest is {strongest:.1e} of the f_m "
              f"line" + (", negligible in this model." if strongest < FIG19_SIDEBAND_NEGLIGIBLE.value else "."),
              "not reproduced" if strongest < FIG19_SIDEBAND_NEGLIGIBLE.value else "reproduced",
              "Negligible in this model, for two reasons: every tooth wears alike, so the wear error e_w is exactly "
              "periodic at f_m and adds nothing at the shaft orders; and the long-period errors e_l at f1 and f2 "
              "lie far below the first coupled mode (about 770 Hz), so the pair follows them quasi-statically (its "
              "free rigid-body rotation takes them up) and δ hardly changes. Tooth-to-tooth differences (a worn or "
              "faulty tooth, pitch errors) would be needed to make the sidebands of the paper's figure.",
              value=strongest, thresholds=(FIG19_SIDEBAND_NEGLIGIBLE,)),
        Claim("Fig 19", "Only 120.6 Hz and 200.7 Hz are obvious in the original signal; sideband frequencies at "
                        "441, 1083 and 1484 Hz.",
              f"amplitude at those frequencies relative to the {fm:g} Hz line: {rel}.",
              "not reproduced",
              f"The paper's peaks are bins 18, 30, 66, 162 and 222 of a {PAPER_GRID_HZ} Hz grid, i.e. of a record "
              f"of one hunting period (~0.15 s at 2000 rpm); which lines stand out depends on parameters the paper "
              f"does not give (error amplitudes and phases, the response coordinate, the record). We do not assert "
              f"them (physics spec §7)."),
    ]


def vmd_modes(sample: str, centre_frequencies: Sequence[float], reconstruction_error: float, origin: str,
              mean_imf1: float, mean_signal: float, max_imf1: float, max_signal: float, std_ratio: float,
              shown_instead: bool, demeaned: tuple[float, float, float] | None = None) -> list[Claim]:
    """Fig 20: of one sample's VMD: the modes' centre frequencies [Hz], ||Σ IMF − δ|| / ||δ|| (and where it
    comes from), the means and maxima of IMF1 and δ [m], std(IMF1) / std(δ); ``shown_instead``: the sample is
    not the paper's Ra 0.4, N = 0.5×10⁸; ``demeaned``: of IMF1 of δ − mean (the ``imf1_ac`` reading), its
    correlation with δ − mean, max|IMF1| / max|δ − mean| and its centre frequency [Hz] (None: not computed)."""
    cf = list(centre_frequencies)
    K = len(cf)
    resembles = demeaned is not None and demeaned[0] > FIG20_RESEMBLES.value and demeaned[1] < 1.0
    as_is = (f"IMF1 of δ as it is (imf1_max) is the mode held at 0 Hz and carries the mean: mean IMF1 "
             f"{um(mean_imf1)} vs mean δ {um(mean_signal)}, max|IMF1| {um(max_imf1)} vs max|δ| {um(max_signal)}, "
             f"std of IMF1 / std of δ = {std_ratio:.3f}")
    ac = ("" if demeaned is None else
          f"; IMF1 of δ − mean (imf1_ac_max), its lowest oscillatory mode at {demeaned[2]:.0f} Hz: correlation "
          f"{demeaned[0]:.2f} with δ − mean, max|IMF1| / max|δ − mean| = {demeaned[1]:.2f}")
    claims = [
        Claim("Fig 20", "The response is decomposed into four modes IMF1-IMF4.",
              f"{K} modes, centre frequencies " + ", ".join(f"{v:.1f}" for v in cf) + " Hz (ascending).",
              "by construction" if K == FIG20_MODES.value else "partly reproduced",
              f"The number of modes is a setting (vmd_modes = {K}), not a finding. Reconstruction error "
              f"||Σ IMF − δ|| / ||δ|| = {reconstruction_error:.2f} ({origin}): K = 4 modes cannot hold the many "
              f"harmonics of f_m (physics spec §9.10).",
              value=K, thresholds=(FIG20_MODES,)),
        Claim("Fig 20", "IMF1 resembles the original signal, with a lower amplitude.", as_is + ac + ".",
              "reproduced" if resembles else "partly reproduced",
              "Reproduced by the demeaned reading imf1_ac only, which is the one that follows the paper's Fig 20 "
              "text (docs/model-reference.md); the as-is reading imf1_max (the one the paper's Fig 21 and our main "
              "study use) is nearly flat: the mean plus a slow drift, with the variation of δ at the mesh "
              "harmonics in IMF2-IMF4." if resembles else
              "Lower amplitude, yes; but IMF1 of δ as it is is nearly flat (the mean plus a slow drift), it does "
              "not follow the shape of δ, whose variation sits at the mesh harmonics (IMF2-IMF4).",
              value=demeaned[0] if demeaned is not None else std_ratio,
              thresholds=(FIG20_RESEMBLES,) if demeaned is not None else ()),
        Claim("Fig 20", "The spectra of IMF2-IMF4 resemble the sideband frequencies (441, 1083, 1484 Hz).",
              "our IMF2-IMF4 centre frequencies: " + ", ".join(f"{v:.0f} Hz" for v in cf[1:]) + ".",
              "not reproduced",
              "Our spectrum has no lines at the paper's sideband frequencies (Fig 19); the modes settle on the "
              "mesh harmonics instead."),
    ]
    if shown_instead:
        claims[0].note += f" (the archive has no Ra0.4, N = 0.5×10⁸ sample; {sample} is shown)"
    return claims


@dataclass(frozen=True)
class IMF1Spreads:
    """max |IMF1| [m] of one IMF1 reading under one contact law, across the grades at each meshing count N
    (``across_ra[N]``) and across the meshing counts at each grade (``across_n[Ra]``).

    ``main_settings``: the contact law is the main study's (studies/sobol.toml: ``contact_loss = true``), so
    this variant decides whether the claim holds for the answer our users get.
    """

    label: str
    main_settings: bool
    across_ra: Mapping[float, Sequence[float]]
    across_n: Mapping[float, Sequence[float]]


def imf1_roughness_against_wear(variants: Sequence[IMF1Spreads]) -> Claim | None:
    """Fig 21: does the spread of max |IMF1| across the grades exceed its spread across the meshing counts?

    Judged for each variant (IMF1 reading × contact law); the verdict is 'reproduced' only where it holds under
    the main study's own settings. None without a variant of two grades and two counts."""
    rows = []
    for v in variants:
        sra = {n: _spread(x) for n, x in v.across_ra.items() if len(x) >= 2}
        sn = {r: _spread(x) for r, x in v.across_n.items() if len(x) >= 2}
        if sra and sn:
            rows.append((v, min(sra.values()), max(sn.values()), max(sn, key=lambda r: sn[r])))
    if not rows:
        return None
    parts = [f"{v.label}: smallest spread (max − min)/min across Ra at fixed N {lo:.1%}, largest across N at "
             f"fixed Ra {hi:.1%} (Ra{r:g}): {'holds' if lo > hi else 'fails'}" for v, lo, hi, r in rows]
    main = [lo > hi for v, lo, hi, _ in rows if v.main_settings]
    if main and all(main):
        verdict = "reproduced"
    elif any(main) or (not main and any(lo > hi for _, lo, hi, _ in rows)):
        verdict = "partly reproduced"
    else:
        verdict = "not reproduced"
    note = ("It depends on the contact law and on the IMF1 reading. On the paper's linear mesh the as-is reading "
            "(IMF1 carries the mean) spreads more across Ra than across N, but only because it tracks the mean "
            "deflection; with contact loss on, as the main study runs, the worn Ra3.2 samples separate, the mean "
            "collapses and the spread across N at Ra3.2 exceeds the spread across Ra in either reading.")
    if not main:
        note += " (The main study's contact law was not evaluated for this archive.)"
    worst = min(lo - hi for v, lo, hi, _ in rows if v.main_settings) if main else rows[0][1] - rows[0][2]
    return Claim("Fig 21", "The roughness-induced change in IMF1 is larger than the wear-induced change.",
                 "; ".join(parts) + ".", verdict, note, value=worst)
