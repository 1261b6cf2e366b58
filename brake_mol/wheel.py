"""Wheel temperature (2.13)–(2.17): a lumped model and the field in the wheel's own frame.

The wheel is rigid and turns about its axis, so in the co-rotating (material) frame the
advection term of (2.13) vanishes: θ_t = k_w Δθ on a fixed domain with constant matrices, and
only the heated patch moves, its material-frame angle turning by −Θ(t), Θ = ∫ω dt (SPEC §5).
No upwinding is needed and nothing oscillates at any Péclet number. Results are reported in
the lab frame (the temperature under the patch, the peak, the heat stored).

Discretisation: Q1 elements on a structured cylindrical grid (rings × sectors × layers) of the
annulus r0 ≤ r ≤ R, −h_w ≤ x ≤ 0, tensor products of 1-D P1 matrices with the weight r of the
cylindrical volume element; the inner hole r < r0 (r0 = R/15 by default, far from the track at
r ≈ h) is insulated — a documented approximation that avoids the axis singularity. Robin loss
h*(θ_amb − θ) on both faces and the rim; the patch flux (1 − γ)P_f/(π r_p²) over the disc of
radius ``patch_radius`` centred at (y, z) = (u(0,t), h), integrated onto the face by a fixed
polar quadrature of the disc carried along with the patch (smooth in t), and averaged over
each time step by sub-sampling the patch path. The field is one-way coupled (nothing reads
θ_w back in the paper's model), so it is integrated after the mechanics from the recorded
P_f(t), u(0,t) and ω(t): BDF2 with a fixed step and one sparse factorisation.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spl

from .errors import SceneError

__all__ = ["WheelMesh", "WheelField", "lumped_wheel", "wheel_field", "WheelResult"]


def _zoned(a: float, b: float, lo: float, hi: float, h_fine: float, ratio: float) -> np.ndarray:
    """Nodes on [a, b]: uniform spacing ≤ h_fine on [lo, hi], growing by ``ratio`` outside."""
    lo, hi = max(a, lo), min(b, hi)
    n_fine = max(1, int(math.ceil((hi - lo) / h_fine)))
    mid = np.linspace(lo, hi, n_fine + 1)
    step = (hi - lo) / n_fine

    def grow(start, end, direction):
        pts, x, d = [], start, step
        while (end - x) * direction > 1e-14:
            d *= ratio
            x = x + direction * d
            if (end - x) * direction < 0.5 * d:
                x = end
            pts.append(x)
        return pts

    left = grow(lo, a, -1.0)[::-1] if lo > a else []
    right = grow(hi, b, 1.0) if hi < b else []
    return np.unique(np.concatenate([left, mid, right]))


def _p1(nodes: np.ndarray, weight=None, periodic: bool = False):
    """1-D P1 mass and stiffness ∫ N N w, ∫ N' N' w with a weight w(x) (2-point Gauss)."""
    n = nodes.size
    h = np.diff(nodes) if not periodic else np.diff(np.concatenate([nodes, [nodes[0] + 2 * np.pi]]))
    ne = h.size
    g = np.array([0.5 - 0.5 / math.sqrt(3), 0.5 + 0.5 / math.sqrt(3)])
    rows, cols, mv, kv = [], [], [], []
    for q in g:
        xq = nodes[:ne] + q * h
        wq = np.ones(ne) if weight is None else weight(xq)
        N = (1 - q, q)
        dN = (-1.0 / h, 1.0 / h)
        for a in range(2):
            for b in range(2):
                rows.append(np.arange(ne) + a)
                cols.append(np.arange(ne) + b)
                mv.append(0.5 * h * wq * N[a] * N[b])
                kv.append(0.5 * h * wq * dN[a] * dN[b])
    r = np.concatenate(rows) % n
    c = np.concatenate(cols) % n
    M = sp.csr_matrix((np.concatenate(mv), (r, c)), shape=(n, n))
    K = sp.csr_matrix((np.concatenate(kv), (r, c)), shape=(n, n))
    return M, K


@dataclass(frozen=True)
class WheelMesh:
    """Structured cylindrical grid: ``r`` (rings), ``phi`` (sectors), ``x`` (layers, x ≤ 0)."""

    r: np.ndarray
    phi: np.ndarray
    x: np.ndarray

    @classmethod
    def for_scene(cls, scene, per_radius: float = 4.0, t_scale: float | None = None,
                  r0: float | None = None, ratio: float = 1.25) -> "WheelMesh":
        """A mesh that resolves the patch and the thermal layer.

        ``per_radius`` elements across the patch radius in r and in arc length along the
        track, uniform over the track band h ± 2 r_p and growing by ``ratio`` outside; layers
        of the same size near the face over the thermal depth √(k_w t_scale) (t_scale:
        t_end), growing by ``ratio`` below.
        """
        R, hw, rp, h = scene.R, scene.wheel_thickness, scene.patch_radius, scene.h
        r0 = R / 15 if r0 is None else r0
        hf = rp / per_radius
        n_phi = int(math.ceil(2 * math.pi * h / hf / 8) * 8)
        r = _zoned(r0, R, h - 2 * rp, h + 2 * rp, hf, ratio)
        depth = math.sqrt(scene.k_wheel * (scene.t_end if t_scale is None else t_scale))
        x = -_zoned(0.0, hw, 0.0, min(hw, max(depth, hf)), hf, ratio)[::-1]
        return cls(r=r, phi=np.arange(n_phi) * 2 * np.pi / n_phi, x=x)

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.r.size, self.phi.size, self.x.size

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))


class WheelField:
    """Mass M, conduction + Robin matrix A and the loads of the wheel heat equation."""

    def __init__(self, scene, mesh: WheelMesh | None = None) -> None:
        self.scene = scene
        self.mesh = m = mesh or WheelMesh.for_scene(scene)
        Mr, Kr = _p1(m.r, weight=lambda r: r)
        Mr_inv, _ = _p1(m.r, weight=lambda r: 1.0 / r)
        Mp, Kp = _p1(m.phi, periodic=True)
        Mx, Kx = _p1(m.x)
        kron = lambda a, b, c: sp.kron(sp.kron(a, b), c, format="csr")
        self.M = kron(Mr, Mp, Mx)
        K = scene.k_wheel * (kron(Kr, Mp, Mx) + kron(Mr_inv, Kp, Mx) + kron(Mr, Mp, Kx))
        nr, nphi, nx = m.shape
        ex0 = sp.csr_matrix(([1.0], ([nx - 1], [nx - 1])), shape=(nx, nx))  # x = 0 (last)
        exb = sp.csr_matrix(([1.0], ([0], [0])), shape=(nx, nx))            # x = −h_w
        eR = sp.csr_matrix(([m.r[-1]], ([nr - 1], [nr - 1])), shape=(nr, nr))
        self.robin = scene.h_exchange * (kron(Mr, Mp, ex0) + kron(Mr, Mp, exb) + kron(eR, Mp, Mx))
        self.A = (K + self.robin).tocsc()
        # the (r, x) factors of every term, for the Fourier solve in φ (all terms are an
        # (r, x) operator ⊗ M_φ or ⊗ K_φ, both circulant on the uniform periodic φ grid)
        kr2 = lambda a, c: sp.kron(a, c, format="csc")
        self._rx_mass = kr2(Mr, Mx)
        self._rx_with_Mphi = (scene.k_wheel * (kr2(Kr, Mx) + kr2(Mr, Kx)) +
                              scene.h_exchange * (kr2(Mr, ex0) + kr2(Mr, exb) + kr2(eR, Mx)))
        self._rx_with_Kphi = scene.k_wheel * kr2(Mr_inv, Mx)
        dphi = 2 * np.pi / nphi
        k = np.arange(nphi // 2 + 1)
        c = np.cos(2 * np.pi * k / nphi)
        self._lam_M = dphi / 6 * (4 + 2 * c)
        self._lam_K = (2 - 2 * c) / dphi
        self.ones = np.ones(m.size)
        # heat content ∫θ dV = 1ᵀ M θ
        self.volume_weights = self.M @ self.ones
        # disc quadrature of the patch: polar Gauss, area-weighted, fixed in patch coordinates
        # finer than the mesh under the patch, so the load does not alias with the grid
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

    def solver(self, a: float, b: float):
        """A solve of (a M + b A) z = rhs by FFT in φ and one sparse LU per Fourier mode of
        the (r, x) problem — exact, and far cheaper than a 3-D sparse LU."""
        nr, nphi, nx = self.mesh.shape
        lus = [spl.splu((lm * (a * self._rx_mass + b * self._rx_with_Mphi) +
                         lk * b * self._rx_with_Kphi).tocsc())
               for lm, lk in zip(self._lam_M, self._lam_K)]

        def solve(rhs: np.ndarray) -> np.ndarray:
            R = np.fft.rfft(rhs.reshape(nr, nphi, nx), axis=1)
            Z = np.empty_like(R)
            for k, lu in enumerate(lus):
                blk = R[:, k, :].reshape(-1)
                Z[:, k, :] = (lu.solve(blk.real) + 1j * lu.solve(blk.imag)).reshape(nr, nx)
            return np.fft.irfft(Z, n=nphi, axis=1).reshape(-1)

        return solve

    def face_values(self, r: np.ndarray, phi: np.ndarray):
        """Indices and bilinear weights of the face x = 0 nodes around points (r, φ)."""
        m = self.mesh
        nr, nphi, nx = m.shape
        i = np.clip(np.searchsorted(m.r, r) - 1, 0, nr - 2)
        tr = np.clip((r - m.r[i]) / (m.r[i + 1] - m.r[i]), 0.0, 1.0)
        dphi = 2 * np.pi / nphi
        s = np.mod(phi, 2 * np.pi) / dphi
        j = np.floor(s).astype(int) % nphi
        tp = s - np.floor(s)
        j1 = (j + 1) % nphi
        idx = lambda a, b: (a * nphi + b) * nx + (nx - 1)
        nodes = np.stack([idx(i, j), idx(i + 1, j), idx(i, j1), idx(i + 1, j1)], axis=1)
        w = np.stack([(1 - tr) * (1 - tp), tr * (1 - tp), (1 - tr) * tp, tr * tp], axis=1)
        return nodes, w

    def patch_load(self, u_tip: float, angle: float, power: float) -> np.ndarray:
        """Load ∫_patch q v dS of the flux q = power/|patch| (power = (1−γ)P_f), the patch at
        lab position (u_tip, h), the wheel turned by ``angle`` (material = lab − angle)."""
        y = u_tip + self.q_dy
        z = self.scene.h + self.q_dz
        r = np.hypot(y, z)
        phi = np.arctan2(z, y) - angle
        nodes, w = self.face_values(r, phi)
        b = np.zeros(self.mesh.size)
        np.add.at(b, nodes.ravel(), (w * (power * self.q_w)[:, None]).ravel())
        return b

    def contact_temperature(self, theta: np.ndarray, u_tip: float, angle: float) -> float:
        """Patch-averaged temperature of the face under the contact (lab frame)."""
        y = u_tip + self.q_dy
        z = self.scene.h + self.q_dz
        nodes, w = self.face_values(np.hypot(y, z), np.arctan2(z, y) - angle)
        return float(np.sum(self.q_w * np.sum(w * theta[nodes], axis=1)))

    def face(self, theta: np.ndarray) -> np.ndarray:
        """θ on the contact face x = 0, shape (rings, sectors), material frame."""
        nr, nphi, nx = self.mesh.shape
        return theta.reshape(nr, nphi, nx)[:, :, -1]


@dataclass
class WheelResult:
    """Wheel outputs on ``t``: contact (patch-averaged) and peak temperature, heat stored,
    heat lost through the Robin surfaces, and face snapshots at ``snapshot_t``."""

    t: np.ndarray
    contact_temperature: np.ndarray
    max_temperature: np.ndarray
    heat: np.ndarray
    heat_in: np.ndarray
    heat_lost: np.ndarray
    snapshot_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    snapshots: list = field(default_factory=list)
    angles: np.ndarray = field(default_factory=lambda: np.zeros(0))
    model: str = "field"


def _angle(t, omega):
    """Θ(t) = ∫ω dt by the trapezoid rule on the recorded samples."""
    return np.concatenate([[0.0], np.cumsum(0.5 * np.diff(t) * (omega[1:] + omega[:-1]))])


def lumped_wheel(sol) -> WheelResult:
    """One bulk temperature: V dT/dt = (1 − γ)P_f − h* A_e (T − θ_amb), integrated exactly for
    P_f piecewise linear between the recorded times (V, A_e of the wheel's geometry)."""
    s = sol.scene
    V = math.pi * s.R ** 2 * s.wheel_thickness
    A = 2 * math.pi * s.R ** 2 + 2 * math.pi * s.R * s.wheel_thickness
    lam = s.h_exchange * A / V
    t, P = sol.t, (1 - s.gamma) * sol.frictional_power
    T = np.empty_like(t)
    T[0] = s.theta_w0
    for n in range(t.size - 1):
        dt = t[n + 1] - t[n]
        a, b = P[n] / V, (P[n + 1] - P[n]) / (V * dt) if dt > 0 else 0.0
        x = s.theta_amb
        if lam * dt > 1e-8:
            e = math.exp(-lam * dt)
            # exact solution of T' = a + b τ − lam (T − x)
            T[n + 1] = x + (T[n] - x) * e + (a - b / lam) * (1 - e) / lam + b * dt / lam
        else:
            T[n + 1] = T[n] + dt * (a + 0.5 * b * dt) - lam * dt * (T[n] - x)
    heat_in = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(t) * (P[1:] + P[:-1]))])
    heat = V * (T - s.theta_w0)
    return WheelResult(t=t, contact_temperature=T, max_temperature=T.copy(), heat=heat,
                       heat_in=heat_in, heat_lost=heat_in - heat, model="lumped")


