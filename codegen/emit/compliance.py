"""The header's footprint paragraph, and the compliance sheet in it when the build measured one.

The sheet (:func:`codegen.proof.compliance.compliance_sheet`: plain data) is checked here
field by field before any of it reaches the C comment: only known keys, integers, reals and
the toolchain's version lines (escaped as comment text) are printed.
"""

from __future__ import annotations

import hashlib
import math
import re

from codegen.emit.ctext import comment_text
from codegen.errors import BuildError

__all__ = ["compliance_doc", "check_sheet", "code_digest", "SHEET_OPTS", "SHEET_STEPS_RANGE"]

SHEET_OPTS = ("-O2", "-Os")
"""The optimization levels a sheet measures."""
SHEET_STEPS_RANGE = (100, 200_000)
"""Control steps of a sheet's measurement trace, least and most."""
_DIGEST_SKIP = ("manifest.json", "codegen-manifest.sha256")
_PART_NAME = re.compile(r"[a-z0-9][a-z0-9-]{0,15}")


def code_digest(files: dict[str, bytes]) -> str:
    """SHA-256 over the (name, SHA-256) of every file of an unmeasured build but the manifests: what a
    sheet was measured on (the header's sheet comment changes no code, so the unmeasured files are it)."""
    h = hashlib.sha256()
    for name in sorted(n for n in files if n not in _DIGEST_SKIP):
        h.update(f"{hashlib.sha256(files[name]).hexdigest()}  {name}\n".encode())
    return h.hexdigest()

_PART_KEYS = ("part", "opt", "instructions_per_step", "instructions_min", "instructions_max", "stack_bytes",
              "flash_bytes", "const_bytes", "ram_bytes")


def _bad(path: str, value, expected: str) -> BuildError:
    field = f"compliance.{path}" if path else "compliance"
    return BuildError(f"{field}: got {value!r}, expected {expected}")


def _count(v, path: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < 1 << 32:
        raise _bad(path, v, "an integer from 0 to 2^32 - 1")
    return v


def check_sheet(sheet: dict, ctx: dict | None = None) -> dict:
    """``sheet`` if it has the compliance sheet's shape (a committed manifest's is data from a file).

    With ``ctx`` (the render context of the build the sheet is for), also that its RAM is that
    build's state. Part names are checked for their spelling here; that they are the target's
    parts is :func:`codegen.proof.compliance.check_sheet_parts` (the part table is a layer up)."""
    if not isinstance(sheet, dict):
        raise _bad("", sheet, "a table with version = 1")
    if sheet.get("version") != 1:
        raise _bad("version", sheet.get("version"), "1")
    parts = sheet.get("parts")
    if not isinstance(parts, list) or not parts:
        raise _bad("parts", parts, "a non-empty list of measured parts")
    for i, p in enumerate(parts):
        if not isinstance(p, dict) or sorted(p) != sorted(_PART_KEYS):
            raise _bad(f"parts[{i}]", p, f"a table of {', '.join(_PART_KEYS)}")
        if not isinstance(p["part"], str) or not _PART_NAME.fullmatch(p["part"]):
            raise _bad(f"parts[{i}].part", p["part"], "a part name (lower-case letters, digits and -, at most 16)")
        if p["opt"] not in SHEET_OPTS:
            raise _bad(f"parts[{i}].opt", p["opt"], f"one of {', '.join(SHEET_OPTS)}")
        x = p["instructions_per_step"]
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or x < 0:
            raise _bad(f"parts[{i}].instructions_per_step", x, "a finite number >= 0")
        for k in _PART_KEYS[3:]:
            _count(p[k], f"parts[{i}].{k}")
        if ctx is not None and p["ram_bytes"] != ctx["state_bytes"]:
            raise _bad(f"parts[{i}].ram_bytes", p["ram_bytes"], f"{ctx['state_bytes']}, this build's state (B)")
    steps = sheet.get("steps")
    lo, hi = SHEET_STEPS_RANGE
    if isinstance(steps, bool) or not isinstance(steps, int) or not lo <= steps <= hi:
        raise _bad("steps", steps, f"an integer from {lo} to {hi} (control steps)")
    digest = sheet.get("code_sha256")
    if not isinstance(digest, str) or len(digest) != 64 or any(c not in "0123456789abcdef" for c in digest):
        raise _bad("code_sha256", digest, "the SHA-256 (64 hex digits) of the files measured")
    tc = sheet.get("toolchain")
    if not isinstance(tc, dict) or not all(isinstance(tc.get(k), str) for k in ("gcc", "binutils", "qemu")):
        raise _bad("toolchain", tc, "a table of gcc, binutils and qemu version lines")
    m = sheet.get("misra")
    if not isinstance(m, dict) or not isinstance(m.get("checked"), bool):
        raise _bad("misra", m, "a table with checked = true or false")
    if m["checked"]:
        for k in ("required_findings", "outside_record"):
            _count(m.get(k), f"misra.{k}")
        if not isinstance(m.get("checker"), str) or not isinstance(m.get("rules_deviated"), list):
            raise _bad("misra", m, "a table of checker, required_findings, outside_record and rules_deviated")
    return sheet


def compliance_doc(ctx: dict, sheet: dict | None) -> str:
    """The header's comment lines on RAM, flash, stack and cost; the measured sheet if there is one."""
    lines = [" *", f" * Footprint: the state ({ctx['state_type']}, the caller's) is {ctx['state_bytes']} B of RAM; the",
             f" * const tables of {ctx['file_c']} are at most {ctx['const_table_bytes']} B; no heap, no static data."]
    if sheet is None:
        lines += [" * Instructions per step, stack, flash and MISRA findings per Cortex-M part are not in this",
                  " * build: `codegen build --measure` writes them here and into manifest.json."]
        return "\n".join(lines)
    check_sheet(sheet)
    tc = sheet["toolchain"]
    lines += [f" * Compliance sheet (`codegen build --measure`): {sheet['steps']} steps of a recorded closed-loop run",
              " * (a shaped square wave) on each part; QEMU -icount counts the instructions from the call of",
              " * step to its return (not cycles). Flash and const: the controller's objects (this source and",
              " * the runtime, before the linker drops unused functions); RAM: the state.",
              f" *   compiler: {comment_text(tc['gcc'])}",
              f" *   emulator: {comment_text(tc['qemu'])}",
              " *   part  opt  instr/step mean (min-max)  stack B (step)  flash B  const B  RAM B"]
    for p in sheet["parts"]:
        cost = f"{p['instructions_per_step']:.1f} ({p['instructions_min']}-{p['instructions_max']})"
        lines.append(f" *   {p['part']:<5} {p['opt']:<4} {cost:<26} {p['stack_bytes']:<15} {p['flash_bytes']:<8} "
                     f"{p['const_bytes']:<8} {p['ram_bytes']}".rstrip())
    m = sheet["misra"]
    if m["checked"]:
        rules = ", ".join(comment_text(str(r)) for r in m["rules_deviated"]) or "none"
        lines.append(f" * MISRA C:2012 ({comment_text(m['checker'])}): required-rule findings "
                     f"{m['required_findings']}, outside the")
        lines.append(f" * deviation record cg_misra_deviations.toml {m['outside_record']} (rules deviated: {rules}).")
    else:
        lines.append(f" * MISRA C:2012: not checked by this build ({comment_text(str(m.get('reason', '')))}).")
    return "\n".join(lines)
