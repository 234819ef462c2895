/* Direct kinematics (th_dk.h) and the CLDK's start from the legs, for whatever model the build
 * is for: every pose is derived from the model's home pose and limits. The independent
 * brute-force comparison is in tests/native/test_dk.py. */
#include <float.h>
#include <string.h>

#include "check.h"
#include "th.h"
#include "th_math.h"
#include "th_model.h"

#define TWO_PI 6.283185307179586

static double wrapped(double a) { return remainder(a, TWO_PI); }

static double distance(const double a[3], const double b[3]) {
  return fmax(fabs(wrapped(a[0] - b[0])), fmax(fabs(wrapped(a[1] - b[1])), fabs(a[2] - b[2])));
}

/* Poses inside the limits: the home pose and offsets from it, halved until they fit. */
static int test_poses(double poses[][3], int room) {
  static const th_real home[6] = TM_MACRO(HOME_INIT);
  static const double offsets[][3] = {{0, 0, 0},        {0.1, -0.05, 0.02}, {-0.2, 0.15, -0.03},
                                      {0.3, 0.3, 0.05}, {-0.05, -0.35, 0},  {0.25, -0.2, -0.05}};
  int n = 0, k;
  for (k = 0; k < (int)(sizeof offsets / sizeof offsets[0]) && n < room; ++k) {
    double scale = 1;
    int tries;
    for (tries = 0; tries < 12; ++tries, scale *= 0.5) {
      th_real x[6];
      int i;
      for (i = 0; i < 6; ++i) x[i] = home[i];
      for (i = 0; i < 3; ++i) x[i] = (th_real)((double)home[i] + scale * offsets[k][i]);
      if (th_m_check_limits(x) == TH_OK) {
        for (i = 0; i < 3; ++i) poses[n][i] = (double)home[i] + scale * offsets[k][i];
        ++n;
        break;
      }
    }
  }
  return n;
}

static void check_solution_set(const double q[3], const double x_true[3]) {
  double x[TH_DK_MAX_SOLUTIONS][3];
  int within[TH_DK_MAX_SOLUTIONS], n = -1, k, j, found = 0, seen_outside = 0;
  th_dk_info info;
  const int st = th_dk_solve(q, x, within, TH_DK_MAX_SOLUTIONS, &n, &info);
  CHECK(st == TH_OK, "th_dk_solve status %d", st);
  if (st != TH_OK) return;
  CHECK(n >= 1 && n <= TH_DK_MAX_SOLUTIONS, "%d solutions", n);
  CHECK(info.tail < 1e-6, "sampled polynomial's tail %g", info.tail);
  for (k = 0; k < n; ++k) {
    double qk[3];
    th_dk_leg_lengths(x[k], qk);
    CHECK(fmax(fabs(qk[0] - q[0]), fmax(fabs(qk[1] - q[1]), fabs(qk[2] - q[2]))) <= TH_DK_RESIDUAL_TOL,
          "solution %d's leg residual", k);
    CHECK(x[k][0] > -3.141592653589793 && x[k][0] <= 3.141592653589793 && x[k][1] > -3.141592653589793 &&
              x[k][1] <= 3.141592653589793,
          "solution %d's angles (%g, %g) outside (-pi, pi]", k, x[k][0], x[k][1]);
    if (distance(x[k], x_true) < 1e-9) found = 1;
    if (!within[k]) seen_outside = 1;
    CHECK(!(within[k] && seen_outside), "solution %d within limits listed after one outside", k);
    {
      /* the flag: r within its stroke, every leg within its stroke and every passive joint
       * within its limit, each up to the harness's TH_LIMIT_SLACK */
      static const double lim[4] = TM_MACRO(LIMITS_DOUBLE_INIT);
      const double sl = (double)TH_LIMIT_SLACK;
      const th_real xr[3] = {(th_real)x[k][0], (th_real)x[k][1], (th_real)x[k][2]};
      const int legs_in = q[0] >= lim[0] - sl && q[0] <= lim[1] + sl && q[1] >= lim[0] - sl && q[1] <= lim[1] + sl &&
                          q[2] >= lim[0] - sl && q[2] <= lim[1] + sl;
      CHECK(within[k] == (legs_in && x[k][2] >= lim[2] - sl && x[k][2] <= lim[3] + sl && th_m_check_passive(xr) == TH_OK),
            "solution %d's within_limits flag %d", k, within[k]);
    }
    for (j = 0; j < k; ++j) CHECK(distance(x[k], x[j]) >= TH_DK_SAME_TOL, "solutions %d and %d are one", j, k);
  }
  CHECK(found, "the true pose (%g, %g, %g) is not among the %d solutions", x_true[0], x_true[1], x_true[2], n);
}

