"""Running a study: design -> archive (create, resume or extend) -> evaluation in chunks -> analysis.

:func:`run_study` is the Python API behind ``python -m gearuq run``; it returns
the archive as an xarray Dataset.
"""

from __future__ import annotations

import errno
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

import numpy as np

from . import checkpoints
from .archive import Archive, archive_path, now, versions
from .errors import EXIT_INCOMPLETE, EXIT_OK, ArchiveCorrupt, ArchiveError, UsageError
from .execute import ChunkResult
from .lock import writer_lock
from .models import model_for
from .progress import Progress
from .sampling import build_design, sample_seeds
from .schedulers import MAX_WORKERS, Patience, Task, check_scheduler, run_chunks
from .schema import SCHEDULER_WORDS, Study, load_study
from .sensitivity import analyse
from .status import Status, status_counts
from .verify import verify_kept

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["run_study", "execute_study", "RunSummary", "analyse_archive", "load_study", "grow", "check_workers"]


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


def _check_identity(arch: Archive, study: Study, force: bool) -> None:
    attrs = arch.attrs
    if attrs.get("study_sha256") != study.sha256:
        raise ArchiveError(
            f"{arch.path} was made by a study whose content differs from {study.path or 'this study'} "
            f"(sha256 {attrs.get('study_sha256', '?')[:12]}... vs {study.sha256[:12]}...); refusing to mix them. "
            "Use another --out folder or study name, or --force to start over.")
    ver = attrs.get("gearuq_version")
    from .. import __version__

    if ver != __version__ and not force:
        raise ArchiveError(f"{arch.path} was made by gearuq {ver}, this is {__version__}; results could differ. "
                           "Pass --force to continue anyway.")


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
    if extend and study.design != "sobol":
        raise ArchiveError(f"--extend applies to design 'sobol' (doubling N); this study is {study.design!r}")
    sched = scheduler
    n_workers = workers or study.execution.workers
    actual_workers = 1 if sched == "synchronous" else (n_workers or (os.cpu_count() or 1) if sched == "local"
                                                       else n_workers or 0)
    run_record: dict[str, Any] = {"start": now(), "command": command, "scheduler": sched, "workers": actual_workers}
    marker = {"run_in_progress": {"start": run_record["start"], "command": command}}
    arch: Archive
    if path.exists() and not (force and not (resume or extend)):
        arch = Archive.open(path, read_only=False)
        _check_identity(arch, study, force)
        kept = verify_kept(arch)
        if kept:
            shown = "; ".join(str(m) for m in kept[:3]) + (f"; ... ({len(kept)} in all)" if len(kept) > 3 else "")
            raise ArchiveCorrupt(f"{path} is damaged (what it keeps does not match its hashes, its design or its "
                                 f"analysis), so it is not used: {shown}. `python -m gearuq verify {path}` lists "
                                 "everything; --force starts over")
        arch.put_attrs(marker)
        attrs = arch.attrs
        current = int(attrs.get("samples") or study.samples or 0)
        cut_off = int(attrs.get("extending_to") or 0)
        target = cut_off or (current * 2 if extend else 0)
        if target:
            if cut_off:
                progress.message(f"completing the extension to N = {cut_off} that was cut off"
                                 + ("; run --extend again to double N further" if extend else ""))
            study = grow(arch, study, target)
            progress.message(f"extended {path} to N = {study.samples} ({arch.n_samples} evaluations)")
        elif study.samples is not None and current and current != study.samples:
            study = study.with_samples(current)
    else:
        if path.exists():  # --force without --resume or --extend
            shutil.rmtree(path)
        arch = Archive.create(path, study, build_design(study), model, command=command, attrs=marker)
        if force:
            progress.message(f"replaced {path}")
    checkpoints.reached("archive_ready", path)
    # the design as stored (extensions included) defines the work
    n = arch.n_samples
    status = arch.read("status")
    todo = np.nonzero((status == Status.PENDING) | (status == Status.FAILED))[0]
    size = arch.chunk_size
    names_in = arch.input_names()
    tasks: list[Task] = []
    for chunk in np.unique(todo // size):
        sl = slice(chunk * size, min((chunk + 1) * size, n))
        idx = todo[(todo >= sl.start) & (todo < sl.stop)]
        values = {name: arch.read(name, sl) for name in names_in}
        local = idx - sl.start
        inputs = {k: np.asarray(v[local], dtype=float) for k, v in values.items()}
        if model.seed_input is not None:
            inputs[model.seed_input] = sample_seeds(study, idx)
        tasks.append(Task(int(chunk), idx, inputs))
    progress = Progress(int(todo.size), quiet, stream, workers=actual_workers if sched != "synchronous" else 1)
    if todo.size:
        where = f"local, {actual_workers} workers" if sched == "local" else sched
        progress.message(f"{study.name}: {todo.size} of {n} samples to evaluate in {len(tasks)} chunks "
                         f"({where}) -> {path}")
    run_record["samples_to_evaluate"] = int(todo.size)
    evaluated = 0
    timing: dict[str, float] = {"setup": time.perf_counter() - t_start}
    compute = write = 0.0
    t_eval = time.perf_counter()
    try:
        for task, result in run_chunks(model, tasks, scheduler=sched, workers=n_workers, timings=timing):
            t_w = time.perf_counter()
            _write_result(arch, task, result)
            write += time.perf_counter() - t_w
            compute += float(np.nansum(result.wall_time))
            evaluated += len(task.index)
            progress.update(len(task.index))
        timing["evaluation"] = time.perf_counter() - t_eval - timing.get("cluster_start", 0.0)
        timing["model_compute"] = compute  # summed over workers
        timing["archive_writes"] = write
        t_an = time.perf_counter()
        checkpoints.reached("analysis", path)
        summary_notes = analyse_archive(arch, study)
        checkpoints.reached("analysis_written", path)
    except KeyboardInterrupt:
        progress.message(f"\ninterrupted; the archive is consistent: continue with --resume ({path})")
        run_record.update({"end": now(), "evaluated": evaluated, "interrupted": True})
        # run_in_progress stays: the run was cut off, its analysis and counts are not written (verify says so)
        arch.put_attrs({"runs": list(arch.attrs.get("runs", [])) + [run_record]})
        raise
    timing["analysis"] = time.perf_counter() - t_an
    status = arch.read("status")
    counts = status_counts(status)
    run_record.update({"end": now(), "evaluated": evaluated, "seconds": round(time.perf_counter() - t_start, 3),
                       "timing": {k: round(v, 4) for k, v in timing.items()},
                       **{f"n_{k}": v for k, v in counts.items()}})
    runs = list(arch.attrs.get("runs", [])) + [run_record]
    arch.put_attrs({"runs": runs, "finished": now(), "status_counts": counts, "versions_last_run": versions(),
                    "run_in_progress": {}})
    checkpoints.reached("run_end", path)
    return RunSummary(path, counts, evaluated, summary_notes, time.perf_counter() - t_start)


def grow(arch: Archive, study: Study, samples: int) -> Study:
    """Grow the archive of a sobol ``study`` to base sample count ``samples`` (its design must be a prefix of the
    grown one); return the grown study. Completes a growth that was cut off (``extending_to``), idempotently."""
    grown = study.with_samples(samples)
    if grown.n_evaluations > study.execution.max_evaluations:
        raise ArchiveError(f"--extend to N = {samples} needs {grown.n_evaluations} evaluations, more than "
                           f"[execution] max_evaluations = {study.execution.max_evaluations}")
    design = build_design(grown)
    n_old = int(arch.attrs.get("n_samples") or arch.n_samples)
    for name in design.values:
        stored = arch.read(name, slice(0, min(n_old, len(design))))
        if not np.array_equal(stored, design.values[name][: stored.size]):
            raise ArchiveError(f"{arch.path}: the stored design is not a prefix of the design of N = {samples} "
                               f"(input {name!r} differs); cannot extend")
    arch.extend(grown, design)
    return grown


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


def analyse_archive(arch: Archive, study: Study) -> list[str]:
    """(Re)compute the analysis from the stored outputs and write it into the archive; return its notes."""
    outputs = {name: np.asarray(arch.read(name)) for name in study.outputs}
    inputs = {name: np.asarray(arch.read(name)) for name in arch.input_names()}
    result = analyse(study, unit=np.asarray(arch.read("design_unit")), block=np.asarray(arch.read("design_block")),
                     status=np.asarray(arch.read("status")), outputs=outputs, inputs=inputs)
    ds = result.dataset
    arch.replace_analysis(ds if ds.data_vars else ds.drop_vars(list(ds.variables)),
                          {"analysis_notes": "\n".join(result.notes), "analysis": study.design if ds.data_vars else ""})
    return result.notes

