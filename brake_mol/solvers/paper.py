"""The paper's fixed-step scheme (4.1)–(4.7), as a method of its own (SPEC §6 ``paper``).

Per step n, with μ, H(p), p and the slip direction taken from step n − 1:

    (M_b + k d c² K_b) v_n = M_b v_{n−1} − k c² K_b u_{n−1} + k F_{n−1} e_tip      (4.1)
    J (ω_n − ω_{n−1}) / k   = −h F_{n−1}   (or ω_n = ω_p(t_n), prescribed)          (4.2)
    (ξ_n − ξ_{n−1}) / k     = k_we p_{n−1} |v_n(0) − h ω_n|                       (4.3)
    (M_t + k k_B K_t) θ_n   = M_t θ_{n−1} + k γ μ_{n−1} H(p_{n−1}) |v_n(0) − hω_n| e_0   (4.4)
    p_n = (p*_n + α ∫θ_n − δ_w ξ_n)₊                                               (4.6)
    u_n = u_{n−1} + k v_n                                                         (4.7)

with F_{n−1} = μ_{n−1} H(p_{n−1}) σ_{n−1}, μ_{n−1} = μ(|s_{n−1}|, θ_{n−1}(0)),
s_{n−1} = h ω_{n−1} − v_{n−1}(0), and σ_{n−1} = sgn(s_{n−1}) (``slip_sign="kept"``) or
σ ≡ 1 (``slip_sign="paper"``, the paper's permanent-slip assumption). The slip magnitude in
(4.3)–(4.4) uses the new v_n, ω_n, as the paper prints it. The two constant matrices are
factorised once (band LDLᵀ); a step costs one banded solve, one banded product and O(n)
vector work. The whole time loop runs in numba.
"""

from __future__ import annotations

import math
import time

import numpy as np

from brake_mol.errors import FAILURE_CODES, InstabilityError, SceneError
from brake_mol.fem import BeamFEM, HeatFEM
from brake_mol.fem.banded import ldl_factor
from brake_mol.fem.beam import highest_eigenvalue
from brake_mol.physics.contact import device_varies
from brake_mol.physics.friction import friction_parameters, kernel_for
from brake_mol.scene.scene import Scene
from brake_mol.solution.result import Solution
from brake_mol.solution.schema import N_COLUMNS, Col
from brake_mol.solvers.budget import fixed_step_cost
from brake_mol.solvers.paper_march import (
    _ENERGY,
    _NONFINITE,
    _OK,
    _STOPPED,
    GROWTH,
    _march,
    record_state,
)

SLIP_SIGNS = {"kept": 0, "paper": 1}

# Status codes returned by the kernel.


def stability_limit(scene: Scene) -> float:
    """The largest Δt at which the scheme is stable on ``scene``'s mesh (friction-free modal
    analysis, validated in validation/stability_map.md).

    Per beam mode λ of K_b v = λ M_b v the update (4.1)/(4.7) has the amplification matrix
    with trace (2 + a − b)/(1 + a) and determinant 1/(1 + a), a = Δt d c²λ, b = Δt² c²λ; it
    is stable while b < 4 + 2a, i.e. Δt < Δt* = d + √(d² + 4/(c²λ_max)): 2d on fine meshes,
    2/(c√λ_max) without viscosity.
    """
    lam = highest_eigenvalue(scene.n_elements)
    return scene.d + math.sqrt(scene.d**2 + 4.0 / (scene.c2 * lam))


#: The largest record (saved rows and fields) a run of the scheme allocates.
MAX_RECORD_BYTES = 4 * 2**30


def steps_of(t_end: float, dt: float) -> int:
    """The number of steps N = ⌈t_end/dt⌉ (within 1e-9 of an integer: that integer); the
    step is then t_end/N."""
    return int(math.ceil(t_end / dt - 1e-9))


