"""The documents in docs/ stay true to the code.

* docs/model-reference.md embeds exactly the tables of ``gearuq params --markdown``, and each of their rows
  matches the parameter table and the outputs of the code;
* docs/study-file.md embeds the key tables the schema's key table generates, documents every key, design,
  distribution, failure policy and unit that the schema accepts, and each of its complete examples validates
  (also against docs/study-file.schema.json, the generated JSON Schema);
* docs/archive-format.md lists exactly the dimensions, variables and attributes of real archives;
* docs/tutorial.md runs as a new user would run it (tests/test_tutorial.py);
* every command's --help has an example, and the links between the documents resolve.
"""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from gearuq.cli import COMMANDS, _markdown_tables, main
from gearuq.physics.chain import OUTPUTS, SERIES
from gearuq.physics.params import PRESETS, parameter_table
from gearuq.study import schema
from gearuq.study.distributions import DISTRIBUTIONS
from gearuq.study.errors import StudyError
from gearuq.study.schema.render import json_schema_text, markdown_table
from gearuq.study.status import FLAG_MEANINGS

from . import _timing

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
GROUP_TITLES = {"Gear pair": "pair", "Model settings": "settings", "Per-sample parameters": "sample"}


def read(name: str) -> str:
    return (DOCS / name).read_text(encoding="utf-8")


def between(text: str, marker: str) -> str:
    begin, end = f"<!-- {marker}:begin -->", f"<!-- {marker}:end -->"
    assert text.count(begin) == 1 and text.count(end) == 1, f"markers {begin} / {end} must appear once each"
    return text.split(begin, 1)[1].split(end, 1)[0]


def cells(line: str) -> list[str]:
    """The cells of a Markdown table row, split on unescaped pipes, with escaped pipes restored."""
    parts = re.split(r"(?<!\\)\|", line.strip())
    assert parts[0] == "" and parts[-1] == "", f"not a table row: {line!r}"
    return [c.strip().replace("\\|", "|") for c in parts[1:-1]]


def unquote(cell: str) -> str:
    return cell[1:-1] if cell.startswith("`") and cell.endswith("`") else cell


def code_blocks(text: str, *languages: str) -> list[tuple[str, str]]:
    """(language, body) of every fenced block in one of ``languages``, in document order."""
    pattern = r"^```(" + "|".join(languages) + r")\n(.*?)^```"
    return [(m.group(1), m.group(2)) for m in re.finditer(pattern, text, flags=re.S | re.M)]


def sections(text: str, level: str = "## ") -> dict[str, str]:
    """Heading text -> body, for the headings of one level."""
    out: dict[str, str] = {}
    current = None
    for line in text.splitlines():
        if line.startswith(level) and not line.startswith(level + "#"):
            current = line[len(level):].strip()
            out[current] = ""
        elif current is not None:
            out[current] += line + "\n"
    return out


def first_cell_names(body: str) -> list[str]:
    """Backticked names in the first cell of the table rows that start with a backticked name."""
    names: list[str] = []
    for line in body.splitlines():
        if line.startswith("| `"):
            names += re.findall(r"`([^`]+)`", cells(line)[0])
    return names


# ----------------------------------------------------------------------------------------------------------------
# docs/model-reference.md


def test_model_reference_embeds_the_generated_tables():
    text = read("model-reference.md")
    for marker, outputs in (("params", False), ("outputs", True)):
        embedded = between(text, marker).strip("\n")
        generated = _markdown_tables(outputs).strip("\n")
        if embedded != generated:
            import difflib

            diff = "\n".join(difflib.unified_diff(generated.splitlines(), embedded.splitlines(), "generated",
                                                  "docs/model-reference.md", lineterm="", n=0))
            pytest.fail(f"the {marker} tables of docs/model-reference.md differ from `python -m gearuq params "
                        f"{'--outputs ' if outputs else ''}--markdown`; paste its output between the markers:\n{diff}")
    assert "python -m gearuq params --markdown" in text and "python -m gearuq params --outputs --markdown" in text


def _default_matches(cell: str, default) -> bool:
    if default is None:
        return cell == "-"
    if isinstance(default, bool):
        return cell == str(default)
    if isinstance(default, int):
        return cell.lstrip("-").isdigit() and int(cell) == default
    if isinstance(default, float):
        try:
            return math.isclose(float(cell), default, rel_tol=1e-5, abs_tol=0.0)
        except ValueError:
            return False
    return cell == str(default)


