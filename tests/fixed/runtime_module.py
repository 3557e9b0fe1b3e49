"""The hand-written fixed-point runtime (cg_runtime.h, cg_q31.c, cg_q15.c) compiled alone, for kernel tests."""

from __future__ import annotations

from functools import cache

from codegen.cbuild import build_module
from codegen.resources import templates_dir

__all__ = ["runtime"]

CDEF = """
typedef struct { int32_t bias; uint8_t shift; uint8_t feedback; } cg_df1_section_t;
typedef struct { int32_t k; uint32_t shift; } cg_scale_t;
int64_t cg_asr64(int64_t v, uint32_t n);
int32_t cg_asr32(int32_t v, uint32_t n);
int64_t cg_lsl64(int64_t v, uint32_t n);
int32_t cg_lsl32(int32_t v, uint32_t n);
int32_t cg_sat_q31(int64_t v, uint32_t *status);
int16_t cg_sat_q15(int32_t v, uint32_t *status);
int32_t cg_scale_q31(int32_t x, cg_scale_t scale, uint32_t *status);
int16_t cg_scale_q15(int16_t x, cg_scale_t scale, uint32_t *status);
void run_df1_q31(const int32_t *coeffs, const cg_df1_section_t *sections, int32_t *state, uint32_t n_sections,
                 const int32_t *x, int32_t *y, uint32_t n, uint32_t *status);
void run_df1_q15(const int16_t *coeffs, const cg_df1_section_t *sections, int16_t *state, uint32_t n_sections,
                 const int16_t *x, int16_t *y, uint32_t n, uint32_t *status);
"""

SOURCE = """
#include "cg_runtime.h"
void run_df1_q31(const int32_t *coeffs, const cg_df1_section_t *sections, int32_t *state, uint32_t n_sections,
                 const int32_t *x, int32_t *y, uint32_t n, uint32_t *status)
{
    for (uint32_t i = 0u; i < n; ++i) {
        y[i] = cg_df1_step_q31(coeffs, sections, state, n_sections, x[i], status);
    }
}
void run_df1_q15(const int16_t *coeffs, const cg_df1_section_t *sections, int16_t *state, uint32_t n_sections,
                 const int16_t *x, int16_t *y, uint32_t n, uint32_t *status)
{
    for (uint32_t i = 0u; i < n; ++i) {
        y[i] = cg_df1_step_q15(coeffs, sections, state, n_sections, x[i], status);
    }
}
"""


@cache
def runtime():
    """The cffi module (ffi, lib) of the runtime, built with -fno-wrapv."""
    rt = templates_dir() / "runtime"
    sources = {name: (rt / name).read_text() for name in ("cg_q31.c", "cg_q15.c")}
    # cg_runtime.h and the files it includes.
    headers = {p.name: p.read_text() for p in sorted(rt.iterdir()) if p.suffix in (".h", ".inc")}
    mod = build_module("cg_fixed_runtime", CDEF, SOURCE, sources=sources, headers=headers,
                       extra_compile_args=("-fno-wrapv",))
    return mod.ffi, mod.lib
