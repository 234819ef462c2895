#include "th_model.h"

#include <math.h>

#include "th_math.h"

th_status th_m_wrist_limits(th_real lo[3], th_real hi[3]) {
  lo[0] = TM_MACRO(Q4_MIN);
  hi[0] = TM_MACRO(Q4_MAX);
  lo[1] = TM_MACRO(Q5_MIN);
  hi[1] = TM_MACRO(Q5_MAX);
  lo[2] = TM_MACRO(Q6_MIN);
  hi[2] = TM_MACRO(Q6_MAX);
  return TH_OK;
}

/* r, the wrist angles and the leg lengths q_p within the model's limits. */
static th_status check_joint_limits(const th_real x[6], const th_real q_p[3]) {
  th_real lo[3];
  th_real hi[3];
  int i;
  if (!TH_WITHIN(x[2], TH_RADIAL_MIN, TH_RADIAL_MAX)) {
    return TH_E_RANGE;
  }
  (void)th_m_wrist_limits(lo, hi);
  for (i = 0; i < 3; ++i) {
    if (!TH_WITHIN(x[3 + i], lo[i], hi[i])) {
      return TH_E_RANGE;
    }
  }
  for (i = 0; i < 3; ++i) {
    if (!TH_WITHIN(q_p[i], TH_LEG_MIN, TH_LEG_MAX)) {
      return TH_E_RANGE;
    }
  }
  return TH_OK;
}

th_status th_m_check_limits_legs(const th_real x[6], const th_real q_p[3]) {
  const th_status st = check_joint_limits(x, q_p);
  return (st != TH_OK) ? st : th_m_check_passive(x);
}

/* The passive joints' cosines c = (cos_cardan, cos_spherical) of N_passive_cosines against the
 * header's bounds. Cosines, not angles: cos is decreasing on [0, pi], so swing <= limit iff
 * cos >= cos(limit), and no acos is needed. A model without one of the limits has the cosine -2
 * for it. */
static th_status passive_from_cosines(const th_real c[6], int* leg, int* joint) {
  const th_real bound[2] = {TM_MACRO(CARDAN_LIMIT_COS), TM_MACRO(SPHERICAL_LIMIT_COS)};
  int i;
  int k;
  for (i = 0; i < 3; ++i) {
    for (k = 0; k < 2; ++k) {
      if (!(c[(3 * k) + i] >= (bound[k] - TH_LIMIT_SLACK))) {
        if (leg != NULL) {
          *leg = i + 1;
        }
        if (joint != NULL) {
          if (k == 0) {
            *joint = TH_PASSIVE_CARDAN;
          } else {
            *joint = TH_PASSIVE_SPHERICAL;
          }
        }
        return TH_E_RANGE;
      }
    }
  }
  return TH_OK;
}

th_status th_m_check_limits_cosines(const th_real x[6], const th_real q_p[3], const th_real cosines[6]) {
  const th_status st = check_joint_limits(x, q_p);
  if (st != TH_OK) {
    return st;
  }
  return (TH_HAS_PASSIVE_LIMITS != 0) ? passive_from_cosines(cosines, NULL, NULL) : TH_OK;
}

th_status th_m_passive_limits(const th_real x_p[3], int* leg, int* joint) {
#if TH_HAS_PASSIVE_LIMITS
  th_real c[6];
  th_status st;
  st = TH_GEN(passive_cosines, x_p, c, &c[3]);
  if (st != TH_OK) {
    return st;
  }
  return passive_from_cosines(c, leg, joint);
#else
  (void)x_p;
  (void)leg;
  (void)joint;
  return TH_OK;
#endif
}

th_status th_m_check_passive(const th_real x_p[3]) { return th_m_passive_limits(x_p, NULL, NULL); }

th_status th_m_check_limits(const th_real x[6]) {
  th_real q[3];
  th_status st;
  st = TH_GEN(ik, x, q);
  if (st != TH_OK) {
    return st;
  }
  return th_m_check_limits_legs(x, q);
}

th_status th_m_check_cardan(const th_real x_p[3]) {
#if TH_HAS_EXACT
  th_real sigma[3];
  int i;
  th_status st;
  st = TH_GEN(cardan_sines, x_p, sigma);
  if (st != TH_OK) {
    return st;
  }
  for (i = 0; i < 3; ++i) {
    if (!(sigma[i] >= TH_CARDAN_MIN_SIN)) {
      return TH_E_SINGULAR;
    }
  }
  return TH_OK;
#else
  (void)x_p;
  return TH_E_PARAM;
#endif
}

th_status th_exact_model_available(int* available) {
  if (available == NULL) {
    return TH_E_NULL;
  }
  *available = TH_HAS_EXACT;
  return TH_OK;
}

