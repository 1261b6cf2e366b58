"""One point of a sweep: its stopping time (or estimate), as a task of the execution layer
(:mod:`brake_mol.parallel.executor`, where the workers' life is kept).
"""

from __future__ import annotations

import math
import time

from brake_mol.scene.scene import Scene
from brake_mol.sweeps.file import clean_error, swept


def point_scene(scene: Scene, param: str, value: float | tuple) -> Scene:
    """The scene of one point: ``param`` (one field, or a grid's comma list) set to
    ``value`` (a number, or a tuple of one per field)."""
    values = value if isinstance(value, tuple) else (value,)
    return scene.replace(**dict(zip(swept(param), (float(v) for v in values))))


def run_point(
    scene: Scene,
    param: str,
    value: float | tuple,
    method: str,
    options: dict,
    error_bars: bool = False,
):
    """(value, T*, error message, wall time, stick phases[, error bar, near_jump]) of one
    point (``value`` a tuple for a grid point)."""
    from brake_mol.solvers import stop_time_run

    t0 = time.perf_counter()
    try:
        point = point_scene(scene, param, value)
        if error_bars:
            from brake_mol.estimate import stopping_time_estimate

            est = stopping_time_estimate(point, method=method, **options)
            return (
                value,
                est.value,
                "",
                time.perf_counter() - t0,
                math.nan,
                est.error,
                bool(est.near_jump),
            )
        sol = stop_time_run(point, method=method, **options)
        T = math.inf if sol.stop_time is None else float(sol.stop_time)
        stick = float(sol.stats.get("stick_phases", math.nan))
        return value, T, "", time.perf_counter() - t0, stick
    except Exception as exc:  # noqa: BLE001 - the failure is the result of this point
        from brake_mol.errors import tagged_failure

        fail = (
            value,
            math.nan,
            clean_error(tagged_failure(exc)),
            time.perf_counter() - t0,
            math.nan,
        )
        return fail + ((math.nan, False) if error_bars else ())


def warm(scene: Scene, method: str, options: dict) -> None:
    """Load the compiled kernels in a worker before the first real point."""
    from brake_mol.solvers import stop_time_run

    try:
        stop_time_run(scene, method=method, t_end=min(scene.t_end, 1e-3), **options)
    except Exception:  # noqa: BLE001 - a real point will report it
        pass


def point_task(shared: tuple, value):
    """The executor's task (:mod:`brake_mol.parallel.executor`): :func:`run_point` of
    ``value`` on the sweep's (scene, param, method, options, error_bars)."""
    scene, param, method, options, error_bars = shared
    return run_point(scene, param, value, method, options, error_bars)


def warm_task(shared: tuple) -> None:
    """The executor's warm-up of a worker: :func:`warm` on the sweep's scene."""
    scene, _, method, options, _ = shared
    warm(scene, method, options)


def failed_row(value, why: str, error_bars: bool) -> tuple:
    """The row of a point whose task was lost (its worker died)."""
    return (value, math.nan, clean_error(why), math.nan, math.nan) + (
        (math.nan, False) if error_bars else ()
    )
