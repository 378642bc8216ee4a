"""The analysis' building blocks against independent references: SALib's PAWN, the closed-form Cramér-von Mises index
of a Gaussian model, the verdict rules, the agreement of two rankings, and the labels of a stored analysis."""

import json
import warnings

import numpy as np
import pytest
import xarray as xr
from scipy import integrate, stats

from gearuq.cli import main
from gearuq.study.errors import StudyError
from gearuq.study.run import run_study
from gearuq.study.sensitivity import second
from gearuq.study.sensitivity.verdicts import Agreement, Verdict, agreement, halfwidth_slope, needed_samples, verdicts

from .conftest import user_study_text


def test_pawn_statistic_is_salibs_including_ties():
    from SALib.analyze import pawn

    rng = np.random.default_rng(0)
    problem = {"num_vars": 3, "names": ["a", "b", "c"], "bounds": [[0, 1]] * 3}
    for n in (1000, 4096):
        X = rng.random((n, 3))
        Y = np.exp(3 * X[:, 0]) + X[:, 1] ** 2 + 0.1 * rng.standard_normal(n)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ref = pawn.analyze(problem, X, Y, S=10)["median"]
        np.testing.assert_allclose(second.pawn_statistic(Y, X.T), ref, rtol=0, atol=1e-12)
    Y = np.round(rng.random(3000) * 5)  # many ties in the output
    X = rng.random((3000, 3))
    X[:, 0] = (Y + rng.random(3000)) / 6
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = pawn.analyze(problem, X, Y, S=10)["median"]
    np.testing.assert_allclose(second.pawn_statistic(Y, X.T), ref, rtol=0, atol=1e-12)


def test_group_key_cells_are_compact_and_equally_likely():
    rng = np.random.default_rng(1)
    u = rng.random((20000, 2))
    key = second.group_key(u, slides=10)
    assert stats.kstest(key, "uniform").pvalue > 0.01  # every slide of the key holds the same probability
    np.testing.assert_array_equal(second.group_key(u[:, :1]), u[:, 0])  # one input: its own column
    s = 4  # ceil(10^(1/2)) bins of the first column
    for lo in np.arange(10) / 10:
        inside = (key >= lo) & (key < lo + 0.1)
        bins = np.unique(np.minimum((u[inside, 0] * s).astype(int), s - 1))
        assert bins.size <= 2 and np.ptp(bins) <= 1  # a slide spans at most two neighbouring cells
    # a PAWN of the key of (x1, x2) for y = x1 + x2: larger than either input's alone (it conditions on both)
    y = u[:, 0] + u[:, 1]
    both, one = second.pawn_statistic(y, np.stack([key, u[:, 0]]))
    assert both > one > 0.1


def _cvm_gaussian(c):
    """Cramér-von Mises index of a factor whose pick-freeze pair (Y, Y') is bivariate normal with correlation c,
    by quadrature: int (Phi2(t, t; c) - Phi(t)^2) dPhi(t) / (1/6)."""
    mvn = stats.multivariate_normal(mean=[0, 0], cov=[[1, c], [c, 1]])

    def f(t):
        return (mvn.cdf([t, t]) - stats.norm.cdf(t) ** 2) * stats.norm.pdf(t)

    return integrate.quad(f, -8, 8, limit=200)[0] * 6


def test_cramer_von_mises_index_of_a_gaussian_model_against_quadrature():
    rng = np.random.default_rng(2)
    N = 20000
    s = np.array([1.0, 2.0, 1.5])
    a, b = rng.standard_normal((N, 3)) * s, rng.standard_normal((N, 3)) * s
    y_b = b.sum(1)
    y_ab = []
    for k in range(3):  # AB^(k): factor k from B, the others from A
        m = a.copy()
        m[:, k] = b[:, k]
        y_ab.append(m.sum(1))
    res = second.cvm(y_b, np.array(y_ab), resamples=200, level=0.95, seed=3)
    exact = [_cvm_gaussian(v / (s**2).sum()) for v in s**2]
    assert np.all(res.low <= exact) and np.all(exact <= res.high), (res.low, exact, res.high)
    np.testing.assert_allclose(res.value, exact, atol=0.01)
    assert res.order[1, 0] > 0.99 and res.order[1, 2] > 0.99  # x2 (sd 2) ranks first with certainty


