/* Small dense linear algebra and quaternion algebra for the harness: static inline, no heap,
 * sizes at most 6. Matrices are column-major (a[i + n*j]), like the generated code.
 * Quaternions are scalar first, q = (eta, eps). */
#ifndef TH_MATH_H
#define TH_MATH_H

#include <math.h>
#include <stddef.h>

#include "th_status.h"

/* libm in the harness's precision: th_real's float functions in a float build, so that a
 * single-precision FPU never runs double code. */
#if TH_REAL_IS_FLOAT
#define TH_SQRT sqrtf
#define TH_FABS fabsf
#define TH_SIN sinf
#define TH_COS cosf
#define TH_ACOS acosf
#define TH_ATAN2 atan2f
#define TH_FLOOR floorf
#define TH_FMAX fmaxf
#define TH_LOG logf
#else
#define TH_SQRT sqrt
#define TH_FABS fabs
#define TH_SIN sin
#define TH_COS cos
#define TH_ACOS acos
#define TH_ATAN2 atan2
#define TH_FLOOR floor
#define TH_FMAX fmax
#define TH_LOG log
#endif

/* 1 if every v[i] is finite. Branch-free: x * 0 is a zero for every finite x and NaN for an
 * infinity or a NaN, so the sum is zero exactly when all are finite (IEEE 754 arithmetic, which
 * -ffinite-math-only would fold away, as it folds isfinite). Two sums halve the chain of
 * dependent adds; on a Cortex-M4F each entry is a load and a multiply-add, a third of a
 * classified compare-and-branch. */
static inline int th_all_finite(const th_real* v, int n) {
  th_real even = TH_R(0.0);
  th_real odd = TH_R(0.0);
  int i;
  for (i = 0; (i + 1) < n; i += 2) {
    even += v[i] * TH_R(0.0);
    odd += v[i + 1] * TH_R(0.0);
  }
  if (i < n) {
    even += v[i] * TH_R(0.0);
  }
  return ((even + odd) == TH_R(0.0)) ? 1 : 0;
}

/* A time step's check, the same for every API that takes one: TH_E_NONFINITE for NaN or an
 * infinity, TH_E_PARAM unless positive, else TH_OK. */
static inline th_status th_check_step(th_real dt) {
  if (isfinite(dt) == 0) {
    return TH_E_NONFINITE;
  }
  if (!(dt > TH_R(0.0))) {
    return TH_E_PARAM;
  }
  return TH_OK;
}

static inline th_real th_dot3(const th_real a[3], const th_real b[3]) {
  return (a[0] * b[0]) + (a[1] * b[1]) + (a[2] * b[2]);
}

static inline void th_cross3(const th_real a[3], const th_real b[3], th_real out[3]) {
  const th_real c0 = (a[1] * b[2]) - (a[2] * b[1]);
  const th_real c1 = (a[2] * b[0]) - (a[0] * b[2]);
  const th_real c2 = (a[0] * b[1]) - (a[1] * b[0]);
  out[0] = c0;
  out[1] = c1;
  out[2] = c2;
}

static inline th_real th_norm3(const th_real a[3]) { return TH_SQRT(th_dot3(a, a)); }

/* out = R v and out = R^T v for a column-major 3x3 R. */
static inline void th_mat3_mul_vec(const th_real r[9], const th_real v[3], th_real out[3]) {
  const th_real o0 = (r[0] * v[0]) + (r[3] * v[1]) + (r[6] * v[2]);
  const th_real o1 = (r[1] * v[0]) + (r[4] * v[1]) + (r[7] * v[2]);
  const th_real o2 = (r[2] * v[0]) + (r[5] * v[1]) + (r[8] * v[2]);
  out[0] = o0;
  out[1] = o1;
  out[2] = o2;
}

