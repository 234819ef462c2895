/* Every real solution of the direct kinematics (docs/direct_kinematics.md has the derivation).
 *
 * Leg i, with a'_i = R_x(alpha)^T a_i and (cb, sb) = (cos beta, sin beta):
 *   e_i = r^2 + r (p0 + pc cb + ps sb) + (k0 + kc cb + ks sb) = 0,            (1)
 *   p0 = 2 b_z, pc = -2 a'_z, ps = -2 a'_x,
 *   k0 = |a|^2 + |b|^2 - q^2 - 2 a'_y b_y, kc = -2 (a'_x b_x + a'_z b_z), ks = -2 (a'_x b_z - a'_z b_x).
 * With t = tan(beta / 2) each e_i (1 + t^2) = (1 + t^2) r^2 + P_i(t) r + Q_i(t), P_i and Q_i
 * quadratics. For fixed alpha the three have a common root r iff
 *   D(t) = det[1, P_i, Q_i] = 0 (degree 4)   and   R_jk(t) = Res_r(e_j, e_k) = 0 (degree 6),
 * so the resultant Res_t(D, R_jk) vanishes at every solution's alpha. It is a trigonometric
 * polynomial of degree 22 in alpha and contains S_jk(alpha)^2, where S_jk = 0 says that e_j - e_k
 * vanishes identically in r for some beta (a spurious solution); the quotient is the class's
 * polynomial, degree 14 in alpha, 28 in z = e^{i alpha}. It is sampled at NS angles (the
 * division done sample by sample), turned into coefficients by a DFT (the coefficients above 14
 * must vanish: the solve's own check), and its 28 roots found by Aberth-Ehrlich iterations.
 * Roots near |z| = 1 are real alphas; each gives beta from D(t) = 0 and r from e_j - e_k,
 * and Newton's method on the leg lengths themselves polishes the candidate (and rejects it
 * when it is not a solution). */
#include <math.h>
#include <stddef.h>

#include "th_dk.h"
#include "th_model.h"

#define NS 32          /* samples of alpha: at least 2 * 14 + 1, two more to check the tail */
#define DEG 14         /* trigonometric degree of the class's polynomial */
#define NZ (2 * DEG)   /* its degree in z = e^{i alpha} */
#define NSYL 10        /* Sylvester matrix of D (degree 4) and R_jk (degree 6) */
#define CIRCLE_TOL 2e-2  /* |log|z|| below this: an alpha worth back-substituting */
#define BETA_TOL 2e-2    /* imaginary part of beta below this: a beta worth polishing */
#define CANDIDATE_TOL 1e-2 /* relative residual of (1) at a candidate worth polishing: two real roots in
                            * alpha close together leave each one off by ~1e-4, and 1e-3 then
                            * missed solutions (found at small r) */
#define TAIL_TOL 1e-6
#define DEGENERATE_TOL 1e-6 /* S_jk at most this fraction of its scale at every sample: zero to rounding */
#define NEWTON_MAX 60
#define ABERTH_MAX 200
#define ABERTH_TOL 1e-8
#define PI 3.14159265358979323846
#define LANES 4        /* roots per block of the Newton ratios: a vector register's worth */

/* The phases of th_dk_solve and the helpers with large arrays each keep a frame of their own,
 * so that no two phases' arrays are on the stack at once: under 4 KB of stack on a Cortex-M4F
 * (docs/embedding.md, "Stack"). The numbers do not depend on it. */
#if defined(__GNUC__)
#define DK_NOINLINE __attribute__((noinline))
#else
#define DK_NOINLINE
#endif

typedef struct {
  double re;
  double im;
} cx;

static cx cx_of(double re, double im) {
  cx z;
  z.re = re;
  z.im = im;
  return z;
}
static cx cx_add(cx a, cx b) { return cx_of(a.re + b.re, a.im + b.im); }
static cx cx_sub(cx a, cx b) { return cx_of(a.re - b.re, a.im - b.im); }
static cx cx_mul(cx a, cx b) { return cx_of((a.re * b.re) - (a.im * b.im), (a.re * b.im) + (a.im * b.re)); }
/* a / b as a conj(b) / |b|^2: the magnitudes here stay far from overflow (the polynomials are
 * evaluated in 1/z outside the unit circle). */
static cx cx_div(cx a, cx b) {
  const double d = (b.re * b.re) + (b.im * b.im);
  return cx_of(((a.re * b.re) + (a.im * b.im)) / d, ((a.im * b.re) - (a.re * b.im)) / d);
}
static double cx_abs(cx a) { return sqrt((a.re * a.re) + (a.im * a.im)); }

typedef struct {
  /* k_i = |a_i|^2 + |b_i|^2 - q_i^2 */
  double a[3][3];
  double b[3][3];
  double k[3];
  double q[3];
} problem;

/* (p0, pc, ps, k0, kc, ks) of (1) for each leg at (cos alpha, sin alpha). */
static void leg_coeffs(const problem* pr, double ca, double sa, double c[3][6]) {
  int i;
  for (i = 0; i < 3; ++i) {
    const double* a = pr->a[i];
    const double* b = pr->b[i];
    const double apy = (ca * a[1]) + (sa * a[2]);
    const double apz = (-sa * a[1]) + (ca * a[2]);
    c[i][0] = 2.0 * b[2];
    c[i][1] = -2.0 * apz;
    c[i][2] = -2.0 * a[0];
    c[i][3] = pr->k[i] - (2.0 * apy * b[1]);
    c[i][4] = -2.0 * ((a[0] * b[0]) + (apz * b[2]));
    c[i][5] = -2.0 * ((a[0] * b[2]) - (apz * b[0]));
  }
}

/* (c0 + cc cos(beta0 + th) + cs sin(beta0 + th)) (1 + t^2), t = tan(th / 2), ascending in t. */
static void half_angle(double c0, double cc, double cs, double cb0, double sb0, double out[3]) {
  const double c = (cc * cb0) + (cs * sb0);
  const double s = (cs * cb0) - (cc * sb0);
  out[0] = c0 + c;
  out[1] = 2.0 * s;
  out[2] = c0 - c;
}

/* out (degree 4) = x y - u v for quadratics. */
static void quad_cross(const double x[3], const double y[3], const double u[3], const double v[3], double out[5]) {
  int i;
  int j;
  for (i = 0; i < 5; ++i) {
    out[i] = 0.0;
  }
  for (i = 0; i < 3; ++i) {
    for (j = 0; j < 3; ++j) {
      out[i + j] += (x[i] * y[j]) - (u[i] * v[j]);
    }
  }
}

