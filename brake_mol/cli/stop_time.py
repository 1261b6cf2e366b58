"""``brake-mol stop-time``: T* with the digits its error allows, or with its error bar."""

from __future__ import annotations

import math

from brake_mol.cli.inputs import adaptive, progress_option, query_t_end
from brake_mol.scene.scene import Scene


def stop_time_command(args, scene: Scene, opts: dict) -> int:
    """``stop-time``: T* with the settings used, or with its error bar."""
    from brake_mol.solvers import stop_time_run, stop_time_scene

    asked = scene  # what the queries resolve (the beam model and its reason)
    scene = stop_time_scene(scene, args.method)
    t_end = query_t_end(args, scene)
    if args.error_bar:
        from brake_mol.estimate import stopping_time_estimate
        from brake_mol.solution.digits import format_with_error

        est = stopping_time_estimate(asked, method=args.method, t_end=t_end, **opts)
        print(est)
        ts = 1.0 if scene.physical is None else scene.physical.scales().time
        if scene.physical is not None and math.isfinite(est.value):
            print(
                f"  scaled: T* = {format_with_error(est.value, est.error)} (time units t_s = {ts:.4g} s)"
            )
        print(f"  beam model: {est.model} ({est.model_reason})")
        for r in est.runs:
            mesh = (
                f"n_elements={r['n_elements']:<5}"
                if r.get("heat_elements") is None
                else f"heat_elements={r['heat_elements']:<4}"
            )
            print(
                f"  {r['label']:<10} {mesh} rtol={r['rtol']:<7g} "
                f"friction={r['friction']:<11} T* = {r['stop_time'] * ts:.10g}"
                f"{' s' if scene.physical is not None else ''}  ({r['wall_time']:.2f} s)"
            )
        print(f"  cost {est.wall_time:.2f} s, {est.cost_ratio:.1f}x the query")
        return 0
    from brake_mol.errors import Interrupted

    try:
        sol = stop_time_run(
            asked,
            args.method,
            t_end=t_end,
            **opts,
            **({"progress": progress_option(args)} if adaptive(args) and not args.quiet else {}),
        )
    except Interrupted as exc:
        if exc.solution is None:
            raise
        sol = exc.solution
    if adaptive(args) and scene.friction != "switching":
        opts["eps"] = scene.eps  # the exact inclusion has no ε
    detail = ", ".join(f"{k}={v:g}" for k, v in opts.items() if isinstance(v, float))
    friction = scene.friction if adaptive(args) else "exact sign (the paper's scheme)"
    where = (
        f"  [method {args.method}{', ' + detail if detail else ''}, {scene.n_elements} "
        f"elements, friction {friction}]"
    )
    if sol.status == "interrupted":
        print(f"T* not reached: {sol.message}{where}")
        return 130
    if sol.stop_time is None:
        print(f"T* = inf ({sol.message}){where}")
    else:
        import time

        from brake_mol.estimate import tolerance_error
        from brake_mol.solution.digits import format_stop_time

        t0 = time.perf_counter()
        err = tolerance_error(sol)  # the digits T* is printed with
        cost = time.perf_counter() - t0
        note = (
            f"± the tolerance's part of the error: the same run at rtol/10, {cost:.2g} s; "
            "--error-bar adds the mesh and friction parts"
            if adaptive(args)
            else f"± the step's part of the error: the same run at dt/2 (first order), "
            f"{cost:.2g} s; the fixed-step scheme chatters in stick phases"
        )
        if not math.isfinite(err):
            note = "the companion run did not stop: T* is not to be trusted; --error-bar"
        ts = scene.physical.scales().time if scene.physical is not None else None
        if ts is not None:  # a physical scene: T* in s, the scaled value beside it
            head = (
                f"T* = {format_stop_time(sol.stop_time * ts, err * ts)} s (scaled "
                f"{format_stop_time(sol.stop_time, err)})"
            )
        else:
            head = f"T* = {format_stop_time(sol.stop_time, err)}"
        print(f"{head}{where}\n   ({note})\n   beam model: {sol.model} ({sol.model_reason})")
    return 0
