"""``util/outdir.py``: generated directories keep what the user put in them, permissions follow
the umask, an unwritable destination fails before the work, and messages name the user's path."""
from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from hinfgen.commands.cli import main
from hinfgen.util import outdir
from hinfgen.util.errors import HinfgenError

MARKER = ".manifest"


def fill_with(files: dict[str, str]):
    def fill(staging: Path) -> None:
        for name, text in files.items():
            (staging / name).write_text(text)
        (staging / MARKER).write_text("writer 1.0\n" + "\n".join(sorted(files)) + "\n")
    return fill


def write(out: Path, files: dict[str, str]) -> Path:
    return outdir.replace_directory(out, MARKER, "the test writer", fill_with(files))


def mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


@pytest.fixture
def umask():
    """Set the umask for one test (``umask(0o077)``) and restore it afterwards."""
    old = os.umask(0o022)
    os.umask(old)
    yield lambda mask: os.umask(mask)
    os.umask(old)


def test_regeneration_replaces_only_the_files_of_its_manifest(tmp_path):
    out = write(tmp_path / "gen", {"a.c": "a1", "b.c": "b1", "Makefile": "m1"})
    (out / "my_app.c").write_text("int main(void) { return 0; }\n")
    (out / "a.o").write_bytes(b"\x7fELF")
    write(out, {"a.c": "a2", "c.c": "c2", "Makefile": "m2"})  # b.c is no longer generated, c.c is new
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "Makefile", "a.c", "a.o", "c.c", "my_app.c"]
    assert (out / "a.c").read_text() == "a2" and (out / "Makefile").read_text() == "m2"
    assert (out / "my_app.c").read_text().startswith("int main") and (out / "a.o").read_bytes() == b"\x7fELF"
    assert outdir.manifest_names((out / MARKER).read_text()) == {"a.c", "c.c", "Makefile"}
    assert not [p for p in tmp_path.iterdir() if p.name != "gen"]  # no staging directory left


def test_a_users_file_with_a_newly_generated_name_is_refused_and_nothing_changes(tmp_path):
    out = write(tmp_path / "gen", {"a.c": "a1"})
    (out / "b.c").write_text("mine")
    with pytest.raises(HinfgenError, match=r"gen holds b.c, which the test writer would now write but did not "
                                           r"write before \(not in its .manifest\)"):
        write(out, {"a.c": "a2", "b.c": "generated"})
    assert (out / "a.c").read_text() == "a1" and (out / "b.c").read_text() == "mine"
    assert not [p for p in tmp_path.iterdir() if p.name != "gen"]


def test_a_foreign_directory_is_still_refused(tmp_path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep")
    with pytest.raises(HinfgenError, match="was not written by the test writer"):
        write(tmp_path / "mine", {"a.c": "a"})


@pytest.mark.parametrize("mask, directory, file", [(0o022, 0o755, 0o644), (0o077, 0o700, 0o600),
                                                   (0o002, 0o775, 0o664)])
def test_permissions_follow_the_umask(tmp_path, umask, mask, directory, file):
    umask(mask)
    assert outdir.umask() == mask
    out = write(tmp_path / "gen", {"a.c": "a"})
    assert (mode(out), mode(out / "a.c"), mode(out / MARKER)) == (directory, file, file)
    write(out, {"a.c": "a2", "b.c": "b"})  # regenerated in place
    assert (mode(out), mode(out / "a.c"), mode(out / "b.c")) == (directory, file, file)
    single = outdir.write_file(tmp_path / "new" / "x.urdf", "<robot/>")
    assert (mode(single), mode(single.parent)) == (file, directory)


def test_generate_and_export_under_umask_022(tmp_path, umask, capsys):
    umask(0o022)
    assert main(["generate", "planar2", "--out", str(tmp_path / "gen")]) == 0
    assert main(["export", "planar2", "--urdf", str(tmp_path / "p.urdf"), "--mjcf", str(tmp_path / "p.xml")]) == 0
    assert mode(tmp_path / "gen") == 0o755
    assert {mode(p) for p in (tmp_path / "gen").iterdir()} == {0o644}
    assert mode(tmp_path / "p.urdf") == mode(tmp_path / "p.xml") == 0o644
    capsys.readouterr()


def test_unwritable_file_fails_before_the_work_naming_the_users_path(tmp_path):
    with pytest.raises(HinfgenError, match=r"^cannot write /proc/hinfgen-x/run.csv: .*; choose a writable"):
        outdir.check_writable("/proc/hinfgen-x/run.csv")
    (tmp_path / "file").write_text("")
    with pytest.raises(HinfgenError, match=r"file/run.csv: .*file is not a directory"):
        outdir.check_writable(tmp_path / "file" / "run.csv")
    with pytest.raises(HinfgenError, match="is a directory; give a file name"):
        outdir.check_writable(tmp_path)
    with pytest.raises(HinfgenError) as failed:
        outdir.write_file("/proc/hinfgen-x.csv", "text")
    assert str(failed.value).startswith("cannot write /proc/hinfgen-x.csv: ") and ".tmp-" not in str(failed.value)
    assert outdir.check_writable(tmp_path / "new" / "deeper" / "run.csv") and not (tmp_path / "new").exists()


def test_simulate_log_to_an_unwritable_path_writes_nothing(tmp_path, capsys):
    out = tmp_path / "results"
    code = main(["simulate", "planar2", "--time", "0.05", "--no-plots", "--quiet", "--out", str(out),
                 "--log", "/proc/hinfgen-x/run.csv"])
    assert code == 2
    err = capsys.readouterr().err
    assert "cannot write /proc/hinfgen-x/run.csv" in err and "Traceback" not in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_generate_and_export_check_the_destination_before_the_work(monkeypatch, capsys):
    from hinfgen.codegen import render
    from hinfgen.export import urdf

    monkeypatch.setattr(render, "render", lambda *args, **kwargs: pytest.fail("rendered before the check"))
    monkeypatch.setattr(urdf, "write_urdf", lambda *args, **kwargs: pytest.fail("exported before the check"))
    assert main(["generate", "planar2", "--out", "/proc/hinfgen-x/gen"]) == 2
    assert main(["export", "planar2", "--urdf", "/proc/hinfgen-x/p.urdf"]) == 2
    err = capsys.readouterr().err
    assert "cannot write /proc/hinfgen-x/gen: " in err and "cannot write /proc/hinfgen-x/p.urdf: " in err
