/* The API contract of every public harness function: bad input gets the documented status,
 * the state is byte-for-byte unchanged and the outputs keep their sentinel values. */
#include <string.h>

#include "check.h"
#include "th.h"
#include "th_math.h"
#include "th_model.h"

#define SENTINEL TH_R(12345.0)

static void fill(th_real* v, int n) {
  int i;
  for (i = 0; i < n; ++i) v[i] = SENTINEL;
}

static int untouched(const th_real* v, int n) {
  int i;
  for (i = 0; i < n; ++i)
    if (v[i] != SENTINEL) return 0;
  return 1;
}

/* home tilted in alpha (or else beta), r and the wrist unchanged, until a leg leaves its stroke:
 * a pose that breaks the leg limits alone, derived from this model's limits. */
static int legs_beyond(const th_real home[6], th_real out[6]) {
  int axis, k, i;
  for (axis = 0; axis < 2; ++axis)
    for (k = 1; k <= 300; ++k) {
      th_real q[3];
      memcpy(out, home, 6 * sizeof *home);
      out[axis] = home[axis] + TH_R(0.01) * k;
      TH_GEN(ik, out, q);
      for (i = 0; i < 3; ++i)
        if (q[i] < TH_LEG_MIN || q[i] > TH_LEG_MAX) return 1;
    }
  return 0;
}

