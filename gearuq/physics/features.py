"""Vibration features of the recorded response (spec section 7; paper Figs 18-21).

The paper never says which coordinate its "vibration response" is; the chain uses the elastic
mesh deflection delta(t) as the primary signal (spec 7) and also reports the pinion displacement
and the mesh force. Statistics follow the paper's Fig. 18: max = max|v| and RMS = sqrt(mean v^2),
not demeaned.

Three groups, each from what the integrator and the Fourier series of the record provide:

* :func:`response_features`: maxima, moments, the contact-loss and back-flank fractions, all
  continuous-time statistics accumulated by the integrator (no sampling error);
* :func:`deflection_fourier` and :func:`harmonic_amplitudes`: the Fourier coefficients of delta over
  the record (one hunting period, so periodic: no window, and the jumps of the wear error enter
  through their exact Fourier series), the mesh harmonics and their sidebands;
* :func:`vmd_features`: IMF1 in two readings (see :func:`imf_decomposition`), from VMD of the record
  band-limited and resampled exactly in the frequency domain to the VMD sample rate.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import scipy.fft as sfft  # the batched transforms run about 5x faster than numpy.fft's here
from numpy.typing import NDArray

from .dynamics import DynamicResponse, IntegrationGrid
from .params import ModelSettings
from .vmd import VMDResult, vmd

__all__ = [
    "response_features",
    "deflection_fourier",
    "amplitude_spectrum",
    "harmonic_amplitudes",
    "vmd_signal",
    "record_spectrum",
    "resample_periodic",
    "imf_decomposition",
    "vmd_features",
    "path_average",
]

Array = NDArray[np.float64]


def response_features(stats: Mapping[str, Array], duration: float, static_force: Array) -> dict[str, Array]:
    """Features of the response from the integrator's continuous-time statistics (:data:`STATS` names).

    ``duration`` [s] is the record length, ``static_force`` (n,) the static mesh force T1/r_b1 [N].
    """
    T = duration
    mean = stats["deflection_integral"] / T
    ms = stats["deflection_square_integral"] / T
    var = np.maximum(ms - mean**2, 0.0)
    std = np.sqrt(var)
    mu4 = (stats["deflection_fourth_integral"] / T - 4.0 * mean * stats["deflection_cube_integral"] / T
           + 6.0 * mean**2 * ms - 3.0 * mean**4)
    with np.errstate(divide="ignore", invalid="ignore"):  # a constant response (no excitation) has std 0
        kurtosis = mu4 / var**2
        crest = np.maximum(stats["deflection_max"] - mean, mean - stats["deflection_min"]) / std
    return {
        "vibration_max": stats["deflection_abs_max"],
        "vibration_rms": np.sqrt(ms),
        "vibration_rms_ac": std,
        "vibration_mean": mean,
        "pinion_displacement_max": stats["pinion_abs_max"],
        "pinion_displacement_rms": np.sqrt(stats["pinion_square_integral"] / T),
        "pinion_displacement_x_rms": np.sqrt(stats["pinion_x_square_integral"] / T),
        "mesh_force_max": stats["force_max"],
        "mesh_force_min": stats["force_min"],
        "mesh_force_rms": np.sqrt(stats["force_square_integral"] / T),
        "dynamic_factor": stats["force_max"] / static_force,
        "transmission_error_pp": stats["transmission_error_max"] - stats["transmission_error_min"],
        "kurtosis": kurtosis,
        "crest_factor": crest,
        "contact_loss_fraction": stats["negative_time"] / T,
        "back_flank_contact_fraction": stats["back_contact_time"] / T,
    }


def path_average(grid: IntegrationGrid, values: Array) -> Array:
    """Average over the path of contact s_A..s_E of a quantity of the pair at s, (n,).

    ``values`` (n, n_nodes, 2) at the grid's stage nodes, for the new pair (at s_A + u p_b) and the old
    pair (at s_A + (u + 1) p_b, in the double zone): Simpson's rule per sub-step in the mesh phase u,
    which maps linearly onto s, so the nodes' uneven spacing does not weigh the average.
    """
    w = (grid.end - grid.start)[None, :]
    simpson = np.array([1.0, 4.0, 1.0]) / 6.0
    v = values[:, grid.node_index, :]  # (n, n_sub, 3, 2)
    new = np.sum(w * np.einsum("nsj,j->ns", v[..., 0], simpson), axis=1)  # over u in [0, 1]: s_A .. s_A + p_b
    double = grid.pairs == 2
    old = np.sum(w[:, double] * np.einsum("nsj,j->ns", v[..., 1][:, double], simpson), axis=1)
    return (new + old) / (1.0 + np.sum(w[0, double]))


def deflection_fourier(grid: IntegrationGrid, response: DynamicResponse, wear_error: Array, n_bins: int,
                       record_meshes: int) -> NDArray[np.complex128]:
    """Fourier coefficients c_k of delta over the record, k = 0..n_bins-1 (bin k <-> k / record length).

    delta = q - e_w(u(t)) with q = p + y1 - y2 - e_s - e_l continuous (the states are), so a plain DFT of
    the uniformly sampled q is free of the aliasing that the jumps of e_w would cause; e_w is exactly
    mesh-periodic, so its coefficients (Simpson per sub-step, one-sided at the jumps) enter only at the
    mesh harmonics k = m * record_meshes. ``wear_error`` (n, n_nodes) is e_w at the grid's stage nodes.

    The DFT of q is that of delta plus that of e_w at the uniform nodes, which repeats every mesh period:
    its coefficients are those of one period, at the mesh harmonics only, so q is never formed. The DFT of
    delta is :meth:`DynamicResponse.fourier`: an FFT of each integrated record, and the closed form of each
    record held as its steady orbit.
    """
    M = grid.steps_per_mesh
    # (n, M): e_w at each uniform node (the side the kernel used)
    ew_uniform = wear_error[:, grid.node_index[grid.uniform_substeps, 0]]
    c = response.fourier(n_bins)
    harmonics = np.arange(0, (n_bins - 1) // record_meshes + 1)
    c[:, harmonics * record_meshes] += sfft.rfft(ew_uniform, axis=-1)[:, harmonics] / M
    w = grid.end - grid.start
    u = np.stack([grid.start, 0.5 * (grid.start + grid.end), grid.end], axis=-1)  # (n_sub, 3)
    ew = wear_error[:, grid.node_index]  # (n, n_sub, 3)
    basis = np.exp(-2j * np.pi * harmonics[:, None, None] * u[None])  # (H, n_sub, 3)
    simpson = np.array([1.0, 4.0, 1.0]) / 6.0
    weights = (basis * simpson * w[:, None]).reshape(harmonics.size, -1)  # (H, n_sub * 3): Simpson per sub-step
    flat = ew.reshape(ew.shape[0], -1)
    E = flat @ weights.real.T + 1j * (flat @ weights.imag.T)  # two matrix products (einsum's loops: 15x slower)
    c[:, harmonics * record_meshes] -= E
    return c


def amplitude_spectrum(coefficients: NDArray[np.complex128]) -> Array:
    """One-sided amplitude of each Fourier bin: a sine of amplitude A shows as A at its bin, the mean as itself."""
    amp = 2.0 * np.abs(coefficients)
    amp[:, 0] *= 0.5
    return amp


def harmonic_amplitudes(
    frequency: Array,
    amplitude: Array,
    mesh_frequency: float,
    harmonics: int,
    sideband_offsets: tuple[float, ...],
) -> tuple[Array, Array]:
    """Amplitudes at k f_m (k = 1..harmonics) and at k f_m + offset for each sideband offset.

    Frequencies are matched to the nearest bin (they fall on bins exactly when
    the record spans a hunting period). Returns (harmonic (..., H), sideband (..., H, n_offsets)).
    """
    df = frequency[1] - frequency[0]

    def at(f: NDArray[np.floating]) -> Array:
        idx = np.clip(np.rint(f / df).astype(int), 0, frequency.size - 1)
        return amplitude[..., idx]

    k = np.arange(1, harmonics + 1) * mesh_frequency
    side = k[:, None] + np.asarray(sideband_offsets)[None, :]
    return at(k), at(side.ravel()).reshape(amplitude.shape[:-1] + side.shape)


def vmd_signal(coefficients: NDArray[np.complex128], n_samples: int) -> Array:
    """delta resampled to ``n_samples`` points over the record from its Fourier coefficients: every bin
    below the new Nyquist frequency kept exactly (an ideal low-pass; the spec's FIR decimator would add
    edge transients to this periodic record and keep the aliases of the jumps)."""
    kept = (n_samples + 1) // 2
    Y = np.zeros((coefficients.shape[0], n_samples // 2 + 1), dtype=complex)
    Y[:, :kept] = coefficients[:, :kept] * n_samples
    return sfft.irfft(Y, n=n_samples, axis=-1)


def record_spectrum(x: NDArray[np.floating], sample_rate: float) -> tuple[Array, Array]:
    """One-sided amplitude spectrum of x - mean over a periodic record sampled at ``sample_rate`` [Hz].

    Returns (frequency (n_f,) [Hz], amplitude (..., n_f) in the unit of x): a sine of amplitude A shows
    as A at its bin (:func:`amplitude_spectrum` of the record's Fourier coefficients). Used for stored
    records (the report's spectra of VMD modes); the chain's own spectrum is :func:`deflection_fourier`.
    """
    x = np.atleast_2d(np.asarray(x, dtype=float))
    n = x.shape[-1]
    c = sfft.rfft(x - x.mean(axis=-1, keepdims=True), axis=-1) / n
    return np.fft.rfftfreq(n, 1.0 / sample_rate).astype(np.float64), amplitude_spectrum(c)


def resample_periodic(x: NDArray[np.floating], n_samples: int) -> Array:
    """A periodic record resampled to ``n_samples`` points by the ideal low-pass of :func:`vmd_signal`."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    if n_samples >= x.shape[-1]:
        raise ValueError(f"n_samples must be below the record length {x.shape[-1]}; got {n_samples}")
    return vmd_signal(sfft.rfft(x, axis=-1) / x.shape[-1], n_samples)


def _mesh_lines(multiples: list[float], mesh_frequency: float, sample_rate: float) -> Array:
    """Multiples of f_m as normalised frequencies [cycles per sample], kept below the Nyquist frequency."""
    return np.minimum(np.asarray(multiples) * mesh_frequency / sample_rate, 0.49)


def imf_decomposition(signal: Array, settings: ModelSettings, mesh_frequency: float, *, demeaned: bool,
                      reconstruct: int | None = None, backend: str = "auto") -> VMDResult:
    """VMD of the record in one of two readings, both deterministic and continuous in the inputs.

    ``demeaned=False`` (IMF1 of the deflection as it is, ``imf1_max``): mode 0 is held at zero
    frequency (the reference code's DC option), so IMF1 is the low band that carries the mean;
    the other modes start at f_m, 2 f_m, 4 f_m, ... (the mesh lines dominate every record) and
    adapt. ``demeaned=True`` (``imf1_ac_*``): the mean is removed, mode 0 starts at f_m and adapts,
    and the modes above it are held at 2 f_m, 3 f_m, ..., so the lowest oscillatory mode cannot be
    pulled about by the upper modes changing branch. Both treat the record as periodic (it spans a
    hunting period), which removes the edge effects of the mirror extension.

    The uniform start of the spec (0, 0.125, 0.25, 0.375 cycles per sample) let the modes change
    branch between neighbouring samples and under step halving (IMF1 jumping between about 800 Hz and
    100 Hz); these starts and holds were chosen by the continuity and step-halving tests of
    ``tests/physics/test_imf.py``. ``reconstruct``: the number of modes (from IMF1 up) returned in the time
    domain (:func:`gearuq.physics.vmd.vmd`), default all.
    """
    K = settings.vmd_modes
    fs = settings.vmd_sample_rate
    if demeaned:
        x = signal - signal.mean(axis=-1, keepdims=True)
        init = _mesh_lines([float(k + 1) for k in range(K)], mesh_frequency, fs)
        hold = np.arange(K) > 0
        dc = False
    else:
        x = signal
        init = np.concatenate([[0.0], _mesh_lines([2.0 ** k for k in range(K - 1)], mesh_frequency, fs)])
        hold = np.arange(K) == 0
        dc = True
    return vmd(x, n_modes=K, alpha=settings.vmd_alpha, tol=settings.vmd_tolerance,
               max_iter=settings.vmd_max_iterations, dc=dc, init=init, hold=hold, periodic=True,
               reconstruct=reconstruct, backend=backend)


def vmd_features(signal: Array, settings: ModelSettings, mesh_frequency: float, wanted: set[str],
                 backend: str = "auto") -> dict[str, Array]:
    """The VMD outputs in ``wanted`` (names of :data:`gearuq.physics.outputs.OUTPUTS`), each decomposition
    computed only if one of its outputs is wanted. ``signal`` (n, n_vmd) at ``settings.vmd_sample_rate``."""
    fs = settings.vmd_sample_rate
    out: dict[str, Array] = {}
    as_is = {"imf1_max", "imf1_rms", "vmd_reconstruction_error", "vmd_iterations", "imf_centre_frequency",
             "imf_max", "imf"}
    if wanted & as_is:
        every_mode = bool(wanted & {"vmd_reconstruction_error", "imf_max", "imf"})  # else IMF1 alone
        res = imf_decomposition(signal, settings, mesh_frequency, demeaned=False,
                                reconstruct=None if every_mode else 1, backend=backend)
        imf1 = res.modes[:, 0, :]
        # each only if wanted: the reductions over the modes cost as much as the ADMM iterations themselves
        if "imf1_max" in wanted:
            out["imf1_max"] = np.max(np.abs(imf1), axis=-1)
        if "imf1_rms" in wanted:
            out["imf1_rms"] = np.sqrt(np.mean(imf1 * imf1, axis=-1))
        if "vmd_reconstruction_error" in wanted:
            recon = res.modes.sum(axis=1)
            out["vmd_reconstruction_error"] = (np.linalg.norm(recon - signal, axis=-1)
                                               / np.linalg.norm(signal, axis=-1))
        out["vmd_iterations"] = res.iterations.astype(float)
        out["imf_centre_frequency"] = res.centre_frequency * fs
        if "imf_max" in wanted:
            out["imf_max"] = np.max(np.abs(res.modes), axis=-1)
        if every_mode:
            out["imf"] = res.modes
    if wanted & {"imf1_ac_max", "imf1_ac_frequency"}:
        res = imf_decomposition(signal, settings, mesh_frequency, demeaned=True, reconstruct=1, backend=backend)
        out["imf1_ac_max"] = np.max(np.abs(res.modes[:, 0, :]), axis=-1)
        out["imf1_ac_frequency"] = res.centre_frequency[:, 0] * fs
    return out
