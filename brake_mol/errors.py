"""Exceptions raised by brake_mol.

Every error names what went wrong in one line, so the CLI can print it without a traceback.
"""

from __future__ import annotations


class BrakeMolError(Exception):
    """Base class of every error this package raises on purpose."""


class SceneError(BrakeMolError, ValueError):
    """A scene field has a bad value, or a scene file cannot be read.

    The message names the field (or file), the value and the valid range.
    """


#: The result codes of failures that are not a SUNDIALS flag (``sol.code``, ``exc.code``;
#: SUNDIALS' own flags are small negative numbers: −1 too many steps, −3 error-test
#: failures, −4 convergence failures, …).
FAILURE_CODES = {
    "solver": -100,  # a failure without a more precise code
    "unstable": -101,  # the paper's fixed-step scheme blew up (InstabilityError)
    "zeno": -102,  # the exact inclusion's switches accumulate (Zeno)
    "max_switches": -103,  # the exact inclusion switched more than max_switches times
    "budget": -104,  # a ringing beam's run would pass max_steps: ended early (solvers/budget.py)
    "input": -110,  # a point or forward run refused its input (a SceneError)
    "other": -111,  # any other exception
    "interrupted": -112,  # not computed: the call was cut by Ctrl-C (KeyboardInterrupt)
}


class SolverError(BrakeMolError, RuntimeError):
    """A time integration failed.

    Attributes
    ----------
    t : float
        Time reached when the failure happened.
    omega : float
        Angular speed of the wheel at that time.
    step : float
        Step size in use (fixed step, or the integrator's last step).
    code : int
        Negative: the SUNDIALS flag, or one of :data:`FAILURE_CODES`.
    partial : Solution or None
        What was computed up to the failure (status ``"failed"``); ``simulate(...,
        throw=False)`` returns it instead of raising.
    """

    def __init__(
        self,
        message: str,
        *,
        t: float = float("nan"),
        omega: float = float("nan"),
        step: float = float("nan"),
        code: int = FAILURE_CODES["solver"],
        partial=None,
    ) -> None:
        super().__init__(message)
        self.t = t
        self.omega = omega
        self.step = step
        self.code = int(code)
        self.partial = partial


class InstabilityError(SolverError):
    """A fixed-step run blew up: a quantity grew beyond any physical bound."""


class Interrupted(KeyboardInterrupt):
    """Ctrl-C (SIGINT) during a brake_mol call, with what was computed before it.

    A KeyboardInterrupt, so it stops a script or a loop as Python's convention asks (scipy,
    numpy and dask let it propagate too); ``except KeyboardInterrupt`` catches it. The
    partial result travels with it:

    Attributes
    ----------
    partial
        What the call had computed: a :class:`~brake_mol.Solution` (``simulate``; status
        ``"interrupted"``, its series end where the solver was), a
        :class:`~brake_mol.SweepResult` (``sweep``: the points computed, the others
        failed with the code ``interrupted``; with ``out=`` they are in the file and a rerun
        resumes), an :class:`~brake_mol.IdentificationResult` (``identify``: the best
        point so far) or None (nothing yet).
    solution, result, fit
        ``partial`` by the name of its kind (None when it is of another kind).
    message : str
        Where the call was cut and what was kept.
    """

    def __init__(self, message: str, partial=None) -> None:
        super().__init__(message)
        self.message = message
        self.partial = partial

    def _kind(self, name: str):
        return self.partial if type(self.partial).__name__ == name else None

    @property
    def solution(self):
        return self._kind("Solution")

    @property
    def result(self):
        return self._kind("SweepResult")

    @property
    def fit(self):
        return self._kind("IdentificationResult")

    def __str__(self) -> str:
        return self.message


class NoWheelError(BrakeMolError, AttributeError):
    """A wheel output was asked of a run without a wheel temperature (``wheel_model =
    "none"``); an AttributeError too, so ``hasattr`` stays False."""


class EnergyBalanceWarning(UserWarning):
    """A run's energy balance (SPEC §8) is off by more than
    :data:`brake_mol.solution.result.ENERGY_TOLERANCE`: its numbers are not to be trusted as they
    are (the Solution's ``warnings`` and ``message`` say so too)."""


class PlausibilityWarning(UserWarning):
    """A physical scene's answer lies where the model or the material stops being right: a
    tip deflection beyond the small-deflection limit, a temperature beyond the material's
    limit, a thermal pressure beyond the applied force, a stop the friction cannot reach,
    the heat reaching the clamp (:mod:`brake_mol.solution.plausibility`). The Solution's
    ``warnings`` list them too; each names the inputs to look at."""


class NoStopWarning(UserWarning):
    """A stop-time query found no stop: :func:`brake_mol.stopping_time` returned ``inf``;
    the message names the t_end reached and how to look further
    (:mod:`brake_mol.solvers.horizon`)."""


class IdentificationWarning(UserWarning):
    """A fit whose residuals are not noise-like even after the rescue tries of
    :func:`brake_mol.identification.fit` (a local minimum or a model error)."""


def failure_code(exc: BaseException) -> int:
    """The result code of an exception that ended a run (:data:`FAILURE_CODES`)."""
    if isinstance(exc, SolverError):
        return exc.code
    if isinstance(exc, SceneError):
        return FAILURE_CODES["input"]
    return FAILURE_CODES["other"]


def tagged_failure(exc: BaseException) -> str:
    """A failure as a sweep or fit stores it: ``[code] Type: message`` (:func:`code_of`
    reads the code back)."""
    return f"[{failure_code(exc)}] {type(exc).__name__}: {exc}"


def code_of(text: str) -> int | None:
    """The code of a :func:`tagged_failure` text (None: an untagged text of an older
    file)."""
    import re

    m = re.match(r"\s*\[(-?\d+)\] ", text or "")
    return int(m.group(1)) if m else None
