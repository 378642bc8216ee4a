"""Reliability: kills at any moment, lost workers, tampering, read-only opens, trust boundaries."""

import hashlib
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from gearuq.cli import main
from gearuq.study.archive import Archive
from gearuq.study.errors import ArchiveError
from gearuq.study.status import Status

from .. import _faults, _timing
from .conftest import user_study_text

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}

def write(tmp_path, samples=32, model="slow_counting", outputs='["y", "z"]', scheduler="synchronous", chunk=8):
    path = tmp_path / "k.toml"
    path.write_text(user_study_text(name="k", samples=samples, model=model, outputs=outputs, scheduler=scheduler,
                                    chunk=chunk, seed=3, resamples=50))
    return path


def tree_digest(path: Path) -> str:
    h = hashlib.sha256()
    for f in sorted(p for p in path.rglob("*") if p.is_file()):
        h.update(str(f.relative_to(path)).encode() + f.read_bytes())
    return h.hexdigest()


def committed(archive: Path) -> set[float]:
    """x1 values of the samples whose status is written (the commit) - the identity of a sample here."""
    if not (archive / "zarr.json").exists():
        return set()
    arch = Archive.open(archive)
    status, x1 = arch.read("status"), arch.read("x1")
    return set(x1[status != Status.PENDING].tolist())


def calls_since(log: Path, offset: int) -> tuple[list[float], int]:
    if not log.exists():
        return [], offset
    text = log.read_text().split()
    return [float(v) for v in text[offset:]], len(text)


#: Kills at named points of the run: every point where the archive's state changes (tests/_faults.py).
NAMED_KILLS = [("template", 1), ("template", 1), ("mid_write", 2), ("before_status", 1), ("chunk_write", 3),
               ("after_chunk", 2), ("after_chunk", 1)]
#: ... and at the two points of the analysis phase, last (a kill there leaves no chunk to evaluate).
ANALYSIS_KILLS = [("analysis", 1), ("analysis_written", 1)]
RANDOM_KILLS = 12
STATES = ("no archive", "mid-chunk", "between chunks", "during analysis")


