/* A closed-loop simulation in plain C, for the memory-safety runs (ASan, UBSan, valgrind):
 * contact with a compliant plane plus a moment disturbance, then a crossing of the wrist
 * singularity with the damped inverse. Exits non-zero on any error or non-finite output.
 * Both tasks are placed from the model's home pose and limits, so that they run for any valid
 * model (from home, or where home is on a limit or on the wrist's singular set from a pose on
 * the way to the middle of the limits: task_start); the wrist crossing is skipped for a model
 * whose wrist limits exclude sin q5 = 0. */
#include <stdio.h>
#include <string.h>

#include "th.h"
#include "th_math.h"
#include "th_model.h"

#define ROWS 2001
static th_real out[ROWS * TH_SIM_COLUMNS];

static void defaults(th_sim_config* cfg, const th_real x0[6]) {
  memset(cfg, 0, sizeof *cfg);
  cfg->duration = TH_R(2.0);
  cfg->dt = TH_R(1e-3);
  cfg->substeps = 2;
  cfg->output_every = 1;
  memcpy(cfg->x0, x0, 6 * sizeof *x0);
  cfg->move_time = TH_R(1.0);
  th_ctrl_default_params(cfg->dt, &cfg->ctrl);
  th_cldk_default_options(TH_CLDK_INVERSE, cfg->dt, &cfg->cldk);
}

static int run(const char* name, const th_sim_config* cfg) {
  long done = 0, i;
  th_sim_stats stats;
  const char* msg;
  const int st = th_sim_run(cfg, out, ROWS, &done, &stats);
  th_status_message(st, &msg);
  if (st != TH_OK) {
    printf("%s: failed after %ld cycles: %s\n", name, stats.cycles, msg);
    return 1;
  }
  for (i = 0; i < done * TH_SIM_COLUMNS; ++i)
    if (!isfinite(out[i])) {
      printf("%s: non-finite output at row %ld\n", name, i / TH_SIM_COLUMNS);
      return 1;
    }
  printf("%s: %ld cycles, |tau| legs <= %.1f N, wrist <= %.2f N m, damped cycles %ld\n", name, stats.cycles,
         (double)stats.max_abs_tau_legs, (double)stats.max_abs_tau_wrist, stats.damped_cycles);
  return 0;
}

/* A target beyond home along the radial link: r moved by a tenth of its stroke (outwards, or
 * inwards if that leaves the limits), halved until the pose is inside every limit. */
static int radial_target(const th_real home[6], th_real target[6]) {
  const th_real stroke = TH_RADIAL_MAX - TH_RADIAL_MIN;
  int k, sign;
  for (k = 0; k < 12; ++k)
    for (sign = 1; sign >= -1; sign -= 2) {
      memcpy(target, home, 6 * sizeof *home);
      target[2] += sign * TH_R(0.1) * stroke / (th_real)(1 << k);
      if (th_m_check_limits(target) == TH_OK) return TH_OK;
    }
  return TH_E_RANGE;
}

/* Room around a pose: it and its neighbours a step along each coordinate (ROOM of the
 * coordinate's range; ROOM rad for alpha and beta, which have no range of their own) are
 * within every limit, so that the controller's tracking error does not leave them. */
#define ROOM TH_R(0.02)
static int has_room(const th_real x[6]) {
  th_real lo[3], hi[3], step[6], y[6];
  int i, sign;
  th_m_wrist_limits(lo, hi);
  step[0] = step[1] = ROOM;
  step[2] = ROOM * (TH_RADIAL_MAX - TH_RADIAL_MIN);
  for (i = 0; i < 3; ++i) step[3 + i] = ROOM * (hi[i] - lo[i]);
  if (th_m_check_limits(x) != TH_OK) return 0;
  for (i = 0; i < 6; ++i)
    for (sign = -1; sign <= 1; sign += 2) {
      memcpy(y, x, sizeof y);
      y[i] += (th_real)sign * step[i];
      if (th_m_check_limits(y) != TH_OK) return 0;
    }
  return 1;
}

/* q5 off the wrist's singular set (|sin q5| >= CONTACT_MIN_SIN), where the controller would
 * only damp: x's own, else the first of +-0.5, +-1 rad (the default home's q5 first, on x's
 * side) that leaves room. Returns 0 if none does. */
