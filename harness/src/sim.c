/* Closed-loop interaction simulation: plant -> sensors (optional noise, faults) -> supervisor ->
 * CLDK -> controller -> plant (tau optionally delayed).
 * The controller sees only what a real one would: measured joint positions and rates (through
 * the CLDK for the parallel structure) and the measured wrench. */
#include <math.h>
#include <string.h>

#include "th_sim.h"
#include "th_math.h"
#include "th_model.h"

#define M_PI_VALUE TH_R(3.14159265358979323846)

th_status th_sim_column_name(int i, const char** name) {
  static const char* const column_names[TH_SIM_COLUMNS] = {
      "t",         "px",        "py",    "pz",     "qw",      "qx",      "qy",      "qz",
      "fx",        "fy",        "fz",    "mux",    "muy",     "muz",     "tau1",    "tau2",
      "tau3",      "tau4",      "tau5",  "tau6",   "pdx",     "pdy",     "pdz",     "qdw",
      "qdx",       "qdy",       "qdz",   "pcx",    "pcy",     "pcz",     "qcw",     "qcx",
      "qcy",       "qcz",       "alpha", "beta",   "r",       "q4",      "q5",      "q6",
      "alpha_hat", "beta_hat",  "r_hat", "cldk_e1", "cldk_e2", "cldk_e3", "rcond_je", "damped",
      "mux_el",    "muy_el",    "muz_el", "rcond_rate_map", "faults", "degraded", "monitor"};
  if (name == NULL) {
    return TH_E_NULL;
  }
  if ((i < 0) || (i >= TH_SIM_COLUMNS)) {
    return TH_E_PARAM;
  }
  *name = column_names[i];
  return TH_OK;
}

static long sim_cycles(const th_sim_config* cfg) {
  return (long)TH_FLOOR((cfg->duration / cfg->dt) + TH_R(0.5));
}

th_status th_sim_rows(const th_sim_config* cfg, long* rows) {
  if ((cfg == NULL) || (rows == NULL)) {
    return TH_E_NULL;
  }
  if ((isfinite(cfg->duration) == 0) || (isfinite(cfg->dt) == 0)) {
    return TH_E_NONFINITE;
  }
  if (!(cfg->dt > TH_R(0.0)) || !(cfg->duration >= cfg->dt) || ((cfg->duration / cfg->dt) > TH_R(1e9))) {
    return TH_E_PARAM;
  }
  if (cfg->output_every < 1) {
    return TH_E_PARAM;
  }
  *rows = (sim_cycles(cfg) / (long)cfg->output_every) + 1L;
  return TH_OK;
}

/* The optional periodic motion, composed onto the path's desired motion d. */
static void add_oscillation(const th_sim_config* cfg, th_real t, th_frame_motion* d) {
  const th_real w = TH_R(2.0) * M_PI_VALUE * cfg->osc_frequency;
  const th_real c = TH_COS(w * t);
  const th_real s = TH_SIN(w * t);
  const th_real amp = th_norm3(cfg->osc_rotation);
  th_real axis[3];
  th_real q_osc[4];
  th_real r_osc[9];
  th_real rw[3];
  th_real rwd[3];
  th_real cr[3];
  th_real qd[4];
  int i;
  for (i = 0; i < 3; ++i) {
    d->p[i] += cfg->osc_position[i] * TH_R(0.5) * (TH_R(1.0) - c);
    d->v[i] += cfg->osc_position[i] * TH_R(0.5) * w * s;
    d->a[i] += cfg->osc_position[i] * TH_R(0.5) * w * w * c;
  }
  if (!(amp > TH_R(0.0))) {
    return;
  }
  for (i = 0; i < 3; ++i) {
    axis[i] = cfg->osc_rotation[i] / amp;
  }
  {
    const th_real theta = amp * TH_R(0.5) * (TH_R(1.0) - c);
    const th_real theta_d = amp * TH_R(0.5) * w * s;
    const th_real theta_dd = amp * TH_R(0.5) * w * w * c;
    q_osc[0] = TH_COS(TH_R(0.5) * theta);
    for (i = 0; i < 3; ++i) {
      q_osc[1 + i] = TH_SIN(TH_R(0.5) * theta) * axis[i];
    }
    th_quat_to_rot(q_osc, r_osc);
    /* R_d = R_osc R_path: w = w_osc + R_osc w_path, wdot = wdot_osc + R_osc wdot_path + w_osc x (R_osc w_path). */
    th_mat3_mul_vec(r_osc, d->w, rw);
    th_mat3_mul_vec(r_osc, d->wdot, rwd);
    for (i = 0; i < 3; ++i) {
      cr[i] = theta_d * axis[i];
    }
    th_cross3(cr, rw, cr);
    for (i = 0; i < 3; ++i) {
      d->w[i] = (theta_d * axis[i]) + rw[i];
      d->wdot[i] = (theta_dd * axis[i]) + rwd[i] + cr[i];
    }
    th_quat_mul(q_osc, d->quat, qd);
    th_quat_normalize(qd);
    (void)memcpy(d->quat, qd, sizeof qd);
  }
}

