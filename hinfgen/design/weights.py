"""Weights files for ``hinfgen gains --weights FILE`` (YAML).

A weights file describes the cost variable ``z = W [x; u]`` of the paper's
eq. (2) through ``WᵀW = [[Q, C̄], [C̄ᵀ, R]]`` (section 2), with
``x = [ė; e; ∫e]`` and n the number of joints of the robot. It has one of
two forms.

Particular case (paper section 4: ``Q_i = w_i² I``, ``R = w_u² I``, no cross
terms; closed-form gains that do not depend on γ)::

    w1: 0.5        # weight of the speed error ė        (Q1 = w1² I)
    w2: 1.0        # weight of the position error e     (Q2 = w2² I)
    w3: 3.0        # weight of the integral error ∫e    (Q3 = w3² I)
    wu: 0.4        # weight of the extra control effort  (R = wu² I)
    gamma: 0.6     # optional; must exceed wu (default √2·wu, where γ·ρ is smallest)
    law: pid       # optional: pid (default) or pd (no integral term; omit w3)

General case (full weights, the complete algorithm of docs/theory.md §2)::

    Q:             # 3n × 3n, symmetric, rows of numbers, blocks ordered (ė, e, ∫e)
      - [0.25, 0.0, ...]
      - ...
    R:             # n × n, symmetric positive definite
      - [0.16, 0.0]
      - [0.0, 0.16]
    Cbar:          # 3n × n, optional (default 0): cross weights between x and u
      - [0.0, 0.0]
      - ...
    gamma: 0.6     # optional here; needed unless --min-gamma is used (γ² > λmax(R))

Requirements checked (each error names the field and its line): every weight
is a positive finite number; matrices have the sizes above for the robot's n;
``Q`` and ``R`` are symmetric; ``R > 0`` and ``Q − C̄R⁻¹C̄ᵀ > 0`` (i.e.
``WᵀW > 0``); ``gamma`` is positive and ``γ² > λmax(R)``. In the general case
at a fixed γ the (1,1) block of eq. (15) is a constraint on the weights,
``Q1 = (ρI + C̄1)R⁻¹(ρI + C̄1)ᵀ − (ρ/γ)²I`` for some ρ > 0 (``C̄1`` the first
n rows of ``Cbar``); weights that do not satisfy it are refused unless
``--inflate`` (or ``--min-gamma``) is given, which raises Q1 to the smallest
such matrix above it and certifies the HJ inequality instead (docs/theory.md §2(c)).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from ..util.errors import HinfgenError, InputFileError, Problem
from ..util.yamlsource import LocatedYaml
from .gains import TABLE2, weight_problems

PARTICULAR_KEYS = ("w1", "w2", "w3", "wu")
GENERAL_KEYS = ("Q", "R", "Cbar")
COMMON_KEYS = ("gamma", "law")
LAWS = ("pid", "pd")


@dataclasses.dataclass(frozen=True)
class ParticularWeights:
    """``Q_i = w_i² I``, ``R = w_u² I`` (``w3`` is ``None`` for the PD law)."""

    w1: float
    w2: float
    w3: float | None
    wu: float
    gamma: float | None = None
    law: str = "pid"
    source: str = ""


@dataclasses.dataclass(frozen=True, eq=False)
class GeneralWeights:
    """Full ``Q`` (3n×3n), ``R`` (n×n), ``C̄`` (3n×n)."""

    Q: np.ndarray
    R: np.ndarray
    Cbar: np.ndarray
    gamma: float | None = None
    law: str = "pid"
    source: str = ""


def table2(law: str = "pid") -> ParticularWeights:
    """The paper's Table 2 weights (RM-10 design)."""
    return ParticularWeights(
        TABLE2["w1"],
        TABLE2["w2"],
        TABLE2["w3"] if law == "pid" else None,
        TABLE2["wu"],
        law=law,
        source="paper Table 2",
    )


