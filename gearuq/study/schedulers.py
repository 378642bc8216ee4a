"""Where the chunks of a run are evaluated: in this process, on a local Dask cluster, or on an existing one.

Schedulers: ``synchronous`` (in this process), ``local`` (a Dask LocalCluster of
single-threaded worker processes, one per core, kept warm for the whole run), or
the address of an existing Dask scheduler (checked by :func:`check_scheduler`
before a run writes anything). Results come back in completion order; the caller
writes them (it is the archive's only writer). A bounded window of chunks is in
flight (:data:`IN_FLIGHT_PER_THREAD` per worker thread), topped up as results
arrive and read from the tasks only then, so the run process and the scheduler
hold the same whatever the number of chunks.

No wait of the run process is unbounded (:class:`Patience` holds every bound).
The loop only sleeps in bounded waits and sorts the futures by their state
itself: a finished result is fetched with a timeout, and a result that died with
its worker is left to the scheduler, which computes it again (the run still
holds its future); at most one fetch may time out per pass, so the watchdogs run
on time. Every ``poll`` seconds the watchdogs ask the scheduler (with a timeout)
which workers are alive (a worker is alive when its heartbeat changed within
``stall`` seconds): a job held by a frozen worker, or whose result could not be
fetched twice, is duplicated onto a live worker (the first copy to finish wins;
evaluations are deterministic); with no live worker for ``no_worker`` seconds,
everything unresolved is recorded failed with the reason, and the run ends. A
chunk whose worker dies (twice, with the local cluster's ``allowed-failures``) is
retried sample by sample, so a sample that kills its worker every time is
recorded failed with the full reason while the others of its chunk complete.
"""

from __future__ import annotations

import asyncio
import logging
import os
import socket
import subprocess
import sys
import time
from collections import deque
from collections.abc import Generator, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from itertools import count
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import UsageError
from .execute import ChunkResult, evaluate_chunk, worker_name
from .models import Model
from .status import Status

__all__ = ["Task", "Session", "run_chunks", "Patience", "check_scheduler", "SchedulerError", "MAX_WORKERS"]

#: The most worker processes ``--workers`` and ``[execution] workers`` accept.
MAX_WORKERS = 4096
_EXAMPLE = "tcp://HOST:PORT, e.g. tcp://10.0.0.5:8786"


class SchedulerError(UsageError):
    """A scheduler address that cannot be used (exit status 2): one line naming the address and what was tried."""


@dataclass(frozen=True)
class Task:
    """A unit of work: the sample indices of one archive chunk still to evaluate, and their inputs."""

    chunk: int
    index: NDArray[np.int64]
    inputs: dict[str, NDArray[np.float64]]


@dataclass(frozen=True)
class Patience:
    """The bound of every wait of a run on a Dask cluster [s]; the environment variables override the defaults."""

    poll: float = 1.0  # between two passes of the watchdogs
    gather: float = 10.0  # to fetch one finished result (GEARUQ_GATHER_TIMEOUT)
    rpc: float = 5.0  # one question to the scheduler
    stall: float = 60.0  # without a heartbeat, after which a worker counts as frozen (GEARUQ_STALL_TIMEOUT)
    no_worker: float = 300.0  # without a live worker, after which what remains is failed (GEARUQ_NO_WORKER_TIMEOUT)
    connect: float = 10.0  # to connect to a scheduler (GEARUQ_CONNECT_TIMEOUT)
    warm: float = 300.0  # for the workers' warm-up (loading the compiled kernels)

    @classmethod
    def from_environment(cls, environ: Mapping[str, str] | None = None) -> Patience:
        env = os.environ if environ is None else environ
        values: dict[str, float] = {}
        for name, var in (("gather", "GEARUQ_GATHER_TIMEOUT"), ("stall", "GEARUQ_STALL_TIMEOUT"),
                          ("no_worker", "GEARUQ_NO_WORKER_TIMEOUT"), ("connect", "GEARUQ_CONNECT_TIMEOUT")):
            text = env.get(var, "").strip()
            if not text:
                continue
            try:
                value = float(text)
            except ValueError:
                value = float("nan")
            if not 0.0 < value < 1e6:
                raise UsageError(f"{var}={text!r}: must be a number of seconds above 0")
            values[name] = value
        return cls(**values)


