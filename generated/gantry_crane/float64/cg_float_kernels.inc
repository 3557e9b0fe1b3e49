/*
 * cg_float_kernels.inc - the float kernels of cg_runtime.h, written once for a
 * real type. Included by cg_f32.c (CG_REAL float) and cg_f64.c (CG_REAL double)
 * with CG_FN(name) appending the type suffix. Contract: see cg_runtime.h.
 */

CG_REAL CG_FN(cg_cascade_step)(const CG_REAL *coeffs, CG_REAL *state, uint32_t n_sections, CG_REAL x)
{
    for (uint32_t i = 0u; i < n_sections; ++i) {
        const CG_REAL *c = coeffs + 5u * i;
        CG_REAL *z = state + 2u * i;
        const CG_REAL y = c[0] * x + z[0];
        z[0] = c[1] * x + z[1] + c[3] * y;
        z[1] = c[2] * x + c[4] * y;
        x = y;
    }
    return x;
}

void CG_FN(cg_cascade_preload)(const CG_REAL *steady, CG_REAL *state, uint32_t n_sections, CG_REAL value)
{
    for (uint32_t i = 0u; i < 2u * n_sections; ++i) {
        state[i] = steady[i] * value;
    }
}

CG_REAL CG_FN(cg_shaper_step)(const cg_shaper_stage_t *stages, uint32_t n_stages, const uint16_t *delays,
                              const CG_REAL *amps, CG_REAL *buf, uint16_t *heads, CG_REAL x)
{
    for (uint32_t s = 0u; s < n_stages; ++s) {
        const cg_shaper_stage_t *st = &stages[s];
        CG_REAL *line = buf + st->buf_offset;
        const uint16_t *d = delays + st->tap_offset;
        const CG_REAL *a = amps + st->tap_offset;
        const uint32_t length = st->length;
        const uint32_t n = st->n_taps;
        uint32_t head = (uint32_t)heads[s] + 1u;
        uint32_t i;
        CG_REAL acc;
        if (head == length) {
            head = 0u;
        }
        heads[s] = (uint16_t)head;
        line[head] = x;
        /* head - delay modulo length: the unsigned difference exceeds head exactly when it wrapped. */
        i = head - d[0];
        if (i > head) {
            i += length;
        }
        acc = a[0] * line[i];
        for (uint32_t k = 1u; k < n; ++k) {
            i = head - d[k];
            if (i > head) {
                i += length;
            }
            acc = acc + a[k] * line[i];
        }
        x = acc;
    }
    return x;
}

CG_REAL CG_FN(cg_shaper_step_delta)(const cg_shaper_stage_t *stages, uint32_t n_stages, const uint16_t *delays,
                                    const CG_REAL *amps, CG_REAL *buf, uint16_t *heads, CG_REAL x)
{
    for (uint32_t s = 0u; s < n_stages; ++s) {
        const cg_shaper_stage_t *st = &stages[s];
        CG_REAL *line = buf + st->buf_offset;
        const uint16_t *d = delays + st->tap_offset;
        const CG_REAL *a = amps + st->tap_offset;
        const uint32_t length = st->length;
        const uint32_t n = st->n_taps;
        uint32_t head = (uint32_t)heads[s] + 1u;
        uint32_t i;
        CG_REAL acc;
        if (head == length) {
            head = 0u;
        }
        heads[s] = (uint16_t)head;
        line[head] = x;
        /* Each tap weighs its sample's difference from the input: a line at rest gives exactly x. */
        i = head - d[0];
        if (i > head) {
            i += length;
        }
        acc = a[0] * (line[i] - x);
        for (uint32_t k = 1u; k < n; ++k) {
            i = head - d[k];
            if (i > head) {
                i += length;
            }
            acc = acc + a[k] * (line[i] - x);
        }
        x = x + acc;
    }
    return x;
}

void CG_FN(cg_shaper_fill)(const cg_shaper_stage_t *stages, uint32_t n_stages, CG_REAL *buf, uint16_t *heads,
                           CG_REAL value)
{
    for (uint32_t s = 0u; s < n_stages; ++s) {
        CG_REAL *line = buf + stages[s].buf_offset;
        for (uint32_t i = 0u; i < stages[s].length; ++i) {
            line[i] = value;
        }
        heads[s] = 0u;
    }
}

CG_REAL CG_FN(cg_shaper_step_mirrored)(const cg_shaper_stage_t *stages, uint32_t n_stages, const uint16_t *delays,
                                       const CG_REAL *amps, CG_REAL *buf, uint16_t *heads, CG_REAL x)
{
    for (uint32_t s = 0u; s < n_stages; ++s) {
        const cg_shaper_stage_t *st = &stages[s];
        CG_REAL *line = buf + st->buf_offset;
        const uint16_t *d = delays + st->tap_offset;
        const CG_REAL *a = amps + st->tap_offset;
        const uint32_t length = st->length;
        const uint32_t n = st->n_taps;
        uint32_t head = (uint32_t)heads[s] + 1u;
        uint32_t newest;
        CG_REAL acc;
        if (head == length) {
            head = 0u;
        }
        heads[s] = (uint16_t)head;
        line[head] = x;
        line[head + length] = x;
        /* The sample delay[k] old is at newest - delay[k], within the line: no wrap. */
        newest = head + length;
        acc = a[0] * line[newest - d[0]];
        for (uint32_t k = 1u; k < n; ++k) {
            acc = acc + a[k] * line[newest - d[k]];
        }
        x = acc;
    }
    return x;
}

void CG_FN(cg_shaper_fill_mirrored)(const cg_shaper_stage_t *stages, uint32_t n_stages, CG_REAL *buf,
                                    uint16_t *heads, CG_REAL value)
{
    for (uint32_t s = 0u; s < n_stages; ++s) {
        CG_REAL *line = buf + stages[s].buf_offset;
        for (uint32_t i = 0u; i < 2u * (uint32_t)stages[s].length; ++i) {
            line[i] = value;
        }
        heads[s] = 0u;
    }
}

CG_REAL CG_FN(cg_integrator_step)(const CG_REAL *aw, uint32_t mode, CG_REAL *w, CG_REAL v, uint32_t *status)
{
    const CG_REAL u = *w + v;
    const CG_REAL usat = CG_FN(cg_clamp)(u, aw[0], aw[1], status, CG_STATUS_FORCE_SATURATED);
    if (mode == CG_AW_CLAMP) {
        uint32_t no_status = 0u;
        CG_REAL next = u;
        if ((usat < u && v > (CG_REAL)0) || (usat > u && v < (CG_REAL)0)) {
            next = *w;
        }
        *w = CG_FN(cg_clamp)(next, aw[2], aw[3], &no_status, 0u);
    } else {
        *w = u + aw[4] * (usat - u);
    }
    return usat;
}