static inline void th_mat3_tmul_vec(const th_real r[9], const th_real v[3], th_real out[3]) {
  const th_real o0 = (r[0] * v[0]) + (r[1] * v[1]) + (r[2] * v[2]);
  const th_real o1 = (r[3] * v[0]) + (r[4] * v[1]) + (r[5] * v[2]);
  const th_real o2 = (r[6] * v[0]) + (r[7] * v[1]) + (r[8] * v[2]);
  out[0] = o0;
  out[1] = o1;
  out[2] = o2;
}

/* --------------------------------------------------------------- quaternions */

static inline void th_quat_mul(const th_real a[4], const th_real b[4], th_real out[4]) {
  const th_real w = (a[0] * b[0]) - (a[1] * b[1]) - (a[2] * b[2]) - (a[3] * b[3]);
  const th_real x = (a[0] * b[1]) + (a[1] * b[0]) + (a[2] * b[3]) - (a[3] * b[2]);
  const th_real y = ((a[0] * b[2]) - (a[1] * b[3])) + (a[2] * b[0]) + (a[3] * b[1]);
  const th_real z = ((a[0] * b[3]) + (a[1] * b[2])) - (a[2] * b[1]) + (a[3] * b[0]);
  out[0] = w;
  out[1] = x;
  out[2] = y;
  out[3] = z;
}

static inline void th_quat_conj(const th_real a[4], th_real out[4]) {
  out[0] = a[0];
  out[1] = -a[1];
  out[2] = -a[2];
  out[3] = -a[3];
}

static inline th_real th_quat_norm(const th_real a[4]) {
  return TH_SQRT((a[0] * a[0]) + (a[1] * a[1]) + (a[2] * a[2]) + (a[3] * a[3]));
}

static inline void th_quat_normalize(th_real a[4]) {
  const th_real n = th_quat_norm(a);
  a[0] /= n;
  a[1] /= n;
  a[2] /= n;
  a[3] /= n;
}

/* Column-major rotation matrix of a unit quaternion. */
static inline void th_quat_to_rot(const th_real q[4], th_real r[9]) {
  const th_real w = q[0];
  const th_real x = q[1];
  const th_real y = q[2];
  const th_real z = q[3];
  r[0] = TH_R(1.0) - (TH_R(2.0) * ((y * y) + (z * z)));
  r[1] = TH_R(2.0) * ((x * y) + (w * z));
  r[2] = TH_R(2.0) * ((x * z) - (w * y));
  r[3] = TH_R(2.0) * ((x * y) - (w * z));
  r[4] = TH_R(1.0) - (TH_R(2.0) * ((x * x) + (z * z)));
  r[5] = TH_R(2.0) * ((y * z) + (w * x));
  r[6] = TH_R(2.0) * ((x * z) + (w * y));
  r[7] = TH_R(2.0) * ((y * z) - (w * x));
  r[8] = TH_R(1.0) - (TH_R(2.0) * ((x * x) + (y * y)));
}

/* Unit quaternion (eta >= 0) of a column-major rotation matrix, by Shepperd's method: the
 * largest of the four squared components is taken from the diagonal, so no division by a
 * small number occurs at any rotation. */
