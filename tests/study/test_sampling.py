"""Designs: Saltelli layout and prefix property, inverse CDFs, grid, LHS, Morris, seeds."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import stats

from gearuq.study.distributions import Distribution
from gearuq.study.sampling import bootstrap_seed, build_design, design_seed, sample_seeds
from gearuq.study.schema import parse_study

HEAD = '[study]\nname = "s"\ndesign = "{design}"\nsamples = {n}\nseed = 11\n'
INPUTS = ('[inputs.D]\ndistribution = "uniform"\nbounds = [1.4, 1.6]\ngroup = "r"\n'
          '[inputs.G]\ndistribution = "loguniform"\nbounds = [3e-12, 1.1e-11]\ngroup = "r"\n'
          '[inputs.torque]\ndistribution = "truncnorm"\nmean = 50.0\nstd = 5.0\nbounds = [35.0, 65.0]\n'
          '[inputs.hardness]\ndistribution = "constant"\nvalue = 5e9\n'
          '[outputs]\nnames = ["vibration_max"]\n')


def study(design="sobol", n=64, extra=""):
    return parse_study(HEAD.format(design=design, n=n) + extra + INPUTS)


def test_sobol_grouped_layout_and_constants():
    s = study()
    assert s.factors == ("r", "torque") and [i.name for i in s.varying] == ["D", "G", "torque"]
    d = build_design(s)
    assert len(d) == 64 * 4 and d.unit.shape == (256, 3)
    assert list(d.role[:4]) == ["A", "AB0", "AB1", "B"] and d.block[4] == 1
    # grouped: D and G move together in the AB row of their group
    A, AB0, AB1, B = d.unit[0], d.unit[1], d.unit[2], d.unit[3]
    assert_allclose(AB0[:2], B[:2]) and assert_allclose(AB0[2], A[2])
    assert_allclose(AB1[2], B[2]) and assert_allclose(AB1[:2], A[:2])
    assert np.all(d.values["hardness"] == 5e9)


def test_design_is_deterministic_and_prefix_of_the_doubled_design():
    s = study()
    a, b = build_design(s), build_design(s)
    assert np.array_equal(a.unit, b.unit)
    big = build_design(s.with_samples(128))
    assert np.array_equal(big.unit[: len(a)], a.unit)
    other = build_design(parse_study(HEAD.format(design="sobol", n=64).replace("seed = 11", "seed = 12") + INPUTS))
    assert not np.array_equal(other.unit, a.unit)


def test_inverse_cdfs():
    u = np.linspace(0, 1, 10001)
    tn = Distribution("truncnorm", {"mean": 50.0, "std": 5.0, "bounds": [35.0, 65.0]}).ppf(u)
    assert tn.min() >= 35.0 and tn.max() <= 65.0
    assert np.median(tn) == pytest.approx(50.0, abs=1e-9)
    lu = Distribution("loguniform", {"bounds": [1.0, 100.0]}).ppf(np.array([0.5]))
    assert lu[0] == pytest.approx(10.0, rel=1e-12)
    it = Distribution("integer", {"bounds": [3, 5]}).ppf(u)
    assert set(np.unique(it)) == {3.0, 4.0, 5.0}
    assert np.mean(it == 5.0) == pytest.approx(1 / 3, abs=1e-3)
    tri = Distribution("triangular", {"bounds": [0.0, 4.0], "mode": 1.0}).ppf(np.array([0.25]))
    assert tri[0] == pytest.approx(1.0, rel=1e-12)  # CDF at the mode = (mode - lo)/(hi - lo)
    ln = Distribution("lognormal", {"mu": 1.0, "sigma": 0.5, "bounds": [1.0, 10.0]}).ppf(u)
    assert ln.min() >= 1.0 and ln.max() <= 10.0
    nrm = Distribution("normal", {"mean": 0.0, "std": 2.0}).ppf(np.array([stats.norm.cdf(1.0)]))
    assert nrm[0] == pytest.approx(2.0, rel=1e-9)


def test_lhs_is_stratified_and_mc_is_seeded():
    d = build_design(study("lhs", 50))
    for j in range(d.unit.shape[1]):
        assert np.array_equal(np.sort(np.floor(d.unit[:, j] * 50)), np.arange(50))
    mc1, mc2 = build_design(study("mc", 20)), build_design(study("mc", 20))
    assert np.array_equal(mc1.unit, mc2.unit)


def test_morris_trajectories():
    s = study("morris", 10, "levels = 4\n")
    d = build_design(s)
    assert len(d) == 10 * (len(s.factors) + 1)
    levels = np.unique(np.round(d.unit * 3, 9))
    assert set(levels) <= {0.0, 1.0, 2.0, 3.0}


def test_grid_is_the_full_product_first_input_slowest():
    s = parse_study('[study]\nname = "g"\ndesign = "grid"\n[inputs.Ra]\nvalues = [0.4, 0.8, 3.2]\n'
                    '[inputs.meshing_count]\nvalues = [0.0, 1e8]\n[outputs]\nnames = ["vibration_max"]\n')
    d = build_design(s)
    assert d.values["Ra"].tolist() == [0.4, 0.4, 0.8, 0.8, 3.2, 3.2]
    assert d.values["meshing_count"].tolist() == [0.0, 1e8] * 3


def test_seeds_are_distinct_nonzero_and_stable():
    s = study()
    seeds = {design_seed(s), bootstrap_seed(s)}
    assert len(seeds) == 2 and 0 not in seeds
    per = sample_seeds(s, np.arange(5))
    assert len(set(per.tolist())) == 5
    assert np.array_equal(per[2:3], sample_seeds(s, np.array([2])))


@pytest.mark.parametrize("factors, groups, second_order, n", [
    (3, None, False, 64), (3, None, True, 128), (4, ["a", "a", "b", "c"], True, 32),
    (5, ["g1", "g2", "g1", "g3", "g2"], False, 16), (2, ["x0", "x1"], True, 8)])
def test_saltelli_sample_is_salibs_sobol_sample(factors, groups, second_order, n):
    """The vectorised Saltelli matrix equals SALib's sobol.sample element for element (groups, both orders)."""
    import warnings

    from SALib.sample import sobol as salib_sobol

    from gearuq.study.sampling import saltelli_sample

    problem = {"num_vars": factors, "names": [f"x{i}" for i in range(factors)], "bounds": [[0, 1]] * factors}
    if groups:
        problem["groups"] = groups
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = salib_sobol.sample(problem, n, calc_second_order=second_order, scramble=True, seed=11)
    ours = saltelli_sample(problem, n, second_order=second_order, seed=11)
    assert ours.shape == ref.shape and np.array_equal(ours, ref)