def wheel_field(sol, mesh: WheelMesh | None = None, dt: float | None = None,
                snapshot_times="auto", substeps: int = 8) -> WheelResult:
    """The wheel's temperature field from a mechanics Solution (staggered, one-way coupling).

    Parameters
    ----------
    sol : Solution
        Needs P_f(t), u(0,t), ω(t) on ``sol.t`` (every step, or a fine output grid).
    mesh : WheelMesh, optional
        Default :meth:`WheelMesh.for_scene`.
    dt : float, optional
        Time step of BDF2 (default: the patch moves at most a third of its radius per step,
        capped at t/600).
    snapshot_times : sequence of float, "auto" or None
        Times at which the contact face is kept ("auto": four evenly spaced, end included).
    substeps : int
        Sub-samples of the patch path per step for the time-averaged load.
    """
    s = sol.scene
    F = WheelField(s, mesh)
    t_end = float(sol.t[-1])
    ang_rec = _angle(sol.t, sol.omega)
    if dt is None:
        speed = float(np.max(np.abs(sol.omega))) * (s.h + s.patch_radius) + 1e-12
        dt = min(s.patch_radius / 3 / speed * substeps, t_end / 600)
    if not (dt > 0 and math.isfinite(dt)):
        raise SceneError(f"wheel dt = {dt!r}: must be > 0")
    N = max(2, int(math.ceil(t_end / dt)))
    dt = t_end / N
    tg = np.linspace(0.0, t_end, N + 1)
    P = (1 - s.gamma) * sol.frictional_power

    def load(t0, t1):
        ts = t0 + (np.arange(substeps) + 0.5) / substeps * (t1 - t0)
        u = np.interp(ts, sol.t, sol.tip_displacement)
        a = np.interp(ts, sol.t, ang_rec)
        p = np.interp(ts, sol.t, P)
        b = np.zeros(F.mesh.size)
        for k in range(substeps):
            b += F.patch_load(u[k], a[k], p[k])
        return b / substeps

    amb = s.theta_amb * (F.robin @ F.ones)  # h* θ_amb ∫ v dS over the Robin surfaces
    theta = np.full(F.mesh.size, s.theta_w0)
    solve1 = F.solver(1.0, dt)            # first step: implicit Euler
    solve2 = F.solver(1.5, dt)            # then BDF2
    if isinstance(snapshot_times, str):
        snapshot_times = np.linspace(0.0, t_end, 5)[1:]
    snaps_t = [] if snapshot_times is None else sorted(float(x) for x in snapshot_times)
    out_ct, out_max, out_heat, out_in, out_lost = [], [], [], [0.0], [0.0]
    snapshot_t, snapshots, snap_i = [], [], 0
    prev = None
    q_in = q_lost = 0.0

    def record(n, th):
        nonlocal snap_i
        u = float(np.interp(tg[n], sol.t, sol.tip_displacement))
        a = float(np.interp(tg[n], sol.t, ang_rec))
        out_ct.append(F.contact_temperature(th, u, a))
        out_max.append(float(th.max()))
        out_heat.append(float(F.volume_weights @ (th - s.theta_w0)))
        while snap_i < len(snaps_t) and snaps_t[snap_i] <= tg[n] + 0.5 * dt:
            snapshot_t.append(tg[n])
            snapshots.append(F.face(th).copy())
            snap_i += 1

    record(0, theta)
    for n in range(N):
        b = load(tg[n], tg[n + 1]) + amb
        if prev is None:
            new = solve1(F.M @ theta + dt * b)
        else:
            new = solve2(F.M @ (2.0 * theta - 0.5 * prev) + dt * b)
        q_in += dt * float(b.sum() - amb.sum())
        q_lost += dt * float(F.ones @ (F.robin @ new) - amb.sum())  # net h*(θ − θ_amb)
        prev, theta = theta, new
        out_in.append(q_in)
        out_lost.append(q_lost)
        record(n + 1, theta)
    return WheelResult(t=tg, contact_temperature=np.array(out_ct), max_temperature=np.array(out_max),
                       heat=np.array(out_heat), heat_in=np.array(out_in),
                       heat_lost=np.array(out_lost), snapshot_t=np.array(snapshot_t),
                       snapshots=snapshots, angles=np.interp(tg, sol.t, ang_rec), model="field")
