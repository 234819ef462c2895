/* Tricept harness: closed-loop direct kinematics, impedance control and interaction simulation
 * on top of one model's generated functions (see tricept_model.h).
 *
 * Conventions (docs/spec.md): SI units, radians, base frame; x = (alpha, beta, r, q4, q5, q6),
 * q = (q1, q2, q3, q4, q5, q6); unit quaternions scalar first (eta, eps); matrices column-major
 * like the generated code; h = [f; mu] is the wrench the tool exerts on the environment.
 *
 * Every public function returns a th_status. On any error the state passed in is unchanged and
 * the outputs are untouched. No function allocates memory, none keeps global state. */
#ifndef TH_H
#define TH_H

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
  TH_OK = 0,
  TH_E_NULL = 1,      /* a required pointer is NULL */
  TH_E_NONFINITE = 2, /* an input is NaN or infinite */
  TH_E_RANGE = 3,     /* a leg length, r or wrist angle outside the model's limits */
  TH_E_SINGULAR = 4,  /* J_p (inverse CLDK) or J_e below the conditioning threshold */
  TH_E_PARAM = 5,     /* an option, gain or time step out of its valid range */
  TH_E_NOT_UNIT = 6,  /* a quaternion whose norm is not 1 within TH_UNIT_TOL */
  TH_E_GENERATED = 7, /* a generated function reported failure */
  TH_E_DIVERGED = 8,  /* a result came out non-finite; nothing was written */
  TH_E_CAPACITY = 9   /* an output buffer or a fixed-size table is too small */
} th_status;

#define TH_UNIT_TOL 1e-6

/* Sets *message to a static, human-readable description of status. */
int th_status_message(int status, const char** message);

/* sizeof of the public structs, in the order th_cldk_options, th_cldk_state, th_frame_motion,
 * th_ctrl_params, th_ctrl_state, th_environment, th_sim_config, th_ctrl_diag, th_sim_stats:
 * lets a binding in another language check its mirror of the layout. */
#define TH_ABI_STRUCTS 9
int th_abi_sizes(long sizes[TH_ABI_STRUCTS]);

/* ------------------------------------------------------------------ CLDK */

typedef enum { TH_CLDK_INVERSE = 0, TH_CLDK_TRANSPOSE = 1 } th_cldk_variant;
typedef enum { TH_INTEGRATOR_EULER = 0, TH_INTEGRATOR_HEUN = 1 } th_integrator;

typedef struct {
  int variant;        /* th_cldk_variant */
  int integrator;     /* th_integrator */
  double gain;        /* K > 0, 1/s */
  double dt;          /* integration step > 0, s */
  double min_rcond;   /* inverse variant: refuse J_p^-1 whose reciprocal condition is below this */
  int check_limits;   /* nonzero: refuse measured leg lengths outside the model's limits */
} th_cldk_options;

typedef struct {
  th_cldk_options opt;
  double x_p[3];     /* estimate for the next measurement */
  double error[3];   /* e = q_pd - k(x_p) at the last step, m */
  long steps;
} th_cldk_state;

/* Defaults: inverse variant, Euler, K = 0.5/dt (error halves every step), min_rcond 1e-4. */
int th_cldk_default_options(int variant, double dt, th_cldk_options* opt);
/* For the transpose variant: K = 0.5 / (dt ||J_p^-1(x_p)||_F^2), which keeps the Euler error
 * dynamics stable at x_p with margin (||.||_F^2 bounds the largest eigenvalue of J^-1 J^-T). */
int th_cldk_transpose_gain(const double x_p[3], double dt, double* gain);
int th_cldk_init(th_cldk_state* s, const th_cldk_options* opt, const double x_p0[3]);
/* One step with measured leg lengths q_pd and rates qdot_pd: writes the estimate x_p and its
 * rate xdot_p consistent with this measurement, then advances the state by dt. */
int th_cldk_step(th_cldk_state* s, const double q_pd[3], const double qdot_pd[3], double x_p[3], double xdot_p[3]);

/* ------------------------------------------------------------------ desired path */

typedef struct {
  double p[3], v[3], a[3];   /* position, velocity, acceleration */
  double quat[4];            /* orientation */
  double w[3], wdot[3];      /* angular velocity and acceleration, base frame */
} th_frame_motion;

/* Quintic-in-time straight line from p0 to p1 and slerp from quat0 to quat1 (shorter way),
 * at rest at both ends; holds the end pose after move_time. */
int th_path_eval(const double p0[3], const double quat0[4], const double p1[3], const double quat1[4],
                 double move_time, double t, th_frame_motion* out);

/* ------------------------------------------------------------------ impedance controller */

typedef enum { TH_SINGULAR_REFUSE = 0, TH_SINGULAR_DAMPED = 1 } th_singular_policy;

typedef struct {
  double kp_position[3], kd_position[3], kp_orientation[3], kd_orientation[3]; /* inner loop (15)-(16) */
  double mass[3], damping[3], stiffness[3];                 /* translational impedance (17)-(18) */
  double rot_mass[3], rot_damping[3], rot_stiffness[3];     /* rotational impedance (19)-(21) */
  double dt;                                                /* control period, s */
  double min_rcond;   /* J_e reciprocal condition (1-norm) below which the policy applies */
  int singular_policy;
  double damping_factor; /* lambda of the damped least-squares inverse, TH_SINGULAR_DAMPED */
} th_ctrl_params;

