"""How values are shown: display units (µm, nm, powers of ten), short names of inputs and outputs, labels.

Plain numpy, no matplotlib: the figures and the claims of the paper's figures both use it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["UnitScale", "unit_scale", "SHORT_NAMES", "short_name", "quantity_label", "format_value"]


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")
_LENGTHS = ((1e-10, 1e12, "pm"), (1e-6, 1e9, "nm"), (1e-3, 1e6, "µm"), (1.0, 1e3, "mm"))


@dataclass(frozen=True)
class UnitScale:
    """How to show values of a unit: multiply by ``factor``, label with ``label`` ('' for a pure number)."""

    factor: float
    label: str

    def __call__(self, values: ArrayLike) -> NDArray[np.float64]:
        return np.asarray(values, dtype=float) * self.factor

    def bracket(self) -> str:
        return f" [{self.label}]" if self.label else " [-]"


def unit_scale(unit: str, values: ArrayLike | None = None) -> UnitScale:
    """Display scaling of ``unit`` (UDUNITS string) for ``values``.

    Lengths in m go to pm / nm / µm / mm by magnitude; ``um`` is shown as µm;
    any other unit (or a pure number) whose values are outside [1e-2, 1e5) gets a
    power of ten, e.g. N/m values near 4e8 are shown in units of 10⁸ N/m.
    """
    unit = (unit or "").strip()
    top = 0.0
    if values is not None:
        v = np.abs(np.asarray(values, dtype=float))
        v = v[np.isfinite(v) & (v > 0)]
        top = float(v.max()) if v.size else 0.0
    if unit == "um":
        return UnitScale(1.0, "µm")
    if unit == "m":
        if top == 0.0:
            return UnitScale(1e6, "µm")
        for limit, factor, label in _LENGTHS:
            if top < limit:
                return UnitScale(factor, label)
        return UnitScale(1.0, "m")
    base = "" if unit in ("1", "-", "") else unit
    if top == 0.0 or 1e-2 <= top < 1e5:
        return UnitScale(1.0, base)
    exp = int(math.floor(math.log10(top)))
    power = "10" + str(exp).translate(_SUPERSCRIPT)
    return UnitScale(10.0**-exp, f"{power} {base}".strip())


#: Short display names of the chain's inputs and outputs (labels stay readable; the HTML gives long names).
SHORT_NAMES = {
    "D": "fractal dimension D", "G": "fractal scale G", "Ra": "roughness grade Ra", "torque": "pinion torque T1",
    "meshing_count": "meshing count N", "hardness": "hardness H", "pressure_viscosity": "pressure-viscosity α_pv",
    "kappa_c": "contact scale κ_c",
    "vibration_max": "max |mesh deflection|", "vibration_rms": "RMS mesh deflection",
    "vibration_rms_ac": "std of mesh deflection", "vibration_mean": "mean mesh deflection",
    "imf1_max": "max |IMF1|", "imf1_rms": "RMS of IMF1", "wear_depth_max": "max wear depth",
    "wear_depth_max_pinion": "max pinion wear depth", "wear_depth_max_gear": "max gear wear depth",
    "tvms_mean": "mean mesh stiffness", "tvms_min": "min mesh stiffness", "tvms_max": "max mesh stiffness",
    "contact_stiffness_mean": "mean contact stiffness", "rms_roughness": "RMS roughness R_rms",
    "profile_error_max": "max profile error e_w", "contact_loss_fraction": "contact-loss fraction",
    "mesh_force_max": "max mesh force", "mesh_force_min": "min mesh force", "dynamic_factor": "dynamic factor",
    "transmission_error_pp": "peak-to-peak transmission error", "kurtosis": "kurtosis",
    "crest_factor": "crest factor", "wear_coefficient_max": "max wear coefficient k_w",
}


def short_name(name: str) -> str:
    """Readable short name of an input or output."""
    return SHORT_NAMES.get(name, name.replace("_", " "))


def quantity_label(name: str, scale: UnitScale) -> str:
    """Axis label 'short name [unit]'."""
    return short_name(name) + scale.bracket()


def format_value(value: float, unit: str = "", digits: int = 4) -> str:
    """A value with its display unit, e.g. ``format_value(4.28e-5, 'm')`` -> '42.84 µm'."""
    if value is None or not np.isfinite(value):
        return "n/a"
    s = unit_scale(unit, [value])
    text = f"{s(value).item():.{digits}g}"
    if s.label.startswith("10") and s.factor != 1.0:  # a power of ten: 3.87×10⁸ N/m
        return f"{text}×{s.label}"
    return f"{text} {s.label}".strip()
