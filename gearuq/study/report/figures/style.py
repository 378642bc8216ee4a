"""The one style of every report figure, and the registry that saves figures and checks their labels.

Every figure is drawn under :data:`STYLE` (set here and nowhere else), saved as PNG (print resolution) and SVG
by :meth:`FigureSet.save`, which refuses a figure whose axes lack labels and records each figure with its axis
labels so the report and its tests can check them. Dense scatter and long time series are rasterised inside
the SVG, which keeps the files small. Figures are drawn on the Agg canvas without pyplot: no display is
needed, and the caller's pyplot backend and figure list are left alone.
"""

from __future__ import annotations

import contextlib
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from cycler import cycler
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray

from ...errors import ArchiveCorrupt
from ...status import Status

#: A figure's file name: letters, digits, '_', '-', '.', not starting with '.' (so never a path)
_SAFE_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,200}")

__all__ = ["STYLE", "COLORS", "STATUS_COLORS", "PNG_DPI", "RASTER_POINTS", "style", "new_figure", "agg_figure",
           "FigureRecord", "FigureSet", "axes_labels", "log_axis", "errorbar"]

#: Okabe-Ito colours (colour-blind safe), in the order of the property cycle.
COLORS = ("#0072B2", "#E69F00", "#009E73", "#D55E00", "#CC79A7", "#56B4E9", "#F0E442", "#000000")
STATUS_COLORS = {Status.OK.meaning: "#0072B2", Status.INVALID.meaning: "#D55E00", Status.FAILED.meaning: "#7F7F7F",
                 Status.PENDING.meaning: "#BBBBBB"}

#: The one style of every report figure.
STYLE: dict[Any, Any] = {  # keys: matplotlib rcParams names
    "figure.figsize": (6.4, 4.0),
    "figure.dpi": 100,
    "savefig.dpi": 200,
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.05,
    "font.size": 9.0,
    "axes.titlesize": 9.5,
    "axes.labelsize": 9.0,
    "axes.titleweight": "bold",
    "xtick.labelsize": 8.0,
    "ytick.labelsize": 8.0,
    "legend.fontsize": 7.5,
    "legend.frameon": False,
    "figure.titlesize": 10.5,
    "figure.titleweight": "bold",
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.5,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.prop_cycle": cycler(color=list(COLORS)),
    "lines.linewidth": 1.2,
    "lines.markersize": 4.0,
    "image.cmap": "viridis",
    "svg.fonttype": "none",  # text stays text in the SVG (smaller, searchable)
    # plain tick labels over the range unit_scale leaves unscaled, and no offsets that would contradict the labels
    "axes.formatter.limits": (-3, 5),
    "axes.formatter.useoffset": False,
}

PNG_DPI = 200
#: Above this many points a scatter is rasterised in the SVG.
RASTER_POINTS = 400


@contextlib.contextmanager
def style() -> Iterator[None]:
    """Context in which every report figure is drawn (:data:`STYLE`)."""
    with matplotlib.rc_context(STYLE):
        yield


def new_figure(nrows: int = 1, ncols: int = 1, *, width: float = 6.4, height: float | None = None,
               **kwargs: Any) -> tuple[Figure, NDArray[Any]]:
    """A figure with a grid of axes (always returned as a 2-D array) under the report style; size in inches."""
    height = height if height is not None else 2.6 * nrows + 0.6
    fig = agg_figure(figsize=(width, height), layout="constrained")
    return fig, fig.subplots(nrows, ncols, squeeze=False, **kwargs)


def agg_figure(**kwargs: Any) -> Figure:
    """A matplotlib Figure on an Agg canvas (no pyplot, no display)."""
    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


@dataclass
class FigureRecord:
    """A saved figure: file names (relative to the report folder), title, caption and each axes' labels."""

    name: str
    png: str
    svg: str
    title: str
    caption: str
    axes: list[dict[str, str]] = field(default_factory=list)
    width: int = 0  # PNG size [px]
    height: int = 0


class FigureSet:
    """Saves figures into ``folder`` (PNG at :data:`PNG_DPI` and SVG) and records them.

    Parameters
    ----------
    folder : Path
        Where the image files go.
    prefix : str
        Path of ``folder`` relative to the report page (e.g. ``'figures/'``).
    """

    def __init__(self, folder: Path, prefix: str = "") -> None:
        self.folder = Path(folder)
        self.prefix = prefix
        self.records: list[FigureRecord] = []
        self.folder.mkdir(parents=True, exist_ok=True)

    def save(self, fig: Figure, name: str, caption: str) -> FigureRecord:
        """Check the labels, write ``name.png`` and ``name.svg``, close the figure, return its record.

        Raises
        ------
        ValueError
            When an axes with content has no x or y label (or a 3-D axes no z label), or
            when the figure has no title, or when ``name`` was already used.
        """
        if any(r.name == name for r in self.records):
            raise ValueError(f"figure name {name!r} used twice in one report")
        if not _SAFE_NAME.fullmatch(name):  # names carry output names from the archive: never a path
            raise ArchiveCorrupt(f"figure name {name!r} is not a file name (an output or factor name of the archive "
                                 "was edited?); nothing is written outside the report folder")
        title = fig.get_suptitle() or ""
        labels = axes_labels(fig)
        if not title and len(labels) == 1:
            title = labels[0]["title"]
        if not title:
            raise ValueError(f"figure {name!r} has no title (suptitle, or the title of its single axes)")
        for lab in labels:
            missing = [k for k in ("xlabel", "ylabel") + (("zlabel",) if "zlabel" in lab else ()) if not lab[k]]
            if missing:
                raise ValueError(f"figure {name!r}: axes {lab['title']!r} has no {' or '.join(missing)}")
        png, svg = f"{name}.png", f"{name}.svg"
        fig.savefig(self.folder / png, dpi=PNG_DPI)
        fig.savefig(self.folder / svg)
        from PIL import Image

        with Image.open(self.folder / png) as im:
            width, height = im.size
        record = FigureRecord(name, self.prefix + png, self.prefix + svg, title, caption, labels, width, height)
        self.records.append(record)
        return record


def axes_labels(fig: Figure) -> list[dict[str, str]]:
    """Title and axis labels of every content axes of ``fig`` (colour bars and hidden axes left out)."""
    out = []
    for ax in fig.get_axes():
        if not ax.get_visible() or not ax.axison or ax.get_label() == "<colorbar>":
            continue
        lab = {"title": ax.get_title() or ax.get_title(loc="left"), "xlabel": ax.get_xlabel(),
               "ylabel": ax.get_ylabel()}
        if hasattr(ax, "get_zlabel"):
            lab["zlabel"] = ax.get_zlabel()
        out.append(lab)
    return out


def log_axis(ax: Axes, which: str = "x") -> None:
    """Log scale with plain tick labels at 1, 2, 5 x 10^k (no crowded minor labels)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    axis = ax.xaxis if which == "x" else ax.yaxis
    (ax.set_xscale if which == "x" else ax.set_yscale)("log")
    axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def errorbar(est: NDArray[np.float64], low: NDArray[np.float64], high: NDArray[np.float64]) -> NDArray[np.float64]:
    """Asymmetric error bar lengths (2, n) from a percentile interval; never negative, NaN -> 0."""
    lo = np.nan_to_num(est - low, nan=0.0)
    hi = np.nan_to_num(high - est, nan=0.0)
    return np.vstack([np.maximum(lo, 0.0), np.maximum(hi, 0.0)])
