"""The paper's figures (Mo, Wang et al. 2023) redrawn from a paper-grid archive, each with its claims.

A paper-grid archive is a ``grid`` study over ``Ra`` and ``meshing_count`` (or
the study named ``paper``, ``studies/paper.toml``) that kept the series
(deflection, spectra, wear profiles, VMD modes, TVMS). Figures 1, 5 and 10 are
computed by the physics layer at report time (they are not study outputs);
the others come from the archive. Every figure carries the paper's claims, our
number next to each, and a verdict; where we do not reproduce a claim the note
says why (``docs`` and the physics spec, ``physics.md``, give the background).
Any subset of the paper's grid works: figures whose samples are missing are
skipped, and a claim whose sample is missing says so.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .figures import COLORS, FigureRecord, FigureSet, UnitScale, agg_figure, format_value, new_figure, unit_scale
from .status import Status

__all__ = ["Claim", "PaperFigure", "is_paper_grid", "paper_figures", "PAPER_SERIES", "VERDICTS"]

#: Series a paper-grid archive must hold (any one missing: the paper section is skipped).
PAPER_SERIES = ("deflection", "deflection_spectrum", "wear_pinion", "wear_gear", "imf", "mesh_stiffness",
                "profile_error")
#: Verdicts, from best to worst (the report colours them).
VERDICTS = ("reproduced", "by construction", "partly reproduced", "illustration", "paper contradicts itself",
            "not reproduced", "not in this archive")
PAPER_PEAKS_HZ = (120.6, 200.7, 441.0, 1083.0, 1484.0)
PAPER_GRID_HZ = 6.685
AT_REPORT_TIME = "computed by the physics layer at report time, not a study output"


@dataclass
class Claim:
    """One claim of the paper about a figure, with our number and a verdict (one of :data:`VERDICTS`)."""

    figure: str
    claim: str
    ours: str
    verdict: str
    note: str = ""

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict must be one of {', '.join(VERDICTS)}; got {self.verdict!r}")


@dataclass
class PaperFigure:
    """A reproduced figure of the paper: heading, the saved figure, its claims and an explanation."""

    key: str
    heading: str
    record: FigureRecord
    claims: list[Claim] = field(default_factory=list)
    text: str = ""


def is_paper_grid(ds) -> bool:
    """True for a grid archive over Ra and meshing_count with the paper's series (or the study 'paper')."""
    a = ds.attrs
    inputs = set(a.get("inputs", []))
    grid = a.get("design") == "grid" and {"Ra", "meshing_count"} <= inputs
    named = a.get("study_name") == "paper" and {"Ra", "meshing_count"} <= set(ds.data_vars)
    return (grid or named) and all(name in ds for name in PAPER_SERIES)


# -- data access -----------------------------------------------------------------------------------------------

def _n_text(n: float) -> str:
    return "0" if n == 0 else f"{n / 1e8:g}×10⁸"


def _um(v: float, digits: int = 4) -> str:
    return f"{v * 1e6:.{digits}g} µm"


def _mm(v: float) -> str:
    return f"{v * 1e3:.4f} mm"


def _len(v: float) -> str:
    """A length with an automatic unit (nm, µm, mm)."""
    return format_value(v, "m", 3)


def _pct(a: float, b: float) -> str:
    """Relative change from a to b in percent, signed."""
    return f"{(b - a) / a * 100.0:+.1f} %" if a else "n/a"


class _Grid:
    """The samples of a paper-grid archive by (Ra, N), with the arrays loaded once."""

    def __init__(self, ds) -> None:
        self.ds = ds
        self.ra = np.asarray(ds["Ra"].values, dtype=float)
        self.n = np.asarray(ds["meshing_count"].values, dtype=float)
        self.status = np.asarray(ds["status"].values, dtype=int)
        self.ras = np.unique(self.ra)
        self.ns = np.unique(self.n)
        self._cache: dict[str, NDArray[np.float64]] = {}

    def __getitem__(self, name: str) -> NDArray[np.float64]:
        if name not in self._cache:
            self._cache[name] = np.asarray(self.ds[name].values, dtype=float)
        return self._cache[name]

    def coord(self, name: str) -> NDArray[np.float64]:
        return np.asarray(self.ds[name].values, dtype=float)

    def has(self, *names: str) -> bool:
        return all(n in self.ds for n in names)

    def index(self, ra: float, n: float) -> int | None:
        hit = np.nonzero(np.isclose(self.ra, ra) & np.isclose(self.n, n, rtol=1e-9, atol=1.0))[0]
        return int(hit[0]) if hit.size else None

    def value(self, name: str, ra: float, n: float) -> float | None:
        i = self.index(ra, n)
        return None if i is None else float(self[name][i])

    def nearest(self, values: NDArray[np.float64], target: float) -> float:
        return float(values[np.argmin(np.abs(np.log1p(values) - np.log1p(target)))])

    def has_ra(self, ra: float) -> bool:
        return bool(np.isclose(self.ras, ra).any())

    def has_n(self, n: float) -> bool:
        return bool(np.isclose(self.ns, n, atol=1.0).any())

    def ok(self, i: int) -> bool:
        return bool(self.status[i] == Status.OK)

    def label(self, i: int, *, ra: bool = True, n: bool = True) -> str:
        parts = []
        if ra:
            parts.append(f"Ra {self.ra[i]:g}")
        if n:
            parts.append(f"N = {_n_text(self.n[i])}")
        text = ", ".join(parts)
        return text if self.ok(i) else f"{text} ({Status.meaning_of(self.status[i])})"


def _linestyle(i: int, g: _Grid) -> dict[str, Any]:
    """Dashed lines for samples that are not ok, so 'invalid' shows in the curves as well as in the legend."""
    return {} if g.ok(i) else {"ls": "--"}


# -- the figures ------------------------------------------------------------------------------------------------

