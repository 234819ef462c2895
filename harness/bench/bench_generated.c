/* clock_gettime is POSIX, not C99. */
#define _POSIX_C_SOURCE 199309L
/* Times every generated function on the pool of input states of bench_subjects.c, cycling
 * through them so that nothing can be hoisted, then the CLDK steps and the control cycle.
 * Prints one line per figure: "<name> <median ns per call>". */
#include <stdio.h>
#include <string.h>

#include "bench_subjects.h"
#include "bench_timing.h"
#include "th.h"
#include "tricept-model.h"

typedef int (*casadi_fn)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int);
typedef struct {
  const char* suffix;
  casadi_fn fn;
  casadi_int (*n_in)(void);
  const char* (*name_in)(casadi_int);
} bench_entry;

/* Every generated function, from the header's list: a new row of the function table is timed
 * without any C written for it. */
#define BENCH_ENTRY(fn) {#fn, TM_FN(fn), TM_FN(fn##_n_in), TM_FN(fn##_name_in)},
static const bench_entry table[] = {TM_MACRO(FOR_EACH_FUNCTION)(BENCH_ENTRY)};

/* Where in a pool state an input is read from, by the input's name. The values only need to be
 * valid inputs of the right size; a name not listed reads x and what follows it. */
static int input_offset(const char* name) {
  static const struct {
    const char* name;
    int offset;
  } map[] = {{"x", BENCH_X},         {"x_p", BENCH_X},         {"xdot", BENCH_XDOT},   {"qdot_pd", BENCH_XDOT},
             {"y", BENCH_Y},         {"gain", BENCH_Y},        {"p_e", BENCH_P_E},     {"R_e", BENCH_R_E},
             {"quat", BENCH_QUAT},   {"K_o", BENCH_K_O},       {"gamma", BENCH_GAMMA}, {"gamma_ext", BENCH_GAMMA},
             {"q_pd", BENCH_GAMMA},  {"pi_b", BENCH_PI_B},     {"mass", BENCH_PI_B},   {"com", BENCH_PI_B},
             {"inertia", BENCH_PI_B}};
  size_t i;
  for (i = 0; i < sizeof map / sizeof map[0]; ++i)
    if (strcmp(map[i].name, name) == 0) return map[i].offset;
  return BENCH_X;
}

/* Room for the largest output of any generated function. */
static casadi_real out[TM_MACRO(SZ_RES_MAX)][TM_MACRO(NNZ_OUT_MAX)];
static volatile casadi_real sink;

int main(int argc, char** argv) {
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
    const int n_in = (int)b->n_in();
    int offset[TM_MACRO(SZ_ARG_MAX)];
    for (k = 0; k < n_in; ++k) offset[k] = input_offset(b->name_in(k));
    BENCH_MEASURE(ns, {
      const casadi_real* s = bench_state(it);
      for (k = 0; k < n_in; ++k) arg[k] = s + offset[k];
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
  BENCH_MEASURE(ns, { sink += bench_dk_all(it); });
  printf("dk_all %.3f\n", ns);
  {
    /* What run-time parameters cost: N_inverse_dynamics_param (the model file's family: the exact
     * model's where it has the exact leg keys) interleaved with the generated-number form of the
     * same model; ratio = param / generated. */
    bench_pair pair;
#if TM_MACRO(HAS_EXACT_MODEL)
    BENCH_PAIRED(pair, sink += bench_exact_inverse_dynamics(it),
                 sink += bench_inverse_dynamics_param(it));
    BENCH_PRINT_PAIR("exact_inverse_dynamics", "inverse_dynamics_param", pair);
#else
    BENCH_PAIRED(pair, sink += bench_inverse_dynamics(it),
                 sink += bench_inverse_dynamics_param(it));
    BENCH_PRINT_PAIR("inverse_dynamics", "inverse_dynamics_param", pair);
#endif
  }
#if TM_MACRO(HAS_EXACT_MODEL)
  {
    /* What the legs' own inertia costs: the exact inverse dynamics interleaved with the
     * approximate one; ratio = exact / approximate. */
    bench_pair pair;
    BENCH_PAIRED(pair, sink += bench_inverse_dynamics(it),
                 sink += bench_exact_inverse_dynamics(it));
    BENCH_PRINT_PAIR("inverse_dynamics", "exact_inverse_dynamics", pair);
  }
#endif
  if (bench_failures()) {
    fprintf(stderr, "bench_generated: %ld harness calls failed\n", bench_failures());
    return 1;
  }
  return 0;
}
