/*
 * The closed loop of many plants in one call (firmware_sim/batch_loop.py): sensor, the float64
 * reference's per-plant controller, actuator, plant and the run's metrics, every control period
 * of the run, for blocks of LANES plants laid out lane by lane (element i of plant l of a block
 * at [i * LANES + l]) so that the plant's loop over the lanes is straight-line code the compiler
 * vectorizes across plants (the kernels' functions are CG_INLINE, their sine is cg_math.h's).
 *
 * It is the Python loop of firmware_sim/batch.py (_run_chunk) moved into C, operation for
 * operation: FloatBatchReference.step's per-plant part (the shared shaper and prefilter run once
 * in Python and arrive as yf, one value per period), Encoder.raws, Actuator.
 * plant_inputs, the plant kernel's batch step and the metric accumulation; the test compares the
 * two bit for bit on every shipped design. -ffp-contract=off like all C of this project.
 *
 * Before this text: a plant kernel (rk4.c, rk4_ode.c or zoh.c) with its lane section:
 *   LANE_NS, LANE_NC, LANE_NY, LANE_FIXED_STEP, lane_measured, lane_begin, lane_substep.
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#define LANES 8

/* One clone per instruction set, picked when the module loads (glibc's ifunc): AVX2 where the
 * machine has it. The clones give the same numbers: IEEE operations, no contraction. */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define LOOP_TARGETS __attribute__((target_clones("avx2", "default")))
#else
#define LOOP_TARGETS
#endif

struct loop_sensor {
    int64_t start;              /* counter value at 0 */
    double counts_per_unit;
    int64_t mask;               /* 2^counter bits - 1 */
    int index;                  /* the measured output (rk4_ode.c, zoh.c) */
};

struct loop_controller {
    int64_t mask, half, pos_min, pos_max;
    double x0, units_per_count, lo, hi;
    int sections;
    const double *coef;         /* sections x 5: b0 b1 b2 a1 a2 */
    const int32_t *form;        /* sections x 6: b0 b1 b2 a1 a2 second, 1 where the term is present */
    int aw_mode;                /* 0 none, else the C runtime's CG_AW_*: 1 clamp, 2 back-calculation */
    double aw_limit, aw_gain;
    double limit, codes_per_unit, code_offset;
    int64_t max_code;
};

struct loop_actuator {
    int64_t max_code, zero_code;
    double units_per_code;
};

struct loop_moves {
    int count;
    const int32_t *move_of_step; /* per period: the move it belongs to, or -1 */
    const double *size, *after;  /* per move, of the reference (m or the measured unit) */
    double band;                 /* settling band, a fraction of the move's size */
};

/* numpy's maximum and minimum (NaN propagates; the second operand on a tie, as numpy's +0/-0). */
CG_INLINE double np_maximum(double a, double b) { return (a > b || a != a) ? a : b; }
CG_INLINE double np_minimum(double a, double b) { return (a < b || a != a) ? a : b; }
CG_INLINE int64_t clamp64(int64_t v, int64_t lo, int64_t hi) { return v < lo ? lo : (v > hi ? hi : v); }

/* numpy's float64 -> int64 conversion on x86 (astype): truncation, and INT64_MIN for NaN and for values
 * out of range, where a C cast is undefined (a diverging Monte Carlo plant reaches them). */
CG_INLINE int64_t to_int64(double f)
{
    return (f >= -9223372036854775808.0 && f < 9223372036854775808.0) ? (int64_t)f : INT64_MIN;
}