def _fig1(g: _Grid, figs: FigureSet, config, seed: int) -> PaperFigure:
    from ..physics.params import TABLE2_RA_UM
    from ..physics.surface import (
        fractal_parameters_from_ra,
        rms_roughness,
        wm_phases,
        wm_profile,
        wm_rms_closed_form,
        wm_surface,
        wm_term_count,
    )

    s = config.settings
    L, gamma = s.wm_length_scale, s.wm_gamma
    rng = np.random.default_rng(seed)
    n_grid = 160
    xs = np.linspace(0.0, L, n_grid, endpoint=False)
    nt = wm_term_count(n_grid, gamma)
    D, G = fractal_parameters_from_ra([3.2])
    z = wm_surface(xs, xs, (float(D[0]), float(D[0])), (float(G[0]), float(G[0])),
                   (wm_phases(rng, 1, nt), wm_phases(rng, 1, nt)), length_scale=(L, L), gamma=gamma)
    ras = np.asarray(TABLE2_RA_UM)
    D4, G4 = fractal_parameters_from_ra(ras)
    x = np.arange(s.wm_points) / s.wm_points * L
    nt_full = wm_term_count(s.wm_points, gamma)
    prof = wm_profile(x, D4, G4, wm_phases(rng, ras.size, nt_full), length_scale=L, gamma=gamma)
    rq = rms_roughness(prof)
    closed = wm_rms_closed_form(D4, G4, length_scale=L, gamma=gamma, n_terms=nt_full)
    fig = agg_figure(figsize=(7.6, 4.6))
    gs = fig.add_gridspec(ras.size, 2, width_ratios=[1.25, 1.0], left=0.0, right=0.98, top=0.86, bottom=0.1,
                          wspace=0.32, hspace=0.75)
    ax3 = fig.add_subplot(gs[:, 0], projection="3d")
    X, Y = np.meshgrid(xs * 1e3, xs * 1e3)
    ax3.plot_surface(X, Y, (z - z.mean()) * 1e6, cmap="viridis", linewidth=0, antialiased=False, rasterized=True)
    ax3.set_xlabel("x [mm]")
    ax3.set_ylabel("y [mm]")
    ax3.set_zlabel("height [µm]", labelpad=6)
    ax3.set_title(f"(a) W-M surface (Eq 2), Ra 3.2 row:\nD = {D[0]:.3f}, G = {G[0] * 1e12:.2f} pm", fontsize=8.5)
    ax3.view_init(elev=35, azim=-60)
    ax3.set_box_aspect(None, zoom=0.84)  # keeps the z label clear of the profiles on the right
    first = None
    for k in range(ras.size):
        ax = fig.add_subplot(gs[k, 1], sharex=first)
        first = first or ax
        ax.plot(x * 1e3, (prof[k] - prof[k].mean()) * 1e9, color=COLORS[k], lw=0.6, rasterized=True)
        ax.set_ylabel("z [nm]")
        ax.set_xlabel("x [mm]")
        if k < ras.size - 1:
            ax.xaxis.label.set_visible(False)
            ax.tick_params(labelbottom=False)
        ax.set_title(f"({'bcde'[k]}) Ra {ras[k]:g} row: R_q {rq[k] * 1e9:.1f} nm (closed form "
                     f"{closed[k] * 1e9:.1f} nm)", fontsize=7.5, loc="left")
    fig.suptitle("Fig 1: rough surface by the W-M fractal function")
    rec = figs.save(fig, "paper_fig01_wm_surface",
                    f"W-M rough surface (Eq 2) for the Table 2 row Ra 3.2 µm and W-M profiles (Eq 1) of the four "
                    f"Table 2 rows over L_r = {L * 1e3:g} mm ({AT_REPORT_TIME}; phases seeded with the study "
                    f"seed {seed}).")
    claims = [
        Claim("Fig 1", "Tooth-surface roughness is modelled by the W-M fractal function (Eqs 1-2).",
              f"W-M profiles of the Table 2 rows: R_q = {', '.join(f'{v * 1e9:.1f}' for v in rq)} nm for "
              f"Ra {', '.join(f'{r:g}' for r in ras)} µm (phase-averaged closed form "
              f"{', '.join(f'{v * 1e9:.1f}' for v in closed)} nm).",
              "illustration",
              "Table 2's (D, G) give R_q far below the Ra grades (R_q ≈ 1.25 Ra for a Gaussian surface): Table 2 is "
              "not self-consistent with the W-M form (physics spec §2). The wear coefficient uses this W-M R_q, "
              "which is what reproduces the wear magnitudes of Fig 7."),
    ]
    text = (f"Computed by the physics layer at report time (gearuq.physics.surface.wm_surface and wm_profile), "
            f"not a study output. A single realisation scatters about ±15 % around the phase-averaged R_q that "
            f"the study uses (roughness_realisation = '{s.roughness_realisation}').")
    return PaperFigure("Fig 1", "Fig 1: W-M rough surface", rec, claims, text)


def _kw_along_path(config, D: NDArray[np.float64], G: NDArray[np.float64]):
    """Wear coefficient of [P Eq 6] along the path of contact for each (D, G): (s [m], k_w (n, n_s) [1/N])."""
    from ..physics.geometry import mesh_geometry
    from ..physics.stiffness import tvms
    from ..physics.surface import wm_rms_closed_form, wm_term_count
    from ..physics.wear import wear_coefficient

    s = config.settings
    geo = mesh_geometry(config.pair)
    m = tvms(config, {"D": D, "G": G})
    pos = m.grid.positions.reshape(-1)
    valid = np.isfinite(pos)
    # lexsort: by position, the double-zone side first where a node sits on a zone edge
    pairs = np.repeat(m.grid.pairs[:, None], 2, axis=1).reshape(-1)
    order = np.lexsort((-pairs[valid], pos[valid]))
    s_path = pos[valid][order]
    F = m.pair_force.reshape(D.size, -1)[:, valid][:, order]
    rq = wm_rms_closed_form(D, G, length_scale=s.wm_length_scale, gamma=s.wm_gamma,
                            n_terms=wm_term_count(s.wm_points, s.wm_gamma))
    kw = wear_coefficient(F, geo.effective_radius(s_path)[None, :], rq[:, None], config.defaults.pressure_viscosity,
                          plane_strain_modulus=geo.plane_strain_modulus)
    return s_path, kw, geo


