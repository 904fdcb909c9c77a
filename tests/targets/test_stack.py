"""The stack bound: frames from -fstack-usage along the call graph; unbounded cases fail."""
from __future__ import annotations

import subprocess

import pytest

from hinfgen.targets import cortexm, stack


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


SU = "a.c:1:5:main_entry\t16\tstatic\na.c:9:6:middle\t24\tstatic\na.c:20:6:deep\t100\tstatic\na.c:30:6:leaf\t8\tstatic\n"
CI = """graph: { title: "a.c"
node: { title: "main_entry" label: "main_entry\\na.c:1:5\\n16 bytes (static)" }
edge: { sourcename: "main_entry" targetname: "middle" label: "a.c:3:5" }
edge: { sourcename: "main_entry" targetname: "leaf" label: "a.c:4:5" }
node: { title: "middle" label: "middle\\na.c:9:6\\n24 bytes (static)" }
edge: { sourcename: "middle" targetname: "deep" label: "a.c:10:5" }
node: { title: "deep" label: "deep\\na.c:20:6\\n100 bytes (static)" }
node: { title: "leaf" label: "leaf\\na.c:30:6\\n8 bytes (static)" }
}
"""


def test_worst_case_is_the_deepest_sum_of_frames(tmp_path):
    frames = stack.read_su([write(tmp_path, "a.su", SU)])
    calls = stack.read_ci([write(tmp_path, "a.ci", CI)])
    bound = stack.worst_case("main_entry", frames, calls)
    assert bound.bytes == 16 + 24 + 100  # not 16 + 8
    assert bound.path == (("main_entry", 16), ("middle", 24), ("deep", 100))


def test_dynamic_frames_recursion_and_unknown_functions_have_no_bound(tmp_path):
    frames = stack.read_su([write(tmp_path, "a.su", SU.replace("100\tstatic", "100\tdynamic"))])
    calls = stack.read_ci([write(tmp_path, "a.ci", CI)])
    with pytest.raises(stack.StackError, match="dynamic"):
        stack.worst_case("main_entry", frames, calls)
    frames = stack.read_su([write(tmp_path, "a.su", SU)])
    with pytest.raises(stack.StackError, match="recursion"):
        stack.worst_case("main_entry", frames, {**calls, "deep": {"middle"}})
    with pytest.raises(stack.StackError, match="unknown"):
        stack.worst_case("main_entry", frames, {**calls, "leaf": {"sinf"}})
    with pytest.raises(stack.StackError, match="indirect"):
        stack.worst_case("main_entry", {**frames, "sinf": stack.Frame(8, "elf")}, {**calls, "leaf": {"sinf"}},
                         {"sinf": "indirect call or computed stack pointer: blx r3"})
    with pytest.raises(stack.StackError, match="not a -fstack-usage line"):
        stack.read_su([write(tmp_path, "b.su", "garbage\n")])


DISASSEMBLY = """
00001000 <lib_outer>:
    1000:	push	{r4, r5, r6, lr}
    1002:	vpush	{d8-d9}
    1006:	sub	sp, #24
    1008:	bl	2000 <lib_inner>
    100c:	b.n	1010 <lib_outer+0x10>
    1010:	add	sp, #24
00002000 <lib_inner>:
    2000:	sub.w	sp, sp, #200
    2004:	bx	lr
00003000 <lib_pointer>:
    3000:	push	{r3, lr}
    3002:	blx	r3
"""


def test_library_frames_from_the_disassembly_are_hand_counted():
    frames, calls, unbounded = stack.library_frames(DISASSEMBLY, {"lib_outer", "lib_pointer"})
    assert frames["lib_outer"].bytes == 4 * 4 + 2 * 8 + 24  # push 4 registers, vpush 2 doubles, sub 24
    assert frames["lib_inner"].bytes == 200
    assert calls["lib_outer"] == {"lib_inner"}  # the local branch is not a call
    assert "lib_pointer" in unbounded and "lib_outer" not in unbounded
    bound = stack.worst_case("lib_outer", frames, calls, unbounded)
    assert bound.bytes == 56 + 200


SMALL = """
__attribute__((noinline)) int leaf(int k)
{
    volatile int a[10];
    a[k] = k;
    return a[0];
}

int caller(int k)
{
    return leaf(k) + 1;
}
"""


@pytest.mark.parametrize("core", list(cortexm.CORES.values()), ids=list(cortexm.CORES))
def test_bound_of_a_compiled_small_case_matches_the_hand_count(tmp_path, core):
    """leaf: ten ints on the stack (40 bytes), no saved register; caller: push {r3, lr} (8 bytes,
    the stack kept 8-byte aligned) and the call: 48 bytes in all."""
    if cortexm.missing_tools():
        pytest.fail(f"missing {cortexm.missing_tools()}: apt-get install {' '.join(cortexm.APT_PACKAGES)}")
    source = write(tmp_path, "small.c", SMALL)
    subprocess.run(["arm-none-eabi-gcc", *core.cpu_flags, "-O2", "-std=c99", "-fstack-usage",
                    "-fcallgraph-info=su", "-c", str(source), "-o", str(tmp_path / "small.o"),
                    "-dumpbase", str(tmp_path / "small.c")], check=True)
    frames = stack.read_su([tmp_path / "small.c.su"])
    calls = stack.read_ci([tmp_path / "small.c.ci"])
    assert frames["leaf"].bytes == 40 and frames["caller"].bytes == 8
    assert stack.worst_case("caller", frames, calls).bytes == 48
