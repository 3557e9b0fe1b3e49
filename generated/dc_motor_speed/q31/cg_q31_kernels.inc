/*
 * cg_q31_kernels.inc - the q31 kernels (32-bit data, 64-bit accumulators), written once. Contract: cg_runtime.h.
 * cg_q31.c includes it as the extern functions (CG_KDEF empty, no unrolling); a generated
 * q31 source includes it as private always-inline copies with its loops unrolled, so that
 * the design's constants (shifts, coefficients, delays, section and tap counts) fold into the
 * code. The arithmetic is the same text either way.
 */

CG_KHELPER int64_t cg_round_bias64(uint32_t shift)
{
    const uint64_t one = 1u;
    uint64_t bias;
    if (shift == 0u) {
        return 0;
    }
    bias = one << shift;
    bias >>= 1u;
    return (int64_t)bias;
}

CG_KDEF int32_t cg_sat_q31(int64_t v, uint32_t *status)
{
    if (v > INT32_MAX) {
        *status |= CG_STATUS_NODE_SATURATED;
        return INT32_MAX;
    }
    if (v < INT32_MIN) {
        *status |= CG_STATUS_NODE_SATURATED;
        return INT32_MIN;
    }
    return (int32_t)v;
}

CG_KDEF int32_t cg_clamp_q31(int32_t x, int32_t lo, int32_t hi, uint32_t *status, uint32_t bit)
{
    if (x < lo) {
        *status |= bit;
        return lo;
    }
    if (x > hi) {
        *status |= bit;
        return hi;
    }
    return x;
}

CG_KDEF int32_t cg_scale_q31(int32_t x, cg_scale_t scale, uint32_t *status)
{
    const int64_t acc = (int64_t)x * scale.k + cg_round_bias64(scale.shift);
    return cg_sat_q31(cg_asr64(acc, scale.shift), status);
}

CG_KDEF int32_t cg_df1_step_q31(const int32_t *coeffs, const cg_df1_section_t *sections, int32_t *state,
                        uint32_t n_sections, int32_t x, uint32_t *status)
{
    CG_UNROLL
    for (uint32_t i = 0u; i < n_sections; ++i) {
        const int32_t *c = coeffs + 5u * i;
        const cg_df1_section_t *sec = &sections[i];
        int32_t *z = state + 5u * i;
        int64_t acc = (int64_t)sec->bias + (int64_t)z[4];
        int64_t q;
        int32_t y;
        acc += (int64_t)c[0] * x;
        acc += (int64_t)c[1] * z[0];
        acc += (int64_t)c[2] * z[1];
        acc += (int64_t)c[3] * z[2];
        acc += (int64_t)c[4] * z[3];
        q = cg_asr64(acc, sec->shift);
        /* 0 <= acc - q 2^shift < 2^shift <= 2^31: the residue fits int32 */
        z[4] = sec->feedback ? (int32_t)(acc - cg_lsl64(q, sec->shift)) : 0;
        y = cg_sat_q31(q, status);
        z[1] = z[0];
        z[0] = x;
        z[3] = z[2];
        z[2] = y;
        x = y;
    }
    return x;
}

CG_KDEF int32_t cg_df1_preload_q31(const cg_scale_t *gains, int32_t *state, uint32_t n_sections, int32_t value,
                           uint32_t *status)
{
    CG_UNROLL
    for (uint32_t i = 0u; i < n_sections; ++i) {
        int32_t *z = state + 5u * i;
        const int32_t y = cg_scale_q31(value, gains[i], status);
        z[0] = value;
        z[1] = value;
        z[2] = y;
        z[3] = y;
        z[4] = 0;
        value = y;
    }
    return value;
}

CG_KHELPER uint32_t cg_tap_index_q31(uint16_t head, uint16_t delay, uint16_t length)
{
    return head >= delay ? (uint32_t)head - (uint32_t)delay : ((uint32_t)head + (uint32_t)length) - (uint32_t)delay;
}

CG_KDEF int32_t cg_shaper_step_q31(const cg_shaper_stage_t *stages, uint32_t n_stages, const uint16_t *delays,
                           const int32_t *amps, const uint8_t *shifts, int32_t *buf, uint16_t *heads,
                           int32_t x, uint32_t *status)
{
    CG_UNROLL
    for (uint32_t s = 0u; s < n_stages; ++s) {
        const cg_shaper_stage_t *st = &stages[s];
        int32_t *line = buf + st->buf_offset;
        const uint16_t *d = delays + st->tap_offset;
        const int32_t *a = amps + st->tap_offset;
        uint16_t head = (uint16_t)(heads[s] + 1u);
        int64_t acc = cg_round_bias64(shifts[s]);
        if (head == st->length) {
            head = 0u;
        }
        heads[s] = head;
        line[head] = x;
        CG_UNROLL
        for (uint32_t k = 0u; k < st->n_taps; ++k) {
            acc += (int64_t)a[k] * line[cg_tap_index_q31(head, d[k], st->length)];
        }
        x = cg_sat_q31(cg_asr64(acc, shifts[s]), status);
    }
    return x;
}

