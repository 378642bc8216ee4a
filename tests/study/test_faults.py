"""Fault injection at the write steps of a run: kills and Ctrl-C in the analysis phase, kills during --extend,
a full disk at every size around the archive's. Each case must leave complete metadata at the instant of the
fault, raise no false alarm in verify, and resume to the archive of the run done without the fault.

The sweeps are lean by default (one step of each kind); ``GEARUQ_FAULTS=exhaustive`` runs every step and size
(see tests/_harness.py). The figures are printed (``pytest -s``) and appended to ``GEARUQ_FAULTS_REPORT``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from gearuq.study.archive import Archive
from gearuq.study.run import execute_study
from gearuq.study.verify import verify_archive

from .. import _faults, _timing
from .._harness import EXHAUSTIVE, Figures, copy_archive, differences, ok_samples, root_attrs, snapshot, spread
from .conftest import user_study_text

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
#: Per-sample measurements of the process that evaluated: they differ between any two runs
MEASURED = ("worker", "wall_time")


def study_file(tmp_path: Path, name: str = "k", samples: int = 16, chunk: int = 16, model: str = "counting") -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(user_study_text(name=name, samples=samples, chunk=chunk, model=model, seed=3, resamples=50))
    return path


def measured_removed(snap: dict[str, str]) -> dict[str, str]:
    return {k: v for k, v in snap.items() if k.split("/")[0] not in MEASURED}


def faulted_run(args: list[str], env: dict[str, str], limit: float) -> subprocess.CompletedProcess[str]:
    return subprocess.run(_faults.command(*args), env={**ENV, **env}, cwd=ROOT, capture_output=True, text=True,
                          timeout=limit)


def write_steps(study: Path, archive: Path, tmp: Path, args: list[str], arm: str) -> list[str]:
    """The write steps of ``run ARGS`` on a copy of ``archive`` after the point ``arm``: 'what target' each."""
    work = copy_archive(archive, tmp / "count" / archive.name)
    log = tmp / "steps.txt"
    r = faulted_run(["run", str(study), "--out", str(work.parent), "--quiet", *args],
                    {"GEARUQ_FAULT": "write:0", "GEARUQ_FAULT_ARM": arm, "GEARUQ_FAULT_COUNT": str(log)},
                    _timing.bound(60))
    assert r.returncode == 0, r.stderr
    return [line for line in log.read_text().splitlines() if line]


def one_of_each_kind(steps: list[str]) -> list[int]:
    """Step numbers (1-based): the first and last, every write of the root metadata (the attribute puts: the
    analysis marker, the commit, the run's record), and the first of each other kind (what, and where)."""
    chosen, kinds = {1, len(steps)}, set()
    for k, line in enumerate(steps, start=1):
        what, target = line.split(" ", 1)
        path = Path(target)
        if path.name == "zarr.json" and path.parent.suffix == ".zarr":
            chosen.add(k)
            continue
        where = ".gearuq-staging" if ".gearuq-staging" in path.parts else ".gearuq-trash" if ".gearuq-trash" in \
            path.parts else "archive"
        kind = (what, where, path.name == "zarr.json")
        if kind not in kinds:
            kinds.add(kind)
            chosen.add(k)
    return sorted(chosen)


@pytest.mark.slow
def test_kills_and_ctrl_c_at_the_write_steps_of_the_analysis_phase_resume_to_the_uninterrupted_archive(tmp_path):
    """SIGKILL and SIGINT just before write steps of the analysis phase (from the 'analysis' checkpoint to the
    end of the run), on a first analysis and on a re-analysis (--resume of a complete archive). At that instant
    the global attributes are complete, the archive opens, and verify finds nothing wrong; a --resume then gives
    the archive of the uninterrupted run, file for file."""
    fig = Figures("analysis write steps (SIGKILL, SIGINT)")
    study = study_file(tmp_path)
    limit = _timing.bound(60)
    complete = tmp_path / "complete"
    execute_study(study, out=complete, quiet=True)
    before_analysis = tmp_path / "first"
    r = faulted_run(["run", str(study), "--out", str(before_analysis), "--quiet"],
                    {"GEARUQ_FAULT": "analysis:1"}, limit)
    assert r.returncode == -signal.SIGKILL
    for label, base in (("first analysis", before_analysis / "k.zarr"), ("re-analysis", complete / "k.zarr")):
        reference = copy_archive(base, tmp_path / "ref" / label / "k.zarr")
        execute_study(study, out=reference.parent, resume=True, quiet=True)
        ref_snap = snapshot(reference)
        steps = write_steps(study, base, tmp_path / label, ["--resume"], "analysis")
        assert len(steps) > 20, steps  # staging, moves, the commit, the clean-up, the run's record
        every = list(range(1, len(steps) + 1))
        kinds = one_of_each_kind(steps)
        if EXHAUSTIVE:
            plan = [(k, sig) for k in every for sig in ("KILL", "INT")]
        elif label == "re-analysis":  # the end of every --resume: kinds of step killed, some interrupted
            plan = [(k, "KILL") for k in spread(kinds, 6)] + [(k, "INT") for k in spread(kinds, 2)]
        else:
            plan = [(k, "KILL") for k in spread(kinds, 2)] + [(k, "INT") for k in spread(kinds, 1)]
        keys = set(root_attrs(base))
        for k, sig in plan:
            fig.attempts += 1
            work = copy_archive(base, tmp_path / "work" / "k.zarr")
            committed = ok_samples(work)
            mark = tmp_path / "mark"
            mark.unlink(missing_ok=True)
            r = faulted_run(["run", str(study), "--out", str(work.parent), "--quiet", "--resume"],
                            {"GEARUQ_FAULT": f"write:{k}", "GEARUQ_FAULT_SIGNAL": sig,
                             "GEARUQ_FAULT_MARK": str(mark)}, limit)
            assert mark.exists() and mark.read_text().startswith(f"write:{k} "), (k, sig, r.stderr)
            assert r.returncode == (-signal.SIGKILL if sig == "KILL" else 130), (k, sig, r.stderr)
            assert "Traceback" not in r.stderr, r.stderr
            fig.faults_landed += 1
            fig.count(f"{label} {sig}")
            # the instant after the fault: complete metadata, an archive that opens, no false alarm
            attrs = root_attrs(work)
            assert keys <= set(attrs) and attrs["gearuq_state"] == "ready", (k, sig, keys - set(attrs))
            Archive.open(work).dataset().load()
            report = verify_archive(work)
            assert report.ok, (k, sig, steps[k - 1], [str(m) for m in report.mismatches])
            execute_study(study, out=work.parent, resume=True, quiet=True)
            diff = differences(snapshot(work), ref_snap)
            fig.identical += not diff
            fig.lost += len(committed - ok_samples(work))
            fig.silent_wrong += bool(diff) and verify_archive(work).ok
            assert not diff, (label, k, sig, steps[k - 1], diff[:5])
    print(fig.report())
    assert fig.faults_landed == fig.attempts and fig.lost == fig.silent_wrong == 0


@pytest.mark.slow
@pytest.mark.parametrize("then", ["--resume", "--extend"])
def test_a_kill_during_the_growth_of_extend_is_completed_to_the_n_asked_for(tmp_path, then):
    """Kills at the growth steps of --extend (each resize, the new samples' design, before the commit), then the
    next --resume or --extend: the archive grows to the N that was asked for (never dropped back to the old N,
    never doubled twice) and is the archive of an uninterrupted --extend; verify raises no alarm in between."""
    fig = Figures(f"growth kills, then {then}")
    study = study_file(tmp_path, samples=8, chunk=12)  # 32 samples: the last chunk straddles the old end
    limit = _timing.bound(60)
    base = tmp_path / "base"
    execute_study(study, out=base, quiet=True)
    reference = copy_archive(base / "k.zarr", tmp_path / "ref" / "k.zarr")
    execute_study(study, out=reference.parent, extend=True, quiet=True)
    ref_snap = measured_removed(snapshot(reference))
    assert root_attrs(reference)["samples"] == 16
    trace = tmp_path / "trace"
    work = copy_archive(base / "k.zarr", tmp_path / "count" / "k.zarr")
    r = faulted_run(["run", str(study), "--out", str(work.parent), "--quiet", "--extend"],
                    {"GEARUQ_FAULT_TRACE": str(trace)}, limit)
    assert r.returncode == 0, r.stderr
    n_steps = sum(point == "extend_step" for _, point, _ in _faults.read_trace(trace))
    assert n_steps >= 10  # one per resized variable, the chunk table, the design
    for n in (range(1, n_steps + 1) if EXHAUSTIVE else spread(list(range(1, n_steps + 1)), 3)):
        fig.attempts += 1
        work = copy_archive(base / "k.zarr", tmp_path / "work" / "k.zarr")
        committed = ok_samples(work)
        mark = tmp_path / "mark"
        r = faulted_run(["run", str(study), "--out", str(work.parent), "--quiet", "--extend"],
                        {"GEARUQ_FAULT": f"extend_step:{n}", "GEARUQ_FAULT_MARK": str(mark)}, limit)
        assert r.returncode == -signal.SIGKILL and mark.read_text().startswith(f"extend_step:{n} growing")
        fig.faults_landed += 1
        attrs = root_attrs(work)
        assert attrs["extending_to"] == 16 and attrs["samples"] == 8
        report = verify_archive(work)
        assert report.ok and any("extension to N = 16 was cut off" in note for note in report.notes), \
            [str(m) for m in report.mismatches]
        execute_study(study, out=work.parent, quiet=True, **{then.lstrip("-"): True})
        attrs = root_attrs(work)
        assert (attrs["samples"], attrs["n_samples"], attrs["extending_to"]) == (16, 64, 0), (n, then)
        assert [e["to"] for e in attrs["extensions"]] == [64]  # one extension, recorded once
        diff = differences(measured_removed(snapshot(work)), ref_snap)
        fig.identical += not diff
        fig.lost += len(committed - ok_samples(work))
        fig.silent_wrong += bool(diff) and verify_archive(work).ok
        assert not diff, (n, then, diff[:5])
        assert verify_archive(work).ok
    print(fig.report())
    assert fig.lost == fig.silent_wrong == 0


def _mount_tmpfs(where: Path, size: str) -> str | None:
    """Mount a tmpfs of ``size`` at ``where``; the reason it cannot be, or None."""
    where.mkdir(parents=True, exist_ok=True)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)], capture_output=True,
                       text=True)
    return None if r.returncode == 0 else (r.stderr.strip() or f"mount exited {r.returncode}")


