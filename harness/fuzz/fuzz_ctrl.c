/* th_ctrl_step from an initialised controller (either singular policy, any orientation form) on
 * any state estimate, wrench and desired motion: TH_OK only with a finite tau; on an error the
 * state is byte-for-byte unchanged and tau keeps its sentinels. */
#include "fuzz.h"

#define SENTINEL TH_R(12345.0)
#define STEPS 6

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fz_input in = {data, size};
  const th_real home[6] = TM_MACRO(HOME_INIT);
  th_real p_e[3], r_e[9], quat[4];
  th_ctrl_params par;
  th_ctrl_state s, before;
  th_frame_motion d;
  int k, i;
  th_status st;

  if (TH_GEN(fk, home, p_e, r_e) != TH_OK) abort();
  th_rot_to_quat(r_e, quat);
  if (th_ctrl_default_params(TH_R(1e-3), &par) != TH_OK) abort();
  par.singular_policy = fz_byte(&in) % 2;
  par.orientation = fz_byte(&in) % 3;
  memset(&d, 0, sizeof d);
  memcpy(d.p, p_e, sizeof p_e);
  memcpy(d.quat, quat, sizeof quat);
  memset(&s, 0, sizeof s);
  if (th_ctrl_init(&s, &par, &d) != TH_OK) abort();
  for (k = 0; k < STEPS && in.n > 0; ++k) {
    th_real x[6], xdot[6], h[6], tau[6];
    th_frame_motion want;
    th_ctrl_diag diag;
    fz_reals(&in, x, home, TH_R(0.05), 6);
    fz_reals(&in, xdot, NULL, TH_R(0.5), 6);
    fz_reals(&in, h, NULL, TH_R(50.0), 6);
    memset(&want, 0, sizeof want);
    fz_reals(&in, want.p, p_e, TH_R(0.05), 3);
    fz_reals(&in, want.v, NULL, TH_R(0.2), 3);
    fz_reals(&in, want.a, NULL, TH_R(1.0), 3);
    fz_quat(&in, quat, want.quat);
    fz_reals(&in, want.w, NULL, TH_R(0.5), 3);
    fz_reals(&in, want.wdot, NULL, TH_R(1.0), 3);
    for (i = 0; i < 6; ++i) tau[i] = SENTINEL;
    memcpy(&before, &s, sizeof s);
    st = th_ctrl_step(&s, x, xdot, h, &want, tau, fz_byte(&in) % 2 ? &diag : NULL);
    FZ_KNOWN_STATUS(st);
    if (st != TH_OK) {
      FZ_REQUIRE(memcmp(&s, &before, sizeof s) == 0, "state changed by a failed step");
      for (i = 0; i < 6; ++i) FZ_REQUIRE(tau[i] == SENTINEL, "tau written by a failed step");
      continue;
    }
    FZ_REQUIRE(th_all_finite(tau, 6), "non-finite tau with TH_OK");
    FZ_REQUIRE(th_all_finite(s.dp, 3) && th_all_finite(s.dv, 3) && th_all_finite(s.q_dc, 4) &&
               th_all_finite(s.dw, 3) && th_all_finite(s.phi, 3) && th_all_finite(s.phidot, 3),
               "non-finite controller state after TH_OK");
  }
  return 0;
}
