"""The built-in design files (issue 27): ``brake-mol design rigid-power``, ``brake-mol design
example3-limits``, ``brake-mol pareto example3-front`` — each a complete design file
(:mod:`brake_mol.design.toml_io`) to run or to copy (``brake-mol design NAME --show``)."""

from __future__ import annotations

__all__ = ["BUILTIN"]

#: name -> (what it is, the design file's text)
BUILTIN: dict[str, tuple[str, str]] = {
    "rigid-power": (
        "the known optimum: a rigid beam with constant friction, p* <= 100 and the frictional "
        "power <= 20 (bang-bang: T* = 3.12475)",
        """\
# The rigid-beam limit with constant friction (lambda2 = lambda3 = 0, alpha = delta_w = 0,
# c2 large): the fastest stop with p* <= p_max = 100 and the frictional power
# mu p h omega <= P_max = 20 is bang-bang, p = min(p_max, P_max / (mu h omega)), with
# T* = J (omega0^2 - omega_c^2) / (2 P_max) + J (omega_c - omega_stop) / (h mu p_max) = 3.12475
[scene]
c2 = 1e6
gamma = 0.0
alpha = 0.0
delta_w = 0.0
lambda2 = 0.0
lambda3 = 0.0
n_elements = 4
t_end = 20.0

[vary.p_star]
knots = 6
bounds = [0.0, 100.0]
horizon = 2.5

[objective]
minimize = "stop_time"

[subject_to]
max_frictional_power = ["<=", 20.0]

[optimizer]
method = "cmaes"
budget = 600
seed = 0
""",
    ),
    "example3-limits": (
        "Example 3 (10 elements): the fastest stop with the tip temperature <= 6 and at most "
        "8 stick phases, a 6-knot schedule",
        """\
# Example 3 of the paper on 10 elements: the fastest stop with the tip's temperature at
# most 6 and at most 8 stick phases (chatter), with a 6-knot force schedule over 4 time units
[scene]
example = 3
n_elements = 10

[vary.p_star]
knots = 6
bounds = [0.0, 350.0]
horizon = 4.0

[objective]
minimize = "stop_time"

[subject_to]
max_tip_temperature = ["<=", 6.0]
stick_phases = ["<=", 8]

[optimizer]
method = "cmaes"
budget = 300
seed = 0
""",
    ),
    "example3-front": (
        "Example 3 (10 elements): the Pareto front of T* and the peak tip temperature, a "
        "4-knot schedule",
        """\
# Example 3 of the paper on 10 elements: stopping fast against staying cool, and the
# wear, with a 4-knot force schedule over 4 time units and at most 8 stick phases
[scene]
example = 3
n_elements = 10

[vary.p_star]
knots = 4
bounds = [0.0, 350.0]
horizon = 4.0

[objective]
objectives = ["stop_time", "max_tip_temperature", "wear"]

[subject_to]
stick_phases = ["<=", 8]

[optimizer]
population = 40
generations = 30
seed = 0
""",
    ),
}