typedef struct {
  th_real x[6];
  th_real xdot[6];
} plant_state;

/* The plant's dynamic model: which one, and the scale of its payload (th_sim_config). */
typedef struct {
  int model;
  th_real payload_error;
} plant_model;

/* Forward dynamics of the plant with its payload scaled: the model's B and bias plus e times
 * the payload body's own (N_payload_dynamics; the dynamics is linear in each body's inertial
 * parameters), solved by Cholesky. */
static th_status plant_accel(const plant_model* pm, const th_real x[6], const th_real xdot[6], const th_real tau[6],
                             const th_real h[6], th_real xddot[6]) {
  th_real xdd_free[6];
  th_real b[36];
  th_real b3[36];
  th_real h3[6];
  th_real l[36];
  th_real rhs[6];
  const th_real e = pm->payload_error;
  int i;
  th_status st;
  if (e == TH_R(0.0)) {
    return th_plant_accel(pm->model, x, xdot, tau, h, xddot);
  }
  /* The model's own forward dynamics at gamma(tau, h) gives B^-1 (gamma - bias); B and bias
   * recover gamma - bias = B xdd_free without forming gamma here. */
  st = th_plant_accel(pm->model, x, xdot, tau, h, xdd_free);
  if (st != TH_OK) {
    return st;
  }
  st = th_m_mass_matrix(pm->model, x, b);
  if (st != TH_OK) {
    return st;
  }
  st = TH_GEN(payload_dynamics, x, xdot, b3, h3);
  if (st != TH_OK) {
    return st;
  }
  /* (B + e B_3) xddot = B xdd_free - e h_3. */
  for (i = 0; i < 6; ++i) {
    int k;
    rhs[i] = -e * h3[i];
    for (k = 0; k < 6; ++k) {
      rhs[i] += b[i + (6 * k)] * xdd_free[k];
    }
  }
  for (i = 0; i < 36; ++i) {
    b[i] += e * b3[i];
  }
  /* th_cholesky fails only with TH_E_SINGULAR. */
  if (th_cholesky(6, b, l) != (int)TH_OK) {
    return TH_E_SINGULAR;
  }
  th_cholesky_solve(6, l, rhs);
  if (th_all_finite(rhs, 6) == 0) {
    return TH_E_DIVERGED;
  }
  (void)memcpy(xddot, rhs, sizeof rhs);
  return TH_OK;
}

/* Sensor noise: xorshift64* and Box-Muller, all state in the run. */
typedef struct {
  unsigned long long s;
  th_real spare;
  int has_spare;
} noise_gen;

