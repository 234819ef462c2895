/* The harness's calls into the model's generated functions (internal, not public API).
 * Each returns TH_OK, or TH_E_GENERATED if the generated code reported failure. */
#ifndef TH_MODEL_H
#define TH_MODEL_H

#include "tricept_model.h"

#define TH_LEG_MIN TM_MACRO(LEG_LENGTH_MIN)
#define TH_LEG_MAX TM_MACRO(LEG_LENGTH_MAX)
#define TH_RADIAL_MIN TM_MACRO(RADIAL_LENGTH_MIN)
#define TH_RADIAL_MAX TM_MACRO(RADIAL_LENGTH_MAX)

int th_m_ik(const double x_p[3], double q_p[3]);
int th_m_jac_p_inv(const double x_p[3], double jinv[9]);
int th_m_jac_p(const double x_p[3], double j[9]);
int th_m_fk(const double x[6], double p_e[3], double r_e[9]);
int th_m_jac_e(const double x[6], double j[36]);
int th_m_jac_e_dot_xdot(const double x[6], const double xdot[6], double out[6]);
int th_m_mass_matrix(const double x[6], double b[36]);
int th_m_inverse_dynamics(const double x[6], const double xdot[6], const double y[6], double gamma[6]);
int th_m_actuator_forces(const double x[6], const double gamma[6], double tau[6]);
int th_m_rot_stiffness(const double quat[4], const double k_o[9], double out[9]);

/* Fused passes (generated extensions, see derive/fused.py). */
int th_m_cldk_inverse_rate(const double x_p[3], const double q_pd[3], const double qdot_pd[3], double gain,
                           double xdot_p[3], double e[3], double* rcond);
int th_m_cldk_transpose_rate(const double x_p[3], const double q_pd[3], double gain, double xdot_p[3], double e[3]);
int th_m_tool_kinematics(const double x[6], const double xdot[6], double p_e[3], double r_e[9], double j[36],
                         double jdot_xdot[6]);
int th_m_inverse_dynamics_tau(const double x[6], const double xdot[6], const double y[6], const double gamma_ext[6],
                              double gamma[6], double tau[6]);

/* Wrist limits of the model: lo[i], hi[i] for q4, q5, q6. */
int th_m_wrist_limits(double lo[3], double hi[3]);

/* TH_OK if x is inside every limit of the model (legs from k(x_p), r, wrist), else TH_E_RANGE. */
int th_m_check_limits(const double x[6]);

#endif
