"""The result of a simulation: time series at the saved times, beam fields, energy terms.

Data flows one way: a solver records its observations in the columns of
:data:`OBSERVATIONS` and builds its :class:`Solution` with :meth:`Solution.from_observations`;
plotting, CSV export and the checks read it. Every method reports the same statistics keys
(:data:`STATS_KEYS`) and a ``status`` saying why the run ended.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from brake_mol.scene.scene import Scene
from brake_mol.solution.schema import COLUMNS, N_COLUMNS, SERIES

__all__ = ["Solution", "OBSERVATIONS", "STATS_KEYS", "STATUSES", "CODES"]

#: The observation columns every solver records, in this order (one row per saved time):
#: the names of :data:`brake_mol.solution.schema.COLUMNS`, their one owner.
OBSERVATIONS = tuple(c.name for c in COLUMNS)
N_OBSERVATIONS = N_COLUMNS
#: Statistics every method reports (more may follow, method by method).
STATS_KEYS = (
    "steps",
    "rejected_steps",
    "function_evals",
    "jacobian_evals",
    "linear_solves",
    "setup_time",
    "solver_time",
    "wall_time",
)
#: Why a run ended.
STATUSES = ("stopped", "t_end", "interrupted", "failed")
#: ``sol.code`` by status; a failed run's code is negative: the SUNDIALS flag where SUNDIALS
#: failed (−1 too many steps, −2 too much accuracy asked, −3 repeated error-test failures,
#: −4 repeated convergence failures, …; scikit-sundae's ``status``), or one of
#: :data:`brake_mol.errors.FAILURE_CODES` (the paper scheme unstable, a Zeno burst of the
#: exact inclusion, too many switches).
CODES = {"t_end": 0, "stopped": 1, "interrupted": 2}
#: Every run with the energy rows judges its balance (SPEC §8): a relative mismatch above this
#: adds a warning to the Solution (``warnings``, ``message``) and an
#: :class:`~brake_mol.errors.EnergyBalanceWarning`. The adaptive methods hold it to ~rtol
#: (measured 1e-6 at rtol 1e-6); the paper's scheme is off by ~0.25 at dt = 1e-3 (its
#: explicit friction chatters in stick phases: validation/fig03_08_examples.md).
ENERGY_TOLERANCE = 1e-2


@dataclass
class Solution:
    """Time series of one run (SPEC §7).

    Attributes
    ----------
    scene : Scene
        The problem that was solved.
    method : str
        ``"paper"``, ``"ida"`` or ``"cvode"``.
    t, omega, tip_displacement, tip_temperature, wear, pressure, frictional_power, slip, \