/* FloatBatchReference.step for one plant after the shared stages: encoder count -> code. */
CG_INLINE int64_t controller_step(const struct loop_controller *ct, double yf, int64_t raw, double *z, double *w,
                                  int64_t *last_count, int64_t *position)
{
    const int64_t counts = raw & ct->mask;
    const int64_t delta = ((counts - *last_count + ct->half) & ct->mask) - ct->half;
    *last_count = counts;
    const int64_t pos = clamp64(*position + delta, ct->pos_min, ct->pos_max);
    *position = pos;
    double x = ct->x0 + (double)pos * ct->units_per_count;
    x = np_minimum(np_maximum(x, ct->lo), ct->hi);
    double v = yf - x;
    for (int i = 0; i < ct->sections; ++i) {
        const double *c = ct->coef + 5 * i;
        const int32_t *f = ct->form + 6 * i;
        double *z1 = z + (2 * i) * LANES, *z2 = z + (2 * i + 1) * LANES;
        const double y = f[0] ? c[0] * v + *z1 : *z1;
        double acc = 0.0;
        int have = 0;
        /* the scalar reference's left-to-right sum of the present terms */
        if (f[1]) { acc = c[1] * v; have = 1; }
        if (f[5]) { acc = have ? acc + *z2 : *z2; have = 1; }
        if (f[3]) { acc = have ? acc + c[3] * y : c[3] * y; have = 1; }
        const double z1_next = have ? acc : 0.0;
        if (f[5]) {
            have = 0;
            acc = 0.0;
            if (f[2]) { acc = c[2] * v; have = 1; }
            if (f[4]) { acc = have ? acc + c[4] * y : c[4] * y; have = 1; }
            *z2 = have ? acc : 0.0;
        }
        *z1 = z1_next;
        v = y;
    }
    const double lim = ct->limit;
    double dv = 0.0;
    const double w0 = *w;
    if (ct->aw_mode != 0) {
        dv = v;
        v = w0 + v;
    }
    const double u = np_minimum(np_maximum(v, -lim), lim);
    if (ct->aw_mode == 1) {
        const int hold = ((u < v) && (dv > 0)) || ((u > v) && (dv < 0));
        *w = np_minimum(np_maximum(hold ? w0 : v, -ct->aw_limit), ct->aw_limit);
    } else if (ct->aw_mode == 2) {
        *w = v + ct->aw_gain * (u - v);
    }
    const double code = u * ct->codes_per_unit + ct->code_offset;
    const int64_t c = code > 0 ? to_int64(code) : 0;
    return c < ct->max_code ? c : ct->max_code;
}

/* One substep of every lane of a block; K1 the first stage's derivatives, or NULL. */
CG_INLINE void substep_lanes(double *S, const double *C, const double *F, double dt, const double *K1)
{
    for (int l = 0; l < LANES; ++l) {
        double s[LANE_NS], c[LANE_NC], k1[LANE_NS];
#pragma GCC unroll 64
        for (int i = 0; i < LANE_NS; ++i) s[i] = S[i * LANES + l];
#pragma GCC unroll 64
        for (int i = 0; i < LANE_NC; ++i) c[i] = C[i * LANES + l];
        if (K1 != NULL) {
#pragma GCC unroll 64
            for (int i = 0; i < LANE_NS; ++i) k1[i] = K1[i * LANES + l];
        }
        lane_substep(c, s, F[l], dt, K1 != NULL ? k1 : NULL);
#pragma GCC unroll 64
        for (int i = 0; i < LANE_NS; ++i) S[i * LANES + l] = s[i];
    }
}

/*
 * Run `steps` control periods of `blocks` blocks of LANES plants. Per block b (offsets in
 * elements): state + b LANE_NS LANES, coef + b LANE_NC LANES, z + b 2 sections LANES
 * ([section][z1 or z2][lane]), last_out and over + b moves LANES ([move][lane]), the rest
 * + b LANES. The state, u_held, z, w, last_count and position carry on from their values;
 * last_out (the last period each move was outside its band, -1 if never), over (the largest
 * overshoot, %), max_u (plant-input units) and acc_sq (sum of the squared vibration
 * acceleration) accumulate. Returns 0.
 */
