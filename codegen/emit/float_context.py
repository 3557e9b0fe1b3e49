"""The render context of a float target (float32, float64): plain data only.

Every number the templates print is formatted here, by
:mod:`codegen.emit.literals`, from the design's :class:`~codegen.tables.ControllerTables`;
the templates substitute and loop. The context is written into the manifest.
"""

from __future__ import annotations

from codegen.version import __version__
from codegen.design import Design
from codegen.emit.ctext import comment_text, source_context, source_label
from codegen.emit.hardware import (GAIN_FIELD, ZERO_FIELD, actuator_doc, float_formula, hw_names, sensor_constant,
                                   period_integers, sensor_doc)
from codegen.emit.layout import (BUFFER_NOTE, SIZES, Field, check_shaper_fits, layout_context, order_fields,
                                 schedule_context, stage_taps, struct_size)
from codegen.emit.literals import c_real, round_to
from codegen.numeric import numeric_target
from codegen.reference.float_ref import section_form
from codegen.tables import EVENT_COUNTERS, STATUS_BITS, ControllerTables

__all__ = ["float_context", "sensor_fields", "status_fields", "events_context", "RUNTIME_VERSION"]

RUNTIME_VERSION = 4



def _flatten(rows):
    return [v for row in rows for v in row]


def _state_fields(tables: ControllerTables, ctype: str, names: dict) -> list[Field]:
    counter_t = "uint16_t" if tables.counter_bits == 16 else "uint32_t"
    position_t = "int32_t" if tables.counter_bits == 16 else "int64_t"
    mu, iu = names["measured_unit"], names["input_unit"]
    fields = [
        Field(ctype, "pre_z", 2 * len(tables.prefilter.sections),
              f"prefilter DF2T states {{z1, z2}} per section ({mu})", True),
        Field(ctype, "ctl_z", 2 * len(tables.controller_rest),
              f"controller DF2T states {{z1, z2}} per section ({iu})", True),
    ]
    if tables.anti_windup is not None:
        fields.append(Field(ctype, "ctl_w", 1, f"controller integrator state: the command before the limit ({iu})"))
    if tables.shaper is not None:
        fields += [
            Field(ctype, "shaper_buf", tables.shaper.memory_samples,
                  f"shaper delay lines, all stages ({mu}){BUFFER_NOTE[tables.shaper.layout]}", True),
            Field("uint16_t", "shaper_head", len(tables.shaper.stages), "newest sample of each delay line", True),
        ]
    fields += sensor_fields(tables, ctype, position_t, counter_t, mu)
    fields += [
        Field("uint16_t", "shaper_tick", 1, "control steps until the next shaper sample"),
        Field(ctype, "last_reference", 1, f"last valid reference ({mu})"),
        Field(ctype, "shaped", 1, f"shaper output, held between shaper samples ({mu})"),
        Field(ctype, names["command"], 1, f"command of the last step after saturation ({iu})"),
        Field("uint32_t", "status", 1, "CG_STATUS_* bits of the last step"),
        Field("bool", "shaper_enabled", 1, "drive the loop with the shaped reference"),
    ]
    if tables.shaper is not None and tables.shaper.schedule is not None:
        fields.append(Field("uint16_t", "shaper_point", 1, "grid point whose taps the scheduled shaper runs"))
    if tables.sign_bit:
        fields.append(Field("uint8_t", "direction", 1,
                            "PWM direction output of the last step: 1 for a negative command"))
    fields += status_fields(tables.shaper is not None, EVENT_COUNTERS)
    return order_fields(fields)


# The C spelling of a status bit in generated code: the plant-neutral aliases of cg_runtime.h
# (CG_STATUS_COMMAND_SATURATED, CG_STATUS_MEASURED_CLAMPED) rather than the pendulum's names.
_C_STATUS = {"FORCE_SATURATED": "COMMAND_SATURATED", "POSITION_CLAMPED": "MEASURED_CLAMPED"}


