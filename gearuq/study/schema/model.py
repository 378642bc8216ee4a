"""A validated study: frozen dataclasses built by :func:`~gearuq.study.schema.parse_study` and nothing else."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..distributions import Distribution, JointDistribution

if TYPE_CHECKING:
    from ...physics.params import ModelConfig

__all__ = ["Study", "InputSpec", "ModelSpec", "ExecutionSpec", "AnalysisSpec", "evaluation_count", "content_hash",
           "evaluation_hash"]


@dataclass(frozen=True)
class InputSpec:
    """A sampled input: its distribution (or grid values) in the parameter's unit, and its group."""

    name: str
    unit: str
    distribution: Distribution | None
    values: tuple[float, ...] | None  # grid levels
    group: str | None
    declared_units: str | None = None
    description: str = ""
    dependence: str = ""  # how it depends on the other inputs of its group ('' when independent)
    latent: bool = False  # recorded in the archive but not passed to the model (Ra of a table2 roughness group)

    @property
    def is_constant(self) -> bool:
        return self.distribution is not None and self.distribution.is_constant

    @property
    def distribution_text(self) -> str:
        """The distribution in words, as the archive's ``distribution`` attribute records it."""
        if self.distribution is not None:
            return self.distribution.describe()
        return self.dependence or "grid values"


@dataclass(frozen=True)
class ModelSpec:
    """The model of a study: the gear chain with a preset and fixed values, or a user entry point."""

    preset: str = "paper"
    entry: str | None = None  # "package.module:function"; None = the gear chain
    fixed: Mapping[str, Any] = field(default_factory=dict)  # parameter name -> value (gear chain)
    options: Mapping[str, Any] = field(default_factory=dict)  # keyword arguments of a user entry point

    @property
    def is_gear(self) -> bool:
        return self.entry is None

    def config(self) -> ModelConfig:
        """The gear chain's :class:`~gearuq.physics.params.ModelConfig` (preset plus fixed values)."""
        from ...physics.params import preset

        return preset(self.preset, **dict(self.fixed))


@dataclass(frozen=True)
class ExecutionSpec:
    """``[execution]``: where and in which chunks the design is evaluated (defaults: the key table's)."""

    scheduler: str
    workers: int | None  # None: one per core
    chunk_size: int
    max_evaluations: int


@dataclass(frozen=True)
class AnalysisSpec:
    """``[analysis]``: how the stored outputs are analysed (defaults: the key table's)."""

    confidence_level: float
    resamples: int
    on_failure: str
    convergence: bool
    target_halfwidth: float = 0.05
    max_evaluations: int | None = None  # budget of the convergence rounds (None: no rounds by evaluations)
    max_wall_time: float | None = None  # time guard of the rounds [s]
    transform: Mapping[str, str] = field(default_factory=dict)  # analysed output -> 'raw' | 'log' | 'rank'
    on_nonpositive: str = "error"
    second_opinion: str = "pawn"

    @property
    def has_budget(self) -> bool:
        """True when ``run`` doubles N in rounds until the target is reached (a budget is declared)."""
        return self.max_evaluations is not None or self.max_wall_time is not None

    def transform_of(self, output: str) -> str:
        return self.transform.get(output, "raw")

    def settings(self) -> dict[str, Any]:
        """The settings as plain values (the archive's ``analysis_settings``)."""
        out = dataclasses.asdict(self)
        out["transform"] = dict(self.transform)
        return out


@dataclass(frozen=True)
class Study:
    """A validated study. ``sha256`` identifies its parsed content (whitespace and comments do not count)."""

    name: str
    design: str
    samples: int | None
    seed: int
    second_order: bool
    levels: int
    description: str
    model: ModelSpec
    inputs: tuple[InputSpec, ...]
    outputs: tuple[str, ...]
    series: tuple[str, ...]
    execution: ExecutionSpec
    analysis: AnalysisSpec
    text: str
    content: Mapping[str, Any]
    path: Path | None = None
    joints: Mapping[str, JointDistribution] = field(default_factory=dict)  # group -> its joint distribution

    @property
    def sha256(self) -> str:
        return content_hash(self.content)

    @property
    def evaluation_sha256(self) -> str:
        """sha256 of what determines the evaluations: the content without [analysis]. Two studies with the same
        one share their samples, so an archive can be re-analysed (or resumed) under a changed [analysis]."""
        return evaluation_hash(self.content)

    @property
    def varying(self) -> tuple[InputSpec, ...]:
        """Inputs that span a design dimension (constants excluded)."""
        return tuple(i for i in self.inputs if not i.is_constant)

    @property
    def groups(self) -> tuple[str, ...] | None:
        """Group of each varying input (an ungrouped input is its own group), or None without any group."""
        if not any(i.group for i in self.varying):
            return None
        return tuple(i.group or i.name for i in self.varying)

    @property
    def factors(self) -> tuple[str, ...]:
        """Names the sensitivity indices are reported for: groups in order of appearance, or inputs."""
        g = self.groups
        if g is None:
            return tuple(i.name for i in self.varying)
        return tuple(dict.fromkeys(g))

    @property
    def factor_inputs(self) -> dict[str, list[str]]:
        """Factor -> the varying inputs it moves (a group's inputs, or an ungrouped input itself), in order."""
        out: dict[str, list[str]] = {}
        for i in self.varying:
            out.setdefault(i.group or i.name, []).append(i.name)
        return out

    @property
    def evaluations_per_base_sample(self) -> int:
        """Evaluations per base sample of a sobol design (F + 2, or 2F + 2 with second order)."""
        f = len(self.factors)
        return 2 * f + 2 if self.second_order else f + 2

    @property
    def n_evaluations(self) -> int:
        return evaluation_count(self.design, self.samples, len(self.factors), self.second_order,
                                [len(i.values or ()) for i in self.varying])

    def with_samples(self, samples: int) -> Study:
        """The same study with another base sample count (``run --extend``)."""
        content = json.loads(json.dumps(self.content))
        content["study"]["samples"] = samples
        return dataclasses.replace(self, samples=samples, content=content)


def evaluation_count(design: str, samples: int | None, n_factors: int, second_order: bool,
                     grid_levels: list[int]) -> int:
    """Model evaluations a design needs."""
    if design == "grid":
        return int(math.prod(grid_levels)) if grid_levels else 0
    n = int(samples or 0)
    if design == "sobol":
        return n * (2 * n_factors + 2 if second_order else n_factors + 2)
    if design == "morris":
        return n * (n_factors + 1)
    return n  # lhs, mc


def evaluation_hash(content: Mapping[str, Any]) -> str:
    """sha256 of parsed TOML content without its [analysis] table."""
    return content_hash({k: v for k, v in content.items() if k != "analysis"})


def content_hash(content: Mapping[str, Any]) -> str:
    """sha256 of the canonical JSON of parsed TOML content."""
    return hashlib.sha256(json.dumps(content, sort_keys=True, separators=(",", ":")).encode()).hexdigest()
