"""Property-based tests: malformed and hostile study files give exit status 2, a message naming the key (or
the line and column), never a traceback, never a partial archive. Plus a fixed corpus of the nastiest cases."""

import copy
import math
import pathlib
import tomllib
from collections import Counter

import pytest
import tomli_w
from hypothesis import given, settings
from hypothesis import strategies as st

from gearuq.cli import main

ROOT = pathlib.Path(__file__).resolve().parents[2]
CORPUS = sorted((pathlib.Path(__file__).parent / "corpus").iterdir())
BASE = tomllib.loads((ROOT / "studies" / "sobol.toml").read_text())
BASE["execution"]["scheduler"] = "synchronous"

scalars = st.one_of(
    st.none(), st.booleans(), st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
    st.sampled_from(["sobol", "grid", "uniform", "normal", "roughness", "../x", "a/b", "local", "tcp://", ""]),
)
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                       st.dictionaries(st.text(max_size=8), inner, max_size=3)),
                      max_leaves=6)


def paths(d, prefix=()):
    for k, v in d.items():
        yield prefix + (k,)
        if isinstance(v, dict):
            yield from paths(v, prefix + (k,))


@st.composite
def mutated_studies(draw):
    doc = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 4))):
        all_paths = list(paths(doc))
        if not all_paths:
            break
        path = draw(st.sampled_from(all_paths))
        parent = doc
        for k in path[:-1]:
            parent = parent[k]
        action = draw(st.sampled_from(["delete", "replace", "unknown", "nan", "invert", "samples"]))
        if action == "delete":
            del parent[path[-1]]
        elif action == "replace":
            parent[path[-1]] = draw(values)
        elif action == "unknown":
            parent[draw(st.text(min_size=1, max_size=10))] = draw(scalars)
        elif action == "nan":
            parent[path[-1]] = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
        elif action == "invert" and isinstance(parent[path[-1]], list) and len(parent[path[-1]]) == 2:
            parent[path[-1]] = parent[path[-1]][::-1]
        elif action == "samples" and isinstance(doc.get("study"), dict):
            doc["study"]["samples"] = draw(st.sampled_from([0, -1, 3, 1000, 2**40, 2**20]))
    return doc


def serialise(doc):
    try:
        return tomli_w.dumps(doc)
    except (TypeError, ValueError):  # tomli_w cannot write None and some keys: fall back to broken TOML
        return repr(doc)


def check_rejected(tmp_path, text_or_bytes, capsys, command) -> str:
    """Run ``command`` on the file; a rejection must be clean. Returns 'rejected' or 'valid'."""
    path = tmp_path / "fuzz.toml"
    if isinstance(text_or_bytes, bytes):
        path.write_bytes(text_or_bytes)
    else:
        path.write_text(text_or_bytes)
    out = tmp_path / "out"
    args = [command, str(path)] + (["--out", str(out), "--quiet"] if command == "run" else [])
    code = main(args)
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err and "internal error" not in captured.err, captured.err
    if code == 0:  # a mutation that left the study valid: nothing to check (and nothing run for validate)
        return "valid"
    assert code == 2, captured.err
    lines = [ln.strip() for ln in captured.err.splitlines()[1:] if ln.strip() and not ln.strip().startswith("see ")]
    assert lines, captured.err
    for line in lines:  # every problem names its key, or says where the file is not TOML / not text
        assert line.startswith("[") or "is not valid TOML: line" in line or "is not UTF-8" in line \
            or "not found" in line, line
    assert not list(out.glob("*.zarr")) if out.exists() else True  # never a partial archive
    return "rejected"


def assert_mostly_rejected(outcomes: Counter, share: float) -> None:
    """The fuzz exercised the error paths: at least ``share`` of its cases were rejected (and checked)."""
    total = sum(outcomes.values())
    assert total and outcomes["rejected"] >= share * total, dict(outcomes)


FUZZ = settings(deadline=None)


def test_validate_rejects_mutated_studies_cleanly(tmp_path, capsys):
    outcomes: Counter = Counter()

    @settings(FUZZ, max_examples=120)
    @given(doc=mutated_studies())
    def case(doc):
        outcomes[check_rejected(tmp_path, serialise(doc), capsys, "validate")] += 1

    case()
    assert_mostly_rejected(outcomes, 0.7)


def test_run_rejects_mutated_studies_cleanly(tmp_path, capsys):
    outcomes: Counter = Counter()

    @settings(FUZZ, max_examples=40)
    @given(doc=mutated_studies())
    def case(doc):
        text = serialise(doc)
        path = tmp_path / "probe.toml"
        path.write_text(text)
        if main(["validate", str(path)]) == 0:  # valid after all: do not run a real study here
            capsys.readouterr()
            outcomes["valid"] += 1
            return
        capsys.readouterr()
        outcomes[check_rejected(tmp_path, text, capsys, "run")] += 1

    case()
    assert_mostly_rejected(outcomes, 0.7)


def test_garbage_is_rejected_with_a_location(tmp_path, capsys):
    outcomes: Counter = Counter()

    @settings(FUZZ, max_examples=60)
    @given(data=st.one_of(st.binary(max_size=200), st.text(max_size=200)))
    def case(data):
        outcomes[check_rejected(tmp_path, data, capsys, "validate")] += 1

    case()
    assert_mostly_rejected(outcomes, 0.9)


def test_truncated_study_files(tmp_path, capsys):
    outcomes: Counter = Counter()
    text = (ROOT / "studies" / "sobol.toml").read_text()

    @settings(FUZZ, max_examples=40)
    @given(cut=st.integers(min_value=0, max_value=len(text) - 1))
    def case(cut):
        outcomes[check_rejected(tmp_path, text[:cut], capsys, "validate")] += 1

    case()
    assert_mostly_rejected(outcomes, 0.7)  # a cut after the last required key leaves a valid study


@pytest.mark.parametrize("case", CORPUS, ids=[c.name for c in CORPUS])
@pytest.mark.parametrize("command", ["validate", "run"])
def test_corpus_of_nasty_study_files(tmp_path, capsys, case, command):
    path = tmp_path / case.name
    path.write_bytes(case.read_bytes())
    out = tmp_path / "out"
    args = [command, str(path)] + (["--out", str(out), "--quiet"] if command == "run" else [])
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    first = case.read_bytes().split(b"\n")[0]
    if first.startswith(b"# expect: "):
        assert first[len(b"# expect: "):].decode() in err
    assert not out.exists() or not list(out.iterdir())
