"""Faults on the Dask cluster: local workers killed at random moments, every worker of an existing cluster killed,
a worker frozen (SIGSTOP). No run may hang: each ends within a bound scaled from a pilot run, with every lost
sample evaluated again or recorded failed with the reason, and every chunk committed once."""

from __future__ import annotations

import os
import random
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import psutil
import pytest

from gearuq.study.archive import Archive
from gearuq.study.run import execute_study
from gearuq.study.status import Status

from .. import _faults, _timing
from .._harness import Figures, differences, ok_samples, snapshot
from .conftest import user_study_text

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
MEASURED = ("worker", "wall_time")


def study_file(tmp_path: Path, scheduler: str, samples: int = 16, chunk: int = 4) -> Path:
    path = tmp_path / "k.toml"
    path.write_text(user_study_text(name="k", samples=samples, chunk=chunk, model="slow_counting",
                                    outputs='["y", "z"]', scheduler=scheduler, seed=3, resamples=50))
    return path


def chunks_to_do(archive: Path, study_chunks: int) -> int:
    """Chunks a run of the archive evaluates: those with a pending or failed sample (all of them before it exists)."""
    if not (archive / "zarr.json").exists():
        return study_chunks
    arch = Archive.open(archive)
    status, size = arch.read("status"), arch.chunk_size
    todo = np.nonzero((status == Status.PENDING) | (status == Status.FAILED))[0]
    return len(np.unique(todo // size))


def commits(trace: Path) -> list[float]:
    return [t for t, point, _ in _faults.read_trace(trace) if point == "after_chunk"]


def without_measured(snap: dict[str, str]) -> dict[str, str]:
    return {k: v for k, v in snap.items() if k.split("/")[0] not in MEASURED}


def worker_processes(pid: int) -> list[psutil.Process]:
    """The worker processes a run's LocalCluster spawned (multiprocessing's spawn_main; not its resource tracker)."""
    try:
        children = psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []
    out = []
    for child in children:
        try:
            if "spawn_main" in " ".join(child.cmdline()):
                out.append(child)
        except psutil.Error:
            continue
    return out


def check_samples(archive: Path) -> tuple[int, int]:
    """Every sample ok or failed with its reason; (ok, failed)."""
    arch = Archive.open(archive)
    status, error = arch.read("status"), arch.read("error")
    assert set(np.unique(status)) <= {Status.OK, Status.FAILED}, np.unique(status)
    failed = status == Status.FAILED
    assert all(str(e).strip() for e in error[failed]), "a failed sample without its reason"
    return int((~failed).sum()), int(failed.sum())


@pytest.mark.slow
def test_local_workers_killed_at_random_moments_never_hang_a_run(tmp_path):
    """A thread kills a random local worker every 0.2-1.2 s while runs are going (20 kills at least). Every run
    ends within 3 pilot runs plus the no-worker patience, commits each chunk once, and records every sample ok or
    failed with the reason; a final --resume gives the archive of an undisturbed run."""
    fig = Figures("random kills of local workers")
    study = study_file(tmp_path, "local")
    # 0.4 s per chunk: a run lasts long enough for the killer (a kill every 0.2-1.2 s, of a worker older than 1 s)
    # to land about two kills per run now that the run loop no longer spins (it made every run slower)
    env = {**ENV, "GEARUQ_TEST_DELAY": "0.4", "GEARUQ_NO_WORKER_TIMEOUT": "20"}
    t0 = time.monotonic()
    pilot = subprocess.run([sys.executable, "-m", "gearuq", "run", str(study), "--out", str(tmp_path / "ref"),
                            "--quiet"], env=env, cwd=ROOT, capture_output=True, text=True, timeout=_timing.bound(120))
    pilot_s = time.monotonic() - t0
    assert pilot.returncode == 0, pilot.stderr
    reference = without_measured(snapshot(tmp_path / "ref" / "k.zarr"))
    bound = 3 * pilot_s + 20 + _timing.bound(20)
    archive = tmp_path / "res-1" / "k.zarr"
    finished: list[Path] = []
    rng = random.Random(7)
    kills, runs = 0, 0
    while kills < 20 and runs < 30:
        if (archive / "zarr.json").exists() and chunks_to_do(archive, 16) == 0:
            finished.append(archive)  # nothing left to kill a worker over: the next runs start another archive
            archive = tmp_path / f"res-{len(finished) + 1}" / "k.zarr"
        runs += 1
        fig.attempts += 1
        trace = tmp_path / f"trace-{runs}"
        expected = chunks_to_do(archive, 16)
        committed = ok_samples(archive)
        args = ["run", str(study), "--out", str(archive.parent), "--quiet"] + (["--resume"] if archive.exists()
                                                                               else [])
        proc = subprocess.Popen(_faults.command(*args), env={**env, "GEARUQ_FAULT_TRACE": str(trace)}, cwd=ROOT,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        landed = []

        def killer(proc: subprocess.Popen[str] = proc, landed: list[int] = landed, trace: Path = trace) -> None:
            while proc.poll() is None:
                time.sleep(rng.uniform(0.2, 1.2))
                if "after_chunk" not in {p for _, p, _ in _faults.read_trace(trace)}:
                    continue  # the cluster is not up yet (killing a worker while it starts is a start-up fault)
                now = time.time()
                workers = [w for w in worker_processes(proc.pid) if now - w.create_time() > 1.0]
                if not workers:  # a worker killed while its cluster starts is a different fault: start-up
                    continue
                victim = rng.choice(workers)
                try:
                    victim.kill()
                    victim.wait(timeout=5)
                except psutil.Error:
                    continue
                landed.append(victim.pid)

        thread = threading.Thread(target=killer, daemon=True)
        started = time.monotonic()
        thread.start()
        try:
            _, err = proc.communicate(timeout=bound)
        except subprocess.TimeoutExpired:
            proc.kill()
            pytest.fail(f"run {runs} did not end within {bound:.0f} s ({len(landed)} kills)")
        took = time.monotonic() - started
        thread.join(timeout=5)
        assert proc.returncode in (0, 3), err
        assert "Traceback" not in err, err
        kills += len(landed)
        fig.faults_landed += len(landed)
        assert len(commits(trace)) == expected, (runs, len(commits(trace)), expected)  # each chunk once
        ok, failed = check_samples(archive)
        fig.count("samples recorded failed", failed)
        fig.lost += len(committed - ok_samples(archive))
        fig.details["longest run [s]"] = max(fig.details.get("longest run [s]", 0), round(took))
    assert kills >= 20, f"only {kills} kills landed in {runs} runs"
    r = subprocess.run([sys.executable, "-m", "gearuq", "run", str(study), "--out", str(archive.parent), "--quiet",
                        "--resume"], env={**env, "GEARUQ_TEST_DELAY": "0"}, cwd=ROOT, capture_output=True, text=True,
                       timeout=bound)
    assert r.returncode == 0, r.stderr
    diffs = [differences(without_measured(snapshot(a)), reference) for a in finished + [archive]]
    fig.identical += sum(not d for d in diffs)
    fig.silent_wrong += sum(bool(d) for d in diffs)
    print(fig.report() + f"; {runs} runs over {len(diffs)} archives, bound {bound:.0f} s (pilot {pilot_s:.1f} s)")
    assert not any(diffs), [d[:5] for d in diffs if d]
    assert fig.lost == 0


@pytest.mark.slow
def test_a_local_worker_closed_while_it_starts_prints_nothing_on_the_run_stderr(tmp_path):
    """Dask's shutdown race, injected at its point (tests/study/worker_race.py): a local worker closed while it starts
    is revived by its registration and dies on its second close with ``RuntimeError: ConnectionPool is closed``, which
    its process printed to the run's stderr, with multiprocessing's traceback (seen once in CI with random kills).
    The fault lands (its marks), the run's stderr holds no traceback, and every sample is ok."""
    study = study_file(tmp_path, "local")
    mark = tmp_path / "race"
    env = {**ENV, "GEARUQ_TEST_DELAY": "0.05", "GEARUQ_TEST_RACE_MARK": str(mark),
           "DASK_DISTRIBUTED__WORKER__PRELOAD": '["tests.study.worker_race"]'}
    r = subprocess.run([sys.executable, "-m", "gearuq", "run", str(study), "--out", str(tmp_path / "res"), "--quiet"],
                       env=env, cwd=ROOT, capture_output=True, text=True, timeout=_timing.bound(120))
    stages = [line.split()[0] for line in mark.read_text().splitlines()] if mark.exists() else []
    assert stages == ["closed-while-starting", "running-again"], (stages, r.stderr)  # the race reached
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr and "ConnectionPool is closed" not in r.stderr, r.stderr
    assert check_samples(tmp_path / "res" / "k.zarr") == (64, 0)


CLOSING_SCRIPT = """
import multiprocessing, sys
from types import SimpleNamespace
from gearuq.study.closing_worker import dask_teardown

def worker_process(nanny):
    print("before its close", file=sys.stderr, flush=True)
    dask_teardown(SimpleNamespace(nanny=nanny))
    print("after its close", nanny, file=sys.stderr, flush=True)
    raise RuntimeError("shutdown race")

if __name__ == "__main__":
    for nanny in ("tcp://127.0.0.1:1", None):
        p = multiprocessing.get_context("spawn").Process(target=worker_process, args=(nanny,))
        p.start()
        p.join()
        print("exit code", p.exitcode, file=sys.stderr, flush=True)
    dask_teardown(SimpleNamespace(nanny="tcp://127.0.0.1:1"))  # in the run process itself: nothing silenced
    print("the run process still writes", file=sys.stderr, flush=True)
"""


@pytest.mark.slow
def test_a_closing_worker_process_stops_writing_to_stderr_and_the_run_process_never_does(tmp_path):
    """closing_worker.dask_teardown silences the stderr of a nanny's worker process from its close on (its later
    lines and multiprocessing's traceback are gone, what it wrote before stays); a process without a nanny, and the
    run process itself, keep their stderr."""
    script = tmp_path / "closing.py"
    script.write_text(CLOSING_SCRIPT)
    r = subprocess.run([sys.executable, str(script)], env=ENV, cwd=tmp_path, capture_output=True, text=True,
                       timeout=_timing.bound(30))
    lines = [line for line in r.stderr.splitlines() if not line.startswith(" ")]
    assert lines[:2] == ["before its close", "exit code 1"], r.stderr  # silenced after its close, traceback too
    assert lines[2:4] == ["before its close", "after its close None"], r.stderr  # no nanny: not a local worker
    assert "Process SpawnProcess-2:" in lines and "RuntimeError: shutdown race" in lines, r.stderr
    assert lines[-2:] == ["exit code 1", "the run process still writes"], r.stderr
    assert r.stderr.count("Traceback") == 1, r.stderr


def test_the_closing_worker_preload_comes_before_the_ones_the_dask_configuration_names():
    """The local cluster's workers keep the preloads of the user's Dask configuration (with their arguments);
    closing_worker's is added first, with no arguments of its own, so that it is torn down last (Dask tears the
    preloads down in reverse order) and the user's teardowns can still print."""
    import dask

    from gearuq.study.closing_worker import PRELOAD
    from gearuq.study.schedulers import _worker_preloads

    assert _worker_preloads() == ([PRELOAD], [])
    with dask.config.set({"distributed.worker.preload": "mine", "distributed.worker.preload-argv": ["--x", "1"]}):
        assert _worker_preloads() == ([PRELOAD, "mine"], ["--x", "1"])  # one argument list for every preload
    with dask.config.set({"distributed.worker.preload": ["a", "b"],
                          "distributed.worker.preload-argv": [["--x"], []]}):
        assert _worker_preloads() == ([PRELOAD, "a", "b"], [[], ["--x"], []])


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Cluster:
    """A Dask scheduler and single-threaded workers without nannies (a killed worker stays dead), as processes."""

    def __init__(self, n_workers: int, env: dict[str, str]) -> None:
        self.address = f"tcp://127.0.0.1:{_free_port()}"
        port = self.address.rsplit(":", 1)[1]
        self.scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host",
                                           "127.0.0.1", "--port", port, "--no-dashboard"], env=env,
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.workers = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", self.address,
                                          "--nthreads", "1", "--no-nanny", "--no-dashboard"], env=env, cwd=ROOT,
                                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                        for _ in range(n_workers)]
        from dask.distributed import Client

        with Client(self.address, timeout=f"{_timing.bound(20):.0f}s") as c:
            c.wait_for_workers(n_workers, timeout=_timing.bound(40))

    def close(self) -> None:
        for p in self.workers + [self.scheduler]:
            try:
                p.send_signal(signal.SIGCONT)
                p.kill()
            except ProcessLookupError:
                pass
            p.wait(timeout=_timing.bound(15))