def weights_from_options(
    n: int,
    weights: str | Path | None = None,
    w1: float | None = None,
    w2: float | None = None,
    w3: float | None = None,
    wu: float | None = None,
    law: str | None = None,
) -> ParticularWeights | GeneralWeights | None:
    """The weights a user gave (``--weights FILE`` or some of ``--w1 --w2 --w3 --wu``, the rest from
    Table 2), or None when none was given: the design then picks its defaults for the robot and the
    sample time (``design.synthesis``)."""
    given = {k: v for k, v in (("w1", w1), ("w2", w2), ("w3", w3), ("wu", wu)) if v is not None}
    if weights is not None and given:
        raise HinfgenError(f"give either --weights or --{', --'.join(given)}, not both")
    if weights is not None:
        chosen = load_weights(weights, n, law=law)
        if isinstance(chosen, GeneralWeights) and law == "pd":
            raise HinfgenError("the PD law is available with the particular weights (w1, w2, wu) only")
        return chosen
    law = law or "pid"
    if law == "pd" and "w3" in given:
        raise HinfgenError("--w3 weights the integral error, which the PD law does not have")
    if not given:
        return None
    base = table2(law)
    return ParticularWeights(
        given.get("w1", base.w1),
        given.get("w2", base.w2),
        given.get("w3", base.w3) if law == "pid" else None,
        given.get("wu", base.wu),
        law=law,
        source="command line",
    )


def load_weights(path: str | Path, n: int, law: str | None = None) -> ParticularWeights | GeneralWeights:
    """Read and validate a weights file for a robot with ``n`` joints.

    ``law`` (from the command line) replaces the file's ``law`` field, which
    must then agree with it if present.
    """
    name = str(path)
    try:
        text = Path(path).read_text()
    except OSError as err:
        raise InputFileError(
            [Problem(name, None, "", f"cannot read the weights file: {err.strerror or err}")]
        ) from None
    return parse_weights(text, name, n, law)


def _number(doc: LocatedYaml, path: str, value, problems: list[Problem]) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        problems.append(doc.problem(path, f"must be a number, got {value!r}"))
        return None
    v = float(value)
    if not math.isfinite(v):
        problems.append(doc.problem(path, f"must be finite, got {value!r}"))
        return None
    return v


def _positive(doc, path, value, problems) -> float | None:
    v = _number(doc, path, value, problems)
    if v is not None and v <= 0:
        problems.append(doc.problem(path, f"must be positive, got {value!r}"))
        return None
    return v


def _matrix(
    doc: LocatedYaml, path: str, value, shape: tuple[int, int], what: str, problems: list[Problem]
) -> np.ndarray | None:
    rows, cols = shape
    want = f"a {rows}×{cols} matrix ({what}), as a list of {rows} rows of {cols} numbers"
    if not isinstance(value, list):
        problems.append(doc.problem(path, f"must be {want}, got {type(value).__name__} {value!r}"))
        return None
    if len(value) != rows:
        problems.append(doc.problem(path, f"must be {want}; it has {len(value)} rows"))
        return None
    out = np.zeros(shape)
    ok = True
    for i, row in enumerate(value):
        rpath = f"{path}[{i}]"
        if not isinstance(row, list):
            problems.append(doc.problem(rpath, f"must be a row of {cols} numbers, got {row!r}"))
            ok = False
            continue
        if len(row) != cols:
            problems.append(doc.problem(rpath, f"must have {cols} numbers ({what}); it has {len(row)}"))
            ok = False
            continue
        for j, entry in enumerate(row):
            v = _number(doc, f"{rpath}[{j}]", entry, problems)
            if v is None:
                ok = False
            else:
                out[i, j] = v
    return out if ok else None


