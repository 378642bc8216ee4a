"""The paper's Figs 7, 8 and 15: wear along the profile and the profile error, from the archive's series."""

from __future__ import annotations

import numpy as np

from ....physics.params import ModelConfig
from ..figures.style import COLORS, FigureSet, new_figure
from ..labels import unit_scale
from . import claims as claims_of
from .claims import n_text
from .figure import PaperFigure
from .grid import Grid, linestyle

__all__ = ["fig7", "fig8", "fig15"]


def fig7(g: Grid, figs: FigureSet, config: ModelConfig) -> PaperFigure | None:
    """Fig 7: the wear depth along the profile for each grade at N = 1e8 (or the nearest count)."""
    from ....physics.geometry import mesh_geometry

    n_target = 1.0e8
    n_used = g.nearest(g.ns[g.ns > 0], n_target) if (g.ns > 0).any() else None
    if n_used is None:
        return None
    pos = g.coord("position") * 1e3
    sP = mesh_geometry(config.pair).s_pitch * 1e3
    fig, axes = new_figure(1, 2, width=7.2, height=3.4)
    rows = g.at_n(n_used)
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
    axes[0, 0].set_title(f"(a) pinion flank, N = {n_text(n_used)}")
    axes[0, 0].legend(loc="center right")
    axes[0, 1].set_yscale("log")
    axes[0, 1].set_title("(b) log scale, pinion and gear flanks")
    axes[0, 1].legend(loc="lower left", ncol=2, fontsize=6.5)
    fig.suptitle("Fig 7: wear depth along the profile for each roughness grade")
    rec = figs.save(fig, "paper_fig07_wear_vs_roughness",
                    f"Archard wear depth along the line of action after N = {n_text(n_used)} meshing cycles for "
                    f"each roughness grade (study outputs wear_pinion, wear_gear); the pinion is worn most at its "
                    f"root (s_A), not at all at the pitch point (pure rolling). The wear does not depend on the "
                    f"dynamics, so it holds for the samples flagged invalid (mesh in tension) too.")
    has = g.has("wear_depth_max_pinion")
    v32 = g.value("wear_depth_max_pinion", 3.2, n_used) if has else None
    v16 = g.value("wear_depth_max_pinion", 1.6, n_used) if has else None
    maxes = [(float(ra), g.value("wear_depth_max_pinion", ra, n_used)) for ra in g.ras] if has else []
    ratios = claims_of.wear_depth_ratios([(ra, v) for ra, v in maxes if v is not None and v > 0])
    d, st = config.defaults, config.settings
    calibration = (f"pinion torque T1 = {d.torque:g} N·m, pressure-viscosity coefficient α_pv = "
                   f"{d.pressure_viscosity:g} 1/Pa, W-M sample length L_r = {st.wm_length_scale * 1e3:g} mm")
    claims = [claims_of.wear_depth_ra32(v32, n_used, n_target, calibration),
              claims_of.wear_depth_ra16(v16, n_used, n_target)]
    claims += [ratios] if ratios is not None else []
    text = ("Study outputs of the archive. The status 'invalid' of the worn Ra3.2 samples concerns the dynamics "
            "(the linear mesh in tension); the wear is computed before the dynamics and holds for every sample.")
    return PaperFigure("Fig 7", "Fig 7: wear depth against roughness", rec, claims, text)


def fig8(g: Grid, figs: FigureSet) -> PaperFigure | None:
    """Fig 8: the pinion wear along the profile for each meshing count, one panel per grade."""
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
                ax.plot(pos, g["wear_pinion"][i] * 1e6, color=COLORS[j % len(COLORS)], label=f"N = {n_text(n)}")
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
    claim = claims_of.wear_against_meshing_count(ra_hi, [(float(n), v) for n, v in vals if v is not None])
    claims = [claim] if claim is not None else []
    return PaperFigure("Fig 8", "Fig 8: wear depth against the meshing count", rec, claims,
                       "Study outputs of the archive.")


def fig15(g: Grid, figs: FigureSet) -> PaperFigure | None:
    """Fig 15: the wear-induced profile error over three mesh cycles and its maximum against N."""
    ra_hi = float(g.ras.max())
    cols = g.at_ra(ra_hi)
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
        ax.plot(x, sc(np.tile(e[i], cycles)), color=COLORS[k % len(COLORS)], label=f"N = {n_text(n)}",
                **linestyle(i, g))
    ax.set_xlabel("mesh cycles t f_m [-]")
    ax.set_ylabel(f"profile error e_w [{sc.label}]")
    ax.set_title(f"(a) e_w over three mesh cycles, Ra {ra_hi:g}")
    top = float(np.nanmax(sc(np.concatenate([e[i] for _, i in cols]))))
    ax.set_ylim(top=max(top, 1e-12) * 1.3)
    ax.legend(loc="upper center", ncol=len(cols), fontsize=6.5)
    ax = axes[0, 1]
    pem = g["profile_error_max"] if g.has("profile_error_max") else np.nanmax(e, axis=1)
    for k, ra in enumerate(g.ras):
        pts = [(n, i) for n, i in g.at_ra(ra) if n > 0 and pem[i] > 0]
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
    claims = claims_of.profile_error(ra_hi, e.shape[1], [(n, float(pem[i])) for n, i in cols if n > 0])
    return PaperFigure("Fig 15", "Fig 15: profile error", rec, claims, "Study outputs of the archive.")
