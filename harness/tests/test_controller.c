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
    th_real pi_b[TH_MAX_BASE_PARAMS], g_param[6], g_model[6];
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
    memcpy(g_model, g_param, sizeof g_model);
    CHECK(th_payload_base_params(TH_R(2.5), com, inertia, pi_b) == TH_OK, "payload pi_b");
    CHECK(th_ctrl_set_base_params(&sp, pi_b, n) == TH_OK, "set pi_b");
    CHECK(th_ctrl_step(&sp, x, zero6, zero6, &d, tau, &diag) == TH_OK, "step with a payload");
    TH_GEN(gravity_param, x, pi_b, g_param);
    for (i = 0; i < 6; ++i) CHECK_CLOSE(diag.gamma[i], g_param[i], TOL(1e-9, 1e-4) * (1 + TH_FABS(g_param[i])));
    /* The payload's share is its weight through the Jacobian of its centre of mass,
     * -J_e^T [F; d x F] with F = m g and d = R_e (com - d_e z) from the tool point: whatever the
     * model's gravity direction and home, unlike any one row's size. */
    {
      const th_real grav[3] = TM_MACRO(GRAVITY_INIT);
      const th_real com_t[3] = {com[0], com[1], com[2] - TM_MACRO(TOOL_OFFSET)};
      th_real wrench[6], jac_e[36], expected, scale = 0;
      TH_GEN(jac_e, x, jac_e);
      for (i = 0; i < 3; ++i) wrench[i] = TH_R(2.5) * grav[i];
      th_mat3_mul_vec(r_e, com_t, wrench + 3);
      th_cross3(wrench + 3, wrench, wrench + 3);
      for (i = 0; i < 6; ++i) scale += TH_FABS(wrench[i]);
      for (i = 0; i < 6; ++i) {
        int k;
        expected = g_model[i];
        for (k = 0; k < 6; ++k) expected -= jac_e[6 * i + k] * wrench[k];
        CHECK_CLOSE(g_param[i], expected, TOL(1e-9, 1e-4) * (1 + TH_FABS(g_model[i]) + scale));
      }
    }
    CHECK(th_ctrl_set_base_params(&sp, pi_b, n + 1) == TH_E_PARAM, "wrong n_b accepted");
#if TH_HAS_EXACT
    par.dynamics_model = TH_MODEL_APPROXIMATE;
    CHECK(th_ctrl_init(&sp, &par, &d) == TH_E_PARAM, "approximate controller with the exact family's pi_b");
