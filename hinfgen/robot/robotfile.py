"""Robot files (YAML, SI units: ``units.py``) and the built-in models, validated into a ``Robot``.

The DH front end turns a standard or modified DH table into the chain of fixed
transforms and joint axes of ``model.py``:

* standard DH, link frame i after ``Rz(theta+q) Tz(d) Tx(a) Rx(alpha)``: the
  joint frame is ``Rz(theta) Tz(d)`` after the previous link's ``Tx(a) Rx(alpha)``,
  and the inertial data, given in DH frame i, is moved back through ``Tx(a) Rx(alpha)``;
* modified DH (Craig), ``Rx(alpha) Tx(a) Rz(theta+q) Tz(d)``: the joint frame is
  the DH frame itself.

Every problem in a file is collected and reported together, each with its
line and field (``links[2].inertia``) and what is allowed.
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import math
from pathlib import Path

import numpy as np

from ..util import exact
from ..util.errors import InputFileError, Problem
from ..util.yamlsource import LocatedYaml
from .bodies import C_IDENTIFIER, combine_bodies, move_inertia, rot_x, rot_z, snap, trans
from .model import Drive, Friction, Joint, Limits, Robot
from .units import friction_warning, unit_warning
from .urdf import load_urdf

BUILTIN_ALIASES = {"rm10_diagonal": ("rm10", "diagonal")}
TOP_KEYS = {
    "name",
    "description",
    "source",
    "convention",
    "gravity",
    "links",
    "payload",
    "model_reduction",
    "assumed",
    "identification",
}  # identification: written by hinfgen identify
LINK_KEYS = {
    "joint",
    "alpha",
    "a",
    "d",
    "theta",
    "mass",
    "com",
    "inertia",
    "limits",
    "drive",
    "armature",
    "friction",
    "name",
}
LIMIT_KEYS = {"position", "velocity", "torque"}
DRIVE_KEYS = {"encoder_lines", "gear_ratio", "torque_full_scale", "rotor_inertia"}
FRICTION_KEYS = {"viscous", "coulomb", "static", "stribeck_velocity", "dead_zone"}
PAYLOAD_KEYS = {"mass", "com", "inertia"}
CONVENTIONS = ("standard_dh", "modified_dh")


def builtin_names() -> list[str]:
    files = importlib.resources.files("hinfgen.robot.builtin")
    names = sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".yaml"))
    return sorted(names + list(BUILTIN_ALIASES))


def load_robot(spec: str | Path, *, base: str | None = None, tip: str | None = None) -> Robot:
    """Load a built-in model by name (``rm10``) or a robot file by path.

    ``base`` and ``tip`` pick the chain of a URDF file (``urdf.load_urdf``); a DH robot is a chain
    already, and giving them for one is an error. A name that is both a built-in and a directory
    (what ``hinfgen generate rm10 --out rm10`` leaves) is the built-in: a robot file is never a
    directory."""
    text_spec = str(spec)
    path = Path(text_spec)
    if path.suffix.lower() == ".urdf":
        return load_urdf(path, base=base, tip=tip)
    if base is not None or tip is not None:
        given = " and ".join(f"--{name} {value}" for name, value in (("base", base), ("tip", tip)) if value is not None)
        raise InputFileError(
            [
                Problem(
                    text_spec,
                    None,
                    "",
                    f"{given}: only a URDF robot has links to choose a chain "
                    "between; this is a DH robot (YAML), a chain already; leave out --base/--tip",
                )
            ]
        )
    if text_spec in BUILTIN_ALIASES:
        builtin, reduction = BUILTIN_ALIASES[text_spec]
        return load_robot(builtin).with_reduction(reduction)
    if path.is_dir() and not C_IDENTIFIER.match(text_spec):
        raise InputFileError([Problem(text_spec, None, "", "is a directory, not a robot file")])
    if not path.is_file() and C_IDENTIFIER.match(text_spec):
        resource = importlib.resources.files("hinfgen.robot.builtin") / f"{text_spec}.yaml"
        if not resource.is_file():
            what = "a directory, not a robot file" if path.is_dir() else "no such file"
            raise InputFileError(
                [
                    Problem(
                        text_spec,
                        None,
                        "",
                        f"{what}, and not a built-in model (built-ins: {', '.join(builtin_names())})",
                    )
                ]
            )
        return parse_robot(resource.read_text(), f"<built-in {text_spec}>")
    if not path.is_file():
        raise InputFileError([Problem(text_spec, None, "", "no such file")])
    return parse_robot(path.read_text(), str(path))


# --------------------------------------------------------------------------- validation


class _Checker:
    """Collects problems while reading values out of a ``LocatedYaml``."""

    def __init__(self, doc: LocatedYaml):
        self.doc = doc
        self.problems: list[Problem] = []
        self.warnings: list[Problem] = []

    def error(self, path: str, message: str):
        self.problems.append(self.doc.problem(path, message))

    def warn(self, path: str, message: str):
        self.warnings.append(self.doc.problem(path, message))

    def keys(self, mapping, path: str, allowed: set[str], required: set[str]) -> bool:
        if not isinstance(mapping, dict):
            self.error(path, f"must be a mapping with keys {sorted(allowed)}")
            return False
        for key in mapping:
            if key not in allowed:
                self.error(
                    f"{path}.{key}" if path else str(key), f"unknown key; allowed here: {', '.join(sorted(allowed))}"
                )
        for key in sorted(required - set(mapping)):
            self.error(path or "(top level)", f"missing required field '{key}'")
        return True

    def number(self, value, path: str, *, positive=False, nonnegative=False, unit: str = "") -> float | None:
        """A finite number (``unit``, if given, is named in the messages)."""
        suffix = f" ({unit})" if unit else ""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.error(path, f"must be a number{suffix}, got {value!r}")
            return None
        value = float(value)
        if not math.isfinite(value):
            self.error(path, f"must be finite{suffix}, got {value!r}")
            return None
        if positive and value <= 0:
            self.error(path, f"must be > 0{suffix}, got {value!r}")
            return None
        if nonnegative and value < 0:
            self.error(path, f"must be >= 0{suffix}, got {value!r}")
            return None
        return value

    def vector(self, value, path: str, size: int, unit: str = "") -> np.ndarray | None:
        if not isinstance(value, list) or len(value) != size:
            self.error(path, f"must be a list of {size} numbers{f' ({unit})' if unit else ''}, got {value!r}")
            return None
        items = [self.number(v, f"{path}[{k}]", unit=unit) for k, v in enumerate(value)]
        return None if any(v is None for v in items) else np.array(items)

    def matrix3(self, value, path: str) -> np.ndarray | None:
        if not isinstance(value, list) or len(value) != 3:
            self.error(path, "must be a 3x3 list of lists (kg m^2), e.g. [[Ixx,Ixy,Ixz],[Ixy,Iyy,Iyz],[Ixz,Iyz,Izz]]")
            return None
        rows = [self.vector(row, f"{path}[{k}]", 3, "kg m^2") for k, row in enumerate(value)]
        return None if any(r is None for r in rows) else np.array(rows)

    def plausible(self, path: str, field: str, values, kind: str = "revolute", mass: float | None = None) -> None:
        """Warn on values plausible only in other units (``units.unit_warning``)."""
        for value in np.ravel(values):
            message = unit_warning(field, value, kind, mass)
            if message is not None:
                self.warn(path, message)
                return

    def inertia(self, value, path: str) -> np.ndarray | None:
        tensor = self.matrix3(value, path)
        if tensor is None:
            return None
        scale = max(1.0, float(np.max(np.abs(tensor))))
        if np.max(np.abs(tensor - tensor.T)) > 1e-9 * scale:
            self.error(path, "must be symmetric (an inertia tensor about the COM)")
            return None
        eig = np.linalg.eigvalsh(tensor)
        if eig[0] < -1e-12 * scale:
            self.error(path, f"must be positive semidefinite; its eigenvalues are {eig.tolist()}")
            return None
        p = np.sort(eig)
        if p[0] + p[1] < p[2] - 1e-9 * scale:
            self.warn(
                path,
                "principal moments violate the triangle inequality "
                f"({p[0]:.4g} + {p[1]:.4g} < {p[2]:.4g}): not a physical rigid body",
            )
        return tensor


def parse_robot(text: str, filename: str) -> Robot:
    """Validate a robot file's text and build the ``Robot``; raise ``InputFileError``
    listing every problem. Warnings are kept in the returned robot's ``warnings``."""
    doc = LocatedYaml(text, filename)
    check = _Checker(doc)
    data = doc.data
    if not check.keys(data, "", TOP_KEYS, {"name", "convention", "gravity", "links"}):
        raise InputFileError(check.problems)

    name = data.get("name")
    if name is not None and (not isinstance(name, str) or not C_IDENTIFIER.match(name)):
        check.error("name", f"must be a C identifier (letters, digits, _; not starting with a digit), got {name!r}")
    convention = data.get("convention")
    if convention is not None and convention not in CONVENTIONS:
        check.error("convention", f"must be one of {', '.join(CONVENTIONS)}, got {convention!r}")
    reduction = data.get("model_reduction", "full")
    if reduction not in ("full", "diagonal"):
        check.error("model_reduction", f"must be 'full' or 'diagonal', got {reduction!r}")
    gravity = check.vector(data["gravity"], "gravity", 3, "m/s^2") if "gravity" in data else None
    if gravity is not None:
        check.plausible("gravity", "gravity", gravity)
    if "identification" in data and not isinstance(data["identification"], dict):
        check.error("identification", "must be a mapping (the record hinfgen identify writes)")
    for key in ("description", "source"):
        if key in data and not isinstance(data[key], str):
            check.error(key, "must be text")

    links = data.get("links")
    parsed_links = []
    if links is not None:
        if not isinstance(links, list) or not links:
            check.error("links", "must be a non-empty list, one entry per joint, base to tip")
        else:
            parsed_links = [_parse_link(check, link, f"links[{i}]") for i, link in enumerate(links)]

    payload = None
    if "payload" in data:
        payload = _parse_payload(check, data["payload"])

    if check.problems:
        raise InputFileError(check.problems)

    robot = _build_chain(name, convention, gravity, parsed_links, payload)
    return dataclasses.replace(
        robot,
        description=data.get("description", ""),
        source=data.get("source", ""),
        model_reduction=reduction,
        warnings=tuple(check.warnings),
    )


