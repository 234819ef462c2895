/* Batched evaluation for workspace studies (tricept workspace, docs/workspace.md): for each pose
 * x = (alpha, beta, r, q4, q5, q6), the leg lengths and the limits, the conditioning of J_p^-1
 * and of J_e, the manipulability, the tool point and the wrist centre, in one call over an array
 * of poses (simulation/analysis part of the harness; no heap, no global state).
 *
 * Conventions (docs/spec.md): SI units, radians, base frame. Matrices are column-major like the
 * generated code. Output rows are row-major: out[k * TH_WS_COLUMNS + column] for pose k. */
#ifndef TH_WORKSPACE_H
#define TH_WORKSPACE_H

#include "th_status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Columns of one output row of th_workspace_eval. */
enum {
  TH_WS_FLAGS = 0,       /* bit mask of TH_WS_* flags below, stored as an exact small integer */
  TH_WS_Q1 = 1,          /* leg lengths q_p = k(x_p), m (columns 1..3) */
  TH_WS_MARGIN = 4,      /* smallest distance inside the leg-length and radial limits, m: min over
                          * i of (q_i - q_min, q_max - q_i) and (r - r_min, r_max - r); < 0 outside */
  TH_WS_DET_JP_INV = 5,  /* det J_p^-1, m^2: its sign changes across the parallel singular set */
  TH_WS_RCOND_JP = 6,    /* reciprocal 1-norm condition of J_p^-1 (= that of J_p), in [0, 1] */
  TH_WS_DET_JE = 7,      /* det J_e (6x6, x -> [v_e; omega_e]), m^2 */
  /* reciprocal 1-norm condition of the dimensionless J_s = diag(I/L, I) J_e diag(1, 1, L, 1, 1, 1),
   * L = th_ctrl_task_length (the controller's rcond_je), in [0, 1] (0 where singular) */
  TH_WS_RCOND_JE = 8,
  TH_WS_W_E = 9,         /* Yoshikawa's manipulability of J_e: |det J_e| (J_e is square), m^2 */
  TH_WS_W_V = 10,        /* translational manipulability sqrt(det(J_v J_v^T)), J_v = the 3x6 linear
                          * rows of J_s (dimensionless; J_e's own rows mix m/rad and m/m columns) */
  TH_WS_PE = 11,         /* tool point p_e, m (columns 11..13) */
  TH_WS_OW = 14,         /* wrist centre o_w, m (columns 14..16); depends on x_p only */
  TH_WS_COLUMNS = 17
};

/* Flags of TH_WS_FLAGS. A pose is within every limit of the model exactly when
 * (flags & TH_WS_OUTSIDE) == 0 (the same rule as th_m_check_limits: r within radial_length,
 * every q_i within leg_length, every wrist angle within its interval, bounds inclusive, and
 * every passive joint's swing from home within limits.cardan and limits.spherical). */
#define TH_WS_RADIAL_OUT 1 /* r outside limits.radial_length */
#define TH_WS_LEG_OUT 2    /* some leg length outside limits.leg_length */
#define TH_WS_WRIST_OUT 4  /* some wrist angle q4..q6 outside limits.wrist */
#define TH_WS_PASSIVE_OUT 16 /* some Cardan or spherical joint beyond limits.cardan or limits.spherical */
#define TH_WS_OUTSIDE (TH_WS_RADIAL_OUT | TH_WS_LEG_OUT | TH_WS_WRIST_OUT | TH_WS_PASSIVE_OUT)
/* Some quantity of the row came out non-finite (e.g. J_p^-1 where a leg length is 0, far outside
 * any limits): it is written as 0 (a determinant, condition or manipulability of 0 reads as
 * singular) and this flag is set. No NaN or infinity is ever written. */
#define TH_WS_UNDEFINED 8

/* Evaluates n poses x[k * 6 .. k * 6 + 5] into out[k * TH_WS_COLUMNS ..] (see the columns above).
 * TH_E_NULL for a NULL pointer (n > 0), TH_E_PARAM for n < 0, TH_E_NONFINITE if any input is not
 * finite (checked before anything is written: out is untouched on any error), TH_E_GENERATED if
 * a generated function reported failure (rows before the failing pose are written then). */
th_status th_workspace_eval(long n, const th_real* x, th_real* out);

/* *columns = TH_WS_COLUMNS. */
th_status th_workspace_columns(int* columns);

/* The name of column i (a static string, for the CSV headers), TH_E_PARAM past the last one. */
th_status th_workspace_column_name(int i, const char** name);

/* J_p^-1 (3x3) and J_e (6x6) of n poses, column-major each, into jac_p_inv[k * 9 ..] and
 * jac_e[k * 36 ..] (either may be NULL to skip it), for ellipsoids at a few poses. Errors as
 * th_workspace_eval. */
th_status th_workspace_jacobians(long n, const th_real* x, th_real* jac_p_inv, th_real* jac_e);

#ifdef __cplusplus
}
#endif

#endif /* TH_WORKSPACE_H */
