#include "th_model.h"

#include "th.h"

typedef int (*th_casadi_fn)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int);

/* Work arrays live on the stack, sized at compile time from the generated macros: no heap and
 * no shared state, so calls are reentrant. */
static int th_call4(th_casadi_fn f, const double* a0, const double* a1, const double* a2, const double* a3,
                    double* r0, double* r1, double* r2, double* r3) {
  const casadi_real* arg[TM_MACRO(SZ_ARG_MAX) > 4 ? TM_MACRO(SZ_ARG_MAX) : 4];
  casadi_real* res[TM_MACRO(SZ_RES_MAX) > 4 ? TM_MACRO(SZ_RES_MAX) : 4];
  casadi_int iw[TM_MACRO(SZ_IW_MAX)];
  casadi_real w[TM_MACRO(SZ_W_MAX)];
  arg[0] = a0;
  arg[1] = a1;
  arg[2] = a2;
  arg[3] = a3;
  res[0] = r0;
  res[1] = r1;
  res[2] = r2;
  res[3] = r3;
  return f(arg, res, iw, w, 0) == 0 ? TH_OK : TH_E_GENERATED;
}

static int th_call(th_casadi_fn f, const double* a0, const double* a1, const double* a2, double* r0, double* r1) {
  return th_call4(f, a0, a1, a2, 0, r0, r1, 0, 0);
}

int th_m_ik(const double x_p[3], double q_p[3]) { return th_call(TM_FN(ik), x_p, 0, 0, q_p, 0); }

int th_m_jac_p_inv(const double x_p[3], double jinv[9]) { return th_call(TM_FN(jac_p_inv), x_p, 0, 0, jinv, 0); }

int th_m_jac_p(const double x_p[3], double j[9]) { return th_call(TM_FN(jac_p), x_p, 0, 0, j, 0); }

int th_m_fk(const double x[6], double p_e[3], double r_e[9]) { return th_call(TM_FN(fk), x, 0, 0, p_e, r_e); }

int th_m_jac_e(const double x[6], double j[36]) { return th_call(TM_FN(jac_e), x, 0, 0, j, 0); }

int th_m_jac_e_dot_xdot(const double x[6], const double xdot[6], double out[6]) {
  return th_call(TM_FN(jac_e_dot_xdot), x, xdot, 0, out, 0);
}

int th_m_mass_matrix(const double x[6], double b[36]) { return th_call(TM_FN(mass_matrix), x, 0, 0, b, 0); }

int th_m_inverse_dynamics(const double x[6], const double xdot[6], const double y[6], double gamma[6]) {
  return th_call(TM_FN(inverse_dynamics), x, xdot, y, gamma, 0);
}

int th_m_actuator_forces(const double x[6], const double gamma[6], double tau[6]) {
  return th_call(TM_FN(actuator_forces), x, gamma, 0, tau, 0);
}

int th_m_rot_stiffness(const double quat[4], const double k_o[9], double out[9]) {
  return th_call(TM_FN(rot_stiffness), quat, k_o, 0, out, 0);
}

int th_m_cldk_inverse_rate(const double x_p[3], const double q_pd[3], const double qdot_pd[3], double gain,
                           double xdot_p[3], double e[3], double* rcond) {
  return th_call4(TM_FN(cldk_inverse_rate), x_p, q_pd, qdot_pd, &gain, xdot_p, e, rcond, 0);
}

int th_m_cldk_transpose_rate(const double x_p[3], const double q_pd[3], double gain, double xdot_p[3], double e[3]) {
  return th_call4(TM_FN(cldk_transpose_rate), x_p, q_pd, &gain, 0, xdot_p, e, 0, 0);
}

int th_m_tool_kinematics(const double x[6], const double xdot[6], double p_e[3], double r_e[9], double j[36],
                         double jdot_xdot[6]) {
  return th_call4(TM_FN(tool_kinematics), x, xdot, 0, 0, p_e, r_e, j, jdot_xdot);
}

int th_m_inverse_dynamics_tau(const double x[6], const double xdot[6], const double y[6], const double gamma_ext[6],
                              double gamma[6], double tau[6]) {
  return th_call4(TM_FN(inverse_dynamics_tau), x, xdot, y, gamma_ext, gamma, tau, 0, 0);
}

int th_m_wrist_limits(double lo[3], double hi[3]) {
  lo[0] = TM_MACRO(Q4_MIN);
  hi[0] = TM_MACRO(Q4_MAX);
  lo[1] = TM_MACRO(Q5_MIN);
  hi[1] = TM_MACRO(Q5_MAX);
  lo[2] = TM_MACRO(Q6_MIN);
  hi[2] = TM_MACRO(Q6_MAX);
  return TH_OK;
}

int th_m_check_limits(const double x[6]) {
  double q[3], lo[3], hi[3];
  int i, st;
  if (x[2] < TH_RADIAL_MIN || x[2] > TH_RADIAL_MAX) return TH_E_RANGE;
  th_m_wrist_limits(lo, hi);
  for (i = 0; i < 3; ++i)
    if (x[3 + i] < lo[i] || x[3 + i] > hi[i]) return TH_E_RANGE;
  if ((st = th_m_ik(x, q)) != TH_OK) return st;
  for (i = 0; i < 3; ++i)
    if (!(q[i] >= TH_LEG_MIN && q[i] <= TH_LEG_MAX)) return TH_E_RANGE;
  return TH_OK;
}
