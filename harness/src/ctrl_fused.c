/* th_ctrl_step's fused pass (harness/src/ctrl_steps.h): the quaternion form on the approximate
 * model's generated numbers as one generated function, N_control_step (derive/control.py). A
 * translation unit of its own so that its frame and the separate passes' are never on the stack
 * together. */
#include <string.h>

#include "ctrl_steps.h"
#include "th_math.h"
#include "th_model.h"

/* The ports filled in th_ctrl_fused_step: a model whose N_control_step had others fails to compile. */
typedef char th_control_step_ports_match[((TM_MACRO(CONTROL_STEP_N_IN) == 24) && (TM_MACRO(CONTROL_STEP_N_OUT) == 23) &&
                                          (TM_MACRO(CONTROL_STEP_SZ_ARG) <= TM_MACRO(SZ_ARG_MAX)) &&
                                          (TM_MACRO(CONTROL_STEP_SZ_RES) <= TM_MACRO(SZ_RES_MAX))) ? 1 : -1];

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
  /* CasADi's interface itself, not the typed N_control_step_eval: 47 pointers passed by value
   * would be stored on the stack here and copied into these arrays there (about 200 instructions
   * and 200 B of stack on a Cortex-M4F). */
  const casadi_real* arg[TM_MACRO(SZ_ARG_MAX)];
  casadi_real* res[TM_MACRO(SZ_RES_MAX)];
  casadi_int iw[TM_MACRO(SZ_IW_MAX)];
  casadi_real w[TM_MACRO(SZ_W_MAX)];
  th_status st;
  *taken = 0;
  /* The structures' own arrays are the ports (derive/control.py: DESIRED, STATE, GAINS), in the
   * order of N_control_step's signature (the generated header); the counts are checked at compile
   * time (th_control_step_ports_match, above). */
  arg[0] = x;
  arg[1] = xdot;
  arg[2] = h;
  arg[3] = d->p;
  arg[4] = d->v;
  arg[5] = d->a;
  arg[6] = d->quat;
  arg[7] = d->w;
  arg[8] = d->wdot;
  arg[9] = s->dp;
  arg[10] = s->dv;
  arg[11] = s->q_dc;
  arg[12] = s->dw;
  arg[13] = p->kp_position;
  arg[14] = p->kd_position;
  arg[15] = p->kp_orientation;
  arg[16] = p->kd_orientation;
  arg[17] = p->mass;
  arg[18] = p->damping;
  arg[19] = p->stiffness;
  arg[20] = p->rot_mass;
  arg[21] = p->rot_damping;
  arg[22] = p->rot_stiffness;
  arg[23] = &p->dt;
  res[0] = out_tau;
  res[1] = gamma;
  res[2] = y;
  res[3] = &rcond;
  res[4] = q_p;
  res[5] = cosines;
  res[6] = p_e;
  res[7] = r_e;
  res[8] = pos_error;
  res[9] = ori_error;
  res[10] = elastic;
  res[11] = &saturation;
  res[12] = c.p;
  res[13] = c.v;
  res[14] = c.a;
  res[15] = c.quat;
  res[16] = c.w;
  res[17] = c.wdot;
  res[18] = dp_next;
  res[19] = dv_next;
  res[20] = qdc_next;
  res[21] = dw_next;
  res[22] = &eta;
  if (TM_FN(control_step)(arg, res, iw, w, 0) != 0) {
    return TH_E_GENERATED;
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
  /* Field by field: GCC makes the 76-byte structure assignment a call of memcpy, about 60
   * instructions on a Cortex-M4F against about 20 for the six inlined copies. */
  (void)memcpy(s->c.p, c.p, sizeof c.p);
  (void)memcpy(s->c.v, c.v, sizeof c.v);
  (void)memcpy(s->c.a, c.a, sizeof c.a);
  (void)memcpy(s->c.quat, c.quat, sizeof c.quat);
  (void)memcpy(s->c.w, c.w, sizeof c.w);
  (void)memcpy(s->c.wdot, c.wdot, sizeof c.wdot);
  (void)memcpy(s->dp, dp_next, sizeof dp_next);
  (void)memcpy(s->dv, dv_next, sizeof dv_next);
  (void)memcpy(s->q_dc, qdc_next, sizeof qdc_next);
  (void)memcpy(s->dw, dw_next, sizeof dw_next);
  s->steps++;
  return TH_OK;
}