def _lost(task: Task, reason: str) -> ChunkResult:
    n = len(task.index)
    return ChunkResult(task.index, {}, np.full(n, Status.FAILED, dtype=np.int8), [reason] * n,
                       np.full(n, np.nan), "", 0)


def _warm(model: Model) -> str:
    """Load the compiled kernels once per worker (numba's on-disk cache) before the real work."""
    model.warm()
    return worker_name()


# -- checking an address -------------------------------------------------------------------------------------------

def check_scheduler(address: str, timeout: float = 5.0) -> str:
    """The normalised address of the Dask scheduler at ``address`` (``tcp://HOST:PORT``; the scheme may be left
    out), after checking its form, resolving its host, connecting, and asking it what it is; otherwise
    :class:`SchedulerError` with one line naming the address and what was tried."""
    where = f"scheduler {address!r}"
    if not address or address != address.strip() or any(c.isspace() or not c.isprintable() for c in address):
        raise SchedulerError(f"{where}: empty, or contains spaces or control characters; expected {_EXAMPLE}")
    from distributed.comm.addressing import parse_address, parse_host_port

    full = address if "://" in address else "tcp://" + address
    try:
        scheme, location = parse_address(full, strict=True)
    except ValueError as err:
        raise SchedulerError(f"{where}: malformed ({err}); expected {_EXAMPLE}") from None
    if scheme != "tcp":
        return _check_by_connecting(address, where, timeout)
    try:
        host, port = parse_host_port(location)
    except (ValueError, TypeError) as err:
        raise SchedulerError(f"{where}: malformed ({err}); expected {_EXAMPLE}") from None
    if not host:
        raise SchedulerError(f"{where}: no host; expected {_EXAMPLE}")
    if not isinstance(port, int) or not 0 < port < 65536:
        raise SchedulerError(f"{where}: port {port} is outside 1..65535")
    try:
        socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except (socket.gaierror, UnicodeError) as err:
        raise SchedulerError(f"{where}: cannot resolve the host {host!r} ({getattr(err, 'strerror', None) or err})"
                             ) from None
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except ConnectionRefusedError:
        raise SchedulerError(f"{where}: connection refused by {host}:{port} (no scheduler listening there)") from None
    except TimeoutError:
        raise SchedulerError(f"{where}: no answer from {host}:{port} within {timeout:g} s (host down or "
                             "firewalled)") from None
    except OSError as err:
        raise SchedulerError(f"{where}: cannot connect to {host}:{port} ({err.strerror or err})") from None
    normalised = f"tcp://{host}:{port}" if ":" not in host else f"tcp://[{host}]:{port}"
    try:
        answer = min(timeout, 3.0)  # a scheduler answers in milliseconds once connected
        identity = asyncio.run(asyncio.wait_for(_identity(normalised, answer), answer))
    except BaseException as err:  # noqa: BLE001 - a non-Dask service makes the comm raise anything (MemoryError seen)
        if isinstance(err, KeyboardInterrupt):
            raise
        raise SchedulerError(f"{where}: {host}:{port} accepts connections but does not answer as a Dask scheduler "
                             f"({type(err).__name__})") from None
    kind = identity.get("type") if isinstance(identity, dict) else None
    if kind != "Scheduler":
        raise SchedulerError(f"{where}: {host}:{port} is a Dask {kind or 'service'}, not a scheduler")
    return normalised


async def _identity(address: str, timeout: float) -> Any:
    from distributed.comm import connect

    comm = await connect(address, timeout=timeout)
    try:
        await comm.write({"op": "identity", "reply": True})
        return await comm.read()
    finally:
        comm.abort()


def _check_by_connecting(address: str, where: str, timeout: float) -> str:
    """Schemes other than tcp (tls, ucx, ws, ...) need the Dask configuration (security, transports): connect."""
    from dask.distributed import Client

    try:
        client = Client(address, timeout=f"{timeout}s", set_as_default=False)
    except BaseException as err:  # noqa: BLE001 - whatever the transport raises, it is the same answer
        if isinstance(err, KeyboardInterrupt):
            raise
        first = str(err).splitlines()[0] if str(err) else ""
        raise SchedulerError(f"{where}: cannot connect ({type(err).__name__}{': ' + first if first else ''})"
                             ) from None
    try:
        client.close(timeout=timeout)
    except Exception:  # noqa: BLE001, S110 - the connection worked; closing it is best effort
        pass
    return address


# -- the loop ------------------------------------------------------------------------------------------------------

