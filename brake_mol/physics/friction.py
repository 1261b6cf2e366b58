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
from collections.abc import Callable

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
    "bad_mu_text",
]


@nb.njit(cache=True)
def paper_friction(s_abs: float, theta_tip: float, lam1: float, lam2: float, lam3: float) -> float:
    """Friction coefficient (4.8): μ = ½ λ1 e^{−λ2 |s|} (1 + e^{−λ3 θ(0,t)}).

    The formula decreases with θ although the paper's text calls it increasing; it is
    implemented as printed (SPEC §2.1).
    """
    return 0.5 * lam1 * math.exp(-lam2 * s_abs) * (1.0 + math.exp(-lam3 * theta_tip))


@nb.njit(cache=True)
def paper_friction_ds(
    s_abs: float, theta_tip: float, lam1: float, lam2: float, lam3: float
) -> float:
    """∂μ/∂|s| of (4.8)."""
    return -lam2 * paper_friction(s_abs, theta_tip, lam1, lam2, lam3)


@nb.njit(cache=True)
def paper_friction_dtheta(
    s_abs: float, theta_tip: float, lam1: float, lam2: float, lam3: float
) -> float:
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
def contact_pressure(
    p_star: float, alpha: float, theta_integral: float, delta_w: float, xi: float
) -> float:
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


def bad_mu_text(name: str, mu: float, s_abs: float, theta_tip: float) -> str:
    """The one line that refuses a user law's μ outside [0, :data:`MU_MAX`] (or NaN)."""
    return (
        f"friction_law {name!r} returned mu = {mu!r} at |s| = {s_abs:.6g}, theta_tip = "
        f"{theta_tip:.6g}: a friction coefficient must be finite, >= 0 and <= {MU_MAX:g}"
    )


class FrictionLawError(ValueError):
    """A user friction law returned a μ that is not finite and ≥ 0 (raised inside the kernels
    with args (μ, |s|, θ_tip); the solvers turn it into a :class:`~brake_mol.errors.SceneError`
    that names the law, the value and where)."""


class FrictionLaw:
    """A friction coefficient μ(``|s|``, θ_tip) usable by every solver.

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

    def __init__(
        self,
        mu: Callable[[float, float], float],
        dmu_ds: Callable[[float, float], float] | None = None,
        dmu_dtheta: Callable[[float, float], float] | None = None,
        name: str = "user",
    ) -> None:
        from brake_mol.errors import SceneError

        for what, fn in (("mu", mu), ("dmu_ds", dmu_ds), ("dmu_dtheta", dmu_dtheta)):
            if (fn is not None or what == "mu") and not callable(fn):
                raise SceneError(
                    f"FrictionLaw: {what} = {fn!r}: must be a function "
                    f"{what}(s_abs, theta_tip)"
                    + (" (or None: central differences of mu)" if what != "mu" else "")
                )
        self.mu = mu
        self.dmu_ds = dmu_ds
        self.dmu_dtheta = dmu_dtheta
        self.name = name

    def __repr__(self) -> str:
        return f"FrictionLaw(name={self.name!r})"

    def compiled(self) -> tuple:
        """Numba-compiled (μ, ∂μ/∂s, ∂μ/∂θ), each a function of (s_abs, θ_tip).

        Compiled and tried once at (``|s|``, θ) = (0.1, 0): a law numba cannot compile, that
        raises, or whose μ there is not finite, ≥ 0 and ≤ :data:`MU_MAX`, is refused in one
        line naming it (before the solvers' kernels compile for it).
        """
        if not hasattr(self, "_compiled"):
            from brake_mol.errors import SceneError

            jitted = {
                what: _jit(fn)
                for fn, what in (
                    (self.mu, "mu"),
                    (self.dmu_ds, "dmu_ds"),
                    (self.dmu_dtheta, "dmu_dtheta"),
                )
                if fn is not None
            }
            for what, fn in jitted.items():
                try:
                    value = fn(0.1, 0.0)
                except nb.core.errors.NumbaError as exc:
                    first = next(
                        (
                            ln.strip()
                            for ln in str(exc).splitlines()
                            if ln.strip() and not ln.startswith("-")
                        ),
                        "",
                    )
                    raise SceneError(
                        f"friction_law {self.name!r}: numba cannot compile {what}"
                        f"(s_abs, theta_tip) — write it with math/numpy scalar "
                        f"functions of two floats returning a float ({first})"
                    ) from None
                except Exception as exc:  # noqa: BLE001 - the user's code, reported in one line
                    raise SceneError(
                        f"friction_law {self.name!r}: {what}(0.1, 0.0) raised "
                        f"{type(exc).__name__}: {exc}"
                    ) from None
                if not isinstance(value, (float, int)):
                    raise SceneError(
                        f"friction_law {self.name!r}: {what}(0.1, 0.0) returned "
                        f"{type(value).__name__}, not a float"
                    )
                if what == "mu" and not (0.0 <= value <= MU_MAX):  # NaN fails both
                    # refused before the kernels compile for it (seconds), as the run would
                    raise SceneError(bad_mu_text(self.name, value, 0.1, 0.0) + " (the trial call)")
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
    return (
        paper_friction_ds(s_abs, theta_tip, lam[0], lam[1], lam[2]),
        paper_friction_dtheta(s_abs, theta_tip, lam[0], lam[1], lam[2]),
    )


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


def friction_parameters(scene):
    """The λ array handed to kernels."""
    import numpy as np

    return np.array([scene.lambda1, scene.lambda2, scene.lambda3])


def mu_law_value(scene, s_abs: float, theta_tip: float) -> float:
    """μ(|s|, θ_tip) of a scene's law, one scalar."""
    if scene.friction_law is None:
        return paper_friction(
            float(s_abs), float(theta_tip), scene.lambda1, scene.lambda2, scene.lambda3
        )
    return float(scene.friction_law.compiled()[0](float(s_abs), float(theta_tip)))
