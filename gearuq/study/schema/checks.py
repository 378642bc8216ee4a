"""The domain pass: the rules that relate keys to each other and values to the model; builds the :class:`Study`.

It runs on the result of the structural pass (every given key known and of its type, see
:mod:`~gearuq.study.schema.parse`) and checks what the key table states as *rules*: which keys a design needs
or refuses, the distributions' parameters, unit conversions, every value the distributions can draw against
the model parameter's physical range (and Table 2's for Ra), the model's fixed parameters and gear pair, the
outputs the model has, and the size of the design. Nothing here imports or runs user code.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from ...physics.params import ParameterInfo, parameter_table
from ..distributions import (
    DISTRIBUTIONS,
    Distribution,
    GaussianCopula,
    JointDistribution,
    Table2Roughness,
    make_distribution,
    normal_from_rank_correlation,
)
from ..errors import Problem, StudyError
from .keys import IDENT_RE, INVALID, MIN_SAMPLES, RANDOM_DESIGNS, closest, section, show
from .model import AnalysisSpec, ExecutionSpec, InputSpec, ModelSpec, Study
from .parse import Checked, Structure
from .units import UNIT_CONVERSIONS

__all__ = ["build_study"]

T = TypeVar("T", ExecutionSpec, AnalysisSpec)
#: the smallest eigenvalue a correlation matrix may have and still count as positive definite
MIN_EIGENVALUE = 1e-10

MODEL_KEYS = section("model").key_names
#: Table 2's range of Ra [um], the range of a sampled Ra unless ra_extrapolation is set
TABLE2_RA_RANGE = (0.4, 3.2)
#: distribution parameters that are numbers in the input's unit (scaled by a ``units`` conversion)
_SCALED = ("mean", "std", "mode", "value")
_LOG = ("mu", "sigma")


def describe(name: str, lower: float | None, upper: float | None, lo_open: bool, hi_open: bool) -> str:
    from ...physics._validation import describe_range

    return describe_range(name, lower, upper, lo_open, hi_open)


def _valid(table: Checked, key: str, fallback: Any = None) -> Any:
    """The checked value of ``key``, ``fallback`` when it is not given or not valid."""
    return table.value(key) if table.valid(key) else fallback


def _spec(cls: type[T], table: Checked) -> T:
    """A section's dataclass from its checked keys: each field is the key of the same name (its default when the
    key is not given or not valid)."""
    return cls(**{f.name: _valid(table, f.name, table.keys[f.name].default) for f in dataclasses.fields(cls)})


@dataclass
class _Rules:
    """The domain checks of one study file; collects every problem."""

    structure: Structure
    text: str
    path: Path | None
    problems: list[Problem] = field(default_factory=list)
    params: dict[str, ParameterInfo] = field(default_factory=lambda: {r.name: r for r in parameter_table()})

    def bad(self, key: str, message: str, allowed: str = "") -> None:
        self.problems.append(Problem(key, message, allowed))

    # -- [study] ----------------------------------------------------------------------------------------------------
    def study_keys(self) -> dict[str, Any]:
        st = self.structure["study"]
        design = _valid(st, "design")
        samples = None
        if design in RANDOM_DESIGNS:
            if not st.given("samples"):
                self.bad("study.samples", f"missing: design {design!r} needs a sample count",
                         "a power of two for sobol" if design == "sobol" else "an integer >= 1")
            elif st.valid("samples"):
                samples = st.value("samples")
                if design == "sobol" and samples & (samples - 1):
                    lower = 1 << (samples.bit_length() - 1)
                    self.bad("study.samples", f"{samples} is not a power of two (Sobol' balance needs one)",
                             f"e.g. {max(lower, MIN_SAMPLES['sobol'])} or {max(lower * 2, MIN_SAMPLES['sobol'])}")
                    samples = None
                elif samples < MIN_SAMPLES[design]:
                    unit = {"sobol": "Saltelli blocks", "morris": "trajectories"}.get(design, "samples")
                    self.bad("study.samples", f"{samples} is too few for the analysis of design {design!r}: it needs "
                                              f"at least {MIN_SAMPLES[design]} {unit}", f">= {MIN_SAMPLES[design]}")
                    samples = None
        elif design == "grid" and st.given("samples"):
            self.bad("study.samples", "is not used by design 'grid': the grid follows from the inputs' values",
                     "remove it")
        if not st.given("seed") and design in RANDOM_DESIGNS:
            self.bad("study.seed", f"missing: design {design!r} is random and needs a master seed", "an integer >= 0")
        second = _valid(st, "second_order", False)
        if second and design not in (None, "sobol"):
            self.bad("study.second_order", "only applies to design 'sobol'")
        levels = st.keys["levels"].default
        if st.given("levels"):
            if design != "morris":
                self.bad("study.levels", "only applies to design 'morris' (grid levels are per input: values)")
            else:
                levels = _valid(st, "levels", levels)
        return {"name": _valid(st, "name"), "design": design, "samples": samples,
                "seed": _valid(st, "seed", st.keys["seed"].default), "second_order": bool(second), "levels": levels,
                "description": _valid(st, "description", "")}

    # -- [model] ----------------------------------------------------------------------------------------------------
    def model(self) -> ModelSpec:
        m = self.structure["model"]
        preset_name = _valid(m, "preset", m.keys["preset"].default)
        entry = _valid(m, "entry")
        options = _valid(m, "options", {})
        if entry is None and m.valid("options"):
            self.bad("model.options", "only a user model ([model] entry) takes options; the gear chain's "
                                      "parameters go directly under [model]")
        fixed: dict[str, Any] = {}
        for k, v in m.raw.items():
            if k in MODEL_KEYS:
                continue
            key = f"model.{k}"
            if entry is not None:
                self.bad(key, "a user model ([model] entry) takes its settings under [model.options]")
                continue
            info = self.params.get(k)
            if info is None:
                near = closest(k, list(self.params) + list(MODEL_KEYS))
                self.bad(key, "unknown model parameter",
                         f"did you mean {near!r}?" if near else "see `python -m gearuq params`")
                continue
            if isinstance(v, float) and not math.isfinite(v):
                self.bad(key, f"must be finite; got {v}")
                continue
            if info.choices is None and (type(v) not in (int, float)):
                self.bad(key, f"must be a number [{info.unit}]; got {show(v)}", info.range_text())
                continue
            if info.integer and type(v) is not int:
                self.bad(key, f"must be an integer; got {show(v)}", info.range_text())
                continue
            try:
                info.check(v)
            except ValueError as err:
                self.bad(key, str(err), info.range_text())
                continue
            fixed[k] = v
        if entry is None and "Ra" in fixed and ("D" in fixed or "G" in fixed):
            self.bad("model.Ra", "give either Ra or D and G: with Ra, D and G follow the Table 2 calibration")
        lo, hi = TABLE2_RA_RANGE
        if entry is None and "Ra" in fixed and not fixed.get("ra_extrapolation", False) \
                and not lo <= float(fixed["Ra"]) <= hi:
            self.bad("model.Ra", f"{fixed['Ra']} um is outside Table 2's {lo:g} to {hi:g} um",
                     f"{lo:g} <= Ra <= {hi:g} [um], or set ra_extrapolation = true to extend the calibration linearly")
        if entry is None:
            try:
                from ...physics.geometry import mesh_geometry

                mesh_geometry(ModelSpec(preset_name, None, fixed).config().pair)
            except ValueError as err:
                self.bad("model", f"the gear pair is not valid: {err}")
        return ModelSpec(preset_name, entry, fixed, options)

    # -- [inputs.NAME] ----------------------------------------------------------------------------------------------
    def inputs(self, model: ModelSpec) -> list[InputSpec]:
        out: list[InputSpec] = []
        for name, spec in self.structure.inputs.items():
            one = self.input(name, spec, model)
            if one is not None:
                out.append(one)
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

    def input(self, name: str, spec: Checked, model: ModelSpec) -> InputSpec | None:
        key = f"inputs.{name}"
        unit, lower, upper, lo_open, hi_open = "-", None, None, False, False
        if model.is_gear:
            info = self.params.get(name)
            if info is None:
                near = closest(name, [r for r, i in self.params.items() if i.per_sample])
                self.bad(key, "unknown model parameter",
                         f"did you mean {near!r}?" if near else "see `python -m gearuq params`")
                return None
            if not info.per_sample:
                what = {"pair": "gear geometry, elasticity, inertia and speed are fixed for a study (the "
                                "structural stiffness is computed once per study)",
                        "settings": "model settings are fixed for a study"}[info.group]
                self.bad(key, f"{name!r} cannot be sampled: {what}", f"set it under [model]: {name} = ...")
                return None
            if name in model.fixed:
                self.bad(key, f"{name!r} is also fixed under [model]; declare it in one place")
            unit = info.unit
            lower, upper, lo_open, hi_open = info.lower, info.upper, info.lower_open, info.upper_open
            if name == "Ra" and not model.config().settings.ra_extrapolation:
                (lower, upper), lo_open, hi_open = TABLE2_RA_RANGE, False, False
        elif not IDENT_RE.match(name):
            self.bad(key, f"{name!r} is not a valid input name", "letters, digits and '_'")
            return None
        factor = 1.0
        declared = _valid(spec, "units")
        if declared is not None:
            table = UNIT_CONVERSIONS.get(unit, {unit: 1.0})
            if declared not in table:
                self.bad(f"{key}.units", f"{declared!r} does not convert to {name}'s unit {unit!r}",
                         ", ".join(repr(u) for u in table))
            else:
                factor = table[declared]
        values, dist = None, None
        if spec.given("values") or spec.given("levels"):
            values = self.grid_values(key, spec, factor)
            if values is not None:
                self.check_support(key, name, min(values), max(values), False, lower, upper, lo_open, hi_open)
                if model.is_gear and self.params[name].integer and any(v != int(v) for v in values):
                    self.bad(f"{key}.values", "must be integers")
        elif not spec.given("distribution"):
            self.bad(f"{key}.distribution", "missing", ", ".join(DISTRIBUTIONS))
        if spec.given("distribution"):
            dist = self.distribution(key, spec, factor)
            if dist is not None:
                lo, hi = dist.support()
                self.check_support(key, name, lo, hi, dist.support_is_open_below(), lower, upper, lo_open, hi_open,
                                   dist)
        return InputSpec(name, unit, dist, tuple(values) if values is not None else None, _valid(spec, "group"),
                         declared, _valid(spec, "description", ""))

    def grid_values(self, key: str, spec: Checked, factor: float) -> list[float] | None:
        if spec.given("values"):
            for k in ("levels", "spacing", "distribution"):
                if spec.given(k):
                    self.bad(f"{key}.{k}", "cannot be combined with values")
            nums = _valid(spec, "values")
            return None if nums is None else [x * factor for x in nums]
        lv = _valid(spec, "levels")
        if not spec.given("bounds"):
            self.bad(f"{key}.bounds", "missing", "bounds = [low, high]")
        b = _valid(spec, "bounds")
        spacing = _valid(spec, "spacing", "linear")
        if lv is None or b is None:
            return None
        lo, hi = b[0] * factor, b[1] * factor
        if spacing == "log":
            if lo <= 0:
                self.bad(f"{key}.bounds", "log spacing needs bounds > 0")
                return None
            return [math.exp(math.log(lo) + j * (math.log(hi) - math.log(lo)) / max(lv - 1, 1)) for j in range(lv)]
        return [lo + j * (hi - lo) / max(lv - 1, 1) for j in range(lv)]

    def distribution(self, key: str, spec: Checked, factor: float) -> Distribution | None:
        kind = _valid(spec, "distribution")
        if kind is None:
            return None
        req, opt = DISTRIBUTIONS[kind]["required"], DISTRIBUTIONS[kind]["optional"]
        for k in ("bounds", *_SCALED, *_LOG):
            if spec.given(k) and k not in req + opt:
                self.bad(f"{key}.{k}", f"is not a parameter of distribution {kind!r}",
                         ", ".join(req + opt) + " (" + DISTRIBUTIONS[kind]["doc"] + ")")
        missing = [k for k in req if not spec.given(k)]
        for k in missing:
            self.bad(f"{key}.{k}", f"missing: distribution {kind!r} needs it", DISTRIBUTIONS[kind]["doc"])
        taken = [k for k in ("bounds", *_SCALED, *_LOG) if spec.given(k) and k in req + opt]
        if missing or any(spec.value(k) is INVALID for k in taken):
            return None
        p: dict[str, Any] = {}
        for k in taken:
            v = spec.value(k)
            if k == "bounds":
                p[k] = [v[0] * factor, v[1] * factor]
            elif k in _SCALED:
                p[k] = v * abs(factor) if k == "std" else v * factor
            else:
                p[k] = v
        if kind == "lognormal" and factor != 1.0:
            p["mu"] += math.log(factor)  # mu is the mean of ln(value): shifts by ln(factor)
        raw = spec.raw
        if kind == "loguniform" and p["bounds"][0] <= 0:
            self.bad(f"{key}.bounds", "loguniform needs 0 < low", "bounds = [low, high], 0 < low < high")
            return None
        if kind == "lognormal" and "bounds" in p and p["bounds"][0] <= 0:
            self.bad(f"{key}.bounds", "a lognormal truncation needs 0 < low")
            return None
        if kind == "triangular" and not p["bounds"][0] <= p["mode"] <= p["bounds"][1]:
            self.bad(f"{key}.mode", f"must lie within bounds {raw['bounds']}; got {raw['mode']}")
            return None
        if kind == "truncnorm":
            lo, hi = p["bounds"]
            if (lo - p["mean"]) / p["std"] > 30 or (hi - p["mean"]) / p["std"] < -30:
                self.bad(f"{key}.bounds", "the truncation interval has no probability mass (more than 30 std "
                                          "from the mean)")
                return None
        if kind == "integer" and any(type(x) is not int for x in raw["bounds"]):
            self.bad(f"{key}.bounds", f"distribution 'integer' needs integer bounds; got {show(raw['bounds'])}")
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

    # -- [groups.NAME] ----------------------------------------------------------------------------------------------
    def groups(self, inputs: list[InputSpec], model: ModelSpec, design: str | None
               ) -> tuple[list[InputSpec], dict[str, JointDistribution]]:
        """The joint distributions of the groups that declare one; the inputs with those of a table2 group added."""
        joints: dict[str, JointDistribution] = {}
        declared = {i.group for i in inputs if i.group and not i.is_constant}
        for name, spec in self.structure.named.get("groups", {}).items():
            key = f"groups.{name}"
            members = [i for i in inputs if i.group == name]
            if not members:
                near = closest(name, sorted(declared))
                self.bad(key, f"no input declares group = {name!r}",
                         (f"did you mean {near!r}? " if near else "") + f"add group = {name!r} to its [inputs.NAME]")
                continue
            if design == "grid":
                self.bad(f"{key}.joint", "design 'grid' takes each input's values; a joint distribution needs a "
                                         "sampled design", "sobol, lhs, morris, mc")
                continue
            for i in members:
                if i.is_constant:
                    self.bad(f"inputs.{i.name}.distribution", f"a constant input cannot be part of the joint "
                             f"distribution of group {name!r}", "remove its group, or give it a distribution")
            kind = _valid(spec, "joint")
            if kind == "gaussian_copula":
                joint: JointDistribution | None = self.copula(key, name, spec, members, inputs)
            elif kind == "table2":
                joint = self.table2(key, name, spec, members, inputs, model)
            else:
                continue
            if joint is not None:
                joints[name] = joint
        out: list[InputSpec] = []
        for i in inputs:
            joint = joints.get(i.group or "")
            if joint is None:
                out.append(i)
                continue
            if isinstance(joint, Table2Roughness):
                ra = dataclasses.replace(i, dependence=joint.dependence("Ra"), latent=True)
                out.append(ra)
                for derived in ("D", "G"):
                    out.append(InputSpec(derived, self.params[derived].unit, None, None, i.group,
                                         dependence=joint.dependence(derived)))
            else:
                out.append(dataclasses.replace(i, dependence=joint.dependence(i.name)))
        return out, joints

    def _refuse(self, key: str, spec: Checked, keys: tuple[str, ...], kind: str) -> None:
        for k in keys:
            if spec.given(k):
                self.bad(f"{key}.{k}", f"is not a key of joint = {kind!r}")

    def copula(self, key: str, name: str, spec: Checked, members: list[InputSpec], inputs: list[InputSpec]
               ) -> GaussianCopula | None:
        self._refuse(key, spec, ("D_scatter", "G_scatter", "truncate"), "gaussian_copula")
        by_name = {i.name: i for i in inputs}
        listed = _valid(spec, "inputs")
        if not spec.given("inputs"):
            self.bad(f"{key}.inputs", "missing: the inputs of the copula, in the order of the matrix",
                     f"inputs = [{', '.join(repr(i.name) for i in members)}]")
        if listed is None:
            return None
        ok = True
        for j, n in enumerate(listed):
            other = by_name.get(n)
            if other is None:
                near = closest(n, [i.name for i in members])
                self.bad(f"{key}.inputs[{j}]", f"{n!r} is not an input of the study",
                         f"did you mean {near!r}?" if near else ", ".join(i.name for i in members))
                ok = False
            elif other.group != name:
                where = f"in group {other.group!r}" if other.group else "a factor of its own (no group)"
                self.bad(f"{key}.inputs[{j}]", f"{n!r} is {where}, not in {name!r}: dependence between groups is "
                         "not allowed (the Saltelli scheme swaps each group's columns on their own, so the grouped "
                         "indices would change meaning)", f"give [inputs.{n}] group = {name!r}, or list only the "
                         f"inputs of group {name!r}")
                ok = False
        if len(set(listed)) != len(listed):
            self.bad(f"{key}.inputs", "lists an input twice")
            ok = False
        missing = [i.name for i in members if i.name not in listed]
        if missing:
            self.bad(f"{key}.inputs", f"leaves out {', '.join(missing)} of group {name!r}: the copula covers every "
                                      "input of the group", f"inputs = [{', '.join(repr(i.name) for i in members)}]")
            ok = False
        if len(members) < 2:
            self.bad(key, f"group {name!r} has one input: a copula needs two or more")
            ok = False
        matrix = _valid(spec, "rank_correlation")
        if not spec.given("rank_correlation"):
            self.bad(f"{key}.rank_correlation", "missing: the rank correlation matrix of the inputs",
                     "[[1.0, r], [r, 1.0]]")
        if matrix is None or not ok:
            return None
        if not self.correlation(f"{key}.rank_correlation", matrix, len(listed)):
            return None
        marginals = tuple(by_name[n].distribution for n in listed)
        if any(m is None for m in marginals):
            return None
        return GaussianCopula(name, tuple(listed), tuple(m for m in marginals if m is not None),
                              tuple(tuple(float(x) for x in r) for r in matrix), _valid(spec, "description", ""))

    def correlation(self, key: str, matrix: list[list[float]], n: int) -> bool:
        """Check a rank correlation matrix; report every problem with its entry."""
        import numpy as np

        if len(matrix) != n:
            self.bad(key, f"must be {n} x {n} (one row per input of `inputs`); got {len(matrix)} x {len(matrix)}")
            return False
        a = np.array(matrix, dtype=float)
        good = True
        for i in range(n):
            if a[i, i] != 1.0:
                self.bad(f"{key}[{i}][{i}]", f"the diagonal must be 1; got {show(matrix[i][i])}")
                good = False
            for j in range(n):
                if not -1.0 <= a[i, j] <= 1.0:
                    self.bad(f"{key}[{i}][{j}]", f"entry {a[i, j]:g} is outside [-1, 1]")
                    good = False
                elif j > i and a[i, j] != a[j, i]:
                    self.bad(f"{key}[{i}][{j}]", f"not symmetric: [{i}][{j}] = {a[i, j]:g} but [{j}][{i}] = "
                                                 f"{a[j, i]:g}")
                    good = False
        if not good:
            return False
        for label, m in (("", a), (" after conversion to the normal copula's correlation 2 sin(pi r / 6)",
                                   normal_from_rank_correlation(a))):
            smallest = float(np.linalg.eigvalsh(m).min())
            if smallest <= MIN_EIGENVALUE:
                self.bad(key, f"is not positive definite{label} (smallest eigenvalue {smallest:.3g})",
                         "a valid correlation matrix: weaker correlations, or consistent signs")
                return False
        return True

    def table2(self, key: str, name: str, spec: Checked, members: list[InputSpec], inputs: list[InputSpec],
               model: ModelSpec) -> Table2Roughness | None:
        self._refuse(key, spec, ("inputs", "rank_correlation"), "table2")
        if not model.is_gear:
            self.bad(f"{key}.joint", "'table2' is the gear chain's roughness calibration; a user model cannot use it",
                     "gaussian_copula")
            return None
        if [i.name for i in members] != ["Ra"]:
            self.bad(key, f"joint = 'table2' derives D and G from the roughness grade: group {name!r} must have "
                          f"exactly one input, Ra; it has {', '.join(i.name for i in members)}",
                     f"[inputs.Ra] with group = {name!r} and a distribution over Table 2's grades")
            return None
        for derived in ("D", "G"):
            if any(i.name == derived for i in inputs):
                self.bad(f"inputs.{derived}", f"group {name!r} (joint = 'table2') derives {derived} from Ra: do not "
                                              "sample it as well", f"remove [inputs.{derived}]")
            if derived in model.fixed:
                self.bad(f"model.{derived}", f"group {name!r} (joint = 'table2') derives {derived} from Ra: it "
                                             "cannot be fixed under [model]", f"remove {derived} from [model]")
        ra = members[0].distribution
        if ra is None:
            return None
        joint = Table2Roughness(name, ra, float(_valid(spec, "D_scatter", 0.0)), float(_valid(spec, "G_scatter", 0.0)),
                                float(_valid(spec, "truncate", 3.0)), bool(model.config().settings.ra_extrapolation),
                                _valid(spec, "description", ""))
        try:
            lo, hi = joint.d_range()
        except ValueError as err:
            self.bad("inputs.Ra", f"the Table 2 calibration cannot map it: {err}")
            return None
        info = self.params["D"]
        if not (lo > (info.lower or 1.0) and hi < (info.upper or 2.0)):
            self.bad(f"{key}.D_scatter", f"D reaches {lo:.4g} .. {hi:.4g} at {joint.truncate:g} standard "
                     f"deviations of scatter, outside the fractal dimension's range", describe(
                         "D", info.lower, info.upper, info.lower_open, info.upper_open) + "; a smaller D_scatter")
            return None
        return joint

    # -- [outputs] --------------------------------------------------------------------------------------------------
    def outputs(self, model: ModelSpec) -> tuple[tuple[str, ...], tuple[str, ...]]:
        t = self.structure["outputs"]
        known: dict[str, Any] = {}
        if model.is_gear:
            from ...physics.chain import OUTPUTS

            known = {k: v for k, v in OUTPUTS.items() if v.series is None}
        names: list[str] = []
        for j, x in enumerate(_valid(t, "names", [])):
            if model.is_gear and x not in known:
                near = closest(x, list(known))
                self.bad(f"outputs.names[{j}]", f"{x!r} is not an output of the gear chain",
                         f"did you mean {near!r}?" if near else ", ".join(known))
            elif not model.is_gear and not IDENT_RE.match(x):
                self.bad(f"outputs.names[{j}]", f"{x!r} is not a valid output name")
            elif x in names:
                self.bad(f"outputs.names[{j}]", f"{x!r} is listed twice")
            else:
                names.append(x)
        series: list[str] = []
        if t.given("series"):
            if not model.is_gear:
                self.bad("outputs.series", "series are outputs of the gear chain only")
            else:
                series = _valid(t, "series", [])
        return tuple(names), tuple(series)

    # -- names ------------------------------------------------------------------------------------------------------
    def names(self, inputs: list[InputSpec], outputs: tuple[str, ...]) -> None:
        """Inputs, outputs and groups against the archive's reserved names and against each other (ignoring case:
        each becomes a folder of the archive, or a label of its analysis). A group may share its name with one of
        its own inputs (they name the same factor), not with any other input or an output."""
        from ..archive import RESERVED

        reserved = {r.casefold(): (r, use) for r, use in RESERVED.items()}
        uses: dict[str, tuple[str, str]] = {}  # folded name -> (key of its first use, what it is there)

        def claim(name: str, key: str, what: str) -> None:
            folded = name.casefold()
            if folded in reserved:
                r, use = reserved[folded]
                same = "" if r == name else f" (as {r!r}, ignoring case)"
                self.bad(key, f"{what} {name!r} has a name the archive uses{same}: {use}; choose another name")
                return
            if folded in uses:
                first, other = uses[folded]
                same = "" if first.split(".")[-1] == name else " (ignoring case)"
                outside = ", which is not in the group" if what == "group" and other == "input" else ""
                self.bad(key, f"{what} {name!r} has the name of the {other} [{first}]{same}{outside}; choose "
                              "another name")
                return
            uses.setdefault(folded, (key, what))

        for i in inputs:
            claim(i.name, f"inputs.{i.name}", "input")
        for j, name in enumerate(outputs):
            claim(name, f"outputs.names[{j}]", "output")
        members: dict[str, set[str]] = {}
        for i in inputs:
            if i.group:
                members.setdefault(i.group, set()).add(i.name)
        seen: set[str] = set()
        for i in inputs:
            if not i.group or i.group in seen:
                continue
            seen.add(i.group)
            folded = i.group.casefold()
            inside = {m.casefold() for m in members[i.group]}
            if folded in uses and uses[folded][1] == "input" and folded in inside:
                continue  # a group named like one of its own inputs: the same factor
            claim(i.group, f"inputs.{i.name}.group", "group")

    # -- [execution], [analysis] ------------------------------------------------------------------------------------
    def execution(self) -> ExecutionSpec:
        return _spec(ExecutionSpec, self.structure["execution"])

    def analysis(self, design: str | None, outputs: tuple[str, ...], execution: ExecutionSpec) -> AnalysisSpec:
        t = self.structure["analysis"]
        spec = _spec(AnalysisSpec, t)
        sobol_only = ("target_halfwidth", "max_evaluations", "max_wall_time", "transform", "on_nonpositive",
                      "second_opinion")
        if design is not None and design != "sobol":
            for k in sobol_only:
                if t.given(k):
                    self.bad(f"analysis.{k}", f"only applies to design 'sobol' (this study is {design!r})")
        raw = _valid(t, "transform", "raw")
        transform: dict[str, str] = {}
        if isinstance(raw, str):
            transform = {o: raw for o in outputs}
        elif isinstance(raw, dict):
            for name, kind in raw.items():
                if name not in outputs:
                    near = closest(name, list(outputs))
                    self.bad(f"analysis.transform.{name}", f"{name!r} is not an analysed output",
                             f"did you mean {near!r}?" if near else ", ".join(outputs))
                else:
                    transform[name] = kind
        budget = spec.max_evaluations
        if budget is not None and budget > execution.max_evaluations:
            self.bad("analysis.max_evaluations", f"the budget of the rounds, {budget} evaluations, is above "
                     f"[execution] max_evaluations = {execution.max_evaluations}",
                     "at most [execution] max_evaluations (raise that too for a bigger study)")
        return dataclasses.replace(spec, transform={o: k for o, k in transform.items() if k != "raw"})

    # -- the whole study ------------------------------------------------------------------------------------------
    def study(self) -> Study:
        head = self.study_keys()
        design = head["design"]
        model = self.model()
        inputs = self.inputs(model)
        inputs, joints = self.groups(inputs, model, design)
        outputs, series = self.outputs(model)
        execution = self.execution()
        analysis = self.analysis(design, outputs, execution)
        if design == "grid":
            for i in inputs:
                if i.values is None and not i.is_constant:
                    self.bad(f"inputs.{i.name}.values", "design 'grid' needs the levels of every input",
                             "values = [ ... ], or bounds with levels = n")
        elif design is not None:
            for i in inputs:
                if i.values is not None:
                    self.bad(f"inputs.{i.name}.values", f"only design 'grid' takes values; design {design!r} "
                             "samples a distribution", "distribution = ...")
        self.names(inputs, outputs)
        if self.problems:
            raise StudyError(self.path, self.problems)
        study = Study(**head, model=model, inputs=tuple(inputs), outputs=outputs, series=series, execution=execution,
                      analysis=analysis, text=self.text, content=self.structure.content, path=self.path,
                      joints=joints)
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
        budget = analysis.max_evaluations
        if design == "sobol" and budget is not None and budget < n:
            raise StudyError(self.path, [Problem(
                "analysis.max_evaluations", f"the budget of the rounds, {budget} evaluations, is below the first "
                f"round's {n} (N = {study.samples})", f"at least {n}, or a smaller [study] samples")])
        return study


def build_study(structure: Structure, text: str, path: Path | None, problems: list[Problem]) -> Study:
    """Apply the domain rules to a structurally checked file; raise :class:`StudyError` with every problem
    (``problems``: those of the structural pass, reported first)."""
    rules = _Rules(structure, text, path, list(problems))
    return rules.study()