/* D(t) and (unless rjk is NULL) R_jk(t) at alpha, with beta = beta0 + 2 atan t. */
static void beta_polys(double c[3][6], int j, int k, double cb0, double sb0, double d[5], double rjk[7]) {
  double p[3][3];
  double q[3][3];
  double m[5];
  double dq[3];
  double dp[3];
  double x[5];
  int i;
  int l;
  for (i = 0; i < 3; ++i) {
    half_angle(c[i][0], c[i][1], c[i][2], cb0, sb0, p[i]);
    half_angle(c[i][3], c[i][4], c[i][5], cb0, sb0, q[i]);
  }
  /* det[1, P_i, Q_i], expanded along the column of ones */
  quad_cross(p[1], q[2], p[2], q[1], d);
  quad_cross(p[0], q[2], p[2], q[0], m);
  for (i = 0; i < 5; ++i) {
    d[i] -= m[i];
  }
  quad_cross(p[0], q[1], p[1], q[0], m);
  for (i = 0; i < 5; ++i) {
    d[i] += m[i];
  }
  if (rjk == NULL) {
    return;
  }
  /* Res_r of two monic-in-r quadratics (times (1 + t^2)^3): (Q_j - Q_k)^2 (1 + t^2) + (P_j - P_k)(P_j Q_k - P_k Q_j) */
  for (i = 0; i < 3; ++i) {
    dq[i] = q[j][i] - q[k][i];
    dp[i] = p[j][i] - p[k][i];
  }
  quad_cross(p[j], q[k], p[k], q[j], x);
  for (i = 0; i < 7; ++i) {
    rjk[i] = 0.0;
  }
  for (i = 0; i < 3; ++i) {
    for (l = 0; l < 3; ++l) {
      const double sq = dq[i] * dq[l];
      rjk[i + l] += sq;
      rjk[i + l + 2] += sq;
    }
  }
  for (i = 0; i < 3; ++i) {
    for (l = 0; l < 5; ++l) {
      rjk[i + l] += dp[i] * x[l];
    }
  }
}

/* Determinant by Gaussian elimination with partial pivoting (destroys m). */
static double det_lu(double m[NSYL][NSYL]) {
  double det = 1.0;
  double inv;
  int i;
  int j;
  int k;
  for (k = 0; k < NSYL; ++k) {
    int piv = k;
    for (i = k + 1; i < NSYL; ++i) {
      if (fabs(m[i][k]) > fabs(m[piv][k])) {
        piv = i;
      }
    }
    if (m[piv][k] == 0.0) {
      return 0.0;
    }
    if (piv != k) {
      for (j = 0; j < NSYL; ++j) {
        const double t = m[k][j];
        m[k][j] = m[piv][j];
        m[piv][j] = t;
      }
      det = -det;
    }
    det *= m[k][k];
    inv = 1.0 / m[k][k];
    for (i = k + 1; i < NSYL; ++i) {
      const double f = m[i][k] * inv;
      if (f != 0.0) {
        for (j = k + 1; j < NSYL; ++j) {
          m[i][j] -= f * m[k][j];
        }
      }
    }
  }
  return det;
}

/* Res_t(D, R_jk) from the Sylvester matrix, formal degrees 4 and 6 (a common root at t = inf,
 * beta = pi, counts). */
static DK_NOINLINE double resultant(const double d[5], const double rjk[7]) {
  double m[NSYL][NSYL];
  int i;
  int j;
  for (i = 0; i < NSYL; ++i) {
    for (j = 0; j < NSYL; ++j) {
      m[i][j] = 0.0;
    }
  }
  for (i = 0; i < 6; ++i) {
    for (j = 0; j < 5; ++j) {
      m[i][i + j] = d[4 - j];
    }
  }
  for (i = 0; i < 4; ++i) {
    for (j = 0; j < 7; ++j) {
      m[6 + i][i + j] = rjk[6 - j];
    }
  }
  return det_lu(m);
}

/* S_jk(alpha): e_j - e_k = L1 r + L2 with L1, L2 linear in (cos beta, sin beta, 1) vanishes
 * for some beta iff the two lines meet on the unit circle. */
static double spurious(double c[3][6], int j, int k) {
  const double w1 = c[j][0] - c[k][0];
  const double u1 = c[j][1] - c[k][1];
  const double v1 = c[j][2] - c[k][2];
  const double w2 = c[j][3] - c[k][3];
  const double u2 = c[j][4] - c[k][4];
  const double v2 = c[j][5] - c[k][5];
  const double x = (v1 * w2) - (v2 * w1);
  const double y = (w1 * u2) - (w2 * u1);
  const double z = (u1 * v2) - (u2 * v1);
  return ((x * x) + (y * y)) - (z * z);
}

/* The scale of S_jk, |l1|^2 |l2|^2 with l1 = (w1, u1, v1), l2 = (w2, u2, v2) the lines' coefficients:
 * |S_jk| <= |l1 x l2|^2 <= |l1|^2 |l2|^2, and S_jk / scale is independent of the lengths' units. */
static double spurious_scale(double c[3][6], int j, int k) {
  double n1 = 0.0;
  double n2 = 0.0;
  int m;
  for (m = 0; m < 3; ++m) {
    n1 += (c[j][m] - c[k][m]) * (c[j][m] - c[k][m]);
    n2 += (c[j][m + 3] - c[k][m + 3]) * (c[j][m + 3] - c[k][m + 3]);
  }
  return n1 * n2;
}

static const int PAIRS[3][2] = {{0, 1}, {0, 2}, {1, 2}};

/* Each leg pair's score for the samples at phase off: min |S| / max |S| over the samples (the
 * division by S^2 amplifies the resultant's rounding where |S| is small). A pair whose S is zero
 * to rounding at every sample scores 0, i.e. is never used: there Res_t(D, R_jk) and S^2 are both
 * rounding noise, and their quotient is noise too, though a nearly constant S scores 1. That
 * happens where the pair's equations coincide along a whole curve of alpha: on a robot
 * symmetric in legs j and k, with their lengths equal (S = 0 exactly) or one ulp apart (S
 * ~1e-31 of its scale, on the plane beta = 0 of the shipped model). The threshold: on that
 * model the quotient's tail grows like 2e-16 / sqrt(max |S| / scale), so at DEGENERATE_TOL the
 * pair would still do (tail ~2e-13), and the other pairs do better. */
