"""The wheel's block of the monolithic coupling (SPEC §5: θ_w carried in the one state vector).

A block owns the unknowns Y_w = (Θ, θ_w) — the wheel angle Θ (Θ' = ω, the patch's material
angle is φ_lab + Θ) and the wheel temperatures in the co-rotating frame — and supplies
everything of the wheel that an implicit integrator of the whole state needs: its rows of the
residual, its rows of the Newton matrix applied to a vector, its part of the preconditioner,
its scales and tolerances, a consistent initial state, and its outputs (:class:`WheelResult`).
It is given, at each call, what it reads from the mechanics: the patch power
P = (1 − γ)P_f, the tip displacement u(0) and the wheel speed ω — and, in a linearisation,
their changes δP, δu(0), δω in the direction at hand (:mod:`brake_mol.solvers.monolithic`
computes them from the mechanics' state). Its rows (SPEC §5, (2.13)–(2.16) in the material
frame):

    Θ' − ω = 0,
    M θ_w' + A θ_w − h* θ_amb ∫_{Γe} v − P L(u(0), Θ) = 0,

L the patch's weights on the face nodes (:meth:`~.operators.WheelField.patch`). Nothing reads
θ_w back in the paper's model, so the whole Newton matrix is block lower triangular,

    [ J_mm   0    0        ]
    [ −e_ω   c_j  0        ]
    [ C_m    C_Θ  c_j M + A ]

with C the derivatives of the patch source, d[P L] = L δP + P (∂L/∂u0 δu0 + ∂L/∂Θ δΘ); the
block's share of the exact inverse is the forward substitution after the mechanics' own solve:
z_Θ = (r_Θ + z_ω)/c_j, then z_θ = (c_j M + A)⁻¹ (r_θ − C z), the source's linearisation taken
at the preconditioner's set-up state.

:class:`NodalWheelBlock` holds θ_w as nodal values: the wheel block c_j M + A is solved
exactly by FFT in φ and one band LDLᵀ per Fourier mode
(:class:`~brake_mol.fem.cylinder.FourierBandSolver`), refactorised when c_j changes.
:class:`ModalWheelBlock` holds it in the eigenmodes of (A, M), θ_w = V η
(:mod:`brake_mol.fem.modes`, real and imaginary parts of the φ-Fourier coefficients as
unknowns): its rows are η' + Λ η − Vᵀ[P L(u(0), Θ) + b_amb] = 0, the wheel block c_j + Λ is
diagonal, and neither factorisation nor 3-D transform is needed — the patch load is projected
from its few face nodes.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.integrate import cumulative_trapezoid

from brake_mol.physics.heat import wheel_heat
from brake_mol.wheel.mesh import WheelMesh
from brake_mol.wheel.operators import WheelField
from brake_mol.wheel.patch import (
    add_patch_load,
    add_source_linearisation,
    source_linearisation_weights,
)
from brake_mol.wheel.result import WheelResult, warn_off_face

__all__ = ["WheelBlock", "NodalWheelBlock", "ModalWheelBlock"]


class WheelBlock:
    """What the nodal and modal blocks share: the field, Θ, scales, the recorded outputs.

    Parameters
    ----------
    scene : Scene
    mesh : WheelMesh, optional
        Default: :meth:`WheelMesh.for_scene` over the whole outer face (track (h, R)) — the
        patch's path is not known before the run.
    snapshot_times : sequence of float, "auto" or None
        Times at which the contact face is kept ("auto": four evenly spaced, end included).

    Attributes
    ----------
    field : WheelField
    n_wheel : int
        Unknowns of the wheel temperature (θ_w or η); the block's ``size`` is 1 + n_wheel
        (Θ first).
    setup_time : float
        Seconds spent building the block's operators (the modal block's eigenmodes).
    n_factor : int
        Factorisations of the wheel block done so far.

    A variant supplies, on its slices (Y_w, Y_w', residual, …) of the whole state:
    ``initial_temperature()``, ``consistent_rates(res, yp)``, ``residual(y, yp, res, P, u0,
    ω)``, ``precond_setup(c_j, P, u0, Θ)`` / ``precond_solve(r, z, δω, δP, δu0)``,
    ``jv_setup(P, u0, Θ)`` / ``jv(v, Jv, c_j, δω, δP, δu0)`` and ``observe(t, y, P, u0)``.
    """

    basis = ""

    def __init__(self, scene, mesh: WheelMesh | None = None, snapshot_times="auto") -> None:
        if mesh is None:  # the patch's path is not known before the run: the whole outer face
            mesh = WheelMesh.for_scene(scene, track=(scene.h, scene.R))
        self.scene = scene
        self.field = WheelField(scene, mesh)
        self.n_wheel = self.field.mesh.size
        self.setup_time = 0.0
        self.n_factor = 0
        if isinstance(snapshot_times, str):
            snapshot_times = np.linspace(0.0, scene.t_end, 5)[1:]
        self._snap_times = [] if snapshot_times is None else sorted(map(float, snapshot_times))
        self._rows: list = []
        self._snapshots: list = []
        self._snapshot_t: list = []
        self._off = 0.0
        self._cj = 1.0

    @property
    def size(self) -> int:
        """Unknowns of the block: Θ and the wheel temperature's."""
        return 1 + self.n_wheel

    # ---------------------------------------------------------------- tolerances
    def temperature_scale(self) -> float:
        """Typical wheel temperature rise: (1 − γ) P_ref / (π r_p k_w), P_ref = λ1 p* h ω0."""
        s = self.scene
        p_ref = float(np.max(s.p_star_at(np.linspace(0.0, s.t_end, 65))))
        power = wheel_heat(s.gamma, s.lambda1 * p_ref * s.h * s.omega0)
        return max(power / (math.pi * s.patch_radius * s.k_wheel), 1e-6)

    def scales(self) -> np.ndarray:
        """Typical magnitudes: 1 (radian) for Θ, :meth:`temperature_scale` for the rest."""
        sc = np.empty(self.size)
        sc[0] = 1.0
        sc[1:] = self.temperature_scale()
        return sc

    def atol_vector(self, rtol: float, atol: float | None) -> np.ndarray:
        """Absolute tolerances: rtol × :meth:`scales`, or the user's scalar."""
        return rtol * self.scales() if atol is None else np.full(self.size, float(atol))

    # ---------------------------------------------------------------- set-up
    def initial_state(self, omega: float) -> tuple[np.ndarray, np.ndarray]:
        """(Y_w, Y_w') at t = 0: Θ = 0, Θ' = ω, θ_w = θ_w0 and its rate left 0; complete the
        rate with :meth:`consistent_rates` from the residual there."""
        y, yp = np.zeros(self.size), np.zeros(self.size)
        y[1:] = self.initial_temperature()
        yp[0] = omega
        return y, yp

    def start(self, y0: np.ndarray) -> None:
        """The integration starts from Y_w = ``y0`` (the heat stored is counted from it)."""

    # ---------------------------------------------------------------- the Newton matrix
    def precond_setup(self, cj: float, P: float, u0: float, angle: float) -> None:
        """Store the source's linearisation (the patch at (u0, Θ) and P) and c_j for
        :meth:`precond_solve`."""
        self._cj = cj
        self._P_setup, self._patch_setup = P, self._patch_copy(u0, angle)

    def jv_setup(self, P: float, u0: float, angle: float) -> None:
        """Store the source's linearisation at the current iterate for :meth:`jv`."""
        self._P_jt, self._patch_jt = P, self._patch_copy(u0, angle)

    def _patch_copy(self, u0, angle):
        nodes, w, wu, wpsi, _ = self.field.patch(u0, angle)
        return nodes.copy(), w.copy(), wu.copy(), wpsi.copy()

    # ---------------------------------------------------------------- outputs
    def _record(self, t, row, face) -> None:
        """Append one output row; keep the face (material frame) at the snapshot times."""
        self._rows.append(row)
        while self._snap_times and self._snap_times[0] <= t + 1e-12:
            self._snap_times.pop(0)
            self._snapshot_t.append(t)
            self._snapshots.append(face())

    def result(self, stacklevel: int = 4, **stats) -> WheelResult:
        """The recorded outputs: contact, peak and lowest temperature, heat stored, heat in
        (∫P dt) and lost (∫∫_Γe h*(θ − θ_amb) dS dt) by the trapezoid rule on the output
        times, face snapshots; ``stats`` joins the wheel's own statistics."""
        R = np.array(self._rows)
        t, P, loss = R[:, 0], R[:, 4], R[:, 5]
        trap = lambda f: cumulative_trapezoid(f, t, initial=0.0)
        warn_off_face(self.scene, self._off, stacklevel=stacklevel)
        mesh = self.field.mesh
        stats = {
            "coupling": "monolithic",
            "h": self.scene.h,
            "mesh": mesh.shape,
            "unknowns": self.n_wheel,
            "factorisations": self.n_factor,
            "patch_off_face": self._off,
            **stats,
        }
        return WheelResult(
            t=t,
            contact_temperature=R[:, 1],
            max_temperature=R[:, 2],
            heat=R[:, 3],
            heat_in=trap(P),
            heat_lost=trap(loss),
            snapshot_t=np.array(self._snapshot_t),
            snapshots=self._snapshots,
            angles=R[:, 6],
            model="field",
            stats=stats,
            mesh=mesh,
            min_temperature=R[:, 7],
        )


class NodalWheelBlock(WheelBlock):
    """θ_w as nodal values on the :class:`WheelMesh`; the wheel block c_j M + A solved by
    :class:`~brake_mol.fem.cylinder.FourierBandSolver` (exact), factorised at the first
    set-up and again whenever c_j changes."""

    basis = "nodal"

    def __init__(self, scene, mesh: WheelMesh | None = None, snapshot_times="auto") -> None:
        super().__init__(scene, mesh, snapshot_times)
        self._fourier = None  # built at the first set-up
        self._rhs = np.zeros(self.n_wheel)

    def initial_temperature(self) -> np.ndarray:
        return np.full(self.n_wheel, self.scene.theta_w0)

    def consistent_rates(self, res: np.ndarray, yp: np.ndarray) -> None:
        """θ_w' = M⁻¹(−res) from the residual ``res`` evaluated with θ_w' = 0
        (res = A θ − loads), into ``yp``."""
        S = self.field.fourier_solver()
        S.factor(1.0, 0.0)
        yp[1:] = S.solve(-res[1:])

    def residual(self, y, yp, res, P, u0, omega) -> None:
        """The block's rows into ``res``: Θ' − ω; M θ_w' + A θ_w − b_amb − P L(u0, Θ)."""
        W = self.field
        res[0] = yp[0] - omega
        nodes, w, _, _, _ = W.patch(u0, y[0])
        rw = res[1:]
        W.apply(1.0, yp[1:], 1.0, y[1:], out=rw)
        rw -= W.ambient_load
        add_patch_load(rw, nodes, w, -P)

    def precond_setup(self, cj, P, u0, angle) -> None:
        super().precond_setup(cj, P, u0, angle)
        if self._fourier is None:
            self._fourier = self.field.fourier_solver()
        if self._fourier.coefficients != (cj, 1.0):
            self._fourier.factor(cj, 1.0)
            self.n_factor += 1

    def precond_solve(self, r, z, domega, dp, du) -> None:
        """z = the block's rows of J⁻¹ r, given the mechanics' solution through δω = z_ω,
        δP, δu0: z_Θ = (r_Θ + δω)/c_j, z_θ = (c_j M + A)⁻¹(r_θ + L δP + P (∂L/∂u0 δu0 +
        ∂L/∂Θ z_Θ))."""
        z[0] = (r[0] + domega) / self._cj
        rhs = self._rhs
        rhs[:] = r[1:]
        nodes, w, wu, wpsi = self._patch_setup
        add_source_linearisation(rhs, nodes, w, wu, wpsi, self._P_setup, dp, du, z[0], 1.0)
        z[1:] = self._fourier.solve(rhs)

    def jv(self, v, Jv, cj, domega, dp, du) -> None:
        """The block's rows of J v: c_j v_Θ − δω; (c_j M + A) v_θ − C (δP, δu0, v_Θ)."""
        Jv[0] = cj * v[0] - domega
        out = Jv[1:]
        self.field.apply(cj, v[1:], 1.0, v[1:], out=out)
        nodes, w, wu, wpsi = self._patch_jt
        add_source_linearisation(out, nodes, w, wu, wpsi, self._P_jt, dp, du, v[0], -1.0)

    def observe(self, t, y, P, u0) -> None:
        """Record the outputs at (t, Y_w) (once per time: a repeated t is skipped)."""
        W, s = self.field, self.scene
        th = y[1:]
        nodes, w, _, _, off = W.patch(u0, y[0])
        self._off = max(self._off, off)
        if not self._rows or t > self._rows[-1][0]:
            self._record(
                t,
                (
                    t,
                    float(w @ th[nodes]),
                    float(th.max()),
                    float(W.volume_weights @ th) - s.theta_w0 * W.volume_weights.sum(),
                    P,
                    float(W.robin_weights @ th) - float(W.ambient_load.sum()),
                    float(y[0]),
                    float(th.min()),
                ),
                lambda: W.face(th).copy(),
            )


class ModalWheelBlock(WheelBlock):
    """θ_w = V η in the eigenmodes of (A, M) (:class:`~brake_mol.fem.modes.TensorModes`).

    The wheel block of the Newton matrix is c_j + Λ, diagonal: the preconditioner is exact
    with no factorisation and no 3-D transform — one projection of the source's
    linearisation and a division. The error test sees η through its largest effect on the
    contact face: atol_p = atol_θ / max_face |θ_p|, |θ_p| the face temperature of a unit η_p.
    Heat content and Robin loss read only the m = 0 coefficients (uniform weights in φ).
    """

    basis = "modal"

    def __init__(self, scene, mesh: WheelMesh | None = None, snapshot_times="auto") -> None:
        super().__init__(scene, mesh, snapshot_times)
        W = self.field
        c0 = time.perf_counter()
        self.modes = T = W.modes()
        self.setup_time += time.perf_counter() - c0
        self.nm_phi, self.nl, self.nr = T.lam.shape
        self.K = K = T.lam.size
        self.n_wheel = 2 * K
        self._lam2 = np.repeat(T.lam.reshape(-1), 2)
        pairs = lambda z: np.ascontiguousarray(np.stack([z.real, z.imag], -1).reshape(-1))
        self._g_amb = pairs(T.project(W.ambient_load))
        nphi = W.mesh.phi.size
        self._cH = T.project(W.volume_weights)[0].real.reshape(-1) / nphi
        self._cR = T.project(W.robin_weights)[0].real.reshape(-1) / nphi
        self._amb_total = float(W.ambient_load.sum())
        self._G = np.zeros(self.n_wheel)
        self._wc = np.zeros(W.patch_size)
        self._diag_cj = None
        # face influence of each modal unknown (rfft synthesis: 1/n for m = 0, n/2, else 2/n)
        m = np.arange(self.nm_phi)
        cm = np.where((m == 0) | (2 * m == nphi), 1.0, 2.0) / nphi
        infl = cm[:, None] * np.abs(T.face_weights).max(axis=1)  # (m, l·q)
        infl2 = np.repeat(infl.reshape(-1), 2)
        im = np.zeros((self.nm_phi, self.nl * self.nr, 2), bool)
        im[:, :, 1] = True
        dead = im.reshape(-1) & np.repeat(cm.reshape(-1) == 1.0 / nphi, self.nl * self.nr * 2)
        infl2[dead] = 0.0  # imaginary parts of m = 0, n/2: identically zero
        self._influence = infl2

    # ---------------------------------------------------------------- set-up
    def atol_vector(self, rtol: float, atol: float | None) -> np.ndarray:
        out = np.empty(self.size)
        out[0] = rtol * 1.0 if atol is None else float(atol)
        a_theta = rtol * self.temperature_scale() if atol is None else float(atol)
        with np.errstate(divide="ignore"):
            out[1:] = np.where(self._influence > 0, a_theta / self._influence, 1e30)
        return out

    def initial_temperature(self) -> np.ndarray:
        W = self.field
        eta = self.modes.coefficients(np.full(W.mesh.size, self.scene.theta_w0), W.M)
        return np.stack([eta.real, eta.imag], -1).reshape(-1)

    def consistent_rates(self, res: np.ndarray, yp: np.ndarray) -> None:
        """η' = −res from the residual evaluated with η' = 0 (res = Λη − loads)."""
        yp[1:] = -res[1:]

    def start(self, y0: np.ndarray) -> None:
        self._eta0_m0 = y0[1 : 1 + 2 * self.nl * self.nr : 2].copy()

    # ---------------------------------------------------------------- residual
    def _project(self, nodes, weights) -> None:
        """self._G = Vᵀ of the load with ``weights`` on the face ``nodes``."""
        self.modes.face_load(nodes, weights, self._G)

    def residual(self, y, yp, res, P, u0, omega) -> None:
        """The block's rows into ``res``: Θ' − ω; η' + Λη − Vᵀ(P L(u0, Θ) + b_amb)."""
        res[0] = yp[0] - omega
        nodes, w, _, _, _ = self.field.patch(u0, y[0])
        self._project(nodes, P * w)
        rw = res[1:]
        np.multiply(self._lam2, y[1:], out=rw)
        rw += yp[1:]
        rw -= self._G
        rw -= self._g_amb

    # ---------------------------------------------------------------- the Newton matrix
    def precond_setup(self, cj, P, u0, angle) -> None:
        super().precond_setup(cj, P, u0, angle)
        if self._diag_cj != cj:  # (c_j + Λ)⁻¹, only when c_j changed
            self._diag = 1.0 / (cj + self._lam2)
            self._diag_cj = cj

    def precond_solve(self, r, z, domega, dp, du) -> None:
        """z_Θ = (r_Θ + δω)/c_j, z_η = (c_j + Λ)⁻¹ (r_η + Vᵀ C (δP, δu0, z_Θ))."""
        z[0] = (r[0] + domega) / self._cj
        nodes, w, wu, wpsi = self._patch_setup
        source_linearisation_weights(w, wu, wpsi, self._P_setup, dp, du, z[0], self._wc)
        self._project(nodes, self._wc)
        zw = z[1:]
        np.add(r[1:], self._G, out=zw)
        zw *= self._diag

    def jv(self, v, Jv, cj, domega, dp, du) -> None:
        """c_j v_Θ − δω; (c_j + Λ) v_η − Vᵀ C (δP, δu0, v_Θ)."""
        Jv[0] = cj * v[0] - domega
        nodes, w, wu, wpsi = self._patch_jt
        source_linearisation_weights(w, wu, wpsi, self._P_jt, dp, du, v[0], self._wc)
        self._project(nodes, self._wc)
        out = Jv[1:]
        np.add(self._lam2, cj, out=out)
        out *= v[1:]
        out -= self._G

    # ---------------------------------------------------------------- outputs
    def observe(self, t, y, P, u0) -> None:
        """Record the outputs at (t, Y_w): the face reconstructed from η (once per time)."""
        if not self._rows or t > self._rows[-1][0]:
            W, T = self.field, self.modes
            eta = y[1:]
            nodes, w, _, _, off = W.patch(u0, y[0])
            self._off = max(self._off, off)
            face = T.face(
                np.ascontiguousarray(eta).view(np.complex128).reshape(self.nm_phi, self.nl, self.nr)
            ).reshape(-1)
            m0 = eta[: 2 * self.nl * self.nr : 2]
            self._record(
                t,
                (
                    t,
                    float(w @ face[nodes // W.mesh.x.size]),
                    float(face.max()),
                    float(self._cH @ m0) - float(self._cH @ self._eta0_m0),
                    P,
                    float(self._cR @ m0) - self._amb_total,
                    float(y[0]),
                    float(face.min()),
                ),
                lambda: face.reshape(self.nr, W.mesh.phi.size).copy(),
            )

    def result(self, stacklevel: int = 4, **stats) -> WheelResult:
        out = super().result(stacklevel + 1, **stats)
        out.stats.update(basis="modal", modes=self.K, unknowns=self.field.mesh.size)
        return out