Unit = tuple[int, int | None]  # (chunk, position of a sample in it; None: the whole chunk)
Done = tuple[Task, ChunkResult]

#: Units in flight per worker thread: the one it runs, the next one waiting on the scheduler, and one more that
#: covers the run process writing a chunk while the worker finishes the two. The window bounds what the run process
#: and the scheduler hold (the tasks' inputs and states, the futures) whatever the number of chunks.
IN_FLIGHT_PER_THREAD = 3


@dataclass
class _Job:
    unit: Unit
    task: Task
    future: Any
    gather_failures: int = 0
    duplicated: bool = False
    on_stalled: bool = False


async def _first_settled(futures: Sequence[Any], timeout: float) -> None:
    """Return when one of ``futures`` finishes, errs or is cancelled, or after ``timeout`` seconds.

    Not ``distributed.wait(..., return_when="FIRST_COMPLETED")``: that leaves one task waiting on every other
    future behind each call (until that future settles), so a loop that waits once per result on F futures in
    flight piles up F per pass: 4 million waiting tasks (12.6 GB) by the middle of a run of 4096 chunks. The
    waits started here are cancelled on the way out."""
    waits = [asyncio.ensure_future(f._state.wait()) for f in futures]
    try:
        await asyncio.wait(waits, timeout=timeout, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for w in waits:
            w.cancel()


@dataclass
class _Loop:
    """The run's Dask loop: submits the tasks through a bounded window and yields (task, result) per chunk, each
    exactly once.

    At most ``window`` units (:data:`IN_FLIGHT_PER_THREAD` per worker thread) are in flight; the next is submitted
    as one resolves, before its result is handed on (the workers compute while the caller writes), and a task is
    read from ``tasks`` only then. Every pass works on the units in flight, never on all the run's: the memory and
    CPU of the run process do not grow with the number of chunks. A chunk leaves the loop when its result is
    yielded: nothing is kept per finished chunk."""

    client: Any
    model: Model
    tasks: Iterable[Task]
    patience: Patience
    cluster: Any = None
    n_workers: int = 0
    per_thread: int = IN_FLIGHT_PER_THREAD
    jobs: dict[Any, _Job] = field(default_factory=dict)
    flying: dict[Unit, None] = field(default_factory=dict)  # submitted, not resolved (insertion-ordered set)
    queue: deque[Unit] = field(default_factory=deque)  # to submit before the next task: samples of a split chunk
    by_chunk: dict[int, Task] = field(default_factory=dict)  # the chunks taken from ``tasks`` and not yet yielded
    split: dict[int, dict[int, ChunkResult]] = field(default_factory=dict)  # chunk -> position -> result
    heartbeats: dict[str, tuple[Any, float]] = field(default_factory=dict)  # worker -> (last_seen, when changed)
    no_live_since: float | None = None
    last_check: float = 0.0
    window: int = 0
    progressed: bool = False  # the last pass resolved a unit
    _keys: Iterator[int] = field(default_factory=count)
    _tag: str = field(default_factory=lambda: f"{os.getpid()}-{time.monotonic_ns()}")

    def __post_init__(self) -> None:
        self._pending_tasks: Iterator[Task] | None = iter(self.tasks)
        self.window = max(self.window, self.per_thread * max(self.n_workers, 1))

    # bookkeeping
    def _task(self, unit: Unit) -> Task:
        task = self.by_chunk[unit[0]]
        return task if unit[1] is None else _one(task, unit[1])

    def _take(self) -> Unit | None:
        """The next unit to submit: a sample of a split chunk first, then the next task (None: none left)."""
        if self.queue:
            return self.queue.popleft()
        if self._pending_tasks is None:
            return None
        task = next(self._pending_tasks, None)
        if task is None:
            self._pending_tasks = None
            return None
        self.by_chunk[task.chunk] = task
        return (task.chunk, None)

    def _top_up(self) -> Iterator[Done]:
        """Submit units until the window is full (or none is left)."""
        while len(self.flying) < self.window:
            unit = self._take()
            if unit is None:
                return
            done = self._submit(unit)
            if done is not None:
                yield done

    def _submit(self, unit: Unit, workers: list[str] | None = None) -> Done | None:
        """Submit ``unit`` (another copy of it with ``workers``); a unit that cannot be submitted is resolved as lost
        (the chunk it completes, if any, is returned)."""
        self.flying[unit] = None
        task = self._task(unit)
        key = f"gearuq-chunk-{unit[0]}-{'all' if unit[1] is None else unit[1]}-{next(self._keys)}-{self._tag}"
        where: dict[str, Any] = {"workers": workers, "allow_other_workers": True} if workers else {}
        try:
            fut = self.client.submit(evaluate_chunk, self.model, task.index, task.inputs, pure=False, key=key,
                                     **where)
        except Exception as err:  # noqa: BLE001 - a closed client: the unit cannot run any more
            return self._resolve(unit, _lost(task, f"could not be submitted to the cluster: "
                                                   f"{type(err).__name__}: {err}"))
        self.jobs[fut] = _Job(unit, task, fut)
        return None

    def _release(self, unit: Unit) -> None:
        for fut, job in list(self.jobs.items()):
            if job.unit == unit:
                del self.jobs[fut]
                try:
                    fut.release()
                except Exception:  # noqa: BLE001, S110 - forgetting a future is best effort
                    pass

    def _resolve(self, unit: Unit, result: ChunkResult) -> Done | None:
        """Record the result of ``unit`` (once: a unit not in flight is already resolved); the chunk it completes,
        if any, is returned."""
        self._release(unit)
        if unit not in self.flying:
            return None
        del self.flying[unit]
        self.progressed = True
        chunk, pos = unit
        task = self.by_chunk[chunk]
        if pos is None:
            del self.by_chunk[chunk]
            return task, result
        parts = self.split[chunk]
        parts[pos] = result
        if len(parts) < len(task.index):
            return None
        del self.split[chunk], self.by_chunk[chunk]
        return task, _assemble(task, parts)

    def _resolved(self, unit: Unit, result: ChunkResult) -> Iterator[Done]:
        """As :meth:`_resolve`, then top the window up before the chunk is handed on (the workers compute while the
        caller writes it)."""
        done = self._resolve(unit, result)
        yield from self._top_up()
        if done is not None:
            yield done

    def _split(self, unit: Unit) -> Iterator[Done]:
        """A chunk whose worker was lost: evaluate its samples one by one (through the window, before new chunks)."""
        self._release(unit)
        if unit not in self.flying:
            return
        del self.flying[unit]
        self.split[unit[0]] = {}
        self.queue.extendleft((unit[0], i) for i in reversed(range(len(self.by_chunk[unit[0]].index))))
        yield from self._top_up()

    def _fail_all(self, reason: str) -> Iterator[Done]:
        """Record every unit not yet resolved (in flight, queued, or not yet taken from the tasks) failed."""
        while (unit := self._take()) is not None:
            self.flying[unit] = None
        for unit in list(self.flying):
            done = self._resolve(unit, _lost(self._task(unit), reason))
            if done is not None:
                yield done

    def busy(self) -> bool:
        """Whether any unit is unresolved (in flight, queued, or not yet taken from the tasks)."""
        return bool(self.flying or self.queue or self._pending_tasks is not None)

    # the loop
    def run(self) -> Iterator[Done]:
        if self.cluster is None:  # an existing cluster: the window from its threads
            self._size_window(self._workers())
        yield from self._top_up()
        self.last_check = time.monotonic()
        while self.busy():
            self._sleep()
            yield from self._collect()
            if time.monotonic() - self.last_check >= self.patience.poll:
                self.last_check = time.monotonic()
                stop = yield from self._watch()
                if stop:
                    return
            yield from self._top_up()
            if not self.jobs and self.flying:  # nothing running for what is in flight (a safety net): resubmit
                for unit in list(self.flying):
                    done = self._submit(unit)
                    if done is not None:
                        yield done

    def _sleep(self) -> None:
        """Wait until a future in flight changes state, at most ``poll`` seconds (only a bounded sleep here).

        On this session's client: ``dask.distributed.wait`` uses the *default* client, and the run's client is not
        one (``set_as_default=False``), so it raised at once and the loop spun, about 12,000 passes a second that
        took half a core from the workers (the model ran 1.5 times slower inside two workers than in two plain
        processes; benchmarks/dask_overhead.py). Its waits are cancelled after each pass (:func:`_first_settled`)."""
        pending = [f for f in self.jobs if f.status in ("pending", "lost")]
        if not pending:
            # every job settled: a window whose chunks finish while the caller writes (fast chunks) is sorted out at
            # once; what the last pass could not sort out (a result held by a frozen worker) waits
            collectable = any(f.status != "finished" or not j.on_stalled for f, j in self.jobs.items())
            if not (collectable and self.progressed):
                time.sleep(min(self.patience.poll, 0.2))
            return
        t0 = time.monotonic()
        try:
            self.client.sync(_first_settled, pending, self.patience.poll,
                             callback_timeout=self.patience.poll + self.patience.rpc)
        except Exception:  # noqa: BLE001, S110 - a cancelled future, a closed client: sorted out below
            if time.monotonic() - t0 < 0.01:  # it failed at once (a closed client): never spin
                time.sleep(0.05)

    def _collect(self) -> Iterator[Done]:
        """Sort out every future in flight by its state; fetch finished results (at most one fetch may time out)."""
        budget = True
        self.progressed = False
        for fut, job in list(self.jobs.items()):
            if fut not in self.jobs:  # released with its unit meanwhile
                continue
            state = fut.status
            if state == "finished":
                if not budget or job.on_stalled:
                    continue
                try:
                    result = fut.result(timeout=self.patience.gather)
                except (TimeoutError, asyncio.CancelledError, OSError):
                    # its worker died (or froze) holding the result: the scheduler computes it again
                    job.gather_failures += 1
                    budget = False
                    continue
                except Exception:  # noqa: BLE001, S112 - it changed state meanwhile: the next pass sees it
                    continue
                if isinstance(result, ChunkResult):
                    yield from self._resolved(job.unit, result)
            elif state == "error":
                try:
                    err: BaseException | None = fut.exception(timeout=self.patience.gather)
                except Exception as exc:  # noqa: BLE001 - the error itself could not be fetched
                    err = exc
                if job.unit[1] is None and len(job.task.index) > 1:
                    yield from self._split(job.unit)
                else:
                    yield from self._resolved(job.unit, _lost(job.task, f"lost on the cluster: {type(err).__name__}: "
                                                                        f"{err}"))
            elif state == "cancelled":  # the scheduler forgot it (restarted, or the client reconnected)
                del self.jobs[fut]
                if job.unit in self.flying and not any(j.unit == job.unit for j in self.jobs.values()):
                    done = self._submit(job.unit)
                    if done is not None:
                        yield done

    def _scheduler(self, method: str, **kwargs: Any) -> Any:
        return self.client.sync(getattr(self.client.scheduler, method), callback_timeout=self.patience.rpc, **kwargs)

    def _workers(self) -> dict[str, Any]:
        """The scheduler's workers (address -> info), asked with a timeout; none when it does not answer."""
        try:
            info = self.client.sync(self.client._update_scheduler_info, n_workers=-1,
                                    callback_timeout=self.patience.rpc)
            return dict(info.get("workers", {})) if isinstance(info, Mapping) else {}
        except Exception:  # noqa: BLE001 - an unresponsive scheduler: no live worker
            return {}

    def _size_window(self, workers: Mapping[str, Any]) -> None:
        """An existing cluster's window follows its worker threads (kept while it has none: they may come back)."""
        threads = sum(int(w.get("nthreads", 1) or 1) if isinstance(w, Mapping) else 1 for w in workers.values())
        if threads:
            self.window = self.per_thread * threads

    def _watch(self) -> Generator[Done, None, bool]:
        """The watchdogs; the generator's value is True when the run must end (no live worker)."""
        now = time.monotonic()
        if self.cluster is not None and self.n_workers and len(self.cluster.workers) < self.n_workers:
            try:  # a nanny closed for good: start another (non-blocking)
                self.cluster.scale(self.n_workers)
            except Exception:  # noqa: BLE001, S110 - the watchdog below bounds a cluster that cannot recover
                pass
        workers = self._workers()
        if self.cluster is None:
            self._size_window(workers)
        live = set()
        for address, w in workers.items():
            seen = w.get("last_seen") if isinstance(w, Mapping) else None
            before = self.heartbeats.get(address)
            if before is None or before[0] != seen:
                self.heartbeats[address] = (seen, now)
            if now - self.heartbeats[address][1] < self.patience.stall:
                live.add(address)
        stalled = set(workers) - live
        if live:
            self.no_live_since = None
        elif self.no_live_since is None:
            self.no_live_since = now
        elif now - self.no_live_since > self.patience.no_worker:
            reason = (f"lost on the cluster: no live Dask worker for {self.patience.no_worker:.0f} s (the scheduler "
                      f"knows {len(workers)} worker(s), {len(stalled)} not heard from for "
                      f"{self.patience.stall:.0f} s); --resume evaluates it again")
            yield from self._fail_all(reason)
            return True
        stuck_results = [j for j in self.jobs.values() if j.gather_failures >= 2]
        if live and (stalled or stuck_results):
            try:
                keys = [f.key for f in self.jobs]
                holders = self._scheduler("who_has", keys=keys)
                running = self._scheduler("processing", workers=sorted(stalled)) if stalled else {}
            except Exception:  # noqa: BLE001 - no answer this time: the next pass asks again
                return False
            held = {k for k, ws in dict(holders).items() if ws and set(ws) <= stalled}
            on_stalled = held | {k for w in stalled for k in dict(running).get(w, ())}
            stuck: list[Unit] = []
            for fut, job in self.jobs.items():
                job.on_stalled = fut.key in held  # fetching its result would only time out
                if (fut.key in on_stalled or job.gather_failures >= 2) and not job.duplicated \
                        and job.unit not in stuck:
                    stuck.append(job.unit)
            for unit in stuck:
                done = self._submit(unit, workers=sorted(live))
                if done is not None:
                    yield done
                for job in self.jobs.values():
                    if job.unit == unit:
                        job.duplicated = True  # one copy per unit: the first to finish wins
        return False


class Session:
    """One scheduler session for a whole run: the local cluster (or the connection to an existing scheduler) is
    started on first use, its workers warmed once, and kept for every round of the run; :meth:`close` (or leaving the
    ``with`` block, on any exit: an error, Ctrl-C) closes it within a bound.

    A LocalCluster costs 1.3 to 2.7 s to start and warm on this machine; the convergence rounds of a run used to pay
    it once per round. The Dask settings of the run (``allowed-failures``, ``lost-worker-timeout``, ...) stay set
    while the session is open: the scheduler reads them when a worker dies.
    """

    def __init__(self, scheduler: str, workers: int | None, patience: Patience | None = None) -> None:
        self.scheduler = scheduler
        self.workers = workers
        self.patience = patience or Patience.from_environment()
        self.starts = 0  # clusters started (or connections made) by this session
        self.start_seconds = 0.0  # their cost: start, connection and warm-up [s]
        self._client: Any = None
        self._cluster: Any = None
        self._config: Any = None
        self._warmed: set[str] = set()  # model references whose kernels the workers loaded
        self._compilers: list[subprocess.Popen[bytes]] = []  # compile the kernels of a cold run (compile_commands)

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _settings(self) -> dict[str, Any]:
        import dask

        settings: dict[str, Any] = {"distributed.comm.timeouts.connect": f"{self.patience.connect}s"}
        if self.scheduler == "local":
            # worker-saturation 1.0: a worker holds only the task it runs, so a dying worker is blamed for that task
            # alone; allowed-failures 1: a chunk is split after two deaths, a sample recorded failed after two;
            # lost-worker-timeout 1 h: the LocalCluster would otherwise close for good a nanny whose worker is
            # restarting when its check comes (15 s after a death), and run out of workers. Set for the whole
            # session: it is read when a worker dies. No MALLOC_TRIM_THRESHOLD_ for the workers: setting any glibc
            # malloc threshold disables the dynamic mmap threshold, so every large temporary array of the chain was
            # mmapped and page-faulted afresh (2.3 times slower evaluation, measured). The workers' statistical
            # profiler samples every thread's stack every 10 ms: not needed here. The event-loop tick (every 20 ms in
            # every worker and in the run process, only to warn of a blocked loop) preempted the workers' evaluation
            # about 100 times a second: at 1 s, a worker's wall time per evaluation fell from 1.13-1.14 to 1.09-1.10
            # times its CPU time (docs/scale.md, "Inside the workers").
            environ = {k: v for k, v in dask.config.get("distributed.nanny.pre-spawn-environ", {}).items()
                       if k != "MALLOC_TRIM_THRESHOLD_"}
            settings.update({"distributed.scheduler.worker-saturation": 1.0,
                             "distributed.scheduler.allowed-failures": 1,
                             "distributed.deploy.lost-worker-timeout": "1h",
                             "distributed.nanny.pre-spawn-environ": environ,
                             "distributed.worker.profile.enabled": False,
                             "distributed.admin.tick.interval": "1s"})
        return settings

    def _start(self) -> None:
        import dask
        from dask.distributed import Client, LocalCluster

        t_start = time.perf_counter()
        self._config = dask.config.set(self._settings())
        self._config.__enter__()
        try:
            if self.scheduler == "local":
                self._cluster = _start_local(LocalCluster, self.n_workers)
                self._client = Client(self._cluster, timeout=f"{self.patience.connect}s", set_as_default=False)
            else:
                try:
                    self._client = Client(self.scheduler, timeout=f"{self.patience.connect}s", set_as_default=False)
                except BaseException as err:  # noqa: BLE001 - the scheduler went away since it was checked
                    if isinstance(err, KeyboardInterrupt):
                        raise
                    raise SchedulerError(f"scheduler {self.scheduler!r}: cannot connect ({type(err).__name__}: "
                                         f"{err})") from None
        except BaseException:
            self.close()
            raise
        self.starts += 1
        self.start_seconds += time.perf_counter() - t_start

    @property
    def n_workers(self) -> int:
        return self.workers or os.cpu_count() or 1

    def _compile_ahead(self, model: Model) -> None:
        """With cold kernels, compile them once, in processes of their own side by side, while the local cluster
        starts: the workers then load them, instead of every worker compiling them itself (about 17 s each). Only an
        optimisation: a command that cannot start, or fails, leaves the workers to compile for themselves."""
        if self.scheduler != "local" or self._compilers:
            return
        compile_commands = getattr(model, "compile_commands", None)  # a Model of the user's may not have it
        commands = compile_commands() if compile_commands is not None else []
        # the import path of this process, as the spawned workers get it (not only PYTHONPATH and the folder)
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
        for command in commands:
            try:
                self._compilers.append(subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                                        stderr=subprocess.DEVNULL, env=env))
            except OSError:
                pass

    def _stop_compilers(self, wait: float) -> None:
        """Wait for the compiling processes, ``wait`` seconds in all; kill those still running then."""
        compilers, self._compilers = self._compilers, []
        deadline = time.perf_counter() + wait
        try:
            for compiler in compilers:
                try:  # a failure only means that the workers compile for themselves
                    compiler.wait(timeout=max(deadline - time.perf_counter(), 0.0))
                except subprocess.TimeoutExpired:
                    pass
        finally:  # every one, also when the wait is interrupted
            for compiler in compilers:
                if compiler.poll() is None:
                    compiler.kill()
                    compiler.wait()

    def _warm(self, model: Model) -> None:
        if model.reference in self._warmed:
            return
        t0 = time.perf_counter()
        self._stop_compilers(self.patience.warm)
        left = max(self.patience.warm - (time.perf_counter() - t0), 1.0)  # one bound for the compile and the warm-up
        try:
            self._client.sync(self._client._run, _warm, model, on_error="ignore", callback_timeout=left)
        except Exception:  # noqa: BLE001, S110 - warm-up is an optimisation; the tasks report real errors
            pass
        self._warmed.add(model.reference)
        self.start_seconds += time.perf_counter() - t0

    def run(self, model: Model, tasks: Iterable[Task], timings: dict[str, float] | None = None
            ) -> Iterator[tuple[Task, ChunkResult]]:
        """Evaluate ``tasks`` and yield (task, result) as each finishes (in completion order), each exactly once.

        ``tasks`` is read as the window of chunks in flight moves on (a generator keeps only those in memory). Every
        wait is bounded (:class:`Patience`, module docstring): a lost result is computed again or recorded
        failed with the full reason; a run whose cluster has no live worker for ``no_worker`` seconds records what
        remains as failed. It never hangs. ``timings["cluster_start"]``: what this call spent starting the session
        (0 when it was already open).
        """
        if self.scheduler == "synchronous":
            for task in tasks:
                yield task, evaluate_chunk(model, task.index, task.inputs)
            return
        before = self.start_seconds
        if self._client is None:
            self._compile_ahead(model)  # a round has work: with cold kernels, compile them while the cluster starts
            self._start()
        self._warm(model)
        if timings is not None:  # cluster start and warm-up: not part of the evaluation phase
            timings["cluster_start"] = self.start_seconds - before
        loop = _Loop(self._client, model, tasks, self.patience, self._cluster,
                     self.n_workers if self._cluster is not None else 0)
        yield from loop.run()

    def close(self) -> None:
        """Close the client and the local cluster, each within a bound (idempotent)."""
        self._stop_compilers(0.0)
        client, cluster, self._client, self._cluster = self._client, self._cluster, None, None
        _close(client, cluster, self.patience)
        config, self._config = self._config, None
        if config is not None:
            config.__exit__(None, None, None)
        self._warmed.clear()


