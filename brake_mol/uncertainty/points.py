"""One sample point of a propagation: the scene with the drawn values, run, and its outputs
(:mod:`brake_mol.uncertainty.inputs`). A failed run is that point's result, not an error."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

__all__ = ["point_task", "output_value", "warm_task"]


def output_value(sol, name: str) -> float:
    """The output ``name`` of the Solution ``sol`` (the forms of :data:`.inputs.OUTPUTS`)."""
    if name == "stop_time":
        return math.inf if sol.stop_time is None else float(sol.stop_time)
    if name == "stick_phases":  # the exact inclusion's count; none for a regularised run
        k = (sol.stats or {}).get("stick_phases")
        return math.nan if k is None else float(k)
    if name.startswith("max:"):
        return float(np.nanmax(getattr(sol, name[4:])))
    if name.startswith("end:"):
        return float(getattr(sol, name[4:])[-1])
    series, _, t = name.partition("@")
    t = float(t)
    if t > sol.t[-1] * (1 + 1e-12):
        return math.nan  # the run ended (the wheel stopped, or t_end) before t
    return float(np.interp(t, sol.t, getattr(sol, series)))


def _run(scene, method: str, options: dict, outputs: tuple[str, ...]):
    from brake_mol.solvers import simulate, stop_time_run, stop_time_scene

    if set(outputs) <= {"stop_time", "stick_phases"}:  # as bm.stopping_time: to the stop
        return stop_time_run(scene, method, **options)
    opts = dict(options, fields=False)
    if method in ("ida", "cvode"):
        opts["energy"] = False
    return simulate(stop_time_scene(scene, method), method, **opts)


def point_task(shared: tuple, item: tuple) -> tuple:
    """``(index, outputs, failure, wall time)`` of one point: ``shared`` is (scene, names,
    method, options, outputs), ``item`` (index, values)."""
    scene, names, method, options, outputs = shared
    k, values = item
    t0 = time.perf_counter()
    try:
        sol = _run(scene.replace(**dict(zip(names, map(float, values)))), method, options, outputs)
        return k, tuple(output_value(sol, o) for o in outputs), "", time.perf_counter() - t0
    except Exception as exc:  # noqa: BLE001 - the failure is this point's result
        from brake_mol.errors import tagged_failure
        from brake_mol.sweeps.file import clean_error

        nan = (math.nan,) * len(outputs)
        return k, nan, clean_error(tagged_failure(exc)), time.perf_counter() - t0


def warm_task(shared: tuple) -> Any:
    """A worker's first, short run: the compiled kernels loaded before the real points."""
    scene, names, method, options, outputs = shared
    from brake_mol.solvers import simulate, stop_time_scene

    opts = {k: v for k, v in options.items() if k != "t_end"}
    try:
        simulate(stop_time_scene(scene, method).replace(t_end=1e-3), method, fields=False, **opts)
    except Exception:  # noqa: BLE001 - the first real point reports it
        pass
