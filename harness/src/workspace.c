/* Batched per-pose evaluation for workspace studies (th_workspace.h): one pass of the generated
 * N_tool_kinematics (p_e, R_e, J_e, its reciprocal condition, q_p) and N_jac_p_inv per pose,
 * plus small closed-form determinants here. */
#include <math.h>

#include "th_math.h"
#include "th_model.h"
#include "th_workspace.h"

static const char* const COLUMN_NAMES[TH_WS_COLUMNS] = {
    "flags", "q1", "q2", "q3", "margin", "det_jp_inv", "rcond_jp", "det_je", "rcond_je", "w_e", "w_v",
    "pex", "pey", "pez", "owx", "owy", "owz"};

th_status th_workspace_columns(int* columns) {
  if (!columns) return TH_E_NULL;
  *columns = TH_WS_COLUMNS;
  return TH_OK;
}

th_status th_workspace_column_name(int i, const char** name) {
  if (!name) return TH_E_NULL;
  if (i < 0 || i >= TH_WS_COLUMNS) return TH_E_PARAM;
  *name = COLUMN_NAMES[i];
  return TH_OK;
}

static th_status check_inputs(long n, const th_real* x, const void* out) {
  long k;
  if (n < 0) return TH_E_PARAM;
  if (n == 0) return TH_OK;
  if (!x || !out) return TH_E_NULL;
  for (k = 0; k < 6 * n; ++k)
    if (!isfinite(x[k])) return TH_E_NONFINITE;
  return TH_OK;
}

/* det of a column-major 3x3 and, by its adjugate, the exact reciprocal 1-norm condition
 * |det| / (||a||_1 ||adj a||_1), 0 if that is not a positive finite number. */
static th_real det3_rcond(const th_real a[9], th_real* rcond) {
  th_real adj[9], det, denom;
  adj[0] = a[4] * a[8] - a[7] * a[5];
  adj[3] = a[6] * a[5] - a[3] * a[8];
  adj[6] = a[3] * a[7] - a[6] * a[4];
  adj[1] = a[7] * a[2] - a[1] * a[8];
  adj[4] = a[0] * a[8] - a[6] * a[2];
  adj[7] = a[6] * a[1] - a[0] * a[7];
  adj[2] = a[1] * a[5] - a[4] * a[2];
  adj[5] = a[3] * a[2] - a[0] * a[5];
  adj[8] = a[0] * a[4] - a[3] * a[1];
  det = a[0] * adj[0] + a[3] * adj[1] + a[6] * adj[2];
  denom = th_norm1(3, a) * th_norm1(3, adj);
  *rcond = (denom > 0 && isfinite(denom)) ? TH_FABS(det) / denom : 0;
  if (*rcond > 1) *rcond = 1; /* rounding, at a perfectly conditioned matrix */
  return det;
}

static th_real det3(const th_real a[9]) {
  return a[0] * (a[4] * a[8] - a[7] * a[5]) - a[3] * (a[1] * a[8] - a[7] * a[2]) + a[6] * (a[1] * a[5] - a[4] * a[2]);
}

/* det J_e by the spherical wrist's block structure (spec section 2; derive/fused.py
 * jac_e_inverse): with r = p_e - o_w = d_e z_e, v_e = v_w + omega x r, so the wrist centre's
 * Jacobian J_w = [[J_v + S(r) J_omega]; J_omega] is block lower triangular, [[A, 0], [C, D]]
 * (o_w does not move with q4..q6), and J_e = [[I, -S(r)], [0, I]] J_w, so det J_e = det A det D
 * with A = J_v,xp + S(r) J_omega,xp (3x3) and D = J_omega,wrist (3x3). Exact, and no 6x6 LU. */
static th_real det_je(const th_real j[36], const th_real r[3]) {
  th_real a[9], d[9];
  int c;
  for (c = 0; c < 3; ++c) {
    const th_real* v = j + 6 * c; /* column c: v[0..2] linear, v[3..5] angular */
    /* v_w = v_e - omega x r = v_e + r x omega */
    a[3 * c] = v[0] + (r[1] * v[5] - r[2] * v[4]);
    a[1 + 3 * c] = v[1] + (r[2] * v[3] - r[0] * v[5]);
    a[2 + 3 * c] = v[2] + (r[0] * v[4] - r[1] * v[3]);
    d[3 * c] = j[3 + 6 * (c + 3)];
    d[1 + 3 * c] = j[4 + 6 * (c + 3)];
    d[2 + 3 * c] = j[5 + 6 * (c + 3)];
  }
  return det3(a) * det3(d);
}

