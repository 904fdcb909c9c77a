"""URDF front end: one serial chain of a URDF tree, validated into a ``Robot``.

The file is parsed by ``yourdfpy`` (``docs/urdf.md`` says why), with every
scene-graph and mesh option off, so no mesh file is ever opened; a quick
``lxml`` pass over the same file (``urdfxml.XmlIndex``) only supplies line numbers and the structural
checks that ``yourdfpy`` leaves to its caller (missing names, links or
attributes, which it would turn into a ``KeyError`` or a silent default).

URDF and ``model.py`` use the same convention, so the mapping is direct:

* the chain runs from ``base`` (default: the root link) to ``tip`` (default:
  the single leaf below ``base``, where a branch counts only if a joint in it
  moves; a tree that branches needs ``tip``);
* each ``revolute``, ``continuous`` (one coordinate, like ``revolute``) and
  ``prismatic`` joint becomes a ``Joint`` whose ``origin`` is the product of the
  fixed joints since the previous moving joint times its own ``<origin>``; its
  ``<axis>`` is normalised;
* every link rigidly attached to a moving link (through ``fixed`` joints only,
  on the path to ``tip`` or not) moves with it: its ``<inertial>`` is merged
  into that link's by the parallel-axis theorem. Links rigidly attached to the
  base do not move and are left out; a subtree hanging off the chain by a
  moving joint (the Panda's fingers when ``tip`` is the hand) is left out with
  a warning;
* the fixed joints after the last moving joint, up to ``tip``, are the ``tool``;
* gravity is ``[0, 0, -9.81]`` in the root link's frame, expressed in the
  ``base`` frame (the same vector when ``base`` is the root).
* ``<dynamics damping friction>`` is viscous and symmetric Coulomb friction;
  hinfgen's extension elements ``<hinfgen:armature value>`` and
  ``<hinfgen:coulomb positive negative>`` (``urdfxml.EXTENSION_NS``) under a joint give
  its armature and an asymmetric Coulomb pair (``docs/urdf.md``).

Every moving link needs an ``<inertial>`` on itself or on a link fixed to it
(an explicit ``<mass value="0"/>`` is accepted): without one the joint would
move nothing and ``M(q)`` would be singular, so a missing one is an error even
on the last link of the chain.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
from fractions import Fraction
from pathlib import Path

import numpy as np

from ..util import exact
from ..util.errors import InputFileError, Problem
from .bodies import C_IDENTIFIER, combine_bodies, move_inertia, snap
from .model import Friction, Joint, Limits, Robot
from .units import friction_warning, unit_warning
from .urdfxml import XmlIndex

GRAVITY = np.array([0.0, 0.0, -9.81])


# --------------------------------------------------------------------------- public API


@dataclasses.dataclass(frozen=True)
class ChainJoint:
    """One moving joint of the extracted chain and the URDF links it moves."""

    name: str  # URDF joint name
    type: str  # URDF joint type: revolute, continuous or prismatic
    parent: str  # URDF parent link
    link: str  # URDF child link: the frame of the moved body
    merged: tuple[str, ...] = ()  # links fixed to ``link``, merged into its inertia
    fixed_before: tuple[str, ...] = ()  # fixed joints folded into this joint's origin


@dataclasses.dataclass(frozen=True)
class UrdfChain:
    """What ``load_urdf`` takes out of a URDF tree (for the ``model`` summary)."""

    file: str
    robot_name: str  # <robot name> as written
    base: str
    tip: str
    joints: tuple[ChainJoint, ...]
    tool_joints: tuple[str, ...]  # fixed joints after the last moving joint, up to tip
    on_base: tuple[str, ...]  # links rigidly attached to the base: they do not move
    ignored: tuple[str, ...]  # links hanging off the chain by a moving joint: left out

    def describe(self) -> str:
        """A few lines for a human: each moving joint, what was merged, what was left out."""
        lines = [
            f"URDF robot '{self.robot_name}': chain {self.base} -> {self.tip}, "
            f"{len(self.joints)} moving joint{'s' if len(self.joints) != 1 else ''}"
        ]
        width = max(len(j.name) for j in self.joints)
        for i, joint in enumerate(self.joints):
            line = f"  q{i + 1}  {joint.name:<{width}}  {joint.type:<10}  {joint.parent} -> {joint.link}"
            if joint.fixed_before:
                line += f"  (after fixed {', '.join(joint.fixed_before)})"
            if joint.merged:
                line += f"  [merged: {', '.join(joint.merged)}]"
            lines.append(line)
        lines.append(f"  tool: {'fixed ' + ', '.join(self.tool_joints) if self.tool_joints else 'identity'}")
        if self.on_base:
            lines.append(f"  on the base (not moving): {', '.join(self.on_base)}")
        if self.ignored:
            lines.append(f"  left out (hang off the chain by a moving joint): {', '.join(self.ignored)}")
        return "\n".join(lines)


def load_urdf(path: str | Path, base: str | None = None, tip: str | None = None, name: str | None = None) -> Robot:
    """The serial chain of a URDF file from link ``base`` to link ``tip`` as a ``Robot``.

    ``name`` overrides the robot name (by default ``<robot name>`` made into a C
    identifier). Raises ``InputFileError`` listing every problem found; warnings
    (inertias that are not physical, left-out subtrees, ...) are kept in the
    robot's ``warnings``.
    """
    return _Extraction(path, base, tip).robot(name)


def read_chain(path: str | Path, base: str | None = None, tip: str | None = None) -> UrdfChain:
    """The chain ``load_urdf`` would extract, as joint and link names (no dynamics)."""
    return _Extraction(path, base, tip).chain


def describe_chain(path: str | Path, base: str | None = None, tip: str | None = None) -> str:
    """``read_chain(...).describe()``: the text for the ``model`` command's summary."""
    return read_chain(path, base, tip).describe()


