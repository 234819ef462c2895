/* Batched workspace evaluation (th_workspace.h), for whatever model the build is for: the poses
 * are derived from the model's home pose and limits, inside and outside them. Every column is
 * checked against the generated functions and an independent computation (LU instead of the
 * adjugate, the block structure of J_e, Cholesky for det(J_v J_v^T)); the numpy cross-check is
 * tests/analysis/test_workspace.py. */
#include <string.h>

#include "check.h"
#include "th.h"
#include "th_math.h"
#include "th_model.h"

#define N_POSES 240

/* Deterministic uniform numbers in [0, 1). */
static double lcg(unsigned long* s) {
  *s = (*s * 6364136223846793005UL + 1442695040888963407UL) & 0xffffffffffffUL;
  return (double)(*s >> 8) / (double)(1UL << 40);
}

/* Poses about home: small (mostly inside the limits), medium and large (mostly outside), plus
 * the home pose itself first. */
static int make_poses(th_real x[][6]) {
  static const th_real home[6] = TM_MACRO(HOME_INIT);
  th_real lo[3], hi[3];
  unsigned long seed = 12345;
  const double scales[3] = {0.05, 0.3, 1.5};
  int k, i;
  th_m_wrist_limits(lo, hi);
  for (i = 0; i < 6; ++i) x[0][i] = home[i];
  for (k = 1; k < N_POSES; ++k) {
    const double s = scales[k % 3];
    const double span[6] = {1.0, 1.0, (double)(TH_RADIAL_MAX - TH_RADIAL_MIN), (double)(hi[0] - lo[0]),
                            (double)(hi[1] - lo[1]), (double)(hi[2] - lo[2])};
    for (i = 0; i < 6; ++i) x[k][i] = (th_real)((double)home[i] + s * span[i] * (lcg(&seed) - 0.5));
  }
  return N_POSES;
}

static double det_lu(int n, const th_real* a) {
  th_real lu[36];
  int piv[6], i;
  double det = 1;
  for (i = 0; i < n * n; ++i) lu[i] = a[i];
  if (th_lu(n, lu, piv) != TH_OK) return 0;
  for (i = 0; i < n; ++i) det *= (piv[i] != i ? -1.0 : 1.0) * (double)lu[i + n * i];
  return det;
}

static void test_columns(void) {
  int k = 0, i;
  const char* name = 0;
  CHECK(th_workspace_columns(&k) == TH_OK && k == TH_WS_COLUMNS, "%d columns", k);
  for (i = 0; i < TH_WS_COLUMNS; ++i) CHECK(th_workspace_column_name(i, &name) == TH_OK && name && name[0], "name %d", i);
  CHECK(th_workspace_column_name(TH_WS_COLUMNS, &name) == TH_E_PARAM, "past the last column");
  CHECK(th_workspace_column_name(-1, &name) == TH_E_PARAM, "column -1");
  CHECK(th_workspace_columns(0) == TH_E_NULL, "NULL");
}

