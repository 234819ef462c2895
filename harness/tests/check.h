/* Minimal test macros for the C unit tests (ctest runs each executable). */
#ifndef CHECK_H
#define CHECK_H

#include <math.h>
#include <stdio.h>

#include "th_status.h"

static int check_failures = 0;
static int check_count = 0;

#define CHECK(cond, ...)                                  \
  do {                                                    \
    ++check_count;                                        \
    if (!(cond)) {                                        \
      printf("FAIL %s:%d: %s: ", __FILE__, __LINE__, #cond); \
      printf(__VA_ARGS__);                                \
      printf("\n");                                       \
      ++check_failures;                                   \
    }                                                     \
  } while (0)

/* A tolerance for each precision: TOL(double's, float's). The double values are the tests'
 * own; the float ones are stated next to them from FLT_EPSILON = 1.2e-7 (about 1e-7 relative
 * per rounding) and the number of roundings the quantity goes through. */
#if TH_REAL_IS_FLOAT
#define TOL(d, f) TH_R(f)
#else
#define TOL(d, f) TH_R(d)
#endif

/* Leg length readings from the true lengths q[3] (m), in place: q less the model's [calibration]
 * leg offsets, what the CLDK's measurement entry points take (they add the offsets back,
 * th_leg_readings_to_lengths). A macro, expanded where the test has included th_model.h. */
#define CHECK_AS_READINGS(q)                                                 \
  do {                                                                       \
    static const th_real check_offsets_[3] = TM_MACRO(LEG_OFFSETS_INIT);     \
    int check_i_;                                                            \
    for (check_i_ = 0; check_i_ < 3; ++check_i_) (q)[check_i_] -= check_offsets_[check_i_]; \
  } while (0)

#define CHECK_CLOSE(a, b, tol) CHECK(fabs((double)(a) - (double)(b)) <= (double)(tol), "%.17g vs %.17g (tol %g)", (double)(a), (double)(b), (double)(tol))

#define CHECK_DONE(name)                                                                   \
  do {                                                                                     \
    printf("%s: %d checks, %d failed\n", name, check_count, check_failures);              \
    return check_failures == 0 ? 0 : 1;                                                    \
  } while (0)

#endif