def test_verdicts_needed_samples_and_slopes():
    low = np.array([0.40, 0.40, 1.02, -0.3, 0.72, np.nan])
    high = np.array([0.48, 0.60, 1.40, -0.01, 1.68, np.nan])
    est = np.array([0.44, 0.50, 1.20, -0.1, 1.07, np.nan])
    v = verdicts(low, high, est, 0.05)
    assert list(v) == [Verdict.CONVERGED, Verdict.NOT_CONVERGED, Verdict.NOISE, Verdict.NOISE, Verdict.NOT_CONVERGED,
                       Verdict.UNDEFINED]
    # N (hw / target)^2, up to a power of two; a zero-width interval (an index that is exactly 0) needs nothing
    np.testing.assert_array_equal(needed_samples(1024, np.array([0.1, 0.05, 0.0, 0.0501, np.nan]), 0.05),
                                  [4096, 1024, 1, 2048, 0])
    n = np.array([128.0, 256.0, 512.0, 1024.0])
    hw = 0.8 * n[:, None] ** np.array([-0.5, -0.1])  # one index in the N^-1/2 regime, one not
    np.testing.assert_allclose(halfwidth_slope(n, hw), [-0.5, -0.1])


def test_agreement_of_two_rankings():
    st = np.array([0.9, 0.3, 0.1])
    sure = np.array([[0.5, 1.0, 1.0], [0.0, 0.5, 1.0], [0.0, 0.0, 0.5]])  # P(row factor above column factor)
    assert agreement(st, sure, np.array([0.5, 0.2, 0.1]), sure, 0.95) == Agreement.SAME_ORDER
    unsure = np.full((3, 3), 0.5)
    assert agreement(st, sure, np.array([0.5, 0.1, 0.2]), unsure, 0.95) == Agreement.COMPATIBLE
    flipped = sure.copy()
    flipped[0, 1], flipped[1, 0] = 0.0, 1.0
    assert agreement(st, sure, np.array([0.2, 0.5, 0.1]), flipped, 0.95) == Agreement.DIFFERENT


LABEL_STUDY = user_study_text(name="lab", samples=64, outputs='["y", "z"]', resamples=200,
                              analysis="confidence_level = 0.8")


def test_a_confidence_level_of_80_percent_is_printed_and_stored_as_80_percent_everywhere(write_study, tmp_path,
                                                                                           capsys):
    from gearuq.study.report import make_report

    path = write_study(LABEL_STUDY, "lab.toml")
    assert main(["run", str(path), "--out", str(tmp_path / "res"), "--quiet"]) == 0
    capsys.readouterr()
    archive = tmp_path / "res" / "lab.zarr"
    assert main(["show", str(archive)]) == 0
    shown = capsys.readouterr().out
    assert "80 % bootstrap percentile intervals" in shown and "ST interval (80 %)" in shown and "95 %" not in shown
    ds = xr.open_zarr(archive, consolidated=False)
    for name in ("S1", "ST", "S1_low", "ST_high", "S1_verdict", "rank_probability", "second_opinion"):
        assert ds[name].attrs["confidence_level"] == 0.8, name
        assert ds[name].attrs["resamples"] in (200, 200), name
    assert ds["ST"].attrs["transform"] == "y: raw, z: raw" and ds["ST"].attrs["base_samples"] == 64
    assert "SALib" in ds["ST"].attrs["estimator"] and "80 %" in ds["ST_low"].attrs["long_name"]
    assert ds.attrs["analysis_settings"]["confidence_level"] == 0.8
    index = make_report(archive, tmp_path / "report", quiet=True)
    page = index.read_text()
    assert "80 % bootstrap percentile intervals" in page and "95 %" not in page
    captions = [r["caption"] for r in json.loads((index.parent / "figures.json").read_text())
                if r["name"].startswith("sobol_") and "overview" not in r["name"]]
    assert captions and all("80 %" in c and "95 %" not in c for c in captions)


