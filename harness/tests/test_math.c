/* Quaternion algebra and dense solves of th_math.h. */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "th_math.h"

static th_real urand(unsigned* seed) {
  *seed = *seed * 1103515245u + 12345u;
  return ((*seed >> 8) & 0xFFFFFF) / (th_real)0xFFFFFF * 2 - 1;
}

static void random_quat(unsigned* seed, th_real q[4]) {
  int i;
  for (i = 0; i < 4; ++i) q[i] = urand(seed);
  th_quat_normalize(q);
}

int main(void) {
  unsigned seed = 7;
  int n, i, j;
  for (n = 0; n < 1000; ++n) {
    th_real a[4], b[4], c[4], ab[4], abc1[4], bc[4], abc2[4], r[9], back[4], ra[9], rb[9], rab[9], v[3], t1[3], t2[3];
    random_quat(&seed, a);
    random_quat(&seed, b);
    random_quat(&seed, c);
    th_quat_mul(a, b, ab);
    th_quat_mul(ab, c, abc1);
    th_quat_mul(b, c, bc);
    th_quat_mul(a, bc, abc2);
    for (i = 0; i < 4; ++i) CHECK_CLOSE(abc1[i], abc2[i], TOL(1e-14, 1e-6)); /* 2 x 4 products of unit quaternions */
    /* The product of quaternions is the product of rotations. */
    th_quat_to_rot(a, ra);
    th_quat_to_rot(b, rb);
    th_quat_to_rot(ab, rab);
    for (i = 0; i < 3; ++i) v[i] = urand(&seed);
    th_mat3_mul_vec(rb, v, t1);
    th_mat3_mul_vec(ra, t1, t2);
    th_mat3_mul_vec(rab, v, t1);
    for (i = 0; i < 3; ++i) CHECK_CLOSE(t1[i], t2[i], TOL(1e-14, 2e-6));
    /* Round trip through the rotation matrix, sign normalised to eta >= 0. */
    th_quat_to_rot(a, r);
    th_rot_to_quat(r, back);
    for (i = 0; i < 4; ++i) CHECK_CLOSE(back[i], (a[0] < 0 ? -a[i] : a[i]), TOL(1e-14, 2e-6));
    /* Between: a * between(a, b) = +-b with eta >= 0. */
    th_quat_between(a, b, c);
    CHECK(c[0] >= 0, "eta %g", (double)c[0]);
    th_quat_mul(a, c, ab);
    th_quat_to_rot(ab, ra);
    th_quat_to_rot(b, rb);
    for (i = 0; i < 9; ++i) CHECK_CLOSE(ra[i], rb[i], TOL(1e-14, 2e-6));
  }
  {
    /* Near 180 degrees Shepperd's method stays exact. */
    th_real q[4] = {TH_R(1e-9), TH_R(0.6), TH_R(0.0), TH_R(0.8)}, r[9], back[4];
    th_quat_normalize(q);
    th_quat_to_rot(q, r);
    th_rot_to_quat(r, back);
    for (i = 0; i < 4; ++i) CHECK_CLOSE(back[i], q[i], TOL(1e-12, 2e-6));
  }
  {
    /* Integration with constant angular velocity is exact: 1000 steps of w dt = rotation by |w| T. */
    th_real q[4] = {1, 0, 0, 0}, w[3] = {TH_R(0.3), -TH_R(0.4), TH_R(1.2)};
    const th_real dt = TH_R(1e-3), tt = TH_R(1.0), nw = TH_SQRT(TH_R(0.09) + TH_R(0.16) + TH_R(1.44));
    for (n = 0; n < 1000; ++n) th_quat_integrate(q, w, dt);
    CHECK_CLOSE(q[0], TH_COS(TH_R(0.5) * nw * tt), TOL(1e-12, 1e-4)); /* 1000 steps */
    for (i = 0; i < 3; ++i) CHECK_CLOSE(q[1 + i], TH_SIN(TH_R(0.5) * nw * tt) * w[i] / nw, TOL(1e-12, 1e-4));
    CHECK_CLOSE(th_quat_norm(q), TH_R(1.0), TOL(1e-15, 2e-7)); /* renormalised every step */
  }
  for (n = 0; n < 200; ++n) {
    /* Cholesky and LU solve random well-conditioned systems. */
    th_real m[36], a[36], l[36], x[6], b[6], bl[6], lu[36];
    int piv[6];
    for (i = 0; i < 36; ++i) m[i] = urand(&seed);
    for (i = 0; i < 6; ++i)
      for (j = 0; j < 6; ++j) {
        int k;
        th_real s = (i == j) ? TH_R(6.0) : TH_R(0.0);
        for (k = 0; k < 6; ++k) s += m[i + 6 * k] * m[j + 6 * k];
        a[i + 6 * j] = s;
      }
    for (i = 0; i < 6; ++i) x[i] = urand(&seed);
    for (i = 0; i < 6; ++i) {
      b[i] = 0;
      for (j = 0; j < 6; ++j) b[i] += a[i + 6 * j] * x[j];
      bl[i] = b[i];
    }
    CHECK(th_cholesky(6, a, l) == TH_OK, "cholesky failed");
    th_cholesky_solve(6, l, b);
    for (i = 0; i < 6; ++i) CHECK_CLOSE(b[i], x[i], TOL(1e-12, 1e-5)); /* 6x6 LU, well conditioned */
    memcpy(lu, m, sizeof lu);
    for (i = 0; i < 6; ++i) {
      bl[i] = 0;
      for (j = 0; j < 6; ++j) bl[i] += m[i + 6 * j] * x[j];
    }
    if (th_rcond1(6, m) > TH_R(1e-6)) {
      CHECK(th_lu(6, lu, piv) == TH_OK, "lu failed");
      th_lu_solve(6, lu, piv, bl);
      for (i = 0; i < 6; ++i) CHECK_CLOSE(bl[i], x[i], TOL(1e-14, 1e-6) / th_rcond1(6, m));
    }
  }
  {
    th_real eye[36] = {0}, sing[36] = {0}, notpd[4] = {1, 2, 2, 1}, l[4];
    for (i = 0; i < 6; ++i) eye[i * 7] = TH_R(2.0);
    CHECK_CLOSE(th_rcond1(6, eye), TH_R(1.0), TOL(1e-15, 2e-7));
    for (i = 0; i < 5; ++i) sing[i * 7] = TH_R(1.0);
    CHECK(th_rcond1(6, sing) == TH_R(0.0), "singular matrix rcond %g", (double)th_rcond1(6, sing));
    CHECK(th_cholesky(2, notpd, l) == TH_E_SINGULAR, "indefinite matrix accepted");
  }
  CHECK_DONE("test_math");
}