def parse_weights(text: str, filename: str, n: int, law: str | None = None) -> ParticularWeights | GeneralWeights:
    """Parse weights-file text (see the module docstring) for ``n`` joints."""
    doc = LocatedYaml(text, filename)
    data = doc.data
    problems: list[Problem] = []
    if not isinstance(data, dict):
        raise InputFileError(
            [doc.problem("", "a weights file must be a mapping with either w1, w2, w3, wu or Q, R (and optional Cbar)")]
        )
    keys = set(data)
    particular = keys & set(PARTICULAR_KEYS)
    general = keys & set(GENERAL_KEYS)
    allowed = set(PARTICULAR_KEYS) | set(GENERAL_KEYS) | set(COMMON_KEYS)
    for key in sorted(keys - allowed, key=str):
        problems.append(
            doc.problem(
                str(key),
                "unknown field; allowed: w1, w2, w3, wu (particular case) or Q, R, Cbar (general case), and gamma, law",
            )
        )
    if particular and general:
        problems.append(
            doc.problem(
                sorted(general)[0],
                f"mixes the particular form ({', '.join(sorted(particular))}) with the "
                f"general form ({', '.join(sorted(general))}); use one of them",
            )
        )
        raise InputFileError(problems)
    if not particular and not general:
        problems.append(doc.problem("", "no weights: give w1, w2, w3, wu (particular case) or Q, R (general case)"))
        raise InputFileError(problems)

    file_law = data.get("law")
    if file_law is not None and file_law not in LAWS:
        problems.append(doc.problem("law", f"must be one of {', '.join(LAWS)}, got {file_law!r}"))
        file_law = None
    if law is not None and file_law is not None and law != file_law:
        problems.append(doc.problem("law", f"says {file_law}, but {law} was asked for on the command line"))
    law = law or file_law or "pid"
    gamma = None
    if "gamma" in data:
        gamma = _positive(doc, "gamma", data["gamma"], problems)

    if particular:
        need = ("w1", "w2", "wu") + (("w3",) if law == "pid" else ())
        values = {}
        for key in need:
            if key not in data:
                problems.append(
                    doc.problem(
                        "",
                        f"missing field {key}" + (" (the PID law weights the integral error)" if key == "w3" else ""),
                    )
                )
            else:
                values[key] = _positive(doc, key, data[key], problems)
        if law == "pd" and "w3" in data:
            problems.append(
                doc.problem(
                    "w3", "the PD law (docs/theory.md §7) has no integral error to weight; remove w3 or use law: pid"
                )
            )
        if gamma is not None and values.get("wu") is not None and not gamma > values["wu"]:
            problems.append(
                doc.problem("gamma", f"must exceed wu = {values['wu']:.6g} (γ² > λmax(R) = wu²), got {gamma:.6g}")
            )
        if problems:
            raise InputFileError(problems)
        return ParticularWeights(
            values["w1"], values["w2"], values.get("w3"), values["wu"], gamma=gamma, law=law, source=filename
        )

    if law == "pd":
        problems.append(doc.problem("law", "the PD law is available with the particular weights (w1, w2, wu) only"))
    for key in ("Q", "R"):
        if key not in data:
            problems.append(doc.problem("", f"missing field {key} (general case: Q, R and optional Cbar)"))
    m = 3 * n
    Q = _matrix(doc, "Q", data["Q"], (m, m), f"3n × 3n for n = {n} joints", problems) if "Q" in data else None
    R = _matrix(doc, "R", data["R"], (n, n), f"n × n for n = {n} joints", problems) if "R" in data else None
    if "Cbar" in data:
        Cbar = _matrix(doc, "Cbar", data["Cbar"], (m, n), f"3n × n for n = {n} joints", problems)
    else:
        Cbar = np.zeros((m, n))
    if problems or Q is None or R is None or Cbar is None:
        raise InputFileError(problems)
    for field, message in weight_problems(Q, R, Cbar, n):
        first = field.split(",")[0].strip()
        problems.append(Problem(filename, doc.line(first), field, message))
    if not problems and gamma is not None:
        lam = float(np.linalg.eigvalsh((R + R.T) / 2).max())
        if not gamma**2 > lam:
            problems.append(
                doc.problem(
                    "gamma", f"must satisfy γ² > λmax(R) = {lam:.6g}, i.e. exceed {math.sqrt(lam):.6g}; got {gamma:.6g}"
                )
            )
    if problems:
        raise InputFileError(problems)
    return GeneralWeights((Q + Q.T) / 2, (R + R.T) / 2, Cbar, gamma=gamma, law=law, source=filename)
