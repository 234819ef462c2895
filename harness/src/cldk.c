/* Closed-loop direct kinematics of the parallel structure (the wrist is measured directly):
 *   inverse:   xdot_p = J_p(x_p) (qdot_pd + K e),   e = q_pd - k(x_p)
 *   transpose: xdot_p = J_p^-1(x_p)^T K e           (no inversion; usable near singularities)
 * integrated with explicit Euler or Heun (predictor on the measurement extrapolated by qdot). */
#include <math.h>

#include "th_cldk.h"
#include "th_dk.h"
#include "th_math.h"
#include "th_model.h"

/* The automatic transpose gain's default distance below its stability bound. */
#define DEFAULT_GAIN_MARGIN TH_R(2.0)

th_status th_cldk_default_options(int variant, th_real dt, th_cldk_options* opt) {
  th_status st;
  if (opt == NULL) {
    return TH_E_NULL;
  }
  st = th_check_step(dt);
  if (st != TH_OK) {
    return st;
  }
  if ((variant != (int)TH_CLDK_INVERSE) && (variant != (int)TH_CLDK_TRANSPOSE)) {
    return TH_E_PARAM;
  }
  opt->variant = variant;
  opt->integrator = (int)TH_INTEGRATOR_EULER;
  opt->gain = TH_R(0.5) / dt;
  opt->dt = dt;
  opt->min_rcond = TH_DEFAULT_MIN_RCOND;
  opt->check_limits = 1;
  opt->gain_auto = 0;
  if (variant == (int)TH_CLDK_TRANSPOSE) {
    opt->gain_auto = 1;
  }
  opt->gain_margin = DEFAULT_GAIN_MARGIN;
  opt->gain_refresh = TH_R(0.05);
  opt->min_separation = TH_R(1e-3);
  return TH_OK;
}

/* Largest eigenvalue of the symmetric 3x3 (a00, a11, a22, a01, a02, a12), closed form:
 * with q = tr/3 and B = (A - q I) / p, lambda_max = q + 2 p cos(acos(det(B) / 2) / 3). */
static th_real sym3_max_eig(const th_real a[6]) {
  const th_real q = (a[0] + a[1] + a[2]) / TH_R(3.0);
  const th_real off = (a[3] * a[3]) + (a[4] * a[4]) + (a[5] * a[5]);
  const th_real b0 = a[0] - q;
  const th_real b1 = a[1] - q;
  const th_real b2 = a[2] - q;
  th_real p;
  th_real r;
  th_real det;
  p = TH_SQRT(((b0 * b0) + (b1 * b1) + (b2 * b2) + (TH_R(2.0) * off)) / TH_R(6.0));
  if (!(p > TH_R(0.0))) {
    return q;
  }
  det = ((b0 * ((b1 * b2) - (a[5] * a[5]))) - (a[3] * ((a[3] * b2) - (a[5] * a[4])))) +
        (a[4] * ((a[3] * a[5]) - (b1 * a[4])));
  r = det / (TH_R(2.0) * p * p * p);
  if (r > TH_R(1.0)) {
    r = TH_R(1.0);
  }
  if (r < TH_R(-1.0)) {
    r = TH_R(-1.0);
  }
  return q + (TH_R(2.0) * p * TH_COS(TH_ACOS(r) / TH_R(3.0)));
}

th_status th_cldk_transpose_bound(const th_real x_p[3], th_real dt, th_real* bound) {
  th_real j[9];
  th_real a[6];
  th_real lmax;
  th_status st;
  if ((x_p == NULL) || (bound == NULL)) {
    return TH_E_NULL;
  }
  if (th_all_finite(x_p, 3) == 0) {
    return TH_E_NONFINITE;
  }
  st = th_check_step(dt);
  if (st != TH_OK) {
    return st;
  }
  st = TH_GEN(jac_p_inv, x_p, j);
  if (st != TH_OK) {
    return st;
  }
  /* A = J J^T, J column-major: A_ik = sum_m J[i + 3m] J[k + 3m] */
  a[0] = (j[0] * j[0]) + (j[3] * j[3]) + (j[6] * j[6]);
  a[1] = (j[1] * j[1]) + (j[4] * j[4]) + (j[7] * j[7]);
  a[2] = (j[2] * j[2]) + (j[5] * j[5]) + (j[8] * j[8]);
  a[3] = (j[0] * j[1]) + (j[3] * j[4]) + (j[6] * j[7]);
  a[4] = (j[0] * j[2]) + (j[3] * j[5]) + (j[6] * j[8]);
  a[5] = (j[1] * j[2]) + (j[4] * j[5]) + (j[7] * j[8]);
  lmax = sym3_max_eig(a);
  if (!(lmax > TH_R(0.0)) || (isfinite(lmax) == 0)) {
    return TH_E_SINGULAR;
  }
  *bound = TH_R(2.0) / (dt * lmax);
  return TH_OK;
}

