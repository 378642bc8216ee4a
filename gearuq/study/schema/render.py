"""The key table rendered for people and for editors: Markdown tables for ``docs/study-file.md`` and a JSON Schema.

``python -m gearuq schema --markdown`` prints the tables that ``docs/study-file.md`` embeds between its
``<!-- keys:SECTION:begin/end -->`` markers; ``python -m gearuq schema`` prints the JSON Schema committed as
``docs/study-file.schema.json`` (editors with a TOML language server, e.g. Taplo / Even Better TOML, check a
study file against it as it is typed). ``tests/test_docs.py`` keeps both equal to what the table generates.
"""

from __future__ import annotations

import json
from typing import Any

from ...physics.params import ParameterInfo, parameter_table
from .keys import REQUIRED, SECTIONS, Key, Section

__all__ = ["markdown_tables", "markdown_table", "json_schema", "json_schema_text"]

SCHEMA_URI = "https://json-schema.org/draft/2020-12/schema"
HEADER = ("| key | type | default | allowed | units | meaning |", "|---|---|---|---|---|---|")


def _cell(text: object) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _default(key: Key) -> str:
    if key.default_doc:
        return key.default_doc
    v = key.default
    if v is REQUIRED:
        return "required"
    if v is None:
        return "none"
    if isinstance(v, bool):
        return f"`{str(v).lower()}`"
    if isinstance(v, str):
        return f'`"{v}"`'
    if isinstance(v, (dict, list)):
        return f"`{json.dumps(v)}`"
    return str(v)


def _allowed(key: Key) -> str:
    parts = [p for p in (key.type.allowed_doc(), key.rules) if p]
    return "; ".join(parts)


def markdown_table(section: Section) -> str:
    """The Markdown table of one section's keys (with its free keys, if it takes any, as the last row)."""
    lines = list(HEADER)
    for k in section.keys:
        lines.append(f"| `{k.name}` | {_cell(k.type.doc)} | {_cell(_default(k))} | {_cell(_allowed(k))} | "
                     f"{_cell(k.units)} | {_cell(k.doc)} |")
    if section.free_keys is not None:
        f = section.free_keys
        lines.append(f"| {f.key} | {_cell(f.type)} | {_cell(f.default)} | {_cell(f.allowed)} | {_cell(f.units)} | "
                     f"{_cell(f.doc)} |")
    return "\n".join(lines) + "\n"


def markdown_tables() -> str:
    """Every section's table, each between the markers that docs/study-file.md embeds it with."""
    blocks = []
    for s in SECTIONS:
        blocks.append(f"<!-- keys:{s.name}:begin -->\n{markdown_table(s)}<!-- keys:{s.name}:end -->\n")
    return "\n".join(blocks)


# -- JSON Schema ---------------------------------------------------------------------------------------------------

def _describe(key: Key) -> str:
    parts = [key.doc, f"rules: {key.rules}" if key.rules else "", f"units: {key.units}" if key.units else "",
             f"see {key.anchor}"]
    return ". ".join(p for p in parts if p)


def _property(key: Key) -> dict[str, Any]:
    out = key.type.json_schema()
    out["description"] = _describe(key)
    if key.default is not REQUIRED and key.default is not None:
        out["default"] = key.default
    return out


def _parameter(info: ParameterInfo) -> dict[str, Any]:
    out: dict[str, Any]
    if info.choices is not None:
        out = {"enum": list(info.choices)}
    else:
        out = {"type": "integer" if info.integer else "number"}
        if info.lower is not None:
            out["exclusiveMinimum" if info.lower_open else "minimum"] = info.lower
        if info.upper is not None:
            out["exclusiveMaximum" if info.upper_open else "maximum"] = info.upper
    unit = f" [{info.unit}]" if info.unit not in ("-", "") else ""
    out["description"] = f"{info.description}{unit}; fixed for the whole study (docs/model-reference.md#parameters)"
    if info.default is not None:
        out["default"] = info.default
    return out


def _object(section: Section, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    properties = {k.name: _property(k) for k in section.keys}
    properties.update(extra or {})
    out: dict[str, Any] = {"type": "object", "description": f"{section.doc} See {section.anchor}",
                           "properties": properties, "additionalProperties": False}
    required = [k.name for k in section.keys if k.always_required]
    if required:
        out["required"] = required
    return out


def json_schema() -> dict[str, Any]:
    """JSON Schema (draft 2020-12) of a study file, for editors; gearuq's own checks go further (the rules)."""
    properties: dict[str, Any] = {}
    defs: dict[str, Any] = {}
    for s in SECTIONS:
        if s.per_name:  # a table of tables [SECTION.NAME], each with the section's keys
            one = s.name.removesuffix("s")
            defs[one] = _object(s)
            properties[s.name] = {"type": "object", "description": f"{s.doc} See {s.anchor}",
                                  "additionalProperties": {"$ref": f"#/$defs/{one}"}}
            if s.required:
                properties[s.name]["minProperties"] = 1
        elif s.name == "model":
            params = {r.name: _parameter(r) for r in parameter_table()}
            properties["model"] = _object(s, params)
        else:
            properties[s.name] = _object(s)
    return {
        "$schema": SCHEMA_URI,
        "title": "gearuq study file",
        "description": "A study of gearuq (python -m gearuq validate checks it fully). See docs/study-file.md",
        "type": "object",
        "properties": properties,
        "required": [s.name for s in SECTIONS if s.required],
        "additionalProperties": False,
        "$defs": defs,
    }


def json_schema_text() -> str:
    """The JSON Schema as committed in docs/study-file.schema.json."""
    return json.dumps(json_schema(), indent=2, ensure_ascii=False) + "\n"
