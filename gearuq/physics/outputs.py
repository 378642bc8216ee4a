"""The outputs of the model chain: names, units, definitions, dimensions and coordinates.

:data:`OUTPUTS` is the one table of what :func:`gearuq.physics.chain.evaluate_chain` can return;
the CLI (``gearuq params --outputs``), the docs' output table, the study schema and the archive
all read it. :func:`output_coords` gives the coordinates of every non-sample dimension from the
configuration alone, the same values the chain puts in :attr:`ChainResult.coords`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .dynamics import integration_grid
from .geometry import mesh_geometry
from .params import ModelConfig, preset

__all__ = ["OutputInfo", "OUTPUTS", "SERIES", "DEFAULT_OUTPUTS", "SIDEBANDS", "ChainResult", "output_coords",
           "spectrum_bins", "VMD_AS_IS", "VMD_DEMEANED"]

#: The two VMD decompositions an output can need (see :mod:`gearuq.physics.features`).
VMD_AS_IS = "as_is"
VMD_DEMEANED = "demeaned"


@dataclass(frozen=True)
class OutputInfo:
    """An output of the chain: unit (UDUNITS string), description, and its dimensions after ``sample``.

    ``series`` names the ``series`` request that produces it (None for the features); ``vmd``
    names the VMD decomposition it needs (None, :data:`VMD_AS_IS` or :data:`VMD_DEMEANED`); ``statistics``
    names the group of the integrator's statistics it is computed from (``deflection``, ``force``, ``motion`` or
    ``lateral``, :data:`gearuq.physics._dynamics_layout.STATISTIC_GROUPS`): the integrator accumulates a group only
    when an output asks for it, and integrates the displacements off the line of action only for ``lateral``.
    """

    name: str
    unit: str
    long_name: str
    dims: tuple[str, ...] = ()
    series: str | None = None
    vmd: str | None = None
    statistics: str = "deflection"

    @property
    def needs_vmd(self) -> bool:
        """True if computing the output needs a VMD decomposition."""
        return self.vmd is not None


def _o(name: str, unit: str, long_name: str, dims: tuple[str, ...] = (), series: str | None = None,
       vmd: str | None = None, statistics: str = "deflection") -> tuple[str, OutputInfo]:
    return name, OutputInfo(name, unit, long_name, dims, series, vmd, statistics)


OUTPUTS: dict[str, OutputInfo] = dict([
    _o("vibration_max", "m", "maximum |mesh deflection| over the record (P Fig 18a)"),
    _o("vibration_rms", "m", "RMS of the mesh deflection, not demeaned (P Fig 18b)"),
    _o("vibration_rms_ac", "m", "standard deviation of the mesh deflection"),
    _o("vibration_mean", "m", "mean mesh deflection"),
    _o("pinion_displacement_max", "m", "maximum |pinion displacement along the line of action|",
       statistics="motion"),
    _o("pinion_displacement_rms", "m", "RMS of the pinion displacement along the line of action",
       statistics="motion"),
    _o("pinion_displacement_x_rms", "m", "RMS of the pinion displacement off the line of action (friction)",
       statistics="lateral"),
    _o("mesh_force_max", "N", "maximum dynamic mesh force", statistics="force"),
    _o("mesh_force_min", "N", "minimum dynamic mesh force (negative: mesh in tension, or back-flank contact "
                              "with contact loss)", statistics="force"),
    _o("mesh_force_rms", "N", "RMS of the dynamic mesh force", statistics="force"),
    _o("dynamic_factor", "1", "maximum mesh force / static mesh force T1/r_b1", statistics="force"),
    _o("transmission_error_pp", "m", "peak-to-peak dynamic transmission error r_b1 theta1 - r_b2 theta2",
       statistics="motion"),
    _o("kurtosis", "1", "kurtosis of the demeaned mesh deflection (3: Gaussian)"),
    _o("crest_factor", "1", "max |deflection - mean| / standard deviation"),
    _o("contact_loss_fraction", "1", "fraction of the record with negative mesh deflection (mesh in tension or "
                                     "separated)"),
    _o("back_flank_contact_fraction", "1", "fraction of the record in back-flank contact (contact loss only)"),
    _o("imf1_max", "m", "maximum |IMF1|: IMF1 is the lowest VMD mode of the deflection as it is, centred at zero "
                        "frequency, so it carries the mean (P Fig 21)", vmd=VMD_AS_IS),
    _o("imf1_rms", "m", "RMS of IMF1", vmd=VMD_AS_IS),
    _o("imf1_ac_max", "m", "maximum |IMF1| of the demeaned deflection: its lowest oscillatory VMD mode",
       vmd=VMD_DEMEANED),
    _o("imf1_ac_frequency", "Hz", "centre frequency of the lowest oscillatory VMD mode of the demeaned deflection",
       vmd=VMD_DEMEANED),
    _o("vmd_reconstruction_error", "1", "||sum of VMD modes - signal|| / ||signal|| (diagnostic)", vmd=VMD_AS_IS),
    _o("vmd_iterations", "1", "VMD iterations used", vmd=VMD_AS_IS),
    _o("imf_centre_frequency", "Hz", "centre frequency of each VMD mode, ascending (the first is 0)", ("mode",),
       vmd=VMD_AS_IS),
    _o("imf_max", "m", "maximum |mode| of each VMD mode", ("mode",), vmd=VMD_AS_IS),
    _o("mesh_harmonic_amplitude", "m", "deflection amplitude at k f_m", ("harmonic",)),
    _o("sideband_amplitude", "m", "deflection amplitude at k f_m - f1, + f1, - f2, + f2", ("harmonic", "sideband")),
    _o("wear_depth_max", "m", "maximum wear depth over pinion and gear flanks"),
    _o("wear_depth_max_pinion", "m", "maximum wear depth of the pinion flank (P Figs 7, 8)"),
    _o("wear_depth_max_gear", "m", "maximum wear depth of the gear flank"),
    _o("wear_coefficient_max", "1/N", "maximum time-varying wear coefficient along the path (P Eq 6)"),
    _o("profile_error_max", "m", "maximum wear-induced profile error e_w (P Eq 36)"),
    _o("profile_error_ripple", "m", "peak-to-peak of the wear-induced profile error over a mesh cycle"),
    _o("tvms_mean", "N/m", "time-average of the mesh stiffness (P Figs 12, 13)"),
    _o("tvms_min", "N/m", "minimum mesh stiffness"),
    _o("tvms_max", "N/m", "maximum mesh stiffness"),
    _o("contact_stiffness_mean", "N/m", "mean contact stiffness of a pair over the path (P Fig 10)"),
    _o("rms_roughness", "m", "RMS roughness R_rms used in the wear coefficient (P Eq 9)"),
    _o("fractal_dimension", "1", "fractal dimension D used (sampled, or from Ra by Table 2)"),
    _o("fractal_scale", "m", "fractal scale G used (sampled, or from Ra by Table 2)"),
    # series, on request
    _o("deflection", "m", "mesh deflection time series", ("time",), "time"),
    _o("mesh_force", "N", "mesh force time series", ("time",), "time"),
    _o("pinion_displacement", "m", "pinion displacement along the line of action", ("time",), "time"),
    _o("deflection_spectrum", "m", "one-sided amplitude spectrum of the demeaned deflection", ("frequency",),
       "spectrum"),
    _o("wear_pinion", "m", "wear depth of the pinion flank along the line of action", ("position",), "wear"),
    _o("wear_gear", "m", "wear depth of the gear flank along the line of action", ("position",), "wear"),
    _o("imf", "m", "VMD modes of the deflection at the VMD sample rate", ("mode", "vmd_time"), "modes", VMD_AS_IS),
    _o("mesh_stiffness", "N/m", "mesh stiffness over one mesh cycle", ("phase",), "tvms"),
    _o("profile_error", "m", "wear-induced profile error over one mesh cycle", ("phase",), "tvms"),
])

SERIES = ("time", "spectrum", "wear", "modes", "tvms")
DEFAULT_OUTPUTS = tuple(n for n, o in OUTPUTS.items() if o.series is None)
SIDEBANDS = ("-f1", "+f1", "-f2", "+f2")


@dataclass
class ChainResult:
    """Outputs of :func:`evaluate_chain`: arrays (n_samples, ...) by name, with their coordinates and units."""

    outputs: dict[str, NDArray[Any]]
    coords: dict[str, NDArray[Any]] = field(default_factory=dict)

    def __getitem__(self, name: str) -> NDArray[Any]:
        return self.outputs[name]

    @property
    def units(self) -> dict[str, str]:
        return {n: OUTPUTS[n].unit for n in self.outputs}

    def dims(self, name: str) -> tuple[str, ...]:
        """Dimensions of output ``name``, ``sample`` first."""
        return ("sample",) + OUTPUTS[name].dims


def spectrum_bins(config: ModelConfig, record_meshes: int, duration: float, with_signal: bool) -> int:
    """Fourier bins of the record the features use: the mesh harmonics and their sidebands, and with
    ``with_signal`` every bin below half the VMD sample rate (the VMD signal, the spectrum)."""
    s = config.settings
    n_vmd = int(round(duration * s.vmd_sample_rate))
    top = (s.harmonics + 1) * record_meshes + 1
    n_bins = max((n_vmd + 1) // 2 if with_signal else 0, top)
    return min(n_bins, record_meshes * s.steps_per_mesh // 2)


def output_coords(config: ModelConfig | None = None) -> dict[str, NDArray[Any]]:
    """Coordinates of every non-sample dimension of the outputs, from the configuration alone.

    ``harmonic``, ``sideband``, ``mode``, ``time`` [s], ``frequency`` [Hz],
    ``position`` (LOA coordinate of the wear profiles) [m], ``phase`` (mesh
    phase of the TVMS over one cycle) [-], ``vmd_time`` [s]. The chain fills
    ``ChainResult.coords`` with the same values.
    """
    config = preset("paper") if config is None else config
    s = config.settings
    geometry = mesh_geometry(config.pair)
    grid = integration_grid(geometry, s.steps_per_mesh)
    M = s.steps_per_mesh
    fm = geometry.mesh_frequency
    record = geometry.hunting_meshes * s.record_hunting_periods
    T = record / fm
    n_vmd = int(round(T * s.vmd_sample_rate))
    time_axis = (s.transient_meshes + np.arange(record * M) / M) / fm
    freq = np.arange(spectrum_bins(config, record, T, True)) / T
    pos = grid.nodes.positions.reshape(-1)
    valid = np.isfinite(pos)
    order = np.lexsort((-grid.nodes.pairs, grid.nodes.phase))
    return {
        "harmonic": np.arange(1, s.harmonics + 1),
        "sideband": np.array(SIDEBANDS, dtype=object),
        "mode": np.arange(1, s.vmd_modes + 1),
        "time": time_axis,
        "frequency": freq[freq < 0.5 * s.vmd_sample_rate],
        "position": np.sort(pos[valid], kind="stable"),
        "phase": grid.nodes.phase[order],
        "vmd_time": time_axis[0] + np.arange(n_vmd) / s.vmd_sample_rate,
    }
