/* Closed-loop direct kinematics of the parallel structure: leg lengths in, x_p out (core). */
#ifndef TH_CLDK_H
#define TH_CLDK_H

#include "th_status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum { TH_CLDK_INVERSE = 0, TH_CLDK_TRANSPOSE = 1 } th_cldk_variant;
typedef enum { TH_INTEGRATOR_EULER = 0, TH_INTEGRATOR_HEUN = 1 } th_integrator;

typedef struct {
  int variant;        /* th_cldk_variant */
  int integrator;     /* th_integrator */
  th_real gain;        /* K > 0, 1/s */
  th_real dt;          /* integration step > 0, s */
  th_real min_rcond;   /* inverse variant: refuse J_p^-1 whose reciprocal condition is below this */
  int check_limits;   /* nonzero: refuse measured leg lengths outside the model's limits */
} th_cldk_options;

typedef struct {
  th_cldk_options opt;
  th_real x_p[3];     /* estimate for the next measurement */
  th_real error[3];   /* e = q_pd - k(x_p) at the last step, m */
  long steps;
} th_cldk_state;

/* Defaults: inverse variant, Euler, K = 0.5/dt (error halves every step), min_rcond TH_DEFAULT_MIN_RCOND (1e-4 in double, 1e-3 in float). */
th_status th_cldk_default_options(int variant, th_real dt, th_cldk_options* opt);
/* For the transpose variant: K = 0.5 / (dt ||J_p^-1(x_p)||_F^2), which keeps the Euler error
 * dynamics stable at x_p with margin (||.||_F^2 bounds the largest eigenvalue of J^-1 J^-T). */
th_status th_cldk_transpose_gain(const th_real x_p[3], th_real dt, th_real* gain);
th_status th_cldk_init(th_cldk_state* s, const th_cldk_options* opt, const th_real x_p0[3]);
/* One step with measured leg lengths q_pd and rates qdot_pd: writes the estimate x_p and its
 * rate xdot_p consistent with this measurement, then advances the state by dt. */
th_status th_cldk_step(th_cldk_state* s, const th_real q_pd[3], const th_real qdot_pd[3], th_real x_p[3], th_real xdot_p[3]);

#ifdef __cplusplus
}
#endif

#endif /* TH_CLDK_H */
