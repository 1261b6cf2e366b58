"""Figures of the paper's kind (Figs 3–8) from any :class:`~brake_mol.Solution`."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt  # the backend is the user's (inline in a notebook; headless Agg without a display)

from brake_mol.solution.result import Solution
from brake_mol.solution.schema import PANELS as SCHEMA_PANELS

__all__ = [
    "plot_solution",
    "plot_sweep",
    "plot_sweep_map",
    "plot_wheel_face",
    "plot_wheel_track",
    "plot_stability_map",
    "PANELS",
]

#: The panels, from the output schema (:data:`brake_mol.solution.schema.PANELS`).
PANELS = SCHEMA_PANELS


def _finish(fig, path, dpi: int) -> None:
    """Lay out a figure made here; written to ``path`` (and closed) when given."""
    fig.tight_layout()
    if path is not None:
        _save(fig, path, dpi)
        plt.close(fig)


def _save(fig, path, dpi: int) -> None:
    """Write the figure to ``path`` (checked first: writable, a figure suffix)."""
    from brake_mol.paths import check_figure

    try:
        check_figure("path", path)
    except Exception:
        plt.close(fig)
        raise
    fig.savefig(path, dpi=dpi)


def plot_solution(
    solutions: Solution | Sequence[Solution],
    path: str | Path | None = None,
    panels: Sequence[str] = (
        "tip_displacement",
        "tip_temperature",
        "omega",
        "wear",
        "frictional_power",
        "slip",
    ),
    labels: Sequence[str] | None = None,
    title: str | None = None,
):
    """Draw the paper's panels for one or several solutions (overlaid).

    Parameters
    ----------
    solutions : Solution or sequence of Solution
    path : str or Path, optional
        Write a PNG here.
    panels : sequence of str
        Keys of :data:`PANELS`.
    labels : sequence of str, optional
        Legend entries (default: method and options).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if isinstance(solutions, Solution):
        solutions = [solutions]
    if all(getattr(s, "wheel", None) is not None for s in solutions):
        panels = tuple(panels) + ("wheel_contact_temperature", "wheel_max_temperature")
    for p in panels:
        if p not in PANELS:
            raise ValueError(f"panel {p!r}: must be one of {', '.join(PANELS)}")
    ncol = 2
    nrow = (len(panels) + 1) // 2
    fig, axes = plt.subplots(nrow, ncol, figsize=(11, 3.0 * nrow), squeeze=False)
    if labels is None:
        labels = [_label(s) for s in solutions]
    from brake_mol.solution.schema import VARIABLES
    from brake_mol.solution.units import units_of

    system = units_of(solutions[0].scene)  # SI for a physical scene, "scaled" otherwise
    for ax, key in zip(axes.flat, panels):
        name, ref = PANELS[key]
        q = VARIABLES[key][0]
        for sol, lab in zip(solutions, labels):
            u = units_of(sol.scene) if sol.scene.physical is not None else system
            ax.plot(u.convert("time", sol.t), u.convert(q, getattr(sol, key)), lw=0.9, label=lab)
            if key == "omega" and sol.stop_time is not None:
                ax.axvline(float(u.convert("time", sol.stop_time)), ls=":", lw=0.8, color="k")
        ax.set_title(name + (f"   [{ref}]" if ref else ""), fontsize=10)
        ax.set_xlabel(system.label("time", "t"))
        ax.set_ylabel(system.label(q, _SYMBOL.get(key, key)))
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(panels) :]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=8)
    s = solutions[0].scene
    drive = (
        f"ω0 = {s.omega0:g}"
        if s.omega_prescribed is None
        else f"ω prescribed ({s.omega_prescribed:g})"
        if isinstance(s.omega_prescribed, float)
        else "ω prescribed (points)"
    )
    if system.si and isinstance(s.p_star, float):  # a physical scene's title in SI
        w, p = system.convert("angular_speed", s.omega0), system.convert("force", s.p_star)
        drive = f"ω0 = {w:.4g} rad/s" if s.omega_prescribed is None else drive
        head = f"{drive}, P* = {p:.4g} N, {s.n_elements} elements"
    else:
        head = f"{drive}, p* = {_pstar(s)}, {s.n_elements} elements"
    fig.suptitle(title or head, fontsize=11)
    fig.tight_layout()
    if path is not None:
        _save(fig, path, 110)
        plt.close(fig)
    return fig


