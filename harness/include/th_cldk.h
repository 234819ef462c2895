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
  th_real gain;        /* K > 0, 1/s; for the transpose variant used only when gain_auto is 0 */
  th_real dt;          /* integration step > 0, s */
  th_real min_rcond;   /* inverse variant: refuse J_p^-1 whose reciprocal condition is below this */
  int check_limits;   /* nonzero: refuse measured leg lengths outside the model's limits */
  int gain_auto;      /* transpose variant, nonzero: K = th_cldk_transpose_bound / gain_margin at the
                       * estimate, evaluated at init and again whenever the estimate has moved more
                       * than gain_refresh (in each of alpha, beta, r) from where it last was */
  th_real gain_margin;   /* > 1: how far below the stability bound the automatic gain stays */
  th_real gain_refresh;  /* > 0, rad and m */
  th_real min_separation; /* th_cldk_init_from_legs: two solutions within limits closer than this
                           * (Euclidean in (alpha, beta, r), rad and m) are too close to tell apart */
} th_cldk_options;

typedef struct {
  th_cldk_options opt;
  th_real x_p[3];     /* estimate for the next measurement */
  th_real error[3];   /* e = q_pd - k(x_p) at the last step, m */
  long steps;
  th_real gain;       /* the gain in use, 1/s (opt.gain, or the automatic one) */
  th_real gain_x_p[3]; /* where the automatic gain was last evaluated */
} th_cldk_state;

/* Defaults: Euler, check_limits, min_rcond TH_DEFAULT_MIN_RCOND (1e-4 in double, 1e-3 in
 * float), min_separation 1e-3. Inverse variant: K = 0.5/dt (the error halves every step).
 * Transpose variant: gain_auto with gain_margin 2 and gain_refresh 0.05 (docs/harness.md,
 * "The transpose variant's gain"). */
th_status th_cldk_default_options(int variant, th_real dt, th_cldk_options* opt);
/* The transpose variant's stability bound at x_p: its linearised error obeys
 * e_{k+1} = (I - dt K J_p^-1 J_p^-T) e_k for Euler, and Heun's amplification 1 - h + h^2/2 has
 * the same real interval, so both are stable iff K < 2 / (dt lambda_max(J_p^-1 J_p^-T)), the
 * largest eigenvalue in closed form (3x3 symmetric). */
th_status th_cldk_transpose_bound(const th_real x_p[3], th_real dt, th_real* bound);
/* The default transpose gain at x_p: the bound / 2, which puts the stiffest error mode at
 * h = dt K lambda_max = 1 (dead-beat for Euler, halved every step for Heun). */
th_status th_cldk_transpose_gain(const th_real x_p[3], th_real dt, th_real* gain);
th_status th_cldk_init(th_cldk_state* s, const th_cldk_options* opt, const th_real x_p0[3]);
/* True joint values from sensor readings (spec section 4, [calibration]): q_i = readings_i +
 * offset_i, the model's leg length offsets (m) for q1..q3 and wrist angle offsets (rad) for
 * q4..q6 (the generated header's LEG_OFFSETS_INIT and WRIST_OFFSETS_INIT, zero for a model
 * without [calibration]). readings and q may be the same array. TH_E_NULL for a NULL pointer,
 * TH_E_NONFINITE for a non-finite reading (q is then unchanged). */
th_status th_readings_to_joints(const th_real readings[6], th_real q[6]);
/* The same for the three leg length readings alone: q_p_i = readings_i + leg offset_i (m). */
th_status th_leg_readings_to_lengths(const th_real readings[3], th_real q_p[3]);
/* Starts the CLDK from the measured leg lengths alone (readings: th_leg_readings_to_lengths
 * adds the calibration offsets first, and every check is on the true lengths): every direct-kinematics solution
 * (th_dk_all), and of those within the model's limits the one nearest hint (the last known
 * x_p; NULL: the model's home pose), Euclidean in (alpha, beta, r) with the angles wrapped.
 * *n_within (may be NULL) receives how many solutions were within limits. TH_E_UNREACHABLE
 * if none is, TH_E_AMBIGUOUS if another one within limits is closer than opt->min_separation
 * to the chosen one (near the parallel singular set, where solutions coalesce and the
 * measurement cannot tell them apart); TH_E_RANGE if check_limits and a leg length is outside
 * its limits. */
th_status th_cldk_init_from_legs(th_cldk_state* s, const th_cldk_options* opt, const th_real q_p[3],
                                 const th_real hint[3], int* n_within);
/* One step with measured leg lengths q_pd (readings: the calibration offsets are added first,
 * th_leg_readings_to_lengths) and rates qdot_pd: writes the estimate x_p and its rate xdot_p
 * consistent with this measurement, then advances the state by dt. */
th_status th_cldk_step(th_cldk_state* s, const th_real q_pd[3], const th_real qdot_pd[3], th_real x_p[3], th_real xdot_p[3]);

#ifdef __cplusplus
}
#endif

#endif /* TH_CLDK_H */
