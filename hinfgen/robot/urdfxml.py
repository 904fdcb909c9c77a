"""The URDF's XML read a second time with ``lxml``: line numbers for messages and the structural checks yourdfpy skips.

``urdf.py`` reads the chain with ``yourdfpy``; this index supplies what that leaves to its caller:
the line of every link and joint, missing names, links or attributes (which yourdfpy would turn
into a ``KeyError`` or a silent default) and unknown joint types.
"""

from __future__ import annotations

import math
from pathlib import Path

from ..util.errors import InputFileError, Problem

MOVING_TYPES = ("revolute", "continuous", "prismatic")
URDF_TYPES = MOVING_TYPES + ("fixed", "floating", "planar")
INERTIA_ATTRIBUTES = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
#: The namespace of hinfgen's URDF extension elements (``docs/urdf.md``): ``<hinfgen:armature
#: value=.../>`` and ``<hinfgen:coulomb positive=... negative=.../>`` under a ``<joint>``, and
#: ``<hinfgen:identification>`` under ``<robot>``.
EXTENSION_NS = "urn:hinfgen:urdf"


class XmlIndex:
    """Line numbers of the file's elements and the structural checks yourdfpy skips."""

    def __init__(self, path: Path):
        from lxml import etree

        self.file = str(path)
        try:
            root = etree.parse(str(path), etree.XMLParser(remove_comments=True)).getroot()
        except etree.XMLSyntaxError as err:
            line = err.position[0] if getattr(err, "position", None) else None
            raise InputFileError([Problem(self.file, line, "", f"not well-formed XML: {err.msg}")]) from None
        except OSError as err:
            raise InputFileError([Problem(self.file, None, "", f"cannot read the file: {err}")]) from None
        problems: list[Problem] = []
        if etree.QName(root).localname != "robot":
            raise InputFileError(
                [Problem(self.file, root.sourceline, "", f"the root element is <{root.tag}>, a URDF file has <robot>")]
            )
        if not root.get("name"):
            problems.append(Problem(self.file, root.sourceline, "robot.name", "missing the 'name' attribute"))
        self.links: dict[str, object] = {}
        self.joints: dict[str, object] = {}
        for element in root.findall("link"):
            link_name = element.get("name")
            if not link_name:
                problems.append(Problem(self.file, element.sourceline, "link", "missing the 'name' attribute"))
            elif link_name in self.links:
                problems.append(
                    Problem(
                        self.file,
                        element.sourceline,
                        f"link[name={link_name}]",
                        f"a second link of this name (the first is on line {self.links[link_name].sourceline})",
                    )
                )
            else:
                self.links[link_name] = element
                inertia = element.find("inertial/inertia")
                if inertia is not None:
                    missing = [a for a in INERTIA_ATTRIBUTES if inertia.get(a) is None]
                    if missing:
                        problems.append(
                            Problem(
                                self.file,
                                inertia.sourceline,
                                f"link[name={link_name}].inertial.inertia",
                                f"missing attribute{'s' if len(missing) > 1 else ''} "
                                f"{', '.join(missing)}; URDF needs all of "
                                f"{', '.join(INERTIA_ATTRIBUTES)}",
                            )
                        )
        link_names = {e.get("name") for e in root.findall("link")}
        for element in root.findall("joint"):
            joint_name = element.get("name")
            if not joint_name:
                problems.append(Problem(self.file, element.sourceline, "joint", "missing the 'name' attribute"))
                continue
            if joint_name in self.joints:
                problems.append(
                    Problem(
                        self.file,
                        element.sourceline,
                        f"joint[name={joint_name}]",
                        f"a second joint of this name (the first is on line {self.joints[joint_name].sourceline})",
                    )
                )
                continue
            self.joints[joint_name] = element
            field = f"joint[name={joint_name}]"
            kind = element.get("type")
            if kind not in URDF_TYPES:
                problems.append(
                    Problem(
                        self.file,
                        element.sourceline,
                        f"{field}.type",
                        f"{'missing' if kind is None else f'unknown joint type {kind!r}'}; "
                        f"URDF joint types: {', '.join(URDF_TYPES)}",
                    )
                )
            for tag in ("parent", "child"):
                sub = element.find(tag)
                if sub is None or not sub.get("link"):
                    problems.append(
                        Problem(self.file, element.sourceline, f"{field}.{tag}", f'missing <{tag} link="..."/>')
                    )
                elif sub.get("link") not in link_names:
                    problems.append(
                        Problem(self.file, sub.sourceline, f"{field}.{tag}", f"no link named {sub.get('link')!r}")
                    )
        for element in root.findall("joint/origin") + root.findall("link/inertial/origin"):
            problems += self._origin_problems(element)
        if problems:
            raise InputFileError(problems)

    def _origin_problems(self, element) -> list[Problem]:
        """``xyz`` and ``rpy`` of an ``<origin>`` must be three finite numbers each (``_origin``)."""
        owner = element.getparent()
        owner = owner.getparent() if owner.tag == "inertial" else owner
        field = f"{owner.tag}[name={owner.get('name')}]" + (".inertial" if owner.tag == "link" else "") + ".origin"
        out = []
        for attribute in ("xyz", "rpy"):
            text = element.get(attribute, "0 0 0")
            try:
                values = [float(v) for v in text.split()]
            except ValueError:
                values = []
            if len(values) != 3 or not all(math.isfinite(v) for v in values):
                out.append(
                    Problem(
                        self.file,
                        element.sourceline,
                        f"{field}.{attribute}",
                        f"must be three finite numbers, got {text!r}",
                    )
                )
        return out

    def extension(self, joint: str, tag: str):
        """The ``<hinfgen:tag>`` element under ``<joint name=joint>`` (None when absent)."""
        return self.joints[joint].find(f"{{{EXTENSION_NS}}}{tag}")

    def line(self, kind: str, name: str, *path: str) -> int | None:
        """Line of ``<kind name=...>`` or of its deepest sub-element along ``path`` found."""
        element = (self.links if kind == "link" else self.joints).get(name)
        if element is None:
            return None
        line = element.sourceline
        for tag in path:
            element = element.find(tag)
            if element is None:
                break
            line = element.sourceline
        return line
