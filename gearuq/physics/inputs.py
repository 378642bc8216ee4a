"""Resolve a batch of per-sample inputs against a model configuration.

A batch is a mapping of per-sample parameter names (see
:class:`~gearuq.physics.params.SampleParameters`) to arrays of one common
length; parameters not given take the configuration's defaults. ``Ra`` is an
alternative to ``D`` and ``G``: when it is given, both follow the Table 2
calibration, and giving it together with either is an error.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .params import SAMPLE_PARAMETER_NAMES, ModelConfig, check_sample_values, parameter_info
from .surface import fractal_parameters_from_ra

__all__ = ["resolve_inputs", "batch_size"]

# Inputs that are not model parameters but per-sample auxiliary data.
AUXILIARY_INPUTS = ("surface_seed",)


def batch_size(inputs: Mapping[str, Any]) -> int:
    """Common length of the input arrays (1 when all are scalars); ValueError when lengths differ."""
    sizes = {name: np.size(v) for name, v in inputs.items() if np.ndim(v) > 0}
    lengths = set(sizes.values())
    if len(lengths) > 1:
        raise ValueError(f"inputs must all have the same number of samples; got {sizes}")
    for name, v in inputs.items():
        if np.ndim(v) > 1:
            raise ValueError(f"input {name!r} must be one-dimensional (one value per sample); got shape {np.shape(v)}")
    return lengths.pop() if lengths else 1


def resolve_inputs(config: ModelConfig, inputs: Mapping[str, Any]) -> dict[str, NDArray[np.float64]]:
    """Every per-sample parameter as a float array of the batch length, validated.

    Raises ValueError for unknown names, for fixed (per-batch) parameters, for
    ``Ra`` given with ``D`` or ``G``, and for any value outside its range (the
    message names the parameter, the range and the value).
    """
    for name in inputs:
        if name in AUXILIARY_INPUTS:
            continue
        info = parameter_info(name)  # raises for unknown names
        if not info.per_sample:
            raise ValueError(
                f"{name} is a fixed {'gear-pair parameter' if info.group == 'pair' else 'model setting'}: "
                "it is the same for the whole batch and cannot be a per-sample input; "
                "change it in the model configuration instead"
            )
    if "Ra" in inputs and ("D" in inputs or "G" in inputs):
        raise ValueError("give either Ra or D and G: with Ra, D and G follow the Table 2 calibration")
    n = batch_size(inputs)
    defaults = dataclasses.asdict(config.defaults)
    out: dict[str, NDArray[np.float64]] = {}
    for name in SAMPLE_PARAMETER_NAMES:
        value = inputs.get(name, defaults[name])
        if value is None:
            continue
        arr = check_sample_values(name, value)
        out[name] = np.array(np.broadcast_to(arr, (n,)), dtype=float)
    ra = out.get("Ra")
    # an Ra input sets D and G; a default Ra in the configuration too, unless D or G are inputs
    if ra is not None and ("Ra" in inputs or ("D" not in inputs and "G" not in inputs)):
        out["D"], out["G"] = fractal_parameters_from_ra(ra, extrapolate=config.settings.ra_extrapolation)
    for name in AUXILIARY_INPUTS:
        if name in inputs:
            out[name] = np.array(np.broadcast_to(np.asarray(inputs[name]), (n,)))
    return out
