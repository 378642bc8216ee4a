"""The optimised chain reproduces the committed outputs of the plain numpy path (issue: results stay the same).

Regenerate them with ``python tests/data/make_reference.py`` only with a deliberate change of numerics,
in the same commit that explains it.
"""

import json
import pathlib
from collections.abc import Callable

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


def _rtol(case: dict, name: str) -> np.ndarray:
    """Per sample: 1e-9, or 30 times how far 1 ulp of torque moves the output (stored by make_reference.py), when
    that is larger: a sample whose rounding alone moves it by more cannot be held to 1e-9 against another path."""
    return np.maximum(1e-9, 30.0 * np.asarray(case["ulp_sensitivity"][name], dtype=float))


def _compare(case: dict, stiffness_backend: str, rtol: Callable[[dict, str], np.ndarray]) -> None:
    """The compiled chain with the contact solve ``stiffness_backend`` against the stored numpy outputs; a chaotic
    sample against the numpy dynamics run here on the same contact solve (they do the same arithmetic)."""
    cfg = preset(case["preset"], **case["changes"])
    expected = case["outputs"]
    inputs = {k: np.asarray(v) for k, v in case["inputs"].items()}
    result = evaluate_chain(inputs, cfg, outputs=list(expected), stiffness_backend=stiffness_backend)
    chaotic = np.asarray(case.get("chaotic", []), dtype=int)
    here = (evaluate_chain(inputs, cfg, outputs=list(expected), backend="numpy", stiffness_backend=stiffness_backend)
            if chaotic.size else None)
    for name, values in expected.items():
        want = np.asarray(values, dtype=float)
        tol = rtol(case, name)
        if here is not None:
            want[chaotic] = here[name][chaotic]
            tol[chaotic] = 1e-9
        got = np.asarray(result[name], dtype=float)
        for i in range(len(want)):
            assert_allclose(got[i], want[i], rtol=tol[i], atol=1e-300, err_msg=f"{name}, sample {i}")


@pytest.mark.parametrize("case", DATA, ids=[c["name"] for c in DATA])
def test_optimised_chain_matches_the_numpy_reference(case):
    """Every output of every sample within 1e-9 of the stored numpy path's, with the numpy contact solve (the
    compiled dynamics, VMD and features); a chaotic sample's (its record depends on the machine's rounding, see
    make_reference.py) within 1e-9 of the numpy path's run here, on the same batch."""
    _compare(case, "numpy", lambda c, name: np.full(len(c["outputs"][name]), 1e-9))


@pytest.mark.parametrize("case", DATA, ids=[c["name"] for c in DATA])
def test_default_chain_matches_the_numpy_reference_to_its_rounding(case):
    """The default chain (the compiled contact solve too, which agrees with numpy's to rounding, not the bit:
    numpy's SIMD exp, expm1 and log1p against libm) within 1e-9, or 30 times a sample's 1-ulp sensitivity."""
    _compare(case, "auto", _rtol)


def test_only_ill_conditioned_samples_get_a_wider_tolerance():
    """Outside the chaotic sample, one sample of one output has a 1-ulp sensitivity above 1e-10 (a sideband of a
    separating sample: 1.8e-9), so 1e-9 holds for everything else; the chaotic one moves by per cent."""
    wide = [(c["name"], name, i) for c in DATA for name in c["outputs"]
            for i, v in enumerate(c["ulp_sensitivity"][name]) if v > 1e-10 and i not in c.get("chaotic", [])]
    assert wide == [("contact_loss_separating", "sideband_amplitude", 4)]
    assert all(np.isfinite(v).all() for c in DATA for v in c["ulp_sensitivity"].values())
    back = next(c for c in DATA if c["name"] == "back_flank_contact")
    assert back["ulp_sensitivity"]["vibration_rms"][1] > 1e-3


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
