"""Running a study: design -> archive (create, resume or extend) -> evaluation in chunks -> analysis.

:func:`run_study` is the Python API behind ``python -m gearuq run``; it returns
the archive as an xarray Dataset.
"""

from __future__ import annotations

import errno
import os
import shutil
import time
import tomllib
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

import numpy as np
from numpy.typing import NDArray

from . import checkpoints
from .archive import Archive, archive_path, now, versions
from .convergence import Decision, assess, decide, round_attributes, round_message
from .errors import EXIT_INCOMPLETE, EXIT_OK, ArchiveCorrupt, ArchiveError, UsageError
from .execute import ChunkResult
from .lock import writer_lock
from .models import Model, model_for
from .progress import Progress
from .sampling import build_design, sample_seeds
from .schedulers import MAX_WORKERS, Patience, Session, Task, check_scheduler
from .schema import SCHEDULER_WORDS, Study, evaluation_hash, load_study
from .sensitivity import AnalysisResult, analyse_archive, archive_study, store_analysis
from .sensitivity.store import root_attributes, with_analysis
from .status import Status, status_counts
from .verify import verify_kept

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["run_study", "execute_study", "RunSummary", "load_study", "reanalyse", "check_workers"]


@dataclass
class RunSummary:
    """What a run did: archive path, counts of statuses, evaluations made, notes, exit status."""

    path: Path
    counts: dict[str, int]
    evaluated: int
    notes: list[str]
    seconds: float

    @property
    def exit_status(self) -> int:
        return EXIT_OK if self.counts.get("failed", 0) + self.counts.get("invalid", 0) == 0 else EXIT_INCOMPLETE


def _check_identity(arch: Archive, study: Study, force: bool) -> list[str]:
    """Refuse an archive made by another study (or gearuq version); accept one whose study differs only in
    [analysis] (re-analysed under the new settings, no sample evaluated again). Returns notes for the user."""
    attrs = arch.attrs
    notes: list[str] = []
    if attrs.get("study_sha256") != study.sha256:
        try:
            stored = evaluation_hash(tomllib.loads(str(attrs.get("study_toml", ""))))
        except tomllib.TOMLDecodeError:
            stored = ""
        if stored != study.evaluation_sha256:
            raise ArchiveError(
                f"{arch.path} was made by a study whose content differs from {study.path or 'this study'} "
                f"(sha256 {attrs.get('study_sha256', '?')[:12]}... vs {study.sha256[:12]}...) beyond [analysis]; "
                "refusing to mix them. Use another --out folder or study name, or --force to start over.")
        notes.append("only [analysis] differs from the study that made the archive: its samples are kept and "
                     "analysed under the new settings")
    ver = attrs.get("gearuq_version")
    from .. import __version__

    if ver != __version__ and not force:
        raise ArchiveError(f"{arch.path} was made by gearuq {ver}, this is {__version__}; results could differ. "
                           "Pass --force to continue anyway.")
    return notes


def _grow(arch: Archive, study: Study, samples: int, progress: Progress) -> Study:
    """Grow the archive to ``samples`` base samples of the nested Sobol' design, reusing every evaluated sample:
    the one extend path (``run --extend``, the convergence rounds, completing an extension that was cut off,
    idempotently). The stored design must be a prefix of the grown one."""
    grown = study.with_samples(samples)
    if grown.n_evaluations > study.execution.max_evaluations:
        raise ArchiveError(f"--extend to N = {samples} needs {grown.n_evaluations} evaluations, more than "
                           f"[execution] max_evaluations = {study.execution.max_evaluations}")
    design = build_design(grown)
    n_old = int(arch.attrs.get("n_samples") or arch.n_samples)  # a growth cut off may have resized the arrays
    for name in design.values:
        stored = arch.read(name, slice(0, min(n_old, len(design))))
        if not np.array_equal(stored, design.values[name][: stored.size]):
            raise ArchiveError(f"{arch.path}: the stored design is not a prefix of the design of N = {samples} "
                               f"(input {name!r} differs); cannot extend")
    arch.extend(grown, design)
    progress.message(f"extended {arch.path} to N = {grown.samples} ({len(design)} evaluations)")
    return grown


