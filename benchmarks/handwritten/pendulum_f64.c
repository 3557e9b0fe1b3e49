/*
 * pendulum_f64.c (hand-written) - the floor the generated float64 step is measured against.
 *
 * What a careful firmware engineer writes by hand for the built-in pendulum design (3-stage
 * exact-grid cascade shaper, one first-order prefilter section, one controller biquad, 16-bit
 * encoder, 16-bit DAC), with the same arithmetic in the same order, so that its outputs are
 * bit-identical to the generated step (the benchmark checks that, record for record). It
 * includes the generated source only for its tables, state type, init and reset; hand_step()
 * replaces the step. Written for this design's structure: the benchmark refuses another.
 */
#include "pendulum_f64.c"

#if !defined(PENDULUM_F64_H)
#error "hand-written pendulum step: pendulum_f64.c was not found"
#endif

uint32_t hand_step(pendulum_state_f64_t *s, double reference_m, uint32_t encoder_count);

/* One stage of the shaper, unrolled by hand: newest sample at head, taps at the constant delays
 * D1..D4 (the first tap has delay 0 and reads the input itself), amplitudes A0..A4.
 * With PENDULUM_HAND_MIRRORED defined (the benchmark defines it for shaper.layout = "mirrored"),
 * the floor of the mirrored layout: each delay line holds 2 L samples, the input is stored at head
 * and head + L, and the sample D old is line[head + L - D], read without a wrap test. */
#if defined(PENDULUM_HAND_MIRRORED)
#define TAP(D, A) ((A) * newest[L - (D)])
#define STORE_MIRROR_AND_BASE() line[head + L] = v; const double *const newest = &line[head]
#define LINE_COPIES 2u
#else
#define TAP(D, A) ((A) * line[head >= (D) ? head - (D) : head + (L - (D))])
#define STORE_MIRROR_AND_BASE() (void)0
#define LINE_COPIES 1u
#endif
#define STAGE(OFFSET, H, L_, D1, D2, D3, D4, K)                                                   \
    do {                                                                                         \
        double *const line = s->shaper_buf + (OFFSET);                                            \
        const uint32_t L = (L_);                                                                 \
        uint32_t head = (uint32_t)s->shaper_head[H] + 1u;                                        \
        double acc;                                                                               \
        if (head == L) {                                                                         \
            head = 0u;                                                                           \
        }                                                                                        \
        s->shaper_head[H] = (uint16_t)head;                                                      \
        line[head] = v;                                                                          \
        STORE_MIRROR_AND_BASE();                                                                          \
        acc = shaper_amps[K] * v;                                                                \
        acc = acc + TAP(D1, shaper_amps[K + 1]);                                                 \
        acc = acc + TAP(D2, shaper_amps[K + 2]);                                                 \
        acc = acc + TAP(D3, shaper_amps[K + 3]);                                                 \
        acc = acc + TAP(D4, shaper_amps[K + 4]);                                                 \
        v = acc;                                                                                 \
    } while (0)

uint32_t hand_step(pendulum_state_f64_t *s, double reference_m, uint32_t encoder_count)
{
    uint32_t status = 0u;
    double r = reference_m;
    double x;
    double u;
    double y;
    double v;
    if (!(r >= ref_lo && r <= ref_hi)) {
        if (!isfinite(r)) {
            r = s->last_reference;
            status |= CG_STATUS_REFERENCE_REJECTED;
        } else {
            r = r < ref_lo ? ref_lo : ref_hi;
            status |= CG_STATUS_REFERENCE_CLAMPED;
        }
    }
    s->last_reference = r;

    /* encoder: 16-bit counter unwrapped into a saturating int32 position */
    {
        const uint16_t now = (uint16_t)encoder_count;
        const int32_t delta = (int32_t)(((uint32_t)(uint16_t)(now - s->last_count) ^ 0x8000u)) - 0x8000;
        int32_t pos;
        if (__builtin_add_overflow(s->position_counts, delta, &pos)) {
            pos = delta > 0 ? INT32_MAX : INT32_MIN;
        }
        s->last_count = now;
        s->position_counts = pos;
        x = s->x0 + (double)pos * units_per_count;
        if (x < measured_lo) {
            x = measured_lo;
            status |= CG_STATUS_MEASURED_CLAMPED;
        } else if (x > measured_hi) {
            x = measured_hi;
            status |= CG_STATUS_MEASURED_CLAMPED;
        }
    }

    /* shaper, every period (decimation 1) */
    v = r;
    /* the shaper's output moves for 1967 + 560 + 319 samples after its input last changed */
    if (v != s->shaper_buf[s->shaper_head[0]]) {
        s->shaper_settle = 2846u;
    } else if (s->shaper_settle != 0u) {
        s->shaper_settle--;
    }
    STAGE(0u, 0, 1968u, 983u, 984u, 1966u, 1967u, 0);
    STAGE(LINE_COPIES * 1968u, 1, 561u, 279u, 280u, 559u, 560u, 5);
    STAGE(LINE_COPIES * 2529u, 2, 320u, 159u, 160u, 318u, 319u, 10);
    s->shaped = v;
    if (s->shaper_enabled) {
        r = v;
        status |= CG_STATUS_SHAPER_ON;
    }
    if (s->shaper_settle != 0u) {
        status |= CG_STATUS_SHAPER_TRANSIENT;
    }

    /* prefilter: first order (b2 = a2 = 0) */
    y = pre_coeffs[0] * r + s->pre_z[0];
    s->pre_z[0] = pre_coeffs[1] * r + pre_coeffs[3] * y;
    /* controller: one biquad on the error */
    {
        const double e = y - x;
        u = ctl_coeffs[0] * e + s->ctl_z[0];
        s->ctl_z[0] = ctl_coeffs[1] * e + s->ctl_z[1] + ctl_coeffs[3] * u;
        s->ctl_z[1] = ctl_coeffs[2] * e + ctl_coeffs[4] * u;
    }
    if (u < command_lo) {
        u = command_lo;
        status |= CG_STATUS_COMMAND_SATURATED;
    } else if (u > command_hi) {
        u = command_hi;
        status |= CG_STATUS_COMMAND_SATURATED;
    }
    s->force_n = u;
    if ((status & (CG_STATUS_COMMAND_SATURATED | CG_STATUS_REFERENCE_REJECTED | CG_STATUS_REFERENCE_CLAMPED |
                   CG_STATUS_MEASURED_CLAMPED)) != 0u) {
        s->events_command_saturated += (status & CG_STATUS_COMMAND_SATURATED) != 0u;
        s->events_reference_rejected += (status & CG_STATUS_REFERENCE_REJECTED) != 0u;
        s->events_reference_clamped += (status & CG_STATUS_REFERENCE_CLAMPED) != 0u;
        s->events_measured_clamped += (status & CG_STATUS_MEASURED_CLAMPED) != 0u;
    }
    s->status = status;
    {
        const double c = u * codes_per_unit + zero_code_half;   /* in (0, 65536) after the clamp */
        return c > 0.0 ? (uint32_t)c : 0u;
    }
}
