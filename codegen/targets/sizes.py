"""Static figures of compiled code: section sizes, symbols, stack frames, fused multiply-adds.

Section sizes are read from the ELF section headers directly (no tool needed) and
classified by their flags, not their names, so ``.text.foo`` or ``.rodata.bar``
from ``-ffunction-sections -fdata-sections`` land in the right bin:

* ``text``: allocated and executable (code; also unwind tables are counted apart as ``other``);
* ``rodata``: allocated, read-only data (const tables);
* ``data``: allocated, writable, with contents (initialised variables: flash *and* RAM);
* ``bss``: allocated, writable, no contents (zeroed variables: RAM only).
"""

from __future__ import annotations

import os
import re
import struct
from dataclasses import dataclass
from pathlib import Path

from codegen.targets.toolchain import run_tool, tool

__all__ = [
    "Symbol",
    "object_sizes",
    "image_sizes",
    "symbols",
    "stack_usage",
    "fma_instructions",
    "FUSED_MNEMONICS",
]

SHF_WRITE, SHF_ALLOC, SHF_EXECINSTR = 0x1, 0x2, 0x4
SHT_PROGBITS, SHT_SYMTAB, SHT_NOBITS, SHT_ARM_EXIDX = 1, 2, 8, 0x70000001
FUSED_MNEMONICS = ("vfma", "vfms", "vfnma", "vfnms")


@dataclass(frozen=True)
class _Section:
    index: int
    name: str
    type: int
    flags: int
    addr: int
    offset: int
    size: int
    link: int
    entsize: int


@dataclass(frozen=True)
class Symbol:
    """A sized symbol of an object or image: a function, a table, a variable."""

    name: str
    kind: str  # "text", "rodata", "data", "bss" or "other"
    size: int  # bytes
    binding: str  # "local", "global" or "weak"
    type: str  # "func" or "object"


def _read_sections(path: Path) -> tuple[bytes, list[_Section]]:
    raw = Path(path).read_bytes()
    if raw[:4] != b"\x7fELF":
        raise ValueError(f"{path}: not an ELF file")
    if raw[4] != 1 or raw[5] != 1:
        raise ValueError(f"{path}: not a 32-bit little-endian ELF (an ARM object is)")
    (e_shoff,) = struct.unpack_from("<I", raw, 0x20)
    e_shentsize, e_shnum, e_shstrndx = struct.unpack_from("<HHH", raw, 0x2E)
    heads = [struct.unpack_from("<10I", raw, e_shoff + i * e_shentsize) for i in range(e_shnum)]
    strtab = heads[e_shstrndx]
    names = raw[strtab[4]: strtab[4] + strtab[5]]

    def name_at(off: int) -> str:
        return names[off: names.index(b"\0", off)].decode()

    sections = [
        _Section(i, name_at(h[0]), h[1], h[2], h[3], h[4], h[5], h[6], h[9])
        for i, h in enumerate(heads)
    ]
    return raw, sections


def _kind(sec: _Section) -> str:
    if not sec.flags & SHF_ALLOC:
        return "none"
    if sec.type == SHT_ARM_EXIDX or sec.name.startswith(".ARM.ex"):
        return "other"
    if sec.flags & SHF_EXECINSTR:
        return "text"
    if sec.type == SHT_NOBITS:
        return "bss"
    if sec.flags & SHF_WRITE:
        return "data"
    return "rodata"


def object_sizes(obj_path: str | os.PathLike) -> dict[str, int]:
    """Bytes of code, constants and variables in one object file (or image).

    Parameters
    ----------
    obj_path : path
        An ARM ELF object, for example ``image.object_for("controller.c")``: the
        controller alone, without the harness.

    Returns
    -------
    dict
        ``text``, ``rodata``, ``data``, ``bss``, ``other`` (unwind tables) in bytes,
        and the derived ``flash`` (text + rodata + data + other: what is stored)
        and ``ram`` (data + bss: what is reserved in RAM). Sizes in an object are
        before linking (no alignment padding between sections, no library code).
    """
    _, sections = _read_sections(Path(obj_path))
    out = {"text": 0, "rodata": 0, "data": 0, "bss": 0, "other": 0}
    for sec in sections:
        kind = _kind(sec)
        if kind != "none":
            out[kind] += sec.size
    out["flash"] = out["text"] + out["rodata"] + out["data"] + out["other"]
    out["ram"] = out["data"] + out["bss"]
    return out


