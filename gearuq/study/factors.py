"""Which inputs make up each factor of an archive's analysis: a group's inputs, or an ungrouped input itself.

The archive stores the varying inputs as its ``input`` coordinate (in the study's order) and, when the study
declares groups, the factor of each of them in the ``groups`` attribute (its group, or its own name); constant
inputs are in neither. ``show`` and ``report`` both read the membership from here.
"""

from __future__ import annotations

from typing import Any

__all__ = ["factor_inputs"]


def factor_inputs(ds: Any) -> dict[str, list[str]]:
    """Factor -> the varying inputs it moves, factors in order of appearance (``ds``: an archive's Dataset)."""
    varying = [str(v) for v in ds["input"].values] if "input" in ds.coords else []
    groups = [str(g) for g in ds.attrs.get("groups") or []]
    if not groups:
        return {name: [name] for name in varying}
    out: dict[str, list[str]] = {}
    for name, group in zip(varying, groups, strict=True):
        out.setdefault(group or name, []).append(name)
    return out
