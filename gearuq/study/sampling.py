"""Designs on the unit cube mapped to physical values by each input's inverse CDF.

Designs: Saltelli's scheme on a scrambled Sobol' sequence (SALib, grouped when the
inputs declare groups), a full grid, Latin hypercube, Morris trajectories
(SALib) and plain Monte Carlo. Seeds come from the study's master seed through
``numpy.random.SeedSequence``: one stream for the design, one for the bootstrap,
one per sample for any random model input, so results do not depend on chunking,
workers or resumption.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .schema import Study

__all__ = ["Design", "build_design", "design_seed", "bootstrap_seed", "second_opinion_seed", "sample_seeds",
           "salib_problem", "saltelli_sample"]

_STREAM_DESIGN, _STREAM_BOOTSTRAP, _STREAM_SAMPLE = 0, 1, 2


def _seed_from(master: int, *key: int) -> int:
    state = np.random.SeedSequence(master, spawn_key=key).generate_state(2, dtype=np.uint32)
    value = int(state[0]) << 31 | int(state[1]) >> 1
    return value or 1  # never 0: SALib treats seed=0 as "no seed"


def design_seed(study: Study) -> int:
    """Seed of the design's random stream (scrambling, LHS permutations, Morris starts)."""
    return _seed_from(study.seed, _STREAM_DESIGN)


def bootstrap_seed(study: Study) -> int:
    """Seed of the bootstrap of the sensitivity analysis (repeatable, for ``verify``)."""
    return _seed_from(study.seed, _STREAM_BOOTSTRAP)


def second_opinion_seed(study: Study) -> int:
    """Seed of the bootstrap of the second opinion (PAWN or CvM), a stream of its own beside the Sobol' one."""
    return _seed_from(study.seed, _STREAM_BOOTSTRAP, 1)


def sample_seeds(study: Study, index: NDArray[np.int64]) -> NDArray[np.int64]:
    """One seed per sample index for random model inputs (e.g. a per-sample W-M realisation)."""
    return np.array([_seed_from(study.seed, _STREAM_SAMPLE, int(i)) for i in index], dtype=np.int64)


@dataclass(frozen=True)
class Design:
    """The evaluations of a study.

    unit : (n, d) unit-cube coordinates of the varying inputs (grid: position in the levels)
    values : input name -> (n,) physical values (constants included), in the parameter's unit
    block : (n,) index of the Saltelli block / Morris trajectory of each row (sobol, morris), else the row
    role : (n,) for sobol the role of the row in its block: 'A', 'B', 'AB<k>', 'BA<k>' (k: factor); else ''
    """

    unit: NDArray[np.float64]
    values: dict[str, NDArray[np.float64]]
    block: NDArray[np.int64]
    role: NDArray[np.object_]

    def __len__(self) -> int:
        return self.unit.shape[0]


def salib_problem(study: Study) -> dict[str, Any]:
    """The SALib problem on the unit cube (groups when the study declares any)."""
    names = [i.name for i in study.varying]
    problem: dict[str, Any] = {"num_vars": len(names), "names": names, "bounds": [[0.0, 1.0]] * len(names)}
    if study.groups is not None:
        problem["groups"] = list(study.groups)
    return problem


def saltelli_sample(problem: dict[str, Any], n: int, *, second_order: bool, seed: int) -> NDArray[np.float64]:
    """``SALib.sample.sobol.sample(problem, n, calc_second_order=second_order, scramble=True, seed=seed)``,
    vectorised: SALib fills its (n (2 D + 2), D) matrix element by element in Python (4.3 s at n = 131072, more
    than the rest of a 1M-evaluation design); the same scrambled Sobol' base sequence (scipy's ``qmc.Sobol`` of
    dimension 2 D) and the same rows: per base sample A, AB_k (A with group k's columns from B), [BA_k], B."""
    from SALib.util import compute_groups_matrix, scale_samples
    from scipy.stats import qmc

    d = int(problem["num_vars"])
    base = qmc.Sobol(d=2 * d, scramble=True, seed=seed).random(n)
    a, b = base[:, :d], base[:, d:]
    groups = problem.get("groups")
    if groups:
        _, group_names = compute_groups_matrix(groups)
        masks = [np.array([g == name for g in groups]) for name in group_names]
    else:
        masks = [np.arange(d) == k for k in range(d)]
    size = 2 * len(masks) + 2 if second_order else len(masks) + 2
    out = np.empty((n, size, d))
    out[:, 0] = a
    for k, mask in enumerate(masks):
        out[:, 1 + k] = np.where(mask, b, a)
        if second_order:
            out[:, 1 + len(masks) + k] = np.where(mask, a, b)
    out[:, -1] = b
    return np.asarray(scale_samples(out.reshape(n * size, d), problem), dtype=np.float64)


