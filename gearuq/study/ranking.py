"""The ranking of a Sobol' analysis as rows and notes: the one source of what ``show`` prints and ``report`` draws.

Per output: the factors by decreasing total index ST, each with ST and S1, their intervals at the study's
confidence level, their verdicts (converged, or the N they need, or noise), P(first) and the second opinion; then
notes: the sum of S1, whether the second opinion ranks as ST does, the output's convergence verdict, and the
indices outside [0, 1]. Every number has one format, three significant digits (:func:`fmt`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .factors import factor_inputs
from .sensitivity.verdicts import ASYMPTOTIC_SLOPES, Agreement, Verdict, level_text

__all__ = ["fmt", "level_text", "OutputRanking", "IndexRow", "ranking", "METHOD_NAMES", "verdict_text",
           "aligned", "rounds_lines"]

METHOD_NAMES = {"pawn": "PAWN", "cvm": "CvM"}
AGREEMENT_TEXT = {Agreement.SAME_ORDER: "ranks the factors in the same order as ST",
                  Agreement.COMPATIBLE: "differs from ST only on pairs that one of the two cannot separate",
                  Agreement.DIFFERENT: "ranks the factors DIFFERENTLY from ST (a pair separated by both, in opposite "
                                       "orders)",
                  Agreement.UNDEFINED: "could not be compared with ST"}


def fmt(v: float) -> str:
    """A number with three significant digits, trailing zeros kept (``1.07``, ``0.185``, ``0.00``, ``-0.00819``)."""
    if v is None or not np.isfinite(v):
        return "n/a"
    text = f"{float(v):#.3g}"
    return text[:-1] if text.endswith(".") else text


def verdict_text(code: int, needed: int, slope: float) -> str:
    v = Verdict(int(code))
    if v == Verdict.CONVERGED:
        return "converged"
    if v == Verdict.NOISE:
        return "noise"
    if v == Verdict.UNDEFINED:
        return "n/a"
    provisional = np.isfinite(slope) and not ASYMPTOTIC_SLOPES[0] <= slope <= ASYMPTOTIC_SLOPES[1]
    return f"needs N={needed}" + ("*" if provisional else "")


@dataclass
class IndexRow:
    rank: str
    factor: str
    inputs: list[str]
    st: float
    st_low: float
    st_high: float
    st_verdict: str
    s1: float
    s1_low: float
    s1_high: float
    s1_verdict: str
    p_first: float
    second: float = float("nan")
    second_low: float = float("nan")
    second_high: float = float("nan")

    def cells(self, second: bool) -> list[str]:
        """The row's cells as printed (an index that is noise is printed as 'noise', never as a value)."""
        st = "noise" if self.st_verdict == "noise" else fmt(self.st)
        s1 = "noise" if self.s1_verdict == "noise" else fmt(self.s1)
        out = [self.rank, self.factor, st, f"[{fmt(self.st_low)}, {fmt(self.st_high)}]", self.st_verdict, s1,
               f"[{fmt(self.s1_low)}, {fmt(self.s1_high)}]", self.s1_verdict, fmt(self.p_first)]
        if second:
            out += [fmt(self.second), f"[{fmt(self.second_low)}, {fmt(self.second_high)}]"]
        return out


@dataclass
class OutputRanking:
    output: str
    quantity: str  # 'log(vibration_max)'
    unit: str
    level: float
    base_samples: int
    blocks: int
    target: float
    rows: list[IndexRow]
    method: str  # second opinion: 'pawn', 'cvm' or ''
    notes: list[str] = field(default_factory=list)
    converged: bool = False

    @property
    def title(self) -> str:
        return (f"{self.output} [{self.unit or '-'}]: Sobol' indices of {self.quantity}, ranking by total index ST; "
                f"N = {self.base_samples} ({self.blocks} Saltelli blocks), {level_text(self.level)} bootstrap "
                f"percentile intervals, target half-width {fmt(self.target)}")

    def header(self) -> list[str]:
        pct = level_text(self.level)
        head = ["rank", "factor", "ST", f"ST interval ({pct})", "ST verdict", "S1", f"S1 interval ({pct})",
                "S1 verdict", "P(first)"]
        if self.method:
            head += [METHOD_NAMES[self.method], f"{METHOD_NAMES[self.method]} interval ({pct})"]
        return head

    def table(self) -> list[list[str]]:
        return [r.cells(bool(self.method)) for r in self.rows]