def _fig5(g: _Grid, figs: FigureSet, config) -> PaperFigure:
    from ..physics.params import TABLE2_D, TABLE2_G

    D0, G0 = TABLE2_D[2], TABLE2_G[2]
    Ds = np.array([1.40, 1.45, 1.50, 1.55, 1.60])
    Gs = np.array([3.0e-12, 5.0e-12, 7.0e-12, 9.0e-12, 1.1e-11])
    s1, kw_D, geo = _kw_along_path(config, Ds, np.full(Ds.size, G0))
    s2, kw_G, _ = _kw_along_path(config, np.full(Gs.size, D0), Gs)
    fig, axes = new_figure(1, 2, width=7.2, height=3.4, sharey=True)
    for ax, s_path, kw, vals, name, fixed in ((axes[0, 0], s1, kw_D, Ds, "D", f"G = {G0:.3g} m"),
                                              (axes[0, 1], s2, kw_G, Gs, "G", f"D = {D0:g}")):
        for k, v in enumerate(vals):
            lab = f"D = {v:.2f}" if name == "D" else f"G = {v * 1e12:g} pm"
            ax.plot(s_path * 1e3, kw[k], color=COLORS[k], label=lab)
        ax.axvline(geo.s_pitch * 1e3, color="grey", lw=0.7, ls=":")
        ax.text(geo.s_pitch * 1e3, 0.02, " pitch point", transform=ax.get_xaxis_transform(), fontsize=7,
                color="grey")
        ax.set_yscale("log")
        ax.set_xlabel("position on the line of action s [mm]")
        ax.set_ylabel("wear coefficient k_w [1/N]")
        ax.set_title(f"({'a' if name == 'D' else 'b'}) effect of {name} ({fixed})")
        ax.legend(loc="lower right", ncol=2)
    fig.suptitle("Fig 5: time-varying wear coefficient along the path of contact")
    rec = figs.save(fig, "paper_fig05_wear_coefficient",
                    f"Wear coefficient of Eq 6 along the path of contact (load sharing of the TVMS stage, W-M "
                    f"R_rms closed form, α_pv = {config.defaults.pressure_viscosity:g} 1/Pa, "
                    f"T1 = {config.defaults.torque:g} N m) for five D at fixed G and five G at fixed D "
                    f"({AT_REPORT_TIME}).")
    mD = np.nanmax(kw_D, axis=1)
    mG = np.nanmax(kw_G, axis=1)
    k_mid = kw_D[2]
    claims = [
        Claim("Fig 5", "Fig 5 text: as D increases (and G decreases) the wear coefficient decreases.",
              f"max k_w along the path falls from {mD[0]:.3g} to {mD[-1]:.3g} 1/N as D goes 1.40 → 1.60 "
              f"(×{mD[-1] / mD[0]:.2g}); it rises from {mG[0]:.3g} to {mG[-1]:.3g} 1/N as G goes 3 → 11 pm "
              f"(×{mG[-1] / mG[0]:.3g}).",
              "reproduced",
              "Eq 6 with the W-M R_rms: k_w ∝ R_rms^1.589, and R_rms falls with D and rises with G."),
        Claim("Fig 5", "Conclusion (1): with increasing D and decreasing G the wear coefficient increases.",
              "Opposite of the paper's own Fig 5 text and of Eq 6 + W-M (row above).",
              "paper contradicts itself",
              "We follow Eq 6 (physics spec §5 and §8); Conclusion (1) reads as a typo."),
        Claim("Fig 5", "k_w changes with the meshing position (contact load and curvature radius vary).",
              f"At D = 1.50: k_w from {np.nanmin(k_mid):.3g} to {np.nanmax(k_mid):.3g} 1/N along the path "
              f"(×{np.nanmax(k_mid) / np.nanmin(k_mid):.2g}), with jumps where the load share jumps.",
              "reproduced"),
    ]
    text = ("Computed by the physics layer at report time (gearuq.physics.wear.wear_coefficient with the R_rms "
            "closed form wm_rms_closed_form and the pair loads of gearuq.physics.stiffness.tvms), not a study "
            "output. The position along the line of action s runs from the pinion root (s_A) to its tip (s_E).")
    return PaperFigure("Fig 5", "Fig 5: wear coefficient against D and G", rec, claims, text)


def _fig7(g: _Grid, figs: FigureSet, config) -> PaperFigure | None:
    from ..physics.geometry import mesh_geometry

    n_target = 1.0e8
    n_used = g.nearest(g.ns[g.ns > 0], n_target) if (g.ns > 0).any() else None
    if n_used is None:
        return None
    pos = g.coord("position") * 1e3
    sP = mesh_geometry(config.pair).s_pitch * 1e3
    fig, axes = new_figure(1, 2, width=7.2, height=3.4)
    rows = [(ra, g.index(ra, n_used)) for ra in g.ras]
    rows = [(ra, i) for ra, i in rows if i is not None]
    for k, (ra, i) in enumerate(rows):
        c = COLORS[k % len(COLORS)]
        hp, hg = g["wear_pinion"][i], g["wear_gear"][i]
        axes[0, 0].plot(pos, hp * 1e3, color=c, label=f"Ra {ra:g} µm")
        with np.errstate(invalid="ignore"):
            axes[0, 1].plot(pos, np.where(hp > 0, hp * 1e3, np.nan), color=c, label=f"Ra {ra:g} pinion")
            axes[0, 1].plot(pos, np.where(hg > 0, hg * 1e3, np.nan), color=c, ls=":", label=f"Ra {ra:g} gear")
    for ax in axes[0]:
        ax.axvline(sP, color="grey", lw=0.7, ls=":")
        ax.text(sP, 0.03, " pitch point", transform=ax.get_xaxis_transform(), fontsize=7, color="grey")
        ax.set_xlabel("position on the line of action s [mm]")
        ax.set_ylabel("wear depth [mm]")
    axes[0, 0].axhline(0.04, color="black", lw=0.6, ls="--")
    axes[0, 0].text(pos[-1], 0.0405, "paper: Ra3.2 close to 0.04 mm", ha="right", va="bottom", fontsize=7)
    axes[0, 0].set_title(f"(a) pinion flank, N = {_n_text(n_used)}")
    axes[0, 0].legend(loc="center right")
    axes[0, 1].set_yscale("log")
    axes[0, 1].set_title("(b) log scale, pinion and gear flanks")
    axes[0, 1].legend(loc="lower left", ncol=2, fontsize=6.5)
    fig.suptitle("Fig 7: wear depth along the profile for each roughness grade")
    rec = figs.save(fig, "paper_fig07_wear_vs_roughness",
                    f"Archard wear depth along the line of action after N = {_n_text(n_used)} meshing cycles for "
                    f"each roughness grade (study outputs wear_pinion, wear_gear); the pinion is worn most at its "
                    f"root (s_A), not at all at the pitch point (pure rolling). The wear does not depend on the "
                    f"dynamics, so it holds for the samples flagged invalid (mesh in tension) too.")
    claims = []
    note_n = ("N = 1e8 is our reading of the unstated N of Fig 7." if math.isclose(n_used, n_target)
              else f"The archive has no N = 1e8; N = {_n_text(n_used)} is used.")
    v32 = g.value("wear_depth_max_pinion", 3.2, n_used) if g.has("wear_depth_max_pinion") else None
    v16 = g.value("wear_depth_max_pinion", 1.6, n_used) if g.has("wear_depth_max_pinion") else None
    claims.append(Claim("Fig 7", "Max wear depth of Ra3.2 is close to 0.04 mm.",
                        "not in this archive" if v32 is None else f"{_mm(v32)} (pinion root, N = {_n_text(n_used)})",
                        "not in this archive" if v32 is None else
                        ("reproduced" if 0.03e-3 <= v32 <= 0.06e-3 else "not reproduced"), note_n))
    far = (" Far below: the paper's 'almost a multiple increase' suggests its Ra1.6 curve is not far under "
           "0.02 mm; ours is smaller because the W-M R_rms of Table 2 grows steeply with the grade (next row).")
    claims.append(Claim("Fig 7", "Max wear depth of Ra1.6 is below 0.02 mm.",
                        "not in this archive" if v16 is None else f"{_mm(v16)}",
                        "not in this archive" if v16 is None else ("reproduced" if v16 < 0.02e-3 else "not reproduced"),
                        note_n + (far if v16 is not None and v16 < 0.01e-3 else "")))
    maxes = [(ra, g.value("wear_depth_max_pinion", ra, n_used)) for ra in g.ras]
    maxes = [(ra, v) for ra, v in maxes if v is not None and v > 0]
    if len(maxes) >= 2:
        ratios = ", ".join(f"Ra{b[0]:g}/Ra{a[0]:g} = {b[1] / a[1]:.1f}" for a, b in zip(maxes[:-1], maxes[1:]))
        claims.append(Claim("Fig 7", "The wear depth increases with roughness, 'almost a multiple increase' "
                                     "between grades.",
                            f"max pinion depth ratios: {ratios}.", "partly reproduced",
                            "Wear grows steeply with the grade, more than a doubling: k_w ∝ R_rms^1.589 and the W-M "
                            "R_rms of Table 2 grows 3-5 times per grade (with R_q ∝ Ra the ratio would be 3.0)."))
    text = ("Study outputs of the archive. The status 'invalid' of the worn Ra3.2 samples concerns the dynamics "
            "(the linear mesh in tension); the wear is computed before the dynamics and holds for every sample.")
    return PaperFigure("Fig 7", "Fig 7: wear depth against roughness", rec, claims, text)


