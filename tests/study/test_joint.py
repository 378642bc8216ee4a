"""Joint distributions of one group's inputs: grouped Sobol' indices with dependent inputs against their closed form,
the sampled marginals and rank correlation against the declared ones, the Saltelli swap of a group's block, the
Table 2 roughness against its calibration, the validator's refusals, and what the archive, show and report say."""

import math

import numpy as np
import pytest
import xarray as xr
from scipy import stats

from gearuq.cli import main
from gearuq.physics.surface import fractal_parameters_from_ra
from gearuq.study.errors import StudyError
from gearuq.study.run import run_study
from gearuq.study.sampling import build_design
from gearuq.study.schema import parse_study

SIGMA = (1.0, 2.0, 1.5)

COPULA = """\
[study]
name = "{name}"
design = "sobol"
samples = {samples}
seed = 3
[model]
entry = "tests.study.models:linear_sum"
[inputs.x1]
distribution = "normal"
mean = 0.0
std = 1.0
group = "g12"
[inputs.x2]
distribution = "normal"
mean = 1.0
std = 2.0
group = "g12"
[inputs.x3]
distribution = "normal"
mean = 0.0
std = 1.5
[groups.g12]
joint = "gaussian_copula"
inputs = ["x1", "x2"]
rank_correlation = [[1.0, {r}], [{r}, 1.0]]
[outputs]
names = ["y"]
[execution]
scheduler = "synchronous"
chunk_size = 8192
[analysis]
resamples = 300
second_opinion = "none"
"""


def _closed_form(rank):
    """Grouped indices of y = x1 + x2 + x3, (x1, x2) normal with the Gaussian copula of Spearman correlation
    ``rank`` (their Pearson correlation is then 2 sin(pi r / 6)), x3 independent: S = ST for an additive model."""
    rho = 2 * math.sin(math.pi * rank / 6)
    s1, s2, s3 = SIGMA
    v12 = s1**2 + s2**2 + 2 * rho * s1 * s2
    return np.array([v12, s3**2]) / (v12 + s3**2)


@pytest.mark.parametrize("rank", [0.6, -0.6])
def test_grouped_indices_of_dependent_inputs_equal_the_closed_form(rank, write_study, tmp_path):
    path = write_study(COPULA.format(name=f"cop{100 * rank + 100:.0f}", samples=2048, r=rank), "copula.toml")
    ds = run_study(path, out=tmp_path / "res", quiet=True)
    exact = _closed_form(rank)
    assert list(ds["factor"].values) == ["g12", "x3"]
    for name in ("S1", "ST"):
        low, high = ds[f"{name}_low"].sel(output="y").values, ds[f"{name}_high"].sel(output="y").values
        assert np.all(low <= exact) and np.all(exact <= high), (name, low, exact, high)
    # the marginals are the declared ones (A and B rows: independent draws), and so is the rank correlation
    ab = np.isin(ds["design_role"].values, ["A", "B"])
    x = {k: ds[k].values[ab] for k in ("x1", "x2", "x3")}
    for k, (mean, sd) in {"x1": (0.0, 1.0), "x2": (1.0, 2.0), "x3": (0.0, 1.5)}.items():
        assert stats.kstest(x[k], "norm", args=(mean, sd)).pvalue > 0.01, k
    assert stats.kstest(x["x2"], "norm", args=(1.0, 2.4)).pvalue < 1e-6  # the test can fail: 20 % too wide
    r_s = stats.spearmanr(x["x1"], x["x2"]).statistic
    n = ab.sum()
    assert abs(math.atanh(r_s) - math.atanh(rank)) <= 3 * math.sqrt(1.06 / (n - 3))  # Fieller et al. 1957
    assert abs(stats.spearmanr(x["x1"], x["x3"]).statistic) <= 3 * math.sqrt(1.06 / (n - 3))
    # provenance: the joint distribution with both matrices, and each input's dependence
    joint = ds.attrs["joint_distributions"]["g12"]
    assert joint["joint"] == "gaussian_copula" and joint["rank_correlation"] == [[1.0, rank], [rank, 1.0]]
    assert joint["normal_correlation"][0][1] == pytest.approx(2 * math.sin(math.pi * rank / 6))
    assert "rank correlation with x2" in ds["x1"].attrs["dependence"] and ds["x3"].attrs["dependence"] == ""
    assert ds.attrs["groups"] == {"g12": ["x1", "x2"], "x3": ["x3"]}