/* Leg lengths no pose reaches: the platform keeps |b_1 - b_2|, so legs 1 and 2 shorter than
 * a quarter of | |a_1 - a_2| - |b_1 - b_2| | each cannot both be met (any pair that differs). */
static int unreachable_legs(double q[3]) {
  static const double a[3][3] = TM_MACRO(BASE_JOINTS_DOUBLE_INIT), b[3][3] = TM_MACRO(PLATFORM_JOINTS_DOUBLE_INIT);
  int i, j, m;
  for (i = 0; i < 3; ++i)
    for (j = i + 1; j < 3; ++j) {
      double da = 0, db = 0, gap;
      for (m = 0; m < 3; ++m) {
        da += (a[i][m] - a[j][m]) * (a[i][m] - a[j][m]);
        db += (b[i][m] - b[j][m]) * (b[i][m] - b[j][m]);
      }
      gap = fabs(sqrt(da) - sqrt(db));
      if (gap > 1e-3) {
        q[0] = q[1] = q[2] = 1;
        q[i] = q[j] = gap / 4;
        return 1;
      }
    }
  return 0;
}

#if TH_HAS_PASSIVE_LIMITS
/* The first (leg, joint) whose swing is beyond its limit at x_p, leg-major like th_m_passive_limits
 * (0 if none), and the smallest margin cos - cos(limit) over all six. */
static int passive_first(const th_real x_p[3], int* leg, int* joint, th_real* margin) {
  const th_real bound[2] = {TM_MACRO(CARDAN_LIMIT_COS), TM_MACRO(SPHERICAL_LIMIT_COS)};
  th_real c[6];
  int i, k, found = 0;
  TH_GEN(passive_cosines, x_p, c, c + 3);
  *margin = TH_R(1e30);
  for (i = 0; i < 3; ++i)
    for (k = 0; k < 2; ++k) {
      /* The harness judges limits with TH_LIMIT_SLACK (th_model.h): past means past by more. */
      const th_real edge = bound[k] - TH_LIMIT_SLACK;
      if (c[3 * k + i] - edge < *margin) *margin = c[3 * k + i] - edge;
      if (!found && c[3 * k + i] < edge) {
        *leg = i + 1;
        *joint = k == 0 ? TH_PASSIVE_CARDAN : TH_PASSIVE_SPHERICAL;
        found = 1;
      }
    }
  return found;
}
#endif

/* The passive-joint limits (spec section 4), for a model that has them: a pose just past one is
 * refused naming the leg and the joint, and the CLDK's start from the legs, hinted at an
 * assembly mode that only the passive limits rule out (a turned-over one), picks the one within
 * them. th_dk_all's flags follow the same rule in check_solution_set. */