def _umount(where: Path) -> None:
    subprocess.run(["umount", str(where)], capture_output=True)


@pytest.mark.slow
def test_a_full_disk_at_every_size_around_the_archive_resumes_to_the_uninterrupted_archive(tmp_path):
    """A run from scratch on a tmpfs too small for it, at sizes around the archive's (measured): it stops with
    one line naming the path and the cause (exit 2), leaves complete metadata (or no archive), and after the
    space is freed --resume-or-start completes it to the archive of a run on a large disk."""
    mnt = tmp_path / "mnt"
    why = _mount_tmpfs(mnt, "16m")
    if why is not None:
        pytest.skip(f"cannot mount a tmpfs here (needs root or CAP_SYS_ADMIN): {why}")
    fig = Figures("full disk (tmpfs sizes)")
    study = study_file(tmp_path, samples=16, chunk=8)
    limit = _timing.bound(60)
    try:
        r = faulted_run(["run", str(study), "--out", str(mnt / "res"), "--quiet"], {}, limit)
        assert r.returncode == 0, r.stderr
        stat = os.statvfs(mnt)
        used = (stat.f_blocks - stat.f_bfree) * stat.f_frsize  # what tmpfs charges: 4 KiB per non-empty file
        ref_snap = measured_removed(snapshot(mnt / "res" / "k.zarr"))
    finally:
        _umount(mnt)
    fractions = [0.05 * i for i in range(4, 25)] if EXHAUSTIVE else [0.25, 0.6, 0.9, 1.0, 1.1]
    for frac in fractions:
        size = max(4096, int(used * frac) // 4096 * 4096)
        why = _mount_tmpfs(mnt, str(size))
        assert why is None, why
        try:
            fig.attempts += 1
            out = mnt / "res"
            r = faulted_run(["run", str(study), "--out", str(out), "--quiet", "--resume-or-start"], {}, limit)
            assert "Traceback" not in r.stderr and "internal error" not in r.stderr, r.stderr
            archive = out / "k.zarr"
            if r.returncode != 0:
                assert r.returncode == 2, r.stderr
                assert "No space left on device" in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
                fig.faults_landed += 1
                if (archive / "zarr.json").exists():  # complete metadata, no false alarm
                    assert root_attrs(archive)["gearuq_state"] == "ready"
                    report = verify_archive(archive)
                    assert report.ok, (size, [str(m) for m in report.mismatches])
                    fig.count("archive left")
                else:
                    fig.count("no archive yet")
            committed = ok_samples(archive)
            subprocess.run(["mount", "-o", f"remount,size={16 * 2**20}", str(mnt)], check=True, capture_output=True)
            r = faulted_run(["run", str(study), "--out", str(out), "--quiet", "--resume-or-start"], {}, limit)
            assert r.returncode == 0, r.stderr
            diff = differences(measured_removed(snapshot(archive)), ref_snap)
            fig.identical += not diff
            fig.lost += len(committed - ok_samples(archive))
            fig.silent_wrong += bool(diff) and verify_archive(archive).ok
            assert not diff, (size, diff[:5])
            assert not list(out.glob("*.partial")) and not (out / "k.zarr.lock").exists()
        finally:
            _umount(mnt)
    print(fig.report() + f" (archive {used // 1024} KiB on tmpfs)")
    assert fig.faults_landed >= 3 and fig.lost == fig.silent_wrong == 0


@pytest.mark.slow
def test_a_read_only_folder_is_one_line_and_exit_2(tmp_path):
    """A read-only --out (a read-only tmpfs: root ignores permission bits) is one line naming the path, exit 2."""
    mnt = tmp_path / "ro"
    why = _mount_tmpfs(mnt, "1m")
    if why is not None:
        pytest.skip(f"cannot mount a tmpfs here (needs root or CAP_SYS_ADMIN): {why}")
    try:
        subprocess.run(["mount", "-o", "remount,ro", str(mnt)], check=True, capture_output=True)
        study = study_file(tmp_path)
        r = subprocess.run([sys.executable, "-m", "gearuq", "run", str(study), "--out", str(mnt / "res"), "--quiet"],
                           env=ENV, cwd=ROOT, capture_output=True, text=True, timeout=_timing.bound(40))
        assert r.returncode == 2, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and "Read-only file system" in r.stderr, r.stderr
        assert str(mnt) in r.stderr
    finally:
        _umount(mnt)


def test_a_failed_write_among_a_chunks_writes_waits_for_the_others_and_commits_nothing(tmp_path, monkeypatch):
    """A chunk's variables are written together (one pass of zarr's event loop): when one write fails, the others
    still finish before the error is raised (none is left running behind the run), and the chunk's statuses, its
    commit, are not written. The fault lands where it is injected: in the write of one named variable."""
    import asyncio

    import numpy as np
    import zarr

    execute_study(study_file(tmp_path, samples=8, chunk=8), out=tmp_path / "res", quiet=True)
    arch = Archive.open(tmp_path / "res" / "k.zarr", read_only=False)
    before = {name: arch.read(name, slice(0, 8)) for name in ("y", "z", "wall_time", "status")}
    finished: list[str] = []
    setitem = zarr.AsyncArray.setitem

    async def faulty(self, selection, value, **kwargs):  # type: ignore[no-untyped-def]
        if self.basename == "y":
            raise OSError(28, "No space left on device (injected)")
        await asyncio.sleep(0.05)  # the others finish after the failure
        await setitem(self, selection, value, **kwargs)
        finished.append(self.basename)

    monkeypatch.setattr(zarr.AsyncArray, "setitem", faulty)
    values = {name: np.asarray(before[name]) for name in ("y", "z", "wall_time")}
    values["z"] = values["z"] + 1.0
    values["status"] = np.zeros_like(before["status"])  # pending: it would show, had the commit been written
    assert np.all(before["status"] != 0)
    with pytest.raises(OSError, match="injected"):
        arch.write_chunk(0, values)
    assert "z" in finished and "y" not in finished  # the fault landed in y's write; z's finished before the raise
    monkeypatch.setattr(zarr.AsyncArray, "setitem", setitem)
    reread = Archive.open(tmp_path / "res" / "k.zarr")
    assert np.array_equal(reread.read("z", slice(0, 8)), values["z"])
    assert np.array_equal(reread.read("status", slice(0, 8)), before["status"])
