"""Every citation ``docs/theory.md §k`` in the repository names a section (and sub-point) that exists.

Forms checked: ``§k`` (a ``## §k`` heading), ``§k.m`` (a paragraph ``**k.m`` in section k), ``§k(x)``
(a point ``**(x)**`` in section k) and ``§k step N`` (a paragraph ``**Step N`` in section k).
"""
from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
THEORY = ROOT / "docs" / "theory.md"
CITATION = re.compile(r"docs/theory\.md`?,? §(\d+)(?:\.(\d+)|\s?\(([a-z]+)\)|,? steps? (\d+))?")


def sections(text: str) -> dict[str, str]:
    """Section number -> its text, from the ``## §k`` headings."""
    parts = re.split(r"^## §(\d+) ", text, flags=re.M)
    return {number: body for number, body in zip(parts[1::2], parts[2::2])}


def problems(citation: re.Match, found: dict[str, str]) -> list[str]:
    k, sub, point, step = citation.groups()
    body = found.get(k)
    if body is None:
        return [f"§{k}: no such section"]
    wanted = (f"**{k}.{sub} " if sub else f"**({point})**" if point else f"**Step {step}" if step else None)
    return [f"§{k}: no sub-point {wanted!r}"] if wanted and wanted not in body else []


def cited_files():
    for folder in ("hinfgen", "templates", "tests", "docs"):
        for path in (ROOT / folder).rglob("*"):
            if path.is_file() and path.suffix in {".py", ".j2", ".md", ".yaml", ".c", ".h"} and path != Path(__file__):
                yield path
    yield ROOT / "README.md"


def test_theory_has_the_sections_the_code_cites_in_order():
    found = sections(THEORY.read_text())
    assert list(found) == [str(k) for k in range(11)]


def test_every_citation_of_the_theory_exists():
    found = sections(THEORY.read_text())
    bad, count = [], 0
    for path in cited_files():
        for citation in CITATION.finditer(path.read_text(errors="replace")):
            count += 1
            bad += [f"{path.relative_to(ROOT)}: {p}" for p in problems(citation, found)]
    assert count > 0 and not bad, "\n".join(bad)


def test_the_check_finds_a_missing_sub_point():
    found = {"2": "**Step 1, block (1,1).** ... **(c)** the inflation rule"}
    good = [CITATION.search(f"docs/theory.md §2{s}") for s in (" step 1", "(c)", "")]
    assert all(not problems(m, found) for m in good)
    assert problems(CITATION.search("docs/theory.md §2 step 7"), found) == ["§2: no sub-point '**Step 7'"]
    assert problems(CITATION.search("docs/theory.md §2.4"), found) == ["§2: no sub-point '**2.4 '"]
    assert problems(CITATION.search("docs/theory.md §12"), found) == ["§12: no such section"]