def _value(ds: Any, name: str, o: int, j: int | None = None) -> float:
    if name not in ds:
        return float("nan")
    v = ds[name].values[o] if j is None else ds[name].values[o, j]
    return float(v)


def ranking(ds: Any) -> list[OutputRanking]:
    """The ranking of every output of an archive's (or :func:`gearuq.analyse`'s) Sobol' analysis."""
    if "ST" not in ds or "factor" not in ds.dims:
        return []
    # the indices are small: read them all in one compute (each ``.values`` of a lazy archive variable is a dask
    # compute of its own, several hundred of them here); the per-sample and per-chunk records are not needed
    small = [k for k, v in ds.data_vars.items() if "sample" not in v.dims and "chunk" not in v.dims]
    ds = ds.assign(dict(ds[small].compute().data_vars))
    members = factor_inputs(ds) if "input" in ds.coords or ds.attrs.get("groups") else {}
    factors = [str(f) for f in ds["factor"].values]
    attrs = ds["ST"].attrs
    level = float(attrs.get("confidence_level", ds.attrs.get("confidence_level", 0.95)))
    target = float(attrs.get("target_halfwidth", 0.05))
    n_base = int(attrs.get("base_samples", ds.attrs.get("samples", 0)) or 0)
    method = str(ds["second_opinion"].attrs.get("method", "")) if "second_opinion" in ds else ""
    out = []
    for o, name in enumerate(str(x) for x in ds["output"].values):
        quantity = str(ds["quantity"].values[o]) if "quantity" in ds.coords else name
        unit = str(ds[name].attrs.get("units", "")) if name in ds else ""
        st = np.asarray(ds["ST"].values[o], dtype=float)
        st_v = np.asarray(ds["ST_verdict"].values[o]) if "ST_verdict" in ds else np.zeros(len(factors))
        noise = st_v == Verdict.NOISE
        order = sorted(range(len(factors)), key=lambda j: (bool(noise[j]), -np.nan_to_num(st[j], nan=-np.inf)))
        rows = []
        rank = 0
        for j in order:
            verdicts = {}
            for k in ("ST", "S1"):
                if f"{k}_verdict" in ds:
                    verdicts[k] = verdict_text(int(ds[f"{k}_verdict"].values[o, j]),
                                               int(ds[f"{k}_needed_samples"].values[o, j]),
                                               _value(ds, f"{k}_halfwidth_slope", o, j))
                else:
                    verdicts[k] = "n/a"
            if not noise[j]:
                rank += 1
            rows.append(IndexRow("-" if noise[j] else str(rank), factors[j], members.get(factors[j], [factors[j]]),
                                 st[j], _value(ds, "ST_low", o, j), _value(ds, "ST_high", o, j), verdicts["ST"],
                                 _value(ds, "S1", o, j), _value(ds, "S1_low", o, j), _value(ds, "S1_high", o, j),
                                 verdicts["S1"], _value(ds, "rank_probability", o, j),
                                 _value(ds, "second_opinion", o, j), _value(ds, "second_opinion_low", o, j),
                                 _value(ds, "second_opinion_high", o, j)))
        blocks = int(ds["blocks_analysed"].values[o]) if "blocks_analysed" in ds else 0
        r = OutputRanking(name, quantity, unit, level, n_base, blocks, target, rows,
                          method if method in METHOD_NAMES else "")
        r.notes, r.converged = _notes(ds, o, factors, r)
        out.append(r)
    return out


