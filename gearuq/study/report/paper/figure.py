"""A reproduced figure of the paper: its heading, the saved figure, its claims and an explanation."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..figures.style import FigureRecord
from .claims import Claim

__all__ = ["PaperFigure", "AT_REPORT_TIME"]

AT_REPORT_TIME = "computed by the physics layer at report time, not a study output"


@dataclass
class PaperFigure:
    """A reproduced figure of the paper: heading, the saved figure, its claims and an explanation."""

    key: str
    heading: str
    record: FigureRecord
    claims: list[Claim] = field(default_factory=list)
    text: str = ""
