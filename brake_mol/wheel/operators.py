"""The wheel heat equation's operators in the co-rotating frame (SPEC §5, (2.13)–(2.16)).

Q1 elements on a :class:`~.mesh.WheelMesh`: tensor products of 1-D P1 matrices with the
weight r of the cylindrical volume element (:mod:`brake_mol.fem.cylinder`). Robin loss
h*(θ_amb − θ) on both faces and the rim (Γ_e of SPEC §2.8; kept under the moving patch too —
it covers (r_p/R)² of the face, 0.16 % by default, and leaving it out would make A
time-dependent). :class:`WheelField` holds M, A, their tensor-sweep products and solvers, the
eigenmodes of (A, M), and the patch load (the disc quadrature of :mod:`.patch`).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import scipy.sparse as sp

from brake_mol.fem.cylinder import (
    FourierBandSolver,
    circulant_eigenvalues,
    kron3_apply,
    lumped_mix,
    p1_matrices,
    tridiagonal,
)
from brake_mol.fem.modes import TensorModes
from brake_mol.wheel.mesh import MASS_LUMPING, WheelMesh
from brake_mol.wheel.patch import patch_weights

__all__ = ["WheelField"]


class WheelField:
    """Mass M, conduction + Robin matrix A and the patch load of the wheel heat equation
    (2.13)–(2.16) in the co-rotating frame, on a :class:`WheelMesh`.

    M θ' + A θ = b_amb + (1 − γ) P_f(t) L(u(0,t), Θ(t)), with b_amb = h* θ_amb ∫_{Γe} v and
    L the patch's distribution over the face nodes (weights summing to one).
    """

    def __init__(self, scene, mesh: WheelMesh | None = None) -> None:
        self.scene = scene
        self.mesh = m = mesh or WheelMesh.for_scene(scene)
        self.mass = mass = m.mass
        nr, nphi, nx = m.shape
        k, hs = scene.k_wheel, scene.h_exchange
        Mr, Kr = p1_matrices(m.r, weight=lambda r: r)
        Mr_inv, _ = p1_matrices(m.r, weight=lambda r: 1.0 / r)
        Mp, Kp = p1_matrices(m.phi, periodic=True)
        Mx, Kx = p1_matrices(m.x)
        ex = sp.diags(np.eye(nx)[0] + np.eye(nx)[-1])  # faces x = −h_w and x = 0
        eR = sp.csr_matrix(([m.r[-1]], ([nr - 1], [nr - 1])), shape=(nr, nr))  # rim r = R
        c = MASS_LUMPING[mass]
        mix = lambda T: lumped_mix(T, c)
        Mxc = mix(Mx)  # x-mass of M and of the conduction terms alike
        Ar = k * Kr + hs * eR  # ⊗ Mp ⊗ Mxc
        Kr_phi = k * Mr_inv  # ⊗ Kp ⊗ Mxc  (the (1/r²)∂φ² term times r)
        Ax = k * Kx + hs * ex  # Mr ⊗ Mp ⊗
        self._tri = tuple(
            tridiagonal(T, periodic=T is Mp or T is Kp) for T in (Mr, Ar, Kr_phi, Mp, Kp, Mxc, Ax)
        )
        self._work = tuple(np.zeros(m.size) for _ in range(3))
        self._mass_out = np.zeros(m.size)
        self._shape = np.array(m.shape, dtype=np.int64)
        # the 1-D factors every operator is built from (consistent ones, the lumping c)
        self._f = SimpleNamespace(
            Mr=Mr, Ar=Ar, Kr_phi=Kr_phi, Mp=Mp, Kp=Kp, Mx=Mx, Mxc=Mxc, Ax=Ax, ex=ex, eR=eR, c=c
        )
        # lumped: a diagonal M (the discrete maximum principle's); mixed: its own factors
        rowsum = lambda T: np.asarray(T.sum(axis=1)).ravel()
        k3 = lambda a, b, c: np.kron(np.kron(a, b), c)
        self._diag_mass = k3(rowsum(Mr), rowsum(Mp), rowsum(Mx)) if c == 1.0 else None
        self._mass_tri = (
            None
            if c in (0.0, 1.0)
            else tuple(tridiagonal(mix(T), periodic=T is Mp) for T in (Mr, Mp, Mx))
        )
        self._modes = None
        self.ones = np.ones(m.size)
        # ∫θ dV = wᵀθ and ∫_Γe h* θ dS = wᵀθ: tensor products of 1-D row sums (every lumping
        # keeps the row sums of the consistent factors)
        self.volume_weights = k3(rowsum(Mr), rowsum(Mp), rowsum(Mx))
        self.robin_weights = hs * (
            k3(rowsum(Mr), rowsum(Mp), rowsum(ex)) + k3(rowsum(eR), rowsum(Mp), rowsum(Mx))
        )
        self.ambient_load = scene.theta_amb * self.robin_weights
        # disc quadrature of the patch: polar Gauss, area-weighted, fixed in patch coordinates,
        # finer than the mesh under the patch so that the load does not alias with the grid
        across = scene.patch_radius / (2 * np.pi * scene.h / nphi)
        nr_q, na_q = max(8, int(math.ceil(3 * across))), max(48, int(math.ceil(16 * across)))
        gr, gw = np.polynomial.legendre.leggauss(nr_q)
        rho = 0.5 * (gr + 1) * scene.patch_radius
        wr = 0.5 * gw * scene.patch_radius * rho
        alpha = np.arange(na_q) * 2 * np.pi / na_q
        self.q_dy = (rho[:, None] * np.cos(alpha)[None, :]).ravel()
        self.q_dz = (rho[:, None] * np.sin(alpha)[None, :]).ravel()
        self.q_w = (wr[:, None] * np.full(na_q, 2 * np.pi / na_q)[None, :]).ravel()
        self.q_w /= self.q_w.sum()  # weights of the patch average (sum to 1)
        #: entries of the patch's face weights: four face nodes per quadrature point
        self.patch_size = nq4 = 4 * self.q_w.size
        #: the work arrays :meth:`patch` fills and returns (nodes, w, ∂w/∂u, ∂w/∂Θ), which
        #: the patch kernels (:mod:`.patch`) take after :attr:`patch_quadrature`
        self.patch_buffers = (
            np.zeros(nq4, dtype=np.int64),
            np.zeros(nq4),
            np.zeros(nq4),
            np.zeros(nq4),
        )
        #: the quadrature arguments of :func:`~.patch.patch_weights` and the kernels built on
        #: it: (h, dy, dz, weights of the disc points, ring radii, sectors, layers)
        self.patch_quadrature = (scene.h, self.q_dy, self.q_dz, self.q_w, m.r, nphi, nx)

    # ---------------------------------------------------------------- operators
    @property
    def M(self) -> sp.csr_matrix:
        """The mass matrix Mr_c ⊗ Mp_c ⊗ Mx_c as a sparse matrix (built on first use; the
        solvers use tensor sweeps instead)."""
        if not hasattr(self, "_M"):
            f = self._f
            self._M = _kron3(lumped_mix(f.Mr, f.c), lumped_mix(f.Mp, f.c), f.Mxc)
        return self._M

    @property
    def A(self) -> sp.csc_matrix:
        """Conduction + Robin: Ar ⊗ Mp ⊗ Mx_c + Kr_φ ⊗ Kp ⊗ Mx_c + Mr ⊗ Mp ⊗ Ax (sparse)."""
        if not hasattr(self, "_A"):
            f = self._f
            self._A = (
                _kron3(f.Ar, f.Mp, f.Mxc) + _kron3(f.Kr_phi, f.Kp, f.Mxc) + _kron3(f.Mr, f.Mp, f.Ax)
            ).tocsc()
        return self._A

    @property
    def robin(self) -> sp.csr_matrix:
        """The Robin part of A: h* ∫_Γe θ v on the faces x = 0, −h_w and the rim (sparse)."""
        if not hasattr(self, "_robin"):
            f = self._f
            self._robin = self.scene.h_exchange * (
                _kron3(f.Mr, f.Mp, f.ex) + _kron3(f.eR, f.Mp, f.Mxc)
            )
        return self._robin

    def apply(
        self, a: float, v: np.ndarray, b: float, w: np.ndarray, out: np.ndarray | None = None
    ) -> np.ndarray:
        """a M v + b A w by tensor-product sweeps (no 3-D sparse product)."""
        out = np.empty(self.mesh.size) if out is None else out
        if self._diag_mass is None and self._mass_tri is None:
            kron3_apply(a, v, b, w, *self._tri, self._shape, out, *self._work)
            return out
        kron3_apply(0.0, v, b, w, *self._tri, self._shape, out, *self._work)
        if a != 0.0:
            if self._diag_mass is not None:
                out += a * self._diag_mass * v
            else:  # the mixed mass: the same sweeps with its factors and b = 0
                Mr, _, Kr_phi, Mp, Kp, Mx, _ = self._tri
                mr, mp, mx = self._mass_tri
                tmp = self._mass_out
                kron3_apply(
                    a, v, 0.0, v, mr, Mr, Kr_phi, mp, Kp, mx, Mx, self._shape, tmp, *self._work
                )
                out += tmp
        return out

    def fourier_solver(self) -> FourierBandSolver:
        """A solver of (a M + b A) z = f, exact, by FFT in φ and band LDLᵀ per mode."""
        f = self._f
        return FourierBandSolver(f.Mr, f.Ar, f.Kr_phi, f.Mx, f.Ax, self.mesh.phi.size, f.c)

    def modes(self) -> TensorModes:
        """The eigenmodes of (A, M) (:class:`~brake_mol.fem.modes.TensorModes`), built once."""
        if self._modes is None:
            f, n_phi = self._f, self.mesh.phi.size
            self._modes = TensorModes(
                f.Mr,
                f.Ar,
                f.Kr_phi,
                lumped_mix(f.Mr, f.c),
                n_phi,
                *circulant_eigenvalues(n_phi, f.c),
                f.Mxc,
                f.Ax,
            )
        return self._modes

    def solver(self, a: float, b: float):
        """A solve of (a M + b A) z = rhs, factorised once for this (a, b)."""
        S = self.fourier_solver()
        S.factor(a, b)
        return S.solve

    # ---------------------------------------------------------------- the patch
    def patch(self, u_tip: float, angle: float):
        """Face nodes, weights and their derivatives w.r.t. u(0) and the wheel angle Θ of the
        patch average at lab position (u_tip, h), the wheel turned by ``angle``.

        Returns (nodes, w, ∂w/∂u, ∂w/∂Θ, off), off the fraction of the patch beyond the rim
        (clamped onto it: the heat still enters the wheel).
        """
        nodes, w, wu, wpsi = self.patch_buffers
        off = patch_weights(float(u_tip), float(angle), *self.patch_quadrature, nodes, w, wu, wpsi)
        return nodes, w, wu, wpsi, off

    def patch_load(self, u_tip: float, angle: float, power: float) -> np.ndarray:
        """Load ∫_patch q v dS of the flux q = power/|patch| (power = (1−γ)P_f)."""
        nodes, w, _, _, _ = self.patch(u_tip, angle)
        b = np.zeros(self.mesh.size)
        np.add.at(b, nodes, power * w)
        return b

    def contact_temperature(self, theta: np.ndarray, u_tip: float, angle: float) -> float:
        """Patch-averaged temperature of the face under the contact (lab frame)."""
        nodes, w, _, _, _ = self.patch(u_tip, angle)
        return float(w @ theta[nodes])

    def face_values(self, r: np.ndarray, phi: np.ndarray):
        """Indices and bilinear weights of the face x = 0 nodes around points (r, φ)."""
        m = self.mesh
        nr, nphi, nx = m.shape
        i = np.clip(np.searchsorted(m.r, r) - 1, 0, nr - 2)
        tr = np.clip((r - m.r[i]) / (m.r[i + 1] - m.r[i]), 0.0, 1.0)
        s = np.mod(phi, 2 * np.pi) / (2 * np.pi / nphi)
        j = np.floor(s).astype(int) % nphi
        tp = s - np.floor(s)
        j1 = (j + 1) % nphi
        idx = lambda a, b: (a * nphi + b) * nx + (nx - 1)
        nodes = np.stack([idx(i, j), idx(i + 1, j), idx(i, j1), idx(i + 1, j1)], axis=1)
        w = np.stack([(1 - tr) * (1 - tp), tr * (1 - tp), (1 - tr) * tp, tr * tp], axis=1)
        return nodes, w

    def face(self, theta: np.ndarray) -> np.ndarray:
        """θ on the contact face x = 0, shape (rings, sectors), material frame."""
        nr, nphi, nx = self.mesh.shape
        return theta.reshape(nr, nphi, nx)[:, :, -1]


def _kron3(a, b, c):
    return sp.kron(sp.kron(a, b), c, format="csr")
