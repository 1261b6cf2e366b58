"""Wheel temperature (2.13)–(2.17): a lumped model and the field in the wheel's own frame.

The wheel is rigid and turns about its axis, so in the co-rotating (material) frame the
advection term of (2.13) vanishes: θ_t = k_w Δθ on a fixed domain with constant matrices, and
only the heated patch moves (SPEC §5). The wheel turns as v = ω(z, −y) (2.14): the face at the
contact point (0, h) moves along +y, with the tip when s = hω − u_t(0) = 0. With angles
φ = atan2(z, y) a material point's lab angle is φ_mat − Θ(t), Θ = ∫ω dt, so the patch, fixed
in the lab up to u(0,t), sits at material angle φ_lab + Θ.
No upwinding is needed and nothing oscillates at any Péclet number. Results are reported in
the lab frame (the temperature under the patch, the peak, the heat stored).

Discretisation: Q1 elements on a structured cylindrical grid (rings × sectors × layers) of the
annulus r0 ≤ r ≤ R, −h_w ≤ x ≤ 0 (:class:`WheelMesh`), tensor products of 1-D P1 matrices with
the weight r of the cylindrical volume element (:mod:`brake_mol.fem.cylinder`); the inner hole
r < r0 (r0 = R/15 by default, far from the track at r ≈ h) is insulated — a documented
approximation that avoids the axis singularity. Robin loss h*(θ_amb − θ) on both faces and
the rim (Γ_e of SPEC §2.8; kept under the moving patch too — it covers (r_p/R)² of the face,
0.16 % by default, and leaving it out would make A time-dependent);
the patch flux (1 − γ)P_f/(π r_p²) over the disc of radius ``patch_radius`` centred at
(y, z) = (u(0,t), h), integrated onto the face by a fixed polar quadrature of the disc carried
along with the patch (smooth in t). The field is one-way coupled (nothing reads θ_w back in the
paper's model), so by default it is integrated after the mechanics from the recorded P_f(t),
u(0,t) and ω(t) (:func:`wheel_field`): exactly in time in the eigenmodes of the wheel's operator
(:mod:`brake_mol.fem.modes`; the patch load linear between samples of its path), or by BDF2
with one factorisation. The monolithic coupling, θ_w in IDA's state (in those eigenmodes or
as nodal values), is :mod:`brake_mol.solvers.monolithic`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import SimpleNamespace

import numba as nb
import numpy as np
import scipy.sparse as sp

from .errors import SceneError
from .fem.cylinder import FourierBandSolver, circulant_eigenvalues, kron3_apply, lumped_mix, p1_matrices, tridiagonal
from .fem.modes import TensorModes, decay_weights, face_load_into, load_and_step

__all__ = ["WheelMesh", "WheelField", "lumped_wheel", "wheel_field", "WheelResult",
           "WheelGeometryWarning"]


def _graded(length: float, first: float, ratio: float) -> np.ndarray:
    """Nodes 0 = x_0 < … < x_n = length with x_1 = first, spacings growing by ``ratio``."""
    x, d = [0.0], first
    while x[-1] < length - 1e-14:
        nxt = x[-1] + d
        if length - nxt < 0.5 * d:
            nxt = length
        x.append(nxt)
        d *= ratio
    return np.array(x)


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


MASS_LUMPING = {"consistent": 0.0, "mixed": 0.5, "lumped": 1.0}


@dataclass(frozen=True)
class WheelMesh:
    """Structured cylindrical grid: ``r`` (rings), ``phi`` (sectors), ``x`` (layers, x ≤ 0),
    and the time-derivative ``mass`` matrix: ``"lumped"`` (row sums: the field stays
    ≥ θ_amb up to the flat elements' small dips), ``"consistent"`` (Galerkin: dips of a few %
    ahead of a fast patch on coarse meshes) or ``"mixed"`` (default: the average of the two
    in each direction, 1-D stencil (1, 10, 1)/12, the fourth-order compact one). Lumped and
    consistent bracket the peak surface temperature — lumped below, consistent above; mixed
    sits inside the bracket and converges fastest (validation/wheel_field.md)."""

    r: np.ndarray
    phi: np.ndarray
    x: np.ndarray
    mass: str = "mixed"

    def __post_init__(self) -> None:
        if self.mass not in MASS_LUMPING:
            raise SceneError(f"mass = {self.mass!r}: must be one of {sorted(MASS_LUMPING)}")

    @classmethod
    def for_scene(cls, scene, per_radius: float = 2.5, r0: float | None = None,
                  ratio: float = 1.25, track: tuple[float, float] | None = None,
                  speed: float | None = None, layer_ratio: float = 1.2,
                  mass: str = "mixed") -> "WheelMesh":
        """A mesh that resolves the patch and the thermal layer under it.

        In r and in arc length: ``per_radius`` elements across the patch radius r_p, uniform
        over the band the patch sweeps — ``track`` = (r_lo, r_hi), the range of the patch
        centre's radius (default (h, h): a tip near u = 0), widened by 2 r_p — and growing by
        ``ratio`` outside. Through the thickness: layers growing by ``layer_ratio`` from a
        first one of δ/(8 per_radius) at the face (at most r_p/per_radius), δ = √(2 k_w r_p/v)
        the depth the heat reaches while the patch passes a point at speed v (``speed``,
        default h ω0), so that every direction refines with ``per_radius``. The peak surface
        temperature is set in that layer, the finest direction. On Example 1 (3 s) the
        default 2.5 per radius puts the peak within 0.3 % of a 4-per-radius reference; at 2 it
        is 1 % low — the convergence is not monotone below 3 (validation/wheel_field.md).
        Outside the uniform band the patch is under-resolved: use :meth:`for_path` when the
        tip moves far from u = 0.
        """
        R, hw, rp, h = scene.R, scene.wheel_thickness, scene.patch_radius, scene.h
        if not (isinstance(per_radius, (int, float)) and math.isfinite(per_radius)
                and per_radius > 0):
            raise SceneError(f"per_radius = {per_radius!r}: must be > 0")
        r0 = R / 15 if r0 is None else r0
        hf = rp / per_radius
        lo, hi = (h, h) if track is None else (float(min(track)), float(max(track)))
        lo, hi = max(r0, lo - 2 * rp), min(R, hi + 2 * rp)
        n_phi = int(math.ceil(2 * math.pi * hi / hf / 8) * 8)
        r = _zoned(r0, R, lo, hi, hf, ratio)
        v = abs(scene.h * scene.omega0) if speed is None else float(speed)
        delta = math.sqrt(2 * scene.k_wheel * rp / max(v, 1e-12))
        x = -_graded(hw, min(hf, delta / (8 * per_radius)), layer_ratio)[::-1]
        return cls(r=r, phi=np.arange(n_phi) * 2 * np.pi / n_phi, x=x, mass=mass)

    @classmethod
    def for_path(cls, scene, sol, per_radius: float = 2.5, **kw) -> "WheelMesh":
        """:meth:`for_scene` for a recorded mechanics run: the band the patch path sweeps,
        r = √(u(0)² + h²), and the thermal layer of its largest speed over the material
        (:func:`patch_speed`) — the staggered default."""
        r = np.hypot(np.asarray(sol.tip_displacement), scene.h)
        kw.setdefault("speed", patch_speed(sol))
        return cls.for_scene(scene, per_radius, track=(float(r.min()), float(r.max())), **kw)

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.r.size, self.phi.size, self.x.size

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))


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
        ex = sp.diags(np.eye(nx)[0] + np.eye(nx)[-1])          # faces x = −h_w and x = 0
        eR = sp.csr_matrix(([m.r[-1]], ([nr - 1], [nr - 1])), shape=(nr, nr))  # rim r = R
        c = MASS_LUMPING[mass]
        mix = lambda T: lumped_mix(T, c)
        Mxc = mix(Mx)               # x-mass of M and of the conduction terms alike
        Ar = k * Kr + hs * eR       # ⊗ Mp ⊗ Mxc
        Kr_phi = k * Mr_inv         # ⊗ Kp ⊗ Mxc  (the (1/r²)∂φ² term times r)
        Ax = k * Kx + hs * ex       # Mr ⊗ Mp ⊗
        self._tri = tuple(tridiagonal(T, periodic=T is Mp or T is Kp)
                          for T in (Mr, Ar, Kr_phi, Mp, Kp, Mxc, Ax))
        self._work = tuple(np.zeros(m.size) for _ in range(3))
        self._mass_out = np.zeros(m.size)
        self._shape = np.array(m.shape, dtype=np.int64)
        # the 1-D factors every operator is built from (consistent ones, the lumping c)
        self._f = SimpleNamespace(Mr=Mr, Ar=Ar, Kr_phi=Kr_phi, Mp=Mp, Kp=Kp, Mx=Mx, Mxc=Mxc,
                                  Ax=Ax, ex=ex, eR=eR, c=c)
        # lumped: a diagonal M (the discrete maximum principle's); mixed: its own factors
        rowsum = lambda T: np.asarray(T.sum(axis=1)).ravel()
        k3 = lambda a, b, c: np.kron(np.kron(a, b), c)
        self._diag_mass = k3(rowsum(Mr), rowsum(Mp), rowsum(Mx)) if c == 1.0 else None
        self._mass_tri = None if c in (0.0, 1.0) else tuple(
            tridiagonal(mix(T), periodic=T is Mp) for T in (Mr, Mp, Mx))
        self._modes = None
        self.ones = np.ones(m.size)
        # ∫θ dV = wᵀθ and ∫_Γe h* θ dS = wᵀθ: tensor products of 1-D row sums (every lumping
        # keeps the row sums of the consistent factors)
        self.volume_weights = k3(rowsum(Mr), rowsum(Mp), rowsum(Mx))
        self.robin_weights = hs * (k3(rowsum(Mr), rowsum(Mp), rowsum(ex))
                                   + k3(rowsum(eR), rowsum(Mp), rowsum(Mx)))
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
        nq4 = 4 * self.q_w.size
        self._pn = np.zeros(nq4, dtype=np.int64)
        self._pw, self._pu, self._ppsi = np.zeros(nq4), np.zeros(nq4), np.zeros(nq4)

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
            self._A = (_kron3(f.Ar, f.Mp, f.Mxc) + _kron3(f.Kr_phi, f.Kp, f.Mxc)
                       + _kron3(f.Mr, f.Mp, f.Ax)).tocsc()
        return self._A

    @property
    def robin(self) -> sp.csr_matrix:
        """The Robin part of A: h* ∫_Γe θ v on the faces x = 0, −h_w and the rim (sparse)."""
        if not hasattr(self, "_robin"):
            f = self._f
            self._robin = self.scene.h_exchange * (_kron3(f.Mr, f.Mp, f.ex)
                                                   + _kron3(f.eR, f.Mp, f.Mxc))
        return self._robin

    def apply(self, a: float, v: np.ndarray, b: float, w: np.ndarray,
              out: np.ndarray | None = None) -> np.ndarray:
        """a M v + b A w by tensor-product sweeps (no 3-D sparse product)."""
        out = np.empty(self.mesh.size) if out is None else out
        if self._diag_mass is None and self._mass_tri is None:
            kron3_apply(a, v, b, w, *self._tri, self._shape, out, *self._work)
            return out
        kron3_apply(0.0, v, b, w, *self._tri, self._shape, out, *self._work)
        if a != 0.0:
            if self._diag_mass is not None:
                out += a * self._diag_mass * v
            else:   # the mixed mass: the same sweeps with its factors and b = 0
                Mr, _, Kr_phi, Mp, Kp, Mx, _ = self._tri
                mr, mp, mx = self._mass_tri
                tmp = self._mass_out
                kron3_apply(a, v, 0.0, v, mr, Mr, Kr_phi, mp, Kp, mx, Mx, self._shape, tmp,
                            *self._work)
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
            self._modes = TensorModes(f.Mr, f.Ar, f.Kr_phi, lumped_mix(f.Mr, f.c), n_phi,
                                      *circulant_eigenvalues(n_phi, f.c), f.Mxc, f.Ax)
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
        m = self.mesh
        off = patch_weights(float(u_tip), float(angle), self.scene.h, self.q_dy, self.q_dz,
                            self.q_w, m.r, m.phi.size, m.x.size, self._pn, self._pw,
                            self._pu, self._ppsi)
        return self._pn, self._pw, self._pu, self._ppsi, off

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


@nb.njit(cache=True)
def accumulate_patch_load(b, u_s, a_s, p_s, k0, k1, h, qdy, qdz, qw, rn, nphi, nx, nodes, w,
                          wu, wpsi):
    """b += Σ_{k0 ≤ k < k1} p_k L(u_k, Θ_k): patch loads of a series of path samples."""
    for k in range(k0, k1):
        patch_weights(u_s[k], a_s[k], h, qdy, qdz, qw, rn, nphi, nx, nodes, w, wu, wpsi)
        for c in range(nodes.size):
            b[nodes[c]] += p_s[k] * w[c]


@nb.njit(cache=True)
def patch_weights(u0, angle, h, qdy, qdz, qw, rn, nphi, nx, nodes, w, wu, wpsi):
    """Bilinear face weights of the patch quadrature points and their derivatives.

    Point q sits at lab (y, z) = (u0 + dy_q, h + dz_q), material angle atan2(z, y) + Θ;
    entries 4q..4q+3 of the outputs are its four face nodes. Returns the weight fraction of
    points beyond the rim.
    """
    nr = rn.size
    dphi = 2.0 * np.pi / nphi
    off = 0.0
    for q in range(qw.size):
        y = u0 + qdy[q]
        z = h + qdz[q]
        r = math.sqrt(y * y + z * z)
        phi = math.atan2(z, y) + angle
        i = np.searchsorted(rn, r) - 1
        i = min(max(i, 0), nr - 2)
        dr = rn[i + 1] - rn[i]
        tr = (r - rn[i]) / dr
        dtr = 1.0 / dr
        if tr < 0.0:
            tr, dtr = 0.0, 0.0
        elif tr > 1.0:
            tr, dtr = 1.0, 0.0
            off += qw[q]
        s = (phi % (2.0 * np.pi)) / dphi
        fs = math.floor(s)
        tp = s - fs
        j = int(fs) % nphi
        j1 = (j + 1) % nphi
        # derivatives of (tr, tp) w.r.t. u0 and Θ
        tr_u = dtr * y / r
        tp_u = -z / (r * r) / dphi
        tp_a = 1.0 / dphi
        c = 4 * q
        nodes[c] = (i * nphi + j) * nx + nx - 1
        nodes[c + 1] = ((i + 1) * nphi + j) * nx + nx - 1
        nodes[c + 2] = (i * nphi + j1) * nx + nx - 1
        nodes[c + 3] = ((i + 1) * nphi + j1) * nx + nx - 1
        g = qw[q]
        w[c] = g * (1 - tr) * (1 - tp)
        w[c + 1] = g * tr * (1 - tp)
        w[c + 2] = g * (1 - tr) * tp
        w[c + 3] = g * tr * tp
        wu[c] = g * (-tr_u * (1 - tp) - (1 - tr) * tp_u)
        wu[c + 1] = g * (tr_u * (1 - tp) - tr * tp_u)
        wu[c + 2] = g * (-tr_u * tp + (1 - tr) * tp_u)
        wu[c + 3] = g * (tr_u * tp + tr * tp_u)
        wpsi[c] = g * (-(1 - tr) * tp_a)
        wpsi[c + 1] = g * (-tr * tp_a)
        wpsi[c + 2] = g * ((1 - tr) * tp_a)
        wpsi[c + 3] = g * (tr * tp_a)
    return off


@dataclass
class WheelResult:
    """Wheel outputs on ``t``: contact (patch-averaged), peak and lowest temperature, heat
    stored ∫(θ_w − θ_w0) dV, heat that entered and heat lost through the Robin surfaces, and
    face snapshots (material frame, lab angle = material − ``angles``) at ``snapshot_t``.

    Peak and lowest temperature are taken over the contact face by the modal integrator and
    the modal monolithic basis (which reconstruct only the face), over every node by BDF2
    and the nodal basis; the peak is on the face either way (heat enters only there).
    The modal integrator's heat balance is exact: heat_in − heat_lost = heat to rounding.
    Staggered BDF2 counts its heat the way the scheme conserves it: heat_in[n] − heat_lost[n]
    = 3/2 H_n − 1/2 H_{n−1} − H_0, the input through t_n + dt/2.
    """

    t: np.ndarray
    contact_temperature: np.ndarray
    max_temperature: np.ndarray
    heat: np.ndarray
    heat_in: np.ndarray
    heat_lost: np.ndarray
    snapshot_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    snapshots: list = field(default_factory=list)
    min_temperature: np.ndarray | None = None
    angles: np.ndarray = field(default_factory=lambda: np.zeros(0))
    model: str = "field"
    stats: dict = field(default_factory=dict)
    mesh: "WheelMesh | None" = None

    def track(self, i: int, radius: float | None = None):
        """Snapshot ``i`` along the circle r = radius (default: the track, r = h) of the
        contact face: (lab angle in [0, 2π), θ_w)."""
        m = self.mesh
        r = m.r
        rad = float(np.clip(radius if radius is not None else self.stats["h"], r[0], r[-1]))
        k = int(np.clip(np.searchsorted(r, rad) - 1, 0, r.size - 2))
        w = (rad - r[k]) / (r[k + 1] - r[k])
        ring = (1 - w) * self.snapshots[i][k] + w * self.snapshots[i][k + 1]
        angle = float(np.interp(self.snapshot_t[i], self.t, self.angles))
        lab = np.mod(m.phi - angle, 2 * np.pi)
        order = np.argsort(lab)
        return lab[order], ring[order]


def _angle(t, omega):
    """Θ(t) = ∫ω dt by the trapezoid rule on the recorded samples."""
    return np.concatenate([[0.0], np.cumsum(0.5 * np.diff(t) * (omega[1:] + omega[:-1]))])


@nb.njit(cache=True)
def _lumped_recurrence(t, P, V, lam, amb, T0):
    """Exact steps of V T' = P(t) − V lam (T − amb), P linear between the samples."""
    T = np.empty(t.size)
    T[0] = T0
    for n in range(t.size - 1):
        dt = t[n + 1] - t[n]
        a = P[n] / V
        b = (P[n + 1] - P[n]) / (V * dt) if dt > 0 else 0.0
        if lam * dt > 1e-8:
            e = math.exp(-lam * dt)
            T[n + 1] = amb + (T[n] - amb) * e + (a - b / lam) * (1 - e) / lam + b * dt / lam
        else:
            T[n + 1] = T[n] + dt * (a + 0.5 * b * dt) - lam * dt * (T[n] - amb)
    return T


