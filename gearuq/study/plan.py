"""``gearuq plan``: what a run would cost before it starts.

Evaluations, chunks and workers from the study; the archive's size from the
model's description of its outputs; the wall time from a timed pilot of the
study's own design, evaluated here, in this process. The pilot is a batch of
samples spread over a small design of the same study (never the whole design,
whatever its size), timed again and again after one warm-up call that loads or
compiles the kernels: the estimate is the fastest batch, each batch timed by
its CPU time (or its wall time, when shorter), so that neither a busy moment
nor other processes sharing the machine move it (on a shared machine the other
batches are slowed by what else runs): it is the cost on a core of its own, and
a run on a busy machine takes longer than the estimate. The gear chain is always piloted; a user model
(``[model] entry``) only when asked (``--pilot``), because piloting runs its code.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import UsageError
from .models import model_for
from .sampling import Design, build_design, sample_seeds
from .schedulers import MAX_WORKERS, Patience, check_scheduler
from .schema import SCHEDULER_WORDS, Study

__all__ = ["Plan", "plan_study", "pilot_design", "suggested_chunk"]

STARTUP_S = 1.5  # interpreter, imports
# The costs that grow with the study, measured on the 2-core machine of the project (benchmarks/scale.py: 131,072
# and 1,048,576 evaluations of a cheap model, so that only the study layer is timed):
DESIGN_S_PER_EVALUATION = 5.9e-6  # the design and the archive's template (setup: 2.2 s at 131,072, 7.6 s at 1M)
WRITE_S_PER_EVALUATION = 5e-6  # the evaluation phase beyond the model: results' transfer, archive writes, hashes
WRITE_S_PER_CHUNK = 0.04  # ... and per chunk (a task's round trip; a dozen zarr chunk files, each put atomically)
CLUSTER_S = 2.5  # LocalCluster start and warm-up of the workers (once per run: the rounds share it)
ANALYSIS_S = 1.0  # one analysis' fixed cost (imports, the Dataset, the atomic commit)
SOBOL_S_PER_BLOCK = 1.2e-5  # per output and base sample at 1000 resamples (S1, ST, S2, convergence levels)
SECOND_OPINION_S_PER_BLOCK = 8.5e-5  # per output and block (at most SECOND_OPINION_MAX_BLOCKS), 200 resamples
TASK_SECONDS = (0.2, 60.0)  # a chunk's evaluation outside this range: plan suggests another chunk_size
PARALLEL_EFFICIENCY = 0.9
PILOT_SECONDS = 2.0  # timed batches until about this long (at least MIN_BATCHES of them)
BATCH_SECONDS = 1.0  # the longest timed batch, when the pilot's size is not given
MIN_BATCHES, MAX_BATCHES = 5, 40
PILOT_DESIGN_ROWS = 256  # the small design the pilot samples are spread over


@dataclass
class Plan:
    evaluations: int
    chunks: int
    chunk_size: int
    workers: int
    scheduler: str
    pilot_samples: int  # samples per timed batch (0: no pilot)
    first_call_s: float
    per_sample_s: float  # NaN without a pilot
    evaluation_s: float
    analysis_s: float
    wall_s: float
    archive_bytes: int
    batches: int = 0
    model: str = ""
    warnings: list[str] = field(default_factory=list)

    def lines(self) -> list[str]:
        mib = self.archive_bytes / 2**20
        out = [f"evaluations      {self.evaluations} in {self.chunks} chunks of up to {self.chunk_size}",
               f"scheduler        {self.scheduler}, {self.workers} worker(s)"]
        if self.pilot_samples:
            out += [f"pilot batch      {self.pilot_samples} samples of the design, timed {self.batches} times: "
                    f"{1e3 * self.per_sample_s:.3g} ms per sample on one core (fastest batch; first call, loading or "
                    f"compiling kernels: {self.first_call_s:.1f} s)",
                    f"estimated time   {self.wall_s:.0f} s end to end (evaluation {self.evaluation_s:.0f} s, analysis "
                    f"{self.analysis_s:.0f} s, start-up and design"
                    f"{' and cluster' if self.scheduler == 'local' else ''} "
                    f"{self.wall_s - self.evaluation_s - self.analysis_s:.0f} s)"]
        else:
            out += [f"pilot batch      none: the model is a user entry point ({self.model}); `plan --pilot` times it "
                    "(that imports and runs its code)",
                    "estimated time   unknown without a pilot"]
        out.append(f"archive size     about {mib:.1f} MiB uncompressed (zarr compresses it further)")
        return out


def pilot_design(study: Study, rows: int) -> tuple[Design, np.ndarray[Any, Any]]:
    """A small design of the same study (at most about :data:`PILOT_DESIGN_ROWS` rows, whatever the study's size)
    and the indices of ``rows`` samples spread over it."""
    if study.design == "grid":
        levels = [len(i.values or ()) for i in study.varying]
        n = math.prod(levels) if levels else 1
        flat = np.unique(np.linspace(0, n - 1, min(rows, n)).astype(np.int64))
        pos = np.array(np.unravel_index(flat, levels)).T.reshape(len(flat), len(levels)) if levels else \
            np.zeros((len(flat), 0), dtype=np.int64)
        values = {}
        j = 0
        for spec in study.inputs:
            if spec.is_constant and spec.distribution is not None:
                values[spec.name] = np.full(len(flat), float(spec.distribution.params["value"]))
                continue
            values[spec.name] = np.asarray(spec.values or (), dtype=float)[pos[:, j]]
            j += 1
        unit = pos / np.maximum(np.array(levels, dtype=float) - 1, 1.0) if levels else pos.astype(float)
        design = Design(unit, values, flat, np.full(len(flat), "", dtype=object))
        return design, np.arange(len(flat))
    samples = int(study.samples or 1)
    per = max(study.n_evaluations // max(samples, 1), 1)  # evaluations per base sample
    small = max(1, min(samples, PILOT_DESIGN_ROWS // per))
    if study.design == "sobol":
        small = 1 << max(small.bit_length() - 1, 0)
    design = build_design(study.with_samples(small) if small != samples else study)
    while len(design) < rows and small < samples:  # more pilot samples asked for than the small design has
        small = min(samples, small * 2)
        design = build_design(study.with_samples(small) if small != samples else study)
    n = len(design)
    return design, np.unique(np.linspace(0, n - 1, min(rows, n)).astype(np.int64))


def plan_study(study: Study, *, pilot: int | None = None, workers: int | None = None,
               scheduler: str | None = None) -> Plan:
    """Estimate the cost of running ``study``.

    ``pilot``: None (not asked: the gear chain is piloted, a user model is not), 0 (asked: batches of about 0.3 s),
    or the number of samples per timed batch. A scheduler address is checked (connected to) as ``run`` does.
    """
    warnings: list[str] = []
    sched = scheduler if scheduler is not None else study.execution.scheduler
    if workers is not None and not 1 <= workers <= MAX_WORKERS:
        raise UsageError(f"--workers {workers}: must be from 1 to {MAX_WORKERS}")
    if sched not in SCHEDULER_WORDS:
        sched = check_scheduler(sched, Patience.from_environment().connect)
    cores = os.cpu_count() or 1
    w = 1 if sched == "synchronous" else (workers or study.execution.workers or cores)
    effective = w
    if sched == "local" and w > cores:
        warnings.append(f"{w} local workers on {cores} cores: they share the cores, so the estimate is for {cores}")
        effective = cores
    model = model_for(study)
    n = study.n_evaluations
    chunk = study.execution.chunk_size
    run_model = study.model.entry is None or pilot is not None
    first = per = float("nan")
    batch = batches = 0
    evaluation = wall = float("nan")
    analysis = 0.0
    if study.design == "sobol":
        from .sensitivity.sobol import SECOND_OPINION_MAX_BLOCKS

        blocks = int(study.samples or 0)
        analysis = ANALYSIS_S + len(study.outputs) * SOBOL_S_PER_BLOCK * blocks * study.analysis.resamples / 1000
        if study.analysis.second_opinion != "none":
            analysis += len(study.outputs) * SECOND_OPINION_S_PER_BLOCK * min(blocks, SECOND_OPINION_MAX_BLOCKS)
    elif study.design == "morris":
        analysis = 0.1 * len(study.outputs)
    if run_model:
        first, per, batch, batches = _pilot(study, model, pilot or 0)
        evaluation = n * per / (effective * (PARALLEL_EFFICIENCY if effective > 1 else 1.0)) + \
            n * WRITE_S_PER_EVALUATION + math.ceil(n / chunk) * WRITE_S_PER_CHUNK
        wall = STARTUP_S + n * DESIGN_S_PER_EVALUATION + (CLUSTER_S if sched == "local" else 0.0) + evaluation + \
            analysis
        task = chunk * per
        if sched != "synchronous" and not TASK_SECONDS[0] <= task <= TASK_SECONDS[1] and per > 0:
            warnings.append(f"a chunk of {chunk} samples takes about {task:.3g} s: [execution] chunk_size = "
                            f"{suggested_chunk(per, n, effective)} gives tasks of about 1 s (Dask's cost per task "
                            f"is milliseconds; a lost worker costs its task)")
    coords = model.output_coords()
    per_sample_values = sum(int(np.prod([len(coords[d]) for d in v.dims])) for v in model.outputs().values())
    per_sample_bytes = 8 * (per_sample_values + 2 * len(study.inputs) + 3) + 1 + 40  # + status, strings
    return Plan(n, math.ceil(n / chunk), chunk, w, sched, batch, first, per, evaluation, analysis, wall,
                per_sample_bytes * n, batches, model.reference, warnings)


def suggested_chunk(per_sample_s: float, evaluations: int, workers: int) -> int:
    """A chunk size (a power of two, 16 to 65536) whose tasks take about a second on one core, with at least four
    chunks per worker when the study has that many samples: from the pilot's cost per sample."""
    size = 1 << max(4, min(16, int(round(math.log2(max(1.0 / max(per_sample_s, 1e-9), 1.0))))))
    while size > 16 and evaluations / size < 4 * workers:
        size //= 2
    return size


def _pilot(study: Study, model: Any, size: int) -> tuple[float, float, int, int]:
    """(first call [s], seconds per sample of the fastest batch, samples per batch, batches timed).

    ``size`` 0: batches of a chunk (the run evaluates chunks, and the time per sample depends on the batch), or of
    the largest power of two that takes at most :data:`BATCH_SECONDS` (from a probe batch of a few samples)."""
    rows = max(size, min(study.execution.chunk_size, PILOT_DESIGN_ROWS))
    design, spread = pilot_design(study, rows)

    def inputs_of(take: np.ndarray[Any, Any]) -> dict[str, np.ndarray[Any, Any]]:
        out = {k: v[take] for k, v in design.values.items()}
        if model.seed_input is not None:
            out[model.seed_input] = sample_seeds(study, take)
        return out

    def spread_over(k: int) -> np.ndarray[Any, Any]:
        return np.unique(np.linspace(0, len(design) - 1, max(1, min(k, len(design)))).astype(np.int64))

    t0 = time.perf_counter()
    model.evaluate(inputs_of(spread[:1]))
    first = time.perf_counter() - t0
    if size:
        take = spread_over(size)
    else:
        probe = spread_over(min(4, len(spread)))
        model.evaluate(inputs_of(probe))  # a first batch of several samples may still compile
        t0 = time.perf_counter()
        model.evaluate(inputs_of(probe))
        each = max((time.perf_counter() - t0) / len(probe), 1e-7)
        # a chunk, when one takes at most BATCH_SECONDS: the time per sample depends on the batch's size, so the
        # size must not follow the probe's noise (a power of two below that time otherwise)
        if each * len(spread) <= 4 * BATCH_SECONDS:  # far from the probe's noise: the whole chunk
            take = spread
        else:
            fits = max(len(probe), int(BATCH_SECONDS / each))
            take = spread_over(1 << (fits.bit_length() - 1))
    times: list[float] = []
    started = time.perf_counter()
    while len(times) < MIN_BATCHES or (time.perf_counter() - started < PILOT_SECONDS and len(times) < MAX_BATCHES):
        t0, c0 = time.perf_counter(), time.process_time()
        model.evaluate(inputs_of(take))
        # the batch's cost on one core: its CPU time (what other processes take of the machine meanwhile does not
        # count), or its wall time when that is shorter (a model that computes on several threads)
        times.append(min(time.perf_counter() - t0, time.process_time() - c0))
    return first, min(times) / len(take), len(take), len(times)
