"""The value types of the key table: each checks a value in the words of every study-file error, and describes
itself for the docs (:meth:`ValueType.allowed_doc`) and for editors (:meth:`ValueType.json_schema`)."""

from __future__ import annotations

import difflib
import math
import re
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ["ValueType", "Text", "Integer", "Number", "Boolean", "Table", "Interval", "NumberList", "TextList",
           "NumberMatrix", "ChoicePerName", "INVALID", "Report", "show", "closest"]


class _Invalid:
    """The value of a key that failed its check (the problem is recorded; rules that need the key skip it)."""

    def __repr__(self) -> str:
        return "INVALID"


INVALID: Any = _Invalid()
Report = Callable[[str, str, str], None]  # (key, message, allowed)


def show(v: Any) -> str:
    """A value as messages quote it: its repr, cut to about 60 characters."""
    text = repr(v)
    return (text[:60] + "...") if len(text) > 63 else text


def _tokens(word: str) -> list[str]:
    """The parts of a name: runs of letters and runs of digits (``imf1_max`` -> imf, 1, max)."""
    return sorted(re.findall(r"[a-z]+|[0-9]+", word.lower()))


def closest(word: str, choices: tuple[str, ...] | list[str]) -> str | None:
    """The choice a misspelt ``word`` most likely meant, or None: one made of the same parts in another order
    (``imf_max1`` -> ``imf1_max``), else the most similar spelling."""
    same_parts = [c for c in choices if c != word and _tokens(c) == _tokens(word)]
    if len(same_parts) == 1:
        return same_parts[0]
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return close[0] if close else None


def _g(v: float) -> str:
    return f"{v:g}"


class ValueType(ABC):
    """A key's type and allowed values: :meth:`check` a value, :attr:`doc` and :meth:`allowed_doc` describe it,
    :meth:`json_schema` gives it to editors."""

    doc = ""

    @abstractmethod
    def check(self, key: str, v: Any, bad: Report) -> Any:
        """``v`` as checked (INVALID after reporting the problem with ``bad``)."""

    def allowed_doc(self) -> str:
        return ""

    @abstractmethod
    def json_schema(self) -> dict[str, Any]:
        """The JSON Schema of the value (for editors)."""


