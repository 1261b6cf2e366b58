"""Eigenmodes of the wheel's heat operator on the tensor grid, and exact time stepping in them.

On the structured cylindrical grid (:mod:`brake_mol.fem.cylinder`) the wheel's matrices are

    M = Mr' ⊗ Mp' ⊗ Mx',    A = Ar ⊗ Mp ⊗ Mx' + Kr_φ ⊗ Kp ⊗ Mx' + Mr ⊗ Mp ⊗ Ax,

(primes: the time-derivative mass factors, consistent, mixed or lumped; the x-mass of the
conduction terms is the same Mx' as the time derivative's). Three facts make the generalised
eigenproblem A V = M V Λ cheap:

* φ: Mp', Mp and Kp are circulant — the discrete Fourier transform diagonalises them;
* x: the only x-matrices are Mx' and Ax — one small eigenproblem Ax v = ν Mx' v;
* r: for each φ-mode m and x-mode l what is left is an n_r × n_r pencil
  (λ_p(m) (Ar + ν_l Mr) + λ_k(m) Kr_φ,  λ_p'(m) Mr'), solved for all (m, l) at once.

In the M-orthonormal modal coordinates η = Vᵀ M θ the semi-discrete heat equation
M θ' + A θ = f(t) is η' + Λ η = Vᵀ f: decoupled scalar ODEs, integrated *exactly* for a load
that is linear in time between samples (:func:`load_and_step`). The load of the contact
patch lives on a few face nodes and the outputs (peak, contact temperature) are face values,
so a step touches only the face rows of V — no 3-D solve at all. The only time discretisation
error left is the sampling of the moving patch.
"""

from __future__ import annotations

import numba as nb
import numpy as np
import scipy.linalg as sl
from scipy import fft

__all__ = ["TensorModes", "decay_weights", "face_load_into", "load_and_step"]


def _dense(T) -> np.ndarray:
    return np.asarray(T.toarray() if hasattr(T, "toarray") else T, dtype=float)


def decay_weights(lam: np.ndarray, dt: float):
    """(e^{−z}, dt ψ(z), dt (φ1(z) − ψ(z))), z = λ dt: one exact step of η' + λη = g(t) for g
    linear on [0, dt] is η(dt) = e^{−z} η(0) + dt ψ g(0) + dt (φ1 − ψ) g(dt), with
    φ1 = (1 − e^{−z})/z and ψ = (φ1 − e^{−z})/z = ∫₀¹ e^{−zu} u du."""
    z = np.asarray(lam, float) * dt
    E = np.exp(-z)
    small = z < 1e-6
    zs = np.where(small, 1.0, z)
    phi1 = np.where(small, 1.0 - 0.5 * z, -np.expm1(-zs) / zs)
    psi = np.where(small, 0.5 - z / 3.0, (phi1 - E) / zs)
    return E, dt * psi, dt * (phi1 - psi)


