"""Input distributions of a study: inverse CDFs from the unit cube, supports, parameters.

Every distribution maps u in (0, 1) to a physical value by its inverse CDF, so any
design on the unit cube (Sobol', LHS, Morris, Monte Carlo) works with any mix of
distributions. Parameters are in the parameter's own unit (after any ``units``
conversion).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Distribution", "DISTRIBUTIONS", "make_distribution", "JOINTS", "GaussianCopula", "Table2Roughness",
           "JointDistribution", "normal_from_rank_correlation"]

# Keys each distribution takes (required, optional), and a description for the docs.
DISTRIBUTIONS: dict[str, dict[str, Any]] = {
    "uniform": {"required": ("bounds",), "optional": (), "doc": "uniform on bounds = [low, high]"},
    "loguniform": {"required": ("bounds",), "optional": (),
                   "doc": "uniform in log on bounds = [low, high], 0 < low < high"},
    "normal": {"required": ("mean", "std"), "optional": (),
               "doc": "normal(mean, std); unbounded: only for parameters with no physical bound"},
    "truncnorm": {"required": ("mean", "std", "bounds"), "optional": (),
                  "doc": "normal(mean, std) truncated to bounds = [low, high]"},
    "lognormal": {"required": ("mu", "sigma"), "optional": ("bounds",),
                  "doc": "exp(normal(mu, sigma)) (mu, sigma of the natural log), optionally truncated to bounds"},
    "triangular": {"required": ("bounds", "mode"), "optional": (),
                   "doc": "triangular on bounds = [low, high] with its peak at mode"},
    "integer": {"required": ("bounds",), "optional": (),
                "doc": "uniform on the integers low..high inclusive (bounds = [low, high], integers)"},
    "constant": {"required": ("value",), "optional": (), "doc": "always value (no design dimension)"},
}

_U_EPS = 1e-12  # keeps inverse CDFs finite at u = 0 and 1 (Morris and grid points sit on the faces)


@dataclass(frozen=True)
class Distribution:
    """A univariate distribution in physical units."""

    kind: str
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def is_constant(self) -> bool:
        return self.kind == "constant"

    def support(self) -> tuple[float, float]:
        """Closed interval containing every value the distribution can produce."""
        p = self.params
        if self.kind == "constant":
            return float(p["value"]), float(p["value"])
        if "bounds" in p:
            return float(p["bounds"][0]), float(p["bounds"][1])
        if self.kind == "normal":
            return -math.inf, math.inf
        if self.kind == "lognormal":
            return 0.0, math.inf
        raise AssertionError(self.kind)

    def support_is_open_below(self) -> bool:
        """True when the lower end of the support is never reached (e.g. lognormal's 0)."""
        return self.kind == "lognormal" and "bounds" not in self.params

    def ppf(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        """Inverse CDF: physical values for unit-cube coordinates ``u``."""
        from scipy import stats

        u = np.clip(np.asarray(u, dtype=float), _U_EPS, 1.0 - _U_EPS)
        p = self.params
        k = self.kind
        if k == "constant":
            return np.full(u.shape, float(p["value"]))
        if k == "uniform":
            lo, hi = p["bounds"]
            return lo + u * (hi - lo)
        if k == "loguniform":
            lo, hi = p["bounds"]
            return np.exp(math.log(lo) + u * (math.log(hi) - math.log(lo)))
        if k == "normal":
            return stats.norm.ppf(u, loc=p["mean"], scale=p["std"])
        if k == "truncnorm":
            lo, hi = p["bounds"]
            a, b = (lo - p["mean"]) / p["std"], (hi - p["mean"]) / p["std"]
            return np.clip(stats.truncnorm.ppf(u, a, b, loc=p["mean"], scale=p["std"]), lo, hi)
        if k == "lognormal":
            if "bounds" in p:
                lo, hi = p["bounds"]
                cdf = stats.norm.cdf
                c_lo, c_hi = cdf((math.log(lo) - p["mu"]) / p["sigma"]), cdf((math.log(hi) - p["mu"]) / p["sigma"])
                z = stats.norm.ppf(c_lo + u * (c_hi - c_lo))
                return np.clip(np.exp(p["mu"] + p["sigma"] * z), lo, hi)
            return np.exp(p["mu"] + p["sigma"] * stats.norm.ppf(u))
        if k == "triangular":
            lo, hi = p["bounds"]
            c = (p["mode"] - lo) / (hi - lo)
            return stats.triang.ppf(u, c, loc=lo, scale=hi - lo)
        if k == "integer":
            lo, hi = int(p["bounds"][0]), int(p["bounds"][1])
            return np.minimum(lo + np.floor(u * (hi - lo + 1)), hi).astype(float)
        raise AssertionError(k)

    def describe(self) -> str:
        """Short text, e.g. ``truncnorm(mean=50, std=5, bounds=[35, 65])``."""
        inner = ", ".join(f"{k}={_fmt(v)}" for k, v in self.params.items())
        return f"{self.kind}({inner})"


def _fmt(v: Any) -> str:
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def make_distribution(kind: str, params: dict[str, Any]) -> Distribution:
    """A :class:`Distribution` from already validated parameters."""
    return Distribution(kind, dict(params))


# -- joint distributions of one group's inputs ---------------------------------------------------------------------
#
# A group's inputs may be dependent on each other, never on another group's: the Saltelli scheme swaps a group's
# unit-cube columns together, so a row's block of a group is always one draw of the group's joint distribution,
# and the grouped Sobol' indices keep their meaning (the groups are independent of each other). Each joint
# distribution maps the group's block of independent unit-cube columns to its inputs' values, row by row.

JOINTS = ("gaussian_copula", "table2")


def normal_from_rank_correlation(rank: NDArray[np.float64]) -> NDArray[np.float64]:
    """The correlation of the Gaussian copula whose Spearman rank correlation is ``rank``: 2 sin(pi r / 6).

    Pearson (1907); the rank correlation does not depend on the marginals, so it is what one measures on data.
    """
    out = 2.0 * np.sin(np.pi * np.asarray(rank, dtype=float) / 6.0)
    np.fill_diagonal(out, 1.0)
    return out


@dataclass(frozen=True)
class GaussianCopula:
    """A Gaussian copula over a group's inputs, each with its own marginal (as an independent input would have).

    u (the group's independent unit-cube columns) -> z = Phi^-1(u) -> z L^T (L: Cholesky factor of the normal
    correlation) -> Phi -> each marginal's inverse CDF. The declared correlation is Spearman's rank correlation;
    the normal correlation follows from it (:func:`normal_from_rank_correlation`).
    """

    group: str
    inputs: tuple[str, ...]  # the order of the matrix
    marginals: tuple[Distribution, ...]
    rank_correlation: tuple[tuple[float, ...], ...]
    description: str = ""
    kind: str = "gaussian_copula"

    @property
    def members(self) -> tuple[str, ...]:
        return self.inputs

    @property
    def latent(self) -> tuple[str, ...]:
        return ()

    @property
    def normal_correlation(self) -> NDArray[np.float64]:
        return normal_from_rank_correlation(np.array(self.rank_correlation, dtype=float))

    def values(self, unit: dict[str, NDArray[np.float64]]) -> dict[str, NDArray[np.float64]]:
        """Each member's values for its unit-cube column (every row one joint draw)."""
        from scipy import stats

        u = np.column_stack([np.clip(np.asarray(unit[n], dtype=float), _U_EPS, 1.0 - _U_EPS) for n in self.inputs])
        chol = np.linalg.cholesky(self.normal_correlation)
        correlated = stats.norm.cdf(stats.norm.ppf(u) @ chol.T)
        return {n: m.ppf(correlated[:, j]) for j, (n, m) in enumerate(zip(self.inputs, self.marginals, strict=True))}

    def dependence(self, name: str) -> str:
        """How input ``name`` depends on the others, in words (the archive's ``dependence`` attribute)."""
        j = self.inputs.index(name)
        others = ", ".join(f"{o} {self.rank_correlation[j][k]:+.3g}" for k, o in enumerate(self.inputs) if k != j)
        return f"Gaussian copula of group {self.group!r}: rank correlation with {others}"

    def describe(self) -> str:
        return (f"Gaussian copula over {', '.join(self.inputs)} (rank correlation "
                f"{_fmt([list(r) for r in self.rank_correlation])})")

    def provenance(self) -> dict[str, Any]:
        return {"joint": self.kind, "description": self.description, "inputs": list(self.inputs),
                "marginals": {n: m.describe() for n, m in zip(self.inputs, self.marginals, strict=True)},
                "rank_correlation": [list(r) for r in self.rank_correlation],
                "normal_correlation": self.normal_correlation.round(12).tolist()}


@dataclass(frozen=True)
class Table2Roughness:
    """Surface roughness as real grades are: Ra from its distribution, D and G from the Table 2 calibration of Ra
    with a relative scatter about it.

    u_Ra -> Ra = F_Ra^-1(u_Ra); (D_cal, G_cal) = fractal_parameters_from_ra(Ra) (D and log10 G piecewise linear in
    log10 Ra, exact at Table 2's rows); z_D, z_G standard normal truncated to [-truncate, truncate] from u_D, u_G;
    D = D_cal (1 + D_scatter z_D), G = G_cal exp(G_scatter z_G). Ra is recorded (the grade of the sample), D and
    G are what the model receives. With both scatters 0, D and G are the calibration's.
    """

    group: str
    ra: Distribution
    d_scatter: float
    g_scatter: float
    truncate: float
    extrapolate: bool = False
    description: str = ""
    kind: str = "table2"

    @property
    def members(self) -> tuple[str, ...]:
        return ("Ra", "D", "G")

    @property
    def latent(self) -> tuple[str, ...]:
        """Recorded in the archive, not passed to the model (which takes D and G)."""
        return ("Ra",)

    def _z(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        from scipy import stats

        a = float(stats.norm.cdf(-self.truncate))
        return np.asarray(stats.norm.ppf(a + np.clip(np.asarray(u, dtype=float), 0.0, 1.0) * (1.0 - 2.0 * a)))

    def calibration(self, ra: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        from ..physics.surface import fractal_parameters_from_ra

        return fractal_parameters_from_ra(ra, extrapolate=self.extrapolate)

    def values(self, unit: dict[str, NDArray[np.float64]]) -> dict[str, NDArray[np.float64]]:
        ra = self.ra.ppf(unit["Ra"])
        d_cal, g_cal = self.calibration(ra)
        return {"Ra": ra, "D": d_cal * (1.0 + self.d_scatter * self._z(unit["D"])),
                "G": g_cal * np.exp(self.g_scatter * self._z(unit["G"]))}

    def d_range(self) -> tuple[float, float]:
        """The smallest and largest D the distribution can draw."""
        lo, hi = self.ra.support()
        d_cal = self.calibration(np.array([lo, hi]))[0]
        return (float(d_cal.min()) * (1.0 - self.d_scatter * self.truncate),
                float(d_cal.max()) * (1.0 + self.d_scatter * self.truncate))

    def dependence(self, name: str) -> str:
        k = f"{self.truncate:g}"
        return {"Ra": f"roughness grade of group {self.group!r}: D and G follow it (Table 2 calibration)",
                "D": f"D = D_cal(Ra) (1 + {self.d_scatter:g} z), z ~ N(0, 1) truncated to +-{k} (Table 2 calibration, "
                     f"group {self.group!r})",
                "G": f"G = G_cal(Ra) exp({self.g_scatter:g} z), z ~ N(0, 1) truncated to +-{k} (log-normal scatter "
                     f"about the Table 2 calibration, group {self.group!r})"}[name]

    def describe(self) -> str:
        return (f"Table 2 roughness: Ra ~ {self.ra.describe()}, D = D_cal(Ra) (1 + {self.d_scatter:g} z_D), "
                f"G = G_cal(Ra) exp({self.g_scatter:g} z_G), z truncated to +-{self.truncate:g}")

    def provenance(self) -> dict[str, Any]:
        return {"joint": self.kind, "description": self.description, "inputs": list(self.members),
                "latent": list(self.latent),
                "Ra": self.ra.describe(), "D_scatter": self.d_scatter, "G_scatter": self.g_scatter,
                "truncate": self.truncate, "ra_extrapolation": self.extrapolate,
                "calibration": "gearuq.physics.surface.fractal_parameters_from_ra (Table 2)"}


JointDistribution = GaussianCopula | Table2Roughness
