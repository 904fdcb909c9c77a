"""The examples of the README's "The Python API" and of docs/api.md run, and print what the documents say.

Each ```python block is executed (the blocks of one document in order, in one namespace, in an
empty working directory) and its output compared, line for line, with the ```text block that
follows it before the next ```python block.
"""
from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
FENCE = re.compile(r"^```(\w+)\n(.*?)^```$", re.S | re.M)


def examples(text: str) -> list[tuple[str, str | None]]:
    """(code, expected output or None) for every python block of ``text``."""
    pairs: list[tuple[str, str | None]] = []
    for kind, body in FENCE.findall(text):
        if kind == "python":
            pairs.append((body, None))
        elif kind == "text" and pairs and pairs[-1][1] is None:
            pairs[-1] = (pairs[-1][0], body)
    return pairs


def readme_api_section() -> str:
    text = (ROOT / "README.md").read_text()
    start = text.index("## The Python API")
    return text[start:text.index("\n## ", start + 1)]


def run_examples(text: str, where: Path, monkeypatch) -> None:
    monkeypatch.chdir(where)
    namespace: dict = {"__name__": "__docs__"}
    blocks = examples(text)
    assert blocks, "no python examples found"
    for number, (code, expected) in enumerate(blocks, start=1):
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            exec(compile(code, f"<example {number}>", "exec"), namespace)
        if expected is not None:
            assert out.getvalue().splitlines() == expected.splitlines(), f"example {number}:\n{code}"


def test_the_examples_pair_each_python_block_with_its_output():
    text = "```python\nprint(1)\n```\nprints\n```text\n1\n```\n```python\nx = 2\n```\n```python\nprint(x)\n```\n"
    assert examples(text) == [("print(1)\n", "1\n"), ("x = 2\n", None), ("print(x)\n", None)]
    assert examples(readme_api_section())[0][1] is not None  # the README's example states its output


@pytest.mark.slow
def test_readme_api_example_prints_what_the_readme_says(tmp_path, monkeypatch):
    run_examples(readme_api_section(), tmp_path, monkeypatch)


@pytest.mark.slow
def test_docs_api_examples_print_what_docs_api_says(tmp_path, monkeypatch):
    run_examples((ROOT / "docs" / "api.md").read_text(), tmp_path, monkeypatch)
