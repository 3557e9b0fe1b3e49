"""Cost of a control step of the generated C on the host, against the paper's dense shaper.

The inputs are those the controller saw in a recorded closed-loop run (the
operator trace, shaped: :func:`codegen.proof.cortex_m.record_trace`), in
the target's own type. Everything is timed inside C (clock_gettime around
passes over the trace, best of five) in one process, so the figures are
ratios measured in the same run:

* ``generated``: the generated ``<prefix>_step`` with the shaper enabled, for the
  design's structure (cascade of per-mode stages, or sparse convolved taps);
* ``dense``: the same step with the shaper replaced by the paper's LabVIEW
  approach (``templates/targets/dense_baseline*.c.j2``, the file the Cortex-M
  figures use too): a shift register as long as the shaper's span, shifted every
  shaper sample, and a multiply-add over every register (zeros included), at the
  same shaper period.

Used by ``benchmarks/bench_codegen.py`` and the
report's firmware section.
"""

from __future__ import annotations

import numpy as np

from codegen.emit.layout import SIZES
from codegen.emit.render import generate, render_context
from codegen.numeric import numeric_target
from codegen.tables import controller_tables
from codegen.proof.cortex_m import STEP, adapter_files, dense_taps, measurement_trace, record_trace
from codegen.proof.cmodule import load_generated

__all__ = ["host_step_cost"]

_CDEF = """
double bench_generated(const {ref} *ref, const uint32_t *counts, uint32_t len, uint32_t passes);
double bench_dense(const {ref} *ref, const uint32_t *counts, uint32_t len, uint32_t passes);
double bench_generated_shaper(const {ref} *ref, uint32_t len, uint32_t passes);
double bench_dense_shaper(const {ref} *ref, uint32_t len, uint32_t passes);
"""

_C = """
#include <time.h>

{ref} dense_shaper({ref} x);
uint32_t dense_step({state} *s, {ref} reference, uint32_t encoder_count);

static double now_ns(void)
{{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}}

static volatile uint32_t sink;
static volatile {ref} rsink;
static {state} state;

/* Best of five timings (ns per step) of `passes` passes over the trace. */
#define BEST_OF_FIVE(BODY)                                             \\
    double best = 1e300;                                               \\
    for (int rep = 0; rep < 5; ++rep) {{                                \\
        {prefix}_init_{sfx}(&state);                                   \\
        {prefix}_reset_{sfx}(&state, ref[0], {first_count});            \\
        const double t0 = now_ns();                                    \\
        for (uint32_t p = 0; p < passes; ++p) {{                        \\
            for (uint32_t i = 0; i < len; ++i) {{                       \\
                BODY;                                                  \\
            }}                                                          \\
        }}                                                              \\
        const double dt = (now_ns() - t0) / ((double)len * passes);    \\
        if (dt < best) best = dt;                                      \\
    }}                                                                  \\
    return best

double bench_generated(const {ref} *ref, const uint32_t *counts, uint32_t len, uint32_t passes)
{{ BEST_OF_FIVE(sink = {prefix}_step_{sfx}(&state, ref[i], counts[i])); }}

double bench_dense(const {ref} *ref, const uint32_t *counts, uint32_t len, uint32_t passes)
{{ BEST_OF_FIVE(sink = dense_step(&state, ref[i], counts[i])); }}

double bench_generated_shaper(const {ref} *ref, uint32_t len, uint32_t passes)
{{ BEST_OF_FIVE(rsink = {prefix}_shaper_step_{sfx}(&state, ref[i])); }}

double bench_dense_shaper(const {ref} *ref, uint32_t len, uint32_t passes)
{{ BEST_OF_FIVE(rsink = dense_shaper(ref[i])); }}
"""

_NUMPY = {"float": np.float32, "double": np.float64, "int32_t": np.int32, "int16_t": np.int16}


def host_step_cost(design, target: str, steps: int = 1_000_000, trace_steps: int = 30_000) -> dict:
    """ns per control step of the generated C and of the dense baseline, timed inside C.

    Parameters
    ----------
    design : Design
        With a shaper.
    target : {"float32", "float64", "q31", "q15"}
    steps : int
        Steps per timing (whole passes over the trace, at least one).
    trace_steps : int
        Length of the recorded trace (control steps).
    """
    t = numeric_target(target, "target")
    tables = controller_tables(design)
    ctx = render_context(design, target, tables)
    ref_t = t.c_type
    run = "operator shaped"
    trace = measurement_trace(record_trace(design, target, trace_steps * design.sampling.control_period_s + 1.0,
                                           only=(run,)), run=run, steps=trace_steps)
    body = [(c, r) for k, c, r in trace.records if k == STEP]
    counts = np.ascontiguousarray([c for c, _ in body], dtype=np.uint32)
    refs = np.ascontiguousarray([r for _, r in body], dtype=_NUMPY[ref_t])
    files = generate(design, target, tables)
    dense_c = adapter_files(design, target, variant="dense", tables=tables)["dense_baseline.c"]
    files["dense_baseline.c"] = dense_c.encode()
    ctx = dict(ctx, c_files=[*ctx["c_files"], "dense_baseline.c"])
    src = _C.format(ref=ref_t, state=ctx["state_type"], prefix=ctx["prefix"], sfx=ctx["sfx"],
                    first_count=f"{int(counts[0])}u")
    mod = load_generated(files, ctx, name_suffix="_bench", extra_cdef=_CDEF.format(ref=ref_t), extra_source=src,
                         extra_flags=t.extra_cflags)
    ffi, lib = mod.ffi, mod.lib
    r_p = ffi.cast(f"{ref_t} *", ffi.from_buffer(refs))
    c_p = ffi.cast("uint32_t *", ffi.from_buffer(counts))
    n = len(counts)
    passes = max(1, steps // n)
    gen_ns = lib.bench_generated(r_p, c_p, n, passes)
    dense_ns = lib.bench_dense(r_p, c_p, n, passes)
    word = SIZES[ref_t]
    dense_len = len(dense_taps(design))
    assert tables.shaper is not None        # the bench needs a shaper (dense_taps above designs it)
    return {
        "target": target,
        "shaper_structure": tables.shaper.structure,
        "shaper_period_s": tables.period_s * tables.shaper.decimation,
        "shaper_taps": tables.shaper.taps,
        "dense_registers": dense_len,
        "steps_timed": passes * n,
        "generated_ns_per_step": round(gen_ns, 2),
        "dense_ns_per_step": round(dense_ns, 2),
        "dense_over_generated": round(dense_ns / gen_ns, 2),
        "generated_shaper_ns": round(lib.bench_generated_shaper(r_p, n, passes), 2),
        "dense_shaper_ns": round(lib.bench_dense_shaper(r_p, n, passes), 2),
        "generated_state_bytes": ctx["state_bytes"],
        "generated_const_table_bytes": ctx["const_table_bytes"],
        # The dense baseline keeps the generated state minus its shaper lines, plus its registers and table.
        "dense_ram_bytes": ctx["state_bytes"] - word * tables.shaper.memory_samples + word * dense_len,
        "dense_const_bytes": word * dense_len,
    }
