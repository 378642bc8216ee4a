"""The integrators address their arrays by name (issue 14 item 5): a renamed or reordered entry is caught."""

import ast
import pathlib

import numpy as np
import pytest

from gearuq.physics import _dynamics_layout as layout
from gearuq.physics.chain import evaluate_chain
from gearuq.physics.dynamics import DynamicParameters, DynamicTables, simulate
from gearuq.physics.outputs import OUTPUTS
from gearuq.physics.params import preset

PHYSICS = pathlib.Path(__file__).resolve().parents[2] / "gearuq" / "physics"
LAYOUTS = {
    "STATS": ("N_STATS", [n.upper() for n in layout.STATS]),
    "TABLE_FIELDS": ("N_TABLE_FIELDS", [n.upper() for n in layout.TABLE_FIELDS]),
    "PARAMETERS": ("N_PARAMETERS", [n.upper() for n in layout.PARAMETERS]),
    "STATE": ("N_STATE", [n.upper() for n in layout.STATE]),
    "RECORDS": ("N_RECORDS", ["RECORD_" + n.upper() for n in layout.RECORDS]),
    "STEADY": ("N_STEADY", ["STEADY_" + n.upper() for n in layout.STEADY]),
    "STEADY_DEFLECTION": ("N_STEADY_DEFLECTION", ["STEADY_" + n.upper() for n in layout.STEADY_DEFLECTION]),
}


@pytest.mark.parametrize("names", list(LAYOUTS))
def test_each_name_has_its_own_index_and_the_indices_cover_the_layout(names):
    size, constants = LAYOUTS[names]
    entries = getattr(layout, names)
    indices = [getattr(layout, c) for c in constants]
    assert sorted(indices) == list(range(getattr(layout, size)))
    assert [entries[i].upper() for i in indices] == [c.removeprefix("RECORD_").removeprefix("STEADY_")
                                                     for c in constants]


def test_the_layouts_are_those_of_the_dataclasses():
    assert tuple(f for f in DynamicTables.__dataclass_fields__) == layout.TABLE_FIELDS
    per_sample = [f for f in DynamicParameters.__dataclass_fields__ if f not in ("mass_pinion", "mass_gear",
                                                                                   "equivalent_mass")]
    assert tuple(per_sample) == layout.PARAMETERS[:len(per_sample)]


@pytest.mark.parametrize("contact_loss", [False, True])
def test_both_kernels_fill_every_statistic_and_agree(contact_loss, monkeypatch):
    """The statistics array starts as NaN: every column must be written, by both kernels, the same."""
    stats = {}
    import gearuq.physics.chain as chain

    def spy(*args, **kwargs):
        response = simulate(*args, **kwargs)
        stats[kwargs["backend"]] = response.stats
        return response

    monkeypatch.setattr(chain, "simulate", spy)
    cfg = preset("paper", contact_loss=contact_loss, transient_meshes=2)
    # an output of each group of statistics: every statistic is accumulated
    every_group = [next(n for n, o in OUTPUTS.items() if o.statistics == group) for group in layout.STATISTIC_GROUPS]
    for backend in ("numba", "numpy"):
        evaluate_chain({"Ra": [3.2], "meshing_count": [1.5e8], "backlash": [20e-6]}, cfg,
                       outputs=every_group, backend=backend)
    assert set(stats["numba"]) == set(stats["numpy"]) == set(layout.STATS)
    for name in layout.STATS:
        assert np.all(np.isfinite(stats["numba"][name])), name
        np.testing.assert_allclose(stats["numba"][name], stats["numpy"][name], rtol=1e-12, err_msg=name)
    s = stats["numba"]
    assert s["deflection_min"] < 0.0 < s["deflection_max"] == s["deflection_abs_max"] or \
        s["deflection_abs_max"] == -s["deflection_min"]
    assert s["transmission_error_min"] < s["transmission_error_max"] and s["force_min"] < s["force_max"]
    if contact_loss:
        assert s["contact_switches"] > 0 and 0.0 < s["back_contact_time"] < s["negative_time"]
    else:
        assert s["contact_switches"] == 0 and s["back_contact_time"] == 0.0


@pytest.mark.parametrize("module", ["_dynamics_kernel.py", "_dynamics_numpy.py", "_dynamics_scalar.py",
                                    "_dynamics_events.py", "dynamics.py"])
def test_no_array_of_the_integrators_is_addressed_by_a_bare_number(module):
    """st[15], z[0], tab[i, q, 3] or par[[1, 6]] would silently follow a reordering of a layout."""
    named_arrays = {"st", "stats", "z", "z0", "zs", "za", "zb", "zt", "zr", "zi", "zbuf", "ztrial", "tab", "par",
                    "pr", "out", "scratch", "row", "uniform", "k1", "k2", "k3", "k4", "f1", "f2", "f3", "f4", "ks",
                    "dz", "z_new"}
    tree = ast.parse((PHYSICS / module).read_text())
    checked = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name) and node.value.id in named_arrays:
            parts = node.slice.elts if isinstance(node.slice, ast.Tuple) else [node.slice]
            last = parts[-1]
            if node.value.id in ("tab", "z0") and len(parts) < 2:
                continue
            index = parts[0] if node.value.id == "uniform" else last  # the record array: its first axis is named
            bad = isinstance(index, ast.Constant) or isinstance(index, ast.List)
            assert not bad, f"{module}:{node.lineno}: {ast.unparse(node)}"
            checked.append(node)
    assert checked, "the check found no subscript to check"


def test_the_lane_loops_extrema_are_the_scalar_ones_bit_for_bit():
    """The kernel's lane loops find a step's extrema without branches (:func:`_lane_hermite_extrema`); they must be
    those of the scalar :func:`hermite_extrema` exactly, over monotone steps, steps with an interior extremum, a
    quadratic-free derivative (A = 0) and a double root."""
    numba = pytest.importorskip("numba")
    from gearuq.physics._dynamics_kernel import _lane_hermite_extrema
    from gearuq.physics._dynamics_scalar import hermite_extrema

    @numba.njit(error_model="numpy")
    def both(d0, v0, d1, v1, h):  # type: ignore[no-untyped-def]
        out = np.empty((d0.size, 4))
        for i in range(d0.size):
            out[i, 0], out[i, 1] = hermite_extrema(d0[i], v0[i], d1[i], v1[i], h)
            out[i, 2], out[i, 3] = _lane_hermite_extrema(d0[i], v0[i], d1[i], v1[i], h)
        return out

    rng = np.random.default_rng(7)
    n = 20000
    d0, d1 = rng.normal(size=n), rng.normal(size=n)
    v0, v1 = rng.normal(size=n) * 3.0, rng.normal(size=n) * 3.0
    # a = 0 (the derivative's quadratic degenerates): m1 = 2 d1 - 2 d0 - m0; a double root: v0 = v1 = 0
    d0[:50], d1[:50], v0[:50] = 0.0, 1.0, 1.0
    v1[:50] = 2.0 * (d1[:50] - d0[:50]) - v0[:50]
    v0[50:60] = v1[50:60] = 0.0
    out = both(d0, v0, d1, v1, 1.0)
    interior = (out[:, 0] < np.minimum(d0, d1)) | (out[:, 1] > np.maximum(d0, d1))
    assert interior.sum() > n // 10  # many steps have an extremum inside
    np.testing.assert_array_equal(out[:, 2:], out[:, :2])
