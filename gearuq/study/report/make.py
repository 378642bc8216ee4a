"""``gearuq report``: a self-contained HTML report of an archive, with its figures as PNG and SVG.

The page (``index.html``) needs no network and no external CSS or JavaScript; the images sit in ``figures/``
beside it (PNG at print resolution, SVG with dense point clouds rasterised). ``figures.json`` lists every figure
with its axis labels, and for the paper's grid ``claims.md`` holds the claims table.

Contents: study summary and provenance; the sensitivity analysis (Sobol' indices with bootstrap intervals,
ranking and probability of ranking first, S2, convergence; Morris mu* against sigma; quantiles and Spearman
correlations); every analysed output against every input and its histogram; the failed and invalid samples with
their errors; and, for the paper's grid study, the paper's figures with its claims and our numbers
(:mod:`gearuq.study.report.paper`). The archive is opened read-only and never written.
"""

from __future__ import annotations

import datetime as _dt
import json
import sys
from pathlib import Path

from ..archive import Archive
from ..errors import ArchiveError
from . import analysis, samples
from .figures.style import FigureSet, style
from .html import document
from .html import escape as _e
from .page import Page, not_ok, provenance, summary
from .paper import section as paper_section
from .paper.figure import PaperFigure
from .paper.grid import is_paper_grid
from .paper.section import claims_markdown

__all__ = ["make_report", "render", "FIGURES_DIR"]

FIGURES_DIR = "figures"


def make_report(archive: Path, out: Path | None = None, *, quiet: bool = False) -> Path:
    """Write the report of `archive` into `out` (default: `report/NAME/` beside the archive `NAME.zarr`); a
    damaged archive raises :class:`~gearuq.study.errors.ArchiveCorrupt` with what ``verify`` finds."""
    try:
        return _make_report(archive, out, quiet=quiet)
    except ArchiveError:
        raise
    except Exception as err:
        from ..verify import damage

        found = damage(archive, err)
        if found is None:
            raise
        raise found from None


def _make_report(archive: Path, out: Path | None = None, *, quiet: bool = False) -> Path:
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
        page = Page(ds, archive, figs, say)
        body, paper = render(page)
    index = out / "index.html"
    index.write_text(body, encoding="utf-8")
    (out / "figures.json").write_text(json.dumps([r.__dict__ for r in figs.records], indent=1, ensure_ascii=False),
                                      encoding="utf-8")
    if paper:
        (out / "claims.md").write_text(claims_markdown(paper, ds.attrs.get("study_name", "")), encoding="utf-8")
    elif (out / "claims.md").exists():
        (out / "claims.md").unlink()
    say(f"{len(figs.records)} figures -> {index}")
    say(f"not verified: `python -m gearuq verify {archive}` checks every hash, the design and the indices")
    return index


def render(page: Page) -> tuple[str, list[PaperFigure]]:
    """The HTML of the whole page (its figures are saved as they are drawn), and the paper's figures (if any)."""
    from ... import __version__

    a = page.a
    page.say(f"study {a.get('study_name')!r}, {page.status.size} samples")
    sections = [("summary", "Study summary", summary(page))]
    paper: list[PaperFigure] = []
    if is_paper_grid(page.ds) and page.config is not None:
        html, paper = paper_section.section(page)
        sections.append(("paper", "The paper's figures, claims and our numbers", html))
    sens = analysis.section(page)
    if sens is not None:
        sections.append(("sensitivity", "Sensitivity analysis", sens))
    sections.append(("samples", "Samples: outputs against inputs and distributions", samples.section(page)))
    sections.append(("not-ok", "Failed and invalid samples", not_ok(page)))
    sections.append(("provenance", "Provenance: runs, versions, model parameters, study file", provenance(page)))
    when = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    lead = (f"{_e(a.get('design', ''))} design, {page.status.size} samples; archive\n{_e(page.archive.name)}; report "
            f"written {_e(when)} by gearuq {_e(__version__)}. Figures: PNG (click for SVG).")
    footer = (f"Generated by <code>python -m gearuq report</code> from a read-only archive. {len(page.figs.records)} "
              f"figures in\n{FIGURES_DIR}/ (PNG and SVG); figures.json lists them with their axis labels.")
    return document(name=a.get("study_name", ""), lead=lead, sections=sections, footer=footer), paper
