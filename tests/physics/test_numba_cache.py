"""A compiled kernel's on-disk cache follows the modules it takes functions and constants from
(gearuq.physics._numba_cache.bind): numba keys the cache on the kernel's own file only, so without the binding a
changed constant elsewhere is loaded stale from the cache."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

KERNEL = """
import numba
import constants
from gearuq.physics import _numba_cache

@numba.njit(cache=True)
def scaled(x):
    return constants.FACTOR * x

if {bind}:
    _numba_cache.bind(scaled, (constants,))
print(scaled(2.0), sum(scaled.stats.cache_hits.values()), sum(scaled.stats.cache_misses.values()))
"""


def _run(folder: Path) -> tuple[float, int, int]:
    env = {"NUMBA_CACHE_DIR": str(folder / "cache"), "PYTHONPATH": f"{folder}:{Path(__file__).parents[2]}",
           "PATH": "/usr/bin:/bin"}
    r = subprocess.run([sys.executable, str(folder / "kernel.py")], env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    value, hits, misses = r.stdout.split()
    return float(value), int(hits), int(misses)


@pytest.mark.parametrize("bind", [True, False])
def test_a_changed_constant_of_another_module_recompiles_the_kernel_only_when_bound(tmp_path, bind):
    (tmp_path / "kernel.py").write_text(textwrap.dedent(KERNEL.format(bind=bind)))
    (tmp_path / "constants.py").write_text("FACTOR = 3.0\n")
    assert _run(tmp_path) == (6.0, 0, 1)  # compiled
    assert _run(tmp_path) == (6.0, 1, 0)  # loaded from the cache
    (tmp_path / "constants.py").write_text("FACTOR = 5.0\n")
    if bind:
        assert _run(tmp_path) == (10.0, 0, 1)  # compiled again with the new constant
        assert _run(tmp_path) == (10.0, 1, 0)
    else:  # numba alone loads the kernel compiled with the old constant: what the binding is for
        assert _run(tmp_path) == (6.0, 1, 0)


PART = """
import json
from gearuq.physics.chain import compile_kernels
from gearuq.physics._dynamics_kernel import simulate_kernel
from gearuq.physics._stiffness_kernel import solve_rough_kernel
from gearuq.physics.vmd import _numba_kernel

compile_kernels("others")
print(json.dumps({name: [sum(k.stats.cache_hits.values()), sum(k.stats.cache_misses.values())]
                  for name, k in (("dynamics", simulate_kernel), ("contact", solve_rough_kernel),
                                  ("vmd", _numba_kernel()))}))
"""


def test_the_other_part_of_compile_kernels_compiles_the_contact_solve_and_vmd_and_not_the_dynamics_kernel(tmp_path):
    """A cold run compiles the chain's kernels in two processes side by side (gearuq.physics.chain.KERNEL_PARTS): the
    part beside the dynamics kernel's compiles the contact solve and VMD into an empty cache (one compile each, of
    the types a chain evaluation loads) and never the dynamics kernel, which would make the two parts one."""
    import json

    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": str(Path(__file__).parents[2]),
           "PATH": "/usr/bin:/bin"}
    r = subprocess.run([sys.executable, "-c", PART], env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    counts = json.loads(r.stdout.strip().splitlines()[-1])
    assert counts == {"dynamics": [0, 0], "contact": [0, 1], "vmd": [0, 1]}, counts
    from gearuq.physics.chain import compile_kernels

    with pytest.raises(ValueError, match="part"):
        compile_kernels("everything")
