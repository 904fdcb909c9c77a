"""``util.cache.cached``: the one compile-and-cache helper; an entry is built once, complete or absent."""
from __future__ import annotations

import pytest

from hinfgen.util import cache


@pytest.fixture
def root(tmp_path, monkeypatch):
    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_built_once_then_reused(root):
    calls = []

    def build(out):
        calls.append(out)
        (out / "lib.so").write_text("built")

    first = cache.cached("kind", "k1", build)
    again = cache.cached("kind", "k1", build)
    assert first == again == root / "kind" / "k1" and (first / "lib.so").read_text() == "built"
    assert len(calls) == 1 and calls[0] != first  # built beside the entry, then moved into place
    assert sorted(p.name for p in (root / "kind").iterdir()) == ["k1"]


def test_a_failed_build_leaves_nothing(root):
    def build(out):
        (out / "half.o").write_text("partial")
        raise RuntimeError("the compiler failed")

    with pytest.raises(RuntimeError, match="the compiler failed"):
        cache.cached("kind", "k2", build)
    assert list((root / "kind").iterdir()) == []


def test_a_lost_race_keeps_the_first_entry(root):
    def build(out):
        (out / "lib.so").write_text("second")
        cache.cached("kind", "k3", lambda other: (other / "lib.so").write_text("first"))  # finishes first

    entry = cache.cached("kind", "k3", build)
    assert (entry / "lib.so").read_text() == "first"
    assert sorted(p.name for p in (root / "kind").iterdir()) == ["k3"]


def test_forget_removes_a_damaged_entry(root):
    cache.cached("kind", "k4", lambda out: (out / "x").write_text("damaged"))
    cache.forget("kind", "k4")
    entry = cache.cached("kind", "k4", lambda out: (out / "x").write_text("good"))
    assert (entry / "x").read_text() == "good"
