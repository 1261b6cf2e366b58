"""Global sensitivity (issue 26): first- and total-order Sobol indices of the outputs with
their confidence intervals, by Saltelli's design and estimators (SALib, the well-kept library
for them: ``pip install 'brake-mol[uncertainty]'``).

>>> res = bm.sensitivity(bm.Scene.paper_example(3), {"p_star": (100, 300),
...                      "lambda1": (0.3, 0.5), "omega0": (5, 15)}, n=256)
>>> print(res.summary())          # S1 and ST per input, ± their 95 % confidence
>>> res.plot("sobol.png")

Each input is a range (uniform) or a frozen scipy.stats distribution; the inputs are
independent (Sobol indices are defined for independent inputs: a joint normal is refused).
The design has ``n (k + 2)`` points for ``k`` inputs, run like a propagation
(:func:`brake_mol.uncertainty.propagate.run_points`: local processes or Dask, ``out=`` to
keep and resume them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from brake_mol.errors import SceneError
from brake_mol.uncertainty.result import Propagation

__all__ = ["sensitivity", "Sensitivity"]


@dataclass
class Sensitivity:
    """Sobol indices of each output.

    Attributes
    ----------
    names : tuple of str
        The inputs.
    indices : dict
        output -> {"S1", "S1_conf", "ST", "ST_conf"}: arrays over ``names`` (the conf
        entries: half-widths of the ``conf_level`` bootstrap intervals).
    runs : Propagation
        The design's points and outputs.
    meta : dict
    """

    names: tuple[str, ...]
    indices: dict[str, dict[str, np.ndarray]]
    runs: Propagation
    meta: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> str:
        level = self.meta.get("conf_level", 0.95)
        lines = [
            f"sensitivity: {len(self.runs.failures)} runs (Saltelli, N = {self.meta.get('N')}), "
            f"Sobol indices ± their {100 * level:.0f} % confidence"
        ]
        for o, d in self.indices.items():
            lines.append(f"  {o}:")
            for j, nm in enumerate(self.names):
                lines.append(
                    f"    {nm:<12} first order S1 = {d['S1'][j]:.3f} ± {d['S1_conf'][j]:.3f}   "
                    f"total ST = {d['ST'][j]:.3f} ± {d['ST_conf'][j]:.3f}"
                )
        return "\n".join(lines)

    def plot(self, path=None, output: str | None = None):
        """Bars of S1 and ST per input with their confidence intervals."""
        import matplotlib.pyplot as plt

        from brake_mol.plotting import _finish

        output = output or next(iter(self.indices))
        d = self.indices[output]
        x = np.arange(len(self.names))
        fig, ax = plt.subplots(figsize=(1.6 * len(self.names) + 3, 4))
        ax.bar(x - 0.18, d["S1"], 0.36, yerr=d["S1_conf"], capsize=3, label="first order S1")
        ax.bar(x + 0.18, d["ST"], 0.36, yerr=d["ST_conf"], capsize=3, label="total order ST")
        ax.set_xticks(x, self.names)
        ax.set_xlabel("input (scene field)")
        ax.set_ylabel("Sobol index [1]")
        ax.set_ylim(min(0.0, float(np.min(d["S1"] - d["S1_conf"]))) - 0.02, 1.05)
        ax.axhline(0, color="k", lw=0.6)
        ax.set_title(
            f"Which inputs decide {output}: Sobol indices (N = {self.meta.get('N')}, "
            f"{100 * self.meta.get('conf_level', 0.95):.0f} % confidence)",
            fontsize=9,
        )
        ax.legend(fontsize=8)
        _finish(fig, path, 110)
        return fig


def _distribution(name: str, spec: Any):
    from scipy import stats

    if isinstance(spec, (tuple, list)) and len(spec) == 2 and not isinstance(spec[0], str):
        lo, hi = (float(v) for v in spec)
        if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
            raise SceneError(f"inputs: {name} = {tuple(spec)!r}: a range (lo, hi) with lo < hi")
        return stats.uniform(lo, hi - lo)
    from brake_mol.uncertainty.inputs import is_joint

    if is_joint(spec):  # multivariate_normal(...)
        raise SceneError(
            f"inputs: {name}: Sobol indices need independent inputs (a joint distribution "
            "is refused; give each field its own)"
        )
    return spec


def sensitivity(
    scene,
    inputs: dict,
    outputs=("stop_time",),
    *,
    n: int = 256,
    seed: int = 0,
    method: str = "ida",
    engine: str = "local",
    workers: int = 1,
    scheduler: Any = None,
    out=None,
    on_mismatch: str = "error",
    conf_level: float = 0.95,
    resamples: int = 200,
    progress: bool = True,
    **options: Any,
) -> Sensitivity:
    """First- and total-order Sobol indices of ``outputs`` over ``inputs``.

    Parameters
    ----------
    scene : Scene
    inputs : dict
        ``{field: (lo, hi)}`` (uniform) or ``{field: frozen scipy.stats distribution}``;
        independent.
    outputs : str or sequence of str
        As for :func:`brake_mol.propagate`. Every point must give a finite value (a failed
        run or a wheel that did not stop leaves the indices undefined: SceneError, with the
        points kept in ``out``).
    n : int
        N of Saltelli's design (a power of 2): ``n (k + 2)`` runs.
    conf_level, resamples
        The bootstrap confidence intervals of the indices.
    seed, method, engine, workers, scheduler, out, on_mismatch, **options
        As for :func:`brake_mol.propagate`.
    """
    from brake_mol.extras import need_extra
    from brake_mol.uncertainty.inputs import check_inputs, check_outputs
    from brake_mol.uncertainty.propagate import _description, check_points, run_points, setup_runs

    if not isinstance(inputs, dict) or not inputs:
        raise SceneError("inputs must be a non-empty dict {field: (lo, hi) or distribution}")
    dists = {k: _distribution(k, v) for k, v in inputs.items()}
    blocks = check_inputs(scene, dists)
    outputs = check_outputs(outputs)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2 or n & (n - 1):
        raise SceneError(f"n = {n!r}: must be a power of 2 >= 2 (Saltelli's Sobol design)")
    if not 0.5 <= conf_level < 1:
        raise SceneError(f"conf_level = {conf_level!r}: must be in [0.5, 1)")
    scene, options, workers = setup_runs(
        scene, method, outputs, options, seed, on_mismatch, workers
    )
    need_extra("bm.sensitivity (Sobol indices by SALib)", "SALib", "uncertainty")
    from SALib.analyze import sobol as sobol_analyze
    from SALib.sample import sobol as sobol_sample

    names = tuple(b.names[0] for b in blocks)
    k = len(names)
    problem = {"num_vars": k, "names": list(names), "bounds": [[0.0, 1.0]] * k}
    u = sobol_sample.sample(problem, int(n), calc_second_order=False, scramble=True, seed=seed)
    u = np.clip(u, 1e-15, 1 - 1e-15)
    pts = np.column_stack([b.from_uniform(u[:, [j]])[:, 0] for j, b in enumerate(blocks)])
    check_points(scene, names, pts, "sensitivity")
    desc = None
    if out is not None:
        desc = _description(
            scene, blocks, names, outputs, n, "saltelli-sobol", seed, method, options
        )
    runs = run_points(
        scene, names, pts, outputs, method, options, engine=engine, workers=workers,
        scheduler=scheduler, out=out, on_mismatch=on_mismatch, progress=progress,
        description=desc,
        meta={"sampling": "saltelli-sobol", "seed": int(seed), "inputs": [b.describe() for b in blocks]},
    )  # fmt: skip
    indices = {}
    for o in outputs:
        y = runs.outputs[o]
        bad = ~np.isfinite(y)
        if bad.any():
            first = next((f for f in runs.failures if f), "did not stop by t_end")
            raise SceneError(
                f"sensitivity: {int(bad.sum())} of {y.size} points have no finite {o} (first: "
                f"{first[:160]}): the indices need every point; narrow the ranges or raise "
                "t_end" + (f" ({out} keeps the points)" if out is not None else "")
            )
        si = sobol_analyze.analyze(
            problem, y, calc_second_order=False, num_resamples=resamples,
            conf_level=conf_level, seed=seed,
        )  # fmt: skip
        indices[o] = {key: np.asarray(si[key], float) for key in ("S1", "S1_conf", "ST", "ST_conf")}
    meta = {"N": int(n), "conf_level": conf_level, "resamples": resamples, "seed": int(seed)}
    return Sensitivity(names=names, indices=indices, runs=runs, meta=meta)
