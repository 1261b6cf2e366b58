"""What a figure must have to explain itself (issue 25): a title, labelled axes, labelled
colour bars, and tick labels that do not overlap at the saved size.

>>> from brake_mol.figure_checks import figure_problems
>>> figure_problems(fig)          # [] for a legible figure, else one line per defect

The checks draw the figure (on its own canvas) and compare the tick labels' boxes on the
screen, so they see what a reader sees at the figure's size and dpi.
"""

from __future__ import annotations

__all__ = ["figure_problems"]


def _title(fig) -> str:
    sup = getattr(fig, "_suptitle", None)
    if sup is not None and sup.get_text().strip():
        return sup.get_text()
    return " ".join(ax.get_title() for ax in fig.axes if ax.get_visible()).strip()


def _overlaps(boxes: list, along: int) -> bool:
    """Whether any two boxes overlap (x0, y0, x1, y1), sorted along x (0) or y (1)."""
    boxes = sorted(boxes, key=lambda b: b[along])
    for a, b in zip(boxes, boxes[1:]):
        cross = b[1 - along] < a[3 - along] and a[1 - along] < b[3 - along]
        if cross and b[along] < a[along + 2] - 0.5:
            return True
    return False


def _tick_boxes(axis, renderer) -> list[tuple[float, float, float, float]]:
    """The screen boxes of the tick labels the axis draws (those inside its view)."""
    lo, hi = sorted(axis.get_view_interval())
    span = hi - lo
    out = []
    for tick in axis.get_major_ticks() + axis.get_minor_ticks():
        loc = tick.get_loc()
        if loc is None or not (lo - 1e-9 * span <= loc <= hi + 1e-9 * span):
            continue
        for lab in (tick.label1, tick.label2):
            if lab.get_visible() and lab.get_text().strip() and tick.get_visible():
                e = lab.get_window_extent(renderer)
                if e.width > 0 and e.height > 0:
                    out.append((e.x0, e.y0, e.x1, e.y1))
    return out


def figure_problems(fig) -> list[str]:
    """The defects of ``fig`` a reader would trip over, one line each ([] if none):

    * no title (neither a suptitle nor an axes title), or a suptitle over an axes title;
    * an axes (not polar, not a colour bar) without an x or a y label;
    * a colour bar without a label;
    * tick labels of one axis that overlap at the saved size.
    """
    problems = []
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    if not _title(fig):
        problems.append("no title (suptitle or axes title)")
    sup = getattr(fig, "_suptitle", None)
    if sup is not None and sup.get_text().strip():
        s = sup.get_window_extent(renderer)
        for ax in fig.axes:
            t = ax.title.get_window_extent(renderer) if ax.get_title() else None
            if t is not None and s.overlaps(t):
                problems.append(f"the suptitle overlaps the title {ax.get_title()!r}")
    for k, ax in enumerate(fig.axes):
        if not ax.get_visible():
            continue
        name = ax.get_title() or f"axes {k}"
        if ax.get_label() == "<colorbar>":
            if not (ax.get_ylabel() or ax.get_xlabel()):
                problems.append(f"{name}: a colour bar without a label")
            continue
        if ax.name != "polar":
            for axis_name, axis, label in (
                ("x", ax.xaxis, ax.get_xlabel()),
                ("y", ax.yaxis, ax.get_ylabel()),
            ):
                shown = axis.get_visible() and any(t.get_text() for t in axis.get_ticklabels())
                if shown and not label:  # a twin axis hides the axis it shares
                    problems.append(f"{name}: no {axis_name} label")
        for axis_name, axis, along in (("x", ax.xaxis, 0), ("y", ax.yaxis, 1)):
            if axis.get_visible() and _overlaps(_tick_boxes(axis, renderer), along):
                problems.append(f"{name}: {axis_name} tick labels overlap")
    return problems
