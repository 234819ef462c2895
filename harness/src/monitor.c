/* Measurement supervisor (th_monitor.h): gates each sensor reading against a prediction and
 * passes on only finite values. All state in the caller's th_monitor_state. */
#include <math.h>
#include <stddef.h>

#include "th_monitor.h"
#include "th_math.h"
#include "th_model.h"

/* The hold budget of th_monitor_default_options, s. */
#define DEFAULT_HOLD_TIME TH_R(0.02)
/* Counts saturate here (a wrench channel may stay zeroed for a long time). */
#define MAX_COUNT 1000000

static int is_wrench(int i) { return (i >= TH_MONITOR_FIRST_WRENCH) ? 1 : 0; }

th_status th_monitor_default_options(th_real dt, th_monitor_options* opt) {
  int i;
  th_real cycles;
  th_status st;
  if (opt == NULL) {
    return TH_E_NULL;
  }
  st = th_check_step(dt);
  if (st != TH_OK) {
    return st;
  }
  cycles = TH_FLOOR((DEFAULT_HOLD_TIME / dt) + TH_R(0.5));
  opt->dt = dt;
  for (i = 0; i < TH_MONITOR_CHANNELS; ++i) {
    if (i < 3) {
      opt->noise[i] = TH_R(1e-5);
      opt->rate[i] = TH_R(0.5);
    } else if (i < TH_MONITOR_FIRST_WRENCH) {
      /* A light wrist under a step torque accelerates at thousands of rad/s^2 (a 15 N m step
       * on the shipped wrist: about 1500): 5 rad/s covers 1e4 rad/s^2 at 1 ms. */
      opt->noise[i] = TH_R(1e-4);
      opt->rate[i] = TH_R(5.0);
    } else if (i < (TH_MONITOR_FIRST_WRENCH + 3)) {
      opt->noise[i] = TH_R(1.0);
      opt->rate[i] = TH_R(1e6);
    } else {
      opt->noise[i] = TH_R(0.1);
      opt->rate[i] = TH_R(1e5);
    }
  }
  opt->hold_cycles = (cycles < TH_R(1.0)) ? 1 : ((cycles > (th_real)MAX_COUNT) ? MAX_COUNT : (int)cycles);
  opt->wrench_stop = 0;
  return TH_OK;
}

static th_status check_options(const th_monitor_options* opt) {
  int i;
  if ((isfinite(opt->dt) == 0) || (th_all_finite(opt->noise, TH_MONITOR_CHANNELS) == 0) ||
      (th_all_finite(opt->rate, TH_MONITOR_CHANNELS) == 0)) {
    return TH_E_NONFINITE;
  }
  if (!(opt->dt > TH_R(0.0)) || (opt->hold_cycles < 1) || (opt->hold_cycles >= MAX_COUNT)) {
    return TH_E_PARAM;
  }
  for (i = 0; i < TH_MONITOR_CHANNELS; ++i) {
    if ((opt->noise[i] < TH_R(0.0)) || !(opt->rate[i] > TH_R(0.0))) {
      return TH_E_PARAM;
    }
  }
  return TH_OK;
}

th_status th_monitor_init(th_monitor_state* s, const th_monitor_options* opt,
                          const th_real initial[TH_MONITOR_CHANNELS]) {
  int i;
  th_status st;
  if ((s == NULL) || (opt == NULL) || (initial == NULL)) {
    return TH_E_NULL;
  }
  st = check_options(opt);
  if (st != TH_OK) {
    return st;
  }
  if (th_all_finite(initial, TH_MONITOR_CHANNELS) == 0) {
    return TH_E_NONFINITE;
  }
  s->opt = *opt;
  for (i = 0; i < TH_MONITOR_CHANNELS; ++i) {
    s->last[i] = initial[i];
    s->raw[i] = initial[i];
    s->raw_valid[i] = 0;
    s->count[i] = 0;
  }
  s->cycles = 0;
  return TH_OK;
}