static inline void th_rot_to_quat(const th_real r[9], th_real q[4]) {
  const th_real m00 = r[0];
  const th_real m11 = r[4];
  const th_real m22 = r[8];
  const th_real tr = m00 + m11 + m22;
  th_real s;
  if ((tr >= m00) && (tr >= m11) && (tr >= m22)) {
    s = TH_R(2.0) * TH_SQRT(TH_R(1.0) + tr);
    q[0] = TH_R(0.25) * s;
    q[1] = (r[5] - r[7]) / s;
    q[2] = (r[6] - r[2]) / s;
    q[3] = (r[1] - r[3]) / s;
  } else if ((m00 >= m11) && (m00 >= m22)) {
    s = TH_R(2.0) * TH_SQRT(((TH_R(1.0) + m00) - m11) - m22);
    q[0] = (r[5] - r[7]) / s;
    q[1] = TH_R(0.25) * s;
    q[2] = (r[3] + r[1]) / s;
    q[3] = (r[6] + r[2]) / s;
  } else if (m11 >= m22) {
    s = TH_R(2.0) * TH_SQRT(((TH_R(1.0) + m11) - m00) - m22);
    q[0] = (r[6] - r[2]) / s;
    q[1] = (r[3] + r[1]) / s;
    q[2] = TH_R(0.25) * s;
    q[3] = (r[7] + r[5]) / s;
  } else {
    s = TH_R(2.0) * TH_SQRT(((TH_R(1.0) + m22) - m00) - m11);
    q[0] = (r[1] - r[3]) / s;
    q[1] = (r[6] + r[2]) / s;
    q[2] = (r[7] + r[5]) / s;
    q[3] = TH_R(0.25) * s;
  }
  if (q[0] < TH_R(0.0)) {
    q[0] = -q[0];
    q[1] = -q[1];
    q[2] = -q[2];
    q[3] = -q[3];
  }
  th_quat_normalize(q);
}

/* Quaternion of the rotation from frame a to frame b, a^-1 b, with the sign chosen so that
 * eta >= 0: the shorter of the two rotations, so a reference never unwinds. */
static inline void th_quat_between(const th_real a[4], const th_real b[4], th_real out[4]) {
  th_real ac[4];
  th_quat_conj(a, ac);
  th_quat_mul(ac, b, out);
  if (out[0] < TH_R(0.0)) {
    out[0] = -out[0];
    out[1] = -out[1];
    out[2] = -out[2];
    out[3] = -out[3];
  }
}

/* q <- exp(w dt / 2) q for an angular velocity w in the base frame: exact for constant w. */
static inline void th_quat_integrate(th_real q[4], const th_real w[3], th_real dt) {
  const th_real n = th_norm3(w);
  const th_real half = TH_R(0.5) * n * dt;
  th_real d[4];
  th_real out[4];
  const th_real k = (n > TH_R(0.0)) ? (TH_SIN(half) / n) : (TH_R(0.5) * dt);
  d[0] = TH_COS(half);
  d[1] = k * w[0];
  d[2] = k * w[1];
  d[3] = k * w[2];
  th_quat_mul(d, q, out);
  q[0] = out[0];
  q[1] = out[1];
  q[2] = out[2];
  q[3] = out[3];
  th_quat_normalize(q);
}

/* --------------------------------------------------------------- dense solves (n <= 6) */

/* Cholesky factor L (lower, column-major) of a symmetric positive definite a; TH_E_SINGULAR
 * if a pivot is not positive. a and l may not alias. */
static inline int th_cholesky(int n, const th_real* a, th_real* l) {
  int i;
  int j;
  int k;
  for (j = 0; j < n; ++j) {
    th_real d = a[j + (n * j)];
    for (k = 0; k < j; ++k) {
      d -= l[j + (n * k)] * l[j + (n * k)];
    }
    if (!(d > TH_R(0.0))) {
      return (int)TH_E_SINGULAR;
    }
    d = TH_SQRT(d);
    l[j + (n * j)] = d;
    for (i = j + 1; i < n; ++i) {
      th_real s = a[i + (n * j)];
      for (k = 0; k < j; ++k) {
        s -= l[i + (n * k)] * l[j + (n * k)];
      }
      l[i + (n * j)] = s / d;
    }
    for (i = 0; i < j; ++i) {
      l[i + (n * j)] = TH_R(0.0);
    }
  }
  return (int)TH_OK;
}

/* Solves L L^T x = b in place (b becomes x). */
static inline void th_cholesky_solve(int n, const th_real* l, th_real* b) {
  int i;
  int k;
  for (i = 0; i < n; ++i) {
    th_real s = b[i];
    for (k = 0; k < i; ++k) {
      s -= l[i + (n * k)] * b[k];
    }
    b[i] = s / l[i + (n * i)];
  }
  for (i = n - 1; i >= 0; --i) {
    th_real s = b[i];
    for (k = i + 1; k < n; ++k) {
      s -= l[k + (n * i)] * b[k];
    }
    b[i] = s / l[i + (n * i)];
  }
}