def robot_identifier(text: str) -> str:
    """``<robot name>`` as a C identifier: lower case, other characters -> ``_``."""
    ident = re.sub(r"[^a-z0-9_]", "_", text.strip().lower())
    if not ident:
        return "robot"
    return f"robot_{ident}" if ident[0].isdigit() else ident


# --------------------------------------------------------------------------- extraction


@dataclasses.dataclass
class _Body:
    """A moving link plus everything fixed to it, in the moving link's frame."""

    mass: Fraction = Fraction(0)  # exact (``exact.py``) until ``robot()`` rounds once
    com: list = dataclasses.field(default_factory=lambda: [Fraction(0)] * 3)
    inertia: list = dataclasses.field(default_factory=lambda: exact.zeros(3, 3))
    has_inertial: bool = False
    merged: list = dataclasses.field(default_factory=list)

    def add(self, mass, com, inertia):
        if mass + self.mass > 0:
            self.mass, self.com, self.inertia = combine_bodies(self.mass, self.com, self.inertia, mass, com, inertia)
        else:  # massless bodies: rotational inertia only, nothing to shift
            self.inertia = exact.add(self.inertia, inertia)
        self.has_inertial = True


def _origin(element) -> list:
    """The exact transform of an ``<origin xyz rpy>`` element (identity when absent), from the
    file's numbers: ``Rz(yaw) Ry(pitch) Rx(roll)`` with mpmath trigonometry (``exact.py``), so
    that no BLAS product or libm call reaches the model."""
    if element is None:
        return exact.identity(4)
    x, y, z = (exact.rational(float(v)) for v in element.get("xyz", "0 0 0").split())
    roll, pitch, yaw = (exact.rational(float(v)) for v in element.get("rpy", "0 0 0").split())
    cr, sr, cp, sp, cy, sy = (f(a) for a in (roll, pitch, yaw) for f in (exact.cos, exact.sin))
    return [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr, x],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr, y],
        [-sp, cp * sr, cp * cr, z],
        exact.vector((0, 0, 0, 1)),
    ]


