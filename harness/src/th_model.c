#include "th_model.h"

th_status th_m_wrist_limits(th_real lo[3], th_real hi[3]) {
  lo[0] = TM_MACRO(Q4_MIN);
  hi[0] = TM_MACRO(Q4_MAX);
  lo[1] = TM_MACRO(Q5_MIN);
  hi[1] = TM_MACRO(Q5_MAX);
  lo[2] = TM_MACRO(Q6_MIN);
  hi[2] = TM_MACRO(Q6_MAX);
  return TH_OK;
}

th_status th_m_check_limits_legs(const th_real x[6], const th_real q_p[3]) {
  th_real lo[3], hi[3];
  int i;
  if (x[2] < TH_RADIAL_MIN || x[2] > TH_RADIAL_MAX) return TH_E_RANGE;
  th_m_wrist_limits(lo, hi);
  for (i = 0; i < 3; ++i)
    if (x[3 + i] < lo[i] || x[3 + i] > hi[i]) return TH_E_RANGE;
  for (i = 0; i < 3; ++i)
    if (!(q_p[i] >= TH_LEG_MIN && q_p[i] <= TH_LEG_MAX)) return TH_E_RANGE;
  return TH_OK;
}

th_status th_m_check_limits(const th_real x[6]) {
  th_real q[3];
  int st;
  if ((st = TH_GEN(ik, x, q)) != TH_OK) return st;
  return th_m_check_limits_legs(x, q);
}

th_status th_m_check_cardan(const th_real x_p[3]) {
#if TH_HAS_EXACT
  th_real sigma[3];
  int i, st;
  if ((st = TH_GEN(cardan_sines, x_p, sigma)) != TH_OK) return st;
  for (i = 0; i < 3; ++i)
    if (!(sigma[i] >= TH_CARDAN_MIN_SIN)) return TH_E_SINGULAR;
  return TH_OK;
#else
  (void)x_p;
  return TH_E_PARAM;
#endif
}

th_status th_exact_model_available(int* available) {
  if (!available) return TH_E_NULL;
  *available = TH_HAS_EXACT;
  return TH_OK;
}
