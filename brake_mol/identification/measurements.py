"""Measured time series of a brake test, for parameter identification (:func:`brake_mol.identification.fit`).

>>> data = bm.Measurements(t, omega=w, wheel_contact_temperature=T, sigma={"omega": 0.01})
>>> data = bm.Measurements.from_csv("run42.csv")   # t, omega, sigma_omega, ...
>>> data.to_csv("copy.csv")

Each series is named after the :class:`~brake_mol.Solution` series it measures
(:data:`SERIES`). Every input is checked when the object is made and a bad one is refused in
one line (:class:`~brake_mol.SceneError`) naming the file or series, the value and what is
valid: strictly increasing finite times ≥ 0, known series names (with the close match),
equal lengths, finite values, σ > 0. Whether the times lie inside a scene's [0, t_end] and
whether the scene computes a series (the wheel temperature needs ``wheel_model``) is checked
by :meth:`Measurements.check_scene`, which :func:`~brake_mol.identification.fit` calls before any run.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from brake_mol.errors import SceneError
from brake_mol.identification import measurement_units as mu
from brake_mol.identification.measurement_checks import (
    EXAMPLES,
    _array,
    _first_bad,
    _is_float,
    _unknown,
    check_file_format,
    csv_text,
)
from brake_mol.scene.fields import show, suggest
from brake_mol.solution.schema import MEASURABLE
from brake_mol.solution.schema import SERIES as SCHEMA_SERIES

__all__ = ["Measurements", "SERIES"]

#: The Solution series a measurement can hold, and their meanings (scaled units): the
#: measurable columns of the output schema (:data:`brake_mol.solution.schema.MEASURABLE`).
SERIES: dict[str, str] = dict(MEASURABLE)


#: Columns of a Solution CSV that are not measured series (read with ``series=``).
_RUN_ONLY = tuple(n for n in SCHEMA_SERIES if n != "t" and n not in MEASURABLE)

#: The layout of :meth:`Measurements.to_csv` files (their ``# format:`` line).
MEASUREMENTS_FORMAT = 1


class Measurements:
    """Measured series on common times, with their standard deviations.

    Parameters
    ----------
    t : array_like
        Measurement times: finite, ≥ 0, strictly increasing (at least two).
    sigma : float or dict, optional
        Standard deviation of the noise: one number for every series, or
        ``{series: number or array on t}``. A series without a σ (or ``sigma=None``, the
        default) has its σ estimated from the residuals at the optimum by
        :func:`~brake_mol.identification.fit`.
    **series : array_like
        The measured series, named after the Solution's (:data:`SERIES`), each of t's length.
    source : str, optional
        What to call these data in messages (default ``"Measurements"``; the file name for
        :meth:`from_csv`).

    Attributes
    ----------
    t : ndarray
    series : dict of ndarray
        The measured values per series, in the order given.
    sigma : dict of ndarray
        σ per point of each series that has one given (the others are absent).
    """

    def __init__(
        self,
        t: Any,
        sigma: Any = None,
        *,
        source: str | None = None,
        units: str = "scaled",
        **series: Any,
    ) -> None:
        where = source or "Measurements"
        self.source = where
        if units not in ("scaled", "SI"):
            raise SceneError(f"{where}: units = {units!r}: must be 'scaled' or 'SI'")
        self.units = units  # "scaled", or "SI": a physical scene's fit converts by its scales
        t = _array(t, f"{where}: t")
        if t.size < 2:
            raise SceneError(f"{where}: t needs at least two times, got {t.size}")
        if not np.all(np.isfinite(t)):
            raise SceneError(f"{where}: t must be finite, got {_first_bad(t)}")
        if t[0] < 0:
            raise SceneError(f"{where}: t must be >= 0, got {t[0]!r} at row 1")
        d = np.diff(t)
        if np.any(d <= 0):
            k = int(np.flatnonzero(d <= 0)[0])
            raise SceneError(
                f"{where}: t must be strictly increasing, got {t[k]!r} at row "
                f"{k + 1} then {t[k + 1]!r} at row {k + 2}"
            )
        if not series:
            raise SceneError(
                f"{where}: no measured series; give at least one of {', '.join(SERIES)}"
            )
        values: dict[str, np.ndarray] = {}
        for name, v in series.items():
            if name not in SERIES:
                raise _unknown(name, where)
            a = _array(v, f"{where}: {name}")
            if a.size != t.size:
                raise SceneError(
                    f"{where}: {name} has {a.size} values and t has {t.size}; "
                    "every series needs one value per time"
                )
            if not np.all(np.isfinite(a)):
                raise SceneError(f"{where}: {name} must be finite, got {_first_bad(a)}")
            values[name] = a
        self.t = t
        self.series = values
        self.sigma = self._sigma(sigma, where)

    def _sigma(self, sigma: Any, where: str) -> dict[str, np.ndarray]:
        if sigma is None:
            return {}
        if isinstance(sigma, Mapping):
            given = dict(sigma)
        elif isinstance(sigma, (int, float, np.integer, np.floating)) and not isinstance(
            sigma, bool
        ):
            given = {name: sigma for name in self.series}
        else:
            raise SceneError(
                f"{where}: sigma = {show(sigma)}: must be a number > 0, a dict "
                "{series: number or array} or None (estimated from the residuals)"
            )
        out: dict[str, np.ndarray] = {}
        for name, s in given.items():
            if name not in self.series:
                if name in SERIES:
                    raise SceneError(
                        f"{where}: sigma for {name}, but {name} is not measured; "
                        f"measured: {', '.join(self.series)}"
                    )
                raise _unknown(name, f"{where}: sigma")
            if s is None:
                continue
            if isinstance(s, bool):
                raise SceneError(f"{where}: sigma of {name} = {show(s)}: must be a number > 0")
            a = (
                _array(s, f"{where}: sigma of {name}")
                if np.ndim(s)
                else np.full(self.t.size, float(s))
            )
            if a.size != self.t.size:
                raise SceneError(
                    f"{where}: sigma of {name} has {a.size} values and t has "
                    f"{self.t.size}; give one number or one per time"
                )
            bad = ~(np.isfinite(a) & (a > 0))
            if np.any(bad):
                k = int(np.flatnonzero(bad)[0])
                raise SceneError(
                    f"{where}: sigma of {name} must be finite and > 0, got "
                    f"{a[k]!r}" + (f" at row {k + 1}" if np.ndim(s) else "")
                )
            out[name] = a
        return out

    # ------------------------------------------------------------------ access
    @property
    def names(self) -> list[str]:
        """The measured series, in the order given."""
        return list(self.series)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.series[name]

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def n_values(self) -> int:
        """Number of measured values (points × series)."""
        return len(self) * len(self.series)

    def __repr__(self) -> str:
        sig = ", ".join(
            f"{n}: σ {'given' if n in self.sigma else 'estimated'}" for n in self.series
        )
        return (
            f"Measurements({len(self)} times in [{self.t[0]:g}, {self.t[-1]:g}]; {sig}; "
            f"from {self.source})"
        )

    def check_scene(self, scene: Any, where: str | None = None) -> None:
        """Refuse data a run of ``scene`` cannot be compared with, in one line: times beyond
        ``[0, scene.t_end]``, a wheel temperature when the scene computes none."""
        where = where or self.source
        if self.t[-1] > scene.t_end * (1 + 1e-12):
            raise SceneError(
                f"{where}: the last time t = {self.t[-1]:g} is beyond the scene's "
                f"t_end = {scene.t_end:g}; set t_end >= {self.t[-1]:g} or drop "
                "the later rows"
            )
        if "wheel_contact_temperature" in self.series and scene.wheel_model == "none":
            raise SceneError(
                f"{where}: wheel_contact_temperature is measured but the scene "
                "computes no wheel temperature (wheel_model = 'none'); set "
                "wheel_model = 'lumped' or 'field'"
            )

    # ------------------------------------------------------------------ files
    @classmethod
    def from_csv(cls, path: str | Path, series: Sequence[str] | str | None = None) -> Measurements:
        """Read a CSV file: a header line naming the columns (``t``, the series of
        :data:`SERIES`, optional ``sigma_<series>``), then one row per time; lines that
        start with ``#`` are comments. Refused in one line naming the file, the column or
        the row.

        Parameters
        ----------
        path : path
        series : list of str or str, optional
            The series to read (with their ``sigma_`` columns); the file's other columns are
            left out, so a :meth:`Solution.to_csv <brake_mol.Solution.to_csv>` file (which
            also holds ``pressure``, ``slip`` and ``energy_*``) can be read:
            ``from_csv("run.csv", series="omega")``. Default: every column, each of which
            must then be ``t``, a series or a ``sigma_`` column.
        """
        p = Path(path)
        where = str(path)
        if isinstance(series, str):
            series = [x.strip() for x in series.split(",") if x.strip()]
        if series is not None:
            series = list(series)
            if not series:
                raise SceneError(f"{where}: series = []: name at least one series to read")
            for name in series:
                if name not in SERIES:
                    raise _unknown(name, f"{where}: series")
        if p.is_dir():
            raise SceneError(f"{where}: is a directory, not a measurement file")
        try:
            text = p.read_text()
        except FileNotFoundError:
            raise SceneError(f"{where}: no such measurement file") from None
        except UnicodeDecodeError:
            raise SceneError(f"{where}: not a text (UTF-8) file") from None
        except OSError as exc:
            raise SceneError(f"{where}: cannot read ({exc.strerror or exc})") from None
        lines = [(i + 1, line.strip()) for i, line in enumerate(text.splitlines())]
        si_file = any(line == "# units_system: SI" for _, line in lines)  # a physical run's CSV
        check_file_format(lines, where, MEASUREMENTS_FORMAT)
        lines = [(i, line) for i, line in lines if line and not line.startswith("#")]
        if not lines:
            raise SceneError(f"{where}: empty; expected a header line (t,omega,...) and rows")
        head_no, head = lines[0]
        # "omega [rpm]", "tip_temperature [degC]": the values are converted to SI (pint)
        cols, units_of_col = mu.split_units([c.strip() for c in head.split(",")])
        if "t" not in cols:
            try:
                float(cols[0])
                raise SceneError(
                    f"{where}: no header line; the first line must name the "
                    "columns, e.g. t,omega,sigma_omega"
                )
            except ValueError:
                pass
            raise SceneError(
                f"{where}: no 't' column; columns are {', '.join(cols)}{suggest('t', cols)}"
            )
        seen: set[str] = set()
        for c in cols:
            if c in seen:
                raise SceneError(f"{where}: column {c!r} appears twice")
            seen.add(c)
        if series is not None:
            missing = [n for n in series if n not in cols]
            if missing:
                raise SceneError(
                    f"{where}: no column {', '.join(missing)} (series asked "
                    f"for); columns are {', '.join(cols)}"
                )
        for c in cols:
            if c == "t":
                continue
            base = c[6:] if c.startswith("sigma_") else c
            if series is not None and base not in series:
                continue  # a column not asked for: not read
            if base not in SERIES:
                if base in _RUN_ONLY or base.startswith("energy_"):
                    raise SceneError(
                        f"{where}: column {c!r} is a run's output that is not a measured "
                        f"series (a Solution CSV?); read the measured ones with series=, e.g. "
                        f"from_csv(path, series='omega') (brake-mol identify --series omega)"
                    )
                raise _unknown(c, f"{where}: column")
            if c.startswith("sigma_") and base not in cols:
                raise SceneError(f"{where}: column {c} but no {base} column")
        keep = [
            j
            for j, c in enumerate(cols)
            if series is None or c == "t" or (c[6:] if c.startswith("sigma_") else c) in series
        ]
        rows = []
        for no, line in lines[1:]:
            cells = [x.strip() for x in line.split(",")]
            if len(cells) != len(cols):
                raise SceneError(
                    f"{where}: line {no} has {len(cells)} values, the header {len(cols)}"
                )
            cells = [cells[j] for j in keep]
            try:
                rows.append([float(x) for x in cells])
            except ValueError:
                bad = next(x for x in cells if not _is_float(x))
                col = cols[keep[cells.index(bad)]]
                raise SceneError(
                    f"{where}: line {no}, column {col}: {bad!r} is not a number"
                ) from None
        if not rows:
            raise SceneError(f"{where}: a header and no rows")
        A = np.array(rows)
        byname = {cols[j]: A[:, i] for i, j in enumerate(keep)}
        for c, v in byname.items():
            if not np.all(np.isfinite(v)):
                k = int(np.flatnonzero(~np.isfinite(v))[0])
                raise SceneError(
                    f"{where}: line {lines[1 + k][0]}, column {c}: {v[k]!r} is not a finite number"
                )
        byname = mu.columns_to_si(byname, units_of_col, where)
        series = {c: v for c, v in byname.items() if c != "t" and not c.startswith("sigma_")}
        sigma = {c[6:]: v for c, v in byname.items() if c.startswith("sigma_")}
        units = "SI" if units_of_col or si_file else "scaled"
        return cls(byname["t"], sigma=sigma or None, source=where, units=units, **series)

    def to_scaled(self, scene: Any) -> Measurements:
        """SI measurements in the physical ``scene``'s scaled variables (scaled ones as they are)."""
        if self.units == "scaled":
            return self
        t, sigma, series = mu.measurements_to_scaled(self, scene)
        return Measurements(t, sigma=sigma, source=self.source, **series)

    def to_csv(self, path: str | Path | None = None) -> str:
        """The data as CSV (``t``, each series and its ``sigma_<series>`` when given), written
        to ``path`` when given; :meth:`from_csv` reads it back exactly."""
        text = csv_text(self, MEASUREMENTS_FORMAT)
        if path is not None:
            from brake_mol.paths import check_writable, write_text_atomic

            check_writable("to_csv", path)
            write_text_atomic(path, text)  # a kill or a full disk leaves the old file
        return text

    def select(self, series: Sequence[str] | str) -> Measurements:
        """These measurements with only ``series`` (names, or one comma list) and their σ."""
        names = (
            [x.strip() for x in series.split(",") if x.strip()]
            if isinstance(series, str)
            else list(series)
        )
        for name in names:
            if name not in self.series:
                raise SceneError(
                    f"{self.source}: no series {show(name)} (it holds {', '.join(self.series)})"
                )
        if not names:
            raise SceneError(f"{self.source}: select: name at least one series")
        return Measurements(
            self.t,
            sigma={n: self.sigma[n] for n in names if n in self.sigma} or None,
            source=self.source,
            **{n: self.series[n] for n in names},
        )

    # ------------------------------------------------------------------ synthetic data
    @classmethod
    def example(cls, name: str) -> Measurements:
        """Built-in synthetic measurements to try :func:`~brake_mol.identification.fit` on
        (:data:`EXAMPLES`; the same numbers on every call): ``"example1-omega"`` (fit with
        ``Scene.paper_example(1).replace(t_end=2)``) or ``"example1-pin"`` (with
        ``.replace(t_end=1, omega_prescribed=5)``). The data come from a finer mesh and a
        tighter tolerance than a fit would use."""
        if name not in EXAMPLES:
            raise SceneError(
                f"measurements {show(name)}: no such example; examples are "
                f"{', '.join(EXAMPLES)}{suggest(name, list(EXAMPLES))}"
            )
        from brake_mol.scene.scene import Scene
        from brake_mol.solvers import simulate

        ex = EXAMPLES[name]
        scene = Scene.paper_example(1).replace(n_elements=40, friction="switching", **ex["changes"])
        t = np.linspace(*ex["times"])
        sol = simulate(scene, "ida", rtol=1e-10, t_eval=t, fields=False, energy=False)
        out = cls.from_solution(sol, list(ex["series"]), t=t, noise=ex["series"], seed=0)
        return cls(out.t, sigma=out.sigma, source=f"example {name}", **out.series)

    @classmethod
    def from_solution(
        cls,
        sol: Any,
        series: Any,
        t: Any = None,
        noise: Any = None,
        seed: Any = None,
        sigma: Any = "noise",
    ) -> Measurements:
        """Synthetic measurements: ``series`` (names) of the Solution ``sol`` on the times
        ``t`` (default: the solution's own times; interpolated linearly), with Gaussian noise
        of standard deviation ``noise`` (a number or a dict per series; None: no noise) from
        ``numpy.random.default_rng(seed)``. ``sigma="noise"`` (default) records the noise
        level as σ; None leaves σ to be estimated."""
        names = [series] if isinstance(series, str) else list(series)
        t = np.asarray(sol.t if t is None else t, dtype=float)
        rng = np.random.default_rng(seed)
        out = {}
        levels = noise if isinstance(noise, Mapping) else {n: noise for n in names}
        for name in names:
            if name not in SERIES:
                raise _unknown(name, "from_solution")
            v = np.interp(t, sol.t, np.asarray(getattr(sol, name), dtype=float))
            lev = levels.get(name)
            if lev:
                v = v + rng.normal(0.0, lev, size=t.size)
            out[name] = v
        if sigma == "noise":
            sigma = {n: levels[n] for n in names if levels.get(n)} or None
        return cls(t, sigma=sigma, source="synthetic data", **out)
