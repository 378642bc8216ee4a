"""A paper-grid archive read by (Ra, N): the samples of a grid over the roughness grade and the meshing count."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...status import Status
from .claims import n_text

__all__ = ["Grid", "PAPER_SERIES", "is_paper_grid", "linestyle"]

#: Series a paper-grid archive must hold (any one missing: the paper section is skipped).
PAPER_SERIES = ("deflection", "deflection_spectrum", "wear_pinion", "wear_gear", "imf", "mesh_stiffness",
                "profile_error")


def is_paper_grid(ds: Any) -> bool:
    """True for a grid archive over Ra and meshing_count with the paper's series (or the study 'paper')."""
    a = ds.attrs
    inputs = set(a.get("inputs", []))
    grid = a.get("design") == "grid" and {"Ra", "meshing_count"} <= inputs
    named = a.get("study_name") == "paper" and {"Ra", "meshing_count"} <= set(ds.data_vars)
    return (grid or named) and all(name in ds for name in PAPER_SERIES)


class Grid:
    """The samples of a paper-grid archive by (Ra, N), with the arrays loaded once."""

    def __init__(self, ds: Any) -> None:
        self.ds = ds
        self.ra = np.asarray(ds["Ra"].values, dtype=float)
        self.n = np.asarray(ds["meshing_count"].values, dtype=float)
        self.status = np.asarray(ds["status"].values, dtype=int)
        self.ras = np.unique(self.ra)
        self.ns = np.unique(self.n)
        self._cache: dict[str, NDArray[np.float64]] = {}

    def __getitem__(self, name: str) -> NDArray[np.float64]:
        if name not in self._cache:
            self._cache[name] = np.asarray(self.ds[name].values, dtype=float)
        return self._cache[name]

    def coord(self, name: str) -> NDArray[np.float64]:
        return np.asarray(self.ds[name].values, dtype=float)

    def has(self, *names: str) -> bool:
        return all(n in self.ds for n in names)

    def index(self, ra: float, n: float) -> int | None:
        hit = np.nonzero(np.isclose(self.ra, ra) & np.isclose(self.n, n, rtol=1e-9, atol=1.0))[0]
        return int(hit[0]) if hit.size else None

    def value(self, name: str, ra: float, n: float) -> float | None:
        i = self.index(ra, n)
        return None if i is None else float(self[name][i])

    def nearest(self, values: NDArray[np.float64], target: float) -> float:
        return float(values[np.argmin(np.abs(np.log1p(values) - np.log1p(target)))])

    def has_ra(self, ra: float) -> bool:
        return bool(np.isclose(self.ras, ra).any())

    def ok(self, i: int) -> bool:
        return bool(self.status[i] == Status.OK)

    def label(self, i: int, *, ra: bool = True, n: bool = True) -> str:
        parts = []
        if ra:
            parts.append(f"Ra {self.ra[i]:g}")
        if n:
            parts.append(f"N = {n_text(self.n[i])}")
        text = ", ".join(parts)
        return text if self.ok(i) else f"{text} ({Status.meaning_of(self.status[i])})"

    def at_n(self, n: float) -> list[tuple[float, int]]:
        """(Ra, sample) of every grade with a sample at meshing count ``n``, ascending Ra."""
        return [(float(ra), i) for ra in self.ras if (i := self.index(ra, n)) is not None]

    def at_ra(self, ra: float) -> list[tuple[float, int]]:
        """(N, sample) of every meshing count with a sample at grade ``ra``, ascending N."""
        return [(float(n), i) for n in self.ns if (i := self.index(ra, n)) is not None]


def linestyle(i: int, g: Grid) -> dict[str, Any]:
    """Dashed lines for samples that are not ok, so 'invalid' shows in the curves as well as in the legend."""
    return {} if g.ok(i) else {"ls": "--"}
