/* See bench_subjects.h. */
#include "bench_subjects.h"

#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "th.h"
#include "th_math.h"
#include "th_model.h"
#include "tricept-model.h"

static casadi_real pool[BENCH_POOL][BENCH_STATE_LEN];
/* Per pool entry: a CLDK state and a controller state prepared at that state, a measurement and
 * a desired motion near it, so each timed call does the full work of a real cycle. */
static th_cldk_state cldk_prepared[2][BENCH_POOL];
static th_ctrl_state ctrl[BENCH_POOL];
/* The states the cycle runs on: each one's gains set once from ctrl[]; before each call only what
 * a step changes is put back (see bench_control_cycle). */
static th_ctrl_state ctrl_work[BENCH_POOL];
/* ... which is everything from dp on, the gains coming first. */
typedef char bench_gains_first[(offsetof(th_ctrl_state, par) == 0) ? 1 : -1];
static th_frame_motion desired[BENCH_POOL];
static th_real meas_q[BENCH_POOL][6], meas_qd[BENCH_POOL][6], meas_h[BENCH_POOL][6];
static long failures;

/* Calls a generated function with work arrays of the sizes its header states. */
#define CALL_GENERATED(fn, arg, res)              \
  do {                                            \
    casadi_int iw_[TM_MACRO(SZ_IW_MAX)];          \
    casadi_real w_[TM_MACRO(SZ_W_MAX)];           \
    TM_FN(fn)((arg), (res), iw_, w_, 0);          \
  } while (0)

static int prepare_harness(void) {
  th_cldk_options oi, ot;
  th_ctrl_params par;
  int i, k;
  if (th_ctrl_default_params(TH_R(1e-3), &par) != TH_OK) return 1;
  if (th_cldk_default_options(TH_CLDK_INVERSE, TH_R(1e-3), &oi) || th_cldk_default_options(TH_CLDK_TRANSPOSE, TH_R(1e-3), &ot))
    return 1;
  for (i = 0; i < BENCH_POOL; ++i) {
    const th_real* x = pool[i] + BENCH_X;
    th_real est[3], r_e[9], jinv[9];
    for (k = 0; k < 3; ++k) est[k] = x[k] + TH_R(1e-3);
    if (th_cldk_transpose_gain(x, TH_R(1e-3), &ot.gain) || th_cldk_init(&cldk_prepared[0][i], &oi, est) ||
        th_cldk_init(&cldk_prepared[1][i], &ot, est))
      return 1;
    TH_GEN(ik, x, meas_q[i]);
    TH_GEN(jac_p_inv, x, jinv);
    th_mat3_mul_vec(jinv, pool[i] + BENCH_XDOT, meas_qd[i]);
    for (k = 3; k < 6; ++k) {
      meas_q[i][k] = x[k];
      meas_qd[i][k] = pool[i][BENCH_XDOT + k];
    }
    memset(&desired[i], 0, sizeof desired[i]);
    TH_GEN(fk, x, desired[i].p, r_e);
    th_rot_to_quat(r_e, desired[i].quat);
    for (k = 0; k < 3; ++k) desired[i].p[k] += TH_R(1e-3);
    for (k = 0; k < 6; ++k) meas_h[i][k] = pool[i][BENCH_GAMMA + k] * TH_R(0.1);
    if (th_ctrl_init(&ctrl[i], &par, &desired[i])) return 1;
    ctrl_work[i] = ctrl[i];
  }
  return 0;
}

int bench_subjects_load(const char* states_file) {
  FILE* f = fopen(states_file, "r");
  int i, k;
  if (!f) {
    fprintf(stderr, "bench: cannot open %s\n", states_file);
    return 2;
  }
  for (i = 0; i < BENCH_POOL; ++i)
    for (k = 0; k < BENCH_STATE_LEN; ++k)
      if (fscanf(f, "%lf", &pool[i][k]) != 1) {
        fprintf(stderr, "bench: %s: expected %d x %d numbers\n", states_file, BENCH_POOL, BENCH_STATE_LEN);
        fclose(f);
        return 2;
      }
  fclose(f);
  if (prepare_harness() != 0) {
    fprintf(stderr, "bench: cannot prepare the harness states\n");
    return 2;
  }
  return 0;
}

const th_real* bench_state(long i) { return pool[i & (BENCH_POOL - 1)]; }

/* A subject calling a generated function of (x, xdot, third) with third the pool entry's y or
 * gamma, returning its first output entry. */