th_status th_cldk_transpose_gain(const th_real x_p[3], th_real dt, th_real* gain) {
  th_real bound;
  th_status st;
  if (gain == NULL) {
    return TH_E_NULL;
  }
  st = th_cldk_transpose_bound(x_p, dt, &bound);
  if (st != TH_OK) {
    return st;
  }
  *gain = bound / DEFAULT_GAIN_MARGIN;
  return TH_OK;
}

static int auto_gain(const th_cldk_options* o) {
  return ((o->variant == (int)TH_CLDK_TRANSPOSE) && (o->gain_auto != 0)) ? 1 : 0;
}

static th_status cldk_check_options(const th_cldk_options* o) {
  if ((isfinite(o->gain) == 0) || (isfinite(o->dt) == 0) || (isfinite(o->min_rcond) == 0) ||
      (isfinite(o->gain_margin) == 0) || (isfinite(o->gain_refresh) == 0) || (isfinite(o->min_separation) == 0)) {
    return TH_E_NONFINITE;
  }
  if ((o->variant != (int)TH_CLDK_INVERSE) && (o->variant != (int)TH_CLDK_TRANSPOSE)) {
    return TH_E_PARAM;
  }
  if ((o->integrator != (int)TH_INTEGRATOR_EULER) && (o->integrator != (int)TH_INTEGRATOR_HEUN)) {
    return TH_E_PARAM;
  }
  if (((auto_gain(o) == 0) && !(o->gain > TH_R(0.0))) || !(o->dt > TH_R(0.0)) || !(o->min_rcond >= TH_R(0.0)) ||
      (o->min_rcond >= TH_R(1.0))) {
    return TH_E_PARAM;
  }
  if ((auto_gain(o) != 0) && (!(o->gain_margin > TH_R(1.0)) || !(o->gain_refresh > TH_R(0.0)))) {
    return TH_E_PARAM;
  }
  if (!(o->min_separation >= TH_R(0.0))) {
    return TH_E_PARAM;
  }
  return TH_OK;
}

/* The automatic gain at x_p: the stability bound over the margin. */
static th_status gain_at(const th_cldk_options* o, const th_real x_p[3], th_real* gain) {
  th_real bound;
  const th_status st = th_cldk_transpose_bound(x_p, o->dt, &bound);
  if (st == TH_OK) {
    *gain = bound / o->gain_margin;
  }
  return st;
}

th_status th_cldk_init(th_cldk_state* s, const th_cldk_options* opt, const th_real x_p0[3]) {
  th_real gain;
  th_status st;
  int i;
  if ((s == NULL) || (opt == NULL) || (x_p0 == NULL)) {
    return TH_E_NULL;
  }
  st = cldk_check_options(opt);
  if (st != TH_OK) {
    return st;
  }
  if (th_all_finite(x_p0, 3) == 0) {
    return TH_E_NONFINITE;
  }
  if (!TH_WITHIN(x_p0[2], TH_RADIAL_MIN, TH_RADIAL_MAX)) {
    return TH_E_RANGE;
  }
  gain = opt->gain;
  if (auto_gain(opt) != 0) {
    st = gain_at(opt, x_p0, &gain);
    if (st != TH_OK) {
      return st;
    }
  }
  s->opt = *opt;
  for (i = 0; i < 3; ++i) {
    s->x_p[i] = x_p0[i];
    s->gain_x_p[i] = x_p0[i];
    s->error[i] = TH_R(0.0);
  }
  s->gain = gain;
  s->steps = 0;
  return TH_OK;
}

th_status th_readings_to_joints(const th_real readings[6], th_real q[6]) {
  static const th_real legs[3] = TM_MACRO(LEG_OFFSETS_INIT);
  static const th_real wrist[3] = TM_MACRO(WRIST_OFFSETS_INIT);
  int i;
  if ((readings == NULL) || (q == NULL)) {
    return TH_E_NULL;
  }
  if (th_all_finite(readings, 6) == 0) {
    return TH_E_NONFINITE;
  }
  for (i = 0; i < 6; ++i) {
    q[i] = readings[i] + ((i < 3) ? legs[i] : wrist[i - 3]);
  }
  return TH_OK;
}

th_status th_leg_readings_to_lengths(const th_real readings[3], th_real q_p[3]) {
  static const th_real legs[3] = TM_MACRO(LEG_OFFSETS_INIT);
  int i;
  if ((readings == NULL) || (q_p == NULL)) {
    return TH_E_NULL;
  }
  if (th_all_finite(readings, 3) == 0) {
    return TH_E_NONFINITE;
  }
  for (i = 0; i < 3; ++i) {
    q_p[i] = readings[i] + legs[i];
  }
  return TH_OK;
}

