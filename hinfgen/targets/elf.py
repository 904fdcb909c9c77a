"""ELF objects of a target's compiler: sections, symbols, code sizes, and the PowerPC mffs patch.

ELF files are read with :mod:`struct` (32/64-bit, either byte order): sections, symbols, and
the per-function code sizes that :func:`object_sizes` reports (what ``nm -S`` and ``size`` show).

The one gotcha of the PowerPC 750 build: glibc's static PowerPC libm (``sin``, ``cos``, ...)
contains the ISA 3.0 forms of ``mffs`` (``mffsce``, ``mffsl``, ``mffscrn``, ...: primary opcode 63,
extended opcode 583, with non-zero bits in the RA/B fields). Processors before POWER9, the 750
included, ignore those bits and execute a plain ``mffs``, and glibc relies on that; ``qemu-ppc`` 7.2
raises SIGILL instead. :func:`patch_isa3_mffs` does to the linked executable what the 750 does: it
clears those bits in every such word of the executable sections. It is applied to the linked binary
only (``check.driver.build_driver``); the project's own objects (the controller and the driver) are
checked to contain no such word (:func:`find_isa3_mffs`), since code gcc compiles with
``-mcpu=750`` never does.
"""

from __future__ import annotations

import dataclasses
import os
import struct
from pathlib import Path

from ..util.errors import HinfgenError
from .toolchain import EM_PPC, Toolchain

SHF_EXECINSTR = 0x4
SHT_SYMTAB = 2
SHT_NOBITS = 8
SHN_UNDEF = 0
SHN_LORESERVE = 0xFF00
SHN_XINDEX = 0xFFFF
STT_NAMES = {0: "NOTYPE", 1: "OBJECT", 2: "FUNC", 3: "SECTION", 4: "FILE", 5: "COMMON", 6: "TLS"}
STB_NAMES = {0: "LOCAL", 1: "GLOBAL", 2: "WEAK"}

# mffs and its ISA 3.0 variants: X-form, primary opcode 63, extended opcode 583. The variants put a
# sub-opcode in the RA field (bits 16-20, counting from the least significant bit) and an operand in
# the B field (bits 11-15); a plain mffs has both zero.
MFFS_PRIMARY = 63
MFFS_XO = 583
MFFS_RA_B_MASK = 0x3FF << 11


# --------------------------------------------------------------------------- ELF


@dataclasses.dataclass(frozen=True)
class Section:
    index: int
    name: str
    type: int
    flags: int
    addr: int
    offset: int
    size: int
    link: int
    entsize: int

    @property
    def executable(self) -> bool:
        return bool(self.flags & SHF_EXECINSTR)


@dataclasses.dataclass(frozen=True)
class Symbol:
    name: str
    value: int
    size: int
    kind: str  # FUNC, OBJECT, ...
    bind: str  # LOCAL, GLOBAL, WEAK
    section: int  # index; 0 = undefined


class ElfFile:
    """The sections and symbols of an ELF file (executable, shared or relocatable object)."""

    def __init__(self, data: bytes, name: str = "<elf>"):
        if data[:4] != b"\x7fELF":
            raise HinfgenError(f"{name}: not an ELF file")
        self.name = name
        self.data = data
        ei_class, ei_data = data[4], data[5]
        if ei_class not in (1, 2) or ei_data not in (1, 2):
            raise HinfgenError(f"{name}: unknown ELF class {ei_class} or data encoding {ei_data}")
        self.bits = 32 if ei_class == 1 else 64
        self.endian = "<" if ei_data == 1 else ">"
        e = self.endian
        if self.bits == 32:
            (self.type, self.machine, _, _, _, shoff, _, _, _, _, shentsize, shnum, shstrndx) = struct.unpack_from(
                e + "HHIIIIIHHHHHH", data, 16
            )
        else:
            (self.type, self.machine, _, _, _, shoff, _, _, _, _, shentsize, shnum, shstrndx) = struct.unpack_from(
                e + "HHIQQQIHHHHHH", data, 16
            )
        raw = []
        if shoff:
            first = self._section_header(shoff, shentsize, 0)
            if shnum == 0:  # extended numbering: the count is in section 0's sh_size
                shnum = first[5]
            if shstrndx == SHN_XINDEX:
                shstrndx = first[6]
            raw = [self._section_header(shoff, shentsize, i) for i in range(shnum)]
        names = raw[shstrndx] if raw and shstrndx < len(raw) else None
        self.sections = tuple(
            Section(i, self._string(names[4], h[0]) if names else "", h[1], h[2], h[3], h[4], h[5], h[6], h[9])
            for i, h in enumerate(raw)
        )

    @classmethod
    def read(cls, path) -> "ElfFile":
        return cls(Path(path).read_bytes(), str(path))

    def _section_header(self, shoff: int, shentsize: int, index: int) -> tuple:
        fmt = "IIIIIIIIII" if self.bits == 32 else "IIQQQQIIQQ"
        # (name, type, flags, addr, offset, size, link, info, addralign, entsize)
        return struct.unpack_from(self.endian + fmt, self.data, shoff + index * shentsize)

    def _string(self, table_offset: int, offset: int) -> str:
        start = table_offset + offset
        end = self.data.index(b"\0", start)
        return self.data[start:end].decode("utf-8", "replace")

    def section_bytes(self, section: Section) -> bytes:
        if section.type == SHT_NOBITS:
            return b""
        return self.data[section.offset : section.offset + section.size]

    def symbols(self) -> list[Symbol]:
        out = []
        for table in self.sections:
            if table.type != SHT_SYMTAB:
                continue
            strtab = self.sections[table.link].offset
            entsize = table.entsize or (16 if self.bits == 32 else 24)
            for offset in range(table.offset + entsize, table.offset + table.size, entsize):
                if self.bits == 32:
                    name, value, size, info, _, shndx = struct.unpack_from(self.endian + "IIIBBH", self.data, offset)
                else:
                    name, info, _, shndx, value, size = struct.unpack_from(self.endian + "IBBHQQ", self.data, offset)
                out.append(
                    Symbol(
                        self._string(strtab, name),
                        value,
                        size,
                        STT_NAMES.get(info & 0xF, str(info & 0xF)),
                        STB_NAMES.get(info >> 4, str(info >> 4)),
                        shndx,
                    )
                )
        return out