def run_chunks(model: Model, tasks: Iterable[Task], *, scheduler: str, workers: int | None,
               timings: dict[str, float] | None = None,
               patience: Patience | None = None) -> Iterator[tuple[Task, ChunkResult]]:
    """Evaluate ``tasks`` in a :class:`Session` of their own (started and closed here): :meth:`Session.run`."""
    with Session(scheduler, workers, patience) as session:
        yield from session.run(model, tasks, timings)


def _worker_preloads() -> tuple[list[str], list[Any]]:
    """:mod:`.closing_worker`'s preload, which stops a closing worker's process writing to the run's stderr, then the
    Dask worker preloads of the configuration (``distributed.worker.preload`` and its argv). First, because Dask tears
    the preloads down in reverse order: the user's teardowns run before the stderr is silenced, and what they print
    is kept."""
    import dask

    from .closing_worker import PRELOAD

    preload = dask.config.get("distributed.worker.preload", None) or []
    preload = [preload] if isinstance(preload, str) else list(preload)
    argv = list(dask.config.get("distributed.worker.preload-argv", None) or [])
    if argv and not isinstance(argv[0], str):  # one argument list per preload: none for this one
        argv.insert(0, [])
    return [PRELOAD] + preload, argv


def _start_local(local_cluster: Any, n_workers: int, attempts: int = 3) -> Any:
    """A LocalCluster of ``n_workers`` single-threaded worker processes; started again when a worker dies while it
    starts (its nanny then fails); :class:`SchedulerError` after ``attempts`` failures."""
    preload, preload_argv = _worker_preloads()
    for attempt in range(1, attempts + 1):
        try:
            return local_cluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                 dashboard_address=":0",  # any free port: never collides with another cluster
                                 # CRITICAL: Dask's ERROR records (a heartbeat that meets a closed scheduler at the
                                 # end, a worker killed under it) come with tracebacks; what they mean for the run
                                 # (a result computed again, or a sample recorded as failed with the reason) the
                                 # run handles and records itself. It lasts while a worker lives: from its close on,
                                 # the preload keeps the worker's process off the run's stderr (closing_worker)
                                 silence_logs=logging.CRITICAL, memory_limit=0, death_timeout=15,
                                 preload=preload, preload_argv=preload_argv)
        except (RuntimeError, OSError, TimeoutError) as err:
            if attempt == attempts:
                raise SchedulerError(f"could not start the local Dask cluster of {n_workers} workers "
                                     f"({attempts} attempts; last: {type(err).__name__}: {err})") from None
    raise AssertionError("unreachable")  # pragma: no cover


