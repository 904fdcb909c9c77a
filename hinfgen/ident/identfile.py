"""The identified robot file: the input YAML with every link's identified parameters.

Every link's ``mass``, ``com`` and ``inertia`` (back in the file's DH link frame) and every
joint's ``armature`` and ``friction`` (viscous, Coulomb) are replaced by the physically
consistent estimate; the rest of the file is kept as it was -- comments, key order and the
style of every sequence (a ``ruamel.yaml`` round trip). A payload is already part of the
identified last link, so it is removed.
Static friction, Stribeck velocity and dead zone are not identified: they are kept, and a
static friction below the new Coulomb friction is raised to it (the header says which).
An ``identification:`` block records, date-free, the data files' hashes, the method, the base
parameters with their relative standard deviations and the residual and validation RMS.
"""

from __future__ import annotations

import io

import numpy as np

from ..robot.bodies import rot_x, snap, trans
from ..util import exact
from ..util.errors import HinfgenError
from .identify import Identification


def _to_dh_frame(link: dict, convention: str, com, inertia) -> tuple[np.ndarray, np.ndarray]:
    """A link's COM and inertia moved from the model's link frame back into the file's DH frame
    through robotfile's ``post`` = Tx(a) Rx(alpha) (exact, rounded once)."""
    if convention != "standard_dh":
        return np.array(com, dtype=float), np.array(inertia, dtype=float)
    post = snap(exact.matmul(trans(float(link["a"]), 0, 0), rot_x(float(link["alpha"]))))
    rotation_t = exact.transpose([row[:3] for row in post[:3]])
    offset = [row[3] for row in post[:3]]
    dh_com = exact.matvec(rotation_t, exact.sub(exact.vector(com), offset))
    dh_inertia = exact.matmul(exact.matmul(rotation_t, exact.matrix(inertia)), exact.transpose(rotation_t))
    return exact.to_array(dh_com), exact.to_array(dh_inertia)


def _cone(matrix: np.ndarray) -> np.ndarray:
    """Symmetric, with eigenvalues at least 0 (the SDP's round-off, ~1e-10, removed)."""
    matrix = (matrix + matrix.T) / 2
    if np.linalg.eigvalsh(matrix)[0] >= 0.0:
        return matrix
    values, vectors = np.linalg.eigh(matrix)
    out = vectors @ np.diag(np.maximum(values, 0.0)) @ vectors.T
    return (out + out.T) / 2


def _numbers(values) -> list:
    return [float(v) for v in values]


def consistent_values(joint) -> dict:
    """One joint's identified values as written to a robot file: mass, armature and friction
    clipped at 0 and the inertia made positive semidefinite (the SDP's round-off removed);
    ``com`` and ``inertia`` in the model's link frame."""
    return {
        "mass": max(float(joint.mass), 0.0),
        "com": np.array(joint.com, dtype=float),
        "inertia": _cone(np.array(joint.inertia, dtype=float)),
        "armature": max(float(joint.armature), 0.0),
        "viscous": max(float(joint.friction.viscous), 0.0),
        "coulomb": [max(float(joint.friction.coulomb[0]), 0.0), min(float(joint.friction.coulomb[1]), 0.0)],
    }


def _round_trip():
    from ruamel.yaml import YAML

    yaml_rt = YAML(typ="rt")
    yaml_rt.width = 110
    yaml_rt.preserve_quotes = True
    yaml_rt.indent(mapping=2, sequence=4, offset=2)
    return yaml_rt


def _set_sequence(mapping, key: str, values: list) -> None:
    """``mapping[key] = values``, keeping the style (flow or block) of a sequence already there."""
    from ruamel.yaml.comments import CommentedSeq

    old = mapping.get(key) if isinstance(mapping, dict) else mapping[key]
    if isinstance(old, CommentedSeq) and len(old) == len(values):
        for k, value in enumerate(values):
            if isinstance(value, list):
                _set_sequence(old, k, value)
            else:
                old[k] = value
        return
    new = CommentedSeq(values)
    new.fa.set_flow_style()
    mapping[key] = new


