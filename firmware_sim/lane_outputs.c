/*
 * The batched loop's view of a plant given as state equations (rk4_ode.c and zoh.c: both have
 * plant_y and plant_acc), included after either and before batch_loop.c
 * (firmware_sim/symbolic_kernel.py).
 */

/* Output `index` at the current state under the held input (what the sensor reads). */
CG_INLINE double lane_measured(const double *c, const double *s, double u_held, int index)
{
    double y[NY];
    plant_y(c, s, u_held, y);
    return y[index];
}

/* At the start of the period under u: the outputs into y (NY) and the vibration output's
 * acceleration into acc, as plant_step; k1 is zeroed, not used (the step computes its own). */
CG_INLINE void lane_begin(const double *c, const double *s, double u, double *y, double *acc, double *k1)
{
    for (int i = 0; i < NS; ++i) k1[i] = 0.0;
    plant_y(c, s, u, y);
    *acc = plant_acc(c, s, u);
}
