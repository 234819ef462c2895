/* clock_gettime is POSIX, not C99. */
#define _POSIX_C_SOURCE 199309L
/* Times every generated function on a pool of valid input states read from a file
 * (written by `tricept bench`), cycling through them so that nothing can be hoisted.
 * Prints one line per function: "<suffix> <median ns per call>". */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench_timing.h"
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
  int in_offset[3];
} bench_entry;

static casadi_real pool[POOL][STATE_LEN];
static casadi_real out[8][64];
static volatile casadi_real sink;

int main(int argc, char** argv) {
  const bench_entry table[] = {
      {"ik", TM_FN(ik), 1, {X, 0, 0}},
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
  return 0;
}
