"""Which inputs make up each factor of an archive's analysis, and how they depend on each other.

The archive stores the membership once, as the global attribute ``groups``: a mapping factor -> the varying
inputs it moves (a group's inputs, or an ungrouped input itself), in the study's order; constant inputs are in no
factor. ``show`` and ``report`` both read it from here, never by pairing two lists. Archives written before the
mapping (``groups`` as a list beside the ``input`` coordinate) are read too.
"""

from __future__ import annotations

from typing import Any

__all__ = ["factor_inputs", "declares_groups", "dependence_lines"]


def factor_inputs(ds: Any) -> dict[str, list[str]]:
    """Factor -> the varying inputs it moves, factors in order of appearance (``ds``: an archive's Dataset)."""
    groups = ds.attrs.get("groups") or {}
    if isinstance(groups, dict):
        if groups:
            return {str(f): [str(i) for i in members] for f, members in groups.items()}
        groups = []
    varying = [str(v) for v in ds["input"].values] if "input" in ds.coords else []
    if not groups:
        return {name: [name] for name in varying}
    out: dict[str, list[str]] = {}
    for name, group in zip(varying, [str(g) for g in groups], strict=True):
        out.setdefault(group or name, []).append(name)
    return out


def declares_groups(ds: Any) -> bool:
    """True when some factor is a group (not every factor a single input of the same name)."""
    return any(members != [factor] for factor, members in factor_inputs(ds).items())


def dependence_lines(ds: Any) -> list[str]:
    """One line per group with a joint distribution: which inputs are dependent, and how."""
    joints = ds.attrs.get("joint_distributions") or {}
    lines = []
    for group, j in joints.items():
        if j.get("joint") == "gaussian_copula":
            names = list(j.get("inputs", []))
            rank = j.get("rank_correlation", [])
            pairs = ", ".join(f"{names[a]}-{names[b]} {rank[a][b]:+.3g}" for a in range(len(names))
                              for b in range(a + 1, len(names)))
            lines.append(f"{group}: {', '.join(names)} dependent through a Gaussian copula (rank correlation "
                         f"{pairs}); marginals as declared")
        elif j.get("joint") == "table2":
            lines.append(f"{group}: Ra ~ {j.get('Ra')}; D and G follow the Table 2 calibration of Ra, D with a "
                         f"relative scatter of {j.get('D_scatter', 0):g}, ln G of {j.get('G_scatter', 0):g} "
                         f"(normal, truncated to +-{j.get('truncate', 0):g} sd); Ra is recorded, D and G drive the "
                         "model")
        else:
            lines.append(f"{group}: {j}")
    return lines
