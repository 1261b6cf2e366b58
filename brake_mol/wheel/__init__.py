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
as nodal values), is :mod:`brake_mol.solvers.monolithic`, with the wheel's rows, Newton
matrix and preconditioner from :mod:`.block`.

Modules: :mod:`.mesh` (:class:`WheelMesh`), :mod:`.operators` (:class:`WheelField`: M, A,
their solvers and eigenmodes, the patch load), :mod:`.patch` (the contact-patch kernels),
:mod:`.result` (:class:`WheelResult`, the off-face warning), :mod:`.lumped`
(:func:`lumped_wheel`), :mod:`.staggered` (:func:`wheel_field`: the modal and BDF2
integrators), :mod:`.block` (the monolithic coupling's nodal and modal wheel blocks).
"""

from __future__ import annotations

from brake_mol.wheel.block import ModalWheelBlock, NodalWheelBlock, WheelBlock
from brake_mol.wheel.lumped import lumped_wheel
from brake_mol.wheel.mesh import MASS_LUMPING, WheelMesh
from brake_mol.wheel.operators import WheelField
from brake_mol.wheel.patch import accumulate_patch_load, patch_speed, patch_weights
from brake_mol.wheel.result import WheelGeometryWarning, WheelResult, warn_off_face
from brake_mol.wheel.staggered import wheel_field

__all__ = [
    "WheelMesh",
    "WheelField",
    "lumped_wheel",
    "wheel_field",
    "WheelResult",
    "WheelGeometryWarning",
    "patch_speed",
    "WheelBlock",
    "NodalWheelBlock",
    "ModalWheelBlock",
    "MASS_LUMPING",
    "patch_weights",
    "accumulate_patch_load",
    "warn_off_face",
]
