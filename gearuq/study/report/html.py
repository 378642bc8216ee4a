"""The HTML of the report: escaping, tables, figures, verdict badges, and the page around the sections.

The page needs no network and no external CSS or JavaScript: the stylesheet (``templates/report.css``, package
data) is inlined, and two small scripts mark the body with the number of images that loaded and of errors seen,
for headless checks.
"""

from __future__ import annotations

import html
import json
from collections.abc import Iterable
from importlib import resources
from typing import Any

from .figures.style import PNG_DPI, FigureRecord
from .paper.claims import VERDICTS

__all__ = ["escape", "Raw", "table", "figure_html", "verdict_html", "json_attr", "document", "DISPLAY_DPI"]

DISPLAY_DPI = 110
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


def escape(text: Any) -> str:
    return html.escape(str(text), quote=True)


class Raw(str):
    """HTML that is already escaped."""


def json_attr(value: Any) -> Any:
    """An archive attribute that may have been stored as JSON text, decoded."""
    if isinstance(value, str):
        try:
            return json.loads(value)
        except ValueError:
            return value
    return value


def table(header: Iterable[str], rows: Iterable[Iterable[Any]], cls: str = "") -> str:
    head = "".join(f"<th>{escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c if isinstance(c, Raw) else escape(c)}</td>" for c in r) + "</tr>"
                   for r in rows)
    return f'<table class="{cls}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def figure_html(rec: FigureRecord) -> str:
    return (f'<figure id="fig-{escape(rec.name)}"><a href="{escape(rec.svg)}" title="SVG version">'
            f'<img src="{escape(rec.png)}" alt="{escape(rec.title)}"{_size(rec)}></a>'
            f'<figcaption>{escape(rec.caption)} <a class="svg" href="{escape(rec.svg)}">SVG</a> · '
            f'<a class="svg" href="{escape(rec.png)}">PNG</a></figcaption></figure>')


def _size(rec: FigureRecord) -> str:
    """Display size: the 200 dpi PNG at about 110 px per inch (scaled down further by max-width: 100 %)."""
    if not rec.width:
        return ""
    scale = DISPLAY_DPI / PNG_DPI
    return f' width="{round(rec.width * scale)}" height="{round(rec.height * scale)}"'


def verdict_html(v: str) -> str:
    return f'<span class="verdict v{VERDICTS.index(v)}">{escape(v)}</span>'


def stylesheet() -> str:
    return resources.files("gearuq.study.report").joinpath("templates/report.css").read_text(encoding="utf-8")


def document(*, name: str, lead: str, sections: list[tuple[str, str, str]], footer: str) -> str:
    """The page: title, lead paragraph (HTML), contents, the sections (anchor, title, HTML) and a footer (HTML)."""
    toc = "".join(f'<li><a href="#{a}">{escape(t)}</a></li>' for a, t, _ in sections)
    body = "".join(f'<section id="{a}"><h2>{escape(t)}</h2>{h}</section>' for a, t, h in sections)
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>gearuq report: {escape(name)}</title>
<link rel="icon" href="data:,">
<style>
{stylesheet()}</style>
<script>{SCRIPT_HEAD}</script>
</head>
<body>
<main>
<h1>gearuq report: study '{escape(name)}'</h1>
<p class="lead">{lead}</p>
<nav class="toc"><b>Contents</b><ol>{toc}</ol></nav>
{body}
<footer>{footer}</footer>
</main>
<script>{SCRIPT_END}</script>
</body>
</html>
"""