def _unit_design(study: Study) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.object_]]:
    d = len(study.varying)
    n = study.samples or 0  # a grid has no sample count
    seed = design_seed(study)
    if study.design == "sobol":
        unit = saltelli_sample(salib_problem(study), n, second_order=study.second_order, seed=seed)
        g = len(study.factors)
        roles = ["A"] + [f"AB{k}" for k in range(g)] + ([f"BA{k}" for k in range(g)] if study.second_order else [])
        roles.append("B")
        size = len(roles)
        return unit, np.repeat(np.arange(n), size), np.array(roles * n, dtype=np.object_)
    if study.design == "morris":
        from SALib.sample import morris as salib_morris

        unit = salib_morris.sample(salib_problem(study), n, num_levels=study.levels, seed=seed)
        size = len(study.factors) + 1
        return unit, np.repeat(np.arange(n), size), np.full(unit.shape[0], "", dtype=np.object_)
    if study.design == "lhs":
        from scipy.stats import qmc

        rng = np.random.default_rng(seed)
        try:
            sampler = qmc.LatinHypercube(d=d, rng=rng)
        except TypeError:  # scipy < 1.15
            sampler = qmc.LatinHypercube(d=d, seed=rng)
        unit = sampler.random(n)
        return unit, np.arange(n), np.full(n, "", dtype=np.object_)
    if study.design == "mc":
        unit = np.random.default_rng(seed).random((n, d))
        return unit, np.arange(n), np.full(n, "", dtype=np.object_)
    # grid: every combination, the first input varying slowest
    levels = [i.values or () for i in study.varying]
    pos = np.array(list(itertools.product(*[range(len(v)) for v in levels])), dtype=np.float64).reshape(-1, d)
    unit = pos / np.maximum(np.array([len(v) - 1 for v in levels], dtype=np.float64), 1.0)
    return unit, np.arange(unit.shape[0]), np.full(unit.shape[0], "", dtype=np.object_)


def build_design(study: Study) -> Design:
    """The study's design in physical units (deterministic for a given study and seed).

    Each varying input has one unit-cube column. An independent input is mapped by its inverse CDF; the inputs of
    a group with a joint distribution are mapped together, row by row, from the group's block of columns (which the
    Saltelli scheme swaps as one, so every row holds one joint draw of each group).
    """
    unit, block, role = _unit_design(study)
    n = unit.shape[0]
    column = {spec.name: j for j, spec in enumerate(study.varying)}
    values: dict[str, NDArray[np.float64]] = {}
    for group, joint in study.joints.items():
        members = {name: unit[:, column[name]] for name in joint.members}
        if study.design == "grid":  # the schema refuses joint distributions on a grid
            raise ValueError(f"group {group!r}: a joint distribution needs a sampled design")
        values.update(joint.values(members))
    for spec in study.inputs:
        dist = spec.distribution
        if spec.name in values:
            continue
        if dist is not None and dist.is_constant:
            values[spec.name] = np.full(n, float(dist.params["value"]))
            continue
        j = column[spec.name]
        if study.design == "grid":
            levels = np.asarray(spec.values or (), dtype=float)
            idx = np.rint(unit[:, j] * max(len(levels) - 1, 1)).astype(int)
            values[spec.name] = levels[idx]
        elif dist is not None:
            values[spec.name] = dist.ppf(unit[:, j])
        else:  # the schema gives every input of a sampled design a distribution
            raise ValueError(f"input {spec.name!r} has neither a distribution nor grid values")
    return Design(unit, {spec.name: values[spec.name] for spec in study.inputs}, block, role)
