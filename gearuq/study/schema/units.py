"""Units a study file may give an input's numbers in: ``[inputs.NAME] units = "..."``.

Each parameter unit of the parameter table maps the accepted spellings to the factor that converts a number
given in that spelling to the parameter's unit. The archive always stores the parameter's own unit.
"""

from __future__ import annotations

import math

__all__ = ["UNIT_CONVERSIONS"]

#: unit of the parameter -> {accepted spelling: factor to that unit}
UNIT_CONVERSIONS: dict[str, dict[str, float]] = {
    "m": {"m": 1.0, "mm": 1e-3, "um": 1e-6, "nm": 1e-9},
    "um": {"um": 1.0, "nm": 1e-3, "mm": 1e3, "m": 1e6},
    "Pa": {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "GPa": 1e9},
    "1/Pa": {"1/Pa": 1.0, "1/MPa": 1e-6, "1/GPa": 1e-9},
    "N m": {"N m": 1.0, "N*m": 1.0, "Nm": 1.0, "N mm": 1e-3, "kN m": 1e3},
    "N/m": {"N/m": 1.0, "N/mm": 1e3, "N/um": 1e6, "MN/m": 1e6},
    "rad": {"rad": 1.0, "deg": math.pi / 180.0},
    "-": {"-": 1.0, "1": 1.0},
}
