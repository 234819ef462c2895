/* Model-based 6-DOF impedance control (Caccavale, Siciliano, Villani), equations (10)-(21):
 *   outer loop: M_p dp'' + D_p dp' + K_p dp = f,  dp = p_d - p_c;
 *               M_o dw' + D_o dw + K'_o eps = mu (compliant frame c), K'_o = 2 E^T(eta, eps) K_o,
 *               with (eta, eps) the quaternion of R_c^T R_d and dw = R_c^T (w_d - w_c);
 *   inner loop: a_p = pdd_c + K_Dp (pd_c - pd_e) + K_Pp (p_c - p_e),
 *               a_o = wd_c + K_Do (w_c - w_e) + K_Po eps_ec (quaternion of R_e^T R_c, base frame);
 *   y = J_e^-1 (a - Jdot_e xdot) (J_e^-1 generated in closed form by the wrist's 3x3 blocks),  gamma = B y + C xdot + g + J_e^T h,  tau = J^T gamma.
 * The impedance state is the deviation of c from d, so with no wrench it stays exactly zero.
 * The classical baseline (orientation = TH_ORIENTATION_EULER_*) replaces (19) by
 *   M_o phi'' + D_o phi' + K_o phi = T^T(phi) mu_c,  R(phi) = R_c^T R_d,  dw = T(phi) phi',
 * R(phi), T(phi) and Tdot phi' generated (N_euler_zyz_impedance, N_euler_zyx_impedance). */
#include <math.h>
#include <string.h>

#include "ctrl_steps.h"
#include "th_math.h"
#include "th_model.h"

static int check_positive3(const th_real* v) {
  int i;
  for (i = 0; i < 3; ++i) {
    if (!(v[i] > TH_R(0.0))) {
      return 0;
    }
  }
  return 1;
}

static th_status check_params(const th_ctrl_params* p) {
  const th_real* all[10];
  int i;
  all[0] = p->kp_position;
  all[1] = p->kd_position;
  all[2] = p->kp_orientation;
  all[3] = p->kd_orientation;
  all[4] = p->mass;
  all[5] = p->damping;
  all[6] = p->stiffness;
  all[7] = p->rot_mass;
  all[8] = p->rot_damping;
  all[9] = p->rot_stiffness;
  for (i = 0; i < 10; ++i) {
    if (th_all_finite(all[i], 3) == 0) {
      return TH_E_NONFINITE;
    }
  }
  if ((isfinite(p->dt) == 0) || (isfinite(p->min_rcond) == 0) || (isfinite(p->damping_factor) == 0)) {
    return TH_E_NONFINITE;
  }
  for (i = 0; i < 10; ++i) {
    if (check_positive3(all[i]) == 0) {
      return TH_E_PARAM;
    }
  }
  if (!(p->dt > TH_R(0.0)) || !(p->min_rcond >= TH_R(0.0)) || !(p->min_rcond < TH_R(1.0))) {
    return TH_E_PARAM;
  }
  if ((p->singular_policy != (int)TH_SINGULAR_REFUSE) && (p->singular_policy != (int)TH_SINGULAR_DAMPED)) {
    return TH_E_PARAM;
  }
  if ((p->singular_policy == (int)TH_SINGULAR_DAMPED) && !(p->damping_factor > TH_R(0.0))) {
    return TH_E_PARAM;
  }
  if ((p->use_base_params != 0) && (p->use_base_params != 1)) {
    return TH_E_PARAM;
  }
  if ((p->orientation != (int)TH_ORIENTATION_QUATERNION) && (p->orientation != (int)TH_ORIENTATION_EULER_ZYZ) &&
      (p->orientation != (int)TH_ORIENTATION_EULER_ZYX)) {
    return TH_E_PARAM;
  }
  if ((p->separate_passes != 0) && (p->separate_passes != 1)) {
    return TH_E_PARAM;
  }
  if (p->use_base_params != 0) {
    if (th_all_finite(p->base_params, TH_N_BASE) == 0) {
      return TH_E_NONFINITE;
    }
    if (p->dynamics_model != (int)TH_PARAM_FAMILY) {
      return TH_E_PARAM;
    }
  }
  return th_m_check_dynamics_model(p->dynamics_model);
}

