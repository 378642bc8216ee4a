"""The analysis and the archive: the one write path, re-analysis under changed settings, and ``gearuq.analyse``.

Every analysis reaches an archive through :func:`store_analysis` (at the end of a run, after each convergence
round, and from ``gearuq analyse``), which replaces the previous analysis and records the settings it used in the
global attribute ``analysis_settings``. The study an archive is analysed with (:func:`archive_study`) is the one
it was made by, with its current N and those settings: ``verify`` recomputes exactly what is stored.

Re-analysis is free: only ``[analysis]`` changes, never a sample. :func:`with_analysis` applies changed
``[analysis]`` keys to a study through the same checks as a study file (the errors name the key).
"""

from __future__ import annotations

import dataclasses
import json
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ArchiveError, Problem, StudyError
from ..schema import AnalysisSpec, Study, parse_study
from ..schema.load import parse_content
from .core import AnalysisResult, analyse

if TYPE_CHECKING:
    import xarray as xr

    from ..archive import Archive

__all__ = ["store_analysis", "analyse_archive", "archive_study", "with_stored_settings", "with_analysis",
           "parse_settings", "analyse_dataset", "INDEX_TABLE"]

#: the variables over (output, factor) that :func:`analyse_dataset` returns by default (its ``to_dataframe()``)
INDEX_TABLE = ("S1", "S1_low", "S1_high", "S1_conf", "S1_verdict", "S1_needed_samples", "ST", "ST_low", "ST_high",
               "ST_conf", "ST_verdict", "ST_needed_samples", "rank_probability", "second_opinion",
               "second_opinion_low", "second_opinion_high", "mu", "mu_star", "mu_star_conf", "sigma")


def store_analysis(arch: Archive, dataset: xr.Dataset, root_attrs: Mapping[str, Any]) -> None:
    """Replace the archive's analysis by ``dataset`` and set ``root_attrs``: the one path every analysis takes into
    an archive, committed atomically by :meth:`Archive.replace_analysis` (the settings are on the variables; the
    global attributes come in ``root_attrs``)."""
    arch.replace_analysis(dataset if dataset.data_vars else dataset.drop_vars(list(dataset.variables)),
                          dict(root_attrs))


def root_attributes(study: Study, result: AnalysisResult) -> dict[str, Any]:
    """The global attributes an analysis sets."""
    return {"analysis_notes": "\n".join(result.notes),
            "analysis": study.design if result.dataset.data_vars else "",
            "analysis_settings": study.analysis.settings()}


def _arrays(read: Any, study: Study, input_names: Sequence[str]) -> dict[str, Any]:
    return {"unit": np.asarray(read("design_unit")), "block": np.asarray(read("design_block")),
            "status": np.asarray(read("status")),
            "outputs": {name: np.asarray(read(name)) for name in study.outputs},
            "inputs": {name: np.asarray(read(name)) for name in input_names}}


def analyse_archive(arch: Archive, study: Study, *, second_opinion: bool = True, store: bool = True
                    ) -> AnalysisResult:
    """(Re)compute the analysis of the archive's stored outputs under ``study``'s settings and store it."""
    result = analyse(study, second_opinion=second_opinion, **_arrays(arch.read, study, arch.input_names()))
    if store:
        store_analysis(arch, result.dataset, root_attributes(study, result))
    return result


def archive_study(attrs: Mapping[str, Any]) -> Study:
    """The study an archive is analysed with: the one that made it, at its current N, with the analysis settings
    last stored (``analysis_settings``; the study file's [analysis] before the first analysis)."""
    study = parse_study(attrs["study_toml"], attrs.get("study_path") or None)
    if study.samples is not None and attrs.get("samples") and int(attrs["samples"]) != study.samples:
        study = study.with_samples(int(attrs["samples"]))
    return with_stored_settings(study, attrs)


def with_stored_settings(study: Study, attrs: Mapping[str, Any]) -> Study:
    """``study`` with the analysis settings an archive last stored (``analysis_settings``), if any."""
    settings = attrs.get("analysis_settings")
    if isinstance(settings, str):
        settings = json.loads(settings)
    if isinstance(settings, dict) and settings:
        known = {f.name for f in dataclasses.fields(AnalysisSpec)}
        spec = dataclasses.replace(study.analysis, **{k: v for k, v in settings.items() if k in known})
        study = dataclasses.replace(study, analysis=spec)
    return study


