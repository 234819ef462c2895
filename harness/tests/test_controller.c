/* Controller step: at rest on the desired pose it compensates gravity exactly; bad inputs are
 * refused with the state unchanged. */
#include <string.h>

#include "check.h"
#include "th.h"
#include "th_math.h"
#include "th_model.h"

int main(void) {
  const th_real x[6] = TM_MACRO(HOME_INIT);
  const th_real zero6[6] = {0, 0, 0, 0, 0, 0};
  th_real p_e[3], r_e[9], g[6], tau[6], tau_g[6], jinv[9];
  th_frame_motion d;
  th_ctrl_params par;
  th_ctrl_state s, before;
  th_ctrl_diag diag;
  int i, st;

  th_ctrl_default_params(TH_R(1e-3), &par);
  memset(&d, 0, sizeof d);
  memset(&s, 0, sizeof s);
  TH_GEN(fk, x, p_e, r_e);
  memcpy(d.p, p_e, sizeof p_e);
  th_rot_to_quat(r_e, d.quat);
  CHECK(th_ctrl_init(&s, &par, &d) == TH_OK, "init");
  st = th_ctrl_step(&s, x, zero6, zero6, &d, tau, &diag);
  CHECK(st == TH_OK, "step %d", st);
  /* At rest on target: y = 0, gamma = g(x), tau = J^T g. In float the tool pose carries about
   * 1e-7 m of rounding, which the inner loop's kp = 2500 turns into accelerations of about
   * 1e-3 (and B y into relative force errors of about 1e-5). */
  TH_GEN(inverse_dynamics, x, zero6, zero6, g);
  TH_GEN(actuator_forces, x, g, tau_g);
  for (i = 0; i < 6; ++i) {
    CHECK(TH_FABS(diag.y[i]) < TOL(1e-9, 1e-3), "y[%d] = %g", i, (double)diag.y[i]);
    CHECK_CLOSE(diag.gamma[i], g[i], TOL(1e-9, 1e-4) * (1 + TH_FABS(g[i])));
    CHECK_CLOSE(tau[i], tau_g[i], TOL(1e-9, 1e-4) * (1 + TH_FABS(tau_g[i])));
  }
  /* Power-consistent mapping: tau_p . qdot_p = gamma_p . xdot_p for any xdot_p. */
  TH_GEN(jac_p_inv, x, jinv);
  {
    const th_real xd[3] = {TH_R(0.3), -TH_R(0.2), TH_R(0.1)};
    th_real qd[3];
    th_mat3_mul_vec(jinv, xd, qd);
    /* In float both sides carry the rounding of the generated code's dozens of operations: a few
     * float epsilons (1.2e-7) relative, so 1e-6 there; 1e-9 in double. */
    CHECK_CLOSE(th_dot3(tau, qd), th_dot3(diag.gamma, xd), TOL(1e-9, 1e-6) * (1 + TH_FABS(th_dot3(tau, qd))));
  }

  memcpy(&before, &s, sizeof s);
  {
    th_real bad_x[6];
    th_frame_motion bad_d = d;
    th_real out[6] = {9, 9, 9, 9, 9, 9};
    memcpy(bad_x, x, sizeof bad_x);
    bad_x[2] = INFINITY;
    CHECK(th_ctrl_step(&s, bad_x, zero6, zero6, &d, out, 0) == TH_E_NONFINITE, "inf state accepted");
    bad_d.quat[0] *= TH_R(1.01);
    CHECK(th_ctrl_step(&s, x, zero6, zero6, &bad_d, out, 0) == TH_E_NOT_UNIT, "non-unit quaternion accepted");
    CHECK(memcmp(&s, &before, sizeof s) == 0, "state changed on error");
    for (i = 0; i < 6; ++i) CHECK(out[i] == 9, "output touched on error");
  }
  /* Run-time base parameters: the model file's pi_b gives the model family's own gravity at rest;
   * a payload's pi_b its gravity too (N_gravity_param), and the other family is refused. */
  {
    th_real pi_b[TH_MAX_BASE_PARAMS], g_param[6];
    const th_real com[3] = {TH_R(0.01), TH_R(-0.02), TH_R(0.12)}, inertia[6] = {TH_R(0.004), TH_R(0.005),
                                                                                 TH_R(0.003), 0, 0, 0};
    th_ctrl_state sp;
    int n;
    CHECK(th_n_base_params(&n) == TH_OK && n == TM_MACRO(N_BASE_PARAMS), "n_b");
    th_ctrl_default_params(TH_R(1e-3), &par);
    par.dynamics_model = TH_PARAM_FAMILY;
    par.use_base_params = 1;
    CHECK(th_ctrl_init(&sp, &par, &d) == TH_OK, "init with base parameters");
    CHECK(th_ctrl_step(&sp, x, zero6, zero6, &d, tau, &diag) == TH_OK, "step with base parameters");
    CHECK(th_model_base_params(pi_b) == TH_OK, "model pi_b");
    TH_GEN(gravity_param, x, pi_b, g_param);
    for (i = 0; i < 6; ++i) CHECK_CLOSE(diag.gamma[i], g_param[i], TOL(1e-9, 1e-4) * (1 + TH_FABS(g_param[i])));
    CHECK(th_payload_base_params(TH_R(2.5), com, inertia, pi_b) == TH_OK, "payload pi_b");
    CHECK(th_ctrl_set_base_params(&sp, pi_b, n) == TH_OK, "set pi_b");
    CHECK(th_ctrl_step(&sp, x, zero6, zero6, &d, tau, &diag) == TH_OK, "step with a payload");
    TH_GEN(gravity_param, x, pi_b, g_param);
    for (i = 0; i < 6; ++i) CHECK_CLOSE(diag.gamma[i], g_param[i], TOL(1e-9, 1e-4) * (1 + TH_FABS(g_param[i])));
    CHECK(TH_FABS(g_param[2] - g[2]) > TH_R(1.0), "the payload's weight shows on the r row");
    CHECK(th_ctrl_set_base_params(&sp, pi_b, n + 1) == TH_E_PARAM, "wrong n_b accepted");
#if TH_HAS_EXACT
    par.dynamics_model = TH_MODEL_APPROXIMATE;
    CHECK(th_ctrl_init(&sp, &par, &d) == TH_E_PARAM, "approximate controller with the exact family's pi_b");
#endif
  }
  th_ctrl_default_params(TH_R(1e-3), &par);
  par.kp_position[1] = 0;
  CHECK(th_ctrl_init(&s, &par, &d) == TH_E_PARAM, "zero gain accepted");
  th_ctrl_default_params(TH_R(1e-3), &par);
  par.singular_policy = 7;
  CHECK(th_ctrl_init(&s, &par, &d) == TH_E_PARAM, "unknown policy accepted");
  CHECK_DONE("test_controller");
}
