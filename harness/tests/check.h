/* Minimal test macros for the C unit tests (ctest runs each executable). */
#ifndef CHECK_H
#define CHECK_H

#include <math.h>
#include <stdio.h>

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

#define CHECK_CLOSE(a, b, tol) CHECK(fabs((a) - (b)) <= (tol), "%.17g vs %.17g (tol %g)", (double)(a), (double)(b), (double)(tol))

#define CHECK_DONE(name)                                                                   \
  do {                                                                                     \
    printf("%s: %d checks, %d failed\n", name, check_count, check_failures);              \
    return check_failures == 0 ? 0 : 1;                                                    \
  } while (0)

#endif
