"""Study files: every committed study validates; bad ones give every problem with key, reason and allowed values."""

import pathlib

import pytest

from gearuq.study.errors import StudyError
from gearuq.study.schema import load_study, parse_study

ROOT = pathlib.Path(__file__).resolve().parents[2]

BASE = """
[study]
name = "t"
design = "sobol"
samples = 64
seed = 1
[inputs.D]
distribution = "uniform"
bounds = [1.4, 1.6]
[inputs.torque]
distribution = "truncnorm"
mean = 50.0
std = 5.0
bounds = [35.0, 65.0]
[outputs]
names = ["vibration_max"]
"""


def problems(text):
    with pytest.raises(StudyError) as err:
        parse_study(text, "s.toml")
    return err.value


@pytest.mark.parametrize("name", ["sobol", "sobol_box", "sobol_inputs", "sobol_ra", "paper"])
def test_committed_studies_validate(name):
    study = load_study(ROOT / "studies" / f"{name}.toml")
    assert study.name == name
    # the main job and its box variant: the first round of N = 1024 without second order, rounds up to N = 4096
    expected = {"sobol": 5120, "sobol_box": 5120, "sobol_inputs": 10240, "sobol_ra": 8192, "paper": 16}[name]
    assert study.n_evaluations == expected


def test_main_study_groups_and_factors():
    s = load_study(ROOT / "studies" / "sobol.toml")
    assert s.factors == ("roughness", "load", "wear")
    assert s.groups == ("roughness", "roughness", "roughness", "load", "wear")  # Ra, then D and G from it
    assert s.factor_inputs == {"roughness": ["Ra", "D", "G"], "load": ["torque"], "wear": ["meshing_count"]}
    assert s.joints["roughness"].kind == "table2" and [i.name for i in s.inputs if i.latent] == ["Ra"]
    assert s.model.fixed == {"contact_loss": True} and not s.second_order
    assert s.analysis.has_budget and s.analysis.max_evaluations == 10240 and s.analysis.target_halfwidth == 0.05
    box = load_study(ROOT / "studies" / "sobol_box.toml")
    assert box.groups == ("roughness", "roughness", "load", "wear") and not box.joints
    assert load_study(ROOT / "studies" / "sobol_inputs.toml").factors == ("D", "G", "torque", "meshing_count")


def test_hash_ignores_comments_and_whitespace():
    a = parse_study(BASE)
    b = parse_study("# a comment\n" + BASE.replace('name = "t"', 'name   =   "t"   # same'))
    c = parse_study(BASE.replace("seed = 1", "seed = 2"))
    assert a.sha256 == b.sha256 != c.sha256


def test_invalid_toml_reports_line_and_column():
    text = BASE + "\nthis is not toml\n"
    line = text.splitlines().index("this is not toml") + 1
    err = problems(text)
    assert f"is not valid TOML: line {line}, column 6: Expected '=' after a key" in str(err)


def test_every_problem_at_once_with_keys_and_suggestions():
    text = BASE.replace('design = "sobol"', 'design = "sobl"').replace("samples = 64", "samples = 100") \
        .replace("[outputs]", "[outputs]\nnams = 1")
    text = text.replace("[inputs.D]", "[inputs.D]\nbounds_ = 1\n")
    err = problems(text)
    msg = str(err)
    assert ("[study.design] 'sobl' is not allowed; did you mean 'sobol'? (allowed: one of 'sobol', 'grid', 'lhs', "
            "'morris', 'mc')") in msg
    assert "[inputs.D.bounds_] unknown key; did you mean 'bounds'?" in msg
    assert "[outputs.nams] unknown key; did you mean 'names'?" in msg
    assert msg.startswith("s.toml: ")
    assert "see docs/study-file.md" in msg


def test_sobol_needs_a_power_of_two():
    err = problems(BASE.replace("samples = 64", "samples = 100"))
    assert "[study.samples] 100 is not a power of two" in str(err) and "e.g. 64 or 128" in str(err)


def test_max_evaluations_refuses_big_studies():
    err = problems(BASE.replace("samples = 64", "samples = 65536") + "[execution]\nmax_evaluations = 1000\n")
    assert "[execution.max_evaluations] the study needs 262144 evaluations" in str(err)


