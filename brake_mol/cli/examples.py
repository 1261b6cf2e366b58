"""Each ``brake-mol`` command's examples: its ``--help`` epilog, the main help's list, and
the commands a newcomer's trial runs (every one must finish)."""

from __future__ import annotations

import re

from brake_mol.cli.inputs import DEFAULTS

__all__ = ["EXAMPLES"]


def _num(x: float) -> str:
    """A default as the help shows it: 1e-6, 0.001."""
    return re.sub(r"e([-+])0*(\d)", r"e\1\2", f"{x:g}").replace("e+", "e")


_RT = {c: _num(d["rtol"]) for c, d in DEFAULTS.items()}


#: Each command's examples (its --help epilog).
EXAMPLES: dict[str, list[tuple[str, str]]] = {
    "run": [
        ("brake-mol run example1 --plot example1.png", f"IDA, rtol {_RT['run']}"),
        (
            "brake-mol run example1 --method paper --plot paper.png",
            f"the paper's scheme, dt {_num(DEFAULTS['run']['dt'])}",
        ),
        ("brake-mol run example2 --method cvode --rtol 1e-8 --csv ex2.csv", ""),
        ("brake-mol run example1 --set J=2 --write-scene my_brake.toml", "a scene file to edit"),
        ("brake-mol run my_brake.toml --set n_elements=50 --set omega0=20", "a scene file"),
        ("brake-mol run example1 --set n_elements=50 --set omega_prescribed=5", "pin-on-disc"),
        (
            "brake-mol run example1 --set wheel_model=field --set R=0.25 --plot ex1_wheel.png",
            "+ ex1_wheel_face.png, ex1_wheel_track.png",
        ),
    ],
    "propagate": [
        (
            "brake-mol propagate example3 --input p_star=norm:200,10 --input "
            "lambda1=uniform:0.35,0.1 --n 256 --workers 2 --csv prop.csv --plot prop.png",
            "T* with p* and λ1 uncertain; resumable",
        ),
        (
            "brake-mol propagate example3 --input lambda3=truncnorm:-3,3,1,0.1 --outputs "
            "stop_time,max:tip_temperature,end:wear --n 64",
            "several outputs",
        ),
    ],
    "design": [
        (
            "brake-mol design rigid-power --workers 2 --plot rigid_power.png",
            "near the known optimum (bang-bang, T* = 3.12475; 6 knots reach it within 1 %)",
        ),
        (
            "brake-mol design example3-limits --workers 2 --budget 120 --csv design.csv",
            "Example 3 within a tip-temperature and a stick-phase limit; resumable",
        ),
        ("brake-mol design example3-limits --show > my_design.toml", "a design file to edit"),
    ],
    "pareto": [
        (
            "brake-mol pareto example3-front --population 12 --generations 4 --workers 2 "
            "--out front.nc --plot front.png",
            "T*, peak tip temperature and wear (a short run; the file's: 40 x 30)",
        )
    ],
    "stop-time": [
        (
            "brake-mol stop-time example1 --set t_end=20",
            f"exact stick-slip with IDA, rtol {_RT['stop-time']}",
        ),
        (
            "brake-mol stop-time example1 --set t_end=20 --set n_elements=50 --error-bar",
            "T* ± its error",
        ),
        ("brake-mol stop-time example3 --set p_star=50", "Fig 9, one point"),
        (
            "brake-mol stop-time example1 --set t_end=20 --method paper --dt 2.5e-4",
            "the paper's scheme",
        ),
    ],
    "sweep": [
        (
            "brake-mol sweep example3 p_star 20:500:200 --workers 2 --csv fig9_cli.csv "
            "--plot fig9.png",
            f"Fig 9, rtol {_RT['sweep']}; resumable",
        ),
        ("brake-mol sweep example4 omega0 1,5,10,20,50 --csv fig10_cli.csv", "Fig 10"),
        (
            "brake-mol sweep example3 p_star 20:500:20 --set n_elements=40 --error-bars",
            "T* ± its error per point",
        ),
        (
            "brake-mol sweep example3 p_star 20:500:20 omega0 1:30:6 --set n_elements=10 "
            "--workers 2 --csv map_grid.csv --out map_grid.nc --plot map_grid.png",
            "a grid: T*(p*, omega0), NetCDF for xarray",
        ),
        (
            "brake-mol sweep example3 p_star 20:500:40 omega0 1:30:10 --set n_elements=10 "
            "--engine dask --workers 2 --out map_local_cluster.nc",
            "on a Dask LocalCluster (pip install 'brake-mol[dask]'); a cluster: --scheduler "
            "tcp://HOST:8786 or a scheduler file",
        ),
    ],
    "identify": [
        (
            "brake-mol identify example1 example1-omega --set t_end=2 --set n_elements=10 "
            "--set lambda1=0.35 --fit lambda1,lambda3 --plot fit.png",
            "built-in noisy data of a braking run; bounds: each field's range within "
            "[value/10, 10 value]",
        ),
        (
            "brake-mol identify example1 example1-pin --set t_end=1 --set omega_prescribed=5 "
            "--set n_elements=10 --set lambda1=0.3 --set k_wear=3e-4 --fit lambda1,k_wear "
            "--bounds k_wear=1e-6:1e-2 --workers 2",
            "a pin-on-disc test, from a wrong start (the data's are 0.4 and 1e-4): friction "
            "force and wear",
        ),
    ],
    "scales": [
        (
            "brake-mol scales example2",
            "the beam's period, the heat's depth, the stop, in scaled units",
        ),
        ("brake-mol scales example1 --set n_elements=20", "the element against the heat's depth"),
    ],
    "stability": [
        ("brake-mol stability example1", "steady sliding at omega0: unstable (lambda2 > 0)"),
        (
            "brake-mol stability example2 --omega 100:1:100 --plot ex2_stability.png",
            "the growth rates as the wheel slows: unstable below omega = 25.8",
        ),
    ],
    "sensitivities": [
        (
            "brake-mol sensitivities example2 --wrt p_star,lambda1,J",
            "dT*/dp* and the rest, each with its error and elasticity",
        ),
        (
            "brake-mol sensitivities example3 --set p_star=300 --set n_elements=10 --wrt p_star",
            "through stick-slip (the regularised sign): more force, a later stop",
        ),
    ],
    "scene": [
        ("brake-mol scene new --physical --out my_pin.toml", "a brake in SI to edit: every input"),
        ("brake-mol scene new", "the scaled fields of the paper's scenes"),
    ],
    "validate": [
        ("brake-mol validate --quick", "small configurations, minutes"),
        ("brake-mol validate --quick --only fig09_10_sweeps --outdir /tmp/report", "one section"),
    ],
}
