"""The package layout: one sub-package per pipeline stage, imports that flow one way.

Every module's ``import`` statements (module level and inside functions alike) are read with
``ast``. A module of one stage may import modules of its own stage and of the stages before it in
``STAGES``, never of a later one, and no chain of imports may come back to where it started. The
root ``hinfgen/__init__.py`` (the version, and the public API of the ``api`` stage re-exported when
first used) is outside the stages: anything may import it and it imports nothing at module level.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

import hinfgen

PACKAGE = Path(hinfgen.__file__).resolve().parent

#: The pipeline, first stage first: util <- robot <- dynamics <- ... <- api (the public functions) <- commands.
STAGES = ("util", "robot", "dynamics", "ident", "export", "design", "targets", "codegen", "check", "sim",
          "campaign", "bench", "api", "commands")
#: Modules of the root package besides ``__init__``.
ROOT_MODULES = {"__main__"}


def module_name(root: Path, path: Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules(root: Path) -> dict[str, Path]:
    """Every module of the package at ``root``, by dotted name."""
    return {module_name(root, p): p for p in sorted(root.rglob("*.py")) if "__pycache__" not in p.parts}


def imports(root: Path, name: str, path: Path, known: dict[str, Path]) -> set[str]:
    """The package's own modules that module ``name`` imports, anywhere in its body."""
    tree = ast.parse(path.read_text(), str(path))
    is_package = path.name == "__init__.py"
    top = root.name
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_package else name.split(".")[:-1]
                base = base[: len(base) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            targets = [f"{module}.{alias.name}" if f"{module}.{alias.name}" in known else module
                       for alias in node.names]
        else:
            continue
        for target in targets:
            while target and target not in known:  # import a.b.c binds a, runs a.b.c: keep the module
                target = target.rpartition(".")[0]
            if target == top or target.startswith(top + "."):
                found.add(target)
    found.discard(name)
    return found


def stage_of(root: Path, name: str) -> str | None:
    parts = name.split(".")
    return parts[1] if len(parts) > 1 and parts[1] not in ROOT_MODULES else None


def layout_problems(root: Path, stages=STAGES) -> list[str]:
    """Everything wrong with the layout of the package at ``root`` (empty when it is right)."""
    known = modules(root)
    graph = {name: imports(root, name, path, known) for name, path in known.items()}
    top = root.name
    problems = []
    packages = sorted(p.name for p in root.iterdir() if p.is_dir() and (p / "__init__.py").exists())
    for package in packages:
        if package not in stages:
            problems.append(f"{top}.{package}: a sub-package that is not a stage (add it to STAGES in order)")
    for name, path in known.items():
        if name.count(".") == 1 and path.name != "__init__.py" and name.split(".")[1] not in ROOT_MODULES:
            problems.append(f"{name}: a module outside the stage packages")
    rank = {stage: i for i, stage in enumerate(stages)}
    for name, targets in sorted(graph.items()):
        if name == top:
            eager = [t for t in targets if t != top]
            for node in ast.parse(known[name].read_text()).body:  # module level: nothing of its own
                if isinstance(node, (ast.Import, ast.ImportFrom)) and (node.level or (node.module or "").startswith(top)):
                    problems.append(f"{top}/__init__.py imports {eager} at module level")
            continue
        here = stage_of(root, name)
        for target in sorted(targets):
            there = stage_of(root, target)
            if here in rank and there in rank and rank[there] > rank[here]:
                problems.append(f"{name} ({here}) imports {target} of the later stage {there}")
    # cycles: depth-first search, every back edge is one
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if nxt == top:
                continue
            if state.get(nxt) == 1:
                problems.append("import cycle: " + " -> ".join(stack[stack.index(nxt):] + [nxt]))
            elif nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node)
    return problems


def test_hinfgen_is_one_package_per_stage_with_imports_flowing_one_way():
    problems = layout_problems(PACKAGE)
    assert not problems, "\n".join(problems)


def test_every_stage_is_a_package_and_load_controller_stays_public():
    present = {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").exists()}
    assert present == set(STAGES) & present and {"util", "robot", "dynamics", "design", "codegen", "check",
                                                   "sim", "commands"} <= present
    assert callable(hinfgen.load_controller)


def _tree(tmp_path: Path, files: dict[str, str]) -> Path:
    root = tmp_path / "pkg"
    for relative, text in {"__init__.py": "", **files}.items():
        path = root / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root


@pytest.mark.parametrize("files, expected", [
    # a backwards import, module level
    ({"util/__init__.py": "", "util/a.py": "from ..robot import b\n", "robot/__init__.py": "", "robot/b.py": ""},
     "pkg.util.a (util) imports pkg.robot.b of the later stage robot"),
    # a backwards import hidden in a function, absolute
    ({"util/__init__.py": "", "util/a.py": "def f():\n    import pkg.robot.b\n", "robot/__init__.py": "",
      "robot/b.py": ""}, "pkg.util.a (util) imports pkg.robot.b of the later stage robot"),
    # a cycle inside one stage
    ({"robot/__init__.py": "", "robot/a.py": "from .b import x\n", "robot/b.py": "from . import a\nx = 1\n"},
     "import cycle: pkg.robot.a -> pkg.robot.b -> pkg.robot.a"),
    # a flat module and an unknown stage
    ({"flat.py": ""}, "pkg.flat: a module outside the stage packages"),
    ({"extra/__init__.py": ""}, "pkg.extra: a sub-package that is not a stage"),
])
def test_the_layout_check_fails_on_each_kind_of_problem(tmp_path, files, expected):
    problems = layout_problems(_tree(tmp_path, files), stages=("util", "robot"))
    assert any(p.startswith(expected) for p in problems), problems


def test_the_layout_check_passes_a_forward_tree(tmp_path):
    root = _tree(tmp_path, {"util/__init__.py": "", "util/a.py": "", "robot/__init__.py": "",
                            "robot/b.py": "from ..util import a\nfrom .. import __name__ as n\n"})
    assert layout_problems(root, stages=("util", "robot")) == []