def identified_yaml(source_text: str, source_name: str, result: Identification, method: str) -> str:
    """The input file with the identified values in place: its comments, key order and styles kept
    (a ruamel.yaml round trip)."""
    from ruamel.yaml.comments import CommentedMap

    yaml_rt = _round_trip()
    data = yaml_rt.load(source_text)
    if not isinstance(data, dict) or not isinstance(data.get("links"), list):
        raise HinfgenError(f"{source_name}: not a YAML robot file with links; cannot write the identified file")
    notes = []
    if data.pop("payload", None) is not None:
        notes.append("the payload of the input file is part of the identified last link")
    for i, (link, joint) in enumerate(zip(data["links"], result.robot.joints)):
        values = consistent_values(joint)
        com, inertia = _to_dh_frame(link, data.get("convention"), values["com"], values["inertia"])
        link["mass"] = values["mass"]
        _set_sequence(link, "com", _numbers(com))
        _set_sequence(link, "inertia", [_numbers(row) for row in _cone(inertia)])
        link["armature"] = values["armature"]
        if isinstance(link.get("drive"), dict):
            link["drive"].pop("rotor_inertia", None)  # the identified armature replaces it
        if not isinstance(link.get("friction"), dict):
            link["friction"] = CommentedMap()
        friction = link["friction"]
        friction["viscous"] = values["viscous"]
        coulomb = values["coulomb"]
        _set_sequence(friction, "coulomb", coulomb)
        if "static" in friction and friction["static"] < max(coulomb[0], -coulomb[1]):
            friction["static"] = max(coulomb[0], -coulomb[1])
            notes.append(f"links[{i}].friction.static raised to the identified Coulomb friction")
    if isinstance(data.get("assumed"), list):
        _set_sequence(data, "assumed", [k for k in data["assumed"] if k not in ("com", "inertia", "friction")])
    data["source"] = f"{data.get('source', source_name)} Inertial parameters, armature and friction: identified."
    data["identification"] = record(result, method)
    header = [
        "# Identified by hinfgen identify from the robot file " + source_name + ":",
        "# every link's mass, com, inertia, armature and friction are the physically consistent",
        "# estimate from the measurements listed under identification (sha256 of each file).",
    ]
    header += [f"# Note: {note}." for note in notes]
    text = io.StringIO()
    yaml_rt.dump(data, text)
    return "\n".join(header) + "\n" + text.getvalue()


def record(result: Identification, method: str) -> dict:
    """The ``identification:`` block (date-free)."""
    ls = result.least_squares
    theta_c = result.theta_consistent
    labels = result.base.labels()
    base = [
        {
            "parameter": label,
            "least_squares": None if np.isnan(t) else float(t),
            "relative_std_percent": None if np.isnan(r) else float(r),
            "consistent": float(c),
        }
        for label, t, r, c in zip(labels, ls.theta, ls.relative_std, theta_c)
    ]
    out = {
        "method": method,
        "data": [{"file": f, "sha256": h} for f, h in result.data],
        "rows": int(result.rows),
        "condition_number": float(ls.condition_number),
        "base_parameters": base,
        "not_excited": result.unexcited(),
        "from_input_file": [result.base.names[k] for k in result.consistent.from_prior],
        "inseparable": result.inseparable_report(),
        **({} if result.torque_offset is None else {"torque_offset": _numbers(result.torque_offset)}),
        "residual_rms": _numbers(result.residual_rms),
        "residual_rms_least_squares": _numbers(result.residual_rms_ls),
        "validation": [
            {
                "file": v.file,
                "sha256": v.sha256,
                "rms": _numbers(v.rms),
                "relative_rms": _numbers(v.relative_rms),
                "total_relative": v.total_relative,
                "least_squares": {
                    "rms": _numbers(v.rms_ls),
                    "relative_rms": _numbers(v.relative_rms_ls),
                    "total_relative": v.total_relative_ls,
                },
                "cost_of_consistency": v.cost_of_consistency,
            }
            for v in result.validations
        ],
    }
    return out
