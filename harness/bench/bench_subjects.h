/* The subjects both benchmark programs time: a pool of input states read from the file that
 * `tricept bench` writes, the harness states prepared at them, and one call of each timed
 * piece of the generated code or the harness on pool entry `it mod BENCH_POOL`. Each call
 * returns a value of its output so that the caller can sink it and nothing is optimised away.
 * C linkage, so that the Pinocchio benchmark (C++) can time the same calls interleaved with
 * Pinocchio's. Benchmark only: never part of the toolchain's products. */
#ifndef BENCH_SUBJECTS_H
#define BENCH_SUBJECTS_H

#ifdef __cplusplus
extern "C" {
#endif

#define BENCH_POOL 256
/* One state: x(6) xdot(6) y(6) p_e(3) R_e(9) quat(4) K_o(9) gamma(6) pi_b(76: the model's n_b,
 * perturbed, then zeros; also the payload inputs' numbers). */
#define BENCH_STATE_LEN 125
enum { BENCH_X = 0, BENCH_XDOT = 6, BENCH_Y = 12, BENCH_P_E = 18, BENCH_R_E = 21, BENCH_QUAT = 30,
       BENCH_K_O = 34, BENCH_GAMMA = 43, BENCH_PI_B = 49 };

/* Reads the pool and prepares the harness states; 0 on success, else prints why and returns 2. */
int bench_subjects_load(const char* states_file);
/* State `i` of the pool (BENCH_STATE_LEN numbers). */
const double* bench_state(long i);

double bench_inverse_dynamics(long it);
double bench_mass_matrix(long it);
double bench_gravity(long it);
/* variant: 0 inverse, 1 transpose. */
double bench_cldk_step(int variant, long it);
/* Measured q, qdot and h in, tau out: CLDK step, tool kinematics, impedance, inner loop,
 * inverse dynamics, actuator mapping. */
double bench_control_cycle(long it);
/* The exact model's inverse and forward dynamics (gamma from the pool); defined only for a
 * model with the exact leg keys (TM_MACRO(HAS_EXACT_MODEL)). */
double bench_exact_inverse_dynamics(long it);
double bench_exact_forward_dynamics(long it);
/* N_inverse_dynamics_param with the pool's pi_b. */
double bench_inverse_dynamics_param(long it);
/* Every direct-kinematics solution for the pool entry's leg lengths (th_dk_all). */
double bench_dk_all(long it);
/* Harness calls that did not return TH_OK so far (must stay 0). */
long bench_failures(void);

#ifdef __cplusplus
}
#endif

#endif