def _parse_link(check: _Checker, link, path: str) -> dict | None:
    if not check.keys(link, path, LINK_KEYS, {"joint", "alpha", "a", "d", "mass", "com", "inertia"}):
        return None
    out = {"name": link.get("name", f"joint{int(path[6:-1]) + 1}")}  # joints are 1..n for users
    kind = link.get("joint")
    if kind is not None and kind not in ("revolute", "prismatic"):
        check.error(f"{path}.joint", f"must be 'revolute' or 'prismatic', got {kind!r}")
    out["kind"] = kind
    for key, unit in (("alpha", "rad"), ("a", "m"), ("d", "m"), ("theta", "rad")):
        default = 0.0 if key == "theta" else None
        out[key] = check.number(link[key], f"{path}.{key}", unit=unit) if key in link else default
        if key in link and out[key] is not None:
            check.plausible(f"{path}.{key}", key, out[key])
    out["mass"] = check.number(link["mass"], f"{path}.mass", nonnegative=True, unit="kg") if "mass" in link else None
    out["com"] = check.vector(link["com"], f"{path}.com", 3, "m") if "com" in link else None
    out["inertia"] = check.inertia(link["inertia"], f"{path}.inertia") if "inertia" in link else None
    if out["mass"] is not None:
        check.plausible(f"{path}.mass", "mass", out["mass"])
    if out["com"] is not None:
        check.plausible(f"{path}.com", "com", out["com"])
    if out["inertia"] is not None and out["mass"] is not None:
        check.plausible(f"{path}.inertia", "inertia", np.max(np.linalg.eigvalsh(out["inertia"])), mass=out["mass"])
    out["limits"] = _parse_limits(check, link.get("limits", {}), f"{path}.limits", kind or "revolute")
    out["drive"] = _parse_drive(check, link.get("drive", {}), f"{path}.drive")
    out["armature"] = _parse_armature(check, link, out["drive"], path, kind == "prismatic")
    check.plausible(
        f"{path}.armature" if "armature" in link else f"{path}.drive", "armature", out["armature"], kind or "revolute"
    )
    out["friction"] = _parse_friction(check, link.get("friction", {}), f"{path}.friction", kind == "prismatic")
    message = friction_warning(out["friction"], out["limits"].torque, kind or "revolute")
    if message is not None:
        check.warn(f"{path}.friction", message)
    return out


