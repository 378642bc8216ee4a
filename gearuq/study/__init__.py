"""The study layer: declarative TOML studies, designs, Dask execution, zarr archives, sensitivity analysis, reports.

It depends on :mod:`gearuq.physics`; the physics layer never imports it. One concept per module:

========================  ==============================================================================
``schema``                study files: TOML -> a validated, frozen :class:`Study` (key table, checks, JSON Schema)
``distributions``         inverse CDFs of the input distributions
``sampling``              designs on the unit cube (Sobol'/Saltelli, grid, LHS, Morris, MC) and seed streams
``models``                the :class:`~gearuq.study.models.Model` protocol: the gear chain or a user entry point
``execute``               one chunk, with failure isolation
``schedulers``            where chunks run: this process, a local Dask cluster, an existing one
``status``                the per-sample :class:`Status` codes
``archive``               the zarr archive: template, chunk commits, provenance, growth
``checkpoints``           named points of a run with the archive's state (for the fault-injection tests)
``lock`` / ``progress``   the writer lock; the progress line
``run``                   :func:`run_study`: create, resume or extend, evaluate, analyse
``sensitivity``           Sobol' (verdicts, second opinion), Morris, moments; re-analysis (``analyse``)
``convergence``           the convergence rounds: evaluate N, analyse, double N until the target or the budget
``ranking`` / ``factors`` the ranking table of ``show`` and ``report``; the factors' inputs and their dependence
``show`` / ``verify``     the text summary; hashes and indices recomputed
``export`` / ``plan``     netCDF and CSV; the cost of a run before it starts
``report``                the HTML report and its figures (the only matplotlib code), the paper's figures
========================  ==============================================================================

The names below are imported on first use (``export`` is the module's: ``gearuq.study.export.export``).
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .archive import Archive, open_archive
    from .errors import ArchiveError, Problem, StudyError
    from .models import EntryPointModel, GearChainModel, Model, model_for
    from .plan import plan_study
    from .report import make_report
    from .run import RunSummary, execute_study, run_study
    from .sampling import Design, build_design
    from .schema import Study, load_study, parse_study
    from .sensitivity import analyse_dataset as analyse
    from .status import Status
    from .verify import verify_archive

_API: dict[str, str] = {
    "load_study": "schema", "parse_study": "schema", "Study": "schema",
    "Problem": "errors", "StudyError": "errors", "ArchiveError": "errors",
    "build_design": "sampling", "Design": "sampling",
    "Model": "models", "GearChainModel": "models", "EntryPointModel": "models", "model_for": "models",
    "Status": "status",
    "Archive": "archive", "open_archive": "archive",
    "run_study": "run", "execute_study": "run", "RunSummary": "run",
    "analyse": "sensitivity:analyse_dataset",
    "verify_archive": "verify",
    "plan_study": "plan",
    "make_report": "report",
}

__all__ = [
    "load_study", "parse_study", "Study", "Problem", "StudyError", "ArchiveError", "build_design", "Design", "Model",
    "GearChainModel", "EntryPointModel", "model_for", "Status", "Archive", "open_archive", "run_study",
    "execute_study", "RunSummary", "analyse", "verify_archive", "plan_study", "make_report",
]


def __getattr__(name: str) -> Any:
    if name in _API:
        module, _, attr = _API[name].partition(":")
        value = getattr(import_module(f"gearuq.study.{module}"), attr or name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'gearuq.study' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