def block_steps(n_elements: int) -> int:
    """Steps per call of the time loop: about 4e6 element-steps (a few ms to 0.1 s), between
    1024 and 65536; p*(t) is evaluated per block, Ctrl-C and progress seen between blocks."""
    return int(min(65536, max(1024, 2**22 // max(int(n_elements), 1))))


def max_pstar(scene: Scene, nsteps: int, k: float, chunk: int) -> float:
    """max p*(t_n) over the run's steps, evaluated block by block (memory O(block))."""
    if isinstance(scene.p_star, (int, float)):
        return float(scene.p_star)
    top = 0.0
    for n0 in range(0, nsteps + 1, chunk):
        tn = np.arange(n0, min(n0 + chunk, nsteps + 1)) * k
        top = max(top, float(np.max(scene.p_star_at(tn))))
    return top


def _clamp(scene, heat) -> np.ndarray:
    """(M_t(n−1, n), k_B K_t(n−1, n), w_n) of the clamp (:mod:`brake_mol.fem.heat`)."""
    cm, cs, cw = heat.clamp_coefficients
    return np.array([cm, scene.k_beam * cs, cw])


def simulate_paper(scene: Scene, spec) -> Solution:
    """Integrate ``scene`` with the paper's fixed-step scheme (4.1)–(4.7); the time spent
    compiling kernels is ``stats["compile_time"]``, not solver time (:func:`_simulate_paper`)."""
    from brake_mol.jit_clock import compile_clock, compiling_note, take_compile_time

    with compile_clock(compiling_note(spec.progress)) as clock:
        try:
            sol = _simulate_paper(scene, spec)
        except InstabilityError as exc:
            if getattr(exc, "partial", None) is not None:
                take_compile_time(exc.partial.stats, clock.seconds)
            raise
    take_compile_time(sol.stats, clock.seconds)
    return sol


def _simulate_paper(scene: Scene, spec) -> Solution:
    """Integrate ``scene`` with the paper's fixed-step scheme (4.1)–(4.7).

    Parameters
    ----------
    scene : Scene
        The problem. ``eps`` and ``regularization`` are not used: the scheme takes the exact
        sgn and |s| (SPEC §6).
    spec : RunSpec
        The checked options (:func:`brake_mol.solvers.spec.make_spec`):
    dt : float
        Time step k; adjusted to t_end/N with N = ⌈t_end/dt⌉ so the grid ends at t_end.
    slip_sign : {"kept", "paper"}
        Friction direction: sgn(s_{n−1}) (default), or +1 always (the paper's permanent slip).
    integral : {"exact", "right"}
        ∫θ in (4.6): exact P1 integral (default) or the paper's right-endpoint sum.
    save_every : int, optional
        Save every this many steps (default: about 1000 saved times in all).
    fields : bool
        Keep the beam fields u(x,t), θ(x,t) at the saved times.
    progress : bool or Progress
        Report t, ω and the steps between blocks of steps (:func:`block_steps`).
    allow_unstable : bool
        Run at a Δt at or above :func:`stability_limit` (to watch the blow-up, as the
        stability map does); refused otherwise.

    Returns
    -------
    Solution

    Raises
    ------
    InstabilityError
        When the beam energy or any state grows beyond a physical bound (the scheme is
        stable only for dt < 2d on fine meshes, SPEC §6).
    """
    o = spec.solver
    dt, slip_sign, integral, allow_unstable = (
        o["dt"],
        o["slip_sign"],
        o["integral"],
        o["allow_unstable"],
    )
    save_every, fields = spec.save.save_every, spec.save.fields
    wall0 = time.perf_counter()
    nsteps = steps_of(scene.t_end, dt)
    k = scene.t_end / nsteps
    limit = stability_limit(scene)
    if k >= limit and not allow_unstable:
        raise SceneError(
            f"dt = {dt!r} is at or above the paper scheme's stability limit dt* = {limit:.6g} "
            f"on this mesh ({scene.n_elements} elements, d = {scene.d:g}, c2 = {scene.c2:g}: "
            f"dt* = d + sqrt(d^2 + 4/(c2 lambda_max)), 2d on fine meshes); use dt < "
            f"{limit:.4g}, or allow_unstable=True to watch it blow up"
        )
    if save_every is None:
        save_every = max(1, nsteps // 1000)
    beam = BeamFEM(scene.n_elements)
    heat = HeatFEM.for_scene(scene)
    Lb, Db = ldl_factor(beam.mass_band + k * scene.d * scene.c2 * beam.stiffness_band)
    Lt, Dt = ldl_factor(heat.mass_band + k * scene.k_beam * heat.stiffness_band)
    wint = heat.integral_weights if integral == "exact" else heat.right_endpoint_weights
    lam = friction_parameters(scene)
    march = kernel_for(_march, scene)
    nsave = nsteps // save_every + 3
    nx = scene.n_elements + 1
    size = nsave * (N_COLUMNS + (2 * nx if fields else 0)) * 8
    if size > MAX_RECORD_BYTES:
        raise SceneError(
            f"save_every = {save_every}: {nsave:.3g} saved rows of {nsteps:.3g} steps "
            f"({size / 2**30:.3g} GiB{' with the beam fields' if fields else ''}), more than "
            f"{MAX_RECORD_BYTES / 2**30:.0f} GiB; raise save_every"
            + (" or pass fields=False" if fields else "")
        )
    long_run = fixed_step_cost(scene, nsteps, dt, o["max_steps"])
    if long_run is not None:
        from brake_mol.progress import note

        note(spec.progress, long_run)
    out_s = np.zeros((nsave, N_COLUMNS))
    out_u = np.zeros((nsave if fields else 1, nx))
    out_th = np.zeros((nsave if fields else 1, nx))
    prescribed = scene.omega_prescribed is not None
    varies = device_varies(scene)
    chunk = block_steps(scene.n_elements)
    # the strain energy of the static deflection under the largest friction force λ1 max p*
    # (what a stuck beam holds); an unstable mode passes it within a few growth periods
    f_ref = scene.lambda1 * max_pstar(scene, nsteps, k, chunk)
    energy_floor = f_ref * f_ref / (6.0 * scene.c2)
    beam_state = np.zeros((6, Db.size))
    heat_state = np.zeros((2, Dt.size))
    state = np.zeros(8)
    clamp = _clamp(scene, heat)
    theta_dev0 = np.array([float(scene.theta_dev)]) if not varies else None
    from brake_mol.progress import make_progress

    report = make_progress(spec.progress, scene.t_end, scene=scene)
    t_setup = time.perf_counter() - wall0
    status, nsaved, nreached, t_stop = _OK, 0, 0, -1.0
    interrupted = False
    try:
        for n0 in range(0, nsteps, chunk):
            n1 = min(n0 + chunk, nsteps)
            tn = np.arange(n0, n1 + 1) * k  # the times of steps n0 … n1 (n·k, as always)
            status, nsaved, nreached, t_stop = march(
                Lb,
                Db,
                beam.stiffness_band,
                Lt,
                Dt,
                heat.mass_band,
                wint,
                scene.p_star_at(tn),
                k,
                scene.c2,
                scene.d,
                scene.h,
                scene.J,
                scene.gamma,
                scene.k_wear,
                scene.alpha_eff,
                scene.delta_w_eff,
                scene.delta_star,
                lam,
                scene.omega0,
                scene.xi0,
                scene.stop_omega,
                SLIP_SIGNS[slip_sign],
                int(save_every),
                energy_floor,
                out_s,
                out_u,
                out_th,
                fields,
                prescribed,
                np.asarray(scene.omega_prescribed_at(tn), dtype=float)
                if prescribed
                else np.zeros(1),
                scene.theta_dev_at(tn) if varies else theta_dev0,
                clamp,
                beam_state,
                heat_state,
                state,
                n0,
                nsteps,
                nsaved,
            )
            if report is not None:
                report.update(nreached * k, float(state[0]), int(nreached))
            if status != _OK:
                break
    except KeyboardInterrupt:  # between two blocks: the rows saved so far, and where it was
        interrupted = True
    finally:
        if report is not None:
            report.close()
    if interrupted and nreached > 0 and out_s[nsaved - 1, Col.T] < nreached * k:
        t_cut = nreached * k
        kernel_for(record_state, scene)(
            out_s, out_u, out_th, nsaved, t_cut, scene.h, lam, scene.delta_star,
            SLIP_SIGNS[slip_sign], scene.gamma, fields, beam_state, heat_state, state,
            float(scene.theta_dev_at(np.array([t_cut]))[0]),
        )  # fmt: skip
        nsaved += 1
    wall = time.perf_counter() - wall0
    S = out_s[:nsaved]
    failure = None
    if status in (_NONFINITE, _ENERGY):
        t_fail, om = S[-1, Col.T], S[-1, Col.OMEGA]
        e_beam = S[-1, Col.KINETIC] + S[-1, Col.STRAIN]
        what = (
            "a state became non-finite"
            if status == _NONFINITE
            else f"beam energy grew to {e_beam:.3g}, more than {GROWTH:g}x the energy put in"
        )
        failure = (
            FAILURE_CODES["unstable"],
            (
                f"paper scheme unstable at t = {t_fail:.6g} (step {nreached}, dt = {k:.3g}, "
                f"omega = {om:.6g}): {what}, tip u = {S[-1, Col.TIP_DISPLACEMENT]:.3g}. The scheme "
                f"needs dt < dt* = {limit:.4g} on this mesh (dt < 2d on fine meshes)"
                + (
                    ""
                    if k >= limit
                    else "; it went unstable below dt*, through the friction terms: reduce dt"
                )
            ),
        )
    sol = Solution.from_observations(
        scene,
        "paper",
        S,
        energy=True,
        failure=failure,
        fields=(S[:, Col.T].copy(), out_u[:nsaved].copy(), out_th[:nsaved].copy())
        if fields
        else None,
        stop_time=float(t_stop) if status == _STOPPED else None,
        interrupted=interrupted,
        stats={
            "steps": int(nreached),
            "rejected_steps": 0,
            "function_evals": int(nreached),
            "jacobian_evals": 0,
            "linear_solves": 2 * int(nreached),
            "dt": k,
            "factorizations": 2,
            "setup_time": t_setup,
            "wall_time": wall,
            "solver_time": wall - t_setup,
        },
        options=spec.options(),
    )
    if failure is not None:
        raise InstabilityError(
            failure[1],
            t=float(S[-1, Col.T]),
            omega=float(S[-1, Col.OMEGA]),
            step=k,
            code=failure[0],
            partial=sol,
        )
    return sol
