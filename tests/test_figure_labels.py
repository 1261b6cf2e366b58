"""Every figure the README shows labels each axis with its quantity and unit (issue 23):
"[scaled]" for a scaled scene, SI units for a physical one."""

import re

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

import brake_mol as bm  # noqa: E402
from brake_mol.plotting import (  # noqa: E402
    plot_solution,
    plot_sweep,
    plot_sweep_map,
    plot_wheel_face,
    plot_wheel_track,
)

UNIT = re.compile(r"\[[^\]]+\]")


def _axes_labelled(fig, what, close=True):
    from brake_mol.figure_checks import figure_problems

    assert not figure_problems(fig), (what, figure_problems(fig))  # title, labels, legible ticks
    for ax in fig.axes:
        if not ax.get_visible() or ax.name == "polar" or ax.get_label() == "<colorbar>":
            continue
        x, y = ax.get_xlabel(), ax.get_ylabel()  # a twin axis: its own y label only
        assert x or y, what
        for label in (x, y):
            if label:
                assert UNIT.search(label), (what, label)
    if close:
        plt.close(fig)


def test_every_readme_figure_has_units_on_its_axes(tmp_path, monkeypatch):
    s = bm.Scene.paper_example(1).replace(n_elements=10, t_end=0.1)
    sol = bm.simulate(s)
    _axes_labelled(plot_solution(sol), "run --plot")
    sw = bm.sweep(bm.Scene.paper_example(3), "p_star", [100.0, 300.0], progress=False)
    ax = plot_sweep(sw)
    # a sweep names its field by the paper's symbol and says what the figure is (issue 25)
    assert ax.get_xlabel().startswith("p* (p_star)") and "against p*" in ax.get_title()
    _axes_labelled(ax.figure, "sweep --plot")
    grid = bm.sweep(
        bm.Scene.paper_example(3), {"p_star": [100.0, 300.0], "omega0": [5.0, 10.0]}, progress=False
    )
    ax = plot_sweep_map(grid)
    assert "p*" in ax.get_title() and "ω0" in ax.get_title() and "(omega0)" in ax.get_ylabel()
    _axes_labelled(ax.figure, "sweep map --plot")
    w = bm.simulate(s.replace(wheel_model="field", t_end=0.02), wheel_snapshots=[0.01, 0.02])
    _axes_labelled(plot_wheel_track(w), "wheel track")
    face = plot_wheel_face(w)  # its colour bars say what the colours are, with the unit
    bars = [ax for ax in face.axes if ax.get_label() == "<colorbar>"]
    assert bars and all(UNIT.search(ax.get_ylabel()) for ax in bars), [a.get_ylabel() for a in bars]
    plt.close(face)
    data = bm.Measurements(sol.t[1:], sigma=0.01, omega=sol.omega[1:])
    res = bm.identify(s, data, fit={"lambda1": (0.1, 1.0)}, optimize=False)
    closed = []
    close = plt.close

    def spy(fig=None):  # plot_fit closes its figure after writing it: look before
        if fig is not None and hasattr(fig, "axes"):
            closed.append(fig)
            _axes_labelled(fig, "identify --plot", close=False)
        return close(fig)

    monkeypatch.setattr(plt, "close", spy)
    res.plot_fit(tmp_path / "fit.png")
    assert closed


def test_a_physical_run_is_plotted_in_si():
    pytest.importorskip("pint")
    from test_physical_units import BRAKE

    s = bm.Scene.from_physical(**BRAKE, n_elements=10).replace(t_end=20.0)
    fig = plot_solution(bm.simulate(s))
    labels = [ax.get_xlabel() for ax in fig.axes] + [ax.get_ylabel() for ax in fig.axes]
    assert "t [s]" in labels and "ω [rad/s]" in labels and "θ(0, t) [K]" in labels
    assert "u(0, t) [m]" in labels
    plt.close(fig)