def lumped_wheel(sol) -> WheelResult:
    """One bulk temperature: V dT/dt = (1 − γ)P_f − h* A_e (T − θ_amb), integrated exactly for
    P_f piecewise linear between the recorded times (V, A_e of the wheel's geometry)."""
    s = sol.scene
    V = math.pi * s.R ** 2 * s.wheel_thickness
    A = 2 * math.pi * s.R ** 2 + 2 * math.pi * s.R * s.wheel_thickness
    lam = s.h_exchange * A / V
    t, P = sol.t, (1 - s.gamma) * sol.frictional_power
    T = _lumped_recurrence(np.asarray(t, float), np.asarray(P, float), V, lam, s.theta_amb,
                           s.theta_w0)
    heat_in = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(t) * (P[1:] + P[:-1]))])
    heat = V * (T - s.theta_w0)
    return WheelResult(t=t, contact_temperature=T, max_temperature=T.copy(), heat=heat,
                       heat_in=heat_in, heat_lost=heat_in - heat, model="lumped",
                       min_temperature=T.copy())


def wheel_field(sol, mesh: WheelMesh | None = None, dt: float | None = None,
                snapshot_times="auto", substeps: int | None = None,
                integrator: str = "modal") -> WheelResult:
    """The wheel's temperature field from a mechanics Solution (staggered, one-way coupling).

    ``integrator="modal"`` (default): exact in time. In the eigenmodes of (A, M)
    (:class:`~brake_mol.fem.modes.TensorModes`) M θ' + A θ = b(t) is a set of scalar ODEs,
    stepped exactly for a load linear between ``substeps`` samples of the recorded patch
    path per step; outputs at every step. The only time error is that sampling of the moving
    patch (second order in dt/substeps), and a step touches only the face rows of the modes.

    ``integrator="bdf2"``: BDF2 with a fixed step (implicit Euler for the first), the load
    averaged over each step from ``substeps`` samples; one factorisation per step size
    (:class:`~brake_mol.fem.cylinder.FourierBandSolver`). Kept as the cross-check.

    Parameters
    ----------
    sol : Solution
        Needs P_f(t), u(0,t), ω(t) on ``sol.t`` (every step, or a fine output grid).
    mesh : WheelMesh, optional
        Default :meth:`WheelMesh.for_path` (2.5 elements per patch radius over the band the
        recorded patch path sweeps).
    dt : float, optional
        Output step (modal) or time step (BDF2). Default: the patch moves a quarter of its
        radius per step over the material (:func:`patch_speed`), at most t_end/600.
        Measured on Example 1 (validation/wheel_field.md): BDF2 at that step is 2–4 % below
        the dt → 0 peak surface temperature, the modal integrator with its default substeps
        within 0.1 %.
    snapshot_times : sequence of float, "auto" or None
        Times at which the contact face is kept ("auto": four evenly spaced, end included).
    substeps : int, optional
        Samples of the patch path per step: modal default 4 (the load is linear between
        them, its heat the exact integral of the recorded power), BDF2 default 8 (averaged
        into the step's load).
    integrator : {"modal", "bdf2"}
    """
    import time

    wall0 = time.perf_counter()
    s = sol.scene
    if integrator not in ("modal", "bdf2"):
        raise SceneError(f"wheel integrator = {integrator!r}: must be 'modal' or 'bdf2'")
    substeps = (4 if integrator == "modal" else 8) if substeps is None else substeps
    F = WheelField(s, mesh or WheelMesh.for_path(s, sol))
    t_end = float(sol.t[-1])
    ang_rec = _angle(sol.t, sol.omega)
    if dt is None:
        dt = min(s.patch_radius / (4.0 * patch_speed(sol)), t_end / 600)
    if not (dt > 0 and math.isfinite(dt)):
        raise SceneError(f"wheel dt = {dt!r}: must be > 0")
    if not (isinstance(substeps, int) and substeps >= 1):
        raise SceneError(f"substeps = {substeps!r}: must be an integer >= 1")
    N = max(2, int(math.ceil(t_end / dt)))
    dt = t_end / N
    tg = np.linspace(0.0, t_end, N + 1)
    P = (1 - s.gamma) * sol.frictional_power
    if isinstance(snapshot_times, str):
        snapshot_times = np.linspace(0.0, t_end, 5)[1:]
    snaps_t = [] if snapshot_times is None else sorted(float(x) for x in snapshot_times)
    if integrator == "modal":
        return _modal_field(sol, F, tg, P, ang_rec, substeps, snaps_t, wall0)
    # the patch path at sub-samples centred on each new time level: the average of the load
    # over [t_{n+1} − dt/2, t_{n+1} + dt/2] is b(t_{n+1}) + O(dt²), so BDF2 stays second
    # order while the patch's discrete positions are smeared into a continuous track (an
    # average over [t_n, t_{n+1}] would lag by dt/2: first order)
    # (the first, implicit-Euler step averages over [0, 3dt/2]: BDF2's heat content
    # 3/2 H_n − 1/2 H_{n−1} then equals the heat that entered by t_n + dt/2, exactly)
    frac = (np.arange(substeps) + 0.5) / substeps
    ts = tg[1:, None] + (frac - 0.5)[None, :] * dt
    ts[0] = frac * 1.5 * dt
    ts = np.minimum(ts.ravel(), t_end)
    u_s = np.interp(ts, sol.t, sol.tip_displacement)
    a_s = np.interp(ts, sol.t, ang_rec)
    p_s = np.interp(ts, sol.t, P) / substeps
    theta = np.full(F.mesh.size, s.theta_w0)
    S = F.fourier_solver()
    t_factor = time.perf_counter()
    S.factor(1.0, dt)             # first step: implicit Euler
    t_factor = time.perf_counter() - t_factor
    out_ct, out_max, out_min, out_heat, out_in, out_lost = [], [], [], [], [0.0], [0.0]
    snapshot_t, snapshots, snap_i = [], [], 0
    amb_total = float(F.ambient_load.sum())
    prev = None
    q_in = q_lost = off_max = 0.0
    t_load = t_solve = t_refactor = 0.0
    rhs = np.empty(F.mesh.size)
    u_g = np.interp(tg, sol.t, sol.tip_displacement)
    a_g = np.interp(tg, sol.t, ang_rec)

    def record(n, th):
        nonlocal snap_i, off_max
        nodes, w, _, _, off = F.patch(u_g[n], a_g[n])
        off_max = max(off_max, off)
        out_ct.append(float(w @ th[nodes]))
        out_max.append(float(th.max()))
        out_min.append(float(th.min()))
        out_heat.append(float(F.volume_weights @ th - s.theta_w0 * F.volume_weights.sum()))
        while snap_i < len(snaps_t) and snaps_t[snap_i] <= tg[n] + 0.5 * dt:
            snapshot_t.append(tg[n])
            snapshots.append(F.face(th).copy())
            snap_i += 1

    record(0, theta)
    qs = (s.h, F.q_dy, F.q_dz, F.q_w, F.mesh.r, F.mesh.phi.size, F.mesh.x.size)
    b = np.empty(F.mesh.size)
    hist = np.empty(F.mesh.size)
    for n in range(N):
        c0 = time.perf_counter()
        b[:] = F.ambient_load
        accumulate_patch_load(b, u_s, a_s, p_s, n * substeps, (n + 1) * substeps, *qs,
                              F._pn, F._pw, F._pu, F._ppsi)
        if prev is None:
            hist[:] = theta
        else:
            np.multiply(theta, 2.0, out=hist)
            hist -= 0.5 * prev
        F.apply(1.0, hist, 0.0, hist, out=rhs)
        rhs += dt * b
        c1 = time.perf_counter()
        if n == 1:
            c = time.perf_counter()
            S.factor(1.5, dt)      # then BDF2
            t_refactor = time.perf_counter() - c
            t_factor += t_refactor
        new = S.solve(rhs)
        t_solve += time.perf_counter() - c1
        t_load += c1 - c0
        # heat accounting of the scheme: heat_in[n] − heat_lost[n] = 3/2 H_n − 1/2 H_{n−1}
        # − H_0 (the first step counts 3/2: Euler's H_1 − H_0 enters BDF2's Ĥ_1 so)
        w_n = 1.5 * dt if n == 0 else dt
        q_in += w_n * float(b.sum() - amb_total)
        q_lost += w_n * float(F.robin_weights @ new - amb_total)  # net h*(θ − θ_amb)
        prev, theta = theta, new
        out_in.append(q_in)
        out_lost.append(q_lost)
        record(n + 1, theta)
    _warn_off_face(s, off_max)
    stats = {"coupling": "staggered", "integrator": "bdf2", "h": s.h, "mesh": F.mesh.shape,
             "unknowns": F.mesh.size, "steps": N, "dt": dt, "substeps": substeps,
             "factor_time": t_factor,
             "load_time": t_load, "solve_time": t_solve - t_refactor,
             "wall_time": time.perf_counter() - wall0, "patch_off_face": off_max}
    return WheelResult(t=tg, contact_temperature=np.array(out_ct), max_temperature=np.array(out_max),
                       heat=np.array(out_heat), heat_in=np.array(out_in),
                       heat_lost=np.array(out_lost), snapshot_t=np.array(snapshot_t),
                       snapshots=snapshots, angles=a_g, model="field", stats=stats,
                       mesh=F.mesh, min_temperature=np.array(out_min))