def _kill_at_random(args, env, trace: Path, delay: float, limit: float) -> tuple[int, str | None]:
    """Start a run, wait until its archive is open (so that the kill never lands in the interpreter's start-up),
    wait ``delay`` more, freeze it (SIGSTOP), read the archive's state from its trace, and kill it (SIGKILL).

    A kill may land in the analysis phase too: its metadata is complete at every instant (tests/study/test_faults.py
    kills at each of its write steps). A run frozen once it is done is let go. Returns (exit status, state at the
    kill or None)."""
    proc = subprocess.Popen(args, env={**env, "GEARUQ_FAULT_TRACE": str(trace)}, cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.monotonic()
    while "archive_ready" not in {p for _, p, _ in _faults.read_trace(trace)} and proc.poll() is None:
        assert time.monotonic() - t0 < limit, "the run did not open its archive"
        time.sleep(0.005)
    time.sleep(delay)
    if proc.poll() is not None:
        return proc.wait(), None
    proc.send_signal(signal.SIGSTOP)
    state = _faults.last_state(trace)
    if state == "done":
        proc.send_signal(signal.SIGCONT)
        return proc.wait(timeout=limit), None
    proc.send_signal(signal.SIGKILL)
    return proc.wait(timeout=limit), state


@pytest.mark.slow
def test_kills_at_any_moment_then_resume_give_the_uninterrupted_archive(tmp_path):
    """Kills at every checkpoint of the run and at random moments mid-run, each tagged with the archive's state at
    that moment; every state (no archive, mid-chunk, between chunks, during analysis) is hit at least twice. Every
    resume continues where the last committed chunk ended, and the final archive is identical to an uninterrupted
    run's."""
    study = write(tmp_path, samples=32, chunk=8)  # 128 samples, 16 chunks
    out = tmp_path / "res"
    archive = out / "k.zarr"
    log = tmp_path / "calls.txt"
    env = {**ENV, "GEARUQ_TEST_CALLS": str(log), "GEARUQ_TEST_DELAY": "0.04"}
    cmd = _faults.command("run", str(study), "--out", str(out), "--quiet")
    # the pilot: the uninterrupted reference run, traced; its evaluation phase scales the random kills' delays
    ref_trace = tmp_path / "trace-ref"
    reference = subprocess.run(_faults.command("run", str(study), "--out", str(tmp_path / "ref"), "--quiet"),
                               env={**env, "GEARUQ_TEST_CALLS": str(tmp_path / "calls-ref.txt"),
                                    "GEARUQ_FAULT_TRACE": str(ref_trace)}, cwd=ROOT, capture_output=True, text=True)
    assert reference.returncode == 0, reference.stderr
    when = {point: t for t, point, _ in _faults.read_trace(ref_trace)}
    evaluation_s = when["analysis"] - when["archive_ready"]
    limit = _timing.bound(60)
    schedule = NAMED_KILLS + [("random", 0)] * RANDOM_KILLS + ANALYSIS_KILLS
    rng = random.Random(1)
    tags: list[tuple[str, str]] = []  # (how, state) of every kill
    offset = 0
    first = True
    for k, (event, n) in enumerate(schedule):
        before = committed(archive)
        args = cmd if first else cmd + ["--resume"]
        if event != "random":
            mark = tmp_path / f"fired-{k}"
            proc = subprocess.run(args, env={**env, "GEARUQ_FAULT": f"{event}:{n}", "GEARUQ_FAULT_MARK": str(mark)},
                                  cwd=ROOT, capture_output=True, text=True, timeout=limit)
            code = proc.returncode
            assert code == -signal.SIGKILL and mark.exists(), f"the {event}:{n} hook did not fire: {proc.stderr}"
            point, state = mark.read_text().split(" ", 1)
            assert point == f"{event}:{n}"
            tags.append((event, state.strip()))
        else:
            status = Archive.open(archive).read("status")
            remaining = float(np.mean(status == Status.PENDING))  # the share of the evaluation still to do
            delay = rng.uniform(0.0, remaining * evaluation_s)
            code, state = _kill_at_random(args, env, tmp_path / f"trace-{k}", delay, limit)
            if code == -signal.SIGKILL:
                assert state is not None
                tags.append(("random", state))
            else:
                assert code == 0
        first = first and not archive.exists()
        evaluated, offset = calls_since(log, offset)
        assert not (set(evaluated) & before), "a sample committed before the kill was evaluated again"
        if code == -signal.SIGKILL and archive.exists():  # consistent after the crash: opens, every variable
            ds = xr.open_zarr(archive, consolidated=False)  # spans all samples
            assert ds.sizes["sample"] == 128 and set(np.unique(ds["status"].values)) <= {0, 1}
    before = committed(archive)
    final = subprocess.run(cmd + ["--resume"], env=env, cwd=ROOT, capture_output=True, text=True, timeout=limit)
    assert final.returncode == 0, final.stderr
    evaluated, offset = calls_since(log, offset)
    assert not (set(evaluated) & before)
    kills = len(tags)
    hook_kills = sum(how != "random" for how, _ in tags)
    by_state = {s: sum(state == s for _, state in tags) for s in STATES}
    assert kills >= 10 and hook_kills == len(NAMED_KILLS) + len(ANALYSIS_KILLS)
    assert all(state in STATES for _, state in tags), tags  # no kill during start-up counted
    assert all(count >= 2 for count in by_state.values()), by_state
    a = xr.open_zarr(archive, consolidated=False)
    b = xr.open_zarr(tmp_path / "ref" / "k.zarr", consolidated=False)
    for name in ("x1", "x2", "y", "z", "status", "error", "chunk_hash", "S1", "ST"):
        xr.testing.assert_identical(a[name].load(), b[name].load())
    assert main(["verify", str(archive)]) == 0
    randoms = [state for how, state in tags if how == "random"]
    print(f"kills: {kills} ({hook_kills} at named points, {len(randoms)} at random moments: "
          f"{ {s: randoms.count(s) for s in STATES} }); by state {by_state}; final archive identical")


@pytest.mark.slow
def test_a_killed_dask_worker_is_replaced_and_the_study_completes(tmp_path):
    study = write(tmp_path, samples=8, model="kills_its_worker_once", outputs='["y"]', scheduler="local", chunk=8)
    env = {**ENV, "GEARUQ_TEST_MARK": str(tmp_path / "killed")}
    r = subprocess.run([sys.executable, "-m", "gearuq", "run", str(study), "--out", str(tmp_path / "res"), "--quiet"],
                       env=env, cwd=ROOT, capture_output=True, text=True, timeout=_timing.bound(120))
    assert (tmp_path / "killed").exists()  # a worker did die
    assert r.returncode == 0, r.stderr
    ds = xr.open_zarr(tmp_path / "res" / "k.zarr", consolidated=False)
    assert np.all(ds["status"].values == Status.OK)


@pytest.mark.slow
def test_a_chunk_that_always_kills_its_worker_is_recorded_as_failed_without_hanging(tmp_path):
    study = write(tmp_path, samples=8, model="kills_its_worker_on_large_x1", outputs='["y"]', scheduler="local",
                  chunk=4)
    limit = _timing.bound(200)  # about 300 s on the idle reference machine
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "gearuq", "run", str(study), "--out", str(tmp_path / "res"), "--quiet"],
                       env=ENV, cwd=ROOT, capture_output=True, text=True, timeout=limit)
    assert time.monotonic() - t0 < limit
    assert r.returncode == 3, r.stderr
    ds = xr.open_zarr(tmp_path / "res" / "k.zarr", consolidated=False)
    failed = ds["status"].values == Status.FAILED
    assert failed.any() and (ds["status"].values == Status.OK).any()
    assert all("lost on the cluster" in e for e in ds["error"].values[failed])
    assert set(np.nonzero(failed)[0]) == set(np.nonzero(ds["x1"].values > 0.95)[0])  # only the poisoned samples


