"""Study files: TOML -> a validated, frozen :class:`Study`.

Every check runs before anything is evaluated, and every problem is reported at once (file, TOML key, what is
wrong, what is allowed, a suggestion for a misspelt key; the line and column when the file is not TOML).
Nothing here runs or imports user code: a declared ``[model] entry`` is only checked for its form.

* :mod:`.keys`: the key table, one row per key (type, default, allowed values, units, rules, meaning, doc anchor);
* :mod:`.types`: the value types of the rows (the checks of one value, their docs and JSON Schema);
* :mod:`.parse`: the structural pass, driven by the table;
* :mod:`.checks`: the domain pass (rules between keys, against the model) that builds the :class:`Study`;
* :mod:`.model`: the frozen dataclasses of a validated study;
* :mod:`.units`: the accepted unit spellings;
* :mod:`.render`: the docs' key tables and the JSON Schema for editors, generated from the table;
* :mod:`.load`: :func:`load_study` and :func:`parse_study`.

The reference of every key is ``docs/study-file.md``.
"""

from .keys import DESIGNS, ON_FAILURE, SCHEDULER_WORDS, SECTIONS, Key, Section
from .load import load_study, parse_content, parse_study
from .model import (
    AnalysisSpec,
    ExecutionSpec,
    InputSpec,
    ModelSpec,
    Study,
    content_hash,
    evaluation_count,
    evaluation_hash,
)
from .units import UNIT_CONVERSIONS

__all__ = [
    "Study", "InputSpec", "ModelSpec", "ExecutionSpec", "AnalysisSpec", "load_study", "parse_study", "DESIGNS",
    "ON_FAILURE", "SCHEDULER_WORDS", "UNIT_CONVERSIONS", "SECTIONS", "Key", "Section", "content_hash",
    "evaluation_count", "evaluation_hash", "parse_content",
]
