"""docs/tutorial.md runs as a new user would run it: every shell and Python block, verbatim and in order, in a
clean copy of the repository; then its results are checked."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from . import _timing
from .test_docs import code_blocks, read

ROOT = Path(__file__).resolve().parents[1]
INSTALL_MARK = "# (installs: skipped by the docs test)"


def _repository_files() -> list[str]:
    """The files of a clean checkout: tracked ones, plus new ones not yet committed (and not ignored)."""
    try:
        out = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                             capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [f for f in out.decode().split("\0") if f and (ROOT / f).is_file()]


def _run_block(language: str, body: str, cwd: Path, env: dict[str, str], timeout: float) -> str:
    """Run one block in its own process group (its background processes die with it); return its output."""
    args = ["bash", "-e", "-c", body] if language == "bash" else [sys.executable, "-c", body]
    proc = subprocess.Popen(args, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    try:
        output, _ = proc.communicate(timeout=timeout)
        status: int | str = proc.returncode
    except subprocess.TimeoutExpired:
        status = f"timed out after {timeout:.0f} s"
        output = ""
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # whatever the block left running (e.g. after a failure)
        except (ProcessLookupError, PermissionError):
            pass
    if status != 0:
        if not output:
            output, _ = proc.communicate()
        tail = "\n".join(output.splitlines()[-40:])
        pytest.fail(f"tutorial {language} block failed ({status}):\n{body}\n--- output ---\n{tail}")
    return output


@pytest.mark.slow
def test_tutorial_runs_verbatim_in_a_clean_copy(tmp_path):
    import xarray as xr

    copy = tmp_path / "clone"
    for name in _repository_files():
        target = copy / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, target)
    assert not (copy / "results").exists()
    # An optimisation only: numba's cache of the compiled kernels (ignored by git). Numba checks each entry
    # against its source file's time stamp and size, which copy2 keeps, and recompiles a stale one.
    for cached in ROOT.glob("gearuq/**/__pycache__/*.nb[ic]"):
        target = copy / cached.relative_to(ROOT)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(cached, target)
    # `python` is this interpreter (gearuq installed), and every process, Dask workers included, imports the
    # copy's gearuq, as it would the gearuq installed from a fresh clone
    env = {k: v for k, v in os.environ.items() if not k.startswith("GEARUQ_")}
    env["PATH"] = os.path.dirname(sys.executable) + os.pathsep + env.get("PATH", "")
    env["PYTHONPATH"] = str(copy)

    blocks = code_blocks(read("tutorial.md"), "bash", "python")
    assert any(INSTALL_MARK in body for _, body in blocks), "the install block must carry the skip mark"
    outputs = []
    for language, body in blocks:
        if INSTALL_MARK in body:
            continue
        outputs.append((body, _run_block(language, body, copy, env, timeout=_timing.bound(200))))

    def output_of(command: str) -> str:
        found = [out for body, out in outputs if command in body]
        assert found, f"no tutorial block runs {command!r}"
        return "\n".join(found)

    def archive(path: str):
        return xr.open_zarr(copy / path, consolidated=False)

    # the main job, its rounds (N = 1024, then 2048: the budget) and its ranking
    main_job = archive("results/sobol.zarr")
    assert main_job.sizes["sample"] == 10240 and np.all(main_job["status"].values == 1)
    assert [r["samples"] for r in main_job.attrs["convergence_rounds"]] == [1024, 2048]
    assert main_job.attrs["convergence_stop"]["reason"] in ("evaluations", "time")
    assert "ranking by total index ST" in output_of("python -m gearuq run studies/sobol.toml")
    assert "groups: roughness = Ra, D, G; load = torque; wear = meshing_count" in output_of("gearuq show results/sobol")
    assert "stopped at N = 2048" in output_of("gearuq show results/sobol")
    # the report
    assert (copy / "results" / "report" / "sobol" / "index.html").is_file()
    # the changed distribution, and the refused one
    uniform = archive("results/my_uniform.zarr")
    assert uniform["torque"].attrs["distribution"] == "uniform(bounds=[40, 60])"
    assert float(uniform["torque"].min()) >= 40.0 and float(uniform["torque"].max()) <= 60.0
    refused = output_of("validate broken.toml")
    assert "[inputs.torque]" in refused and "exit status 2" in refused
    # the existing cluster: same numbers as the local run (the N = 64 design is the start of the extended one)
    cluster = archive("results/cluster/my_study.zarr")
    assert np.all(cluster["status"].values == 1)
    assert cluster.attrs["runs"][-1]["scheduler"].startswith("tcp://127.0.0.1:")
    assert (copy / "scheduler.log").is_file() and (copy / "worker-1.log").is_file()
    local = archive("results/my_study.zarr")
    n = cluster.sizes["sample"]
    for name in ("vibration_max", "wear_depth_max", "tvms_mean"):
        assert np.array_equal(cluster[name].values, local[name].values[:n]), name
    # the interrupted run, resumed
    resumed = archive("results/my_long.zarr")
    assert resumed.sizes["sample"] == 640 and np.all(resumed["status"].values == 1)
    assert any("--resume" in r["command"] for r in resumed.attrs["runs"])
    # the extension
    assert local.attrs["samples"] == 128 and local.sizes["sample"] == 640 and np.all(local["status"].values == 1)
    assert [e["to"] for e in local.attrs["extensions"]] == [640]
    assert "extended: 320 -> 640 samples" in output_of("--extend")
    # the re-analysis: stored with its settings, nothing evaluated
    reanalysed = output_of("gearuq analyse results/my_study.zarr")
    assert "90 % bootstrap percentile intervals" in reanalysed and "Sobol' indices of log(imf1_max)" in reanalysed
    assert local["ST"].attrs["confidence_level"] == 0.9 and local.attrs["runs"][-1]["evaluated"] == 320
    # verify, plan, export, the notebook
    assert "results/my_study.zarr: ok;" in output_of("gearuq verify")
    assert "evaluations      5120" in output_of("gearuq plan")
    for name in ("my_study_samples.csv", "my_study_indices.csv", "my_study.nc"):
        assert (copy / "exported" / name).is_file(), name
    assert "mean vibration_max of the ok samples" in output_of("xr.open_zarr")
    assert "ST_verdict" in output_of("gearuq.analyse(ds")
