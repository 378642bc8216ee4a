"""Running studies end to end: archive contents, resume, extend, export, policies, pluggable models, schedulers."""

import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from numpy.testing import assert_allclose

from gearuq.cli import main
from gearuq.study.archive import Archive
from gearuq.study.run import execute_study, run_study
from gearuq.study.schema import load_study
from gearuq.study.status import Status

from .. import _faults, _timing
from .conftest import user_study_text

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}

def user_study(write_study, name="u", **kw):
    return write_study(user_study_text(name=name, **kw), f"{name}.toml")


def test_run_writes_a_labelled_self_describing_archive(small_sobol, tmp_path, capsys):
    path = small_sobol()
    assert main(["run", str(path), "--out", str(tmp_path / "res")]) == 0
    shown = capsys.readouterr().out
    assert "ranking by total index ST" in shown and "roughness" in shown
    ds = xr.open_zarr(tmp_path / "res" / "small.zarr", consolidated=False)
    assert ds.sizes["sample"] == 8 * (3 + 2)  # N (G + 2) without second order
    for name in ("D", "G", "torque", "meshing_count", "vibration_max", "wear_depth_max", "tvms_mean"):
        assert ds[name].attrs["units"] and ds[name].attrs["long_name"], name
    assert ds["vibration_max"].attrs["units"] == "m" and ds["tvms_mean"].attrs["units"] == "N/m"
    assert np.all(ds["status"].values == Status.OK)
    assert ds["status"].attrs["flag_meanings"] == "pending ok failed invalid"
    assert np.all(ds["wall_time"].values > 0) and all(w for w in ds["worker"].values)
    for key in ("study_toml", "study_sha256", "seed", "design_seed", "bootstrap_seed", "preset", "model_parameters",
                "versions", "platform", "created", "finished"):
        assert key in ds.attrs, key
    assert ds.attrs["study_toml"] == path.read_text() and ds.attrs["study_sha256"] == load_study(path).sha256
    assert ds.attrs["model_parameters"]["contact_loss"] is True and "numpy" in ds.attrs["versions"]
    assert ds.attrs["runs"][-1]["workers"] == 1  # synchronous: one process
    for name in ("S1", "ST", "S1_conf", "ST_conf", "rank_probability"):
        assert ds[name].dims == ("output", "factor")
    assert list(ds["factor"].values) == ["roughness", "load", "wear"]
    assert_allclose(ds["rank_probability"].sum("factor"), 1.0)


def test_existing_archive_is_never_overwritten_without_force(small_sobol, tmp_path, capsys):
    path = small_sobol()
    out = str(tmp_path / "res")
    assert main(["run", str(path), "--out", out, "--quiet"]) == 0
    before = (tmp_path / "res" / "small.zarr" / "zarr.json").read_bytes()
    assert main(["run", str(path), "--out", out, "--quiet"]) == 2
    assert "already exists; use --resume" in capsys.readouterr().err
    assert (tmp_path / "res" / "small.zarr" / "zarr.json").read_bytes() == before
    assert main(["run", str(path), "--out", out, "--quiet", "--force"]) == 0


def test_resume_refuses_a_changed_study(small_sobol, tmp_path, capsys):
    path = small_sobol()
    out = str(tmp_path / "res")
    assert main(["run", str(path), "--out", out, "--quiet"]) == 0
    path.write_text(path.read_text().replace("seed = 7", "seed = 8"))
    assert main(["run", str(path), "--out", out, "--quiet", "--resume"]) == 2
    assert "content differs" in capsys.readouterr().err


