/* The measurement supervisor alone (th_monitor.h): each fault kind accepted, substituted or
 * stopped; counts reset on recovery; the state unchanged on a NULL or invalid argument. */
#include <string.h>

#include "check.h"
#include "th.h"
#include "th_math.h"
#include "th_model.h"

#define N TH_MONITOR_CHANNELS

static th_monitor_options opt;

static void fill(th_real v[N], th_real value) {
  int i;
  for (i = 0; i < N; ++i) {
    v[i] = value;
  }
}

static void all_fresh(int f[N]) {
  int i;
  for (i = 0; i < N; ++i) {
    f[i] = 1;
  }
}

static int same_state(const th_monitor_state* a, const th_monitor_state* b) {
  return memcmp(a, b, sizeof *a) == 0;
}

/* A channel fed the prediction itself every cycle is accepted; one cycle with the given
 * corruption is substituted and counted; the good reading after it resets the count. */
static void one_fault(int ch, int kind) {
  th_monitor_state s;
  th_monitor_diag d;
  th_real init[N], r[N], p[N], acc[N];
  int f[N];
  int k;
  const th_real gate0 = opt.noise[ch] + (opt.rate[ch] * opt.dt);
  fill(init, TH_R(0.1));
  CHECK(th_monitor_init(&s, &opt, init) == TH_OK, "init");
  for (k = 0; k < 3; ++k) {
    /* a prediction that moves by 1.5 noise bounds a cycle: a moving channel */
    fill(p, TH_R(0.1) + ((th_real)(k + 1) * TH_R(1.5) * opt.noise[ch]));
    memcpy(r, p, sizeof r);
    all_fresh(f);
    if (k == 1) {
      if (kind == (int)TH_READING_STALE) {
        f[ch] = 0;
      } else if (kind == (int)TH_READING_NONFINITE) {
        r[ch] = (th_real)NAN;
      } else if (kind == (int)TH_READING_GATE) {
        r[ch] = p[ch] + (TH_R(1.5) * gate0);
      } else {
        r[ch] = s.raw[ch]; /* frozen: the previous reading again while the prediction moved */
      }
    }
    CHECK(th_monitor_check(&s, r, f, p, acc, &d) == TH_OK, "check ch %d kind %d cycle %d", ch, kind, k);
    CHECK(th_all_finite(acc, N) != 0, "accepted finite");
    if (k == 1) {
      CHECK(d.reason[ch] == kind && d.degraded == (1U << (unsigned int)ch) && d.mode == (int)TH_MONITOR_HOLD,
            "ch %d kind %d: reason %d degraded %x mode %d", ch, kind, d.reason[ch], d.degraded, d.mode);
      CHECK(acc[ch] == p[ch] && s.count[ch] == 1, "ch %d substituted by the prediction, counted", ch);
    } else {
      CHECK(d.degraded == 0U && d.mode == (int)TH_MONITOR_NORMAL && acc[ch] == r[ch] && s.count[ch] == 0,
            "ch %d kind %d cycle %d accepted (degraded %x)", ch, kind, k, d.degraded);
    }
  }
}

/* A channel that fails for good: held for hold_cycles, then stop (legs, wrist) or zeroed (wrench). */
static void budget(int ch, int wrench_stop) {
  th_monitor_options o = opt;
  th_monitor_state s, before;
  th_monitor_diag d;
  th_real init[N], r[N], p[N], acc[N], acc_before[N];
  int f[N];
  int k;
  th_status st = TH_OK;
  const int degrades = ((ch >= TH_MONITOR_FIRST_WRENCH) && (wrench_stop == 0)) ? 1 : 0;
  o.hold_cycles = 5;
  o.wrench_stop = wrench_stop;
  fill(init, TH_R(0.0));
  CHECK(th_monitor_init(&s, &o, init) == TH_OK, "init");
  fill(p, TH_R(0.0));
  for (k = 1; k <= (o.hold_cycles + 3); ++k) {
    fill(r, TH_R(0.0));
    all_fresh(f);
    f[ch] = 0;
    before = s;
    fill(acc, TH_R(-7.0));
    memcpy(acc_before, acc, sizeof acc);
    st = th_monitor_check(&s, r, f, p, acc, &d);
    if (k <= o.hold_cycles) {
      CHECK(st == TH_OK && d.mode == (int)TH_MONITOR_HOLD && d.count[ch] == k, "ch %d held at cycle %d", ch, k);
    } else if (degrades != 0) {
      CHECK(st == TH_OK && d.mode == (int)TH_MONITOR_DEGRADE && acc[ch] == TH_R(0.0) &&
                d.zeroed == (1U << (unsigned int)ch),
            "wrench ch %d zeroed beyond its budget (cycle %d, status %d)", ch, k, (int)st);
    } else {
      CHECK(st == TH_E_SENSOR && d.mode == (int)TH_MONITOR_STOP && d.channel == ch, "ch %d stops at cycle %d", ch, k);
      CHECK(same_state(&s, &before) && memcmp(acc, acc_before, sizeof acc) == 0,
            "state and output untouched on TH_E_SENSOR");
    }
  }
  /* recovery: a good reading resets the count (a zeroed wrench channel comes back) */
  fill(r, TH_R(0.0));
  all_fresh(f);
  st = th_monitor_check(&s, r, f, p, acc, &d);
  CHECK(st == TH_OK && d.mode == (int)TH_MONITOR_NORMAL && s.count[ch] == 0, "ch %d recovers (status %d)", ch, (int)st);
}