def _parse_limits(check: _Checker, limits, path: str, kind: str = "revolute") -> Limits:
    if not check.keys(limits, path, LIMIT_KEYS, set()):
        return Limits()
    prismatic = kind == "prismatic"
    position = None
    if "position" in limits:
        pair = check.vector(limits["position"], f"{path}.position", 2, "m" if prismatic else "rad")
        if pair is not None:
            if pair[0] >= pair[1]:
                check.error(f"{path}.position", f"must be [lower, upper] with lower < upper, got {pair.tolist()}")
            position = (float(pair[0]), float(pair[1]))
            check.plausible(f"{path}.position", "position", pair, kind)
    speed = "m/s" if prismatic else "rad/s"
    velocity = (
        check.number(limits["velocity"], f"{path}.velocity", positive=True, unit=speed)
        if "velocity" in limits
        else None
    )
    if velocity is not None:
        check.plausible(f"{path}.velocity", "velocity", velocity, kind)
    torque = (
        check.number(limits["torque"], f"{path}.torque", positive=True, unit="N" if prismatic else "N m")
        if "torque" in limits
        else None
    )
    return Limits(position=position, velocity=velocity, torque=torque)


def _parse_drive(check: _Checker, drive, path: str) -> Drive:
    if not check.keys(drive, path, DRIVE_KEYS, set()):
        return Drive()
    units = {
        "encoder_lines": "lines per motor revolution",
        "gear_ratio": "motor revolutions per joint revolution",
        "torque_full_scale": "N m (N) at the DAC's full scale",
    }
    values = {
        k: check.number(drive[k], f"{path}.{k}", positive=True, unit=units[k])
        for k in sorted(DRIVE_KEYS - {"rotor_inertia"})
        if k in drive
    }
    if "rotor_inertia" in drive:
        values["rotor_inertia"] = check.number(
            drive["rotor_inertia"], f"{path}.rotor_inertia", nonnegative=True, unit="kg m^2, motor side"
        )
    return Drive(**{k: v for k, v in values.items() if v is not None})


