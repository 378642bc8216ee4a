"""The package API is discoverable: what ``dir(gearuq)`` lists resolves, ``help(gearuq)`` says where to start,
``import gearuq`` loads neither layer, and the version has one source (pyproject.toml)."""

import pydoc
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import gearuq
import gearuq.study

ROOT = Path(__file__).resolve().parents[1]


def test_dir_lists_the_api_and_every_name_resolves():
    names = set(dir(gearuq))
    for name in ("load_study", "run_study", "open_archive", "evaluate_chain", "OUTPUTS", "preset", "StudyError",
                 "physics", "study", "__version__"):
        assert name in names, name
    assert set(gearuq.__all__) == set(gearuq._API) | {"__version__"}
    assert set(gearuq.study.__all__) == set(gearuq.study._API)
    for name in gearuq.__all__:
        assert getattr(gearuq, name) is not None, name
    for name in gearuq.study.__all__:
        assert getattr(gearuq.study, name) is not None, name
    assert gearuq.load_study is gearuq.study.load_study
    assert "vibration_max" in gearuq.OUTPUTS


def test_help_shows_where_to_start():
    text = pydoc.render_doc(gearuq, renderer=pydoc.plaintext)
    assert "Where to start" in text and "gearuq.load_study(" in text and "docs/study-file.md" in text


def test_import_gearuq_loads_neither_layer():
    code = "import sys, gearuq; print(sorted(m for m in sys.modules if m.startswith('gearuq.')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT).stdout
    assert out.strip() == "[]"


def test_the_version_is_written_once_in_pyproject():
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert gearuq.__version__ == version
    literal = re.compile(r"""["']""" + re.escape(version) + r"""["']""")
    copies = [str(p.relative_to(ROOT)) for p in (ROOT / "gearuq").rglob("*.py") if literal.search(p.read_text())]
    assert not copies, f"the version string is also written in {copies}"