def test_the_saltelli_swap_moves_a_groups_block_as_one(write_study):
    study = parse_study(COPULA.format(name="swap", samples=64, r=0.6))
    d = build_design(study)
    rows = {role: np.nonzero(d.role == role)[0] for role in ("A", "AB0", "AB1", "B")}
    for k in ("x1", "x2"):  # AB0 takes the whole group g12 from B, and keeps A's x3
        np.testing.assert_array_equal(d.values[k][rows["AB0"]], d.values[k][rows["B"]])
        np.testing.assert_array_equal(d.values[k][rows["AB1"]], d.values[k][rows["A"]])
    np.testing.assert_array_equal(d.values["x3"][rows["AB0"]], d.values["x3"][rows["A"]])
    np.testing.assert_array_equal(d.values["x3"][rows["AB1"]], d.values["x3"][rows["B"]])
    doubled = build_design(study.with_samples(128))  # the nested prefix holds with a copula too
    np.testing.assert_array_equal(doubled.values["x2"][: len(d)], d.values["x2"])


TABLE2 = """\
[study]
name = "t2"
design = "sobol"
samples = {samples}
seed = 4
[model]
contact_loss = true
[inputs.Ra]
distribution = "loguniform"
bounds = [0.4, 3.2]
group = "roughness"
[groups.roughness]
joint = "table2"
D_scatter = {sd}
G_scatter = {sg}
truncate = 3.0
[inputs.torque]
distribution = "truncnorm"
mean = 50.0
std = 5.0
bounds = [35.0, 65.0]
group = "load"
[outputs]
names = ["vibration_max", "rms_roughness"]
[execution]
scheduler = "synchronous"
chunk_size = 64
[analysis]
resamples = 100
"""


def test_table2_roughness_follows_the_calibration_with_its_declared_scatter():
    exact = build_design(parse_study(TABLE2.format(samples=1024, sd=0.0, sg=0.0)))
    d_cal, g_cal = fractal_parameters_from_ra(exact.values["Ra"])
    np.testing.assert_allclose(exact.values["D"], d_cal, rtol=1e-14)  # no scatter: on the calibration
    np.testing.assert_allclose(exact.values["G"], g_cal, rtol=1e-14)
    study = parse_study(TABLE2.format(samples=1024, sd=0.005, sg=0.1))
    d = build_design(study)
    ab = np.isin(d.role, ["A", "B"])
    ra = d.values["Ra"][ab]
    assert stats.kstest(np.log(ra), "uniform", args=(math.log(0.4), math.log(8.0))).pvalue > 0.01
    d_cal, g_cal = fractal_parameters_from_ra(ra)
    z_d = (d.values["D"][ab] / d_cal - 1.0) / 0.005
    z_g = np.log(d.values["G"][ab] / g_cal) / 0.1
    for z in (z_d, z_g):  # standard normal truncated at 3 sd, independent of the grade
        assert np.all(np.abs(z) <= 3.0) and stats.kstest(z, stats.truncnorm(-3, 3).cdf).pvalue > 0.01
        assert abs(stats.spearmanr(z, ra).statistic) < 3 * math.sqrt(1.06 / (ra.size - 3))
    assert [i.name for i in study.inputs] == ["Ra", "D", "G", "torque"] and study.factors == ("roughness", "load")
    np.testing.assert_array_equal(d.values["G"][d.role == "AB0"], d.values["G"][d.role == "B"])


