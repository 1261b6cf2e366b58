"""The result of a sweep: :class:`SweepResult` (T* over a field or a grid, with failures and
error bars), built from a sweep's file rows (:func:`result_from_rows`) or read back from a
NetCDF or CSV file (:func:`load_sweep`)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from brake_mol.errors import SceneError
from brake_mol.extras import need_extra
from brake_mol.sweeps.file import file_columns, file_text, header_lines, read_sweep_file, swept

__all__ = ["SweepResult", "grid_points", "result_from_rows", "load_sweep"]


def grid_points(axes: Mapping[str, Any]) -> list[tuple[float, ...]]:
    """Every combination of the axes' values, in C order (the first axis slowest), as tuples
    of floats: the points of a grid sweep, its file's row order and its arrays' layout."""
    import itertools

    return [
        tuple(float(x) for x in pt)
        for pt in itertools.product(*(np.asarray(a, float).tolist() for a in axes.values()))
    ]


@dataclass
class SweepResult:
    """Stopping times over a parameter, or over a grid of several.

    Attributes
    ----------
    param : str
        The swept scene field; for a grid its fields as a comma list (``"p_star,omega0"``).
    values : ndarray
        Parameter values, in the order asked for; for a grid the points, shape
        ``shape + (k,)`` for k fields (``values[i, j] = (p_star_i, omega0_j)``).
    stop_times : ndarray
        T* per value (for a grid: one axis per field, in the order given): ``math.inf``
        where the wheel did not stop by t_end, NaN where the run failed.
    failures : list of str, or ndarray of str for a grid
        The failure message per value ('' where the run succeeded), as the file stores it
        (one line; ``,`` → ``;``, ``"`` → ``'``, ``#`` → ``No.``). ``errors`` is its old
        name, still read (not to be confused with ``stop_time_errors``, the error bars).
    wall_times : ndarray
        Seconds per point.
    meta : dict
        ``method``, ``options``, ``engine``, ``workers``, ``wall_time`` (s, this call),
        ``computed`` (points computed by this call), ``retried`` (of those, failed points of
        the file recomputed), ``from_file`` (points taken from ``out``), ``dropped_lines``
        (cut or malformed lines of ``out``), ``fingerprint`` and ``description``
        (:func:`sweep_fingerprint`, :func:`sweep_description`; None for a scene holding
        Python code), ``out`` (the file, or None), ``scene_toml`` (the scene, None if it
        holds code).
    stop_time_errors : ndarray or None
        With ``error_bars=True``: the error bar of each T*
        (:func:`~brake_mol.stopping_time_estimate`); NaN where the point failed.
    near_jump : ndarray of bool or None
        With ``error_bars=True``: the point sits at a jump of T* (its companions differ).
    stick_phases : ndarray or None
        The number of stick phases of each point's run with the exact inclusion (NaN for
        the regularised sign, a failed point or an error-bar estimate).
    axes : dict of ndarray
        The swept fields and their values, in order (one entry for a 1-D sweep).
    """

    param: str
    values: np.ndarray
    stop_times: np.ndarray
    failures: Any
    wall_times: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)
    stop_time_errors: np.ndarray | None = None
    near_jump: np.ndarray | None = None
    stick_phases: np.ndarray | None = None
    axes: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.axes:
            self.axes = {self.param: np.asarray(self.values, dtype=float)}

    @property
    def errors(self) -> Any:
        """The old name of :attr:`failures` (kept for code written before issue 25)."""
        return self.failures

    @property
    def params(self) -> tuple[str, ...]:
        """The swept fields (one for a 1-D sweep)."""
        return tuple(self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for v in self.axes.values())

    @property
    def codes(self) -> np.ndarray:
        """The result code of every point (the shape of ``stop_times``): 1 stopped, 0 not
        stopped by t_end, negative a failure (:data:`brake_mol.errors.FAILURE_CODES`, or
        the SUNDIALS flag: −1 too many steps, −3 error-test, −4 convergence failures; −100
        for a failure stored by an older version without its code)."""
        from brake_mol.errors import FAILURE_CODES, code_of

        errs = np.asarray(self.failures, dtype=object).reshape(np.shape(self.stop_times))
        out = np.where(np.isfinite(self.stop_times), 1, 0).astype(int)
        for idx in np.ndindex(errs.shape):
            e = errs[idx]
            if e:
                c = code_of(str(e))
                out[idx] = FAILURE_CODES["solver"] if c is None else c
        return out

    @property
    def failed(self) -> np.ndarray:
        return np.vectorize(bool, otypes=[bool])(np.asarray(self.failures, dtype=object))

    def _models(self) -> tuple[np.ndarray, np.ndarray]:
        """(model, reason) of every point: the beam model its stop-time query solved and
        why (:func:`brake_mol.solvers.stop_time_scene`), from the scene and the point,
        worked out when first asked (no cost to a sweep that does not ask)."""
        cached = getattr(self, "_model_cache", None)
        if cached is not None:
            return cached
        from brake_mol.errors import SceneError
        from brake_mol.scene.scene import Scene
        from brake_mol.solvers import stop_time_scene

        toml = self.meta.get("scene_toml")
        if not toml:
            raise SceneError(
                "sweep: the models of its points need the scene, which this result does not "
                "hold (a scene with Python code, or a file without its scene)"
            )
        scene = Scene.from_toml_text(toml)
        method = self.meta.get("method", "ida")
        shape = np.shape(self.stop_times)
        model = np.empty(shape, dtype=object)
        reason = np.empty(shape, dtype=object)
        every = None  # a fixed beam model: one answer for every point
        if scene.beam_model != "auto":
            sc, why = stop_time_scene(scene, method, reason=True)
            every = (sc.beam_model, why)
        for key, idx in self._points():
            if every is None:
                vals = key if isinstance(key, tuple) else (key,)
                point = scene.replace(**dict(zip(self.params, (float(v) for v in vals))))
                sc, why = stop_time_scene(point, method, reason=True)
                model[idx], reason[idx] = sc.beam_model, why
            else:
                model[idx], reason[idx] = every
        self._model_cache = (model.astype(str), reason.astype(str))
        return self._model_cache

    @property
    def model(self) -> np.ndarray:
        """The beam model of each point's run (``"full"``, ``"modal"``, ``"quasi-static"``;
        the shape of :attr:`stop_times`): what ``beam_model = "auto"`` chose there."""
        return self._models()[0]

    @property
    def model_reason(self) -> np.ndarray:
        """Why each point's beam model was chosen (as :attr:`model`)."""
        return self._models()[1]

    def _points(self):
        """(key, index) per point, in C order (a float key for 1-D, a tuple for a grid)."""
        if len(self.axes) == 1:
            return [(float(v), (i,)) for i, v in enumerate(self.values.tolist())]
        return list(zip(grid_points(self.axes), np.ndindex(*self.shape)))

    def to_csv(self, path: str | Path | None = None) -> str:
        """The table as CSV text in the sweep file format (written to ``path`` when given).

        One row per distinct value (grid point), in the order of :attr:`values`. With a
        fingerprint in :attr:`meta` the header lines are written too, so the file can be
        given to :func:`sweep` as ``out`` to extend or resume this sweep.
        """
        bars = self.stop_time_errors is not None
        failures = np.asarray(self.failures, dtype=object)
        stick = (
            self.stick_phases
            if self.stick_phases is not None
            else np.full(self.stop_times.shape, np.nan)
        )
        rows: dict = {}
        for key, idx in self._points():
            if key not in rows:
                extra = (
                    (float(self.stop_time_errors[idx]), bool(self.near_jump[idx])) if bars else ()
                )
                rows[key] = (
                    float(self.stop_times[idx]),
                    str(failures[idx]),
                    float(self.wall_times[idx]),
                    float(stick[idx]),
                ) + extra
        desc, fp = self.meta.get("description"), self.meta.get("fingerprint")
        header = header_lines(desc, fp) if desc and fp else []
        text = file_text(file_columns(self.param, bars), header, rows.items())
        if path is not None:
            from brake_mol.paths import check_writable, write_text_atomic

            check_writable("to_csv:", path)
            write_text_atomic(path, text)  # a kill or a full disk leaves the old file
        return text

    def to_xarray(self):
        """An :class:`xarray.Dataset`: dims the swept fields, variables ``stop_time``,
        ``error``, ``wall_time``, ``stick_phases`` (and ``stop_time_error``, ``near_jump``
        with error bars); attrs the scene's TOML, method, options, fingerprint, versions.
        Needs the optional extra ``brake-mol[dask]``."""
        from brake_mol.sweeps.io import sweep_to_xarray

        return sweep_to_xarray(self)

    def in_units(self) -> dict[str, Any]:
        """The result in its scene's units: SI for a physical scene (T* in s, p* in N, ω0 in
        rad/s), scaled otherwise: ``axes``, ``stop_times``, ``stop_time_errors`` (with error
        bars) and ``units``."""
        from brake_mol.sweeps.io import sweep_in_units

        return sweep_in_units(self)

    def to_netcdf(self, path: str | Path) -> Path:
        """Write :meth:`to_xarray` to a NetCDF-4 file (h5netcdf), atomically;
        :func:`brake_mol.load_sweep` reads it back."""
        from brake_mol.sweeps.io import sweep_to_netcdf

        return sweep_to_netcdf(self, path)


