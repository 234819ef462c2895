/* Closed-loop direct kinematics of the parallel structure (the wrist is measured directly):
 *   inverse:   xdot_p = J_p(x_p) (qdot_pd + K e),   e = q_pd - k(x_p)
 *   transpose: xdot_p = J_p^-1(x_p)^T K e           (no inversion; usable near singularities)
 * integrated with explicit Euler or Heun (predictor on the measurement extrapolated by qdot). */
#include <math.h>

#include "th_cldk.h"
#include "th_math.h"
#include "th_model.h"

th_status th_cldk_default_options(int variant, th_real dt, th_cldk_options* opt) {
  if (!opt) return TH_E_NULL;
  if (!isfinite(dt)) return TH_E_NONFINITE;
  if (!(dt > 0)) return TH_E_PARAM;
  if (variant != TH_CLDK_INVERSE && variant != TH_CLDK_TRANSPOSE) return TH_E_PARAM;
  opt->variant = variant;
  opt->integrator = TH_INTEGRATOR_EULER;
  opt->gain = TH_R(0.5) / dt;
  opt->dt = dt;
  opt->min_rcond = TH_DEFAULT_MIN_RCOND;
  opt->check_limits = 1;
  return TH_OK;
}

th_status th_cldk_transpose_gain(const th_real x_p[3], th_real dt, th_real* gain) {
  th_real jinv[9], fro = 0;
  int i, st;
  if (!x_p || !gain) return TH_E_NULL;
  if (!th_all_finite(x_p, 3) || !isfinite(dt)) return TH_E_NONFINITE;
  if (!(dt > 0)) return TH_E_PARAM;
  if ((st = TH_GEN(jac_p_inv, x_p, jinv)) != TH_OK) return st;
  for (i = 0; i < 9; ++i) fro += jinv[i] * jinv[i];
  if (!(fro > 0) || !isfinite(fro)) return TH_E_SINGULAR;
  *gain = TH_R(0.5) / (dt * fro);
  return TH_OK;
}

static int check_options(const th_cldk_options* o) {
  if (!isfinite(o->gain) || !isfinite(o->dt) || !isfinite(o->min_rcond)) return TH_E_NONFINITE;
  if (o->variant != TH_CLDK_INVERSE && o->variant != TH_CLDK_TRANSPOSE) return TH_E_PARAM;
  if (o->integrator != TH_INTEGRATOR_EULER && o->integrator != TH_INTEGRATOR_HEUN) return TH_E_PARAM;
  if (!(o->gain > 0) || !(o->dt > 0) || !(o->min_rcond >= 0) || o->min_rcond >= 1) return TH_E_PARAM;
  return TH_OK;
}

th_status th_cldk_init(th_cldk_state* s, const th_cldk_options* opt, const th_real x_p0[3]) {
  int st, i;
  if (!s || !opt || !x_p0) return TH_E_NULL;
  if ((st = check_options(opt)) != TH_OK) return st;
  if (!th_all_finite(x_p0, 3)) return TH_E_NONFINITE;
  if (x_p0[2] < TH_RADIAL_MIN || x_p0[2] > TH_RADIAL_MAX) return TH_E_RANGE;
  s->opt = *opt;
  for (i = 0; i < 3; ++i) {
    s->x_p[i] = x_p0[i];
    s->error[i] = 0;
  }
  s->steps = 0;
  return TH_OK;
}

/* xdot_p for the estimate x_p against the measurement (q_pd, qdot_pd); e receives the error. */
static int cldk_rate(const th_cldk_options* o, const th_real x_p[3], const th_real q_pd[3], const th_real qdot_pd[3],
                     th_real xdot_p[3], th_real e[3]) {
  int st;
  if (o->variant == TH_CLDK_TRANSPOSE) {
    if ((st = TH_GEN(cldk_transpose_rate, x_p, q_pd, &o->gain, xdot_p, e)) != TH_OK) return st;
  } else {
    th_real rcond;
    if ((st = TH_GEN(cldk_inverse_rate, x_p, q_pd, qdot_pd, &o->gain, xdot_p, e, &rcond)) != TH_OK) return st;
    /* Checked before the rate is used: near the singular set it is huge or not finite. */
    if (!(rcond >= o->min_rcond) || !(rcond > 0)) return TH_E_SINGULAR;
  }
  return th_all_finite(xdot_p, 3) && th_all_finite(e, 3) ? TH_OK : TH_E_DIVERGED;
}

th_status th_cldk_step(th_cldk_state* s, const th_real q_pd[3], const th_real qdot_pd[3], th_real x_p[3], th_real xdot_p[3]) {
  const th_cldk_options* o;
  th_real rate[3], e[3], next[3];
  int st, i;
  if (!s || !q_pd || !qdot_pd || !x_p || !xdot_p) return TH_E_NULL;
  if (!th_all_finite(q_pd, 3) || !th_all_finite(qdot_pd, 3)) return TH_E_NONFINITE;
  o = &s->opt;
  if (o->check_limits)
    for (i = 0; i < 3; ++i)
      if (q_pd[i] < TH_LEG_MIN || q_pd[i] > TH_LEG_MAX) return TH_E_RANGE;
  if ((st = cldk_rate(o, s->x_p, q_pd, qdot_pd, rate, e)) != TH_OK) return st;
  if (o->integrator == TH_INTEGRATOR_HEUN) {
    th_real pred[3], q_next[3], rate2[3], e2[3];
    for (i = 0; i < 3; ++i) {
      pred[i] = s->x_p[i] + o->dt * rate[i];
      q_next[i] = q_pd[i] + o->dt * qdot_pd[i];
    }
    if ((st = cldk_rate(o, pred, q_next, qdot_pd, rate2, e2)) != TH_OK) return st;
    for (i = 0; i < 3; ++i) next[i] = s->x_p[i] + TH_R(0.5) * o->dt * (rate[i] + rate2[i]);
  } else {
    for (i = 0; i < 3; ++i) next[i] = s->x_p[i] + o->dt * rate[i];
  }
  if (!th_all_finite(next, 3)) return TH_E_DIVERGED;
  for (i = 0; i < 3; ++i) {
    x_p[i] = s->x_p[i];
    xdot_p[i] = rate[i];
    s->error[i] = e[i];
    s->x_p[i] = next[i];
  }
  s->steps++;
  return TH_OK;
}