static void test_passive_limits(void) {
#if TH_HAS_PASSIVE_LIMITS
  static const th_real home[6] = TM_MACRO(HOME_INIT);
  static const double dirs[4][3] = {{1, 0.3, 0}, {-0.3, 1, 0}, {-1, -0.2, 0}, {0.2, -1, 0}};
  double q[3], x[TH_DK_MAX_SOLUTIONS][3], hx[3];
  int within[TH_DK_MAX_SOLUTIONS], n = 0, d, i, k, crossed = 0, hinted = 0;
  for (d = 0; d < 4; ++d) {
    /* walk from home along dirs[d] until some swing passes its limit, then bisect the step */
    th_real lo = 0, hi = 0, t, xp[3], margin;
    int leg = 0, joint = 0, got_leg = -1, got_joint = -1, it;
    for (t = TH_R(0.01); t < TH_R(3.2); t += TH_R(0.01)) {
      for (i = 0; i < 3; ++i) xp[i] = home[i] + t * (th_real)dirs[d][i];
      if (passive_first(xp, &leg, &joint, &margin)) {
        hi = t;
        break;
      }
      lo = t;
    }
    if (!(hi > 0)) continue;
    for (it = 0; it < 60; ++it) {
      const th_real mid = TH_R(0.5) * (lo + hi);
      if (!(mid > lo && mid < hi)) break;
      for (i = 0; i < 3; ++i) xp[i] = home[i] + mid * (th_real)dirs[d][i];
      if (passive_first(xp, &leg, &joint, &margin))
        hi = mid;
      else
        lo = mid;
    }
    ++crossed;
    for (i = 0; i < 3; ++i) xp[i] = home[i] + hi * (th_real)dirs[d][i];
    CHECK(passive_first(xp, &leg, &joint, &margin) && margin > -TOL(1e-9, 1e-5), "direction %d: %g past", d,
          (double)margin);
    CHECK(th_m_passive_limits(xp, &got_leg, &got_joint) == TH_E_RANGE && got_leg == leg && got_joint == joint,
          "direction %d just past: leg %d joint %d, expected leg %d joint %d", d, got_leg, got_joint, leg, joint);
    CHECK(th_m_check_passive(xp) == TH_E_RANGE, "direction %d: th_m_check_passive", d);
    {
      th_real xf[6];
      for (i = 0; i < 6; ++i) xf[i] = i < 3 ? xp[i] : home[i];
      CHECK(th_m_check_limits(xf) == TH_E_RANGE, "direction %d: th_m_check_limits just past", d);
    }
    for (i = 0; i < 3; ++i) xp[i] = home[i] + lo * (th_real)dirs[d][i];
    got_leg = -1;
    CHECK(th_m_passive_limits(xp, &got_leg, &got_joint) == TH_OK && got_leg == -1, "direction %d just inside", d);
  }
  if (!crossed) printf("passive_limits: no direction from home reaches a passive limit: crossing checks skipped\n");
  CHECK(th_m_check_passive(home) == TH_OK, "home within the passive limits");

  /* the CLDK's start from the home legs, hinted at each solution that the leg and radial limits
   * allow and only the passive ones rule out */
  for (i = 0; i < 3; ++i) hx[i] = (double)home[i];
  th_dk_leg_lengths(hx, q);
  CHECK(th_dk_all(q, x, within, TH_DK_MAX_SOLUTIONS, &n) == TH_OK, "home legs");
  for (k = 0; k < n; ++k) {
    static const double lim[4] = TM_MACRO(LIMITS_DOUBLE_INIT);
    const th_real xr[3] = {(th_real)x[k][0], (th_real)x[k][1], (th_real)x[k][2]};
    th_cldk_options opt;
    th_cldk_state s;
    th_real qr[3];
    int n_within = -1, count = 0, j, st;
    if (within[k] || !(x[k][2] >= lim[2] && x[k][2] <= lim[3])) continue;
    CHECK(th_m_check_passive(xr) == TH_E_RANGE, "solution %d outside only by its passive joints", k);
    ++hinted;
    for (j = 0; j < n; ++j) count += within[j];
    for (i = 0; i < 3; ++i) qr[i] = (th_real)q[i];
    CHECK_AS_READINGS(qr); /* the CLDK takes readings */
    th_cldk_default_options(TH_CLDK_TRANSPOSE, TH_R(1e-3), &opt);
    st = th_cldk_init_from_legs(&s, &opt, qr, xr, &n_within);
    CHECK(st == TH_OK || st == TH_E_AMBIGUOUS, "init from legs hinted at solution %d: %d", k, st);
    if (st != TH_OK) continue;
    CHECK(n_within == count && count >= 1, "n_within %d, %d flagged", n_within, count);
    CHECK(th_m_check_passive(s.x_p) == TH_OK, "the start is within the passive limits");
    CHECK(distance(x[k], (const double[3]){(double)s.x_p[0], (double)s.x_p[1], (double)s.x_p[2]}) > 1e-3,
          "the start is the hinted turned-over solution %d", k);
  }
  printf("passive_limits: %d directions crossed a limit; %d of %d solutions at the home legs hinted, outside only "
         "by the passive limits\n", crossed, hinted, n);
#else
  printf("passive_limits: skipped (the model has no limits.cardan or limits.spherical)\n");
#endif
}

/* Poses with beta = 0 up to rounding (-eps, 0, +eps), alpha and r spread over the limits. On a
 * robot symmetric about the plane beta = 0 (the shipped one: joints at 90/210/330 deg) legs 2 and
 * 3 are then equally long or one ulp apart, and that pair's spurious factor S is zero or ~1e-31
 * of its scale for every alpha: the resultant divided by S^2 is rounding noise, and choosing that
 * pair made th_dk_all fail with TH_E_DIVERGED. The three solution sets must agree, as leg lengths
 * an ulp apart give solutions an ulp apart (the poses keep clear of the singular set). */