def run_study(
    study: Study | str | Path,
    *,
    out: str | Path = "results",
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    extend: bool = False,
    force: bool = False,
    quiet: bool = False,
    command: str = "",
    stream: TextIO | None = None,
    resume_or_start: bool = False,
) -> xr.Dataset:
    """Run (or resume, or extend) a study and return its archive as an xarray Dataset.

    Parameters
    ----------
    study : Study or path of a study file
    out : folder of the archive ``OUT/NAME.zarr`` (default ``results``)
    scheduler : 'local', 'synchronous' or a Dask scheduler address (default: the study's)
    workers : worker processes of the local cluster, 1 to 4096 (default: the study's, else one per core)
    resume : continue an interrupted run: evaluate only samples that are not yet ok or invalid (the archive must
        exist; the hashes of what it keeps are checked first)
    extend : double the base sample count of a sobol study, reusing every evaluated sample (an extension that was
        cut off is completed instead, to the N it asked for)
    force : replace an existing archive, or resume one made by another gearuq version
    quiet : no progress output
    resume_or_start : resume the archive if it exists, else start it
    """
    summary = execute_study(study, out=out, scheduler=scheduler, workers=workers, resume=resume, extend=extend,
                            force=force, quiet=quiet, command=command, stream=stream,
                            resume_or_start=resume_or_start)
    return Archive.open(summary.path).dataset()


def check_workers(workers: int | None, scheduler: str, say: Callable[[str], None]) -> None:
    """``workers`` must be 1..MAX_WORKERS; more local workers than cores is allowed, with a warning."""
    if workers is None:
        return
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= MAX_WORKERS:
        raise UsageError(f"--workers {workers!r}: must be an integer from 1 to {MAX_WORKERS}")
    cores = os.cpu_count() or 1
    if scheduler == "local" and workers > cores:
        say(f"warning: {workers} local workers on {cores} cores: they share the cores, so the run is no faster "
            f"than with {cores} (and each worker holds its own memory)")


def execute_study(study: Study | str | Path, *, out: str | Path = "results", scheduler: str | None = None,
                  workers: int | None = None, resume: bool = False, extend: bool = False, force: bool = False,
                  quiet: bool = False, command: str = "", stream: TextIO | None = None,
                  resume_or_start: bool = False) -> RunSummary:
    """As :func:`run_study`, returning a :class:`RunSummary` (used by the CLI).

    Every argument is checked before anything is written: the study, the scheduler (its address is connected to
    and asked what it is), the workers, the output folder, and whether the archive exists as the mode needs.
    """
    t_start = time.perf_counter()
    if not isinstance(study, Study):
        study = load_study(study)
    warn = Progress(0, False, stream).message
    sched = scheduler if scheduler is not None else study.execution.scheduler
    check_workers(workers if workers is not None else study.execution.workers, sched, warn)
    if sched not in SCHEDULER_WORDS:
        sched = check_scheduler(sched, Patience.from_environment().connect)
    path = archive_path(study, out)
    out_dir = Path(out)
    if out_dir.exists() and not out_dir.is_dir():
        raise UsageError(f"--out {out}: is a file, not a folder")
    for folder in (out_dir.resolve(), *out_dir.resolve().parents):
        if (folder / "zarr.json").is_file():
            raise UsageError(f"--out {out} is inside the archive {folder}; archives are never written into")
    if not path.exists():
        if resume and not resume_or_start:
            raise UsageError(f"--resume: there is no archive to resume at {path} (check --out and [study] name; "
                             "--resume-or-start starts it when it does not exist)")
        if extend:
            raise UsageError(f"--extend: there is no archive to extend at {path}; run the study first")
    elif not (resume or extend or force or resume_or_start):
        raise ArchiveError(f"{path} already exists; use --resume to continue it, --extend to grow it, "
                           "or --force to replace it")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        with writer_lock(path) as taken_over:
            if taken_over and not quiet:
                warn(f"note: {taken_over}")
            return _execute(study, path, t_start, scheduler=sched, workers=workers,
                            resume=resume or resume_or_start, extend=extend, force=force, quiet=quiet,
                            command=command, stream=stream)
    except OSError as err:
        raise UsageError(environment_message(err, path)) from err