#: the y-axis symbol of each panel (its title says the rest)
_SYMBOL = {
    "omega": "ω",
    "tip_displacement": "u(0, t)",
    "tip_temperature": "θ(0, t)",
    "wear": "ξ",
    "pressure": "p",
    "frictional_power": "P_f",
    "slip": "s",
    "friction_force": "F",
    "beam_heat_flux": "γ P_f",
    "wheel_contact_temperature": "θ_w (patch)",
    "wheel_max_temperature": "max θ_w",
}


def _sweep_units(result):
    """The unit system of a sweep's scene, and the quantity of each swept field."""
    from brake_mol.sweeps.io import FIELD_QUANTITY, sweep_units

    return sweep_units(result), FIELD_QUANTITY


def _symbol(name: str) -> str:
    """A scene field's symbol in the paper (``p*`` for ``p_star``), or its name."""
    from brake_mol.scene.fields import FIELDS_BY_NAME

    spec = FIELDS_BY_NAME.get(name)
    symbol = getattr(spec, "symbol", "") if spec is not None else ""
    return symbol if symbol and symbol != "—" else name


def _field_text(name: str) -> str:
    """A swept field as an axis names it: ``p* (p_star)``, or the name alone."""
    symbol = _symbol(name)
    return name if symbol == name else f"{symbol} ({name})"


def _pstar(scene) -> str:
    return f"{scene.p_star:g}" if isinstance(scene.p_star, float) else "p*(t)"


def _label(sol: Solution) -> str:
    opts = sol.settings()
    return f"{sol.method} ({opts})" if opts else sol.method


def plot_sweep(result, path=None, label: str | None = None, ax=None):
    """T* against the swept parameter (Figs 9 and 10); failed points marked with x."""
    import numpy as np

    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(7, 4))
    system, fq = _sweep_units(result)
    xq = fq.get(result.param, "count")
    xs = system.convert(fq.get(result.param, "none"), result.values)
    ok = np.isfinite(result.stop_times)
    ax.plot(
        xs[ok],
        system.convert("time", result.stop_times[ok]),
        ".-",
        ms=3,
        lw=0.7,
        label=label or result.meta.get("method", ""),
    )
    bad = result.failed
    if bad.any():
        ax.plot(xs[bad], np.zeros(bad.sum()), "rx", label="failed")
    ax.set_xlabel(system.label(xq, _field_text(result.param)))
    ax.set_ylabel(system.label("time", "stopping time T*"))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    if own:
        ax.set_title(f"Stopping time T* against {_symbol(result.param)}", fontsize=10)
        _finish(fig, path, 110)
    return ax


