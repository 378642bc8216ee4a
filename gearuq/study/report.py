"""``gearuq report``: a self-contained HTML report of an archive, with its figures as PNG and SVG.

The page (``index.html``) needs no network and no external CSS or JavaScript;
the images sit in ``figures/`` beside it (PNG at print resolution, SVG with
dense point clouds rasterised). ``figures.json`` lists every figure with its
axis labels, and for the paper's grid ``claims.md`` holds the claims table.

Contents: study summary and provenance; the sensitivity analysis (Sobol'
indices with bootstrap intervals, ranking and probability of ranking first,
S2, convergence; Morris mu* against sigma; quantiles and Spearman
correlations); every analysed output against every input and its histogram;
the failed and invalid samples with their errors; and, for the paper's grid
study, the paper's figures with its claims and our numbers
(:mod:`gearuq.study.paper_figures`).

The archive is opened read-only and never written.
"""

from __future__ import annotations

import datetime as _dt
import html
import json
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from .archive import Archive
from .errors import ArchiveError
from .figures import (
    PNG_DPI,
    FigureRecord,
    FigureSet,
    format_value,
    histogram_figure,
    moments_figures,
    morris_figure,
    scatter_figure,
    sobol_figures,
    sobol_overview,
    style,
    unit_scale,
)
from .paper_figures import VERDICTS, PaperFigure, is_paper_grid, paper_figures
from .status import Status, status_counts

__all__ = ["make_report", "FIGURES_DIR"]

FIGURES_DIR = "figures"
MAX_BAD_ROWS = 200
DISPLAY_DPI = 110


def make_report(archive: Path, out: Path | None = None, *, quiet: bool = False) -> Path:
    """Write the report of `archive` into `out` (default: `report/NAME/` beside the archive `NAME.zarr`).

    Parameters
    ----------
    archive : Path
        Archive folder ``NAME.zarr`` (opened read-only; nothing is written into it).
    out : Path, optional
        Report folder; created if needed. Figures of an earlier report in
        ``out/figures`` are replaced.
    quiet : bool
        No progress messages on stderr.

    Returns
    -------
    Path
        ``out/index.html``, the path of the page.

    Raises
    ------
    ArchiveError
        When ``archive`` is not a gearuq archive, or ``out`` lies inside it.
    """
    archive = Path(archive)
    arch = Archive.open(archive)
    # default: report/<study>/ beside the archive, so that the reports of two archives in one folder do not collide
    out = Path(out) if out is not None else archive.resolve().parent / "report" / archive.name.removesuffix(".zarr")
    a_res, o_res = archive.resolve(), out.resolve()
    if o_res == a_res or a_res in o_res.parents:
        raise ArchiveError(f"the report folder {out} is inside the archive {archive}; the archive is never written")
    say = (lambda _msg: None) if quiet else (lambda msg: print(f"report: {msg}", file=sys.stderr, flush=True))
    ds = arch.dataset()
    fig_dir = out / FIGURES_DIR
    if fig_dir.exists():
        for old in list(fig_dir.glob("*.png")) + list(fig_dir.glob("*.svg")):
            old.unlink()
    out.mkdir(parents=True, exist_ok=True)
    figs = FigureSet(fig_dir, prefix=f"{FIGURES_DIR}/")
    with style():
        page = _Page(ds, archive, figs, say)
        body = page.build()
    index = out / "index.html"
    index.write_text(body, encoding="utf-8")
    (out / "figures.json").write_text(json.dumps([r.__dict__ for r in figs.records], indent=1, ensure_ascii=False),
                                      encoding="utf-8")
    if page.paper:
        (out / "claims.md").write_text(claims_markdown(page.paper, ds.attrs.get("study_name", "")), encoding="utf-8")
    elif (out / "claims.md").exists():
        (out / "claims.md").unlink()
    say(f"{len(figs.records)} figures -> {index}")
    return index


