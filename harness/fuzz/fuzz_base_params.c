/* th_ctrl_set_base_params on a running controller with any parameters and count: TH_OK only when
 * they are finite and n is the model's n_b, and then the controller uses them (and its next step
 * gives a finite tau or an error, never a non-finite tau); on an error the state is unchanged. */
#include "fuzz.h"

#define SENTINEL TH_R(12345.0)

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fz_input in = {data, size};
  const th_real home[6] = TM_MACRO(HOME_INIT);
  const th_real zero6[6] = {0, 0, 0, 0, 0, 0};
  th_real p_e[3], r_e[9], model_pi[TH_MAX_BASE_PARAMS], pi_b[TH_MAX_BASE_PARAMS], tau[6];
  th_ctrl_params par;
  th_ctrl_state s, before;
  th_frame_motion d;
  int n_b, n, i;
  th_status st;

  if (TH_GEN(fk, home, p_e, r_e) != TH_OK || th_n_base_params(&n_b) != TH_OK ||
      th_model_base_params(model_pi) != TH_OK || th_ctrl_default_params(TH_R(1e-3), &par) != TH_OK)
    abort();
  if (TH_HAS_EXACT) par.dynamics_model = TH_MODEL_EXACT; /* the parameter functions are the model file's family */
  memset(&d, 0, sizeof d);
  memcpy(d.p, p_e, sizeof p_e);
  th_rot_to_quat(r_e, d.quat);
  memset(&s, 0, sizeof s);
  if (th_ctrl_init(&s, &par, &d) != TH_OK) abort();
  n = fz_byte(&in) % 4 == 0 ? fz_byte(&in) - 128 : n_b;
  for (i = 0; i < TH_MAX_BASE_PARAMS; ++i)
    pi_b[i] = fz_real(&in, i < n_b ? model_pi[i] : TH_R(0.0), TH_R(0.2) * (TH_R(1e-3) + (th_real)fabs((double)(i < n_b ? model_pi[i] : 0))));
  memcpy(&before, &s, sizeof s);
  st = th_ctrl_set_base_params(&s, fz_byte(&in) % 8 == 0 ? NULL : pi_b, n);
  FZ_KNOWN_STATUS(st);
  if (st != TH_OK) {
    FZ_REQUIRE(memcmp(&s, &before, sizeof s) == 0, "state changed by a refused update");
    return 0;
  }
  FZ_REQUIRE(n == n_b && th_all_finite(pi_b, n_b), "accepted a wrong count or non-finite parameters");
  FZ_REQUIRE(s.par.use_base_params == 1 && memcmp(s.par.base_params, pi_b, (size_t)n_b * sizeof *pi_b) == 0,
             "accepted parameters not in use");
  for (i = 0; i < 6; ++i) tau[i] = SENTINEL;
  memcpy(&before, &s, sizeof s);
  st = th_ctrl_step(&s, home, zero6, zero6, &d, tau, NULL);
  FZ_KNOWN_STATUS(st);
  if (st == TH_OK)
    FZ_REQUIRE(th_all_finite(tau, 6), "non-finite tau with TH_OK after a parameter update");
  else
    FZ_REQUIRE(memcmp(&s, &before, sizeof s) == 0, "state changed by a failed step");
  return 0;
}