#endif
  }
  /* The rotational impedance's statics, every form: under a constant moment mu (base frame) the
   * compliant frame settles where the stiffness balances it, 2 E^T K_o eps = mu_c for the
   * quaternion form (19), K_o phi = T^T(phi) mu_c for the Euler forms, and the reported elastic
   * moment is mu. The impedance evolves whatever the robot does, so x stays at home. */
  {
    static const int forms[3] = {TH_ORIENTATION_QUATERNION, TH_ORIENTATION_EULER_ZYZ, TH_ORIENTATION_EULER_ZYX};
    const th_real h[6] = {0, 0, 0, TH_R(3.0), -TH_R(2.0), TH_R(4.0)};
    int f, k;
    for (f = 0; f < 3; ++f) {
      th_real mu_c[3], r_c[9], balance[3], elastic[3], r_dc[9], t_map[9], tdp[3];
      th_ctrl_state se;
      th_ctrl_default_params(TH_R(1e-3), &par);
      par.orientation = forms[f];
      CHECK(th_ctrl_init(&se, &par, &d) == TH_OK, "init, form %d", forms[f]);
      /* Slowest rotational mode 2.7 /s (rot_mass 0.5, rot_damping 20, rot_stiffness 50): 12 s. */
      for (k = 0; k < 12000 && (st = th_ctrl_step(&se, x, zero6, h, &d, tau, &diag)) == TH_OK; ++k) {
      }
      CHECK(st == TH_OK, "form %d: step %d failed with %d", forms[f], k, st);
      th_quat_to_rot(se.c.quat, r_c);
      th_mat3_tmul_vec(r_c, h + 3, mu_c);
      if (forms[f] == TH_ORIENTATION_QUATERNION) {
        th_real k_o[9] = {0}, kprime[9];
        for (i = 0; i < 3; ++i) k_o[4 * i] = par.rot_stiffness[i];
        TH_GEN(rot_stiffness, se.q_dc, k_o, kprime);
        th_mat3_mul_vec(kprime, se.q_dc + 1, balance);
        memcpy(elastic, mu_c, sizeof elastic);
      } else {
        if (forms[f] == TH_ORIENTATION_EULER_ZYZ)
          TH_GEN(euler_zyz_impedance, se.phi, se.phidot, r_dc, t_map, tdp);
        else
          TH_GEN(euler_zyx_impedance, se.phi, se.phidot, r_dc, t_map, tdp);
        for (i = 0; i < 3; ++i) balance[i] = par.rot_stiffness[i] * se.phi[i];
        th_mat3_tmul_vec(t_map, mu_c, elastic);
      }
      for (i = 0; i < 3; ++i) {
        CHECK_CLOSE(balance[i], elastic[i], TOL(1e-9, 1e-4) * 5);
        CHECK_CLOSE(diag.elastic_moment[i], h[3 + i], TOL(1e-8, 1e-3) * 5);
      }
      CHECK(diag.rate_map_rcond > 0 && diag.rate_map_rcond <= 1, "rate map rcond %g", (double)diag.rate_map_rcond);
    }
    th_ctrl_default_params(TH_R(1e-3), &par);
    par.orientation = 3;
    CHECK(th_ctrl_init(&s, &par, &d) == TH_E_PARAM, "unknown orientation form accepted");
  }
  /* The quaternion stiffness' saturation: under a settled moment about an axis of K_o (the
   * desired frame's x, gamma_1 = 50) or about any axis with K_o = 50 I, elastic_saturation is
   * |mu| / gamma = sin(theta); at 0.95 gamma it passes TH_ELASTIC_SATURATION_WARN. 16 s to
   * settle: at 0.95 gamma the tangent stiffness gamma cos(theta) is 15.6 N m/rad and the slow
   * mode decays at about 1.5 /s. The Euler forms report 0. */
  {
    static const th_real axes[2][3] = {{1, 0, 0}, {TH_R(0.48), -TH_R(0.6), TH_R(0.64)}};
    static const th_real loads[2] = {TH_R(0.5), TH_R(0.95)};
    th_real r_d[9], len = 0;
    int a, l, k;
    th_quat_to_rot(d.quat, r_d);
    for (a = 0; a < 2; ++a) {
      for (l = 0; l < 2; ++l) {
        th_real h[6] = {0, 0, 0, 0, 0, 0}, mu_d[3];
        th_ctrl_state se;
        th_ctrl_default_params(TH_R(1e-3), &par);
        par.rot_stiffness[1] = (a == 0) ? TH_R(80.0) : par.rot_stiffness[1];
        par.rot_stiffness[2] = (a == 0) ? TH_R(120.0) : par.rot_stiffness[2];
        for (i = 0; i < 3; ++i) {
          par.rot_damping[i] = TH_R(2.0) * TH_SQRT(par.rot_mass[i] * par.rot_stiffness[i]);
          mu_d[i] = loads[l] * par.rot_stiffness[0] * axes[a][i];
        }
        th_mat3_mul_vec(r_d, mu_d, h + 3);
        CHECK(th_ctrl_init(&se, &par, &d) == TH_OK, "init");
        for (k = 0; k < 16000 && (st = th_ctrl_step(&se, x, zero6, h, &d, tau, &diag)) == TH_OK; ++k) {
        }
        CHECK(st == TH_OK, "saturation %d %d: step %d failed with %d", a, l, k, st);
        CHECK_CLOSE(diag.elastic_saturation, loads[l], TOL(1e-7, 1e-4));
        CHECK((diag.elastic_saturation >= TH_ELASTIC_SATURATION_WARN) == (l == 1), "flag at %g",
              (double)diag.elastic_saturation);
        if (a == 1 && l == 1) {
          par.orientation = TH_ORIENTATION_EULER_ZYX;
          CHECK(th_ctrl_init(&se, &par, &d) == TH_OK, "init euler");
          CHECK(th_ctrl_step(&se, x, zero6, h, &d, tau, &diag) == TH_OK, "euler step");
          CHECK(diag.elastic_saturation == 0, "euler saturation %g", (double)diag.elastic_saturation);
        }
      }
    }
    /* The rcond switch's length: |r + d_w| at home, and rcond_je of the dimensionless J_e. */
    CHECK(th_ctrl_task_length(&len) == TH_OK && len > 0, "task length");
    /* The macro is the exact sum rounded once; here the sum is rounded in th_real: one rounding. */
    CHECK_CLOSE(len, TH_FABS(x[2] + TM_MACRO(WRIST_OFFSET)), TOL(1e-15, 2.4e-7) * len);
    CHECK(th_ctrl_task_length(NULL) == TH_E_NULL, "NULL length accepted");
    CHECK(diag.rcond_je >= 0 && diag.rcond_je <= 1, "rcond_je %g", (double)diag.rcond_je);
    /* J_e is singular exactly where cos(beta) = 0 or sin(q5) = 0, which a model's home may be. */
    if ((TH_FABS(TH_SIN(x[4])) > TH_R(1e-3)) && (TH_FABS(TH_COS(x[1])) > TH_R(1e-3))) {
      CHECK(diag.rcond_je > 0, "rcond_je %g at a regular home", (double)diag.rcond_je);
    }
  }
  th_ctrl_default_params(TH_R(1e-3), &par);
  par.kp_position[1] = 0;
  CHECK(th_ctrl_init(&s, &par, &d) == TH_E_PARAM, "zero gain accepted");
  th_ctrl_default_params(TH_R(1e-3), &par);
  par.singular_policy = 7;
  CHECK(th_ctrl_init(&s, &par, &d) == TH_E_PARAM, "unknown policy accepted");
  CHECK_DONE("test_controller");
}
