/* clock_gettime is POSIX, not C99. */
#define _POSIX_C_SOURCE 199309L
/* Times every generated function on a pool of valid input states read from a file
 * (written by `tricept bench`), cycling through them so that nothing can be hoisted.
 * Prints one line per function: "<suffix> <median ns per call>". */
#include <stdio.h>
#include <string.h>
#include <stdlib.h>
#include <string.h>

#include "bench_timing.h"
#include "th.h"
#include "th_math.h"
#include "th_model.h"
#include "tricept_model.h"

#define POOL 256
/* One state: x(6) xdot(6) y(6) p_e(3) R_e(9) quat(4) K_o(9) gamma(6). */
#define STATE_LEN 49
enum { X = 0, XDOT = 6, Y = 12, P_E = 18, R_E = 21, QUAT = 30, K_O = 34, GAMMA = 43 };

typedef int (*casadi_fn)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int);
typedef struct {
  const char* suffix;
  casadi_fn fn;
  int n_in;
  int in_offset[4];
} bench_entry;

static casadi_real pool[POOL][STATE_LEN];
/* Per pool entry: a CLDK state and a controller state prepared at that state, a measurement and
 * a desired motion near it, so each timed call does the full work of a real cycle. */
static th_cldk_state cldk_inv[POOL], cldk_tr[POOL];
static th_ctrl_state ctrl[POOL];
static th_frame_motion desired[POOL];
static double meas_q[POOL][6], meas_qd[POOL][6], meas_h[POOL][6];

static int prepare_harness(void) {
  th_cldk_options oi, ot;
  th_ctrl_params par;
  int i, k;
  if (th_ctrl_default_params(1e-3, &par) != TH_OK) return 1;
  if (th_cldk_default_options(TH_CLDK_INVERSE, 1e-3, &oi) || th_cldk_default_options(TH_CLDK_TRANSPOSE, 1e-3, &ot))
    return 1;
  for (i = 0; i < POOL; ++i) {
    const double* x = pool[i] + X;
    double est[3], r_e[9], jinv[9];
    for (k = 0; k < 3; ++k) est[k] = x[k] + 1e-3;
    if (th_cldk_transpose_gain(x, 1e-3, &ot.gain) || th_cldk_init(&cldk_inv[i], &oi, est) ||
        th_cldk_init(&cldk_tr[i], &ot, est))
      return 1;
    th_m_ik(x, meas_q[i]);
    th_m_jac_p_inv(x, jinv);
    th_mat3_mul_vec(jinv, pool[i] + XDOT, meas_qd[i]);
    for (k = 3; k < 6; ++k) {
      meas_q[i][k] = x[k];
      meas_qd[i][k] = pool[i][XDOT + k];
    }
    memset(&desired[i], 0, sizeof desired[i]);
    th_m_fk(x, desired[i].p, r_e);
    th_rot_to_quat(r_e, desired[i].quat);
    for (k = 0; k < 3; ++k) desired[i].p[k] += 1e-3;
    for (k = 0; k < 6; ++k) meas_h[i][k] = pool[i][GAMMA + k] * 0.1;
    if (th_ctrl_init(&ctrl[i], &par, &desired[i])) return 1;
  }
  return 0;
}
static casadi_real out[8][64];
static volatile casadi_real sink;

