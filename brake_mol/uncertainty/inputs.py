"""What may vary and how (issue 26): the input distributions of a propagation, checked once,
their sample points, and the outputs a point reports.

Inputs are ``{field: distribution}``: a frozen :mod:`scipy.stats` distribution of one real
scene field (``scipy.stats.norm(200, 10)``, ``uniform(0.3, 0.2)``, ``truncnorm(...)``), or, for
correlated normals, ``{("lambda1", "lambda3"): scipy.stats.multivariate_normal(mean, cov)}``.
A field that cannot vary (an integer, a choice, a law), a distribution without a finite
spread, or one with mass outside the field's valid range is refused in one line.

Outputs (:data:`OUTPUTS`): ``stop_time``; ``stick_phases`` (how many stick phases the exact
inclusion went through; NaN for a regularised run); ``max:SERIES`` (the largest value over the run,
e.g. ``max:tip_temperature``); ``end:SERIES`` (at the stop, or at t_end when the wheel did not
stop: ``end:wear``); ``SERIES@T`` (at time T, interpolated; NaN when the run ended before T,
e.g. ``omega@1.5``). SERIES is a column of the output schema
(:data:`brake_mol.solution.schema.SERIES`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from brake_mol.errors import SceneError

__all__ = ["Block", "check_inputs", "check_outputs", "sample_points", "SAMPLINGS", "OUTPUTS"]

#: How the points are drawn: scrambled Sobol (quasi-random; n a power of 2 is best), Latin
#: hypercube, or plain Monte Carlo (:mod:`scipy.stats.qmc`, numpy's generator); or no points:
#: "first-order", the outputs linearised at the inputs' means (:mod:`.first_order`).
SAMPLINGS = ("sobol", "lhs", "mc", "first-order")
#: The output forms (module docstring).
OUTPUTS = ("stop_time", "stick_phases", "max:SERIES", "end:SERIES", "SERIES@T")
#: Mass a distribution may put outside a field's valid range (rounding: a normal 20
#: standard deviations from a bound).
OUTSIDE_MASS = 1e-12


@dataclass(frozen=True)
class Block:
    """Independent draws of one field (``dist`` has ``ppf``), or a joint normal of several
    (``mean``, ``chol``: the Cholesky factor of the covariance)."""

    names: tuple[str, ...]
    dist: Any = None
    mean: np.ndarray | None = None
    chol: np.ndarray | None = None

    def from_uniform(self, u: np.ndarray) -> np.ndarray:
        """Points of this block from uniform ones in (0, 1), shape (n, len(names))."""
        if self.dist is not None:
            return np.asarray(self.dist.ppf(u[:, 0]), dtype=float)[:, None]
        from scipy.stats import norm

        z = norm.ppf(u)
        return self.mean[None, :] + z @ self.chol.T

    def describe(self) -> str:
        if self.dist is not None:
            return describe_distribution(self.dist)
        cov = self.chol @ self.chol.T
        return f"multivariate_normal(mean={self.mean.tolist()!r}, cov={cov.tolist()!r})"


def describe_distribution(dist: Any) -> str:
    """A frozen distribution as text that names it and its parameters (its fingerprint)."""
    name = getattr(getattr(dist, "dist", None), "name", type(dist).__name__)
    args = [repr(float(a)) for a in getattr(dist, "args", ())]
    kw = [f"{k}={float(v)!r}" for k, v in sorted(getattr(dist, "kwds", {}).items())]
    return f"{name}({', '.join(args + kw)})"


def _field(name: str):
    from brake_mol.scene.fields import FIELDS, unknown_field_message

    by_name = {f.name: f for f in FIELDS}
    if name not in by_name:
        raise SceneError("inputs: " + unknown_field_message(name, list(by_name)))
    f = by_name[name]
    if not (f.kind == "real" or name == "p_star"):
        raise SceneError(
            f"inputs: {name} cannot vary: it is a field of kind {f.kind!r}; only real-valued "
            "scene fields (and p_star as a number) take a distribution"
        )
    return f


def _bounds(f) -> tuple[float, float]:
    if f.name == "p_star":
        return 0.0, math.inf
    return float(f.lo), float(f.hi)


def _check_mass(name: str, f, cdf_lo: float, sf_hi: float, what: str) -> None:
    lo, hi = _bounds(f)
    outside = (cdf_lo if math.isfinite(lo) else 0.0) + (sf_hi if math.isfinite(hi) else 0.0)
    if not outside <= OUTSIDE_MASS:
        rng = f.range_text() if f.name != "p_star" else ">= 0"
        raise SceneError(
            f"inputs: {name} ~ {what} puts {outside:.3g} of its mass outside the field's valid "
            f"range ({rng}); truncate it (scipy.stats.truncnorm) or choose one inside"
        )


def is_joint(dist) -> bool:
    """Whether ``dist`` is a joint (multivariate) distribution such as
    ``scipy.stats.multivariate_normal(mean, cov)``: it has a covariance and no quantile
    function. Its covariance is ``cov`` (scipy >= 1.11) or ``cov_object.covariance``
    (scipy 1.10, the oldest this package supports)."""
    return (hasattr(dist, "cov") or hasattr(dist, "cov_object")) and not hasattr(dist, "ppf")


def check_inputs(scene, inputs: dict) -> list[Block]:
    """The input blocks of ``inputs`` (module docstring), or SceneError in one line."""
    from scipy import stats

    if not isinstance(inputs, dict) or not inputs:
        raise SceneError(
            "inputs must be a non-empty dict {field: scipy.stats distribution}, e.g. "
            "{'p_star': scipy.stats.norm(200, 10)}"
        )
    blocks, seen = [], set()
    for key, dist in inputs.items():
        names = tuple(key) if isinstance(key, tuple) else (key,)
        for n in names:
            if not isinstance(n, str):
                raise SceneError(f"inputs: {n!r} is not a scene field name")
            if n in seen:
                raise SceneError(f"inputs: {n} is given twice")
            seen.add(n)
        fields = [_field(n) for n in names]
        if len(names) > 1 or is_joint(dist):
            mean = np.atleast_1d(np.asarray(getattr(dist, "mean", None), dtype=float))
            cov = getattr(getattr(dist, "cov_object", None), "covariance", None)
            if cov is None:
                cov = getattr(dist, "cov", None)
            cov = np.atleast_2d(np.asarray(cov, dtype=float))
            if mean.shape != (len(names),) or cov.shape != (len(names), len(names)):
                raise SceneError(
                    f"inputs: {names}: a joint distribution must be "
                    f"scipy.stats.multivariate_normal of dimension {len(names)} (mean and cov "
                    "of that size)"
                )
            try:
                chol = np.linalg.cholesky(cov)
            except np.linalg.LinAlgError:
                raise SceneError(
                    f"inputs: {names}: the covariance is not positive definite"
                ) from None
            sd = np.sqrt(np.diag(cov))
            for n, f, m, s in zip(names, fields, mean, sd):
                _check_mass(
                    n, f, stats.norm.cdf(_bounds(f)[0], m, s), stats.norm.sf(_bounds(f)[1], m, s),
                    f"normal({m:g}, {s:g}) (its marginal)",
                )  # fmt: skip
            blocks.append(Block(names, mean=mean, chol=chol))
            continue
        if not (hasattr(dist, "ppf") and hasattr(dist, "cdf")):
            raise SceneError(
                f"inputs: {names[0]} ~ {dist!r}: not a frozen scipy.stats distribution "
                "(e.g. scipy.stats.norm(200, 10))"
            )
        what = describe_distribution(dist)
        with np.errstate(all="ignore"):
            spread = float(dist.std())
            mid = float(dist.ppf(0.5))
        if not (math.isfinite(spread) and spread > 0 and math.isfinite(mid)):
            raise SceneError(
                f"inputs: {names[0]} ~ {what}: not a distribution with a finite, positive "
                f"spread (std {spread:g}: a negative or zero scale?)"
            )
        lo, hi = _bounds(fields[0])
        _check_mass(
            names[0], fields[0],
            float(dist.cdf(lo)) if math.isfinite(lo) else 0.0,
            float(dist.sf(hi)) if math.isfinite(hi) else 0.0, what,
        )  # fmt: skip
        blocks.append(Block(names, dist=dist))
    return blocks


def check_outputs(outputs) -> tuple[str, ...]:
    """The outputs as a tuple of their names (module docstring), or SceneError."""
    from brake_mol.solution.schema import SERIES

    if isinstance(outputs, str):
        outputs = (outputs,)
    outputs = tuple(outputs)
    if not outputs:
        raise SceneError("outputs: at least one (e.g. 'stop_time')")
    series = set(SERIES) - {"t"}
    for o in outputs:
        if not isinstance(o, str):
            raise SceneError(f"outputs: {o!r} is not an output name")
        if o in ("stop_time", "stick_phases"):
            continue
        if o.startswith(("max:", "end:")):
            s = o[4:]
        elif "@" in o:
            s, _, t = o.partition("@")
            try:
                tt = float(t)
            except ValueError:
                tt = math.nan
            if not (math.isfinite(tt) and tt >= 0):
                raise SceneError(f"outputs: {o!r}: the time after @ must be a number >= 0")
        else:
            raise SceneError(
                f"outputs: {o!r}: must be one of {', '.join(OUTPUTS)} (SERIES: a column such "
                "as omega, tip_temperature, wear)"
            )
        if s not in series:
            from brake_mol.scene.checks import suggest

            raise SceneError(f"outputs: {o!r}: no series {s!r}{suggest(s, sorted(series))}")
    if len(set(outputs)) != len(outputs):
        raise SceneError("outputs: an output is named twice")
    return outputs


def sample_points(blocks: list[Block], n: int, sampling: str, seed: int) -> np.ndarray:
    """``n`` points, shape (n, k) in the order of the blocks' names."""
    from scipy.stats import qmc

    k = sum(len(b.names) for b in blocks)
    if sampling == "sobol":
        u = qmc.Sobol(k, scramble=True, seed=seed).random(n)
    elif sampling == "lhs":
        u = qmc.LatinHypercube(k, seed=seed).random(n)
    else:
        u = np.random.default_rng(seed).random((n, k))
    u = np.clip(u, 1e-15, 1 - 1e-15)  # a ppf is infinite at 0 and 1
    cols, j = [], 0
    for b in blocks:
        cols.append(b.from_uniform(u[:, j : j + len(b.names)]))
        j += len(b.names)
    return np.hstack(cols)
