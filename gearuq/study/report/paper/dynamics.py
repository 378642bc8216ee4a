"""The paper's Figs 16 to 21: the vibration response, its statistics, spectra and VMD modes, from the archive."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ....physics.features import record_spectrum, resample_periodic
from ....physics.params import ModelConfig
from ..figures.style import COLORS, FigureSet, new_figure
from ..labels import UnitScale
from . import claims as claims_of
from .claims import PAPER_PEAKS_HZ, n_text
from .figure import PaperFigure
from .grid import Grid, linestyle

__all__ = ["time_figure", "fig18", "fig19", "fig20", "fig21"]


def _amp_at(freq: NDArray[np.float64], amp: NDArray[np.float64], f: float) -> float:
    return float(amp[int(np.argmin(np.abs(freq - f)))])


def time_figure(g: Grid, figs: FigureSet, config: ModelConfig, key: str, ras: tuple[float, ...],
                name: str) -> PaperFigure | None:
    """Figs 16 and 17: the mesh deflection over the record for each meshing count, at the grades ``ras``."""
    from ....physics.geometry import mesh_geometry

    ras = tuple(r for r in ras if g.has_ra(r))
    if not ras:
        return None
    fm = mesh_geometry(config.pair).mesh_frequency
    t = g.coord("time")
    d = g["deflection"]
    per_mesh = max(int(round(1.0 / (float(t[1] - t[0]) * fm))), 1)
    n_mesh = t.size // per_mesh
    tc = t[: n_mesh * per_mesh].reshape(n_mesh, per_mesh).mean(axis=1)
    fig, axes = new_figure(2, len(ras), width=7.2 if len(ras) > 1 else 5.0, height=5.6)
    zoom = (t >= t[0]) & (t <= t[0] + 8.0 / fm)
    sc = UnitScale(1e6, "µm")
    maxima: dict[float, list[tuple[float, float]]] = {}
    bad: list[str] = []
    ripple = 0.0
    for col, ra in enumerate(ras):
        idx = g.at_ra(ra)
        for k, (n, i) in enumerate(idx):
            c = COLORS[k % len(COLORS)]
            cyc = d[i][: n_mesh * per_mesh].reshape(n_mesh, per_mesh)
            ripple = max(ripple, float(np.ptp(cyc.max(axis=1))))
            lab = f"N = {n_text(n)}" + ("" if g.ok(i) else " (invalid)")
            axes[0, col].plot(tc, sc(cyc.max(axis=1)), color=c, lw=1.0, label=lab, **linestyle(i, g))
            axes[0, col].plot(tc, sc(cyc.min(axis=1)), color=c, lw=1.0, **linestyle(i, g))
            axes[1, col].plot(t[zoom] * 1e3, sc(d[i][zoom]), color=c, lw=0.9, label=lab, **linestyle(i, g))
        for row in (0, 1):
            ax = axes[row, col]
            if np.nanmin(d[[i for _, i in idx]]) < 0:
                ax.axhline(0.0, color="black", lw=0.6)
            ax.set_ylabel(f"mesh deflection δ [{sc.label}]")
        axes[0, col].set_xlabel("time t [s]")
        axes[1, col].set_xlabel("time t [ms]")
        axes[0, col].set_title(f"Ra {ra:g}: max and min of δ per mesh cycle", fontsize=8.5)
        axes[1, col].set_title(f"Ra {ra:g}: first 8 mesh cycles", fontsize=8.5)
        axes[1, col].legend(loc="upper center", bbox_to_anchor=(0.5, -0.24), ncol=2, fontsize=7)
        # the archive's continuous-time statistic (Hermite maxima between the record's samples), when stored
        maxima[float(ra)] = [(float(n), float(g["vibration_max"][i]) if g.has("vibration_max")
                              else float(np.max(np.abs(d[i])))) for n, i in idx]
        if len(idx) >= 2:
            bad += [g.label(i) for _, i in idx if not g.ok(i)]
    claim = claims_of.vibration_response(key, maxima, bad)
    claims = [claim] if claim is not None else []
    fig.suptitle(f"{key}: dynamic mesh deflection (vibration response)")
    rec = figs.save(fig, name, "Elastic mesh deflection δ(t) for each meshing count (study output deflection): "
                               "top, its maximum and minimum in each mesh cycle over the kept record (one hunting "
                               "period after the transient; the per-cycle maximum varies by at most "
                               f"{ripple * 1e6:.3g} µm over the record: the shaft-frequency errors hardly modulate "
                               "δ); bottom, the first 8 mesh cycles (dashed, '(invalid)': mesh in tension).")
    text = ("The paper does not say which coordinate its vibration response is; we show the elastic mesh "
            "deflection δ (physics spec §7). Where δ < 0 the paper's linear mesh is in tension: such samples are "
            "flagged invalid, and shown.")
    return PaperFigure(key, f"{key}: vibration response, Ra {' and '.join(f'{r:g}' for r in ras)}", rec, claims, text)


def fig18(g: Grid, figs: FigureSet) -> PaperFigure | None:
    """Fig 18: the max and RMS of the deflection against the grade, one line per meshing count."""
    if not g.has("vibration_max", "vibration_rms"):
        return None
    fig, axes = new_figure(1, 2, width=7.2, height=3.4)
    for ax, name, title in ((axes[0, 0], "vibration_max", "(a) maximum max|δ|"),
                            (axes[0, 1], "vibration_rms", "(b) RMS of δ (not demeaned)")):
        v = g[name]
        for k, n in enumerate(g.ns):
            pts = g.at_n(n)
            c = COLORS[k % len(COLORS)]
            ax.plot([r for r, _ in pts], [v[i] * 1e6 for _, i in pts], "-", color=c, label=f"N = {n_text(n)}")
            ok = [(r, i) for r, i in pts if g.ok(i)]
            bad = [(r, i) for r, i in pts if not g.ok(i)]
            ax.plot([r for r, _ in ok], [v[i] * 1e6 for _, i in ok], "o", color=c)
            ax.plot([r for r, _ in bad], [v[i] * 1e6 for _, i in bad], "o", color=c, mfc="white")
        ax.set_xscale("log", base=2)
        ax.set_xticks(g.ras, [f"{r:g}" for r in g.ras])
        ax.minorticks_off()
        ax.set_xlabel("roughness grade Ra [µm]")
        ax.set_ylabel(f"{'max' if name.endswith('max') else 'RMS'} mesh deflection [µm]")
        ax.set_title(title)
        ax.legend(loc="upper left")
    fig.suptitle("Fig 18: statistical indices of the vibration response (hollow: invalid)")
    rec = figs.save(fig, "paper_fig18_vibration_indices",
                    "Maximum and RMS of the mesh deflection against the roughness grade, one line per meshing count "
                    "(study outputs vibration_max, vibration_rms; hollow markers: invalid samples).")
    claims = []
    corners = (float(g.ras.min()), float(g.ns.min()), float(g.ras.max()), float(g.ns.max()))
    for name, word in (("vibration_max", "max"), ("vibration_rms", "RMS")):
        v = g[name]
        in_ra = all(claims_of.monotone([float(v[i]) for _, i in g.at_n(n)]) for n in g.ns)
        in_n = all(claims_of.monotone([float(v[i]) for _, i in g.at_ra(ra)]) for ra in g.ras)
        claims.append(claims_of.vibration_indices(word, in_ra, in_n, g.value(name, corners[0], corners[1]),
                                                  g.value(name, corners[2], corners[3]), corners))
    if g.has_ra(0.4) and g.has_ra(1.6) and g.has_ra(3.2):
        n_mid = g.nearest(g.ns, 1.0e8)
        ra04, ra16, ra32 = (g.value("vibration_max", r, n_mid) for r in (0.4, 1.6, 3.2))
        if ra04 is not None and ra16 is not None and ra32 is not None:
            claims.append(claims_of.vibration_contrast_at_ra16(n_mid, ra04, ra16, ra32))
    return PaperFigure("Fig 18", "Fig 18: max and RMS against Ra and N", rec, claims, "Study outputs of the archive.")


def fig19(g: Grid, figs: FigureSet, config: ModelConfig) -> list[PaperFigure]:
    """Fig 19: the amplitude spectra of the deflection for each grade, and a zoom on the sidebands."""
    from ....physics.geometry import mesh_geometry

    geo = mesh_geometry(config.pair)
    fm, f1, f2 = geo.mesh_frequency, geo.pinion_frequency, geo.gear_frequency
    n_used = g.nearest(g.ns, 0.5e8)
    rows = g.at_n(n_used)
    if not rows:
        return []
    freq = g.coord("frequency")
    spec = g["deflection_spectrum"]
    df = float(freq[1] - freq[0])
    ncols = min(len(rows), 2)
    nrows = -(-len(rows) // ncols)
    fmax = min(3.2 * fm, float(freq[-1]))
    keep = freq <= fmax
    fig, axes = new_figure(nrows, ncols, width=7.2, height=0.8 + 2.4 * nrows, sharey=True)
    floor = float(np.nanmax(spec[[i for _, i in rows]])) * 1e-5
    for k, (_ra, i) in enumerate(rows):
        ax = axes.flat[k]
        a = np.maximum(spec[i][keep], floor)
        ax.vlines(freq[keep], floor * 1e6, a * 1e6, color=COLORS[0], lw=0.6)
        for h in range(1, int(fmax // fm) + 1):
            ax.axvline(h * fm, color="grey", lw=0.6, ls=":")
        for p in PAPER_PEAKS_HZ:
            ax.plot([p], [1.0], marker="v", color=COLORS[3], ms=5, transform=ax.get_xaxis_transform(), clip_on=False)
        ax.set_yscale("log")
        ax.set_ylim(bottom=floor * 1e6)
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("amplitude of δ [µm]")
        ax.set_title(f"({'abcd'[k % 4]}) {g.label(i)}")
    for ax in list(axes.flat)[len(rows):]:
        ax.set_visible(False)
    fig.suptitle(f"Fig 19: amplitude spectra of δ − mean (Δf = {df:.3f} Hz; dotted: k f_m; ▼ the paper's peaks)")
    rec = figs.save(fig, "paper_fig19_spectra",
                    f"One-sided amplitude spectrum of the demeaned mesh deflection for each roughness grade at "
                    f"N = {n_text(n_used)} (study output deflection_spectrum, Δf = 1/T_h = {df:.3f} Hz); dotted "
                    f"lines: mesh frequency {fm:g} Hz and its harmonics; red triangles: the paper's peaks "
                    f"{', '.join(f'{p:g}' for p in PAPER_PEAKS_HZ)} Hz.")
    i0 = rows[0][1]
    a0 = spec[i0]
    claims = claims_of.spectrum(
        g.label(i0), fm, f1, f2, df, float(freq[int(np.argmax(a0))]),
        {h * fm: _amp_at(freq, a0, h * fm) for h in (1, 2, 3)},
        {lab: _amp_at(freq, a0, fm + off) for lab, off in (("−f1", -f1), ("+f1", f1), ("−f2", -f2), ("+f2", f2))},
        {p: _amp_at(freq, a0, p) for p in PAPER_PEAKS_HZ})
    out = [PaperFigure("Fig 19", "Fig 19: frequency spectra", rec, claims,
                       "Study output of the archive (deflection_spectrum). The spectrum is that of δ − mean, so the "
                       "DC line is left out.")]
    # zoom on the first mesh harmonic: the sidebands
    fig, axes = new_figure(1, 1, width=6.0, height=3.3)
    ax = axes[0, 0]
    band = (freq >= fm - 2.2 * f1) & (freq <= fm + 2.2 * f1)
    w = df * 0.8 / max(len(rows), 1)
    for k, (_ra, i) in enumerate(rows):
        ax.bar(freq[band] + (k - (len(rows) - 1) / 2) * w, spec[i][band] * 1e6, width=w, color=COLORS[k % len(COLORS)],
               label=g.label(i, n=False), log=True)
    for off, lab in ((-f1, "−f1"), (f1, "+f1"), (-f2, "−f2"), (f2, "+f2")):
        ax.annotate(lab, (fm + off, 1.0), xycoords=("data", "axes fraction"), ha="center", va="bottom", fontsize=7)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("amplitude of δ [µm]")
    ax.set_title(f"Fig 19 (zoom): sidebands around f_m = {fm:g} Hz, N = {n_text(n_used)}", pad=12)
    ax.legend(loc="upper left", fontsize=6.5)
    rec = figs.save(fig, "paper_fig19_sidebands",
                    f"Spectrum lines around the mesh frequency: sidebands at f_m ∓ f1 ({f1:.1f} Hz, pinion) and "
                    f"f_m ∓ f2 ({f2:.1f} Hz, gear) (study output deflection_spectrum).")
    out.append(PaperFigure("Fig 19b", "Fig 19 (zoom): sidebands", rec, [],
                           "Zoom of the spectra around the mesh frequency, where our sidebands are."))
    return out


def fig20(g: Grid, figs: FigureSet, config: ModelConfig) -> PaperFigure | None:
    """Fig 20: the VMD modes of the deflection of Ra 0.4 at N = 0.5e8 (or the nearest sample)."""
    if not g.has("imf"):
        return None
    ra = g.nearest(g.ras, 0.4)
    n = g.nearest(g.ns[g.ns > 0] if (g.ns > 0).any() else g.ns, 0.5e8)
    i = g.index(ra, n)
    if i is None:
        return None
    vt = g.coord("vmd_time")
    fs = 1.0 / float(vt[1] - vt[0])
    modes = g["imf"][i]
    cf = g["imf_centre_frequency"][i] if g.has("imf_centre_frequency") else np.full(modes.shape[0], np.nan)
    t = g.coord("time")
    d = g["deflection"][i]
    K = modes.shape[0]
    fig, axes = new_figure(K + 1, 2, width=7.2, height=1.0 + 1.35 * (K + 1),
                           gridspec_kw={"width_ratios": [3, 2]})
    fmax = 0.5 * fs
    series = [("δ (original)", t, d)] + [(f"IMF{k + 1}", vt, modes[k]) for k in range(K)]
    for r, (name, tt, y) in enumerate(series):
        c = "black" if r == 0 else COLORS[(r - 1) % len(COLORS)]
        ax = axes[r, 0]
        ax.plot(tt, y * 1e6, color=c, lw=0.5, rasterized=True)
        ax.set_ylabel(f"{name} [µm]", fontsize=7.5)
        ax.set_xlabel("time t [s]")
        ax = axes[r, 1]
        f, a = record_spectrum(y, 1.0 / float(tt[1] - tt[0]))
        a = a[0]
        m = f <= fmax
        ax.plot(f[m], a[m] * 1e6, color=c, lw=0.7)
        ax.set_xlim(0.0, fmax)
        if r > 0 and np.isfinite(cf[r - 1]):
            ax.axvline(cf[r - 1], color="grey", lw=0.7, ls=":")
            ax.text(0.98, 0.85, f"ω_k = {cf[r - 1]:.0f} Hz", transform=ax.transAxes, ha="right", fontsize=7)
        ax.set_ylabel("amplitude [µm]", fontsize=7.5)
        ax.set_xlabel("frequency [Hz]")
        if r < K:
            for a_ in axes[r]:
                a_.xaxis.label.set_visible(False)
                a_.tick_params(labelbottom=False)
    axes[0, 0].set_title("time domain")
    axes[0, 1].set_title("spectrum (demeaned)")
    fig.suptitle(f"Fig 20: VMD of the vibration response ({g.label(i)})")
    rec = figs.save(fig, "paper_fig20_vmd",
                    f"Variational mode decomposition (K = {K}, α = {config.settings.vmd_alpha:g}) of the mesh "
                    f"deflection of {g.label(i)} (study output imf, at f_s = {fs:g} Hz); spectra of the demeaned "
                    f"modes computed at report time; dotted: the centre frequency of each mode.")
    d_mean, imf1_mean = float(d.mean()), float(modes[0].mean())
    std_ratio = float(np.std(modes[0]) / np.std(d)) if np.std(d) > 0 else float("nan")
    if g.has("vmd_reconstruction_error"):
        recon, origin = float(g["vmd_reconstruction_error"][i]), "study output vmd_reconstruction_error"
    else:  # archives of studies that did not store it
        recon, origin = _reconstruction_error(d, modes), "from the stored record resampled to f_s"
    max_imf1 = float(g["imf1_max"][i]) if g.has("imf1_max") else float(np.max(np.abs(modes[0])))
    max_d = float(g["vibration_max"][i]) if g.has("vibration_max") else float(np.max(np.abs(d)))
    claims = claims_of.vmd_modes(g.label(i), list(cf), recon, origin, imf1_mean, d_mean, max_imf1, max_d,
                                 std_ratio, not (math.isclose(ra, 0.4) and math.isclose(n, 0.5e8)),
                                 demeaned=_demeaned_imf1(d, modes.shape[1], config))
    return PaperFigure("Fig 20", "Fig 20: VMD modes", rec, claims, "Study outputs of the archive (imf, "
                                                                    "imf_centre_frequency, deflection).")


def _demeaned_imf1(d: NDArray[np.float64], n_vmd: int, config: ModelConfig) -> tuple[float, float, float]:
    """Of IMF1 of δ − mean (the imf1_ac reading), computed at report time from the stored record resampled to
    the VMD rate: its correlation with δ − mean, max|IMF1| / max|δ − mean| and its centre frequency [Hz]."""
    from ....physics.features import imf_decomposition
    from ....physics.geometry import mesh_geometry

    sig = resample_periodic(d, n_vmd)
    res = imf_decomposition(sig, config.settings, mesh_geometry(config.pair).mesh_frequency, demeaned=True)
    ac, imf1 = sig[0] - sig[0].mean(), res.modes[0, 0]
    return (float(np.corrcoef(imf1, ac)[0, 1]), float(np.max(np.abs(imf1)) / np.max(np.abs(ac))),
            float(res.centre_frequency[0, 0] * config.settings.vmd_sample_rate))


def _reconstruction_error(d: NDArray[np.float64], modes: NDArray[np.float64]) -> float:
    """||sum of modes - signal|| / ||signal||, with δ low-passed and resampled to the VMD rate by FFT."""
    sig = resample_periodic(d, modes.shape[1])[0]
    return float(np.linalg.norm(modes.sum(axis=0) - sig) / np.linalg.norm(sig))


def _spreads(g: Grid, v: NDArray[np.float64]) -> tuple[dict[float, list[float]], dict[float, list[float]]]:
    across_ra = {float(n): [float(v[i]) for _, i in g.at_n(n)] for n in g.ns}
    across_n = {float(ra): [float(v[i]) for _, i in g.at_ra(ra)] for ra in g.ras}
    return across_ra, across_n


def _imf1_variants(g: Grid, config: ModelConfig, archive_max: NDArray[np.float64]) -> list[claims_of.IMF1Spreads]:
    """Fig 21's claim under both IMF1 readings and both contact laws: the archive's values, and the others
    evaluated at report time on the archive's (Ra, N) grid (16 samples, under a second)."""
    from ....physics.chain import evaluate_chain

    main = claims_of.MAIN_STUDY_CONTACT_LOSS
    ras = np.array([r for r in g.ras for _ in g.ns])
    ns = np.array([n for _ in g.ras for n in g.ns])
    out: list[claims_of.IMF1Spreads] = []
    for contact_loss in dict.fromkeys((config.settings.contact_loss, main)):
        cfg = config.replace(contact_loss=contact_loss)
        r = evaluate_chain({"Ra": ras, "meshing_count": ns}, cfg, outputs=["imf1_max", "imf1_ac_max"])
        for reading in ("imf1_max", "imf1_ac_max"):
            values = np.full(archive_max.shape, np.nan)
            for ra, n, x in zip(ras, ns, r[reading], strict=True):
                i = g.index(float(ra), float(n))
                if i is not None:
                    values[i] = x
            if contact_loss == config.settings.contact_loss and reading == "imf1_max":
                values = archive_max  # what the archive stores (and the figure shows)
            name = "contact loss" if contact_loss else "linear mesh"
            label = f"{reading} ({'as is' if reading == 'imf1_max' else 'demeaned'}), {name}"
            if contact_loss == config.settings.contact_loss and reading == "imf1_max":
                label += " (stored in this archive)"
            else:
                label += " (evaluated at report time)"
            out.append(claims_of.IMF1Spreads(label, contact_loss == main, *_spreads(g, values)))
    return out


