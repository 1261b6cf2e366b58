"""Constitutive laws of the brake model, in one place.

* friction coefficient μ(|s|, θ(0,t)) — the paper's law (4.8), or a user-supplied law;
* wear-hardness law H(p) = p (1 − δ* p)₊ (Strömberg et al., §2 of the paper);
* contact pressure p = (p* + α ∫θ dx − δ_w ξ)₊ (2.6), with its two switches;
* frictional power P_f = μ H(p) |s| (§2), here with the smoothed slip magnitude;
* the regularised sign sgn_ε and smooth magnitude |s|_ε = s sgn_ε(s) (SPEC §4).

The scalar kernels are numba functions so that the time-stepping and residual kernels can
call them without Python overhead; a user law is compiled the same way on first use.
"""
from __future__ import annotations

import itertools
import math
from typing import Callable

import numba as nb

__all__ = [
    "paper_friction",
    "paper_friction_ds",
    "paper_friction_dtheta",
    "hardness",
    "hardness_dp",
    "contact_pressure",
    "sgn_eps",
    "sgn_eps_ds",
    "FrictionLaw",
    "FrictionLawError",
]


@nb.njit(cache=True)
def paper_friction(s_abs: float, theta_tip: float, lam1: float, lam2: float, lam3: float) -> float:
    """Friction coefficient (4.8): μ = ½ λ1 e^{−λ2 |s|} (1 + e^{−λ3 θ(0,t)}).

    The formula decreases with θ although the paper's text calls it increasing; it is
    implemented as printed (SPEC §2.1).
    """
    return 0.5 * lam1 * math.exp(-lam2 * s_abs) * (1.0 + math.exp(-lam3 * theta_tip))


@nb.njit(cache=True)
def paper_friction_ds(s_abs: float, theta_tip: float, lam1: float, lam2: float, lam3: float) -> float:
    """∂μ/∂|s| of (4.8)."""
    return -lam2 * paper_friction(s_abs, theta_tip, lam1, lam2, lam3)


@nb.njit(cache=True)
def paper_friction_dtheta(s_abs: float, theta_tip: float, lam1: float, lam2: float,
                          lam3: float) -> float:
    """∂μ/∂θ(0) of (4.8)."""
    return -0.5 * lam1 * math.exp(-lam2 * s_abs) * lam3 * math.exp(-lam3 * theta_tip)


@nb.njit(cache=True)
def hardness(p: float, delta_star: float) -> float:
    """Strömberg's wear-hardness law H(p) = p (1 − δ* p)₊; δ* = 0 gives Coulomb, H = p."""
    if delta_star == 0.0:
        return p
    return p * max(1.0 - delta_star * p, 0.0)


@nb.njit(cache=True)
def hardness_dp(p: float, delta_star: float) -> float:
    """dH/dp (one-sided where (·)₊ switches)."""
    if delta_star == 0.0:
        return 1.0
    if 1.0 - delta_star * p <= 0.0:
        return 0.0
    return 1.0 - 2.0 * delta_star * p


@nb.njit(cache=True)
def contact_pressure(p_star: float, alpha: float, theta_integral: float, delta_w: float,
                     xi: float) -> float:
    """Contact pressure (2.6): p = (p* + α ∫₀¹θ dx − δ_w ξ)₊.

    The switches ``thermal_expansion`` and ``wear_feedback`` are applied by passing α = 0 or
    δ_w = 0.
    """
    return max(p_star + alpha * theta_integral - delta_w * xi, 0.0)


@nb.njit(cache=True)
def sgn_eps(s: float, eps: float, kind: int) -> float:
    """Regularised sign: kind 0 → tanh(s/ε), kind 1 → s/√(s²+ε²), kind 3 → the fixed sign
    ``eps`` (±1) of a slip phase of the switching method."""
    if kind == 0:
        return math.tanh(s / eps)
    if kind == 1:
        return s / math.sqrt(s * s + eps * eps)
    return eps


@nb.njit(cache=True)
def sgn_eps_ds(s: float, eps: float, kind: int) -> float:
    """d sgn_ε / ds."""
    if kind == 0:
        t = math.tanh(s / eps)
        return (1.0 - t * t) / eps
    if kind == 1:
        q = s * s + eps * eps
        return eps * eps / (q * math.sqrt(q))
    return 0.0


REGULARIZATIONS = {"tanh": 0, "sqrt": 1}


#: The largest friction coefficient a user law may return (measured coefficients are O(1);
#: a law returning 1e300 only overflows the integrators).
MU_MAX = 1e3


class FrictionLawError(ValueError):
    """A user friction law returned a μ that is not finite and ≥ 0 (raised inside the kernels
    with args (μ, |s|, θ_tip); the solvers turn it into a :class:`~brake_mol.errors.SceneError`
    that names the law, the value and where)."""


