"""YAML reading that remembers the line of every value, for error messages.

Plain scalars are resolved by the YAML 1.2 core schema (YAML 1.2.2, section 10.3), not by
PyYAML's YAML 1.1 rules: ``1e-3``, ``1E3``, ``2.5e+2``, ``.5`` and ``-0.0`` are floats, ``017``
is the integer 17, and ``yes``/``on``/``2001-12-14`` stay strings. A key given twice in one
mapping is an error that names both lines.
"""

from __future__ import annotations

import math
import re

import yaml

from .errors import InputFileError, Problem

_CORE_SCHEMA = (  # (tag, pattern, first characters) of YAML 1.2 core schema, table of section 10.3.2
    ("null", r"^(?:~|null|Null|NULL|)$", ["~", "n", "N", ""]),
    ("bool", r"^(?:true|True|TRUE|false|False|FALSE)$", list("tTfF")),
    ("int", r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$", list("-+0123456789")),
    (
        "float",
        r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
        r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$",
        list("-+.0123456789"),
    ),
)


def _construct_int(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> int:
    text = loader.construct_scalar(node)
    if text.startswith("0o"):
        return int(text[2:], 8)
    if text.startswith("0x"):
        return int(text[2:], 16)
    return int(text, 10)


def _construct_float(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> float:
    text = loader.construct_scalar(node)
    special = text.lstrip("+-").lower()
    if special == ".inf":
        return -math.inf if text.startswith("-") else math.inf
    if special == ".nan":
        return math.nan
    return float(text)


class CoreSchemaLoader(yaml.SafeLoader):
    """PyYAML's safe loader with the implicit tags of the YAML 1.2 core schema."""

    yaml_implicit_resolvers: dict = {}


for _tag, _pattern, _first in _CORE_SCHEMA:
    CoreSchemaLoader.add_implicit_resolver(f"tag:yaml.org,2002:{_tag}", re.compile(_pattern), _first)
CoreSchemaLoader.add_constructor("tag:yaml.org,2002:int", _construct_int)
CoreSchemaLoader.add_constructor("tag:yaml.org,2002:float", _construct_float)


class LocatedYaml:
    """A parsed YAML document plus the 1-based line of each field path.

    Paths are written the way errors name them: ``links[2].inertia``.
    """

    def __init__(self, text: str, filename: str):
        self.filename = filename
        self.lines: dict[str, int] = {}
        self._duplicates: list[Problem] = []
        try:
            node = yaml.compose(text, Loader=CoreSchemaLoader)
        except yaml.YAMLError as err:
            mark = getattr(err, "problem_mark", None)
            line = mark.line + 1 if mark is not None else None
            raise InputFileError([Problem(filename, line, "", f"not valid YAML: {err}")]) from None
        self.data = self._build(node, "") if node is not None else None
        if self._duplicates:
            raise InputFileError(self._duplicates)

    def _build(self, node, path: str):
        self.lines[path] = node.start_mark.line + 1
        if isinstance(node, yaml.MappingNode):
            out, first_line = {}, {}
            for key_node, value_node in node.value:
                key = key_node.value
                child = f"{path}.{key}" if path else str(key)
                line = key_node.start_mark.line + 1
                if key in first_line:
                    self._duplicates.append(
                        Problem(
                            self.filename,
                            line,
                            child,
                            f"key '{key}' given twice, on lines {first_line[key]} and {line}; give it once",
                        )
                    )
                    continue
                first_line[key] = line
                out[key] = self._build(value_node, child)
            return out
        if isinstance(node, yaml.SequenceNode):
            return [self._build(v, f"{path}[{i}]") for i, v in enumerate(node.value)]
        loader = CoreSchemaLoader("")
        try:
            return loader.construct_object(node, deep=True)
        finally:
            loader.dispose()

    def line(self, path: str) -> int | None:
        """Line of ``path``, or of its closest parent that exists."""
        while path:
            if path in self.lines:
                return self.lines[path]
            cut = max(path.rfind("."), path.rfind("["))
            path = path[:cut] if cut > 0 else ""
        return self.lines.get("")

    def problem(self, path: str, message: str) -> Problem:
        return Problem(self.filename, self.line(path), path, message)