th_status th_monitor_predict(const th_monitor_state* s, const th_cldk_state* cldk, const th_real wrist_rates[3],
                             th_real prediction[TH_MONITOR_CHANNELS]) {
  static const th_real leg_offsets[3] = TM_MACRO(LEG_OFFSETS_INIT);
  th_real q_p[3];
  th_real out[TH_MONITOR_CHANNELS];
  th_status st;
  int i;
  if ((s == NULL) || (cldk == NULL) || (wrist_rates == NULL) || (prediction == NULL)) {
    return TH_E_NULL;
  }
  if ((th_all_finite(wrist_rates, 3) == 0) || (th_all_finite(cldk->x_p, 3) == 0)) {
    return TH_E_NONFINITE;
  }
  st = TH_GEN(ik, cldk->x_p, q_p);
  if (st != TH_OK) {
    return st;
  }
  for (i = 0; i < TH_MONITOR_CHANNELS; ++i) {
    if (i < 3) {
      out[i] = q_p[i] - leg_offsets[i];
    } else if (i < TH_MONITOR_FIRST_WRENCH) {
      out[i] = s->last[i] + (wrist_rates[i - 3] * s->opt.dt);
    } else {
      out[i] = s->last[i];
    }
  }
  if (th_all_finite(out, TH_MONITOR_CHANNELS) == 0) {
    return TH_E_DIVERGED;
  }
  for (i = 0; i < TH_MONITOR_CHANNELS; ++i) {
    prediction[i] = out[i];
  }
  return TH_OK;
}

/* The verdict on one channel's reading r against its prediction p. */
static int verdict(const th_monitor_state* s, int i, th_real r, int fresh, th_real p) {
  const th_real gate = s->opt.noise[i] + (s->opt.rate[i] * s->opt.dt * ((th_real)s->count[i] + TH_R(1.0)));
  int v = (int)TH_READING_ACCEPTED;
  if (fresh == 0) {
    v = (int)TH_READING_STALE;
  } else if (isfinite(r) == 0) {
    v = (int)TH_READING_NONFINITE;
  } else if (!(TH_FABS(r - p) <= gate)) {
    v = (int)TH_READING_GATE;
  } else if ((s->raw_valid[i] != 0) && (r == s->raw[i]) && (TH_FABS(p - s->last[i]) > s->opt.noise[i])) {
    v = (int)TH_READING_FROZEN;
  } else {
    v = (int)TH_READING_ACCEPTED;
  }
  return v;
}

th_status th_monitor_check(th_monitor_state* s, const th_real readings[TH_MONITOR_CHANNELS],
                           const int fresh[TH_MONITOR_CHANNELS], const th_real prediction[TH_MONITOR_CHANNELS],
                           th_real accepted[TH_MONITOR_CHANNELS], th_monitor_diag* diag) {
  th_monitor_diag d;
  th_real out[TH_MONITOR_CHANNELS];
  th_real last[TH_MONITOR_CHANNELS];
  unsigned int bit = 1U;
  int i;
  if ((s == NULL) || (readings == NULL) || (fresh == NULL) || (prediction == NULL) || (accepted == NULL)) {
    return TH_E_NULL;
  }
  if (th_all_finite(prediction, TH_MONITOR_CHANNELS) == 0) {
    return TH_E_NONFINITE;
  }
  d.degraded = 0U;
  d.zeroed = 0U;
  d.mode = (int)TH_MONITOR_NORMAL;
  d.channel = -1;
  for (i = 0; i < TH_MONITOR_CHANNELS; ++i) {
    d.reason[i] = verdict(s, i, readings[i], fresh[i], prediction[i]);
    if (d.reason[i] == (int)TH_READING_ACCEPTED) {
      d.count[i] = 0;
      out[i] = readings[i];
      last[i] = readings[i];
    } else {
      d.count[i] = (s->count[i] < MAX_COUNT) ? (s->count[i] + 1) : MAX_COUNT;
      out[i] = prediction[i];
      last[i] = prediction[i];
      d.degraded |= bit;
      if (d.count[i] > s->opt.hold_cycles) {
        if ((is_wrench(i) != 0) && (s->opt.wrench_stop == 0)) {
          out[i] = TH_R(0.0);
          d.zeroed |= bit;
        } else if (d.channel < 0) {
          d.channel = i;
        } else {
          /* a later channel beyond its budget: the first one is named */
        }
      }
    }
    bit <<= 1U;
  }
  if (d.channel >= 0) {
    d.mode = (int)TH_MONITOR_STOP;
  } else if (d.zeroed != 0U) {
    d.mode = (int)TH_MONITOR_DEGRADE;
  } else if (d.degraded != 0U) {
    d.mode = (int)TH_MONITOR_HOLD;
  } else {
    d.mode = (int)TH_MONITOR_NORMAL;
  }
  if (diag != NULL) {
    *diag = d;
  }
  if (d.channel >= 0) {
    return TH_E_SENSOR;
  }
  for (i = 0; i < TH_MONITOR_CHANNELS; ++i) {
    if ((fresh[i] != 0) && (isfinite(readings[i]) != 0)) {
      s->raw[i] = readings[i];
      s->raw_valid[i] = 1;
    }
    accepted[i] = out[i]; /* after reading readings[i]: the two may be the same array */
    s->last[i] = last[i];
    s->count[i] = d.count[i];
  }
  s->cycles++;
  return TH_OK;
}
