/* Tricept harness: status codes and the scalar type, shared by every part of the harness.
 *
 * Conventions (docs/spec.md): SI units, radians, base frame; x = (alpha, beta, r, q4, q5, q6),
 * q = (q1, q2, q3, q4, q5, q6); unit quaternions scalar first (eta, eps); matrices column-major
 * like the generated code; h = [f; mu] is the wrench the tool exerts on the environment.
 *
 * Every public function returns a th_status. On any error the state passed in is unchanged and
 * the outputs are untouched. No function allocates memory, none keeps global state. */
#ifndef TH_STATUS_H
#define TH_STATUS_H

#include <math.h>

/* The scalar type of the whole harness and of the generated code: CasADi's casadi_real,
 * double unless the build defines -Dcasadi_real=float (CMake: -DTRICEPT_REAL=float). Every
 * header, library and caller of one build must agree; the CMake package exports the define. */
#ifndef casadi_real
#define casadi_real double
#endif
typedef casadi_real th_real;

#define TH_REAL_CAT_(a, b) a##b
#define TH_REAL_CAT(a, b) TH_REAL_CAT_(a, b)
#define TH_REAL_KIND_float 1
#define TH_REAL_KIND_double 2
#if TH_REAL_CAT(TH_REAL_KIND_, casadi_real) == 1
#define TH_REAL_IS_FLOAT 1
#define TH_R(x) x##f /* a literal of type th_real */
#elif TH_REAL_CAT(TH_REAL_KIND_, casadi_real) == 2
#define TH_REAL_IS_FLOAT 0
#define TH_R(x) x
#else
#error "casadi_real (th_real) must be float or double"
#endif

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
  TH_OK = 0,
  TH_E_NULL = 1,      /* a required pointer is NULL */
  TH_E_NONFINITE = 2, /* an input is NaN or infinite */
  TH_E_RANGE = 3,     /* a leg length, r, wrist angle or passive-joint swing outside the model's limits */
  TH_E_SINGULAR = 4,  /* J_p (inverse CLDK) or J_e below the conditioning threshold, a mass matrix
                       * not positive definite, or (exact model) a leg axis within 5 deg of its
                       * Cardan axis' line */
  TH_E_PARAM = 5,     /* an option, gain or time step out of its valid range */
  TH_E_NOT_UNIT = 6,  /* a quaternion whose norm is not 1 within TH_UNIT_TOL */
  TH_E_GENERATED = 7, /* a generated function reported failure */
  TH_E_DIVERGED = 8,  /* a result came out non-finite; nothing was written */
  TH_E_CAPACITY = 9,  /* an output buffer or a fixed-size table is too small */
  TH_E_AMBIGUOUS = 10, /* two direct-kinematics solutions within limits too close to tell apart */
  TH_E_UNREACHABLE = 11, /* no direct-kinematics solution within the model's limits for these leg lengths */
  TH_E_SENSOR = 12      /* a sensor channel failed for longer than the supervisor's hold budget: stop (th_monitor.h) */
} th_status;

/* Thresholds whose defaults depend on the precision (docs/harness.md, "Single precision"):
 * TH_UNIT_TOL, the tolerance on a unit quaternion's norm: 1e-6 in double; 1e-5 in float,
 * about 80 ulps, so a quaternion normalised in either precision and rounded to float passes
 * and one off by a visible amount (1e-4) does not. TH_DEFAULT_MIN_RCOND, the conditioning
 * below which a Jacobian counts as singular: the relative error of a solve is about
 * epsilon / rcond, so 1e-4 in double (about 2e-12) and 1e-3 in float (about 1.2e-4). */
#if TH_REAL_IS_FLOAT
#define TH_UNIT_TOL TH_R(1e-5)
#define TH_DEFAULT_MIN_RCOND TH_R(1e-3)
#else
#define TH_UNIT_TOL TH_R(1e-6)
#define TH_DEFAULT_MIN_RCOND TH_R(1e-4)
#endif

/* Sets *message to a static, human-readable description of status. */
th_status th_status_message(int status, const char** message);

#ifdef __cplusplus
}
#endif

#endif /* TH_STATUS_H */
