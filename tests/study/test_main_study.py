"""The main study at a reduced size: a ranking that another seed reproduces, and the log-scale indices of the wear
depth against their closed form."""

import re
from pathlib import Path

import numpy as np
import pytest

from gearuq.study.run import run_study
from gearuq.study.schema import parse_study
from gearuq.study.sensitivity.verdicts import level_text

ROOT = Path(__file__).resolve().parents[2]


def _reduced(file: str, name: str, samples: int, seed: int, analysis: str = "") -> str:
    """A committed study at N = samples, without rounds, evaluated in this process, with another seed."""
    text = (ROOT / "studies" / file).read_text()
    text = re.sub(r'(?m)^name = "[^"]+"', f'name = "{name}"', text, count=1)
    text = re.sub(r"(?m)^samples = \d+", f"samples = {samples}", text, count=1)
    text = re.sub(r"(?m)^seed = \d+", f"seed = {seed}", text, count=1)
    text = re.sub(r"(?m)^(max_evaluations|max_wall_time) = .*$", "", text)
    text = re.sub(r'(?m)^scheduler = "local".*$', 'scheduler = "synchronous"', text)
    return text.replace("resamples = 500", "resamples = 1000") + analysis


@pytest.mark.slow
def test_two_seeds_reproduce_the_ranking_of_every_output_whose_leader_is_sure(tmp_path):
    """Issue 12, item 5, at N = 256 (2 x 1280 evaluations). The findings (64 disjoint designs at N = 256) measured
    P(first) >= 0.95 in every design for wear_depth_max and tvms_mean, and never two confident designs that
    disagreed; so both are asserted confident (the test cannot pass vacuously), and every output confident in
    both seeds, and every pair of factors both separate at 0.95, must agree."""
    runs = [run_study(parse_study(_reduced("sobol.toml", f"seed{s}", 256, s)), out=tmp_path, quiet=True)
            for s in (1, 2)]
    factors = list(runs[0]["factor"].values)
    agreed = []
    for o in runs[0]["output"].values:
        p = [r["rank_probability"].sel(output=o).values for r in runs]
        if o in ("wear_depth_max", "tvms_mean"):
            assert all(q.max() >= 0.95 for q in p), (o, p)
        if all(q.max() >= 0.95 for q in p):
            assert factors[int(np.argmax(p[0]))] == factors[int(np.argmax(p[1]))], (o, p)
            agreed.append(str(o))
        order = [r["order_probability"].sel(output=o).values for r in runs]
        for i in range(len(factors)):
            for j in range(len(factors)):
                if i != j and order[0][i, j] >= 0.95 and max(order[1][i, j], order[1][j, i]) >= 0.95:
                    assert order[1][i, j] >= 0.95, (o, factors[i], factors[j])
    assert {"wear_depth_max", "tvms_mean"} <= set(agreed)
    assert level_text(float(runs[0]["ST"].attrs["confidence_level"])) == "95 %"


def _closed_form_log_wear_indices():
    """Sobol' indices of ln(wear depth) for the box design: ln h = ln N + 1.589 ln R_q(D, G) + 2.719 ln T + const
    (Eqs 4-6: k_w ~ F^1.219 R_q^1.589, sliding ~ a_H ~ F^1/2; the findings' fit on the chain gave exponents 1.594,
    2.716, 1.000 with R^2 = 0.99999): additive on the log scale, so each index is its term's share of the variance."""
    from scipy import stats

    from gearuq.physics.surface import wm_rms_closed_form

    rng = np.random.default_rng(0)
    n = 400_000
    D = rng.uniform(1.4, 1.6, n)
    G = np.exp(rng.uniform(np.log(3e-12), np.log(1.1e-11), n))
    T = stats.truncnorm.rvs(-3.0, 3.0, loc=50, scale=5, size=n, random_state=1)
    N = rng.uniform(0.5e8, 1.5e8, n)
    v = {"roughness": np.var(1.589 * np.log(wm_rms_closed_form(D, G))), "load": np.var(2.719 * np.log(T)),
         "wear": np.var(np.log(N))}
    total = sum(v.values())
    return {k: x / total for k, x in v.items()}


@pytest.mark.slow
def test_the_log_scale_indices_of_the_wear_depth_match_the_closed_form(tmp_path):
    text = _reduced("sobol_box.toml", "logwear", 256, 20231105, "transform = { wear_depth_max = \"log\" }\n")
    ds = run_study(parse_study(text), out=tmp_path, quiet=True)
    assert str(ds["quantity"].sel(output="wear_depth_max").values) == "log(wear_depth_max)"
    exact = _closed_form_log_wear_indices()
    for f, value in exact.items():
        for k in ("S1", "ST"):
            lo = float(ds[f"{k}_low"].sel(output="wear_depth_max", factor=f))
            hi = float(ds[f"{k}_high"].sel(output="wear_depth_max", factor=f))
            assert lo - 0.01 <= value <= hi + 0.01, (k, f, lo, value, hi)
    st = ds["ST"].sel(output="wear_depth_max").values
    assert abs(st.sum() - 1.0) < 0.1  # additive on the log scale: no interactions