def image_sizes(elf_path: str | os.PathLike) -> dict[str, int]:
    """Per-section sizes of a linked image, plus flash and RAM totals (bytes).

    ``ram`` counts .data, .bss and the heap and stack reserves (``.heap``,
    ``.stack``), that is everything the linker script places in RAM.
    """
    _, sections = _read_sections(Path(elf_path))
    out: dict[str, int] = {}
    flash = ram = 0
    for sec in sections:
        kind = _kind(sec)
        if kind == "none" or sec.size == 0:
            continue
        out[sec.name] = sec.size
        if kind in ("text", "rodata", "other"):
            flash += sec.size
        elif kind == "data":
            flash += sec.size
            ram += sec.size
        else:
            ram += sec.size
    out["flash"] = flash
    out["ram"] = ram
    return out


def symbols(obj_path: str | os.PathLike) -> list[Symbol]:
    """Sized functions and data objects of an ELF file, largest first.

    Use it to tell the state of a controller (bss/data) from its const tables
    (rodata) and its code (text).
    """
    raw, sections = _read_sections(Path(obj_path))
    out: list[Symbol] = []
    for sec in sections:
        if sec.type != SHT_SYMTAB:
            continue
        strsec = sections[sec.link]
        strs = raw[strsec.offset: strsec.offset + strsec.size]
        for i in range(sec.size // 16):
            st_name, _value, st_size, st_info, _other, st_shndx = struct.unpack_from(
                "<IIIBBH", raw, sec.offset + 16 * i
            )
            stype, bind = st_info & 0xF, st_info >> 4
            if stype not in (1, 2) or st_size == 0 or not 0 < st_shndx < len(sections):
                continue
            name = strs[st_name: strs.index(b"\0", st_name)].decode()
            kind = _kind(sections[st_shndx])
            out.append(
                Symbol(
                    name=name,
                    kind=kind if kind != "none" else "other",
                    size=st_size,
                    binding={0: "local", 1: "global", 2: "weak"}.get(bind, str(bind)),
                    type="func" if stype == 2 else "object",
                )
            )
    out.sort(key=lambda s: (-s.size, s.name))
    return out


def stack_usage(su_file: str | os.PathLike, function: str) -> int:
    """Stack frame of one function, from GCC's ``-fstack-usage`` output (bytes).

    This is the function's own frame (saved registers, locals, spills), not its
    callees': add the callees' frames for a depth.

    Raises
    ------
    KeyError
        The function is not in the file (the message lists those that are).
    ValueError
        The frame is dynamic and unbounded (a VLA or alloca), so no number holds.
    """
    found: dict[str, tuple[int, str]] = {}
    for line in Path(su_file).read_text().splitlines():
        parts = line.split("\t")
        if len(parts) < 3:
            continue
        name = parts[0].rsplit(":", 1)[-1]
        found[name] = (int(parts[1]), parts[2].strip())
    if function not in found:
        raise KeyError(f"{function!r} not in {su_file}; functions: {', '.join(sorted(found))}")
    size, qualifier = found[function]
    if "dynamic" in qualifier and "bounded" not in qualifier:
        raise ValueError(f"{function}: stack frame is dynamic and unbounded ({qualifier})")
    return size


_FUNC_RE = re.compile(r"^[0-9a-f]+ <(.+)>:$")
_INSN_RE = re.compile(r"^\s*([0-9a-f]+):\s+(\S+)\s*(.*)$")
# The fused mnemonics, with an optional condition code (inside an IT block).
_FUSED_RE = re.compile(
    r"^(?:" + "|".join(FUSED_MNEMONICS) + r")(?:eq|ne|cs|hs|cc|lo|mi|pl|vs|vc|hi|ls|ge|lt|gt|le|al)?$"
)


def fma_instructions(obj_path: str | os.PathLike) -> list[str]:
    """Fused multiply-add instructions in an object (or image), as disassembled.

    Disassembles with ``arm-none-eabi-objdump -d`` and returns one line per
    ``vfma``, ``vfms``, ``vfnma`` or ``vfnms`` (any data type), as
    ``"<function>+0x<offset>: <mnemonic> <operands>"``. The chained (not fused)
    ``vmla``/``vmls`` round twice like a separate multiply and add, so they are
    not listed. An empty list means no fused multiply-add was emitted.
    """
    proc = run_tool([tool("objdump"), "-d", "--no-show-raw-insn", str(obj_path)],
                    what="objdump")
    out: list[str] = []
    func, base = "?", 0
    for line in proc.stdout.splitlines():
        m = _FUNC_RE.match(line)
        if m:
            func = m.group(1)
            base = int(line.split()[0], 16)
            continue
        m = _INSN_RE.match(line)
        if not m:
            continue
        mnemonic = m.group(2)
        if _FUSED_RE.match(mnemonic.split(".")[0]):
            offset = int(m.group(1), 16) - base
            out.append(f"{func}+{offset:#x}: {mnemonic} {m.group(3).strip()}".rstrip())
    return out
