"""``gearuq plan``: what a run would cost before it starts.

Evaluations, chunks and workers from the study; the wall time from a short
timed pilot batch of the study's own design (evaluated here, in this process,
after one warm-up call that loads or compiles the kernels); the archive's size
from its variables.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass

import numpy as np

from .models import model_for
from .sampling import build_design, sample_seeds
from .schema import Study

__all__ = ["Plan", "plan_study"]

STARTUP_S = 2.0  # interpreter, imports, design
CLUSTER_S = 2.5  # LocalCluster start and warm-up of the workers
PARALLEL_EFFICIENCY = 0.9


@dataclass
class Plan:
    evaluations: int
    chunks: int
    chunk_size: int
    workers: int
    scheduler: str
    pilot_samples: int
    first_call_s: float
    per_sample_s: float
    evaluation_s: float
    analysis_s: float
    wall_s: float
    archive_bytes: int

    def lines(self) -> list[str]:
        mib = self.archive_bytes / 2**20
        return [
            f"evaluations      {self.evaluations} in {self.chunks} chunks of up to {self.chunk_size}",
            f"scheduler        {self.scheduler}, {self.workers} worker(s)",
            f"pilot batch      {self.pilot_samples} samples of the design, {1e3 * self.per_sample_s:.2f} ms per "
            f"sample on one core (first call, loading or compiling kernels: {self.first_call_s:.1f} s)",
            f"estimated time   {self.wall_s:.0f} s end to end (evaluation {self.evaluation_s:.0f} s, analysis "
            f"{self.analysis_s:.0f} s, start-up{' and cluster' if self.scheduler == 'local' else ''} "
            f"{self.wall_s - self.evaluation_s - self.analysis_s:.0f} s)",
            f"archive size     about {mib:.1f} MiB uncompressed (zarr compresses it further)",
        ]


def plan_study(study: Study, *, pilot: int = 16, workers: int | None = None, scheduler: str | None = None) -> Plan:
    """Estimate the cost of running ``study`` (runs a pilot batch of ``pilot`` samples in this process)."""
    design = build_design(study)
    n = len(design)
    sched = scheduler or study.execution.scheduler
    w = 1 if sched == "synchronous" else (workers or study.execution.workers or os.cpu_count() or 1)
    model = model_for(study)
    # pilot samples spread over the design, so that costly corners are represented
    take = np.unique(np.linspace(0, n - 1, min(pilot, n)).astype(int))
    inputs = {k: v[take] for k, v in design.values.items()}
    if model.seed_input is not None:
        inputs[model.seed_input] = sample_seeds(study, take)
    t0 = time.perf_counter()
    model.evaluate({k: v[:1] for k, v in inputs.items()})
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    outputs = model.evaluate(inputs).outputs
    per = (time.perf_counter() - t0) / len(take)
    evaluation = n * per / (w * (PARALLEL_EFFICIENCY if w > 1 else 1.0))
    analysis = 0.0
    if study.design == "sobol":
        analysis = len(study.outputs) * 0.3 * (study.analysis.resamples / 1000) * max((study.samples or 0) / 1024, 0.1)
    elif study.design == "morris":
        analysis = 0.1 * len(study.outputs)
    wall = STARTUP_S + (CLUSTER_S if sched == "local" else 0.0) + evaluation + analysis
    per_sample_values = sum(int(np.prod(v.shape[1:])) for v in outputs.values())
    per_sample_bytes = 8 * (per_sample_values + 2 * len(design.values) + 3) + 1 + 40  # + status, strings
    return Plan(n, math.ceil(n / study.execution.chunk_size), study.execution.chunk_size, w, sched, len(take),
                first, per, evaluation, analysis, wall, per_sample_bytes * n)
