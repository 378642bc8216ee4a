"""The report's page: what every section reads from the archive (:class:`Page`), and the sections of the study
itself (summary, failed and invalid samples, provenance). The analysis, samples and paper sections have modules of
their own; :mod:`gearuq.study.report.make` puts them together."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ...physics.params import ModelConfig
from ..factors import declares_groups, dependence_lines, factor_inputs
from ..status import Status, status_counts
from .figures.style import FigureSet
from .html import Raw as _Raw
from .html import escape as _e
from .html import json_attr as _json_attr
from .html import table as _table
from .labels import format_value

__all__ = ["Page", "summary", "provenance", "not_ok", "MAX_BAD_ROWS"]

MAX_BAD_ROWS = 200


class Page:
    """The archive as the sections read it, where the figures go, and the progress callback."""

    def __init__(self, ds: Any, archive: Path, figs: FigureSet, say: Callable[[str], None]) -> None:
        self.ds = ds
        self.archive = archive
        self.figs = figs
        self.say = say
        self.a = ds.attrs
        self.status = np.asarray(ds["status"].values, dtype=int)
        self.counts = status_counts(self.status)
        self.inputs = [i for i in self.a.get("inputs", []) if i in ds]
        self.varying = [str(v) for v in ds["input"].values] if "input" in ds.coords else self.inputs
        self.analysed = [o for o in self.a.get("analysed_outputs", []) if o in ds]
        self.scalar = [o for o in self.analysed if ds[o].dims == ("sample",)]
        self.config = self._config()

    def _config(self) -> ModelConfig | None:
        """The gear chain's configuration of the study (for the paper's report-time figures), None for a user model."""
        from ...physics.params import preset
        from ..errors import StudyError
        from ..schema import parse_study

        try:
            study = parse_study(self.a.get("study_toml", ""))
        except (StudyError, ValueError):
            study = None
        if study is not None:
            return study.model.config() if study.model.is_gear else None
        return preset(self.a["preset"]) if self.a.get("preset") else None

    def unit(self, name: str) -> str:
        return str(self.ds[name].attrs.get("units", "")) if name in self.ds else ""


def summary(p: Page) -> str:
    """The study in one table, the analysis notes, and a note on failed and invalid samples."""
    a = p.a
    c = p.counts
    design = a.get("design", "?")
    n_text = str(a.get("samples")) if design in ("sobol", "lhs", "mc", "morris") else "- (grid)"
    group_text = ""
    if declares_groups(p.ds):
        group_text = "; ".join(f"{g} = {', '.join(v)}" for g, v in factor_inputs(p.ds).items())
    dependence = "; ".join(dependence_lines(p.ds))
    rows = [
        ("study", a.get("study_name", "")), ("design", design), ("base samples N", n_text),
        ("evaluated samples", f"{p.status.size} ({c['ok']} ok, {c['failed']} failed, {c['invalid']} invalid, "
                              f"{c['pending']} pending)"),
        ("factors", ", ".join(a.get("factors", []))), ("groups", group_text or "-"),
        ("dependent inputs", dependence or "none: every input independent"),
        ("inputs", ", ".join(p.inputs)), ("analysed outputs", ", ".join(p.analysed)),
        ("seed", f"{a.get('seed')} (design {a.get('design_seed', '-')}, bootstrap {a.get('bootstrap_seed', '-')})"),
        ("model", a.get("model", "")), ("preset", a.get("preset") or "-"),
        ("gearuq", a.get("gearuq_version", "")), ("created", a.get("created", "")),
        ("finished", a.get("finished", "-")), ("study sha256", a.get("study_sha256", "")),
        ("archive", str(p.archive)),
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


def provenance(p: Page) -> str:
    """The runs, versions, fixed model parameters and options, and the study file."""
    a = p.a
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


def not_ok(p: Page) -> str:
    """The samples that are not ok, with their inputs and errors."""
    bad = np.nonzero((p.status == Status.FAILED) | (p.status == Status.INVALID)
                     | (p.status == Status.PENDING))[0]
    if not bad.size:
        return "<p>Every sample is ok.</p>"
    errors = np.asarray(p.ds["error"].values, dtype=object)
    ins = {name: np.asarray(p.ds[name].values, dtype=float) for name in p.varying if name in p.ds}
    rows = []
    for i in bad[:MAX_BAD_ROWS]:
        rows.append([int(i), Status.meaning_of(p.status[i])]
                    + [format_value(float(v[i]), p.unit(n)) for n, v in ins.items()] + [str(errors[i])])
    more = f"<p>… and {bad.size - MAX_BAD_ROWS} more.</p>" if bad.size > MAX_BAD_ROWS else ""
    c = p.counts
    return (f"<p>{c['failed']} failed, {c['invalid']} invalid and {c['pending']} pending of {p.status.size} "
            f"samples. Failed samples have no outputs; invalid ones have finite outputs from a questionable "
            f"model state (they are kept in the archive and drawn in the figures).</p>"
            + _table(["sample", "status"] + list(ins) + ["error"], rows) + more)