def environment_message(err: OSError, path: Path) -> str:
    """One line naming the path and the cause of an error of the file system (ENOSPC, read-only, ...)."""
    where = err.filename or path
    cause = err.strerror or str(err) or type(err).__name__
    if err.errno == errno.ENOSPC:
        return (f"cannot write {where}: {cause}; the archive is consistent: free some space, then continue with "
                "--resume")
    if err.errno in (errno.EROFS, errno.EACCES, errno.EPERM):
        return f"cannot write {where}: {cause}; choose a writable --out folder"
    return f"{where}: {cause}"


def _execute(study: Study, path: Path, t_start: float, *, scheduler: str, workers: int | None, resume: bool,
             extend: bool, force: bool, quiet: bool, command: str, stream: TextIO | None) -> RunSummary:
    checkpoints.reached("run_start", path)
    progress = Progress(0, quiet, stream)
    model = model_for(study)
    notes: list[str] = []
    if extend and study.design != "sobol":
        raise ArchiveError(f"--extend applies to design 'sobol' (doubling N); this study is {study.design!r}")
    sched = scheduler
    n_workers = workers or study.execution.workers
    actual_workers = 1 if sched == "synchronous" else (n_workers or (os.cpu_count() or 1) if sched == "local"
                                                       else n_workers or 0)
    run_record: dict[str, Any] = {"start": now(), "command": command, "scheduler": sched, "workers": actual_workers,
                                  "samples_to_evaluate": 0}
    marker = {"run_in_progress": {"start": run_record["start"], "command": command}}
    arch: Archive
    if path.exists() and not (force and not (resume or extend)):
        arch = Archive.open(path, read_only=False)
        notes += _check_identity(arch, study, force)
        kept = verify_kept(arch)
        if kept:
            shown = "; ".join(str(m) for m in kept[:3]) + (f"; ... ({len(kept)} in all)" if len(kept) > 3 else "")
            raise ArchiveCorrupt(f"{path} is damaged (what it keeps does not match its hashes, its design or its "
                                 f"analysis), so it is not used: {shown}. `python -m gearuq verify {path}` lists "
                                 "everything; --force starts over")
        arch.put_attrs(marker)
        attrs = arch.attrs
        current = int(attrs.get("samples") or study.samples or 0)
        if study.samples is not None and current and current != study.samples:
            study = study.with_samples(current)
        cut_off = int(attrs.get("extending_to") or 0)
        target = cut_off or (current * 2 if extend else 0)
        if target:
            if cut_off:
                progress.message(f"completing the extension to N = {cut_off} that was cut off"
                                 + ("; run --extend again to double N further" if extend else ""))
            study = _grow(arch, study, target, progress)
    else:
        if path.exists():  # --force without --resume or --extend
            shutil.rmtree(path)
        arch = Archive.create(path, study, build_design(study), model, command=command, attrs=marker)
        if force:
            progress.message(f"replaced {path}")
    checkpoints.reached("archive_ready", path)
    timing: dict[str, float] = {"setup": time.perf_counter() - t_start}
    evaluated = 0
    eval_seconds = 0.0
    # one scheduler session for every round (started when a round first has work), closed on every way out
    session = Session(sched, n_workers)
    try:
        while True:
            work = _evaluate(arch, study, model, session, actual_workers, path, quiet, stream, run_record, timing)
            evaluated += work.evaluated
            eval_seconds += work.seconds
            t_an = time.perf_counter()
            checkpoints.reached("analysis", path)
            result = analyse_archive(arch, study, second_opinion=False, store=False)
            analysis_s = time.perf_counter() - t_an
            state = assess(result.dataset, int(study.samples or 0), arch.n_samples)
            rate = evaluated / eval_seconds if eval_seconds > 0 and evaluated else _stored_rate(arch, actual_workers)
            decision = decide(study, state, elapsed=time.perf_counter() - t_start, rate=rate,
                              analysis_seconds=analysis_s)
            if decision.stop and result.complete is not None:
                result.complete()  # the second opinion, on the final design only
            attrs = root_attributes(study, result)
            if study.design == "sobol":
                attrs.update(round_attributes(arch.attrs.get("convergence_rounds", []), study, state, decision,
                                              time.perf_counter() - t_start))
            store_analysis(arch, result.dataset, attrs)
            checkpoints.reached("analysis_written", path)
            timing["analysis"] = timing.get("analysis", 0.0) + time.perf_counter() - t_an
            if study.design == "sobol" and study.analysis.has_budget:
                progress.message(round_message(study, state, decision))
            if decision.stop:
                break
            study = _grow(arch, study, int(decision.next_samples or 0), progress)
            checkpoints.reached("archive_ready", path)
    except KeyboardInterrupt:
        progress.message(f"\ninterrupted; the archive is consistent: continue with --resume ({path})")
        run_record.update({"end": now(), "evaluated": evaluated + int(run_record.pop("evaluating", 0)),
                           "interrupted": True})
        # run_in_progress stays: the run was cut off, its analysis and counts may predate it (verify says so)
        run_record["cluster_starts"] = session.starts
        arch.put_attrs({"runs": list(arch.attrs.get("runs", [])) + [run_record]})
        raise
    finally:
        session.close()
    notes += result.notes
    status = arch.read("status")
    counts = status_counts(status)
    run_record.update({"end": now(), "evaluated": evaluated, "seconds": round(time.perf_counter() - t_start, 3),
                       "timing": {k: round(v, 4) for k, v in timing.items()}, "cluster_starts": session.starts,
                       **{f"n_{k}": v for k, v in counts.items()}})
    runs = list(arch.attrs.get("runs", [])) + [run_record]
    arch.put_attrs({"runs": runs, "finished": now(), "status_counts": counts, "versions_last_run": versions(),
                    "run_in_progress": {}})
    checkpoints.reached("run_end", path)
    return RunSummary(path, counts, evaluated, notes, time.perf_counter() - t_start)