CG_KDEF void cg_shaper_fill_q31(const cg_shaper_stage_t *stages, uint32_t n_stages, int32_t *buf, uint16_t *heads,
                        int32_t value)
{
    for (uint32_t s = 0u; s < n_stages; ++s) {
        int32_t *line = buf + stages[s].buf_offset;
        for (uint32_t i = 0u; i < stages[s].length; ++i) {
            line[i] = value;
        }
        heads[s] = 0u;
    }
}

CG_KDEF int32_t cg_shaper_step_mirrored_q31(const cg_shaper_stage_t *stages, uint32_t n_stages, const uint16_t *delays,
                                    const int32_t *amps, const uint8_t *shifts, int32_t *buf, uint16_t *heads,
                                    int32_t x, uint32_t *status)
{
    CG_UNROLL
    for (uint32_t s = 0u; s < n_stages; ++s) {
        const cg_shaper_stage_t *st = &stages[s];
        int32_t *line = buf + st->buf_offset;
        const uint16_t *d = delays + st->tap_offset;
        const int32_t *a = amps + st->tap_offset;
        const uint32_t length = st->length;
        uint32_t head = (uint32_t)heads[s] + 1u;
        int64_t acc = cg_round_bias64(shifts[s]);
        if (head == length) {
            head = 0u;
        }
        heads[s] = (uint16_t)head;
        line[head] = x;
        line[head + length] = x;
        /* the sample d old is line[head + (length - d)]: constant offsets from line + head */
        CG_UNROLL
        for (uint32_t k = 0u; k < st->n_taps; ++k) {
            acc += (int64_t)a[k] * line[head + (length - (uint32_t)d[k])];
        }
        x = cg_sat_q31(cg_asr64(acc, shifts[s]), status);
    }
    return x;
}

CG_KDEF void cg_shaper_fill_mirrored_q31(const cg_shaper_stage_t *stages, uint32_t n_stages, int32_t *buf,
                                 uint16_t *heads, int32_t value)
{
    for (uint32_t s = 0u; s < n_stages; ++s) {
        int32_t *line = buf + stages[s].buf_offset;
        for (uint32_t i = 0u; i < 2u * (uint32_t)stages[s].length; ++i) {
            line[i] = value;
        }
        heads[s] = 0u;
    }
}

CG_KDEF int32_t cg_position_q31(const cg_position_t *p, int32_t x0, int64_t counts, uint32_t *status)
{
    const int64_t c = counts > p->count_limit ? p->count_limit : (counts < -p->count_limit ? -p->count_limit : counts);
    const int64_t x = (int64_t)x0 + cg_asr64(c * p->k + cg_round_bias64(p->shift), p->shift);
    if (x < p->lo) {
        *status |= CG_STATUS_POSITION_CLAMPED;
        return p->lo;
    }
    if (x > p->hi) {
        *status |= CG_STATUS_POSITION_CLAMPED;
        return p->hi;
    }
    return (int32_t)x;
}

CG_KDEF int32_t cg_adc_q31(const cg_position_t *p, int64_t offset, uint32_t code, uint32_t *status)
{
    const int64_t c = code > (uint32_t)p->count_limit ? (int64_t)p->count_limit : (int64_t)code;
    const int64_t x = cg_asr64(c * p->k + offset, p->shift);
    if (x < p->lo) {
        *status |= CG_STATUS_POSITION_CLAMPED;
        return p->lo;
    }
    if (x > p->hi) {
        *status |= CG_STATUS_POSITION_CLAMPED;
        return p->hi;
    }
    return (int32_t)x;
}

CG_KDEF int32_t cg_error_q31(int32_t yf, uint32_t yf_lsl, int32_t x, uint32_t x_lsl, uint32_t shift, uint32_t *status)
{
    const int64_t d = cg_lsl64(yf, yf_lsl) - cg_lsl64(x, x_lsl) + cg_round_bias64(shift);
    return cg_sat_q31(cg_asr64(d, shift), status);
}

CG_KDEF uint32_t cg_dac_code_q31(int32_t u, cg_scale_t scale, int32_t zero_code, uint32_t max_code)
{
    const int64_t v = (int64_t)zero_code + cg_asr64((int64_t)u * scale.k + cg_round_bias64(scale.shift), scale.shift);
    if (v < 0) {
        return 0u;
    }
    return v > (int64_t)max_code ? max_code : (uint32_t)v;
}

CG_KDEF int32_t cg_integrator_step_q31(const cg_antiwindup_t *aw, int32_t *w, int32_t v, uint32_t *status)
{
    const int32_t u = cg_sat_q31((int64_t)*w + (int64_t)v, status);
    const int32_t usat = cg_clamp_q31(u, (int32_t)aw->u_lo, (int32_t)aw->u_hi, status, CG_STATUS_FORCE_SATURATED);
    if (aw->mode == CG_AW_CLAMP) {
        uint32_t no_status = 0u;
        int32_t next = u;
        if ((usat < u && v > 0) || (usat > u && v < 0)) {
            next = *w;
        }
        *w = cg_clamp_q31(next, (int32_t)aw->w_lo, (int32_t)aw->w_hi, &no_status, 0u);
    } else {
        const int64_t d = (int64_t)usat - (int64_t)u;
        const int64_t c = cg_asr64(d * aw->kb.k + cg_round_bias64(aw->kb.shift), aw->kb.shift);
        *w = cg_sat_q31((int64_t)u + c, status);
    }
    return usat;
}
