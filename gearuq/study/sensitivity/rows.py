"""Which rows the analysis uses, and the transform of an output before its Sobol' analysis.

Failed and invalid samples are handled by ``[analysis] on_failure`` before SALib sees anything (SALib silently
returns zeros on one NaN): ``drop`` drops every Saltelli block (Morris trajectory, sample) holding a sample that is
not ok; ``keep_invalid`` analyses the invalid ones; ``refuse`` computes nothing while any sample is not ok.

A transform is an analysis choice (the archive keeps the raw outputs): ``log`` analyses ln(y) (a heavy tail then
weighs by its orders of magnitude, not by its squares), ``rank`` the ranks of y among the analysed rows (the
indices of the output's copula: robust to any tail, blind to its size). A value <= 0 under ``log`` is an error
naming the output and the sample, unless ``on_nonpositive = "drop_blocks"`` drops their blocks (with a note).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ...physics.chain import OUTPUTS
from ..errors import Problem, StudyError
from ..schema import Study
from ..status import Status

__all__ = ["usable_rows", "transformed", "quantity"]


def usable_rows(status: NDArray[np.int8], block: NDArray[np.int64], policy: str, by_block: bool
                ) -> tuple[NDArray[np.bool_], int, int]:
    """Rows the analysis may use, the number of blocks kept and dropped."""
    ok = status == Status.OK
    if policy == "keep_invalid":
        ok = ok | (status == Status.INVALID)
    if not by_block:
        return ok, int(ok.sum()), int((~ok).sum())
    blocks = np.unique(block)
    bad_blocks = np.unique(block[~ok])
    keep = ~np.isin(block, bad_blocks)
    return keep, int(blocks.size - bad_blocks.size), int(bad_blocks.size)


def quantity(name: str, transform: str) -> str:
    """How the analysed quantity is labelled: ``vibration_max``, ``log(vibration_max)``, ``rank(vibration_max)``."""
    return name if transform == "raw" else f"{transform}({name})"


def transformed(study: Study, name: str, y: NDArray[np.float64], rows: NDArray[np.bool_], block: NDArray[np.int64],
                notes: list[str]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """The analysed values of output ``name`` (all rows; only ``rows`` are meaningful) and the rows to analyse.

    ``rank`` is applied by the caller on each set of analysed rows (a prefix has its own ranks); this applies
    ``log`` and its non-positive policy. Raises :class:`StudyError` (key ``analysis.transform.NAME``) for a value
    <= 0 under ``log`` with ``on_nonpositive = "error"``.
    """
    kind = study.analysis.transform_of(name)
    if kind != "log":
        return y, rows
    bad = rows & ~(y > 0)
    if bad.any():
        first = int(np.nonzero(bad)[0][0])
        unit = OUTPUTS[name].unit if study.model.is_gear and name in OUTPUTS else ""
        if study.analysis.on_nonpositive == "error":
            raise StudyError(study.path, [Problem(
                f"analysis.transform.{name}",
                f"log({name}) needs positive values, but {int(bad.sum())} analysed sample(s) are <= 0, the first "
                f"sample {first} with {name} = {y[first]:g}{' ' + unit if unit else ''}",
                "transform = 'rank' or 'raw' for this output, or [analysis] on_nonpositive = 'drop_blocks'")])
        dropped = np.unique(block[bad])
        rows = rows & ~np.isin(block, dropped)
        notes.append(f"{name}: dropped {dropped.size} Saltelli block(s) with {name} <= 0 for log({name}) "
                     f"(on_nonpositive = 'drop_blocks'; the first is sample {first})")
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(rows, np.log(np.where(y > 0, y, 1.0)), np.nan), rows


def ranks(y: NDArray[np.float64]) -> NDArray[np.float64]:
    """Ranks of ``y`` scaled to (0, 1) (ties share their mean rank)."""
    from scipy import stats

    return np.asarray(stats.rankdata(y) / (y.size + 1.0), dtype=float)
