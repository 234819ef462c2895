/* Simulation only: the robot as the approximate dynamic model, and compliant planes. */
#include <math.h>
#include <string.h>

#include "th_sim.h"
#include "th_math.h"
#include "th_model.h"

th_status th_contact_wrench(const th_environment* env, const th_real p_e[3], const th_real pdot_e[3], th_real t,
                      th_real h[6]) {
  th_real out[6] = {0, 0, 0, 0, 0, 0};
  int i, k;
  if (!env || !p_e || !pdot_e || !h) return TH_E_NULL;
  if (!th_all_finite(p_e, 3) || !th_all_finite(pdot_e, 3) || !isfinite(t)) return TH_E_NONFINITE;
  if (env->n_planes < 0 || env->n_planes > TH_MAX_PLANES || env->n_disturbances < 0 ||
      env->n_disturbances > TH_MAX_DISTURBANCES)
    return TH_E_CAPACITY;
  for (i = 0; i < env->n_planes; ++i) {
    const th_plane* pl = &env->planes[i];
    th_real rel[3], n = th_norm3(pl->normal), unit[3], depth, rate, lambda;
    if (!th_all_finite(pl->point, 3) || !th_all_finite(pl->normal, 3) || !isfinite(pl->stiffness) ||
        !isfinite(pl->damping))
      return TH_E_NONFINITE;
    if (!(n > 0) || pl->stiffness < 0 || pl->damping < 0) return TH_E_PARAM;
    for (k = 0; k < 3; ++k) {
      rel[k] = p_e[k] - pl->point[k];
      unit[k] = pl->normal[k] / n;
    }
    depth = -th_dot3(rel, unit);
    if (depth <= 0) continue;
    rate = -th_dot3(pdot_e, unit);
    /* Unilateral and frictionless: the surface pushes the tool out along its normal, never pulls. */
    lambda = pl->stiffness * depth + pl->damping * rate;
    if (lambda <= 0) continue;
    for (k = 0; k < 3; ++k) out[k] -= lambda * unit[k];
  }
  for (i = 0; i < env->n_disturbances; ++i) {
    const th_disturbance* dist = &env->disturbances[i];
    if (!th_all_finite(dist->wrench, 6) || isnan(dist->t_start) || isnan(dist->t_end)) return TH_E_NONFINITE;
    if (t >= dist->t_start && t < dist->t_end)
      for (k = 0; k < 6; ++k) out[k] += dist->wrench[k];
  }
  if (!th_all_finite(out, 6)) return TH_E_DIVERGED;
  memcpy(h, out, sizeof out);
  return TH_OK;
}

th_status th_plant_accel(int model, const th_real x[6], const th_real xdot[6], const th_real tau[6],
                         const th_real h[6], th_real xddot[6]) {
  th_real jinv[9], gamma[6], j[36], out[6];
  int i, k, st;
  if (!x || !xdot || !tau || !h || !xddot) return TH_E_NULL;
  if (!th_all_finite(x, 6) || !th_all_finite(xdot, 6) || !th_all_finite(tau, 6) || !th_all_finite(h, 6))
    return TH_E_NONFINITE;
  if ((st = th_m_check_dynamics_model(model)) != TH_OK) return st;
  /* gamma = J^-T tau: gamma_p = (J_p^-1)^T tau_p needs no inverse in this direction. */
  if ((st = TH_GEN(jac_p_inv, x, jinv)) != TH_OK) return st;
  th_mat3_tmul_vec(jinv, tau, gamma);
  for (i = 3; i < 6; ++i) gamma[i] = tau[i];
  /* The contact wrench enters as -J_e^T h. */
  if ((st = TH_GEN(jac_e, x, j)) != TH_OK) return st;
  for (i = 0; i < 6; ++i)
    for (k = 0; k < 6; ++k) gamma[i] -= j[k + 6 * i] * h[k];
  if ((st = th_m_forward_dynamics(model, x, xdot, gamma, out)) != TH_OK) return st;
  if (!th_all_finite(out, 6)) return TH_E_DIVERGED;
  memcpy(xddot, out, sizeof out);
  return TH_OK;
}
