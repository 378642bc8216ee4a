"""A cheap stand-in for the gear chain with the main study's inputs and outputs, for the 1M-evaluation benchmark.

``[model] entry = "benchmarks.scale_model:surrogate"``: closed forms of the trends the chain shows (Archard wear
h ~ N R_q^1.589 T^2.719, vibration growing with load and wear), a few microseconds per sample, so that a study of
1,048,576 evaluations measures what the study layer costs (design, archive streaming, Dask, analysis), not the
physics. Not a physical model: its numbers mean nothing beyond their spread (heavy-tailed, as the chain's).
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray


def surrogate(inputs: Mapping[str, NDArray[np.float64]]) -> dict[str, NDArray[np.float64]]:
    """The main job's five outputs from Ra [um], D, G [m], torque [N m] and meshing_count (vectorised)."""
    ra = np.asarray(inputs["Ra"], dtype=float)
    torque = np.asarray(inputs["torque"], dtype=float)
    count = np.asarray(inputs["meshing_count"], dtype=float)
    d = np.asarray(inputs["D"], dtype=float)
    rq = 1.25e-6 * ra * (1.0 + 10.0 * (d - d.mean()))
    wear = 2.0e-5 * (count / 1e8) * (np.abs(rq) / 1e-6) ** 1.589 * (torque / 50.0) ** 2.719
    vib = 1e-6 * (torque / 50.0) * (1.0 + 50.0 * wear / 1e-4) + 2e-7 * np.sin(7.0 * ra)
    return {"vibration_max": vib, "vibration_rms": 0.6 * vib + 1e-8 * ra, "imf1_max": vib * (1.0 + 0.1 * np.cos(ra)),
            "wear_depth_max": wear, "tvms_mean": 3.0e8 * (1.0 - 0.05 * wear / 1e-4) * (torque / 50.0) ** 0.1}


from dataclasses import dataclass  # noqa: E402

from gearuq.study.models import Evaluation, GearChainModel  # noqa: E402


@dataclass(frozen=True)
class SurrogateChain(GearChainModel):
    """The gear chain's model description (outputs, units, parameters, provenance) with :func:`surrogate` in place
    of the physics: a study of the main job's inputs (Table 2's calibration included, which only the gear chain may
    use) whose evaluation costs microseconds. Pickled to the Dask workers as the chain's model is."""

    @property
    def reference(self) -> str:
        return "benchmarks.scale_model:SurrogateChain"

    def evaluate(self, inputs: Mapping[str, NDArray[np.float64]]) -> Evaluation:
        delay = float(os.environ.get("GEARUQ_SURROGATE_DELAY") or 0.0)
        if delay > 0:  # scale.py --delay: a chunk that takes as long as the chain's, without using a core
            time.sleep(delay)
        out = surrogate(inputs)
        n = len(next(iter(inputs.values())))
        return Evaluation({k: out[k] for k in self.outputs()}, [""] * n)

    def warm(self) -> None:
        """Nothing to compile."""

    def compile_commands(self) -> list[list[str]]:
        return []  # the surrogate uses no numba kernel: a cold cache must not start the chain's compile


def surrogate_for(study: object) -> SurrogateChain:
    """``model_for`` of the benchmark: the surrogate with the study's chain configuration."""
    from gearuq.study.models import model_for

    chain = model_for(study)  # type: ignore[arg-type]
    assert isinstance(chain, GearChainModel)
    return SurrogateChain(chain.config, chain.output_names, chain.series, chain.latent)
