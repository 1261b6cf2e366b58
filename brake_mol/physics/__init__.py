"""The contact physics every method shares: the friction law μ(|s|, θ) (4.8) or a user's
:class:`FrictionLaw`, the regularised sign, the hardness H(p) and the contact pressure (2.6)
(:mod:`.friction`), and the kernels' contact state and wheel drive (:mod:`.contact`)."""

from brake_mol.physics.friction import (
    FrictionLaw,
    FrictionLawError,
    contact_pressure,
    hardness,
    hardness_dp,
    paper_friction,
    paper_friction_ds,
    paper_friction_dtheta,
    sgn_eps,
    sgn_eps_ds,
)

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
