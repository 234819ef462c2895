/* The generated functions called from C both ways: CasADi's interface with work arrays sized
 * by the header's macros, and the typed entry points; the home pose through fk and back
 * through ik_pose. Holds for
 * any valid model: ik_pose returns its own wrist branch (q5 in [0, pi], q4 = 0 at sin q5 = 0),
 * so the pose it gives back is compared, not the wrist angles. */
#include <math.h>
#include <stdio.h>

#include "tricept-model.h"

static int failures = 0;

#define CHECK(cond, ...)                   \
  do {                                     \
    if (!(cond)) {                         \
      printf("FAIL %s:%d: ", __FILE__, __LINE__); \
      printf(__VA_ARGS__);                 \
      printf("\n");                        \
      failures++;                          \
    }                                      \
  } while (0)

/* A round trip fk -> ik_pose -> fk loses a few ulps of quantities of order 1 (m, rad):
 * 1e-12 in double; in float (FLT_EPSILON 1.2e-7) 2e-5. */
#if TRICEPT_REAL_IS_FLOAT
#define TOL 2e-5
#else
#define TOL 1e-12
#endif

int main(void) {
  const casadi_real home[6] = TM_MACRO(HOME_INIT);
  casadi_real p_e[3], r_e[9], x[6], q[6], q_p[3], p_back[3], r_back[9], p_typed[3], r_typed[9];
  const casadi_real* arg[TM_MACRO(SZ_ARG_MAX)];
  casadi_real* res[TM_MACRO(SZ_RES_MAX)];
  casadi_int iw[TM_MACRO(SZ_IW_MAX)];
  casadi_real w[TM_MACRO(SZ_W_MAX)];
  int i;

  arg[0] = home;
  res[0] = p_e;
  res[1] = r_e;
  CHECK(TM_FN(fk)(arg, res, iw, w, 0) == 0, "fk failed");
  /* The typed entry point computes exactly the same. */
  CHECK(TM_FN(fk_eval)(home, p_typed, r_typed) == 0, "fk_eval failed");
  for (i = 0; i < 3; ++i) CHECK(p_typed[i] == p_e[i], "fk_eval p_e[%d] differs", i);
  for (i = 0; i < 9; ++i) CHECK(r_typed[i] == r_e[i], "fk_eval R_e[%d] differs", i);
  CHECK(TM_FN(fk_eval)(home, 0, r_typed) == 0, "fk_eval with a NULL output failed");

  arg[0] = p_e;
  arg[1] = r_e;
  res[0] = x;
  res[1] = q;
  CHECK(TM_FN(ik_pose)(arg, res, iw, w, 0) == 0, "ik_pose failed");
  for (i = 0; i < 3; ++i)
    CHECK(fabs((double)(x[i] - home[i])) < TOL, "x[%d] = %.17g, home %.17g", i, (double)x[i], (double)home[i]);
  CHECK(TM_FN(fk_eval)(x, p_back, r_back) == 0, "fk of the IK's x failed");
  for (i = 0; i < 3; ++i)
    CHECK(fabs((double)(p_back[i] - p_e[i])) < TOL, "p_e[%d] = %.17g, home's %.17g", i, (double)p_back[i], (double)p_e[i]);
  for (i = 0; i < 9; ++i)
    CHECK(fabs((double)(r_back[i] - r_e[i])) < TOL, "R_e[%d] = %.17g, home's %.17g", i, (double)r_back[i], (double)r_e[i]);

  CHECK(TM_FN(ik_eval)(home, q_p) == 0, "ik failed");
  for (i = 0; i < 3; ++i) {
    CHECK(fabs((double)(q_p[i] - q[i])) < TOL, "leg %d", i + 1);
    CHECK(q_p[i] >= TM_MACRO(LEG_LENGTH_MIN) && q_p[i] <= TM_MACRO(LEG_LENGTH_MAX), "leg %d outside limits", i + 1);
  }
  if (failures == 0) printf("test_generated (%s, %s): all checks passed\n", TM_NAME, TRICEPT_REAL_IS_FLOAT ? "float" : "double");
  return failures == 0 ? 0 : 1;
}
