/* Simulation only: the robot as the approximate dynamic model, and compliant planes. */
#include <math.h>
#include <string.h>

#include "th_sim.h"
#include "th_math.h"
#include "th_model.h"

th_status th_contact_wrench(const th_environment* env, const th_real p_e[3], const th_real pdot_e[3], th_real t,
                      th_real h[6]) {
  th_real out[6] = {TH_R(0.0), TH_R(0.0), TH_R(0.0), TH_R(0.0), TH_R(0.0), TH_R(0.0)};
  int i;
  int k;
  if ((env == NULL) || (p_e == NULL) || (pdot_e == NULL) || (h == NULL)) {
    return TH_E_NULL;
  }
  if ((th_all_finite(p_e, 3) == 0) || (th_all_finite(pdot_e, 3) == 0) || (isfinite(t) == 0)) {
    return TH_E_NONFINITE;
  }
  if ((env->n_planes < 0) || (env->n_planes > TH_MAX_PLANES) || (env->n_disturbances < 0) ||
      (env->n_disturbances > TH_MAX_DISTURBANCES)) {
    return TH_E_CAPACITY;
  }
  for (i = 0; i < env->n_planes; ++i) {
    const th_plane* pl = &env->planes[i];
    th_real rel[3];
    th_real n = th_norm3(pl->normal);
    th_real unit[3];
    th_real depth;
    th_real rate;
    th_real lambda;
    if ((th_all_finite(pl->point, 3) == 0) || (th_all_finite(pl->normal, 3) == 0) || (isfinite(pl->stiffness) == 0) ||
        (isfinite(pl->damping) == 0)) {
      return TH_E_NONFINITE;
    }
    if (!(n > TH_R(0.0)) || (pl->stiffness < TH_R(0.0)) || (pl->damping < TH_R(0.0))) {
      return TH_E_PARAM;
    }
    for (k = 0; k < 3; ++k) {
      rel[k] = p_e[k] - pl->point[k];
      unit[k] = pl->normal[k] / n;
    }
    depth = -th_dot3(rel, unit);
    if (depth <= TH_R(0.0)) {
      continue;
    }
    rate = -th_dot3(pdot_e, unit);
    /* Unilateral and frictionless: the surface pushes the tool out along its normal, never pulls. */
    lambda = (pl->stiffness * depth) + (pl->damping * rate);
    if (lambda <= TH_R(0.0)) {
      continue;
    }
    for (k = 0; k < 3; ++k) {
      out[k] -= lambda * unit[k];
    }
  }
  for (i = 0; i < env->n_disturbances; ++i) {
    const th_disturbance* dist = &env->disturbances[i];
    if ((th_all_finite(dist->wrench, 6) == 0) || (isnan(dist->t_start) != 0) || (isnan(dist->t_end) != 0)) {
      return TH_E_NONFINITE;
    }
    if ((t >= dist->t_start) && (t < dist->t_end)) {
      for (k = 0; k < 6; ++k) {
        out[k] += dist->wrench[k];
      }
    }
  }
  if (th_all_finite(out, 6) == 0) {
    return TH_E_DIVERGED;
  }
  (void)memcpy(h, out, sizeof out);
  return TH_OK;
}

th_status th_plant_accel(int model, const th_real x[6], const th_real xdot[6], const th_real tau[6],
                         const th_real h[6], th_real xddot[6]) {
  th_real jinv[9];
  th_real gamma[6];
  th_real j[36];
  th_real out[6];
  int i;
  int k;
  th_status st;
  if ((x == NULL) || (xdot == NULL) || (tau == NULL) || (h == NULL) || (xddot == NULL)) {
    return TH_E_NULL;
  }
  if ((th_all_finite(x, 6) == 0) || (th_all_finite(xdot, 6) == 0) || (th_all_finite(tau, 6) == 0) ||
      (th_all_finite(h, 6) == 0)) {
    return TH_E_NONFINITE;
  }
  st = th_m_check_dynamics_model(model);
  if (st != TH_OK) {
    return st;
  }
  /* gamma = J^-T tau: gamma_p = (J_p^-1)^T tau_p needs no inverse in this direction. */
  st = TH_GEN(jac_p_inv, x, jinv);
  if (st != TH_OK) {
    return st;
  }
  th_mat3_tmul_vec(jinv, tau, gamma);
  for (i = 3; i < 6; ++i) {
    gamma[i] = tau[i];
  }
  /* The contact wrench enters as -J_e^T h. */
  st = TH_GEN(jac_e, x, j);
  if (st != TH_OK) {
    return st;
  }
  for (i = 0; i < 6; ++i) {
    for (k = 0; k < 6; ++k) {
      gamma[i] -= j[k + (6 * i)] * h[k];
    }
  }
  st = th_m_forward_dynamics(model, x, xdot, gamma, out);
  if (st != TH_OK) {
    return st;
  }
  if (th_all_finite(out, 6) == 0) {
    return TH_E_DIVERGED;
  }
  (void)memcpy(xddot, out, sizeof out);
  return TH_OK;
}