def _notes(ds: Any, o: int, factors: list[str], r: OutputRanking) -> tuple[list[str], bool]:
    notes = []
    if not np.isfinite(np.asarray(ds["ST"].values[o], dtype=float)).any():
        return ["no indices (see the notes of the analysis)"], False
    notes.append(f"sum of S1 = {fmt(float(np.nansum(ds['S1'].values[o])))} (1 - sum: the share of the variance due "
                 "to interactions)")
    if r.method and "second_opinion_agreement" in ds:  # gearuq.analyse without detail has the index, not this
        code = Agreement(int(ds["second_opinion_agreement"].values[o]))
        name = METHOD_NAMES[r.method]
        text = f"second opinion: {name} {AGREEMENT_TEXT[code]}"
        if r.method == "pawn" and "second_opinion_threshold" in ds:
            text += (f"; {name} values below {fmt(float(ds['second_opinion_threshold'].values[o]))} cannot be told "
                     "from zero")
        notes.append(text)
    worst_hw, worst_where, needed, provisional = -1.0, "", 0, False
    for k in ("S1", "ST"):
        if f"{k}_halfwidth" not in ds:
            continue
        for j, f in enumerate(factors):
            hw = float(ds[f"{k}_halfwidth"].values[o, j])
            if np.isfinite(hw) and hw > worst_hw:
                worst_hw, worst_where = hw, f"{k} of {f}"
            verdict = int(ds[f"{k}_verdict"].values[o, j])
            if verdict in (Verdict.NOT_CONVERGED, Verdict.NOISE):
                n = int(ds[f"{k}_needed_samples"].values[o, j])
                if n > needed:
                    slope = _value(ds, f"{k}_halfwidth_slope", o, j)
                    needed = n
                    provisional = bool(np.isfinite(slope) and not ASYMPTOTIC_SLOPES[0] <= slope <= ASYMPTOTIC_SLOPES[1])
    converged = needed == 0 and worst_hw >= 0
    if converged:
        notes.append(f"converged: every S1 and ST interval has a half-width <= {fmt(r.target)} (largest "
                     f"{fmt(worst_hw)}, {worst_where})")
    else:
        text = (f"not converged: largest half-width {fmt(worst_hw)} ({worst_where}) > {fmt(r.target)}; the N^-1/2 law "
                f"says N = {needed} would reach it")
        if provisional:
            text += " (* provisional: the half-width does not yet fall as N^-1/2 over the last nested designs)"
        notes.append(text)
    outside = []
    for row in r.rows:
        for k, v, lo, hi, label in (("ST", row.st, row.st_low, row.st_high, row.st_verdict),
                                    ("S1", row.s1, row.s1_low, row.s1_high, row.s1_verdict)):
            if np.isfinite(v) and (v > 1.0 or v < 0.0 or label == "noise"):
                side = "above 1" if v > 1.0 else "below 0"
                what = (f"{side}, noise: its interval lies outside [0, 1], not a result" if label == "noise" else
                        f"{side}: sampling noise at this N")
                outside.append(f"{k} of {row.factor} {fmt(v)} [{fmt(lo)}, {fmt(hi)}] ({what})")
    if outside:
        notes.append("outside [0, 1] (a true index is not): " + "; ".join(outside))
    return notes, converged


def aligned(rows: list[list[str]], indent: str = "  ") -> list[str]:
    """Rows of cells as text lines with aligned columns (numbers and intervals right-aligned)."""
    widths = [max(len(r[j]) for r in rows) for j in range(len(rows[0]))]
    lines = []
    for r in rows:
        cells = []
        for j, c in enumerate(r):
            right = j > 1 and (c[:1].isdigit() or c[:1] in "-[" or c == "n/a")
            cells.append(c.rjust(widths[j]) if right else c.ljust(widths[j]))
        lines.append((indent + "  ".join(cells)).rstrip())
    return lines


def rounds_lines(attrs: Any) -> list[str]:
    """The convergence rounds of an archive and why they stopped, one line each."""
    rounds = attrs.get("convergence_rounds") or []
    stop = attrs.get("convergence_stop") or {}
    if not rounds or not stop or stop.get("reason") == "fixed":
        return []
    target = stop.get("target_halfwidth")
    budget = [f"{stop['max_evaluations']} evaluations" if stop.get("max_evaluations") else "",
              f"{stop['max_wall_time']} s" if stop.get("max_wall_time") else ""]
    lines = [f"convergence rounds (target half-width {fmt(float(target)) if target is not None else '?'}, budget "
             f"{' and '.join(b for b in budget if b) or 'none'}):"]
    for r in rounds:
        hw = r.get("max_halfwidth")
        lines.append(f"  N = {r['samples']:>7} ({r['evaluations']:>8} evaluations): largest half-width "
                     f"{fmt(float(hw)) if hw is not None else 'n/a'} ({r.get('worst', '')}); converged: "
                     f"{', '.join(r.get('converged_outputs', [])) or 'none'}")
    lines.append(f"  stopped at N = {stop.get('samples')}: {stop.get('text', stop.get('reason'))}")
    return lines