class _Extraction:
    """Parse, pick the chain, merge, validate; ``chain`` and ``robot()`` are the results."""

    def __init__(self, path, base, tip):
        self.path = Path(path)
        self.file = str(path)
        if not self.path.is_file():
            raise InputFileError([Problem(self.file, None, "", "no such file")])
        self.xml = XmlIndex(self.path)
        self.urdf = self._parse()
        self.problems: list[Problem] = []
        self.warnings: list[Problem] = []
        self.warned_origins: set[str] = set()  # joints whose origin's unit was warned about
        self._tree()
        self.base, self.tip = self._ends(base, tip)
        self._walk()
        if self.problems:
            raise InputFileError(self.problems)

    # ----------------------------------------------------------------- parsing

    def _parse(self):
        import yourdfpy

        try:
            return yourdfpy.URDF.load(
                self.file,
                build_scene_graph=False,
                build_collision_scene_graph=False,
                load_meshes=False,
                load_collision_meshes=False,
            )
        except (ValueError, TypeError, KeyError, AttributeError) as err:
            raise InputFileError([Problem(self.file, None, "", f"cannot read the URDF: {err}")]) from None

    def error(self, kind: str, name: str, path: tuple[str, ...], message: str):
        field = f"{kind}[name={name}]" + "".join(f".{p}" for p in path)
        self.problems.append(Problem(self.file, self.xml.line(kind, name, *path), field, message))

    def warn(self, kind: str, name: str, path: tuple[str, ...], message: str):
        field = f"{kind}[name={name}]" + "".join(f".{p}" for p in path)
        self.warnings.append(Problem(self.file, self.xml.line(kind, name, *path), field, message))

    def _tree(self):
        self.links = {link.name: link for link in self.urdf.robot.links}
        self.parent_joint: dict[str, object] = {}
        self.child_joints: dict[str, list] = {name: [] for name in self.links}
        problems = []
        for joint in self.urdf.robot.joints:
            if joint.child in self.parent_joint:
                other = self.parent_joint[joint.child].name
                problems.append(
                    Problem(
                        self.file,
                        self.xml.line("joint", joint.name, "child"),
                        f"joint[name={joint.name}].child",
                        f"link {joint.child!r} is already the child of joint {other!r}; "
                        "a URDF is a tree (closed chains are not supported)",
                    )
                )
                continue
            self.parent_joint[joint.child] = joint
            self.child_joints[joint.parent].append(joint)
        if problems:
            raise InputFileError(problems)

    # ----------------------------------------------------------------- chain ends

    def _unknown_link(self, option: str, name: str) -> InputFileError:
        close = difflib.get_close_matches(name, list(self.links), n=3)
        hint = (
            f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else f"; links: {', '.join(self.links)}"
        )
        return InputFileError([Problem(self.file, None, option, f"no link named {name!r} in the URDF{hint}")])

    def _root_of(self, link: str) -> str:
        seen = {link}
        while link in self.parent_joint:
            link = self.parent_joint[link].parent
            if link in seen:
                raise InputFileError(
                    [
                        Problem(
                            self.file,
                            self.xml.line("link", link),
                            f"link[name={link}]",
                            "the joints form a cycle through this link; a URDF is a tree",
                        )
                    ]
                )
            seen.add(link)
        return link

    def _ends(self, base, tip):
        for option, value in (("--base", base), ("--tip", tip)):
            if value is not None and value not in self.links:
                raise self._unknown_link(option, value)
        if base is None:
            if tip is not None:
                base = self._root_of(tip)
            else:
                roots = [name for name in self.links if name not in self.parent_joint]
                if len(roots) != 1:
                    what = f"several root links ({', '.join(roots)})" if roots else "no root link"
                    raise InputFileError(
                        [Problem(self.file, None, "--base", f"the URDF has {what}; name the base link with --base")]
                    )
                base = roots[0]
        else:
            self._root_of(base)  # cycle check above the base
        if tip is None:
            tip = base
            while self.child_joints[tip]:
                children = self.child_joints[tip]
                if len(children) > 1:  # follow the one branch that moves; the rest are rigid attachments
                    children = [j for j in children if self._moves(j)]
                if len(children) != 1:
                    leaves = self._leaves(base)
                    branches = ", ".join(f"{j.name} -> {j.child}" for j in self.child_joints[tip])
                    raise InputFileError(
                        [
                            Problem(
                                self.file,
                                self.xml.line("link", tip),
                                f"link[name={tip}]",
                                f"the chain branches here ({branches}); choose its end with --tip "
                                f"(leaf links below {base}: {', '.join(leaves)})",
                            )
                        ]
                    )
                tip = children[0].child
        path, link = [], tip
        while link != base:
            if link not in self.parent_joint:
                raise InputFileError(
                    [
                        Problem(
                            self.file,
                            None,
                            "--base",
                            f"link {base!r} is not on the way from the root to the tip "
                            f"{tip!r} (the tip's root is {link!r})",
                        )
                    ]
                )
            joint = self.parent_joint[link]
            path.append(joint)
            link = joint.parent
        self.path_joints = path[::-1]
        return base, tip

    def _moves(self, joint) -> bool:
        """Whether ``joint`` or a joint below it is not fixed."""
        return joint.type != "fixed" or any(self._moves(j) for j in self.child_joints[joint.child])

    def _leaves(self, start: str) -> list[str]:
        out, stack = [], [start]
        while stack:
            link = stack.pop()
            children = self.child_joints[link]
            if not children:
                out.append(link)
            stack.extend(j.child for j in reversed(children))
        return out

    # ----------------------------------------------------------------- walking the chain

    def _walk(self):
        on_path = {j.name for j in self.path_joints}
        self.on_base: list[str] = []
        self.ignored: list[str] = []
        self.moving: list[dict] = []  # per moving joint: URDF joint, origin, body
        pending = exact.identity(4)  # current body frame (or base) <- current link frame
        fixed_since: list[str] = []
        body: _Body | None = None  # None: still on the base

        def attach(link_name: str, transform: list):
            """Merge ``link_name`` (at ``transform`` in the body frame) and its off-path fixed subtree."""
            if body is None:
                if link_name != self.base:
                    self.on_base.append(link_name)
            else:
                if link_name != self.moving[-1]["joint"].child:
                    body.merged.append(link_name)
                self._merge_inertial(body, link_name, transform)
            for child in self.child_joints[link_name]:
                if child.name in on_path:
                    continue
                if child.type == "fixed":
                    attach(child.child, exact.matmul(transform, self._joint_origin(child)))
                else:
                    self._leave_out(child)

        attach(self.base, exact.identity(4))
        for joint in self.path_joints:
            if joint.type == "fixed":
                pending = exact.matmul(pending, self._joint_origin(joint))
                fixed_since.append(joint.name)
                attach(joint.child, pending)
                continue
            self._check_moving(joint)
            body = _Body()
            self.moving.append(
                {
                    "joint": joint,
                    "origin": exact.matmul(pending, self._joint_origin(joint)),
                    "fixed_before": tuple(fixed_since),
                    "body": body,
                }
            )
            pending, fixed_since = exact.identity(4), []
            attach(joint.child, exact.identity(4))
        self.tool = pending
        self.tool_joints = tuple(fixed_since) if self.moving else ()
        if not self.moving:
            self.problems.append(
                Problem(
                    self.file,
                    None,
                    "",
                    f"no revolute, continuous or prismatic joint between {self.base!r} and {self.tip!r}",
                )
            )
        for entry in self.moving:
            body, joint = entry["body"], entry["joint"]
            if not body.has_inertial:
                fixed = f" nor the links fixed to it ({', '.join(body.merged)})" if body.merged else ""
                self.error(
                    "link",
                    joint.child,
                    ("inertial",),
                    f"missing: link {joint.child!r} is moved by joint {joint.name!r}, and neither it"
                    f"{fixed} gives an <inertial>; every moving link needs mass data (otherwise the "
                    f'joint moves nothing and M(q) is singular); write one, <mass value="0"/> '
                    "with a zero <inertia> is accepted",
                )
        self.chain = UrdfChain(
            file=self.file,
            robot_name=self.urdf.robot.name,
            base=self.base,
            tip=self.tip,
            joints=tuple(
                ChainJoint(
                    name=e["joint"].name,
                    type=e["joint"].type,
                    parent=e["joint"].parent,
                    link=e["joint"].child,
                    merged=tuple(e["body"].merged),
                    fixed_before=e["fixed_before"],
                )
                for e in self.moving
            ),
            tool_joints=self.tool_joints,
            on_base=tuple(self.on_base),
            ignored=tuple(self.ignored),
        )

    def _leave_out(self, joint):
        """A subtree hanging off the chain by a moving joint: not part of the model."""
        subtree = self._subtree(joint.child)
        self.ignored.extend(subtree)
        mass = sum(self.links[name].inertial.mass or 0.0 for name in subtree if self.links[name].inertial is not None)
        self.warn(
            "joint",
            joint.name,
            (),
            f"{joint.type} joint off the chain: {', '.join(subtree)} "
            f"({mass:.6g} kg) left out of the model; pick a different --tip to include it",
        )

    def _subtree(self, link: str) -> list[str]:
        out = [link]
        for child in self.child_joints[link]:
            out.extend(self._subtree(child.child))
        return out

    def _check_moving(self, joint):
        if joint.type in ("floating", "planar"):
            self.error(
                "joint",
                joint.name,
                ("type",),
                f"a {joint.type} joint cannot be part of the chain (only revolute, continuous, "
                "prismatic and fixed joints can); choose --base below it",
            )
        if joint.mimic is not None:
            self.error(
                "joint",
                joint.name,
                ("mimic",),
                f"mimics joint {joint.mimic.joint!r}; coupled (mimic) joints are not supported in the chain",
            )

    def _merge_inertial(self, body: _Body, link_name: str, transform: list):
        inertial = self.links[link_name].inertial
        if inertial is None:
            return
        where = ("inertial",)
        ok = True
        mass = inertial.mass
        if mass is None:
            self.error("link", link_name, where + ("mass",), 'missing <mass value="..."/>')
            ok = False
        elif not math.isfinite(mass) or mass < 0:
            self.error("link", link_name, where + ("mass",), f"must be a finite number >= 0 (kg), got {mass!r}")
            ok = False
        elif unit_warning("mass", mass) is not None:
            self.warn("link", link_name, where + ("mass",), unit_warning("mass", mass))
        tensor = inertial.inertia
        if tensor is None:
            self.error(
                "link",
                link_name,
                where + ("inertia",),
                "missing <inertia ixx=... ixy=... ixz=... iyy=... iyz=... izz=.../>",
            )
            ok = False
        elif not np.all(np.isfinite(tensor)):
            self.error("link", link_name, where + ("inertia",), "must be finite")
            ok = False
        else:
            scale = max(1.0, float(np.max(np.abs(tensor))))
            eig = np.linalg.eigvalsh(tensor)
            if eig[0] < -1e-12 * scale:
                self.error(
                    "link",
                    link_name,
                    where + ("inertia",),
                    f"must be positive semidefinite; its eigenvalues are {eig.tolist()}",
                )
                ok = False
            elif eig[0] + eig[1] < eig[2] - 1e-9 * scale:
                self.warn(
                    "link",
                    link_name,
                    where + ("inertia",),
                    "principal moments violate the triangle inequality "
                    f"({eig[0]:.4g} + {eig[1]:.4g} < {eig[2]:.4g}): not a physical rigid body",
                )
        if not ok:
            body.has_inertial = True  # reported already; do not also call it missing
            return
        # COM frame -> link frame -> body frame
        origin = _origin(self.xml.links[link_name].find("inertial/origin"))
        com, inertia = move_inertia(origin, [0, 0, 0], tensor)
        com, inertia = move_inertia(transform, com, inertia)
        body.add(exact.rational(mass), com, inertia)

    # ----------------------------------------------------------------- the Robot

    def _joint_origin(self, joint) -> list:
        origin = _origin(self.xml.joints[joint.name].find("origin"))
        offset = max((float(origin[k][3]) for k in range(3)), key=abs)
        message = unit_warning("origin", offset)
        if message is not None and joint.name not in self.warned_origins:
            self.warned_origins.add(joint.name)
            self.warn("joint", joint.name, ("origin",), message.replace("origin =", "origin xyz"))
        return origin

    def _axis(self, joint) -> np.ndarray | None:
        axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), dtype=float)
        norm = float(np.linalg.norm(axis)) if np.all(np.isfinite(axis)) else float("nan")
        if not norm > 1e-9:
            self.error("joint", joint.name, ("axis",), f"must be a non-zero finite vector, got {axis.tolist()}")
            return None
        axis = exact.vector(axis)
        return exact.to_array(snap(exact.scale(1 / exact.sqrt(exact.dot(axis, axis)), axis)))

    def _limits(self, joint) -> Limits:
        limit = joint.limit
        if limit is None:
            return Limits()
        where = ("limit",)
        position = None
        if joint.type != "continuous" and (limit.lower is not None or limit.upper is not None):
            lower = 0.0 if limit.lower is None else limit.lower
            upper = 0.0 if limit.upper is None else limit.upper
            if lower > upper:
                self.error("joint", joint.name, where, f"lower ({lower:g}) must not be above upper ({upper:g})")
            elif lower == upper:
                self.warn("joint", joint.name, where, f"lower = upper = {lower:g}: read as 'no position limits'")
            else:
                position = (float(lower), float(upper))
                kind = "prismatic" if joint.type == "prismatic" else "revolute"
                message = unit_warning("position", max(position, key=abs), kind)
                if message is not None:
                    self.warn("joint", joint.name, where, message)
        values = {}
        for attribute, key in (("effort", "torque"), ("velocity", "velocity")):
            value = getattr(limit, attribute)
            if value is None:
                continue
            if not math.isfinite(value) or value < 0:
                unit = {"torque": "N m or N", "velocity": "rad/s or m/s"}[key]
                self.error(
                    "joint", joint.name, where, f"{attribute} must be a finite number >= 0 ({unit}), got {value!r}"
                )
            elif value == 0:
                self.warn("joint", joint.name, where, f"{attribute} = 0: read as 'no {key} limit'")
            else:
                values[key] = float(value)
        return Limits(position=position, **values)

    def _friction(self, joint) -> Friction:
        """``<dynamics damping friction>``: viscous (N m s/rad or N s/m) and symmetric Coulomb friction;
        ``<hinfgen:coulomb positive=... negative=...>`` gives an asymmetric pair instead."""
        dynamics = joint.dynamics
        values = {}
        for attribute, unit in (
            ("damping", "N s/m" if joint.type == "prismatic" else "N m s/rad"),
            ("friction", "N" if joint.type == "prismatic" else "N m"),
        ):
            text = None if dynamics is None else getattr(dynamics, attribute, None)
            if text is None:
                continue
            try:
                value = float(text)
            except ValueError:
                value = float("nan")
            if not math.isfinite(value) or value < 0:
                self.error(
                    "joint",
                    joint.name,
                    ("dynamics",),
                    f"{attribute} must be a finite number >= 0 ({unit}), got {text!r}",
                )
            else:
                values[attribute] = float(value)
        coulomb = values.get("friction", 0.0)
        coulomb = (coulomb, -coulomb)
        pair = self.xml.extension(joint.name, "coulomb")
        if pair is not None:  # asymmetric Coulomb friction (Tc+, Tc-): replaces the symmetric value
            coulomb = (
                self._extension_number(joint, "coulomb", "positive", 1.0),
                self._extension_number(joint, "coulomb", "negative", -1.0),
            )
        return Friction(viscous=values.get("damping", 0.0), coulomb=coulomb)

    def _extension_number(self, joint, tag: str, attribute: str, sign: float = 1.0) -> float:
        """``<hinfgen:tag attribute=...>`` under the joint: a finite number with the given sign (0 allowed)."""
        element = self.xml.extension(joint.name, tag)
        text = element.get(attribute)
        try:
            value = float(text)
        except (TypeError, ValueError):
            value = float("nan")
        if not math.isfinite(value) or sign * value < 0:
            self.problems.append(
                Problem(
                    self.file,
                    element.sourceline,
                    f"joint[name={joint.name}].hinfgen:{tag}",
                    f"{attribute} must be a finite number {'>=' if sign > 0 else '<='} 0, got {text!r}",
                )
            )
            return 0.0
        return value

    def _armature(self, joint) -> float:
        """``<hinfgen:armature value=.../>``: the link-side drive inertia (kg m^2 or kg), 0 when absent."""
        element = self.xml.extension(joint.name, "armature")
        if element is None:
            return 0.0
        value = self._extension_number(joint, "armature", "value")
        message = unit_warning("armature", value, "prismatic" if joint.type == "prismatic" else "revolute")
        if message is not None:
            field = f"joint[name={joint.name}].hinfgen:armature"
            self.warnings.append(Problem(self.file, element.sourceline, field, message))
        return value

    def _gravity(self) -> np.ndarray:
        """Gravity, -z of the root link, in the base frame (at q = 0 above the base)."""
        transform, link, moving = exact.identity(4), self.base, []
        while link in self.parent_joint:
            joint = self.parent_joint[link]
            transform = exact.matmul(self._joint_origin(joint), transform)
            if joint.type != "fixed":
                moving.append(joint.name)
            link = joint.parent
        if moving:
            self.warn(
                "link",
                self.base,
                (),
                f"the base hangs below moving joints ({', '.join(moving)}); gravity is taken with them at q = 0",
            )
        rotation = [row[:3] for row in transform[:3]]
        return exact.to_array(snap(exact.matvec(exact.transpose(rotation), exact.vector(GRAVITY))))

    def robot(self, name: str | None = None) -> Robot:
        if name is None:
            name = robot_identifier(self.urdf.robot.name)
        elif not C_IDENTIFIER.match(name):
            self.problems.append(
                Problem(
                    self.file,
                    None,
                    "name",
                    f"must be a C identifier (letters, digits, _; not starting with a digit), got {name!r}",
                )
            )
        joints = []
        for entry in self.moving:
            joint, body = entry["joint"], entry["body"]
            axis = self._axis(joint)
            limits = self._limits(joint)
            if axis is None:
                continue
            kind = "prismatic" if joint.type == "prismatic" else "revolute"
            friction, armature = self._friction(joint), self._armature(joint)
            message = friction_warning(friction, limits.torque, kind)
            if message is not None:
                self.warn("joint", joint.name, ("dynamics",), message)
            joints.append(
                Joint(
                    name=joint.name,
                    kind=kind,
                    origin=exact.to_array(snap(entry["origin"])),
                    axis=axis,
                    mass=exact.to_float(body.mass),
                    com=exact.to_array(body.com),
                    inertia=exact.to_array(
                        exact.scale(Fraction(1, 2), exact.add(body.inertia, exact.transpose(body.inertia)))
                    ),
                    limits=limits,
                    friction=friction,
                    armature=armature,
                )
            )
        gravity = self._gravity()
        if self.problems:
            raise InputFileError(self.problems)
        return Robot(
            name=name,
            joints=tuple(joints),
            gravity=gravity,
            tool=exact.to_array(snap(self.tool)),
            description=f"{self.urdf.robot.name} (URDF), chain {self.base} -> {self.tip}",
            source=self.file,
            warnings=tuple(self.warnings),
        )
