"""A one-degree-of-freedom stick–slip oscillator with a closed-form limit cycle, the check of
the exact inclusion's event handler :class:`.switching.StickSlip` in the one driver
(:func:`.driver.integrate`).

It is also the smallest picture of the pin-on-disc drive (``omega_prescribed``): a block held
on a belt of given speed, as the beam's tip on a wheel driven at a prescribed ω.
"""

from __future__ import annotations

import math

import numpy as np

from brake_mol.solvers.switching import STICK

__all__ = ["BlockOnBelt"]


class BlockOnBelt:
    """A one-degree-of-freedom stick–slip oscillator, to validate the exact inclusion's
    handler (:class:`~brake_mol.solvers.switching.StickSlip`).

    A block of mass m on a spring k rides on a belt of speed v_b under normal force N with
    static and kinetic friction coefficients μ_s > μ_k:  m x'' + k x = μ_k N sgn(v_b − x')
    in slip; x' = v_b while |k x| ≤ μ_s N in stick. Its limit cycle has a closed form
    (:meth:`closed_form`).
    """

    def __init__(self, m=1.0, k=1.0, N=1.0, mu_s=0.6, mu_k=0.3, v_belt=0.1):
        self.m, self.k, self.N, self.mu_s, self.mu_k, self.vb = m, k, N, mu_s, mu_k, v_belt
        self.mode, self.sign, self.last_t = STICK, 0.0, 0.0

    def set_mode(self, mode, sign):
        self.mode, self.sign = mode, sign

    def initial_state(self):
        """x = 0 riding with the belt."""
        return np.array([0.0, self.vb]), None

    def restart(self, solver, t, y, yp):
        solver.init_step(t, y, yp)

    def slip_rate(self, t, y):
        return self.vb - y[1]

    def project_stick(self, t, y):
        return np.array([y[0], self.vb])

    def slip_acceleration(self, t, y):
        return -self.consistent_yp(t, y)[1]

    def stopped(self, y):
        return False

    def stick_force(self, t, y, yp):
        return self.k * y[0] + self.m * yp[1]

    def consistent_yp(self, t, y):
        if self.mode == STICK:
            return np.array([y[1], 0.0])
        return np.array([y[1], (-self.k * y[0] + self.sign * self.mu_k * self.N) / self.m])

    def friction_bound(self, t, y):
        return self.mu_s * self.N

    def force(self, t, y, yp):
        if self.mode == STICK:
            return self.stick_force(t, y, yp), 1.0
        return self.sign * self.mu_k * self.N, 0.0

    def observe(self, t, y):
        return np.array([t, y[0], y[1]])

    def fields(self, t, y):
        return y, y

    def make_solver(self, rtol=1e-10):
        from sksundae.ida import IDA

        block = self

        def resfn(t, y, yp, res):
            block.last_t = t
            res[0] = yp[0] - y[1]
            if block.mode == STICK:
                res[1] = y[1] - block.vb
            else:
                res[1] = block.m * yp[1] + block.k * y[0] - block.sign * block.mu_k * block.N

        def events(t, y, yp, out):
            out[0] = 1.0
            if block.mode == STICK:
                out[1] = block.mu_s * block.N - abs(block.k * y[0])
            else:
                out[1] = block.sign * (block.vb - y[1])

        events.terminal = [True, True]
        events.direction = [-1, -1]
        return IDA(
            resfn, rtol=rtol, atol=rtol * 1e-2, eventsfn=events, num_events=2, max_num_steps=100000
        )

    def closed_form(self) -> dict:
        """Stick and slip durations, slip-start and slip-end positions, x range of the cycle."""
        Om = math.sqrt(self.k / self.m)
        xs, xk = self.mu_s * self.N / self.k, self.mu_k * self.N / self.k
        D = xs - xk
        R = math.hypot(D, self.vb / Om)
        phi = math.atan2(self.vb, Om * D)
        return {
            "stick": 2 * D / self.vb,
            "slip": (math.pi + 2 * phi) / Om,
            "x_break": xs,
            "x_stick": 2 * xk - xs,
            "x_max": xk + R,
            "x_min": xk - R,
        }
