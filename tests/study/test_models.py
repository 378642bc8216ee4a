"""One model protocol, two implementations: the gear chain and a user's entry point, seen the same way."""

import pathlib
import pickle
import sys

import numpy as np

from gearuq.study.models import EntryPointModel, Evaluation, GearChainModel, model_for
from gearuq.study.schema import parse_study

from .conftest import user_study_text

ROOT = pathlib.Path(__file__).resolve().parents[2]
GEAR = """
[study]
name = "g"
design = "mc"
samples = 4
seed = 1
[model]
contact_loss = false
[inputs.D]
distribution = "uniform"
bounds = [1.45, 1.55]
[outputs]
names = ["vibration_max", "wear_depth_max"]
series = ["tvms"]
"""


def test_both_models_describe_outputs_parameters_and_provenance_the_same_way():
    gear = model_for(parse_study(GEAR))
    user = model_for(parse_study(user_study_text(outputs='["y", "z"]')))
    assert isinstance(gear, GearChainModel) and isinstance(user, EntryPointModel)
    outs = gear.outputs()
    assert list(outs)[:2] == ["vibration_max", "wear_depth_max"] and outs["vibration_max"].units == "m"
    assert {"mesh_stiffness", "profile_error"} <= set(outs) and outs["mesh_stiffness"].dims == ("phase",)
    assert set(gear.output_coords()) == {"phase"}
    assert gear.parameters(("D",))["D"].long_name == "fractal dimension of the tooth profile (D)"
    assert gear.parameters(("D",))["D"].units == "1"
    assert {n: (v.units, v.dims) for n, v in user.outputs().items()} == {"y": ("1", ()), "z": ("1", ())}
    assert user.output_coords() == {} and user.parameters(("x1",))["x1"].long_name == "x1"
    assert set(gear.provenance()) == set(user.provenance()) == {"model", "preset", "model_parameters",
                                                                 "model_options"}
    assert gear.reference == "gearuq.physics.chain:evaluate_chain" and user.reference == "tests.study.models:counting"
    assert gear.seed_input is None and user.seed_input is None
    for model in (gear, user):
        assert pickle.loads(pickle.dumps(model)) == model  # sent to the Dask workers


def test_a_batch_evaluates_through_the_protocol_with_invalid_samples_flagged():
    gear = model_for(parse_study(GEAR))
    result = gear.evaluate({"Ra": np.array([0.4, 3.2]), "meshing_count": np.array([0.0, 1.5e8])})
    assert isinstance(result, Evaluation) and result.outputs["vibration_max"].shape == (2,)
    assert result.outputs["mesh_stiffness"].shape[0] == 2 and len(result.invalid) == 2
    assert result.invalid[0] == "" and "mesh in tension" in result.invalid[1]  # the linear mesh, worn and rough
    user = model_for(parse_study(user_study_text(outputs='["y", "z"]')))
    out = user.evaluate({"x1": np.array([0.5, 1.0]), "x2": np.array([1.0, 2.0])})
    np.testing.assert_allclose(out.outputs["y"], [2.0, 4.0])
    assert out.invalid == ["", ""]


def test_the_entry_point_is_imported_only_when_it_evaluates(tmp_path, monkeypatch):
    marker = tmp_path / "imported"
    monkeypatch.setenv("GEARUQ_TEST_IMPORTED", str(marker))
    sys.modules.pop("tests.study.evil_import", None)
    model = EntryPointModel("tests.study.evil_import:model", ("y",))
    model.warm()
    assert not marker.exists()  # made, pickled, warmed: not imported
    np.testing.assert_allclose(model.evaluate({"x1": np.array([0.25])}).outputs["y"], [0.25])
    assert marker.exists()
    sys.modules.pop("tests.study.evil_import", None)


def test_execution_and_the_archive_know_only_the_protocol():
    for name in ("execute.py", "schedulers.py", "archive.py"):
        text = (ROOT / "gearuq" / "study" / name).read_text()
        for word in ("physics", "is_gear", "entry", "evaluate_chain", "GearChainModel", "EntryPointModel"):
            assert word not in text, f"{name} mentions {word!r}"
