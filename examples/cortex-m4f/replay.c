/* Replays recorded control cycles through the harness core, as a controller on the robot would
 * run them: per cycle, the measured leg lengths and rates go through th_cldk_step to the
 * estimate of x_p; x is completed with the measured wrist angles and rates; th_path_eval gives
 * the desired motion and th_ctrl_step the actuator forces tau, which are printed.
 *
 * The same source builds for the Cortex-M4F (platform_m4f.c: under QEMU, with instruction
 * counts and the stack high-water mark of each cycle) and for a host (platform_host.c), in
 * float or double (-Dcasadi_real=float), so that the outputs can be compared bit for bit.
 *
 * Input (written by tricept/mcu.py, little-endian): the 8 bytes "TRREPLAY", five uint32
 * (version 1, sizeof(th_real), REPLAY_N_CONFIG, number of records, REPLAY_N_FIELDS), the
 * configuration (REPLAY_N_CONFIG th_real, order below), then the records, each
 * t, q1..q6, qdot1..qdot6, h (6): REPLAY_N_FIELDS th_real.
 *
 * Output, one line per item:
 *   replay <real> <records>
 *   calib <ticks of an empty reading> <ticks of 1000 nops>
 *   cycle <k> <tau1..tau6 as hex bits> <ticks cldk> <ticks path> <ticks ctrl> <ticks empty> <stack bytes>
 *   done <cycles>
 * or "error <k> <stage> <status>" (exit status 4) / "input <what>" (exit status 2). */
#include <stdint.h>
#include <string.h>

#include "platform.h"
#include "th_cldk.h"
#include "th_ctrl.h"
#include "th_path.h"

#define REPLAY_N_CONFIG 57
#define REPLAY_N_FIELDS 19
#define REPLAY_VERSION 1u

#ifndef REPLAY_RECORDS
#if TH_REAL_IS_FLOAT
#define REPLAY_RECORDS "replay_records_float.bin"
#else
#define REPLAY_RECORDS "replay_records_double.bin"
#endif
#endif

/* The configuration block: what th_sim_run was given for the recorded run. */
typedef struct {
  th_real p0[3], quat0[4], target_p[3], target_quat[4], move_time;
  th_cldk_options cldk;
  th_real x_p0[3];
  th_ctrl_params ctrl;
} replay_config;

static void copy3(th_real* dst, const th_real* src) { memcpy(dst, src, 3 * sizeof *dst); }

static void parse_config(const th_real* c, replay_config* cfg) {
  th_real* groups[10];
  int i;
  memset(cfg, 0, sizeof *cfg);
  cfg->ctrl.dt = cfg->cldk.dt = c[0];
  cfg->move_time = c[1];
  copy3(cfg->p0, c + 2);
  memcpy(cfg->quat0, c + 5, 4 * sizeof(th_real));
  copy3(cfg->target_p, c + 9);
  memcpy(cfg->target_quat, c + 12, 4 * sizeof(th_real));
  copy3(cfg->x_p0, c + 16);
  cfg->cldk.variant = (int)c[19];
  cfg->cldk.integrator = (int)c[20];
  cfg->cldk.gain = c[21];
  cfg->cldk.min_rcond = c[22];
  cfg->cldk.check_limits = (int)c[23];
  groups[0] = cfg->ctrl.kp_position;
  groups[1] = cfg->ctrl.kd_position;
  groups[2] = cfg->ctrl.kp_orientation;
  groups[3] = cfg->ctrl.kd_orientation;
  groups[4] = cfg->ctrl.mass;
  groups[5] = cfg->ctrl.damping;
  groups[6] = cfg->ctrl.stiffness;
  groups[7] = cfg->ctrl.rot_mass;
  groups[8] = cfg->ctrl.rot_damping;
  groups[9] = cfg->ctrl.rot_stiffness;
  for (i = 0; i < 10; ++i) copy3(groups[i], c + 24 + 3 * i);
  cfg->ctrl.min_rcond = c[54];
  cfg->ctrl.singular_policy = (int)c[55];
  cfg->ctrl.damping_factor = c[56];
}

static void say(const char* a, long b) {
  char line[96], *p = line;
  p = plat_fmt_str(p, a);
  p = plat_fmt_int(p, b);
  plat_fmt_str(p, "\n");
  plat_puts(line);
}

static int error(long k, const char* stage, int st) {
  char line[96], *p = line;
  p = plat_fmt_str(p, "error ");
  p = plat_fmt_int(p, k);
  p = plat_fmt_str(p, " ");
  p = plat_fmt_str(p, stage);
  p = plat_fmt_str(p, " ");
  p = plat_fmt_int(p, st);
  plat_fmt_str(p, "\n");
  plat_puts(line);
  return 4;
}

