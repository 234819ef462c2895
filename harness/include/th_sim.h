/* Simulation only: environment, plant (the approximate or the exact model) and the closed
 * loop; not needed on a controller. */
#ifndef TH_SIM_H
#define TH_SIM_H

#include "th_cldk.h"
#include "th_dk.h"
#include "th_ctrl.h"
#include "th_monitor.h"

#ifdef __cplusplus
extern "C" {
#endif

#define TH_MAX_PLANES 8
#define TH_MAX_DISTURBANCES 8
#define TH_MAX_FAULTS 8

/* Sensor faults the simulation injects into the readings (docs/harness.md, "Sensor faults and
 * the supervisor"). */
typedef enum {
  TH_FAULT_DROPOUT = 0,   /* no new sample: the reading holds its previous value, flagged not fresh */
  TH_FAULT_STUCK = 1,     /* the reading freezes at its value at t_start, flagged fresh */
  TH_FAULT_NONFINITE = 2, /* the reading is NaN, flagged fresh */
  TH_FAULT_SPIKE = 3      /* the reading plus value, flagged fresh */
} th_fault_kind;

typedef struct {
  int channel;             /* th_monitor_channel */
  int kind;                /* th_fault_kind */
  th_real t_start;         /* active for t_start <= t < t_end, s */
  th_real t_end;
  th_real value;           /* TH_FAULT_SPIKE: the offset added (m, rad, N, N m); unused otherwise */
} th_sim_fault;

/* The injector's memory over a run (caller-owned, th_sim_faults_init). */
typedef struct {
  th_real delivered[TH_MONITOR_CHANNELS]; /* what each sensor delivered last cycle */
  th_real frozen[TH_MAX_FAULTS];          /* a stuck fault's value, captured at its first cycle */
  int captured[TH_MAX_FAULTS];
  int started;
} th_fault_state;

/* TH_OK if n (0..TH_MAX_FAULTS) faults are valid: a known channel and kind, finite times with
 * t_start < t_end, a finite value; TH_E_PARAM or TH_E_NONFINITE otherwise. */
th_status th_sim_check_faults(int n, const th_sim_fault faults[]);
th_status th_sim_faults_init(th_fault_state* s);
/* Applies the faults active at time t, in their order, to one cycle's readings (the supervisor's
 * channels) and fresh flags (set to 1 by the caller for every sensor that sampled); *active
 * (may be NULL) gets the bit mask of the channels a fault altered. */
th_status th_sim_faults_apply(th_fault_state* s, int n, const th_sim_fault faults[], th_real t,
                              th_real readings[TH_MONITOR_CHANNELS], int fresh[TH_MONITOR_CHANNELS],
                              unsigned int* active);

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
  /* Sensor faults applied to the readings before the measurement supervisor (th_monitor.h),
   * which runs every cycle before the CLDK and the controller. */
  int n_faults;
  th_sim_fault faults[TH_MAX_FAULTS];
  /* The supervisor's options: monitor_custom 0, th_monitor_default_options(dt) with each noise
   * bound raised by 6 standard deviations of the configured noise; nonzero, monitor as given. */
  int monitor_custom;
  th_monitor_options monitor;
} th_sim_config;

#define TH_MAX_DELAY 16

