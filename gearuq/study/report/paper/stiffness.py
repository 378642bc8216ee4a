"""The paper's Figs 12 and 13: the time-varying mesh stiffness against roughness and against wear."""

from __future__ import annotations

import numpy as np

from ..figures.style import COLORS, FigureSet, new_figure
from ..labels import unit_scale
from . import claims as claims_of
from .claims import n_text
from .figure import PaperFigure
from .grid import Grid

__all__ = ["fig12_13"]


def fig12_13(g: Grid, figs: FigureSet) -> list[PaperFigure]:
    """Figs 12 and 13: the TVMS over one mesh cycle against the roughness grade and against the meshing count."""
    out = []
    phase = g.coord("phase")
    K = g["mesh_stiffness"]
    sc = unit_scale("N/m", K)
    n0 = float(g.ns.min())
    rows = g.at_n(n0)
    if rows:
        fig, axes = new_figure(1, 1, width=6.0, height=3.4)
        ax = axes[0, 0]
        for k, (ra, i) in enumerate(rows):
            ax.plot(phase, sc(K[i]), color=COLORS[k % len(COLORS)], label=f"Ra {ra:g} µm")
        ax.set_xlabel("mesh phase t f_m [-] (one mesh cycle)")
        ax.set_ylabel(f"mesh stiffness [{sc.label}]")
        ax.set_title(f"Fig 12: TVMS over one mesh cycle for each roughness grade (N = {n_text(n0)})")
        ax.legend(loc="upper right")
        rec = figs.save(fig, "paper_fig12_tvms_vs_roughness",
                        "Time-varying mesh stiffness over one mesh cycle for each roughness grade (study output "
                        "mesh_stiffness; double-contact zone first, then the single zone).")
        means = [(float(ra), g.value("tvms_mean", ra, n0)) for ra, _ in rows] if g.has("tvms_mean") else []
        claims = claims_of.tvms_against_roughness([(ra, v) for ra, v in means if v is not None])
        out.append(PaperFigure("Fig 12", "Fig 12: TVMS against roughness", rec, claims,
                               "Study output of the archive (mesh_stiffness at the smallest meshing count)."))
    ra_hi = float(g.ras.max())
    cols = g.at_ra(ra_hi)
    if len(cols) >= 2:
        fig, axes = new_figure(1, 1, width=6.0, height=3.4)
        ax = axes[0, 0]
        styles = ("-", "--", "-.", ":")
        for k, (n, i) in enumerate(cols):
            ax.plot(phase, sc(K[i]), color=COLORS[k % len(COLORS)], ls=styles[k % 4], lw=1.2 + 0.6 * (len(cols) - k),
                    label=f"N = {n_text(n)}", alpha=0.85)
        ax.set_xlabel("mesh phase t f_m [-] (one mesh cycle)")
        ax.set_ylabel(f"mesh stiffness [{sc.label}]")
        ax.set_title(f"Fig 13: TVMS for each meshing count (Ra {ra_hi:g})")
        ax.legend(loc="upper right")
        rec = figs.save(fig, "paper_fig13_tvms_vs_wear",
                        f"Time-varying mesh stiffness over one mesh cycle at Ra {ra_hi:g} for each meshing count "
                        f"(the curves coincide: the stiffness does not depend on wear in this model).")
        ref = K[cols[0][1]]
        diff = max(float(np.nanmax(np.abs(K[i] - ref))) for _, i in cols)
        claims = claims_of.tvms_against_wear(cols[0][0], diff)
        out.append(PaperFigure("Fig 13", "Fig 13: TVMS against wear", rec, claims,
                               "Study output of the archive (mesh_stiffness)."))
    return out