int main(void) {
  th_monitor_state s, before;
  th_monitor_diag d;
  th_real init[N], r[N], p[N], acc[N], rates[3] = {TH_R(0.0), TH_R(0.0), TH_R(0.0)};
  int f[N];
  int ch, kind;
  const char* msg = 0;
  th_cldk_state cldk;
  th_cldk_options co;
  static const th_real home[6] = TM_MACRO(HOME_INIT);

  CHECK(th_monitor_default_options(TH_R(1e-3), &opt) == TH_OK && opt.hold_cycles == 20, "defaults at 1 ms");
  CHECK(th_monitor_default_options(TH_R(0.0), &opt) == TH_E_PARAM, "dt 0");
  CHECK(th_monitor_default_options(TH_R(1e-3), 0) == TH_E_NULL, "NULL options");
  CHECK(th_monitor_default_options(TH_R(1e-3), &opt) == TH_OK, "defaults");
  CHECK(th_status_message(TH_E_SENSOR, &msg) == TH_OK && msg != 0 && strstr(msg, "sensor") != 0, "message");

  for (ch = 0; ch < N; ++ch) {
    for (kind = (int)TH_READING_STALE; kind <= (int)TH_READING_FROZEN; ++kind) {
      one_fault(ch, kind);
    }
    budget(ch, 0);
    budget(ch, 1);
  }

  /* A wrench channel's gate widens while it is substituted: a true step of 1.5 gates is taken
   * at the second cycle. */
  fill(init, TH_R(0.0));
  CHECK(th_monitor_init(&s, &opt, init) == TH_OK, "init");
  fill(p, TH_R(0.0));
  fill(r, TH_R(0.0));
  all_fresh(f);
  r[TH_CH_FZ] = TH_R(1.5) * (opt.noise[TH_CH_FZ] + (opt.rate[TH_CH_FZ] * opt.dt));
  CHECK(th_monitor_check(&s, r, f, p, acc, &d) == TH_OK && d.reason[TH_CH_FZ] == (int)TH_READING_GATE, "step gated");
  CHECK(th_monitor_check(&s, r, f, p, acc, &d) == TH_OK && d.reason[TH_CH_FZ] == (int)TH_READING_ACCEPTED &&
            acc[TH_CH_FZ] == r[TH_CH_FZ],
        "step taken once the gate has widened");

  /* A frozen reading while the prediction does not move is accepted (at rest a stuck sensor is
   * right), and a diag may be NULL. */
  CHECK(th_monitor_check(&s, r, f, p, acc, 0) == TH_OK, "at rest, NULL diag");

  /* readings and accepted may be the same array: a NaN replaced in place. */
  fill(r, TH_R(0.0));
  r[TH_CH_Q3] = (th_real)NAN;
  CHECK(th_monitor_check(&s, r, f, p, r, &d) == TH_OK && r[TH_CH_Q3] == p[TH_CH_Q3] && isfinite(s.raw[TH_CH_Q3]),
        "in place");
  fill(r, TH_R(0.0));

  /* Invalid arguments: the state and outputs unchanged. */
  before = s;
  fill(acc, TH_R(-3.0));
  CHECK(th_monitor_check(0, r, f, p, acc, &d) == TH_E_NULL, "NULL state");
  CHECK(th_monitor_check(&s, 0, f, p, acc, &d) == TH_E_NULL, "NULL readings");
  CHECK(th_monitor_check(&s, r, 0, p, acc, &d) == TH_E_NULL, "NULL fresh");
  CHECK(th_monitor_check(&s, r, f, 0, acc, &d) == TH_E_NULL, "NULL prediction");
  CHECK(th_monitor_check(&s, r, f, p, 0, &d) == TH_E_NULL, "NULL accepted");
  p[TH_CH_Q2] = (th_real)NAN;
  CHECK(th_monitor_check(&s, r, f, p, acc, &d) == TH_E_NONFINITE, "non-finite prediction");
  CHECK(same_state(&s, &before) && acc[0] == TH_R(-3.0), "state and output unchanged on errors");
  {
    th_monitor_options bad = opt;
    bad.hold_cycles = 0;
    CHECK(th_monitor_init(&s, &bad, init) == TH_E_PARAM, "hold budget 0");
    bad = opt;
    bad.rate[TH_CH_Q4] = TH_R(0.0);
    CHECK(th_monitor_init(&s, &bad, init) == TH_E_PARAM, "rate 0");
    bad = opt;
    bad.noise[TH_CH_MUX] = TH_R(-1.0);
    CHECK(th_monitor_init(&s, &bad, init) == TH_E_PARAM, "negative noise");
    bad = opt;
    bad.dt = (th_real)NAN;
    CHECK(th_monitor_init(&s, &bad, init) == TH_E_NONFINITE, "NaN dt");
    init[TH_CH_FY] = (th_real)INFINITY;
    CHECK(th_monitor_init(&s, &opt, init) == TH_E_NONFINITE, "infinite initial value");
    CHECK(th_monitor_init(0, &opt, init) == TH_E_NULL && th_monitor_init(&s, 0, init) == TH_E_NULL &&
              th_monitor_init(&s, &opt, 0) == TH_E_NULL,
          "NULL init arguments");
    CHECK(same_state(&s, &before), "state unchanged by a refused init");
  }

  /* The prediction: the legs' k(x_p) at the CLDK's estimate (less the offsets), the wrist's last
   * value plus rate dt, the wrench's last value. */
  {
    static const th_real offsets[3] = TM_MACRO(LEG_OFFSETS_INIT);
    th_real q_p[3];
    int i;
    CHECK(th_cldk_default_options(TH_CLDK_INVERSE, opt.dt, &co) == TH_OK && th_cldk_init(&cldk, &co, home) == TH_OK,
          "cldk");
    fill(init, TH_R(0.25));
    CHECK(th_monitor_init(&s, &opt, init) == TH_OK, "init");
    rates[1] = TH_R(2.0);
    CHECK(th_monitor_predict(&s, &cldk, rates, p) == TH_OK, "predict");
    CHECK(TH_GEN(ik, home, q_p) == TH_OK, "ik");
    for (i = 0; i < 3; ++i) {
      CHECK_CLOSE(p[i], q_p[i] - offsets[i], TOL(1e-12, 1e-6));
    }
    CHECK_CLOSE(p[TH_CH_Q5], TH_R(0.25) + (TH_R(2.0) * opt.dt), TOL(1e-12, 1e-6));
    CHECK(p[TH_CH_Q4] == TH_R(0.25) && p[TH_CH_MUZ] == TH_R(0.25), "wrist and wrench predictions");
    rates[0] = (th_real)NAN;
    fill(acc, TH_R(-1.0));
    CHECK(th_monitor_predict(&s, &cldk, rates, acc) == TH_E_NONFINITE && acc[0] == TH_R(-1.0), "NaN rate");
    CHECK(th_monitor_predict(0, &cldk, rates, acc) == TH_E_NULL && th_monitor_predict(&s, 0, rates, acc) == TH_E_NULL,
          "NULL predict arguments");
  }

  /* The injector: each kind on its channel. */
  {
    th_fault_state fs;
    th_sim_fault faults[4];
    unsigned int active = 0U;
    memset(faults, 0, sizeof faults);
    faults[0].channel = TH_CH_Q1;
    faults[0].kind = (int)TH_FAULT_DROPOUT;
    faults[1].channel = TH_CH_Q2;
    faults[1].kind = (int)TH_FAULT_STUCK;
    faults[2].channel = TH_CH_FX;
    faults[2].kind = (int)TH_FAULT_NONFINITE;
    faults[3].channel = TH_CH_MUZ;
    faults[3].kind = (int)TH_FAULT_SPIKE;
    faults[3].value = TH_R(5.0);
    for (ch = 0; ch < 4; ++ch) {
      faults[ch].t_start = TH_R(1.0);
      faults[ch].t_end = TH_R(2.0);
    }
    CHECK(th_sim_check_faults(4, faults) == TH_OK && th_sim_check_faults(TH_MAX_FAULTS + 1, faults) == TH_E_PARAM,
          "fault table checks");
    CHECK(th_sim_faults_init(&fs) == TH_OK, "injector init");
    fill(r, TH_R(1.0));
    all_fresh(f);
    CHECK(th_sim_faults_apply(&fs, 4, faults, TH_R(0.5), r, f, &active) == TH_OK && active == 0U, "before the window");
    fill(r, TH_R(2.0));
    CHECK(th_sim_faults_apply(&fs, 4, faults, TH_R(1.0), r, f, &active) == TH_OK && active != 0U, "in the window");
    CHECK(r[TH_CH_Q1] == TH_R(1.0) && f[TH_CH_Q1] == 0, "dropout holds the previous value, not fresh");
    CHECK(r[TH_CH_Q2] == TH_R(2.0) && f[TH_CH_Q2] == 1, "stuck at its value at t_start");
    CHECK(isnan(r[TH_CH_FX]) && r[TH_CH_MUZ] == TH_R(7.0), "NaN and spike");
    fill(r, TH_R(3.0));
    all_fresh(f);
    CHECK(th_sim_faults_apply(&fs, 4, faults, TH_R(1.5), r, f, &active) == TH_OK && r[TH_CH_Q2] == TH_R(2.0),
          "stuck stays");
    faults[1].t_end = TH_R(1.0);
    CHECK(th_sim_check_faults(4, faults) == TH_E_PARAM, "empty window");
    faults[1].t_end = TH_R(2.0);
    faults[1].channel = N;
    CHECK(th_sim_check_faults(4, faults) == TH_E_PARAM, "unknown channel");
  }

  CHECK_DONE("monitor");
}