th_status th_m_check_dynamics_model(int model) {
  if ((model == (int)TH_MODEL_APPROXIMATE) || ((model == (int)TH_MODEL_EXACT) && (TH_HAS_EXACT != 0))) {
    return TH_OK;
  }
  return TH_E_PARAM;
}

/* The exact model's functions are not finite on the Cardan singular set: checked first. */
#if TH_HAS_EXACT
#define TH_M_DISPATCH(model, x, fn, ...)                                         \
  do {                                                                           \
    th_status st_;                                                               \
    st_ = th_m_check_dynamics_model(model);                                      \
    if (st_ != TH_OK) {                                                          \
      return st_;                                                                \
    }                                                                            \
    if ((model) == (int)TH_MODEL_EXACT) {                                        \
      st_ = th_m_check_cardan(x);                                                \
      if (st_ != TH_OK) {                                                        \
        return st_;                                                              \
      }                                                                          \
      return TH_GEN(exact_##fn, __VA_ARGS__);                                    \
    }                                                                            \
    return TH_GEN(fn, __VA_ARGS__);                                              \
  } while (0)
#else
#define TH_M_DISPATCH(model, x, fn, ...)                                         \
  do {                                                                           \
    th_status st_;                                                               \
    st_ = th_m_check_dynamics_model(model);                                      \
    if (st_ != TH_OK) {                                                          \
      return st_;                                                                \
    }                                                                            \
    return TH_GEN(fn, __VA_ARGS__);                                              \
  } while (0)
#endif

th_status th_m_forward_dynamics(int model, const th_real x[6], const th_real xdot[6], const th_real gamma[6],
                                th_real xddot[6]) {
  TH_M_DISPATCH(model, x, forward_dynamics, x, xdot, gamma, xddot);
}

th_status th_m_mass_matrix(int model, const th_real x[6], th_real b[36]) {
  TH_M_DISPATCH(model, x, mass_matrix, x, b);
}

th_status th_m_inverse_dynamics_tau(int model, const th_real x[6], const th_real xdot[6], const th_real y[6],
                                    const th_real gamma_ext[6], th_real gamma[6], th_real tau[6]) {
  TH_M_DISPATCH(model, x, inverse_dynamics_tau, x, xdot, y, gamma_ext, gamma, tau);
}

/* The controller's array must hold any model's pi_b. */
typedef char th_check_base_params_fit[(TM_MACRO(N_BASE_PARAMS) <= TH_MAX_BASE_PARAMS) ? 1 : -1];

th_status th_n_base_params(int* n) {
  if (n == NULL) {
    return TH_E_NULL;
  }
  *n = TH_N_BASE;
  return TH_OK;
}

th_status th_model_base_params(th_real pi_b[TH_MAX_BASE_PARAMS]) {
  static const th_real values[] = TM_MACRO(BASE_PARAMS_INIT);
  int i;
  if (pi_b == NULL) {
    return TH_E_NULL;
  }
  for (i = 0; i < TH_N_BASE; ++i) {
    pi_b[i] = values[i];
  }
  return TH_OK;
}

th_status th_payload_base_params(th_real mass, const th_real com[3], const th_real inertia[6],
                                 th_real pi_b[TH_MAX_BASE_PARAMS]) {
  th_real delta[TH_MAX_BASE_PARAMS];
  int i;
  th_status st;
  if ((com == NULL) || (inertia == NULL) || (pi_b == NULL)) {
    return TH_E_NULL;
  }
  if ((isfinite(mass) == 0) || (th_all_finite(com, 3) == 0) || (th_all_finite(inertia, 6) == 0)) {
    return TH_E_NONFINITE;
  }
  if (!(mass >= TH_R(0.0))) {
    return TH_E_PARAM;
  }
  st = TH_GEN(payload_base_params, &mass, com, inertia, delta);
  if (st != TH_OK) {
    return st;
  }
  st = th_model_base_params(pi_b);
  if (st != TH_OK) {
    return st;
  }
  for (i = 0; i < TH_N_BASE; ++i) {
    pi_b[i] += delta[i];
  }
  return TH_OK;
}

th_status th_m_inverse_dynamics_param_tau(const th_real x[6], const th_real xdot[6], const th_real y[6],
                                          const th_real gamma_ext[6], const th_real pi_b[], th_real gamma[6],
                                          th_real tau[6]) {
  int i;
  th_status st;
#if TH_HAS_EXACT
  st = th_m_check_cardan(x);
  if (st != TH_OK) {
    return st;
  }
#endif
  st = TH_GEN(inverse_dynamics_param, x, xdot, y, pi_b, gamma);
  if (st != TH_OK) {
    return st;
  }
  for (i = 0; i < 6; ++i) {
    gamma[i] += gamma_ext[i];
  }
  return TH_GEN(actuator_forces, x, gamma, tau);
}