@pytest.mark.slow
def test_table2_roughness_reaches_the_chain_and_is_reported(write_study, tmp_path, capsys):
    path = write_study(TABLE2.format(samples=16, sd=0.005, sg=0.1), "t2.toml")
    assert main(["run", str(path), "--out", str(tmp_path / "res")]) == 0
    out = capsys.readouterr().out
    assert "groups: roughness = Ra, D, G; load = torque" in out
    assert "dependent inputs: roughness: Ra ~ loguniform(bounds=[0.4, 3.2]); D and G follow the Table 2 " \
           "calibration of Ra" in out
    ds = xr.open_zarr(tmp_path / "res" / "t2.zarr", consolidated=False)
    from gearuq.physics.surface import wm_rms_closed_form

    # the chain saw D and G (its RMS roughness is theirs), not Ra (it refuses Ra with D and G)
    np.testing.assert_allclose(ds["rms_roughness"].values, wm_rms_closed_form(ds["D"].values, ds["G"].values),
                               rtol=1e-9)
    assert ds.attrs["joint_distributions"]["roughness"]["D_scatter"] == 0.005 and "Table 2" in \
        ds["D"].attrs["dependence"] and ds["Ra"].attrs["units"] == "um"
    from gearuq.study.report import make_report

    index = make_report(tmp_path / "res" / "t2.zarr", tmp_path / "report", quiet=True)
    page = index.read_text()
    assert "Sampled roughness and the Table 2 grades" in page and "roughness_samples.png" in page
    assert "D and G follow the Table 2 calibration" in page


BASE = COPULA.format(name="v", samples=64, r=0.5)


@pytest.mark.parametrize("change, key, fragment", [
    (('inputs = ["x1", "x2"]', 'inputs = ["x1", "x3"]'), "groups.g12.inputs[1]",
     "'x3' is a factor of its own (no group), not in 'g12': dependence between groups is not allowed"),
    (('[inputs.x3]\n', '[inputs.x3]\ngroup = "other"\n'), None, None),  # (checked below with x3 listed)
    (("[[1.0, 0.5], [0.5, 1.0]]", "[[1.0, 0.5], [0.4, 1.0]]"), "groups.g12.rank_correlation[0][1]",
     "not symmetric"),
    (("[[1.0, 0.5], [0.5, 1.0]]", "[[1.0, 1.5], [1.5, 1.0]]"), "groups.g12.rank_correlation[0][1]",
     "entry 1.5 is outside [-1, 1]"),
    (("[[1.0, 0.5], [0.5, 1.0]]", "[[0.9, 0.5], [0.5, 1.0]]"), "groups.g12.rank_correlation[0][0]",
     "the diagonal must be 1"),
    (("[[1.0, 0.5], [0.5, 1.0]]", "[[1.0, 0.5, 0.0], [0.5, 1.0, 0.0], [0.0, 0.0, 1.0]]"),
     "groups.g12.rank_correlation", "must be 2 x 2"),
    (("[[1.0, 0.5], [0.5, 1.0]]", "[[1.0, 0.5], [0.5]]"), "groups.g12.rank_correlation", "must be square"),
    (('inputs = ["x1", "x2"]', 'inputs = ["x1"]'), "groups.g12.inputs", "leaves out x2 of group 'g12'"),
    (("[groups.g12]", "[groups.g13]"), "groups.g13", "no input declares group = 'g13'"),
    (('joint = "gaussian_copula"', 'joint = "gaussian"'), "groups.g12.joint", "did you mean 'gaussian_copula'?"),
    (("[outputs]", "D_scatter = 0.01\n[outputs]"), "groups.g12.D_scatter", "is not a key of joint = 'gaussian_copula'"),
])
def test_the_validator_refuses_invalid_joint_distributions_naming_the_key(change, key, fragment):
    if key is None:  # x3 in another group, listed by g12's copula: dependence between groups
        text = BASE.replace(*change).replace('inputs = ["x1", "x2"]', 'inputs = ["x1", "x2", "x3"]').replace(
            "[[1.0, 0.5], [0.5, 1.0]]", "[[1.0, 0.5, 0.0], [0.5, 1.0, 0.0], [0.0, 0.0, 1.0]]")
        key, fragment = "groups.g12.inputs[2]", "'x3' is in group 'other', not in 'g12': dependence between groups"
    else:
        text = BASE.replace(*change)
    with pytest.raises(StudyError) as err:
        parse_study(text, "s.toml")
    assert f"[{key}] " in str(err.value) and fragment in str(err.value), str(err.value)


