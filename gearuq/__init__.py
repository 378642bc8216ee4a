"""gearuq: parametric studies and uncertainty quantification of gear tooth-surface morphology and wear.

Two layers (the study layer depends on the physics layer, never the reverse):

* :mod:`gearuq.physics`: the model chain of Mo, Wang et al. (2023) as pure functions on numpy arrays, vectorised
  over samples, SI units: W-M fractal surfaces and the Ra <-> (D, G) calibration, fractal contact stiffness,
  TVMS, Archard wear, 6-DOF dynamics, vibration features and VMD;
* :mod:`gearuq.study`: declarative TOML studies, designs, execution on Dask, zarr archives, Sobol'/Morris
  analysis, reports (the CLI, ``python -m gearuq``, is built on it).

Where to start
--------------
Run a study and read its archive::

    import gearuq
    study = gearuq.load_study("studies/sobol.toml")   # validated; gearuq.StudyError lists every problem
    ds = gearuq.run_study(study, out="results")         # -> results/sobol.zarr, as an xarray Dataset
    ds = gearuq.open_archive("results/sobol.zarr")      # any archive, read-only
    ix = gearuq.analyse(ds, confidence_level=0.8)       # its indices re-analysed (nothing evaluated), a Dataset
    ix.to_dataframe()                                   # one row per output and factor

Evaluate the model chain directly::

    r = gearuq.evaluate_chain({"Ra": [0.4, 3.2], "torque": [50.0, 60.0]}, gearuq.preset("paper"))
    r["vibration_max"], gearuq.OUTPUTS["vibration_max"].unit

The study file: docs/study-file.md; the model's parameters and outputs: docs/model-reference.md and
``python -m gearuq params``; the archive: docs/archive-format.md; a walk-through: docs/tutorial.md.
The names above are imported on first use (``import gearuq`` itself loads neither layer).
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .physics.chain import OUTPUTS, evaluate_chain, paper_grid_inputs
    from .physics.params import ModelConfig, parameter_table, preset
    from .study.archive import open_archive
    from .study.errors import ArchiveError, StudyError
    from .study.report import make_report
    from .study.run import run_study
    from .study.schema import Study, load_study, parse_study
    from .study.sensitivity import analyse_dataset as analyse
    from .study.verify import verify_archive


def _version() -> str:
    """The installed distribution's version; in a source tree that is not installed, pyproject.toml's."""
    from importlib import metadata

    try:
        return metadata.version("gearuq")
    except metadata.PackageNotFoundError:
        import tomllib
        from pathlib import Path

        pyproject = Path(__file__).resolve().parents[1] / "pyproject.toml"
        try:
            return str(tomllib.loads(pyproject.read_text())["project"]["version"])
        except (OSError, KeyError, tomllib.TOMLDecodeError):
            return "unknown"


__version__ = _version()

#: public name -> (module, attribute), imported on first access (PEP 562)
_API: dict[str, tuple[str, str]] = {
    # study layer
    "load_study": ("gearuq.study.schema", "load_study"),
    "parse_study": ("gearuq.study.schema", "parse_study"),
    "Study": ("gearuq.study.schema", "Study"),
    "run_study": ("gearuq.study.run", "run_study"),
    "open_archive": ("gearuq.study.archive", "open_archive"),
    "analyse": ("gearuq.study.sensitivity", "analyse_dataset"),
    "verify_archive": ("gearuq.study.verify", "verify_archive"),
    "make_report": ("gearuq.study.report", "make_report"),
    "StudyError": ("gearuq.study.errors", "StudyError"),
    "ArchiveError": ("gearuq.study.errors", "ArchiveError"),
    # physics layer
    "evaluate_chain": ("gearuq.physics.chain", "evaluate_chain"),
    "OUTPUTS": ("gearuq.physics.chain", "OUTPUTS"),
    "paper_grid_inputs": ("gearuq.physics.chain", "paper_grid_inputs"),
    "preset": ("gearuq.physics.params", "preset"),
    "ModelConfig": ("gearuq.physics.params", "ModelConfig"),
    "parameter_table": ("gearuq.physics.params", "parameter_table"),
}

__all__ = [
    "__version__",
    "load_study", "parse_study", "Study", "run_study", "open_archive", "analyse", "verify_archive", "make_report",
    "StudyError", "ArchiveError",
    "evaluate_chain", "OUTPUTS", "paper_grid_inputs", "preset", "ModelConfig", "parameter_table",
]


def __getattr__(name: str) -> Any:
    if name in _API:
        module, attr = _API[name]
        value = getattr(import_module(module), attr)
        globals()[name] = value  # found directly from now on
        return value
    if name in ("physics", "study", "cli"):
        return import_module(f"gearuq.{name}")
    raise AttributeError(f"module 'gearuq' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*__all__, "physics", "study"])