def test_interrupted_run_resumes_to_the_same_archive_without_reevaluating(write_study, tmp_path):
    path = user_study(write_study, samples=16, chunk=8)  # 64 samples, 8 chunks
    calls = tmp_path / "calls.txt"
    env = {**ENV, "GEARUQ_FAULT": "after_chunk:3", "GEARUQ_TEST_CALLS": str(calls),
           "GEARUQ_FAULT_MARK": str(tmp_path / "fired")}
    out = tmp_path / "res"
    r = subprocess.run(_faults.command("run", str(path), "--out", str(out), "--quiet"), env=env,
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == -9 and (tmp_path / "fired").read_text() == "after_chunk:3 between chunks\n"
    status = Archive.open(out / "u.zarr").read("status")
    assert (status == Status.OK).sum() == 24
    first = calls.read_text().split()
    env.pop("GEARUQ_FAULT")
    r = subprocess.run(_faults.command("run", str(path), "--out", str(out), "--quiet", "--resume"),
                       env=env, capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    second = calls.read_text().split()[len(first):]
    assert len(first) == 24 and len(second) == 40  # no sample written before the kill ran again
    fresh = run_study(path, out=tmp_path / "fresh", quiet=True)
    resumed = xr.open_zarr(out / "u.zarr", consolidated=False)
    for name in ("x1", "x2", "y", "z", "status", "S1", "ST"):
        xr.testing.assert_identical(resumed[name].load(), fresh[name].load())


def test_extend_doubles_n_and_reuses_every_sample(write_study, tmp_path, monkeypatch):
    calls = tmp_path / "calls.txt"
    monkeypatch.setenv("GEARUQ_TEST_CALLS", str(calls))
    path = user_study(write_study, samples=8, chunk=16)
    execute_study(path, out=tmp_path / "res", quiet=True)
    n_first = len(calls.read_text().split())
    summary = execute_study(path, out=tmp_path / "res", quiet=True, extend=True)
    assert summary.evaluated == 32 and len(calls.read_text().split()) == n_first + 32
    grown = xr.open_zarr(tmp_path / "res" / "u.zarr", consolidated=False)
    assert grown.sizes["sample"] == 64 and grown.attrs["samples"] == 16
    fresh_path = user_study(write_study, name="u16", samples=16, chunk=16)
    fresh = run_study(fresh_path, out=tmp_path / "fresh", quiet=True)
    for name in ("x1", "x2", "y", "z", "status", "ST"):
        assert np.array_equal(grown[name].values, fresh[name].values), name
    assert "extended: 32 -> 64 samples" in "\n".join(__import__("gearuq.study.show", fromlist=["x"]).summary_lines(
        tmp_path / "res" / "u.zarr"))


def test_failures_are_recorded_and_the_policy_applied(write_study, tmp_path, capsys):
    path = user_study(write_study, samples=32, model="flaky", outputs='["y"]', chunk=16)
    assert main(["run", str(path), "--out", str(tmp_path / "res"), "--quiet"]) == 3
    ds = xr.open_zarr(tmp_path / "res" / "u.zarr", consolidated=False)
    status, x1 = ds["status"].values, ds["x1"].values
    assert np.all(status[x1 > 0.9] == Status.FAILED) and np.all(status[x1 < 0.05] == Status.FAILED)
    assert np.all(status[(x1 >= 0.05) & (x1 <= 0.9)] == Status.OK)
    assert "x1 above 0.9 breaks this model" in ds["error"].values[np.argmax(x1)]
    assert any("non-finite output 'y'" in e for e in ds["error"].values)
    assert "dropped" in ds.attrs["analysis_notes"] and np.all(np.isfinite(ds["ST"].values))
    refuse = user_study(write_study, name="r", samples=32, model="flaky", outputs='["y"]', chunk=16,
                        analysis='on_failure = "refuse"')
    assert main(["run", str(refuse), "--out", str(tmp_path / "res"), "--quiet"]) == 3
    r = xr.open_zarr(tmp_path / "res" / "r.zarr", consolidated=False)
    assert "ST" not in r and "analysis refused" in r.attrs["analysis_notes"]


def test_invalid_samples_with_the_linear_mesh(small_sobol, tmp_path):
    path = small_sobol(samples=4)
    path.write_text(path.read_text().replace("contact_loss = true", "contact_loss = false"))
    summary = execute_study(path, out=tmp_path / "res", quiet=True)
    ds = xr.open_zarr(summary.path, consolidated=False)
    invalid = ds["status"].values == Status.INVALID
    assert invalid.any() and summary.exit_status == 3
    assert all("mesh in tension" in e for e in ds["error"].values[invalid])
    assert np.all(np.isfinite(ds["vibration_max"].values[invalid]))  # outputs kept, status says why


def test_export_netcdf_and_csv(small_sobol, tmp_path):
    path = small_sobol(samples=4)
    summary = execute_study(path, out=tmp_path / "res", quiet=True)
    assert main(["export", str(summary.path), "--format", "netcdf", "--out", str(tmp_path / "x")]) == 0
    nc = xr.open_dataset(tmp_path / "x" / "small.nc", engine="scipy")
    assert_allclose(nc["vibration_max"].values, xr.open_zarr(summary.path, consolidated=False)["vibration_max"].values)
    assert main(["export", str(summary.path), "--format", "csv", "--out", str(tmp_path / "x")]) == 0
    text = (tmp_path / "x" / "small_samples.csv").read_text().splitlines()
    assert text[0].startswith("sample,") and "vibration_max" in text[0] and len(text) == 1 + 4 * 5
    assert "ST" in (tmp_path / "x" / "small_indices.csv").read_text().splitlines()[0]


def test_validate_and_show_commands(capsys, tmp_path):
    assert main(["validate", str(ROOT / "studies" / "sobol.toml")]) == 0
    out = capsys.readouterr().out  # the main job: N = 1024 first order, then rounds up to N = 2048
    assert "5120 evaluations; then rounds" in out and "up to 10240 evaluations" in out and "Table 2 roughness" in out
    bad = tmp_path / "bad.toml"
    bad.write_text("[study]\nname = 'x'\n")
    assert main(["validate", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "[study.design] missing" in err and "Traceback" not in err


def test_ishigami_through_the_entry_point_recovers_the_analytic_indices(write_study, tmp_path):
    text = ('[study]\nname = "ishigami"\ndesign = "sobol"\nsamples = 2048\nseed = 1\n'
            '[model]\nentry = "tests.study.models:ishigami"\n[model.options]\na = 7.0\nb = 0.1\n'
            + "".join(f'[inputs.x{i}]\ndistribution = "uniform"\nbounds = [-3.141592653589793, 3.141592653589793]\n'
                      for i in (1, 2, 3))
            + '[outputs]\nnames = ["y"]\n[execution]\nscheduler = "synchronous"\nchunk_size = 4096\n')
    ds = run_study(write_study(text), out=tmp_path / "res", quiet=True)
    assert_allclose(ds["S1"].sel(output="y").values, [0.3139, 0.4424, 0.0], atol=0.05)
    assert_allclose(ds["ST"].sel(output="y").values, [0.5576, 0.4424, 0.2437], atol=0.05)


def _closed_form_wear_indices():
    """Sobol' indices of the wear depth from the closed-form scaling of Eqs 4-6: h ~ N R_rms(D, G)^1.589 T^2.719
    (k_w ~ F^1.219 R_rms^1.589, sliding ~ a_H ~ F^1/2; a product of independent groups), by Monte Carlo."""
    from scipy import stats

    from gearuq.physics.surface import wm_rms_closed_form

    rng = np.random.default_rng(0)
    n = 200_000
    D = rng.uniform(1.4, 1.6, n)
    G = np.exp(rng.uniform(np.log(3e-12), np.log(1.1e-11), n))
    T = stats.truncnorm.rvs(-3.0, 3.0, loc=50, scale=5, size=n, random_state=1)
    N = rng.uniform(0.5e8, 1.5e8, n)
    f = {"roughness": wm_rms_closed_form(D, G) ** 1.589, "load": T ** (1.219 + 1.0 + 0.5), "wear": N}
    E = {k: v.mean() for k, v in f.items()}
    M = {k: (v**2).mean() for k, v in f.items()}
    V = np.prod(list(M.values())) - np.prod([e**2 for e in E.values()])
    return {k: (M[k] - E[k] ** 2) * np.prod([M[j] for j in f if j != k]) / V for k in f}


@pytest.mark.slow
def test_reduced_main_study_is_consistent(small_sobol, tmp_path):
    path = small_sobol(name="reduced", samples=128, second="true", chunk=256,
                       outputs='["vibration_max", "vibration_rms", "imf1_max", "wear_depth_max", "tvms_mean"]')
    ds = run_study(path, out=tmp_path / "res", quiet=True)
    for out in ds["output"].values:
        s1 = ds["S1"].sel(output=out)
        half = float(np.sqrt((ds["S1_conf"].sel(output=out) ** 2).sum()))
        assert float(s1.sum()) <= 1.0 + half, out
    st = ds["ST"].sel(output="wear_depth_max")
    analytic = _closed_form_wear_indices()
    assert list(ds["factor"].values[np.argsort(-st.values)]) == sorted(analytic, key=analytic.get, reverse=True)
    for f, value in analytic.items():
        lo, hi = float(ds["ST_low"].sel(output="wear_depth_max", factor=f)), float(
            ds["ST_high"].sel(output="wear_depth_max", factor=f))
        assert lo - 0.02 <= value <= hi + 0.02, (f, lo, value, hi)


@pytest.mark.slow
def test_one_and_two_local_workers_give_the_same_numbers(small_sobol, tmp_path):
    path = small_sobol(samples=8, chunk=8)
    one = run_study(path, out=tmp_path / "a", scheduler="local", workers=1, quiet=True)
    two = run_study(path, out=tmp_path / "b", scheduler="local", workers=2, quiet=True)
    sync = run_study(path, out=tmp_path / "c", scheduler="synchronous", quiet=True)
    for name in ("vibration_max", "wear_depth_max", "tvms_mean", "status", "ST", "S1"):
        assert np.array_equal(one[name].values, two[name].values, equal_nan=True), name
        assert np.array_equal(one[name].values, sync[name].values, equal_nan=True), name
    assert len(set(two["worker"].values)) == 2


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_existing_dask_cluster_gives_the_local_results(small_sobol, tmp_path):
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    procs = [subprocess.Popen(dask + ["--host", "127.0.0.1", "--port", str(port), "--no-dashboard"], env=ENV,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address,
                                           "--nthreads", "1", "--no-dashboard"], env=ENV, cwd=ROOT,
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from dask.distributed import Client

        with Client(address, timeout=f"{_timing.bound(20):.0f}s") as c:  # the scheduler may still be starting
            c.wait_for_workers(2, timeout=_timing.bound(40))
        path = small_sobol(samples=8, chunk=8)
        remote = run_study(path, out=tmp_path / "remote", scheduler=address, quiet=True)
        local = run_study(path, out=tmp_path / "local", scheduler="synchronous", quiet=True)
        for name in ("vibration_max", "wear_depth_max", "status", "ST"):
            assert np.array_equal(remote[name].values, local[name].values, equal_nan=True), name
        assert len(set(remote["worker"].values)) == 2
    finally:
        for p in procs[::-1]:
            p.terminate()
        for p in procs:
            p.wait(timeout=_timing.bound(15))


def test_a_second_writer_is_refused_while_a_run_holds_the_archive(write_study, tmp_path, capsys):
    import fcntl

    path = user_study(write_study, samples=4)
    out = tmp_path / "res"
    out.mkdir()
    with open(out / "u.zarr.lock", "w") as held:  # as a running `gearuq run` holds it
        fcntl.flock(held, fcntl.LOCK_EX)
        held.write("pid 1 on elsewhere\n")
        held.flush()
        assert main(["run", str(path), "--out", str(out), "--quiet"]) == 2
        assert "is being written by another gearuq run" in capsys.readouterr().err
        assert not (out / "u.zarr").exists()
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0  # released: the next run goes ahead


def test_extend_respects_max_evaluations(write_study, tmp_path, capsys):
    path = write_study(user_study_text(samples=8).replace("chunk_size = 8", "chunk_size = 8\nmax_evaluations = 40"),
                       "u.toml")
    assert main(["run", str(path), "--out", str(tmp_path / "res"), "--quiet"]) == 0
    assert main(["run", str(path), "--out", str(tmp_path / "res"), "--quiet", "--extend"]) == 2
    assert "needs 64 evaluations, more than [execution] max_evaluations = 40" in capsys.readouterr().err


def test_an_interrupted_run_is_recorded_and_resumable(write_study, tmp_path):
    path = user_study(write_study, samples=8, model="interrupted_on_second_call", outputs='["y"]', chunk=8)
    with pytest.raises(KeyboardInterrupt):
        execute_study(path, out=tmp_path / "res", quiet=True)
    ds = xr.open_zarr(tmp_path / "res" / "u.zarr", consolidated=False)
    assert ds.attrs["runs"][-1]["interrupted"] is True and ds.attrs["runs"][-1]["evaluated"] == 8
    assert (ds["status"].values == Status.OK).sum() == 8
    summary = execute_study(path, out=tmp_path / "res", quiet=True, resume=True)  # the third call works
    assert summary.counts["ok"] == 32 and summary.evaluated == 24


@pytest.mark.parametrize("design, samples, expect", [
    ("morris", 8, ["Morris screening", "mu*", "sigma"]),
    ("lhs", 32, ["mean", "quantiles", "Spearman rank correlation"]),
    ("mc", 32, ["std", "quantiles 0.05:", "Spearman rank correlation"]),
])
def test_show_summarises_each_design(write_study, tmp_path, capsys, design, samples, expect):
    path = user_study(write_study, name=f"s_{design}", design=design, samples=samples, outputs='["y"]', chunk=16)
    assert main(["run", str(path), "--out", str(tmp_path / "res"), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["show", str(tmp_path / "res" / f"s_{design}.zarr")]) == 0
    out = capsys.readouterr().out
    for text in expect:
        assert text in out, (design, text, out)


def test_show_prints_a_grid_as_a_table_and_run_report_writes_the_page(write_study, tmp_path, capsys):
    path = write_study('[study]\nname = "g"\ndesign = "grid"\n[model]\nentry = "tests.study.models:counting"\n'
                       '[inputs.x1]\nvalues = [0.1, 0.2]\n[inputs.x2]\nvalues = [1.0, 2.0, 3.0]\n'
                       '[outputs]\nnames = ["y", "z"]\n[execution]\nscheduler = "synchronous"\n', "g.toml")
    assert main(["run", str(path), "--out", str(tmp_path / "res"), "--report"]) == 0
    out = capsys.readouterr().out
    lines = [ln.split() for ln in out.splitlines() if ln.strip().startswith(("0.1", "0.2"))]
    assert len(lines) == 6 and lines[-1][:4] == ["0.2", "3", "3.4", "0.6"] and lines[-1][-1] == "ok"
    assert (tmp_path / "res" / "report" / "g" / "index.html").is_file()


def test_groups_list_their_members_when_a_constant_input_comes_first(write_study, tmp_path, capsys):
    # the groups attribute covers the varying inputs only: pairing it with every input listed the wrong members
    text = user_study_text(name="cg", samples=8, outputs='["y"]').replace(
        "[inputs.x1]", '[inputs.x0]\ndistribution = "constant"\nvalue = 0.5\n[inputs.x1]\ngroup = "first"', 1)
    text = text.replace('[inputs.x2]\n', '[inputs.x2]\ngroup = "second"\n', 1)
    path = write_study(text, "cg.toml")
    assert main(["run", str(path), "--out", str(tmp_path / "res"), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["show", str(tmp_path / "res" / "cg.zarr")]) == 0
    assert "groups: first = x1; second = x2" in capsys.readouterr().out
    from gearuq.study.factors import factor_inputs

    ds = xr.open_zarr(tmp_path / "res" / "cg.zarr", consolidated=False)
    assert factor_inputs(ds) == {"first": ["x1"], "second": ["x2"]}
    assert ds.attrs["groups"] == {"first": ["x1"], "second": ["x2"]}  # stored once, as the mapping
    from gearuq.study.report import make_report

    page = make_report(tmp_path / "res" / "cg.zarr", tmp_path / "report", quiet=True).read_text()
    assert "<th>groups</th><td>first = x1; second = x2</td>" in page
    assert "<td>first</td><td>x1</td>" in page and "<td>second</td><td>x2</td>" in page  # the ranking's inputs


def _cluster_processes():
    """Worker processes of a LocalCluster started by this process (multiprocessing's spawn_main children)."""
    import psutil

    out = []
    for p in psutil.Process().children(recursive=True):
        try:
            if "spawn_main" in " ".join(p.cmdline()):
                out.append(p)
        except psutil.Error:
            pass
    return out


def test_convergence_rounds_share_one_local_cluster(write_study, tmp_path):
    """Three rounds (N = 16, 32, 64) on a local cluster: one cluster started for the whole run (its two worker
    processes evaluate every round), none left once the run ends."""
    path = user_study(write_study, samples=16, scheduler="local", chunk=8, outputs='["y"]',
                      analysis="target_halfwidth = 0.0001\nmax_evaluations = 256\nsecond_opinion = \"none\"")
    ds = run_study(path, out=tmp_path / "res", quiet=True)
    rounds = ds.attrs["convergence_rounds"]
    assert [r["samples"] for r in rounds] == [16, 32, 64]
    record = ds.attrs["runs"][-1]
    assert record["cluster_starts"] == 1 and record["timing"]["cluster_start"] > 0
    first = set(ds["worker"].values[:64])  # the first round's samples
    last = set(ds["worker"].values[128:])  # the last round's
    assert len(first | last) == 2 and first == last, (first, last)
    assert not _cluster_processes()


def test_a_run_cut_off_between_rounds_closes_its_cluster(write_study, tmp_path, monkeypatch):
    """Ctrl-C in the analysis of the first round, and an error there: the session's cluster is closed either way."""
    import gearuq.study.run as run_module

    path = user_study(write_study, samples=16, scheduler="local", chunk=8, outputs='["y"]',
                      analysis="target_halfwidth = 0.0001\nmax_evaluations = 256\nsecond_opinion = \"none\"")
    for exc, out in ((KeyboardInterrupt, "a"), (RuntimeError, "b")):
        seen = []

        def cut(*args, exc=exc, seen=seen, **kwargs):
            seen.append(len(_cluster_processes()))
            raise exc("cut off")

        monkeypatch.setattr(run_module, "analyse_archive", cut)
        with pytest.raises(exc):
            execute_study(path, out=tmp_path / out, quiet=True)
        assert seen == [2], seen  # the cluster was up while the round's analysis ran
        assert not _cluster_processes()


COLD_RUN = """
import json
import numpy as np
from gearuq.physics.params import preset
from gearuq.study.models import GearChainModel
from gearuq.study.schedulers import Session, Task

def compiled():
    from gearuq.physics._dynamics_kernel import simulate_kernel
    from gearuq.physics._stiffness_kernel import solve_rough_kernel
    from gearuq.physics.vmd import _numba_kernel
    counts = []
    for kernel in (simulate_kernel, solve_rough_kernel, _numba_kernel()):
        counts += [sum(kernel.stats.cache_hits.values()), sum(kernel.stats.cache_misses.values())]
    return counts

model = GearChainModel(preset("paper", contact_loss=True), ("vibration_max", "imf1_max"))
ahead = len(model.compile_commands())
with Session("local", 2) as session:
    results = list(session.run(model, [Task(0, np.arange(2), {"torque": np.array([45.0, 55.0])})]))
    workers = session._client.run(compiled)
print(json.dumps({"ahead": ahead, "workers": list(workers.values()), "status": [int(s) for _, r in results
                                                                               for s in r.status]}))
"""


@pytest.mark.slow
def test_a_cold_run_compiles_the_kernel_once_ahead_and_every_worker_loads_it(tmp_path):
    """An empty numba cache: the run compiles the dynamics kernel, and the contact solve with VMD, in two processes
    of their own side by side while its cluster starts, and both workers load them from the cache (a hit, no
    compile); the next run finds them cached and starts none."""
    import json

    env = dict(ENV, NUMBA_CACHE_DIR=str(tmp_path / "numba"))

    def cold_run() -> dict:
        r = subprocess.run([sys.executable, "-c", COLD_RUN], env=env, cwd=ROOT, capture_output=True, text=True,
                           timeout=_timing.bound(400))
        assert r.returncode == 0, r.stderr[-3000:]
        return json.loads(r.stdout.strip().splitlines()[-1])

    first = cold_run()
    assert first["ahead"] == 2 and first["status"] == [Status.OK, Status.OK]
    assert len(first["workers"]) == 2
    for counts in first["workers"]:  # hits and misses of the dynamics kernel, the contact solve's and VMD's
        assert counts == [1, 0, 1, 0, 1, 0], first  # loaded from the cache the compiling processes filled
    second = cold_run()
    assert second["ahead"] == 0 and all(w == [1, 0, 1, 0, 1, 0] for w in second["workers"]), second
