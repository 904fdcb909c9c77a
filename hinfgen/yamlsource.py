"""YAML reading that remembers the line of every value, for error messages."""
from __future__ import annotations

import yaml

from .errors import InputFileError, Problem


class LocatedYaml:
    """A parsed YAML document plus the 1-based line of each field path.

    Paths are written the way errors name them: ``links[2].inertia``.
    """

    def __init__(self, text: str, filename: str):
        self.filename = filename
        self.lines: dict[str, int] = {}
        try:
            node = yaml.compose(text, Loader=yaml.SafeLoader)
        except yaml.YAMLError as err:
            mark = getattr(err, "problem_mark", None)
            line = mark.line + 1 if mark is not None else None
            raise InputFileError([Problem(filename, line, "", f"not valid YAML: {err}")]) from None
        self.data = self._build(node, "") if node is not None else None

    def _build(self, node, path: str):
        self.lines[path] = node.start_mark.line + 1
        if isinstance(node, yaml.MappingNode):
            out = {}
            for key_node, value_node in node.value:
                key = key_node.value
                child = f"{path}.{key}" if path else str(key)
                out[key] = self._build(value_node, child)
            return out
        if isinstance(node, yaml.SequenceNode):
            return [self._build(v, f"{path}[{i}]") for i, v in enumerate(node.value)]
        loader = yaml.SafeLoader("")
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
