"""Convergence rounds of a Sobol' study: evaluate N, analyse, and double N while an index misses the target and
the budget allows.

``[analysis] target_halfwidth`` is the largest acceptable half-width of the interval of any S1 or ST (of every
analysed output); ``max_evaluations`` (deterministic: the same N on every machine) and ``max_wall_time`` (a guard:
a round starts only if it is predicted to end in time) are the budget. Each round doubles the base sample count
along the nested Saltelli/Sobol' design (the design of N is the first half of the design of 2N, so every evaluated
sample is reused: the same growth as ``run --extend``), and is recorded in the archive (``convergence_rounds``);
the reason the rounds stopped is ``convergence_stop``. The state of the rounds *is* the archive (its N, its
statuses, its analysis), so a killed run resumes mid-round with ``--resume``. Anchor: OpenTURNS'
``SobolSimulationAlgorithm`` stops on the index intervals the same way, with fresh blocks of samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .archive import now
from .schema import Study
from .sensitivity.verdicts import Verdict

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["Round", "Decision", "assess", "decide", "round_attributes", "round_message", "STOP_REASONS",
           "ANALYSIS_GROWTH"]

#: why the rounds stopped (``convergence_stop['reason']``)
STOP_REASONS = {
    "target": "target reached: every S1 and ST interval is within the target half-width",
    "evaluations": "evaluation budget: the next round would exceed [analysis] max_evaluations",
    "time": "time budget: the next round would end after [analysis] max_wall_time",
    "safety": "the next round would exceed [execution] max_evaluations",
    "fixed": "no budget declared: N as given (the verdicts say what N each index needs)",
    "no_indices": "no index could be computed",
    "reanalysed": "re-analysed by gearuq analyse (nothing evaluated); run --resume would double N under these settings",
}
#: the analysis of a doubled design costs about this many times that of the current one (measured: 2.0-2.4)
ANALYSIS_GROWTH = 2.4


@dataclass(frozen=True)
class Round:
    """The state of the indices after a round's analysis."""

    samples: int
    evaluations: int
    max_halfwidth: float  # over every S1 and ST of every analysed output (NaN when there is none)
    worst: str  # 'ST of roughness for vibration_max'
    converged: tuple[str, ...]  # outputs whose every index is converged
    open_indices: int  # indices not converged or noise
    noise: int  # indices that are noise

    @property
    def reached(self) -> bool:
        return self.open_indices == 0 and math.isfinite(self.max_halfwidth)

    def record(self, at: str, seconds: float) -> dict[str, Any]:
        return {"samples": self.samples, "evaluations": self.evaluations,
                "max_halfwidth": None if not math.isfinite(self.max_halfwidth) else round(self.max_halfwidth, 6),
                "worst": self.worst, "converged_outputs": list(self.converged), "open_indices": self.open_indices,
                "noise_indices": self.noise, "at": at, "run_seconds": round(seconds, 3)}


@dataclass(frozen=True)
class Decision:
    stop: bool
    reason: str  # a key of STOP_REASONS ('' when continuing)
    next_samples: int | None = None
    predicted_seconds: float | None = None


def assess(ds: xr.Dataset, samples: int, evaluations: int) -> Round:
    """The :class:`Round` of a Sobol' analysis (``ds``: the Dataset of :func:`~gearuq.study.sensitivity.analyse`)."""
    if "ST_halfwidth" not in ds:
        return Round(samples, evaluations, float("nan"), "", (), 0, 0)
    worst, where = -1.0, ""
    open_indices = noise = 0
    converged = []
    for o, out in enumerate(ds["output"].values):
        all_ok = True
        for k in ("S1", "ST"):
            hw = np.asarray(ds[f"{k}_halfwidth"].values[o], dtype=float)
            verdict = np.asarray(ds[f"{k}_verdict"].values[o])
            open_indices += int(np.sum((verdict == Verdict.NOT_CONVERGED) | (verdict == Verdict.NOISE)))
            noise += int(np.sum(verdict == Verdict.NOISE))
            all_ok &= bool(np.all((verdict == Verdict.CONVERGED) | (verdict == Verdict.UNDEFINED)))
            if np.isfinite(hw).any():
                j = int(np.nanargmax(hw))
                if hw[j] > worst:
                    worst, where = float(hw[j]), f"{k} of {ds['factor'].values[j]} for {out}"
        if all_ok:
            converged.append(str(out))
    return Round(samples, evaluations, worst if worst >= 0 else float("nan"), where, tuple(converged),
                 open_indices, noise)


def decide(study: Study, state: Round, *, elapsed: float, rate: float | None, analysis_seconds: float) -> Decision:
    """Whether to stop after ``state`` or double N (``elapsed``: seconds since the run started; ``rate``:
    evaluations per second measured in this run, None when unknown; ``analysis_seconds``: the last analysis)."""
    a = study.analysis
    if study.design != "sobol" or not a.has_budget:
        return Decision(True, "fixed")
    if not math.isfinite(state.max_halfwidth):
        return Decision(True, "no_indices")
    if state.reached:
        return Decision(True, "target")
    n_next = 2 * int(study.samples or 0)
    evaluations = study.with_samples(n_next).n_evaluations
    if a.max_evaluations is not None and evaluations > a.max_evaluations:
        return Decision(True, "evaluations", n_next)
    if evaluations > study.execution.max_evaluations:
        return Decision(True, "safety", n_next)
    predicted = None
    if rate and rate > 0:
        predicted = (evaluations - state.evaluations) / rate + ANALYSIS_GROWTH * analysis_seconds
    if a.max_wall_time is not None and (predicted is None or elapsed + predicted > a.max_wall_time):
        return Decision(True, "time", n_next, predicted)
    return Decision(False, "", n_next, predicted)


def round_attributes(previous: list[dict[str, Any]], study: Study, state: Round, decision: Decision,
                     seconds: float) -> dict[str, Any]:
    """The archive's record of the rounds: one entry per analysed N (a re-analysis at the same N replaces its
    entry), and why they stopped (or that they go on)."""
    rounds = [r for r in previous if r.get("samples") != state.samples]
    rounds.append(state.record(now(), seconds))
    stop = {"reason": decision.reason if decision.stop else "running",
            "text": STOP_REASONS.get(decision.reason, "") if decision.stop else
            f"doubling to N = {decision.next_samples}", "samples": state.samples, "evaluations": state.evaluations,
            "target_halfwidth": study.analysis.target_halfwidth, "max_evaluations": study.analysis.max_evaluations,
            "max_wall_time": study.analysis.max_wall_time, "at": now()}
    return {"convergence_rounds": sorted(rounds, key=lambda r: int(r["samples"])), "convergence_stop": stop}


def round_message(study: Study, state: Round, decision: Decision) -> str:
    """One progress line per round."""
    target = study.analysis.target_halfwidth
    head = (f"round N = {state.samples} ({state.evaluations} evaluations): largest half-width "
            f"{state.max_halfwidth:.3g} ({state.worst}), target {target:g}; "
            f"{len(state.converged)} of {len(study.outputs)} outputs converged")
    if not decision.stop:
        return head + f"; doubling to N = {decision.next_samples}"
    return head + f"; stopped: {STOP_REASONS[decision.reason]}"
