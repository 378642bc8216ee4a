"""The whole model chain for a batch of samples: one entry point, :func:`evaluate_chain`.

Order (Mo, Wang et al. 2023, Fig. 6): rough surface (R_rms) -> fractal contact
stiffness and TVMS with load sharing -> Archard wear along the profile ->
wear-induced profile error -> 6-DOF dynamics -> vibration features and VMD.

The chain knows the order; the stages are pure functions in their own modules,
and what each output means is :data:`gearuq.physics.outputs.OUTPUTS`.
Gear geometry, elasticity and speeds are fixed for a batch (the structural
compliances are computed once per pair and step count); everything else may
vary per sample. A sample's outputs do not depend on the other samples of its
batch: every stage works element by element (iterative solves converge per
element, the integrator and VMD run per sample).
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Mapping
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validation import require_choice
from .dynamics import IntegrationGrid, dynamic_parameters, dynamic_tables, integration_grid, simulate
from .features import (
    amplitude_spectrum,
    deflection_fourier,
    harmonic_amplitudes,
    imf_decomposition,
    path_average,
    response_features,
    vmd_features,
    vmd_signal,
)
from .geometry import MeshGeometry, mesh_geometry
from .inputs import batch_size, resolve_inputs
from .outputs import DEFAULT_OUTPUTS, OUTPUTS, SERIES, SIDEBANDS, ChainResult, output_coords, spectrum_bins
from .params import ModelConfig, preset
from .stiffness import MeshStiffness, StructuralCompliance, mesh_stiffness, structural_compliance
from .surface import wear_roughness
from .wear import profile_error, tooth_wear

# OUTPUTS, SERIES, ... are re-exported here: gearuq.physics.chain is where the study layer and users import them
__all__ = ["evaluate_chain", "paper_grid_inputs", "compile_kernels", "kernels_cached", "OUTPUTS", "SERIES",
           "DEFAULT_OUTPUTS", "SIDEBANDS", "ChainResult", "output_coords"]


@lru_cache(maxsize=16)
def _structural(geometry: MeshGeometry, steps_per_mesh: int) -> StructuralCompliance:
    return structural_compliance(geometry, integration_grid(geometry, steps_per_mesh).nodes.positions)


def _requested(outputs: Iterable[str] | None, series: Iterable[str]) -> tuple[list[str], tuple[str, ...]]:
    series = tuple(series)
    for s_name in series:
        if s_name not in SERIES:
            raise ValueError(f"series must be among {', '.join(SERIES)}; got {s_name!r}")
    wanted = list(DEFAULT_OUTPUTS if outputs is None else outputs)
    for name in wanted:
        if name not in OUTPUTS:
            raise ValueError(f"unknown output {name!r}; known outputs: {', '.join(OUTPUTS)}")
    wanted += [n for n, o in OUTPUTS.items() if o.series in series and n not in wanted]
    return wanted, series


def evaluate_chain(
    inputs: Mapping[str, ArrayLike] | None = None,
    config: ModelConfig | None = None,
    *,
    outputs: Iterable[str] | None = None,
    series: Iterable[str] = (),
    backend: str = "auto",
    stiffness_backend: str | None = None,
    timings: dict[str, float] | None = None,
) -> ChainResult:
    """Evaluate the coupled roughness-wear-dynamics chain for a batch of samples.

    Parameters
    ----------
    inputs : mapping of name -> array (n_samples,), optional
        Any per-sample model parameter (``python -m gearuq params``): ``D``, ``G`` or
        ``Ra`` [um], ``torque`` [N m], ``meshing_count``, ``hardness`` [Pa], ... Missing
        ones take the configuration's defaults; scalars broadcast.
    config : ModelConfig, optional
        Fixed parameters and settings; default ``preset('paper')``.
    outputs : iterable of str, optional
        Names from :data:`OUTPUTS` to return (default: every scalar and vector
        feature). VMD runs only when a VMD output is requested.
    series : iterable of str
        Any of ``'time'`` (deflection, mesh force, pinion displacement), ``'spectrum'``,
        ``'wear'`` (profiles along the path), ``'modes'`` (VMD modes), ``'tvms'``.
    backend : {'auto', 'numba', 'numpy'}
        Compiled kernels (default when numba is available) or the plain numpy path.
    stiffness_backend : {'auto', 'numba', 'numpy'}, optional
        The contact solve's own choice (default: ``backend``), so that the dynamics paths can be compared on
        one stiffness: the compiled and numpy contact solves agree to rounding, not to the bit.
    timings : dict, optional
        If given, receives the wall time [s] of each stage: ``stiffness``, ``wear``,
        ``dynamics``, ``vmd`` and ``features``.

    Returns
    -------
    ChainResult
        ``result.outputs[name]`` is (n_samples, ...) in SI units (``result.units``);
        ``result.coords`` holds ``time`` [s], ``frequency`` [Hz], ``position`` [m],
        ``phase`` [-], ``mode``, ``harmonic``, ``sideband``, ``vmd_time`` [s] as needed.
    """
    config = preset("paper") if config is None else config
    inputs = dict(inputs or {})
    wanted, series = _requested(outputs, series)
    want = set(wanted)
    if batch_size(inputs) == 0:
        raise ValueError("the batch is empty")
    values = resolve_inputs(config, inputs)
    s = config.settings
    pair = config.pair
    geometry = mesh_geometry(pair)
    grid = integration_grid(geometry, s.steps_per_mesh)
    clock = _Clock(timings)

    # 1-3. rough surface, fractal contact and TVMS with load sharing
    R_rms = wear_roughness(config, values)
    mesh = _mesh_stiffness(config, values, geometry, grid, backend if stiffness_backend is None else stiffness_backend)
    clock.lap("stiffness")
    # 4-5. Archard wear along the profile and the wear-induced profile error
    wear = tooth_wear(geometry, mesh, meshing_count=values["meshing_count"], rms_roughness=R_rms,
                      pressure_viscosity=values["pressure_viscosity"], gear_meshing=s.gear_meshing,
                      update_steps=s.wear_update_steps)
    e_w = profile_error(wear)
    clock.lap("wear")
    # 6. dynamics
    params = dynamic_parameters(pair, geometry, values, mesh.total_force)
    tables = dynamic_tables(geometry, grid, mesh, e_w, values, s, params.equivalent_mass)
    record = geometry.hunting_meshes * s.record_hunting_periods
    response = simulate(geometry, grid, tables, params, transient_meshes=s.transient_meshes, record_meshes=record,
                        contact_loss=s.contact_loss, initial_state=s.initial_state, keep_series="deflection" in want,
                        statistics={OUTPUTS[n].statistics for n in want}, backend=backend)
    clock.lap("dynamics")
    # 7. features
    out: dict[str, NDArray[Any]] = response_features(response.stats, response.duration, mesh.total_force)
    need_vmd = any(OUTPUTS[n].needs_vmd for n in want)
    need_signal = need_vmd or "deflection_spectrum" in want
    if need_signal or want & {"mesh_harmonic_amplitude", "sideband_amplitude"}:
        n_bins = spectrum_bins(config, record, response.duration, need_signal)
        c = deflection_fourier(grid, response, e_w, n_bins, record)
        amp = amplitude_spectrum(c)
        freq = np.arange(n_bins) / response.duration
        offsets = (-geometry.pinion_frequency, geometry.pinion_frequency, -geometry.gear_frequency,
                   geometry.gear_frequency)
        out["mesh_harmonic_amplitude"], out["sideband_amplitude"] = harmonic_amplitudes(
            freq, amp, geometry.mesh_frequency, s.harmonics, offsets)
        below = freq < 0.5 * s.vmd_sample_rate
        out["deflection_spectrum"] = np.where(np.arange(n_bins)[below] == 0, 0.0, amp[:, below])  # of delta - mean
        if need_vmd:
            signal = vmd_signal(c, int(round(response.duration * s.vmd_sample_rate)))
            clock.lap("features")
            out.update(vmd_features(signal, s, geometry.mesh_frequency, want,
                                    backend="numpy" if backend == "numpy" else "auto"))
            clock.lap("vmd")
    p_max, g_max = wear.max_depth()
    out.update({
        "wear_depth_max": np.maximum(p_max, g_max), "wear_depth_max_pinion": p_max, "wear_depth_max_gear": g_max,
        "wear_coefficient_max": np.nanmax(wear.coefficient, axis=(1, 2)),
        "profile_error_max": e_w.max(axis=-1), "profile_error_ripple": np.ptp(e_w, axis=-1),
        "tvms_mean": tables.mean_stiffness(grid), "tvms_min": mesh.stiffness.min(axis=-1),
        "tvms_max": mesh.stiffness.max(axis=-1),
        "contact_stiffness_mean": path_average(grid, mesh.contact_stiffness),
        "rms_roughness": R_rms, "fractal_dimension": values["D"], "fractal_scale": values["G"],
    })
    if "deflection" in want and response.mesh_force is not None and response.pinion_displacement is not None:
        out.update(deflection=response.deflection, mesh_force=response.mesh_force,
                   pinion_displacement=response.pinion_displacement)
    if "wear_pinion" in want:
        _, out["wear_pinion"], out["wear_gear"] = wear.profile()
    if "mesh_stiffness" in want:
        order = np.lexsort((-grid.nodes.pairs, grid.nodes.phase))
        out["mesh_stiffness"], out["profile_error"] = mesh.stiffness[:, order], e_w[:, order]
    result = _assemble(wanted, out, config)
    clock.lap("features")
    return result


def _mesh_stiffness(config: ModelConfig, values: Mapping[str, NDArray[np.float64]], geometry: MeshGeometry,
                    grid: IntegrationGrid, backend: str) -> MeshStiffness:
    """TVMS with load sharing at the grid's nodes (steps 1-3 of :func:`evaluate_chain`), per sample."""
    s = config.settings
    return mesh_stiffness(
        geometry, grid.nodes, torque=values["torque"], D=values["D"], G=values["G"], hardness=values["hardness"],
        kappa_c=values["kappa_c"], coupling_factor=values["coupling_factor"], contact_mode=s.contact_mode,
        coupling=s.coupling, gamma=s.wm_gamma, structural=_structural(geometry, s.steps_per_mesh), backend=backend,
    )