#define CONTACT_MIN_SIN TH_R(0.2)
static int off_wrist_singularity(th_real x[6]) {
  static const th_real q5s[] = {TH_R(0.5), TH_R(-0.5), TH_R(1.0), TH_R(-1.0)};
  const th_real own = x[4];
  int k;
  if (TH_FABS(TH_SIN(own)) >= CONTACT_MIN_SIN && has_room(x)) return 1;
  for (k = 0; k < 4; ++k) {
    x[4] = own >= 0 ? q5s[k] : -q5s[k];
    if (has_room(x)) return 1;
  }
  x[4] = own;
  return 0;
}

/* The tasks' start: home if it has room around it and its wrist is off the singular set (a
 * model file may put home on a limit, or on sin q5 = 0), else the first pose with both on the
 * way from home towards the middle of the limits (alpha = beta = 0, r and the wrist angles
 * mid-range). If none has, home itself. */
static void task_start(const th_real home[6], th_real start[6]) {
  th_real lo[3], hi[3], middle[6];
  int k, i;
  th_m_wrist_limits(lo, hi);
  middle[0] = middle[1] = 0;
  middle[2] = TH_R(0.5) * (TH_RADIAL_MIN + TH_RADIAL_MAX);
  for (i = 0; i < 3; ++i) middle[3 + i] = TH_R(0.5) * (lo[i] + hi[i]);
  for (k = 0; k <= 16; ++k) {
    const th_real lambda = (th_real)k / TH_R(16.0);
    for (i = 0; i < 6; ++i) start[i] = home[i] + lambda * (middle[i] - home[i]);
    if (off_wrist_singularity(start)) return;
  }
  memcpy(start, home, 6 * sizeof *home);
}

int main(void) {
  const th_real home[6] = TM_MACRO(HOME_INIT);
  th_real r0[9], tilted[6], r1[9], target[6], p0[3], dir[3], len, lo[3], hi[3], s, start[6];
  th_sim_config cfg;
  int failures = 0, i;

  task_start(home, start);
  defaults(&cfg, start);
  if (radial_target(start, target) != TH_OK) {
    printf("contact: no target within the limits along the radial link\n");
    return 1;
  }
  TH_GEN(fk, start, p0, r0);
  TH_GEN(fk, target, cfg.target_p, r1);
  th_rot_to_quat(r1, cfg.target_quat);
  for (i = 0; i < 3; ++i) dir[i] = cfg.target_p[i] - p0[i];
  len = th_norm3(dir);
  cfg.env.n_planes = 1;
  for (i = 0; i < 3; ++i) {
    cfg.env.planes[0].point[i] = p0[i] + TH_R(0.5) * dir[i];
    cfg.env.planes[0].normal[i] = -dir[i] / len;
  }
  cfg.env.planes[0].stiffness = TH_R(5e4);
  cfg.env.planes[0].damping = 100;
  cfg.env.n_disturbances = 1;
  cfg.env.disturbances[0].t_start = TH_R(1.2);
  cfg.env.disturbances[0].t_end = TH_R(1.6);
  cfg.env.disturbances[0].wrench[3] = 5;
  failures += run("contact", &cfg);

  /* From q5 = +s to the pose of q5 = -s: the path passes through sin q5 = 0. */
  th_m_wrist_limits(lo, hi);
  s = TH_R(0.3);
  if (TH_R(0.5) * hi[1] < s) s = TH_R(0.5) * hi[1];
  if (-TH_R(0.5) * lo[1] < s) s = -TH_R(0.5) * lo[1];
  memcpy(tilted, start, sizeof tilted);
  tilted[4] = s;
  if (!(s > 0) || th_m_check_limits(tilted) != TH_OK) {
    printf("wrist_singularity: skipped (sin q5 = 0 is outside this model's wrist limits)\n");
    return failures ? 1 : 0;
  }
  defaults(&cfg, tilted);
  tilted[4] = -s;
  TH_GEN(fk, tilted, cfg.target_p, r1);
  th_rot_to_quat(r1, cfg.target_quat);
  failures += run("wrist_singularity", &cfg);
  return failures ? 1 : 0;
}