def test_model_reference_parameter_rows_match_the_code():
    block = between(read("model-reference.md"), "params")
    expected = {r.name: r for r in parameter_table()}
    seen: dict[str, int] = {}
    group = None
    problems = []
    for line in block.splitlines():
        title = re.match(r"^\*\*(.+?)\*\*", line)
        if title:
            group = next((g for t, g in GROUP_TITLES.items() if title.group(1).startswith(t)), None)
            assert group is not None, f"unknown table title {title.group(1)!r}"
            continue
        if not line.startswith("| `"):
            continue
        name, symbol, unit, default, rng, source, meaning = cells(line)
        name = unquote(name)
        seen[name] = seen.get(name, 0) + 1
        r = expected.get(name)
        if r is None:
            problems.append(f"{name}: documented, but not a parameter of the code")
            continue
        checks = {"group (table)": (group, r.group), "symbol": (symbol, r.symbol), "unit": (unit, r.unit),
                  "valid range": (rng, r.range_text()), "source": (source, r.source),
                  "meaning": (meaning, r.description)}
        for column, (doc, code) in checks.items():
            if doc != code:
                problems.append(f"{name}, column {column}: docs {doc!r}, code {code!r}")
        if not _default_matches(default, r.default):
            problems.append(f"{name}, column default: docs {default!r}, code {r.default!r}")
    problems += [f"{n}: listed {k} times" for n, k in seen.items() if k > 1]
    problems += [f"{n}: a parameter of the code missing from the docs" for n in expected if n not in seen]
    assert not problems, "\n".join(problems)


def test_model_reference_output_rows_match_the_code():
    block = between(read("model-reference.md"), "outputs")
    seen = []
    problems = []
    for line in block.splitlines():
        if not line.startswith("| `"):
            continue
        name, unit, dims, definition = cells(line)
        name = unquote(name)
        seen.append(name)
        o = OUTPUTS.get(name)
        if o is None:
            problems.append(f"{name}: documented, but not an output of the code")
            continue
        long_name = o.long_name + (f" (series `{o.series}`)" if o.series else "")
        for column, (doc, code) in {"unit": (unit, o.unit), "dimensions": (dims, ", ".join(("sample",) + o.dims)),
                                    "definition": (definition, long_name)}.items():
            if doc != code:
                problems.append(f"{name}, column {column}: docs {doc!r}, code {code!r}")
    problems += [f"{n}: an output of the code missing from the docs" for n in OUTPUTS if n not in seen]
    problems += [f"{n}: listed more than once" for n in set(seen) if seen.count(n) > 1]
    assert not problems, "\n".join(problems)


# ----------------------------------------------------------------------------------------------------------------
# docs/study-file.md


def test_study_file_reference_embeds_the_generated_key_tables():
    text = read("study-file.md")
    for section in schema.SECTIONS:
        embedded = between(text, f"keys:{section.name}").strip("\n")
        generated = markdown_table(section).strip("\n")
        if embedded != generated:
            import difflib

            diff = "\n".join(difflib.unified_diff(generated.splitlines(), embedded.splitlines(), "generated",
                                                  "docs/study-file.md", lineterm="", n=0))
            pytest.fail(f"the [{section.name}] key table of docs/study-file.md differs from the key table of the code; "
                        f"paste the block of `python -m gearuq schema --markdown` between its markers:\n{diff}")


def test_the_json_schema_for_editors_is_the_generated_one():
    committed = (DOCS / "study-file.schema.json").read_text(encoding="utf-8")
    assert committed == json_schema_text(), "docs/study-file.schema.json is stale: python -m gearuq schema > " \
                                            "docs/study-file.schema.json"


def _study_documents() -> list[tuple[str, dict]]:
    docs = [(p.name, tomllib.loads(p.read_text())) for p in sorted((ROOT / "studies").glob("*.toml"))]
    docs += [(f"study-file.md example {j}", tomllib.loads(body))
             for j, (_, body) in enumerate(code_blocks(read("study-file.md"), "toml")) if "[study]" in body]
    return docs