static int replay(const char* path) {
  static th_real config[REPLAY_N_CONFIG];
  replay_config cfg;
  th_cldk_state cldk;
  th_ctrl_state ctrl;
  th_frame_motion desired;
  char magic[8], line[256], *p;
  uint32_t head[5];
  long k;
  int st, i;

  plat_init();
  if (plat_open(path) != 0 || plat_read(magic, 8) != 0 || memcmp(magic, "TRREPLAY", 8) != 0 ||
      plat_read(head, sizeof head) != 0) {
    plat_puts("input cannot read the records file\n");
    return 2;
  }
  if (head[0] != REPLAY_VERSION || head[1] != sizeof(th_real) || head[2] != REPLAY_N_CONFIG ||
      head[4] != REPLAY_N_FIELDS || plat_read(config, sizeof config) != 0) {
    plat_puts("input records of another version or precision\n");
    return 2;
  }
  parse_config(config, &cfg);
  if ((st = th_cldk_init(&cldk, &cfg.cldk, cfg.x_p0)) != TH_OK) return error(-1, "cldk_init", st);
  if ((st = th_path_eval(cfg.p0, cfg.quat0, cfg.target_p, cfg.target_quat, cfg.move_time, 0, &desired)) != TH_OK)
    return error(-1, "path_init", st);
  if ((st = th_ctrl_init(&ctrl, &cfg.ctrl, &desired)) != TH_OK) return error(-1, "ctrl_init", st);

  p = plat_fmt_str(line, "replay ");
  p = plat_fmt_str(p, TH_REAL_IS_FLOAT ? "float " : "double ");
  p = plat_fmt_uint(p, head[3]);
  plat_fmt_str(p, "\n");
  plat_puts(line);
  plat_put_calibration(line);

  for (k = 0; k < (long)head[3]; ++k) {
    th_real rec[REPLAY_N_FIELDS], x[6], xdot[6], tau[6];
    uint32_t t0, t1, t2, t3, e0, e1;
    uintptr_t sp;
    size_t stack;
    const th_real* q = rec + 1;
    const th_real* qdot = rec + 7;
    const th_real* h = rec + 13;
    if (plat_read(rec, sizeof rec) != 0) {
      plat_puts("input the records file is short\n");
      return 2;
    }
    sp = plat_stack_paint();
    /* The control cycle, with a counter reading between its three parts. */
    t0 = plat_counter();
    st = th_cldk_step(&cldk, q, qdot, x, xdot);
    t1 = plat_counter();
    if (st != TH_OK) return error(k, "cldk", st);
    for (i = 3; i < 6; ++i) {
      x[i] = q[i];
      xdot[i] = qdot[i];
    }
    st = th_path_eval(cfg.p0, cfg.quat0, cfg.target_p, cfg.target_quat, cfg.move_time, rec[0], &desired);
    t2 = plat_counter();
    if (st != TH_OK) return error(k, "path", st);
    st = th_ctrl_step(&ctrl, x, xdot, h, &desired, tau, 0);
    t3 = plat_counter();
    if (st != TH_OK) return error(k, "ctrl", st);
    stack = plat_stack_used(sp);
    e0 = plat_counter();
    e1 = plat_counter();

    p = plat_fmt_str(line, "cycle ");
    p = plat_fmt_int(p, k);
    for (i = 0; i < 6; ++i) {
      p = plat_fmt_str(p, " ");
      p = plat_fmt_hex(p, &tau[i], sizeof tau[i]);
    }
    p = plat_fmt_str(p, " ");
    p = plat_fmt_uint(p, plat_ticks(t0, t1));
    p = plat_fmt_str(p, " ");
    p = plat_fmt_uint(p, plat_ticks(t1, t2));
    p = plat_fmt_str(p, " ");
    p = plat_fmt_uint(p, plat_ticks(t2, t3));
    p = plat_fmt_str(p, " ");
    p = plat_fmt_uint(p, plat_ticks(e0, e1));
    p = plat_fmt_str(p, " ");
    p = plat_fmt_uint(p, (unsigned long)stack);
    plat_fmt_str(p, "\n");
    plat_puts(line);
  }
  say("done ", k);
  return 0;
}

#if defined(__arm__)
int main(void) { return replay(REPLAY_RECORDS); }
#else
int main(int argc, char** argv) { return replay(argc > 1 ? argv[1] : REPLAY_RECORDS); }
#endif
