"""The report's samples section: each analysed output against each input, the output distributions, the grid."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..factors import dependence_lines
from ..status import Status
from .figures.study import histogram_figure, roughness_figure, scatter_figure
from .html import escape as _e
from .html import figure_html as _figure_html
from .html import table as _table
from .labels import unit_scale
from .page import Page

__all__ = ["section"]


def section(p: Page) -> str:
    """Every analysed output against every input, the histograms, and the table of a grid."""
    ds = p.ds
    out: list[str] = []
    inputs = {name: np.asarray(ds[name].values, dtype=float) for name in p.varying if name in ds}
    input_units = {name: p.unit(name) for name in inputs}
    log_inputs = {name for name in inputs if any(w in str(ds[name].attrs.get(k, "")) for k in ("distribution",
                                                                                              "dependence")
                                                 for w in ("loguniform", "log-normal"))}
    finite_rows = {o: np.asarray(ds[o].values, dtype=float) for o in p.scalar}
    if p.a.get("design") == "grid" and inputs:
        out.append(_grid_table(p, inputs, finite_rows))
    rough = _roughness(p)
    if rough:
        out.append(rough)
    if not p.scalar:
        out.append("<p>No scalar analysed outputs to plot.</p>")
        return "".join(out)
    vector = [o for o in p.analysed if o not in p.scalar]
    out.append("<h3>Outputs against inputs</h3>")
    gallery: list[str] = []
    if vector:
        out.append(f"<p>Vector outputs not plotted here: {_e(', '.join(vector))}.</p>")
    for o, y in finite_rows.items():
        p.say(f"scatter {o}")
        if not inputs:
            break
        gallery.append(_figure_html(scatter_figure(p.figs, o, y, p.unit(o), inputs, input_units,
                                                   log_inputs, p.status.astype(np.int8))))
    out.append('<div class="gallery">' + "".join(gallery) + "</div>")
    p.say("histograms")
    out.append("<h3>Output distributions</h3>")
    out.append(_figure_html(histogram_figure(p.figs, finite_rows, {o: p.unit(o) for o in finite_rows},
                                             p.status.astype(np.int8))))
    return "".join(out)


def _grid_table(p: Page, inputs: dict[str, NDArray[np.float64]], outputs: dict[str, NDArray[np.float64]]) -> str:
    cols = list(inputs) + list(outputs)
    values = {**inputs, **outputs}
    scales = {c: unit_scale(p.unit(c), values[c]) for c in cols}
    n_in = len(inputs)
    header = [f"{c} [{scales[c].label or '-'}]" for c in cols]
    header.insert(n_in, "status")
    rows = []
    for i in range(p.status.size):
        row = [f"{scales[c](values[c][i]).item():.4g}" for c in cols]
        row.insert(n_in, Status.meaning_of(p.status[i]))
        rows.append(row)
    return ("<h3>Grid</h3><p>Every sample of the grid with its scalar outputs (units as in the header).</p>"
            '<div class="wide">' + _table(header, rows, "num") + "</div>")


def _roughness(p: Page) -> str:
    """The sampled roughness over the Table 2 calibration (gear chain studies that sample D and G, or Ra)."""
    ds = p.ds
    if p.config is None or p.a.get("design") == "grid":
        return ""
    if "D" in p.varying and "G" in p.varying:
        D, G = np.asarray(ds["D"].values, dtype=float), np.asarray(ds["G"].values, dtype=float)
    elif "Ra" in p.varying:
        from ...physics.surface import fractal_parameters_from_ra

        D, G = fractal_parameters_from_ra(np.asarray(ds["Ra"].values, dtype=float),
                                          extrapolate=p.config.settings.ra_extrapolation)
    else:
        return ""
    p.say("roughness samples")
    rec = roughness_figure(p.figs, D, G, p.status.astype(np.int8), p.config.settings.ra_extrapolation)
    lines = [f"<li>{_e(line)}</li>" for line in dependence_lines(ds)]
    text = ("<h3>Sampled roughness and the Table 2 grades</h3>"
            + (f"<p>Dependent inputs:</p><ul>{''.join(lines)}</ul>" if lines else "")
            + _figure_html(rec))
    return text