@dataclass
class _Work:
    evaluated: int
    seconds: float


def _evaluate(arch: Archive, study: Study, model: Model, session: Session, actual_workers: int, path: Path,
              quiet: bool, stream: TextIO | None, run_record: dict[str, Any], timing: dict[str, float]) -> _Work:
    """Evaluate every pending or failed sample of the archive (the design as stored: extensions included)."""
    n = arch.n_samples
    status = arch.read("status")
    todo = np.nonzero((status == Status.PENDING) | (status == Status.FAILED))[0]
    size = arch.chunk_size
    chunks = np.unique(todo // size)
    tasks = _tasks(arch, study, model, todo, chunks)
    run_record["samples_to_evaluate"] = int(run_record.get("samples_to_evaluate", 0)) + int(todo.size)
    if not todo.size:
        return _Work(0, 0.0)
    sched = session.scheduler
    progress = Progress(int(todo.size), quiet, stream, workers=actual_workers if sched != "synchronous" else 1)
    where = f"local, {actual_workers} workers" if sched == "local" else sched
    progress.message(f"{study.name}: {todo.size} of {n} samples to evaluate in {len(chunks)} chunks "
                     f"({where}) -> {path}")
    evaluated = 0
    compute = write = 0.0
    round_timing: dict[str, float] = {}
    t_eval = time.perf_counter()
    try:
        for task, result in session.run(model, tasks, round_timing):
            t_w = time.perf_counter()
            _write_result(arch, task, result)
            write += time.perf_counter() - t_w
            compute += float(np.nansum(result.wall_time))
            evaluated += len(task.index)
            progress.update(len(task.index))
    except KeyboardInterrupt:
        run_record["evaluating"] = evaluated  # this round's, for the run record written by the caller
        raise
    seconds = time.perf_counter() - t_eval - round_timing.get("cluster_start", 0.0)
    for key, value in (("cluster_start", round_timing.get("cluster_start", 0.0)), ("evaluation", seconds),
                       ("model_compute", compute), ("archive_writes", write)):  # summed over the rounds
        if key != "cluster_start" or key in round_timing:
            timing[key] = timing.get(key, 0.0) + value
    return _Work(evaluated, seconds)


def _tasks(arch: Archive, study: Study, model: Model, todo: NDArray[np.intp], chunks: NDArray[np.intp]
           ) -> Iterator[Task]:
    """The chunks' tasks (their samples still to evaluate, with their inputs), each read from the archive when the
    scheduler asks for it: only the chunks in flight are held in memory."""
    size, n = arch.chunk_size, arch.n_samples
    names_in = arch.input_names()
    for chunk in chunks:
        sl = slice(int(chunk) * size, min((int(chunk) + 1) * size, n))
        lo, hi = np.searchsorted(todo, [sl.start, sl.stop])
        idx = todo[lo:hi]
        local = idx - sl.start
        inputs = {name: np.asarray(arch.read(name, sl)[local], dtype=float) for name in names_in}
        if model.seed_input is not None:
            inputs[model.seed_input] = sample_seeds(study, idx)
        yield Task(int(chunk), idx, inputs)


def _stored_rate(arch: Archive, workers: int) -> float | None:
    """Evaluations per second from the archive's per-sample wall times (when this run evaluated nothing)."""
    wall = np.asarray(arch.read("wall_time"), dtype=float)
    wall = wall[np.isfinite(wall) & (wall > 0)]
    return float(max(workers, 1) / wall.mean()) if wall.size else None


def _write_result(arch: Archive, task: Task, result: ChunkResult) -> None:
    """Merge a chunk result into the stored chunk (other samples of the chunk keep their values) and write it."""
    size = arch.chunk_size
    n = arch.n_samples
    sl = slice(task.chunk * size, min((task.chunk + 1) * size, n))
    m = sl.stop - sl.start
    local = task.index - sl.start
    full = len(local) == m
    values: dict[str, Any] = {}
    for name in arch.output_names():
        stored = None if full else arch.read(name, sl)
        shape = arch.shape(name)[1:]
        arr = np.full((m,) + shape, np.nan) if stored is None else np.array(stored, dtype=float)
        if name in result.outputs:
            arr[local] = result.outputs[name]
        else:
            arr[local] = np.nan
        values[name] = arr
    for name, new, fill in (("status", result.status, 0), ("error", np.array(result.error, dtype=object), ""),
                            ("wall_time", result.wall_time, np.nan),
                            ("worker", np.array([result.worker] * len(local), dtype=object), "")):
        if full:
            arr = np.full(m, fill, dtype=new.dtype if name != "status" else np.int8)
        else:
            arr = np.array(arch.read(name, sl))
            if arr.dtype.kind not in "fiub":
                arr = arr.astype(object)
        arr[local] = new
        values[name] = arr
    arch.write_chunk(task.chunk, values)


def reanalyse(path: str | Path, changes: Mapping[str, Any], *, command: str = "") -> AnalysisResult:
    """Recompute and store the analysis of the archive at ``path`` under its settings with the [analysis] keys
    ``changes`` (``{"confidence_level": 0.8}``); nothing is evaluated (``gearuq analyse``)."""
    path = Path(path)
    arch = Archive.open(path, read_only=False)
    with writer_lock(path):
        study = archive_study(arch.attrs)
        if changes:
            study = with_analysis(study, changes)
        t0 = time.perf_counter()
        result = analyse_archive(arch, study, store=False)
        attrs = root_attributes(study, result)
        if study.design == "sobol":
            state = assess(result.dataset, int(study.samples or 0), arch.n_samples)
            decision = decide(study, state, elapsed=0.0, rate=None, analysis_seconds=time.perf_counter() - t0)
            if not decision.stop:
                decision = Decision(True, "reanalysed", decision.next_samples)
            attrs.update(round_attributes(arch.attrs.get("convergence_rounds", []), study, state, decision, 0.0))
        changed = ", ".join(f"{k} = {v!r}" for k, v in changes.items()) or "the stored settings"
        attrs["history"] = (str(arch.attrs.get("history", "")) + f"\n{now()} re-analysed ({changed}) by: "
                            f"{command or 'gearuq.study.run.reanalyse'}").lstrip("\n")
        store_analysis(arch, result.dataset, attrs)
    return result
