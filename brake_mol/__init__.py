"""brake_mol — a wheel braked by a thermoviscoelastic beam rubbing on it.

Method-of-lines simulation of the model of Bajkowski, Fernández, Kuttler & Shillor,
*A thermoviscoelastic beam model for brakes*, Euro. J. Appl. Math. (2003).

>>> import brake_mol as bm
>>> scene = bm.Scene.paper_example(1)
>>> sol = bm.simulate(scene, method="paper", dt=1e-3)
"""

from brake_mol import numba_cache as _numba_cache  # noqa: F401 (a corrupt kernel cache is rebuilt)
from brake_mol._version import __version__  # noqa: F401 (the package version)
from brake_mol.analysis import (
    SceneScales,
    StabilityMap,
    StabilityResult,
    scene_scales,
    stability,
    stability_map,
)
from brake_mol.derivatives import Sensitivities, sensitivities
from brake_mol.design import DesignResult, ParetoResult, Schedule, design, pareto
from brake_mol.error_bars import ErrorBars, error_bars
from brake_mol.errors import (
    BrakeMolError,
    EnergyBalanceWarning,
    IdentificationWarning,
    InstabilityError,
    Interrupted,
    NoStopWarning,
    PlausibilityWarning,
    SceneError,
    SolverError,
)
from brake_mol.estimate import StopTimeEstimate, stopping_time_estimate, tolerance_error
from brake_mol.identification.fit import IdentificationResult, identify
from brake_mol.identification.measurements import Measurements
from brake_mol.physics.friction import FrictionLaw
from brake_mol.scene.piecewise import DeviceTemperature
from brake_mol.scene.scene import PiecewiseLinear, PrescribedSpeed, Scene
from brake_mol.solution.load import load_solution
from brake_mol.solution.result import Solution
from brake_mol.solvers import METHODS, simulate, stopping_time
from brake_mol.sweeps.result import SweepResult, load_sweep
from brake_mol.sweeps.run import sweep
from brake_mol.uncertainty import Propagation, Sensitivity, propagate, sensitivity

__all__ = [
    "Scene",
    "PiecewiseLinear",
    "PrescribedSpeed",
    "DeviceTemperature",
    "FrictionLaw",
    "Solution",
    "load_solution",
    "simulate",
    "stopping_time",
    "stopping_time_estimate",
    "tolerance_error",
    "StopTimeEstimate",
    "error_bars",
    "ErrorBars",
    "METHODS",
    "sweep",
    "SweepResult",
    "load_sweep",
    "BrakeMolError",
    "SceneError",
    "SolverError",
    "InstabilityError",
    "Interrupted",
    "EnergyBalanceWarning",
    "NoStopWarning",
    "PlausibilityWarning",
    "IdentificationWarning",
    "Measurements",
    "identify",
    "IdentificationResult",
    "propagate",
    "Propagation",
    "sensitivity",
    "sensitivities",
    "Sensitivities",
    "Sensitivity",
    "scene_scales",
    "SceneScales",
    "stability",
    "StabilityResult",
    "stability_map",
    "StabilityMap",
    "Schedule",
    "design",
    "DesignResult",
    "pareto",
    "ParetoResult",
]