def plot_sweep_map(result, path=None, ax=None, jumps: bool = True, max_lines: int = 12):
    """T* over a 2-D grid sweep (``sweep(scene, {a: [...], b: [...]})``) as a coloured map,
    failed points marked with x; with ``jumps`` the lines where the number of stick phases
    of the exact inclusion changes (the regime boundaries: contours at k + 1/2, labelled
    k|k+1) drawn in white, for the counts up to ``max_lines``."""
    import numpy as np

    if len(result.axes) != 2:
        raise ValueError(
            f"plot_sweep_map: a 2-D grid sweep is needed, this one has "
            f"{len(result.axes)} axis/axes ({result.param})"
        )
    (na, a), (nb, b) = result.axes.items()
    system, fq = _sweep_units(result)
    a, b = system.convert(fq.get(na, "none"), a), system.convert(fq.get(nb, "none"), b)
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(8, 4.8))
    T = np.where(np.isfinite(result.stop_times), result.stop_times, np.nan)
    T = system.convert("time", T)
    from matplotlib.colors import LogNorm

    ok = T[np.isfinite(T) & (T > 0)]
    norm = LogNorm(vmin=ok.min(), vmax=ok.max()) if ok.size and ok.min() > 0 else None
    mesh = ax.pcolormesh(a, b, T.T, shading="nearest", norm=norm, cmap="viridis")
    for lim, v in ((ax.set_xlim, a), (ax.set_ylim, b)):  # the cells' edges go half a cell
        if len(v) > 1:  # beyond the grid (ω0 down to −2 on a coarse grid): show the grid's range
            lim(float(np.min(v)), float(np.max(v)))
    plt.colorbar(mesh, ax=ax, label=system.label("time", "stopping time T*"))
    n_lines = 0
    K = result.stick_phases
    if jumps and K is not None and np.any(np.isfinite(K)) and min(len(a), len(b)) >= 2:
        top = int(min(np.nanmax(K), max_lines))
        levels = [k + 0.5 for k in range(int(np.nanmin(K)), top)]
        if levels:
            cs = ax.contour(
                a, b, np.ma.masked_invalid(K).T, levels=levels, colors="w", linewidths=0.7
            )
            ax.clabel(cs, fmt=lambda v: f"{v - 0.5:.0f}|{v + 0.5:.0f}", fontsize=6)
            n_lines = len(levels)
    bad = result.failed
    if bad.any():
        ii, jj = np.nonzero(bad)
        ax.plot(a[ii], b[jj], "rx", ms=4, label="failed")
        ax.legend(fontsize=8)
    ax.set_xlabel(system.label(fq.get(na, "count"), _field_text(na)))
    ax.set_ylabel(system.label(fq.get(nb, "count"), _field_text(nb)))
    ax.set_title(
        f"Stopping time T* over {_symbol(na)} × {_symbol(nb)}"
        + (" — white: where the number of stick phases changes (k|k+1)" if n_lines else ""),
        fontsize=9,
    )
    if own:
        _finish(fig, path, 120)
    return ax


def plot_wheel_face(sol: Solution, path=None, times=None):
    """The wheel's contact face x = 0 in the lab frame at the snapshot times (the hot track
    painted by the patch), one panel per time."""
    import numpy as np

    W = sol.wheel
    if W is None or W.model != "field" or not W.snapshots:
        raise ValueError("plot_wheel_face needs wheel_model='field' with snapshots")
    mesh = W.mesh
    idx = (
        range(len(W.snapshots))
        if times is None
        else [int(np.argmin(np.abs(W.snapshot_t - t))) for t in times]
    )
    idx = list(idx)
    from brake_mol.solution.units import units_of

    u = units_of(sol.scene)
    fig, axes = plt.subplots(
        1, len(idx), figsize=(4.2 * len(idx), 4), squeeze=False, subplot_kw={"projection": "polar"}
    )
    for ax, i in zip(axes.flat, idx):
        t = W.snapshot_t[i]
        angle = float(np.interp(t, W.t, W.angles))
        face = W.snapshots[i]
        phi = np.concatenate([mesh.phi, [2 * np.pi]]) - angle  # material → lab
        r = mesh.r
        data = u.convert("wheel_temperature", np.concatenate([face, face[:, :1]], axis=1))
        pc = ax.pcolormesh(phi, r, data, shading="gouraud", cmap="inferno")
        ax.set_title(u.label("time", f"t = {float(u.convert('time', t)):.3g}"), fontsize=9)
        ax.set_yticklabels([])
        ax.tick_params(axis="x", pad=1, labelsize=8)  # the angle labels stay inside the panel
        fig.colorbar(pc, ax=ax, shrink=0.7, pad=0.12, label=u.label("wheel_temperature", "θ_w"))
    fig.suptitle(u.label("wheel_temperature", "wheel contact face (lab frame): θ_w"), fontsize=10)
    fig.tight_layout()
    if path is not None:
        _save(fig, path, 100)
        plt.close(fig)
    return fig


