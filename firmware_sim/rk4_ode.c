/*
 * Fixed-step RK4 integration of  x' = f(x, u, p),  y = h(x, u, p)  for the
 * closed-loop simulator of a plant given as state equations
 * (firmware_sim/symbolic_kernel.py: the ode and lti plant kinds).
 *
 * The model-specific parts come before this text in the same translation unit,
 * generated from the model's sympy expressions (cse + ccode; every C name is an
 * index, p[i] / x[i] / u, never a name from the design file):
 *   #define NX <states>     #define NP <parameters>     #define NY <outputs>
 *   #define NA <0 or 1>     1: the state carries the integral of one output (plant_integrand)
 *   CG_INLINE void plant_f(const double *p, const double *x, double u, double *dx);
 *   CG_INLINE void plant_y(const double *p, const double *x, double u, double *y);
 *   CG_INLINE double plant_integrand(const double *p, const double *x, double u);
 *   CG_INLINE double plant_acc(const double *p, const double *x, double u);
 *       d^2/dt^2 of output ACC along the flow with u held (the second Lie
 *       derivative of h_ACC by f): the vibration output's acceleration.
 *
 * (CG_INLINE and the cg_sin / cg_cos the expressions call: cg_math.h, also before this text.)
 *
 * Per plant, coef holds the NP parameter values in the model's order; the state
 * is [x, integral] (NX + NA doubles). The RK4 step has the same structure and
 * operation order as rk4.c (the pendulum). Compiled with -ffp-contract=off like
 * all C of this project.
 */
#include <stddef.h>

#define NS (NX + NA)

CG_INLINE void deriv(const double *coef, const double *s, double u, double *ds)
{
    plant_f(coef, s, u, ds);
#if NA
    ds[NX] = plant_integrand(coef, s, u);
#endif
}

CG_INLINE void rk4(double *s, const double *coef, double u, double dt)
{
    double k1[NS], k2[NS], k3[NS], k4[NS], tmp[NS];
    const double half = 0.5 * dt;
    deriv(coef, s, u, k1);
    for (int i = 0; i < NS; ++i) tmp[i] = s[i] + half * k1[i];
    deriv(coef, tmp, u, k2);
    for (int i = 0; i < NS; ++i) tmp[i] = s[i] + half * k2[i];
    deriv(coef, tmp, u, k3);
    for (int i = 0; i < NS; ++i) tmp[i] = s[i] + dt * k3[i];
    deriv(coef, tmp, u, k4);
    for (int i = 0; i < NS; ++i) {
        s[i] = s[i] + (dt / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

CG_INLINE void advance(double *state, const double *coef, double u, double period, int substeps)
{
    const double dt = period / (double)substeps;
    for (int k = 0; k < substeps; ++k) {
        rk4(state, coef, u, dt);
    }
}

/* The NY outputs at the current state under input u. */
void plant_outputs(const double *state, const double *coef, double u, double *y)
{
    plant_y(coef, state, u, y);
}

/* Output i at the current state under input u (the sensor's read of one output). */
double plant_output(const double *state, const double *coef, double u, int i)
{
    double y[NY];
    plant_y(coef, state, u, y);
    return y[i];
}

/* One control period of one plant under a constant (zero-order-hold) input u.
 * Before stepping, each pointer that is not NULL receives, at the start of the
 * period under u: record the state (NS), y the outputs (NY), acc the
 * acceleration of output ACC. */
void plant_step(double *state, const double *coef, double u, double period, int substeps, double *record,
                double *y, double *acc)
{
    if (record != NULL) {
        for (int i = 0; i < NS; ++i) record[i] = state[i];
    }
    if (y != NULL) plant_y(coef, state, u, y);
    if (acc != NULL) *acc = plant_acc(coef, state, u);
    advance(state, coef, u, period, substeps);
}

/* The outputs of n plants (state n x NS, coef n x NP, u n) into y (n x NY). */
void plant_outputs_batch(int n, const double *state, const double *coef, const double *u, double *y)
{
    for (int j = 0; j < n; ++j) {
        plant_y(coef + (size_t)j * NP, state + (size_t)j * NS, u[j], y + (size_t)j * NY);
    }
}

/* One control period of n plants, as plant_step of each (y n x NY and acc n may be NULL). */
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
#define LANE_FIXED_STEP 0

/* One RK4 substep of dt (s). */
CG_INLINE void lane_substep(const double *c, double *s, double u, double dt, const double *k1)
{
    (void)k1;
    rk4(s, c, u, dt);
}

int plant_state_size(void) { return NS; }
int plant_coef_size(void) { return NP; }
int plant_output_count(void) { return NY; }
