"""The structural pass: TOML text -> tables whose every key is known and of its row's type.

Driven entirely by the key table (:mod:`~gearuq.study.schema.keys`): unknown keys (with a "did you mean"),
missing sections and keys every study needs, and each given value against its row's type and allowed values.
Rules that relate keys to each other, or values to the model, are the second pass
(:mod:`~gearuq.study.schema.checks`). Every problem is collected, none raised, so a study file's errors are
reported all at once.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import Problem, StudyError
from .keys import INVALID, SECTIONS, Key, Section, closest, show

__all__ = ["Checked", "Structure", "decode", "structure"]

Bad = Callable[[str, str, str], None]


@dataclass
class Checked:
    """One table of the file after the structural pass."""

    raw: dict[str, Any]  # as in the file
    keys: dict[str, Key]  # its rows
    values: dict[str, Any] = field(default_factory=dict)  # checked value (INVALID when the check failed)
    present: bool = True  # False: the table is not in the file (or is not a table)

    def given(self, name: str) -> bool:
        return name in self.raw

    def value(self, name: str) -> Any:
        """The checked value; INVALID when given but wrong; the row's default when not given."""
        if name in self.values:
            return self.values[name]
        return self.keys[name].default

    def valid(self, name: str) -> bool:
        """Given, and of its type."""
        return name in self.values and self.values[name] is not INVALID


@dataclass
class Structure:
    """The study file's tables after the structural pass; the tables of a per-name section by name, in file
    order (``named['inputs']['D']`` is ``[inputs.D]``)."""

    content: dict[str, Any]
    sections: dict[str, Checked]
    named: dict[str, dict[str, Checked]]

    def __getitem__(self, name: str) -> Checked:
        return self.sections[name]

    @property
    def inputs(self) -> dict[str, Checked]:
        return self.named["inputs"]


#: Values nested deeper than this (lists in lists, tables in tables) are refused: no study needs them.
MAX_DEPTH = 32


def _depth(value: Any) -> int:
    """How deeply ``value`` nests lists and tables (iteratively: a deep value cannot exhaust the stack here)."""
    deepest, stack = 0, [(value, 0)]
    while stack:
        v, d = stack.pop()
        if isinstance(v, dict):
            children = list(v.values())
        elif isinstance(v, list):
            children = v
        else:
            continue
        deepest = max(deepest, d + 1)
        if deepest > MAX_DEPTH:
            return deepest
        stack.extend((c, d + 1) for c in children)
    return deepest


def decode(text: str, path: str | Path | None) -> dict[str, Any]:
    """The TOML content of ``text``; :class:`StudyError` with the line and column when it is not TOML."""
    try:
        content = tomllib.loads(text)
    except RecursionError:
        raise StudyError(path, [Problem("", f"nests lists or tables too deeply to be read (a study needs at most "
                                            f"{MAX_DEPTH} levels)")]) from None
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
    if _depth(content) > MAX_DEPTH:
        raise StudyError(path, [Problem("", f"nests lists or tables more than {MAX_DEPTH} levels deep; a study needs "
                                            "far fewer")])
    return content


def _unknown(prefix: str, table: dict[str, Any], allowed: tuple[str, ...], bad: Bad) -> None:
    for k in table:
        if k not in allowed:
            near = closest(k, allowed)
            hint = f"did you mean {near!r}?" if near else ", ".join(allowed)
            bad(f"{prefix}.{k}" if prefix else k, "unknown key", hint)


def _check_table(prefix: str, raw: dict[str, Any], section: Section, bad: Bad, *, free_keys: bool) -> Checked:
    keys = {k.name: k for k in section.keys}
    if not free_keys:
        _unknown(prefix, raw, section.key_names, bad)
    checked = Checked(raw, keys)
    for key in section.keys:
        if key.name in raw:
            checked.values[key.name] = key.type.check(f"{prefix}.{key.name}", raw[key.name], bad)
        elif key.always_required:
            bad(f"{prefix}.{key.name}", "missing", key.missing)
    return checked


def _table(name: str, raw: Any, bad: Bad) -> dict[str, Any] | None:
    if raw is None:
        return None
    if not isinstance(raw, dict):
        bad(name, f"must be a table ([{name}]); got {type(raw).__name__}", "")
        return None
    return raw


def structure(content: dict[str, Any], bad: Bad) -> Structure:
    """Check ``content`` against the key table; report every problem with ``bad(key, message, allowed)``."""
    _unknown("", content, tuple(s.name for s in SECTIONS), bad)
    sections: dict[str, Checked] = {}
    named: dict[str, dict[str, Checked]] = {}
    for sec in SECTIONS:
        raw = _table(sec.name, content.get(sec.name), bad)
        if content.get(sec.name) is None and sec.required:
            bad(sec.name, "missing section", sec.missing)
        if sec.per_name:
            sections[sec.name] = Checked(raw or {}, {}, present=raw is not None)
            named[sec.name] = {}
            if raw is not None and not raw and sec.required:
                bad(sec.name, "declares no " + sec.name.rstrip("s"), sec.missing)
            for name, spec in (raw or {}).items():
                key = f"{sec.name}.{name}"
                if not isinstance(spec, dict):
                    bad(key, f"must be a table [{key}]; got {show(spec)}", "")
                    continue
                named[sec.name][name] = _check_table(key, spec, sec, bad, free_keys=False)
            continue
        if raw is None:
            sections[sec.name] = Checked({}, {k.name: k for k in sec.keys}, present=False)
            continue
        # [model] also takes the model's parameters: the checks pass knows them
        sections[sec.name] = _check_table(sec.name, raw, sec, bad, free_keys=sec.free_keys is not None)
    return Structure(content, sections, named)
