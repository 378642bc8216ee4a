"""The paper's Figs 1, 5 and 10, computed by the physics layer at report time (they are not study outputs)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ....physics.geometry import MeshGeometry
from ....physics.params import ModelConfig
from ..figures.style import COLORS, FigureSet, agg_figure, new_figure
from . import claims as claims_of
from .figure import AT_REPORT_TIME, PaperFigure
from .grid import Grid

__all__ = ["fig1", "fig5", "fig10"]


def _rrms_note(config: ModelConfig) -> str:
    """What the caption of Fig 5 adds when the study's R_rms is not the closed form the figure uses."""
    s = config.settings
    if s.rrms_source == "wm" and s.roughness_realisation == "closed_form":
        return ""
    return (f"; R_rms by the closed form, while the study uses rrms_source = '{s.rrms_source}', "
            f"roughness_realisation = '{s.roughness_realisation}'")


def fig1(figs: FigureSet, config: ModelConfig, seed: int) -> PaperFigure:
    """Fig 1: a W-M surface of the roughest Table 2 row and the profiles of the four rows (report-time physics)."""
    from ....physics.params import TABLE2_RA_UM
    from ....physics.surface import (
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
    claims = claims_of.wm_roughness(list(ras), list(rq), list(closed))
    text = (f"Computed by the physics layer at report time (gearuq.physics.surface.wm_surface and wm_profile), "
            f"not a study output. A single realisation scatters about ±15 % around the phase-averaged R_q that "
            f"the study uses (roughness_realisation = '{s.roughness_realisation}').")
    return PaperFigure("Fig 1", "Fig 1: W-M rough surface", rec, claims, text)


def _kw_along_path(config: ModelConfig, D: NDArray[np.float64], G: NDArray[np.float64]
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64], MeshGeometry]:
    """Wear coefficient of [P Eq 6] along the path of contact for each (D, G): (s [m], k_w (n, n_s) [1/N], geometry).

    R_rms is the phase-averaged closed form of the W-M profile (the chain's default, roughness_realisation =
    'closed_form' with rrms_source = 'wm'); :func:`fig5` says so in its caption when the study chose otherwise.
    """
    from ....physics.geometry import mesh_geometry
    from ....physics.stiffness import tvms
    from ....physics.surface import wm_rms_closed_form, wm_term_count
    from ....physics.wear import wear_coefficient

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


def fig5(figs: FigureSet, config: ModelConfig) -> PaperFigure:
    """Fig 5: the wear coefficient along the path for five D and five G (report-time physics)."""
    from ....physics.params import TABLE2_D, TABLE2_G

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
                    f"({AT_REPORT_TIME}){_rrms_note(config)}.")
    mD = np.nanmax(kw_D, axis=1)
    mG = np.nanmax(kw_G, axis=1)
    k_mid = kw_D[2][np.isfinite(kw_D[2])]
    claims = claims_of.wear_coefficient_trends(list(Ds), list(mD), list(Gs), list(mG), list(k_mid), float(Ds[2]))
    text = ("Computed by the physics layer at report time (gearuq.physics.wear.wear_coefficient with the R_rms "
            "closed form wm_rms_closed_form and the pair loads of gearuq.physics.stiffness.tvms), not a study "
            "output. The position along the line of action s runs from the pinion root (s_A) to its tip (s_E).")
    return PaperFigure("Fig 5", "Fig 5: wear coefficient against D and G", rec, claims, text)


def fig10(g: Grid, figs: FigureSet, config: ModelConfig) -> PaperFigure:
    """Fig 10: the fractal contact stiffness against the load for the Table 2 rows (report-time physics)."""
    from ....physics.contact import fractal_contact_constants, fractal_contact_stiffness
    from ....physics.geometry import mesh_geometry
    from ....physics.params import TABLE2_D, TABLE2_G, TABLE2_RA_UM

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
    claims = claims_of.contact_stiffness(list(ras), F_static, list(K0), [v for _, v in stored if v is not None])
    text = ("Computed by the physics layer at report time (gearuq.physics.contact.fractal_contact_stiffness), "
            "not a study output, except the squares in (b). The stiffness is nearly linear in the load.")
    return PaperFigure("Fig 10", "Fig 10: contact stiffness against roughness", rec, claims, text)