def test_studies_and_examples_pass_the_json_schema_and_broken_ones_do_not():
    import jsonschema

    validator = jsonschema.Draft202012Validator(json.loads(json_schema_text()))
    docs = _study_documents()
    assert len(docs) >= 8
    for name, doc in docs:
        errors = [e.message for e in validator.iter_errors(doc)]
        assert not errors, (name, errors)
    base = tomllib.loads((ROOT / "studies" / "sobol.toml").read_text())
    broken = [("study", "nam", "x"), ("study", "samples", "64"), ("study", "design", "sobl"),
              ("execution", "chunk_size", 0), ("analysis", "confidence_level", 1.0), ("model", "module", -1.0),
              ("model", "contact_mode", "glued"), ("outputs", "series", ["times"])]
    for section, key, value in broken:
        doc = json.loads(json.dumps(base))
        doc.setdefault(section, {})[key] = value
        assert list(validator.iter_errors(doc)), (section, key, value)
        with pytest.raises(StudyError):  # gearuq's own checks refuse it too
            schema.parse_study(tomli_w_dumps(doc))
    doc = json.loads(json.dumps(base))
    next(iter(doc["inputs"].values()))["bounds_"] = [1.4, 1.6]  # a misspelt key of an input (the main study's Ra)
    assert list(validator.iter_errors(doc))
    doc = json.loads(json.dumps(base))
    doc["groups"]["roughness"]["D_scater"] = 0.01  # and of a group's joint distribution
    assert list(validator.iter_errors(doc))


def tomli_w_dumps(doc: dict) -> str:
    import tomli_w

    return tomli_w.dumps(doc)


def test_study_file_reference_documents_every_key_and_choice():
    text = read("study-file.md")
    missing = []
    keys = {s.name: s.key_names for s in schema.SECTIONS}
    for kind, names in [("[study] key", keys["study"]),
                        ("[inputs.NAME] key", keys["inputs"]), ("[outputs] key", keys["outputs"]),
                        ("[execution] key", keys["execution"]), ("[analysis] key", keys["analysis"]),
                        ("[model] key", keys["model"]), ("distribution", tuple(DISTRIBUTIONS)),
                        ("design", schema.DESIGNS), ("on_failure choice", schema.ON_FAILURE),
                        ("scheduler", schema.SCHEDULER_WORDS), ("series", SERIES), ("preset", tuple(PRESETS))]:
        missing += [f"{kind} {n!r}" for n in names if f"`{n}`" not in text]
    for unit, spellings in schema.UNIT_CONVERSIONS.items():
        missing += [f"unit {s!r} (of parameter unit {unit!r})" for s in [unit, *spellings] if f"`{s}`" not in text]
    assert not missing, "not documented in docs/study-file.md: " + ", ".join(missing)
    # error messages point at "[section]": every section has a heading of its own
    headings = [line[3:] for line in text.splitlines() if line.startswith("## ")]
    for section in schema.SECTIONS:
        name = section.name
        assert any(h.startswith(f"[{name}]") or h.startswith(f"[{name}.") for h in headings), name


def test_study_file_distribution_rows_list_exactly_their_keys():
    text = read("study-file.md")
    rows = {unquote(cells(line)[0]): cells(line) for line in text.splitlines()
            if line.startswith("| `") and unquote(cells(line)[0]) in DISTRIBUTIONS and len(cells(line)) == 4}
    assert set(rows) == set(DISTRIBUTIONS), f"distribution table rows: {sorted(rows)}"
    for kind, spec in DISTRIBUTIONS.items():
        documented = set(re.findall(r"`([a-z_]+)`", rows[kind][1]))
        assert documented == set(spec["required"]) | set(spec["optional"]), kind


def _factor(text: str) -> float:
    return math.pi / 180.0 if text == "pi/180" else float(text)


def test_study_file_unit_table_matches_the_conversions_and_parameters():
    text = read("study-file.md")
    body = text.split("**Units.**", 1)[1].split("**Groups.**", 1)[0]
    per_sample = [r for r in parameter_table() if r.per_sample]
    seen = set()
    for line in body.splitlines():
        if not line.startswith("| `"):
            continue
        unit_cell, params_cell, spellings_cell = cells(line)
        unit = unquote(unit_cell)
        seen.add(unit)
        assert unit in schema.UNIT_CONVERSIONS, unit
        documented = {s: _factor(f) for s, f in re.findall(r"`([^`]+)` \(([^)]+)\)", spellings_cell)}
        code = schema.UNIT_CONVERSIONS[unit]
        assert set(documented) == set(code), f"unit {unit}: docs {sorted(documented)}, code {sorted(code)}"
        for s, f in code.items():
            assert math.isclose(documented[s], f, rel_tol=1e-12), f"unit {unit}: {s} factor {documented[s]} vs {f}"
        names = set(re.findall(r"`([A-Za-z_]+)`", params_cell))
        assert names == {r.name for r in per_sample if r.unit == unit}, f"parameters of unit {unit}"
    assert {r.unit for r in per_sample} <= seen, "a per-sample parameter unit has no row in the unit table"


