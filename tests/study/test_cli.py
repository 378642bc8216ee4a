"""Where the program meets the outside world: every argument checked before anything is written, one line per
environmental error, the small frictions of a first use, and a fuzz of the command line itself."""

from __future__ import annotations

import http.server
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gearuq.cli import main
from gearuq.study import plan as plan_module
from gearuq.study.archive import Archive, layout_order
from gearuq.study.errors import UsageError
from gearuq.study.plan import plan_study
from gearuq.study.progress import Progress
from gearuq.study.run import execute_study
from gearuq.study.schema import parse_study

from .. import _faults, _timing
from .conftest import user_study_text

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}


def study(tmp_path: Path, name: str = "k", **kw: object) -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(user_study_text(name=name, **{"samples": 8, "chunk": 8, "seed": 3, "resamples": 50, **kw}))
    return path


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def http_port():
    """A TCP port where an HTTP server (not a Dask scheduler) answers."""
    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args: object) -> None:  # the server's log is not the run's stderr
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield server.server_address[1]
    server.shutdown()


# -- arguments checked before anything is written ------------------------------------------------------------------

@pytest.mark.parametrize("address, says", [
    ("tcp://127.0.0.1:1", "connection refused by 127.0.0.1:1"),
    ("foo", "malformed"),
    ("FREE", "connection refused"),  # no scheme: tcp
    ("http://127.0.0.1:8786", "cannot connect"),
    ("tcp://nosuchhost.invalid:8786", "cannot resolve the host 'nosuchhost.invalid'"),
    ("tcp://127.0.0.1:99999", "port 99999 is outside 1..65535"),
    ("HTTP", "does not answer as a Dask scheduler"),
    ("", "empty"),
])
def test_a_bad_scheduler_address_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, http_port, address, says):
    address = {"FREE": f"127.0.0.1:{_free_port()}", "HTTP": f"tcp://127.0.0.1:{http_port}"}.get(address, address)
    path = study(tmp_path)
    out = tmp_path / "res"
    assert main(["run", str(path), "--out", str(out), "--scheduler", address]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and says in err and repr(address) in err, err
    assert not out.exists()  # no archive, no lock, not even the folder


@pytest.mark.parametrize("value", ["0", "-1", "4097", "x", "1.5"])
def test_workers_outside_1_to_4096_is_exit_2(tmp_path, capsys, value):
    path = study(tmp_path)
    for command in (["run", str(path), "--out", str(tmp_path / "res")], ["plan", str(path)]):
        with pytest.raises(SystemExit) as exit_:
            main(command + ["--workers", value])
        assert exit_.value.code == 2
        assert "--workers" in capsys.readouterr().err
    assert not (tmp_path / "res").exists()
    with pytest.raises(UsageError, match="must be an integer from 1 to 4096"):
        execute_study(path, out=tmp_path / "res", workers=0, quiet=True)


def test_more_workers_than_cores_is_a_warning_in_run_and_plan(tmp_path, capsys, monkeypatch):
    path = study(tmp_path)
    assert main(["run", str(path), "--out", str(tmp_path / "res"), "--quiet"]) == 0
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    # run: the warning comes before anything else (here: the archive exists already, exit 2)
    assert main(["run", str(path), "--out", str(tmp_path / "res"), "--scheduler", "local", "--workers", "3"]) == 2
    err = capsys.readouterr().err
    assert "warning: 3 local workers on 2 cores" in err and "already exists" in err
    assert main(["plan", str(path), "--scheduler", "local", "--workers", "8"]) == 0
    captured = capsys.readouterr()
    assert "warning: 8 local workers on 2 cores" in captured.err and "8 worker(s)" in captured.out


def test_resume_without_an_archive_names_the_path_or_starts_with_resume_or_start(tmp_path, capsys):
    path = study(tmp_path)
    out = tmp_path / "typo"
    assert main(["run", str(path), "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err
    assert str(out / "k.zarr") in err and "--resume-or-start" in err
    assert not out.exists()
    assert main(["run", str(path), "--out", str(out), "--quiet", "--resume-or-start"]) == 0
    summary = execute_study(path, out=out, quiet=True, resume_or_start=True)
    assert summary.evaluated == 0 and summary.counts["ok"] == 32


@pytest.mark.parametrize("design, samples, minimum", [("sobol", 2, 4), ("sobol", 1, 4), ("morris", 1, 2),
                                                      ("lhs", 1, 2), ("mc", 1, 2)])
def test_sample_counts_too_small_for_the_analysis_are_refused_with_the_minimum(tmp_path, capsys, design, samples,
                                                                               minimum):
    path = study(tmp_path, design=design, samples=samples)
    assert main(["validate", str(path)]) == 2
    assert f"it needs at least {minimum}" in capsys.readouterr().err


@pytest.mark.parametrize("design, samples", [("sobol", 4), ("morris", 2), ("lhs", 2), ("mc", 2)])
def test_at_the_minimum_sample_count_the_analysis_gives_numbers(tmp_path, design, samples):
    ds = __import__("gearuq").run_study(study(tmp_path, design=design, samples=samples), out=tmp_path / "res",
                                        quiet=True)
    index = {"sobol": "ST", "morris": "mu_star", "lhs": "std", "mc": "std"}[design]
    assert np.all(np.isfinite(ds[index].values)), ds[index].values


def test_progress_discounts_the_warm_up(monkeypatch):
    """Two workers; the first chunks take 30 s (starting, compiling), then a chunk of 10 samples every 1 s: the
    line says 'warming up' until both workers returned one, then the time left from the rate since."""
    clock = [0.0]
    monkeypatch.setattr(time, "perf_counter", lambda: clock[0])
    lines: list[str] = []

    class Stream:
        def write(self, text: str) -> None:
            lines.append(text)

        def flush(self) -> None:
            pass

    p = Progress(200, False, Stream(), workers=2)  # type: ignore[arg-type]
    for t in (30.0, 30.5, 31.5, 32.5):
        clock[0] = t
        p.last = -10.0  # print every update
        p.update(10)
    text = "".join(lines)
    first, _, *rest = [line for line in text.split("\n") if line]
    assert "warming up" in first
    assert rest[-1].endswith("left 16 s")  # 160 samples at 10 per second (not 200 s from the 40 s average)


# -- plan -------------------------------------------------------------------------------------------------------

def test_plan_runs_a_user_model_only_with_pilot(tmp_path, capsys, monkeypatch):
    marker = tmp_path / "imported"
    monkeypatch.setenv("GEARUQ_TEST_IMPORTED", str(marker))
    monkeypatch.setattr(plan_module, "PILOT_SECONDS", 0.2)
    path = tmp_path / "e.toml"
    path.write_text(user_study_text(name="k", samples=8, model="x", outputs='["y"]')
                    .replace("tests.study.models:x", "tests.study.evil_import:model"))
    assert main(["plan", str(path)]) == 0
    out = capsys.readouterr().out
    assert not marker.exists()
    assert "pilot batch      none" in out and "`plan --pilot` times it" in out and "unknown without a pilot" in out
    assert main(["plan", str(path), "--pilot"]) == 0
    assert marker.exists() and "ms per sample" in capsys.readouterr().out
    sys.modules.pop("tests.study.evil_import", None)


def _spread(values: list[float]) -> float:
    return max(values) / min(values)


def _three_agree(estimate: Callable[[], float]) -> None:
    """Three estimates agree within 20 %, beyond what the machine's own speed did meanwhile (a fixed kernel timed
    around each: the machine is shared, and a virtual CPU's speed changes from one second to the next). A burst of
    load from elsewhere can still spoil one set of three: up to three sets are tried."""
    tries = []
    for _ in range(3):
        speeds, estimates = [_timing.cpu_speed()], []
        for _ in range(3):
            estimates.append(estimate())
            speeds.append(_timing.cpu_speed())
        tries.append((estimates, speeds))
        if _spread(estimates) <= 1.2 * _spread(speeds):
            return
    pytest.fail(f"three plans disagree by more than 20 % in each of three tries: {tries}")


def test_plan_pilots_agree_within_20_percent(tmp_path):
    s = parse_study(user_study_text(name="k", samples=64, model="busy", chunk=64), tmp_path / "k.toml")
    _three_agree(lambda: plan_study(s, pilot=0).per_sample_s)


@pytest.mark.slow
def test_three_plans_of_the_main_study_agree_within_20_percent():
    import re

    def plan() -> float:
        r = subprocess.run([sys.executable, "-m", "gearuq", "plan", str(ROOT / "studies" / "sobol.toml")], env=ENV,
                           cwd=ROOT, capture_output=True, text=True, timeout=_timing.bound(120))
        assert r.returncode == 0, r.stderr
        found = re.search(r"([0-9.]+) ms per sample on one core \(fastest batch", r.stdout)
        assert found, r.stdout
        return float(found.group(1))

    _three_agree(plan)


def test_plan_of_a_huge_study_never_builds_its_design(tmp_path, monkeypatch):
    monkeypatch.setattr(plan_module, "PILOT_SECONDS", 0.2)
    text = user_study_text(name="k", samples=2**24, model="busy", chunk=8)
    s = parse_study(text.replace("chunk_size = 8", "chunk_size = 8\nmax_evaluations = 100000000"))
    t0 = time.monotonic()
    p = plan_study(s, pilot=0)
    assert p.evaluations == 2**24 * 4 and p.per_sample_s > 0
    assert time.monotonic() - t0 < _timing.bound(20)


# -- stable order, plain xarray -------------------------------------------------------------------------------

def test_exports_and_opens_are_the_same_in_every_process(tmp_path):
    """Two processes export one archive (CSV and netCDF) and list its variables: the same bytes, the same order,
    the documented one."""
    path = study(tmp_path)
    archive = execute_study(path, out=tmp_path / "res", quiet=True).path
    listing = ("import sys, gearuq; ds = gearuq.open_archive(sys.argv[1]); "
               "print(list(ds.data_vars)); print(list(ds.coords))")
    seen = []
    for k in range(2):
        for fmt in ("csv", "netcdf"):
            r = subprocess.run([sys.executable, "-m", "gearuq", "export", str(archive), "--format", fmt, "--out",
                                str(tmp_path / f"x{k}")], env=ENV, cwd=ROOT, capture_output=True, text=True,
                               timeout=_timing.bound(40))
            assert r.returncode == 0, r.stderr
        r = subprocess.run([sys.executable, "-c", listing, str(archive)], env=ENV, cwd=ROOT, capture_output=True,
                           text=True, timeout=_timing.bound(40))
        seen.append(r.stdout)
    for name in ("k_samples.csv", "k_indices.csv", "k.nc"):
        assert (tmp_path / "x0" / name).read_bytes() == (tmp_path / "x1" / name).read_bytes(), name
    assert seen[0] == seen[1]
    ds = Archive.open(archive).dataset()
    assert list(ds.data_vars) == layout_order(ds.data_vars, ds.attrs)
    assert list(ds.data_vars)[:6] == ["x1", "x2", "design_unit", "design_block", "design_role", "y"]
    header = (tmp_path / "x0" / "k_samples.csv").read_text().splitlines()[0]
    assert header == "sample,x1,x2,y,z,status,error,wall_time,worker,design_block,design_role"


def test_the_plain_xarray_recipe_of_the_archive_format_runs_without_gearuq(tmp_path):
    """The recipe of docs/archive-format.md (where, sel, to_netcdf after leaving out the attributes netCDF-3 cannot
    hold), run in a fresh interpreter on a gearuq archive, imports no gearuq module."""
    import re

    doc = (ROOT / "docs" / "archive-format.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", doc, re.S)
    recipe = next(b for b in blocks if "ok = ds.where(" in b and "to_netcdf" in b)
    path = study(tmp_path, name="sobol")
    (tmp_path / "results").mkdir()
    execute_study(path, out=tmp_path / "results", quiet=True)
    code = recipe + "\nimport sys\nassert not [m for m in sys.modules if m.startswith('gearuq')], 'gearuq imported'\n" \
        "print(sorted(xr.open_dataset('sobol.nc').data_vars)[:3], table.shape)\n"
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                       env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"}, timeout=_timing.bound(60))
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "sobol.nc").stat().st_size > 0


# -- the small frictions --------------------------------------------------------------------------------------

def test_the_lock_file_is_removed_on_exit_and_a_stale_one_taken_over(tmp_path, capsys):
    path = study(tmp_path, model="slow_counting", samples=16)
    out = tmp_path / "res"
    lock = out / "k.zarr.lock"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0
    assert not lock.exists()
    path.write_text(path.read_text().replace("seed = 3", "seed = 4"))
    assert main(["run", str(path), "--out", str(out), "--quiet", "--resume"]) == 2  # refused: lock removed too
    assert not lock.exists()
    capsys.readouterr()
    killed = subprocess.run(_faults.command("run", str(path), "--out", str(tmp_path / "b"), "--quiet"), cwd=ROOT,
                            env={**ENV, "GEARUQ_FAULT": "after_chunk:2"}, capture_output=True, text=True,
                            timeout=_timing.bound(60))
    assert killed.returncode == -signal.SIGKILL
    stale = tmp_path / "b" / "k.zarr.lock"
    assert stale.exists() and "pid" in stale.read_text()
    assert main(["run", str(path), "--out", str(tmp_path / "b"), "--resume"]) == 0
    assert "took over the lock of a run that is gone (pid" in capsys.readouterr().err
    assert not stale.exists()


def test_a_lock_file_removed_while_another_run_opens_it_gives_one_writer(tmp_path, monkeypatch):
    """B opens the lock file while A holds it; A ends (removes it, unlocks); B locks the removed file: B must see
    that the path no longer names what it locked, and take the lock the path names, so that C is refused."""
    import builtins

    from gearuq.study import lock as lock_module
    from gearuq.study.errors import ArchiveError

    archive = tmp_path / "k.zarr"
    path = lock_module.lock_path(archive)
    real_open = builtins.open
    early: list[object] = []
    with lock_module.writer_lock(archive):
        early.append(real_open(path, "a+"))  # B's handle, opened before A's end
    calls = iter(early)

    def opening(file: object, *args: object, **kw: object) -> object:
        if Path(str(file)) == path:
            return next(calls, None) or real_open(file, *args, **kw)  # type: ignore[call-overload]
        return real_open(file, *args, **kw)  # type: ignore[call-overload]

    monkeypatch.setattr(builtins, "open", opening)
    with lock_module.writer_lock(archive):  # B
        monkeypatch.setattr(builtins, "open", real_open)
        assert path.exists()
        with pytest.raises(ArchiveError, match="being written by another gearuq run"), \
                lock_module.writer_lock(archive):  # C
            pass


def test_messages_read_as_sentences_and_suggest_the_right_name(tmp_path, capsys):
    from gearuq.study.errors import StudyError

    text = (ROOT / "studies" / "sobol.toml").read_text()
    with pytest.raises(StudyError) as err:
        parse_study(text.replace("[outputs]", "[output]", 1).replace("distribution", "distrbution", 1))
    msg = str(err.value)
    assert "allowed: did you mean" not in msg and "did you mean 'distribution'?" in msg
    assert "[output]" not in msg.split("see docs/study-file.md")[1], msg  # the hint lists real sections only
    with pytest.raises(StudyError, match="did you mean 'imf1_max'"):
        parse_study(text.replace('"vibration_max"', '"imf_max1"', 1))
    with pytest.raises(SystemExit):
        main(["export", "--help"])
    assert "netcdf: one NAME.nc file" in " ".join(capsys.readouterr().out.split())


def test_show_prints_the_whole_first_error_with_its_control_characters_escaped(tmp_path, capsys):
    path = study(tmp_path, model="fails_with_escapes", outputs='["y"]')
    assert main(["run", str(path), "--out", str(tmp_path / "res"), "--quiet"]) == 3
    capsys.readouterr()
    assert main(["show", str(tmp_path / "res" / "k.zarr")]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\x07" not in out
    assert "RuntimeError: \\x1b[31mred\\x1b[0m and a bell\\x07 from the model (at models.py" in out
    assert "(and 31 more" in out and "not verified" in out


@pytest.mark.parametrize("change, says", [
    (("[model.options]", "[model.options]\nwhen = 1979-05-27"), "[model.options.when] must be a string, number or "
                                                                 "boolean"),
    (('name = "k"', 'name = "k\\n"'), "cannot be used as an archive name"),
    (('entry = "tests.study.models:counting"', 'entry = "tests.study.models:counting\\n"'), "is not an entry point"),
    (('scheduler = "synchronous"', 'scheduler = "tcp://h:1\\n"'), "is not a scheduler"),
    (("[model.options]", "[model.options]\ndeep = " + "[" * 500 + "]" * 500), "nests lists or tables"),
    (("[model.options]", "[model.options]\ndeep = " + "[" * 40 + "]" * 40), "more than 32 levels deep"),
])
def test_values_that_broke_run_are_refused_by_validate(tmp_path, capsys, change, says):
    text = user_study_text(name="k", samples=8) + "[model.options]\n"
    text = text.replace(*change)
    path = tmp_path / "s.toml"
    path.write_text(text)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert says in err and "Traceback" not in err, err


def test_environmental_problems_are_one_line_exit_2(tmp_path, capsys):
    path = study(tmp_path)
    (tmp_path / "afile").write_text("x")
    assert main(["run", str(path), "--out", str(tmp_path / "afile")]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    assert main(["validate", str(fifo)]) == 2  # reading a FIFO would block for ever
    assert "not a regular file" in capsys.readouterr().err


# -- names that cannot collide ---------------------------------------------------------------------------------

@pytest.mark.parametrize("rename, says", [
    (("[inputs.x1]", "[inputs.status]"), "input 'status' has a name the archive uses: a per-sample record"),
    (("[inputs.x1]", "[inputs.design_block]"), "a variable of the archive's design"),
    (("[inputs.x1]", "[inputs.wall_time]"), "a per-sample record"),
    (("[inputs.x1]", "[inputs.Sample]"), "(as 'sample', ignoring case)"),
    (("[inputs.x1]", "[inputs.S1]"), "a variable of the archive's analysis"),
    (("[inputs.x1]", "[inputs.factor]"), "a dimension of the archive's analysis"),
    (('names = ["y", "z"]', 'names = ["y", "status"]'), "output 'status' has a name the archive uses"),
    (('names = ["y", "z"]', 'names = ["y", "x2"]'), "output 'x2' has the name of the input [inputs.x2]"),
    (('names = ["y", "z"]', 'names = ["y", "X2"]'), "(ignoring case)"),
    (("[inputs.x2]", '[inputs.x1b]\ndistribution = "uniform"\nbounds = [0.0, 1.0]\ngroup = "x2"\n[inputs.x2]'),
     "group 'x2' has the name of the input [inputs.x2], which is not in the group"),
    (("[inputs.x2]", '[inputs.x1b]\ndistribution = "uniform"\nbounds = [0.0, 1.0]\ngroup = "y"\n[inputs.x2]'),
     "group 'y' has the name of the output"),
    (("[inputs.x2]", '[inputs.x1b]\ndistribution = "uniform"\nbounds = [0.0, 1.0]\ngroup = "error"\n[inputs.x2]'),
     "group 'error' has a name the archive uses"),
])
def test_reserved_and_colliding_names_are_exit_2_naming_both_uses(tmp_path, capsys, rename, says):
    path = tmp_path / "s.toml"
    path.write_text(user_study_text(name="k", samples=8).replace(*rename))
    assert main(["run", str(path), "--out", str(tmp_path / "res")]) == 2
    assert says in capsys.readouterr().err
    assert not (tmp_path / "res").exists()


def test_every_reserved_name_is_a_name_of_the_layout():
    """The reserved list is the layout's: every variable and dimension a real archive has (but the study's own
    inputs and outputs) is on it."""
    import tempfile

    from gearuq.study.archive import RESERVED

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "k.toml"
        path.write_text(user_study_text(name="k", samples=8, chunk=8))
        archive = execute_study(path, out=Path(tmp) / "res", quiet=True).path
        ds = Archive.open(archive).dataset()
        names = set(ds.variables) | set(ds.sizes)
    own = {"x1", "x2", "y", "z"}
    assert names - own <= set(RESERVED), sorted(names - own - set(RESERVED))


def test_a_group_may_share_its_name_with_one_of_its_own_inputs():
    text = user_study_text(name="k", samples=8).replace("[inputs.x2]", 'group = "x1"\n[inputs.x2]')
    assert parse_study(text).factors == ("x1", "x2")


# -- the fuzz ---------------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def sandbox(tmp_path_factory):
    """Files of every kind the fuzz passes where paths are expected."""
    tmp = tmp_path_factory.mktemp("fuzz")
    good = tmp / "good.toml"
    good.write_text(user_study_text(name="good", samples=4, chunk=8, seed=3, resamples=20))
    (tmp / "bad.toml").write_text("[study]\nname = 3\n")
    (tmp / "binary.toml").write_bytes(b"\xff\xfe\x00garbage")
    (tmp / "folder").mkdir()
    os.mkfifo(tmp / "fifo")
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(tmp / "socket"))
    execute_study(good, out=tmp / "res", quiet=True)
    (tmp / "notarchive.zarr").mkdir()
    yield tmp
    sock.close()


PATHS = ["good.toml", "bad.toml", "binary.toml", "missing.toml", "folder", "fifo", "socket", "res/good.zarr",
         "notarchive.zarr", "res", "res/good.zarr/zarr.json", "/dev/null"]
WORDS = ["run", "validate", "plan", "show", "export", "verify", "report", "schema", "params", "--out", "--scheduler",
         "--workers", "--resume", "--resume-or-start", "--extend", "--force", "--quiet", "--report", "--pilot",
         "--format", "netcdf", "csv", "--markdown", "--outputs", "--help", "--bogus", "-x", "0", "-1", "2", "99999",
         "x", "1.5", "synchronous", "tcp://127.0.0.1:1", "foo", "", "out", "\x00", "é"]


FUZZ_SEEN: dict[str, set[object]] = {"codes": set(), "commands": set()}


@settings(max_examples=3000 if os.environ.get("GEARUQ_FAULTS") == "exhaustive" else 300, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(command=st.sampled_from(WORDS[:9] + [""]),
       argv=st.lists(st.one_of(st.sampled_from(WORDS), st.sampled_from(PATHS), st.text(max_size=6)), max_size=6))
def test_a_fuzz_of_the_command_line_finds_no_traceback_and_no_other_exit_status(sandbox, monkeypatch, capsys, command,
                                                                              argv):
    """Argument lists as people mistype them: a command (or none), then words, flags, values and paths of every
    kind (missing files, folders for files, a FIFO, a socket, binary files, archives and not archives)."""
    monkeypatch.chdir(sandbox)
    monkeypatch.setattr(plan_module, "PILOT_SECONDS", 0.1)
    argv = ([command] if command else []) + argv
    try:
        code = main(argv)
    except SystemExit as exit_:  # argparse: --help (0) and bad arguments (2)
        code = exit_.code if isinstance(exit_.code, int) else 2
    err = capsys.readouterr().err
    assert code in (0, 2, 3, 4), (argv, code, err)
    assert "Traceback" not in err and "internal error" not in err, (argv, err)
    FUZZ_SEEN["codes"].add(code)
    FUZZ_SEEN["commands"].add((argv[0] if argv else "", code))


def test_the_fuzz_reached_every_command_and_both_outcomes():
    """The fuzz above tried every command, and saw both successes and refusals (so it exercised the paths)."""
    if not FUZZ_SEEN["codes"]:
        pytest.skip("run with the fuzz (same module)")
    assert {0, 2} <= FUZZ_SEEN["codes"], FUZZ_SEEN
    assert {c for c, _ in FUZZ_SEEN["commands"]} >= set(WORDS[:9]), FUZZ_SEEN["commands"]


def test_plan_suggests_a_chunk_size_from_its_pilot(write_study):
    """Tasks of about a second from the pilot's cost per sample: a 2 ms model in chunks of 8 (16 ms tasks) is told
    512 (1 s); a microsecond model at 1M evaluations gets 65536, capped to keep 4 chunks per worker on small runs."""
    import re

    from gearuq.study.plan import plan_study, suggested_chunk
    from gearuq.study.schema import load_study

    assert suggested_chunk(2e-3, 1_000_000, 2) == 512
    assert suggested_chunk(1e-6, 1_048_576, 2) == 65536
    assert suggested_chunk(1e-6, 65536, 2) == 8192  # 8 chunks for 2 workers
    assert suggested_chunk(10.0, 1000, 2) == 16  # the smallest
    path = write_study(user_study_text(name="busy", samples=4096, model="busy", chunk=8, scheduler="local"))
    plan = plan_study(load_study(path), pilot=0)
    hint = [w for w in plan.warnings if "chunk_size" in w]
    assert hint and "chunk of 8 samples" in hint[0], plan.warnings
    size = int(re.search(r"chunk_size = (\d+)", hint[0]).group(1))
    assert 0.5 <= size * plan.per_sample_s <= 2.0, (size, plan.per_sample_s)  # a power of two near 1 s