class TensorModes:
    """The eigen-decomposition of (A, M) on a rings × sectors × layers grid.

    Parameters
    ----------
    Mr, Ar, Kr_phi : 1-D r matrices (consistent mass with weight r, conduction + rim Robin,
        mass with weight 1/r).
    Mr_mass : the r factor of the time-derivative mass (consistent, mixed or lumped).
    n_phi : sectors of the uniform periodic φ grid.
    lam_p, lam_p_mass, lam_k : eigenvalues of the circulant φ matrices Mp, Mp' and Kp for the
        rfft modes m = 0 … n_φ/2.
    Mx_mass, Ax : the x mass (also the conduction terms' x factor) and conduction + Robin.

    Attributes
    ----------
    lam : (n_m, n_l, n_r) the eigenvalues of M⁻¹A (decay rates, all > 0 with a Robin loss).
    vx : (n_x, n_l) Mx'-orthonormal x-modes; Vr : (n_m, n_l, n_r, n_r) Mr-pencil modes.
    face_weights : (n_m, n_r, n_l n_r) the face rows of V; twiddle : (n_φ, 2) the DFT factors
    e^{−2πij/n_φ} (real, imaginary) — the arguments of the face kernels
    (:func:`face_load_into`, :func:`load_and_step`).
    """

    def __init__(
        self, Mr, Ar, Kr_phi, Mr_mass, n_phi: int, lam_p, lam_p_mass, lam_k, Mx_mass, Ax
    ) -> None:
        Mr, Ar, Kr, Br = (_dense(T) for T in (Mr, Ar, Kr_phi, Mr_mass))
        nu, vx = sl.eigh(_dense(Ax), _dense(Mx_mass))
        self.nu, self.vx = nu, vx
        self.nr, self.nphi, self.nx = Mr.shape[0], n_phi, vx.shape[0]
        lam_p, lam_pm, lam_k = (np.asarray(v, float) for v in (lam_p, lam_p_mass, lam_k))
        # B = λ_p'(m) Br = λ_p' L Lᵀ: C = L⁻¹ K L⁻ᵀ / λ_p', V = L⁻ᵀ Q / √λ_p'
        L = np.linalg.cholesky(Br)
        Li = sl.solve_triangular(L, np.eye(L.shape[0]), lower=True)
        hat = lambda T: Li @ T @ Li.T
        Ah, Mh, Kh = hat(Ar), hat(Mr), hat(Kr)
        C = (
            lam_p[:, None, None, None] * (Ah[None, None] + nu[None, :, None, None] * Mh)
            + lam_k[:, None, None, None] * Kh[None, None]
        ) / lam_pm[:, None, None, None]
        C = 0.5 * (C + np.swapaxes(C, -1, -2))
        lam, Q = np.linalg.eigh(C)
        self.lam = lam  # (n_m, n_l, n_r)
        self.Vr = np.einsum("ij,mljq->mliq", Li.T, Q) / np.sqrt(lam_pm)[:, None, None, None]
        nm, nl, nr = lam.shape
        # face rows (x = 0 is the last x node) with the x-mode value folded in:
        # Wface[m, i, (l, q)] = vx[face, l] Vr[m, l, i, q]
        self.face_weights = np.ascontiguousarray(
            np.einsum("l,mliq->milq", vx[-1], self.Vr).reshape(nm, nr, nl * nr)
        )
        self.n_modes = nm
        tw = np.exp(-2j * np.pi * np.arange(n_phi) / n_phi)
        self.twiddle = np.ascontiguousarray(np.stack([tw.real, tw.imag], axis=1))

    # ------------------------------------------------------------- full transforms
    def project(self, f: np.ndarray) -> np.ndarray:
        """Vᵀ f for a load vector f (node numbering (i_r, j_φ, k_x), x fastest): the modal
        forcing, complex (n_m, n_l, n_r) in the rfft convention."""
        F = fft.rfft(f.reshape(self.nr, self.nphi, self.nx), axis=1)  # (r, m, x)
        G = np.einsum("rmx,xl->mlr", F, self.vx)
        return np.einsum("mlrq,mlr->mlq", self.Vr, G)

    def coefficients(self, theta: np.ndarray, M) -> np.ndarray:
        """η = Vᵀ M θ: the modal coordinates of a field (M the wheel's mass matrix)."""
        return self.project(M @ theta)

    def field(self, eta: np.ndarray) -> np.ndarray:
        """θ = V η on every node (a full 3-D field: snapshots, tests)."""
        G = np.einsum("mliq,mlq->iml", self.Vr, eta)  # (r, m, l)
        T = np.einsum("iml,xl->imx", G, self.vx)
        return fft.irfft(T, n=self.nphi, axis=1).reshape(-1)

    # ------------------------------------------------------------- face-only work
    def face(self, eta: np.ndarray) -> np.ndarray:
        """θ on the contact face x = 0, (n_r, n_φ), from the modal coordinates."""
        nm, nl, nr = eta.shape
        e = eta.reshape(nm, nl * nr)
        er = np.ascontiguousarray(np.stack([e.real, e.imag], axis=-1))  # (m, lq, 2)
        H = np.matmul(self.face_weights, er)  # (m, r, 2)
        return fft.irfft(H[..., 0] + 1j * H[..., 1], n=self.nphi, axis=0).T

    def face_load(self, nodes: np.ndarray, w: np.ndarray, out: np.ndarray) -> np.ndarray:
        """out = Vᵀ f for a load f = Σ w_c e_{nodes_c} on face nodes (the patch): a DFT over
        the few sectors it covers, then the face rows of V for the rings it covers."""
        face_load_into(
            nodes,
            w,
            self.nphi,
            self.nx,
            self.face_weights,
            self.twiddle,
            out.reshape(self.n_modes, -1, 2),
        )
        return out


