"""The physics layer loads nothing of the study stack; the study layer never is imported by physics.

Every import statement of every physics source is parsed, relative ones resolved to absolute module names (as
Python resolves them), at any depth (inside functions too); a test proves the check catches each way of writing
a physics -> study import.
"""

import ast
import importlib.util
import pathlib
import subprocess
import sys

import pytest

HEAVY = ("xarray", "dask", "distributed", "zarr", "SALib", "matplotlib")
ROOT = pathlib.Path(__file__).resolve().parents[1]
PHYSICS = ROOT / "gearuq" / "physics"
#: the standard library minus file and process handling, and numpy, scipy, numba: nothing else
IO_MODULES = {"pathlib", "shutil", "subprocess", "tempfile", "pickle", "sqlite3", "socket", "json", "tomllib"}
ALLOWED_TOP = (set(sys.stdlib_module_names) - IO_MODULES) | {"numpy", "scipy", "numba"}


def module_name(path: pathlib.Path) -> str:
    """'gearuq.physics.chain' for gearuq/physics/chain.py, 'gearuq.physics' for gearuq/physics/__init__.py."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_modules(source: str, module: str, is_package: bool = False) -> list[tuple[int, str]]:
    """(line, absolute name) of every module ``source`` imports; for ``from X import a``, both X and X.a."""
    package = module if is_package else module.rpartition(".")[0]
    out: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = importlib.util.resolve_name("." * node.level + (node.module or ""), package) if node.level \
                else node.module or ""
            out.append((node.lineno, base))
            out += [(node.lineno, f"{base}.{alias.name}") for alias in node.names if alias.name != "*"]
    return out


def layering_problems(source: str, module: str, is_package: bool = False) -> list[str]:
    """Why ``source``, the physics module ``module``, breaks the layering ([] when it does not)."""
    problems = []
    for line, name in imported_modules(source, module, is_package):
        top = name.split(".")[0]
        if name == "gearuq.study" or name.startswith(("gearuq.study.", "gearuq.cli")):
            problems.append(f"line {line}: imports the study layer ({name})")
        elif top != "gearuq" and top not in ALLOWED_TOP:
            problems.append(f"line {line}: imports {top}")
    return problems


def test_physics_layer_loads_no_study_stack():
    code = (
        "import sys, gearuq.physics, gearuq.physics.stiffness, gearuq.physics.surface;"
        "import pkgutil, importlib;"
        "[importlib.import_module('gearuq.physics.' + m.name) for m in pkgutil.iter_modules(gearuq.physics.__path__)];"
        f"print([m for m in {HEAVY!r} if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT).stdout
    assert out.strip() == "[]"


def test_physics_sources_import_only_numeric_libraries_and_never_the_study_layer():
    sources = sorted(PHYSICS.rglob("*.py"))
    assert len(sources) > 5
    problems = []
    for path in sources:
        found = layering_problems(path.read_text(), module_name(path), path.name == "__init__.py")
        problems += [f"{path.relative_to(ROOT)}: {p}" for p in found]
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("statement", [
    "from ..study.schema import Study",
    "from .. import study",
    "from ..study import schema",
    "import gearuq.study.run",
    "from gearuq.study.archive import Archive",
    "from gearuq import study",
    "def later():\n    from ..cli import main",
    "from ...gearuq_extra import x",  # resolves outside the package: an error of its own
])
def test_the_layering_check_catches_a_physics_to_study_import(statement):
    if statement.startswith("from ..."):
        with pytest.raises(ImportError):  # beyond the top-level package, as Python itself refuses it
            layering_problems(statement, "gearuq.physics.chain")
        return
    problems = layering_problems("import numpy as np\n" + statement + "\n", "gearuq.physics.chain")
    assert problems and all("imports the study layer" in p for p in problems), problems


def test_relative_imports_of_a_package_resolve_from_the_package_itself():
    # in gearuq/physics/__init__.py, '..' is gearuq: 'from ..study import x' is gearuq.study
    assert layering_problems("from ..study import schema\n", "gearuq.physics", is_package=True) \
        == ["line 1: imports the study layer (gearuq.study)", "line 1: imports the study layer (gearuq.study.schema)"]
    assert layering_problems("from .chain import OUTPUTS\n", "gearuq.physics", is_package=True) == []


def test_the_layering_check_allows_what_physics_may_import():
    source = ("from __future__ import annotations\nimport numpy as np\nfrom scipy import stats\n"
              "from .params import preset\nfrom . import _validation\nfrom ..physics.surface import wm_profile\n"
              "import numba\n")
    assert layering_problems(source, "gearuq.physics.chain") == []
    assert layering_problems("import xarray\n", "gearuq.physics.chain") == ["line 1: imports xarray"]