static DK_NOINLINE void score_pairs(const problem* pr, double off, double score[3]) {
  double c[3][6];
  double lo[3] = {INFINITY, INFINITY, INFINITY};
  double hi[3] = {0.0, 0.0, 0.0};
  double scale[3] = {0.0, 0.0, 0.0};
  int i;
  int k;
  for (i = 0; i < NS; ++i) {
    const double al = off + (((2.0 * PI) * (double)i) / (double)NS);
    leg_coeffs(pr, cos(al), sin(al), c);
    for (k = 0; k < 3; ++k) {
      const double s = fabs(spurious(c, PAIRS[k][0], PAIRS[k][1]));
      lo[k] = fmin(lo[k], s);
      hi[k] = fmax(hi[k], s);
      scale[k] = fmax(scale[k], spurious_scale(c, PAIRS[k][0], PAIRS[k][1]));
    }
  }
  for (k = 0; k < 3; ++k) {
    score[k] = (hi[k] > (DEGENERATE_TOL * scale[k])) ? (lo[k] / hi[k]) : 0.0;
  }
}

/* Samples Res_t(D, R_jk) / S_jk^2 of the pair at NS angles from offset into v, their DFT
 * F_k = (1/NS) sum_i v_i e^{-i k alpha_i}, k = 0..DEG + 2, into f (F_{-k} = conj(F_k)) and S's
 * (k = 0..4) into g. Returns the tail max(|F_15|, |F_16|) / max_{k<=14} |F_k|, the largest of
 * those in *fmax_all; INFINITY if the samples are not finite or all zero. */
static DK_NOINLINE double sample_quotient(const problem* pr, int pair, double offset, double v[NS], cx f[DEG + 3],
                                          cx g[5], double* fmax_all) {
  double c[3][6];
  double tail = 0.0;
  int i;
  int k;
  for (k = 0; k <= (DEG + 2); ++k) {
    f[k] = cx_of(0.0, 0.0);
  }
  for (k = 0; k <= 4; ++k) {
    g[k] = cx_of(0.0, 0.0);
  }
  for (i = 0; i < NS; ++i) {
    const double al = offset + (((2.0 * PI) * (double)i) / (double)NS);
    const double ca = cos(al);
    const double sa = sin(al);
    double d[5];
    double rjk[7];
    double s;
    cx w = cx_of(1.0, 0.0);
    leg_coeffs(pr, ca, sa, c);
    beta_polys(c, PAIRS[pair][0], PAIRS[pair][1], 1.0, 0.0, d, rjk);
    s = spurious(c, PAIRS[pair][0], PAIRS[pair][1]);
    v[i] = (resultant(d, rjk) / (s * s)) / (double)NS;
    for (k = 0; k <= (DEG + 2); ++k) {
      f[k].re += v[i] * w.re;
      f[k].im += v[i] * w.im;
      if (k <= 4) { /* S's own coefficients (degree 4), for the roots of S */
        g[k].re += (s / (double)NS) * w.re;
        g[k].im += (s / (double)NS) * w.im;
      }
      w = cx_mul(w, cx_of(ca, -sa));
    }
  }
  *fmax_all = 0.0;
  for (k = 0; k <= (DEG + 2); ++k) {
    if (k <= DEG) {
      *fmax_all = fmax(*fmax_all, cx_abs(f[k]));
    } else {
      tail = fmax(tail, cx_abs(f[k]));
    }
  }
  if (!(*fmax_all > 0.0) || (isfinite(*fmax_all) == 0)) {
    return INFINITY;
  }
  return tail / *fmax_all;
}

/* p(z) / p'(z) for the m <= LANES roots z[0..m-1] at once, the roots in the inner loop so that
 * the compiler can run their Horner recurrences in one vector register. A root inside the unit
 * circle runs Horner in z on c[n], c[n-1], ...; one outside runs it in 1/z on c[0], c[1], ... */
static DK_NOINLINE void newton_ratios(const cx* c, int n, const cx* z, int m, cx* ratio) {
  double ur[LANES];
  double ui[LANES];
  double pr[LANES];
  double pi[LANES];
  double dr[LANES];
  double di[LANES];
  unsigned char in[LANES];
  int i;
  int k;
  for (i = 0; i < m; ++i) {
    const double m2 = (z[i].re * z[i].re) + (z[i].im * z[i].im);
    in[i] = (unsigned char)((m2 <= 1.0) ? 1U : 0U);
    ur[i] = (in[i] != 0U) ? z[i].re : (z[i].re / m2);
    ui[i] = (in[i] != 0U) ? z[i].im : (-z[i].im / m2);
    pr[i] = (in[i] != 0U) ? c[n].re : c[0].re;
    pi[i] = (in[i] != 0U) ? c[n].im : c[0].im;
    dr[i] = 0.0;
    di[i] = 0.0;
  }
  for (k = 1; k <= n; ++k) {
    const double fr = c[n - k].re;
    const double fi = c[n - k].im;
    const double br = c[k].re;
    const double bi = c[k].im;
    for (i = 0; i < m; ++i) {
      const double ar = (in[i] != 0U) ? fr : br;
      const double ai = (in[i] != 0U) ? fi : bi;
      const double ndr = ((dr[i] * ur[i]) - (di[i] * ui[i])) + pr[i];
      const double ndi = (dr[i] * ui[i]) + (di[i] * ur[i]) + pi[i];
      const double npr = ((pr[i] * ur[i]) - (pi[i] * ui[i])) + ar;
      const double npi = (pr[i] * ui[i]) + (pi[i] * ur[i]) + ai;
      dr[i] = ndr;
      di[i] = ndi;
      pr[i] = npr;
      pi[i] = npi;
    }
  }
  for (i = 0; i < m; ++i) {
    const cx p = cx_of(pr[i], pi[i]);
    const cx d = cx_of(dr[i], di[i]);
    if (in[i] != 0U) {
      ratio[i] = cx_div(p, d);
    } else { /* p(z) = z^n pr(w): p / p' = z / (n - w pr'(w) / pr(w)) */
      ratio[i] = cx_div(z[i], cx_sub(cx_of((double)n, 0.0), cx_div(cx_mul(cx_of(ur[i], ui[i]), d), p)));
    }
  }
}

