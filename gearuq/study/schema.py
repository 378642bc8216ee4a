"""Study files: TOML -> a validated, frozen :class:`Study`.

Every check runs before anything is evaluated, and every problem is reported at
once (file, TOML key, what is wrong, what is allowed, a suggestion for a
misspelt key; the line and column when the file is not TOML). Nothing here runs
or imports user code: a declared ``[model] entry`` is only checked for its form.

The reference of every key is ``docs/study-file.md``.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import json
import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..physics.params import PRESETS, parameter_table
from .distributions import DISTRIBUTIONS, Distribution, make_distribution
from .errors import Problem, StudyError

__all__ = [
    "Study",
    "InputSpec",
    "ModelSpec",
    "ExecutionSpec",
    "AnalysisSpec",
    "load_study",
    "parse_study",
    "DESIGNS",
    "UNIT_CONVERSIONS",
    "DEFAULT_MAX_EVALUATIONS",
]

DESIGNS = ("sobol", "grid", "lhs", "morris", "mc")
SCHEDULER_WORDS = ("local", "synchronous")
ON_FAILURE = ("drop", "refuse", "keep_invalid")
DEFAULT_MAX_EVALUATIONS = 200_000
DEFAULT_CHUNK_SIZE = 256
DEFAULT_RESAMPLES = 1000
NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")
IDENT_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]{0,63}$")
ENTRY_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*:[A-Za-z_][A-Za-z0-9_]*$")
SCHEDULER_RE = re.compile(r"^(tcp|tls|ucx|inproc)://[A-Za-z0-9_.\-\[\]:]+$")

# unit of the parameter -> {accepted spelling: factor to that unit}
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

SECTIONS = ("study", "model", "inputs", "outputs", "execution", "analysis")
STUDY_KEYS = ("name", "design", "samples", "seed", "second_order", "description", "levels")
INPUT_KEYS = ("distribution", "bounds", "mean", "std", "mu", "sigma", "mode", "value", "values", "levels",
              "spacing", "group", "units", "description")
OUTPUT_KEYS = ("names", "series")
EXECUTION_KEYS = ("scheduler", "workers", "chunk_size", "max_evaluations")
ANALYSIS_KEYS = ("confidence_level", "resamples", "on_failure", "convergence")
MODEL_RESERVED = ("preset", "entry", "options")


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

    @property
    def is_constant(self) -> bool:
        return self.distribution is not None and self.distribution.is_constant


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

    def config(self):
        """The gear chain's :class:`~gearuq.physics.params.ModelConfig` (preset plus fixed values)."""
        from ..physics.params import preset

        return preset(self.preset, **dict(self.fixed))


@dataclass(frozen=True)
class ExecutionSpec:
    scheduler: str = "local"
    workers: int | None = None  # None: one per core
    chunk_size: int = DEFAULT_CHUNK_SIZE
    max_evaluations: int = DEFAULT_MAX_EVALUATIONS


@dataclass(frozen=True)
class AnalysisSpec:
    confidence_level: float = 0.95
    resamples: int = DEFAULT_RESAMPLES
    on_failure: str = "drop"
    convergence: bool = True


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

    @property
    def sha256(self) -> str:
        return content_hash(self.content)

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
    if design == "sobol":
        return int(samples) * (2 * n_factors + 2 if second_order else n_factors + 2)
    if design == "morris":
        return int(samples) * (n_factors + 1)
    if design in ("lhs", "mc"):
        return int(samples)
    return int(math.prod(grid_levels)) if grid_levels else 0