static th_status check_motion(const th_frame_motion* m) {
  if ((th_all_finite(m->p, 3) == 0) || (th_all_finite(m->v, 3) == 0) || (th_all_finite(m->a, 3) == 0) ||
      (th_all_finite(m->quat, 4) == 0) || (th_all_finite(m->w, 3) == 0) || (th_all_finite(m->wdot, 3) == 0)) {
    return TH_E_NONFINITE;
  }
  if (TH_FABS(th_quat_norm(m->quat) - TH_R(1.0)) > TH_UNIT_TOL) {
    return TH_E_NOT_UNIT;
  }
  return TH_OK;
}

th_status th_ctrl_default_params(th_real dt, th_ctrl_params* par) {
  th_ctrl_params p;
  int i;
  th_status st;
  if (par == NULL) {
    return TH_E_NULL;
  }
  st = th_check_step(dt);
  if (st != TH_OK) {
    return st;
  }
  (void)memset(&p, 0, sizeof p);
  for (i = 0; i < 3; ++i) {
    p.kp_position[i] = TH_R(2500.0);
    p.kp_orientation[i] = TH_R(2500.0);
    p.kd_position[i] = TH_R(100.0);
    p.kd_orientation[i] = TH_R(100.0);
    p.mass[i] = TH_R(5.0);
    p.damping[i] = TH_R(300.0);
    p.stiffness[i] = TH_R(1000.0);
    p.rot_mass[i] = TH_R(0.5);
    p.rot_damping[i] = TH_R(20.0);
    p.rot_stiffness[i] = TH_R(50.0);
  }
  p.dt = dt;
  p.min_rcond = TH_DEFAULT_MIN_RCOND;
  p.singular_policy = (int)TH_SINGULAR_DAMPED;
  p.damping_factor = TH_R(0.05);
  (void)th_model_base_params(p.base_params);
  *par = p;
  return TH_OK;
}

th_status th_ctrl_init(th_ctrl_state* s, const th_ctrl_params* par, const th_frame_motion* desired) {
  th_status st;
  if ((s == NULL) || (par == NULL) || (desired == NULL)) {
    return TH_E_NULL;
  }
  st = check_params(par);
  if (st != TH_OK) {
    return st;
  }
  st = check_motion(desired);
  if (st != TH_OK) {
    return st;
  }
  (void)memset(s, 0, sizeof *s);
  s->par = *par;
  s->q_dc[0] = TH_R(1.0);
  s->c = *desired;
  return TH_OK;
}

th_status th_ctrl_step(th_ctrl_state* s, const th_real x[6], const th_real xdot[6], const th_real h[6],
                 const th_frame_motion* d, th_real tau[6], th_ctrl_diag* diag) {
  const th_ctrl_params* p;
  th_status st;
  if ((s == NULL) || (x == NULL) || (xdot == NULL) || (h == NULL) || (d == NULL) || (tau == NULL)) {
    return TH_E_NULL;
  }
  if ((th_all_finite(x, 6) == 0) || (th_all_finite(xdot, 6) == 0) || (th_all_finite(h, 6) == 0)) {
    return TH_E_NONFINITE;
  }
  st = check_motion(d);
  if (st != TH_OK) {
    return st;
  }
  p = &s->par;
  if ((p->orientation == (int)TH_ORIENTATION_QUATERNION) && (p->use_base_params == 0) &&
      (p->dynamics_model == (int)TH_MODEL_APPROXIMATE) && (p->separate_passes == 0)) {
    int taken = 0;
    st = th_ctrl_fused_step(s, x, xdot, h, d, tau, diag, &taken);
    if ((st != TH_OK) || (taken != 0)) {
      return st;
    }
  }
  return th_ctrl_separate_step(s, x, xdot, h, d, tau, diag);
}

th_status th_ctrl_task_length(th_real* length) {
  if (length == NULL) {
    return TH_E_NULL;
  }
  *length = TM_MACRO(TASK_LENGTH);
  return TH_OK;
}

th_status th_ctrl_set_base_params(th_ctrl_state* s, const th_real* pi_b, int n) {
  th_ctrl_params p;
  int i;
  th_status st;
  if ((s == NULL) || (pi_b == NULL)) {
    return TH_E_NULL;
  }
  if (n != TH_N_BASE) {
    return TH_E_PARAM;
  }
  if (th_all_finite(pi_b, n) == 0) {
    return TH_E_NONFINITE;
  }
  p = s->par;
  for (i = 0; i < n; ++i) {
    p.base_params[i] = pi_b[i];
  }
  p.use_base_params = 1;
  st = check_params(&p);
  if (st != TH_OK) {
    return st;
  }
  s->par = p;
  return TH_OK;
}