th_status th_cldk_init_from_legs(th_cldk_state* s, const th_cldk_options* opt, const th_real readings[3],
                                 const th_real hint[3], int* n_within) {
  static const th_real home[6] = TM_MACRO(HOME_INIT);
  th_real x0[3];
  th_real q_p[3];
  int i;
  int count;
  th_status st;
  if ((s == NULL) || (opt == NULL) || (readings == NULL)) {
    return TH_E_NULL;
  }
  st = cldk_check_options(opt);
  if (st != TH_OK) {
    return st;
  }
  if ((th_all_finite(readings, 3) == 0) || ((hint != NULL) && (th_all_finite(hint, 3) == 0))) {
    return TH_E_NONFINITE;
  }
  st = th_leg_readings_to_lengths(readings, q_p);
  if (st != TH_OK) {
    return st;
  }
  if (opt->check_limits != 0) {
    for (i = 0; i < 3; ++i) {
      if (!TH_WITHIN(q_p[i], TH_LEG_MIN, TH_LEG_MAX)) {
        return TH_E_RANGE;
      }
    }
  }
  st = th_dk_nearest(q_p, (hint != NULL) ? hint : home, opt->min_separation, x0, &count);
  if (st != TH_OK) {
    return st;
  }
  st = th_cldk_init(s, opt, x0);
  if (st != TH_OK) {
    return st;
  }
  if (n_within != NULL) {
    *n_within = count;
  }
  return TH_OK;
}

/* xdot_p for the estimate x_p against the measurement (q_pd, qdot_pd) with gain K; e receives
 * the error. */
static th_status cldk_rate(const th_cldk_options* o, th_real gain, const th_real x_p[3], const th_real q_pd[3],
                           const th_real qdot_pd[3], th_real xdot_p[3], th_real e[3]) {
  th_status st;
  if (o->variant == (int)TH_CLDK_TRANSPOSE) {
    st = TH_GEN(cldk_transpose_rate, x_p, q_pd, &gain, xdot_p, e);
    if (st != TH_OK) {
      return st;
    }
  } else {
    th_real rcond;
    st = TH_GEN(cldk_inverse_rate, x_p, q_pd, qdot_pd, &gain, xdot_p, e, &rcond);
    if (st != TH_OK) {
      return st;
    }
    /* Checked before the rate is used: near the singular set it is huge or not finite. */
    if (!(rcond >= o->min_rcond) || !(rcond > TH_R(0.0))) {
      return TH_E_SINGULAR;
    }
  }
  return ((th_all_finite(xdot_p, 3) != 0) && (th_all_finite(e, 3) != 0)) ? TH_OK : TH_E_DIVERGED;
}

th_status th_cldk_step(th_cldk_state* s, const th_real readings[3], const th_real qdot_pd[3], th_real x_p[3],
                       th_real xdot_p[3]) {
  const th_cldk_options* o;
  th_real rate[3];
  th_real e[3];
  th_real next[3];
  th_real gain;
  th_real q_pd[3];
  th_status st;
  int i;
  int refresh = 0;
  if ((s == NULL) || (readings == NULL) || (qdot_pd == NULL) || (x_p == NULL) || (xdot_p == NULL)) {
    return TH_E_NULL;
  }
  if ((th_all_finite(readings, 3) == 0) || (th_all_finite(qdot_pd, 3) == 0)) {
    return TH_E_NONFINITE;
  }
  st = th_leg_readings_to_lengths(readings, q_pd);
  if (st != TH_OK) {
    return st;
  }
  o = &s->opt;
  if (o->check_limits != 0) {
    for (i = 0; i < 3; ++i) {
      if (!TH_WITHIN(q_pd[i], TH_LEG_MIN, TH_LEG_MAX)) {
        return TH_E_RANGE;
      }
    }
  }
  gain = s->gain;
  if (auto_gain(o) != 0) {
    for (i = 0; i < 3; ++i) {
      if (TH_FABS(s->x_p[i] - s->gain_x_p[i]) > o->gain_refresh) {
        refresh = 1;
      }
    }
    if (refresh != 0) {
      st = gain_at(o, s->x_p, &gain);
      if (st != TH_OK) {
        return st;
      }
    }
  }
  st = cldk_rate(o, gain, s->x_p, q_pd, qdot_pd, rate, e);
  if (st != TH_OK) {
    return st;
  }
  if (o->integrator == (int)TH_INTEGRATOR_HEUN) {
    th_real pred[3];
    th_real q_next[3];
    th_real rate2[3];
    th_real e2[3];
    for (i = 0; i < 3; ++i) {
      pred[i] = s->x_p[i] + (o->dt * rate[i]);
      q_next[i] = q_pd[i] + (o->dt * qdot_pd[i]);
    }
    st = cldk_rate(o, gain, pred, q_next, qdot_pd, rate2, e2);
    if (st != TH_OK) {
      return st;
    }
    for (i = 0; i < 3; ++i) {
      next[i] = s->x_p[i] + (TH_R(0.5) * o->dt * (rate[i] + rate2[i]));
    }
  } else {
    for (i = 0; i < 3; ++i) {
      next[i] = s->x_p[i] + (o->dt * rate[i]);
    }
  }
  if (th_all_finite(next, 3) == 0) {
    return TH_E_DIVERGED;
  }
  for (i = 0; i < 3; ++i) {
    if (refresh != 0) {
      s->gain_x_p[i] = s->x_p[i];
    }
    x_p[i] = s->x_p[i];
    xdot_p[i] = rate[i];
    s->error[i] = e[i];
    s->x_p[i] = next[i];
  }
  s->gain = gain;
  s->steps++;
  return TH_OK;
}