# -- helpers ---------------------------------------------------------------------------------------------------

def _e(text: Any) -> str:
    return html.escape(str(text), quote=True)


def _json_attr(value: Any) -> Any:
    if isinstance(value, str):
        try:
            return json.loads(value)
        except ValueError:
            return value
    return value


def _table(header: Iterable[str], rows: Iterable[Iterable[Any]], cls: str = "") -> str:
    head = "".join(f"<th>{_e(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c if isinstance(c, _Raw) else _e(c)}</td>" for c in r) + "</tr>"
                   for r in rows)
    return f'<table class="{cls}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


class _Raw(str):
    """HTML that is already escaped."""


def _figure_html(rec: FigureRecord) -> str:
    return (f'<figure id="fig-{_e(rec.name)}"><a href="{_e(rec.svg)}" title="SVG version">'
            f'<img src="{_e(rec.png)}" alt="{_e(rec.title)}"{_size(rec)}></a>'
            f'<figcaption>{_e(rec.caption)} <a class="svg" href="{_e(rec.svg)}">SVG</a> · '
            f'<a class="svg" href="{_e(rec.png)}">PNG</a></figcaption></figure>')


def _size(rec: FigureRecord) -> str:
    """Display size: the 200 dpi PNG at about 110 px per inch (scaled down further by max-width: 100 %)."""
    if not rec.width:
        return ""
    scale = DISPLAY_DPI / PNG_DPI
    return f' width="{round(rec.width * scale)}" height="{round(rec.height * scale)}"'


def _verdict_html(v: str) -> str:
    return f'<span class="verdict v{VERDICTS.index(v)}">{_e(v)}</span>'


def claims_markdown(paper: list[PaperFigure], name: str) -> str:
    """The claims table of the paper section as Markdown."""
    lines = [f"# Paper claims against the study '{name}'", "",
             "| figure | paper's claim | our number | verdict | why / note |", "|---|---|---|---|---|"]
    cell = lambda s: str(s).replace("|", "\\|").replace("\n", " ")  # noqa: E731
    for pf in paper:
        for c in pf.claims:
            lines.append(f"| {cell(c.figure)} | {cell(c.claim)} | {cell(c.ours)} | {cell(c.verdict)} | "
                         f"{cell(c.note)} |")
    return "\n".join(lines) + "\n"


