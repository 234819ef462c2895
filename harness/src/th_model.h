/* The harness's binding to one model's generated code (internal, not public API): the
 * generated typed entry points, called through TH_GEN so that a failure reported by generated
 * code becomes TH_E_GENERATED, and the model's limits. */
#ifndef TH_MODEL_H
#define TH_MODEL_H

#include "th_status.h"
#include "tricept-model.h"
#include "th_ctrl.h"

/* TH_GEN(fk, x, p_e, r_e) calls N_fk_eval(x, p_e, r_e) of the configured model N. */
#define TH_GEN(fn, ...) ((TM_FN(fn##_eval)(__VA_ARGS__) == 0) ? TH_OK : TH_E_GENERATED)

#define TH_LEG_MIN TM_MACRO(LEG_LENGTH_MIN)
#define TH_LEG_MAX TM_MACRO(LEG_LENGTH_MAX)
#define TH_RADIAL_MIN TM_MACRO(RADIAL_LENGTH_MIN)
#define TH_RADIAL_MAX TM_MACRO(RADIAL_LENGTH_MAX)

/* Limits are judged with this slack (m for lengths, rad for angles, and on the passive joints'
 * cosines): a pose on a limit, as the direct kinematics or the CLDK recover it with rounding
 * (a robot at rest against a stop, a home pose on a limit), is within it. Far below anything
 * mechanical (1 nm, or 10 um in float, whose rounding of a 1 m quantity is 6e-8), far above
 * the rounding. tricept.model.loader.LIMIT_SLACK is the double value. */
#if TH_REAL_IS_FLOAT
#define TH_LIMIT_SLACK TH_R(1e-5)
#else
#define TH_LIMIT_SLACK TH_R(1e-9)
#endif
/* lo - slack <= v <= hi + slack; false for NaN. */
#define TH_WITHIN(v, lo, hi) (((v) >= ((lo) - TH_LIMIT_SLACK)) && ((v) <= ((hi) + TH_LIMIT_SLACK)))

/* Wrist limits of the model: lo[i], hi[i] for q4, q5, q6. */
th_status th_m_wrist_limits(th_real lo[3], th_real hi[3]);

/* TH_OK if x is inside every limit of the model (legs from k(x_p), r, wrist, and the passive
 * joints' swings: th_m_check_passive), else TH_E_RANGE. */
th_status th_m_check_limits(const th_real x[6]);
/* The same with the leg lengths q_p = k(x_p) already computed. */
th_status th_m_check_limits_legs(const th_real x[6], const th_real q_p[3]);
/* The same with the passive joints' cosines too (cos_cardan, cos_spherical of
 * N_passive_cosines, as N_control_step gives them). */
th_status th_m_check_limits_cosines(const th_real x[6], const th_real q_p[3], const th_real cosines[6]);

/* 1 if the model has limits.cardan or limits.spherical (spec section 4), else 0. */
#define TH_HAS_PASSIVE_LIMITS TM_MACRO(HAS_PASSIVE_LIMITS)
/* Which passive joint th_m_passive_limits found outside its limit. */
#define TH_PASSIVE_CARDAN 1
#define TH_PASSIVE_SPHERICAL 2
/* TH_OK if every leg's Cardan and spherical joint at x_p has swung no further from its home
 * direction than limits.cardan and limits.spherical (N_passive_cosines against the header's
 * CARDAN_LIMIT_COS and SPHERICAL_LIMIT_COS; always TH_OK for a model without them), else
 * TH_E_RANGE with *leg (1..3) and *joint (TH_PASSIVE_*) naming the first one outside, each
 * pointer may be NULL. A non-finite cosine (a leg of zero length) counts as outside. */
th_status th_m_passive_limits(const th_real x_p[3], int* leg, int* joint);
/* th_m_passive_limits without the naming. */
th_status th_m_check_passive(const th_real x_p[3]);

/* 1 if this build's model has the exact model's generated functions (spec 3b), else 0. */
#define TH_HAS_EXACT TM_MACRO(HAS_EXACT_MODEL)

/* TH_OK if every leg axis is at least 5 degrees from its Cardan axis' line (spec 3b:
 * sigma_i = |c_i x u_i| >= TH_CARDAN_MIN_SIN), TH_E_SINGULAR if not, TH_E_PARAM if the model
 * has no exact leg keys. */
th_status th_m_check_cardan(const th_real x_p[3]);

/* The generated dynamics of one th_dynamics_model, chosen at run time: the approximate model's
 * functions or, for TH_MODEL_EXACT, the exact model's after th_m_check_cardan. TH_E_PARAM for an
 * unknown model or the exact one in a build whose model has none (th_m_check_dynamics_model). */
th_status th_m_check_dynamics_model(int model);
/* xddot = B^-1 (gamma - C xdot - g): N_forward_dynamics or N_exact_forward_dynamics. */
th_status th_m_forward_dynamics(int model, const th_real x[6], const th_real xdot[6], const th_real gamma[6],
                                th_real xddot[6]);
/* B(x): N_mass_matrix or N_exact_mass_matrix. */
th_status th_m_mass_matrix(int model, const th_real x[6], th_real b[36]);
/* gamma = B y + C xdot + g + gamma_ext and tau = J^T gamma: N_[exact_]inverse_dynamics_tau. */
th_status th_m_inverse_dynamics_tau(int model, const th_real x[6], const th_real xdot[6], const th_real y[6],
                                    const th_real gamma_ext[6], th_real gamma[6], th_real tau[6]);

/* The model's family of parameter functions (N_*_param): TH_MODEL_EXACT where the model has
 * the exact leg keys, else TH_MODEL_APPROXIMATE. */
#define TH_PARAM_FAMILY ((TH_HAS_EXACT != 0) ? TH_MODEL_EXACT : TH_MODEL_APPROXIMATE)
#define TH_N_BASE TM_MACRO(N_BASE_PARAMS)
/* gamma = Y_b pi_b + gamma_ext (N_inverse_dynamics_param) and tau = J^T gamma
 * (N_actuator_forces); the exact family after th_m_check_cardan. */
th_status th_m_inverse_dynamics_param_tau(const th_real x[6], const th_real xdot[6], const th_real y[6],
                                          const th_real gamma_ext[6], const th_real pi_b[], th_real gamma[6],
                                          th_real tau[6]);

#endif
