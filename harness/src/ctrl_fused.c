/* th_ctrl_step's fused pass (harness/src/ctrl_steps.h): the quaternion form on the approximate
 * model's generated numbers as one generated function, N_control_step (derive/control.py). A
 * translation unit of its own so that its frame and the separate passes' are never on the stack
 * together. */
#include <string.h>

#include "ctrl_steps.h"
#include "th_math.h"
#include "th_model.h"

/* The quaternion form on the approximate model's generated numbers as one generated pass,
 * N_control_step (derive/control.py: the tool kinematics, the impedance, the inner loop and the
 * inverse dynamics, scheduled together). *taken = 0 where it does not apply: J_e conditioned
 * below min_rcond (the singular-set policy is the separate passes'), an orientation error of the
 * inner loop above 120 degrees (where its quaternion is taken from the matrix with less than
 * half a unit of eta), or a result that is not finite; the caller then runs the separate passes
 * on the same inputs. On *taken = 1 the state and the outputs are written as th_ctrl_step's. */
th_status th_ctrl_fused_step(th_ctrl_state* s, const th_real x[6], const th_real xdot[6], const th_real h[6],
                             const th_frame_motion* d, th_real tau[6], th_ctrl_diag* diag, int* taken) {
  const th_ctrl_params* p = &s->par;
  th_real out_tau[6];
  th_real gamma[6];
  th_real y[6];
  th_real rcond;
  th_real q_p[3];
  th_real cosines[6];
  th_real p_e[3];
  th_real r_e[9];
  th_real pos_error[3];
  th_real ori_error[3];
  th_real elastic[3];
  th_real saturation;
  th_frame_motion c;
  th_real dp_next[3];
  th_real dv_next[3];
  th_real qdc_next[4];
  th_real dw_next[3];
  th_real eta;
  th_status st;
  *taken = 0;
  /* The structures' own arrays are the ports (derive/control.py: DESIRED, STATE, GAINS). */
  st = TH_GEN(control_step, x, xdot, h, d->p, d->v, d->a, d->quat, d->w, d->wdot, s->dp, s->dv, s->q_dc, s->dw,
              p->kp_position, p->kd_position, p->kp_orientation, p->kd_orientation, p->mass, p->damping,
              p->stiffness, p->rot_mass, p->rot_damping, p->rot_stiffness, &p->dt, out_tau, gamma, y, &rcond, q_p,
              cosines, p_e, r_e, pos_error, ori_error, elastic, &saturation, c.p, c.v, c.a, c.quat, c.w, c.wdot,
              dp_next, dv_next, qdc_next, dw_next, &eta);
  if (st != TH_OK) {
    return st;
  }
  st = th_m_check_limits_cosines(x, q_p, cosines);
  if (st != TH_OK) {
    return st;
  }
  if (!(rcond >= p->min_rcond) || !(rcond > TH_R(0.0)) || !(eta >= TH_R(0.5)) ||
      (th_all_finite(out_tau, 6) == 0) || (th_all_finite(y, 6) == 0) || (th_all_finite(dp_next, 3) == 0) ||
      (th_all_finite(dv_next, 3) == 0) || (th_all_finite(qdc_next, 4) == 0) || (th_all_finite(dw_next, 3) == 0)) {
    return TH_OK;
  }
  *taken = 1;
  (void)memcpy(tau, out_tau, sizeof out_tau);
  if (diag != NULL) {
    (void)memcpy(diag->gamma, gamma, sizeof gamma);
    (void)memcpy(diag->y, y, sizeof y);
    (void)memcpy(diag->p_e, p_e, sizeof p_e);
    th_rot_to_quat(r_e, diag->quat_e);
    (void)memcpy(diag->pos_error, pos_error, sizeof pos_error);
    (void)memcpy(diag->ori_error, ori_error, sizeof ori_error);
    diag->rcond_je = rcond;
    diag->damped = 0;
    (void)memcpy(diag->elastic_moment, elastic, sizeof elastic);
    diag->rate_map_rcond = TH_R(1.0);
    diag->elastic_saturation = saturation;
  }
  s->c = c;
  (void)memcpy(s->dp, dp_next, sizeof dp_next);
  (void)memcpy(s->dv, dv_next, sizeof dv_next);
  (void)memcpy(s->q_dc, qdc_next, sizeof qdc_next);
  (void)memcpy(s->dw, dw_next, sizeof dw_next);
  s->steps++;
  return TH_OK;
}