/* Bini's starting points: for each edge of the upper convex hull of (i, log|c_i|), as many
 * points as the edge is long on the circle of radius (|c_lo| / |c_hi|)^(1/length), where that
 * many roots' moduli cluster. */
static DK_NOINLINE void aberth_start(const cx* c, int n, cx* z, double phase) {
  unsigned char hull[NZ + 1];
  int h = 0;
  int i;
  int e;
  int m = 0;
  double lg[NZ + 1];
  for (i = 0; i <= n; ++i) {
    const double a = cx_abs(c[i]);
    lg[i] = log(fmax(a, 1e-300)); /* a zero coefficient: a tiny circle, not a point */
  }
  for (i = 0; i <= n; ++i) {
    while (h >= 2) {
      const int p = (int)hull[h - 2];
      const int q = (int)hull[h - 1];
      /* drop q unless it lies strictly above the chord p-i */
      if (((lg[q] - lg[p]) * ((double)i - (double)p)) <= ((lg[i] - lg[p]) * ((double)q - (double)p))) {
        --h;
      } else {
        break;
      }
    }
    hull[h] = (unsigned char)i;
    ++h;
  }
  for (e = 0; (e + 1) < h; ++e) {
    const int lo = (int)hull[e];
    const int hi = (int)hull[e + 1];
    const int len = hi - lo;
    const double rad = exp((lg[lo] - lg[hi]) / (double)len);
    int j;
    for (j = 0; j < len; ++j) {
      const double ang = ((((2.0 * PI) * (double)j) / (double)len) + (((2.0 * PI) * (double)e) / (double)n)) + phase;
      z[m] = cx_of(rad * cos(ang), rad * sin(ang));
      ++m;
    }
  }
}

/* Every root of sum c[i] z^i (c[0], c[n] != 0) by Aberth-Ehrlich, Gauss-Seidel style; returns
 * the iterations used (ABERTH_MAX + 1 if some root did not settle). Only roots near the unit
 * circle matter, so one far from it stops at a relative step of 1e-4: the others' iterations
 * still converge to their roots, the far root's position only sets how fast. */
static int aberth(const cx* c, int n, cx* z, double phase, const double* hints, int n_hints) {
  unsigned char done[NZ];
  int it;
  int i;
  int j;
  int left = n;
  cx ratio[LANES];
  if (n > 4) {
    unsigned char used[NZ];
    int h;
    aberth_start(c, n, z, phase);
    /* Known real roots (sign changes of the samples) replace the start points nearest the
     * unit circle: those converge in a few iterations instead of wandering there. */
    for (i = 0; i < n; ++i) {
      used[i] = 0U;
    }
    for (h = 0; (h < n_hints) && (h < n); ++h) {
      int best = -1;
      for (i = 0; i < n; ++i) {
        if ((used[i] == 0U) && ((best < 0) || (fabs(log(cx_abs(z[i]))) < fabs(log(cx_abs(z[best])))))) {
          best = i;
        }
      }
      z[best] = cx_of(cos(hints[h]), sin(hints[h]));
      used[best] = 1U;
    }
  } else {
    /* a quartic or less: one circle, of the roots' geometric mean modulus */
    const double rad = pow(fmax(cx_abs(c[0]), 1e-300) / cx_abs(c[n]), 1.0 / (double)n);
    for (i = 0; i < n; ++i) {
      const double ang = (((2.0 * PI) * (double)i) / (double)n) + phase;
      z[i] = cx_of(rad * cos(ang), rad * sin(ang));
    }
  }
  for (i = 0; i < n; ++i) {
    done[i] = 0U;
  }
  for (it = 1; (it <= ABERTH_MAX) && (left > 0); ++it) {
    for (i = 0; i < n; ++i) {
      cx sum = cx_of(0.0, 0.0);
      cx step;
      double mag;
      /* The Newton ratios of a block of LANES roots at once, before the first of them moves:
       * each depends on its own root only, which no update before its own changes, so they are
       * the ratios at the start of the sweep; the updates stay Gauss-Seidel. */
      if ((i % LANES) == 0) {
        int lanes = LANES;
        if ((n - i) < LANES) {
          lanes = n - i;
        }
        newton_ratios(c, n, &z[i], lanes, ratio);
      }
      if (done[i] != 0U) {
        continue;
      }
      {
        /* sum of 1 / (z_i - z_j), j != i: one division each, no branch, four lanes that the
         * compiler can pack */
        double sr[4] = {0.0, 0.0, 0.0, 0.0};
        double si[4] = {0.0, 0.0, 0.0, 0.0};
        for (j = 0; (j + 4) <= n; j += 4) {
          int l;
          for (l = 0; l < 4; ++l) {
            const double dr = z[i].re - z[j + l].re;
            const double di = z[i].im - z[j + l].im;
            const double inv = ((j + l) == i) ? 0.0 : (1.0 / (((dr * dr) + (di * di)) + (((j + l) == i) ? 1.0 : 0.0)));
            sr[l] += dr * inv;
            si[l] -= di * inv;
          }
        }
        for (; j < n; ++j) {
          const double dr = z[i].re - z[j].re;
          const double di = z[i].im - z[j].im;
          const double inv = (j == i) ? 0.0 : (1.0 / (((dr * dr) + (di * di)) + ((j == i) ? 1.0 : 0.0)));
          sr[0] += dr * inv;
          si[0] -= di * inv;
        }
        sum = cx_of((sr[0] + sr[1]) + (sr[2] + sr[3]), (si[0] + si[1]) + (si[2] + si[3]));
      }
      step = cx_div(ratio[i % LANES], cx_sub(cx_of(1.0, 0.0), cx_mul(ratio[i % LANES], sum)));
      if ((isfinite(step.re) == 0) || (isfinite(step.im) == 0)) {
        done[i] = 1U;
        --left;
        continue;
      }
      z[i] = cx_sub(z[i], step);
      /* The convergence is cubic, so a step this small leaves an error far below it; the
       * Newton polish on the leg equations, quadratic from there, gives the last digits. */
      mag = cx_abs(z[i]);
      if ((cx_abs(step) <= (ABERTH_TOL * (1.0 + mag))) ||
          ((cx_abs(step) <= (1e-4 * mag)) && (fabs(log(mag)) > (10.0 * CIRCLE_TOL)))) {
        done[i] = 1U;
        --left;
      }
    }
  }
  if (left > 0) {
    it = ABERTH_MAX + 2; /* some root did not settle: report ABERTH_MAX + 1 */
  }
  return it - 1;
}

