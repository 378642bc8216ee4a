"""The model a study evaluates, behind one protocol: :class:`Model`.

A model evaluates a batch of samples, describes its outputs (units, long name,
dimensions and their coordinates) and its parameters (the study's inputs), and
says what the archive's provenance should record about it. Execution and the
archive talk to this protocol only; :func:`model_for` is the one place that
knows which model a study declares. Two implementations:

* :class:`GearChainModel`: the gear chain (:func:`gearuq.physics.chain.evaluate_chain`)
  with the study's preset and fixed parameters;
* :class:`EntryPointModel`: a user's batched function ``"package.module:function"``,
  imported on first call in the process that evaluates (a Dask worker, or ``run``
  itself), never when a study is validated or planned.

Models are frozen dataclasses: they are pickled to the Dask workers.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ..physics.params import ModelConfig
from .schema import Study

__all__ = ["Variable", "Evaluation", "Model", "GearChainModel", "EntryPointModel", "model_for", "cf_unit"]

CHAIN_REFERENCE = "gearuq.physics.chain:evaluate_chain"


def cf_unit(unit: str) -> str:
    """The UDUNITS spelling of a unit of the parameter table (``'-'`` is ``'1'``)."""
    return {"-": "1"}.get(unit, unit)


@dataclass(frozen=True)
class Variable:
    """An input or output as the archive stores it: UDUNITS ``units``, ``long_name``, dimensions after ``sample``."""

    name: str
    units: str
    long_name: str
    dims: tuple[str, ...] = ()


@dataclass(frozen=True)
class Evaluation:
    """Outputs ``(n, ...)`` of a batch by name, and why each sample is invalid (``''`` when it is valid)."""

    outputs: dict[str, NDArray[np.float64]]
    invalid: list[str]


class Model(Protocol):
    """What execution and the archive need of a model."""

    @property
    def reference(self) -> str:
        """``'package.module:function'`` of what is evaluated (recorded as the archive's ``model``)."""
        ...

    @property
    def seed_input(self) -> str | None:
        """Name of a per-sample seed input the model needs beyond the design's inputs, or None."""
        ...

    def evaluate(self, inputs: Mapping[str, NDArray[np.float64]]) -> Evaluation:
        """Evaluate a batch: ``inputs`` maps each input name to an array of shape (n,)."""
        ...

    def outputs(self) -> dict[str, Variable]:
        """Every array :meth:`evaluate` returns, in storage order."""
        ...

    def output_coords(self) -> dict[str, NDArray[Any]]:
        """Coordinates of the outputs' dimensions (only those the outputs use)."""
        ...

    def parameters(self, names: tuple[str, ...]) -> dict[str, Variable]:
        """Descriptions of the study's inputs ``names``."""
        ...

    def provenance(self) -> dict[str, Any]:
        """Global attributes of the archive about the model: ``model``, ``preset``, ``model_parameters``, ..."""
        ...

    def warm(self) -> None:
        """Load (or compile) whatever the first evaluation would, before the timed work starts."""
        ...

    def compile_commands(self) -> list[list[str]]:
        """Commands that compile, into the on-disk cache, what :meth:`warm` would otherwise compile in every worker,
        each in a process of its own; none when nothing needs compiling. A local run starts them side by side while
        it starts its workers."""
        ...


@dataclass(frozen=True)
class GearChainModel:
    """The gear chain with a fixed configuration, returning the requested outputs and series."""

    config: ModelConfig
    output_names: tuple[str, ...]
    series: tuple[str, ...] = ()
    latent: tuple[str, ...] = ()  # inputs recorded in the archive but not passed to the chain (Ra of a table2 group)

    @property
    def reference(self) -> str:
        return CHAIN_REFERENCE

    @property
    def seed_input(self) -> str | None:
        return "surface_seed" if self.config.settings.roughness_realisation == "per_sample" else None

    @property
    def tension_invalid(self) -> bool:
        """With the paper's linear mesh (contact_loss off), a sample whose mesh goes into tension is invalid."""
        return not self.config.settings.contact_loss

    def outputs(self) -> dict[str, Variable]:
        from ..physics.chain import OUTPUTS

        names = self.output_names + tuple(n for n, o in OUTPUTS.items()
                                          if o.series in self.series and n not in self.output_names)
        return {n: Variable(n, OUTPUTS[n].unit, OUTPUTS[n].long_name, OUTPUTS[n].dims) for n in names}

    def output_coords(self) -> dict[str, NDArray[Any]]:
        from ..physics.chain import output_coords

        coords = output_coords(self.config)
        used = dict.fromkeys(d for v in self.outputs().values() for d in v.dims)
        return {d: coords[d] for d in used}

    def parameters(self, names: tuple[str, ...]) -> dict[str, Variable]:
        from ..physics.params import parameter_info

        out = {}
        for name in names:
            info = parameter_info(name)
            out[name] = Variable(name, cf_unit(info.unit), f"{info.description} ({info.symbol})")
        return out

    def provenance(self) -> dict[str, Any]:
        fixed = {k: (v if not isinstance(v, float) or np.isfinite(v) else str(v))
                 for k, v in self.config.as_dict().items()}
        return {"model": self.reference, "preset": self.config.preset, "model_parameters": dict(sorted(fixed.items())),
                "model_options": {}}

    def evaluate(self, inputs: Mapping[str, NDArray[np.float64]]) -> Evaluation:
        from ..physics.chain import evaluate_chain

        n = len(next(iter(inputs.values())))
        inputs = {k: v for k, v in inputs.items() if k not in self.latent}
        wanted = list(self.output_names)
        if self.tension_invalid and "contact_loss_fraction" not in wanted:
            wanted.append("contact_loss_fraction")
        result = evaluate_chain(inputs, self.config, outputs=wanted, series=self.series)
        reasons = [""] * n
        if self.tension_invalid:
            frac = result["contact_loss_fraction"]
            reasons = [f"mesh in tension for {100 * f:.1f} % of the record with contact_loss off (the paper's "
                       "linear mesh); set [model] contact_loss = true, or [analysis] on_failure = 'keep_invalid'"
                       if f > 0 else "" for f in frac]
        return Evaluation({k: np.asarray(result.outputs[k], dtype=float) for k in self.outputs()}, reasons)

    def warm(self) -> None:
        from ..physics.chain import evaluate_chain

        evaluate_chain({"torque": np.array([50.0])}, self.config, outputs=list(self.output_names))

    def compile_commands(self) -> list[list[str]]:
        from ..physics.chain import KERNEL_PARTS, kernels_cached

        if kernels_cached():
            return []
        # the dynamics kernel (about 17 s) and the others (about 3.4 s) side by side: the others cost no wall time
        return [[sys.executable, "-c", f"from gearuq.physics.chain import compile_kernels; compile_kernels({part!r})"]
                for part in KERNEL_PARTS]


@dataclass(frozen=True)
class EntryPointModel:
    """A user's batched function ``function(inputs, **options) -> {output: array (n,)}``, dimensionless."""

    entry: str
    output_names: tuple[str, ...]
    options: Mapping[str, Any] = field(default_factory=dict)
    descriptions: Mapping[str, str] = field(default_factory=dict)  # input name -> the study's description

    @property
    def reference(self) -> str:
        return self.entry

    @property
    def seed_input(self) -> str | None:
        return None

    def outputs(self) -> dict[str, Variable]:
        return {n: Variable(n, "1", f"output {n} of {self.entry}") for n in self.output_names}

    def output_coords(self) -> dict[str, NDArray[Any]]:
        return {}

    def parameters(self, names: tuple[str, ...]) -> dict[str, Variable]:
        return {n: Variable(n, "1", self.descriptions.get(n) or n) for n in names}

    def provenance(self) -> dict[str, Any]:
        return {"model": self.reference, "preset": "", "model_parameters": {},
                "model_options": dict(sorted(dict(self.options).items()))}

    def _function(self) -> Callable[..., Mapping[str, Any]]:
        module_name, func_name = self.entry.split(":")
        module = importlib.import_module(module_name)
        func = getattr(module, func_name, None)
        if not callable(func):
            raise TypeError(f"model entry {self.entry!r}: {func_name!r} is not a function of {module_name!r}")
        return func

    def evaluate(self, inputs: Mapping[str, NDArray[np.float64]]) -> Evaluation:
        n = len(next(iter(inputs.values())))
        raw = self._function()(dict(inputs), **self.options)
        out = {}
        for name in self.output_names:
            if name not in raw:
                raise KeyError(f"model entry {self.entry!r} returned no output {name!r}")
            arr = np.asarray(raw[name], dtype=float)
            if arr.shape != (n,):
                raise ValueError(f"model output {name!r} has shape {arr.shape}; expected ({n},), one value "
                                 "per sample")
            out[name] = arr
        return Evaluation(out, [""] * n)

    def warm(self) -> None:
        """Nothing to warm: importing the entry in the worker is part of its first evaluation."""

    def compile_commands(self) -> list[list[str]]:
        return []


def model_for(study: Study) -> GearChainModel | EntryPointModel:
    """The model a study declares: its ``[model] entry``, or the gear chain with its preset and fixed values."""
    if study.model.entry is None:
        return GearChainModel(study.model.config(), study.outputs, study.series,
                              tuple(i.name for i in study.inputs if i.latent))
    return EntryPointModel(study.model.entry, study.outputs, dict(study.model.options),
                           {i.name: i.description for i in study.inputs})
