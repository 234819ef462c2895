/* Timing discipline shared by the C and C++ benchmarks: warm up, grow the iteration count
 * until one batch takes >= 0.2 s, then report the median of several batches in ns per call.
 * Ratios come from BENCH_PAIRED, which interleaves the two subjects' batches so that both
 * see the same machine: on a shared VM the speed drifts by 10-20 % within a minute, which
 * separate measurements turn into ratio errors of the same size. */
#ifndef BENCH_TIMING_H
#define BENCH_TIMING_H

#include <stdio.h>
#include <time.h>

/* Overridable with -D for a smoke run (tricept bench --quick), whose figures are not for reading. */
#ifndef BENCH_MIN_BATCH_S
#define BENCH_MIN_BATCH_S 0.2
#endif
#ifndef BENCH_REPEATS
#define BENCH_REPEATS 7
#endif

/* Thread CPU time: what the subject ran, not what other processes took of the core meanwhile. */
static double bench_now(void) {
  struct timespec ts;
#ifdef CLOCK_THREAD_CPUTIME_ID
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
#else
  clock_gettime(CLOCK_MONOTONIC, &ts);
#endif
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void bench_sort(double* v, int n) {
  int i, j;
  for (i = 1; i < n; ++i) {
    double key = v[i];
    for (j = i - 1; j >= 0 && v[j] > key; --j) v[j + 1] = v[j];
    v[j + 1] = key;
  }
}

/* BENCH_CALIBRATE(n, seconds, body): after a warm-up, the iteration count n for which one batch of
 * `body` takes at least `seconds`. */
#define BENCH_CALIBRATE(n, seconds, body)                                \
  do {                                                                   \
    long it;                                                             \
    double t0_, dt_;                                                     \
    (n) = 1000;                                                          \
    for (it = 0; it < (n); ++it) { body; }                               \
    for (;;) {                                                           \
      t0_ = bench_now();                                                 \
      for (it = 0; it < (n); ++it) { body; }                             \
      dt_ = bench_now() - t0_;                                           \
      if (dt_ >= (seconds)) break;                                       \
      (n) = (long)((n) * (dt_ > 1e-4 ? 1.2 * (seconds) / dt_ : 10.0)) + 1; \
    }                                                                    \
  } while (0)

/* BENCH_BATCH(result_ns, n, body): ns per call of one batch of n runs of `body`. */
#define BENCH_BATCH(result_ns, n, body)                                  \
  do {                                                                   \
    long it;                                                             \
    double t0_ = bench_now();                                            \
    for (it = 0; it < (n); ++it) { body; }                               \
    (result_ns) = (bench_now() - t0_) / (double)(n) * 1e9;               \
  } while (0)

/* BENCH_MEASURE(result_ns, body): `body` runs once per iteration with `it` the iteration index. */
#define BENCH_MEASURE(result_ns, body)                                   \
  do {                                                                   \
    long n_, rep_;                                                       \
    double samples_[BENCH_REPEATS];                                      \
    BENCH_CALIBRATE(n_, BENCH_MIN_BATCH_S, body);                        \
    for (rep_ = 0; rep_ < BENCH_REPEATS; ++rep_)                         \
      BENCH_BATCH(samples_[rep_], n_, body);                             \
    bench_sort(samples_, BENCH_REPEATS);                                 \
    (result_ns) = samples_[BENCH_REPEATS / 2];                           \
  } while (0)

#ifndef BENCH_PAIR_BATCH_S
#define BENCH_PAIR_BATCH_S 0.05
#endif
#ifndef BENCH_PAIR_ROUNDS
#define BENCH_PAIR_ROUNDS 21
#endif

/* Where the stack lands against the subjects' static arrays moves a cycle's time by up to 1.6x on
 * x86-64 (4K aliasing: a load whose address matches an earlier store's low 12 bits waits for it;
 * docs/performance.md). So each round of a pair runs BENCH_STACK_STEP bytes deeper than the one
 * before (both subjects of a round at the same depth): over the rounds the frames sweep every
 * offset modulo 4 KB, and the median and quartiles of the ratio are over placements too. */
#ifndef BENCH_STACK_STEP
#define BENCH_STACK_STEP 528
#endif
#if defined(__GNUC__)
#define BENCH_STACK_DEEPER()                                             \
  do {                                                                   \
    volatile char* pad_ = (volatile char*)__builtin_alloca(BENCH_STACK_STEP); \
    pad_[0] = 0;                                                         \
  } while (0)
#else
#define BENCH_STACK_DEEPER() do { } while (0)
#endif

/* One interleaved pair: the median of the per-round ratios (ns of b / ns of a) with its
 * quartiles, and the median ns of each subject. */
typedef struct {
  double ratio, ratio_q1, ratio_q3, ns_a, ns_b;
} bench_pair;

/* BENCH_PAIRED(pair, body_a, body_b): a and b run in alternating batches of about
 * BENCH_PAIR_BATCH_S, the order swapped every round, each round deeper on the stack. */
#define BENCH_PAIRED(pair, body_a, body_b)                               \
  do {                                                                   \
    long na_, nb_, r_;                                                   \
    double ta_[BENCH_PAIR_ROUNDS], tb_[BENCH_PAIR_ROUNDS], q_[BENCH_PAIR_ROUNDS]; \
    BENCH_CALIBRATE(na_, BENCH_PAIR_BATCH_S, body_a);                    \
    BENCH_CALIBRATE(nb_, BENCH_PAIR_BATCH_S, body_b);                    \
    for (r_ = 0; r_ < BENCH_PAIR_ROUNDS; ++r_) {                         \
      BENCH_STACK_DEEPER();                                              \
      if (r_ % 2 == 0) BENCH_BATCH(ta_[r_], na_, body_a);                \
      BENCH_BATCH(tb_[r_], nb_, body_b);                                 \
      if (r_ % 2 == 1) BENCH_BATCH(ta_[r_], na_, body_a);                \
      q_[r_] = tb_[r_] / ta_[r_];                                        \
    }                                                                    \
    bench_sort(ta_, BENCH_PAIR_ROUNDS);                                  \
    bench_sort(tb_, BENCH_PAIR_ROUNDS);                                  \
    bench_sort(q_, BENCH_PAIR_ROUNDS);                                   \
    (pair).ns_a = ta_[BENCH_PAIR_ROUNDS / 2];                            \
    (pair).ns_b = tb_[BENCH_PAIR_ROUNDS / 2];                            \
    (pair).ratio = q_[BENCH_PAIR_ROUNDS / 2];                            \
    (pair).ratio_q1 = q_[BENCH_PAIR_ROUNDS / 4];                         \
    (pair).ratio_q3 = q_[(3 * BENCH_PAIR_ROUNDS) / 4];                   \
  } while (0)

/* "pair <a> <b> <ratio> <ns a> <ns b> <ratio q1> <ratio q3>", what tricept.bench.common reads. */
#define BENCH_PRINT_PAIR(a, b, pair)                                                               \
  printf("pair %s %s %.6f %.3f %.3f %.6f %.6f\n", (a), (b), (pair).ratio, (pair).ns_a, (pair).ns_b, \
         (pair).ratio_q1, (pair).ratio_q3)

#endif
