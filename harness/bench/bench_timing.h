/* Timing discipline shared by the C and C++ benchmarks: warm up, grow the iteration count
 * until one batch takes >= 0.2 s, then report the median of several batches in ns per call.
 * Ratios come from BENCH_PAIRED, which interleaves the two subjects' batches so that both
 * see the same machine: on a shared VM the speed drifts by 10-20 % within a minute, which
 * separate measurements turn into ratio errors of the same size. */
#ifndef BENCH_TIMING_H
#define BENCH_TIMING_H

#include <time.h>

/* Overridable with -D for a smoke run (tricept bench --quick), whose figures are not for reading. */
#ifndef BENCH_MIN_BATCH_S
#define BENCH_MIN_BATCH_S 0.2
#endif
#ifndef BENCH_REPEATS
#define BENCH_REPEATS 7
#endif

static double bench_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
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

/* BENCH_PAIRED(ratio, ns_a, ns_b, body_a, body_b): a and b run in alternating batches of
 * about BENCH_PAIR_BATCH_S, the order swapped every round; `ratio` is the median over the
 * rounds of (ns per call of b) / (ns per call of a), ns_a and ns_b the medians of each. */
#define BENCH_PAIRED(ratio, ns_a, ns_b, body_a, body_b)                  \
  do {                                                                   \
    long na_, nb_, r_;                                                   \
    double ta_[BENCH_PAIR_ROUNDS], tb_[BENCH_PAIR_ROUNDS], q_[BENCH_PAIR_ROUNDS]; \
    BENCH_CALIBRATE(na_, BENCH_PAIR_BATCH_S, body_a);                    \
    BENCH_CALIBRATE(nb_, BENCH_PAIR_BATCH_S, body_b);                    \
    for (r_ = 0; r_ < BENCH_PAIR_ROUNDS; ++r_) {                         \
      if (r_ % 2 == 0) BENCH_BATCH(ta_[r_], na_, body_a);                \
      BENCH_BATCH(tb_[r_], nb_, body_b);                                 \
      if (r_ % 2 == 1) BENCH_BATCH(ta_[r_], na_, body_a);                \
      q_[r_] = tb_[r_] / ta_[r_];                                        \
    }                                                                    \
    bench_sort(ta_, BENCH_PAIR_ROUNDS);                                  \
    bench_sort(tb_, BENCH_PAIR_ROUNDS);                                  \
    bench_sort(q_, BENCH_PAIR_ROUNDS);                                   \
    (ns_a) = ta_[BENCH_PAIR_ROUNDS / 2];                                 \
    (ns_b) = tb_[BENCH_PAIR_ROUNDS / 2];                                 \
    (ratio) = q_[BENCH_PAIR_ROUNDS / 2];                                 \
  } while (0)

#endif
