"""The report's headline rows, rerun and held against the committed numbers (issue 21: a
report that cannot go stale).

Three groups of rows, each read from the committed files of its section and rerun at the
section's own settings (each row costs seconds):

1. **Examples 1–2** (``fig03_08_examples.csv``, the ``ida`` rows on 1000 elements at rtol
   1e-6): ω(3), the tip's extremes, ξ(3), the energy mismatch; each against the row's own
   ``ida tolerance error`` (from the same run at rtol/10 and rtol/100).
2. **The stop-time table** (``stop_time_trust_fine.csv``, Example 1 to the stop on 50
   elements at rtol 1e-8, regularised and exact): T* against its tolerance error, the larger
   of the table's (the same mesh at rtol 1e-10) and the nine-rtol one in
   ``headline_stop_time_errors.json`` (``--measure``).
3. **Identification recovery** (``identification_recovery.csv``, the braking and pin-on-disc
   fits at noise level 1): the fitted value against its standard error, and the fit must
   recover the truth within 3 (noise + mesh) standard errors or flag itself not identifiable.

A row holds when |rerun − committed| <= 3 × its stated error (+1e-12 relative). ``check()``
returns every row with its verdict; tests/test_portability.py fails on any that does not hold.

    python validation/headline.py [--measure]   # rerun and print the table
"""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: A rerun number may differ from the committed one by this many of its stated errors.
MULTIPLE = 3.0


def _read(name: str) -> list[dict]:
    with open(HERE / name, newline="") as fh:
        return list(csv.DictReader(fh))


def _num(v: str) -> float:
    return float(v) if v not in ("", None) else math.nan


def _row(group, name, committed, error, now, kind="tolerance error") -> dict:
    if committed == now:
        ok = True
    elif not (math.isfinite(committed) and math.isfinite(now)):
        ok = False
    else:
        ok = abs(now - committed) <= MULTIPLE * error + 1e-12 * abs(committed)
    return {
        "group": group,
        "row": name,
        "committed": committed,
        "rerun": now,
        "stated error": error,
        "error kind": kind,
        "Δ / error": abs(now - committed) / error
        if error and math.isfinite(now - committed)
        else (0.0 if now == committed else math.inf),
        "holds": "yes" if ok else "NO",
    }


def examples_rows() -> list[dict]:
    import fig03_08_examples as fig

    import brake_mol as bm

    rows = _read("fig03_08_examples.csv")
    out = []
    for ex in (1, 2):
        done = [r for r in rows if r["example"] == str(ex) and r["method"] == "ida"][0]
        err = [r for r in rows if r["example"] == str(ex) and r["method"] == "ida tolerance error"][
            0
        ]
        scene = bm.Scene.paper_example(ex).replace(n_elements=1000)
        now = fig.summary_numbers(bm.simulate(scene, method="ida", rtol=1e-6))
        for k, v in now.items():
            out.append(
                _row(
                    "Examples 1–2 (1000 elements, ida rtol 1e-6)",
                    f"Example {ex}: {k}",
                    _num(done[k]),
                    _num(err[k]),
                    v,
                )
            )
    return out


#: The stop-time rows' tolerance errors from nine rtols (``--measure``): the trust section's
#: CSV has one sample, |T* − T*(rtol 1e-10)|.
STOP_ERRORS = HERE / "headline_stop_time_errors.json"


def _stop_scene(friction: str):
    import brake_mol as bm

    return bm.Scene.paper_example(1).replace(n_elements=50, t_end=20.0, friction=friction)


def measure_stop_time_errors() -> dict:
    """friction -> the tolerance error of T* (Example 1, 50 elements, rtol 1e-8) by
    ``_common.tolerance_error`` (rtol/10, rtol/100 and nine rtols around 1e-8)."""
    import json

    from _common import SPREAD_FACTORS, tolerance_error

    import brake_mol as bm

    out = {}
    for fr in ("regularised", "switching"):
        T = lambda rtol: bm.stopping_time(_stop_scene(fr), rtol=rtol)
        out[fr] = tolerance_error(T(1e-8), T(1e-9), T(1e-10), [T(1e-8 * f) for f in SPREAD_FACTORS])
    STOP_ERRORS.write_text(json.dumps(out, indent=1))
    return out


def stop_time_rows() -> list[dict]:
    import json

    import brake_mol as bm

    spread = json.loads(STOP_ERRORS.read_text()) if STOP_ERRORS.exists() else {}
    out = []
    for r in _read("stop_time_trust_fine.csv"):
        if r["elements"] != "50":
            continue
        now = bm.stopping_time(_stop_scene(r["friction"]), rtol=1e-8)
        err = max(_num(r["tolerance error"]), spread.get(r["friction"], 0.0))
        out.append(
            _row(
                "Stop time (Example 1, 50 elements, rtol 1e-8)",
                f"T* {r['friction']}",
                _num(r["T*"]),
                err,
                now,
            )
        )
    return out


def identification_rows() -> list[dict]:
    import identification as idn

    out = []
    committed = [
        r
        for r in _read("identification_recovery.csv")
        if r["noise σ"] in ("omega 0.01", "friction_force 0.5, wear 5e-05")
    ]
    fits = {}
    for r in committed:
        case, level = r["case"], 1
        if case not in fits:
            fits[case] = idn.one_fit(case, False, level, 0)
        f = fits[case]
        p = r["field"]
        row = _row(
            "Identification recovery (noise level 1)",
            f"{case}: {p}",
            _num(r["fitted"]),
            _num(r["± stderr"]),
            f[p],
            kind="standard error",
        )
        true = _num(r["true"])
        z = abs(f[p] - true) / math.hypot(f[f"{p}_se"], f[f"{p}_mesh"])
        recovered = z <= idn.RECOVERY_Z
        flagged = not f[f"{p}_identifiable"]
        if not (recovered or flagged):
            row["holds"] = "NO"
        row["row"] += (
            f" (z = {z:.2f}: "
            + (
                "recovered"
                if recovered
                else "missed, flagged"
                if flagged
                else "MISSED, NOT flagged"
            )
            + ")"
        )
        out.append(row)
    return out


def check() -> list[dict]:
    if str(HERE) not in sys.path:
        sys.path.insert(0, str(HERE))
    return examples_rows() + stop_time_rows() + identification_rows()


def main(argv=None) -> list[dict]:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--measure",
        action="store_true",
        help=f"first measure the stop-time rows' errors into {STOP_ERRORS.name}",
    )
    args = ap.parse_args(argv)
    if str(HERE) not in sys.path:
        sys.path.insert(0, str(HERE))
    from _common import table

    if args.measure:
        print(f"wrote {STOP_ERRORS}: {measure_stop_time_errors()}")
    rows = check()
    print("\n".join(table(rows, ".6g")))
    bad = [r for r in rows if r["holds"] != "yes"]
    print(f"{len(rows) - len(bad)} of {len(rows)} headline rows hold")
    return rows


if __name__ == "__main__":
    main()