# ---------------------------------------------------------------------------- points


def result_from_rows(
    param: str, axes: dict, rows: Mapping, error_bars: bool, grid: bool, meta: dict
) -> SweepResult:
    """A SweepResult from the file rows of its points (point -> (T*, error, wall time,
    stick phases[, error bar, near_jump])): the 1-D values in the order of ``axes``, a
    grid's points in C order (:func:`grid_points`)."""
    if grid:
        shape = tuple(len(a) for a in axes.values())
        keys = grid_points(axes)
        pts = np.array(keys, dtype=float).reshape(shape + (len(axes),))
    else:
        shape = (len(axes[param]),)
        keys = [float(v) for v in axes[param]]
        pts = np.asarray(axes[param], dtype=float)

    def col(j, dtype=float):
        return np.array([rows[k][j] for k in keys], dtype=dtype).reshape(shape)

    failures: Any = col(1, object) if grid else [rows[k][1] for k in keys]
    return SweepResult(
        param=param,
        values=pts,
        stop_times=col(0),
        failures=failures,
        wall_times=col(2),
        stick_phases=col(3),
        stop_time_errors=col(4) if error_bars else None,
        near_jump=col(5, bool) if error_bars else None,
        axes=dict(axes),
        meta=meta,
    )


def _from_dataset(ds) -> SweepResult:
    from brake_mol.paths import check_format
    from brake_mol.sweeps.io import FORMAT as DATASET_FORMAT

    if ds.attrs.get("title") != "brake_mol stopping-time sweep" or "stop_time" not in ds:
        raise SceneError(
            "load_sweep: the dataset is not a brake_mol sweep (no stop_time, no title attr)"
        )
    check_format("load_sweep", "sweep dataset", ds.attrs.get("brake_mol_format"),
                 DATASET_FORMAT, ds.attrs.get("brake_mol_version"))  # fmt: skip
    if ds.attrs.get("units_system") == "SI":  # a physical scene's file: back to scaled
        from brake_mol.scene.scene import Scene
        from brake_mol.solution.units import units_of
        from brake_mol.sweeps.io import FIELD_QUANTITY

        system = units_of(Scene.from_toml_text(ds.attrs["scene_toml"]))
        ds = ds.copy()
        for n in ds["stop_time"].dims:
            ds[n] = system.to_scaled(FIELD_QUANTITY.get(n, "none"), ds[n].values)
        for k in ("stop_time", "stop_time_error"):
            if k in ds:
                ds[k].values = system.to_scaled("time", ds[k].values)
    dims = list(ds["stop_time"].dims)
    axes = {n: np.asarray(ds[n].values, dtype=float) for n in dims}
    grid = len(dims) > 1 or "," in str(ds.attrs.get("param", ""))
    st = np.asarray(ds["stop_time"].values, float)
    fname = "failure" if "failure" in ds else "error"  # the old name, in older files
    if grid:
        values = np.array(grid_points(axes), dtype=float).reshape(st.shape + (len(dims),))
        failures: Any = np.asarray(ds[fname].values, dtype=object).astype(str).astype(object)
    else:
        values = axes[dims[0]]
        failures = [str(e) for e in ds[fname].values.tolist()]
    bars = "stop_time_error" in ds
    desc = ds.attrs.get("description") or ""
    options = json.loads(ds.attrs.get("options") or "{}")
    meta = {
        "method": ds.attrs.get("method", ""),
        "options": options,
        "engine": ds.attrs.get("engine", ""),
        "fingerprint": ds.attrs.get("fingerprint") or None,
        "description": json.loads(desc) if desc else None,
        "scene_toml": ds.attrs.get("scene_toml") or None,
        "versions": json.loads(ds.attrs.get("versions") or "{}"),
        "loaded": True,
    }
    return SweepResult(
        param=",".join(dims),
        values=values,
        stop_times=st,
        failures=failures,
        wall_times=np.asarray(ds["wall_time"].values, float),
        stick_phases=np.asarray(ds["stick_phases"].values, float),
        stop_time_errors=np.asarray(ds["stop_time_error"].values, float) if bars else None,
        near_jump=np.asarray(ds["near_jump"].values, bool) if bars else None,
        axes=axes,
        meta=meta,
    )


