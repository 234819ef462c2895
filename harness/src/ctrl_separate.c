/* th_ctrl_step's separate passes (harness/src/ctrl_steps.h): the generated tool kinematics, the
 * impedance in C, the singular-set policy, the generated inverse dynamics; every form and model.
 * Equations as in controller.c's header. A translation unit of its own so that its frame and the
 * fused pass's are never on the stack together. */
#include <math.h>
#include <string.h>

#include "ctrl_steps.h"
#include "th_math.h"
#include "th_model.h"

/* ||K_o^-1 m||_2 of the elastic moment m (compliant frame), K_o = diag(gamma). */
static th_real saturation_of(const th_real m[3], const th_real gamma[3]) {
  th_real acc = TH_R(0.0);
  int i;
  for (i = 0; i < 3; ++i) {
    const th_real r = m[i] / gamma[i];
    acc += r * r;
  }
  return TH_SQRT(acc);
}

/* y = J^-1 b with the generated closed-form inverse (the wrist's 3x3 blocks) where J_e is
 * conditioned well enough, else the damped least-squares J^T (J J^T + lambda^2 I)^-1 b, or a
 * refusal, as the policy says. */
static th_status resolve(const th_ctrl_params* p, const th_real j[36], const th_real jinv[36], th_real rcond,
                         const th_real b[6], th_real y[6], int* damped) {
  int i;
  int k;
  *damped = 0;
  if ((rcond >= p->min_rcond) && (rcond > TH_R(0.0))) {
    for (i = 0; i < 6; ++i) {
      th_real acc = TH_R(0.0);
      for (k = 0; k < 6; ++k) {
        acc += jinv[i + (6 * k)] * b[k];
      }
      y[i] = acc;
    }
    return TH_OK;
  }
  if (p->singular_policy == (int)TH_SINGULAR_REFUSE) {
    return TH_E_SINGULAR;
  }
  {
    th_real jjt[36];
    th_real l[36];
    th_real z[6];
    const th_real lam2 = p->damping_factor * p->damping_factor;
    for (i = 0; i < 6; ++i) {
      for (k = 0; k < 6; ++k) {
        th_real acc = (i == k) ? lam2 : TH_R(0.0);
        int m;
        for (m = 0; m < 6; ++m) {
          acc += j[i + (6 * m)] * j[k + (6 * m)];
        }
        jjt[i + (6 * k)] = acc;
      }
    }
    /* th_cholesky fails only with TH_E_SINGULAR. */
    if (th_cholesky(6, jjt, l) != (int)TH_OK) {
      return TH_E_SINGULAR;
    }
    (void)memcpy(z, b, sizeof z);
    th_cholesky_solve(6, l, z);
    for (i = 0; i < 6; ++i) {
      th_real acc = TH_R(0.0);
      for (k = 0; k < 6; ++k) {
        acc += j[k + (6 * i)] * z[k];
      }
      y[i] = acc;
    }
    *damped = 1;
  }
  return TH_OK;
}

/* R(phi) = R_c^T R_d, T(phi) and Tdot phidot of the Euler form in use. */
static th_status euler_map(int form, const th_real phi[3], const th_real phidot[3], th_real r[9], th_real t[9],
                           th_real tdp[3]) {
  th_status st;
  if (form == (int)TH_ORIENTATION_EULER_ZYZ) {
    st = TH_GEN(euler_zyz_impedance, phi, phidot, r, t, tdp);
  } else {
    st = TH_GEN(euler_zyx_impedance, phi, phidot, r, t, tdp);
  }
  return st;
}

/* The Euler form's moment m on the compliant frame that balances its stiffness, T^T m = K_o phi;
 * zero, with *rcond = 0, where T is singular and no moment does. */
static void euler_elastic_moment(const th_real t[9], const th_real k_phi[3], th_real m[3], th_real* rcond) {
  th_real tt[9];
  th_real tt_inv[9];
  int i;
  int k;
  for (i = 0; i < 3; ++i) {
    for (k = 0; k < 3; ++k) {
      tt[i + (3 * k)] = t[k + (3 * i)];
    }
  }
  *rcond = th_inverse_rcond1(3, tt, tt_inv);
  if (!(*rcond > TH_R(0.0))) {
    *rcond = TH_R(0.0);
    (void)memset(m, 0, 3U * sizeof *m);
    return;
  }
  th_mat3_mul_vec(tt_inv, k_phi, m);
}

