"""The one step loop of both SUNDIALS methods (SPEC §6 ``ida`` and ``cvode``).

:func:`integrate` advances a *system* (:class:`~brake_mol.solvers.registry.System`) with its
scikit-sundae solver to the stop or t_end: one internal step at a time (``onestep``, ``tstop
= t_end``), or interpolated outputs at ``t_eval`` that never force a step to end there. It
records one observation row per saved time, keeps the states the beam fields are read from,
reports progress, turns Ctrl-C into an "interrupted" record and a SUNDIALS failure into a
"failed" one (never raising: the runner decides), and hands every root SUNDIALS finds to an
*event handler*:

* :class:`TerminalStop` (the regularised sign): the one root is ω = stop_omega; the run ends.
* :class:`~brake_mol.solvers.switching.StickSlip` (the exact inclusion): the second root ends
  a friction phase; the handler decides the next mode from the inclusion (2.20)–(2.22),
  re-initialises the solver and the loop goes on.

A handler provides ``start(system, solver) -> (y, yp)`` (initialise the solver at t = 0),
``row(t, y, yp)`` (what it records beside each observation row, or None), ``event(t, y, yp)
-> bool`` (True: go on after a re-initialisation; False: the run has stopped),
``where() -> str`` and ``hint(scene) -> str`` (for a failure's message) and ``finish(O,
extra) -> (O, fields, stats)`` (its columns and Solution fields).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from brake_mol.errors import FAILURE_CODES, SolverError
from brake_mol.solution.schema import Col

__all__ = ["Record", "TerminalStop", "integrate"]

#: a watched run asks its watch every this many steps (saving every step), or at this many
#: intermediate times over t_end (outputs at given times)
WATCH_EVERY, WATCH_POINTS = 500, 400


@dataclass
class Record:
    """What :func:`integrate` recorded.

    Attributes
    ----------
    obs : ndarray
        Observation rows (the system's ``observe``), one per saved time.
    extra : list
        The handler's ``row`` beside each observation row.
    kept : list of (t, state)
        States kept whole for the beam fields (their ``compact`` form).
    status : str
        ``"stopped"``, ``"t_end"``, ``"interrupted"`` or ``"failed"``.
    failure : (code, why, t, whole) or None
        A failed run's result code (the SUNDIALS flag, or one of
        :data:`~brake_mol.errors.FAILURE_CODES`), what went wrong, where, and whether
        ``why`` is a whole message already (the handler's) or SUNDIALS' words.
    nfev, njev : int
        SUNDIALS' own function and Jacobian counters of the last call.
    failure_omega : float or None
        ω where the failed step left the state (SUNDIALS' last state): with output times
        (a stop-time query saves only t = 0 and t_end), the last saved row is not there.
    """

    obs: np.ndarray
    extra: list
    kept: list
    status: str
    failure: tuple | None = None
    failure_omega: float | None = None
    nfev: int = 0
    njev: int = 0
    stop_time: float | None = field(default=None)


class TerminalStop:
    """The event handler of the regularised sign: the one root is the terminal stop
    ω = stop_omega (a constant, never found, with a prescribed speed)."""

    @classmethod
    def for_run(cls, system, spec) -> TerminalStop:
        """The handler of a run (the registry's constructor of every handler)."""
        return cls()

    def start(self, system, solver):
        return system.start(solver), None

    def row(self, t, y, yp):
        return None

    def event(self, t, y, yp) -> bool:
        return False

    def where(self) -> str:
        return ""

    def hint(self, scene) -> str:
        return (
            f"loosen rtol, or raise eps (now {scene.eps:g}) if the friction switches too sharply."
        )

    def finish(self, O, extra):
        return O, {}, {}


def _output_times(t_eval: np.ndarray) -> np.ndarray:
    """The times the solver is asked for: 0 first, and for a single output time one between
    (as scikit-sundae's ``solve`` does: CVODE's first step depends on it)."""
    tspan = t_eval if t_eval[0] == 0.0 else np.concatenate([[0.0], t_eval])
    if tspan.size == 2:
        tspan = np.array([0.0, 0.5 * tspan[1], tspan[1]])
    return tspan


def integrate(
    system,
    solver,
    t_end: float,
    *,
    handler=None,
    t_eval=None,
    fields: bool = True,
    n_field_times: int = 501,
    max_steps: int = 2_000_000,
    report=None,
    watch=None,
) -> Record:
    """Integrate ``system`` with ``solver`` from t = 0 to the stop or ``t_end``.

    Parameters
    ----------
    system
        ``start``/``initial_state``, ``observe(t, y)``, ``omega(t, y)``, ``last_t`` and
        optionally ``compact(y)`` (what is kept of a state for the fields).
    solver
        A scikit-sundae IDA or CVODE whose first root function is the terminal stop.
    handler
        The event handler (default :class:`TerminalStop`).
    t_eval : ndarray, optional
        Output times (interpolated); default every internal step.
    fields : bool
        Keep states for the beam fields: at every output time with ``t_eval``; when saving
        every step, at the first step past each of ``n_field_times`` evenly spaced times (and
        the last), so a fine mesh does not keep a field per step.
    max_steps : int
        Steps allowed when saving every step (SUNDIALS counts them with ``t_eval``).
    report : Progress, optional
        Updated after every step or output.
    watch : StepWatch, optional
        Asked every :data:`WATCH_EVERY` steps (and at intermediate times of an output
        interval, which the solver interpolates: its steps do not change) whether the run is
        still affordable (:mod:`brake_mol.solvers.budget`); its message ends the run.
    """
    handler = TerminalStop() if handler is None else handler
    compact = getattr(system, "compact", lambda y: y)
    grid = np.linspace(0.0, t_end, n_field_times)
    outputs = None if t_eval is None else _output_times(np.asarray(t_eval, dtype=float))
    y, yp = handler.start(system, solver)
    obs, extra = [system.observe(0.0, y)], [handler.row(0.0, y, yp)]
    kept = [(0.0, compact(y))] if fields else []
    status, failure, res = "t_end", None, None
    failed_at = None
    k, nxt = 1, 1
    # intermediate times of an output interval (the solver interpolates there: its steps do
    # not change), for the watch (from its first interval, the time of its first check's
    # steps as the scales predict them) and for the progress report (from 1e-6 t_end):
    # doubling, at most t_end/WATCH_POINTS apart
    chunk = np.inf
    if watch is not None:
        chunk = watch.first_interval
    elif report is not None and outputs is not None:
        chunk = 1e-6 * t_end
    t_now = 0.0
    stepping = watch is not None or report is not None
    try:
        while True:
            if outputs is not None:
                if k >= outputs.size:
                    break
                target = float(outputs[k])
                if target - t_now > chunk:  # an intermediate time, for the watch or report
                    target = t_now + chunk
                    chunk = min(2.0 * chunk, t_end / WATCH_POINTS)
                res = solver.step(target, method="normal", tstop=float(outputs[-1]))
            else:
                res = solver.step(t_end, method="onestep", tstop=t_end)
            if not res.success:
                failure = (int(res.status), str(res.message), False)
                status = "failed"
                failed_at = _state_at(system, res)
                break
            t, y, yp = float(res.t), res.y, getattr(res, "yp", None)
            event = res.status == 2
            if watch is not None and (outputs is not None or len(obs) % WATCH_EVERY == 0):
                steps = getattr(system, "attempts", len(obs)) - getattr(system, "rejected", 0)
                why = watch.check(t, steps)
                if why is not None:
                    status, failure = "failed", (FAILURE_CODES["budget"], why, True)
                    failed_at = float(system.observe(t, y)[Col.OMEGA])
                    obs.append(system.observe(t, y))
                    extra.append(handler.row(t, y, yp))
                    break
            t_now = t
            if stepping and outputs is not None and not event and t < outputs[k]:
                if report is not None:
                    report.update(
                        t, float(system.observe(t, y)[Col.OMEGA]), getattr(system, "attempts", 0)
                    )
                continue  # an intermediate time: nothing is recorded
            at_output = outputs is not None and not event and t >= outputs[k]
            obs.append(system.observe(t, y))
            extra.append(handler.row(t, y, yp))
            if report is not None:
                report.update(
                    t, float(obs[-1][Col.OMEGA]), getattr(system, "attempts", len(obs) - 1)
                )
            last = t >= t_end
            if fields and (
                outputs is not None or event or last or (nxt < grid.size and t >= grid[nxt])
            ):
                kept.append((t, compact(y)))
                while nxt < grid.size and t >= grid[nxt]:
                    nxt += 1
            if at_output:
                k += 1
            if event:
                if not handler.event(t, y, yp):
                    status = "stopped"
                    break
                continue
            if t >= t_end:
                break
            if outputs is None and len(obs) > max_steps:
                failure = (-1, "", False)
                status = "failed"
                break
    except KeyboardInterrupt:
        status = "interrupted"
        if fields and kept and kept[-1][0] != obs[-1][Col.T] and res is not None:
            kept.append((float(obs[-1][Col.T]), compact(res.y)))
    except SolverError as exc:  # the handler's (a Zeno burst, too many switches)
        status, failure = "failed", (exc.code, str(exc), True)
    O = np.array(obs)
    if outputs is not None:  # the rows at the times asked for, and the last one
        want = np.isin(O[:, Col.T], t_eval)
        want[-1] = True
        if np.asarray(t_eval)[0] != 0.0 and want.size > 1:
            want[0] = False
        O = O[want]
        extra = [e for e, w in zip(extra, want) if w]
        if fields:
            saved = set(O[:, Col.T].tolist())
            kept = [(t, s) for t, s in kept if t in saved]
    rec = Record(
        obs=O,
        extra=extra,
        kept=kept,
        status=status,
        nfev=int(getattr(res, "nfev", 0) or 0),
        njev=int(getattr(res, "njev", 0) or 0),
    )
    if status == "stopped":
        rec.stop_time = float(O[-1, Col.T])
    if failure is not None:
        t_fail = max(float(O[-1, Col.T]), float(getattr(system, "last_t", 0.0)))
        rec.failure = (failure[0], failure[1], t_fail, failure[2])
        rec.failure_omega = failed_at
    return rec


def _state_at(system, res) -> float | None:
    """ω of SUNDIALS' last state after a failed step, or None where it has none."""
    try:
        y = getattr(res, "y", None)
        if y is None or not np.all(np.isfinite(y)):
            return None
        return float(system.observe(float(res.t), y)[Col.OMEGA])
    except Exception:  # noqa: BLE001 - the message falls back to the last saved row
        return None