def plot_wheel_track(sol: Solution, path=None, radius: float | None = None):
    """The hot track: θ_w along the circle r = h of the contact face against the lab angle
    at the snapshot times (the patch sits at 90°), and the temperature under the patch, the
    peak temperature and the heat stored against time."""
    import numpy as np

    W = sol.wheel
    if W is None or W.model != "field" or not W.snapshots:
        raise ValueError("plot_wheel_track needs wheel_model='field' with snapshots")
    from brake_mol.solution.units import units_of

    u = units_of(sol.scene)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    for i, t in enumerate(W.snapshot_t):
        lab, ring = W.track(i, radius)
        tt = float(u.convert("time", t))
        a1.plot(np.degrees(lab), u.convert("wheel_temperature", ring), lw=1, label=f"t = {tt:.3g}")
    a1.axvline(90.0, color="k", lw=0.6, ls=":")
    a1.set_xlabel("lab angle on r = h [deg] (patch at 90°, wheel turning to smaller angles)")
    a1.set_ylabel(u.label("wheel_temperature", "θ_w on the contact face"))
    a1.set_xlim(0, 360)
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    tw = u.convert("time", W.t)
    a2.plot(tw, u.convert("wheel_temperature", W.max_temperature), lw=1, label="peak θ_w")
    a2.plot(
        tw, u.convert("wheel_temperature", W.contact_temperature), lw=1, label="θ_w under the patch"
    )
    from matplotlib.ticker import MaxNLocator

    a2.xaxis.set_major_locator(MaxNLocator(6))  # a short run's 0.0025 steps ran together
    a2.set_xlabel(u.label("time", "t"))
    a2.set_ylabel(u.label("wheel_temperature", "θ_w"))
    a3 = a2.twinx()
    a3.plot(tw, u.convert("wheel_heat", W.heat), "g--", lw=1, label="heat stored")
    a3.set_ylabel(u.label("wheel_heat", "heat stored ∫(θ_w − θ_w0) dV"), color="g")
    a2.legend(fontsize=8, loc="upper left")
    a2.grid(alpha=0.3)
    fig.suptitle(f"wheel track ({W.stats.get('coupling', '')} coupling)", fontsize=10)
    fig.tight_layout()
    if path is not None:
        _save(fig, path, 100)
        plt.close(fig)
    return fig


def plot_stability_map(smap, path=None, ax=None, modes: int = 3):
    """A squeal-propensity chart (:func:`brake_mol.stability_map`): the growth rates of the
    ``modes`` lowest modes against the wheel speed (against t for a Solution's map), the
    unstable side shaded, the thresholds marked."""
    import numpy as np

    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(7, 4))
    si = smap.units == "SI"
    run = smap.t is not None
    x = smap.t if run else smap.omega
    for j in range(min(modes, smap.growth_rates.shape[1])):
        f = np.nanmedian(smap.frequencies[:, j])
        ax.plot(x, smap.growth_rates[:, j], lw=1.0,
                label=f"mode {j + 1} ({f:.4g} {'Hz' if si else 'cycles per unit time'})")  # fmt: skip
    ax.axhline(0.0, color="k", lw=0.6)
    top = np.nanmax(smap.growth_rates[:, :modes])
    if top > 0:
        ax.axhspan(
            0.0, 1.1 * top, color="tab:red", alpha=0.08, label="unstable: the vibration grows"
        )
    for th in smap.thresholds:
        xc = th["t"] if run else th["omega"]
        ax.axvline(xc, color="tab:red", ls="--", lw=0.8)
        ax.annotate(f"becomes {th['becomes']}\nω = {th['omega']:.4g}", (xc, 0.0),
                    textcoords="offset points", xytext=(4, 6), fontsize=7, color="tab:red")  # fmt: skip
    rate = "growth rate Re s [1/s]" if si else "growth rate Re s [scaled]"
    ax.set_ylabel(rate)
    if run:
        ax.set_xlabel("time t [s]" if si else "time t [scaled]")
    else:
        ax.set_xlabel("wheel speed ω [rad/s]" if si else "wheel speed ω [scaled]")
        ax.invert_xaxis()  # the braking runs from right to left: ω falls
    # the first mode's rates near 0 linear, the faster-decaying modes' on a log scale
    lin = float(np.nanmax(np.abs(smap.growth_rates[:, 0]))) or 1.0
    ax.set_yscale("symlog", linthresh=lin, linscale=2.5)  # room for the ticks about 0
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    if own:
        ax.set_title(
            "Stability of steady sliding (complex eigenvalues of the linearised beam)"
            + (" along the run" if run else ""),
            fontsize=10,
        )
        _finish(fig, path, 110)
    return ax