def fig21(g: Grid, figs: FigureSet, config: ModelConfig) -> PaperFigure | None:
    """Fig 21: the maximum of IMF1 against the grade and against the meshing count."""
    if not g.has("imf1_max"):
        return None
    v = g["imf1_max"]
    fig, axes = new_figure(1, 2, width=7.2, height=3.4, sharey=True)
    reds = ("#D55E00", "#E69F00", "#CC79A7", "#882255")
    blues = ("#0072B2", "#56B4E9", "#009E73", "#332288")
    for k, n in enumerate(g.ns):
        pts = g.at_n(n)
        ax = axes[0, 0]
        ax.plot([r for r, _ in pts], [v[i] * 1e6 for _, i in pts], "-", color=reds[k % 4], label=f"N = {n_text(n)}")
        for r, i in pts:
            ax.plot([r], [v[i] * 1e6], "o", color=reds[k % 4], mfc=reds[k % 4] if g.ok(i) else "white")
    for k, ra in enumerate(g.ras):
        pts = g.at_ra(ra)
        ax = axes[0, 1]
        ax.plot([n / 1e8 for n, _ in pts], [v[i] * 1e6 for _, i in pts], "-", color=blues[k % 4], label=f"Ra {ra:g}")
        for n, i in pts:
            ax.plot([n / 1e8], [v[i] * 1e6], "o", color=blues[k % 4], mfc=blues[k % 4] if g.ok(i) else "white")
    axes[0, 0].set_xscale("log", base=2)
    axes[0, 0].set_xticks(g.ras, [f"{r:g}" for r in g.ras])
    axes[0, 0].minorticks_off()
    axes[0, 0].set_xlabel("roughness grade Ra [µm]")
    axes[0, 0].set_title("(a) against roughness (red), one line per N")
    axes[0, 1].set_xlabel("meshing count N [10⁸]")
    axes[0, 1].set_title("(b) against wear (blue), one line per Ra")
    for ax in axes[0]:
        ax.set_ylabel("max |IMF1| [µm]")
        ax.legend(loc="upper left", fontsize=6.5)
    axes[0, 1].yaxis.label.set_visible(False)
    fig.suptitle("Fig 21: maximum of IMF1 (hollow: invalid)")
    rec = figs.save(fig, "paper_fig21_imf1_max",
                    "Maximum of IMF1 (the lowest VMD mode of δ) against the roughness grade at each meshing count "
                    "(red) and against the meshing count at each grade (blue) (study output imf1_max; hollow "
                    "markers: invalid samples).")
    claim = claims_of.imf1_roughness_against_wear(_imf1_variants(g, config, v))
    claims = [claim] if claim is not None else []
    return PaperFigure("Fig 21", "Fig 21: IMF1 maximum against Ra and N", rec, claims, "Study output of the archive.")