def _assemble(wanted: list[str], computed: Mapping[str, Any], config: ModelConfig) -> ChainResult:
    """The requested outputs, as float arrays in the order asked, with the coordinates of their dimensions."""
    outputs = {n: np.asarray(computed[n], dtype=float) for n in wanted}
    dims = {d for n in wanted for d in OUTPUTS[n].dims}
    coords = {d: v for d, v in output_coords(config).items() if d in dims} if dims else {}
    return ChainResult(outputs, coords)


class _Clock:
    """Accumulates stage wall times into a dict (no-op without one)."""

    def __init__(self, into: dict[str, float] | None) -> None:
        self.into = into
        self.t = time.perf_counter()

    def lap(self, stage: str) -> None:
        if self.into is not None:
            now = time.perf_counter()
            self.into[stage] = self.into.get(stage, 0.0) + now - self.t
            self.t = now


def paper_grid_inputs() -> dict[str, NDArray[np.float64]]:
    """The paper's design: Ra in {0.4, 0.8, 1.6, 3.2} um by N in {0, 0.5e8, 1e8, 1.5e8} (16 samples, Ra-major).

    >>> result = evaluate_chain(paper_grid_inputs(), preset("paper"))   # doctest: +SKIP
    """
    ra, n = np.meshgrid([0.4, 0.8, 1.6, 3.2], [0.0, 0.5e8, 1.0e8, 1.5e8], indexing="ij")
    return {"Ra": ra.ravel(), "meshing_count": n.ravel()}