@pytest.mark.parametrize(
    "change, fragment",
    [
        (('[inputs.D]', '[inputs.module]'), "'module' cannot be sampled: gear geometry"),
        (('[inputs.D]', '[inputs.contact_mode]'), "'contact_mode' cannot be sampled: model settings are fixed"),
        (('[inputs.D]', '[inputs.torqe]'), "[inputs.torqe] unknown model parameter; did you mean 'torque'?"),
        (('bounds = [1.4, 1.6]', 'bounds = [1.6, 1.4]'), "[inputs.D.bounds] low must be below high"),
        (('bounds = [1.4, 1.6]', 'bounds = [1.4, 2.1]'), "leaves the physical range of D; allowed: 1 < D < 2"),
        (('bounds = [1.4, 1.6]', 'bounds = [1.4, 2.0]'), "leaves the physical range of D; allowed: 1 < D < 2"),
        (('[inputs.D]\ndistribution = "uniform"\nbounds = [1.4, 1.6]',
          '[inputs.meshing_count]\ndistribution = "uniform"\nbounds = [-1e6, 1e8]'),
         "leaves the physical range of meshing_count; allowed: meshing_count >= 0"),
        (('bounds = [1.4, 1.6]', 'bounds = [1.4, nan]'), "[inputs.D.bounds[1]] must be finite; got nan"),
        (('bounds = [1.4, 1.6]', 'bounds = [1.4, inf]'), "must be finite; got inf"),
        (('distribution = "truncnorm"\nmean = 50.0\nstd = 5.0\nbounds = [35.0, 65.0]',
          'distribution = "normal"\nmean = 50.0\nstd = 5.0'),
         "the support of normal(mean=50, std=5) leaves the physical range of torque; allowed: torque > 0; truncate"),
        (('std = 5.0', 'std = -5.0'), "[inputs.torque.std] must be > 0"),
        (('samples = 64', 'samples = 0'), "[study.samples] must be 1 to"),
        (('samples = 64', 'samples = -8'), "[study.samples] must be 1 to"),
        (('samples = 64', 'samples = "64"'), "[study.samples] must be an integer; got '64'"),
        (('samples = 64', 'samples = true'), "[study.samples] must be an integer; got True"),
        (('seed = 1', ''), "[study.seed] missing"),
        (('name = "t"', 'name = "../evil"'), "cannot be used as an archive name"),
        (('name = "t"', 'name = "a/b"'), "cannot be used as an archive name"),
        (('[outputs]\nnames = ["vibration_max"]', '[outputs]\nnames = ["vibration_mx"]'),
         "'vibration_mx' is not an output of the gear chain; did you mean 'vibration_max'?"),
    ],
)
def test_bad_values_name_key_and_allowed(change, fragment):
    text = BASE.replace(*change)
    assert text != BASE
    assert fragment in str(problems(text))


def test_ra_with_d_or_g_is_refused():
    text = BASE + '[inputs.Ra]\ndistribution = "uniform"\nbounds = [0.4, 3.2]\n'
    assert "sampling Ra together with D or G counts the roughness twice" in str(problems(text))


def test_ra_outside_table2_is_refused_unless_extrapolating():
    text = BASE.replace("[inputs.D]", "[inputs.Ra]").replace("bounds = [1.4, 1.6]", "bounds = [0.4, 6.3]")
    assert "leaves the physical range of Ra" in str(problems(text))
    ok = parse_study(text.replace("[outputs]", "[model]\nra_extrapolation = true\n[outputs]"))
    assert ok.inputs[0].name == "Ra"


def test_units_convert_only_to_the_parameters_unit():
    s = parse_study(BASE.replace("[inputs.torque]", "[inputs.hardness]\ndistribution = \"uniform\"\n"
                                                     "bounds = [3.0, 6.0]\nunits = \"GPa\"\n[inputs.torque]"))
    h = next(i for i in s.inputs if i.name == "hardness")
    assert h.distribution.params["bounds"] == [3.0e9, 6.0e9]
    err = problems(BASE.replace("[inputs.torque]", "[inputs.hardness]\ndistribution = \"uniform\"\n"
                                                    "bounds = [3.0, 6.0]\nunits = \"mm\"\n[inputs.torque]"))
    assert "[inputs.hardness.units] 'mm' does not convert to hardness's unit 'Pa'" in str(err)


def test_fixed_values_under_model_are_checked():
    err = problems(BASE.replace("[outputs]", "[model]\nmodule = -1.0\nteeth_pinion = 24.5\nbad_key = 1\n[outputs]"))
    msg = str(err)
    assert "[model.module]" in msg and "[model.teeth_pinion] must be an integer" in msg
    assert "[model.bad_key] unknown model parameter" in msg


def test_grid_design_takes_values():
    s = parse_study('[study]\nname = "g"\ndesign = "grid"\n[inputs.Ra]\nvalues = [0.4, 3.2]\n'
                    '[inputs.torque]\nbounds = [40.0, 60.0]\nlevels = 3\n[outputs]\nnames = ["vibration_max"]\n')
    assert s.n_evaluations == 6
    assert s.inputs[1].values == (40.0, 50.0, 60.0)
    err = problems('[study]\nname = "g"\ndesign = "grid"\n[inputs.Ra]\ndistribution = "uniform"\n'
                   'bounds = [0.4, 3.2]\n[outputs]\nnames = ["vibration_max"]\n')
    assert "design 'grid' needs the levels of every input" in str(err)


def test_empty_and_missing_sections():
    err = problems("")
    msg = str(err)
    for key in ("[study] missing section", "[inputs] missing section", "[outputs] missing section"):
        assert key in msg