def _from_csv(path: Path) -> SweepResult:
    """A sweep CSV file (:mod:`brake_mol.sweeps.file`) as a SweepResult, its rows in file
    order; a grid's file must hold every point of its grid."""

    from brake_mol.paths import check_format
    from brake_mol.sweeps.file import FORMAT as FILE_FORMAT

    f = read_sweep_file(path)
    check_format(f"load_sweep: {path}", "sweep file", f.header.get("format"), FILE_FORMAT,
                 f.header.get("brake_mol"))  # fmt: skip
    if not f.is_sweep:
        raise SceneError(f"{path}: is not a sweep file (first line {','.join(f.columns)!r})")
    names = swept(f.param)
    keys = list(f.rows)
    desc = f.description() if f.header else None
    meta = {
        "method": f.header.get("method", ""),
        "fingerprint": f.fingerprint,
        "description": desc if f.fingerprint else None,
        "out": str(path),
        "loaded": True,
        "options": (desc or {}).get("options", {}),
    }
    if len(names) == 1:
        return result_from_rows(
            names[0], {names[0]: np.array(keys, float)}, f.rows, f.error_bars, False, meta
        )
    axes = {
        n: np.array(list(dict.fromkeys(k[j] for k in keys)), float) for j, n in enumerate(names)
    }
    missing = [p for p in grid_points(axes) if p not in f.rows]
    if missing:
        raise SceneError(
            f"{path}: a grid of {'x'.join(str(len(a)) for a in axes.values())} "
            f"points with {len(missing)} missing (first {missing[0]}); resume it "
            "with sweep(..., out=path)"
        )
    return result_from_rows(f.param, axes, f.rows, f.error_bars, True, meta)


def load_sweep(path: str | Path) -> SweepResult:
    """A :class:`SweepResult` from a NetCDF file of :meth:`SweepResult.to_netcdf` (told by its
    signature) or a sweep CSV file (:mod:`brake_mol.sweeps.file`). NetCDF needs the optional
    extra ``brake-mol[dask]``."""
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"load_sweep: {path}: no such file")
    with open(path, "rb") as fh:
        magic = fh.read(8)
    if magic.startswith(b"\x89HDF") or magic.startswith(b"CDF"):
        xr = need_extra("load_sweep of a NetCDF file", "xarray")
        need_extra("load_sweep of a NetCDF file", "h5netcdf")
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            return _from_dataset(ds.load())
    return _from_csv(path)