/* The stages of one simulated control cycle, for th_sim_stats.stage_last. */
typedef enum {
  TH_SIM_STAGE_SENSORS = 0,    /* leg lengths, rates and wrench from the plant's state */
  TH_SIM_STAGE_CLDK = 1,       /* th_cldk_step on the measured leg lengths */
  TH_SIM_STAGE_PATH = 2,       /* the desired motion */
  TH_SIM_STAGE_CONTROLLER = 3, /* th_ctrl_step on the estimated state */
  TH_SIM_STAGE_PLANT = 4,      /* the plant's RK4 steps over the period */
  TH_SIM_STAGE_MONITOR = 5     /* th_monitor_check on the readings (faults applied), before the CLDK */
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
  th_real max_elastic_saturation; /* max of th_ctrl_diag.elastic_saturation over the run */
  th_real t_elastic_saturation;   /* first time it reached TH_ELASTIC_SATURATION_WARN, s; -1: never */
  /* Where the run was last: the cycle that failed on an error, else the final one. Lets a
   * caller name the joint and the limit that a failed run broke. */
  th_real t_last;                /* its time, s */
  th_real x_last[6];             /* the plant's state x at its start */
  th_real x_hat_last[6];         /* the state the controller was given (CLDK estimate, wrist measured) */
  int stage_last;               /* th_sim_stage it was in (on an error: the one that failed) */
  long degraded_cycles;         /* cycles where the supervisor passed on a prediction (or 0) */
  unsigned int degraded_channels; /* bit mask of the channels degraded at some cycle */
  int sensor_channel;           /* TH_E_SENSOR: the channel beyond its budget, else -1 */
} th_sim_stats;

#define TH_SIM_COLUMNS 55
/* Name of output column i (0 <= i < TH_SIM_COLUMNS). */
th_status th_sim_column_name(int i, const char** name);
/* Rows of the output for a configuration: floor(cycles / output_every) + 1 with
 * cycles = floor(duration / dt + 0.5). */
th_status th_sim_rows(const th_sim_config* cfg, long* rows);
/* Runs the closed loop: plant (RK4, substeps) -> sensors (q, qdot, h; noise, faults) ->
 * supervisor (TH_E_SENSOR when it says stop) -> CLDK ->
 * controller -> tau (held over the period). out has rows * TH_SIM_COLUMNS th_real values, row-major;
 * stats may be NULL. The output is a log: on an error, *rows_done rows are valid, the stats
 * cover the cycles done and say where the run stopped, and the status names the cause. */
th_status th_sim_run(const th_sim_config* cfg, th_real* out, long capacity_rows, long* rows_done, th_sim_stats* stats);

/* The sensor stage of th_sim_run, between the sensors and the CLDK: the faults, then the
 * measurement supervisor; public so that another plant's loop (the MuJoCo plant) runs the same. */
typedef struct {
  th_monitor_state monitor;
  th_fault_state faults;
} th_sim_supervision;

/* The supervisor's options of a run: cfg->monitor if cfg->monitor_custom, else
 * th_monitor_default_options(cfg->dt) with each noise bound raised by 8 standard deviations of
 * the simulated noise on that channel. */
th_status th_sim_supervisor_options(const th_sim_config* cfg, th_monitor_options* opt);
/* One cycle's sensor stage: readings (the q1..q6 readings) and h in place, from what the sensors
 * gave to what the supervisor passed on; at cycle k = 0 it starts the supervisor from the
 * readings before any fault (the robot at rest at the start). wrist_rates: the measured q4..q6
 * rates. columns gets the output's faults, degraded and monitor values; acc's degraded_cycles
 * and degraded_channels are updated, and on TH_E_SENSOR acc->sensor_channel names the channel. */
th_status th_sim_supervise(const th_sim_config* cfg, th_sim_supervision* sv, const th_cldk_state* cldk, long k,
                           th_real t, th_real readings[6], const th_real wrist_rates[3], th_real h[6],
                           th_sim_stats* acc, th_real columns[3]);

/* sizeof of the public structs, in the order th_cldk_options, th_cldk_state, th_frame_motion,
 * th_ctrl_params, th_ctrl_state, th_environment, th_sim_config, th_ctrl_diag, th_sim_stats,
 * th_dk_info, th_monitor_options, th_monitor_state, th_monitor_diag, th_sim_fault,
 * th_fault_state, th_sim_supervision:
 * lets a binding in another language check its mirror of the layout. */
#define TH_ABI_STRUCTS 16
th_status th_abi_sizes(long sizes[TH_ABI_STRUCTS]);

#ifdef __cplusplus
}
#endif

#endif /* TH_SIM_H */