class FrictionLaw:
    """A friction coefficient μ(|s|, θ_tip) usable by every solver.

    Parameters
    ----------
    mu : callable
        ``mu(s_abs, theta_tip) -> float``, written with ``math``/``numpy`` scalar functions
        so numba can compile it (it is compiled on first use).
    dmu_ds, dmu_dtheta : callable, optional
        Its partial derivatives. When omitted, central differences of ``mu`` are used by
        the solvers that need a Jacobian.
    name : str
        Shown in reports.

    Notes
    -----
    The paper's law (4.8) is built in and used when ``Scene.friction_law`` is ``None``.
    """

    def __init__(self, mu: Callable[[float, float], float],
                 dmu_ds: Callable[[float, float], float] | None = None,
                 dmu_dtheta: Callable[[float, float], float] | None = None,
                 name: str = "user") -> None:
        from brake_mol.errors import SceneError

        for what, fn in (("mu", mu), ("dmu_ds", dmu_ds), ("dmu_dtheta", dmu_dtheta)):
            if (fn is not None or what == "mu") and not callable(fn):
                raise SceneError(f"FrictionLaw: {what} = {fn!r}: must be a function "
                                 f"{what}(s_abs, theta_tip)" +
                                 (" (or None: central differences of mu)" if what != "mu"
                                  else ""))
        self.mu = mu
        self.dmu_ds = dmu_ds
        self.dmu_dtheta = dmu_dtheta
        self.name = name

    def __repr__(self) -> str:
        return f"FrictionLaw(name={self.name!r})"

    def compiled(self) -> tuple:
        """Numba-compiled (μ, ∂μ/∂s, ∂μ/∂θ), each a function of (s_abs, θ_tip).

        Compiled and tried once at (|s|, θ) = (0.1, 0): a law numba cannot compile, or
        that raises, is refused in one line naming it.
        """
        if not hasattr(self, "_compiled"):
            from brake_mol.errors import SceneError

            jitted = {what: _jit(fn) for fn, what in ((self.mu, "mu"), (self.dmu_ds, "dmu_ds"),
                                                      (self.dmu_dtheta, "dmu_dtheta"))
                      if fn is not None}
            for what, fn in jitted.items():
                try:
                    value = fn(0.1, 0.0)
                except nb.core.errors.NumbaError as exc:
                    first = next((ln.strip() for ln in str(exc).splitlines()
                                  if ln.strip() and not ln.startswith("-")), "")
                    raise SceneError(f"friction_law {self.name!r}: numba cannot compile {what}"
                                     f"(s_abs, theta_tip) — write it with math/numpy scalar "
                                     f"functions of two floats returning a float ({first})"
                                     ) from None
                except Exception as exc:  # noqa: BLE001 - the user's code, reported in one line
                    raise SceneError(f"friction_law {self.name!r}: {what}(0.1, 0.0) raised "
                                     f"{type(exc).__name__}: {exc}") from None
                if not isinstance(value, (float, int)):
                    raise SceneError(f"friction_law {self.name!r}: {what}(0.1, 0.0) returned "
                                     f"{type(value).__name__}, not a float")
            mu = jitted["mu"]
            if self.dmu_ds is not None:
                ds = jitted["dmu_ds"]
            else:
                @nb.njit
                def ds(s, th):
                    e = 1e-7 * (1.0 + abs(s))
                    return (mu(s + e, th) - mu(s - e, th)) / (2.0 * e)
            if self.dmu_dtheta is not None:
                dth = jitted["dmu_dtheta"]
            else:
                @nb.njit
                def dth(s, th):
                    e = 1e-7 * (1.0 + abs(th))
                    return (mu(s, th + e) - mu(s, th - e)) / (2.0 * e)
            self._compiled = (mu, ds, dth)
        return self._compiled


def _jit(fn):
    if isinstance(fn, nb.core.registry.CPUDispatcher):
        return fn
    return nb.njit(fn)


@nb.njit(cache=True)
def mu_law(s_abs, theta_tip, lam):
    """The friction law the kernels call: (4.8) with λ = lam[0:3].

    Kernels refer to it (and :func:`mu_law_grad`) by name; :func:`kernel_for` recompiles a
    kernel with these names bound to a user's law instead.
    """
    return paper_friction(s_abs, theta_tip, lam[0], lam[1], lam[2])


@nb.njit(cache=True)
def mu_law_grad(s_abs, theta_tip, lam):
    """(∂μ/∂|s|, ∂μ/∂θ) of :func:`mu_law`."""
    return (paper_friction_ds(s_abs, theta_tip, lam[0], lam[1], lam[2]),
            paper_friction_dtheta(s_abs, theta_tip, lam[0], lam[1], lam[2]))


