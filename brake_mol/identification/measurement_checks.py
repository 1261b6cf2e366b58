"""The checks of measured series (times, values, σ) and the built-in example data."""

from __future__ import annotations

from typing import Any

import numpy as np

from brake_mol.errors import SceneError
from brake_mol.scene.fields import show, suggest
from brake_mol.solution.schema import MEASURABLE


def _unknown(name: str, where: str) -> SceneError:
    hint = suggest(name, list(MEASURABLE))
    return SceneError(
        f"{where}: unknown series {show(name)}"
        + (hint or f"; measured series are: {', '.join(MEASURABLE)}")
    )


def _array(values: Any, what: str) -> np.ndarray:
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise SceneError(f"{what}: must be a sequence of numbers, got {show(values)}") from None
    if a.ndim != 1:
        raise SceneError(f"{what}: must be one-dimensional, got shape {a.shape}")
    return a


def _first_bad(a: np.ndarray) -> str:
    k = int(np.flatnonzero(~np.isfinite(a))[0])
    return f"{a[k]!r} at row {k + 1}"


#: Built-in synthetic measurements (:meth:`Measurements.example`): the paper's Example 1
#: with these changes, run on 40 elements with the exact stick–slip inclusion at rtol 1e-10,
#: sampled on ``times`` with Gaussian noise (σ recorded), ``numpy.random.default_rng(0)``.
EXAMPLES: dict[str, dict] = {
    "example1-omega": {
        "changes": {"t_end": 2.0},
        "series": {"omega": 0.01},
        "times": (0.025, 2.0, 80),
        "meaning": "a braking run: ω every 0.025 s over 2 s, σ 0.01",
    },
    "example1-pin": {
        "changes": {"t_end": 1.0, "omega_prescribed": 5.0},
        "series": {"friction_force": 0.5, "wear": 5e-5},
        "times": (0.0125, 1.0, 80),
        "meaning": "a pin-on-disc test (ω held at 5): friction force σ 0.5 and wear σ 5e-5 "
        "every 0.0125 s over 1 s",
    },
}


def _is_float(x: str) -> bool:
    try:
        float(x)
        return True
    except ValueError:
        return False


def csv_text(m: Any, fmt: int) -> str:
    """:meth:`Measurements.to_csv`'s text: the header lines (what, the format ``fmt``), then
    ``t``, each series and its ``sigma_<series>`` when given, 17 significant digits."""
    import io

    cols, data = ["t"], [m.t]
    for name, v in m.series.items():
        cols.append(name)
        data.append(v)
        if name in m.sigma:
            cols.append(f"sigma_{name}")
            data.append(m.sigma[name])
    buf = io.StringIO()
    buf.write(f"# brake_mol measurements: {len(m)} times, series {', '.join(m.series)}\n")
    buf.write(f"# format: {fmt}\n")
    np.savetxt(
        buf, np.column_stack(data), delimiter=",", header=",".join(cols), comments="", fmt="%.17g"
    )
    return buf.getvalue()


def check_file_format(lines: list[tuple[int, str]], where: str, supported: int) -> None:
    """A measurements file of :meth:`Measurements.to_csv` of a newer format: refused in one
    line (a lab's CSV has no such header and is read as it is)."""
    if not any(line.startswith("# brake_mol measurements") for _, line in lines[:1]):
        return
    from brake_mol.paths import check_format

    fmt = next((ln[len("# format:") :] for _, ln in lines if ln.startswith("# format:")), None)
    check_format(where, "measurements file", fmt, supported)