int main(int argc, char** argv) {
  const bench_entry table[] = {
      {"ik", TM_FN(ik), 1, {X, 0, 0, 0}},
      {"jac_p_inv", TM_FN(jac_p_inv), 1, {X, 0, 0}},
      {"jac_p", TM_FN(jac_p), 1, {X, 0, 0}},
      {"ik_pose", TM_FN(ik_pose), 2, {P_E, R_E, 0}},
      {"fk", TM_FN(fk), 1, {X, 0, 0}},
      {"jac_e", TM_FN(jac_e), 1, {X, 0, 0}},
      {"jac_e_dot_xdot", TM_FN(jac_e_dot_xdot), 2, {X, XDOT, 0}},
      {"rot_stiffness", TM_FN(rot_stiffness), 2, {QUAT, K_O, 0}},
      {"mass_matrix", TM_FN(mass_matrix), 1, {X, 0, 0}},
      {"coriolis", TM_FN(coriolis), 2, {X, XDOT, 0}},
      {"gravity", TM_FN(gravity), 1, {X, 0, 0}},
      {"inverse_dynamics", TM_FN(inverse_dynamics), 3, {X, XDOT, Y}},
      {"energy", TM_FN(energy), 2, {X, XDOT, 0}},
      {"actuator_forces", TM_FN(actuator_forces), 2, {X, GAMMA, 0}},
      {"cldk_inverse_rate", TM_FN(cldk_inverse_rate), 4, {X, GAMMA, XDOT, Y}},
      {"cldk_transpose_rate", TM_FN(cldk_transpose_rate), 3, {X, GAMMA, Y, 0}},
      {"tool_kinematics", TM_FN(tool_kinematics), 2, {X, XDOT, 0, 0}},
      {"inverse_dynamics_tau", TM_FN(inverse_dynamics_tau), 4, {X, XDOT, Y, GAMMA}},
  };
  const int n_table = (int)(sizeof table / sizeof table[0]);
  const casadi_real* arg[TM_MACRO(SZ_ARG_MAX)];
  casadi_real* res[TM_MACRO(SZ_RES_MAX)];
  casadi_int iw[TM_MACRO(SZ_IW_MAX)];
  casadi_real w[TM_MACRO(SZ_W_MAX)];
  FILE* f;
  int i, k, e;

  if (argc != 2) {
    fprintf(stderr, "usage: bench_generated STATES_FILE\n");
    return 2;
  }
  f = fopen(argv[1], "r");
  if (!f) {
    fprintf(stderr, "bench_generated: cannot open %s\n", argv[1]);
    return 2;
  }
  for (i = 0; i < POOL; ++i)
    for (k = 0; k < STATE_LEN; ++k)
      if (fscanf(f, "%lf", &pool[i][k]) != 1) {
        fprintf(stderr, "bench_generated: %s: expected %d x %d numbers\n", argv[1], POOL, STATE_LEN);
        fclose(f);
        return 2;
      }
  fclose(f);
  for (k = 0; k < 8; ++k) res[k] = out[k];

  for (e = 0; e < n_table; ++e) {
    const bench_entry* b = &table[e];
    double ns;
    BENCH_MEASURE(ns, {
      const casadi_real* s = pool[it & (POOL - 1)];
      for (k = 0; k < b->n_in; ++k) arg[k] = s + b->in_offset[k];
      b->fn(arg, res, iw, w, 0);
      sink += out[0][0];
    });
    printf("%s %.3f\n", b->suffix, ns);
  }
  if (prepare_harness() != 0) {
    fprintf(stderr, "bench_generated: cannot prepare the harness states\n");
    return 2;
  }
  {
    long failures = 0;
    double ns;
    th_cldk_state cs;
    th_ctrl_state ct;
    double xp[3], xdp[3], x[6], xd[6], tau[6];
    {
      static const char* const names[2] = {"cldk_step_inverse", "cldk_step_transpose"};
      const th_cldk_state* prepared[2] = {cldk_inv, cldk_tr};
      int v;
      for (v = 0; v < 2; ++v) {
        BENCH_MEASURE(ns, {
          const long s = it & (POOL - 1);
          cs = prepared[v][s];
          failures += th_cldk_step(&cs, meas_q[s], meas_qd[s], xp, xdp) != TH_OK;
          sink += xp[0];
        });
        printf("%s %.3f\n", names[v], ns);
      }
    }
    /* The full cycle: measured q, qdot and h in, tau out. */
    BENCH_MEASURE(ns, {
      const long s = it & (POOL - 1);
      cs = cldk_inv[s];
      ct = ctrl[s];
      failures += th_cldk_step(&cs, meas_q[s], meas_qd[s], x, xd) != TH_OK;
      for (k = 3; k < 6; ++k) {
        x[k] = meas_q[s][k];
        xd[k] = meas_qd[s][k];
      }
      failures += th_ctrl_step(&ct, x, xd, meas_h[s], &desired[s], tau, 0) != TH_OK;
      sink += tau[0];
    });
    printf("control_cycle %.3f\n", ns);
    if (failures) {
      fprintf(stderr, "bench_generated: %ld harness calls failed\n", failures);
      return 1;
    }
  }
  if (prepare_harness() != 0) {
    fprintf(stderr, "bench_generated: cannot prepare the harness states\n");
    return 2;
  }
  {
    long failures = 0;
    double ns;
    th_cldk_state cs;
    th_ctrl_state ct;
    double xp[3], xdp[3], x[6], xd[6], tau[6];
    BENCH_MEASURE(ns, {
      const long s = it & (POOL - 1);
      cs = cldk_inv[s];
      failures += th_cldk_step(&cs, meas_q[s], meas_qd[s], xp, xdp) != TH_OK;
      sink += xp[0];
    });
    printf("cldk_step_inverse %.3f\n", ns);
    BENCH_MEASURE(ns, {
      const long s = it & (POOL - 1);
      cs = cldk_tr[s];
      failures += th_cldk_step(&cs, meas_q[s], meas_qd[s], xp, xdp) != TH_OK;
      sink += xp[0];
    });
    printf("cldk_step_transpose %.3f\n", ns);
    /* The full cycle: measured q, qdot and h in, tau out. */
    BENCH_MEASURE(ns, {
      const long s = it & (POOL - 1);
      cs = cldk_inv[s];
      ct = ctrl[s];
      failures += th_cldk_step(&cs, meas_q[s], meas_qd[s], x, xd) != TH_OK;
      for (k = 3; k < 6; ++k) {
        x[k] = meas_q[s][k];
        xd[k] = meas_qd[s][k];
      }
      failures += th_ctrl_step(&ct, x, xd, meas_h[s], &desired[s], tau, 0) != TH_OK;
      sink += tau[0];
    });
    printf("control_cycle %.3f\n", ns);
    if (failures) {
      fprintf(stderr, "bench_generated: %ld harness calls failed\n", failures);
      return 1;
    }
  }
  return 0;
}