@nb.njit(cache=True)
def face_load_into(nodes, w, nphi, nx, W, tw, out):
    """out (n_m, n_l n_r, 2) = Vᵀ f for f = Σ w_c e_{nodes_c} on face nodes."""
    rings, Fr = _face_dft(nodes, w, nphi, nx, W.shape[0], tw)
    _face_rows_t(W, rings, Fr, out)


@nb.njit(cache=True)
def _face_dft(nodes, w, nphi, nx, nm, tw):
    """DFT in φ of a load on face nodes: (rings, F[ring, m, re/im])."""
    nc = nodes.size
    ring = np.empty(nc, np.int64)
    sec = np.empty(nc, np.int64)
    for c in range(nc):
        q = nodes[c] // nx
        ring[c] = q // nphi
        sec[c] = q % nphi
    lo, hi = ring.min(), ring.max()
    nri = hi - lo + 1
    # accumulate on (ring, sector) pairs first: the patch covers few distinct nodes
    grid = np.zeros((nri, nphi))
    used = np.zeros(nphi, np.bool_)
    for c in range(nc):
        grid[ring[c] - lo, sec[c]] += w[c]
        used[sec[c]] = True
    secs = np.nonzero(used)[0]
    F = np.zeros((nri, nm, 2))
    for a in range(nri):
        for s in secs:
            v = grid[a, s]
            if v == 0.0:
                continue
            for m in range(nm):
                q = (m * s) % nphi
                F[a, m, 0] += v * tw[q, 0]
                F[a, m, 1] += v * tw[q, 1]
    return np.arange(lo, hi + 1), F


@nb.njit(cache=True)
def _face_rows_t(W, rings, F, out):
    """out[m, :, :] = W[m, rings, :]ᵀ F[:, m, :] (complex as re/im pairs)."""
    nm, nlq = W.shape[0], W.shape[2]
    for m in range(nm):
        for p in range(nlq):
            out[m, p, 0] = 0.0
            out[m, p, 1] = 0.0
        for a in range(rings.size):
            i = rings[a]
            f0, f1 = F[a, m, 0], F[a, m, 1]
            if f0 == 0.0 and f1 == 0.0:
                continue
            for p in range(nlq):
                wv = W[m, i, p]
                out[m, p, 0] += wv * f0
                out[m, p, 1] += wv * f1


@nb.njit(cache=True)
def load_and_step(nodes, w, nphi, nx, W, tw, eta, E, a0, a1, g0, g1, P1, d, c, with_c, l0):
    """One exact sub-step under the moving patch, fused mode by mode (the sub-step's cost is
    reading the face rows of V once).

    ℓ = Vᵀ L for the unit patch load L = Σ w_c e_{nodes_c}; g1 = P1 ℓ (the load at the new
    sample) and η ← E η + a0 g0 + a1 g1 + (a0 + a1) d ℓ (+ c): the load linear from g0 to
    g1 plus the constant d ℓ — d makes the sub-step's heat input the exact integral of the
    power. l0 receives the m = 0 block of ℓ (the heat accounting's)."""
    rings, Fr = _face_dft(nodes, w, nphi, nx, W.shape[0], tw)
    nm, nlq = W.shape[0], W.shape[2]
    lr = np.empty(nlq)
    li = np.empty(nlq)
    for m in range(nm):
        base = m * nlq
        for p in range(nlq):
            lr[p] = 0.0
            li[p] = 0.0
        for a in range(rings.size):
            f0, f1 = Fr[a, m, 0], Fr[a, m, 1]
            if f0 == 0.0 and f1 == 0.0:
                continue
            i = rings[a]
            for p in range(nlq):
                wv = W[m, i, p]
                lr[p] += wv * f0
                li[p] += wv * f1
        if m == 0:
            for p in range(nlq):
                l0[p] = lr[p]
        for p in range(nlq):
            k = base + p
            e, q0, q1 = E[k], a0[k], a1[k]
            q = q1 * P1 + (q0 + q1) * d
            r0 = e * eta[k, 0] + q0 * g0[k, 0] + q * lr[p]
            r1 = e * eta[k, 1] + q0 * g0[k, 1] + q * li[p]
            if with_c:
                r0 += c[k, 0]
                r1 += c[k, 1]
            eta[k, 0] = r0
            eta[k, 1] = r1
            g1[k, 0] = P1 * lr[p]
            g1[k, 1] = P1 * li[p]