int main(void) {
  const th_real home[6] = TM_MACRO(HOME_INIT);
  const th_real zero6[6] = {0, 0, 0, 0, 0, 0};
  th_real q[3], qd[3] = {0, 0, 0}, out3a[3], out3b[3], out6[6], gain;
  th_cldk_options opt;
  th_cldk_state cs, cs_before;
  th_ctrl_state ct, ct_before;
  th_ctrl_params par;
  th_frame_motion d, m;
  th_environment env;
  th_real p_e[3], r_e[9];
  int i, k;

  th_ctrl_default_params(TH_R(1e-3), &par);
  /* Zeroed so that their padding is defined for the byte comparisons below. */
  memset(&opt, 0, sizeof opt);
  memset(&cs, 0, sizeof cs);
  memset(&ct, 0, sizeof ct);
  TH_GEN(ik, home, q);
  TH_GEN(fk, home, p_e, r_e);
  memset(&d, 0, sizeof d);
  memcpy(d.p, p_e, sizeof p_e);
  th_rot_to_quat(r_e, d.quat);

  /* --- CLDK options and gain */
  CHECK(th_cldk_default_options(TH_CLDK_INVERSE, TH_R(1e-3), 0) == TH_E_NULL, "NULL options");
  CHECK(th_cldk_default_options(TH_CLDK_INVERSE, NAN, &opt) == TH_E_NONFINITE, "NaN dt");
  CHECK(th_cldk_default_options(TH_CLDK_INVERSE, -TH_R(1e-3), &opt) == TH_E_PARAM, "negative dt");
  CHECK(th_cldk_default_options(9, TH_R(1e-3), &opt) == TH_E_PARAM, "unknown variant");
  gain = SENTINEL;
  CHECK(th_cldk_transpose_gain(home, TH_R(0.0), &gain) == TH_E_PARAM && gain == SENTINEL, "zero dt gain");
  {
    const th_real bad[3] = {TH_R(0.0), INFINITY, TH_R(0.8)};
    CHECK(th_cldk_transpose_gain(bad, TH_R(1e-3), &gain) == TH_E_NONFINITE && gain == SENTINEL, "inf x_p gain");
  }

  /* --- CLDK init and step */
  th_cldk_default_options(TH_CLDK_INVERSE, TH_R(1e-3), &opt);
  CHECK(th_cldk_init(&cs, &opt, home) == TH_OK, "init");
  memcpy(&cs_before, &cs, sizeof cs);
  {
    th_cldk_options bad = opt;
    th_cldk_state fresh;
    memset(&fresh, 0x5a, sizeof fresh);
    memcpy(&cs_before, &fresh, sizeof fresh);
    bad.integrator = 7;
    CHECK(th_cldk_init(&fresh, &bad, home) == TH_E_PARAM, "unknown integrator");
    bad = opt;
    bad.min_rcond = 2;
    CHECK(th_cldk_init(&fresh, &bad, home) == TH_E_PARAM, "min_rcond >= 1");
    bad = opt;
    bad.gain = INFINITY;
    CHECK(th_cldk_init(&fresh, &bad, home) == TH_E_NONFINITE, "inf gain");
    {
      th_real far[3];
      memcpy(far, home, sizeof far);
      far[2] = TH_RADIAL_MAX + TH_R(0.1);
      CHECK(th_cldk_init(&fresh, &opt, far) == TH_E_RANGE, "r beyond limit");
    }
    CHECK(memcmp(&fresh, &cs_before, sizeof fresh) == 0, "state written by a failed init");
  }
  memcpy(&cs_before, &cs, sizeof cs);
  fill(out3a, 3);
  fill(out3b, 3);
  CHECK(th_cldk_step(&cs, 0, qd, out3a, out3b) == TH_E_NULL, "NULL q");
  {
    th_real bad[3];
    memcpy(bad, q, sizeof bad);
    bad[2] = NAN;
    CHECK(th_cldk_step(&cs, bad, qd, out3a, out3b) == TH_E_NONFINITE, "NaN q");
    memcpy(bad, q, sizeof bad);
    bad[1] = TH_LEG_MIN - TH_R(1e-3);
    CHECK_AS_READINGS(bad); /* below the limit as a joint value, whatever the offsets */
    CHECK(th_cldk_step(&cs, bad, qd, out3a, out3b) == TH_E_RANGE, "leg below limit");
    bad[0] = -INFINITY;
    CHECK(th_cldk_step(&cs, q, bad, out3a, out3b) == TH_E_NONFINITE, "inf qdot");
  }
  CHECK(memcmp(&cs, &cs_before, sizeof cs) == 0, "CLDK state changed on error");
  CHECK(untouched(out3a, 3) && untouched(out3b, 3), "CLDK outputs touched on error");

  /* --- path */
  memcpy(&m, &d, sizeof m);
  fill(m.p, 3);
  {
    th_frame_motion sentinel_m;
    th_real bad_q[4];
    memcpy(&sentinel_m, &m, sizeof m);
    memcpy(bad_q, d.quat, sizeof bad_q);
    bad_q[1] += TH_R(0.01);
    CHECK(th_path_eval(d.p, d.quat, d.p, bad_q, TH_R(1.0), TH_R(0.5), &m) == TH_E_NOT_UNIT, "non-unit target");
    CHECK(th_path_eval(d.p, d.quat, d.p, d.quat, TH_R(0.0), TH_R(0.5), &m) == TH_E_PARAM, "zero move time");
    CHECK(th_path_eval(d.p, d.quat, d.p, d.quat, TH_R(1.0), NAN, &m) == TH_E_NONFINITE, "NaN time");
    CHECK(memcmp(&m, &sentinel_m, sizeof m) == 0, "path output touched on error");
  }

  /* --- controller */
  {
    th_ctrl_params sentinel_p;
    memset(&sentinel_p, 0x5a, sizeof sentinel_p);
    memcpy(&ct_before, &sentinel_p, sizeof sentinel_p); /* reused as scratch */
    CHECK(th_ctrl_default_params(NAN, &sentinel_p) == TH_E_NONFINITE, "NaN dt defaults");
    CHECK(th_ctrl_default_params(0, &sentinel_p) == TH_E_PARAM, "zero dt defaults");
    CHECK(memcmp(&sentinel_p, &ct_before, sizeof sentinel_p) == 0, "defaults written on error");
    CHECK(th_ctrl_default_params(TH_R(1e-3), 0) == TH_E_NULL, "NULL defaults");
  }
  CHECK(th_ctrl_init(&ct, &par, &d) == TH_OK, "ctrl init");
  {
    th_ctrl_params bad = par;
    th_ctrl_state fresh;
    memset(&fresh, 0x5a, sizeof fresh);
    memcpy(&ct_before, &fresh, sizeof fresh);
    bad.rot_damping[2] = -1;
    CHECK(th_ctrl_init(&fresh, &bad, &d) == TH_E_PARAM, "negative damping");
    bad = par;
    bad.dt = 0;
    CHECK(th_ctrl_init(&fresh, &bad, &d) == TH_E_PARAM, "zero dt");
    bad = par;
    bad.kd_orientation[0] = NAN;
    CHECK(th_ctrl_init(&fresh, &bad, &d) == TH_E_NONFINITE, "NaN gain");
    bad = par;
    bad.damping_factor = 0;
    CHECK(th_ctrl_init(&fresh, &bad, &d) == TH_E_PARAM, "zero damping factor with the damped policy");
    CHECK(memcmp(&fresh, &ct_before, sizeof fresh) == 0, "state written by a failed ctrl init");
  }
  memcpy(&ct_before, &ct, sizeof ct);
  fill(out6, 6);
  {
    th_real bad[6];
    th_frame_motion bd = d;
    CHECK(th_ctrl_step(&ct, home, zero6, zero6, &d, 0, 0) == TH_E_NULL, "NULL tau");
    memcpy(bad, home, sizeof bad);
    bad[4] = TM_MACRO(Q5_MAX) + TH_R(0.1);
    CHECK(th_ctrl_step(&ct, bad, zero6, zero6, &d, out6, 0) == TH_E_RANGE, "wrist beyond limit");
    if (legs_beyond(home, bad))
      CHECK(th_ctrl_step(&ct, bad, zero6, zero6, &d, out6, 0) == TH_E_RANGE, "legs beyond limits");
    else
      printf("test_contract: legs-beyond-limits check skipped (no tilt of home takes a leg out of its stroke)\n");
    memcpy(bad, zero6, sizeof bad);
    bad[3] = NAN;
    CHECK(th_ctrl_step(&ct, home, zero6, bad, &d, out6, 0) == TH_E_NONFINITE, "NaN wrench");
    CHECK(th_ctrl_step(&ct, home, bad, zero6, &d, out6, 0) == TH_E_NONFINITE, "NaN xdot");
    bd.quat[0] = TH_R(0.5);
    CHECK(th_ctrl_step(&ct, home, zero6, zero6, &bd, out6, 0) == TH_E_NOT_UNIT, "non-unit desired");
    bd = d;
    bd.wdot[1] = INFINITY;
    CHECK(th_ctrl_step(&ct, home, zero6, zero6, &bd, out6, 0) == TH_E_NONFINITE, "inf desired");
  }
  CHECK(memcmp(&ct, &ct_before, sizeof ct) == 0, "controller state changed on error");
  CHECK(untouched(out6, 6), "tau touched on error");
  /* The refuse policy at a singular J_e: the wrist at q5 = 0, where the model's limits allow it. */
  {
    th_real sing[6];
    th_ctrl_params refuse = par;
    th_ctrl_state rs;
    refuse.singular_policy = TH_SINGULAR_REFUSE;
    memcpy(sing, home, sizeof sing);
    sing[4] = 0;
    if (th_m_check_limits(sing) != TH_OK) {
      printf("test_contract: singular-J_e checks skipped (q5 = 0 is outside this model's limits)\n");
      goto contact;
    }
    CHECK(th_ctrl_init(&rs, &refuse, &d) == TH_OK, "refuse init");
    memcpy(&ct_before, &rs, sizeof rs);
    CHECK(th_ctrl_step(&rs, sing, zero6, zero6, &d, out6, 0) == TH_E_SINGULAR, "singular J_e not refused");
    CHECK(memcmp(&rs, &ct_before, sizeof rs) == 0 && untouched(out6, 6), "refusal changed state or output");
    CHECK(th_ctrl_step(&ct, sing, zero6, zero6, &d, out6, 0) == TH_OK, "damped policy failed at the singularity");
    CHECK(th_all_finite(out6, 6), "damped tau not finite");
  }

contact:
  /* --- contact and plant */
  memset(&env, 0, sizeof env);
  env.n_planes = 1;
  env.planes[0].normal[2] = -1;
  env.planes[0].point[2] = p_e[2] - TH_R(0.01);
  env.planes[0].stiffness = TH_R(1e4);
  fill(out6, 6);
  env.planes[0].stiffness = -1;
  CHECK(th_contact_wrench(&env, p_e, zero6, 0, out6) == TH_E_PARAM, "negative plane stiffness");
  env.planes[0].stiffness = TH_R(1e4);
  env.planes[0].normal[2] = 0;
  CHECK(th_contact_wrench(&env, p_e, zero6, 0, out6) == TH_E_PARAM, "zero normal");
  env.planes[0].normal[2] = -1;
  env.n_planes = TH_MAX_PLANES + 1;
  CHECK(th_contact_wrench(&env, p_e, zero6, 0, out6) == TH_E_CAPACITY, "too many planes");
  env.n_planes = 1;
  env.n_disturbances = 1;
  env.disturbances[0].wrench[4] = NAN;
  CHECK(th_contact_wrench(&env, p_e, zero6, 0, out6) == TH_E_NONFINITE, "NaN disturbance");
  CHECK(untouched(out6, 6), "wrench touched on error");
  env.n_disturbances = 0;
  CHECK(th_contact_wrench(&env, p_e, zero6, 0, out6) == TH_OK && out6[2] > 0, "contact force into the plane");
  fill(out6, 6);
  {
    th_real bad[6];
    memcpy(bad, zero6, sizeof bad);
    bad[5] = NAN;
    CHECK(th_plant_accel(TH_MODEL_APPROXIMATE, home, zero6, bad, zero6, out6) == TH_E_NONFINITE, "NaN tau");
    CHECK(th_plant_accel(TH_MODEL_APPROXIMATE, home, zero6, zero6, 0, out6) == TH_E_NULL, "NULL h");
    CHECK(th_plant_accel(2, home, zero6, zero6, zero6, out6) == TH_E_PARAM, "unknown plant model");
    CHECK(untouched(out6, 6), "xddot touched on error");
    {
      int exact = -1;
      CHECK(th_exact_model_available(&exact) == TH_OK && exact == TH_HAS_EXACT, "exact model availability");
      CHECK(th_plant_accel(TH_MODEL_EXACT, home, zero6, zero6, zero6, out6) == (exact ? TH_OK : TH_E_PARAM),
            "exact plant with or without the exact model");
    }
  }

  /* --- simulation configuration, names, sizes */
  {
    th_sim_config cfg;
    long rows = -1, done = -1;
    th_real buf[TH_SIM_COLUMNS * 4];
    const char* name = 0;
    long sizes[TH_ABI_STRUCTS];
    memset(&cfg, 0, sizeof cfg);
    cfg.duration = TH_R(1e-3);
    cfg.dt = TH_R(1e-2);
    CHECK(th_sim_rows(&cfg, &rows) == TH_E_PARAM && rows == -1, "dt longer than the run");
    cfg.dt = NAN;
    CHECK(th_sim_rows(&cfg, &rows) == TH_E_NONFINITE && rows == -1, "NaN dt");
    cfg.duration = TH_R(3e-3);
    cfg.dt = TH_R(1e-3);
    cfg.substeps = 1;
    CHECK(th_sim_rows(&cfg, &rows) == TH_E_PARAM, "output_every 0");
    cfg.output_every = 1;
    CHECK(th_sim_run(&cfg, buf, 2, &done, 0) == TH_E_CAPACITY && done == 0, "too small an output buffer");
    memcpy(cfg.x0, home, sizeof cfg.x0);
    cfg.x0[4] = TM_MACRO(Q5_MAX) + 1;
    CHECK(th_sim_run(&cfg, buf, 4, &done, 0) == TH_E_RANGE && done == 0, "initial state beyond limits");
    memcpy(cfg.x0, home, sizeof cfg.x0);
    cfg.osc_frequency = NAN;
    CHECK(th_sim_run(&cfg, buf, 4, &done, 0) == TH_E_NONFINITE && done == 0, "NaN oscillation");
    CHECK(th_sim_column_name(TH_SIM_COLUMNS, &name) == TH_E_PARAM && name == 0, "column past the end");
    CHECK(th_sim_column_name(0, &name) == TH_OK && strcmp(name, "t") == 0, "first column");
    CHECK(th_status_message(TH_E_SINGULAR, 0) == TH_E_NULL, "NULL message");
    CHECK(th_abi_sizes(0) == TH_E_NULL, "NULL sizes");
    CHECK(th_abi_sizes(sizes) == TH_OK && sizes[0] == (long)sizeof(th_cldk_options), "abi sizes");
    for (k = 0; k <= TH_E_SENSOR; ++k) CHECK(th_status_message(k, &name) == TH_OK && name[0], "message %d", k);
  }
  (void)i;
  CHECK_DONE("test_contract");
}
