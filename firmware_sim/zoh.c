/*
 * Exact zero-order-hold stepping of a linear plant  x' = A x + B u,  y = C x + D u
 * (firmware_sim/symbolic_kernel.py, method "zoh"): over a period with u held,
 *   s <- Ad s + Bd u,   [[Ad, Bd], [0, 1]] = expm([[A, B], [0, 0]] T)
 * computed per plant in Python (scipy.linalg.expm). No step-size error and no
 * stability limit from fast poles (a motor's electrical pole at a 1 ms period).
 *
 * Before this text: cg_math.h (CG_INLINE), #define NX, NY, NA (1: the state carries the integral of one
 * output, folded into Ad and Bd). Per plant, coef holds, row major:
 *   Ad (NS x NS), Bd (NS), C (NY x NX), D (NY), cv A^2 (NX), cv A B (1)
 * the last two giving the vibration output's acceleration  cv (A (A x + B u)).
 * Same entry points and cdef as rk4_ode.c; period and substeps are those Ad and
 * Bd were computed for (the arguments are ignored). -ffp-contract=off.
 */
#include <stddef.h>

#define NS (NX + NA)
#define NP (NS * NS + NS + NY * NX + NY + NX + 1)

CG_INLINE void plant_y(const double *coef, const double *s, double u, double *y)
{
    const double *c = coef + NS * NS + NS;
    const double *d = c + NY * NX;
    for (int i = 0; i < NY; ++i) {
        double acc = 0.0;
        for (int j = 0; j < NX; ++j) acc += c[i * NX + j] * s[j];
        y[i] = acc + d[i] * u;
    }
}

CG_INLINE double plant_acc(const double *coef, const double *s, double u)
{
    const double *a2 = coef + NS * NS + NS + NY * NX + NY;
    double acc = 0.0;
    for (int j = 0; j < NX; ++j) acc += a2[j] * s[j];
    return acc + a2[NX] * u;
}

CG_INLINE void advance(double *s, const double *coef, double u)
{
    const double *ad = coef;
    const double *bd = coef + NS * NS;
    double next[NS];
    for (int i = 0; i < NS; ++i) {
        double acc = 0.0;
        for (int j = 0; j < NS; ++j) acc += ad[i * NS + j] * s[j];
        next[i] = acc + bd[i] * u;
    }
    for (int i = 0; i < NS; ++i) s[i] = next[i];
}

void plant_outputs(const double *state, const double *coef, double u, double *y)
{
    plant_y(coef, state, u, y);
}

double plant_output(const double *state, const double *coef, double u, int i)
{
    double y[NY];
    plant_y(coef, state, u, y);
    return y[i];
}

void plant_step(double *state, const double *coef, double u, double period, int substeps, double *record,
                double *y, double *acc)
{
    (void)period;
    (void)substeps;
    if (record != NULL) {
        for (int i = 0; i < NS; ++i) record[i] = state[i];
    }
    if (y != NULL) plant_y(coef, state, u, y);
    if (acc != NULL) *acc = plant_acc(coef, state, u);
    advance(state, coef, u);
}

void plant_outputs_batch(int n, const double *state, const double *coef, const double *u, double *y)
{
    for (int j = 0; j < n; ++j) {
        plant_y(coef + (size_t)j * NP, state + (size_t)j * NS, u[j], y + (size_t)j * NY);
    }
}

void plant_step_batch(int n, double *state, const double *coef, const double *u, double period, int substeps,
                      double *y, double *acc)
{
    for (int j = 0; j < n; ++j) {
        plant_step(state + (size_t)j * NS, coef + (size_t)j * NP, u[j], period, substeps, NULL,
                   y != NULL ? y + (size_t)j * NY : NULL, acc != NULL ? acc + j : NULL);
    }
}

/* ---- one plant for the batched loop (lane_outputs.c and batch_loop.c, after this text) ---- */
#define LANE_NS NS
#define LANE_NC NP
#define LANE_NY NY
#define LANE_FIXED_STEP 1     /* one exact step per period, whatever the substeps */

CG_INLINE void lane_substep(const double *c, double *s, double u, double dt, const double *k1)
{
    (void)dt; (void)k1;
    advance(s, c, u);
}

int plant_state_size(void) { return NS; }
int plant_coef_size(void) { return NP; }
int plant_output_count(void) { return NY; }