def test_analyse_recomputes_under_new_settings_without_evaluating(write_study, tmp_path, capsys, monkeypatch):
    import gearuq

    calls = tmp_path / "calls.txt"
    monkeypatch.setenv("GEARUQ_TEST_CALLS", str(calls))
    path = write_study(LABEL_STUDY, "lab.toml")
    ds = run_study(path, out=tmp_path / "res", quiet=True)
    archive = tmp_path / "res" / "lab.zarr"
    evaluated = len(calls.read_text().split())
    # from Python: a Dataset over output and factor, with the settings on its variables
    ix = gearuq.analyse(ds, confidence_level=0.9, second_opinion="cvm", resamples=100)
    table = ix.to_dataframe()
    assert len(table) == 2 * 2 and {"S1", "ST", "ST_low", "ST_verdict", "second_opinion"} <= set(table.columns)
    assert ix["ST"].attrs["confidence_level"] == 0.9 and ix["second_opinion"].attrs["method"] == "cvm"
    np.testing.assert_array_equal(ix["ST"].values, ds["ST"].values)  # the estimates do not depend on the level
    assert not np.array_equal(ix["ST_low"].values, ds["ST_low"].values)
    from gearuq.study.ranking import ranking

    ranked = ranking(ix)  # the table of an in-memory analysis, which has the second opinion but not its agreement
    assert [r.output for r in ranked] == [str(o) for o in ix["output"].values]
    assert all(r.method == "cvm" and r.rows for r in ranked)
    with pytest.raises(StudyError, match=r"\[analysis.confidence_level\]"):
        gearuq.analyse(ds, confidence_level=1.2)
    # from the command line: stored, with the settings recorded; nothing evaluated
    assert main(["analyse", str(archive), "--set", "analysis.confidence_level=0.9", "--set",
                 "analysis.transform.z=rank"]) == 0
    assert "90 % bootstrap percentile intervals" in capsys.readouterr().out
    after = xr.open_zarr(archive, consolidated=False)
    assert after["ST"].attrs["confidence_level"] == 0.9 and "z: rank" in after["ST"].attrs["transform"]
    assert list(after["quantity"].values) == ["y", "rank(z)"]
    assert after.attrs["analysis_settings"]["transform"] == {"z": "rank"}
    assert "re-analysed (confidence_level = 0.9, transform.z = 'rank') by: python -m gearuq analyse" in \
        after.attrs["history"].splitlines()[-1]
    assert len(calls.read_text().split()) == evaluated
    assert main(["verify", str(archive)]) == 0  # verify recomputes with the stored settings
    assert main(["analyse", str(archive), "--set", "analysis.second_order=1"]) == 2
    assert "[analysis.second_order] unknown key" in capsys.readouterr().err


def test_resume_of_a_study_changed_only_in_analysis_reanalyses(write_study, tmp_path, monkeypatch):
    calls = tmp_path / "calls.txt"
    monkeypatch.setenv("GEARUQ_TEST_CALLS", str(calls))
    path = write_study(LABEL_STUDY, "lab.toml")
    run_study(path, out=tmp_path / "res", quiet=True)
    evaluated = len(calls.read_text().split())
    path.write_text(path.read_text().replace("confidence_level = 0.8", "confidence_level = 0.99")
                    .replace("resamples = 200", "resamples = 300"))
    ds = run_study(path, out=tmp_path / "res", quiet=True, resume=True)
    assert ds["ST"].attrs["confidence_level"] == 0.99 and ds["ST"].attrs["resamples"] == 300
    assert len(calls.read_text().split()) == evaluated  # not one sample evaluated again
    path.write_text(path.read_text().replace("seed = 5", "seed = 6"))  # a change beyond [analysis]: refused
    with pytest.raises(Exception, match="beyond \\[analysis\\]"):
        run_study(path, out=tmp_path / "res", quiet=True, resume=True)


TRANSFORM_STUDY = """\
[study]
name = "{name}"
design = "sobol"
samples = 128
seed = 11
[model]
entry = "tests.study.models:linear_sum"
[inputs.x1]
distribution = "uniform"
bounds = [{low}, 1.0]
[inputs.x2]
distribution = "uniform"
bounds = [0.0, 2.0]
[inputs.x3]
distribution = "uniform"
bounds = [0.0, 1.0]
[outputs]
names = ["y", "e"]
[execution]
scheduler = "synchronous"
chunk_size = 1024
[analysis]
resamples = 200
{analysis}
"""