def status_fields(shaper: bool, counters: dict[str, str]) -> list[Field]:
    """The members the step keeps for a slower monitor: the shaper's settle count and one event
    counter per event bit (written by the step only; see the header's "Status and concurrency")."""
    fields = [Field("uint32_t", "shaper_settle", 1, "shaper samples the output still moves (SHAPER_TRANSIENT)")] \
        if shaper else []
    return fields + [Field("uint32_t", field, 1, f"steps with {_C_STATUS.get(bit, bit)} since init, modulo 2^32")
                     for bit, field in counters.items()]


def events_context(counters: dict[str, str], bits: dict[str, int]) -> dict:
    """The step's event counting: the mask of the counted bits and (macro, member) per bit."""
    mask = sum(bits[b] for b in counters)
    return {"mask": f"0x{mask:02X}u",
            "counters": [{"bit": f"CG_STATUS_{_C_STATUS.get(b, b)}", "field": f} for b, f in counters.items()]}


def sensor_fields(tables, value_t: str, position_t: str, counter_t: str, x0_what: str) -> list[Field]:
    """The state of the sensor block: the counter's last value, the unwrapped count, the declared position."""
    if tables.sensor_kind == "adc":
        return []
    fields = [Field(counter_t, "last_count", 1, "counter value at the last step")]
    if tables.sensor_kind == "encoder":
        fields = [Field(position_t, "position_counts", 1, "unwrapped encoder position since reset (counts)"),
                  *fields, Field(value_t, "x0", 1, f"position declared by reset ({x0_what})")]
    return fields


def _section_code(table: str, sections, steady, ctype: str) -> list[dict]:
    """The statements of each DF2T section with its coefficients read from ``table`` at constant
    indices (the compiler folds them), every zero-coefficient term left out
    (:func:`codegen.reference.float_ref.section_form`, which the Python reference follows)."""
    out = []
    for i, (sec, (_, k2)) in enumerate(zip(sections, steady)):
        coef = [round_to(c, ctype) for c in sec.as_tuple()]
        f = section_form(coef, round_to(k2, ctype))
        c = [f"{table}[{5 * i + j}u]" for j in range(5)]
        z0, z1 = f"z[{2 * i}u]", f"z[{2 * i + 1}u]"
        zero = c_real(0.0, ctype)
        y = f"{c[0]} * x + {z0}" if f.b0 else z0
        t0 = [t for t, on in ((f"{c[1]} * x", f.b1), (z1, f.second), (f"{c[3]} * y", f.a1)) if on]
        t1 = [t for t, on in ((f"{c[2]} * x", f.b2), (f"{c[4]} * y", f.a2)) if on]
        out.append({"index": i + 1, "order": 2 if f.second else 1, "y": y, "z0": z0, "z1": z1,
                    "z0_expr": " + ".join(t0) or zero, "z1_expr": (" + ".join(t1) or zero) if f.second else None})
    return out


def _dac_context(tables: ControllerTables, ctype: str) -> dict:
    """Whether the output code's upper range tests can trigger after the command clamp.

    ``v = u * codes_per_unit + zero_code_half`` is monotonic in ``u`` (each rounding is), so
    its extremes over the clamped range are its values at the range's ends, computed here in
    the target type; when both stay below ``max_code + 1`` the tests are left out. The
    ``!(v > 0)`` test stays: it also maps a NaN to code 0."""
    lim = round_to(tables.command_limit, ctype)
    lo = round_to(0.0, ctype) if tables.sign_bit else -lim
    cpu, zch = round_to(tables.codes_per_unit, ctype), round_to(tables.zero_code + 0.5, ctype)
    top = round_to(float(tables.max_code), ctype) + round_to(1.0, ctype)
    ends = [u * cpu + zch for u in (lo, lim)]
    return {"upper_unreachable": bool(max(ends) < top)}


UNROLL_MAX_TAPS = 32
"""A shaper stage with more taps runs the runtime's table-driven kernel instead of unrolled code:
GCC duplicates an unrolled stage's wrap paths (code quadratic in the taps: the exact-grid sparse
form's 81 taps took 27 KB of flash), and past a few dozen taps the loop's cost per tap is close."""


