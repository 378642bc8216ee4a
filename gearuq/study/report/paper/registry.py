"""Every reproducible figure of the paper, in the paper's order: :func:`paper_figures`."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ....physics.params import ModelConfig
from ..figures.style import FigureSet
from .dynamics import fig18, fig19, fig20, fig21, time_figure
from .figure import PaperFigure
from .grid import Grid
from .stiffness import fig12_13
from .surface import fig1, fig5, fig10
from .wear import fig7, fig8, fig15

__all__ = ["paper_figures"]


def paper_figures(ds: Any, figs: FigureSet, config: ModelConfig, *, seed: int = 0,
                  progress: Callable[[str], None] | None = None) -> list[PaperFigure]:
    """Every reproducible figure of the paper from a paper-grid archive, with its claims.

    Parameters
    ----------
    ds : xarray.Dataset
        The archive (see :func:`~gearuq.study.report.paper.grid.is_paper_grid`).
    figs : FigureSet
        Where the figures are saved.
    config : gearuq.physics.params.ModelConfig
        The model configuration of the study (for the figures computed at report time).
    seed : int
        Seed of the W-M phases of Fig 1.
    progress : callable, optional
        Told the name of each figure as it is drawn.
    """
    g = Grid(ds)
    say = progress or (lambda _: None)
    out: list[PaperFigure] = []
    steps: list[tuple[str, Callable[[], PaperFigure | list[PaperFigure] | None]]] = [
        ("Fig 1", lambda: fig1(figs, config, seed)),
        ("Fig 5", lambda: fig5(figs, config)),
        ("Fig 7", lambda: fig7(g, figs, config)),
        ("Fig 8", lambda: fig8(g, figs)),
        ("Fig 10", lambda: fig10(g, figs, config)),
        ("Figs 12-13", lambda: fig12_13(g, figs)),
        ("Fig 15", lambda: fig15(g, figs)),
        ("Fig 16", lambda: time_figure(g, figs, config, "Fig 16", (0.4, 0.8), "paper_fig16_response_fine")),
        ("Fig 17", lambda: time_figure(g, figs, config, "Fig 17", (1.6, 3.2), "paper_fig17_response_rough")),
        ("Fig 18", lambda: fig18(g, figs)),
        ("Fig 19", lambda: fig19(g, figs, config)),
        ("Fig 20", lambda: fig20(g, figs, config)),
        ("Fig 21", lambda: fig21(g, figs, config)),
    ]
    for name, make in steps:
        say(f"paper {name}")
        res = make()
        if res is None:
            continue
        out.extend(res if isinstance(res, list) else [res])
    return out