friction_force, beam_heat_flux : ndarray
        The series of :data:`brake_mol.solution.schema.COLUMNS` on ``t`` (read-only
        properties of ``series``): ω(t), u(0,t), θ(0,t), ξ(t), p(t) (2.6),
        P_f(t) = μ H(p) ``|s|``, s = hω − u_t(0), the friction force on the beam F = μ H(p) sgn s
        (2.21) in slip and the stick force σ in stick phases, and the heat flux into the beam
        at the tip γ P_f (2.19). With a prescribed speed (``scene.omega_prescribed``) ω is
        ω_p(t). The wheel feels the torque h F (:attr:`drive_torque`).
    series : dict of ndarray
        Those series by name (a file of an older format may lack the newer ones: None).
    x : ndarray
        Beam node coordinates, tip (x = 0) to clamp (x = 1).
    displacement, temperature : ndarray or None
        Beam fields u(x_j, t_i) and θ(x_j, t_i) at the times ``field_t``, shape
        (len(field_t), len(x)); None when not saved.
    field_t : ndarray or None
        Times of the field snapshots (``t`` itself unless the solver thinned them).
    energy : dict of ndarray
        ``kinetic`` ½vᵀM_b v, ``strain`` ½c²uᵀK_b u, ``viscous_work`` ∫ d c² vᵀK_b v dt and
        ``friction_work`` ∫ P_f dt, on ``t`` (SPEC §8); with a prescribed speed also
        ``drive_work`` ∫ h F ω dt, the work the drive puts in.
    stop_time : float or None
        First time ω reaches ``scene.stop_omega``; None if the wheel had not stopped by t_end.
    stats : dict
        Solver statistics, the keys of :data:`STATS_KEYS` for every method (steps, rejected
        steps, function and Jacobian evaluations, linear solves, times) and more per method.
    options : dict
        The run's options in full, as checked (``bm.simulate(sol.scene, sol.method,
        **sol.options)`` repeats the run).
    status : str
        Why the run ended: ``"stopped"`` (ω reached stop_omega), ``"t_end"``,
        ``"interrupted"`` (Ctrl-C: the series end where the run was cut) or ``"failed"``
        (``simulate(..., throw=False)``: the series end where the solver gave up; ``message``
        says where and why).
    code : int
        The status as a number (:data:`CODES`); negative for a failure.
    message : str
        A sentence on how it ended.
    wheel : WheelResult or None
        Wheel temperatures (``scene.wheel_model`` "lumped" or "field").
    friction_modes : list of (start, end, mode) or None
        The phases of the exact inclusion (``"slip+"``, ``"slip-"``, ``"stick"``); None for
        the regularised sign and the paper's scheme.
    model, model_reason : str
        The beam model the run solved (``"full"``, ``"quasi-static"``: ``scene.beam_model``
        resolved, :func:`brake_mol.analysis.model_choice.choose`) and why.
    """

    scene: Scene
    method: str
    series: dict[str, np.ndarray]
    x: np.ndarray
    displacement: np.ndarray | None = None
    temperature: np.ndarray | None = None
    field_t: np.ndarray | None = None
    energy: dict[str, np.ndarray] = field(default_factory=dict)
    stop_time: float | None = None
    stats: dict[str, Any] = field(default_factory=dict)
    options: dict[str, Any] = field(default_factory=dict)
    status: str = ""
    message: str = ""
    wheel: Any = None
    friction_modes: list | None = None
    warnings: list = field(default_factory=list)
    code: int | None = None
    model: str = "full"
    model_reason: str = ""

    @classmethod
    def from_observations(
        cls,
        scene: Scene,
        method: str,
        O: np.ndarray,
        *,
        energy: bool,
        fields: tuple | None = None,
        stop_time: float | None = None,
        stats: dict | None = None,
        options: dict | None = None,
        interrupted: bool = False,
        failure: Any = None,
        **extra: Any,
    ) -> Solution:
        """The one constructor solvers use: a Solution from observation rows ``O`` (columns
        :data:`OBSERVATIONS`).

        Parameters
        ----------
        fields : (field_t, displacement, temperature) or None
        stats : dict
            Must hold the keys of :data:`STATS_KEYS`.
        interrupted : bool
            The run was cut by Ctrl-C: status "interrupted".
        failure : (code, message), optional
            The run failed where ``O`` ends: status "failed" with this code and message.
        **extra
            Further declared fields (``wheel``, ``friction_modes``, …).
        """
        O = np.asarray(O, dtype=float)
        if O.ndim != 2 or O.shape[1] != N_COLUMNS:
            raise ValueError(f"observations need {N_COLUMNS} columns, got {O.shape}")
        stats = dict(stats or {})
        missing = [k for k in STATS_KEYS if k not in stats]
        if missing:
            raise ValueError(f"{method}: stats lack {missing}")
        col = {c.name: np.ascontiguousarray(O[:, i]) for i, c in enumerate(COLUMNS)}
        col["wear"] = np.maximum(col["wear"], 0.0)  # ξ' ≥ 0, ξ0 ≥ 0: below 0 is rounding only
        en = {}
        if energy:
            en = {
                c.name: col[c.name]
                for c in COLUMNS
                if c.energy and (not c.driven_only or scene.omega_prescribed is not None)
            }
        field_t, U, T = fields if fields is not None else (None, None, None)
        status, message, code = "", "", None
        if failure is not None:
            status, (code, message) = "failed", failure
        elif interrupted:
            status = "interrupted"
            message = (
                f"interrupted (KeyboardInterrupt) at t = {O[-1, 0]:.6g}, omega = {O[-1, 1]:.6g}"
            )
        return cls(
            scene=scene,
            method=method,
            series={n: col[n] for n in SERIES},
            x=np.arange(scene.n_elements + 1) / scene.n_elements,
            displacement=U,
            temperature=T,
            field_t=field_t,
            energy=en,
            stop_time=stop_time,
            stats=stats,
            options=dict(options or {}),
            status=status,
            message=message,
            code=code,
            **extra,
        )

    def settings(self) -> str:
        """The options that set the accuracy, in a few words (``rtol=1e-06``, ``dt=0.001,
        slip_sign=kept``) and the friction treatment: for summaries and plot legends."""
        keys = ("rtol", "atol", "dt", "slip_sign")
        parts = [
            f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
            for k, v in self.options.items()
            if k in keys and v is not None
        ]
        if self.friction_modes is not None:
            parts.append("friction=switching")
        return ", ".join(parts)

    @property
    def success(self) -> bool:
        """True when the run reached its end: the stop or t_end (not interrupted, not
        failed)."""
        return self.status in ("stopped", "t_end")

    def with_wheel(self, wheel: Any) -> Solution:
        """This solution with the wheel temperatures ``wheel`` (a new object)."""
        import dataclasses

        return dataclasses.replace(self, wheel=wheel)

    def __post_init__(self) -> None:
        if not self.status:
            self.status = "t_end" if self.stop_time is None else "stopped"
        if self.status not in STATUSES:
            raise ValueError(f"status = {self.status!r}: must be one of {STATUSES}")
        if self.code is None:
            self.code = CODES.get(self.status, -1)
        if not self.message:
            from brake_mol.solution.units import value_text as vt

            sc = self.scene
            self.message = (
                f"the wheel stopped (omega = {vt(sc, 'angular_speed', sc.stop_omega, 'g')}) at "
                f"t = {vt(sc, 'time', self.stop_time)}"
                if self.stop_time is not None
                else f"reached t_end = {vt(sc, 'time', sc.t_end, 'g')}"
                + (
                    " (the wheel is driven at a prescribed speed)"
                    if sc.omega_prescribed is not None
                    else " without stopping"
                )
            )
        if self.field_t is None and self.displacement is not None:
            self.field_t = self.t
        self._judge_energy()

    def _judge_energy(self) -> None:
        """The balance check of every run with energy rows (:data:`ENERGY_TOLERANCE`)."""
        if (
            not self.energy
            or self.t.size < 2
            or self.status == "failed"
            or any("energy balance" in w for w in self.warnings)
        ):
            return
        mismatch = self.relative_energy_mismatch()
        if not (mismatch <= ENERGY_TOLERANCE):  # NaN too
            why = (
                "the paper scheme's explicit friction update is first order and chatters "
                "in stick phases: reduce dt, or use ida"
                if self.method == "paper"
                else "tighten rtol/atol (the balance holds to about rtol)"
            )
            text = (
                f"energy balance off by {mismatch:.3g} of the energy put in (threshold "
                f"{ENERGY_TOLERANCE:g}): {why}"
            )
            self.warnings.append(text)
            self.message += f"; WARNING: {text}"
            import warnings

            from brake_mol.errors import EnergyBalanceWarning

            warnings.warn(text, EnergyBalanceWarning, stacklevel=4)

    def _wheel_on_t(self, name: str) -> np.ndarray:
        if self.wheel is None:
            from brake_mol.errors import NoWheelError

            raise NoWheelError(
                f"wheel_{name}: no wheel temperature was computed "
                "(scene.wheel_model = 'none'; set 'lumped' or 'field')"
            )
        return np.interp(self.t, self.wheel.t, getattr(self.wheel, name))

    @property
    def wheel_contact_temperature(self) -> np.ndarray:
        """Wheel temperature under the contact patch (patch average, lab frame) on ``t``."""
        return self._wheel_on_t("contact_temperature")

    @property
    def wheel_max_temperature(self) -> np.ndarray:
        """Peak wheel temperature on ``t`` (the bulk temperature for the lumped model)."""
        return self._wheel_on_t("max_temperature")

    @property
    def wheel_heat(self) -> np.ndarray:
        """Heat stored in the wheel, ∫(θ_w − θ_w0) dV, on ``t``."""
        return self._wheel_on_t("heat")

    @property
    def stopped(self) -> bool:
        """True when ω reached ``stop_omega`` before ``t_end``."""
        return self.stop_time is not None

    @property
    def wheel_energy_drop(self) -> np.ndarray:
        """½ J (ω0² − ω(t)²): the kinetic energy the wheel has given up."""
        J, w0 = self.scene.J, self.scene.omega0
        return 0.5 * J * (w0 * w0 - self.omega**2)

    @property
    def stick_force(self) -> np.ndarray:
        """The friction force on the beam on ``t`` (alias of :attr:`friction_force`, the name
        the exact inclusion's results had first)."""
        return self.friction_force

    @property
    def drive_torque(self) -> np.ndarray:
        """h F on ``t``: the friction torque on the wheel — the torque a prescribed drive
        supplies (for a free wheel, the braking torque of (2.22))."""
        return self.scene.h * self.friction_force

    @property
    def energy_input(self) -> np.ndarray:
        """The energy put into the contact by ``t``: ½J(ω0² − ω²) for a free wheel, the
        drive's work ∫ h F ω dt for a prescribed speed."""
        if self.scene.omega_prescribed is not None:
            return self.energy["drive_work"]
        return self.wheel_energy_drop

    def energy_mismatch(self) -> np.ndarray:
        """SPEC §8 energy balance residual on ``t``:

        ½J(ω0² − ω²) − [∫P_f dt + ½vᵀM_b v + ½c² uᵀK_b u + ∫ d c² vᵀK_b v dt], with the
        drive's work ∫ h F ω dt in place of ½J(ω0² − ω²) for a prescribed speed.
        """
        e = self.energy
        if not e:
            from brake_mol.errors import BrakeMolError

            raise BrakeMolError(
                "energy balance: this run has no energy rows (it ran with "
                "energy=False, as stop-time queries do)"
            )
        return self.energy_input - (
            e["friction_work"] + e["kinetic"] + e["strain"] + e["viscous_work"]
        )

    def relative_energy_mismatch(self) -> float:
        """max ``|energy mismatch|`` divided by the largest energy put in."""
        mismatch = self.energy_mismatch()
        scale = float(np.max(np.abs(self.energy_input)))
        if scale == 0.0:
            return 0.0
        return float(np.max(np.abs(mismatch))) / scale

    def to_csv(self, path: str | Path | None = None, every: int | None = None) -> str:
        """Time series as CSV (every ``every``-th saved row: by default at most ~5000 rows,
        :mod:`brake_mol.solution.thinning`); written to ``path`` when given.

        The column names are the first line (``t``, ``omega``, …, ``friction_force``,
        ``energy_<key>``), then ``#`` lines hold the units of each column, the method,
        options, status, stop time, message, statistics and the scene as TOML; then the rows
        (``%.17g``: they read back bit for bit). Read it with ``numpy.genfromtxt(path,
        names=True, delimiter=",", comments="#")``, ``pandas.read_csv(path, comment="#")``
        or :func:`brake_mol.solution.load.load_solution` (a Solution without the beam fields
        and the wheel outputs). Layout: :func:`brake_mol.solution.csv_io.solution_to_csv`.
        """
        from brake_mol.solution.csv_io import solution_to_csv
        from brake_mol.solution.thinning import thin

        return solution_to_csv(thin(self, every), path)

    def to_xarray(self):
        """The Solution as an :class:`xarray.Dataset`: the series on ``t``, the beam fields on
        (``field_t``, ``x``), the friction phases on ``phase``, the wheel outputs on their own
        dimensions; units and meanings as attributes, status, stats, options and the scene's
        TOML in the Dataset's attributes (layout: :mod:`brake_mol.solution.netcdf_io`). Needs the
        optional extra ``pip install 'brake-mol[dask]'``."""
        from brake_mol.solution.netcdf_io import solution_to_xarray

        return solution_to_xarray(self)

    def to_netcdf(self, path: str | Path, every: int | None = None) -> None:
        """Write the Solution (every ``every``-th saved row, as :meth:`to_csv`) to a NetCDF-4
        file (h5netcdf, atomically); :func:`brake_mol.solution.load.load_solution` reads it
        back to an equal Solution (every array bit for bit). A scene holding Python code (a function ``p_star``, a
        ``friction_law``) is refused with a :class:`~brake_mol.errors.SceneError` naming the
        field: the file could not be read back. Needs the optional extra
        ``pip install 'brake-mol[dask]'``."""
        from brake_mol.solution.netcdf_io import solution_to_netcdf
        from brake_mol.solution.thinning import thin

        solution_to_netcdf(thin(self, every), path)

    def in_units(self, system: str | None = None):
        """The series in a unit system (:func:`brake_mol.solution.units.units_of`): SI for a
        physical scene by default; attributes as on the Solution (``t`` in s, ``omega`` in
        rad/s, …) and ``units`` (name -> UDUNITS unit)."""
        from brake_mol.solution.units import UnitView

        return UnitView(self, system)

    def summary(self, stop_time_error: float | None = None) -> str:
        """A few lines a person reads after a run (:func:`.summary.summary_text`).

        ``stop_time_error``: T*'s error when known (e.g. :func:`brake_mol.tolerance_error`),
        which sets the digits T* is printed with; without it, four significant digits."""
        from brake_mol.solution.summary import summary_text

        return summary_text(self, stop_time_error)


def _series_property(c) -> property:
    def get(self: Solution) -> np.ndarray | None:
        return self.series.get(c.name)

    get.__name__ = c.name
    return property(get, doc=f"{c.long_name} (a {c.quantity.replace('_', ' ')}), on ``t``.")


for _c in COLUMNS:
    if not _c.energy:
        setattr(Solution, _c.name, _series_property(_c))
del _c