static th_real noise_uniform(noise_gen* g) {
  unsigned long long bits;
  g->s ^= g->s >> 12U;
  g->s ^= g->s << 25U;
  g->s ^= g->s >> 27U;
  /* 53 (float: 24) random bits in (0, 1]. */
  bits = (g->s * 2685821657736338717ULL) >> 11U;
  return ((th_real)bits + TH_R(1.0)) * (TH_R(1.0) / TH_R(9007199254740992.0));
}

static th_real noise_normal(noise_gen* g) {
  th_real u;
  th_real v;
  th_real r;
  if (g->has_spare != 0) {
    g->has_spare = 0;
    return g->spare;
  }
  u = noise_uniform(g);
  v = noise_uniform(g);
  r = TH_SQRT(TH_R(-2.0) * TH_LOG(u));
  g->spare = r * TH_SIN(TH_R(2.0) * M_PI_VALUE * v);
  g->has_spare = 1;
  return r * TH_COS(TH_R(2.0) * M_PI_VALUE * v);
}

/* The tool's pose and the contact wrench it meets, from the plant's state. */
static th_status tool_contact(const plant_state* s, const th_environment* env, th_real t, th_real p_e[3],
                              th_real r_e[9], th_real h[6]) {
  th_real j[36];
  th_real pdot[3];
  int i;
  int k;
  th_status st;
  st = TH_GEN(fk, s->x, p_e, r_e);
  if (st != TH_OK) {
    return st;
  }
  st = TH_GEN(jac_e, s->x, j);
  if (st != TH_OK) {
    return st;
  }
  for (i = 0; i < 3; ++i) {
    pdot[i] = TH_R(0.0);
    for (k = 0; k < 6; ++k) {
      pdot[i] += j[i + (6 * k)] * s->xdot[k];
    }
  }
  return th_contact_wrench(env, p_e, pdot, t, h);
}

static th_status plant_deriv(const plant_model* pm, const plant_state* s, const th_real tau[6],
                             const th_environment* env, th_real t, plant_state* ds) {
  th_real p_e[3];
  th_real r_e[9];
  th_real h[6];
  th_status st;
  st = tool_contact(s, env, t, p_e, r_e, h);
  if (st != TH_OK) {
    return st;
  }
  (void)memcpy(ds->x, s->xdot, sizeof ds->x);
  return plant_accel(pm, s->x, s->xdot, tau, h, ds->xdot);
}

static void axpy(const plant_state* s, th_real a, const plant_state* d, plant_state* out) {
  int i;
  for (i = 0; i < 6; ++i) {
    out->x[i] = s->x[i] + (a * d->x[i]);
    out->xdot[i] = s->xdot[i] + (a * d->xdot[i]);
  }
}

static th_status plant_rk4(const plant_model* pm, plant_state* s, const th_real tau[6], const th_environment* env,
                           th_real t, th_real h) {
  plant_state k1;
  plant_state k2;
  plant_state k3;
  plant_state k4;
  plant_state tmp;
  int i;
  th_status st;
  st = plant_deriv(pm, s, tau, env, t, &k1);
  if (st != TH_OK) {
    return st;
  }
  axpy(s, TH_R(0.5) * h, &k1, &tmp);
  st = plant_deriv(pm, &tmp, tau, env, t + (TH_R(0.5) * h), &k2);
  if (st != TH_OK) {
    return st;
  }
  axpy(s, TH_R(0.5) * h, &k2, &tmp);
  st = plant_deriv(pm, &tmp, tau, env, t + (TH_R(0.5) * h), &k3);
  if (st != TH_OK) {
    return st;
  }
  axpy(s, h, &k3, &tmp);
  st = plant_deriv(pm, &tmp, tau, env, t + h, &k4);
  if (st != TH_OK) {
    return st;
  }
  for (i = 0; i < 6; ++i) {
    s->x[i] += (h / TH_R(6.0)) * (((k1.x[i] + (TH_R(2.0) * k2.x[i])) + (TH_R(2.0) * k3.x[i])) + k4.x[i]);
    s->xdot[i] +=
        (h / TH_R(6.0)) * (((k1.xdot[i] + (TH_R(2.0) * k2.xdot[i])) + (TH_R(2.0) * k3.xdot[i])) + k4.xdot[i]);
  }
  return ((th_all_finite(s->x, 6) != 0) && (th_all_finite(s->xdot, 6) != 0)) ? TH_OK : TH_E_DIVERGED;
}