def kernels_cached() -> bool:
    """Whether numba's on-disk cache holds the chain's dynamics kernel (about 17 s to compile) and its contact solve
    (about 3 s), compiled from their sources (the other kernels take about 1 s)."""
    from ._dynamics_kernel import kernel_cached
    from ._stiffness_kernel import kernel_cached as contact_cached

    return kernel_cached() and contact_cached()


#: The parts of :func:`compile_kernels`, each compiled in a process of its own by a cold run, side by side.
KERNEL_PARTS = ("dynamics", "others")


def compile_kernels(part: str = "all") -> None:
    """Compile (or load) the chain's numba kernels, and leave them in numba's on-disk cache.

    ``part``: ``'dynamics'``, the dynamics kernel (about 17 s; one sample with contact loss, on the numpy contact
    solve) and its gather of lane blocks; ``'others'``, the contact solve and VMD (about 3.4 s); each with the types
    of a chain evaluation. ``'all'``: both, one after the other. The study layer runs the two parts in processes of
    their own while a cold run starts its workers (on two cores the others then cost no wall time).
    """
    require_choice("part", part, KERNEL_PARTS + ("all",))
    config = preset("paper", contact_loss=True)
    one = {"torque": np.array([50.0])}
    if part == "all":
        for each in KERNEL_PARTS:
            compile_kernels(each)
    elif part == "dynamics":
        evaluate_chain(one, config, outputs=["vibration_max"], stiffness_backend="numpy")
        from ._dynamics_kernel import gather_lane_blocks  # used only for a subset of a batch's samples

        gather_lane_blocks(np.zeros((1, 1)), np.zeros(1, dtype=np.int64))
    else:
        s = config.settings
        geometry = mesh_geometry(config.pair)
        grid = integration_grid(geometry, s.steps_per_mesh)
        _mesh_stiffness(config, resolve_inputs(config, one), geometry, grid, "auto")
        t = output_coords(config)["vmd_time"]  # the chain's VMD signal: its record at the VMD sample rate
        imf_decomposition(np.sin(2.0 * np.pi * geometry.mesh_frequency * t)[None, :], s, geometry.mesh_frequency,
                          demeaned=False, reconstruct=1)
