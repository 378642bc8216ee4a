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
    """Every output of every sample within 1e-9 of the stored numpy path's; a chaotic sample's (its record depends on
    the machine's rounding, see make_reference.py) within 1e-9 of the numpy path's run here, on the same batch."""
    cfg = preset(case["preset"], **case["changes"])
    expected = case["outputs"]
    inputs = {k: np.asarray(v) for k, v in case["inputs"].items()}
    result = evaluate_chain(inputs, cfg, outputs=list(expected))
    chaotic = np.asarray(case.get("chaotic", []), dtype=int)
    here = evaluate_chain(inputs, cfg, outputs=list(expected), backend="numpy") if chaotic.size else None
    for name, values in expected.items():
        want = np.asarray(values, dtype=float)
        if here is not None:
            want[chaotic] = here[name][chaotic]
        assert_allclose(result[name], want, rtol=1e-9, atol=1e-300, err_msg=name)


def test_a_chaotic_reference_sample_is_compared_with_the_numpy_path_run_beside_it():
    """The chaotic sample is the one that needs it: 1 ulp of its torque moves its statistics by far more than the
    stored values' 1e-9, while the sample beside it (also in back-flank contact) does not move."""
    case = next(c for c in DATA if c["name"] == "back_flank_contact")
    assert case["chaotic"] == [1]
    cfg = preset(case["preset"], **case["changes"])
    inputs = {k: np.asarray(v, dtype=float) for k, v in case["inputs"].items()}
    nudged = {**inputs, "torque": np.nextafter(inputs["torque"], np.inf)}
    a, b = (evaluate_chain(x, cfg, outputs=["vibration_rms", "back_flank_contact_fraction"]) for x in (inputs, nudged))
    assert abs(b["vibration_rms"][1] / a["vibration_rms"][1] - 1.0) > 1e-6
    assert abs(b["vibration_rms"][0] / a["vibration_rms"][0] - 1.0) < 1e-12
