"""What "halving the step changes no output by more than 0.1 %" means, output by output (README, model reference).

Relative 0.1 % for every output, except where a value can be near zero against the scale it belongs to: there
0.1 % of that scale. Deflection-like outputs [m] against the deflection's RMS, forces [N] against the static
force T1/r_b1, fractions of the record against the record. The VMD iteration count is a diagnostic (it may
move by one iteration).
"""

from __future__ import annotations

import numpy as np

from gearuq.physics.outputs import OUTPUTS

NOT_COMPARED = {"vmd_iterations"}


def assert_halving_within_a_tenth_of_a_percent(base, fine, static_force):
    rms = base["vibration_rms"]
    checked = []
    for name in base.outputs:
        if name in NOT_COMPARED or OUTPUTS[name].series is not None:
            continue
        a, b = np.asarray(base[name], dtype=float), np.asarray(fine[name], dtype=float)
        unit = OUTPUTS[name].unit
        shape = (-1,) + (1,) * (a.ndim - 1)
        if unit == "m":
            scale = rms.reshape(shape)
        elif unit == "N":
            scale = static_force.reshape(shape)
        elif name.endswith("_fraction"):
            scale = np.ones_like(a)
        else:
            scale = np.zeros_like(a)
        bound = 1e-3 * np.maximum(np.abs(a), scale)
        bad = np.abs(b - a) > bound
        assert not bad.any(), (name, a[bad][:3], b[bad][:3])
        checked.append(name)
    return checked