def test_user_model_entry_and_options():
    s = parse_study('[study]\nname = "u"\ndesign = "mc"\nsamples = 10\nseed = 3\n[model]\n'
                    'entry = "mypkg.models:ishigami"\n[model.options]\na = 7.0\n[inputs.x1]\n'
                    'distribution = "uniform"\nbounds = [-3.14, 3.14]\n[outputs]\nnames = ["y"]\n')
    assert s.model.entry == "mypkg.models:ishigami" and s.model.options == {"a": 7.0}
    err = problems('[study]\nname = "u"\ndesign = "mc"\nsamples = 10\nseed = 3\n[model]\n'
                   'entry = "import os; os.system(1)"\n[inputs.x1]\ndistribution = "uniform"\n'
                   'bounds = [0, 1]\n[outputs]\nnames = ["y"]\n')
    assert "[model.entry] 'import os; os.system(1)' is not an entry point" in str(err)


def test_binary_garbage_and_missing_files(tmp_path):
    bad = tmp_path / "bin.toml"
    bad.write_bytes(b"\xff\xfe\x00garbage\x81")
    with pytest.raises(StudyError, match="is not UTF-8 text"):
        load_study(bad)
    with pytest.raises(StudyError, match="file not found"):
        load_study(tmp_path / "missing.toml")


def test_grid_with_a_constant_input():
    s = parse_study('[study]\nname = "g"\ndesign = "grid"\n[inputs.Ra]\nvalues = [0.4, 3.2]\n[inputs.hardness]\n'
                    'distribution = "constant"\nvalue = 5e9\n[outputs]\nnames = ["vibration_max"]\n')
    assert s.n_evaluations == 2


def test_fixed_ra_is_checked_and_not_mixed_with_sampled_roughness():
    grid = '[study]\nname = "g"\ndesign = "grid"\n[inputs.torque]\nvalues = [40.0]\n[outputs]\nnames = ["y"]\n'
    grid = grid.replace('names = ["y"]', 'names = ["vibration_max"]')
    err = problems(grid.replace("[outputs]", "[model]\nRa = 5.0\n[outputs]"))
    assert "[model.Ra] 5.0 um is outside Table 2's 0.4 to 3.2 um" in str(err) and "ra_extrapolation" in str(err)
    assert parse_study(grid.replace("[outputs]", "[model]\nRa = 5.0\nra_extrapolation = true\n[outputs]"))
    err = problems(grid.replace("[inputs.torque]\nvalues = [40.0]", "[inputs.Ra]\nvalues = [0.4, 1.6]")
                   .replace("[outputs]", "[model]\nD = 1.5\n[outputs]"))
    assert "Ra is sampled while D or G is fixed under [model]" in str(err)


def test_the_spec_dataclasses_hold_exactly_their_sections_keys():
    import dataclasses

    from gearuq.study.schema import AnalysisSpec, ExecutionSpec
    from gearuq.study.schema.keys import section

    for cls, name in ((ExecutionSpec, "execution"), (AnalysisSpec, "analysis")):
        assert [f.name for f in dataclasses.fields(cls)] == list(section(name).key_names), name
    s = parse_study(BASE)
    assert s.execution == ExecutionSpec("local", None, 256, 200_000)
    assert s.analysis == AnalysisSpec(0.95, 1000, "drop", True)


def test_a_new_key_is_one_row_of_the_key_table(monkeypatch):
    """One row makes a key known, type-checked with the usual messages, documented and in the JSON Schema."""
    import dataclasses

    from gearuq.study.schema import keys, parse, render

    # (an example key that does not exist; target_halfwidth, the original example, is a real key now)
    row = keys.Key("analysis", "example_tolerance", keys.Number(0.0, 1.0, lo_open=True, hi_open=True, example="0.05"),
                   None, "largest acceptable half-width of any index interval", default_doc="none")
    sections = tuple(dataclasses.replace(s, keys=s.keys + (row,)) if s.name == "analysis" else s
                     for s in keys.SECTIONS)
    monkeypatch.setattr(parse, "SECTIONS", sections)
    monkeypatch.setattr(render, "SECTIONS", sections)
    assert parse_study(BASE + "[analysis]\nexample_tolerance = 0.05\n")  # known: no 'unknown key'
    msg = str(problems(BASE + "[analysis]\nexample_tolerance = 2\n"))
    assert "[analysis.example_tolerance] must be between 0 and 1 (exclusive); got 2; allowed: e.g. 0.05" in msg
    msg = str(problems(BASE + "[analysis]\nexample_toleranc = 0.05\n"))
    assert "[analysis.example_toleranc] unknown key; did you mean 'example_tolerance'?" in msg
    assert "| `example_tolerance` | number | none | strictly between 0 and 1 |" in render.markdown_tables()
    prop = render.json_schema()["properties"]["analysis"]["properties"]["example_tolerance"]
    assert prop["exclusiveMinimum"] == 0.0 and prop["exclusiveMaximum"] == 1.0