def test_study_file_examples_validate(tmp_path, capsys):
    blocks = [body for _, body in code_blocks(read("study-file.md"), "toml")]
    assert blocks
    designs = set()
    names = []
    for j, body in enumerate(blocks):
        content = tomllib.loads(body)  # every TOML snippet is valid TOML
        if "study" not in content:
            continue
        path = tmp_path / f"example_{j}.toml"
        path.write_text(body)
        status = main(["validate", str(path)])
        assert status == 0, f"example {j} ({content['study'].get('name')}) does not validate:\n" \
                            f"{capsys.readouterr().err}\n{body}"
        designs.add(content["study"]["design"])
        names.append(content["study"]["name"])
    assert designs == set(schema.DESIGNS), f"complete examples cover {sorted(designs)}"
    assert len(names) == len(set(names)), "two examples share a study name"


# ----------------------------------------------------------------------------------------------------------------
# docs/archive-format.md

ARCHIVE_BASE = """\
[study]
name = "{name}"
design = "{design}"
{samples}
seed = 3
{extra}

[model]
contact_loss = true

{inputs}

[outputs]
names = {outputs}
{series}

[execution]
scheduler = "synchronous"
chunk_size = 16

[analysis]
resamples = 50
"""

RANDOM_INPUTS = """\
[inputs.D]
distribution = "uniform"
bounds = [1.40, 1.60]
group = "roughness"

[inputs.G]
distribution = "loguniform"
bounds = [3.0e-12, 1.1e-11]
group = "roughness"

[inputs.torque]
distribution = "truncnorm"
mean = 50.0
std = 5.0
bounds = [35.0, 65.0]

[inputs.meshing_count]
distribution = "constant"
value = 1.0e8
"""

GRID_INPUTS = """\
[inputs.Ra]
values = [0.4, 3.2]
group = "roughness"

[inputs.meshing_count]
values = [1.0e8]
"""


@pytest.fixture(scope="module")
def archives(tmp_path_factory):
    """Small real archives of every design, with every kind of output, one of them extended."""
    import xarray as xr

    from gearuq.study.run import execute_study

    tmp = tmp_path_factory.mktemp("archives")
    scalar = '["vibration_max", "wear_depth_max", "imf_centre_frequency", "sideband_amplitude"]'
    studies = {
        "sobol": dict(design="sobol", samples="samples = 8", extra="second_order = true", inputs=RANDOM_INPUTS,
                      outputs=scalar, series=""),
        "morris": dict(design="morris", samples="samples = 4", extra="", inputs=RANDOM_INPUTS,
                       outputs='["vibration_max"]', series=""),
        "lhs": dict(design="lhs", samples="samples = 8", extra="", inputs=RANDOM_INPUTS,
                    outputs='["vibration_max"]', series=""),
        "grid": dict(design="grid", samples="", extra="", inputs=GRID_INPUTS,
                     outputs='["vibration_max", "mesh_harmonic_amplitude"]',
                     series='series = ["time", "spectrum", "wear", "modes", "tvms"]'),
    }
    out = {}
    for name, fields in studies.items():
        path = tmp / f"{name}.toml"
        path.write_text(ARCHIVE_BASE.format(name=name, **fields))
        execute_study(path, out=tmp / "res", quiet=True)
        if name == "sobol":
            execute_study(path, out=tmp / "res", quiet=True, extend=True)
        out[name] = xr.open_zarr(tmp / "res" / f"{name}.zarr", consolidated=False)
    return out