# --------------------------------------------------------------------------- the mffs patch


def is_isa3_mffs(word: int) -> bool:
    """True for an ISA 3.0 form of mffs (mffsce, mffsl, mffscrn, ...), False for plain mffs."""
    return (word >> 26) == MFFS_PRIMARY and ((word >> 1) & 0x3FF) == MFFS_XO and bool(word & MFFS_RA_B_MASK)


def _instruction_words(elf: ElfFile):
    """(section, file offset, word) of every aligned word of the executable sections."""
    if elf.machine != EM_PPC or elf.bits != 32:
        raise HinfgenError(f"{elf.name}: not a 32-bit PowerPC ELF file (e_machine {elf.machine})")
    if not elf.sections:
        raise HinfgenError(f"{elf.name}: no section headers (stripped?); cannot find the code")
    for section in elf.sections:
        if not section.executable or section.type == SHT_NOBITS:
            continue
        start = section.offset + (-section.addr % 4)
        end = section.offset + section.size
        for offset in range(start, end - 3, 4):
            yield section, offset, struct.unpack_from(">I", elf.data, offset)[0]


def find_isa3_mffs(path) -> list[tuple[str, int, int]]:
    """(section, file offset, word) of every ISA 3.0 mffs in the executable sections of ``path``."""
    elf = ElfFile.read(path)
    return [(s.name, off, w) for s, off, w in _instruction_words(elf) if is_isa3_mffs(w)]


def patch_isa3_mffs(path) -> int:
    """Turn every ISA 3.0 mffs of ``path``'s executable sections into the plain mffs a pre-POWER9
    processor executes (clear the RA and B fields); rewrites ``path`` and returns the count."""
    path = Path(path)
    elf = ElfFile.read(path)
    data = bytearray(elf.data)
    count = 0
    for _, offset, word in _instruction_words(elf):
        if is_isa3_mffs(word):
            struct.pack_into(">I", data, offset, word & ~MFFS_RA_B_MASK)
            count += 1
    if count:
        staged = path.with_name(path.name + ".patched")
        staged.write_bytes(bytes(data))
        os.chmod(staged, path.stat().st_mode)
        os.replace(staged, path)
    return count


# --------------------------------------------------------------------------- sizes


@dataclasses.dataclass(frozen=True)
class ObjectSizes:
    """Code and data sizes (bytes) of one object file: per function (what ``nm -S`` shows) and
    per kind of allocated section: ``text`` (executable), ``rodata`` (constants: ``.rodata*``,
    ``.sdata2``), ``data`` and ``bss`` (writable variables), ``other`` (unwind tables, the
    PowerPC ``.got2`` address table and the like)."""

    toolchain: str
    flags: tuple[str, ...]
    functions: dict[str, int]
    text: int
    rodata: int
    data: int
    bss: int
    other: int

    def function(self, name: str) -> int:
        return self.functions.get(name, 0)

    def to_dict(self) -> dict:
        return {
            "bss": self.bss,
            "data": self.data,
            "flags": list(self.flags),
            "functions": dict(sorted(self.functions.items())),
            "other": self.other,
            "rodata": self.rodata,
            "text": self.text,
            "toolchain": self.toolchain,
        }


SHF_WRITE = 0x1
SHF_ALLOC = 0x2
CONSTANT_SECTIONS = (".rodata", ".sdata2")
VARIABLE_SECTIONS = (".data", ".sdata", ".bss", ".sbss", ".tdata", ".tbss")


def _section_kind(section: Section) -> str | None:
    if not section.flags & SHF_ALLOC:
        return None
    if section.executable:
        return "text"
    name = section.name
    if any(name == p or name.startswith(p + ".") for p in CONSTANT_SECTIONS) and not section.flags & SHF_WRITE:
        return "rodata"
    if any(name == p or name.startswith(p + ".") for p in VARIABLE_SECTIONS) and section.flags & SHF_WRITE:
        return "bss" if section.type == SHT_NOBITS else "data"
    return "other"


def object_sizes(path, toolchain: Toolchain | str = "") -> ObjectSizes:
    """Sizes of the functions and sections of the object file ``path``."""
    elf = ElfFile.read(path)
    functions = {s.name: s.size for s in elf.symbols() if s.kind == "FUNC" and s.section != SHN_UNDEF}
    totals = {"text": 0, "rodata": 0, "data": 0, "bss": 0, "other": 0}
    for section in elf.sections:
        kind = _section_kind(section)
        if kind is not None:
            totals[kind] += section.size
    name = toolchain.name if isinstance(toolchain, Toolchain) else toolchain
    flags = toolchain.flags if isinstance(toolchain, Toolchain) else ()
    return ObjectSizes(name, tuple(flags), functions, **totals)


# --------------------------------------------------------------------------- build and run