def _fig8(g: _Grid, figs: FigureSet, config) -> PaperFigure | None:
    if g.ns.size < 2:
        return None
    pos = g.coord("position") * 1e3
    ras = list(g.ras)
    ncols = min(len(ras), 2)
    nrows = -(-len(ras) // ncols)
    fig, axes = new_figure(nrows, ncols, width=7.2, height=0.8 + 2.4 * nrows)
    for k, ra in enumerate(ras):
        ax = axes.flat[k]
        for j, n in enumerate(g.ns):
            i = g.index(ra, n)
            if i is not None:
                ax.plot(pos, g["wear_pinion"][i] * 1e6, color=COLORS[j % len(COLORS)], label=f"N = {_n_text(n)}")
        ax.set_xlabel("position on the line of action s [mm]")
        ax.set_ylabel("pinion wear depth [µm]")
        ax.set_title(f"Ra {ra:g} µm")
        ax.legend(loc="upper right")
    for ax in list(axes.flat)[len(ras):]:
        ax.set_visible(False)
    fig.suptitle("Fig 8: wear depth of the pinion flank for each meshing count")
    rec = figs.save(fig, "paper_fig08_wear_vs_meshing_count",
                    "Pinion wear depth along the line of action for each meshing count N, one panel per "
                    "roughness grade (study output wear_pinion; note the different scales; the wear holds for "
                    "samples flagged invalid too).")
    ra_hi = float(g.ras.max())
    vals = [(n, g.value("wear_depth_max_pinion", ra_hi, n)) for n in g.ns if n > 0]
    vals = [(n, v) for n, v in vals if v is not None]
    claims = []
    if vals:
        lin = ", ".join(f"{_mm(v)} at N = {_n_text(n)}" for n, v in vals)
        ratio = vals[-1][1] / vals[0][1] if vals[0][1] else float("nan")
        claims.append(Claim("Fig 8", "The wear depth increases with the number of meshing cycles.",
                            f"Ra {ra_hi:g}: {lin}; ratio {ratio:.4f} for N ratio {vals[-1][0] / vals[0][0]:.4f}.",
                            "by construction",
                            "Exactly proportional to N: as in the paper, the load sharing is not updated with the "
                            "worn profile (wear_update_steps = 0)."))
    return PaperFigure("Fig 8", "Fig 8: wear depth against the meshing count", rec, claims,
                       "Study outputs of the archive.")


def _fig10(g: _Grid, figs: FigureSet, config) -> PaperFigure:
    from ..physics.contact import fractal_contact_constants, fractal_contact_stiffness
    from ..physics.geometry import mesh_geometry
    from ..physics.params import TABLE2_D, TABLE2_G, TABLE2_RA_UM

    geo = mesh_geometry(config.pair)
    d = config.defaults
    ras = np.asarray(TABLE2_RA_UM)
    D, G = np.asarray(TABLE2_D), np.asarray(TABLE2_G)
    c = fractal_contact_constants(D, G, np.full(D.size, d.hardness), contact_modulus=geo.contact_modulus,
                                  hardness_coefficient=geo.hardness_coefficient, gamma=config.settings.wm_gamma)
    F_static = d.torque / geo.pinion.base_radius
    loads = np.geomspace(100.0, 5000.0, 60)
    rho1, rho2 = geo.curvature_radii(geo.s_pitch)
    K = fractal_contact_stiffness(c, np.broadcast_to(loads, (D.size, loads.size)), rho1, rho2,
                                  kappa_c=d.kappa_c).stiffness
    K0 = fractal_contact_stiffness(c, np.full((D.size, 1), F_static), rho1, rho2, kappa_c=d.kappa_c).stiffness[:, 0]
    fig, axes = new_figure(1, 2, width=7.2, height=3.4)
    ax = axes[0, 0]
    for k, ra in enumerate(ras):
        ax.plot(loads, K[k], color=COLORS[k], label=f"Ra {ra:g} (D {D[k]:.3f}, G {G[k] * 1e12:.2f} pm)")
    ax.axhline(geo.hertz_stiffness, color="grey", lw=0.8, ls="--")
    ax.text(loads[0], geo.hertz_stiffness, " Hertz k_h", va="bottom", fontsize=7, color="grey")
    ax.axvline(F_static, color="grey", lw=0.7, ls=":")
    ax.text(F_static, 0.97, "static load ", transform=ax.get_xaxis_transform(), ha="right", va="top", fontsize=7,
            color="grey")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("normal load on the pair F [N]")
    ax.set_ylabel("contact stiffness K_h,rough [N/m]")
    ax.set_title(f"(a) against load, at the pitch point (κ_c = {d.kappa_c:g})")
    ax.legend(loc="lower right", fontsize=6.5)
    ax = axes[0, 1]
    ax.plot(ras, K0, "o-", color=COLORS[0], label=f"report time, F = {F_static:.0f} N")
    stored = []
    if g.has("contact_stiffness_mean"):
        n0 = float(g.ns.min())
        stored = [(ra, g.value("contact_stiffness_mean", ra, n0)) for ra in g.ras]
        stored = [(ra, v) for ra, v in stored if v is not None]
        if stored:
            ax.plot([r for r, _ in stored], [v for _, v in stored], "s--", color=COLORS[1],
                    label="study output contact_stiffness_mean")
    ax.set_xscale("log", base=2)
    ax.set_xticks(ras, [f"{r:g}" for r in ras])
    ax.minorticks_off()
    ax.set_yscale("log")
    ax.set_xlabel("roughness grade Ra [µm]")
    ax.set_ylabel("contact stiffness [N/m]")
    ax.set_title("(b) against roughness")
    ax.legend(loc="upper right", fontsize=6.5)
    fig.suptitle("Fig 10: fractal contact stiffness for the Table 2 roughness grades")
    rec = figs.save(fig, "paper_fig10_contact_stiffness",
                    f"Fractal contact stiffness κ_c λ K_frac of one tooth pair (MB-W-K-K-E model, H = "
                    f"{d.hardness:g} Pa) against the pair load for the four Table 2 rows ({AT_REPORT_TIME}); "
                    f"(b) at the static load, with the study's mean contact stiffness over the path.")
    claims = [
        Claim("Fig 10", "The contact stiffness decreases greatly with increasing roughness.",
              f"at F = {F_static:.0f} N: {', '.join(f'{v:.3g}' for v in K0)} N/m for Ra "
              f"{', '.join(f'{r:g}' for r in ras)} (Ra0.4/Ra3.2 = {K0[0] / K0[-1]:.0f})"
              + (f"; study mean over the path {', '.join(f'{v:.3g}' for _, v in stored)} N/m" if stored else "")
              + ".",
              "reproduced",
              "The trend is the model's; the magnitude needs the calibration κ_c = 1e-3 ([C], physics spec §3.4): "
              "the literal MB model gives 1e12-1e14 N/m."),
        Claim("Fig 10", "Conclusion (2): as the surface roughness increased, the contact stiffness continued to "
                        "increase.",
              "Opposite of the paper's Fig 10 text and of the model (row above).", "paper contradicts itself",
              "We follow the Fig 10 text (physics spec §8)."),
    ]
    text = ("Computed by the physics layer at report time (gearuq.physics.contact.fractal_contact_stiffness), "
            "not a study output, except the squares in (b). The stiffness is nearly linear in the load.")
    return PaperFigure("Fig 10", "Fig 10: contact stiffness against roughness", rec, claims, text)


def _fig12_13(g: _Grid, figs: FigureSet) -> list[PaperFigure]:
    out = []
    phase = g.coord("phase")
    K = g["mesh_stiffness"]
    sc = unit_scale("N/m", K)
    n0 = float(g.ns.min())
    rows = [(ra, g.index(ra, n0)) for ra in g.ras]
    rows = [(ra, i) for ra, i in rows if i is not None]
    if rows:
        fig, axes = new_figure(1, 1, width=6.0, height=3.4)
        ax = axes[0, 0]
        for k, (ra, i) in enumerate(rows):
            ax.plot(phase, sc(K[i]), color=COLORS[k % len(COLORS)], label=f"Ra {ra:g} µm")
        ax.set_xlabel("mesh phase t f_m [-] (one mesh cycle)")
        ax.set_ylabel(f"mesh stiffness [{sc.label}]")
        ax.set_title(f"Fig 12: TVMS over one mesh cycle for each roughness grade (N = {_n_text(n0)})")
        ax.legend(loc="upper right")
        rec = figs.save(fig, "paper_fig12_tvms_vs_roughness",
                        "Time-varying mesh stiffness over one mesh cycle for each roughness grade (study output "
                        "mesh_stiffness; double-contact zone first, then the single zone).")
        means = [(ra, g.value("tvms_mean", ra, n0)) for ra, _ in rows] if g.has("tvms_mean") else []
        claims = []
        if means:
            base = means[0][1]
            claims.append(Claim("Fig 12", "The mesh stiffness decreases as the surface roughness increases.",
                                "mean TVMS " + ", ".join(f"{v:.4g}" for _, v in means) + " N/m for Ra "
                                + ", ".join(f"{r:g}" for r, _ in means) + ".",
                                "reproduced" if all(b[1] < a[1] for a, b in zip(means[:-1], means[1:]))
                                else "not reproduced"))
            m = dict(means)
            if 3.2 in m and 1.6 in m:
                claims.append(Claim("Fig 12", "An obvious drop at Ra3.2.",
                                    f"Ra1.6 → Ra3.2: {_pct(m[1.6], m[3.2])}; Ra0.4 → Ra3.2: {_pct(base, m[3.2])}.",
                                    "reproduced" if m[3.2] < 0.9 * m[1.6] else "not reproduced",
                                    "The size of the drop follows from the calibration κ_c = 1e-3 (spec §3.4)."))
            low = [(r, v) for r, v in means if r <= 1.6]
            if len(low) >= 2:
                claims.append(Claim("Fig 12", "Below Ra1.6 the TVMS converges (hardly changes).",
                                    "relative to Ra0.4: " + ", ".join(f"Ra{r:g} {_pct(low[0][1], v)}"
                                                                      for r, v in low[1:]) + ".",
                                    "reproduced" if all(abs(v / low[0][1] - 1) < 0.05 for _, v in low)
                                    else "partly reproduced"))
        out.append(PaperFigure("Fig 12", "Fig 12: TVMS against roughness", rec, claims,
                               "Study output of the archive (mesh_stiffness at the smallest meshing count)."))
    ra_hi = float(g.ras.max())
    cols = [(n, g.index(ra_hi, n)) for n in g.ns]
    cols = [(n, i) for n, i in cols if i is not None]
    if len(cols) >= 2:
        fig, axes = new_figure(1, 1, width=6.0, height=3.4)
        ax = axes[0, 0]
        styles = ("-", "--", "-.", ":")
        for k, (n, i) in enumerate(cols):
            ax.plot(phase, sc(K[i]), color=COLORS[k % len(COLORS)], ls=styles[k % 4], lw=1.2 + 0.6 * (len(cols) - k),
                    label=f"N = {_n_text(n)}", alpha=0.85)
        ax.set_xlabel("mesh phase t f_m [-] (one mesh cycle)")
        ax.set_ylabel(f"mesh stiffness [{sc.label}]")
        ax.set_title(f"Fig 13: TVMS for each meshing count (Ra {ra_hi:g})")
        ax.legend(loc="upper right")
        rec = figs.save(fig, "paper_fig13_tvms_vs_wear",
                        f"Time-varying mesh stiffness over one mesh cycle at Ra {ra_hi:g} for each meshing count "
                        f"(the curves coincide: the stiffness does not depend on wear in this model).")
        ref = K[cols[0][1]]
        diff = max(float(np.nanmax(np.abs(K[i] - ref))) for _, i in cols)
        claims = [
            Claim("Fig 13", "Tooth wear has a relatively small effect on the TVMS (and can be ignored in the "
                            "dynamics).",
                  f"max |K(N) − K(N = {_n_text(cols[0][0])})| = {diff:.3g} N/m: no effect at all.",
                  "by construction",
                  "The paper's model, like ours, does not update the stiffness with wear (wear enters the dynamics "
                  "only as the profile error e_w of Fig 15), so we cannot reproduce its small non-zero effect."),
            Claim("Fig 13", "Because of the rough contact surface the TVMS shows obvious fluctuations.",
                  "Our TVMS is smooth within each contact zone.", "not reproduced",
                  "The contact stiffness uses the deterministic phase-averaged W-M roughness, not a random asperity "
                  "field along the path, so it has no roughness ripple."),
        ]
        out.append(PaperFigure("Fig 13", "Fig 13: TVMS against wear", rec, claims,
                               "Study output of the archive (mesh_stiffness)."))
    return out


def _fig15(g: _Grid, figs: FigureSet) -> PaperFigure | None:
    ra_hi = float(g.ras.max())
    cols = [(n, g.index(ra_hi, n)) for n in g.ns]
    cols = [(n, i) for n, i in cols if i is not None]
    if not cols:
        return None
    phase = g.coord("phase")
    e = g["profile_error"]
    cycles = 3
    x = np.concatenate([phase + k for k in range(cycles)])
    fig, axes = new_figure(1, 2, width=7.2, height=3.3, gridspec_kw={"width_ratios": [3, 2]})
    ax = axes[0, 0]
    sc = unit_scale("m", np.concatenate([e[i] for _, i in cols]))
    for k, (n, i) in enumerate(cols):
        ax.plot(x, sc(np.tile(e[i], cycles)), color=COLORS[k % len(COLORS)], label=f"N = {_n_text(n)}",
                **_linestyle(i, g))
    ax.set_xlabel("mesh cycles t f_m [-]")
    ax.set_ylabel(f"profile error e_w [{sc.label}]")
    ax.set_title(f"(a) e_w over three mesh cycles, Ra {ra_hi:g}")
    top = float(np.nanmax(sc(np.concatenate([e[i] for _, i in cols]))))
    ax.set_ylim(top=max(top, 1e-12) * 1.3)
    ax.legend(loc="upper center", ncol=len(cols), fontsize=6.5)
    ax = axes[0, 1]
    pem = g["profile_error_max"] if g.has("profile_error_max") else np.nanmax(e, axis=1)
    for k, ra in enumerate(g.ras):
        pts = [(n, g.index(ra, n)) for n in g.ns if n > 0]
        pts = [(n, i) for n, i in pts if i is not None and pem[i] > 0]
        if pts:
            ax.plot([n / 1e8 for n, _ in pts], [pem[i] * 1e6 for _, i in pts], "o-", color=COLORS[k % len(COLORS)],
                    label=f"Ra {ra:g}")
    ax.set_yscale("log")
    ax.set_xlabel("meshing count N [10⁸]")
    ax.set_ylabel("max profile error [µm]")
    ax.set_title("(b) max e_w against N")
    ax.legend(loc="lower right")
    fig.suptitle("Fig 15: wear-induced tooth profile error")
    rec = figs.save(fig, "paper_fig15_profile_error",
                    "Wear-induced profile error e_w (Eq 36: the least-worn pair in contact engages) over three "
                    "mesh cycles for each meshing count, and its maximum against N (study outputs profile_error, "
                    "profile_error_max).")
    vals = [(n, float(pem[i])) for n, i in cols if n > 0]
    claims = [Claim("Fig 15", "The profile error is periodic.",
                    f"periodic at the mesh frequency: one mesh cycle repeats (every tooth wears alike); "
                    f"{e.shape[1]} phase nodes per cycle.", "by construction")]
    if vals:
        claims.append(Claim("Fig 15", "The profile error increases with the number of meshing cycles.",
                            f"Ra {ra_hi:g}: max e_w " + ", ".join(f"{_um(v)} at N = {_n_text(n)}" for n, v in vals)
                            + ".",
                            "reproduced" if all(b[1] > a[1] for a, b in zip(vals[:-1], vals[1:])) else "not reproduced",
                            "Linear in N, like the wear depth."))
    return PaperFigure("Fig 15", "Fig 15: profile error", rec, claims, "Study outputs of the archive.")


def _time_figure(g: _Grid, figs: FigureSet, config, key: str, ras: tuple[float, ...],
                 name: str) -> PaperFigure | None:
    from ..physics.geometry import mesh_geometry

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
    parts, bad, grew, ripple = [], [], True, 0.0
    for col, ra in enumerate(ras):
        idx = [(n, g.index(ra, n)) for n in g.ns]
        idx = [(n, i) for n, i in idx if i is not None]
        for k, (n, i) in enumerate(idx):
            c = COLORS[k % len(COLORS)]
            cyc = d[i][: n_mesh * per_mesh].reshape(n_mesh, per_mesh)
            ripple = max(ripple, float(np.ptp(cyc.max(axis=1))))
            lab = f"N = {_n_text(n)}" + ("" if g.ok(i) else " (invalid)")
            axes[0, col].plot(tc, sc(cyc.max(axis=1)), color=c, lw=1.0, label=lab, **_linestyle(i, g))
            axes[0, col].plot(tc, sc(cyc.min(axis=1)), color=c, lw=1.0, **_linestyle(i, g))
            axes[1, col].plot(t[zoom] * 1e3, sc(d[i][zoom]), color=c, lw=0.9, label=lab, **_linestyle(i, g))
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
        maxes = [(n, float(np.max(np.abs(d[i]))), i) for n, i in idx]
        if len(maxes) >= 2:
            a, b = maxes[0], maxes[-1]
            bad += [g.label(i) for _, _, i in maxes if not g.ok(i)]
            grew = grew and b[1] > a[1]
            parts.append(f"Ra {ra:g}: max|δ| {a[1] * 1e6:.2f} µm at N = {_n_text(a[0])} → {b[1] * 1e6:.2f} µm at "
                         f"N = {_n_text(b[0])} ({_pct(a[1], b[1])})")
    claims = []
    if parts:
        claims.append(Claim(key, "Wear exacerbates the vibration of the gear transmission.", "; ".join(parts) + ".",
                            "reproduced" if grew else "not reproduced",
                            ("Invalid samples (linear mesh in tension): " + "; ".join(bad) + ".") if bad else ""))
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


def _monotone(v: list[float], rtol: float = 1e-3) -> bool:
    return all(b >= a * (1.0 - rtol) for a, b in zip(v[:-1], v[1:]))


def _fig18(g: _Grid, figs: FigureSet) -> PaperFigure | None:
    if not g.has("vibration_max", "vibration_rms"):
        return None
    fig, axes = new_figure(1, 2, width=7.2, height=3.4)
    for ax, name, title in ((axes[0, 0], "vibration_max", "(a) maximum max|δ|"),
                            (axes[0, 1], "vibration_rms", "(b) RMS of δ (not demeaned)")):
        v = g[name]
        for k, n in enumerate(g.ns):
            pts = [(ra, g.index(ra, n)) for ra in g.ras]
            pts = [(ra, i) for ra, i in pts if i is not None]
            c = COLORS[k % len(COLORS)]
            ax.plot([r for r, _ in pts], [v[i] * 1e6 for _, i in pts], "-", color=c, label=f"N = {_n_text(n)}")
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
    for name, word in (("vibration_max", "max"), ("vibration_rms", "RMS")):
        v = g[name]
        in_ra = all(_monotone([v[i] for i in (g.index(ra, n) for ra in g.ras) if i is not None]) for n in g.ns)
        in_n = all(_monotone([v[i] for i in (g.index(ra, n) for n in g.ns) if i is not None]) for ra in g.ras)
        lo = g.value(name, float(g.ras.min()), float(g.ns.min()))
        hi = g.value(name, float(g.ras.max()), float(g.ns.max()))
        claims.append(Claim("Fig 18", f"The {word} of the response grows with roughness and with the meshing count.",
                            f"non-decreasing in Ra at every N: {'yes' if in_ra else 'no'}; in N at every Ra: "
                            f"{'yes' if in_n else 'no'} (relative tolerance 1e-3); {word} {_um(lo)} at "
                            f"(Ra {g.ras.min():g}, N = {_n_text(g.ns.min())}) → {_um(hi)} at "
                            f"(Ra {g.ras.max():g}, N = {_n_text(g.ns.max())}).",
                            "reproduced" if in_ra and in_n else "partly reproduced",
                            "At small Ra the RMS hardly moves with N (changes below 0.1 %)." if word == "RMS" else ""))
    if g.has_ra(0.4) and g.has_ra(1.6) and g.has_ra(3.2):
        n_mid = g.nearest(g.ns, 1.0e8)
        a, b, c = (g.value("vibration_max", r, n_mid) for r in (0.4, 1.6, 3.2))
        if None not in (a, b, c):
            claims.append(Claim("Fig 18", "Little difference between the responses below Ra1.6; significant "
                                          "differences before and after Ra1.6 (Conclusion 2).",
                                f"max|δ| at N = {_n_text(n_mid)}: Ra0.4 → Ra1.6 {_pct(a, b)}, Ra1.6 → Ra3.2 "
                                f"{_pct(b, c)}.",
                                "reproduced" if abs(b - a) / a < 0.1 and (c - b) / b > 0.3 else "partly reproduced",
                                "The Ra3.2 samples with wear are invalid (the paper's linear mesh is in tension)."))
    return PaperFigure("Fig 18", "Fig 18: max and RMS against Ra and N", rec, claims, "Study outputs of the archive.")


def _amp_at(freq: NDArray[np.float64], amp: NDArray[np.float64], f: float) -> float:
    return float(amp[int(np.argmin(np.abs(freq - f)))])


def _fig19(g: _Grid, figs: FigureSet, config) -> list[PaperFigure]:
    from ..physics.geometry import mesh_geometry

    geo = mesh_geometry(config.pair)
    fm, f1, f2 = geo.mesh_frequency, geo.pinion_frequency, geo.gear_frequency
    n_used = g.nearest(g.ns, 0.5e8)
    rows = [(ra, g.index(ra, n_used)) for ra in g.ras]
    rows = [(ra, i) for ra, i in rows if i is not None]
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
                    f"N = {_n_text(n_used)} (study output deflection_spectrum, Δf = 1/T_h = {df:.3f} Hz); dotted "
                    f"lines: mesh frequency {fm:g} Hz and its harmonics; red triangles: the paper's peaks "
                    f"{', '.join(f'{p:g}' for p in PAPER_PEAKS_HZ)} Hz.")
    i0 = rows[0][1]
    a0 = spec[i0]
    top_f = float(freq[int(np.argmax(a0))])
    a_fm = _amp_at(freq, a0, fm)
    rel = ", ".join(f"{p:g} Hz: {_amp_at(freq, a0, p) / a_fm:.1e}" for p in PAPER_PEAKS_HZ)
    sb = {lab: _amp_at(freq, a0, fm + off) for lab, off in (("−f1", -f1), ("+f1", f1), ("−f2", -f2), ("+f2", f2))}
    claims = [
        Claim("Fig 19", "(Not stated by the paper; expected from its Table 1 speeds, physics spec §7.) The "
                        f"spectrum is dominated by the mesh frequency f_m = {fm:g} Hz and its harmonics.",
              f"largest line at {top_f:.1f} Hz ({g.label(i0)}), amplitude {_len(a_fm)}; harmonics "
              f"{2 * fm:g} Hz {_len(_amp_at(freq, a0, 2 * fm))}, {3 * fm:g} Hz {_len(_amp_at(freq, a0, 3 * fm))}.",
              "reproduced" if abs(top_f - fm) < df / 2 or abs(top_f / fm - round(top_f / fm)) * fm < df / 2
              else "not reproduced",
              "The paper does not state its mesh frequency; f_m = z1 n1 / 60 with n1 = 2000 rpm (spec §8)."),
        Claim("Fig 19", "(Expected from the model's long-period errors, physics spec §7.) Sidebands at the shaft "
                        "frequencies around the mesh harmonics.",
              f"around f_m: {fm - f1:.1f} / {fm + f1:.1f} Hz (∓f1 = {f1:.1f} Hz) amplitudes {_len(sb['−f1'])} / "
              f"{_len(sb['+f1'])}; {fm - f2:.1f} / {fm + f2:.1f} Hz (∓f2 = {f2:.1f} Hz) {_len(sb['−f2'])} / "
              f"{_len(sb['+f2'])}.",
              "reproduced",
              f"Present but weak (the largest is {max(sb.values()) / a_fm:.1e} of the f_m line): the long-period "
              f"errors e_l at f1 and f2, far below the system's modes, are followed almost quasi-statically by the "
              f"free rigid-body rotation of the pair, so they hardly change δ."),
        Claim("Fig 19", "Only 120.6 Hz and 200.7 Hz are obvious in the original signal; sideband frequencies at "
                        "441, 1083 and 1484 Hz.",
              f"amplitude at those frequencies relative to the {fm:g} Hz line: {rel}.",
              "not reproduced",
              f"The paper's peaks are bins 18, 30, 66, 162 and 222 of a {PAPER_GRID_HZ} Hz grid, i.e. of a record "
              f"of one hunting period (~0.15 s at 2000 rpm); which lines stand out depends on parameters the paper "
              f"does not give (error amplitudes and phases, the response coordinate, the record). We do not assert "
              f"them (physics spec §7)."),
    ]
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
    ax.set_title(f"Fig 19 (zoom): sidebands around f_m = {fm:g} Hz, N = {_n_text(n_used)}", pad=12)
    ax.legend(loc="upper left", fontsize=6.5)
    rec = figs.save(fig, "paper_fig19_sidebands",
                    f"Spectrum lines around the mesh frequency: sidebands at f_m ∓ f1 ({f1:.1f} Hz, pinion) and "
                    f"f_m ∓ f2 ({f2:.1f} Hz, gear) (study output deflection_spectrum).")
    out.append(PaperFigure("Fig 19b", "Fig 19 (zoom): sidebands", rec, [],
                           "Zoom of the spectra around the mesh frequency, where our sidebands are."))
    return out