static void test_against_generated(th_real x[][6], int n) {
  static th_real out[N_POSES * TH_WS_COLUMNS];
  th_real one[TH_WS_COLUMNS];
  int k, i, inside = 0, outside = 0;
  CHECK(th_workspace_eval(n, &x[0][0], out) == TH_OK, "batch");
  for (k = 0; k < n; ++k) {
    const th_real* o = out + TH_WS_COLUMNS * k;
    const int flags = (int)o[TH_WS_FLAGS];
    th_real q[3], p_e[3], r_e[9], jpi[9], jac_e[36], jac_s[36], m[9], l[9], len = 0;
    double w_v_ref, rcond_jp, rcond_je, w_e_ref, scale;
    for (i = 0; i < TH_WS_COLUMNS; ++i) CHECK(isfinite(o[i]), "pose %d column %d not finite", k, i);
    CHECK((double)flags == (double)o[TH_WS_FLAGS] && flags >= 0 && flags < 32, "pose %d flags %g", k, (double)o[TH_WS_FLAGS]);
    CHECK(((flags & TH_WS_OUTSIDE) == 0) == (th_m_check_limits(x[k]) == TH_OK), "pose %d limits flags %d", k, flags);
    CHECK(((flags & TH_WS_RADIAL_OUT) != 0) == (x[k][2] < TH_RADIAL_MIN || x[k][2] > TH_RADIAL_MAX), "pose %d radial", k);
    CHECK(((flags & TH_WS_PASSIVE_OUT) != 0) == (th_m_check_passive(x[k]) != TH_OK), "pose %d passive joints", k);
    CHECK(!(flags & TH_WS_UNDEFINED), "pose %d undefined", k);
    if ((flags & TH_WS_OUTSIDE) == 0) {
      ++inside;
      CHECK(o[TH_WS_MARGIN] >= 0, "pose %d inside with margin %g", k, (double)o[TH_WS_MARGIN]);
    } else {
      ++outside;
      /* the margin covers the legs and r only */
      if (!(flags & (TH_WS_WRIST_OUT | TH_WS_PASSIVE_OUT)))
        CHECK(o[TH_WS_MARGIN] < 0, "pose %d outside with margin %g", k, (double)o[TH_WS_MARGIN]);
    }
    CHECK(TH_GEN(ik, x[k], q) == TH_OK && TH_GEN(fk, x[k], p_e, r_e) == TH_OK, "generated");
    CHECK(TH_GEN(jac_p_inv, x[k], jpi) == TH_OK && TH_GEN(jac_e, x[k], jac_e) == TH_OK, "generated");
    /* rcond_je and w_v are of J_e made dimensionless as the controller's switch makes it:
     * J_s = diag(I/L, I) J_e diag(1, 1, L, 1, 1, 1), L = th_ctrl_task_length */
    CHECK(th_ctrl_task_length(&len) == TH_OK && len > 0, "task length");
    for (i = 0; i < 36; ++i) {
      const int row = i % 6, col = i / 6;
      jac_s[i] = jac_e[i] * (row < 3 ? TH_R(1.0) / len : TH_R(1.0)) * (col == 2 ? len : TH_R(1.0));
    }
    for (i = 0; i < 3; ++i) {
      CHECK_CLOSE(o[TH_WS_Q1 + i], q[i], TOL(1e-13, 2e-6));
      CHECK_CLOSE(o[TH_WS_PE + i], p_e[i], TOL(1e-13, 2e-6));
      CHECK_CLOSE(o[TH_WS_OW + i], p_e[i] - TM_MACRO(TOOL_OFFSET) * r_e[6 + i], TOL(1e-13, 2e-6));
    }
    /* det J_p^-1 by LU; rcond by the explicit inverse (LU), not the adjugate */
    scale = fmax(1.0, fabs(det_lu(3, jpi)));
    CHECK_CLOSE(o[TH_WS_DET_JP_INV], det_lu(3, jpi), (double)TOL(1e-12, 1e-5) * scale);
    rcond_jp = (double)th_rcond1(3, jpi);
    CHECK(fabs((double)o[TH_WS_RCOND_JP] - rcond_jp) <= (double)TOL(1e-9, 1e-3) * fmax(rcond_jp, 1e-3),
          "pose %d rcond J_p^-1 %g vs %g", k, (double)o[TH_WS_RCOND_JP], rcond_jp);
    rcond_je = (double)th_rcond1(6, jac_s);
    CHECK(fabs((double)o[TH_WS_RCOND_JE] - rcond_je) <= (double)TOL(1e-9, 1e-3) * fmax(rcond_je, 1e-3),
          "pose %d rcond J_e %g vs %g", k, (double)o[TH_WS_RCOND_JE], rcond_je);
    /* |det J_e| = (r + d_w)^2 |cos beta| |sin q5| from the spherical wrist's block structure */
    w_e_ref = pow((double)x[k][2] + (double)TM_MACRO(WRIST_OFFSET), 2) * fabs(cos((double)x[k][1])) *
              fabs(sin((double)x[k][4]));
    CHECK_CLOSE(o[TH_WS_W_E], w_e_ref, (double)TOL(1e-12, 1e-5) * fmax(1.0, w_e_ref));
    CHECK_CLOSE(o[TH_WS_W_E], fabs((double)o[TH_WS_DET_JE]), 0);
    scale = fmax(1.0, fabs(det_lu(6, jac_e)));
    CHECK_CLOSE(o[TH_WS_DET_JE], det_lu(6, jac_e), (double)TOL(1e-12, 1e-5) * scale);
    /* sqrt(det(J_v J_v^T)), J_v the linear rows of J_s, as the product of Cholesky pivots */
    {
      int r, c, j;
      for (r = 0; r < 3; ++r)
        for (c = 0; c < 3; ++c) {
          th_real s = 0;
          for (j = 0; j < 6; ++j) s += jac_s[r + 6 * j] * jac_s[c + 6 * j];
          m[r + 3 * c] = s;
        }
      w_v_ref = th_cholesky(3, m, l) == TH_OK ? (double)l[0] * (double)l[4] * (double)l[8] : 0;
      CHECK_CLOSE(o[TH_WS_W_V], w_v_ref, (double)TOL(1e-11, 1e-4) * fmax(1.0, w_v_ref));
    }
    /* a batch row is the single-pose result */
    CHECK(th_workspace_eval(1, x[k], one) == TH_OK, "single");
    CHECK(memcmp(one, o, sizeof one) == 0, "pose %d: batch and single differ", k);
  }
  CHECK(inside > 0, "no pose inside the limits");
  CHECK(outside > 0, "no pose outside the limits");
  printf("workspace: %d poses inside the limits, %d outside\n", inside, outside);
}

