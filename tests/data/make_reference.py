"""Regenerate tests/data/reference_outputs.json: the chain's outputs from the plain numpy path.

Run: python tests/data/make_reference.py   (takes a minute: the numpy path loops over time steps in Python)

The optimised (numba) chain must reproduce these within 1e-9 relative (tests/physics/test_reference.py).
Samples: the paper's 4 x 4 grid (Ra 0.4..3.2 um x N 0..1.5e8, linear mesh, includes Ra 3.2 at N = 1.5e8),
8 samples over the main study's ranges (linear mesh), 4 with contact loss on that never separate, 6 that
separate (every switch of the force law is found to rounding in both paths, so impacts no longer amplify
rounding differences) and 2 in back-flank contact (Ra 3.2 at N = 1.5e8 with a 20 um backlash, and the
roughest, most loaded and most worn corner of the main study with the default 0.1 mm).

That corner sample is chaotic: its record depends on the rounding of its inputs (a change of 8e-16 in the
mesh stiffness moves its RMS by 3 % and its back-flank fraction from 0.035 to 0.045; 1-3 ulp of its torque
move them by up to 5 % and 21 %). Its stored values are those of this machine's rounding: the case lists it
under ``chaotic``, and the test compares the kernel on it with the numpy path run beside it (they do the
same arithmetic), not with the stored values.

Each case also stores ``ulp_sensitivity``: per output and sample, the largest relative change of its elements
when the torque moves by 1 ulp (numpy path). The test holds a sample to 1e-9, or to 30 times that when larger:
the compiled contact solve agrees with numpy's to rounding, not to the bit (numpy's SIMD exp, expm1 and log1p
differ from libm in the last bit), and one sideband of a separating sample moves by 1.8e-9 under 1 ulp.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np

from gearuq.physics.chain import DEFAULT_OUTPUTS, evaluate_chain, paper_grid_inputs
from gearuq.physics.inputs import resolve_inputs
from gearuq.physics.params import preset

HERE = pathlib.Path(__file__).resolve().parent


def cases() -> list[dict]:
    rng = np.random.default_rng(2024)
    sobol = {"D": rng.uniform(1.40, 1.60, 8), "G": np.exp(rng.uniform(np.log(3e-12), np.log(1.1e-11), 8)),
             "torque": rng.uniform(35.0, 65.0, 8), "meshing_count": rng.uniform(0.5e8, 1.5e8, 8)}
    smooth = {"D": np.array([1.55, 1.58, 1.50, 1.60]), "G": np.array([4e-12, 3.5e-12, 5e-12, 3e-12]),
              "torque": np.array([40.0, 55.0, 60.0, 50.0]), "meshing_count": np.array([1e8, 1.5e8, 0.6e8, 1.2e8])}
    separating = {"D": np.array([1.4124907825721806, 1.42, 1.44, 1.45, 1.405, 1.43]),
                  "G": np.array([6.832080168374365e-12, 8e-12, 8e-12, 1.1e-11, 6.6e-12, 9e-12]),
                  "torque": np.array([49.299395925669515, 55.0, 50.0, 45.0, 61.5, 38.0]),
                  "meshing_count": np.array([141248488.01439628, 1.0e8, 1.2e8, 1.0e8, 1.3e8, 1.45e8])}
    back_flank = {"D": np.array([1.417, 1.40]), "G": np.array([0.997e-11, 1.1e-11]), "torque": np.array([50.0, 65.0]),
                  "meshing_count": np.array([1.5e8, 1.5e8]), "backlash": np.array([20e-6, 1e-4])}
    return [
        {"name": "paper_grid", "preset": "paper", "changes": {}, "inputs": paper_grid_inputs()},
        {"name": "sobol_ranges", "preset": "paper", "changes": {}, "inputs": sobol},
        {"name": "contact_loss_no_separation", "preset": "paper", "changes": {"contact_loss": True},
         "inputs": smooth},
        {"name": "contact_loss_separating", "preset": "paper", "changes": {"contact_loss": True},
         "inputs": separating},
        {"name": "back_flank_contact", "preset": "paper", "changes": {"contact_loss": True}, "inputs": back_flank,
         "chaotic": [1]},
    ]


def ulp_sensitivity(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per sample, the largest relative change of an output's elements when the torque moves by 1 ulp (a to b)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(a == b, 0.0, np.abs(b - a) / np.maximum(np.abs(a), np.abs(b)))
    worst = rel.reshape(len(a), -1).max(axis=1) if rel.size else np.zeros(len(a))
    assert np.isfinite(worst).all(), "an output is not finite: its tolerance would never fail"
    return worst


def main() -> None:
    out = []
    for case in cases():
        cfg = preset(case["preset"], **case["changes"])
        r = evaluate_chain(case["inputs"], cfg, outputs=DEFAULT_OUTPUTS, backend="numpy")
        # 1 ulp more torque: how far the rounding alone moves each sample (the test's tolerance follows it)
        torque = np.asarray(resolve_inputs(cfg, dict(case["inputs"]))["torque"], dtype=float)
        nudged = {**case["inputs"], "torque": np.nextafter(torque, np.inf)}
        r_nudged = evaluate_chain(nudged, cfg, outputs=DEFAULT_OUTPUTS, backend="numpy")
        if case["name"] == "contact_loss_no_separation":
            assert np.all(r["contact_loss_fraction"] == 0.0), "a reference sample separates"
        if case["name"] == "contact_loss_separating":
            assert np.all(r["contact_loss_fraction"] > 0.0), "a reference sample does not separate"
        if case["name"] == "back_flank_contact":
            assert np.all(r["back_flank_contact_fraction"] > 0.0), "a reference sample has no back-flank contact"
        out.append({
            "name": case["name"], "preset": case["preset"], "changes": case["changes"],
            "chaotic": case.get("chaotic", []),
            "inputs": {k: np.asarray(v).tolist() for k, v in case["inputs"].items()},
            "outputs": {k: np.asarray(v).tolist() for k, v in r.outputs.items()},
            "ulp_sensitivity": {k: ulp_sensitivity(np.asarray(v), np.asarray(r_nudged[k])).tolist()
                                for k, v in r.outputs.items()},
        })
    (HERE / "reference_outputs.json").write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {HERE / 'reference_outputs.json'}: {sum(len(c['inputs']['meshing_count']) for c in out)} samples")


if __name__ == "__main__":
    main()
