"""Regenerate ``REPORT.md``: every section script of this folder, run in turn.

    python validation/report.py            # the full report in validation/ (tens of minutes)
    python validation/report.py --quick    # small configurations, in validation/quick/
    brake-mol validate [--quick]           # the same

Each section is a script runnable on its own; this file only runs them and stitches their
Markdown together, so every number in the report comes from a run the report itself makes.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import sys
import time
import traceback
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent

# (module, title, how to call it with the output folder)
SECTIONS = [
    ("fig03_08_examples", "Figures 3–8: Examples 1 and 2", lambda d: ["--outdir", str(d)]),
    ("fig09_10_sweeps", "Figures 9–10: stopping-time sweeps", lambda d: ["--outdir", str(d)]),
    (
        "stop_time_trust",
        "Trust in the stopping time: the exact model, fine meshes, error bars",
        lambda d: ["--outdir", str(d)],
    ),
    ("work_precision", "Work-precision", lambda d: ["--outdir", str(d)]),
    ("stability_map", "Where methods fail", lambda d: ["--outdir", str(d)]),
    (
        "sliding_stability",
        "Stability of steady sliding: complex eigenvalues against the runs",
        lambda d: ["--outdir", str(d)],
    ),
    (
        "beam_models",
        "Model no more than a scene needs: the quasi-static beam against the full one",
        lambda d: ["--outdir", str(d)],
    ),
    ("real_brakes", "Three real brakes at their defaults", lambda d: ["--outdir", str(d)]),
    ("scene_needs", "What a scene needs", lambda d: ["--outdir", str(d)]),
    ("bench_switching", "Exact stick–slip vs regularised", lambda d: ["--outdir", str(d)]),
    ("bench_paper_step", "Paper scheme: cost per step", lambda d: ["--outdir", str(d)]),
    ("bench_ida_cost", "IDA: cost and scaling", lambda d: ["--outdir", str(d)]),
    ("wheel_field", "Wheel temperature field", lambda d: ["--outdir", str(d)]),
    (
        "identification",
        "Parameter identification from measurements",
        lambda d: ["--outdir", str(d), "--workers", "2"],
    ),
    (
        "sensitivities",
        "Derivatives of every answer: forward sensitivities",
        lambda d: ["--outdir", str(d)],
    ),
    (
        "uncertainty",
        "Uncertainty: forecasts, propagation and Sobol indices",
        lambda d: ["--outdir", str(d), "--workers", "2"],
    ),
    (
        "design",
        "Braking design: the fastest stop within limits, and the Pareto front",
        lambda d: ["--outdir", str(d), "--workers", "2"],
    ),
    (
        "regime_map",
        "The regime map T*(p*, ω0) on a Dask cluster",
        lambda d: ["--outdir", str(d), "--workers", "2"],
    ),
]
MD = {
    "work_precision": "work_precision.md",
    "bench_switching": "bench_switching.md",
    "bench_paper_step": "bench_paper_step.md",
    "bench_ida_cost": "bench_ida_cost.md",
}


def load(name):
    """A section script as a module, registered in sys.modules under its name: its process
    pools pickle its functions by module and name (identification's fits), and dataclasses
    look their module up."""
    if str(HERE) not in sys.path:
        sys.path.insert(0, str(HERE))
    spec = importlib.util.spec_from_file_location(name, HERE / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--outdir", default=None)
    ap.add_argument("--only", default=None, help="comma list of section modules")
    ap.add_argument(
        "--stitch",
        action="store_true",
        help="do not run anything: stitch the sections' existing Markdown",
    )
    ap.add_argument(
        "--verbose",
        action="store_true",
        help="show each section's output (default: in OUTDIR/logs/SECTION.log)",
    )
    args = ap.parse_args(argv)
    out = Path(args.outdir) if args.outdir else (HERE / "quick" if args.quick else HERE)
    out.mkdir(parents=True, exist_ok=True)
    only = None if args.only is None else set(args.only.split(","))
    # --only runs those sections; the others keep their last run in the report (where OUTDIR
    # holds one), so that rerunning one section never drops the rest from REPORT.md
    chosen = [
        s
        for s in SECTIONS
        if only is None or s[0] in only or (out / MD.get(s[0], f"{s[0]}.md")).exists()
    ]
    parts, status = [], {}
    logs = out / "logs"
    for name, title, argf in chosen:
        t0 = time.perf_counter()
        stitch = args.stitch or (only is not None and name not in only)
        print(f"== {name}", flush=True)
        try:
            if not stitch:
                run = lambda: load(name).main(argf(out) + (["--quick"] if args.quick else []))
                if args.verbose:
                    run()
                else:  # the section's tables go to its Markdown; its chatter to a log
                    logs.mkdir(exist_ok=True)
                    with (
                        open(logs / f"{name}.log", "w") as fh,
                        contextlib.redirect_stdout(fh),
                        warnings.catch_warnings(),
                    ):
                        warnings.simplefilter("ignore")
                        run()
            md = (out / MD.get(name, f"{name}.md")).read_text()
            status[name] = (
                "ok (stitched from its last run)"
                if stitch
                else f"ok ({time.perf_counter() - t0:.0f} s)"
            )
        except Exception as exc:  # noqa: BLE001 - a failed section is reported, not hidden
            md = (
                f"# {title}\n\n**This section failed:** `{type(exc).__name__}: {exc}`\n\n```\n"
                f"{traceback.format_exc()[-3000:]}\n```\n"
            )
            status[name] = f"FAILED: {type(exc).__name__}: {exc}"
        print(f"   {name}: {status[name]}", flush=True)
        parts.append(md)
    if str(HERE) not in sys.path:
        sys.path.insert(0, str(HERE))
    from _common import configuration, configuration_line

    config = configuration()
    head = [
        "# brake_mol validation report",
        "",
        f"Generated by `validation/report.py{' --quick' if args.quick else ''}`. "
        + configuration_line(config)
        + " Every number below comes from a run made by "
        "this report; each section is a script in `validation/` that runs on its own. "
        "A section stitched from its last run was made with the configuration its own "
        "file names, where it does (the headline rows are rerun and checked by "
        "tests/test_portability.py).",
        "",
        "| section | status |",
        "|---|---|",
        *[f"| {n} | {s} |" for n, s in status.items()],
        "",
    ]
    body = []
    for md in parts:  # each section's headings move one level down
        body += [("#" + l if l.startswith("#") else l) for l in md.splitlines()] + [""]
    (out / "REPORT.md").write_text("\n".join(head + body) + "\n")
    failed = [n for n, s in status.items() if s.startswith("FAILED")]
    print(
        f"wrote {out / 'REPORT.md'}: {len(status) - len(failed)} of {len(status)} sections "
        "ok"
        + (f"; FAILED: {', '.join(failed)}" if failed else "")
        + ("" if args.verbose or args.stitch else f" (each section's output: {logs}/)")
    )
    return status


if __name__ == "__main__":
    main()
