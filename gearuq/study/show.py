"""``gearuq show``: a readable summary of an archive (opened read-only)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from .archive import ANALYSIS_STATE, Archive
from .errors import ArchiveError, display_key
from .factors import declares_groups, dependence_lines, factor_inputs
from .ranking import aligned, fmt, level_text, ranking, rounds_lines
from .status import Status, status_counts

__all__ = ["show", "summary_lines"]


def _fmt(v: float, unit: str = "") -> str:
    text = fmt(v)
    return f"{text} {unit}".strip() if unit and unit != "1" and text != "n/a" else text


def summary_lines(path: Path) -> list[str]:
    arch = Archive.open(path)
    ds = arch.dataset()
    a = ds.attrs
    status = arch.read("status")  # not through dask: one task per chunk file
    counts = status_counts(status)
    design = a.get("design", "?")
    n_text = f", N = {a.get('samples')}" if design in ("sobol", "lhs", "mc", "morris") else ""
    lines = [f"study {a.get('study_name')!r}: design {design}{n_text}, {status.size} samples "
             f"({counts['ok']} ok, {counts['failed']} failed, {counts['invalid']} invalid, "
             f"{counts['pending']} pending)",
             f"archive {path} (gearuq {a.get('gearuq_version')}, preset {a.get('preset') or '-'}, model "
             f"{a.get('model')}, seed {a.get('seed')}, created {a.get('created')}, finished {a.get('finished', '-')})"]
    if declares_groups(ds):
        lines.append("groups: " + "; ".join(f"{g} = {', '.join(v)}" for g, v in factor_inputs(ds).items()))
    for line in dependence_lines(ds):
        lines.append(f"dependent inputs: {line}")
    notes = a.get("analysis_notes", "")
    for note in [n for n in notes.split("\n") if n]:
        lines.append(f"note: {note}")
    if a.get(ANALYSIS_STATE) == "writing":
        lines.append("note: the analysis was cut off while it was written; `run --resume` writes it again")
    bad = np.nonzero((status == Status.FAILED) | (status == Status.INVALID))[0]
    if bad.size:
        # whole (model error text may hold control characters)
        first = display_key(str(arch.read("error", slice(bad[0], bad[0] + 1))[0]))
        more = f" (and {bad.size - 1} more: `python -m gearuq report` lists them)" if bad.size > 1 else ""
        lines.append(f"not ok: {bad.size} sample(s), e.g. #{bad[0]}: {first}{more}")
    analysis = a.get("analysis", "")
    if analysis == "sobol" and "ST" in ds:
        lines += sobol_lines(ds)
    elif analysis == "morris" and "mu_star" in ds:
        for out in ds["output"].values:
            lines.append("")
            lines.append(f"{out}: Morris screening on the unit cube (mu* with its interval, sigma)")
            ms = ds["mu_star"].sel(output=out).values
            for rank, j in enumerate(np.argsort(-np.nan_to_num(ms, nan=-np.inf)), start=1):
                f = ds["factor"].values[j]
                sel = {"output": out, "factor": f}
                lines.append(f"  {rank}. {f:<16} mu* {_fmt(float(ds['mu_star'].sel(sel)))} "
                             f"+- {_fmt(float(ds['mu_star_conf'].sel(sel)))}   "
                             f"sigma {_fmt(float(ds['sigma'].sel(sel)))}")
    elif analysis in ("lhs", "mc") and "mean" in ds:
        qs = ds["quantile"].values
        for out in ds["output"].values:
            unit = ds[out].attrs.get("units", "") if out in ds else ""
            q = ds["quantiles"].sel(output=out).values
            lines.append("")
            lines.append(f"{out} [{unit}]: mean {_fmt(float(ds['mean'].sel(output=out)))}, "
                         f"std {_fmt(float(ds['std'].sel(output=out)))}; quantiles "
                         + ", ".join(f"{p:g}: {_fmt(v)}" for p, v in zip(qs, q, strict=True)))
            rho = ds["spearman"].sel(output=out)
            lines.append("  Spearman rank correlation: " + ", ".join(
                f"{i} {float(rho.sel(input=i)):+.2f}" for i in rho["input"].values))
    elif design == "grid":
        inputs = [i for i in a.get("inputs", []) if i in ds]
        outs = [o for o in a.get("analysed_outputs", []) if o in ds and ds[o].ndim == 1]
        lines.append("")
        head = "  ".join(f"{c:>14}" for c in inputs + outs + ["status"])
        lines.append(head)
        units = "  ".join(f"{'[' + ds[c].attrs.get('units', '') + ']':>14}" for c in inputs + outs) + f"  {'':>14}"
        lines.append(units)
        for i in range(status.size):
            row = [f"{float(ds[c].values[i]):>14.5g}" for c in inputs + outs] + [f"{Status.meaning_of(status[i]):>14}"]
            lines.append("  ".join(row))
    if analysis == "sobol":
        rounds = rounds_lines(a)
        if rounds:
            lines.append("")
            lines += rounds
    if a.get("extensions"):
        ext = a["extensions"] if isinstance(a["extensions"], list) else json.loads(a["extensions"])
        lines.append("")
        lines.append("extended: " + ", ".join(f"{e['from']} -> {e['to']} samples at {e['at']}" for e in ext))
    return lines


def sobol_lines(ds: Any) -> list[str]:
    """The ranking of every output: an aligned table per output, then its notes."""
    lines: list[str] = []
    for r in ranking(ds):
        lines.append("")
        lines.append(r.title)
        lines += aligned([r.header()] + r.table())
        lines += [f"  {note}" for note in r.notes]
    if lines:
        level = level_text(float(ds["ST"].attrs.get("confidence_level", 0.95)))
        lines.append("")
        lines.append(f"ST: total index (the ranking), S1: first-order index; intervals: {level} bootstrap percentile "
                     f"intervals; verdict: converged (half-width <= target), needs N=... (the N^-1/2 law; * "
                     f"provisional), noise (interval outside [0, 1]); P(first): share of resamples ranking the factor "
                     f"first")
    return lines


def show(path: Path, stream: TextIO) -> None:
    try:
        lines = summary_lines(Path(path))
    except ArchiveError:
        raise
    except Exception as err:  # a damaged archive can raise anything: say what verify finds (exit 4)
        from .verify import damage

        found = damage(path, err)
        if found is None:
            raise
        raise found from None
    for line in lines:
        print(line, file=stream)
    print(f"(not verified: `python -m gearuq verify {path}` checks every hash, the design and the indices)",
          file=stream)