CSS = """
:root { --fg:#1a1a1a; --muted:#5a5a5a; --line:#d8d8d8; --accent:#0072B2; --bg:#fff; --soft:#f5f7f9; }
* { box-sizing: border-box; }
body { font: 15px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif; color: var(--fg);
       background: var(--bg); margin: 0; }
main { max-width: 1180px; margin: 0 auto; padding: 1.2rem 1.5rem 4rem; }
h1 { font-size: 1.6rem; margin: 0.4rem 0 0.2rem; }
h2 { font-size: 1.3rem; border-bottom: 2px solid var(--accent); padding-bottom: 0.2rem; margin-top: 2.4rem; }
h3 { font-size: 1.08rem; margin-top: 1.8rem; }
p.lead { color: var(--muted); margin-top: 0; }
nav.toc { background: var(--soft); border: 1px solid var(--line); padding: 0.6rem 1rem; border-radius: 6px; }
nav.toc ol { margin: 0.2rem 0; padding-left: 1.4rem; }
table { border-collapse: collapse; margin: 0.6rem 0 1rem; font-size: 0.88rem; }
th, td { border: 1px solid var(--line); padding: 0.25rem 0.5rem; text-align: left; vertical-align: top; }
thead th { background: var(--soft); }
td.num, table.num td { font-variant-numeric: tabular-nums; }
table.kv th { width: 14rem; background: var(--soft); }
pre { background: var(--soft); border: 1px solid var(--line); padding: 0.7rem; overflow-x: auto; font-size: 0.8rem;
      line-height: 1.35; }
figure { margin: 1rem 0 1.6rem; }
figure img { max-width: 100%; height: auto; border: 1px solid var(--line); background: #fff; }
figcaption { color: var(--muted); font-size: 0.86rem; margin-top: 0.3rem; }
a.svg { font-size: 0.8rem; }
.note { background: #fff8e5; border-left: 4px solid #E69F00; padding: 0.5rem 0.8rem; margin: 0.8rem 0; }
.pair { display: flex; gap: 1.2rem; align-items: flex-start; }
.pair > figure { flex: 1 1 62%; min-width: 0; margin-top: 0.4rem; }
.pair > .claims { flex: 1 1 38%; min-width: 0; font-size: 0.88rem; }
.claim { border: 1px solid var(--line); border-radius: 6px; padding: 0.45rem 0.6rem; margin: 0.4rem 0 0.6rem;
         background: var(--soft); }
.claim .who { font-weight: 600; }
.verdict { display: inline-block; padding: 0 0.45rem; border-radius: 3px; font-size: 0.78rem; font-weight: 600;
           color: #fff; white-space: nowrap; }
.v0 { background: #1b7f3b; } .v1 { background: #2f6db3; } .v2 { background: #b07d00; } .v3 { background: #6b6b6b; }
.v4 { background: #8d4fa0; } .v5 { background: #b3261e; } .v6 { background: #999; }
details summary { cursor: pointer; color: var(--accent); }
.wide { overflow-x: auto; max-width: 100%; }
.gallery { display: grid; grid-template-columns: repeat(auto-fill, minmax(540px, 1fr)); gap: 0 1.2rem; }
.gallery > figure { margin-top: 0.4rem; }
footer { color: var(--muted); font-size: 0.8rem; margin-top: 3rem; }
@media (max-width: 900px) { .pair { flex-direction: column; } }
"""

# Marks the body with the number of images that loaded and of errors seen, for headless checks.
SCRIPT_HEAD = """window.__reportErrors = 0;
window.addEventListener('error', function () { window.__reportErrors += 1; }, true);"""
SCRIPT_END = """window.addEventListener('load', function () {
  var imgs = document.images, ok = 0;
  for (var i = 0; i < imgs.length; i++) { if (imgs[i].complete && imgs[i].naturalWidth > 0) { ok += 1; } }
  document.body.setAttribute('data-images-total', String(imgs.length));
  document.body.setAttribute('data-images-loaded', String(ok));
  document.body.setAttribute('data-errors', String(window.__reportErrors));
  document.body.setAttribute('data-ready', '1');
});"""