static void test_wrist_singularity(void) {
  static const th_real home[6] = TM_MACRO(HOME_INIT);
  th_real x[6], out[TH_WS_COLUMNS];
  memcpy(x, home, sizeof x);
  x[4] = 0; /* sin q5 = 0: J_e singular, whatever the limits say */
  CHECK(th_workspace_eval(1, x, out) == TH_OK, "eval");
  /* sin q5 and the products that make det D vanish only to rounding (6e-18 in double, 7e-10 in
   * float seen), so J_e's reciprocal condition is that small, not always exactly 0. */
  CHECK(out[TH_WS_RCOND_JE] <= TOL(1e-12, 1e-6), "rcond J_e %g at q5 = 0", (double)out[TH_WS_RCOND_JE]);
  CHECK(out[TH_WS_W_E] <= TOL(1e-14, 1e-6), "w_e %g at q5 = 0", (double)out[TH_WS_W_E]);
  CHECK(out[TH_WS_W_V] > 0, "the tool point still moves in 3 directions at q5 = 0: w_v %g", (double)out[TH_WS_W_V]);
}

static void test_errors(void) {
  static const th_real home[6] = TM_MACRO(HOME_INIT);
  th_real x[12], out[2 * TH_WS_COLUMNS], jp[18], je[72], ref_p[9], ref_e[36];
  int i;
  memcpy(x, home, sizeof home);
  memcpy(x + 6, home, sizeof home);
  for (i = 0; i < 2 * TH_WS_COLUMNS; ++i) out[i] = TH_R(-7.0);
  CHECK(th_workspace_eval(-1, x, out) == TH_E_PARAM, "n < 0");
  CHECK(th_workspace_eval(0, 0, 0) == TH_OK, "n = 0");
  CHECK(th_workspace_eval(2, 0, out) == TH_E_NULL, "NULL x");
  CHECK(th_workspace_eval(2, x, 0) == TH_E_NULL, "NULL out");
  x[10] = (th_real)NAN;
  CHECK(th_workspace_eval(2, x, out) == TH_E_NONFINITE, "NaN");
  for (i = 0; i < 2 * TH_WS_COLUMNS; ++i) CHECK(out[i] == TH_R(-7.0), "out touched at %d on an error", i);
  x[10] = (th_real)INFINITY;
  CHECK(th_workspace_jacobians(2, x, jp, je) == TH_E_NONFINITE, "inf");
  x[10] = home[4];
  CHECK(th_workspace_jacobians(2, x, jp, je) == TH_OK, "jacobians");
  CHECK(th_workspace_jacobians(2, x, 0, je) == TH_OK && th_workspace_jacobians(2, x, jp, 0) == TH_OK, "skip one");
  CHECK(TH_GEN(jac_p_inv, home, ref_p) == TH_OK && TH_GEN(jac_e, home, ref_e) == TH_OK, "generated");
  CHECK(memcmp(jp + 9, ref_p, sizeof ref_p) == 0 && memcmp(je + 36, ref_e, sizeof ref_e) == 0, "jacobians differ");
}

int main(void) {
  static th_real x[N_POSES][6];
  const int n = make_poses(x);
  test_columns();
  test_against_generated(x, n);
  test_wrist_singularity();
  test_errors();
  CHECK_DONE("workspace");
}