def _parse_armature(check: _Checker, link: dict, drive: Drive, path: str, prismatic: bool) -> float:
    """Link-side armature: ``armature`` directly, or ``drive.rotor_inertia * gear_ratio**2``, never both."""
    unit = "kg" if prismatic else "kg m^2"
    if "armature" in link:
        if drive.rotor_inertia is not None:
            check.error(
                f"{path}.armature",
                "give either armature (link side) or drive.rotor_inertia (motor side, "
                "armature = rotor_inertia * gear_ratio^2), not both",
            )
            return 0.0
        value = check.number(link["armature"], f"{path}.armature", nonnegative=True, unit=f"{unit}, link side")
        return 0.0 if value is None else value
    if drive.rotor_inertia is not None:  # exact product of the file's decimals, rounded once
        return exact.to_float(exact.rational(drive.rotor_inertia) * exact.rational(drive.gear_ratio) ** 2)
    return 0.0


def _parse_friction(check: _Checker, friction, path: str, prismatic: bool) -> Friction:
    """Link-side joint friction and actuator dead zone (``model.Friction``); units in the messages."""
    if not check.keys(friction, path, FRICTION_KEYS, set()):
        return Friction()
    force = "N" if prismatic else "N m"
    speed = "m/s" if prismatic else "rad/s"
    units = {
        "viscous": "N s/m" if prismatic else "N m s/rad",
        "static": force,
        "dead_zone": force,
        "stribeck_velocity": speed,
    }
    values = {
        key: check.number(
            friction[key],
            f"{path}.{key}",
            nonnegative=key != "stribeck_velocity",
            positive=key == "stribeck_velocity",
            unit=units[key],
        )
        for key in sorted(units)
        if key in friction
    }
    if "coulomb" in friction:
        pair = check.vector(friction["coulomb"], f"{path}.coulomb", 2)
        if pair is not None and (pair[0] < 0 or pair[1] > 0):
            check.error(
                f"{path}.coulomb",
                f"must be [Tc+, Tc-] with Tc+ >= 0 >= Tc- ({force}: the friction while "
                f"moving in the positive and in the negative direction), got {pair.tolist()}",
            )
            pair = None
        values["coulomb"] = None if pair is None else (float(pair[0]), float(pair[1]))
    if any(v is None for v in values.values()):
        return Friction()
    result = Friction(**values)
    if result.static is not None and result.static < max(result.coulomb[0], -result.coulomb[1]):
        check.error(
            f"{path}.static",
            f"the static (break-away) friction {result.static:g} {force} must be at "
            f"least the Coulomb friction {max(result.coulomb[0], -result.coulomb[1]):g} {force}",
        )
    if result.stribeck_velocity is not None and result.static is None:
        check.error(
            f"{path}.stribeck_velocity",
            "needs friction.static (the Stribeck curve decays from the static to the Coulomb friction)",
        )
    return result