def _close(client: Any, cluster: Any, patience: Patience) -> None:
    """Close the client and the local cluster, each within a bound (workers of a dead run close themselves)."""
    for thing in (client, cluster):
        if thing is None:
            continue
        try:
            thing.close(timeout=2 * patience.connect)
        except Exception:  # noqa: BLE001, S110 - best effort: the process is about to move on
            pass


def _one(task: Task, i: int) -> Task:
    return Task(task.chunk, task.index[i:i + 1], {k: v[i:i + 1] for k, v in task.inputs.items()})


def _assemble(task: Task, parts: Mapping[int, ChunkResult]) -> ChunkResult:
    """One chunk result from the results of its samples evaluated alone."""
    n = len(task.index)
    shapes = next((r.outputs for r in parts.values() if r.outputs), {})
    outputs = {k: np.full((n,) + v.shape[1:], np.nan) for k, v in shapes.items()}
    status = np.empty(n, dtype=np.int8)
    error, wall, workers = [""] * n, np.full(n, np.nan), set()
    for i, r in parts.items():
        for k in outputs:
            if k in r.outputs:
                outputs[k][i] = r.outputs[k][0]
        status[i], error[i], wall[i] = r.status[0], r.error[0], r.wall_time[0]
        if r.worker:
            workers.add(r.worker)
    return ChunkResult(task.index, outputs, status, error, wall, ",".join(sorted(workers)),
                       sum(r.model_calls for r in parts.values()))
