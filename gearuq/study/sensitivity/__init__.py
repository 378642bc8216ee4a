"""Sensitivity analysis of an archive's outputs: Sobol' (SALib) with verdicts and a second opinion, Morris
(SALib), moments and quantiles.

* :mod:`.rows`: the rows analysed (``[analysis] on_failure``) and the transforms (``log``, ``rank``);
* :mod:`.sobol`: the Sobol' indices, intervals, ranking probabilities, convergence and labels;
* :mod:`.verdicts`: converged / not converged (with the N needed) / noise, and the agreement of two rankings;
* :mod:`.second`: the moment-independent second opinion (PAWN on group keys, or the Cramér-von Mises index);
* :mod:`.other`: Morris screening and the moments of LHS and Monte Carlo studies;
* :mod:`.store`: the one path that writes an analysis into an archive, re-analysis of an archive
  (``gearuq analyse``) and :func:`analyse_dataset` (``gearuq.analyse``).

:func:`analyse` is pure: it takes a study and arrays, and returns the analysis as a Dataset with notes.
"""

from __future__ import annotations

from .core import ANALYSIS_COORDS, ANALYSIS_DIMS, ANALYSIS_VARIABLES, AnalysisResult, analyse
from .other import QUANTILES
from .rows import usable_rows
from .store import analyse_archive, analyse_dataset, archive_study, store_analysis, with_stored_settings

__all__ = ["analyse", "AnalysisResult", "usable_rows", "QUANTILES", "ANALYSIS_VARIABLES", "ANALYSIS_DIMS",
           "ANALYSIS_COORDS", "analyse_dataset", "analyse_archive", "store_analysis", "archive_study",
           "with_stored_settings"]
