"""The C text every plant kernel module carries for the batched closed loop (``batch_loop.c``).

:mod:`firmware_sim.plant` and :mod:`firmware_sim.symbolic_kernel` put :func:`math_header`
before their generated plant code (whose sin and cos print as :data:`KERNEL_FUNCTIONS`) and
:func:`loop_source` after their RK4 or ZOH text, and add :data:`LOOP_CDEF` to their
declarations; :mod:`firmware_sim.batch_loop` drives it.
"""

from __future__ import annotations

from importlib import resources

__all__ = ["LOOP_CDEF", "LOOP_FLAGS", "KERNEL_FUNCTIONS", "math_header", "loop_source"]

KERNEL_FUNCTIONS = {"sin": "cg_sin", "cos": "cg_cos"}
"""How a kernel's sympy sin and cos print in C (sympy's ``user_functions``): cg_math.h's, vectorizable and
the same in the scalar and the batched plant."""

LOOP_CDEF = """
struct loop_sensor { int64_t start; double counts_per_unit; int64_t mask; int index; };
struct loop_controller {
    int64_t mask, half, pos_min, pos_max;
    double x0, units_per_count, lo, hi;
    int sections;
    const double *coef;
    const int32_t *form;
    int aw_mode;
    double aw_limit, aw_gain;
    double limit, codes_per_unit, code_offset;
    int64_t max_code;
};
struct loop_actuator { int64_t max_code, zero_code; double units_per_code; };
struct loop_moves { int count; const int32_t *move_of_step; const double *size, *after; double band; };
int plant_batch_loop(int blocks, int steps, int substeps, double period, const struct loop_sensor *sn,
                     const struct loop_controller *ct, const struct loop_actuator *ac, const struct loop_moves *mv,
                     const double *yf, const double *held, int vib, double *state, const double *coef,
                     double *u_held, double *z, double *w, int64_t *last_count, int64_t *position,
                     int64_t *last_out, double *over, double *max_u, double *acc_sq);
"""

LOOP_FLAGS = ("-O3",)
"""Extra compiler flags of a kernel module: -O3 vectorizes the loop over a block's plants (the
floating-point flags stay those of :data:`codegen.cbuild.FLOAT_FLAGS`: -ffp-contract=off)."""


def math_header() -> str:
    """``cg_math.h``: the simulator's sine and cosine and ``CG_INLINE`` (before the plant code)."""
    return (resources.files("firmware_sim") / "cg_math.h").read_text()


def loop_source(*, state_equations: bool = False) -> str:
    """``batch_loop.c`` (after the kernel's own text), with ``lane_outputs.c`` before it for a kernel of
    state equations (``rk4_ode.c``, ``zoh.c``: their outputs and acceleration come from plant_y and plant_acc)."""
    folder = resources.files("firmware_sim")
    lanes = (folder / "lane_outputs.c").read_text() + "\n" if state_equations else ""
    return lanes + (folder / "batch_loop.c").read_text()
