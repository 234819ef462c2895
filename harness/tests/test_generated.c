/* The generated functions called from C the way the harness calls them: static work arrays
 * sized by the header's macros, the home pose through fk and back through ik_pose. Holds for
 * any valid model: ik_pose returns its own wrist branch (q5 in [0, pi], q4 = 0 at sin q5 = 0),
 * so the pose it gives back is compared, not the wrist angles. */
#include <math.h>
#include <stdio.h>

#include "tricept_model.h"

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

int main(void) {
  const casadi_real home[6] = TM_MACRO(HOME_INIT);
  casadi_real p_e[3], r_e[9], x[6], q[6], q_p[3], p_back[3], r_back[9];
  const casadi_real* arg[TM_MACRO(SZ_ARG_MAX)];
  casadi_real* res[TM_MACRO(SZ_RES_MAX)];
  casadi_int iw[TM_MACRO(SZ_IW_MAX)];
  casadi_real w[TM_MACRO(SZ_W_MAX)];
  int i;

  arg[0] = home;
  res[0] = p_e;
  res[1] = r_e;
  CHECK(TM_FN(fk)(arg, res, iw, w, 0) == 0, "fk failed");

  arg[0] = p_e;
  arg[1] = r_e;
  res[0] = x;
  res[1] = q;
  CHECK(TM_FN(ik_pose)(arg, res, iw, w, 0) == 0, "ik_pose failed");
  for (i = 0; i < 3; ++i) CHECK(fabs(x[i] - home[i]) < 1e-12, "x[%d] = %.17g, home %.17g", i, x[i], home[i]);
  arg[0] = x;
  res[0] = p_back;
  res[1] = r_back;
  CHECK(TM_FN(fk)(arg, res, iw, w, 0) == 0, "fk of the IK's x failed");
  for (i = 0; i < 3; ++i) CHECK(fabs(p_back[i] - p_e[i]) < 1e-12, "p_e[%d] = %.17g, home's %.17g", i, p_back[i], p_e[i]);
  for (i = 0; i < 9; ++i) CHECK(fabs(r_back[i] - r_e[i]) < 1e-12, "R_e[%d] = %.17g, home's %.17g", i, r_back[i], r_e[i]);

  arg[0] = home;
  res[0] = q_p;
  CHECK(TM_FN(ik)(arg, res, iw, w, 0) == 0, "ik failed");
  for (i = 0; i < 3; ++i) {
    CHECK(fabs(q_p[i] - q[i]) < 1e-14, "leg %d", i + 1);
    CHECK(q_p[i] >= TM_MACRO(LEG_LENGTH_MIN) && q_p[i] <= TM_MACRO(LEG_LENGTH_MAX), "leg %d outside limits", i + 1);
  }
  if (failures == 0) printf("test_generated (%s): all checks passed\n", TM_NAME);
  return failures == 0 ? 0 : 1;
}
