"""The physics layer: pure functions on numpy arrays, vectorised over a leading sample axis, SI units.

Start with :func:`evaluate_chain` (the whole model for a batch of samples) and :data:`OUTPUTS` (what it
returns, with units), or :func:`preset` for a configuration; every stage is a public function of its
module and is exported here: surface (W-M roughness), contact (fractal contact stiffness), stiffness
(TVMS), wear (Archard wear, profile error), dynamics (the 6-DOF integrator), features and vmd.

It imports numpy and scipy (and numba for the compiled kernels, on first use) only; nothing of
the study stack (xarray, dask, zarr, SALib, matplotlib).
"""

from __future__ import annotations

from .chain import evaluate_chain, paper_grid_inputs
from .contact import (
    domain_extension_factor,
    fractal_contact_constants,
    fractal_contact_stiffness,
    largest_spot_area,
)
from .dynamics import (
    DynamicParameters,
    DynamicResponse,
    DynamicTables,
    IntegrationGrid,
    dynamic_parameters,
    dynamic_tables,
    equivalent_mass,
    integration_grid,
    natural_frequencies,
    simulate,
)
from .features import (
    deflection_fourier,
    harmonic_amplitudes,
    imf_decomposition,
    path_average,
    record_spectrum,
    resample_periodic,
    response_features,
    vmd_features,
    vmd_signal,
)
from .geometry import MeshGeometry, mesh_geometry
from .inputs import resolve_inputs
from .outputs import DEFAULT_OUTPUTS, OUTPUTS, SERIES, ChainResult, OutputInfo, output_coords
from .params import (
    PRESETS,
    GearPair,
    ModelConfig,
    ModelSettings,
    SampleParameters,
    parameter_table,
    preset,
)
from .stiffness import (
    MeshStiffness,
    mesh_stiffness,
    structural_compliance,
    tooth_compliance,
    tvms,
    uniform_phase_grid,
)
from .surface import (
    fractal_parameters_from_ra,
    rms_roughness,
    wear_roughness,
    wm_phases,
    wm_profile,
    wm_rms_closed_form,
    wm_surface,
)
from .vmd import VMDResult  # the function is gearuq.physics.vmd.vmd: the name vmd is the module's
from .wear import WearResult, profile_error, tooth_wear, wear_coefficient

__all__ = [
    "DEFAULT_OUTPUTS",
    "OUTPUTS",
    "PRESETS",
    "SERIES",
    "ChainResult",
    "DynamicParameters",
    "DynamicResponse",
    "DynamicTables",
    "GearPair",
    "IntegrationGrid",
    "MeshGeometry",
    "MeshStiffness",
    "ModelConfig",
    "ModelSettings",
    "OutputInfo",
    "SampleParameters",
    "VMDResult",
    "WearResult",
    "deflection_fourier",
    "domain_extension_factor",
    "dynamic_parameters",
    "dynamic_tables",
    "equivalent_mass",
    "evaluate_chain",
    "fractal_contact_constants",
    "fractal_contact_stiffness",
    "fractal_parameters_from_ra",
    "harmonic_amplitudes",
    "imf_decomposition",
    "integration_grid",
    "largest_spot_area",
    "mesh_geometry",
    "mesh_stiffness",
    "natural_frequencies",
    "output_coords",
    "paper_grid_inputs",
    "parameter_table",
    "path_average",
    "preset",
    "profile_error",
    "resolve_inputs",
    "response_features",
    "rms_roughness",
    "simulate",
    "structural_compliance",
    "tooth_compliance",
    "tooth_wear",
    "tvms",
    "uniform_phase_grid",
    "vmd_features",
    "vmd_signal",
    "record_spectrum",
    "resample_periodic",
    "wear_coefficient",
    "wear_roughness",
    "wm_phases",
    "wm_profile",
    "wm_rms_closed_form",
    "wm_surface",
]