def test_verify_names_a_tampered_output_and_index(tmp_path, capsys):
    import zarr

    study = write(tmp_path, samples=16, model="counting", chunk=8)
    assert main(["run", str(study), "--out", str(tmp_path / "res"), "--quiet"]) == 0
    archive = tmp_path / "res" / "k.zarr"
    assert main(["verify", str(archive)]) == 0
    g = zarr.open_group(archive, mode="r+")
    y = g["y"][...]
    y[19] += 1e-9
    g["y"][...] = y
    st = g["ST"][...]
    st[1, 0] += 0.01  # output z, factor x1
    g["ST"][...] = st
    assert main(["verify", str(archive)]) == 4
    err = capsys.readouterr().err
    assert "MISMATCH y chunk 2 (samples 16-23): values do not match the hash" in err
    assert "MISMATCH ST [output=z, factor=x1]" in err


def test_show_report_and_verify_open_archives_read_only(tmp_path, capsys):
    study = write(tmp_path, samples=8, model="counting", chunk=8)
    assert main(["run", str(study), "--out", str(tmp_path / "res"), "--quiet"]) == 0
    archive = tmp_path / "res" / "k.zarr"
    before = tree_digest(archive)
    assert main(["show", str(archive)]) == 0
    assert main(["verify", str(archive)]) == 0
    assert main(["export", str(archive), "--format", "csv", "--out", str(tmp_path / "csv")]) == 0
    assert tree_digest(archive) == before
    ro = Archive.open(archive)
    assert ro.read_only
    with pytest.raises(ArchiveError, match="read-only"):
        ro.set_attrs({"x": 1})
    with pytest.raises(ValueError, match="read-only"):
        ro._group()["y"][0] = 1.0  # the zarr store itself refuses writes


def test_validate_never_imports_the_model_entry(tmp_path, monkeypatch, capsys):
    marker = tmp_path / "imported"
    monkeypatch.setenv("GEARUQ_TEST_IMPORTED", str(marker))
    study = tmp_path / "e.toml"
    study.write_text(user_study_text(name="k", samples=8, model="x", outputs='["y"]')
                     .replace("tests.study.models:x", "tests.study.evil_import:model"))
    assert main(["validate", str(study)]) == 0
    assert not marker.exists()
    assert main(["run", str(study), "--out", str(tmp_path / "res"), "--quiet"]) == 0
    assert marker.exists()  # imported only to run, because the file declares it
    sys.modules.pop("tests.study.evil_import", None)


def test_archive_path_stays_in_the_output_folder(tmp_path):
    from gearuq.study.archive import archive_path
    from gearuq.study.schema import parse_study

    s = parse_study(user_study_text(name="k", samples=8, outputs='["y"]'))
    assert archive_path(s, tmp_path).parent == tmp_path.resolve()
    with pytest.raises(Exception, match="cannot be used as an archive name"):
        parse_study(user_study_text(name="..", samples=8, outputs='["y"]'))
