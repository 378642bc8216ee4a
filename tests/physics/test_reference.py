"""The optimised chain reproduces the committed outputs of the plain numpy path (issue: results stay the same).

Regenerate them with ``python tests/data/make_reference.py`` only with a deliberate change of numerics,
in the same commit that explains it.
"""

import json
import pathlib

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gearuq.physics.chain import evaluate_chain
from gearuq.physics.params import preset

DATA = json.loads((pathlib.Path(__file__).resolve().parents[1] / "data" / "reference_outputs.json").read_text())


def test_reference_covers_the_required_samples():
    grid = next(c for c in DATA if c["name"] == "paper_grid")
    pairs = set(zip(grid["inputs"]["Ra"], grid["inputs"]["meshing_count"], strict=True))
    assert (3.2, 1.5e8) in pairs
    assert sum(len(c["inputs"]["meshing_count"]) for c in DATA) >= 16
    separating = next(c for c in DATA if c["name"] == "contact_loss_separating")["outputs"]
    assert len(separating["contact_loss_fraction"]) >= 6 and min(separating["contact_loss_fraction"]) > 0.0
    back = next(c for c in DATA if c["name"] == "back_flank_contact")["outputs"]
    assert min(back["back_flank_contact_fraction"]) > 0.0 and max(back["mesh_force_min"]) < 0.0


@pytest.mark.parametrize("case", DATA, ids=[c["name"] for c in DATA])
def test_optimised_chain_matches_the_numpy_reference(case):
    cfg = preset(case["preset"], **case["changes"])
    expected = case["outputs"]
    result = evaluate_chain({k: np.asarray(v) for k, v in case["inputs"].items()}, cfg, outputs=list(expected))
    for name, values in expected.items():
        want = np.asarray(values, dtype=float)
        assert_allclose(result[name], want, rtol=1e-9, atol=1e-300, err_msg=name)