LOOP_TARGETS int plant_batch_loop(int blocks, int steps, int substeps, double period, const struct loop_sensor *sn,
                     const struct loop_controller *ct, const struct loop_actuator *ac, const struct loop_moves *mv,
                     const double *yf, const double *held, int vib, double *state, const double *coef,
                     double *u_held, double *z, double *w, int64_t *last_count, int64_t *position,
                     int64_t *last_out, double *over, double *max_u, double *acc_sq)
{
    const int nsub = LANE_FIXED_STEP ? 1 : substeps;
    const double dt = period / (double)substeps;
    for (int b = 0; b < blocks; ++b) {
        double *S = state + (size_t)b * LANE_NS * LANES;
        const double *C = coef + (size_t)b * LANE_NC * LANES;
        double *U = u_held + (size_t)b * LANES;
        double *Z = z + (size_t)b * 2 * ct->sections * LANES;
        const double *H = held + (size_t)b * LANES;
        int64_t *LO = last_out + (size_t)b * mv->count * LANES;
        double *OV = over + (size_t)b * mv->count * LANES;
        double Y[LANE_NY * LANES], ACC[LANES], K1[LANE_NS * LANES];
        for (int k = 0; k < steps; ++k) {
            /* sensor, controller, actuator: per plant (integer and branchy, not vectorized) */
            for (int l = 0; l < LANES; ++l) {
                double s[LANE_NS], c[LANE_NC];
                for (int i = 0; i < LANE_NS; ++i) s[i] = S[i * LANES + l];
                for (int i = 0; i < LANE_NC; ++i) c[i] = C[i * LANES + l];
                const double x = lane_measured(c, s, U[l], sn->index);
                const int64_t raw = (int64_t)(((uint64_t)sn->start + (uint64_t)to_int64(floor(x * sn->counts_per_unit)))
                                              & (uint64_t)sn->mask);   /* numpy's int64 wraps; C's signed add may not */
                const size_t j = (size_t)b * LANES + (size_t)l;
                const int64_t code = controller_step(ct, yf[k], raw, Z + l, w + j, last_count + j, position + j);
                const int64_t cc = clamp64(code, 0, ac->max_code);
                U[l] = (double)(cc - ac->zero_code) * ac->units_per_code;   /* held over the period */
            }
            /* the plants: straight-line code over the lanes */
            for (int l = 0; l < LANES; ++l) {
                double s[LANE_NS], c[LANE_NC], y[LANE_NY], k1[LANE_NS], a;
#pragma GCC unroll 64
                for (int i = 0; i < LANE_NS; ++i) s[i] = S[i * LANES + l];
#pragma GCC unroll 64
                for (int i = 0; i < LANE_NC; ++i) c[i] = C[i * LANES + l];
                lane_begin(c, s, U[l], y, &a, k1);
#pragma GCC unroll 64
                for (int i = 0; i < LANE_NY; ++i) Y[i * LANES + l] = y[i];
#pragma GCC unroll 64
                for (int i = 0; i < LANE_NS; ++i) K1[i * LANES + l] = k1[i];
                ACC[l] = a;
            }
            substep_lanes(S, C, U, dt, K1);
            for (int m = 1; m < nsub; ++m) substep_lanes(S, C, U, dt, NULL);
            /* the metrics (firmware_sim/batch.py's accumulation, same order) */
            const int mi = mv->move_of_step[k];
            for (int l = 0; l < LANES; ++l) {
                const size_t j = (size_t)b * LANES + (size_t)l;
                max_u[j] = np_maximum(max_u[j], fabs(U[l]));
                acc_sq[j] += ACC[l] * ACC[l];
                if (mi >= 0) {
                    const double size = mv->size[mi] * H[l];
                    const double err = Y[vib * LANES + l] - mv->after[mi] * H[l];
                    if (fabs(err) > mv->band * fabs(size)) LO[mi * LANES + l] = k;
                    if (mv->size[mi] != 0.0) {
                        const double sign = size > 0.0 ? 1.0 : (size < 0.0 ? -1.0 : 0.0);
                        const double value = size != 0.0 ? err * sign / fabs(size) * 100.0 : 0.0;
                        OV[mi * LANES + l] = np_maximum(OV[mi * LANES + l], value);
                    }
                }
            }
        }
    }
    return 0;
}