@pytest.mark.slow
def test_an_existing_cluster_that_loses_every_worker_ends_the_run_within_the_patience(tmp_path):
    """Both workers of an existing cluster are killed after some chunks are committed: the run ends within the
    no-worker patience (plus a poll and a bound for a loaded machine), the committed chunks kept, the rest
    recorded failed with the reason (exit 3); a --resume on a new cluster completes the archive."""
    patience = 8.0
    env = {**ENV, "GEARUQ_TEST_DELAY": "0.3", "GEARUQ_NO_WORKER_TIMEOUT": str(patience)}
    cluster = Cluster(2, env)
    try:
        study = study_file(tmp_path, cluster.address)
        trace = tmp_path / "trace"
        proc = subprocess.Popen(_faults.command("run", str(study), "--out", str(tmp_path / "res"), "--quiet"),
                                env={**env, "GEARUQ_FAULT_TRACE": str(trace)}, cwd=ROOT, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, text=True)
        t0 = time.monotonic()
        while len(commits(trace)) < 3:
            assert proc.poll() is None and time.monotonic() - t0 < _timing.bound(60), "no commit"
            time.sleep(0.05)
        for w in cluster.workers:
            w.kill()
        killed_at = time.monotonic()
        _, err = proc.communicate(timeout=patience + _timing.bound(40))
        after = time.monotonic() - killed_at
        assert after < patience + _timing.bound(10), f"the run took {after:.1f} s after the kill"
        assert proc.returncode == 3, err
        archive = tmp_path / "res" / "k.zarr"
        ok, failed = check_samples(archive)
        assert ok >= 3 * 4 and failed > 0
        errors = Archive.open(archive).read("error")
        assert any("no live Dask worker for 8 s" in str(e) for e in errors), set(errors)
    finally:
        cluster.close()
    cluster = Cluster(1, {**env, "GEARUQ_TEST_DELAY": "0"})
    try:
        execute_study(study, out=tmp_path / "res", resume=True, quiet=True, scheduler=cluster.address)
        assert check_samples(archive) == (64, 0)
    finally:
        cluster.close()
    print(f"lost every worker: the run ended {after:.1f} s after the kill (patience {patience:.0f} s); {ok} samples "
          f"kept, {failed} recorded failed and evaluated again by --resume")


