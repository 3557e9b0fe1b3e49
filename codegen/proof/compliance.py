"""The compliance sheet of a generated folder: what the firmware costs on each part, measured.

:func:`compliance_sheet` measures the generated controller of a design on every emulated
Cortex-M part of its target, at each optimization level asked: instructions per control step
(QEMU ``-icount`` between the call and the return of ``step``, averaged over a recorded
closed-loop run of the Python reference: a shaped square wave), stack of ``step`` with its
callees, flash and const of the controller's objects, RAM (the caller's state plus static
data); and, where cppcheck runs, the MISRA C:2012 required-rule findings outside the shipped
deviation record. The sheet is plain data (ints, floats rounded to 0.1, strings):
``codegen build --measure`` writes it into ``manifest.json`` and the header's comment, and
the same toolchain gives the same sheet byte for byte (QEMU counts instructions
deterministically; the compiler's version line is part of the sheet).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from codegen.design import Design
from codegen.errors import BuildError, ToolchainError
from codegen.numeric import numeric_target

__all__ = ["compliance_sheet", "check_sheet_parts", "misra_checker", "SHEET_STEPS", "SHEET_VERSION"]

SHEET_VERSION = 1
SHEET_STEPS = 5000
"""Control steps of the measurement trace (the benchmark's: 5 s of a shaped square wave at 1 kHz)."""


def check_sheet_parts(sheet: dict, target: str) -> None:
    """Raise :class:`BuildError` unless every part of ``sheet`` (shape-checked by
    :func:`codegen.emit.compliance.check_sheet`) is a part of ``target``, or the roomier stand-in
    that runs one of them for a state of the sheet's RAM (:func:`codegen.targets.part_with_room`)."""
    from codegen.targets.machines import part_with_room

    for i, p in enumerate(sheet["parts"]):
        allowed = sorted({part_with_room(m, p["ram_bytes"]) for m in numeric_target(target, "target").parts})
        if p["part"] not in allowed:
            raise BuildError(f"compliance.parts[{i}].part: got {p['part']!r}, expected one of {', '.join(allowed)}")


def misra_checker() -> str | None:
    """The MISRA checker's name and version as a sheet records it, or None when cppcheck does not run."""
    from codegen.targets.misra import misra_available
    from codegen.targets.toolchain import run_tool

    if not misra_available()[0]:
        return None
    return f"{run_tool(['cppcheck', '--version']).stdout.strip()} MISRA addon"


def _misra(design: Design, target: str, files: dict[str, bytes], tmp: Path) -> dict:
    from codegen.emit.render import render_context
    from codegen.emit.writer import write_tree
    from codegen.targets.misra import DEVIATIONS_FILE, load_deviations, misra_available, misra_findings, unexplained

    ok, why = misra_available()
    if not ok:
        return {"checked": False, "reason": why}
    folder = tmp / "misra"
    write_tree(folder, files)
    findings = misra_findings(folder, render_context(design, target)["c_files"])
    record = load_deviations(files[DEVIATIONS_FILE].decode())
    required = [f for f in findings if f.required]
    return {"checked": True, "checker": misra_checker(), "record": DEVIATIONS_FILE,
            "required_findings": len(required), "outside_record": len(unexplained(findings, record)),
            "rules_deviated": sorted({d.rule for d in record})}


def compliance_sheet(design: Design, target: str, *, opts: tuple[str, ...] = ("-O2", "-Os"),
                     steps: int = SHEET_STEPS) -> dict:
    """Measure the generated C of ``design`` on every Cortex-M part of ``target``.

    Parameters
    ----------
    design : Design
    target : {"float32", "float64", "q31", "q15"}
    opts : tuple of str
        Optimization levels of the images (each ``-O2`` or ``-Os``).
    steps : int
        Control steps of the measurement trace (100 to 200,000).

    Returns
    -------
    dict
        ``{"version", "code_sha256" (:func:`codegen.emit.compliance.code_digest` of the files
        measured), "method", "steps", "toolchain": {gcc, binutils, qemu}, "parts": [{part, opt,
        instructions_per_step, instructions_min, instructions_max, stack_bytes, flash_bytes,
        const_bytes, ram_bytes}], "misra": {...}}``.

    Raises
    ------
    ToolchainError
        When the ARM toolchain or QEMU is missing (the message names the Debian packages).

    ``opts`` and ``steps`` are checked by the caller (:func:`codegen.api.measure` names them).
    """
    from codegen import targets
    from codegen.emit.compliance import code_digest
    from codegen.emit.render import generate
    from codegen.proof.cortex_m import measure_figures, measurement_trace, ram_bytes, record_trace

    t = numeric_target(target, "target")
    ok, why = targets.toolchain_available()
    if not ok:
        raise ToolchainError(f"measure: {why}")
    # The run holds `steps` steps and a margin; its first steps do not depend on its length (the square
    # wave's period is the design's simulation.square_period_s).
    duration = steps * design.sampling.control_period_s + 1.0
    trace = measurement_trace(record_trace(design, t.name, duration_s=duration, only=("square shaped",)), steps=steps)
    parts = []
    with tempfile.TemporaryDirectory(prefix="codegen-sheet-") as tmp:
        for machine in t.parts:
            for opt in opts:
                f = measure_figures(design, t.name, machine, opt, trace, Path(tmp) / f"{machine}{opt}")
                parts.append({"part": f.machine, "opt": opt, "instructions_per_step": round(f.instructions_per_step, 1),
                              "instructions_min": f.instructions_min, "instructions_max": f.instructions_max,
                              "stack_bytes": f.stack_bytes, "flash_bytes": f.flash_bytes,
                              "const_bytes": f.const_bytes, "ram_bytes": ram_bytes(f)})
        files = generate(design, t.name)          # what is measured: checked by MISRA and digested once
        misra = _misra(design, t.name, files, Path(tmp))
    v = targets.versions()
    return {"version": SHEET_VERSION, "code_sha256": code_digest(files),
            "method": ("QEMU -icount: instructions executed from the call of step to its return (not cycles), "
                       f"mean over {trace.steps} steps of a recorded closed-loop run (a shaped square wave)"),
            "steps": trace.steps, "toolchain": {k: v[k] for k in ("gcc", "binutils", "qemu")},
            "parts": parts, "misra": misra}