typedef struct {
  th_ctrl_params par;
  double dp[3], dv[3]; /* p_d - p_c and its rate, base frame */
  double q_dc[4];      /* quaternion of R_c^T R_d (eta >= 0 is not enforced: it is integrated) */
  double dw[3];        /* R_c^T (w_d - w_c), compliant frame */
  th_frame_motion c;   /* the compliant frame of the last step */
  long steps;
} th_ctrl_state;

typedef struct {
  double gamma[6];      /* generalized forces */
  double y[6];          /* resolved acceleration */
  double p_e[3], quat_e[4];
  double pos_error[3];  /* p_c - p_e */
  double ori_error[3];  /* eps of R_e^T R_c, base frame */
  double rcond_je;      /* reciprocal condition estimate of J_e */
  int damped;           /* nonzero if the damped inverse was used */
} th_ctrl_diag;

/* The spec's example gains (docs/spec.md section 7): inner loop kp 2500, kd 100; impedance
 * mass 5, damping 300, stiffness 1000, rot_mass 0.5, rot_damping 20, rot_stiffness 50; damped
 * inverse below rcond 1e-4 with lambda 0.05; control period dt. */
int th_ctrl_default_params(double dt, th_ctrl_params* par);
int th_ctrl_init(th_ctrl_state* s, const th_ctrl_params* par, const th_frame_motion* desired);
/* One control cycle on the estimated state (x, xdot) and measured wrench h, tracking desired:
 * writes the actuator forces tau (and diag, if not NULL), then advances the compliant frame. */
int th_ctrl_step(th_ctrl_state* s, const double x[6], const double xdot[6], const double h[6],
                 const th_frame_motion* desired, double tau[6], th_ctrl_diag* diag);

/* ------------------------------------------------------------------ environment and plant */

#define TH_MAX_PLANES 8
#define TH_MAX_DISTURBANCES 8

typedef struct {
  double point[3], normal[3]; /* normal points into free space */
  double stiffness, damping;  /* N/m, N s/m */
} th_plane;

typedef struct {
  double t_start, t_end;      /* active for t_start <= t < t_end */
  double wrench[6];           /* added to h: the wrench the tool exerts, [f; mu] */
} th_disturbance;

typedef struct {
  int n_planes;
  th_plane planes[TH_MAX_PLANES];
  int n_disturbances;
  th_disturbance disturbances[TH_MAX_DISTURBANCES];
} th_environment;

/* The wrench h the tool exerts on the environment at tool pose p_e moving at pdot_e, time t. */
int th_contact_wrench(const th_environment* env, const double p_e[3], const double pdot_e[3], double t,
                      double h[6]);

/* Forward dynamics of the approximate model: xddot from B xddot = gamma(tau) - C xdot - g - J_e^T h. */
int th_plant_accel(const double x[6], const double xdot[6], const double tau[6], const double h[6],
                   double xddot[6]);

/* ------------------------------------------------------------------ closed-loop simulation */

typedef struct {
  double duration, dt; /* s; the controller runs every dt */
  int substeps;        /* RK4 steps of the plant per control period */
  int output_every;    /* write every n-th control cycle (1: all), for long runs */
  double x0[6];        /* initial state (at rest) */
  double target_p[3], target_quat[4], move_time;
  /* Optional periodic motion added to the desired pose from t = 0 (zero amplitudes: none):
   * position A (1 - cos 2 pi f t) / 2 and a rotation about the base-frame rotation vector's
   * axis by |rot| (1 - cos 2 pi f t) / 2, applied on the left of the path's orientation. */
  double osc_position[3], osc_rotation[3], osc_frequency;
  th_ctrl_params ctrl;
  th_cldk_options cldk;
  th_environment env;
} th_sim_config;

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
  double max_quat_norm_error;   /* | |q| - 1 | over the measured tool, desired and compliant quaternions */
  long reference_sign_flips;    /* cycles where the compliant frame's quaternion turned by more than 90 deg */
  double cldk_error_early;      /* max |e| of the CLDK over the second tenth of the run */
  double cldk_error_late;       /* max |e| of the CLDK over the last tenth of the run */
  double max_abs_tau_legs, max_abs_tau_wrist;
  long damped_cycles;           /* cycles where the damped inverse of J_e was used */
  /* Where the run was last: the cycle that failed on an error, else the final one. Lets a
   * caller name the joint and the limit that a failed run broke. */
  double t_last;                /* its time, s */
  double x_last[6];             /* the plant's state x at its start */
  double x_hat_last[6];         /* the state the controller was given (CLDK estimate, wrist measured) */
  int stage_last;               /* th_sim_stage it was in (on an error: the one that failed) */
} th_sim_stats;

#define TH_SIM_COLUMNS 48
/* Name of output column i (0 <= i < TH_SIM_COLUMNS). */
int th_sim_column_name(int i, const char** name);
/* Rows of the output for a configuration: floor(cycles / output_every) + 1 with
 * cycles = floor(duration / dt + 0.5). */
int th_sim_rows(const th_sim_config* cfg, long* rows);
/* Runs the closed loop: plant (RK4, substeps) -> ideal sensors (q, qdot, h) -> CLDK ->
 * controller -> tau (held over the period). out has rows * TH_SIM_COLUMNS doubles, row-major;
 * stats may be NULL. The output is a log: on an error, *rows_done rows are valid, the stats
 * cover the cycles done and say where the run stopped, and the status names the cause. */
int th_sim_run(const th_sim_config* cfg, double* out, long capacity_rows, long* rows_done, th_sim_stats* stats);

#ifdef __cplusplus
}
#endif

#endif