/* sqrt(det(J_v J_v^T)) for the 3 linear rows of a column-major 6x6 J_e. */
static th_real translational_manipulability(const th_real j[36]) {
  th_real m[6] = {0, 0, 0, 0, 0, 0}, det; /* m00, m11, m22, m01, m02, m12 */
  int c;
  for (c = 0; c < 6; ++c) {
    const th_real a = j[6 * c], b = j[1 + 6 * c], d = j[2 + 6 * c];
    m[0] += a * a;
    m[1] += b * b;
    m[2] += d * d;
    m[3] += a * b;
    m[4] += a * d;
    m[5] += b * d;
  }
  det = m[0] * (m[1] * m[2] - m[5] * m[5]) - m[3] * (m[3] * m[2] - m[5] * m[4]) + m[4] * (m[3] * m[5] - m[1] * m[4]);
  return det > 0 ? TH_SQRT(det) : 0;
}

static th_real min2(th_real a, th_real b) { return a < b ? a : b; }

th_status th_workspace_eval(long n, const th_real* x, th_real* out) {
  th_real wlo[3], whi[3];
  long k;
  th_status st;
  if ((st = check_inputs(n, x, out)) != TH_OK || n == 0) return st;
  th_m_wrist_limits(wlo, whi);
  for (k = 0; k < n; ++k) {
    const th_real* xk = x + 6 * k;
    th_real* o = out + TH_WS_COLUMNS * k;
    th_real p_e[3], r_e[9], jac_e[36], jpi[9], rcond_je, q[3], margin, det_jp, rcond_jp, arm[3];
    int flags = 0, i;
    if ((st = TH_GEN(tool_kinematics, xk, 0, p_e, r_e, jac_e, 0, 0, &rcond_je, q)) != TH_OK) return st;
    if ((st = TH_GEN(jac_p_inv, xk, jpi)) != TH_OK) return st;
    if (!(xk[2] >= TH_RADIAL_MIN && xk[2] <= TH_RADIAL_MAX)) flags |= TH_WS_RADIAL_OUT;
    margin = min2(xk[2] - TH_RADIAL_MIN, TH_RADIAL_MAX - xk[2]);
    for (i = 0; i < 3; ++i) {
      if (!(q[i] >= TH_LEG_MIN && q[i] <= TH_LEG_MAX)) flags |= TH_WS_LEG_OUT;
      margin = min2(margin, min2(q[i] - TH_LEG_MIN, TH_LEG_MAX - q[i]));
      if (!(xk[3 + i] >= wlo[i] && xk[3 + i] <= whi[i])) flags |= TH_WS_WRIST_OUT;
    }
    if (th_all_finite(jpi, 9)) {
      det_jp = det3_rcond(jpi, &rcond_jp);
    } else {
      det_jp = 0;
      rcond_jp = 0;
      flags |= TH_WS_UNDEFINED;
    }
    o[TH_WS_Q1] = q[0];
    o[TH_WS_Q1 + 1] = q[1];
    o[TH_WS_Q1 + 2] = q[2];
    o[TH_WS_MARGIN] = margin;
    o[TH_WS_DET_JP_INV] = det_jp;
    o[TH_WS_RCOND_JP] = rcond_jp;
    for (i = 0; i < 3; ++i) arm[i] = TM_MACRO(TOOL_OFFSET) * r_e[6 + i];
    o[TH_WS_DET_JE] = det_je(jac_e, arm);
    o[TH_WS_RCOND_JE] = rcond_je;
    o[TH_WS_W_E] = TH_FABS(o[TH_WS_DET_JE]);
    o[TH_WS_W_V] = translational_manipulability(jac_e);
    for (i = 0; i < 3; ++i) {
      o[TH_WS_PE + i] = p_e[i];
      o[TH_WS_OW + i] = p_e[i] - arm[i];
    }
    /* No NaN or infinity leaves this function: anything undefined is 0 and flagged. */
    for (i = 1; i < TH_WS_COLUMNS; ++i)
      if (!isfinite(o[i])) {
        o[i] = 0;
        flags |= TH_WS_UNDEFINED;
      }
    o[TH_WS_FLAGS] = (th_real)flags;
  }
  return TH_OK;
}

th_status th_workspace_jacobians(long n, const th_real* x, th_real* jac_p_inv, th_real* jac_e) {
  long k;
  th_status st;
  if ((st = check_inputs(n, x, x)) != TH_OK || n == 0) return st;
  for (k = 0; k < n; ++k) {
    if (jac_p_inv && (st = TH_GEN(jac_p_inv, x + 6 * k, jac_p_inv + 9 * k)) != TH_OK) return st;
    if (jac_e && (st = TH_GEN(jac_e, x + 6 * k, jac_e + 36 * k)) != TH_OK) return st;
  }
  return TH_OK;
}
