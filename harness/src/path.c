/* Desired tool path: quintic time scaling s(t) (zero velocity and acceleration at both ends)
 * along a straight line and along the shorter rotation between the two orientations. */
#include <math.h>

#include "th_path.h"
#include "th_math.h"

th_status th_path_eval(const th_real p0[3], const th_real quat0[4], const th_real p1[3], const th_real quat1[4],
                 th_real move_time, th_real t, th_frame_motion* out) {
  th_real s = TH_R(1.0);
  th_real sd = TH_R(0.0);
  th_real sdd = TH_R(0.0);
  th_real rel[4];
  th_real axis[3];
  th_real axis_base[3];
  th_real r0[9];
  th_real half[4];
  th_real theta;
  th_real n;
  int i;
  if ((p0 == NULL) || (quat0 == NULL) || (p1 == NULL) || (quat1 == NULL) || (out == NULL)) {
    return TH_E_NULL;
  }
  if ((th_all_finite(p0, 3) == 0) || (th_all_finite(quat0, 4) == 0) || (th_all_finite(p1, 3) == 0) ||
      (th_all_finite(quat1, 4) == 0) || (isfinite(move_time) == 0) || (isfinite(t) == 0)) {
    return TH_E_NONFINITE;
  }
  if (!(move_time > TH_R(0.0))) {
    return TH_E_PARAM;
  }
  if ((TH_FABS(th_quat_norm(quat0) - TH_R(1.0)) > TH_UNIT_TOL) ||
      (TH_FABS(th_quat_norm(quat1) - TH_R(1.0)) > TH_UNIT_TOL)) {
    return TH_E_NOT_UNIT;
  }
  if (t <= TH_R(0.0)) {
    s = TH_R(0.0);
  } else if (t < move_time) {
    const th_real u = t / move_time;
    const th_real u2 = u * u;
    const th_real u3 = u2 * u;
    s = u3 * ((TH_R(10.0) - (TH_R(15.0) * u)) + (TH_R(6.0) * u2));
    sd = ((TH_R(30.0) * u2) * ((TH_R(1.0) - (TH_R(2.0) * u)) + u2)) / move_time;
    sdd = ((TH_R(60.0) * u) * ((TH_R(1.0) - (TH_R(3.0) * u)) + (TH_R(2.0) * u2))) / (move_time * move_time);
  } else {
    /* t >= move_time: at the end, at rest (s = 1, sd = sdd = 0) */
  }
  th_quat_between(quat0, quat1, rel);
  n = th_norm3(&rel[1]);
  theta = TH_R(2.0) * TH_ATAN2(n, rel[0]);
  for (i = 0; i < 3; ++i) {
    axis[i] = (n > TH_R(0.0)) ? (rel[1 + i] / n) : TH_R(0.0);
  }
  th_quat_to_rot(quat0, r0);
  th_mat3_mul_vec(r0, axis, axis_base);
  half[0] = TH_COS(TH_R(0.5) * s * theta);
  for (i = 0; i < 3; ++i) {
    half[1 + i] = TH_SIN(TH_R(0.5) * s * theta) * axis[i];
  }
  th_quat_mul(quat0, half, out->quat);
  th_quat_normalize(out->quat);
  for (i = 0; i < 3; ++i) {
    const th_real d = p1[i] - p0[i];
    out->p[i] = p0[i] + (s * d);
    out->v[i] = sd * d;
    out->a[i] = sdd * d;
    out->w[i] = sd * theta * axis_base[i];
    out->wdot[i] = sdd * theta * axis_base[i];
  }
  return TH_OK;
}