class _Page:
    """Builds the HTML page section by section (figures are saved as they are drawn)."""

    def __init__(self, ds, archive: Path, figs: FigureSet, say) -> None:
        self.ds = ds
        self.archive = archive
        self.figs = figs
        self.say = say
        self.a = ds.attrs
        self.status = np.asarray(ds["status"].values, dtype=int)
        self.inputs = [i for i in self.a.get("inputs", []) if i in ds]
        self.varying = [str(v) for v in ds["input"].values] if "input" in ds.coords else self.inputs
        self.analysed = [o for o in self.a.get("analysed_outputs", []) if o in ds]
        self.scalar = [o for o in self.analysed if ds[o].dims == ("sample",)]
        self.sections: list[tuple[str, str, str]] = []  # (anchor, title, html)
        self.paper: list[PaperFigure] = []
        self.config = self._config()

    # -- provenance ----------------------------------------------------------------------------------------------
    def _config(self):
        from ..physics.params import preset
        from .errors import StudyError
        from .schema import parse_study

        try:
            study = parse_study(self.a.get("study_toml", ""))
        except (StudyError, ValueError):
            study = None
        if study is not None:
            return study.model.config() if study.model.is_gear else None
        return preset(self.a["preset"]) if self.a.get("preset") else None

    def counts(self) -> dict[str, int]:
        return status_counts(self.status)

    def unit(self, name: str) -> str:
        return str(self.ds[name].attrs.get("units", "")) if name in self.ds else ""

    def summary(self) -> str:
        a = self.a
        c = self.counts()
        design = a.get("design", "?")
        n_text = str(a.get("samples")) if design in ("sobol", "lhs", "mc", "morris") else "- (grid)"
        groups = a.get("groups") or []
        group_text = ""
        if groups:
            by: dict[str, list[str]] = {}
            for name, grp in zip(a.get("inputs", []), groups):
                by.setdefault(grp or name, []).append(name)
            group_text = "; ".join(f"{g} = {', '.join(v)}" for g, v in by.items())
        rows = [
            ("study", a.get("study_name", "")), ("design", design), ("base samples N", n_text),
            ("evaluated samples", f"{self.status.size} ({c['ok']} ok, {c['failed']} failed, {c['invalid']} invalid, "
                                  f"{c['pending']} pending)"),
            ("factors", ", ".join(a.get("factors", []))), ("groups", group_text or "-"),
            ("inputs", ", ".join(self.inputs)), ("analysed outputs", ", ".join(self.analysed)),
            ("seed", f"{a.get('seed')} (design {a.get('design_seed', '-')}, bootstrap {a.get('bootstrap_seed', '-')})"),
            ("model", a.get("model", "")), ("preset", a.get("preset") or "-"),
            ("gearuq", a.get("gearuq_version", "")), ("created", a.get("created", "")),
            ("finished", a.get("finished", "-")), ("study sha256", a.get("study_sha256", "")),
            ("archive", str(self.archive)),
            ("provenance", _Raw('<a href="#provenance">runs, versions, model parameters and the study file</a>')),
        ]
        out = ['<table class="kv"><tbody>' + "".join(
            f"<tr><th>{_e(k)}</th><td>{v if isinstance(v, _Raw) else _e(v)}</td></tr>" for k, v in rows)
               + "</tbody></table>"]
        notes = [n for n in str(a.get("analysis_notes", "")).split("\n") if n]
        if notes:
            out.append("<h3>Analysis notes</h3><ul>" + "".join(f"<li>{_e(n)}</li>" for n in notes) + "</ul>")
        if c["invalid"] or c["failed"]:
            out.append(f'<div class="note">{c["failed"]} failed and {c["invalid"]} invalid sample(s): see '
                       f'<a href="#not-ok">the table of samples that are not ok</a>. Invalid samples have finite, '
                       f'stored outputs of a questionable model state; they are drawn in the figures and marked '
                       f'as such.</div>')
        return "".join(out)

    def provenance(self) -> str:
        a = self.a
        out: list[str] = []
        runs = a.get("runs") or []
        if runs:
            keys = ["start", "end", "command", "scheduler", "workers", "samples_to_evaluate", "evaluated", "seconds",
                    "n_ok", "n_failed", "n_invalid"]
            out.append('<h3>Runs</h3><div class="wide">' + _table(keys, [[r.get(k, "") for k in keys] for r in runs])
                       + "</div>")
        versions = _json_attr(a.get("versions", "{}"))
        if isinstance(versions, dict) and versions:
            out.append("<h3>Versions</h3><p>" + " · ".join(f"{_e(k)} {_e(v)}" for k, v in sorted(versions.items()))
                       + f"</p><p>Platform: {_e(a.get('platform', ''))}</p>")
        params = _json_attr(a.get("model_parameters", "{}"))
        if isinstance(params, dict) and params:
            out.append(f"<details><summary>Fixed model parameters ({len(params)})</summary>"
                       + _table(["parameter", "value"], [(k, v) for k, v in sorted(params.items())]) + "</details>")
        options = _json_attr(a.get("model_options", "{}"))
        if isinstance(options, dict) and options:
            out.append("<h3>Model options</h3>" + _table(["option", "value"], sorted(options.items())))
        out.append("<h3>Study file</h3><pre>" + _e(a.get("study_toml", "")) + "</pre>")
        return "".join(out)

    # -- sensitivity -----------------------------------------------------------------------------------------------
    def sensitivity(self) -> str | None:
        ds, analysis = self.ds, self.a.get("analysis", "")
        units = {o: self.unit(o) for o in self.analysed}
        out: list[str] = []
        if analysis == "sobol" and "ST" in ds:
            level = float(self.a.get("confidence_level") or 0.95)
            level = float(ds["ST"].attrs.get("confidence_level", level))
            outputs = [str(o) for o in ds["output"].values]
            group_inputs = self._group_inputs()
            out.append(f"<p>Sobol' indices over the factors {', '.join(_e(f) for f in ds['factor'].values)}; "
                       f"intervals are {level:.0%} bootstrap percentile intervals (S1_low/S1_high, ST_low/ST_high); "
                       f"P(first) is the share of bootstrap resamples in which the factor has the largest ST. The "
                       f"convergence plots use the nested prefixes of the design (N/8 to N).</p>")
            self.say("sobol overview")
            out.append("<h3>Ranking at a glance</h3>" + self._glance(outputs, units))
            out.append(_figure_html(sobol_overview(ds, self.figs)))
            for o in outputs:
                self.say(f"sobol {o}")
                recs = sobol_figures(ds, self.figs, o, level)
                out.append(f'<h3 id="sobol-{_e(o)}">{_e(o)} [{_e(units.get(o) or "-")}]: '
                           f'{_e(ds[o].attrs.get("long_name", "") if o in ds else "")}</h3>')
                out.append(self._ranking_table(o, group_inputs))
                for key in ("indices", "s2", "convergence"):
                    if key in recs:
                        out.append(_figure_html(recs[key]))
            return "".join(out)
        if analysis == "morris" and "mu_star" in ds:
            out.append("<p>Morris screening on the unit cube: μ* is the mean absolute elementary effect (in the "
                       "output's unit per full range of the factor), σ the standard deviation of the effects.</p>")
            for o in [str(v) for v in ds["output"].values]:
                rows = []
                for f in ds["factor"].values:
                    sel = {"output": o, "factor": f}
                    rows.append([f, format_value(float(ds["mu_star"].sel(sel)), units.get(o, "")),
                                 format_value(float(ds["mu_star_conf"].sel(sel)), units.get(o, "")),
                                 format_value(float(ds["mu"].sel(sel)), units.get(o, "")),
                                 format_value(float(ds["sigma"].sel(sel)), units.get(o, ""))])
                rows.sort(key=lambda r: -float(ds["mu_star"].sel(output=o, factor=r[0])))
                out.append(f"<h3>{_e(o)}</h3>" + _table(["factor", "μ*", "± interval", "μ", "σ"], rows, "num"))
                out.append(_figure_html(morris_figure(ds, self.figs, o, units.get(o, ""))))
            return "".join(out)
        if "quantiles" in ds and "mean" in ds and "spearman" in ds:
            qs = [float(q) for q in ds["quantile"].values]
            rows = []
            for o in [str(v) for v in ds["output"].values]:
                q = ds["quantiles"].sel(output=o).values
                rows.append([o, format_value(float(ds["mean"].sel(output=o)), units.get(o, "")),
                             format_value(float(ds["std"].sel(output=o)), units.get(o, ""))]
                            + [format_value(float(v), units.get(o, "")) for v in q])
            out.append("<p>Moments and quantiles of each analysed output over the usable samples, and the "
                       "Spearman rank correlation with each input.</p>")
            out.append(_table(["output", "mean", "std"] + [f"q {p:g}" for p in qs], rows, "num"))
            for rec in moments_figures(ds, self.figs, units):
                out.append(_figure_html(rec))
            return "".join(out)
        return None

    def _glance(self, outputs: list[str], units: dict[str, str]) -> str:
        """One row per output: factors by decreasing ST, P(first) of the leader, and a warning on wide intervals."""
        ds = self.ds
        rows, noisy = [], []
        for o in outputs:
            st = np.asarray(ds["ST"].sel(output=o).values, dtype=float)
            if not np.isfinite(st).any():
                rows.append([o, "no indices (see the notes)", "", ""])
                continue
            order = np.argsort(-np.nan_to_num(st, nan=-np.inf))
            f = [str(ds["factor"].values[j]) for j in order]
            p1 = float(ds["rank_probability"].sel(output=o, factor=f[0]))
            rows.append([o, " > ".join(f"{name} ({st[j]:.2f})" for name, j in zip(f, order)), f"{f[0]}: {p1:.2f}",
                         f"{float(np.nansum(ds['S1'].sel(output=o).values)):.2f}"])
            hi = np.asarray(ds["ST_high"].sel(output=o).values, dtype=float)
            lo = np.asarray(ds["S1_low"].sel(output=o).values, dtype=float)
            if np.nanmax(hi) > 1.0 or np.nanmin(lo) < 0.0:
                noisy.append(o)
        text = _table(["output", "factors by total index ST", "P(first) of the leader", "sum of S1"], rows, "num")
        if noisy:
            text += (f'<div class="note">Intervals reaching outside [0, 1] ({_e(", ".join(noisy))}) show the '
                     f"estimator's sampling noise at this N (heavy-tailed outputs); the ranking is still settled "
                     f"where P(first) is close to 1. <code>gearuq run --extend</code> doubles N.</div>")
        return text

    def _group_inputs(self) -> dict[str, list[str]]:
        groups = self.a.get("groups") or []
        by: dict[str, list[str]] = {}
        for name, grp in zip(self.a.get("inputs", []), groups):
            by.setdefault(grp or name, []).append(name)
        return by

    def _ranking_table(self, output: str, group_inputs: dict[str, list[str]]) -> str:
        ds = self.ds
        st = np.asarray(ds["ST"].sel(output=output).values, dtype=float)
        order = np.argsort(-np.nan_to_num(st, nan=-np.inf))
        rows = []
        for rank, j in enumerate(order, start=1):
            f = str(ds["factor"].values[j])
            sel = {"output": output, "factor": f}
            v = {k: float(ds[k].sel(sel)) for k in ("S1", "S1_low", "S1_high", "ST", "ST_low", "ST_high",
                                                     "rank_probability")}
            rows.append([rank, f, ", ".join(group_inputs.get(f, [f])), f"{v['ST']:.3f}",
                         f"[{v['ST_low']:.3f}, {v['ST_high']:.3f}]", f"{v['S1']:.3f}",
                         f"[{v['S1_low']:.3f}, {v['S1_high']:.3f}]", f"{v['rank_probability']:.2f}"])
        s1sum = float(np.nansum(ds["S1"].sel(output=output).values))
        return (_table(["rank", "factor", "inputs", "ST", "ST interval", "S1", "S1 interval", "P(first)"], rows, "num")
                + f"<p>Sum of S1 = {s1sum:.3f} (1 − sum: share of the variance due to interactions).</p>")

    # -- samples -----------------------------------------------------------------------------------------------------
    def samples(self) -> str:
        ds = self.ds
        out: list[str] = []
        inputs = {name: np.asarray(ds[name].values, dtype=float) for name in self.varying if name in ds}
        input_units = {name: self.unit(name) for name in inputs}
        log_inputs = {name for name in inputs if "loguniform" in str(ds[name].attrs.get("distribution", ""))}
        finite_rows = {o: np.asarray(ds[o].values, dtype=float) for o in self.scalar}
        if self.a.get("design") == "grid" and inputs:
            out.append(self._grid_table(inputs, finite_rows))
        if not self.scalar:
            out.append("<p>No scalar analysed outputs to plot.</p>")
            return "".join(out)
        vector = [o for o in self.analysed if o not in self.scalar]
        out.append("<h3>Outputs against inputs</h3>")
        gallery: list[str] = []
        if vector:
            out.append(f"<p>Vector outputs not plotted here: {_e(', '.join(vector))}.</p>")
        for o, y in finite_rows.items():
            self.say(f"scatter {o}")
            if not inputs:
                break
            gallery.append(_figure_html(scatter_figure(self.figs, o, y, self.unit(o), inputs, input_units,
                                                       log_inputs, self.status.astype(np.int8))))
        out.append('<div class="gallery">' + "".join(gallery) + "</div>")
        self.say("histograms")
        out.append("<h3>Output distributions</h3>")
        out.append(_figure_html(histogram_figure(self.figs, finite_rows, {o: self.unit(o) for o in finite_rows},
                                                 self.status.astype(np.int8))))
        return "".join(out)

    def _grid_table(self, inputs: dict[str, np.ndarray], outputs: dict[str, np.ndarray]) -> str:
        cols = list(inputs) + list(outputs)
        values = {**inputs, **outputs}
        scales = {c: unit_scale(self.unit(c), values[c]) for c in cols}
        n_in = len(inputs)
        header = [f"{c} [{scales[c].label or '-'}]" for c in cols]
        header.insert(n_in, "status")
        rows = []
        for i in range(self.status.size):
            row = [f"{scales[c](values[c][i]).item():.4g}" for c in cols]
            row.insert(n_in, Status.meaning_of(self.status[i]))
            rows.append(row)
        return ("<h3>Grid</h3><p>Every sample of the grid with its scalar outputs (units as in the header).</p>"
                '<div class="wide">' + _table(header, rows, "num") + "</div>")

    def not_ok(self) -> str:
        bad = np.nonzero((self.status == Status.FAILED) | (self.status == Status.INVALID)
                         | (self.status == Status.PENDING))[0]
        if not bad.size:
            return "<p>Every sample is ok.</p>"
        errors = np.asarray(self.ds["error"].values, dtype=object)
        ins = {name: np.asarray(self.ds[name].values, dtype=float) for name in self.varying if name in self.ds}
        rows = []
        for i in bad[:MAX_BAD_ROWS]:
            rows.append([int(i), Status.meaning_of(self.status[i])]
                        + [format_value(float(v[i]), self.unit(n)) for n, v in ins.items()] + [str(errors[i])])
        more = f"<p>… and {bad.size - MAX_BAD_ROWS} more.</p>" if bad.size > MAX_BAD_ROWS else ""
        c = self.counts()
        return (f"<p>{c['failed']} failed, {c['invalid']} invalid and {c['pending']} pending of {self.status.size} "
                f"samples. Failed samples have no outputs; invalid ones have finite outputs from a questionable "
                f"model state (they are kept in the archive and drawn in the figures).</p>"
                + _table(["sample", "status"] + list(ins) + ["error"], rows) + more)

    # -- paper ----------------------------------------------------------------------------------------------------
    def paper_section(self) -> str:
        self.paper = paper_figures(self.ds, self.figs, self.config, seed=int(self.a.get("seed") or 0),
                                   progress=self.say)
        c = self.counts()
        out = ['<p>The figures of Mo, Wang et al. (2023) redrawn from this archive, each with the paper\'s claims '
               'beside it and our number next to each claim. Figs 1, 5 and 10 are computed by the physics layer at '
               'report time (they are not study outputs); the rest are study outputs. Verdicts: '
               + " ".join(_verdict_html(v) for v in VERDICTS[:-1]) + ".</p>"]
        if c["invalid"]:
            bad = [i for i in range(self.status.size) if self.status[i] == Status.INVALID]
            lab = "; ".join(f"Ra {float(self.ds['Ra'].values[i]):g} µm, N = "
                            f"{format_value(float(self.ds['meshing_count'].values[i]), '1', 3)}" for i in bad)
            out.append(f'<div class="note"><b>{c["invalid"]} invalid sample(s)</b> ({_e(lab)}): this grid uses '
                       f"the paper's linear mesh (contact_loss off), and the heavily worn rough samples put it in "
                       f"tension for part of the record (see the table of samples that are not ok). Their outputs "
                       f"are stored and finite, and they are shown in the figures (dashed lines, hollow markers, "
                       f"'(invalid)'); a real mesh would separate instead (set [model] contact_loss = true).</div>")
        rows = []
        for pf in self.paper:
            for cl in pf.claims:
                rows.append([_Raw(f'<a href="#{_e(_anchor(pf.key))}">{_e(cl.figure)}</a>'), cl.claim, cl.ours,
                             _Raw(_verdict_html(cl.verdict)), cl.note])
        out.append("<h3>Claims table</h3>" + _table(["figure", "paper's claim", "our number", "verdict",
                                                     "why / note"], rows))
        for pf in self.paper:
            claims = "".join(
                f'<div class="claim"><div><span class="who">Paper:</span> {_e(c.claim)}</div>'
                f'<div><span class="who">Ours:</span> {_e(c.ours)}</div><div>{_verdict_html(c.verdict)}'
                f'{" " + _e(c.note) if c.note else ""}</div></div>' for c in pf.claims)
            out.append(f'<h3 id="{_e(_anchor(pf.key))}">{_e(pf.heading)}</h3>'
                       + (f"<p>{_e(pf.text)}</p>" if pf.text else "")
                       + f'<div class="pair">{_figure_html(pf.record)}<div class="claims">{claims}</div></div>')
        return "".join(out)

    # -- page -------------------------------------------------------------------------------------------------------
    def build(self) -> str:
        self.say(f"study {self.a.get('study_name')!r}, {self.status.size} samples")
        self.sections.append(("summary", "Study summary", self.summary()))
        if is_paper_grid(self.ds):
            self.sections.append(("paper", "The paper's figures, claims and our numbers", self.paper_section()))
        sens = self.sensitivity()
        if sens is not None:
            self.sections.append(("sensitivity", "Sensitivity analysis", sens))
        self.sections.append(("samples", "Samples: outputs against inputs and distributions", self.samples()))
        self.sections.append(("not-ok", "Failed and invalid samples", self.not_ok()))
        self.sections.append(("provenance", "Provenance: runs, versions, model parameters, study file",
                              self.provenance()))
        name = self.a.get("study_name", "")
        toc = "".join(f'<li><a href="#{a}">{_e(t)}</a></li>' for a, t, _ in self.sections)
        body = "".join(f'<section id="{a}"><h2>{_e(t)}</h2>{h}</section>' for a, t, h in self.sections)
        when = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        from .. import __version__

        return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>gearuq report: {_e(name)}</title>
<link rel="icon" href="data:,">
<style>{CSS}</style>
<script>{SCRIPT_HEAD}</script>
</head>
<body>
<main>
<h1>gearuq report: study '{_e(name)}'</h1>
<p class="lead">{_e(self.a.get('design', ''))} design, {self.status.size} samples; archive
{_e(self.archive.name)}; report written {_e(when)} by gearuq {_e(__version__)}. Figures: PNG (click for SVG).</p>
<nav class="toc"><b>Contents</b><ol>{toc}</ol></nav>
{body}
<footer>Generated by <code>python -m gearuq report</code> from a read-only archive. {len(self.figs.records)} figures in
{FIGURES_DIR}/ (PNG and SVG); figures.json lists them with their axis labels.</footer>
</main>
<script>{SCRIPT_END}</script>
</body>
</html>
"""


def _anchor(key: str) -> str:
    return "paper-" + key.lower().replace(" ", "-")
