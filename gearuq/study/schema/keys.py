"""The study file's keys, as data: one :class:`Key` row per key, one :class:`Section` per table.

Each row says the key's type and allowed values (a value type of :mod:`~gearuq.study.schema.types`, which
checks a value and says what went wrong in the words of every study-file error), its default, its units, the
rules that depend on other keys (in words: they are checked by :mod:`~gearuq.study.schema.checks`), what it
means, and the heading of ``docs/study-file.md`` that documents it. The structural checks
(:mod:`~gearuq.study.schema.parse`), the key tables of the docs and the JSON Schema for editors
(:mod:`~gearuq.study.schema.render`) are all generated from this table: a new key is one row here (and, when it
depends on other keys, one rule in ``checks``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

from ...physics.chain import SERIES
from ...physics.params import PRESETS
from ..distributions import DISTRIBUTIONS, JOINTS
from ..errors import REFERENCE
from .types import (
    INVALID,
    Boolean,
    ChoicePerName,
    Integer,
    Interval,
    Number,
    NumberList,
    NumberMatrix,
    Table,
    Text,
    TextList,
    ValueType,
    closest,
    show,
)

__all__ = ["ValueType", "Text", "Integer", "Number", "Boolean", "Table", "Interval", "NumberList", "TextList",
           "Key", "FreeKeys", "Section", "SECTIONS", "INVALID", "DESIGNS", "RANDOM_DESIGNS", "ON_FAILURE",
           "SCHEDULER_WORDS", "REQUIRED", "show", "closest", "section", "MIN_SAMPLES", "TRANSFORMS",
           "ON_NONPOSITIVE", "SECOND_OPINIONS", "NumberMatrix", "ChoicePerName"]

DESIGNS = ("sobol", "grid", "lhs", "morris", "mc")
RANDOM_DESIGNS = ("sobol", "lhs", "morris", "mc")
SCHEDULER_WORDS = ("local", "synchronous")
ON_FAILURE = ("drop", "refuse", "keep_invalid")
#: The smallest [study] samples whose analysis gives numbers: 4 Saltelli blocks for sobol (its indices need them),
#: 2 Morris trajectories, 2 samples for lhs and mc (a standard deviation).
MIN_SAMPLES = {"sobol": 4, "morris": 2, "lhs": 2, "mc": 2}
TRANSFORMS = ("raw", "log", "rank")
ON_NONPOSITIVE = ("error", "drop_blocks")
SECOND_OPINIONS = ("pawn", "cvm", "none")

NAME_RE = re.compile(r"^(?!.*\.\.)[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")
IDENT_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]{0,63}$")
ENTRY_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*:[A-Za-z_][A-Za-z0-9_]*$")
SCHEDULER_RE = re.compile(r"^(local|synchronous|(tcp|tls|ucx|inproc)://[A-Za-z0-9_.\-\[\]:]+)$")


# -- the table -----------------------------------------------------------------------------------------------------

REQUIRED: Any = "required"  # the default of a key that must be given (in every study, or as its rules say)


@dataclass(frozen=True)
class Key:
    """One key of a study file."""

    section: str  # 'study', 'model', 'inputs.NAME', 'groups.NAME', 'outputs', 'execution', 'analysis'
    name: str
    type: ValueType
    default: Any  # the value used without the key; REQUIRED when it must be given
    doc: str  # what it means (Markdown)
    rules: str = ""  # what else is checked, in words (Markdown): rules beyond the type, rules between keys
    units: str = ""
    default_doc: str = ""  # the default in words, where the value alone would not say it
    missing: str = ""  # set for a key every study must give: what the 'missing' message says is allowed

    @property
    def always_required(self) -> bool:
        return bool(self.missing)

    @property
    def anchor(self) -> str:
        """The heading of docs/study-file.md documenting the key (GitHub's anchor of '## [section]')."""
        return REFERENCE + "#" + re.sub(r"[^a-z0-9_-]", "", self.section.lower())


@dataclass(frozen=True)
class FreeKeys:
    """The keys a table takes beyond its rows (the model's parameters under [model]), for the docs; the checks
    module checks them."""

    key: str
    type: str
    default: str
    allowed: str
    units: str
    doc: str


@dataclass(frozen=True)
class Section:
    """One table of a study file."""

    name: str
    required: bool
    missing: str  # what the 'missing section' message says is allowed
    doc: str
    keys: tuple[Key, ...] = field(default=())
    free_keys: FreeKeys | None = None
    per_name: bool = False  # True: a table of tables [SECTION.NAME], each with these keys (e.g. [inputs.D])

    @property
    def anchor(self) -> str:
        """The heading of docs/study-file.md documenting the section."""
        return REFERENCE + "#" + self.name + ("name" if self.per_name else "")

    @property
    def key_names(self) -> tuple[str, ...]:
        return tuple(k.name for k in self.keys)


def _dist_doc(*kinds: str) -> str:
    return ", ".join(f"`{k}`" for k in kinds)


_STUDY = (
    Key("study", "name", Text(pattern=NAME_RE, invalid="{value!r} cannot be used as an archive name (no path "
                                                           "separators, no '..')",
                               hint="1-64 letters, digits, '_', '-', '.', starting with a letter or digit"),
        REQUIRED, "the archive is `OUT/NAME.zarr` (`OUT` is `run --out`, default `results`)",
        rules="no `..`, no path separators", missing="a name of letters, digits, '_', '-', '.'"),
    Key("study", "design", Text(choices=DESIGNS), REQUIRED, "the design (below)", missing=", ".join(DESIGNS)),
    Key("study", "samples", Integer(1, 2**40, hi_doc="2^40"), REQUIRED,
        "`sobol`: base sample count N; `morris`: number of trajectories r; `lhs`, `mc`: number of samples",
        rules="**a power of two for `sobol`**; at least 4 for `sobol`, 2 for `morris`, `lhs` and `mc` (fewer give no "
              "analysis); not allowed for `grid`", units="samples",
        default_doc="required except for `grid`"),
    Key("study", "seed", Integer(0, 2**63 - 1, hi_doc="2^63 - 1"), 0,
        "master seed: the design, the bootstrap of the analysis and any random model input are all derived from it",
        default_doc="required except for `grid` (0)"),
    Key("study", "second_order", Boolean(), False,
        "also estimate the second-order indices S2 (costs N F more evaluations)", rules="`sobol` only"),
    Key("study", "description", Text(), "", "free text (kept with the study text in the archive)"),
    Key("study", "levels", Integer(2, 1000), 4, "number of grid levels p of the Morris trajectories",
        rules="`morris` only"),
)

_MODEL = (
    Key("model", "preset", Text(choices=tuple(PRESETS)), "paper",
        "named set of the model's parameters ([model-reference.md](model-reference.md#presets)): `paper` reproduces "
        "the paper's trends (contact-stiffness scale kappa_c = 1e-3); `pure` is the fractal contact model as "
        "published (kappa_c = 1)"),
    Key("model", "entry", Text(pattern=ENTRY_RE, invalid="{value!r} is not an entry point",
                               hint="'package.module:function'"),
        None, "evaluate your own batched Python function instead of the gear chain (below)",
        default_doc="none (the gear chain)"),
    Key("model", "options", Table(), {}, "keyword arguments passed to the `entry` function", rules="only with `entry`"),
)

_INPUT = "inputs.NAME"
_INPUTS = (
    Key(_INPUT, "distribution", Text(choices=tuple(DISTRIBUTIONS)), REQUIRED, "one of the distributions below",
        default_doc="required unless `values` or `levels` is given"),
    Key(_INPUT, "bounds", Interval(), None,
        f"support of {_dist_doc('uniform', 'loguniform', 'triangular', 'integer')}; truncation of `truncnorm` and "
        "(optional) `lognormal`; range of grid `levels`", units="the input's", default_doc="per distribution"),
    Key(_INPUT, "mean", Number(), None, "mean of `normal`, `truncnorm` (before truncation)", units="the input's",
        default_doc="per distribution"),
    Key(_INPUT, "std", Number(lo=0.0, lo_open=True), None,
        "standard deviation of `normal`, `truncnorm` (before truncation)", units="the input's",
        default_doc="per distribution"),
    Key(_INPUT, "mu", Number(), None, "mean of ln(value) for `lognormal`", units="ln of the input's",
        default_doc="per distribution"),
    Key(_INPUT, "sigma", Number(lo=0.0, lo_open=True), None, "standard deviation of ln(value) for `lognormal`",
        default_doc="per distribution"),
    Key(_INPUT, "mode", Number(), None, "peak of `triangular`", rules="within `bounds`", units="the input's",
        default_doc="per distribution"),
    Key(_INPUT, "value", Number(), None, "the value of `constant`", units="the input's",
        default_doc="per distribution"),
    Key(_INPUT, "values", NumberList(), None, "`grid` only: the levels of this input", units="the input's",
        default_doc="none"),
    Key(_INPUT, "levels", Integer(1, 10000), None,
        "`grid` only: this many levels spread over `bounds` (instead of `values`)", default_doc="none"),
    Key(_INPUT, "spacing", Text(choices=("linear", "log")), "linear",
        "`grid` with `levels`: `\"linear\"` or `\"log\"` steps", rules="`log` needs low > 0"),
    Key(_INPUT, "group", Text(pattern=IDENT_RE, invalid="{value!r} is not a valid group name",
                              hint="letters, digits and '_'"),
        None, "the factor this input belongs to (below)", default_doc="none"),
    Key(_INPUT, "units", Text(), None, "the unit of the numbers given here (below)", rules="one of the spellings "
        "of the input's unit", default_doc="the parameter's unit"),
    Key(_INPUT, "description", Text(), "", "free text; for a user model it becomes the variable's `long_name` in "
                                           "the archive"),
)

_GROUP = "groups.NAME"
_GROUPS = (
    Key(_GROUP, "joint", Text(choices=JOINTS), REQUIRED,
        "the joint distribution of the group's inputs: `gaussian_copula` (their marginals as declared, dependent "
        "through a Gaussian copula) or `table2` (the roughness of real grades: Ra as declared, D and G from the "
        "Table 2 calibration with a scatter)", missing=", ".join(JOINTS)),
    Key(_GROUP, "inputs", TextList(), None, "`gaussian_copula`: the group's inputs, in the order of the rows of "
        "`rank_correlation`", rules="exactly the inputs declaring this `group`", default_doc="required for "
        "`gaussian_copula`"),
    Key(_GROUP, "rank_correlation", NumberMatrix(), None,
        "`gaussian_copula`: Spearman's rank correlation of each pair of inputs (independent of the marginals)",
        rules="symmetric, 1 on the diagonal, entries in [-1, 1], positive definite after conversion to the normal "
              "copula's correlation 2 sin(pi r / 6)", default_doc="required for `gaussian_copula`"),
    Key(_GROUP, "D_scatter", Number(lo=0.0), 0.0, "`table2`: relative standard deviation of D about the "
        "calibration: D = D_cal(Ra) (1 + D_scatter z)", rules="D stays inside (1, 2) at the truncation",
        units="1"),
    Key(_GROUP, "G_scatter", Number(lo=0.0), 0.0, "`table2`: standard deviation of ln G about the calibration: "
        "G = G_cal(Ra) exp(G_scatter z)", units="1"),
    Key(_GROUP, "truncate", Number(lo=0.0, lo_open=True, hi=10.0), 3.0,
        "`table2`: the normal scatters z are truncated to [-truncate, truncate]", units="standard deviations"),
    Key(_GROUP, "description", Text(), "", "free text (recorded in the archive's provenance)"),
)

_OUTPUTS = (
    Key("outputs", "names", TextList(), REQUIRED, "the outputs to store; the scalar ones are analysed",
        rules="distinct; gear chain: the outputs of `python -m gearuq params --outputs` without a series; user "
              "model: identifiers", missing="a list of output names"),
    Key("outputs", "series", TextList(choices=SERIES), [], "also store these arrays per sample (stored, not "
                                                             "analysed)", rules="gear chain only"),
)

_EXECUTION = (
    Key("execution", "scheduler", Text(pattern=SCHEDULER_RE, invalid="{value!r} is not a scheduler",
                                       hint="'local', 'synchronous' or the address of a Dask scheduler, e.g. "
                                            "'tcp://10.0.0.5:8786'"),
        "local", "`local`: a Dask cluster of single-threaded worker processes on this machine, started for the "
                 "run; `synchronous`: evaluate in the `run` process itself (no cluster; best for small runs and "
                 "debugging); an address (`tcp://HOST:PORT`, also `tls://`, `ucx://`, `inproc://`): an existing "
                 "cluster"),
    Key("execution", "workers", Integer(1, 4096), None, "worker processes of the `local` cluster (ignored "
                                                         "otherwise)", default_doc="one per core"),
    Key("execution", "chunk_size", Integer(1, 1_000_000), 256,
        "samples per chunk: the unit of work sent to a worker, of writing, of resuming and of hashing. Smaller "
        "chunks lose less on an interruption and balance better; larger ones have less overhead", units="samples"),
    Key("execution", "max_evaluations", Integer(1, 10**12, hi_doc="10^12"), 200_000,
        "a safety limit: a study that needs more evaluations is refused before anything runs; raise it explicitly "
        "for a big study", units="evaluations"),
)

_ANALYSIS = (
    Key("analysis", "confidence_level", Number(0.0, 1.0, lo_open=True, hi_open=True, example="0.95"), 0.95,
        "level of the intervals of the Sobol' indices and of Morris mu*"),
    Key("analysis", "resamples", Integer(10, 100_000), 1000,
        "bootstrap resamples for those intervals and for the probability of ranking first"),
    Key("analysis", "on_failure", Text(choices=ON_FAILURE), "drop", "what to do with samples that are not `ok` "
                                                                     "(below)"),
    Key("analysis", "convergence", Boolean(), True,
        "`sobol`: also compute the indices of the nested designs N/8, N/4, N/2 (each a valid Sobol' design), to see "
        "whether they have settled"),
    Key("analysis", "target_halfwidth", Number(0.0, 0.5, lo_open=True, example="0.05"), 0.05,
        "`sobol`: the largest acceptable half-width of the interval of any S1 or ST; every index's verdict "
        "(converged, or the N it needs) is judged against it, and with a budget `run` doubles N until it is reached",
        units="1"),
    Key("analysis", "max_evaluations", Integer(1, 10**12, hi_doc="10^12"), None,
        "`sobol`: budget of the convergence rounds: `run` doubles N (reusing every evaluated sample) while an index "
        "misses the target and the doubled design stays within this many evaluations",
        rules="at least the first round's evaluations; at most `[execution] max_evaluations`", units="evaluations",
        default_doc="none (no rounds)"),
    Key("analysis", "max_wall_time", Number(lo=0.0, lo_open=True, example="60"), None,
        "`sobol`: time guard of the convergence rounds: a round starts only if, at the rate measured in this run, it "
        "ends within this many seconds of the run's start", units="s", default_doc="none"),
    Key("analysis", "transform", ChoicePerName(choices=TRANSFORMS), "raw",
        "`sobol`: analyse `log(y)` or `rank(y)` instead of the stored output `y` (which stays raw); one word for "
        "every analysed output, or a table `{output = \"log\"}`", rules="table keys: analysed outputs"),
    Key("analysis", "on_nonpositive", Text(choices=ON_NONPOSITIVE), "error",
        "what a `log` transform does with a value <= 0: `error` (names the output and the sample) or `drop_blocks` "
        "(drops their Saltelli blocks, with a note)"),
    Key("analysis", "second_opinion", Text(choices=SECOND_OPINIONS), "pawn",
        "`sobol`: a moment-independent index computed from the same samples and printed beside ST, with a verdict "
        "on whether it ranks the factors in the same order (below)"),
)

SECTIONS: tuple[Section, ...] = (
    Section("study", True, "[study] with name and design", "What the study is and which design it uses.",
            keys=_STUDY),
    Section("model", False, "", "Which model the design evaluates.", keys=_MODEL,
            free_keys=FreeKeys("*PARAMETER* `=` *value*", "number, string or boolean", "the preset's value",
                               "any parameter of `python -m gearuq params`, inside its valid range; gear chain only",
                               "the parameter's", "fix that parameter for the whole study, e.g. `contact_loss = "
                               "true`, `torque = 60.0`, `inertia_pinion = 1.18e-4`")),
    Section("inputs", True, "[inputs.NAME] tables, one per sampled parameter", "One table per sampled input.",
            keys=_INPUTS, per_name=True),
    Section("groups", False, "", "The joint distribution of one group's inputs (dependence within a group).",
            keys=_GROUPS, per_name=True),
    Section("outputs", True, "[outputs] names = [ ... ]", "What the archive keeps and the analysis ranks.",
            keys=_OUTPUTS),
    Section("execution", False, "", "How to run.", keys=_EXECUTION),
    Section("analysis", False, "", "How the stored outputs are analysed.", keys=_ANALYSIS),
)



def section(name: str) -> Section:
    """The section named ``name`` ('inputs' for the tables [inputs.NAME])."""
    return next(s for s in SECTIONS if s.name == name)