@dataclass(frozen=True)
class Text(ValueType):
    """A string: any, one of ``choices``, or matching ``pattern`` (then ``invalid`` words the message)."""

    choices: tuple[str, ...] = ()
    pattern: re.Pattern[str] | None = None
    invalid: str = "{value!r} is not allowed"
    hint: str = ""  # what is allowed, in words (pattern strings)
    doc = "string"

    def check(self, key: str, v: Any, bad: Report) -> Any:
        if type(v) is not str:
            bad(key, f"must be a string; got {show(v)}", ", ".join(repr(c) for c in self.choices))
            return INVALID
        if self.choices and v not in self.choices:
            near = closest(v, self.choices)
            bad(key, f"{v!r} is not allowed", (f"did you mean {near!r}? " if near else "") + "one of "
                + ", ".join(repr(c) for c in self.choices))
            return INVALID
        if self.pattern is not None and not self.pattern.fullmatch(v):  # fullmatch: '$' would accept "x\n"
            bad(key, self.invalid.format(value=v), self.hint)
            return INVALID
        return v

    def allowed_doc(self) -> str:
        if self.choices:
            return ", ".join(f"`{c}`" for c in self.choices)
        return self.hint

    def json_schema(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": "string"}
        if self.choices:
            out["enum"] = list(self.choices)
        if self.pattern is not None:
            out["pattern"] = self.pattern.pattern
        return out


@dataclass(frozen=True)
class Integer(ValueType):
    """An integer (a TOML integer: not a float, not a boolean) in ``lo .. hi`` (``hi`` None: no upper limit)."""

    lo: int | None = None
    hi: int | None = None
    hi_doc: str = ""  # how the docs write hi (e.g. '2^40')
    doc = "integer"

    def check(self, key: str, v: Any, bad: Report) -> Any:
        if type(v) is not int:
            bad(key, f"must be an integer; got {show(v)}", "")
            return INVALID
        if (self.lo is not None and v < self.lo) or (self.hi is not None and v > self.hi):
            rng = f">= {self.lo}" if self.hi is None else f"{self.lo} to {self.hi}"
            bad(key, f"must be {rng}; got {v}", "")
            return INVALID
        return v

    def allowed_doc(self) -> str:
        if self.hi is None:
            return f">= {self.lo}" if self.lo is not None else ""
        return f"{self.lo} to {self.hi_doc or self.hi}"

    def json_schema(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": "integer"}
        if self.lo is not None:
            out["minimum"] = self.lo
        if self.hi is not None:
            out["maximum"] = self.hi
        return out


@dataclass(frozen=True)
class Number(ValueType):
    """A finite number (integer or float), optionally above ``lo`` / below ``hi``, each bound open or closed."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    example: str = ""
    doc = "number"

    def check(self, key: str, v: Any, bad: Report) -> Any:
        if type(v) not in (int, float):
            bad(key, f"must be a number; got {show(v)}", "")
            return INVALID
        if not math.isfinite(v):
            bad(key, f"must be finite; got {v}", "")
            return INVALID
        low_ok = self.lo is None or (v > self.lo if self.lo_open else v >= self.lo)
        high_ok = self.hi is None or (v < self.hi if self.hi_open else v <= self.hi)
        if not (low_ok and high_ok):
            bad(key, f"must be {self._range()}; got {v}", f"e.g. {self.example}" if self.example else "")
            return INVALID
        return float(v)

    def _range(self) -> str:
        if self.lo is not None and self.hi is not None:
            opened = " (exclusive)" if self.lo_open and self.hi_open else ""
            return f"between {_g(self.lo)} and {_g(self.hi)}{opened}"
        if self.lo is not None:
            return f"{'>' if self.lo_open else '>='} {_g(self.lo)}"
        return f"{'<' if self.hi_open else '<='} {_g(self.hi)}"  # type: ignore[arg-type]

    def allowed_doc(self) -> str:
        if self.lo is None and self.hi is None:
            return ""
        if self.lo is not None and self.hi is not None and self.lo_open and self.hi_open:
            return f"strictly between {_g(self.lo)} and {_g(self.hi)}"
        return self._range()

    def json_schema(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": "number"}
        if self.lo is not None:
            out["exclusiveMinimum" if self.lo_open else "minimum"] = self.lo
        if self.hi is not None:
            out["exclusiveMaximum" if self.hi_open else "maximum"] = self.hi
        return out


@dataclass(frozen=True)
class Boolean(ValueType):
    doc = "boolean"

    def check(self, key: str, v: Any, bad: Report) -> Any:
        if type(v) is not bool:
            bad(key, f"must be true or false; got {show(v)}", "")
            return INVALID
        return v

    def json_schema(self) -> dict[str, Any]:
        return {"type": "boolean"}


@dataclass(frozen=True)
class Table(ValueType):
    """A TOML table whose keys are free (e.g. a user model's options)."""

    doc = "table"

    def check(self, key: str, v: Any, bad: Report) -> Any:
        if not isinstance(v, dict):
            bad(key, f"must be a table ([{key}]); got {type(v).__name__}", "")
            return INVALID
        wrong = [(k, x) for k, x in _leaves(key, v) if not isinstance(x, (str, int, float, bool))]
        for where, x in wrong:  # TOML dates and times: the archive records the table as JSON, which has none
            bad(where, f"must be a string, number or boolean (or a list or table of them); got the TOML "
                       f"{type(x).__name__} {show(x)}", "write it as a string, e.g. \"2024-05-27\"")
        return INVALID if wrong else v

    def json_schema(self) -> dict[str, Any]:
        return {"type": "object"}


def _leaves(key: str, v: Any) -> list[tuple[str, Any]]:
    """(dotted key, value) of every value inside nested tables and lists (iteratively)."""
    out, stack = [], [(key, v)]
    while stack:
        k, x = stack.pop()
        if isinstance(x, dict):
            stack.extend((f"{k}.{name}", y) for name, y in x.items())
        elif isinstance(x, list):
            stack.extend((f"{k}[{j}]", y) for j, y in enumerate(x))
        else:
            out.append((k, x))
    return sorted(out)


@dataclass(frozen=True)
class Interval(ValueType):
    """``[low, high]``: two finite numbers, low < high."""

    doc = "list of two numbers `[low, high]`"

    def check(self, key: str, v: Any, bad: Report) -> Any:
        if not isinstance(v, list) or len(v) != 2:
            bad(key, f"must be a list of two numbers [low, high]; got {show(v)}", "")
            return INVALID
        lo, hi = (Number().check(f"{key}[{j}]", x, bad) for j, x in enumerate(v))
        if lo is INVALID or hi is INVALID:
            return INVALID
        if not lo < hi:
            bad(key, f"low must be below high; got [{v[0]}, {v[1]}]", "bounds = [low, high], low < high")
            return INVALID
        return (lo, hi)

    def allowed_doc(self) -> str:
        return "low < high"

    def json_schema(self) -> dict[str, Any]:
        return {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}


@dataclass(frozen=True)
class NumberList(ValueType):
    """A non-empty list of distinct finite numbers."""

    doc = "list of numbers"

    def check(self, key: str, v: Any, bad: Report) -> Any:
        if not isinstance(v, list) or not v:
            bad(key, f"must be a non-empty list of numbers; got {show(v)}", "")
            return INVALID
        nums = [Number().check(f"{key}[{j}]", x, bad) for j, x in enumerate(v)]
        if any(x is INVALID for x in nums):
            return INVALID
        if len(set(nums)) != len(nums):
            bad(key, "has repeated values", "")
        return nums

    def allowed_doc(self) -> str:
        return "non-empty, distinct"

    def json_schema(self) -> dict[str, Any]:
        return {"type": "array", "items": {"type": "number"}, "minItems": 1, "uniqueItems": True}


@dataclass(frozen=True)
class TextList(ValueType):
    """A list of strings: non-empty (``choices`` empty), or drawn from ``choices``."""

    choices: tuple[str, ...] = ()
    doc = "list of strings"

    def check(self, key: str, v: Any, bad: Report) -> Any:
        if self.choices:
            if not isinstance(v, list) or any(x not in self.choices for x in v):
                bad(key, f"must be a list drawn from {', '.join(self.choices)}; got {show(v)}", "")
                return INVALID
            return list(dict.fromkeys(v))
        if not isinstance(v, list) or not v or any(type(x) is not str for x in v):
            bad(key, f"must be a non-empty list of strings; got {show(v)}", "")
            return INVALID
        return list(v)

    def allowed_doc(self) -> str:
        return ", ".join(f"`{c}`" for c in self.choices) if self.choices else "non-empty"

    def json_schema(self) -> dict[str, Any]:
        items: dict[str, Any] = {"type": "string"}
        if self.choices:
            items["enum"] = list(self.choices)
            return {"type": "array", "items": items}
        return {"type": "array", "items": items, "minItems": 1}


@dataclass(frozen=True)
class NumberMatrix(ValueType):
    """A square matrix of finite numbers, as a list of rows: ``[[1.0, 0.5], [0.5, 1.0]]``."""

    doc = "list of lists of numbers"

    def check(self, key: str, v: Any, bad: Report) -> Any:
        if not isinstance(v, list) or not v or not all(isinstance(r, list) for r in v):
            bad(key, f"must be a matrix, a list of rows [[a, b], [c, d]]; got {show(v)}", "")
            return INVALID
        n = len(v)
        if any(len(r) != n for r in v):
            bad(key, f"must be square: {n} rows of {n} numbers; got rows of {[len(r) for r in v]}", "")
            return INVALID
        rows = [[Number().check(f"{key}[{i}][{j}]", x, bad) for j, x in enumerate(r)] for i, r in enumerate(v)]
        if any(x is INVALID for r in rows for x in r):
            return INVALID
        return rows

    def allowed_doc(self) -> str:
        return "square"

    def json_schema(self) -> dict[str, Any]:
        return {"type": "array", "minItems": 1, "items": {"type": "array", "items": {"type": "number"}}}


@dataclass(frozen=True)
class ChoicePerName(ValueType):
    """One of ``choices`` for every name, or a table name -> one of ``choices`` (the names are checked by the
    domain pass: e.g. the analysed outputs)."""

    choices: tuple[str, ...] = ()
    doc = "string, or table of strings"

    def check(self, key: str, v: Any, bad: Report) -> Any:
        if isinstance(v, str):
            return Text(choices=self.choices).check(key, v, bad)
        if not isinstance(v, dict):
            bad(key, f"must be a string or a table {{name = choice}}; got {show(v)}",
                ", ".join(repr(c) for c in self.choices))
            return INVALID
        out = {name: Text(choices=self.choices).check(f"{key}.{name}", x, bad) for name, x in v.items()}
        return INVALID if any(x is INVALID for x in out.values()) else out

    def allowed_doc(self) -> str:
        return ", ".join(f"`{c}`" for c in self.choices) + ", for every name or per name"

    def json_schema(self) -> dict[str, Any]:
        one = {"type": "string", "enum": list(self.choices)}
        return {"oneOf": [one, {"type": "object", "additionalProperties": one}]}
