/* Batched per-pose evaluation for workspace studies (th_workspace.h): one pass of the generated
 * N_workspace_pose (derive/fused.py: tool point, wrist centre, leg lengths, det and rcond of
 * J_p^-1 and J_e, translational manipulability) per pose, and the limits here. */
#include <math.h>

#include "th_math.h"
#include "th_model.h"
#include "th_workspace.h"


th_status th_workspace_columns(int* columns) {
  if (columns == NULL) {
    return TH_E_NULL;
  }
  *columns = TH_WS_COLUMNS;
  return TH_OK;
}

th_status th_workspace_column_name(int i, const char** name) {
  static const char* const COLUMN_NAMES[TH_WS_COLUMNS] = {
      "flags", "q1", "q2", "q3", "margin", "det_jp_inv", "rcond_jp", "det_je", "rcond_je", "w_e", "w_v",
      "pex", "pey", "pez", "owx", "owy", "owz"};
  if (name == NULL) {
    return TH_E_NULL;
  }
  if ((i < 0) || (i >= TH_WS_COLUMNS)) {
    return TH_E_PARAM;
  }
  *name = COLUMN_NAMES[i];
  return TH_OK;
}

static th_status check_inputs(long n, const th_real* x, const void* out) {
  long k;
  if (n < 0) {
    return TH_E_PARAM;
  }
  if (n == 0) {
    return TH_OK;
  }
  if ((x == NULL) || (out == NULL)) {
    return TH_E_NULL;
  }
  for (k = 0; k < (6 * n); ++k) {
    if (isfinite(x[k]) == 0) {
      return TH_E_NONFINITE;
    }
  }
  return TH_OK;
}

static th_real min2(th_real a, th_real b) { return (a < b) ? a : b; }

th_status th_workspace_eval(long n, const th_real* x, th_real* out) {
  th_real wlo[3];
  th_real whi[3];
  long k;
  th_status st;
  st = check_inputs(n, x, out);
  if ((st != TH_OK) || (n == 0)) {
    return st;
  }
  (void)th_m_wrist_limits(wlo, whi);
  for (k = 0; k < n; ++k) {
    const th_real* xk = &x[6 * k];
    th_real* o = &out[TH_WS_COLUMNS * k];
    th_real margin;
    int flags = 0;
    int i;
    /* Every number of the row but the flags and the margin, in one generated pass. */
    st = TH_GEN(workspace_pose, xk, &o[TH_WS_PE], &o[TH_WS_OW], &o[TH_WS_Q1], &o[TH_WS_DET_JP_INV],
                &o[TH_WS_RCOND_JP], &o[TH_WS_DET_JE], &o[TH_WS_RCOND_JE], &o[TH_WS_W_V]);
    if (st != TH_OK) {
      return st;
    }
    o[TH_WS_W_E] = TH_FABS(o[TH_WS_DET_JE]);
    for (i = 0; i < 2; ++i) { /* rounding, at a perfectly conditioned matrix */
      th_real* rc = &o[(i == 0) ? TH_WS_RCOND_JP : TH_WS_RCOND_JE];
      if (*rc > TH_R(1.0)) {
        *rc = TH_R(1.0);
      }
    }
    if (!TH_WITHIN(xk[2], TH_RADIAL_MIN, TH_RADIAL_MAX)) {
      flags |= TH_WS_RADIAL_OUT;
    }
    margin = min2(xk[2] - TH_RADIAL_MIN, TH_RADIAL_MAX - xk[2]);
    for (i = 0; i < 3; ++i) {
      const th_real q = o[TH_WS_Q1 + i];
      if (!TH_WITHIN(q, TH_LEG_MIN, TH_LEG_MAX)) {
        flags |= TH_WS_LEG_OUT;
      }
      margin = min2(margin, min2(q - TH_LEG_MIN, TH_LEG_MAX - q));
      if (!TH_WITHIN(xk[3 + i], wlo[i], whi[i])) {
        flags |= TH_WS_WRIST_OUT;
      }
    }
    if ((TH_HAS_PASSIVE_LIMITS != 0) && (th_m_check_passive(xk) != TH_OK)) {
      flags |= TH_WS_PASSIVE_OUT;
    }
    o[TH_WS_MARGIN] = margin;
    /* No NaN or infinity leaves this function: anything undefined is 0 and flagged. */
    for (i = 1; i < TH_WS_COLUMNS; ++i) {
      if (isfinite(o[i]) == 0) {
        o[i] = TH_R(0.0);
        flags |= TH_WS_UNDEFINED;
      }
    }
    o[TH_WS_FLAGS] = (th_real)flags;
  }
  return TH_OK;
}

th_status th_workspace_jacobians(long n, const th_real* x, th_real* jac_p_inv, th_real* jac_e) {
  long k;
  th_status st;
  st = check_inputs(n, x, x);
  if ((st != TH_OK) || (n == 0)) {
    return st;
  }
  for (k = 0; k < n; ++k) {
    if (jac_p_inv != NULL) {
      st = TH_GEN(jac_p_inv, &x[6 * k], &jac_p_inv[9 * k]);
      if (st != TH_OK) {
        return st;
      }
    }
    if (jac_e != NULL) {
      st = TH_GEN(jac_e, &x[6 * k], &jac_e[36 * k]);
      if (st != TH_OK) {
        return st;
      }
    }
  }
  return TH_OK;
}
