"""The identified robot file of a URDF robot: the input URDF with the identified parameters.

The document is kept as it is (elements, comments, meshes, links off the chain) except, for each
moving joint of the chain between ``--base`` and ``--tip`` (``robot/urdf.py``):

* the moving link's ``<inertial>`` holds the whole identified body: mass, ``<origin xyz>`` = the
  centre of mass and ``rpy="0 0 0"``, the inertia about it in the link's own URDF frame. The
  front end expresses every body in that frame (``urdf._Extraction._walk`` attaches the moving
  link at the identity), so no transform has to be inverted for it;
* links merged into it through fixed joints (``ChainJoint.merged``; the tool links after the last
  joint too) get a zero ``<inertial>``: the data identify only the rigid body they form together,
  not how it is shared out among them;
* the joint's ``<dynamics damping= friction=>`` are the viscous friction and the mean of the two
  Coulomb values (URDF has one, symmetric); ``<hinfgen:coulomb positive= negative=>`` holds the
  identified pair and ``<hinfgen:armature value=>`` the armature, extension elements in the
  ``urdfxml.EXTENSION_NS`` namespace that the front end reads back (``docs/urdf.md``);
* ``<hinfgen:identification format="yaml">`` under ``<robot>`` holds the ``identification:``
  block of the YAML file (``identfile.record``), and a date-free comment before ``<robot>`` says
  what was replaced.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from ..robot.urdf import read_chain
from ..robot.urdfxml import EXTENSION_NS
from .identfile import consistent_values, record
from .identify import Identification

HEADER = " Identified by hinfgen identify "


def _number(value: float) -> str:
    return repr(float(value) + 0.0)  # + 0.0: no "-0.0"


def _inertial(etree, mass: float, com, inertia) -> object:
    inertial = etree.Element("inertial")
    etree.SubElement(inertial, "origin", xyz=" ".join(_number(v) for v in com), rpy="0 0 0")
    etree.SubElement(inertial, "mass", value=_number(mass))
    etree.SubElement(
        inertial,
        "inertia",
        {
            name: _number(inertia[i][j])
            for name, (i, j) in (
                ("ixx", (0, 0)),
                ("ixy", (0, 1)),
                ("ixz", (0, 2)),
                ("iyy", (1, 1)),
                ("iyz", (1, 2)),
                ("izz", (2, 2)),
            )
        },
    )
    return inertial


def _replace(parent, tag: str, new) -> None:
    """Put ``new`` where the first ``tag`` child was (removing every such child), else last,
    indented like its siblings."""
    old = parent.findall(tag)
    if old:
        new.tail = old[0].tail
        if len(new) and len(old[0]) and old[0].text and not old[0].text.strip():  # one child a line
            new.text = old[0].text
            for child in new:
                child.tail = old[0].text
            new[-1].tail = old[0][-1].tail
        old[0].addprevious(new)
        for element in old:
            parent.remove(element)
        return
    siblings = list(parent)
    parent.append(new)
    if siblings:
        new.tail = siblings[-1].tail
        siblings[-1].tail = parent.text


def _in_comment(name: str) -> str:
    return name.replace("--", "- -")  # an XML comment must not hold "--"


def identified_urdf(path: str | Path, base: str | None, tip: str | None, result: Identification, method: str) -> bytes:
    from lxml import etree

    chain = read_chain(path, base, tip)
    tree = etree.parse(str(path))
    root = tree.getroot()
    links = {e.get("name"): e for e in root.findall("link")}
    joints = {e.get("name"): e for e in root.findall("joint")}
    ns = f"{{{EXTENSION_NS}}}"
    zero = np.zeros((3, 3))
    for link_joint, joint in zip(chain.joints, result.robot.joints):
        values = consistent_values(joint)
        link = links[link_joint.link]
        _replace(link, "inertial", _inertial(etree, values["mass"], values["com"], values["inertia"]))
        for merged in link_joint.merged:
            if links[merged].find("inertial") is not None:
                _replace(links[merged], "inertial", _inertial(etree, 0.0, (0, 0, 0), zero))
        element = joints[link_joint.name]
        tc_plus, tc_minus = values["coulomb"]
        dynamics = element.find("dynamics")
        if dynamics is None:
            dynamics = etree.Element("dynamics")
            _replace(element, "dynamics", dynamics)
        dynamics.set("damping", _number(values["viscous"]))
        dynamics.set("friction", _number((tc_plus - tc_minus) / 2))
        for tag, attributes in (
            ("armature", {"value": _number(values["armature"])}),
            ("coulomb", {"positive": _number(tc_plus), "negative": _number(tc_minus)}),
        ):
            new = etree.Element(ns + tag, attributes, nsmap={"hinfgen": EXTENSION_NS})
            _replace(element, ns + tag, new)
    block = etree.Element(ns + "identification", {"format": "yaml"}, nsmap={"hinfgen": EXTENSION_NS})
    block.text = "\n" + yaml.safe_dump(record(result, method), sort_keys=False, width=110)
    _replace(root, ns + "identification", block)
    kept = [prefix for prefix in root.nsmap if prefix]  # the file's own declarations stay, used or not
    etree.cleanup_namespaces(tree, top_nsmap={"hinfgen": EXTENSION_NS}, keep_ns_prefixes=kept)
    header = etree.Comment(
        f"{HEADER}from {_in_comment(Path(path).name)}, chain {_in_comment(chain.base)} -> "
        f"{_in_comment(chain.tip)}: every moving link's <inertial> and its joint's <dynamics damping "
        "friction> are the physically consistent estimate (links fixed to a moving link carry a zero "
        "<inertial>: the whole body is on the moving link); <hinfgen:armature> and <hinfgen:coulomb> "
        "(the Coulomb pair; friction= is its mean) and <hinfgen:identification> (data hashes, method, "
        "base parameters, RMS) are hinfgen's extension elements (docs/urdf.md). "
    )
    # the comments before <robot> are kept, except the header of an earlier identification
    before = [
        e
        for e in reversed(list(root.itersiblings(preceding=True)))
        if not (isinstance(e, etree._Comment) and (e.text or "").startswith(HEADER))
    ]
    parts = [b'<?xml version="1.0" encoding="utf-8"?>'] + [etree.tostring(e).strip() for e in before + [header]]
    return b"\n".join(parts + [etree.tostring(root, encoding="utf-8")]) + b"\n"