def test_a_correlation_matrix_that_is_not_positive_definite_is_refused_also_after_the_conversion():
    three = BASE.replace('inputs = ["x1", "x2"]', 'inputs = ["x1", "x2", "x3"]').replace(
        "[inputs.x3]\n", '[inputs.x3]\ngroup = "g12"\n')
    bad = three.replace("[[1.0, 0.5], [0.5, 1.0]]", "[[1.0, 0.9, -0.9], [0.9, 1.0, 0.9], [-0.9, 0.9, 1.0]]")
    with pytest.raises(StudyError, match=r"\[groups.g12.rank_correlation\] is not positive definite \(smallest"):
        parse_study(bad)
    # a Spearman matrix that is positive definite, whose normal copula correlation is not (the findings' example)
    subtle = three.replace("[[1.0, 0.5], [0.5, 1.0]]", "[[1.0, 0.9, 0.9], [0.9, 1.0, 0.625], [0.9, 0.625, 1.0]]")
    with pytest.raises(StudyError, match=r"not positive definite after conversion to the normal copula"):
        parse_study(subtle)
    good = three.replace("[[1.0, 0.5], [0.5, 1.0]]", "[[1.0, 0.5, 0.2], [0.5, 1.0, 0.3], [0.2, 0.3, 1.0]]")
    mc = parse_study(good.replace('design = "sobol"', 'design = "mc"').replace('second_opinion = "none"', ''))
    d = build_design(mc)
    for (a, b), r in ((("x1", "x2"), 0.5), (("x1", "x3"), 0.2), (("x2", "x3"), 0.3)):
        assert abs(stats.spearmanr(d.values[a], d.values[b]).statistic - r) < 4 * math.sqrt(1.06 / 61), (a, b)


@pytest.mark.parametrize("change, key, fragment", [
    (("[inputs.torque]", '[inputs.D]\ndistribution = "uniform"\nbounds = [1.4, 1.6]\n[inputs.torque]'),
     "inputs.D", "derives D from Ra: do not sample it as well"),
    (("contact_loss = true", "contact_loss = true\nG = 5e-12"), "model.G", "cannot be fixed under [model]"),
    (("D_scatter = 0.005", "D_scatter = 0.15"), "groups.roughness.D_scatter", "outside the fractal dimension's"),
    (('group = "load"', 'group = "roughness"'), "groups.roughness", "must have exactly one input, Ra"),
    (("[groups.roughness]", '[groups.roughness]\nrank_correlation = [[1.0]]'), "groups.roughness.rank_correlation",
     "is not a key of joint = 'table2'"),
    (('design = "sobol"\nsamples = 16\nseed = 4', 'design = "grid"'), "groups.roughness.joint",
     "a joint distribution needs a sampled design"),
])
def test_the_validator_refuses_invalid_table2_roughness(change, key, fragment):
    text = TABLE2.format(samples=16, sd=0.005, sg=0.1).replace(*change)
    if "grid" in text:
        text = text.replace('distribution = "loguniform"\nbounds = [0.4, 3.2]', "values = [0.4, 3.2]").replace(
            'distribution = "truncnorm"\nmean = 50.0\nstd = 5.0\nbounds = [35.0, 65.0]', "values = [50.0]")
    with pytest.raises(StudyError) as err:
        parse_study(text, "s.toml")
    assert f"[{key}] " in str(err.value) and fragment in str(err.value), str(err.value)