@pytest.mark.slow
def test_a_frozen_worker_does_not_hold_back_what_the_live_worker_finishes(tmp_path):
    """One of two workers is frozen (SIGSTOP) after some commits: its jobs are duplicated onto the live worker once
    it has not been heard from for the stall time; the longest pause between two commits stays within stall,
    fetch timeout, poll and a bound, and every sample ends ok."""
    stall, gather = 4.0, 3.0
    env = {**ENV, "GEARUQ_TEST_DELAY": "0.3", "GEARUQ_STALL_TIMEOUT": str(stall),
           "GEARUQ_GATHER_TIMEOUT": str(gather), "GEARUQ_NO_WORKER_TIMEOUT": "60"}
    cluster = Cluster(2, env)
    try:
        study = study_file(tmp_path, cluster.address)
        trace = tmp_path / "trace"
        proc = subprocess.Popen(_faults.command("run", str(study), "--out", str(tmp_path / "res"), "--quiet"),
                                env={**env, "GEARUQ_FAULT_TRACE": str(trace)}, cwd=ROOT, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, text=True)
        t0 = time.monotonic()
        from dask.distributed import Client

        victim = cluster.workers[0]
        with Client(cluster.address, timeout=f"{_timing.bound(20):.0f}s") as c:
            pids = c.run(os.getpid)  # worker address -> pid
            address = next(a for a, pid in pids.items() if pid == victim.pid)
            while len(commits(trace)) < 2 or not c.processing(workers=[address])[address]:
                assert proc.poll() is None and time.monotonic() - t0 < _timing.bound(60), "no commit"
                time.sleep(0.02)
            victim.send_signal(signal.SIGSTOP)  # it holds a job: that job must be done elsewhere
        frozen_at = time.monotonic()
        _, err = proc.communicate(timeout=_timing.bound(120))
        assert proc.returncode == 0, err
        times = [frozen_at] + [t for t in commits(trace) if t > frozen_at]
        gap = max(b - a for a, b in zip(times[:-1], times[1:], strict=True))
        allowed = stall + gather + 2.0 + _timing.bound(4)
        assert gap < allowed, f"no commit for {gap:.1f} s while a worker was alive (allowed {allowed:.1f} s)"
        assert check_samples(tmp_path / "res" / "k.zarr") == (64, 0)
        workers = {str(w) for w in Archive.open(tmp_path / "res" / "k.zarr").read("worker")}
        assert len(workers) == 2  # both evaluated (before the freeze); the frozen one's last job went elsewhere
    finally:
        cluster.close()
    print(f"frozen worker: longest pause between commits {gap:.1f} s (stall {stall:.0f} s, fetch timeout "
          f"{gather:.0f} s); all 64 samples ok")
