"""The analysis of a study's stored outputs: the rows, the design's analysis, the notes (pure: arrays in, a
Dataset out)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..schema import Study
from ..status import status_counts
from .other import moments, morris_indices
from .rows import usable_rows
from .sobol import sobol_indices

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["analyse", "AnalysisResult", "ANALYSIS_VARIABLES", "ANALYSIS_DIMS", "ANALYSIS_COORDS"]

#: Every variable the analysis may write into an archive; run replaces them, verify recomputes them.
ANALYSIS_VARIABLES = (
    "S1", "S1_conf", "S1_low", "S1_high", "ST", "ST_conf", "ST_low", "ST_high", "rank_probability",
    "order_probability", "S1_halfwidth", "ST_halfwidth", "S1_halfwidth_slope", "ST_halfwidth_slope", "S1_verdict",
    "ST_verdict", "S1_needed_samples", "ST_needed_samples", "blocks_analysed", "S2", "S2_conf", "S1_convergence",
    "ST_convergence", "S1_convergence_halfwidth", "ST_convergence_halfwidth", "convergence_base_samples",
    "convergence_blocks", "second_opinion", "second_opinion_low", "second_opinion_high",
    "second_opinion_order_probability", "second_opinion_threshold", "second_opinion_agreement", "mu", "mu_star",
    "sigma", "mu_star_conf", "mean", "std", "quantiles", "spearman")
#: Its dimensions and the coordinates that are not dimensions (written and replaced with it)
ANALYSIS_DIMS = ("output", "factor", "factor_b", "level", "quantile")
ANALYSIS_COORDS = ("quantity",)


@dataclass
class AnalysisResult:
    """The analysis as an xarray Dataset (``dataset``) and human-readable notes on what was done."""

    dataset: xr.Dataset
    notes: list[str] = field(default_factory=list)
    #: adds the second opinion to ``dataset`` when the analysis was made without it (None: nothing left to add)
    complete: Callable[[], None] | None = None


def analyse(study: Study, *, unit: NDArray[np.float64], block: NDArray[np.int64], status: NDArray[np.int8],
            outputs: dict[str, NDArray[np.float64]], inputs: dict[str, NDArray[np.float64]],
            second_opinion: bool = True) -> AnalysisResult:
    """Analyse the stored outputs of ``study`` (scalar outputs only); ``second_opinion=False`` skips it (the
    convergence rounds decide on the Sobol' intervals alone and add it to the last round)."""
    import xarray as xr

    notes: list[str] = []
    names = [n for n in study.outputs if n in outputs and outputs[n].ndim == 1]
    skipped = [n for n in study.outputs if n in outputs and outputs[n].ndim > 1]
    if skipped:
        notes.append(f"vector outputs stored but not analysed: {', '.join(skipped)}")
    n_total = status.size
    counts = status_counts(status)
    not_ok = n_total - counts["ok"]
    policy = study.analysis.on_failure
    if study.design == "grid" or not names:
        if not names:
            notes.append("no scalar outputs to analyse")
        return AnalysisResult(xr.Dataset(attrs={"analysis_notes": "\n".join(notes)}), notes)
    if not_ok and policy == "refuse":
        notes.append(f"analysis refused ([analysis] on_failure = 'refuse'): {counts['failed']} failed, "
                     f"{counts['invalid']} invalid, {counts['pending']} pending of {n_total} samples")
        return AnalysisResult(xr.Dataset(attrs={"analysis_notes": "\n".join(notes)}), notes)
    by_block = study.design in ("sobol", "morris")
    keep, kept, dropped = usable_rows(status, block, policy, by_block)
    unit_name = {"sobol": "Saltelli blocks", "morris": "trajectories"}.get(study.design, "samples")
    if dropped:
        why = f"{counts['failed']} failed, {counts['invalid']} invalid, {counts['pending']} pending sample(s)"
        extra = " (invalid samples kept: on_failure = 'keep_invalid')" if policy == "keep_invalid" else ""
        notes.append(f"dropped {dropped} of {kept + dropped} {unit_name} with {why}{extra}; analysed {kept}")
    elif policy == "keep_invalid" and counts["invalid"]:
        notes.append(f"{counts['invalid']} invalid sample(s) analysed as they are (on_failure = 'keep_invalid')")
    complete = None
    if study.design == "sobol":
        ds, complete = sobol_indices(study, names, outputs, keep, block, unit, notes,
                                     with_second_opinion=second_opinion)
        ds.attrs.update({"analysis": "sobol", "confidence_level": study.analysis.confidence_level,
                         "resamples": study.analysis.resamples, "blocks_analysed": kept})
    elif study.design == "morris":
        ds = morris_indices(study, names, outputs, keep, unit, notes)
    else:
        ds = moments(study, names, outputs, inputs, keep)
    ds.attrs["analysis_notes"] = "\n".join(notes)
    ds.attrs["analysis_rows"] = int(keep.sum())
    return AnalysisResult(ds, notes, complete)