static void test_beta_zero_plane(void) {
  static const th_real home[6] = TM_MACRO(HOME_INIT);
  static const double lim[4] = TM_MACRO(LIMITS_DOUBLE_INIT);
  static const double betas[3] = {-DBL_EPSILON, 0, DBL_EPSILON};
  int ia, ir, ib, k, j, poses = 0, ulp_apart = 0;
  for (ia = -3; ia <= 3; ++ia)
    for (ir = 0; ir <= 4; ++ir) {
      double sets[3][TH_DK_MAX_SOLUTIONS][3], q[3];
      int within[TH_DK_MAX_SOLUTIONS], counts[3] = {0, 0, 0}, ok = 1;
      double x[3];
      th_real xr[6];
      x[0] = (double)home[0] + 0.2 * ia;
      x[1] = 0;
      x[2] = lim[2] + (lim[3] - lim[2]) * ir / 4;
      for (k = 0; k < 6; ++k) xr[k] = k < 3 ? (th_real)x[k] : home[k];
      if (th_m_check_limits(xr) != TH_OK) continue; /* within every limit (legs, r, passive joints) */
      ++poses;
      for (ib = 0; ib < 3; ++ib) {
        th_status st;
        x[1] = betas[ib];
        th_dk_leg_lengths(x, q);
        ulp_apart += q[1] != q[2] && fabs(q[1] - q[2]) <= 4 * DBL_EPSILON;
        check_solution_set(q, x);
        st = th_dk_all(q, sets[ib], within, TH_DK_MAX_SOLUTIONS, &counts[ib]);
        CHECK(st == TH_OK, "alpha %g, beta %g, r %g: status %d", x[0], x[1], x[2], st);
        ok &= st == TH_OK;
      }
      if (!ok) continue;
      for (ib = 0; ib < 3; ib += 2) {
        CHECK(counts[ib] == counts[1], "alpha %g, r %g: %d solutions at beta %g, %d at 0", x[0], x[2], counts[ib],
              betas[ib], counts[1]);
        for (k = 0; k < counts[1]; ++k) {
          double d = 1e300;
          for (j = 0; j < counts[ib]; ++j) d = fmin(d, distance(sets[1][k], sets[ib][j]));
          CHECK(d <= 1e-9, "alpha %g, r %g: solution %d at beta 0 is %g from the set at beta %g", x[0], x[2], k, d,
                betas[ib]);
        }
      }
    }
  CHECK(poses >= 1, "no pose on beta = 0 within the limits");
  printf("beta_zero_plane: %d poses within the limits, %d leg-length triples with legs 2 and 3 an ulp apart\n", poses,
         ulp_apart);
}

