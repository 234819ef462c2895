/* th_dk_all on any leg lengths and capacity: TH_OK only with *n <= capacity solutions, each
 * finite, with alpha and beta in (-pi, pi], within-limits flags 0 or 1 and those first, and the
 * leg residual within TH_DK_RESIDUAL_TOL; on an error nothing is written. */
#include "fuzz.h"

#define SENTINEL 12345.0
#define FZ_PI 3.14159265358979323846

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fz_input in = {data, size};
  const th_real home[6] = TM_MACRO(HOME_INIT);
  th_real q_home[3], q_r[3];
  double q[3], x[TH_DK_MAX_SOLUTIONS][3];
  int within[TH_DK_MAX_SOLUTIONS], n = -7, capacity, i, k;
  th_status st;

  if (TH_GEN(ik, home, q_home) != TH_OK) abort();
  fz_reals(&in, q_r, q_home, TH_R(0.3), 3);
  for (i = 0; i < 3; ++i) q[i] = (double)q_r[i];
  capacity = fz_byte(&in) % (TH_DK_MAX_SOLUTIONS + 1);
  for (k = 0; k < TH_DK_MAX_SOLUTIONS; ++k) {
    within[k] = -7;
    for (i = 0; i < 3; ++i) x[k][i] = SENTINEL;
  }
  st = th_dk_all(q, x, within, capacity, &n);
  FZ_KNOWN_STATUS(st);
  if (st != TH_OK) {
    FZ_REQUIRE(n == -7, "*n written on error");
    for (k = 0; k < TH_DK_MAX_SOLUTIONS; ++k)
      FZ_REQUIRE(within[k] == -7 && x[k][0] == SENTINEL && x[k][1] == SENTINEL && x[k][2] == SENTINEL,
                 "a solution written on error");
    return 0;
  }
  FZ_REQUIRE(n >= 0 && n <= capacity, "*n outside [0, capacity]");
  for (k = 0; k < n; ++k) {
    double back[3];
    FZ_REQUIRE(isfinite(x[k][0]) && isfinite(x[k][1]) && isfinite(x[k][2]), "non-finite solution with TH_OK");
    FZ_REQUIRE(x[k][0] > -FZ_PI && x[k][0] <= FZ_PI && x[k][1] > -FZ_PI && x[k][1] <= FZ_PI, "angle outside (-pi, pi]");
    FZ_REQUIRE(within[k] == 0 || within[k] == 1, "within_limits not 0 or 1");
    FZ_REQUIRE(k == 0 || within[k] <= within[k - 1], "a solution within limits after one outside");
    FZ_REQUIRE(th_dk_leg_lengths(x[k], back) == TH_OK, "leg lengths of a solution");
    for (i = 0; i < 3; ++i)
      FZ_REQUIRE(fabs(back[i] - q[i]) <= TH_DK_RESIDUAL_TOL * (1.0 > fabs(q[i]) ? 1.0 : fabs(q[i])),
                 "leg residual above TH_DK_RESIDUAL_TOL");
  }
  for (k = n; k < TH_DK_MAX_SOLUTIONS; ++k) FZ_REQUIRE(within[k] == -7, "written past *n");
  return 0;
}