LOAD_OFFSET_BYTES = 1020
"""Largest immediate offset of a floating-point load on ARMv7-M (``vldr``: 0 to 1020 bytes in
words): taps of a mirrored stage within this of one base pointer cost one load each."""


def _tap_bases(taps: list[dict], word_bytes: int) -> list[dict]:
    """The base pointers of a mirrored stage: its delayed taps (in ``line[head + wrap]``) grouped
    so that each group lies within :data:`LOAD_OFFSET_BYTES` of its base, the smallest ``wrap``
    of the group (or ``head`` itself, index 0, for the group within reach of it); sets ``base``
    (the pointer's name) and ``off`` (elements past it) on each tap.

    A hand-writer's "paired taps": GCC forms every ``line + head + constant`` address on its
    own (two additions per tap), but reads taps near one pointer with immediate offsets."""
    span = LOAD_OFFSET_BYTES // word_bytes
    bases: list[dict] = []
    for t in sorted((t for t in taps if t["delay"] != 0), key=lambda t: t["wrap"]):
        if not bases or t["wrap"] - bases[-1]["index"] > span:
            # taps within reach of line + head itself read from it (the address the input was stored at)
            bases.append({"name": f"q{len(bases)}", "index": 0 if t["wrap"] <= span else t["wrap"]})
        t["base"], t["off"] = bases[-1]["name"], t["wrap"] - bases[-1]["index"]
    return bases


def _shaper_context(design: Design, tables: ControllerTables, ctype: str) -> dict | None:
    sh = tables.shaper
    if sh is None:
        return None
    check_shaper_fits(design, sh, tables.period_s)
    stages: list[dict] = []
    delays: list[int] = []
    amps: list[str] = []
    buf = 0
    lay = layout_context(sh)
    sched = sh.schedule
    for st in sh.stages if sched is None else [st for pt in sched.points for st in pt]:
        if sched is not None and len(stages) % len(sh.stages) == 0:
            buf = 0         # every point's stages run on the same delay lines
        taps = stage_taps(len(delays), st.delays, st.length)
        bases = _tap_bases(taps, SIZES[ctype]) if lay["mirrored"] else []
        stages.append({"tap_offset": len(delays), "n_taps": len(st.delays), "buf_offset": buf, "length": st.length,
                       "taps": taps, "bases": bases, "unrolled": len(st.delays) <= UNROLL_MAX_TAPS})
        delays.extend(int(d) for d in st.delays)
        amps.extend(c_real(a, ctype, "shaper tap amplitude") for a in st.amplitudes)
        buf += lay["copies"] * st.length
    rows = [", ".join(amps[i:i + 4]) + ("," if i + 4 < len(amps) else "") for i in range(0, len(amps), 4)]
    period_ms = tables.period_s * sh.decimation * 1e3
    n_stages = len(sh.stages)
    summary = (f"{sh.structure}, {n_stages} stage(s), {len(delays)} taps, a sample every "
               f"{sh.decimation} control period(s) ({period_ms:g} ms), {buf} samples of delay line{lay['note']}")
    ctx = {"structure": sh.structure, "decimation": sh.decimation, "stages": stages[:n_stages], "table_stages": stages,
           "n_stages": n_stages, "delays": delays,
           **{k: lay[k] for k in ("layout", "mirrored", "kernel", "fill")}, "amps": amps, "amp_rows": rows,
           "summary": summary, "taps": len(delays), "buffer_samples": buf, "span": sh.span_samples,
           "scheduled": sched is not None, "stage_table": "shaper_stages"}
    if sched is not None:
        ctx.update(schedule_context(sh, n_stages, {"taps": len(delays), "buffer": buf, "period_ms": period_ms}))
        ctx["kernel"] = "cg_shaper_step_delta"
    return ctx


ANTI_WINDUP_RUNTIME_VERSION = 1
_AW_MACROS = {"clamp": "CG_AW_CLAMP", "back_calculation": "CG_AW_BACK_CALCULATION"}


def anti_windup_text(aw) -> str:
    """One phrase naming the anti-windup and its numbers (header and table comments)."""
    if aw.mode == "clamp":
        return f"conditional integration, state clamped to +-{aw.state_limit:g}"
    return f"back-calculation, gain {aw.gain:g} per sample"


