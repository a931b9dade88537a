"""Physical parameters of the single-link flexible manipulator (Section 2 of the paper)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ._checks import check_finite_positive, check_real

__all__ = ["ArmParameters"]


@dataclass(frozen=True)
class ArmParameters:
    """The aluminium laboratory arm of this literature (Tokhi, Azad, Mohamed; Sheffield rig).

    All fields in SI units. The beam is a uniform Euler-Bernoulli beam of rectangular
    cross-section, pinned to a rigid hub at ``x = 0`` and free at ``x = length``, where a
    point payload may sit (its rotary inertia is neglected, as in Eq. 2).

    ``damping_ratio`` adds structural damping beyond the paper (whose Eq. 2 is undamped):
    *modal* damping, the same ratio ``zeta`` for every flexible mode of the discretised arm,
    so that mode ``j`` decays as ``exp(-zeta omega_j t)`` and rings at
    ``omega_j sqrt(1 - zeta^2)``; the rigid-body rotation stays undamped (no torque is needed
    to keep the arm turning). See :func:`flexarm.fd.simulate`. About 0.01 is typical of the
    first mode of an aluminium beam. With the default 0 the solver runs exactly the
    undamped arithmetic of the paper's track.

    Attributes
    ----------
    length : float
        ``L``, arm length from the hub axis to the tip (m).
    width : float
        ``b``, cross-section width (m).
    thickness : float
        ``h``, cross-section thickness, in the plane of bending (m).
    youngs_modulus : float
        ``E``, Young's modulus (Pa).
    density : float
        Volumetric density (kg/m^3).
    hub_inertia : float
        ``I_h``, moment of inertia of the rigid hub (kg m^2).
    payload : float
        ``M_p``, point mass at the tip (kg); 0 for no payload.
    damping_ratio : float
        ``zeta``, modal damping ratio of every flexible mode, in [0, 1); 0 for the paper's
        undamped arm.

    Raises
    ------
    ValueError
        If a field is not finite and positive (``payload`` may be 0), or ``damping_ratio`` is
        outside [0, 1), naming the field.

    Examples
    --------
    >>> p = ArmParameters(payload=0.02)
    >>> round(p.flexural_rigidity, 3), round(p.mass_per_length, 4)
    (3.687, 0.1649)
    """

    length: float = 0.96  # L, arm length from hub axis to tip (m)
    width: float = 19.008e-3  # b, cross-section width (m)
    thickness: float = 3.2004e-3  # h, cross-section thickness, in the plane of bending (m)
    youngs_modulus: float = 71e9  # E, Young's modulus of aluminium (Pa)
    density: float = 2710.0  # volumetric density of aluminium (kg/m^3)
    hub_inertia: float = 5.86e-4  # I_h, moment of inertia of the rigid hub (kg m^2)
    payload: float = 0.0  # M_p, point mass at the tip (kg); 0 for no payload
    damping_ratio: float = 0.0  # zeta, modal damping ratio of every flexible mode, in [0, 1); 0: Eq. (2)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name == "damping_ratio":
                check_real("damping_ratio", self.damping_ratio, low=0.0, high=1.0, high_open=True)
            else:
                check_finite_positive(f.name, getattr(self, f.name), allow_zero=f.name == "payload")

    @property
    def area(self) -> float:
        """Cross-section area b*h (m^2)."""
        return self.width * self.thickness

    @property
    def second_moment(self) -> float:
        """Second moment of area I = b*h^3/12 about the bending axis (m^4)."""
        return self.width * self.thickness**3 / 12.0

    @property
    def flexural_rigidity(self) -> float:
        """EI, flexural rigidity (N m^2)."""
        return self.youngs_modulus * self.second_moment

    @property
    def mass_per_length(self) -> float:
        """rho in Eq. (2): mass per unit length rho_v*A (kg/m)."""
        return self.density * self.area

    @property
    def beam_mass(self) -> float:
        """Mass of the beam (kg)."""
        return self.mass_per_length * self.length

    @property
    def total_inertia(self) -> float:
        """Rigid-body inertia about the hub axis: I_h + rho L^3/3 + M_p L^2 (kg m^2)."""
        return self.hub_inertia + self.mass_per_length * self.length**3 / 3 + self.payload * self.length**2

    def replace(self, **changes) -> ArmParameters:
        """A copy with some fields changed (validated like the original)."""
        return dataclasses.replace(self, **changes)