/* Ideal sensors: leg lengths and rates, wrist angles and rates, and the contact wrench. */
static th_status measure(const plant_state* s, const th_environment* env, th_real t, th_real q_p[3],
                         th_real qdot_p[3], th_real h[6], th_real p_e[3], th_real quat_e[4]) {
  th_real jinv[9];
  th_real r_e[9];
  th_status st;
  st = TH_GEN(ik, s->x, q_p);
  if (st != TH_OK) {
    return st;
  }
  st = TH_GEN(jac_p_inv, s->x, jinv);
  if (st != TH_OK) {
    return st;
  }
  th_mat3_mul_vec(jinv, s->xdot, qdot_p);
  st = tool_contact(s, env, t, p_e, r_e, h);
  if (st != TH_OK) {
    return st;
  }
  th_rot_to_quat(r_e, quat_e);
  return TH_OK;
}

static th_real worst_norm_error(th_real worst, const th_real q[4]) {
  const th_real e = TH_FABS(th_quat_norm(q) - TH_R(1.0));
  return (e > worst) ? e : worst;
}

static th_real max_abs(th_real worst, const th_real* v, int n) {
  th_real best = worst;
  int i;
  for (i = 0; i < n; ++i) {
    if (TH_FABS(v[i]) > best) {
      best = TH_FABS(v[i]);
    }
  }
  return best;
}