static double wrap(double a) {
  double w = remainder(a, 2.0 * PI);
  if (w <= -PI) {
    w += 2.0 * PI;
  }
  return w;
}

/* Leg residuals e = k(x) - q and, if jac, the rows of J_p^-1 = dk/dx_p. */
static void legs(const problem* pr, const double x[3], double e[3], double jac[3][3]) {
  const double ca = cos(x[0]);
  const double sa = sin(x[0]);
  const double cb = cos(x[1]);
  const double sb = sin(x[1]);
  /* R_p = R_x(alpha) R_y(beta) and its partial derivatives, row-major */
  const double rp[3][3] = {{cb, 0.0, sb}, {sa * sb, ca, -sa * cb}, {-ca * sb, sa, ca * cb}};
  const double ra[3][3] = {{0.0, 0.0, 0.0}, {ca * sb, -sa, -ca * cb}, {sa * sb, ca, -sa * cb}};
  const double rb[3][3] = {{-sb, 0.0, cb}, {sa * cb, 0.0, sa * sb}, {-ca * cb, 0.0, -ca * sb}};
  int i;
  int m;
  for (i = 0; i < 3; ++i) {
    const double v[3] = {pr->b[i][0], pr->b[i][1], pr->b[i][2] + x[2]};
    double l[3];
    double len;
    for (m = 0; m < 3; ++m) {
      l[m] = ((rp[m][0] * v[0]) + (rp[m][1] * v[1]) + (rp[m][2] * v[2])) - pr->a[i][m];
    }
    len = sqrt((l[0] * l[0]) + (l[1] * l[1]) + (l[2] * l[2]));
    e[i] = len - pr->q[i];
    if (jac != NULL) {
      double ua = 0.0;
      double ub = 0.0;
      double ur = 0.0;
      for (m = 0; m < 3; ++m) {
        ua += l[m] * ((ra[m][0] * v[0]) + (ra[m][1] * v[1]) + (ra[m][2] * v[2]));
        ub += l[m] * ((rb[m][0] * v[0]) + (rb[m][1] * v[1]) + (rb[m][2] * v[2]));
        ur += l[m] * rp[m][2];
      }
      jac[i][0] = ua / len;
      jac[i][1] = ub / len;
      jac[i][2] = ur / len;
    }
  }
}

static double max_abs3(const double v[3]) { return fmax(fabs(v[0]), fmax(fabs(v[1]), fabs(v[2]))); }

/* Solves J dx = e (3x3, partial pivoting); 0 if J is singular to working precision. */
static int solve3(double j[3][3], double e[3], double dx[3]) {
  int k;
  int i;
  int m;
  for (k = 0; k < 3; ++k) {
    int piv = k;
    for (i = k + 1; i < 3; ++i) {
      if (fabs(j[i][k]) > fabs(j[piv][k])) {
        piv = i;
      }
    }
    if (!(fabs(j[piv][k]) > 0.0)) {
      return 0;
    }
    if (piv != k) {
      double t;
      for (m = 0; m < 3; ++m) {
        t = j[k][m];
        j[k][m] = j[piv][m];
        j[piv][m] = t;
      }
      t = e[k];
      e[k] = e[piv];
      e[piv] = t;
    }
    for (i = k + 1; i < 3; ++i) {
      const double f = j[i][k] / j[k][k];
      for (m = k; m < 3; ++m) {
        j[i][m] -= f * j[k][m];
      }
      e[i] -= f * e[k];
    }
  }
  for (k = 2; k >= 0; --k) {
    double s = e[k];
    for (m = k + 1; m < 3; ++m) {
      s -= j[k][m] * dx[m];
    }
    dx[k] = s / j[k][k];
  }
  return 1;
}

/* Newton's method on k(x) = q from x; 1 if it converged to a residual within TH_DK_RESIDUAL_TOL.
 * Steps are capped so that a candidate that is no solution cannot run off. */
static int polish(const problem* pr, double x[3], double* residual) {
  double e[3];
  double jac[3][3];
  double dx[3];
  int it;
  int m;
  for (it = 0; it < NEWTON_MAX; ++it) {
    double step;
    double scale;
    legs(pr, x, e, jac);
    if ((it == 12) && (max_abs3(e) > 1e-6)) { /* a true solution's candidate is far closer by now, even
                                               * near the singular set where convergence is linear */
      return 0;
    }
    if (solve3(jac, e, dx) == 0) {
      return 0;
    }
    step = max_abs3(dx);
    if (isfinite(step) == 0) {
      return 0;
    }
    if (step > 0.5) {
      scale = 0.5 / step;
    } else {
      scale = 1.0;
    }
    for (m = 0; m < 3; ++m) {
      x[m] -= scale * dx[m];
    }
    /* Quadratic convergence: after a step this small the error is at rounding level. */
    if (step <= (1e-12 * (1.0 + max_abs3(x)))) {
      break;
    }
  }
  legs(pr, x, e, NULL);
  *residual = max_abs3(e);
  x[0] = wrap(x[0]);
  x[1] = wrap(x[1]);
  return (*residual <= TH_DK_RESIDUAL_TOL) ? 1 : 0;
}

typedef struct {
  double x[TH_DK_MAX_SOLUTIONS][3];
  int n;
  int overflow;
  double max_residual;
} solution_set;

static void add_solution(solution_set* set, const double x[3], double residual) {
  int k;
  for (k = 0; k < set->n; ++k) {
    if ((fabs(wrap(x[0] - set->x[k][0])) < TH_DK_SAME_TOL) && (fabs(wrap(x[1] - set->x[k][1])) < TH_DK_SAME_TOL) &&
        (fabs(x[2] - set->x[k][2]) < TH_DK_SAME_TOL)) {
      return;
  }
    }
  if (set->n == TH_DK_MAX_SOLUTIONS) {
    set->overflow = 1;
    return;
  }
  set->x[set->n][0] = x[0];
  set->x[set->n][1] = x[1];
  set->x[set->n][2] = x[2];
  set->max_residual = fmax(set->max_residual, residual);
  set->n++;
}