def test_log_and_rank_transforms_are_labelled_and_exact(write_study, tmp_path, capsys):
    # e = exp(y): log(e) is y, so its indices are y's to rounding; ranks are invariant under any increasing map
    path = write_study(TRANSFORM_STUDY.format(name="tr", low=0.0, analysis='transform = { e = "log" }'), "tr.toml")
    ds = run_study(path, out=tmp_path / "res", quiet=True)
    assert list(ds["quantity"].values) == ["y", "log(e)"]
    for k in ("S1", "ST", "S1_low", "ST_high"):
        np.testing.assert_allclose(ds[k].sel(output="e").values, ds[k].sel(output="y").values, atol=1e-9)
    assert main(["show", str(tmp_path / "res" / "tr.zarr")]) == 0
    assert "Sobol' indices of log(e)" in capsys.readouterr().out
    raw = run_study(write_study(TRANSFORM_STUDY.format(name="raw", low=0.0, analysis=""), "raw.toml"),
                    out=tmp_path / "res", quiet=True)
    assert not np.allclose(raw["ST"].sel(output="e").values, raw["ST"].sel(output="y").values, atol=0.01)
    rank = run_study(write_study(TRANSFORM_STUDY.format(name="rk", low=0.0, analysis='transform = "rank"'),
                                 "rk.toml"), out=tmp_path / "res", quiet=True)
    np.testing.assert_allclose(rank["ST"].sel(output="e").values, rank["ST"].sel(output="y").values, atol=1e-12)
    assert list(rank["quantity"].values) == ["rank(y)", "rank(e)"]


def test_a_nonpositive_value_under_log_is_an_error_naming_output_and_sample(write_study, tmp_path, capsys):
    path = write_study(TRANSFORM_STUDY.format(name="neg", low=-3.0, analysis='transform = { y = "log" }'), "neg.toml")
    assert main(["run", str(path), "--out", str(tmp_path / "res"), "--quiet"]) == 2
    err = capsys.readouterr().err
    ds = xr.open_zarr(tmp_path / "res" / "neg.zarr", consolidated=False)
    first = int(np.nonzero(ds["y"].values <= 0)[0][0])
    assert "[analysis.transform.y] log(y) needs positive values" in err and f"the first sample {first} " in err
    assert "on_nonpositive = 'drop_blocks'" in err and "Traceback" not in err
    assert np.all(ds["status"].values == 1)  # the samples are kept: only the analysis was refused
    assert main(["analyse", str(tmp_path / "res" / "neg.zarr"), "--set", "analysis.on_nonpositive=drop_blocks"]) == 0
    after = xr.open_zarr(tmp_path / "res" / "neg.zarr", consolidated=False)
    assert "Saltelli block(s) with y <= 0 for log(y)" in after.attrs["analysis_notes"]
    blocks = int(after["blocks_analysed"].sel(output="y"))
    kept = ~np.isin(ds["design_block"].values, np.unique(ds["design_block"].values[ds["y"].values <= 0]))
    assert blocks == kept.sum() // 5 and int(after["blocks_analysed"].sel(output="e")) == 128


@pytest.mark.parametrize("factors, second_order, n, groups", [
    (3, False, 512, None), (3, True, 256, None), (4, True, 64, ["a", "a", "b", "c"]), (2, False, 8, None)])
@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_batched_bootstrap_equals_salibs_sobol_analysis(factors, second_order, n, groups, backend):
    """The bounded-memory Sobol' analysis draws SALib's resamples and gives SALib's numbers (to rounding): point
    estimates, every bootstrap replicate of S1 and ST, the normal-approximation half-widths, S2 and its half-width,
    on a heavy-tailed output, with groups, and at N = 8 (where counts repeat most)."""
    import warnings

    from SALib.analyze import sobol as salib_sobol

    from gearuq.study.sensitivity.bootstrap import resample_counts, sobol_analyze

    problem = {"num_vars": factors, "names": [f"x{i}" for i in range(factors)], "bounds": [[0, 1]] * factors}
    if groups:
        problem["groups"] = groups
    d = len(set(groups)) if groups else factors
    y = np.exp(np.random.default_rng(1).normal(size=n * (2 * d + 2 if second_order else d + 2)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = salib_sobol.analyze(problem, y, calc_second_order=second_order, num_resamples=200, conf_level=0.9,
                                  seed=77, keep_resamples=True)
    ours = sobol_analyze(problem, y, calc_second_order=second_order, num_resamples=200, conf_level=0.9, seed=77,
                         backend=backend)
    assert set(ours) == {"S1", "S1_conf", "ST", "ST_conf", "S1_conf_all", "ST_conf_all"} | (
        {"S2", "S2_conf"} if second_order else set())
    for key, value in ours.items():
        np.testing.assert_allclose(value, ref[key], rtol=1e-12, atol=1e-12, err_msg=key)
    # the counts are SALib's index array column by column
    r = np.random.default_rng(77).integers(n, size=(n, 200))
    counts = resample_counts(n, 200, 77, backend=backend)
    assert np.array_equal(counts, np.stack([np.bincount(r[:, j], minlength=n) for j in range(200)]))