th_status th_ctrl_separate_step(th_ctrl_state* s, const th_real x[6], const th_real xdot[6], const th_real h[6],
                                const th_frame_motion* d, th_real tau[6], th_ctrl_diag* diag) {
  const th_ctrl_params* p;
  th_real p_e[3];
  th_real r_e[9];
  th_real q_e[4];
  th_real j[36];
  th_real jinv[36];
  th_real v_e[6];
  th_real jdx[6];
  th_real q_p[3];
  th_real ddp[3];
  th_real r_c[9];
  th_real mu_c[3];
  th_real kprime[9];
  th_real k_o[9];
  th_real dwdot[3];
  th_real kpe[3];
  th_real w_cc[3];
  th_real tmp[3];
  th_real tmp2[3];
  th_real q_ec[4];
  th_real eps_base[3];
  th_real a[6];
  th_real b[6];
  th_real y[6];
  th_real gamma[6];
  th_real jth[6];
  th_real out_tau[6];
  th_real rcond;
  th_real q_dc[4];
  th_real dw[3];
  th_real r_dc[9];
  th_real t_map[9];
  th_real tdp[3];
  th_real phiddot[3];
  th_real elastic[3];
  th_real rcond_t = TH_R(1.0);
  th_real saturation = TH_R(0.0);
  th_frame_motion c;
  th_real dv_next[3];
  th_real dp_next[3];
  th_real dw_next[3];
  th_real qdc_next[4];
  th_real phi_next[3];
  th_real phidot_next[3];
  int i;
  int k;
  int damped;
  int euler;
  th_status st;


  p = &s->par;
  /* Tool pose, velocity, J_e^-1 and leg lengths of the estimated state, in one fused pass. */
  st = TH_GEN(tool_kinematics, x, xdot, p_e, r_e, j, jdx, jinv, &rcond, q_p);
  if (st != TH_OK) {
    return st;
  }
  st = th_m_check_limits_legs(x, q_p);
  if (st != TH_OK) {
    return st;
  }
  th_rot_to_quat(r_e, q_e);
  for (i = 0; i < 6; ++i) {
    v_e[i] = TH_R(0.0);
    for (k = 0; k < 6; ++k) {
      v_e[i] += j[i + (6 * k)] * xdot[k];
    }
  }

  /* Translational impedance (17)-(18): the compliant frame lags the desired one under f. */
  for (i = 0; i < 3; ++i) {
    ddp[i] = ((h[i] - (p->damping[i] * s->dv[i])) - (p->stiffness[i] * s->dp[i])) / p->mass[i];
    c.p[i] = d->p[i] - s->dp[i];
    c.v[i] = d->v[i] - s->dv[i];
    c.a[i] = d->a[i] - ddp[i];
  }

  /* Rotational impedance (19)-(21) in the compliant frame, or the Euler-angle baseline.
   * R_c = R_d (R_c^T R_d)^T. */
  euler = 0;
  if (p->orientation != (int)TH_ORIENTATION_QUATERNION) {
    euler = 1;
  }
  if (euler != 0) {
    st = euler_map(p->orientation, s->phi, s->phidot, r_dc, t_map, tdp);
    if (st != TH_OK) {
      return st;
    }
    th_rot_to_quat(r_dc, q_dc);
  } else {
    (void)memcpy(q_dc, s->q_dc, sizeof q_dc);
  }
  {
    th_real q_cd_inv[4];
    th_quat_conj(q_dc, q_cd_inv);
    th_quat_mul(d->quat, q_cd_inv, c.quat);
    th_quat_normalize(c.quat);
  }
  th_quat_to_rot(c.quat, r_c);
  th_mat3_tmul_vec(r_c, &h[3], mu_c);
  if (euler != 0) {
    /* The generalized moment on phi is T^T mu_c: its power on phidot is mu_c . dw. */
    th_mat3_tmul_vec(t_map, mu_c, tmp);
    for (i = 0; i < 3; ++i) {
      kpe[i] = p->rot_stiffness[i] * s->phi[i];
      phiddot[i] = ((tmp[i] - (p->rot_damping[i] * s->phidot[i])) - kpe[i]) / p->rot_mass[i];
    }
    euler_elastic_moment(t_map, kpe, elastic, &rcond_t);
    th_mat3_mul_vec(t_map, s->phidot, dw);
    th_mat3_mul_vec(t_map, phiddot, dwdot);
    for (i = 0; i < 3; ++i) {
      dwdot[i] += tdp[i];
    }
  } else {
    (void)memset(k_o, 0, sizeof k_o);
    for (i = 0; i < 3; ++i) {
      k_o[i * 4] = p->rot_stiffness[i];
    }
    /* Either sign of the quaternion gives the same moment: E(-eta, -eps) = -E(eta, eps), so
     * 2 E^T K_o eps is even in (eta, eps), and no sign needs to be chosen. About an axis u of
     * K_o (and any axis for K_o = gamma I) it is gamma sin(theta) u for a rotation theta, which
     * pulls back the shorter way for theta on either side of pi and saturates at gamma. */
    st = TH_GEN(rot_stiffness, q_dc, k_o, kprime);
    if (st != TH_OK) {
      return st;
    }
    th_mat3_mul_vec(kprime, &q_dc[1], kpe);
    saturation = saturation_of(kpe, p->rot_stiffness);
    (void)memcpy(dw, s->dw, sizeof dw);
    (void)memcpy(elastic, kpe, sizeof elastic);
    for (i = 0; i < 3; ++i) {
      dwdot[i] = ((mu_c[i] - (p->rot_damping[i] * dw[i])) - kpe[i]) / p->rot_mass[i];
    }
  }
  th_mat3_mul_vec(r_c, dw, tmp);
  for (i = 0; i < 3; ++i) {
    c.w[i] = d->w[i] - tmp[i];
  }
  th_mat3_tmul_vec(r_c, c.w, w_cc);
  th_cross3(w_cc, dw, tmp);
  for (i = 0; i < 3; ++i) {
    tmp[i] += dwdot[i];
  }
  th_mat3_mul_vec(r_c, tmp, tmp2);
  for (i = 0; i < 3; ++i) {
    c.wdot[i] = d->wdot[i] - tmp2[i];
  }

  /* Inner motion loop (15)-(16). */
  th_quat_between(q_e, c.quat, q_ec);
  th_mat3_mul_vec(r_e, &q_ec[1], eps_base);
  for (i = 0; i < 3; ++i) {
    a[i] = (c.a[i] + (p->kd_position[i] * (c.v[i] - v_e[i]))) + (p->kp_position[i] * (c.p[i] - p_e[i]));
    a[3 + i] = (c.wdot[i] + (p->kd_orientation[i] * (c.w[i] - v_e[3 + i]))) + (p->kp_orientation[i] * eps_base[i]);
  }
  for (i = 0; i < 6; ++i) {
    b[i] = a[i] - jdx[i];
  }
  st = resolve(p, j, jinv, rcond, b, y, &damped);
  if (st != TH_OK) {
    return st;
  }

  /* Inverse dynamics with force compensation J_e^T h (10) and the actuator mapping, fused. */
  for (i = 0; i < 6; ++i) {
    jth[i] = TH_R(0.0);
    for (k = 0; k < 6; ++k) {
      jth[i] += j[k + (6 * i)] * h[k];
    }
  }
  if (p->use_base_params != 0) {
    st = th_m_inverse_dynamics_param_tau(x, xdot, y, jth, p->base_params, gamma, out_tau);
  } else {
    st = th_m_inverse_dynamics_tau(p->dynamics_model, x, xdot, y, jth, gamma, out_tau);
  }
  if (st != TH_OK) {
    return st;
  }
  if ((th_all_finite(out_tau, 6) == 0) || (th_all_finite(y, 6) == 0)) {
    return TH_E_DIVERGED;
  }

  /* Advance the impedance deviation (semi-implicit Euler; exact rotation update). */
  /* Each form advances its own rotational state; the other one's stays as it is. */
  (void)memcpy(qdc_next, s->q_dc, sizeof qdc_next);
  (void)memcpy(dw_next, s->dw, sizeof dw_next);
  (void)memcpy(phi_next, s->phi, sizeof phi_next);
  (void)memcpy(phidot_next, s->phidot, sizeof phidot_next);
  for (i = 0; i < 3; ++i) {
    dv_next[i] = s->dv[i] + (p->dt * ddp[i]);
    dp_next[i] = s->dp[i] + (p->dt * dv_next[i]);
    if (euler != 0) {
      phidot_next[i] += p->dt * phiddot[i];
      phi_next[i] += p->dt * phidot_next[i];
    } else {
      dw_next[i] += p->dt * dwdot[i];
    }
  }
  if (euler == 0) {
    th_quat_integrate(qdc_next, dw_next, p->dt);
  }
  if ((th_all_finite(dp_next, 3) == 0) || (th_all_finite(dv_next, 3) == 0) || (th_all_finite(dw_next, 3) == 0) ||
      (th_all_finite(qdc_next, 4) == 0) || (th_all_finite(phi_next, 3) == 0) ||
      (th_all_finite(phidot_next, 3) == 0)) {
    return TH_E_DIVERGED;
  }

  (void)memcpy(tau, out_tau, sizeof out_tau);
  if (diag != NULL) {
    (void)memcpy(diag->gamma, gamma, sizeof gamma);
    (void)memcpy(diag->y, y, sizeof y);
    (void)memcpy(diag->p_e, p_e, sizeof p_e);
    (void)memcpy(diag->quat_e, q_e, sizeof q_e);
    for (i = 0; i < 3; ++i) {
      diag->pos_error[i] = c.p[i] - p_e[i];
    }
    (void)memcpy(diag->ori_error, eps_base, sizeof eps_base);
    diag->rcond_je = rcond;
    diag->damped = damped;
    th_mat3_mul_vec(r_c, elastic, diag->elastic_moment);
    diag->rate_map_rcond = rcond_t;
    diag->elastic_saturation = saturation;
  }
  s->c = c;
  (void)memcpy(s->dp, dp_next, sizeof dp_next);
  (void)memcpy(s->dv, dv_next, sizeof dv_next);
  (void)memcpy(s->dw, dw_next, sizeof dw_next);
  (void)memcpy(s->q_dc, qdc_next, sizeof qdc_next);
  (void)memcpy(s->phi, phi_next, sizeof phi_next);
  (void)memcpy(s->phidot, phidot_next, sizeof phidot_next);
  s->steps++;
  return TH_OK;
}