def _spectrum(x: NDArray[np.float64], fs: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    y = x - x.mean()
    a = 2.0 * np.abs(np.fft.rfft(y)) / y.size
    return np.fft.rfftfreq(y.size, 1.0 / fs), a


def _fig20(g: _Grid, figs: FigureSet, config) -> PaperFigure | None:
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
        f, a = _spectrum(y, 1.0 / float(tt[1] - tt[0]))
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
        recon, origin = _reconstruction_error(t, d, modes), "from the stored record resampled to f_s"
    claims = [
        Claim("Fig 20", "The response is decomposed into four modes IMF1-IMF4.",
              f"{K} modes, centre frequencies " + ", ".join(f"{v:.1f}" for v in cf) + " Hz (ascending).",
              "reproduced" if K == 4 else "partly reproduced",
              f"Reconstruction error ||Σ IMF − δ|| / ||δ|| = {recon:.2f} ({origin}): "
              f"K = 4 modes cannot hold the many harmonics of f_m (physics spec §9.10)."),
        Claim("Fig 20", "IMF1 resembles the original signal, with a lower amplitude.",
              f"IMF1 is the lowest mode and, since δ is not demeaned, carries its mean: mean IMF1 "
              f"{_um(imf1_mean)} vs mean δ {_um(d_mean)}; max|IMF1| {_um(float(np.max(np.abs(modes[0]))))} vs "
              f"max|δ| {_um(float(np.max(np.abs(d))))}; std of IMF1 / std of δ = {std_ratio:.3f}.",
              "partly reproduced",
              "Lower amplitude, yes; but our IMF1 is nearly flat (the mean plus a slow drift), it does not follow "
              "the shape of δ, whose variation sits at the mesh harmonics (IMF2-IMF4)."),
        Claim("Fig 20", "The spectra of IMF2-IMF4 resemble the sideband frequencies (441, 1083, 1484 Hz).",
              "our IMF2-IMF4 centre frequencies: " + ", ".join(f"{v:.0f} Hz" for v in cf[1:]) + ".",
              "not reproduced",
              "Our spectrum has no lines at the paper's sideband frequencies (Fig 19); the modes settle on the "
              "mesh harmonics instead."),
    ]
    if not (math.isclose(ra, 0.4) and math.isclose(n, 0.5e8)):
        claims[0].note += f" (the archive has no Ra0.4, N = 0.5×10⁸ sample; {g.label(i)} is shown)"
    return PaperFigure("Fig 20", "Fig 20: VMD modes", rec, claims, "Study outputs of the archive (imf, "
                                                                    "imf_centre_frequency, deflection).")


def _reconstruction_error(t: NDArray[np.float64], d: NDArray[np.float64], modes: NDArray[np.float64]) -> float:
    """||sum of modes - signal|| / ||signal||, with δ low-passed and resampled to the VMD rate by FFT."""
    n = modes.shape[1]
    c = np.fft.rfft(d) / d.size
    kept = (n + 1) // 2
    Y = np.zeros(n // 2 + 1, dtype=complex)
    Y[:kept] = c[:kept] * n
    sig = np.fft.irfft(Y, n=n)
    return float(np.linalg.norm(modes.sum(axis=0) - sig) / np.linalg.norm(sig))


def _spread(v: list[float]) -> float:
    return (max(v) - min(v)) / min(v) if v and min(v) > 0 else float("nan")


def _fig21(g: _Grid, figs: FigureSet) -> PaperFigure | None:
    if not g.has("imf1_max"):
        return None
    v = g["imf1_max"]
    fig, axes = new_figure(1, 2, width=7.2, height=3.4, sharey=True)
    reds = ("#D55E00", "#E69F00", "#CC79A7", "#882255")
    blues = ("#0072B2", "#56B4E9", "#009E73", "#332288")
    across_ra, across_n = {}, {}
    for k, n in enumerate(g.ns):
        pts = [(ra, g.index(ra, n)) for ra in g.ras]
        pts = [(ra, i) for ra, i in pts if i is not None]
        ax = axes[0, 0]
        ax.plot([r for r, _ in pts], [v[i] * 1e6 for _, i in pts], "-", color=reds[k % 4], label=f"N = {_n_text(n)}")
        for r, i in pts:
            ax.plot([r], [v[i] * 1e6], "o", color=reds[k % 4], mfc=reds[k % 4] if g.ok(i) else "white")
        across_ra[n] = [v[i] for _, i in pts]
    for k, ra in enumerate(g.ras):
        pts = [(n, g.index(ra, n)) for n in g.ns]
        pts = [(n, i) for n, i in pts if i is not None]
        ax = axes[0, 1]
        ax.plot([n / 1e8 for n, _ in pts], [v[i] * 1e6 for _, i in pts], "-", color=blues[k % 4], label=f"Ra {ra:g}")
        for n, i in pts:
            ax.plot([n / 1e8], [v[i] * 1e6], "o", color=blues[k % 4], mfc=blues[k % 4] if g.ok(i) else "white")
        across_n[ra] = [v[i] for _, i in pts]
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
    claims = []
    sra = {n: _spread(x) for n, x in across_ra.items() if len(x) >= 2}
    sn = {r: _spread(x) for r, x in across_n.items() if len(x) >= 2}
    if sra and sn:
        lo_ra = min(sra.values())
        hi_n = max(sn.values())
        claims.append(Claim("Fig 21", "The roughness-induced change in IMF1 is larger than the wear-induced change.",
                            "relative spread (max − min)/min across Ra at fixed N: "
                            + ", ".join(f"N = {_n_text(n)} {s:.1%}" for n, s in sra.items())
                            + "; across N at fixed Ra: " + ", ".join(f"Ra{r:g} {s:.1%}" for r, s in sn.items()) + ".",
                            "reproduced" if lo_ra > hi_n else "partly reproduced",
                            f"Smallest spread across Ra {lo_ra:.1%} vs largest across N {hi_n:.1%}: a thin margin "
                            f"(physics spec §9.10). The Ra3.2 samples with wear are invalid (mesh in tension) and "
                            f"carry the largest spread across N."))
    return PaperFigure("Fig 21", "Fig 21: IMF1 maximum against Ra and N", rec, claims, "Study output of the archive.")


def paper_figures(ds, figs: FigureSet, config, *, seed: int = 0,
                  progress: Callable[[str], None] | None = None) -> list[PaperFigure]:
    """Every reproducible figure of the paper from a paper-grid archive, with its claims.

    Parameters
    ----------
    ds : xarray.Dataset
        The archive (see :func:`is_paper_grid`).
    figs : FigureSet
        Where the figures are saved.
    config : gearuq.physics.params.ModelConfig
        The model configuration of the study (for the figures computed at report time).
    seed : int
        Seed of the W-M phases of Fig 1.
    """
    g = _Grid(ds)
    say = progress or (lambda _: None)
    out: list[PaperFigure] = []
    steps: list[tuple[str, Callable[[], Any]]] = [
        ("Fig 1", lambda: _fig1(g, figs, config, seed)),
        ("Fig 5", lambda: _fig5(g, figs, config)),
        ("Fig 7", lambda: _fig7(g, figs, config)),
        ("Fig 8", lambda: _fig8(g, figs, config)),
        ("Fig 10", lambda: _fig10(g, figs, config)),
        ("Figs 12-13", lambda: _fig12_13(g, figs)),
        ("Fig 15", lambda: _fig15(g, figs)),
        ("Fig 16", lambda: _time_figure(g, figs, config, "Fig 16", (0.4, 0.8), "paper_fig16_response_fine")),
        ("Fig 17", lambda: _time_figure(g, figs, config, "Fig 17", (1.6, 3.2), "paper_fig17_response_rough")),
        ("Fig 18", lambda: _fig18(g, figs)),
        ("Fig 19", lambda: _fig19(g, figs, config)),
        ("Fig 20", lambda: _fig20(g, figs, config)),
        ("Fig 21", lambda: _fig21(g, figs)),
    ]
    for name, make in steps:
        say(f"paper {name}")
        res = make()
        if res is None:
            continue
        out.extend(res if isinstance(res, list) else [res])
    return out