#define SUBJECT_OF_X_XDOT(name, fn, third)             \
  th_real name(long it) {                              \
    const th_real* s = bench_state(it);                \
    const casadi_real* arg[TM_MACRO(SZ_ARG_MAX)];      \
    casadi_real out[6], *res[TM_MACRO(SZ_RES_MAX)];    \
    arg[0] = s + BENCH_X;                              \
    arg[1] = s + BENCH_XDOT;                           \
    arg[2] = s + (third);                              \
    res[0] = out;                                      \
    CALL_GENERATED(fn, arg, res);                      \
    return out[0];                                     \
  }

SUBJECT_OF_X_XDOT(bench_inverse_dynamics, inverse_dynamics, BENCH_Y)
#if TH_HAS_EXACT
SUBJECT_OF_X_XDOT(bench_exact_inverse_dynamics, exact_inverse_dynamics, BENCH_Y)
SUBJECT_OF_X_XDOT(bench_exact_forward_dynamics, exact_forward_dynamics, BENCH_GAMMA)
#endif

th_real bench_inverse_dynamics_param(long it) {
  const th_real* s = bench_state(it);
  const casadi_real* arg[TM_MACRO(SZ_ARG_MAX)];
  casadi_real out[6], *res[TM_MACRO(SZ_RES_MAX)];
  arg[0] = s + BENCH_X;
  arg[1] = s + BENCH_XDOT;
  arg[2] = s + BENCH_Y;
  arg[3] = s + BENCH_PI_B;
  res[0] = out;
  CALL_GENERATED(inverse_dynamics_param, arg, res);
  return out[0];
}

/* A subject calling a generated function of x alone, returning its first output entry. */
#define SUBJECT_OF_X(name, fn, n_out)                \
  th_real name(long it) {                             \
    const casadi_real* arg[TM_MACRO(SZ_ARG_MAX)];    \
    casadi_real out[n_out], *res[TM_MACRO(SZ_RES_MAX)]; \
    arg[0] = bench_state(it) + BENCH_X;              \
    res[0] = out;                                    \
    CALL_GENERATED(fn, arg, res);                    \
    return out[0];                                   \
  }

SUBJECT_OF_X(bench_mass_matrix, mass_matrix, 36)
SUBJECT_OF_X(bench_gravity, gravity, 6)

th_real bench_cldk_step(int variant, long it) {
  const long s = it & (BENCH_POOL - 1);
  th_cldk_state cs = cldk_prepared[variant][s];
  th_real xp[3], xdp[3];
  failures += th_cldk_step(&cs, meas_q[s], meas_qd[s], xp, xdp) != TH_OK;
  return xp[0];
}

th_real bench_control_cycle(long it) {
  const long s = it & (BENCH_POOL - 1);
  th_cldk_state cs = cldk_prepared[0][s];
  th_ctrl_state* ct = &ctrl_work[s];
  th_real x[6], xd[6], tau[6];
  int k;
  /* Every call starts from the prepared state: what a step changes (everything after the gains:
   * the impedance state, the compliant frame, the count) is copied back. Copying the whole
   * structure, its gains too (456 of 612 B in float, twice that here), was 7-9 % of the cycle
   * as measured, and no controller does it. */
  memcpy((char*)ct + offsetof(th_ctrl_state, dp), (const char*)&ctrl[s] + offsetof(th_ctrl_state, dp),
         sizeof(th_ctrl_state) - offsetof(th_ctrl_state, dp));
  failures += th_cldk_step(&cs, meas_q[s], meas_qd[s], x, xd) != TH_OK;
  for (k = 3; k < 6; ++k) {
    x[k] = meas_q[s][k];
    xd[k] = meas_qd[s][k];
  }
  failures += th_ctrl_step(ct, x, xd, meas_h[s], &desired[s], tau, 0) != TH_OK;
  return tau[0];
}

th_real bench_dk_all(long it) {
  const long s = it & (BENCH_POOL - 1);
  double q[3], x[TH_DK_MAX_SOLUTIONS][3];
  int within[TH_DK_MAX_SOLUTIONS], n = 0, k;
  for (k = 0; k < 3; ++k) q[k] = (double)meas_q[s][k];
  failures += th_dk_all(q, x, within, TH_DK_MAX_SOLUTIONS, &n) != TH_OK;
  return n > 0 ? (th_real)x[0][0] : 0;
}

long bench_failures(void) { return failures; }
