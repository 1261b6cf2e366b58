"""The derivatives of a scene's answers with their errors (:func:`brake_mol.sensitivities`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from brake_mol.errors import SceneError

__all__ = ["Sensitivities"]


def per_unit(unit: str, parameter_unit: str) -> str:
    """The unit of d output / d parameter: ``s/N``, ``K/(kg*m**2)``, ``s`` (per a number)."""
    if unit == "scaled" and parameter_unit == "scaled":
        return ""
    if parameter_unit in ("", "1"):
        return unit
    p = f"({parameter_unit})" if any(c in parameter_unit for c in "*/") else parameter_unit
    return f"{unit}/{p}"


@dataclass(frozen=True)
class Sensitivities:
    """d output / d parameter of a scene's answers (:func:`brake_mol.sensitivities`).

    Attributes
    ----------
    outputs : tuple of str
        The outputs (rows): ``stop_time``, ``peak_tip_temperature``, ``wear``.
    wrt : tuple of str
        The parameters (columns): scene fields, or a physical scene's SI inputs.
    values, value_errors : dict
        Each output in the scene's units (SI for a physical scene: a temperature absolute, in
        K) and its error (the tolerance part: the run at rtol/10 against the run at rtol).
    matrix, errors : ndarray, shape (len(outputs), len(wrt))
        The derivatives in the scene's units per unit of each parameter, and their errors
        (the tolerance part: the two runs' difference; the parameter differences' own error,
        ~1e-10 relative, is below it).
    parameter_values : dict
        θ_k of each parameter, in its own units (SI for a physical input).
    parameter_units, output_units : dict
        The units ("scaled" on a scaled scene).
    model : str
        The beam model solved (``"quasi-static"``, ``"modal"`` or ``"full"``) and
        ``model_reason`` why.
    note : str
        What the run differs in from a plain simulation (a wheel that did not stop), or "".
    stats : dict
        Steps, residual evaluations, unknowns, wall times of the run(s); with the exact
        inclusion ``switches`` and ``stick_phases``.
    """

    outputs: tuple[str, ...]
    wrt: tuple[str, ...]
    values: dict[str, float]
    value_errors: dict[str, float]
    matrix: np.ndarray
    errors: np.ndarray
    parameter_values: dict[str, float]
    parameter_units: dict[str, str]
    output_units: dict[str, str]
    offsets: dict[str, float]
    model: str = "full"
    model_reason: str = ""
    note: str = ""
    stats: dict[str, Any] = field(default_factory=dict)
    scene: Any = field(repr=False, default=None)

    # ------------------------------------------------------------------ lookup
    def _index(self, output: str, wrt: str) -> tuple[int, int]:
        if output not in self.outputs:
            raise SceneError(f"output {output!r} was not asked; the outputs are {self.outputs}")
        if wrt not in self.wrt:
            raise SceneError(f"wrt {wrt!r} was not asked; the parameters are {self.wrt}")
        return self.outputs.index(output), self.wrt.index(wrt)

    def derivative(self, output: str, wrt: str) -> float:
        """d output / d wrt in the scene's units per unit of the parameter."""
        i, j = self._index(output, wrt)
        return float(self.matrix[i, j])

    def error(self, output: str, wrt: str) -> float:
        """The error of :meth:`derivative` (its tolerance part)."""
        i, j = self._index(output, wrt)
        return float(self.errors[i, j])

    def elasticity(self, output: str, wrt: str) -> float:
        """∂ln y/∂ln θ: the % change of the output per +1 % of the parameter (a temperature's
        rise above the reference, not its absolute value; NaN at θ = 0 or y = 0)."""
        i, j = self._index(output, wrt)
        y = self.values[output] - self.offsets[output]
        th = self.parameter_values[wrt]
        if y == 0.0 or th == 0.0 or not math.isfinite(y):
            return math.nan
        return float(self.matrix[i, j] * th / y)

    def elasticity_error(self, output: str, wrt: str) -> float:
        """The error of :meth:`elasticity` (the derivative's and the value's, first order)."""
        i, j = self._index(output, wrt)
        y = self.values[output] - self.offsets[output]
        th = self.parameter_values[wrt]
        if y == 0.0 or th == 0.0 or not math.isfinite(y):
            return math.nan
        e = self.elasticity(output, wrt)
        return float(abs(th / y) * self.errors[i, j] + abs(e) * self.value_errors[output] / abs(y))

    def delta_method(self, std: dict[str, float]) -> dict[str, float]:
        """First-order (delta-method) standard deviation of each output for independent
        parameter spreads ``std`` {wrt: σ in the parameter's units}: √Σ (∂y/∂θ_k σ_k)²."""
        unknown = [k for k in std if k not in self.wrt]
        if unknown:
            raise SceneError(f"std: {unknown[0]!r} is not among the parameters {self.wrt}")
        out = {}
        for i, o in enumerate(self.outputs):
            acc = 0.0
            for k, s in std.items():
                s = float(s)
                if not (s >= 0.0 and math.isfinite(s)):
                    raise SceneError(f"std: {k} = {s!r} must be finite and >= 0")
                acc += (self.matrix[i, self.wrt.index(k)] * s) ** 2
            out[o] = math.sqrt(acc)
        return out

    # ------------------------------------------------------------------ tables
    def rows(self) -> list[dict[str, Any]]:
        """One dict per (output, parameter): values, derivative, error, elasticity, units."""
        out = []
        for i, o in enumerate(self.outputs):
            for j, w in enumerate(self.wrt):
                out.append(
                    dict(
                        output=o,
                        wrt=w,
                        value=self.values[o],
                        value_error=self.value_errors[o],
                        output_unit=self.output_units[o],
                        derivative_unit=per_unit(self.output_units[o], self.parameter_units[w]),
                        parameter=self.parameter_values[w],
                        parameter_unit=self.parameter_units[w],
                        derivative=float(self.matrix[i, j]),
                        error=float(self.errors[i, j]),
                        elasticity=self.elasticity(o, w),
                        elasticity_error=self.elasticity_error(o, w),
                    )
                )
        return out

    def to_frame(self):
        """The :meth:`rows` as a pandas DataFrame (pandas comes with ``brake-mol[dask]``)."""
        from brake_mol.extras import need_extra

        pd = need_extra("Sensitivities.to_frame", "pandas")
        return pd.DataFrame(self.rows())

    def to_xarray(self):
        """An :class:`xarray.Dataset` with dims (output, wrt): derivative, error, elasticity."""
        from brake_mol.extras import need_extra

        xr = need_extra("Sensitivities.to_xarray", "xarray")
        el = np.array([[self.elasticity(o, w) for w in self.wrt] for o in self.outputs])
        return xr.Dataset(
            {
                "derivative": (("output", "wrt"), self.matrix),
                "error": (("output", "wrt"), self.errors),
                "elasticity": (("output", "wrt"), el),
                "value": ("output", [self.values[o] for o in self.outputs]),
                "value_error": ("output", [self.value_errors[o] for o in self.outputs]),
                "parameter": ("wrt", [self.parameter_values[w] for w in self.wrt]),
            },
            coords={"output": list(self.outputs), "wrt": list(self.wrt)},
            attrs={
                "title": "brake_mol sensitivities",
                "model": self.model,
                "output_units": ",".join(self.output_units[o] for o in self.outputs),
                "parameter_units": ",".join(self.parameter_units[w] for w in self.wrt),
            },
        )

    def summary(self) -> str:
        """The table an engineer reads: each output with its error, then per parameter the
        derivative ± error and the elasticity (% per +1 %)."""
        from brake_mol.solution.digits import format_with_error as fe

        head = f"sensitivities ({self.model} beam: {self.model_reason})"
        lines = [
            head,
            "  (± the tolerance part; the mesh's and the beam model's are bm.error_bars')",
        ]
        if self.note:
            lines.append(f"  note: {self.note}")
        for i, o in enumerate(self.outputs):
            unit = self.output_units[o]
            u = "" if unit == "scaled" else f" {unit}"
            lines.append(f"  {o} = {fe(self.values[o], self.value_errors[o])}{u}")
            for j, w in enumerate(self.wrt):
                per = per_unit(unit, self.parameter_units[w])
                per = f" {per}" if per else ""
                el = self.elasticity(o, w)
                el_text = (
                    "      n/a"
                    if not math.isfinite(el)
                    else f"{fe(el, self.elasticity_error(o, w))} %/%"
                )
                lines.append(
                    f"    d/d {w:<14} {fe(self.matrix[i, j], self.errors[i, j])}{per}"
                    f"   elasticity {el_text}"
                )
        st = self.stats
        if st:
            through = ""
            if st.get("switches"):
                through = (
                    f", through {st['switches']} stick/slip switches "
                    f"({st.get('stick_phases', 0)} stick phases)"
                )
            lines.append(
                f"  {st.get('runs', 1)} run(s) of {st.get('unknowns', '?')} unknowns, "
                f"{st.get('steps', '?')} steps{through}, {st.get('wall_time', 0.0):.2f} s"
            )
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()
