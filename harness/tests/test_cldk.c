/* CLDK: convergence with constant measurements, error codes, state unchanged on error. */
#include <string.h>

#include "check.h"
#include "th.h"
#include "th_math.h"
#include "th_model.h"

/* The most ill-conditioned J_p^-1 on a grid over the tilt box and the radial stroke. */
static th_real find_near_singular(th_real x_p[3]) {
  th_real best = 2, jinv[9], cand[3];
  int a, b, c;
  for (a = 0; a <= 60; ++a)
    for (b = 0; b <= 60; ++b)
      for (c = 0; c <= 4; ++c) {
        cand[0] = -TH_R(1.5) + TH_R(0.05) * a;
        cand[1] = -TH_R(1.5) + TH_R(0.05) * b;
        cand[2] = TH_RADIAL_MIN + TH_R(0.25) * c * (TH_RADIAL_MAX - TH_RADIAL_MIN);
        if (TH_GEN(jac_p_inv, cand, jinv) == TH_OK && th_rcond1(3, jinv) < best) {
          best = th_rcond1(3, jinv);
          memcpy(x_p, cand, sizeof cand);
        }
      }
  return best;
}

static th_real run_constant(int variant, const th_real x_true[3], const th_real x0[3], long steps, th_real* final_x) {
  th_cldk_options opt;
  th_cldk_state s;
  th_real q[3], qd[3] = {0, 0, 0}, xp[3], xdp[3], err = 0;
  long k;
  int i;
  memset(&opt, 0, sizeof opt);
  memset(&s, 0, sizeof s);
  TH_GEN(ik, x_true, q);
  CHECK_AS_READINGS(q);
  CHECK(th_cldk_default_options(variant, TH_R(1e-3), &opt) == TH_OK, "options");
  if (variant == TH_CLDK_TRANSPOSE) CHECK(th_cldk_transpose_gain(x_true, TH_R(1e-3), &opt.gain) == TH_OK, "gain");
  CHECK(th_cldk_init(&s, &opt, x0) == TH_OK, "init");
  for (k = 0; k < steps; ++k) CHECK(th_cldk_step(&s, q, qd, xp, xdp) == TH_OK, "step %ld", k);
  for (i = 0; i < 3; ++i) {
    final_x[i] = s.x_p[i];
    if (TH_FABS(s.x_p[i] - x_true[i]) > err) err = TH_FABS(s.x_p[i] - x_true[i]);
  }
  return err;
}

/* The true pose: home offset by (0.05, -0.04, 0.03), halved until it is inside this model's
 * limits (a narrow stroke does not fit the full offset). */
static void true_pose(const th_real home[6], th_real x_true[3]) {
  th_real x[6], scale = 1;
  int i, k;
  for (k = 0; k < 20; ++k, scale *= TH_R(0.5)) {
    memcpy(x, home, sizeof x);
    x[0] += TH_R(0.05) * scale;
    x[1] -= TH_R(0.04) * scale;
    x[2] += TH_R(0.03) * scale;
    if (th_m_check_limits(x) == TH_OK) break;
  }
  for (i = 0; i < 3; ++i) x_true[i] = x[i];
}

int main(void) {
  const th_real home[6] = TM_MACRO(HOME_INIT);
  const th_real x0[3] = {home[0], home[1], home[2]};
  th_real x_true[3];
  th_real fx[3], err;
  th_cldk_options opt;
  th_cldk_state s, before;
  th_real q[3], qd[3] = {0, 0, 0}, xp[3] = {7, 7, 7}, xdp[3] = {7, 7, 7};
  int i, st;

  /* Zeroed so that their padding is defined for the byte comparisons below. */
  memset(&opt, 0, sizeof opt);
  memset(&s, 0, sizeof s);
  memset(&before, 0, sizeof before);
  true_pose(home, x_true);

  err = run_constant(TH_CLDK_INVERSE, x_true, x0, 200, fx);
  CHECK(err < TOL(1e-10, 5e-7), "inverse variant error %g", (double)err); /* float: a few ulps of a leg length (6e-8 at 1 m) */
  err = run_constant(TH_CLDK_TRANSPOSE, x_true, x0, 20000, fx);
  CHECK(err < TOL(1e-10, 5e-7), "transpose variant error %g", (double)err); /* float: a few ulps of a leg length (6e-8 at 1 m) */

  th_cldk_default_options(TH_CLDK_INVERSE, TH_R(1e-3), &opt);
  CHECK(th_cldk_init(&s, &opt, x0) == TH_OK, "init");
  TH_GEN(ik, x0, q);
  memcpy(&before, &s, sizeof s);
  q[1] = NAN;
  CHECK(th_cldk_step(&s, q, qd, xp, xdp) == TH_E_NONFINITE, "NaN measurement accepted");
  TH_GEN(ik, x0, q);
  q[0] = TH_LEG_MAX + TH_R(0.01);
  CHECK_AS_READINGS(q);
  CHECK(th_cldk_step(&s, q, qd, xp, xdp) == TH_E_RANGE, "leg beyond limit accepted");
  CHECK(memcmp(&s, &before, sizeof s) == 0, "state changed on error");
  for (i = 0; i < 3; ++i) CHECK(xp[i] == 7 && xdp[i] == 7, "outputs touched on error");
  CHECK(th_cldk_step(0, q, qd, xp, xdp) == TH_E_NULL, "NULL state accepted");

  opt.gain = -1;
  CHECK(th_cldk_init(&s, &opt, x0) == TH_E_PARAM, "negative gain accepted");
  th_cldk_default_options(TH_CLDK_INVERSE, TH_R(1e-3), &opt);
  opt.dt = 0;
  CHECK(th_cldk_init(&s, &opt, x0) == TH_E_PARAM, "zero dt accepted");

  {
    /* Near a singularity of J_p (outside the shipped strokes, so limits are off here): the
     * inverse variant refuses, the transpose variant takes a finite step. */
    th_real near[3], jinv[9];
    const th_real rcond = find_near_singular(near);
    TH_GEN(jac_p_inv, near, jinv);
    printf("near-singular test point (%g, %g, %g), rcond %g\n", (double)near[0], (double)near[1], (double)near[2], (double)rcond);
    th_cldk_default_options(TH_CLDK_INVERSE, TH_R(1e-3), &opt);
    opt.check_limits = 0;
    opt.min_rcond = TH_R(1e-3);
    TH_GEN(ik, near, q);
    for (i = 0; i < 3; ++i) q[i] += TH_R(1e-3);
    CHECK_AS_READINGS(q);
    st = th_cldk_init(&s, &opt, near);
    CHECK(st == TH_OK, "init near singularity: %d", st);
    CHECK(th_rcond1(3, jinv) < opt.min_rcond, "test point not near a singularity (rcond %g)", (double)th_rcond1(3, jinv));
    CHECK(th_cldk_step(&s, q, qd, xp, xdp) == TH_E_SINGULAR, "singular J_p not reported");
    opt.variant = TH_CLDK_TRANSPOSE;
    th_cldk_init(&s, &opt, near);
    CHECK(th_cldk_step(&s, q, qd, xp, xdp) == TH_OK, "transpose variant failed near singularity");
    CHECK(th_all_finite(s.x_p, 3), "transpose estimate not finite");
  }
  CHECK_DONE("test_cldk");
}
