"""Convergence rounds on analytic cases: Ishigami and Sobol's G-function reach their target, their converged indices
hold the analytic values within their intervals, every round reuses every earlier sample (model calls counted), a
run killed mid-round resumes to the archive an uninterrupted run writes, and the stopping rules."""

import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from gearuq.study.archive import Archive
from gearuq.study.convergence import Round, decide
from gearuq.study.run import run_study
from gearuq.study.sampling import build_design
from gearuq.study.schema import load_study, parse_study
from gearuq.study.status import Status

from .. import _faults
from .conftest import user_study_text
from .models import G_A

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
PI = math.pi


def ishigami_indices(a=7.0, b=0.1):
    """Closed-form S1 and ST of the Ishigami function over U(-pi, pi)^3 (Ishigami & Homma 1990)."""
    v1 = 0.5 * (1 + b * PI**4 / 5) ** 2
    v2 = a**2 / 8
    v13 = 8 * b**2 * PI**8 / 225
    v = v1 + v2 + v13
    return np.array([v1, v2, 0.0]) / v, np.array([v1 + v13, v2, v13]) / v


def g_indices(a=G_A):
    """Closed-form S1 and ST of Sobol's G-function over U(0, 1)^d (Saltelli et al. 2010)."""
    vi = 1.0 / (3.0 * (1.0 + np.asarray(a)) ** 2)
    v = np.prod(1 + vi) - 1
    return vi / v, np.array([vi[i] * np.prod(np.delete(1 + vi, i)) for i in range(vi.size)]) / v


def _study(name, model, dims, low, high, samples, target, budget, resamples=500):
    inputs = "".join(f'[inputs.x{i}]\ndistribution = "uniform"\nbounds = [{low}, {high}]\n' for i in range(1, dims + 1))
    return (f'[study]\nname = "{name}"\ndesign = "sobol"\nsamples = {samples}\nseed = 20231105\n'
            f'[model]\nentry = "tests.study.models:{model}"\n{inputs}[outputs]\nnames = ["y"]\n'
            f'[execution]\nscheduler = "synchronous"\nchunk_size = 4096\n'
            f'[analysis]\nresamples = {resamples}\ntarget_halfwidth = {target}\nmax_evaluations = {budget}\n'
            f'second_opinion = "none"\n')


@pytest.mark.parametrize("case", ["ishigami", "gfunction"])
def test_analytic_cases_reach_the_target_in_rounds_that_reuse_every_sample(case, write_study, tmp_path,
                                                                           monkeypatch):
    calls = tmp_path / "calls.txt"
    monkeypatch.setenv("GEARUQ_TEST_CALLS", str(calls))
    if case == "ishigami":
        text, (s1, st), dims = _study("ishigami", "counted_ishigami", 3, -PI, PI, 256, 0.05, 200_000), \
            ishigami_indices(), 3
    else:
        text, (s1, st), dims = _study("gfunction", "gfunction", 5, 0.0, 1.0, 256, 0.05, 200_000), g_indices(), 5
    ds = run_study(write_study(text, f"{case}.toml"), out=tmp_path / "res", quiet=True)
    stop, rounds = ds.attrs["convergence_stop"], ds.attrs["convergence_rounds"]
    assert stop["reason"] == "target", stop
    n_final = ds.attrs["samples"]
    assert [r["samples"] for r in rounds] == [256 * 2**k for k in range(len(rounds))] and rounds[-1]["samples"] == \
        n_final and len(rounds) >= 3
    assert all(r["max_halfwidth"] > 0.05 for r in rounds[:-1]) and rounds[-1]["max_halfwidth"] <= 0.05
    # every round evaluates only the samples the doubled design adds: the model saw each sample exactly once
    per_base = dims + 2
    assert [r["evaluations"] for r in rounds] == [per_base * r["samples"] for r in rounds]
    assert sum(int(n) for n in calls.read_text().split()) == ds.sizes["sample"] == per_base * n_final
    # ... and the archive is the nested design of the final N (its first rows are the first round's design)
    fresh = build_design(parse_study(text).with_samples(n_final))
    np.testing.assert_array_equal(ds["x1"].values, fresh.values["x1"])
    np.testing.assert_array_equal(ds["x1"].values[:per_base * 256], build_design(parse_study(text)).values["x1"])
    # the converged indices hold the analytic values within their intervals (1e-3 absolute floor for G's a = 99,
    # whose index is 1e-4 with an interval of about zero width)
    for name, exact in (("S1", s1), ("ST", st)):
        low, high = ds[f"{name}_low"].sel(output="y").values, ds[f"{name}_high"].sel(output="y").values
        assert np.all(low - 1e-3 <= exact) and np.all(exact <= high + 1e-3), (name, low, exact, high)
        assert np.all(ds[f"{name}_verdict"].sel(output="y").values == 0)  # converged


