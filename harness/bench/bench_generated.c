/* clock_gettime is POSIX, not C99. */
#define _POSIX_C_SOURCE 199309L
/* Times every generated function on the pool of input states of bench_subjects.c, cycling
 * through them so that nothing can be hoisted, then the CLDK steps and the control cycle.
 * Prints one line per figure: "<name> <median ns per call>". */
#include <stdio.h>

#include "bench_subjects.h"
#include "bench_timing.h"
#include "th.h"
#include "tricept_model.h"

typedef int (*casadi_fn)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int);
typedef struct {
  const char* suffix;
  casadi_fn fn;
  int n_in;
  int in_offset[4];
} bench_entry;

/* Room for the largest output of any generated function (6 x 6). */
static casadi_real out[TM_MACRO(SZ_RES_MAX)][36];
static volatile casadi_real sink;

int main(int argc, char** argv) {
  const bench_entry table[] = {
      {"ik", TM_FN(ik), 1, {BENCH_X, 0, 0, 0}},
      {"jac_p_inv", TM_FN(jac_p_inv), 1, {BENCH_X, 0, 0}},
      {"jac_p", TM_FN(jac_p), 1, {BENCH_X, 0, 0}},
      {"ik_pose", TM_FN(ik_pose), 2, {BENCH_P_E, BENCH_R_E, 0}},
      {"fk", TM_FN(fk), 1, {BENCH_X, 0, 0}},
      {"jac_e", TM_FN(jac_e), 1, {BENCH_X, 0, 0}},
      {"jac_e_dot_xdot", TM_FN(jac_e_dot_xdot), 2, {BENCH_X, BENCH_XDOT, 0}},
      {"rot_stiffness", TM_FN(rot_stiffness), 2, {BENCH_QUAT, BENCH_K_O, 0}},
      {"mass_matrix", TM_FN(mass_matrix), 1, {BENCH_X, 0, 0}},
      {"coriolis", TM_FN(coriolis), 2, {BENCH_X, BENCH_XDOT, 0}},
      {"gravity", TM_FN(gravity), 1, {BENCH_X, 0, 0}},
      {"inverse_dynamics", TM_FN(inverse_dynamics), 3, {BENCH_X, BENCH_XDOT, BENCH_Y}},
      {"energy", TM_FN(energy), 2, {BENCH_X, BENCH_XDOT, 0}},
      {"actuator_forces", TM_FN(actuator_forces), 2, {BENCH_X, BENCH_GAMMA, 0}},
      {"forward_dynamics", TM_FN(forward_dynamics), 3, {BENCH_X, BENCH_XDOT, BENCH_GAMMA}},
      {"cldk_inverse_rate", TM_FN(cldk_inverse_rate), 4, {BENCH_X, BENCH_GAMMA, BENCH_XDOT, BENCH_Y}},
      {"cldk_transpose_rate", TM_FN(cldk_transpose_rate), 3, {BENCH_X, BENCH_GAMMA, BENCH_Y, 0}},
      {"tool_kinematics", TM_FN(tool_kinematics), 2, {BENCH_X, BENCH_XDOT, 0, 0}},
      {"inverse_dynamics_tau", TM_FN(inverse_dynamics_tau), 4, {BENCH_X, BENCH_XDOT, BENCH_Y, BENCH_GAMMA}},
  };
  static const char* const cldk_names[2] = {"cldk_step_inverse", "cldk_step_transpose"};
  const int n_table = (int)(sizeof table / sizeof table[0]);
  const casadi_real* arg[TM_MACRO(SZ_ARG_MAX)];
  casadi_real* res[TM_MACRO(SZ_RES_MAX)];
  casadi_int iw[TM_MACRO(SZ_IW_MAX)];
  casadi_real w[TM_MACRO(SZ_W_MAX)];
  double ns;
  int k, e, v;

  if (argc != 2) {
    fprintf(stderr, "usage: bench_generated STATES_FILE\n");
    return 2;
  }
  if (bench_subjects_load(argv[1]) != 0) return 2;
  for (k = 0; k < TM_MACRO(SZ_RES_MAX); ++k) res[k] = out[k];

  for (e = 0; e < n_table; ++e) {
    const bench_entry* b = &table[e];
    BENCH_MEASURE(ns, {
      const casadi_real* s = bench_state(it);
      for (k = 0; k < b->n_in; ++k) arg[k] = s + b->in_offset[k];
      b->fn(arg, res, iw, w, 0);
      sink += out[0][0];
    });
    printf("%s %.3f\n", b->suffix, ns);
  }
  for (v = 0; v < 2; ++v) {
    BENCH_MEASURE(ns, { sink += bench_cldk_step(v, it); });
    printf("%s %.3f\n", cldk_names[v], ns);
  }
  BENCH_MEASURE(ns, { sink += bench_control_cycle(it); });
  printf("control_cycle %.3f\n", ns);
  if (bench_failures()) {
    fprintf(stderr, "bench_generated: %ld harness calls failed\n", bench_failures());
    return 1;
  }
  return 0;
}