@pytest.mark.slow
def test_archive_format_lists_exactly_what_real_archives_hold(archives):
    doc = sections(read("archive-format.md"))
    dims_doc = set(first_cell_names(doc["Dimensions"]))
    vars_doc = set(first_cell_names(doc["Variables"]))
    var_attrs_doc = set(first_cell_names(doc["Variable attributes"]))
    attrs_doc = set(first_cell_names(doc["Global attributes"]))
    assert "*each input*" in doc["Variables"] and "*each output*" in doc["Variables"]

    dims, variables, var_attrs, attrs = set(), set(), set(), set()
    generic = set()  # inputs and outputs: documented by their generic rows
    for ds in archives.values():
        dims |= set(ds.sizes)
        variables |= set(ds.variables) - set(ds.sizes)
        for v in ds.variables.values():
            var_attrs |= set(v.attrs)
        attrs |= set(ds.attrs)
        generic |= set(ds.attrs["inputs"]) | set(ds.attrs["outputs"])
    problems = []
    problems += [f"dimension {d!r} is documented but in no archive" for d in sorted(dims_doc - dims)]
    problems += [f"dimension {d!r} of an archive is not documented" for d in sorted(dims - dims_doc)]
    problems += [f"variable {v!r} is documented but in no archive" for v in sorted(vars_doc - variables)]
    problems += [f"variable {v!r} of an archive is not documented" for v in sorted(variables - vars_doc - generic)]
    problems += [f"variable attribute {a!r} is documented but on no variable"
                 for a in sorted(var_attrs_doc - var_attrs)]
    problems += [f"variable attribute {a!r} is not documented" for a in sorted(var_attrs - var_attrs_doc)]
    problems += [f"global attribute {a!r} is documented but in no archive" for a in sorted(attrs_doc - attrs)]
    problems += [f"global attribute {a!r} of an archive is not documented" for a in sorted(attrs - attrs_doc)]
    assert not problems, "\n".join(problems)

    text = read("archive-format.md")
    assert f"flag_meanings = \"{FLAG_MEANINGS}\"" in text.replace("\n", " ")
    sobol = archives["sobol"]
    assert sobol.attrs["samples"] == 16 and sobol.attrs["extensions"][0]["to"] == sobol.sizes["sample"]
    assert list(sobol["status"].attrs["flag_values"]) == [0, 1, 2, 3]
    for name in ("model_parameters", "model_options", "versions"):  # documented as dicts
        assert isinstance(sobol.attrs[name], dict), name
    assert "numpy" in sobol.attrs["versions"] and sobol.attrs["model_parameters"]["preset"] == "paper"


@pytest.mark.slow
def test_archive_format_reading_examples_run(archives, tmp_path):
    """The xarray and zarr-python snippets of docs/archive-format.md, on a real archive at their path."""
    source = Path(archives["sobol"].encoding["source"])
    (tmp_path / "results").mkdir()
    shutil.copytree(source, tmp_path / "results" / "sobol.zarr")
    blocks = [body for _, body in code_blocks(read("archive-format.md"), "python")]
    assert len(blocks) >= 2
    for body in blocks:
        r = subprocess.run([sys.executable, "-c", body], cwd=tmp_path, capture_output=True, text=True,
                           timeout=_timing.bound(80))
        assert r.returncode == 0, f"{body}\n{r.stderr}"


# ----------------------------------------------------------------------------------------------------------------
# the CLI and the links


def test_every_command_help_has_an_example(capsys):
    for cmd in COMMANDS:
        with pytest.raises(SystemExit) as exit_info:
            main([cmd, "--help"])
        assert exit_info.value.code == 0, cmd
        assert "example:" in capsys.readouterr().out, f"`gearuq {cmd} --help` has no example"


def test_the_tutorial_uses_every_command():
    text = read("tutorial.md")
    for cmd in COMMANDS:
        assert f"python -m gearuq {cmd}" in text, cmd


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation but '-' and '_' removed, spaces to '-'."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def test_links_between_the_documents_resolve():
    index = read("README.md")
    for name in ("tutorial.md", "study-file.md", "model-reference.md", "archive-format.md"):
        assert f"]({name})" in index, f"docs/README.md does not link {name}"
    anchors = {p.name: {_slug(h.lstrip("#")) for h in re.findall(r"^#{1,6} .*$", p.read_text(), flags=re.M)}
               for p in DOCS.glob("*.md")}
    bad = []
    for p in DOCS.glob("*.md"):
        text = re.sub(r"^```.*?^```", "", p.read_text(), flags=re.S | re.M)
        for target in re.findall(r"\]\(([^)\s]+)\)", text):
            if re.match(r"^[a-z]+://", target):
                continue
            file, _, anchor = target.partition("#")
            file = file or p.name
            if file not in anchors:
                if not ((DOCS / file).is_file() and not anchor):  # a linked file that is not Markdown
                    bad.append(f"{p.name}: link to {target} (no such document)")
            elif anchor and anchor not in anchors[file]:
                bad.append(f"{p.name}: link to {target} (no such heading)")
    assert not bad, "\n".join(bad)
