/* th_cldk_init_from_legs from any leg readings and hint, then th_cldk_step on any measurements:
 * TH_OK only with finite outputs and a finite state; on an error the state is byte-for-byte
 * unchanged and the outputs keep their sentinels. */
#include "fuzz.h"

#define SENTINEL TH_R(12345.0)
#define STEPS 8

static int untouched(const th_real* v, int n) {
  int i;
  for (i = 0; i < n; ++i)
    if (v[i] != SENTINEL) return 0;
  return 1;
}

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fz_input in = {data, size};
  const th_real home[6] = TM_MACRO(HOME_INIT);
  th_real q_home[3], q_p[3], hint[3], dt;
  th_cldk_options opt;
  th_cldk_state s, before;
  int variant, n_within = -7, k;
  th_status st;

  if (TH_GEN(ik, home, q_home) != TH_OK) abort();
  variant = fz_byte(&in) % 3; /* 2 is no variant */
  dt = fz_real(&in, TH_R(1e-3), TH_R(1e-3));
  memset(&opt, 0x5a, sizeof opt);
  memcpy(&before, &opt, sizeof opt);
  st = th_cldk_default_options(variant, dt, &opt);
  FZ_KNOWN_STATUS(st);
  if (st != TH_OK) {
    FZ_REQUIRE(memcmp(&opt, &before, sizeof opt) == 0, "options written on error");
    return 0;
  }
  opt.integrator = fz_byte(&in) % 2;
  fz_reals(&in, q_p, q_home, TH_R(0.05), 3);
  fz_reals(&in, hint, home, TH_R(0.2), 3);
  memset(&s, 0x5a, sizeof s);
  memcpy(&before, &s, sizeof s);
  st = th_cldk_init_from_legs(&s, &opt, q_p, fz_byte(&in) % 2 ? hint : NULL, &n_within);
  FZ_KNOWN_STATUS(st);
  if (st != TH_OK) {
    FZ_REQUIRE(memcmp(&s, &before, sizeof s) == 0, "state written by a failed init");
    return 0;
  }
  FZ_REQUIRE(th_all_finite(s.x_p, 3) && n_within >= 1, "init: non-finite estimate or no solution with TH_OK");
  for (k = 0; k < STEPS && in.n > 0; ++k) {
    th_real q_pd[3], qdot_pd[3], x_p[3], xdot_p[3];
    fz_reals(&in, q_pd, q_p, TH_R(0.01), 3);
    fz_reals(&in, qdot_pd, NULL, TH_R(0.1), 3);
    x_p[0] = x_p[1] = x_p[2] = xdot_p[0] = xdot_p[1] = xdot_p[2] = SENTINEL;
    memcpy(&before, &s, sizeof s);
    st = th_cldk_step(&s, q_pd, qdot_pd, x_p, xdot_p);
    FZ_KNOWN_STATUS(st);
    if (st != TH_OK) {
      FZ_REQUIRE(memcmp(&s, &before, sizeof s) == 0, "state changed by a failed step");
      FZ_REQUIRE(untouched(x_p, 3) && untouched(xdot_p, 3), "outputs written by a failed step");
      continue;
    }
    FZ_REQUIRE(th_all_finite(x_p, 3) && th_all_finite(xdot_p, 3), "non-finite output with TH_OK");
    FZ_REQUIRE(th_all_finite(s.x_p, 3) && th_all_finite(s.error, 3) && isfinite((double)s.gain),
               "non-finite state after TH_OK");
  }
  return 0;
}