def _modal_field(sol, F, tg, P, ang_rec, substeps, snaps_t, wall0) -> WheelResult:
    """:func:`wheel_field` with the modal integrator: exact steps of η' + Λη = Vᵀ b(t) for b
    linear between the samples t_n + k dt/substeps of the patch path."""
    import time

    s = sol.scene
    c0 = time.perf_counter()
    T = F.modes()
    t_modes = time.perf_counter() - c0
    nm, nl, nr = T.lam.shape
    nphi, nx = F.mesh.phi.size, F.mesh.x.size
    N, dt = tg.size - 1, float(tg[1] - tg[0])
    h = dt / substeps
    ts = np.linspace(0.0, tg[-1], N * substeps + 1)
    u_s = np.interp(ts, sol.t, sol.tip_displacement)
    a_s = np.interp(ts, sol.t, ang_rec)
    p_s = np.interp(ts, sol.t, P)
    # the sub-steps' mean power, exact for the recorded (piecewise-linear) P: the heat input
    # is ∫P dt of the mechanics whatever the sampling
    cum = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(sol.t) * (P[1:] + P[:-1]))])
    cum_s = np.interp(ts, sol.t, cum)
    cum_s[-1] = cum[-1]
    p_bar = np.diff(cum_s) / h
    E, a0, a1 = (np.ascontiguousarray(x.reshape(-1)) for x in decay_weights(T.lam, h))
    # heat content and Robin loss: φ-uniform weights, so only the m = 0 coefficients count
    # (Parseval for the rfft: Σ_j a_j b_j = â_0 b̂_0 / n_φ when a is uniform in φ)
    cH = T.project(F.volume_weights)[0].real.reshape(-1) / nphi
    cR = T.project(F.robin_weights)[0].real.reshape(-1) / nphi
    amb_total = float(F.ambient_load.sum())
    pairs = lambda z: np.ascontiguousarray(np.stack([z.real, z.imag], -1).reshape(-1, 2))
    g_amb = pairs(T.project(F.ambient_load))
    c_amb = (a0 + a1)[:, None] * g_amb
    eta = pairs(T.coefficients(np.full(F.mesh.size, s.theta_w0), F.M))
    g = np.zeros((2,) + eta.shape)       # the load at the two ends of a sub-step
    nlr = nl * nr
    H0 = float(cH @ eta[:nlr, 0])
    quad = (s.h, F.q_dy, F.q_dz, F.q_w, F.mesh.r, nphi, nx, F._pn, F._pw, F._pu, F._ppsi)
    march = (E, a0, a1, c_amb, T.face_weights, T._twiddle, nm, cR, T.lam[0].reshape(-1),
             g_amb[:nlr, 0].copy(), h, amb_total, u_s, a_s, p_s, p_bar)

    out_ct, out_max, out_min, out_heat, out_in, out_lost = [], [], [], [], [0.0], [0.0]
    snapshot_t, snapshots = [], []
    off_max = q_in = q_lost = 0.0
    snap_i = 0
    t_load = t_face = 0.0

    def record(n):
        nonlocal snap_i, off_max
        face = T.face(eta.view(np.complex128).reshape(nm, nl, nr)).reshape(-1)
        nodes, w, _, _, off = F.patch(u_s[n * substeps], a_s[n * substeps])
        off_max = max(off_max, off)
        out_ct.append(float(w @ face[nodes // nx]))
        out_max.append(float(face.max()))
        out_min.append(float(face.min()))
        out_heat.append(float(cH @ eta[:nlr, 0]) - H0)
        while snap_i < len(snaps_t) and snaps_t[snap_i] <= tg[n] + 0.5 * dt:
            snapshot_t.append(tg[n])
            snapshots.append(face.reshape(nr, nphi).copy())
            snap_i += 1

    record(0)
    _patch_modal_load(0, g[0], *quad, T.face_weights, T._twiddle, u_s, a_s, p_s)
    parity = np.zeros(1, dtype=np.int64)
    for n in range(N):
        c1 = time.perf_counter()
        q_lost += _modal_march(n * substeps, (n + 1) * substeps, eta, g, parity, *march,
                               *quad)
        q_in = float(cum_s[(n + 1) * substeps])
        c2 = time.perf_counter()
        out_in.append(q_in)
        out_lost.append(q_lost)
        record(n + 1)
        t_load += c2 - c1
        t_face += time.perf_counter() - c2
    _warn_off_face(s, off_max)
    stats = {"coupling": "staggered", "integrator": "modal", "h": s.h, "mesh": F.mesh.shape,
             "unknowns": F.mesh.size, "modes": int(T.lam.size), "steps": N, "dt": dt,
             "substeps": substeps, "factor_time": t_modes, "load_time": t_load,
             "solve_time": t_face, "wall_time": time.perf_counter() - wall0,
             "patch_off_face": off_max}
    return WheelResult(t=tg, contact_temperature=np.array(out_ct),
                       max_temperature=np.array(out_max), heat=np.array(out_heat),
                       heat_in=np.array(out_in), heat_lost=np.array(out_lost),
                       snapshot_t=np.array(snapshot_t), snapshots=snapshots,
                       angles=a_s[::substeps].copy(), model="field", stats=stats, mesh=F.mesh,
                       min_temperature=np.array(out_min))


@nb.njit(cache=True)
def _patch_modal_load(k, out, h, qdy, qdz, qw, rn, nphi, nx, nodes, w, wu, wpsi, W, tw, u_s,
                      a_s, p_s):
    """out = Vᵀ (p_k L(u_k, Θ_k)): the modal load of the patch at path sample k."""
    patch_weights(u_s[k], a_s[k], h, qdy, qdz, qw, rn, nphi, nx, nodes, w, wu, wpsi)
    for c in range(w.size):
        w[c] *= p_s[k]
    face_load_into(nodes, w, nphi, nx, W, tw, out.reshape(W.shape[0], W.shape[2], 2))


@nb.njit(cache=True)
def _modal_march(k0, k1, eta, g, parity, E, a0, a1, c_amb, W, tw, nm, cR, lam0, g_amb0, dt,
                 amb_total, u_s, a_s, p_s, p_bar, h, qdy, qdz, qw, rn, nphi, nx, nodes, w, wu,
                 wpsi):
    """Exact sub-steps k0 → k1 of the modal heat equation under the moving patch.

    The load is P(t) L(u(0,t), Θ(t)) linear between the samples, plus a constant share that
    makes each sub-step's heat input the exact integral p_bar[k] dt of the recorded power.
    g[parity[0]] holds the modal load at sample k0 on entry, and g[parity[0]] that at k1 on
    return. Returns ∫ h*(θ − θ_amb) dS dt over the sub-steps (exact: ∫η dt = (∫g dt − Δη)/λ
    per mode, m = 0 modes only)."""
    nlr = cR.size
    old = np.empty(nlr)
    l0 = np.empty(nlr)
    lost = 0.0
    with_c = amb_total != 0.0
    cur = parity[0]
    for k in range(k0, k1):
        nxt = 1 - cur
        patch_weights(u_s[k + 1], a_s[k + 1], h, qdy, qdz, qw, rn, nphi, nx, nodes, w, wu,
                      wpsi)
        for i in range(nlr):
            old[i] = eta[i, 0]
        d = p_bar[k] - 0.5 * (p_s[k] + p_s[k + 1])
        load_and_step(nodes, w, nphi, nx, W, tw, eta, E, a0, a1, g[cur], g[nxt], p_s[k + 1],
                      d, c_amb, with_c, l0)
        for i in range(nlr):
            ig = dt * (0.5 * (g[cur, i, 0] + g[nxt, i, 0]) + d * l0[i] + g_amb0[i])
            lost += cR[i] * (ig - (eta[i, 0] - old[i])) / lam0[i]
        lost -= dt * amb_total
        cur = nxt
    parity[0] = cur
    return lost


def patch_speed(sol) -> float:
    """Largest speed of the patch over the wheel's material: |(u_t(0) − ωh, ωu(0))|, i.e.
    √(s² + (ω u(0))²) (the lab velocity of the face at (u, h) is ω(h, −u))."""
    return float(np.max(np.hypot(sol.slip, sol.omega * sol.tip_displacement))) + 1e-12


def _warn_off_face(scene, off: float) -> None:
    """Warn when the patch left the contact face (tip displacement beyond the half-chord)."""
    if off > 1e-9:
        import warnings

        l = math.sqrt(max(scene.R ** 2 - scene.h ** 2, 0.0))
        warnings.warn(f"the contact patch left the wheel face (up to {100 * off:.0f}% of it "
                      f"beyond the rim R = {scene.R:g}; half-chord l = sqrt(R^2 - h^2) = "
                      f"{l:.3g}): its heat was put on the rim nodes. Raise R for this scene.",
                      WheelGeometryWarning, stacklevel=3)


class WheelGeometryWarning(UserWarning):
    """The contact patch reached beyond the wheel's rim."""