/* Every beta (and r) for one alpha, each polished. */
static int back_substitute(const problem* pr, double alpha, solution_set* set) {
  static const double QUARTER_TURNS[4][2] = {{1.0, 0.0}, {0.0, 1.0}, {-1.0, 0.0}, {0.0, -1.0}}; /* (cos, sin) */
  double c[3][6];
  double d[5];
  double best = -1.0;
  double cb0 = 1.0;
  double sb0 = 0.0;
  cx dc[5];
  cx t[4];
  int i;
  int k;
  int tried = 0;
  leg_coeffs(pr, cos(alpha), sin(alpha), c);
  /* beta0 among four quarter turns, the first that keeps D's leading coefficient at least a
   * tenth of its largest (else the one that keeps it largest): no root of D(t) near t = inf,
   * where beta0 + pi would be lost. */
  for (k = 0; k < 4; ++k) {
    double mx = 0.0;
    if (!(best < 0.1)) {
      break;
    }
    beta_polys(c, 0, 1, QUARTER_TURNS[k][0], QUARTER_TURNS[k][1], d, NULL);
    for (i = 0; i < 5; ++i) {
      mx = fmax(mx, fabs(d[i]));
    }
    if ((mx > 0.0) && ((fabs(d[4]) / mx) > best)) {
      best = fabs(d[4]) / mx;
      cb0 = QUARTER_TURNS[k][0];
      sb0 = QUARTER_TURNS[k][1];
      for (i = 0; i < 5; ++i) {
        dc[i] = cx_of(d[i], 0.0);
      }
    }
  }
  if (!(best > 0.0)) {
    return 0;
  }
  (void)aberth(dc, 4, t, 0.3, NULL, 0);
  for (k = 0; k < 4; ++k) {
    const double tr = t[k].re;
    const double mag = (1.0 + (tr * tr)) + (t[k].im * t[k].im);
    double beta;
    double cb;
    double sb;
    double x[3];
    double residual;
    double r;
    double scale;
    double rs[2];
    int j;
    int m;
    int n_r;
    if (!(((2.0 * fabs(t[k].im)) / mag) < BETA_TOL)) {
      continue;
    }
    beta = atan2(sb0, cb0) + (2.0 * atan(tr));
    cb = cos(beta);
    sb = sin(beta);
    /* r: both roots of leg 1's quadratic (1), one of which is the solution's if (alpha, beta)
     * is; the other two legs' equations pick it. (The difference of two legs' equations,
     * linear in r, would do it in one, but not where the legs' equations coincide: on the
     * spurious set S = 0, which a symmetric robot's home pose with equal legs lies on.) */
    scale = fmax(pr->q[0] * pr->q[0], fmax(pr->q[1] * pr->q[1], pr->q[2] * pr->q[2]));
    n_r = 0;
    {
      const double a0 = c[0][0] + (c[0][1] * cb) + (c[0][2] * sb);
      const double b0 = c[0][3] + (c[0][4] * cb) + (c[0][5] * sb);
      const double disc = (a0 * a0) - (4.0 * b0);
      if (disc >= (-CANDIDATE_TOL * scale)) {
        /* the larger root without cancellation, the other from the product b0 */
        const double big = -(a0 + copysign(sqrt(fmax(disc, 0.0)), a0)) / 2.0;
        rs[n_r] = big;
        ++n_r;
        if (big != 0.0) {
          rs[n_r] = b0 / big;
          ++n_r;
        }
      }
    }
    for (m = 0; m < n_r; ++m) {
      /* Worth polishing only if the three equations (1) nearly hold: D(t) = 0 has two roots
       * that are no solution for every one that is. */
      double worst = 0.0;
      r = rs[m];
      for (j = 0; j < 3; ++j) {
        const double ej = ((r * r) + (r * (c[j][0] + (c[j][1] * cb) + (c[j][2] * sb)))) +
                          (c[j][3] + (c[j][4] * cb) + (c[j][5] * sb));
        worst = fmax(worst, fabs(ej));
      }
      if (!(worst <= (CANDIDATE_TOL * scale))) {
        continue;
      }
      x[0] = alpha;
      x[1] = beta;
      x[2] = r;
      ++tried;
      if (polish(pr, x, &residual) != 0) {
        add_solution(set, x, residual);
      }
    }
  }
  return tried;
}

static int geometry(problem* pr, const double q_p[3]) {
  static const double base[3][3] = TM_MACRO(BASE_JOINTS_DOUBLE_INIT);
  static const double plat[3][3] = TM_MACRO(PLATFORM_JOINTS_DOUBLE_INIT);
  int i;
  int m;
  for (i = 0; i < 3; ++i) {
    double aa = 0.0;
    double bb = 0.0;
    for (m = 0; m < 3; ++m) {
      pr->a[i][m] = base[i][m];
      pr->b[i][m] = plat[i][m];
      aa += base[i][m] * base[i][m];
      bb += plat[i][m] * plat[i][m];
    }
    if (q_p != NULL) {
      pr->q[i] = q_p[i];
      pr->k[i] = (aa + bb) - (q_p[i] * q_p[i]);
    }
  }
  return 0;
}

th_status th_dk_leg_lengths(const double x_p[3], double q_p[3]) {
  problem pr;
  double e[3];
  int i;
  if ((x_p == NULL) || (q_p == NULL)) {
    return TH_E_NULL;
  }
  for (i = 0; i < 3; ++i) {
    if (isfinite(x_p[i]) == 0) {
      return TH_E_NONFINITE;
    }
  }
  (void)geometry(&pr, NULL);
  for (i = 0; i < 3; ++i) {
    pr.q[i] = 0.0;
  }
  legs(&pr, x_p, e, NULL);
  for (i = 0; i < 3; ++i) {
    q_p[i] = e[i];
  }
  return TH_OK;
}

/* Within every limit that constrains x_p: leg lengths, r and the passive joints' swings (which
 * tell the turned-over assembly modes from the one the robot is built in). The swings are
 * judged in th_real, through the generated N_passive_cosines: in a float build a solution
 * within about 1e-7 of a passive limit may be judged either way. */
static int within(const double x[3], const double q_p[3]) {
  static const double lim[4] = TM_MACRO(LIMITS_DOUBLE_INIT);
  const double slack = (double)TH_LIMIT_SLACK;
  int i;
  for (i = 0; i < 3; ++i) {
    if (!((q_p[i] >= (lim[0] - slack)) && (q_p[i] <= (lim[1] + slack)))) {
      return 0;
    }
  }
  if (!((x[2] >= (lim[2] - slack)) && (x[2] <= (lim[3] + slack)))) {
    return 0;
  }
#if TH_HAS_PASSIVE_LIMITS
  {
    const th_real xp[3] = {(th_real)x[0], (th_real)x[1], (th_real)x[2]};
    if (th_m_check_passive(xp) != TH_OK) {
      return 0;
    }
  }
#endif
  return 1;
}

