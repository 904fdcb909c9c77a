"""The units of a robot's fields, and values plausible only in other units (a warning, never an error).

Robot files and URDF are SI: angles in rad, lengths in m, masses in kg, inertias in kg m², joint
velocities in rad/s (m/s), torques in N m (N), viscous friction in N m s/rad (N s/m), times in s.
A value that a manipulator would only have in degrees, millimetres or grams — an ``alpha`` of 90,
a link length of 400, a link mass of 8000, a link-side armature of 15 000 kg m² (a rotor inertia
given in kg cm²) — is almost always a unit slip: :func:`unit_warning` says which unit the field is
read in and what the value would be in SI from the likely unit. :func:`friction_warning` catches
the friction that a joint's own torque limit could never overcome (a torque limit or a friction in
the wrong unit, or a wrong field).
"""

from __future__ import annotations

import math

#: Field -> its unit (revolute, prismatic joint where they differ).
UNITS = {
    "alpha": "rad",
    "theta": "rad",
    "a": "m",
    "d": "m",
    "mass": "kg",
    "com": "m",
    "inertia": "kg m^2",
    "gravity": "m/s^2",
    "position": ("rad", "m"),
    "velocity": ("rad/s", "m/s"),
    "torque": ("N m", "N"),
    "armature": ("kg m^2", "kg"),
    "origin": "m",
}
#: Angles above this (rad) look like degrees: 2π, one turn.
MAX_ANGLE = 2 * math.pi
#: Revolute position limits beyond ±MAX_TURNS turns look like degrees.
MAX_TURNS = 2
#: Link lengths, offsets, centres of mass and prismatic ranges above this (m) look like millimetres.
MAX_LENGTH = 5.0
#: Link masses above this (kg, a tonne) look like grams.
MAX_MASS = 1000.0
#: Gravity above this (m/s²) looks like mm/s².
MAX_GRAVITY = 100.0
#: Joint velocities above this (rad/s, ten turns a second) look like deg/s or rpm.
MAX_VELOCITY = 20 * math.pi
#: Link-side armature above this (kg m², or kg on a prismatic joint) looks like kg cm² (or g): the
#: largest industrial drives reach tens of kg m² (J_m G², e.g. 1e-3 kg m² through a 160:1 gear is 26).
MAX_ARMATURE = 1000.0


def _angle(value: float, field: str, limit: float) -> str | None:
    if abs(value) <= limit:
        return None
    return (
        f"{field} = {value:g} rad is beyond ±{limit:.4g} rad: {field} is in rad (degrees? {value:g}° = "
        f"{math.radians(value):.6g} rad)"
    )


def unit_warning(field: str, value: float, kind: str = "revolute", mass: float | None = None) -> str | None:
    """The warning for ``value`` of ``field`` (a key of :data:`UNITS`; ``kind`` the joint's), or None."""
    value = float(value)
    if field in ("alpha", "theta"):
        return _angle(value, field, MAX_ANGLE)
    if field in ("a", "d", "com", "origin") or (field == "position" and kind == "prismatic"):
        if abs(value) <= MAX_LENGTH:
            return None
        return (
            f"{field} = {value:g} m is above {MAX_LENGTH:g} m: lengths are in m (millimetres? {value:g} mm = "
            f"{value / 1000:g} m)"
        )
    if field == "position":
        return _angle(value, "a position limit", MAX_TURNS * MAX_ANGLE)
    if field == "mass":
        if value <= MAX_MASS:
            return None
        return f"mass = {value:g} kg is above a tonne: masses are in kg (grams? {value:g} g = {value / 1000:g} kg)"
    if field == "gravity":
        if abs(value) <= MAX_GRAVITY:
            return None
        return (
            f"gravity {value:g} m/s^2 is above {MAX_GRAVITY:g} m/s^2: gravity is in m/s^2 (mm/s^2? "
            f"{value:g} mm/s^2 = {value / 1000:g} m/s^2)"
        )
    if field == "velocity" and kind == "revolute":
        if value <= MAX_VELOCITY:
            return None
        return (
            f"velocity limit {value:g} rad/s is above {MAX_VELOCITY:.4g} rad/s (ten turns a second): joint "
            f"velocities are in rad/s (deg/s? {value:g} deg/s = {math.radians(value):.4g} rad/s)"
        )
    if field == "armature":
        if value <= MAX_ARMATURE:
            return None
        if kind == "prismatic":
            return (
                f"armature = {value:g} kg is above {MAX_ARMATURE:g} kg: the link-side drive inertia of a prismatic "
                f"joint is in kg (grams? {value:g} g = {value / 1000:g} kg)"
            )
        return (
            f"armature = {value:g} kg m^2 is above {MAX_ARMATURE:g} kg m^2: the link-side drive inertia is in "
            f"kg m^2, rotor_inertia x gear_ratio^2 (rotor inertia in kg cm^2? {value:g} kg cm^2 = {value * 1e-4:g} "
            f"kg m^2)"
        )
    if field == "inertia" and mass is not None and mass > 0:
        if value <= mass * MAX_LENGTH**2:
            return None
        return (
            f"a principal moment of inertia {value:g} kg m^2 is above mass x ({MAX_LENGTH:g} m)^2 = "
            f"{mass * MAX_LENGTH**2:g} kg m^2: inertias are in kg m^2 about the COM (kg mm^2? {value:g} kg mm^2 "
            f"= {value * 1e-6:g} kg m^2)"
        )
    return None


def friction_warning(friction, torque_limit: float | None, kind: str = "revolute") -> str | None:
    """The warning for a joint whose friction at rest (static, Coulomb) or actuator dead zone is at
    least its torque limit: its drive could never move it. ``friction`` is a ``model.Friction``."""
    if torque_limit is None:
        return None
    unit = "N" if kind == "prismatic" else "N m"
    tc_plus, tc_minus = friction.coulomb
    candidates = [
        ("static friction", friction.static or 0.0),
        ("Coulomb friction", max(tc_plus, -tc_minus)),
        ("dead zone", friction.dead_zone),
    ]
    what, value = max(candidates, key=lambda c: c[1])
    if value < torque_limit:
        return None
    return (
        f"the {what} {value:g} {unit} is at least the torque limit {torque_limit:g} {unit}: the drive could "
        f"never move the joint (friction and limits are link-side, in {unit}; check both units)"
    )