/* LU with partial pivoting of a (n x n, column-major, overwritten); TH_E_SINGULAR on a zero pivot. */
static inline int th_lu(int n, th_real* a, int* piv) {
  int i;
  int j;
  int k;
  for (k = 0; k < n; ++k) {
    int p = k;
    th_real best = TH_FABS(a[k + (n * k)]);
    for (i = k + 1; i < n; ++i) {
      if (TH_FABS(a[i + (n * k)]) > best) {
        best = TH_FABS(a[i + (n * k)]);
        p = i;
      }
    }
    piv[k] = p;
    if (!(best > TH_R(0.0))) {
      return (int)TH_E_SINGULAR;
    }
    if (p != k) {
      for (j = 0; j < n; ++j) {
        const th_real t = a[k + (n * j)];
        a[k + (n * j)] = a[p + (n * j)];
        a[p + (n * j)] = t;
      }
    }
    for (i = k + 1; i < n; ++i) {
      const th_real f = a[i + (n * k)] / a[k + (n * k)];
      a[i + (n * k)] = f;
      for (j = k + 1; j < n; ++j) {
        a[i + (n * j)] -= f * a[k + (n * j)];
      }
    }
  }
  return (int)TH_OK;
}

static inline void th_lu_solve(int n, const th_real* lu, const int* piv, th_real* b) {
  int i;
  int k;
  for (k = 0; k < n; ++k) {
    if (piv[k] != k) {
      const th_real t = b[k];
      b[k] = b[piv[k]];
      b[piv[k]] = t;
    }
  }
  for (i = 0; i < n; ++i) {
    for (k = 0; k < i; ++k) {
      b[i] -= lu[i + (n * k)] * b[k];
    }
  }
  for (i = n - 1; i >= 0; --i) {
    for (k = i + 1; k < n; ++k) {
      b[i] -= lu[i + (n * k)] * b[k];
    }
    b[i] /= lu[i + (n * i)];
  }
}

static inline th_real th_norm1(int n, const th_real* a) {
  int i;
  int j;
  th_real best = TH_R(0.0);
  for (j = 0; j < n; ++j) {
    th_real s = TH_R(0.0);
    for (i = 0; i < n; ++i) {
      s += TH_FABS(a[i + (n * j)]);
    }
    if (s > best) {
      best = s;
    }
  }
  return best;
}

/* The inverse of a (n <= 6, column-major) into inv, by one LU and n solves, and the exact
 * reciprocal 1-norm condition number 1 / (||a||_1 ||a^-1||_1): cheap at this size and, unlike an
 * estimate, never optimistic. Returns 0 if a is singular (inv is then not to be used). */
static inline th_real th_inverse_rcond1(int n, const th_real* a, th_real* inv) {
  th_real lu[36];
  int piv[6];
  int i;
  int j;
  for (i = 0; i < (n * n); ++i) {
    lu[i] = a[i];
  }
  if (th_lu(n, lu, piv) != (int)TH_OK) {
    return TH_R(0.0);
  }
  for (j = 0; j < n; ++j) {
    for (i = 0; i < n; ++i) {
      inv[i + (n * j)] = (i == j) ? TH_R(1.0) : TH_R(0.0);
    }
    th_lu_solve(n, lu, piv, &inv[n * j]);
  }
  if (th_all_finite(inv, n * n) == 0) {
    return TH_R(0.0);
  }
  return TH_R(1.0) / (th_norm1(n, a) * th_norm1(n, inv));
}

/* Reciprocal 1-norm condition number of a (n <= 6), as th_inverse_rcond1. */
static inline th_real th_rcond1(int n, const th_real* a) {
  th_real inv[36];
  return th_inverse_rcond1(n, a, inv);
}

#endif
