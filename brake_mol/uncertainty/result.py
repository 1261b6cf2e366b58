"""The result of a propagation: the drawn inputs, the outputs per point, and their statistics
(:func:`brake_mol.propagate`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Propagation"]

#: The probabilities of the intervals reported: 68 % and 95 %, central.
LEVELS = (0.68, 0.95)


@dataclass
class Propagation:
    """Outputs of a scene over samples of its uncertain inputs.

    Attributes
    ----------
    names : tuple of str
        The varied scene fields, in the order of the columns of ``inputs``.
    inputs : ndarray, shape (n, k)
        The drawn values.
    outputs : dict of ndarray
        Each output (:data:`brake_mol.uncertainty.inputs.OUTPUTS`) per point; NaN where the
        point failed, ``inf`` for a T* the wheel did not reach.
    failures : list of str
        The failure of each point ('' where it ran).
    wall_times : ndarray
    meta : dict
        ``method``, ``options``, ``sampling``, ``seed``, ``n``, ``inputs`` (each
        distribution as text), ``fingerprint``, ``out``, ``computed`` and ``from_file``
        (points of this call and of the file), ``wall_time``, ``engine``, ``workers``.
    """

    names: tuple[str, ...]
    inputs: np.ndarray
    outputs: dict[str, np.ndarray]
    failures: list[str]
    wall_times: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def failed(self) -> np.ndarray:
        return np.array([bool(f) for f in self.failures], dtype=bool)

    def stats(self, name: str) -> dict[str, float]:
        """Mean, standard deviation, the standard error of the mean, the median and the
        central 68 % and 95 % intervals of output ``name`` over the points that ran (a T*
        of ``inf`` counts: the quantiles say so, the mean is then inf)."""
        v = np.asarray(self.outputs[name], dtype=float)
        ok = v[~np.isnan(v)]
        out = {"n": int(ok.size), "failed": int(v.size - ok.size)}
        if not ok.size:
            return dict(out, mean=math.nan, std=math.nan, sem=math.nan, median=math.nan)
        finite = ok[np.isfinite(ok)]
        out["not_stopped"] = int(ok.size - finite.size)
        out["mean"] = float(np.mean(ok)) if finite.size == ok.size else math.inf
        out["std"] = float(np.std(finite, ddof=1)) if finite.size > 1 else math.nan
        out["sem"] = out["std"] / math.sqrt(finite.size) if finite.size > 1 else math.nan
        out["median"] = float(np.quantile(ok, 0.5))
        for p in LEVELS:
            lo, hi = np.quantile(ok, [(1 - p) / 2, (1 + p) / 2])
            out[f"{round(100 * p)}%"] = (float(lo), float(hi))
        return out

    def summary(self) -> str:
        """A few lines: the inputs, and each output's median with its intervals."""
        lines = [
            f"propagation: {self.inputs.shape[0]} points ({self.meta.get('sampling', '')}, seed "
            f"{self.meta.get('seed', '')}), {int(self.failed.sum())} failed, "
            f"{self.meta.get('computed', 0)} computed in {self.meta.get('wall_time', 0.0):.1f} s"
        ]
        for n, d in zip(self.names, self.meta.get("inputs", [""] * len(self.names))):
            lines.append(f"  input  {n} ~ {d}")
        for o in self.outputs:
            s = self.stats(o)
            if not s["n"]:
                lines.append(f"  output {o}: every point failed")
                continue
            i68, i95 = s.get("68%"), s.get("95%")
            lines.append(
                f"  output {o}: median {s['median']:.4g}, 68 % [{i68[0]:.4g}, {i68[1]:.4g}], "
                f"95 % [{i95[0]:.4g}, {i95[1]:.4g}], mean {s['mean']:.4g} ± {s['sem']:.2g} "
                f"(sampling error)"
                + (f"; {s['not_stopped']} did not stop" if s.get("not_stopped") else "")
            )
        return "\n".join(lines)

    def to_xarray(self):
        """An :class:`xarray.Dataset` with dim ``sample``: the inputs, the outputs, the
        failures and wall times (``pip install 'brake-mol[dask]'`` for xarray)."""
        from brake_mol.extras import need_extra

        xr = need_extra("Propagation.to_xarray", "xarray")
        data = {n: ("sample", self.inputs[:, j]) for j, n in enumerate(self.names)}
        for o, v in self.outputs.items():
            data[o.replace(":", "_").replace("@", "_at_")] = ("sample", np.asarray(v, float))
        data["failure"] = ("sample", np.asarray(self.failures, dtype=object).astype(str))
        data["wall_time"] = ("sample", np.asarray(self.wall_times, float))
        attrs = {
            "title": "brake_mol propagation",
            "outputs": ",".join(self.outputs),
            "inputs": "; ".join(
                f"{n} ~ {d}" for n, d in zip(self.names, self.meta.get("inputs", []))
            ),
            "sampling": str(self.meta.get("sampling", "")),
            "seed": int(self.meta.get("seed", 0)),
            "fingerprint": str(self.meta.get("fingerprint", "")),
        }
        return xr.Dataset(data, coords={"sample": np.arange(self.inputs.shape[0])}, attrs=attrs)

    def plot(self, path=None, name: str | None = None):
        """A histogram of output ``name`` (default: the first) with its median and its 68 %
        and 95 % intervals."""
        import matplotlib.pyplot as plt

        from brake_mol.plotting import _finish

        name = name or next(iter(self.outputs))
        v = np.asarray(self.outputs[name], float)
        v = v[np.isfinite(v)]
        s = self.stats(name)
        fig, ax = plt.subplots(figsize=(7, 4))
        ax.hist(v, bins=max(10, min(60, int(np.sqrt(v.size)) * 2)), color="C0", alpha=0.7)
        for p, ls in (("68%", "--"), ("95%", ":")):
            if p in s:
                for x in s[p]:
                    ax.axvline(x, color="k", ls=ls, lw=0.9)
        ax.axvline(s["median"], color="C3", lw=1.2, label=f"median {s['median']:.4g}")
        ax.plot([], [], "k--", lw=0.9, label="68 % interval")
        ax.plot([], [], "k:", lw=0.9, label="95 % interval")
        ax.set_xlabel(f"{name} [scaled]")
        ax.set_ylabel("points")
        ax.set_title(
            f"{name} over {v.size} points of " + ", ".join(self.names) + " (propagated)", fontsize=9
        )
        ax.legend(fontsize=8)
        _finish(fig, path, 110)
        return fig
