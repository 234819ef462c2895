/* Every real solution of the direct kinematics of the parallel structure: leg lengths q_p in,
 * every x_p = (alpha, beta, r) with k(x_p) = q_p out (core; docs/direct_kinematics.md).
 *
 * The class's direct kinematics reduces to a univariate polynomial of degree 28 in e^{i alpha}
 * (Innocenti and Wenger, ASME J. Mech. Des. 128(1), 2006), so there are at most 28 real
 * solutions; 8 is typical, irregular geometries reach 18 (tests/models/irregular.toml). The
 * solver samples the resultant in alpha, divides out its spurious factor, finds the
 * polynomial's 28 roots (Aberth-Ehrlich), back-substitutes those near the unit circle (and the
 * real roots of the spurious factor) and Newton-polishes every candidate on the leg equations
 * themselves.
 *
 * It computes in double in every build, float ones included: the roots of a degree-28
 * polynomial need it, and a controller calls it once, at start-up (on a single-precision FPU
 * it runs in software). No heap; at most 3.7 KB of stack for th_dk_all on the Cortex-M4F (the
 * worst case over its call graph, libm included: tricept bench --target cortex-m4f,
 * docs/embedding.md "Stack"; th_dk_nearest and th_cldk_init_from_legs, which also hold the
 * solutions, need 4.7 KB) and about 15 KB of code. */
#ifndef TH_DK_H
#define TH_DK_H

#include "th_status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The most real solutions there can be: the degree of the class's polynomial. */
#define TH_DK_MAX_SOLUTIONS 28
/* Two solutions closer than this (in each of alpha and beta, rad, and r, m) are one. */
#define TH_DK_SAME_TOL 1e-8
/* A returned solution's largest leg-length residual |k(x_p) - q_p| is at most this, m. */
#define TH_DK_RESIDUAL_TOL 1e-10

/* What one solve did, for diagnosis and the tests. */
typedef struct {
  int n_roots;         /* roots found of the polynomial in e^{i alpha} (28, fewer if its degree drops) */
  int n_candidates;    /* (alpha, beta) candidates back-substituted and polished */
  int pair;            /* legs whose resultant was sampled: 0 = (1, 2), 1 = (1, 3), 2 = (2, 3) */
  int iterations;      /* Aberth-Ehrlich iterations for the degree-28 polynomial */
  double tail;         /* relative size of the sampled polynomial above degree 14: its error */
  double max_residual; /* largest |k(x_p) - q_p| over the returned solutions, m */
} th_dk_info;

/* Every distinct real solution for the leg lengths q_p (m, > 0): *n solutions written to
 * x_p[0..*n-1] with alpha, beta in (-pi, pi] and r of either sign, each polished to a leg
 * residual of at most TH_DK_RESIDUAL_TOL (in practice ~1e-15 m). Those within the model's limits
 * (r within radial_length, every q_i within leg_length, every passive joint within
 * limits.cardan and limits.spherical where the model has them) come first, within_limits[k] = 1;
 * each group is sorted by alpha, then beta, then r. Leg lengths no pose reaches give *n = 0
 * and TH_OK. capacity is the room in x_p and within_limits; TH_DK_MAX_SOLUTIONS always
 * suffices (TH_E_CAPACITY if there were more solutions than room). TH_E_PARAM for a
 * non-positive length, TH_E_DIVERGED if the sampled polynomial failed its own check (tail
 * above 1e-6: a degenerate geometry; nothing is written). */
th_status th_dk_all(const double q_p[3], double x_p[][3], int within_limits[], int capacity, int* n);
/* The same, and *info (may be NULL) says what the solve did. */
th_status th_dk_solve(const double q_p[3], double x_p[][3], int within_limits[], int capacity, int* n,
                      th_dk_info* info);

/* For th_cldk_init_from_legs, in th_real like the CLDK (all the double arithmetic stays here):
 * of the solutions within the limits, the one nearest ref (Euclidean in (alpha, beta, r), the
 * angles wrapped) into x_p, and their count into *n_within. TH_E_UNREACHABLE if none is within
 * the limits, TH_E_AMBIGUOUS if another one within the limits is closer than min_separation to
 * it; nothing is written then. */
th_status th_dk_nearest(const th_real q_p[3], const th_real ref[3], th_real min_separation, th_real x_p[3],
                        int* n_within);

/* q_p = k(x_p) in double, from the model's geometry (the generated N_ik in double). */
th_status th_dk_leg_lengths(const double x_p[3], double q_p[3]);

#ifdef __cplusplus
}
#endif

#endif /* TH_DK_H */
