"""A force schedule p*(t) to be designed (issue 27): :class:`Schedule`.

K knots over a horizon, linear in between and held after the horizon; each knot's force inside
``bounds``; optionally a rate limit ``|dp*/dt| <= rate_limit`` and a final hold (the last
knot pinned at a given force). A Schedule *is* a table of points
(:class:`~brake_mol.scene.piecewise.PiecewiseLinear`), so ``Scene(p_star=schedule)`` runs it
and the scene's TOML writes it as its ``[p_star]`` table; :meth:`Schedule.with_values` gives
the schedule of other knot values, repaired into the bounds and the rate limit
(:meth:`Schedule.repair`): every schedule a design evaluates meets them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from brake_mol.errors import SceneError
from brake_mol.scene.piecewise import PiecewiseLinear

__all__ = ["Schedule"]


def _real(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise SceneError(f"Schedule: {name} = {value!r}: must be a number")
    v = float(value)
    if not math.isfinite(v):
        raise SceneError(f"Schedule: {name} = {v!r}: must be finite")
    return v


class Schedule(PiecewiseLinear):
    """The applied force p*(t) as K knots over a horizon, to be designed.

    Parameters
    ----------
    knots : int
        K >= 2 knots, at ``times`` (default: evenly spaced from 0 to ``horizon``).
    bounds : (float, float)
        The force range of every knot, ``0 <= lo < hi``.
    horizon : float
        The time of the last knot; p* holds its value after it.
    values : sequence of float, optional
        The knots' forces (the design's start); default the middle of ``bounds``.
        Repaired into the bounds and the rate limit.
    rate_limit : float, optional
        The largest ``|dp*/dt|`` (> 0) between knots.
    hold : float, optional
        A final hold: the last knot pinned at this force (inside ``bounds``), not designed.
    times : sequence of float, optional
        The knot times: strictly increasing, from 0 to ``horizon``.

    Examples
    --------
    >>> s = bm.Schedule(knots=6, bounds=(0.0, 300.0), horizon=4.0, rate_limit=500.0)
    >>> scene = bm.Scene.paper_example(3).replace(p_star=s.with_values([300] * 6))
    """

    def __init__(
        self,
        knots: int = 6,
        bounds: tuple[float, float] = (0.0, 100.0),
        horizon: float = 1.0,
        values: Any = None,
        rate_limit: float | None = None,
        hold: float | None = None,
        times: Any = None,
    ) -> None:
        if isinstance(knots, bool) or not isinstance(knots, (int, np.integer)) or knots < 2:
            raise SceneError(f"Schedule: knots = {knots!r}: must be an integer K >= 2")
        k = int(knots)
        if not (isinstance(bounds, (tuple, list, np.ndarray)) and len(bounds) == 2):
            raise SceneError(f"Schedule: bounds = {bounds!r}: must be (lo, hi)")
        lo, hi = _real("bounds[0]", bounds[0]), _real("bounds[1]", bounds[1])
        if not 0.0 <= lo < hi:
            raise SceneError(
                f"Schedule: bounds = ({lo:g}, {hi:g}): must be 0 <= lo < hi (p* is a force >= 0)"
            )
        horizon = _real("horizon", horizon)
        if horizon <= 0:
            raise SceneError(f"Schedule: horizon = {horizon:g}: must be > 0")
        if times is None:
            t = np.linspace(0.0, horizon, k)
        else:
            t = np.array([_real(f"times[{i}]", v) for i, v in enumerate(times)], dtype=float)
            if t.shape != (k,) or t[0] != 0.0 or not math.isclose(t[-1], horizon):
                raise SceneError(
                    f"Schedule: times = {t.tolist()}: must be {k} times from 0 to the horizon "
                    f"{horizon:g}"
                )
            if np.any(np.diff(t) <= 0):
                raise SceneError(f"Schedule: times = {t.tolist()}: must be strictly increasing")
        if rate_limit is not None:
            rate_limit = _real("rate_limit", rate_limit)
            if rate_limit <= 0:
                raise SceneError(f"Schedule: rate_limit = {rate_limit:g}: must be > 0")
        if hold is not None:
            hold = _real("hold", hold)
            if not lo <= hold <= hi:
                raise SceneError(
                    f"Schedule: hold = {hold:g}: must lie inside bounds ({lo:g}, {hi:g})"
                )
        self.knots, self.bounds, self.horizon = k, (lo, hi), horizon
        self.rate_limit, self.hold = rate_limit, hold
        if values is None:
            v = np.full(k, 0.5 * (lo + hi))
        else:
            v = np.array([_real(f"values[{i}]", x) for i, x in enumerate(values)], dtype=float)
            if v.shape != (k,):
                raise SceneError(f"Schedule: values has {v.size} entries; knots = {k}")
        super().__init__(t, self._repaired(t, v))

    # -- the design's view: the free knots ---------------------------------------------
    @property
    def free(self) -> int:
        """How many knot values are designed (K, or K − 1 with a final hold)."""
        return self.knots - (self.hold is not None)

    def _repaired(self, t: np.ndarray, v: np.ndarray) -> np.ndarray:
        lo, hi = self.bounds
        v = np.clip(np.asarray(v, dtype=float), lo, hi)
        if self.hold is not None:
            v[-1] = self.hold
        r = self.rate_limit
        if r is not None:
            dt = np.diff(t)
            if self.hold is not None:  # from the pinned end back: every step within r dt
                for i in range(len(v) - 2, -1, -1):
                    v[i] = np.clip(v[i], v[i + 1] - r * dt[i], v[i + 1] + r * dt[i])
            else:  # forward from the first knot
                for i in range(1, len(v)):
                    v[i] = np.clip(v[i], v[i - 1] - r * dt[i - 1], v[i - 1] + r * dt[i - 1])
            v = np.clip(v, lo, hi)
        return v

    def repair(self, free_values: Any) -> np.ndarray:
        """All K knot values from the free ones: clipped to the bounds, the hold set, and
        the rate limit enforced (a step too steep shortened)."""
        x = np.asarray(free_values, dtype=float).ravel()
        if x.size != self.free:
            raise SceneError(f"Schedule: {x.size} free values given; the schedule has {self.free}")
        v = np.append(x, self.hold) if self.hold is not None else x
        return self._repaired(self.t, v)

    def with_values(self, free_values: Any) -> Schedule:
        """The same schedule with other (free) knot values, repaired (:meth:`repair`)."""
        return Schedule(
            self.knots, self.bounds, self.horizon, self.repair(free_values),
            self.rate_limit, self.hold, self.t,
        )  # fmt: skip

    @property
    def free_values(self) -> np.ndarray:
        """The designed knot values (the last one left out under a final hold)."""
        return np.array(self.values[: self.free])

    def describe(self) -> dict:
        """What sets the schedule (for a design's fingerprint and its TOML)."""
        return {
            "knots": self.knots,
            "bounds": list(self.bounds),
            "horizon": self.horizon,
            "rate_limit": self.rate_limit,
            "hold": self.hold,
            "times": self.t.tolist(),
        }

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, Schedule)
            and self.describe() == other.describe()
            and np.array_equal(self.values, other.values)
        )

    def __hash__(self) -> int:
        return hash(("Schedule", self.t.tobytes(), self.values.tobytes()))

    def __repr__(self) -> str:
        extra = "".join(
            f", {k}={getattr(self, k)!r}" for k in ("rate_limit", "hold") if getattr(self, k)
        )
        return (
            f"Schedule(knots={self.knots}, bounds={self.bounds}, horizon={self.horizon:g}, "
            f"values={[round(float(v), 6) for v in self.values]}{extra})"
        )

    @classmethod
    def from_dict(cls, d: dict, where: str = "Schedule") -> Schedule:
        """A Schedule from a TOML table (``knots``, ``bounds``, ``horizon``, and optionally
        ``values``, ``rate_limit``, ``hold``, ``times``); an unknown key is refused."""
        known = {"knots", "bounds", "horizon", "values", "rate_limit", "hold", "times"}
        extra = set(d) - known
        if extra:
            raise SceneError(
                f"{where}: unknown key(s) {sorted(extra)}; a schedule has {sorted(known)}"
            )
        missing = {"knots", "bounds", "horizon"} - set(d)
        if missing:
            raise SceneError(f"{where}: missing {sorted(missing)} (knots, bounds and horizon)")
        return cls(**d)