def _parse_payload(check: _Checker, payload) -> dict | None:
    if not check.keys(payload, "payload", PAYLOAD_KEYS, {"mass", "com"}):
        return None
    mass = check.number(payload.get("mass"), "payload.mass", nonnegative=True, unit="kg") if "mass" in payload else None
    com = check.vector(payload["com"], "payload.com", 3, "m") if "com" in payload else None
    inertia = check.inertia(payload["inertia"], "payload.inertia") if "inertia" in payload else np.zeros((3, 3))
    return {"mass": mass, "com": com, "inertia": inertia}


def _build_chain(name, convention, gravity, links, payload) -> Robot:
    joints = []
    previous_post = exact.identity(4)  # standard DH: the previous link's Tx(a) Rx(alpha)
    for i, link in enumerate(links):
        prismatic = link["kind"] == "prismatic"
        if convention == "standard_dh":
            origin = exact.matmul(exact.matmul(previous_post, rot_z(link["theta"])), trans(0, 0, link["d"]))
            post = exact.matmul(trans(link["a"], 0, 0), rot_x(link["alpha"]))
        else:
            origin = exact.matmul(
                exact.matmul(rot_x(link["alpha"]), trans(link["a"], 0, 0)),
                exact.matmul(rot_z(link["theta"]), trans(0, 0, link["d"])),
            )
            post = exact.identity(4)
        com, inertia = move_inertia(snap(post), link["com"], link["inertia"])
        mass = exact.rational(link["mass"])
        if payload is not None and i == len(links) - 1 and payload["mass"] > 0:
            p_com, p_inertia = move_inertia(snap(post), payload["com"], payload["inertia"])
            mass, com, inertia = combine_bodies(mass, com, inertia, payload["mass"], p_com, p_inertia)
        joints.append(
            Joint(
                name=link["name"],
                kind="prismatic" if prismatic else "revolute",
                origin=exact.to_array(snap(origin)),
                axis=(0.0, 0.0, 1.0),
                mass=exact.to_float(mass),
                com=exact.to_array(com),
                inertia=exact.to_array(inertia),
                limits=link["limits"],
                drive=link["drive"],
                armature=link["armature"],
                friction=link["friction"],
            )
        )
        previous_post = post
    return Robot(name=name, joints=tuple(joints), gravity=gravity, tool=exact.to_array(snap(previous_post)))