th_status th_sim_run(const th_sim_config* cfg, th_real* out, long capacity_rows, long* rows_done, th_sim_stats* stats) {
  static const th_real leg_offsets[3] = TM_MACRO(LEG_OFFSETS_INIT);
  static const th_real wrist_offsets[3] = TM_MACRO(WRIST_OFFSETS_INIT);
  long rows;
  long k;
  long cycles;
  th_sim_stats st_acc;
  th_real prev_qc[4];
  plant_state plant;
  th_cldk_state cldk;
  th_ctrl_state ctrl;
  th_frame_motion desired;
  th_real p0[3];
  th_real r0[9];
  th_real quat0[4];
  th_real tau_queue[TH_MAX_DELAY + 1][6];
  plant_model pm;
  noise_gen noise;
  th_sim_supervision sv;
  th_status st;
  int i;

  if ((cfg == NULL) || (out == NULL) || (rows_done == NULL)) {
    return TH_E_NULL;
  }
  *rows_done = 0;
  (void)memset(&st_acc, 0, sizeof st_acc);
  st_acc.sensor_channel = -1;
  st_acc.t_elastic_saturation = -TH_R(1.0);
  if (stats != NULL) {
    *stats = st_acc;
  }
  st = th_sim_rows(cfg, &rows);
  if (st != TH_OK) {
    return st;
  }
  if (capacity_rows < rows) {
    return TH_E_CAPACITY;
  }
  if ((cfg->substeps < 1) || (cfg->substeps > 1000)) {
    return TH_E_PARAM;
  }
  if ((th_all_finite(cfg->x0, 6) == 0) || (th_all_finite(cfg->target_p, 3) == 0) ||
      (th_all_finite(cfg->target_quat, 4) == 0) || (th_all_finite(cfg->osc_position, 3) == 0) ||
      (th_all_finite(cfg->osc_rotation, 3) == 0) || (isfinite(cfg->osc_frequency) == 0)) {
    return TH_E_NONFINITE;
  }
  if (cfg->osc_frequency < TH_R(0.0)) {
    return TH_E_PARAM;
  }
  if ((isfinite(cfg->payload_error) == 0) || (isfinite(cfg->noise_leg_length) == 0) ||
      (isfinite(cfg->noise_force) == 0) || (isfinite(cfg->noise_moment) == 0)) {
    return TH_E_NONFINITE;
  }
  if (!(cfg->payload_error > TH_R(-1.0)) || (cfg->noise_leg_length < TH_R(0.0)) || (cfg->noise_force < TH_R(0.0)) ||
      (cfg->noise_moment < TH_R(0.0)) || (cfg->delay_cycles < 0) || (cfg->delay_cycles > TH_MAX_DELAY)) {
    return TH_E_PARAM;
  }
  st = th_m_check_dynamics_model(cfg->plant_model);
  if (st != TH_OK) {
    return st;
  }
  st = th_sim_check_faults(cfg->n_faults, cfg->faults);
  if (st != TH_OK) {
    return st;
  }
  pm.model = cfg->plant_model;
  pm.payload_error = cfg->payload_error;
  noise.s = 0x9E3779B97F4A7C15ULL ^ (unsigned long long)cfg->noise_seed;
  noise.has_spare = 0;
  noise.spare = TH_R(0.0);
  (void)memset(tau_queue, 0, sizeof tau_queue);
  cycles = sim_cycles(cfg);
  (void)memcpy(st_acc.x_last, cfg->x0, sizeof st_acc.x_last);
  (void)memcpy(st_acc.x_hat_last, cfg->x0, sizeof st_acc.x_hat_last);
  if (stats != NULL) {
    *stats = st_acc;
  }
  st = th_m_check_limits(cfg->x0);
  if (st != TH_OK) {
    return st;
  }

  (void)memcpy(plant.x, cfg->x0, sizeof plant.x);
  (void)memset(plant.xdot, 0, sizeof plant.xdot);
  st = TH_GEN(fk, cfg->x0, p0, r0);
  if (st != TH_OK) {
    return st;
  }
  th_rot_to_quat(r0, quat0);
  st = th_cldk_init(&cldk, &cfg->cldk, cfg->x0);
  if (st != TH_OK) {
    return st;
  }
  st = th_path_eval(p0, quat0, cfg->target_p, cfg->target_quat, cfg->move_time, TH_R(0.0), &desired);
  if (st != TH_OK) {
    return st;
  }
  add_oscillation(cfg, TH_R(0.0), &desired);
  st = th_ctrl_init(&ctrl, &cfg->ctrl, &desired);
  if (st != TH_OK) {
    return st;
  }
  (void)memcpy(prev_qc, desired.quat, sizeof prev_qc);

  for (k = 0; k <= cycles; ++k) {
    const th_real t = (th_real)k * cfg->dt;
    th_real q_p[3];
    th_real qdot_p[3];
    th_real h[6];
    th_real p_e[3];
    th_real quat_e[4];
    th_real x_hat[6];
    th_real xdot_hat[6];
    th_real tau[6];
    th_real e_max;
    th_real readings[6];
    th_real joints[6];
    th_real monitor_cols[3];
    th_ctrl_diag diag;
    th_real* row = &out[(k / (long)cfg->output_every) * TH_SIM_COLUMNS];

    st_acc.t_last = t;
    (void)memcpy(st_acc.x_last, plant.x, sizeof plant.x);
    (void)memcpy(st_acc.x_hat_last, plant.x, sizeof plant.x);
    st_acc.stage_last = (int)TH_SIM_STAGE_SENSORS;
    st = measure(&plant, &cfg->env, t, q_p, qdot_p, h, p_e, quat_e);
    if (st != TH_OK) {
      goto stop;
    }
    if (cfg->noise_leg_length > TH_R(0.0)) {
      for (i = 0; i < 3; ++i) {
        q_p[i] += cfg->noise_leg_length * noise_normal(&noise);
      }
    }
    if ((cfg->noise_force > TH_R(0.0)) || (cfg->noise_moment > TH_R(0.0))) {
      for (i = 0; i < 6; ++i) {
        h[i] += ((i < 3) ? cfg->noise_force : cfg->noise_moment) * noise_normal(&noise);
      }
    }
    /* The sensors read each joint less its calibration offset (true value = reading + offset):
     * the CLDK takes the leg readings, the wrist readings go through th_readings_to_joints. */
    for (i = 0; i < 6; ++i) {
      readings[i] = (i < 3) ? (q_p[i] - leg_offsets[i]) : (plant.x[i] - wrist_offsets[i - 3]);
    }
    st_acc.stage_last = (int)TH_SIM_STAGE_MONITOR;
    st = th_sim_supervise(cfg, &sv, &cldk, k, t, readings, &plant.xdot[3], h, &st_acc, monitor_cols);
    if (st != TH_OK) {
      goto stop;
    }
    st_acc.stage_last = (int)TH_SIM_STAGE_CLDK;
    st = th_cldk_step(&cldk, readings, qdot_p, x_hat, xdot_hat);
    if (st != TH_OK) {
      goto stop;
    }
    st = th_readings_to_joints(readings, joints);
    if (st != TH_OK) {
      goto stop;
    }
    for (i = 3; i < 6; ++i) {
      x_hat[i] = joints[i];
      xdot_hat[i] = plant.xdot[i];
    }
    (void)memcpy(st_acc.x_hat_last, x_hat, sizeof x_hat);
    st_acc.stage_last = (int)TH_SIM_STAGE_PATH;
    st = th_path_eval(p0, quat0, cfg->target_p, cfg->target_quat, cfg->move_time, t, &desired);
    if (st != TH_OK) {
      goto stop;
    }
    add_oscillation(cfg, t, &desired);
    st_acc.stage_last = (int)TH_SIM_STAGE_CONTROLLER;
    st = th_ctrl_step(&ctrl, x_hat, xdot_hat, h, &desired, tau, &diag);
    if (st != TH_OK) {
      goto stop;
    }

    st_acc.cycles = k + 1;
    st_acc.max_quat_norm_error = worst_norm_error(st_acc.max_quat_norm_error, quat_e);
    st_acc.max_quat_norm_error = worst_norm_error(st_acc.max_quat_norm_error, desired.quat);
    st_acc.max_quat_norm_error = worst_norm_error(st_acc.max_quat_norm_error, ctrl.c.quat);
    if (((prev_qc[0] * ctrl.c.quat[0]) + (prev_qc[1] * ctrl.c.quat[1]) + (prev_qc[2] * ctrl.c.quat[2]) +
         (prev_qc[3] * ctrl.c.quat[3])) < TH_R(0.0)) {
      st_acc.reference_sign_flips++;
    }
    (void)memcpy(prev_qc, ctrl.c.quat, sizeof prev_qc);
    e_max = max_abs(TH_R(0.0), cldk.error, 3);
    if ((k >= (cycles / 10)) && (k < (cycles / 5)) && (e_max > st_acc.cldk_error_early)) {
      st_acc.cldk_error_early = e_max;
    }
    if ((k >= (cycles - (cycles / 10))) && (e_max > st_acc.cldk_error_late)) {
      st_acc.cldk_error_late = e_max;
    }
    st_acc.max_abs_tau_legs = max_abs(st_acc.max_abs_tau_legs, tau, 3);
    st_acc.max_abs_tau_wrist = max_abs(st_acc.max_abs_tau_wrist, &tau[3], 3);
    if (diag.damped != 0) {
      st_acc.damped_cycles++;
    }
    if (diag.elastic_saturation > st_acc.max_elastic_saturation) {
      st_acc.max_elastic_saturation = diag.elastic_saturation;
    }
    if ((diag.elastic_saturation >= TH_ELASTIC_SATURATION_WARN) && (st_acc.t_elastic_saturation < TH_R(0.0))) {
      st_acc.t_elastic_saturation = t;
    }
    if ((k % (long)cfg->output_every) == 0) {
      row[0] = t;
      (void)memcpy(&row[1], p_e, 3U * sizeof *row);
      (void)memcpy(&row[4], quat_e, 4U * sizeof *row);
      (void)memcpy(&row[8], h, 6U * sizeof *row);
      (void)memcpy(&row[14], tau, 6U * sizeof *row);
      (void)memcpy(&row[20], desired.p, 3U * sizeof *row);
      (void)memcpy(&row[23], desired.quat, 4U * sizeof *row);
      (void)memcpy(&row[27], ctrl.c.p, 3U * sizeof *row);
      (void)memcpy(&row[30], ctrl.c.quat, 4U * sizeof *row);
      (void)memcpy(&row[34], plant.x, 6U * sizeof *row);
      (void)memcpy(&row[40], x_hat, 3U * sizeof *row);
      (void)memcpy(&row[43], cldk.error, 3U * sizeof *row);
      row[46] = diag.rcond_je;
      row[47] = (th_real)diag.damped;
      (void)memcpy(&row[48], diag.elastic_moment, 3U * sizeof *row);
      row[51] = diag.rate_map_rcond;
      (void)memcpy(&row[52], monitor_cols, 3U * sizeof *row);
      *rows_done = (k / (long)cfg->output_every) + 1L;
    }

    if (k < cycles) {
      const th_real hstep = cfg->dt / (th_real)cfg->substeps;
      const th_real* applied = tau;
      int sub;
      if (cfg->delay_cycles > 0) {
        /* tau of cycle k reaches the plant at cycle k + delay; until the first one arrives the
         * actuators hold the first command, so the run does not start with a free fall. */
        const long slots = (long)cfg->delay_cycles + 1L;
        (void)memcpy(tau_queue[k % slots], tau, sizeof tau_queue[0]);
        applied = tau_queue[(k < (long)cfg->delay_cycles) ? 0L : ((k + 1L) % slots)];
      }
      st_acc.stage_last = (int)TH_SIM_STAGE_PLANT;
      for (sub = 0; sub < cfg->substeps; ++sub) {
        st = plant_rk4(&pm, &plant, applied, &cfg->env, t + ((th_real)sub * hstep), hstep);
        if (st != TH_OK) {
          goto stop;
        }
      }
    }
  }
  st = TH_OK;
stop:
  if (stats != NULL) {
    *stats = st_acc;
  }
  return st;
}

th_status th_abi_sizes(long sizes[TH_ABI_STRUCTS]) {
  if (sizes == NULL) {
    return TH_E_NULL;
  }
  sizes[0] = (long)sizeof(th_cldk_options);
  sizes[1] = (long)sizeof(th_cldk_state);
  sizes[2] = (long)sizeof(th_frame_motion);
  sizes[3] = (long)sizeof(th_ctrl_params);
  sizes[4] = (long)sizeof(th_ctrl_state);
  sizes[5] = (long)sizeof(th_environment);
  sizes[6] = (long)sizeof(th_sim_config);
  sizes[7] = (long)sizeof(th_ctrl_diag);
  sizes[8] = (long)sizeof(th_sim_stats);
  sizes[9] = (long)sizeof(th_dk_info);
  sizes[10] = (long)sizeof(th_monitor_options);
  sizes[11] = (long)sizeof(th_monitor_state);
  sizes[12] = (long)sizeof(th_monitor_diag);
  sizes[13] = (long)sizeof(th_sim_fault);
  sizes[14] = (long)sizeof(th_fault_state);
  sizes[15] = (long)sizeof(th_sim_supervision);
  return TH_OK;
}
