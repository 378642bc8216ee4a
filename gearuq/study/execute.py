"""Evaluating one chunk of a design, with failure isolation.

A chunk is evaluated in one vectorised call of the model; if the call raises,
every sample is retried alone, so one bad sample cannot sink its chunk.
Non-finite outputs mark their sample failed; samples the model itself flags
(the gear chain's mesh in tension with contact loss off) are marked invalid.
Nothing here writes files: results go back to the caller, which is the
archive's single writer. Where chunks run is :mod:`gearuq.study.schedulers`.
"""

from __future__ import annotations

import os
import socket
import sys
import time
import traceback
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .models import Model
from .status import Status

__all__ = ["ChunkResult", "evaluate_chunk", "worker_name"]


@dataclass
class ChunkResult:
    """Results of one chunk (arrays over the chunk's samples)."""

    index: NDArray[np.int64]
    outputs: dict[str, NDArray[np.float64]]
    status: NDArray[np.int8]
    error: list[str]
    wall_time: NDArray[np.float64]
    worker: str
    model_calls: int = 0


def worker_name() -> str:
    """``host:pid`` of this process, as recorded per sample."""
    return f"{socket.gethostname()}:{os.getpid()}"


def _nan_like(shapes: Mapping[str, tuple[int, ...]], n: int) -> dict[str, NDArray[np.float64]]:
    return {k: np.full((n,) + s, np.nan) for k, s in shapes.items()}


def evaluate_chunk(model: Model, index: NDArray[np.int64], inputs: Mapping[str, NDArray[np.float64]]) -> ChunkResult:
    """Evaluate one chunk; isolate failing samples by retrying them one at a time."""
    n = len(index)
    worker = worker_name()
    t0 = time.perf_counter()
    calls = 1
    try:
        evaluation = model.evaluate(inputs)
        outputs, reasons = evaluation.outputs, evaluation.invalid
        elapsed = time.perf_counter() - t0
        wall = np.full(n, elapsed / n)
        status = np.full(n, Status.OK, dtype=np.int8)
        error = [r or "" for r in reasons]
        for k, arr in outputs.items():
            bad = ~np.isfinite(arr.reshape(n, -1)).all(axis=1)
            for j in np.flatnonzero(bad):
                status[j] = Status.FAILED
                error[j] = error[j] or f"non-finite output {k!r}"
        # array operations, not a Python loop over samples (that cost 21 us per sample: 20 s of a 1M-evaluation run)
        invalid = np.fromiter(map(bool, reasons), dtype=bool, count=n)
        status[invalid & (status == Status.OK)] = Status.INVALID
        retry = np.flatnonzero(status == Status.FAILED).tolist() if n > 1 else []
    except Exception:  # noqa: BLE001 - the execution boundary: any model error becomes a recorded failure
        outputs, status, error, wall = None, np.full(n, Status.FAILED, dtype=np.int8), [""] * n, np.full(n, np.nan)
        retry = list(range(n)) if n > 1 else []
        if n == 1:
            error[0] = _short_traceback()
            wall[:] = time.perf_counter() - t0
    if retry:
        singles: dict[int, ChunkResult] = {}
        for i in retry:
            one = {k: v[i:i + 1] for k, v in inputs.items()}
            singles[i] = evaluate_chunk(model, index[i:i + 1], one)
            calls += singles[i].model_calls
        if outputs is None:
            template = next((r.outputs for r in singles.values() if r.status[0] != Status.FAILED), None)
            if template is None:
                template = next(iter(singles.values())).outputs
            outputs = _nan_like({k: v.shape[1:] for k, v in template.items()}, n)
        for i, r in singles.items():
            for k in outputs:
                if k in r.outputs:
                    outputs[k][i] = r.outputs[k][0]
            status[i], error[i], wall[i] = r.status[0], r.error[0], r.wall_time[0]
    if outputs is None:  # a single sample that failed: no shapes known; the writer fills NaN
        outputs = {}
    failed = status == Status.FAILED
    if failed.any():
        for arr in outputs.values():
            arr[failed] = np.nan
    return ChunkResult(np.asarray(index), outputs, status, error, wall, worker, calls)


def _short_traceback() -> str:
    """'ExceptionType: message (at file:line in function)' of the exception being handled."""
    etype, value, tb = sys.exc_info()
    where = ""
    if tb is not None:
        frame = traceback.extract_tb(tb)[-1]
        where = f" (at {os.path.basename(frame.filename)}:{frame.lineno} in {frame.name})"
    message = traceback.format_exception_only(etype, value)[-1].strip()
    return (message + where)[:2000]