_SPECIALISED: dict = {}


def kernel_for(kernel, scene):
    """``kernel`` (a cached numba function that calls ``mu_law``) for ``scene``'s friction law.

    The paper's law uses the cached kernel as it is. A user law gets a copy of the kernel's
    Python source compiled with ``mu_law``/``mu_law_grad`` bound to the user's functions
    (compiled once per law and kernel in a process).
    """
    law = scene.friction_law
    if law is None:
        return kernel
    key = (kernel, id(law))
    if key not in _SPECIALISED:
        import types

        mu, ds, dth = law.compiled()

        @nb.njit
        def user_mu(s_abs, theta_tip, lam):
            m = mu(s_abs, theta_tip)
            if not (m >= 0.0 and m <= MU_MAX):  # NaN fails both
                raise FrictionLawError(m, s_abs, theta_tip)
            return m

        @nb.njit
        def user_grad(s_abs, theta_tip, lam):
            return ds(s_abs, theta_tip), dth(s_abs, theta_tip)

        py = kernel.py_func
        g = dict(py.__globals__)
        g["mu_law"] = user_mu
        g["mu_law_grad"] = user_grad
        for name in py.__code__.co_names:  # helpers that call the law get the same binding
            dep = g.get(name)
            if getattr(getattr(dep, "py_func", None), "calls_mu_law", False):
                g[name] = kernel_for(dep, scene)
        fn = types.FunctionType(py.__code__, g, py.__name__, py.__defaults__, py.__closure__)
        # a name of its own: numba mangles symbols from module + qualified name + a per-process
        # counter, and kernels loaded from the on-disk cache link their callees by those names
        # (counters of the process that wrote the cache). A copy named like the original could
        # take the place of the paper-law helper inside a cached kernel loaded later.
        fn.__qualname__ = f"{py.__qualname__}__{_law_tag(law)}"
        _SPECIALISED[key] = (law, nb.njit(fn))
    return _SPECIALISED[key][1]


def _law_tag(law) -> str:
    """A process-unique identifier for a user law's specialised kernels."""
    if not hasattr(law, "_tag"):
        law._tag = f"user_law_{next(_LAW_COUNTER)}"
    return law._tag


_LAW_COUNTER = itertools.count(1)


def calls_mu_law(fn):
    """Mark a Python function (before ``numba.njit``) as calling :func:`mu_law`, so that
    :func:`kernel_for` rebinds the law inside it too."""
    fn.calls_mu_law = True
    return fn


def reference_scales(scene) -> dict:
    """Typical magnitudes of the unknowns, for absolute tolerances atol = rtol · scale.

    u: the static tip deflection λ1 p*/(3c²); v: max(hω0, that deflection times the first
    cantilever frequency 3.516 c); θ: the steady tip temperature γ λ1 p* hω0 / k_B; ω: ω0;
    ξ: the wear over the rigid-beam stopping time Jω0/(hλ1p*).
    """
    import numpy as np

    s = scene
    p_ref = max(float(np.max(s.p_star_at(np.linspace(0.0, s.t_end, 65)))), 1e-12)
    delta = max(s.lambda1 * p_ref / (3.0 * s.c2), 1e-12)
    t_ref = s.J * s.omega0 / (s.h * s.lambda1 * p_ref)
    return {
        "u": delta,
        "v": max(s.h * s.omega0, delta * 3.516 * math.sqrt(s.c2)),
        "theta": max(s.gamma * s.lambda1 * p_ref * s.h * s.omega0 / s.k_beam, 1e-6),
        "omega": s.omega0,
        "xi": max(s.xi0, s.k_wear * p_ref * s.h * s.omega0 * min(t_ref, s.t_end), 1e-12),
    }


def friction_parameters(scene):
    """The λ array handed to kernels."""
    import numpy as np

    return np.array([scene.lambda1, scene.lambda2, scene.lambda3])


def mu_law_value(scene, s_abs: float, theta_tip: float) -> float:
    """μ(|s|, θ_tip) of a scene's law, one scalar."""
    if scene.friction_law is None:
        return paper_friction(float(s_abs), float(theta_tip), scene.lambda1, scene.lambda2,
                              scene.lambda3)
    return float(scene.friction_law.compiled()[0](float(s_abs), float(theta_tip)))