static int before(const double a[3], int wa, const double b[3], int wb) {
  int m;
  if (wa != wb) {
    return (wa > wb) ? 1 : 0;
  }
  for (m = 0; m < 3; ++m) {
    if (a[m] != b[m]) {
      return (a[m] < b[m]) ? 1 : 0;
    }
  }
  return 0;
}

/* What alpha_roots says of its sampling, for th_dk_info. */
typedef struct {
  int pair;
  int deg;
  int iterations;
  double tail;
} sampling;

/* The alphas of the real roots of the class's polynomial (those near the unit circle, in the
 * order of the roots) into alphas, S's coefficients into g; the count, -1 if no usable
 * (phase, pair) passed the check.
 *
 * The pair of legs and the samples' phase that keep |S| away from zero at every sample: the
 * division by S^2 is exact for the polynomials, not for the rounding in the resultant. The
 * first phase that keeps min |S| / max |S| above 1e-2 (it costs at most a factor 1e4 in
 * the quotient's rounding error) will do. Should the sampled polynomial still fail its own
 * check (the tail), the next best untried (phase, pair) is sampled, scoring further phases as
 * the rule above needs them: the check failing for one choice says nothing of the others,
 * and TH_E_DIVERGED is left for when every usable one fails. */
static DK_NOINLINE int alpha_roots(const problem* pr, double alphas[NZ], cx g[5], sampling* smp) {
  double v[NS];
  double score[4][3];
  double offset = 0.0;
  double fmax_all = 0.0;
  double tail = 0.0;
  /* coef: first the DFT F_0..F_{DEG+2}, then the polynomial made of it */
  cx coef[NZ + 1];
  cx z[NZ];
  unsigned char tried[4][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  int i;
  int j;
  int k;
  int pair = 0;
  int deg;
  int n_scored = 0;
  int n_alpha = 0;
  for (;;) {
    double best = 0.0; /* the best untried score; a pair scoring 0 is unusable */
    int jb = -1;
    int kb = 0;
    for (j = 0; j < 4; ++j) {
      if (j == n_scored) {
        if (best >= 1e-2) {
          break;
        }
        score_pairs(pr, 0.1234 + (((double)j * ((2.0 * PI) / (double)NS)) / 4.0), score[j]);
        ++n_scored;
      }
      for (k = 0; k < 3; ++k) {
        if ((tried[j][k] == 0U) && (score[j][k] > best)) {
          best = score[j][k];
          jb = j;
          kb = k;
        }
      }
    }
    if (jb < 0) {
      return -1;
    }
    tried[jb][kb] = 1U;
    pair = kb;
    offset = 0.1234 + (((double)jb * ((2.0 * PI) / (double)NS)) / 4.0);
    tail = sample_quotient(pr, pair, offset, v, coef, g, &fmax_all);
    if (tail <= TAIL_TOL) {
      break;
    }
  }

  /* z^deg R(z), trimming a leading degree that vanishes (roots at 0 and infinity, never real) */
  deg = DEG;
  while ((deg > 0) && (cx_abs(coef[deg]) <= (1e-14 * fmax_all))) {
    --deg;
  }
  smp->iterations = 0;
  if (deg > 0) {
    /* in place: coef[deg + k] = F_k, highest first (no F_k is overwritten before it moves), then
     * coef[deg - k] = F_{-k} = conj(F_k) */
    const double v0 = v[0];
    int n_hints = 0;
    for (k = deg; k >= 0; --k) {
      coef[k + deg] = coef[k];
    }
    for (k = 1; k <= deg; ++k) {
      coef[deg - k] = cx_of(coef[deg + k].re, -coef[deg + k].im);
    }
    /* Hints for aberth: the sign changes of the samples, written over v (the n-th hint goes to
     * v[n], n <= i, once v[i] and v[i + 1] are read; v[0] is kept for the last pair). */
    for (i = 0; i < NS; ++i) {
      const double a = v[i];
      const double b = ((i + 1) < NS) ? v[i + 1] : v0;
      if (((a < 0.0) != (b < 0.0)) && (a != b)) {
        v[n_hints] = offset + (((2.0 * PI) * ((double)i + (a / (a - b)))) / (double)NS);
        ++n_hints;
      }
    }
    smp->iterations = aberth(coef, 2 * deg, z, 0.4, v, n_hints);
    for (k = 0; k < (2 * deg); ++k) {
      const double mag = cx_abs(z[k]);
      if (!(mag > 0.0) || !(fabs(log(mag)) < CIRCLE_TOL)) {
        continue;
      }
      alphas[n_alpha] = atan2(z[k].im, z[k].re);
      ++n_alpha;
    }
  }
  smp->pair = pair;
  smp->deg = deg;
  smp->tail = tail;
  return n_alpha;
}

/* The alphas where S = 0 too, from S's coefficients g (at most 8): dividing by S^2 removes a
 * solution that lies on the spurious set, as the home pose of a symmetric robot with equal legs
 * does (there all three legs' equations coincide). S has degree 4 in alpha, so its samples
 * give it exactly. */
static DK_NOINLINE int spurious_alphas(const cx g[5], double alphas[8]) {
  cx sc[9];
  cx sz[8];
  double gmax = 0.0;
  int dg;
  int k;
  int n_alpha = 0;
  for (k = 0; k <= 4; ++k) {
    gmax = fmax(gmax, cx_abs(g[k]));
  }
  dg = 4;
  while ((dg > 0) && (cx_abs(g[dg]) <= (1e-14 * gmax))) {
    --dg;
  }
  if (dg > 0) {
    for (k = -dg; k <= dg; ++k) {
      sc[k + dg] = (k >= 0) ? g[k] : cx_of(g[-k].re, -g[-k].im);
    }
    unsigned char merged[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    (void)aberth(sc, 2 * dg, sz, 0.4, NULL, 0);
    for (k = 0; k < (2 * dg); ++k) {
      /* S's roots are often multiple (a symmetric robot's S has fourfold roots), found only
       * to eps^(1/m); the mean of a cluster is accurate, and one candidate. */
      cx mean = sz[k];
      int count = 1;
      int l;
      double mag;
      if (merged[k] != 0U) {
        continue;
      }
      for (l = k + 1; l < (2 * dg); ++l) {
        if ((merged[l] == 0U) && (cx_abs(cx_sub(sz[l], sz[k])) < 1e-3)) {
          mean = cx_add(mean, sz[l]);
          merged[l] = 1U;
          ++count;
        }
      }
      mean = cx_of(mean.re / (double)count, mean.im / (double)count);
      mag = cx_abs(mean);
      if ((mag > 0.0) && (fabs(log(mag)) < CIRCLE_TOL)) {
        alphas[n_alpha] = atan2(mean.im, mean.re);
        ++n_alpha;
      }
    }
  }
  return n_alpha;
}

/* Back-substitutes the alphas in their order, then writes the distinct solutions, those within
 * the limits first, each group sorted, into x_p and within_limits. */
static DK_NOINLINE th_status collect(const problem* pr, const double* alphas, int n_alphas, const double q_p[3],
                                     double x_p[][3], int within_limits[], int capacity, int* n, int* candidates,
                                     double* max_residual) {
  solution_set set;
  unsigned char flags[TH_DK_MAX_SOLUTIONS];
  unsigned char order[TH_DK_MAX_SOLUTIONS];
  int j;
  int k;
  int tried = 0;
  set.n = 0;
  set.overflow = 0;
  set.max_residual = 0.0;
  for (k = 0; k < n_alphas; ++k) {
    tried += back_substitute(pr, alphas[k], &set);
  }
  if (set.overflow != 0) {
    return TH_E_DIVERGED;
  }
  if (set.n > capacity) {
    return TH_E_CAPACITY;
  }

  for (k = 0; k < set.n; ++k) {
    flags[k] = (unsigned char)within(set.x[k], q_p);
    order[k] = (unsigned char)k;
  }
  for (k = 1; k < set.n; ++k) { /* insertion sort: at most 28 */
    for (j = k; (j > 0) && (before(set.x[order[j]], (int)flags[order[j]], set.x[order[j - 1]],
                                   (int)flags[order[j - 1]]) != 0); --j) {
      const unsigned char t = order[j];
      order[j] = order[j - 1];
      order[j - 1] = t;
    }
  }
  for (k = 0; k < set.n; ++k) {
    for (j = 0; j < 3; ++j) {
      x_p[k][j] = set.x[order[k]][j];
    }
    within_limits[k] = (int)flags[order[k]];
  }
  *n = set.n;
  *candidates = tried;
  *max_residual = set.max_residual;
  return TH_OK;
}

th_status th_dk_solve(const double q_p[3], double x_p[][3], int within_limits[], int capacity, int* n,
                      th_dk_info* info) {
  problem pr;
  sampling smp;
  double alphas[NZ + 8];
  double max_residual = 0.0;
  cx g[5];
  int i;
  int n_alphas;
  int candidates = 0;
  th_status st;
  if ((q_p == NULL) || (x_p == NULL) || (within_limits == NULL) || (n == NULL)) {
    return TH_E_NULL;
  }
  for (i = 0; i < 3; ++i) {
    if (isfinite(q_p[i]) == 0) {
      return TH_E_NONFINITE;
    }
    if (!(q_p[i] > 0.0)) {
      return TH_E_PARAM;
    }
  }
  if (capacity < 0) {
    return TH_E_PARAM;
  }
  (void)geometry(&pr, q_p);
  n_alphas = alpha_roots(&pr, alphas, g, &smp);
  if (n_alphas < 0) {
    return TH_E_DIVERGED;
  }
  n_alphas += spurious_alphas(g, &alphas[n_alphas]);
  st = collect(&pr, alphas, n_alphas, q_p, x_p, within_limits, capacity, n, &candidates, &max_residual);
  if (st != TH_OK) {
    return st;
  }
  if (info != NULL) {
    info->n_roots = 2 * smp.deg;
    info->n_candidates = candidates;
    info->pair = smp.pair;
    info->iterations = smp.iterations;
    info->tail = smp.tail;
    info->max_residual = max_residual;
  }
  return TH_OK;
}

th_status th_dk_all(const double q_p[3], double x_p[][3], int within_limits[], int capacity, int* n) {
  return th_dk_solve(q_p, x_p, within_limits, capacity, n, NULL);
}

static double distance2(const double a[3], const double b[3]) {
  const double d0 = remainder(a[0] - b[0], 2.0 * PI);
  const double d1 = remainder(a[1] - b[1], 2.0 * PI);
  const double d2 = a[2] - b[2];
  return (d0 * d0) + (d1 * d1) + (d2 * d2);
}

th_status th_dk_nearest(const th_real q_p[3], const th_real ref[3], th_real min_separation, th_real x_p[3],
                        int* n_within) {
  double q[3];
  double r[3];
  double sols[TH_DK_MAX_SOLUTIONS][3];
  double best_d2 = 0.0;
  int within[TH_DK_MAX_SOLUTIONS];
  int n;
  int count = 0;
  int best = -1;
  int i;
  int k;
  th_status st;
  if ((q_p == NULL) || (ref == NULL) || (x_p == NULL) || (n_within == NULL)) {
    return TH_E_NULL;
  }
  for (i = 0; i < 3; ++i) {
    q[i] = (double)q_p[i];
    r[i] = (double)ref[i];
  }
  if ((isfinite(r[0]) == 0) || (isfinite(r[1]) == 0) || (isfinite(r[2]) == 0) ||
      (isfinite((double)min_separation) == 0)) {
    return TH_E_NONFINITE;
  }
  st = th_dk_all(q, sols, within, TH_DK_MAX_SOLUTIONS, &n);
  if (st != TH_OK) {
    return st;
  }
  for (k = 0; k < n; ++k) {
    double d2;
    if (within[k] == 0) {
      continue;
    }
    ++count;
    d2 = distance2(sols[k], r);
    if ((best < 0) || (d2 < best_d2)) {
      best = k;
      best_d2 = d2;
    }
  }
  if (best < 0) {
    return TH_E_UNREACHABLE;
  }
  for (k = 0; k < n; ++k) {
    if ((within[k] != 0) && (k != best) && (sqrt(distance2(sols[k], sols[best])) < (double)min_separation)) {
      return TH_E_AMBIGUOUS;
    }
  }
  for (i = 0; i < 3; ++i) {
    x_p[i] = (th_real)sols[best][i];
  }
  *n_within = count;
  return TH_OK;
}
