/* clock_gettime is POSIX, not C99. */
#define _POSIX_C_SOURCE 199309L
/* The strongest peer, timed against the generated dynamics in one program: Pinocchio's own RNEA
 * and CRBA evaluated on casadi::SX and exported by the same CasADi code generator
 * (pincg_generate.cpp writes pincg_rnea.c and pincg_crba.c), compiled with the same flags as
 * the generated code and linked with the same subject objects (bench_subjects.c) as
 * bench_generated.c. Benchmark only: never part of the toolchain's products.
 *
 *   bench_peer STATES_FILE          "<name> <ns>" alone, then one line per interleaved pair,
 *                                   "pair <ours> <peer> <median ratio peer/ours> <ours ns> <peer ns>"
 *   bench_peer STATES_FILE --dump   per pool state, "rnea" and its 6 outputs and "crba" and its 36
 *                                   (column-major), %.17g, for tricept bench's correctness check */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "th.h"
#include "bench_subjects.h"
#include "bench_timing.h"

#ifndef BENCH_PEER_INT
#define BENCH_PEER_INT long long int
#endif
typedef BENCH_PEER_INT peer_int;

/* CasADi's interface of the two generated peer functions (casadi_real is double there). */
int pincg_rnea(const double** arg, double** res, peer_int* iw, double* w, int mem);
int pincg_rnea_work(peer_int* sz_arg, peer_int* sz_res, peer_int* sz_iw, peer_int* sz_w);
int pincg_crba(const double** arg, double** res, peer_int* iw, double* w, int mem);
int pincg_crba_work(peer_int* sz_arg, peer_int* sz_res, peer_int* sz_iw, peer_int* sz_w);

typedef int (*peer_fn)(const double**, double**, peer_int*, double*, int);
typedef int (*peer_work_fn)(peer_int*, peer_int*, peer_int*, peer_int*);

/* Work arrays of one peer function, sized from its _work(). */
typedef struct {
  peer_fn fn;
  const double** arg;
  double** res;
  peer_int* iw;
  double* w;
} peer_call;

static double peer_pool[BENCH_POOL][BENCH_STATE_LEN];
static double rnea_out[6], crba_out[36];
static peer_call rnea_call, crba_call;
static volatile double sink;

static size_t at_least_one(peer_int n) { return n > 0 ? (size_t)n : 1; }

static int peer_init(peer_call* c, peer_fn fn, peer_work_fn work) {
  peer_int n_arg, n_res, n_iw, n_w;
  if (work(&n_arg, &n_res, &n_iw, &n_w) != 0) return 1;
  c->fn = fn;
  c->arg = (const double**)calloc(at_least_one(n_arg), sizeof *c->arg);
  c->res = (double**)calloc(at_least_one(n_res), sizeof *c->res);
  c->iw = (peer_int*)calloc(at_least_one(n_iw), sizeof *c->iw);
  c->w = (double*)calloc(at_least_one(n_w), sizeof *c->w);
  return !c->arg || !c->res || !c->iw || !c->w;
}

static double peer_rnea(long it) {
  const double* s = peer_pool[it & (BENCH_POOL - 1)];
  rnea_call.arg[0] = s + BENCH_X;
  rnea_call.arg[1] = s + BENCH_XDOT;
  rnea_call.arg[2] = s + BENCH_Y;
  rnea_call.res[0] = rnea_out;
  rnea_call.fn(rnea_call.arg, rnea_call.res, rnea_call.iw, rnea_call.w, 0);
  return rnea_out[0];
}

static double peer_crba(long it) {
  crba_call.arg[0] = peer_pool[it & (BENCH_POOL - 1)] + BENCH_X;
  crba_call.res[0] = crba_out;
  crba_call.fn(crba_call.arg, crba_call.res, crba_call.iw, crba_call.w, 0);
  return crba_out[0];
}

int main(int argc, char** argv) {
  double ns;
  bench_pair pair;
  long i;
  int k;
  if (argc < 2 || argc > 3 || (argc == 3 && strcmp(argv[2], "--dump") != 0)) {
    fprintf(stderr, "usage: bench_peer STATES_FILE [--dump]\n");
    return 2;
  }
  if (bench_subjects_load(argv[1]) != 0) return 2;
  for (i = 0; i < BENCH_POOL; ++i)
    for (k = 0; k < BENCH_STATE_LEN; ++k) peer_pool[i][k] = (double)bench_state(i)[k];
  if (peer_init(&rnea_call, pincg_rnea, pincg_rnea_work) || peer_init(&crba_call, pincg_crba, pincg_crba_work)) {
    fprintf(stderr, "bench_peer: cannot allocate the peer's work arrays\n");
    return 2;
  }
  if (argc == 3) {
    for (i = 0; i < BENCH_POOL; ++i) {
      peer_rnea(i);
      peer_crba(i);
      printf("rnea");
      for (k = 0; k < 6; ++k) printf(" %.17g", rnea_out[k]);
      printf("\ncrba");
      for (k = 0; k < 36; ++k) printf(" %.17g", crba_out[k]);
      printf("\n");
    }
    return 0;
  }
  BENCH_MEASURE(ns, sink = sink + peer_rnea(it));
  printf("pincg_rnea %.3f\n", ns);
  BENCH_MEASURE(ns, sink = sink + peer_crba(it));
  printf("pincg_crba %.3f\n", ns);
  BENCH_PAIRED(pair, sink = sink + (double)bench_inverse_dynamics(it), sink = sink + peer_rnea(it));
  BENCH_PRINT_PAIR("inverse_dynamics", "pincg_rnea", pair);
  BENCH_PAIRED(pair, sink = sink + (double)bench_mass_matrix(it), sink = sink + peer_crba(it));
  BENCH_PRINT_PAIR("mass_matrix", "pincg_crba", pair);
  return 0;
}
