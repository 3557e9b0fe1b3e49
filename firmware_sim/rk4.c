/*
 * Fixed-step RK4 integration of  M q'' = B F - h(q, q')  with a constant mass
 * matrix, for the closed-loop simulator (firmware_sim/plant.py).
 *
 * The model-specific parts come before this text in the same translation unit,
 * generated from the symbolic Lagrange derivation:
 *   #define NQ <coordinates>
 *   #define NP <parameters per plant>
 *   CG_INLINE void plant_h(const double *p, const double *q, const double *qd, double *h);
 *   CG_INLINE void plant_b(const double *p, double *b);
 *   CG_INLINE void plant_row(const double *p, double *row);   payload position = row . q
 * (CG_INLINE and the cg_sin the expressions call: cg_math.h, also before this text).
 *
 * Per plant, coef holds the NP physical parameters followed by the NQ x NQ
 * inverse mass matrix (row major). The state is [q, q'] (2 NQ doubles).
 * Compiled with -ffp-contract=off like all C of this project.
 */
#include <stddef.h>

#define NS (2 * NQ)
#define NCOEF (NP + NQ * NQ)

CG_INLINE void deriv(const double *coef, const double *s, double force, double *ds)
{
    double h[NQ], b[NQ], r[NQ];
    const double *minv = coef + NP;
    plant_h(coef, s, s + NQ, h);
    plant_b(coef, b);
    for (int i = 0; i < NQ; ++i) {
        r[i] = b[i] * force - h[i];
    }
    for (int i = 0; i < NQ; ++i) {
        double acc = 0.0;
        for (int j = 0; j < NQ; ++j) {
            acc += minv[i * NQ + j] * r[j];
        }
        ds[i] = s[NQ + i];
        ds[NQ + i] = acc;
    }
}

/* One RK4 step; k1 = deriv(s) may be given (the batch output reuses it). */
CG_INLINE void rk4(double *s, const double *coef, double force, double dt, const double *k1_given)
{
    double k1[NS], k2[NS], k3[NS], k4[NS], tmp[NS];
    const double half = 0.5 * dt;
    if (k1_given != NULL) {
        for (int i = 0; i < NS; ++i) k1[i] = k1_given[i];
    } else {
        deriv(coef, s, force, k1);
    }
    for (int i = 0; i < NS; ++i) tmp[i] = s[i] + half * k1[i];
    deriv(coef, tmp, force, k2);
    for (int i = 0; i < NS; ++i) tmp[i] = s[i] + half * k2[i];
    deriv(coef, tmp, force, k3);
    for (int i = 0; i < NS; ++i) tmp[i] = s[i] + dt * k3[i];
    deriv(coef, tmp, force, k4);
    for (int i = 0; i < NS; ++i) {
        s[i] = s[i] + (dt / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

/* One control period of one plant under a constant (zero-order-hold) force.
 * If record is not NULL the state at the start of the period is copied there. */
CG_INLINE void step_with_k1(double *state, const double *coef, double force, double period, int substeps,
                         const double *k1)
{
    const double dt = period / (double)substeps;
    for (int k = 0; k < substeps; ++k) {
        rk4(state, coef, force, dt, k == 0 ? k1 : NULL);
    }
}

void plant_step(double *state, const double *coef, double force, double period, int substeps, double *record)
{
    if (record != NULL) {
        for (int i = 0; i < NS; ++i) record[i] = state[i];
    }
    step_with_k1(state, coef, force, period, substeps, NULL);
}

/* One control period of n plants: state is n x NS, coef n x NCOEF, force n. */
void plant_step_batch(int n, double *state, const double *coef, const double *force, double period, int substeps)
{
    for (int j = 0; j < n; ++j) {
        plant_step(state + (size_t)j * NS, coef + (size_t)j * NCOEF, force[j], period, substeps, NULL);
    }
}

/* As plant_step_batch, and first writes each plant's payload position (m) and
 * acceleration (m/s^2) at the start of the period under its force. */
void plant_step_batch_out(int n, double *state, const double *coef, const double *force, double period,
                          int substeps, double *payload, double *payload_acc)
{
    for (int j = 0; j < n; ++j) {
        double *s = state + (size_t)j * NS;
        const double *c = coef + (size_t)j * NCOEF;
        double ds[NS], row[NQ];
        double pos = 0.0, acc = 0.0;
        deriv(c, s, force[j], ds);
        plant_row(c, row);
        for (int i = 0; i < NQ; ++i) {
            pos += row[i] * s[i];
            acc += row[i] * ds[NQ + i];
        }
        payload[j] = pos;
        payload_acc[j] = acc;
        step_with_k1(s, c, force[j], period, substeps, ds);
    }
}

/* ---- one plant for the batched loop (batch_loop.c, after this text) ---- */
#define LANE_NS NS
#define LANE_NC NCOEF
#define LANE_NY 1
#define LANE_FIXED_STEP 0

/* The measured signal: the slider position x (m). */
CG_INLINE double lane_measured(const double *c, const double *s, double u_held, int index)
{
    (void)c; (void)u_held; (void)index;
    return s[0];
}

/* At the start of the period under u: the payload position (m) into y[0], its acceleration
 * (m/s^2) into acc, and the state's derivative k1 for the first RK4 stage (as plant_step_batch_out). */
CG_INLINE void lane_begin(const double *c, const double *s, double u, double *y, double *acc, double *k1)
{
    double row[NQ];
    double pos = 0.0, a = 0.0;
    deriv(c, s, u, k1);
    plant_row(c, row);
    for (int i = 0; i < NQ; ++i) {
        pos += row[i] * s[i];
        a += row[i] * k1[NQ + i];
    }
    y[0] = pos;
    *acc = a;
}

/* One RK4 substep of dt (s); k1 is the first stage's derivative, or NULL to compute it. */
CG_INLINE void lane_substep(const double *c, double *s, double u, double dt, const double *k1)
{
    rk4(s, c, u, dt, k1);
}

int plant_state_size(void) { return NS; }
int plant_coef_size(void) { return NCOEF; }