def test_a_run_killed_mid_round_resumes_to_the_uninterrupted_archive(write_study, tmp_path):
    # 32 base samples of 2 inputs: 128 samples in 4 chunks of 32; the second round adds 4 more chunks
    text = user_study_text(name="mid", samples=32, chunk=32, resamples=100,
                           analysis="target_halfwidth = 0.02\nmax_evaluations = 2048\nsecond_opinion = \"none\"")
    path = write_study(text, "mid.toml")
    calls = tmp_path / "calls.txt"
    env = {**ENV, "GEARUQ_FAULT": "after_chunk:6", "GEARUQ_TEST_CALLS": str(calls),
           "GEARUQ_FAULT_MARK": str(tmp_path / "fired")}
    out = tmp_path / "res"
    r = subprocess.run(_faults.command("run", str(path), "--out", str(out), "--quiet"), env=env, capture_output=True,
                       text=True, cwd=ROOT)
    assert r.returncode == -9 and (tmp_path / "fired").read_text() == "after_chunk:6 between chunks\n", r.stderr
    arch = Archive.open(out / "mid.zarr")
    assert arch.attrs["samples"] == 64 and arch.n_samples == 256  # killed in the second round
    assert (arch.read("status") == Status.OK).sum() == 6 * 32
    assert [x["samples"] for x in arch.attrs["convergence_rounds"]] == [32]
    env.pop("GEARUQ_FAULT")
    r = subprocess.run(_faults.command("run", str(path), "--out", str(out), "--quiet", "--resume"), env=env,
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    resumed = xr.open_zarr(out / "mid.zarr", consolidated=False)
    lines = calls.read_text().split("\n")
    evaluated = sum(len(line.split()) for line in lines if line)
    assert evaluated == resumed.sizes["sample"]  # no sample evaluated twice, none lost
    fresh = run_study(path, out=tmp_path / "fresh", quiet=True)
    assert resumed.attrs["convergence_stop"]["reason"] == fresh.attrs["convergence_stop"]["reason"] == "evaluations"
    assert [x["samples"] for x in resumed.attrs["convergence_rounds"]] == \
        [x["samples"] for x in fresh.attrs["convergence_rounds"]]
    for name in ("x1", "x2", "y", "z", "status", "S1", "ST", "ST_low", "ST_verdict"):
        xr.testing.assert_identical(resumed[name].load(), fresh[name].load())


def _round(samples, hw, open_indices=1):
    return Round(samples, 4 * samples, hw, "ST of x1 for y", (), open_indices, 0)


def test_the_rounds_stop_at_the_target_or_the_budget_and_say_which(write_study):
    text = user_study_text(samples=64, analysis="max_evaluations = 1024\nmax_wall_time = 60")
    study = parse_study(text)
    assert decide(study, _round(64, 0.04, 0), elapsed=1, rate=1000, analysis_seconds=0.1).reason == "target"
    go = decide(study, _round(64, 0.2), elapsed=1, rate=1000, analysis_seconds=0.1)
    assert not go.stop and go.next_samples == 128
    assert decide(study.with_samples(256), _round(256, 0.2), elapsed=1, rate=1000,
                  analysis_seconds=0.1).reason == "evaluations"  # N = 512 would need 2048 > 1024
    slow = decide(study, _round(64, 0.2), elapsed=50, rate=20, analysis_seconds=1)  # 256 more at 20/s: 13 s > 10 s
    assert slow.reason == "time" and slow.predicted_seconds == pytest.approx(256 / 20 + 2.4)
    assert decide(parse_study(user_study_text(samples=64)), _round(64, 0.2), elapsed=1, rate=1000,
                  analysis_seconds=0.1).reason == "fixed"  # no budget: N as given


def test_the_budget_is_checked_against_the_first_round_and_the_safety_limit():
    from gearuq.study.errors import StudyError

    with pytest.raises(StudyError, match=r"\[analysis.max_evaluations\] the budget of the rounds, 100 evaluations, "
                                         r"is below the first round's 256"):
        parse_study(user_study_text(samples=64, analysis="max_evaluations = 100"))
    text = user_study_text(samples=64, analysis="max_evaluations = 300000")
    with pytest.raises(StudyError, match=r"above \[execution\] max_evaluations = 200000"):
        parse_study(text)
    with pytest.raises(StudyError, match=r"\[analysis.target_halfwidth\] only applies to design 'sobol'"):
        parse_study(user_study_text(design="lhs", samples=64, analysis="target_halfwidth = 0.1"))
    assert load_study(ROOT / "studies" / "sobol.toml").analysis.max_evaluations == 10240


def test_a_raised_budget_continues_the_rounds_on_resume_and_a_lowered_target_in_analyse_does_not_evaluate(
        write_study, tmp_path, monkeypatch):
    calls = tmp_path / "calls.txt"
    monkeypatch.setenv("GEARUQ_TEST_CALLS", str(calls))
    text = user_study_text(name="grow", samples=16, chunk=64, resamples=100,
                           analysis="target_halfwidth = 0.01\nmax_evaluations = 128\nsecond_opinion = \"none\"")
    path = write_study(text, "grow.toml")
    ds = run_study(path, out=tmp_path / "res", quiet=True)
    assert ds.attrs["samples"] == 32 and ds.attrs["convergence_stop"]["reason"] == "evaluations"
    path.write_text(text.replace("max_evaluations = 128", "max_evaluations = 512"))  # only [analysis] changed
    ds = run_study(path, out=tmp_path / "res", quiet=True, resume=True)
    assert [r["samples"] for r in ds.attrs["convergence_rounds"]] == [16, 32, 64, 128]
    assert ds.attrs["convergence_stop"]["reason"] == "evaluations"
    assert sum(len(line.split()) for line in calls.read_text().splitlines()) == ds.sizes["sample"] == 512
    from gearuq.study.run import reanalyse

    reanalyse(tmp_path / "res" / "grow.zarr", {"target_halfwidth": 0.4})
    after = xr.open_zarr(tmp_path / "res" / "grow.zarr", consolidated=False)
    assert after.attrs["convergence_stop"]["reason"] == "target" and after.sizes["sample"] == 512
    assert sum(len(line.split()) for line in calls.read_text().splitlines()) == 512
