"""What a run costs, said before it is paid: the step budget of both kinds of method.

* **Adaptive methods** (IDA, CVODE). A barely damped beam rings, and the error control
  resolves every ringing mode: the steel pin of issue 37 (undamped, 20 elements) ran
  2,000,000 steps in 57–107 s to t = 42.77 of a 1420-long stop, then advised raising
  max_steps. When the scene's scales predict more ringing steps than a quarter of max_steps
  (:func:`~brake_mol.analysis.scales.ringing_steps`), :class:`StepWatch` projects the steps
  taken so far to the run's horizon and, when that passes max_steps, ends the run early with
  the cause and its remedies (the steps of such a run grow linearly in t: the ringing does
  not decay). A scene whose scales predict an affordable run is never watched.
* **The fixed-step scheme** counts its steps before it starts, ⌈t_end/dt⌉:
  :func:`fixed_step_cost` refuses more than ``max_steps`` with the count and the time it
  expects, and a run over :data:`NOTE_SECONDS` says so on the progress stream first.
"""

from __future__ import annotations

import math
import time

from brake_mol.errors import SceneError

__all__ = ["StepWatch", "step_watch", "too_many_steps", "fixed_step_cost", "seconds_per_step"]

#: the watch projects only after this many steps, and this much wall time or 10x the steps
FIRST_CHECK_STEPS, FIRST_CHECK_SECONDS = 2000, 2.0
#: a fixed-step run expected to take longer than this says so before it starts
NOTE_SECONDS = 10.0


def _time_text(scene, t: float) -> str:
    phys = getattr(scene, "physical", None)
    if phys is None:
        return f"t = {t:.6g}"
    return f"t = {t * phys.scales().time:.6g} s"


def remedies(scene) -> str:
    """What makes a ringing scene affordable (one clause)."""
    return (
        "beam_model='quasi-static' (or 'auto', the default) averages the ringing out where "
        "sliding is stable; or give the beam damping (viscosity= or loss_factor= in "
        f"Scene.from_physical; scaled: d, now {scene.d:g}), or a coarser mesh (the highest "
        f"mode's frequency grows as n_elements², now {scene.n_elements}), or raise max_steps "
        "to pay for it"
    )


class StepWatch:
    """Ends a ringing run once its projected steps pass max_steps (module docstring)."""

    def __init__(
        self, scene, method: str, horizon: float, max_steps: int, cause: str, predicted: float
    ) -> None:
        self.scene, self.method = scene, method
        self.horizon, self.max_steps, self.cause = horizon, int(max_steps), cause
        self.wall0 = time.perf_counter()
        #: the time in which the scales predict the first check's steps
        self.first_interval = FIRST_CHECK_STEPS * horizon / max(predicted, 1.0)

    def check(self, t: float, steps: int) -> str | None:
        """None while the run is affordable, else the failure's whole message."""
        if steps < FIRST_CHECK_STEPS or not t > 0:
            return None
        if (
            steps < 10 * FIRST_CHECK_STEPS
            and time.perf_counter() - self.wall0 < FIRST_CHECK_SECONDS
        ):
            return None
        projected = steps * self.horizon / t
        if projected <= self.max_steps:
            return None
        return (
            f"{self.method} stopped early at {_time_text(self.scene, t)} after {steps} steps: "
            f"at this rate the run needs ~{projected:.2g} steps to reach "
            f"{_time_text(self.scene, self.horizon)} (max_steps = {self.max_steps}). Cause: "
            f"{self.cause}. Remedies: {remedies(self.scene)}; brake_mol.scene_scales(scene) "
            "(brake-mol scales SCENE) shows the scales"
        )


def step_watch(scene, method: str, solver: dict) -> StepWatch | None:
    """The watch of an adaptive run, or None when its scales predict no costly ringing."""
    from brake_mol.analysis.scales import ringing_cause, ringing_steps
    from brake_mol.solvers.horizon import rigid_estimate

    horizon = scene.t_end
    if not scene.is_prescribed:
        est = rigid_estimate(scene)
        if math.isfinite(est):
            horizon = min(horizon, 1.5 * est)
    rtol = float(solver.get("rtol", 1e-6))
    efolds = math.log(1.0 / max(rtol, 1e-16))
    max_steps = int(solver.get("max_steps", 2_000_000))
    predicted = ringing_steps(scene, horizon, efolds)
    if predicted < 0.25 * max_steps:
        return None
    cause = ringing_cause(scene, horizon, rtol)
    if cause is None:
        return None
    return StepWatch(scene, method, horizon, max_steps, cause, predicted)


def too_many_steps(scene, solver: dict, t: float, steps, hint: str) -> tuple[str, str]:
    """(why, hint) of a run that passed max_steps: the steps it spent per first bending
    period, and the ringing that explains them (the remedies replace ``hint``) when the
    scales show one."""
    from brake_mol.analysis.scales import BETA1, ringing_cause

    why = f"more than max_steps = {solver['max_steps']} steps"
    period = 2.0 * math.pi / (math.sqrt(scene.c2) * BETA1**2)
    if isinstance(steps, int) and t > 0:
        why += f" ({steps * period / t:.3g} per first bending period of the beam)"
    cause = ringing_cause(scene, max(t, 1e-300), float(solver.get("rtol", 1e-6)))
    if cause is None:
        return why + "; raise max_steps or loosen the tolerances.", hint
    return why + f": {cause}.", remedies(scene) + "."


def seconds_per_step(n_elements: int) -> float:
    """The fixed-step scheme's cost of one step on ``n_elements`` (validation/
    bench_paper_step.md: 37 µs on 1000 elements; ~1 µs of overhead)."""
    return 1e-6 + 3.7e-8 * n_elements


def fixed_step_cost(scene, nsteps: int, dt: float, max_steps: int) -> str | None:
    """Refuse ``nsteps`` above ``max_steps`` (SceneError naming the count and the time it
    expects); return a note for a run expected to take over :data:`NOTE_SECONDS`, else None."""
    seconds = nsteps * seconds_per_step(scene.n_elements)
    what = (
        f"the paper's scheme takes {nsteps:.4g} steps of dt = {dt!r} to "
        f"{_time_text(scene, scene.t_end)} (~{_duration(seconds)} at ~"
        f"{seconds_per_step(scene.n_elements) * 1e6:.2g} us per step on {scene.n_elements} "
        "elements)"
    )
    if nsteps > max_steps:
        raise SceneError(
            f"{what}: more than max_steps = {max_steps}; raise dt, lower t_end, or pass "
            f"max_steps >= {nsteps} (CLI: --max-steps) to run it"
        )
    return what if seconds > NOTE_SECONDS else None


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.2g} s"
    if seconds < 7200:
        return f"{seconds / 60:.2g} min"
    if seconds < 2 * 86400:
        return f"{seconds / 3600:.2g} h"
    return f"{seconds / 86400:.2g} days"