def extreme_scales(scene, uses_eps: bool = True) -> list[str]:
    """The scene's characteristic numbers that lie beyond what double precision and the
    integrators resolve (each a sentence naming the input fields), for failure messages.

    In the scaled units (beam length 1): the beam's first period 2π/(3.516 c) and its
    Kelvin–Voigt damping rate d c² β₁⁴ against t_end, the rigid-beam stopping time
    J ω0/(h λ1 p*), the static tip deflection λ1 p*/(3c²), the tip temperature scale
    γ λ1 p* h ω0 / k_B, the heat time 1/k_B, ε against the slip speed h ω0, and the wheel's
    inertia at the tip J/h² against the beam's mass 1 (ε only when ``uses_eps``: the paper's
    scheme and the exact inclusion have none). Each must lie within about 1e±10 of its
    reference.
    """
    import numpy as np

    s = scene
    T = s.t_end
    p = max(float(np.max(s.p_star_at(np.linspace(0.0, T, 17)))), 0.0)
    free = s.omega_prescribed is None  # a driven wheel has no inertia or stop in play
    w = s.omega0 if free else float(np.max(s.drive_points()[1]))
    speed = "omega0" if free else "omega_prescribed"
    if free and p > 0:  # a free wheel stops within ~ a few rigid-beam stopping times
        with np.errstate(all="ignore"):
            T = min(T, float(1e3 * np.float64(s.J) * s.omega0 / (s.h * s.lambda1 * p)))
    out = []
    with np.errstate(all="ignore"):
        t_beam = 2 * math.pi / (3.516 * math.sqrt(s.c2))
        if T / t_beam > 1e10:
            out.append(f"c2 = {s.c2:g}: the beam's first period {t_beam:.3g} is {T / t_beam:.1e}"
                       " times shorter than t_end (valid: within 1e10)")
        rate = s.d * s.c2 * 1.8751**4
        if rate * T > 1e12:
            out.append(f"d = {s.d:g} with c2 = {s.c2:g}: the viscous damping rate d c^2 beta1^4"
                       f" = {rate:.3g} is {rate * T:.1e} per t_end (valid: below 1e12)")
        if free and p > 0 and s.h > 0:
            t_stop = float(np.float64(s.J) * s.omega0 / (np.float64(s.h) * s.lambda1 * p))
            if t_stop < 1e-12 * t_beam:
                out.append(f"J = {s.J:g}, p_star = {p:g}, h = {s.h:g}: the rigid-beam stopping "
                           f"time J omega0/(h lambda1 p*) = {t_stop:.3g} is "
                           f"{t_stop / t_beam:.1e} of the beam's first period (valid: above "
                           "1e-12)")
        u = s.lambda1 * p / (3 * s.c2)
        if u > 1e6:
            out.append(f"p_star = {p:g} with c2 = {s.c2:g}: the static tip deflection "
                       f"lambda1 p*/(3 c^2) = {u:.3g} (the beam has length 1; valid: below 1e6)")
        theta = float(np.float64(s.gamma) * s.lambda1 * p * s.h * w / s.k_beam)
        if theta > 1e12:
            out.append(f"p_star = {p:g}, {speed} = {w:g}, k_beam = {s.k_beam:g}: the tip temperature scale "
                       f"gamma lambda1 p* h omega0 / k_B = {theta:.3g} (valid: below 1e12)")
        if s.k_beam * T > 1e12:
            out.append(f"k_beam = {s.k_beam:g}: the heat time 1/k_B is {s.k_beam * T:.1e} times "
                       "shorter than t_end (valid: within 1e12)")
        if uses_eps and w > 0 and s.eps < 1e-10 * s.h * w:
            out.append(f"eps = {s.eps:g}: the regularisation is "
                       f"{float(np.float64(s.eps) / (s.h * w)):.1e} "
                       "of the slip speed h omega0 (valid: above 1e-10; friction='switching' has no "
                       "eps)")
        if uses_eps and w > 0 and s.eps > s.h * w:
            out.append(f"eps = {s.eps:g}: larger than the slip speed h {speed} = {s.h * w:g}, so "
                       "sgn_eps(s) ~ s/eps switches the friction nearly off (valid: eps well "
                       "below h omega)")
        if s.t_end < 1e-10 * t_beam:
            out.append(f"t_end = {s.t_end:g}: below 1e-10 of the beam's first period "
                       f"{t_beam:.3g}")
        if theta > 0 and s.alpha * theta > 1e12 * max(p, 1e-300):
            out.append(f"alpha = {s.alpha:g}: the thermal expansion alpha theta = "
                       f"{s.alpha * theta:.3g} dwarfs p* = {p:g} (valid: within 1e12 of p*)")
        inertia = float(np.float64(s.J) / np.float64(s.h) ** 2)  # inf if h² underflows
        if free and not 1e-12 < inertia < 1e14:
            out.append(f"J = {s.J:g}, h = {s.h:g}: the wheel's inertia at the tip J/h^2 = "
                       f"{inertia:.3g} against the beam's mass 1 (valid: 1e-12 to 1e14)")
    return out
