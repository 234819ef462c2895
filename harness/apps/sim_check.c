/* A closed-loop simulation in plain C, for the memory-safety runs (ASan, UBSan, valgrind):
 * contact with a compliant plane plus a moment disturbance, then a crossing of the wrist
 * singularity with the damped inverse. Exits non-zero on any error or non-finite output. */
#include <stdio.h>
#include <string.h>

#include "th.h"
#include "th_math.h"
#include "th_model.h"

#define ROWS 2001
static double out[ROWS * TH_SIM_COLUMNS];

static void defaults(th_sim_config* cfg, const double x0[6]) {
  memset(cfg, 0, sizeof *cfg);
  cfg->duration = 2.0;
  cfg->dt = 1e-3;
  cfg->substeps = 2;
  cfg->output_every = 1;
  memcpy(cfg->x0, x0, 6 * sizeof *x0);
  cfg->move_time = 1.0;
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
         stats.max_abs_tau_legs, stats.max_abs_tau_wrist, stats.damped_cycles);
  return 0;
}

int main(void) {
  const double home[6] = TM_MACRO(HOME_INIT);
  double r0[9], tilted[6], r1[9];
  th_sim_config cfg;
  int failures = 0;

  defaults(&cfg, home);
  th_m_fk(home, cfg.target_p, r0);
  th_rot_to_quat(r0, cfg.target_quat);
  cfg.target_p[2] += 0.06;
  cfg.env.n_planes = 1;
  cfg.env.planes[0].point[2] = cfg.target_p[2] - 0.03;
  cfg.env.planes[0].normal[2] = -1;
  cfg.env.planes[0].stiffness = 5e4;
  cfg.env.planes[0].damping = 100;
  cfg.env.n_disturbances = 1;
  cfg.env.disturbances[0].t_start = 1.2;
  cfg.env.disturbances[0].t_end = 1.6;
  cfg.env.disturbances[0].wrench[3] = 5;
  failures += run("contact", &cfg);

  /* From q5 = +0.3 to the pose of q5 = -0.3: the path passes through sin q5 = 0. */
  memcpy(tilted, home, sizeof tilted);
  tilted[4] = 0.3;
  defaults(&cfg, tilted);
  tilted[4] = -0.3;
  th_m_fk(tilted, cfg.target_p, r1);
  th_rot_to_quat(r1, cfg.target_quat);
  failures += run("wrist_singularity", &cfg);
  return failures ? 1 : 0;
}