def _aw_context(tables: ControllerTables, ctype: str, sfx: str) -> dict | None:
    aw = tables.anti_windup
    if aw is None:
        return None
    lit = lambda v: c_real(v, ctype, "controller.anti_windup")  # noqa: E731
    text = anti_windup_text(aw)
    doc = (f" *      G's integrator is its last section, run with the anti-windup ({text}):\n"
           f" *      u = w + v (v the output of the other sections), u_sat = u clipped, then the state w\n"
           f" *      is updated as cg_integrator_step_{sfx} documents (cg_runtime.h); u_sat is returned.")
    return {"mode": _AW_MACROS[aw.mode], "text": text, "runtime_version": ANTI_WINDUP_RUNTIME_VERSION,
            "limits": [lit(-aw.limit), lit(aw.limit), lit(-aw.state_limit), lit(aw.state_limit), lit(aw.gain)],
            "doc": doc}


def float_context(design: Design, tables: ControllerTables, target: str) -> dict:
    """Everything the float templates render, as strings, ints and lists."""
    spec = numeric_target(target, "target", family="float")
    ctype, sfx = spec.c_type, spec.suffix
    prefix = design.name
    lit = lambda v, field: c_real(v, ctype, field)  # noqa: E731
    shaper = _shaper_context(design, tables, ctype)
    aw = _aw_context(tables, ctype, sfx)
    names = hw_names(design, tables)
    mu, iu = names["measured_unit"], names["input_unit"]
    fields = _state_fields(tables, ctype, names)
    state_bytes = struct_size(fields)
    # (C name, value, comment, the design-file field it comes from)
    constants = [sensor_constant(tables, mu)]
    if tables.sensor_kind == "adc":
        constants.append(("units_at_code0", tables.units_at_code0, f"{mu} at ADC code 0", "sensor.offset"))
    constants += [
        ("ref_lo", tables.reference_range[0], f"reference range, {mu}", "limits.reference_range"),
        ("ref_hi", tables.reference_range[1], f"reference range, {mu}", "limits.reference_range"),
        ("measured_lo", tables.measured_range[0], f"measured range, {mu}", "limits.measured_range"),
        ("measured_hi", tables.measured_range[1], f"measured range, {mu}", "limits.measured_range"),
        ("command_lo", -tables.command_limit, f"command saturation, {iu}", "actuator.limit"),
        ("command_hi", tables.command_limit, f"command saturation, {iu}", "actuator.limit"),
        ("codes_per_unit", tables.codes_per_unit, f"output codes per {iu}", GAIN_FIELD[names["actuator"]]),
        ("zero_code_half", tables.zero_code + 0.5, f"output code of 0 {iu}, plus 1/2 for rounding",
         ZERO_FIELD[names["actuator"]]),
        ("pre_dc", tables.prefilter_dc, "prefilter DC gain", "prefilter"),
    ]
    if shaper is not None:
        shaper_doc = (f" *   3. shaper ({shaper['summary']}): every {shaper['decimation']} step(s) the\n"
                      f" *      reference enters the delay line(s) and the tap sum is formed; the output is held\n"
                      f" *      in between and replaces the reference while the shaper is enabled (SHAPER_ON).")
    else:
        shaper_doc = " *   3. (this design has no input shaper)"
    files = {"h": f"{prefix}_{sfx}.h", "c": f"{prefix}_{sfx}.c"}
    c_files = [files["c"], "cg_encoder.c", spec.runtime]
    return {
        **source_context(design, target),
        "prefix": prefix, "sfx": sfx, "ctype": ctype, "target": target, "ieee": spec.ieee,
        "macro": f"{prefix}_{sfx}".upper(), "guard": f"{prefix}_{sfx}_H".upper(),
        "file_h": files["h"], "file_c": files["c"], "c_files": c_files,
        "runtime_files": ["cg_runtime.h", "cg_float_inline.inc", "cg_encoder_inline.inc", "cg_encoder.c",
                          "cg_misra_deviations.toml", spec.runtime, "cg_float_kernels.inc"],
        "description": comment_text(design.description) or design.name,
        "generator_version": __version__, "design_source": comment_text(source_label(design.source)),
        "design_sha256": design.sha256,
        "runtime_version": RUNTIME_VERSION,
        "state_tag": f"{prefix}_state_{sfx}", "state_type": f"{prefix}_state_{sfx}_t",
        "fields": [f.to_dict() for f in fields], "state_bytes": state_bytes,
        **names,
        "counter_bits": tables.counter_bits,
        "counter_type": "uint16_t" if tables.counter_bits == 16 else "uint32_t",
        "counter_mask": "0xFFFFu" if tables.counter_bits == 16 else "0xFFFFFFFFu",
        "position_type": "int32_t" if tables.counter_bits == 16 else "int64_t",
        "encoder_fn": "cg_encoder16_update" if tables.counter_bits == 16 else "cg_encoder32_update",
        "delta_fn": "cg_encoder16_delta" if tables.counter_bits == 16 else "cg_encoder32_delta",
        "delta_type": "int32_t" if tables.counter_bits == 16 else "int64_t",
        "pre_sections": len(tables.prefilter.sections), "ctl_sections": len(tables.controller_rest),
        "pre_coeffs": [lit(v, "prefilter") for v in _flatten(s.as_tuple() for s in tables.prefilter.sections)],
        "ctl_coeffs": [lit(v, "controller") for v in _flatten(s.as_tuple() for s in tables.controller_rest)],
        "pre_steady": [lit(v, "prefilter") for v in _flatten(tables.prefilter_steady)],
        "ctl_steady": [lit(v, "controller")
                       for v in _flatten(tables.controller_steady[:len(tables.controller_rest)])],
        "aw": aw,
        "pre_code": _section_code("pre_coeffs", tables.prefilter.sections, tables.prefilter_steady, ctype),
        "ctl_code": _section_code("ctl_coeffs", tables.controller_rest,
                                  tables.controller_steady[:len(tables.controller_rest)], ctype),
        "dac": _dac_context(tables, ctype),
        "events": events_context(EVENT_COUNTERS, STATUS_BITS),
        "constants": [{"ctype": ctype, "name": n, "value": lit(v, f), "comment": c} for n, v, c, f in constants],
        "zero": lit(0.0, "constant"), "max_code": tables.max_code, "adc_max_code": tables.adc_max_code,
        "shaper": shaper, "shaper_doc": shaper_doc, "shaper_default": "true" if shaper else "false",
        "shaper_scheduled": bool(shaper and shaper["scheduled"]),
        "period": period_integers(tables.period_s),
        "period_literal": c_real(tables.period_s, "double", "sampling.control_period_s"),
        "period_text": f"{tables.period_s * 1e3:g} ms",
        "ref_lo_text": f"{tables.reference_range[0]:g}", "ref_hi_text": f"{tables.reference_range[1]:g}",
        "flim_text": f"{tables.command_limit:g}",
        "sensor_doc": sensor_doc(design, tables, names, float_formula(tables, mu, f"{tables.units_per_count:g}",
                                                                      f"{tables.units_at_code0:g}")),
        "actuator_doc": actuator_doc(design, tables, names, lit(tables.codes_per_unit, "actuator"),
                                     lit(tables.zero_code + 0.5, "actuator")),
        "required_flags": ["-ffp-contract=off", "-fno-fast-math"],
        "const_table_bytes": _const_table_bytes(tables, ctype, shaper, len(constants)),
    }


def _const_table_bytes(tables: ControllerTables, ctype: str, shaper: dict | None, n_scalars: int) -> int:
    """Bytes of the const objects the generated .c defines (an upper bound of its .rodata:
    the compiler may fold the scalar constants into instructions)."""
    r = SIZES[ctype]
    sections = len(tables.prefilter.sections) + len(tables.controller_rest)
    total = (5 * sections + 2 * sections + n_scalars) * r
    if tables.anti_windup is not None:
        total += 5 * r
    if shaper is not None:
        total += 8 * len(shaper["table_stages"]) + 2 * shaper["taps"] + r * shaper["taps"]
    return total
