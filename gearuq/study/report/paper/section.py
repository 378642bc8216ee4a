"""The report's section on the paper: its figures redrawn, each with the paper's claims and our numbers, and the
claims table (also written as ``claims.md``)."""

from __future__ import annotations

from ...status import Status
from ..html import Raw as _Raw
from ..html import escape as _e
from ..html import figure_html as _figure_html
from ..html import table as _table
from ..html import verdict_html as _verdict_html
from ..labels import format_value
from ..page import Page
from .claims import VERDICTS
from .figure import PaperFigure
from .registry import paper_figures

__all__ = ["section", "claims_markdown"]


def section(p: Page) -> tuple[str, list[PaperFigure]]:
    """The paper's figures with their claims beside them, and the claims table; returns (HTML, the figures)."""
    if p.config is None:  # the paper's figures are of the gear chain; a user model has none
        return "", []
    paper = paper_figures(p.ds, p.figs, p.config, seed=int(p.a.get("seed") or 0), progress=p.say)
    c = p.counts
    out = ['<p>The figures of Mo, Wang et al. (2023) redrawn from this archive, each with the paper\'s claims '
           'beside it and our number next to each claim. Figs 1, 5 and 10 are computed by the physics layer at '
           'report time (they are not study outputs); the rest are study outputs. Verdicts: '
           + " ".join(_verdict_html(v) for v in VERDICTS[:-1]) + ".</p>"]
    if c["invalid"]:
        bad = [i for i in range(p.status.size) if p.status[i] == Status.INVALID]
        lab = "; ".join(f"Ra {float(p.ds['Ra'].values[i]):g} µm, N = "
                        f"{format_value(float(p.ds['meshing_count'].values[i]), '1', 3)}" for i in bad)
        out.append(f'<div class="note"><b>{c["invalid"]} invalid sample(s)</b> ({_e(lab)}): this grid uses '
                   f"the paper's linear mesh (contact_loss off), and the heavily worn rough samples put it in "
                   f"tension for part of the record (see the table of samples that are not ok). Their outputs "
                   f"are stored and finite, and they are shown in the figures (dashed lines, hollow markers, "
                   f"'(invalid)'); a real mesh would separate instead (set [model] contact_loss = true).</div>")
    rows = []
    for pf in paper:
        for cl in pf.claims:
            rows.append([_Raw(f'<a href="#{_e(_anchor(pf.key))}">{_e(cl.figure)}</a>'), cl.claim, cl.ours,
                         _Raw(_verdict_html(cl.verdict)), cl.note])
    out.append("<h3>Claims table</h3>" + _table(["figure", "paper's claim", "our number", "verdict",
                                                 "why / note"], rows))
    for pf in paper:
        claims = "".join(
            f'<div class="claim"><div><span class="who">Paper:</span> {_e(c.claim)}</div>'
            f'<div><span class="who">Ours:</span> {_e(c.ours)}</div><div>{_verdict_html(c.verdict)}'
            f'{" " + _e(c.note) if c.note else ""}</div></div>' for c in pf.claims)
        out.append(f'<h3 id="{_e(_anchor(pf.key))}">{_e(pf.heading)}</h3>'
                   + (f"<p>{_e(pf.text)}</p>" if pf.text else "")
                   + f'<div class="pair">{_figure_html(pf.record)}<div class="claims">{claims}</div></div>')
    return "".join(out), paper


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


def _anchor(key: str) -> str:
    return "paper-" + key.lower().replace(" ", "-")
