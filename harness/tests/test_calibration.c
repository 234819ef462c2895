/* Calibration offsets (spec section 4, [calibration]): the harness's measurement entry points
 * take readings and add the model's joint zero offsets (true value = reading + offset) before
 * any kinematics. Holds for any model: a model without [calibration] has zero offsets. */
#include <math.h>
#include <string.h>

#include "check.h"
#include "th.h"
#include "th_math.h"
#include "th_model.h"

static const th_real leg_offsets[3] = TM_MACRO(LEG_OFFSETS_INIT);
static const th_real wrist_offsets[3] = TM_MACRO(WRIST_OFFSETS_INIT);

static void test_readings_to_joints(void) {
  const th_real readings[6] = {TH_R(0.9), TH_R(0.8), TH_R(1.0), TH_R(0.1), TH_R(0.5), TH_R(-0.2)};
  th_real q[6], same[6], legs[3], bad[6];
  int i;
  CHECK(th_readings_to_joints(readings, q) == TH_OK, "readings to joints");
  for (i = 0; i < 6; ++i)
    CHECK(q[i] == readings[i] + (i < 3 ? leg_offsets[i] : wrist_offsets[i - 3]), "q%d is reading + offset", i + 1);
  memcpy(same, readings, sizeof same);
  CHECK(th_readings_to_joints(same, same) == TH_OK, "in place");
  CHECK(memcmp(same, q, sizeof q) == 0, "in place gives the same joints");
  CHECK(th_leg_readings_to_lengths(readings, legs) == TH_OK, "leg readings");
  for (i = 0; i < 3; ++i) CHECK(legs[i] == q[i], "leg %d as th_readings_to_joints", i + 1);

  memcpy(bad, readings, sizeof bad);
  bad[4] = (th_real)NAN;
  memcpy(same, q, sizeof same);
  CHECK(th_readings_to_joints(bad, same) == TH_E_NONFINITE, "NaN reading refused");
  CHECK(memcmp(same, q, sizeof q) == 0, "q unchanged after a refused reading");
  bad[1] = (th_real)INFINITY;
  CHECK(th_leg_readings_to_lengths(bad, legs) == TH_E_NONFINITE, "inf leg reading refused");
  CHECK(th_readings_to_joints(0, q) == TH_E_NULL, "NULL readings");
  CHECK(th_readings_to_joints(readings, 0) == TH_E_NULL, "NULL joints");
  CHECK(th_leg_readings_to_lengths(0, legs) == TH_E_NULL, "NULL leg readings");
}

/* The CLDK started and stepped from readings of the home pose finds the home pose: the
 * offsets are added before the direct kinematics and the leg error. */
static void test_cldk_takes_readings(void) {
  static const th_real home[6] = TM_MACRO(HOME_INIT);
  th_real q[3], readings[3], qd[3] = {0, 0, 0}, xp[3], xdp[3], start[3];
  th_cldk_options opt;
  th_cldk_state s;
  int i, n_within = 0;
  long k;
  TH_GEN(ik, home, q);
  for (i = 0; i < 3; ++i) readings[i] = q[i] - leg_offsets[i];
  CHECK(th_cldk_default_options(TH_CLDK_INVERSE, TH_R(1e-3), &opt) == TH_OK, "options");
  CHECK(th_cldk_init_from_legs(&s, &opt, readings, 0, &n_within) == TH_OK, "start from the home's readings");
  CHECK(n_within >= 1, "home within limits");
  for (i = 0; i < 3; ++i) CHECK_CLOSE(s.x_p[i], home[i], TOL(1e-9, 2e-4));
  /* Start off the home pose (r towards the middle of its stroke: home may be on a limit) and
   * let the steps pull the estimate onto the readings' pose. */
  for (i = 0; i < 3; ++i) start[i] = home[i] + (i < 2 ? TH_R(0.01) : TH_R(0.005));
  if (home[2] > TH_R(0.5) * (TH_RADIAL_MIN + TH_RADIAL_MAX)) start[2] = home[2] - TH_R(0.005);
  CHECK(th_cldk_init(&s, &opt, start) == TH_OK, "init");
  for (k = 0; k < 60; ++k) CHECK(th_cldk_step(&s, readings, qd, xp, xdp) == TH_OK, "step %ld", k);
  for (i = 0; i < 3; ++i) CHECK_CLOSE(s.x_p[i], home[i], TOL(1e-9, 2e-4));
  for (i = 0; i < 3; ++i) CHECK_CLOSE(s.error[i], 0, TOL(1e-12, 5e-6));
}

int main(void) {
  test_readings_to_joints();
  test_cldk_takes_readings();
  CHECK_DONE("calibration");
}
