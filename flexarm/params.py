"""Physical parameters of the single-link flexible manipulator (Section 2 of the paper)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ._checks import check_finite_positive, check_real

__all__ = ["DRIVE_FIELDS", "LAB_DRIVE", "ArmParameters", "payload_grams"]

#: Nonlinear drive of a laboratory flexible arm, for ``ArmParameters(**LAB_DRIVE)`` (all
#: fields default to 0, off). Sources:
#:
#: * ``motor_inertia``: the Quanser SRV02 rotary servo (User Manual v1.0, Table 3.1, high-gear
#:   configuration, the base of Quanser's rotary flexible link): rotor 3.90e-7 plus
#:   tachometer 7.06e-8 kg m^2 through the gear ratio K_g = 70 at gearbox efficiency
#:   eta_g = 0.90, i.e. ``eta_g K_g^2 J_m = 2.03e-3`` kg m^2 at the hub;
#: * ``viscous_friction``: the same table's equivalent viscous damping at the load,
#:   B_eq = 0.015 N m s/rad;
#: * ``static_friction / coulomb_friction = 1.5`` and the Gaussian Stribeck curve: the
#:   friction model of Canudas de Wit, Olsson, Astrom and Lischinsky, "A new model for control
#:   of systems with friction", IEEE TAC 40(3), 1995 (F_s = 1.5 F_c);
#: * *assumptions* (no published value for this rig was found): the Coulomb level 0.02 N m
#:   (about 0.16 V of the SRV02's 0.128 N m/V stall torque constant at the load, the order of
#:   the break-away voltage of such drives), the Stribeck velocity 0.01 rad/s, a backlash of
#:   0.1 degree (1.75e-3 rad) with a mesh stiffness of 1000 N m/rad and a mesh damping of
#:   0.28 N m s/rad (a damping ratio of 0.1 of the motor on the mesh, sqrt(k_g J_m) = 1.42),
#:   and an amplifier dead zone of 0.005 N m.
LAB_DRIVE = {
    "coulomb_friction": 0.02,
    "static_friction": 0.03,
    "stribeck_velocity": 0.01,
    "viscous_friction": 0.015,
    "motor_inertia": 2.03e-3,
    "backlash": 1.75e-3,
    "gear_stiffness": 1000.0,
    "amplifier_dead_zone": 0.005,
    "gear_damping": 0.28,
}

#: The fields of :class:`ArmParameters` that describe the drive's nonlinearities (0: off).
DRIVE_FIELDS = (*LAB_DRIVE, "motor_damping")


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
    coulomb_friction : float
        ``F_c``, Coulomb (sliding) friction torque of the hub bearing (N m); 0: none.
    static_friction : float
        ``F_s``, break-away torque of the hub (N m): a hub at rest stays at rest under any
        torque of magnitude ``<= F_s``; at least ``coulomb_friction`` (equal: no Stribeck dip).
    stribeck_velocity : float
        ``v_s``, the Stribeck velocity (rad/s): sliding friction ``F_c + (F_s - F_c)
        exp(-(v / v_s)^2)``; must be positive when ``static_friction > coulomb_friction``.
    viscous_friction : float
        ``b``, viscous friction of the hub (N m s/rad).
    motor_inertia : float
        ``J_m``, the motor and gears' inertia reflected to the hub side of the gearbox
        (kg m^2); 0: the motor torque acts on the hub directly (no gearbox).
    backlash : float
        Total dead band of the gear mesh (rad, hub side); needs ``motor_inertia > 0``.
    gear_stiffness : float
        ``k_g``, stiffness of the gear mesh in contact (N m/rad); required (> 0) with
        ``motor_inertia > 0``.
    amplifier_dead_zone : float
        Half-width of the amplifier's dead zone (N m): commands within it give no torque,
        larger ones lose it.
    gear_damping : float
        ``c_g``, damping of the gear mesh in contact (N m s/rad), so that the teeth's impacts
        lose energy (a coefficient of restitution below 1).
    motor_damping : float
        ``b_m``, viscous friction of the motor and gears, on the motor side of the backlash
        (N m s/rad, reflected to the hub side).

    See :mod:`flexarm.drive` for the laws and the scheme, and :data:`LAB_DRIVE` for values
    of a laboratory rig, with their sources.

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
    coulomb_friction: float = 0.0  # F_c, Coulomb friction torque of the hub (N m); 0: none
    static_friction: float = 0.0  # F_s >= F_c, break-away torque of the hub (N m)
    stribeck_velocity: float = 0.0  # v_s, Stribeck velocity (rad/s); > 0 when F_s > F_c
    viscous_friction: float = 0.0  # b, viscous friction of the hub (N m s/rad)
    motor_inertia: float = 0.0  # J_m, motor + gears reflected to the hub side (kg m^2); 0: no gearbox
    backlash: float = 0.0  # total dead band of the gear mesh (rad); needs motor_inertia > 0
    gear_stiffness: float = 0.0  # k_g, gear mesh stiffness in contact (N m/rad); > 0 with a motor
    amplifier_dead_zone: float = 0.0  # half-width of the amplifier's dead zone (N m)
    gear_damping: float = 0.0  # c_g, damping of the gear mesh in contact (N m s/rad)
    motor_damping: float = 0.0  # b_m, viscous friction on the motor side (N m s/rad)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name == "damping_ratio":
                check_real("damping_ratio", self.damping_ratio, low=0.0, high=1.0, high_open=True)
            else:
                allow_zero = f.name == "payload" or f.name in DRIVE_FIELDS
                check_finite_positive(f.name, getattr(self, f.name), allow_zero=allow_zero)
        if self.static_friction < self.coulomb_friction:
            raise ValueError(
                f"static_friction must be in [coulomb_friction, inf) = [{self.coulomb_friction!r}, inf), "
                f"got {self.static_friction!r}"
            )
        if self.static_friction > self.coulomb_friction and self.stribeck_velocity == 0:
            raise ValueError(
                "stribeck_velocity must be in (0, inf) when static_friction > coulomb_friction, got 0.0"
            )
        gearbox = (self.backlash, self.gear_stiffness, self.gear_damping, self.motor_damping)
        if self.motor_inertia == 0 and any(v > 0 for v in gearbox):
            raise ValueError(
                "motor_inertia must be in (0, inf) with a backlash, gear_stiffness, gear_damping or "
                "motor_damping (the gearbox sits between the motor and the hub), got 0.0"
            )
        if self.motor_inertia > 0 and self.gear_stiffness == 0:
            raise ValueError("gear_stiffness must be in (0, inf) with motor_inertia > 0, got 0.0")

    @property
    def is_linear(self) -> bool:
        """True when every drive nonlinearity is off (friction, gearbox, dead zone all 0): the
        arm is then exactly the linear FD model, run by the linear code paths unchanged."""
        return all(getattr(self, name) == 0 for name in DRIVE_FIELDS)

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


def payload_grams(kg: float) -> float | int:
    """A payload in kg as tables and labels show it: in grams, a whole number of grams as an
    ``int`` (``0.025`` kg shows as ``25``, ``0.0125`` as ``12.5``), so that two payloads
    never share a label by rounding.

    Examples
    --------
    >>> payload_grams(0.025), payload_grams(0.0125), payload_grams(0.0)
    (25, 12.5, 0)
    """
    grams = check_finite_positive("payload", kg, allow_zero=True) * 1000
    return round(grams) if abs(grams - round(grams)) <= 1e-9 * max(1.0, abs(grams)) else grams
