"""The files of the Linux real-time target: ``OUT/<design>/<target>-daq-linux/``.

Beside the controller's own files (:func:`codegen.emit.render.generate`): the hand-written loop
runtime (``templates/daq/cg_daq.h``, ``cg_daq.c``) and its two backends (``cg_daq_sim.c``,
``cg_daq_comedi.c``), the generated ``<design>_daq.c`` that binds the controller to the loop with
the design's period, priority, counter limits and comedi channels, the flat C ABI of the
controller for a shared library (``<prefix>_<sfx>_abi.h`` / ``.c``: LabVIEW's Call Library
Function Node, Python ctypes), and a Makefile.
"""

from __future__ import annotations

import math
import re

from codegen.design import Design
from codegen.design.daq_section import DEVICE_PATTERN
from codegen.emit.render import render_context, template_env
from codegen.errors import BuildError
from codegen.numeric import FLOAT_TARGET_NAMES, numeric_target
from codegen.resources import templates_dir
from codegen.tables import controller_tables

__all__ = ["DAQ_TARGETS", "DAQ_RUNTIME", "daq_context", "daq_files", "max_counts_per_period", "check_daq_target"]

DAQ_TARGETS = FLOAT_TARGET_NAMES     # a target computer has an FPU: the float targets
DAQ_RUNTIME = ("cg_daq.h", "cg_daq.c", "cg_daq_sim.c", "cg_daq_comedi.c")


def check_daq_target(target: str) -> None:
    """The DAQ target runs the float controllers: its references arrive in measured units."""
    if target not in DAQ_TARGETS:
        raise BuildError(f"target: got {target!r}, expected one of {', '.join(DAQ_TARGETS)} for the Linux DAQ target "
                         "(a target computer has a floating-point unit; the loop's reference is in measured units)")


def max_counts_per_period(design: Design) -> int:
    """The largest counter change one period can physically bring (counts; the jump check's limit).

    ``[daq] max_speed`` (measured units per second) times the period over the measured units per
    count, rounded up. Default: the whole measured range in one period for a position encoder, the
    largest speed of the measured range for an ``encoder_speed`` sensor. Capped at half the
    counter's modulus (beyond it the unwrap cannot tell the direction). 0 for an ADC sensor.
    """
    sen = design.sensor
    if sen.kind == "adc":
        return 0
    T = design.sampling.control_period_s
    lo, hi = design.limits.measured_range
    speed = design.daq.max_speed
    if speed is None:
        speed = (hi - lo) / T if sen.kind == "encoder" else max(abs(lo), abs(hi))
    counts = math.ceil(speed * T / sen.units_per_count)
    return int(min(max(counts, 1), (1 << (sen.counter_bits - 1)) - 1))


def _path_literal(path: str) -> str:
    if re.fullmatch(DEVICE_PATTERN, path) is None:       # the schema checked it; the net under the C text
        raise BuildError(f"daq.comedi.device: got {path!r}, expected an absolute device path of letters, digits and "
                         "_ . / - (no ..)")
    return f'"{path}"'


def _triple(ch) -> list[int]:
    return [-1, 0, 0] if ch is None else [ch.subdevice, ch.channel, ch.range]


def daq_context(design: Design, target: str, ctx: dict | None = None) -> dict:
    """The plain data the DAQ templates render (on top of the controller's context)."""
    check_daq_target(target)
    t = numeric_target(target, "target")
    tables = controller_tables(design)
    ctx = dict(ctx or render_context(design, t.name, tables))
    daq = design.daq
    adc = design.sensor.kind == "adc"
    comedi = daq.comedi
    sensor = comedi.analog_in if adc else comedi.counter
    act = design.actuator
    prefix, sfx = ctx["prefix"], ctx["sfx"]
    abi = f"{prefix}_{sfx}"
    return {
        **ctx,
        "daq_file_c": f"{prefix}_daq.c",
        "abi_h": f"{abi}_abi.h", "abi_c": f"{abi}_abi.c", "abi": abi, "abi_macro": abi.upper(),
        "library": f"lib{abi}.so", "program_sim": f"{prefix}_daq_sim", "program_comedi": f"{prefix}_daq_comedi",
        "daq_priority": daq.priority, "daq_cpu": daq.cpu,
        "daq_counter_bits": 0 if adc else design.sensor.counter_bits,
        "daq_max_counts": max_counts_per_period(design),
        "daq_zero_code": act.zero_code, "daq_max_code": act.max_code,
        "daq_device": _path_literal(comedi.device),
        "daq_sensor": _triple(sensor), "daq_sensor_is_adc": 1 if adc else 0,
        "daq_analog_in": [-1, 0, 0] if adc else _triple(comedi.analog_in),
        "daq_analog_out": _triple(comedi.analog_out),
        "daq_comedi": act.kind == "dac" and (not adc or comedi.analog_in is not None),
        "direction_expr": "(uint32_t)state.direction" if ctx.get("sign_bit") else "0u",
    }


def daq_files(design: Design, target: str, controller_files: dict[str, bytes],
              ctx: dict | None = None) -> dict[str, bytes]:
    """Every file of the DAQ folder: the controller's, the loop's runtime, the glue, the ABI, the Makefile."""
    c = daq_context(design, target, ctx)
    env = template_env()
    text = {
        c["daq_file_c"]: env.get_template("daq/daq_main.c.j2").render(c),
        c["abi_h"]: env.get_template("daq/abi.h.j2").render(c),
        c["abi_c"]: env.get_template("daq/abi.c.j2").render(c),
        "Makefile": env.get_template("daq/Makefile.j2").render(c),
    }
    folder = templates_dir() / "daq"
    for name in DAQ_RUNTIME:
        text[name] = (folder / name).read_text()
    return {**controller_files, **{k: v.encode() for k, v in text.items()}}
