"""Model parameters: the gear pair, the model settings and the per-sample inputs.

Every parameter is a field of a frozen dataclass whose metadata carries its
symbol, unit, valid range and source; :func:`parameter_table` lists them, and
the CLI (``gearuq params``) and the docs are generated from that one table.

Three groups of parameters:

* :class:`GearPair` - geometry, elasticity, inertia and speed (Table 1 of the
  paper). Fixed for a whole batch: the structural stiffness is computed once.
* :class:`ModelSettings` - modelling options and numerical settings. Fixed for
  a batch.
* :class:`SampleParameters` - everything that may differ from sample to sample
  (roughness, load, wear and contact constants, hardness, damping, errors,
  meshing count). Its values are the defaults that a batch input overrides.

Units are SI, except where the name or the unit column says otherwise
(``Ra`` in um, ``pressure_angle_deg`` in degrees, ``speed_pinion_rpm`` in rpm).

Source tags: ``[P T1]`` paper table, ``[P Eq n]`` paper equation, ``[L: ...]``
literature, ``[A]`` assumption (the paper gives no value), ``[C]`` calibration
chosen so that the chain reproduces the paper's reported magnitudes.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from ._validation import describe_range

__all__ = [
    "GearPair",
    "ModelSettings",
    "SampleParameters",
    "ModelConfig",
    "ParameterInfo",
    "parameter_table",
    "parameter_info",
    "PRESETS",
    "preset",
    "check_sample_values",
    "TABLE2_RA_UM",
    "TABLE2_D",
    "TABLE2_G",
]

# Table 2 of the paper: roughness grade Ra (um) -> fractal dimension D, scale G (m).
TABLE2_RA_UM = (0.4, 0.8, 1.6, 3.2)
TABLE2_D = (1.588, 1.542, 1.498, 1.417)
TABLE2_G = (0.342e-11, 0.490e-11, 0.696e-11, 0.997e-11)


def _param(
    default: Any,
    *,
    symbol: str,
    unit: str,
    description: str,
    source: str,
    lower: float | None = None,
    upper: float | None = None,
    lower_open: bool = False,
    upper_open: bool = False,
    choices: tuple[Any, ...] | None = None,
    integer: bool = False,
) -> Any:
    return field(
        default=default,
        metadata={
            "symbol": symbol,
            "unit": unit,
            "description": description,
            "source": source,
            "lower": lower,
            "upper": upper,
            "lower_open": lower_open,
            "upper_open": upper_open,
            "choices": choices,
            "integer": integer,
        },
    )


@dataclass(frozen=True)
class ParameterInfo:
    """One row of the parameter table."""

    name: str
    group: Literal["pair", "settings", "sample"]
    symbol: str
    unit: str
    default: Any
    description: str
    source: str
    lower: float | None
    upper: float | None
    lower_open: bool
    upper_open: bool
    choices: tuple[Any, ...] | None
    integer: bool

    @property
    def per_sample(self) -> bool:
        """True when the parameter may vary from sample to sample (a study input)."""
        return self.group == "sample"

    def range_text(self) -> str:
        """The valid range in words, e.g. ``1 < D < 2``."""
        if self.choices is not None:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.integer:
            lo = None if self.lower is None else int(self.lower)
            hi = None if self.upper is None else int(self.upper)
            return describe_range(self.name, lo, hi, self.lower_open, self.upper_open) + ", integer"
        return describe_range(self.name, self.lower, self.upper, self.lower_open, self.upper_open)

    def contains(self, value: Any) -> np.ndarray:
        """Elementwise: is ``value`` inside the valid range?"""
        if self.choices is not None:
            return np.asarray(value in self.choices)
        arr = np.asarray(value, dtype=float)
        ok = np.isfinite(arr)
        if self.lower is not None:
            ok &= (arr > self.lower) if self.lower_open else (arr >= self.lower)
        if self.upper is not None:
            ok &= (arr < self.upper) if self.upper_open else (arr <= self.upper)
        if self.integer:
            ok &= np.equal(np.floor(arr), arr)
        return ok

    def check(self, value: Any) -> None:
        """Raise ValueError naming the parameter, its range and the value when out of range."""
        if self.choices is not None:
            boolean = all(isinstance(c, bool) for c in self.choices)
            if (boolean and not isinstance(value, bool)) or value not in self.choices:
                raise ValueError(f"{self.name} must be {self.range_text()}; got {value!r}")
            return
        if isinstance(value, bool):
            raise ValueError(f"{self.name} must be a number ({self.range_text()}); got {value!r}")
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{self.name} must be a number ({self.range_text()}); got {value!r}") from None
        ok = self.contains(arr)
        if not np.all(ok):
            bad = arr[~ok] if arr.ndim else arr
            first = float(bad.flat[0]) if arr.ndim else float(arr)
            count = f" ({int((~ok).sum())} of {arr.size} values)" if arr.size > 1 else ""
            unit = f" [{self.unit}]" if self.unit not in ("", "-") else ""
            raise ValueError(f"{self.name} must satisfy {self.range_text()}{unit}; got {first!r}{count}")


def _check_fields(obj: Any) -> None:
    for f in dataclasses.fields(obj):
        if "symbol" in f.metadata:
            value = getattr(obj, f.name)
            if value is None:
                continue
            _info_from_field(f, _group_of(type(obj))).check(value)


def _group_of(cls: type) -> Literal["pair", "settings", "sample"]:
    return {"GearPair": "pair", "ModelSettings": "settings", "SampleParameters": "sample"}[cls.__name__]  # type: ignore[return-value]


def _info_from_field(f: dataclasses.Field, group: Literal["pair", "settings", "sample"]) -> ParameterInfo:
    m = f.metadata
    return ParameterInfo(
        name=f.name,
        group=group,
        symbol=m["symbol"],
        unit=m["unit"],
        default=f.default,
        description=m["description"],
        source=m["source"],
        lower=m["lower"],
        upper=m["upper"],
        lower_open=m["lower_open"],
        upper_open=m["upper_open"],
        choices=m["choices"],
        integer=m["integer"],
    )


@dataclass(frozen=True, kw_only=True)
class GearPair:
    """Spur gear pair: geometry, material, inertia and speed (fixed for a batch).

    The defaults are Table 1 of Mo, Wang et al. (2023) with the readings of the
    physics spec (inertia in kg mm^2, speeds in rpm) and the standard rack
    (ISO 53 profile A) for the tooth proportions.
    """

    teeth_pinion: int = _param(24, symbol="z1", unit="-", description="number of teeth of the pinion (driver)",
                               source="[P T1]", lower=12, upper=200, integer=True)
    teeth_gear: int = _param(40, symbol="z2", unit="-", description="number of teeth of the gear (driven)",
                             source="[P T1]", lower=12, upper=400, integer=True)
    module: float = _param(2.0e-3, symbol="m", unit="m", description="normal module",
                           source="[P T1]", lower=0.0, upper=0.1, lower_open=True)
    pressure_angle_deg: float = _param(20.0, symbol="alpha0", unit="deg", description="pressure angle",
                                       source="[P T1]", lower=10.0, upper=35.0)
    addendum_coefficient: float = _param(1.0, symbol="ha*", unit="-", description="addendum coefficient",
                                         source="[A] standard rack ISO 53 A", lower=0.5, upper=1.5)
    clearance_coefficient: float = _param(0.25, symbol="c*", unit="-", description="tip clearance coefficient",
                                          source="[A] standard rack ISO 53 A", lower=0.1, upper=0.5)
    face_width: float = _param(18.0e-3, symbol="b, L", unit="m", description="face width (contact line length)",
                               source="[P T1]", lower=0.0, upper=1.0, lower_open=True)
    youngs_modulus: float = _param(2.06e11, symbol="E", unit="Pa", description="Young's modulus of both gears",
                                   source="[P T1]", lower=1e9, upper=1e12)
    poisson_ratio: float = _param(0.3, symbol="nu", unit="-", description="Poisson's ratio of both gears",
                                  source="[P T1]", lower=0.0, upper=0.5, lower_open=True, upper_open=True)
    mass_pinion: float = _param(0.81, symbol="m1", unit="kg", description="mass of the pinion",
                                source="[P T1]", lower=0.0, lower_open=True)
    mass_gear: float = _param(1.2, symbol="m2", unit="kg", description="mass of the gear",
                              source="[P T1]", lower=0.0, lower_open=True)
    inertia_pinion: float = _param(1.18e-3, symbol="J1", unit="kg m^2",
                                   description="polar moment of inertia of the pinion",
                                   source="[P T1] printed 1180 'kg/mm^2', read as kg mm^2 (spec 8)",
                                   lower=0.0, lower_open=True)
    inertia_gear: float = _param(5.72e-3, symbol="J2", unit="kg m^2",
                                 description="polar moment of inertia of the gear",
                                 source="[P T1] printed 5720 'kg/mm^2', read as kg mm^2 (spec 8)",
                                 lower=0.0, lower_open=True)
    speed_pinion_rpm: float = _param(2000.0, symbol="n1", unit="rpm", description="pinion speed",
                                     source="[P T1] printed 'rad/min', read as rpm (spec 8)",
                                     lower=0.0, upper=1e5, lower_open=True)
    hub_radius_pinion: float = _param(10.0e-3, symbol="r_int1", unit="m",
                                      description="hub (bore) radius of the pinion, for the fillet foundation",
                                      source="[A] spec 0", lower=0.0, lower_open=True)
    hub_radius_gear: float = _param(15.0e-3, symbol="r_int2", unit="m",
                                    description="hub (bore) radius of the gear, for the fillet foundation",
                                    source="[A] spec 0", lower=0.0, lower_open=True)

    def __post_init__(self) -> None:
        _check_fields(self)

    def replace(self, **changes: Any) -> GearPair:
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True, kw_only=True)
class ModelSettings:
    """Modelling options and numerical settings (fixed for a batch)."""

    contact_mode: str = _param("replace", symbol="-", unit="-",
                               description="how the rough-surface contact stiffness enters the pair stiffness: "
                                           "'replace' Hertz (paper), in 'series' with Hertz, or plain 'hertz'",
                               source="[P Eq 31] spec 3.4", choices=("replace", "series", "hertz"))
    coupling: str = _param("off", symbol="-", unit="-",
                           description="inter-tooth foundation coupling of Eq 32: 'off' or the 'surrogate' of spec 4.3",
                           source="[P Eqs 29-32] spec 4.3", choices=("off", "surrogate"))
    rrms_source: str = _param("wm", symbol="-", unit="-",
                              description="RMS roughness for wear: 'wm' from the W-M profile (Eq 9) "
                                          "or 'ra' = sqrt(pi/2) Ra (Gaussian)",
                              source="[P Eq 9] spec 2", choices=("wm", "ra"))
    roughness_realisation: str = _param("closed_form", symbol="-", unit="-",
                                        description="W-M RMS roughness: phase-averaged 'closed_form', one "
                                                    "realisation for the whole 'study' (surface_seed), or a draw "
                                                    "'per_sample' (a study supplies one seed per sample from its "
                                                    "master seed; the Python API takes a surface_seed input)",
                                        source="spec 2",
                                        choices=("closed_form", "study", "per_sample"))
    surface_seed: int = _param(20231105, symbol="-", unit="-",
                               description="seed of the W-M phases when roughness_realisation = 'study'",
                               source="[A]", lower=0, upper=2**63 - 1, integer=True)
    wm_gamma: float = _param(1.5, symbol="gamma", unit="-", description="W-M frequency density",
                             source="[L: Majumdar-Bhushan 1990]", lower=1.0, upper=3.0, lower_open=True)
    wm_length_scale: float = _param(1.0e-3, symbol="L_r", unit="m", description="W-M sample length",
                                    source="[A][C] spec 2", lower=0.0, upper=1.0, lower_open=True)
    wm_points: int = _param(4096, symbol="N_x", unit="-",
                            description="points over L_r; n_max = floor(ln(N_x/2)/ln gamma)",
                            source="[L: Yan-Komvopoulos 1998]", lower=16, upper=2**22, integer=True)
    ra_extrapolation: bool = _param(False, symbol="-", unit="-",
                                    description="allow Ra outside the 0.4-3.2 um of Table 2 (linear extrapolation)",
                                    source="[A]", choices=(False, True))
    gear_meshing: str = _param("ratio", symbol="-", unit="-",
                               description="meshing count of a gear tooth: N z1/z2 ('ratio') or N ('equal')",
                               source="[A] spec 5", choices=("ratio", "equal"))
    wear_update_steps: int = _param(0, symbol="-", unit="-",
                                    description="0: wear computed with the unworn load sharing (paper); n > 0: "
                                                "update the load sharing with the worn profile n times over N",
                                    source="[A][L: Flodin-Andersson 1997]", lower=0, upper=10000, integer=True)
    contact_loss: bool = _param(False, symbol="-", unit="-",
                                description="nonlinear mesh: contact loss (and back-flank contact beyond the "
                                            "backlash) instead of the paper's linear mesh",
                                source="[A] spec 6", choices=(False, True))
    mesh_damping: str = _param("time_varying", symbol="-", unit="-",
                               description="mesh damping c_m = 2 zeta_m sqrt(k_m m_e): with the 'time_varying' "
                                           "k_m(t) or the 'constant' mean stiffness",
                               source="[P 4] spec 6", choices=("time_varying", "constant"))
    steps_per_mesh: int = _param(128, symbol="-", unit="-",
                                 description="RK4 steps per mesh period (steps are also split at every "
                                             "stiffness jump, and per sample at every switch of the "
                                             "contact-loss force law)",
                                 source="[A] spec 6; chosen by the solve_ivp and step-halving tests",
                                 lower=16, upper=4096, integer=True)
    transient_meshes: int = _param(100, symbol="-", unit="-",
                                   description="mesh periods before the record (100 = 0.125 s at 800 Hz); "
                                               "integrated and discarded by the samples that start static",
                                   source="[A] spec 6; chosen by the longer-transient tests",
                                   lower=0, upper=100000, integer=True)
    initial_state: str = _param("periodic", symbol="-", unit="-",
                                description="'periodic': a sample whose linear-mesh steady state keeps contact "
                                            "starts the record in it (monodromy over one mesh period, no "
                                            "transient); the others, and every sample with 'static', start from "
                                            "static equilibrium and integrate transient_meshes first",
                                source="[A]; [L: Nayfeh-Balachandran 1995, 3.2]", choices=("periodic", "static"))
    record_hunting_periods: int = _param(1, symbol="-", unit="-",
                                         description="hunting periods (lcm(z1, z2) meshes) kept in the record",
                                         source="spec 6", lower=1, upper=100, integer=True)
    vmd_modes: int = _param(4, symbol="K", unit="-", description="number of VMD modes",
                            source="[P 4]", lower=1, upper=16, integer=True)
    vmd_alpha: float = _param(2000.0, symbol="alpha", unit="-", description="VMD bandwidth penalty",
                              source="[A] spec 7", lower=0.0, lower_open=True)
    vmd_tolerance: float = _param(1e-7, symbol="tol", unit="-",
                                  description="VMD stopping tolerance (on the signal scaled by its std)",
                                  source="[A] spec 7", lower=0.0, lower_open=True)
    vmd_max_iterations: int = _param(500, symbol="-", unit="-", description="VMD iteration cap",
                                     source="[L: Dragomiretskiy-Zosso 2014]", lower=1, upper=100000,
                                     integer=True)
    vmd_sample_rate: float = _param(12800.0, symbol="f_s", unit="Hz",
                                    description="sample rate of the signal given to VMD (the record is "
                                                "low-passed and resampled to it)",
                                    source="[A] spec 7", lower=100.0, upper=1e7)
    harmonics: int = _param(3, symbol="-", unit="-",
                            description="mesh harmonics whose amplitudes (and sidebands) are outputs",
                            source="[A]", lower=1, upper=20, integer=True)

    def __post_init__(self) -> None:
        _check_fields(self)


@dataclass(frozen=True, kw_only=True)
class SampleParameters:
    """Defaults of the per-sample parameters (any of them can be a study input)."""

    D: float = _param(1.498, symbol="D", unit="-", description="fractal dimension of the tooth profile",
                      source="[P T2] row Ra 1.6", lower=1.0, upper=2.0, lower_open=True, upper_open=True)
    G: float = _param(0.696e-11, symbol="G", unit="m", description="fractal characteristic scale",
                      source="[P T2] row Ra 1.6", lower=0.0, upper=1e-6, lower_open=True)
    Ra: float | None = _param(None, symbol="Ra", unit="um",
                              description="roughness grade; when given, D and G follow the Table 2 calibration",
                              source="[P T2]", lower=0.0, upper=100.0, lower_open=True)
    torque: float = _param(50.0, symbol="T1", unit="N m", description="pinion torque (T2 = T1 z2/z1)",
                           source="[A][C] spec 0", lower=0.0, lower_open=True)
    meshing_count: float = _param(1.0e8, symbol="N", unit="-",
                                  description="meshing cycles of a pinion tooth (wear)",
                                  source="[P 4] N1..N3 = 0.5e8..1.5e8", lower=0.0)
    hardness: float = _param(6.0e9, symbol="H", unit="Pa", description="hardness of the tooth surface",
                             source="[A] case-hardened steel ~600 HV", lower=1e8, upper=2e10)
    pressure_viscosity: float = _param(2.2e-8, symbol="alpha_pv", unit="1/Pa",
                                       description="pressure-viscosity coefficient; G_w = alpha_pv E'",
                                       source="[A][C] spec 5", lower=0.0, upper=1e-6, lower_open=True)
    kappa_c: float = _param(1.0e-3, symbol="kappa_c", unit="-",
                            description="scale factor of the fractal contact stiffness",
                            source="[C] spec 3.4 (preset 'paper' 1e-3, 'pure' 1)",
                            lower=0.0, lower_open=True)
    mesh_damping_ratio: float = _param(0.07, symbol="zeta_m", unit="-", description="mesh damping ratio",
                                       source="[A][L: Kahraman-Singh 1991]", lower=0.0, upper=1.0)
    support_damping_ratio: float = _param(0.05, symbol="zeta_b", unit="-",
                                          description="support (bearing) damping ratio", source="[A]",
                                          lower=0.0, upper=1.0)
    support_stiffness: float = _param(1.0e8, symbol="k_b", unit="N/m",
                                      description="radial support stiffness of both gears (x and y)",
                                      source="[A][L: Kahraman-Singh]", lower=0.0, lower_open=True)
    friction_coefficient: float = _param(0.1, symbol="mu", unit="-",
                                         description="dry friction coefficient (drives the x DOFs only)",
                                         source="[A] spec 6", lower=0.0, upper=1.0)
    short_period_error: float = _param(5.0e-6, symbol="A_s", unit="m",
                                       description="amplitude of the short-period (mesh-frequency) error",
                                       source="[A] ISO grade 6-7", lower=0.0, upper=1e-3)
    long_period_error_pinion: float = _param(10.0e-6, symbol="A_l1", unit="m",
                                             description="amplitude of the long-period error at the pinion "
                                                         "rotation frequency", source="[A] eccentricity",
                                             lower=0.0, upper=1e-3)
    long_period_error_gear: float = _param(10.0e-6, symbol="A_l2", unit="m",
                                           description="amplitude of the long-period error at the gear "
                                                       "rotation frequency", source="[A] eccentricity",
                                           lower=0.0, upper=1e-3)
    short_period_error_phase: float = _param(0.0, symbol="phi_s", unit="rad",
                                             description="phase of the short-period error", source="[A]",
                                             lower=-100.0, upper=100.0)
    long_period_error_phase_pinion: float = _param(0.0, symbol="phi_1", unit="rad",
                                                   description="phase of the pinion long-period error",
                                                   source="[A]", lower=-100.0, upper=100.0)
    long_period_error_phase_gear: float = _param(0.0, symbol="phi_2", unit="rad",
                                                 description="phase of the gear long-period error",
                                                 source="[A]", lower=-100.0, upper=100.0)
    coupling_factor: float = _param(0.2, symbol="kappa_x", unit="-",
                                    description="strength of the surrogate inter-tooth coupling "
                                                "(coupling = 'surrogate' only)",
                                    source="[A] spec 4.3", lower=0.0, upper=0.5)
    backlash: float = _param(1.0e-4, symbol="b_l", unit="m",
                             description="normal backlash: back-flank contact when the deflection is below "
                                         "-backlash (contact_loss only)",
                             source="[A]", lower=0.0, upper=1e-2)

    def __post_init__(self) -> None:
        _check_fields(self)


#: Per-sample parameter names, in table order.
SAMPLE_PARAMETER_NAMES: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(SampleParameters))


@dataclass(frozen=True, kw_only=True)
class ModelConfig:
    """Everything fixed for a batch: the pair, the settings, the per-sample defaults and the preset name."""

    preset: str = "paper"
    pair: GearPair = field(default_factory=GearPair)
    settings: ModelSettings = field(default_factory=ModelSettings)
    defaults: SampleParameters = field(default_factory=SampleParameters)

    def replace(self, **changes: Any) -> ModelConfig:
        """A copy with parameters changed by name, whichever group they belong to.

        >>> cfg = preset("paper").replace(torque=60.0, contact_mode="series")
        """
        groups: dict[str, dict[str, Any]] = {"pair": {}, "settings": {}, "defaults": {}}
        owner = {**{n: "pair" for n in _names(GearPair)}, **{n: "settings" for n in _names(ModelSettings)},
                 **{n: "defaults" for n in _names(SampleParameters)}}
        new_preset = changes.pop("preset", self.preset)
        for name, value in changes.items():
            if name not in owner:
                raise ValueError(f"unknown model parameter {name!r}; see `gearuq params` for the list")
            groups[owner[name]][name] = value
        return ModelConfig(
            preset=new_preset,
            pair=dataclasses.replace(self.pair, **groups["pair"]) if groups["pair"] else self.pair,
            settings=dataclasses.replace(self.settings, **groups["settings"]) if groups["settings"] else self.settings,
            defaults=dataclasses.replace(self.defaults, **groups["defaults"]) if groups["defaults"] else self.defaults,
        )

    def fixed_values(self) -> dict[str, Any]:
        """Every fixed parameter (pair and settings) by name, for provenance."""
        return {**dataclasses.asdict(self.pair), **dataclasses.asdict(self.settings)}

    def as_dict(self) -> dict[str, Any]:
        """All parameters by name, plus the preset."""
        return {"preset": self.preset, **self.fixed_values(), **dataclasses.asdict(self.defaults)}


def _names(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls))


PRESETS: dict[str, dict[str, Any]] = {
    # Reproduces the paper's trends: calibrated contact scale, literal Table 1 inertias, 'replace' mode.
    "paper": {},
    # Physically literal fractal contact stiffness; roughness then acts on vibration through wear only.
    "pure": {"kappa_c": 1.0},
}


def preset(name: str = "paper", **changes: Any) -> ModelConfig:
    """Model configuration of a named preset (``'paper'`` or ``'pure'``), optionally changed.

    >>> preset("pure").defaults.kappa_c
    1.0
    """
    if name not in PRESETS:
        raise ValueError(f"preset must be one of {', '.join(repr(p) for p in PRESETS)}; got {name!r}")
    return ModelConfig(preset=name).replace(**PRESETS[name], **changes)


@functools.cache
def _rows() -> tuple[ParameterInfo, ...]:
    return tuple(_info_from_field(f, _group_of(cls)) for cls in (GearPair, ModelSettings, SampleParameters)
                 for f in dataclasses.fields(cls))


@functools.cache
def _rows_by_name() -> dict[str, ParameterInfo]:
    return {row.name: row for row in _rows()}


def parameter_table() -> list[ParameterInfo]:
    """Every model parameter with its symbol, unit, default, range and source."""
    return list(_rows())  # built once (the rows are frozen): every batch of the chain looks its inputs up


def parameter_info(name: str) -> ParameterInfo:
    """The table row of one parameter; ValueError for an unknown name."""
    row = _rows_by_name().get(name)
    if row is None:
        raise ValueError(f"unknown model parameter {name!r}; see `gearuq params` for the list")
    return row


def check_sample_values(name: str, values: Any) -> np.ndarray:
    """Validate per-sample values of parameter ``name``; return them as a float array."""
    info = parameter_info(name)
    if info.group != "sample":
        raise ValueError(
            f"{name} is fixed for a batch ({'gear pair' if info.group == 'pair' else 'model setting'}); "
            "it cannot vary per sample"
        )
    arr = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite; got {arr[~np.isfinite(arr)].flat[0]!r}")
    info.check(arr)
    return arr


def mesh_frequency(pair: GearPair) -> float:
    """Mesh frequency f_m = z1 n1 / 60 [Hz]."""
    return pair.teeth_pinion * pair.speed_pinion_rpm / 60.0


def hunting_meshes(pair: GearPair) -> int:
    """Meshes per hunting period: lcm(z1, z2) (every tooth pair recurs)."""
    return math.lcm(pair.teeth_pinion, pair.teeth_gear)