int main(void) {
  double poses[8][3], q[3], x[TH_DK_MAX_SOLUTIONS][3];
  int within[TH_DK_MAX_SOLUTIONS], n, np, k, i;
  np = test_poses(poses, 8);
  CHECK(np >= 2, "only %d test poses fit the limits", np);
  test_passive_limits();
  test_beta_zero_plane();

  for (k = 0; k < np; ++k) {
    /* the double leg lengths against the generated N_ik */
    th_real xr[3], qr[3];
    CHECK(th_dk_leg_lengths(poses[k], q) == TH_OK, "leg lengths");
    for (i = 0; i < 3; ++i) xr[i] = (th_real)poses[k][i];
    TH_GEN(ik, xr, qr);
    for (i = 0; i < 3; ++i) CHECK_CLOSE(q[i], qr[i], TOL(1e-13, 2e-6));
    check_solution_set(q, poses[k]);
  }

  /* errors, outputs untouched */
  th_dk_leg_lengths(poses[0], q);
  n = -7;
  x[0][0] = 7;
  CHECK(th_dk_all(0, x, within, TH_DK_MAX_SOLUTIONS, &n) == TH_E_NULL && n == -7, "NULL q");
  CHECK(th_dk_all(q, x, within, TH_DK_MAX_SOLUTIONS, 0) == TH_E_NULL, "NULL n");
  {
    double bad[3] = {q[0], NAN, q[2]};
    CHECK(th_dk_all(bad, x, within, TH_DK_MAX_SOLUTIONS, &n) == TH_E_NONFINITE && n == -7, "NaN leg");
    bad[1] = 0;
    CHECK(th_dk_all(bad, x, within, TH_DK_MAX_SOLUTIONS, &n) == TH_E_PARAM && n == -7, "zero leg");
    bad[1] = -q[1];
    CHECK(th_dk_all(bad, x, within, TH_DK_MAX_SOLUTIONS, &n) == TH_E_PARAM && n == -7, "negative leg");
  }
  CHECK(th_dk_all(q, x, within, 1, &n) == TH_E_CAPACITY && n == -7 && x[0][0] == 7, "capacity 1");
  CHECK(th_dk_all(q, x, within, TH_DK_MAX_SOLUTIONS, &n) == TH_OK, "solve");

  if (unreachable_legs(q)) {
    n = -7;
    CHECK(th_dk_all(q, x, within, TH_DK_MAX_SOLUTIONS, &n) == TH_OK && n == 0, "unreachable legs: %d solutions", n);
  }

  {
    /* The CLDK from the legs alone: the solution within limits nearest the hint, or the home
     * pose; its state as th_cldk_init's from that solution. */
    th_cldk_options opt;
    th_cldk_state s, ref;
    th_real qr[3], hint[3];
    double best = 1e300;
    int n_within = -1, count = 0, st, pick = -1;
    memset(&s, 0, sizeof s);
    memset(&ref, 0, sizeof ref);
    th_cldk_default_options(TH_CLDK_TRANSPOSE, TH_R(1e-3), &opt);
    for (k = 0; k < np; ++k) {
      th_dk_leg_lengths(poses[k], q);
      for (i = 0; i < 3; ++i) {
        qr[i] = (th_real)q[i];
        hint[i] = (th_real)poses[k][i];
      }
      CHECK_AS_READINGS(qr);
      st = th_cldk_init_from_legs(&s, &opt, qr, hint, &n_within);
      CHECK(st == TH_OK || st == TH_E_AMBIGUOUS, "init from legs, pose %d: %d", k, st);
      if (st != TH_OK) continue;
      CHECK(n_within >= 1, "%d within limits", n_within);
      for (i = 0; i < 3; ++i) CHECK_CLOSE(s.x_p[i], poses[k][i], TOL(1e-9, 1e-5));
      CHECK(s.gain > 0 && s.steps == 0, "state after init from legs");
    }
    /* no hint: the nearest to home */
    th_dk_leg_lengths(poses[np - 1], q);
    for (i = 0; i < 3; ++i) qr[i] = (th_real)q[i];
    CHECK_AS_READINGS(qr); /* the CLDK takes readings */
    th_dk_all(q, x, within, TH_DK_MAX_SOLUTIONS, &n);
    {
      static const th_real home[6] = TM_MACRO(HOME_INIT);
      for (k = 0; k < n; ++k) {
        double d[3] = {wrapped(x[k][0] - (double)home[0]), wrapped(x[k][1] - (double)home[1]), x[k][2] - (double)home[2]};
        const double d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        if (!within[k]) continue;
        ++count;
        if (d2 < best) {
          best = d2;
          pick = k;
        }
      }
    }
    st = th_cldk_init_from_legs(&s, &opt, qr, 0, &n_within);
    if (st == TH_OK) {
      CHECK(n_within == count, "n_within %d vs %d", n_within, count);
      for (i = 0; i < 3; ++i) CHECK_CLOSE(s.x_p[i], x[pick][i], TOL(1e-12, 1e-6));
      CHECK(th_cldk_init(&ref, &opt, s.x_p) == TH_OK && memcmp(&ref, &s, sizeof s) == 0, "same state as th_cldk_init");
    } else {
      CHECK(st == TH_E_AMBIGUOUS, "init from legs without hint: %d", st);
    }
    /* too close to tell apart: with a separation larger than the robot, any second solution
     * within limits is; with one alone, none is */
    opt.min_separation = TH_R(1e3);
    memcpy(&ref, &s, sizeof s);
    st = th_cldk_init_from_legs(&s, &opt, qr, 0, &n_within);
    CHECK(st == (count >= 2 ? TH_E_AMBIGUOUS : TH_OK), "separation 1e3 with %d within limits: %d", count, st);
    if (st != TH_OK) CHECK(memcmp(&ref, &s, sizeof s) == 0, "state changed on error");
    th_cldk_default_options(TH_CLDK_TRANSPOSE, TH_R(1e-3), &opt);
    if (unreachable_legs(q)) {
      for (i = 0; i < 3; ++i) qr[i] = (th_real)q[i];
      CHECK_AS_READINGS(qr); /* the CLDK takes readings */
      opt.check_limits = 0;
      CHECK(th_cldk_init_from_legs(&s, &opt, qr, 0, 0) == TH_E_UNREACHABLE, "unreachable legs");
      opt.check_limits = 1;
      CHECK(th_cldk_init_from_legs(&s, &opt, qr, 0, 0) == TH_E_RANGE, "legs outside limits");
    }
    CHECK(th_cldk_init_from_legs(0, &opt, qr, 0, 0) == TH_E_NULL, "NULL state");
  }

  {
    /* The automatic transpose gain: half the stability bound 2 / (dt lambda_max), lambda_max in
     * closed form against a power iteration on J J^T. */
    th_real jinv[9], bound, gain, v[3] = {1, TH_R(0.7), TH_R(0.3)}, lam = 0;
    int it, m;
    const th_real xr[3] = {(th_real)poses[np - 1][0], (th_real)poses[np - 1][1], (th_real)poses[np - 1][2]};
    CHECK(th_cldk_transpose_bound(xr, TH_R(1e-3), &bound) == TH_OK, "bound");
    CHECK(th_cldk_transpose_gain(xr, TH_R(1e-3), &gain) == TH_OK, "gain");
    CHECK_CLOSE(gain, bound / 2, TOL(1e-9, 1e-3) * bound);
    TH_GEN(jac_p_inv, xr, jinv);
    for (it = 0; it < 500; ++it) {
      th_real w[3] = {0, 0, 0}, u[3] = {0, 0, 0}, nrm;
      for (i = 0; i < 3; ++i)
        for (m = 0; m < 3; ++m) u[m] += jinv[i + 3 * m] * v[i]; /* u = J^T v */
      for (i = 0; i < 3; ++i)
        for (m = 0; m < 3; ++m) w[i] += jinv[i + 3 * m] * u[m]; /* w = J u */
      nrm = TH_SQRT(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
      lam = nrm / TH_SQRT(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
      for (i = 0; i < 3; ++i) v[i] = w[i] / nrm;
    }
    CHECK_CLOSE(bound, 2 / (TH_R(1e-3) * lam), TOL(1e-9, 1e-4) * bound);
  }
  {
    /* The automatic gain follows the estimate: once it has moved more than gain_refresh from
     * where the gain was evaluated, the gain is the one at the new place. */
    th_cldk_options opt;
    th_cldk_state s;
    th_real from[3], qr[3], qd[3] = {0, 0, 0}, xp[3], xdp[3], g0, g_at;
    long step;
    int moved = 0;
    th_cldk_default_options(TH_CLDK_TRANSPOSE, TH_R(1e-3), &opt);
    for (i = 0; i < 3; ++i) from[i] = (th_real)poses[0][i];
    for (i = 0; i < 3; ++i) qr[i] = (th_real)0;
    {
      double qd3[3];
      th_dk_leg_lengths(poses[np - 1], qd3);
      for (i = 0; i < 3; ++i) qr[i] = (th_real)qd3[i];
      CHECK_AS_READINGS(qr);
    }
    CHECK(th_cldk_init(&s, &opt, from) == TH_OK, "init");
    g0 = s.gain;
    CHECK(th_cldk_transpose_gain(from, TH_R(1e-3), &g_at) == TH_OK && TH_FABS(g0 - g_at) <= TOL(1e-12, 1e-5) * g_at,
          "initial automatic gain %g vs %g", (double)g0, (double)g_at);
    for (step = 0; step < 5000 && !moved; ++step) {
      CHECK(th_cldk_step(&s, qr, qd, xp, xdp) == TH_OK, "step %ld", step);
      for (i = 0; i < 3; ++i)
        if (s.gain_x_p[i] != from[i]) moved = 1;
    }
    if (distance(poses[0], poses[np - 1]) > 2 * (double)opt.gain_refresh) {
      CHECK(moved, "the gain was never re-evaluated");
      CHECK(th_cldk_transpose_gain(s.gain_x_p, TH_R(1e-3), &g_at) == TH_OK &&
                TH_FABS(s.gain - g_at) <= TOL(1e-12, 1e-5) * g_at,
            "re-evaluated gain %g vs %g", (double)s.gain, (double)g_at);
    }
  }
  CHECK_DONE("test_dk");
}
