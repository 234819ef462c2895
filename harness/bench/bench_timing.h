/* Timing discipline shared by the C and C++ benchmarks: warm up, grow the iteration count
 * until one batch takes >= 0.2 s, then report the median of several batches in ns per call. */
#ifndef BENCH_TIMING_H
#define BENCH_TIMING_H

#include <time.h>

#define BENCH_MIN_BATCH_S 0.2
#define BENCH_REPEATS 7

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

/* BENCH_MEASURE(result_ns, body): `body` runs once per iteration with `it` the iteration index. */
#define BENCH_MEASURE(result_ns, body)                                   \
  do {                                                                   \
    long n_ = 1000, it, rep_;                                            \
    double t0_, dt_, samples_[BENCH_REPEATS];                            \
    for (it = 0; it < n_; ++it) { body; }                                \
    for (;;) {                                                           \
      t0_ = bench_now();                                                 \
      for (it = 0; it < n_; ++it) { body; }                              \
      dt_ = bench_now() - t0_;                                           \
      if (dt_ >= BENCH_MIN_BATCH_S) break;                               \
      n_ = (long)(n_ * (dt_ > 1e-4 ? 1.2 * BENCH_MIN_BATCH_S / dt_ : 10.0)) + 1; \
    }                                                                    \
    for (rep_ = 0; rep_ < BENCH_REPEATS; ++rep_) {                       \
      t0_ = bench_now();                                                 \
      for (it = 0; it < n_; ++it) { body; }                              \
      samples_[rep_] = (bench_now() - t0_) / (double)n_ * 1e9;           \
    }                                                                    \
    bench_sort(samples_, BENCH_REPEATS);                                 \
    (result_ns) = samples_[BENCH_REPEATS / 2];                           \
  } while (0)

#endif
