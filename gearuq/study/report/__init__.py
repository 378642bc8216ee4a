"""``gearuq report``: the HTML report of an archive, its figures, and the paper's figures with their claims.

* :mod:`.make`: :func:`make_report`, and the page put together from its sections;
* :mod:`.page` (the archive as the sections read it; summary, failed samples, provenance), :mod:`.analysis`,
  :mod:`.samples`, :mod:`.paper.section`: the sections;
* :mod:`.html`: escaping, tables and the page around the sections (``templates/report.css``);
* :mod:`.labels`: display units and names (no matplotlib);
* :mod:`.figures`: the one figure style and registry, and the study's figures;
* :mod:`.paper`: the paper's figures and claims (:mod:`.paper.claims` needs no matplotlib).

Importing this package loads no matplotlib.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["make_report"]


def make_report(archive: Path, out: Path | None = None, *, quiet: bool = False) -> Path:
    """Write the report of ``archive`` (see :func:`gearuq.study.report.make.make_report`); return its page."""
    from .make import make_report as make

    return make(archive, out, quiet=quiet)