def _analysis_table(spec: AnalysisSpec) -> dict[str, Any]:
    """The [analysis] table of a study file that gives ``spec`` (None values left out)."""
    return {k: v for k, v in spec.settings().items() if v is not None}


def with_analysis(study: Study, changes: Mapping[str, Any]) -> Study:
    """``study`` with the [analysis] keys ``changes`` (``{"confidence_level": 0.8, "transform.imf1_max": "log"}``),
    checked as a study file is (:class:`StudyError` naming the key)."""
    content = json.loads(json.dumps(study.content))
    table = _analysis_table(study.analysis)
    for key, value in changes.items():
        head, _, sub = key.partition(".")
        if sub:
            if head != "transform":
                raise StudyError(study.path, [Problem(f"analysis.{key}", "unknown key",
                                                      "analysis.KEY, or analysis.transform.OUTPUT")])
            current = table.get("transform", {})
            if isinstance(current, str):
                current = {o: current for o in study.outputs}
            table["transform"] = {**current, sub: value}
        else:
            table[head] = value
    content["analysis"] = table
    changed = parse_content(content, study.text, study.path)
    if changed.evaluation_sha256 != study.evaluation_sha256:  # cannot happen: only [analysis] was touched
        raise AssertionError("a change of [analysis] changed the evaluations")
    if study.samples is not None and changed.samples != study.samples:
        changed = changed.with_samples(int(study.samples))
    return dataclasses.replace(changed, text=study.text, content=study.content)


def parse_settings(items: Sequence[str]) -> dict[str, Any]:
    """``["analysis.confidence_level=0.8", "analysis.transform.imf1_max=log"]`` -> ``{"confidence_level": 0.8,
    "transform.imf1_max": "log"}``; a value is read as TOML (``0.8``, ``true``, ``"log"``), else as a string."""
    out: dict[str, Any] = {}
    for item in items:
        key, eq, text = item.partition("=")
        key = key.strip()
        if not eq or not key.startswith("analysis.") or len(key) <= len("analysis."):
            raise StudyError(None, [Problem(key or item, f"--set {item!r}: expected analysis.KEY=VALUE",
                                            "only [analysis] keys change without evaluating anything")])
        try:
            value = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()
        out[key.removeprefix("analysis.")] = value
    return out


def analyse_dataset(archive: xr.Dataset | str | Path, *, detail: bool = False, **settings: Any) -> xr.Dataset:
    """The sensitivity indices of an archive, recomputed with changed ``[analysis]`` settings, as a Dataset.

    ``archive`` is an archive's Dataset (``gearuq.open_archive``, ``gearuq.run_study``) or its path; ``settings``
    are [analysis] keys (``confidence_level=0.8``, ``resamples=500``, ``transform={"imf1_max": "log"}``,
    ``second_opinion="cvm"``, ...), checked as in a study file. Nothing is evaluated and nothing is written.

    Returns the indices over ``output`` and ``factor`` (S1, ST, their intervals, verdicts and needed N, P(first),
    the second opinion; Morris or moments for those designs), so that ``.to_dataframe()`` gives one row per output
    and factor; ``detail=True`` returns every variable of the analysis (S2, the pairwise order probabilities, the
    convergence levels). The settings are on every variable's attributes; the notes in ``attrs["analysis_notes"]``.
    """
    if isinstance(archive, (str, Path)):
        from ..archive import open_archive

        archive = open_archive(archive)
    ds = archive
    if "study_toml" not in ds.attrs or "status" not in ds:
        raise ArchiveError("gearuq.analyse needs a gearuq archive (gearuq.open_archive or gearuq.run_study)")
    study = archive_study(ds.attrs)
    if settings:
        study = with_analysis(study, settings)
    inputs = [str(x) for x in ds.attrs.get("inputs", [])]
    result = analyse(study, **_arrays(lambda name: ds[name].values, study, inputs))
    out = result.dataset
    if not detail and "factor" in out.dims:
        keep = [v for v in INDEX_TABLE if v in out and set(out[v].dims) <= {"output", "factor"}]
        out = out[keep]
    out.attrs.update({"analysis_notes": "\n".join(result.notes), "study_name": ds.attrs.get("study_name", ""),
                      "analysis_settings": study.analysis.settings()})
    return out