def content_hash(content: Mapping[str, Any]) -> str:
    """sha256 of the canonical JSON of parsed TOML content."""
    return hashlib.sha256(json.dumps(content, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


# ----------------------------------------------------------------------------------------------------------------

def load_study(path: str | Path) -> Study:
    """Read and validate a study file; raise :class:`StudyError` listing every problem."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise StudyError(path, [Problem("", "file not found")]) from None
    except IsADirectoryError:
        raise StudyError(path, [Problem("", "is a directory, not a study file")]) from None
    except OSError as err:
        raise StudyError(path, [Problem("", f"cannot be read: {err.strerror or err}")]) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise StudyError(path, [Problem("", f"is not UTF-8 text (byte {err.start}); a study file is TOML")]) from None
    return parse_study(text, path)


def parse_study(text: str, path: str | Path | None = None) -> Study:
    """Validate study-file text; raise :class:`StudyError` listing every problem."""
    try:
        content = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        msg = str(err)
        m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
        if m:
            where = f"line {m.group(1)}, column {m.group(2)}: "
        else:  # "(at end of document)": the position after the last character
            lines = text.split("\n")
            where = f"line {len(lines)}, column {len(lines[-1]) + 1} (end of file): "
        detail = re.sub(r"\s*\((at line \d+, column \d+|at end of document)\)", "", msg) or "invalid TOML"
        raise StudyError(path, [Problem("", f"is not valid TOML: {where}{detail}")]) from None
    return _Checker(content, text, path).study()


class _Checker:
    def __init__(self, content: dict[str, Any], text: str, path: str | Path | None) -> None:
        self.c = content
        self.text = text
        self.path = None if path is None else Path(path)
        self.problems: list[Problem] = []
        self.params = {r.name: r for r in parameter_table()}

    # -- helpers ------------------------------------------------------------------------------------------------
    def bad(self, key: str, message: str, allowed: str = "") -> None:
        self.problems.append(Problem(key, message, allowed))

    def unknown_keys(self, section: str, table: Mapping[str, Any], allowed: tuple[str, ...]) -> None:
        for k in table:
            if k not in allowed:
                close = difflib.get_close_matches(k, allowed, n=1, cutoff=0.6)
                hint = f"did you mean {close[0]!r}?" if close else ", ".join(allowed)
                self.bad(f"{section}.{k}" if section else k, "unknown key", hint)

    def table(self, key: str, value: Any) -> dict[str, Any] | None:
        if value is None:
            return None
        if not isinstance(value, dict):
            self.bad(key, f"must be a table ([{key}]); got {type(value).__name__}")
            return None
        return value

    def integer(self, key: str, v: Any, lo: int | None = None, hi: int | None = None) -> int | None:
        if type(v) is not int:
            self.bad(key, f"must be an integer; got {_show(v)}")
            return None
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            rng = f">= {lo}" if hi is None else f"{lo} to {hi}"
            self.bad(key, f"must be {rng}; got {v}")
            return None
        return v

    def number(self, key: str, v: Any) -> float | None:
        if type(v) not in (int, float):
            self.bad(key, f"must be a number; got {_show(v)}")
            return None
        if not math.isfinite(v):
            self.bad(key, f"must be finite; got {v}")
            return None
        return float(v)

    def boolean(self, key: str, v: Any) -> bool | None:
        if type(v) is not bool:
            self.bad(key, f"must be true or false; got {_show(v)}")
            return None
        return v

    def string(self, key: str, v: Any, choices: tuple[str, ...] | None = None) -> str | None:
        if type(v) is not str:
            self.bad(key, f"must be a string; got {_show(v)}", ", ".join(repr(c) for c in choices) if choices else "")
            return None
        if choices is not None and v not in choices:
            close = difflib.get_close_matches(v, choices, n=1, cutoff=0.6)
            hint = (f"did you mean {close[0]!r}? " if close else "") + "one of " + ", ".join(repr(c) for c in choices)
            self.bad(key, f"{v!r} is not allowed", hint)
            return None
        return v

    # -- sections -----------------------------------------------------------------------------------------------
    def study(self) -> Study:
        c = self.c
        self.unknown_keys("", c, SECTIONS)
        st = self.table("study", c.get("study"))
        if st is None and "study" not in c:
            self.bad("study", "missing section", "[study] with name and design")
        st = st or {}
        self.unknown_keys("study", st, STUDY_KEYS)
        name = None
        if "name" not in st:
            self.bad("study.name", "missing", "a name of letters, digits, '_', '-', '.'")
        else:
            name = self.string("study.name", st["name"])
            if name is not None and (not NAME_RE.match(name) or ".." in name):
                self.bad("study.name", f"{name!r} cannot be used as an archive name (no path separators, no '..')",
                         "1-64 letters, digits, '_', '-', '.', starting with a letter or digit")
                name = None
        design = None
        if "design" not in st:
            self.bad("study.design", "missing", ", ".join(DESIGNS))
        else:
            design = self.string("study.design", st["design"], DESIGNS)
        samples = None
        if design in ("sobol", "lhs", "morris", "mc"):
            if "samples" not in st:
                self.bad("study.samples", f"missing: design {design!r} needs a sample count",
                         "a power of two for sobol" if design == "sobol" else "an integer >= 1")
            else:
                samples = self.integer("study.samples", st["samples"], 1, 2**40)
                if samples is not None and design == "sobol" and samples & (samples - 1):
                    lower = 1 << (samples.bit_length() - 1)
                    self.bad("study.samples", f"{samples} is not a power of two (Sobol' balance needs one)",
                             f"e.g. {lower} or {lower * 2}")
                    samples = None
        elif design == "grid" and "samples" in st:
            self.bad("study.samples", "is not used by design 'grid': the grid follows from the inputs' values",
                     "remove it")
        seed = 0
        if "seed" in st:
            s = self.integer("study.seed", st["seed"], 0, 2**63 - 1)
            seed = s if s is not None else 0
        elif design in ("sobol", "lhs", "morris", "mc"):
            self.bad("study.seed", f"missing: design {design!r} is random and needs a master seed",
                     "an integer >= 0")
        second = False
        if "second_order" in st:
            b = self.boolean("study.second_order", st["second_order"])
            if b is not None and design not in (None, "sobol") and b:
                self.bad("study.second_order", "only applies to design 'sobol'")
            second = bool(b)
        levels = 4
        if "levels" in st:
            if design != "morris":
                self.bad("study.levels", "only applies to design 'morris' (grid levels are per input: values)")
            else:
                lv = self.integer("study.levels", st["levels"], 2, 1000)
                levels = lv or 4
        description = ""
        if "description" in st:
            description = self.string("study.description", st["description"]) or ""

        model = self.model(c.get("model"))
        inputs = self.inputs(c.get("inputs"), design, model)
        outputs, series = self.outputs(c.get("outputs"), model)
        execution = self.execution(c.get("execution"))
        analysis = self.analysis(c.get("analysis"))
        if design == "grid" and inputs:
            for i in inputs:
                if i.values is None and not i.is_constant:
                    self.bad(f"inputs.{i.name}.values", "design 'grid' needs the levels of every input",
                             "values = [ ... ], or bounds with levels = n")
        elif design is not None and inputs:
            for i in inputs:
                if i.values is not None:
                    self.bad(f"inputs.{i.name}.values", f"only design 'grid' takes values; design {design!r} "
                             "samples a distribution", "distribution = ...")
        if self.problems:
            raise StudyError(self.path, self.problems)
        assert name is not None and design is not None
        study = Study(name=name, design=design, samples=samples, seed=seed, second_order=second, levels=levels,
                      description=description, model=model, inputs=tuple(inputs), outputs=outputs, series=series,
                      execution=execution, analysis=analysis, text=self.text, content=self.c, path=self.path)
        if design == "sobol" and len(study.factors) < 2:
            raise StudyError(self.path, [Problem("inputs", "a Sobol' study needs at least two varying inputs (or "
                                                           "groups)")])
        n = study.n_evaluations
        if n > execution.max_evaluations:
            raise StudyError(self.path, [Problem(
                "execution.max_evaluations",
                f"the study needs {n} evaluations, more than max_evaluations = {execution.max_evaluations}",
                "lower [study] samples, or raise [execution] max_evaluations")])
        if n < 1:
            raise StudyError(self.path, [Problem("inputs", "the design has no evaluations")])
        return study

    def model(self, raw: Any) -> ModelSpec:
        m = self.table("model", raw) or {}
        preset_name = "paper"
        if "preset" in m:
            preset_name = self.string("model.preset", m["preset"], tuple(PRESETS)) or "paper"
        entry = None
        if "entry" in m:
            entry = self.string("model.entry", m["entry"])
            if entry is not None and not ENTRY_RE.match(entry):
                self.bad("model.entry", f"{entry!r} is not an entry point", "'package.module:function'")
                entry = None
        options: dict[str, Any] = {}
        if "options" in m:
            o = self.table("model.options", m["options"])
            if entry is None and o is not None:
                self.bad("model.options", "only a user model ([model] entry) takes options; the gear chain's "
                                          "parameters go directly under [model]")
            options = o or {}
        fixed: dict[str, Any] = {}
        for k, v in m.items():
            if k in MODEL_RESERVED:
                continue
            key = f"model.{k}"
            if entry is not None:
                self.bad(key, "a user model ([model] entry) takes its settings under [model.options]")
                continue
            info = self.params.get(k)
            if info is None:
                close = difflib.get_close_matches(k, list(self.params) + list(MODEL_RESERVED), n=1, cutoff=0.6)
                self.bad(key, "unknown model parameter",
                         f"did you mean {close[0]!r}?" if close else "see `python -m gearuq params`")
                continue
            if isinstance(v, float) and not math.isfinite(v):
                self.bad(key, f"must be finite; got {v}")
                continue
            if info.choices is None and (type(v) not in (int, float)):
                self.bad(key, f"must be a number [{info.unit}]; got {_show(v)}", info.range_text())
                continue
            if info.integer and type(v) is not int:
                self.bad(key, f"must be an integer; got {_show(v)}", info.range_text())
                continue
            try:
                info.check(v)
            except ValueError as err:
                self.bad(key, str(err), info.range_text())
                continue
            fixed[k] = v
        if entry is None and "Ra" in fixed and ("D" in fixed or "G" in fixed):
            self.bad("model.Ra", "give either Ra or D and G: with Ra, D and G follow the Table 2 calibration")
        if entry is None and "Ra" in fixed and not fixed.get("ra_extrapolation", False) \
                and not 0.4 <= float(fixed["Ra"]) <= 3.2:
            self.bad("model.Ra", f"{fixed['Ra']} um is outside Table 2's 0.4 to 3.2 um",
                     "0.4 <= Ra <= 3.2 [um], or set ra_extrapolation = true to extend the calibration linearly")
        if entry is None:
            try:
                from ..physics.geometry import mesh_geometry

                mesh_geometry(ModelSpec(preset_name, None, fixed).config().pair)
            except ValueError as err:
                self.bad("model", f"the gear pair is not valid: {err}")
        return ModelSpec(preset_name, entry, fixed, options)

    def inputs(self, raw: Any, design: str | None, model: ModelSpec) -> list[InputSpec]:
        if raw is None:
            self.bad("inputs", "missing section", "[inputs.NAME] tables, one per sampled parameter")
            return []
        t = self.table("inputs", raw)
        if t is None:
            return []
        if not t:
            self.bad("inputs", "declares no input", "[inputs.NAME] tables, one per sampled parameter")
        out: list[InputSpec] = []
        for name, spec in t.items():
            key = f"inputs.{name}"
            if not isinstance(spec, dict):
                self.bad(key, f"must be a table [inputs.{name}]; got {_show(spec)}")
                continue
            self.unknown_keys(key, spec, INPUT_KEYS)
            unit, lower, upper, lo_open, hi_open = "-", None, None, False, False
            if model.is_gear:
                info = self.params.get(name)
                if info is None:
                    close = difflib.get_close_matches(name, [r for r, i in self.params.items() if i.per_sample],
                                                      n=1, cutoff=0.6)
                    self.bad(key, "unknown model parameter",
                             f"did you mean {close[0]!r}?" if close else "see `python -m gearuq params`")
                    continue
                if not info.per_sample:
                    what = {"pair": "gear geometry, elasticity, inertia and speed are fixed for a study (the "
                                    "structural stiffness is computed once per study)",
                            "settings": "model settings are fixed for a study"}[info.group]
                    self.bad(key, f"{name!r} cannot be sampled: {what}", f"set it under [model]: {name} = ...")
                    continue
                if name in model.fixed:
                    self.bad(key, f"{name!r} is also fixed under [model]; declare it in one place")
                unit = info.unit
                lower, upper, lo_open, hi_open = info.lower, info.upper, info.lower_open, info.upper_open
                if name == "Ra" and not model.config().settings.ra_extrapolation:
                    lower, upper, lo_open, hi_open = 0.4, 3.2, False, False  # Table 2 range
            elif not IDENT_RE.match(name):
                self.bad(key, f"{name!r} is not a valid input name", "letters, digits and '_'")
                continue
            factor = 1.0
            declared = None
            if "units" in spec:
                declared = self.string(f"{key}.units", spec["units"])
                if declared is not None:
                    table = UNIT_CONVERSIONS.get(unit, {unit: 1.0})
                    if declared not in table:
                        self.bad(f"{key}.units", f"{declared!r} does not convert to {name}'s unit {unit!r}",
                                 ", ".join(repr(u) for u in table))
                    else:
                        factor = table[declared]
            group = None
            if "group" in spec:
                group = self.string(f"{key}.group", spec["group"])
                if group is not None and not IDENT_RE.match(group):
                    self.bad(f"{key}.group", f"{group!r} is not a valid group name", "letters, digits and '_'")
            desc = self.string(f"{key}.description", spec["description"]) if "description" in spec else ""
            values, dist = None, None
            if "values" in spec or "levels" in spec:
                values = self.grid_values(key, spec, factor)
                if values is not None:
                    self.check_support(key, name, min(values), max(values), False, lower, upper, lo_open, hi_open)
                    if model.is_gear and self.params[name].integer and any(v != int(v) for v in values):
                        self.bad(f"{key}.values", "must be integers")
            elif "distribution" not in spec:
                self.bad(f"{key}.distribution", "missing", ", ".join(DISTRIBUTIONS))
            if "distribution" in spec:
                dist = self.distribution(key, spec, factor)
                if dist is not None:
                    lo, hi = dist.support()
                    self.check_support(key, name, lo, hi, dist.support_is_open_below(), lower, upper, lo_open,
                                       hi_open, dist)
            out.append(InputSpec(name, unit, dist, tuple(values) if values is not None else None, group, declared,
                                 desc or ""))
        names = [i.name for i in out]
        if model.is_gear and "Ra" in names and ("D" in model.fixed or "G" in model.fixed):
            self.bad("inputs.Ra", "Ra is sampled while D or G is fixed under [model]: with Ra, D and G follow the "
                                  "Table 2 calibration, so the fixed value would be ignored",
                     "remove D and G from [model], or sample D and G instead of Ra")
        if model.is_gear and "Ra" in names and ("D" in names or "G" in names):
            self.bad("inputs.Ra", "sampling Ra together with D or G counts the roughness twice: with Ra, D and G "
                                  "follow the Table 2 calibration",
                     "sample Ra alone, or D and G (then the RMS roughness is an output)")
        return out

    def grid_values(self, key: str, spec: dict[str, Any], factor: float) -> list[float] | None:
        if "values" in spec:
            for k in ("levels", "spacing", "distribution"):
                if k in spec:
                    self.bad(f"{key}.{k}", "cannot be combined with values")
            v = spec["values"]
            if not isinstance(v, list) or not v:
                self.bad(f"{key}.values", f"must be a non-empty list of numbers; got {_show(v)}")
                return None
            nums = [self.number(f"{key}.values[{j}]", x) for j, x in enumerate(v)]
            if any(x is None for x in nums):
                return None
            if len(set(nums)) != len(nums):
                self.bad(f"{key}.values", "has repeated values")
            return [x * factor for x in nums]  # type: ignore[operator]
        lv = self.integer(f"{key}.levels", spec["levels"], 1, 10000)
        b = self.bounds(key, spec)
        spacing = "linear"
        if "spacing" in spec:
            spacing = self.string(f"{key}.spacing", spec["spacing"], ("linear", "log")) or "linear"
        if lv is None or b is None:
            return None
        lo, hi = b[0] * factor, b[1] * factor
        if spacing == "log":
            if lo <= 0:
                self.bad(f"{key}.bounds", "log spacing needs bounds > 0")
                return None
            return [math.exp(math.log(lo) + j * (math.log(hi) - math.log(lo)) / max(lv - 1, 1)) for j in range(lv)]
        return [lo + j * (hi - lo) / max(lv - 1, 1) for j in range(lv)]

    def bounds(self, key: str, spec: dict[str, Any]) -> tuple[float, float] | None:
        if "bounds" not in spec:
            self.bad(f"{key}.bounds", "missing", "bounds = [low, high]")
            return None
        b = spec["bounds"]
        if not isinstance(b, list) or len(b) != 2:
            self.bad(f"{key}.bounds", f"must be a list of two numbers [low, high]; got {_show(b)}")
            return None
        lo, hi = self.number(f"{key}.bounds[0]", b[0]), self.number(f"{key}.bounds[1]", b[1])
        if lo is None or hi is None:
            return None
        if not lo < hi:
            self.bad(f"{key}.bounds", f"low must be below high; got [{b[0]}, {b[1]}]", "bounds = [low, high], low < high")
            return None
        return lo, hi

    def distribution(self, key: str, spec: dict[str, Any], factor: float) -> Distribution | None:
        kind = self.string(f"{key}.distribution", spec["distribution"], tuple(DISTRIBUTIONS))
        if kind is None:
            return None
        req, opt = DISTRIBUTIONS[kind]["required"], DISTRIBUTIONS[kind]["optional"]
        for k in ("bounds", "mean", "std", "mu", "sigma", "mode", "value"):
            if k in spec and k not in req + opt:
                self.bad(f"{key}.{k}", f"is not a parameter of distribution {kind!r}",
                         ", ".join(req + opt) + " (" + DISTRIBUTIONS[kind]["doc"] + ")")
        missing = [k for k in req if k not in spec]
        for k in missing:
            self.bad(f"{key}.{k}", f"missing: distribution {kind!r} needs it", DISTRIBUTIONS[kind]["doc"])
        if missing:
            return None
        p: dict[str, Any] = {}
        ok = True
        if "bounds" in spec and ("bounds" in req or "bounds" in opt):
            b = self.bounds(key, spec)
            if b is None:
                ok = False
            else:
                p["bounds"] = [b[0] * factor, b[1] * factor]
        for k in ("mean", "std", "mode", "value"):
            if k in spec and k in req:
                v = self.number(f"{key}.{k}", spec[k])
                if v is None:
                    ok = False
                else:
                    p[k] = v * factor if k != "std" else v * abs(factor)
        for k in ("mu", "sigma"):
            if k in spec and k in req:
                v = self.number(f"{key}.{k}", spec[k])
                if v is None:
                    ok = False
                else:
                    p[k] = v
        if not ok:
            return None
        if kind == "lognormal" and factor != 1.0:
            p["mu"] += math.log(factor)  # mu is the mean of ln(value): shifts by ln(factor)
        if "std" in p and not p["std"] > 0:
            self.bad(f"{key}.std", f"must be > 0; got {spec['std']}")
            return None
        if "sigma" in p and not p["sigma"] > 0:
            self.bad(f"{key}.sigma", f"must be > 0; got {spec['sigma']}")
            return None
        if kind == "loguniform" and p["bounds"][0] <= 0:
            self.bad(f"{key}.bounds", "loguniform needs 0 < low", "bounds = [low, high], 0 < low < high")
            return None
        if kind == "lognormal" and "bounds" in p and p["bounds"][0] <= 0:
            self.bad(f"{key}.bounds", "a lognormal truncation needs 0 < low")
            return None
        if kind == "triangular" and not p["bounds"][0] <= p["mode"] <= p["bounds"][1]:
            self.bad(f"{key}.mode", f"must lie within bounds {spec['bounds']}; got {spec['mode']}")
            return None
        if kind == "truncnorm":
            lo, hi = p["bounds"]
            if (lo - p["mean"]) / p["std"] > 30 or (hi - p["mean"]) / p["std"] < -30:
                self.bad(f"{key}.bounds", "the truncation interval has no probability mass (more than 30 std "
                                          "from the mean)")
                return None
        if kind == "integer":
            b = spec["bounds"]
            if any(type(x) is not int for x in b):
                self.bad(f"{key}.bounds", f"distribution 'integer' needs integer bounds; got {_show(b)}")
                return None
        return make_distribution(kind, p)

    def check_support(self, key: str, name: str, lo: float, hi: float, open_below: bool, lower: float | None,
                      upper: float | None, lo_open: bool, hi_open: bool, dist: Distribution | None = None) -> None:
        if lower is None and upper is None:
            return
        low_ok = lower is None or (lo > lower if (lo_open and not open_below) else lo >= lower)
        high_ok = upper is None or (hi < upper if hi_open else hi <= upper)
        if low_ok and high_ok:
            return
        rng = describe(name, lower, upper, lo_open, hi_open)
        what = dist.describe() if dist is not None else f"values {lo:g} .. {hi:g}"
        hint = rng + (" [um] (Table 2), or set [model] ra_extrapolation = true" if name == "Ra" else "")
        if dist is not None and dist.kind in ("normal", "lognormal"):
            hint += "; truncate it: distribution = 'truncnorm' with bounds" if dist.kind == "normal" else \
                "; add bounds = [low, high] to truncate it"
        self.bad(key, f"the support of {what} leaves the physical range of {name}", hint)

    def outputs(self, raw: Any, model: ModelSpec) -> tuple[tuple[str, ...], tuple[str, ...]]:
        t = self.table("outputs", raw)
        if t is None:
            if raw is None:
                self.bad("outputs", "missing section", "[outputs] names = [ ... ]")
            return (), ()
        self.unknown_keys("outputs", t, OUTPUT_KEYS)
        names: list[str] = []
        known: dict[str, Any] = {}
        if model.is_gear:
            from ..physics.chain import OUTPUTS

            known = {k: v for k, v in OUTPUTS.items() if v.series is None}
        if "names" not in t:
            self.bad("outputs.names", "missing", "a list of output names")
        else:
            v = t["names"]
            if not isinstance(v, list) or not v or any(type(x) is not str for x in v):
                self.bad("outputs.names", f"must be a non-empty list of strings; got {_show(v)}")
            else:
                for j, x in enumerate(v):
                    if model.is_gear and x not in known:
                        close = difflib.get_close_matches(x, list(known), n=1, cutoff=0.6)
                        self.bad(f"outputs.names[{j}]", f"{x!r} is not an output of the gear chain",
                                 f"did you mean {close[0]!r}?" if close else ", ".join(known))
                    elif not model.is_gear and not IDENT_RE.match(x):
                        self.bad(f"outputs.names[{j}]", f"{x!r} is not a valid output name")
                    elif x in names:
                        self.bad(f"outputs.names[{j}]", f"{x!r} is listed twice")
                    else:
                        names.append(x)
        series: list[str] = []
        if "series" in t:
            from ..physics.chain import SERIES

            v = t["series"]
            if not model.is_gear:
                self.bad("outputs.series", "series are outputs of the gear chain only")
            elif not isinstance(v, list) or any(x not in SERIES for x in v):
                self.bad("outputs.series", f"must be a list drawn from {', '.join(SERIES)}; got {_show(v)}")
            else:
                series = list(dict.fromkeys(v))
        return tuple(names), tuple(series)

    def execution(self, raw: Any) -> ExecutionSpec:
        t = self.table("execution", raw) or {}
        self.unknown_keys("execution", t, EXECUTION_KEYS)
        e = ExecutionSpec()
        sched, workers, chunk, maxe = e.scheduler, e.workers, e.chunk_size, e.max_evaluations
        if "scheduler" in t:
            s = self.string("execution.scheduler", t["scheduler"])
            if s is not None and s not in SCHEDULER_WORDS and not SCHEDULER_RE.match(s):
                self.bad("execution.scheduler", f"{s!r} is not a scheduler",
                         "'local', 'synchronous' or the address of a Dask scheduler, e.g. 'tcp://10.0.0.5:8786'")
            elif s is not None:
                sched = s
        if "workers" in t:
            workers = self.integer("execution.workers", t["workers"], 1, 4096) or workers
        if "chunk_size" in t:
            chunk = self.integer("execution.chunk_size", t["chunk_size"], 1, 1_000_000) or chunk
        if "max_evaluations" in t:
            maxe = self.integer("execution.max_evaluations", t["max_evaluations"], 1, 10**12) or maxe
        return ExecutionSpec(sched, workers, chunk, maxe)

    def analysis(self, raw: Any) -> AnalysisSpec:
        t = self.table("analysis", raw) or {}
        self.unknown_keys("analysis", t, ANALYSIS_KEYS)
        a = AnalysisSpec()
        level, resamples, on_failure, conv = a.confidence_level, a.resamples, a.on_failure, a.convergence
        if "confidence_level" in t:
            v = self.number("analysis.confidence_level", t["confidence_level"])
            if v is not None and not 0.0 < v < 1.0:
                self.bad("analysis.confidence_level", f"must be between 0 and 1 (exclusive); got {v}", "e.g. 0.95")
            elif v is not None:
                level = v
        if "resamples" in t:
            resamples = self.integer("analysis.resamples", t["resamples"], 10, 100_000) or resamples
        if "on_failure" in t:
            on_failure = self.string("analysis.on_failure", t["on_failure"], ON_FAILURE) or on_failure
        if "convergence" in t:
            b = self.boolean("analysis.convergence", t["convergence"])
            conv = conv if b is None else b
        return AnalysisSpec(level, resamples, on_failure, conv)


def describe(name: str, lower: float | None, upper: float | None, lo_open: bool, hi_open: bool) -> str:
    from ..physics._validation import describe_range

    return describe_range(name, lower, upper, lo_open, hi_open)


def _show(v: Any) -> str:
    text = repr(v)
    return (text[:60] + "...") if len(text) > 63 else text
