/* What the libFuzzer targets share (docs/reliability.md, "Fuzzing"): reading numbers from the
 * fuzzer's bytes so that it reaches both the refusals and the deep code, and the properties every
 * target checks. A violated property aborts, which libFuzzer reports as a crash with its input. */
#ifndef TH_FUZZ_H
#define TH_FUZZ_H

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "th.h"
#include "th_math.h"
#include "th_model.h"

typedef struct {
  const uint8_t* p;
  size_t n;
} fz_input;

static inline int fz_byte(fz_input* in) {
  if (in->n == 0) return 0;
  --in->n;
  return *in->p++;
}

static inline uint64_t fz_bits(fz_input* in, int bytes) {
  uint64_t v = 0;
  int i;
  for (i = 0; i < bytes; ++i) v = (v << 8) | (uint64_t)fz_byte(in);
  return v;
}

/* A number of one of four kinds, chosen by the first byte: near centre (within scale), far from
 * it (within 100 scale), a special value (zeros, NaN, infinities, huge, tiny, subnormal), or any
 * IEEE double bit pattern. An exhausted input gives centre. */
static inline th_real fz_real(fz_input* in, th_real centre, th_real scale) {
  static const double special[] = {0.0, -0.0, NAN, INFINITY, -INFINITY, 1e300, -1e300, DBL_MIN, 1e-310, 1e38, -1e38};
  int kind;
  double d;
  if (in->n == 0) return centre;
  kind = fz_byte(in) % 4;
  if (kind == 0) return centre + scale * (th_real)((double)(int16_t)fz_bits(in, 2) / 32768.0);
  if (kind == 1) return centre + scale * TH_R(100.0) * (th_real)((double)(int16_t)fz_bits(in, 2) / 32768.0);
  if (kind == 2) return (th_real)special[fz_byte(in) % (int)(sizeof special / sizeof special[0])];
  {
    uint64_t bits = fz_bits(in, 8);
    memcpy(&d, &bits, sizeof d);
  }
  return (th_real)d;
}

static inline void fz_reals(fz_input* in, th_real* v, const th_real* centre, th_real scale, int n) {
  int i;
  for (i = 0; i < n; ++i) v[i] = fz_real(in, centre != NULL ? centre[i] : TH_R(0.0), scale);
}

/* A unit quaternion from the input (its normalised reals), or a given one when they are not. */
static inline void fz_quat(fz_input* in, const th_real fallback[4], th_real q[4]) {
  th_real n2 = 0;
  int i;
  for (i = 0; i < 4; ++i) {
    q[i] = fz_real(in, fallback[i], TH_R(0.5));
    n2 += q[i] * q[i];
  }
  if (!(n2 > TH_R(1e-6) && n2 < TH_R(1e6))) {
    memcpy(q, fallback, 4 * sizeof *q);
    return;
  }
  for (i = 0; i < 4; ++i) q[i] /= (th_real)sqrt((double)n2);
}

#define FZ_REQUIRE(cond, what)                                                 \
  do {                                                                         \
    if (!(cond)) {                                                             \
      fprintf(stderr, "fuzz property violated: %s (%s:%d)\n", what, __FILE__, __LINE__); \
      abort();                                                                 \
    }                                                                          \
  } while (0)

/* Every status a public function returns is one of the documented ones. */
#define FZ_KNOWN_STATUS(st) FZ_REQUIRE((int)(st) >= (int)TH_OK && (int)(st) <= (int)TH_E_UNREACHABLE, "undocumented status")

#endif
