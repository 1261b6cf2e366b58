"""brake_mol — a wheel braked by a thermoviscoelastic beam rubbing on it.

Method-of-lines simulation of the model of Bajkowski, Fernández, Kuttler & Shillor,
*A thermoviscoelastic beam model for brakes*, Euro. J. Appl. Math. (2003).

>>> import brake_mol as bm
>>> scene = bm.Scene.paper_example(1)
>>> sol = bm.simulate(scene, method="paper", dt=1e-3)
"""
from .estimate import StopTimeEstimate, stopping_time_estimate
from .errors import (BrakeMolError, EnergyBalanceWarning, IdentificationWarning, InstabilityError,
                     SceneError, SolverError)
from .identify import IdentificationResult, identify
from .measurements import Measurements
from .physics import FrictionLaw
from .scene import PiecewiseLinear, PrescribedSpeed, Scene
from .solution import Solution
from .solution_io import load_solution
from .solvers import METHODS, simulate, stopping_time
from .sweep import SweepResult, load_sweep, sweep

__version__ = "0.1.0"

__all__ = [
    "Scene", "PiecewiseLinear", "PrescribedSpeed", "FrictionLaw", "Solution", "load_solution", "simulate",
    "stopping_time",
    "stopping_time_estimate", "StopTimeEstimate",
    "METHODS", "sweep", "SweepResult", "load_sweep", "BrakeMolError", "SceneError", "SolverError", "InstabilityError",
    "EnergyBalanceWarning", "IdentificationWarning", "Measurements", "identify", "IdentificationResult",
]
