/* Simulation only: environment, plant (the approximate or the exact model) and the closed
 * loop; not needed on a controller. */
#ifndef TH_SIM_H
#define TH_SIM_H

#include "th_cldk.h"
#include "th_dk.h"
#include "th_ctrl.h"

#ifdef __cplusplus
extern "C" {
#endif

#define TH_MAX_PLANES 8
#define TH_MAX_DISTURBANCES 8

typedef struct {
  th_real point[3], normal[3]; /* normal points into free space */
  th_real stiffness, damping;  /* N/m, N s/m */
} th_plane;

typedef struct {
  th_real t_start, t_end;      /* active for t_start <= t < t_end */
  th_real wrench[6];           /* added to h: the wrench the tool exerts, [f; mu] */
} th_disturbance;

typedef struct {
  int n_planes;
  th_plane planes[TH_MAX_PLANES];
  int n_disturbances;
  th_disturbance disturbances[TH_MAX_DISTURBANCES];
} th_environment;

/* The wrench h the tool exerts on the environment at tool pose p_e moving at pdot_e, time t. */
th_status th_contact_wrench(const th_environment* env, const th_real p_e[3], const th_real pdot_e[3], th_real t,
                      th_real h[6]);

/* Forward dynamics of the plant, model a th_dynamics_model: xddot from
 * B xddot = gamma(tau) - C xdot - g - J_e^T h, by the generated N_forward_dynamics or
 * N_exact_forward_dynamics. TH_E_PARAM for the exact model when the build's model has none,
 * TH_E_SINGULAR within 5 degrees of a Cardan singularity. */
th_status th_plant_accel(int model, const th_real x[6], const th_real xdot[6], const th_real tau[6],
                         const th_real h[6], th_real xddot[6]);

/* ------------------------------------------------------------------ closed-loop simulation */

typedef struct {
  th_real duration, dt; /* s; the controller runs every dt */
  int substeps;        /* RK4 steps of the plant per control period */
  int output_every;    /* write every n-th control cycle (1: all), for long runs */
  th_real x0[6];        /* initial state (at rest) */
  th_real target_p[3], target_quat[4], move_time;
  /* Optional periodic motion added to the desired pose from t = 0 (zero amplitudes: none):
   * position A (1 - cos 2 pi f t) / 2 and a rotation about the base-frame rotation vector's
   * axis by |rot| (1 - cos 2 pi f t) / 2, applied on the left of the path's orientation. */
  th_real osc_position[3], osc_rotation[3], osc_frequency;
  th_ctrl_params ctrl;       /* ctrl.dynamics_model: the model the controller uses */
  th_cldk_options cldk;
  th_environment env;
  int plant_model;           /* th_dynamics_model the simulated robot follows */
  /* The plant's tool and payload (body wrist3) have (1 + payload_error) times the model's mass
   * and inertia, the controller keeps the model's: 0 for none, e.g. 0.2 for a payload 20 %
   * heavier than the controller believes (> -1). */
  th_real payload_error;
  /* Sensor noise, white and Gaussian, standard deviations (0: ideal sensors): on each measured
   * leg length (m), and on the measured force (N) and moment (N m) of h. Drawn from a
   * generator seeded by noise_seed, so a run is repeatable. */
  th_real noise_leg_length, noise_force, noise_moment;
  unsigned long noise_seed;
  int delay_cycles;          /* tau reaches the plant this many control periods late, 0..TH_MAX_DELAY */
} th_sim_config;

#define TH_MAX_DELAY 16

/* The stages of one simulated control cycle, for th_sim_stats.stage_last. */
typedef enum {
  TH_SIM_STAGE_SENSORS = 0,    /* leg lengths, rates and wrench from the plant's state */
  TH_SIM_STAGE_CLDK = 1,       /* th_cldk_step on the measured leg lengths */
  TH_SIM_STAGE_PATH = 2,       /* the desired motion */
  TH_SIM_STAGE_CONTROLLER = 3, /* th_ctrl_step on the estimated state */
  TH_SIM_STAGE_PLANT = 4       /* the plant's RK4 steps over the period */
} th_sim_stage;

/* Whole-run statistics, gathered at every control cycle (not only the written rows). */
typedef struct {
  long cycles;
  th_real max_quat_norm_error;   /* | |q| - 1 | over the measured tool, desired and compliant quaternions */
  long reference_sign_flips;    /* cycles where the compliant frame's quaternion turned by more than 90 deg */
  th_real cldk_error_early;      /* max |e| of the CLDK over the second tenth of the run */
  th_real cldk_error_late;       /* max |e| of the CLDK over the last tenth of the run */
  th_real max_abs_tau_legs, max_abs_tau_wrist;
  long damped_cycles;           /* cycles where the damped inverse of J_e was used */
  /* Where the run was last: the cycle that failed on an error, else the final one. Lets a
   * caller name the joint and the limit that a failed run broke. */
  th_real t_last;                /* its time, s */
  th_real x_last[6];             /* the plant's state x at its start */
  th_real x_hat_last[6];         /* the state the controller was given (CLDK estimate, wrist measured) */
  int stage_last;               /* th_sim_stage it was in (on an error: the one that failed) */
} th_sim_stats;

#define TH_SIM_COLUMNS 52
/* Name of output column i (0 <= i < TH_SIM_COLUMNS). */
th_status th_sim_column_name(int i, const char** name);
/* Rows of the output for a configuration: floor(cycles / output_every) + 1 with
 * cycles = floor(duration / dt + 0.5). */
th_status th_sim_rows(const th_sim_config* cfg, long* rows);
/* Runs the closed loop: plant (RK4, substeps) -> ideal sensors (q, qdot, h) -> CLDK ->
 * controller -> tau (held over the period). out has rows * TH_SIM_COLUMNS doubles, row-major;
 * stats may be NULL. The output is a log: on an error, *rows_done rows are valid, the stats
 * cover the cycles done and say where the run stopped, and the status names the cause. */
th_status th_sim_run(const th_sim_config* cfg, th_real* out, long capacity_rows, long* rows_done, th_sim_stats* stats);

/* sizeof of the public structs, in the order th_cldk_options, th_cldk_state, th_frame_motion,
 * th_ctrl_params, th_ctrl_state, th_environment, th_sim_config, th_ctrl_diag, th_sim_stats,
 * th_dk_info:
 * lets a binding in another language check its mirror of the layout. */
#define TH_ABI_STRUCTS 10
th_status th_abi_sizes(long sizes[TH_ABI_STRUCTS]);

#ifdef __cplusplus
}
#endif

#endif /* TH_SIM_H */
