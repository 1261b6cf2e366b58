"""Contact-patch load kernels: the patch's weights on the face nodes and what is built on them.

The patch flux (1 − γ)P_f/(π r_p²) over the disc of radius ``patch_radius`` centred at
(y, z) = (u(0,t), h) is integrated onto the face by a fixed polar quadrature of the disc
carried along with the patch (smooth in t); each quadrature point lands on its four face nodes
with bilinear weights (:func:`patch_weights`, with the weights' derivatives w.r.t. u(0) and
the wheel angle Θ). On those weights: the nodal loads of one or a series of path samples
(:func:`add_patch_load`, :func:`accumulate_patch_load`), their modal projection
(:func:`patch_modal_load`), and the linearisation of the source P L(u(0), Θ) that the
monolithic coupling's Newton matrix needs (:func:`add_source_linearisation`,
:func:`source_linearisation_weights`).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from brake_mol.fem.modes import face_load_into

__all__ = [
    "patch_weights",
    "accumulate_patch_load",
    "patch_modal_load",
    "add_patch_load",
    "add_source_linearisation",
    "source_linearisation_weights",
    "patch_speed",
]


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


@nb.njit(cache=True)
def accumulate_patch_load(
    b, u_s, a_s, p_s, k0, k1, h, qdy, qdz, qw, rn, nphi, nx, nodes, w, wu, wpsi
):
    """b += Σ_{k0 ≤ k < k1} p_k L(u_k, Θ_k): patch loads of a series of path samples."""
    for k in range(k0, k1):
        patch_weights(u_s[k], a_s[k], h, qdy, qdz, qw, rn, nphi, nx, nodes, w, wu, wpsi)
        for c in range(nodes.size):
            b[nodes[c]] += p_s[k] * w[c]


@nb.njit(cache=True)
def patch_modal_load(
    k, out, h, qdy, qdz, qw, rn, nphi, nx, nodes, w, wu, wpsi, W, tw, u_s, a_s, p_s
):
    """out = Vᵀ (p_k L(u_k, Θ_k)): the modal load of the patch at path sample k."""
    patch_weights(u_s[k], a_s[k], h, qdy, qdz, qw, rn, nphi, nx, nodes, w, wu, wpsi)
    for c in range(w.size):
        w[c] *= p_s[k]
    face_load_into(nodes, w, nphi, nx, W, tw, out.reshape(W.shape[0], W.shape[2], 2))


@nb.njit(cache=True)
def add_patch_load(out, nodes, w, scale):
    """out[nodes] += scale · w: a patch load of total ``scale`` (repeated nodes add up)."""
    for k in range(nodes.size):
        out[nodes[k]] += scale * w[k]


@nb.njit(cache=True)
def add_source_linearisation(out, nodes, w, wu, wpsi, P, dp, du, da, sign):
    """out[nodes] += sign · (w dp + P (wu du + wpsi dΘ)): the patch source's linearisation.

    d[P L(u0, Θ)] = L dP + P (∂L/∂u0 δu0 + ∂L/∂Θ δΘ), with dp = δP, du = δu0, da = δΘ in the
    direction at hand (repeated nodes add up).
    """
    for k in range(nodes.size):
        out[nodes[k]] += sign * (w[k] * dp + P * (wu[k] * du + wpsi[k] * da))


@nb.njit(cache=True)
def source_linearisation_weights(w, wu, wpsi, P, dp, du, da, out):
    """out = w dp + P (wu du + wpsi dΘ): the source's linearisation as weights on the patch's
    face nodes (see :func:`add_source_linearisation`)."""
    for k in range(w.size):
        out[k] = w[k] * dp + P * (wu[k] * du + wpsi[k] * da)


def patch_speed(sol) -> float:
    """Largest speed of the patch over the wheel's material: |(u_t(0) − ωh, ωu(0))|, i.e.
    √(s² + (ω u(0))²) (the lab velocity of the face at (u, h) is ω(h, −u))."""
    return float(np.max(np.hypot(sol.slip, sol.omega * sol.tip_displacement))) + 1e-12
