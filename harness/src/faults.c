/* Simulation only: sensor faults injected into the readings (th_sim.h, th_sim_fault). */
#include <math.h>
#include <stddef.h>

#include "th_sim.h"

/* Without custom options, the supervisor's noise bounds are raised by this many standard
 * deviations of the simulated noise. */
#define SIM_NOISE_SIGMAS TH_R(8.0)

th_status th_sim_check_faults(int n, const th_sim_fault faults[]) {
  int k;
  if ((n < 0) || (n > TH_MAX_FAULTS)) {
    return TH_E_PARAM;
  }
  if ((n > 0) && (faults == NULL)) {
    return TH_E_NULL;
  }
  for (k = 0; k < n; ++k) {
    const th_sim_fault* f = &faults[k];
    if ((isfinite(f->t_start) == 0) || (isfinite(f->t_end) == 0) || (isfinite(f->value) == 0)) {
      return TH_E_NONFINITE;
    }
    if ((f->channel < 0) || (f->channel >= TH_MONITOR_CHANNELS) || (f->kind < (int)TH_FAULT_DROPOUT) ||
        (f->kind > (int)TH_FAULT_SPIKE) || !(f->t_start < f->t_end)) {
      return TH_E_PARAM;
    }
  }
  return TH_OK;
}

th_status th_sim_faults_init(th_fault_state* s) {
  int i;
  if (s == NULL) {
    return TH_E_NULL;
  }
  for (i = 0; i < TH_MONITOR_CHANNELS; ++i) {
    s->delivered[i] = TH_R(0.0);
  }
  for (i = 0; i < TH_MAX_FAULTS; ++i) {
    s->frozen[i] = TH_R(0.0);
    s->captured[i] = 0;
  }
  s->started = 0;
  return TH_OK;
}

th_status th_sim_faults_apply(th_fault_state* s, int n, const th_sim_fault faults[], th_real t,
                              th_real readings[TH_MONITOR_CHANNELS], int fresh[TH_MONITOR_CHANNELS],
                              unsigned int* active) {
  unsigned int mask = 0U;
  int k;
  int i;
  th_status st;
  if ((s == NULL) || (readings == NULL) || (fresh == NULL)) {
    return TH_E_NULL;
  }
  st = th_sim_check_faults(n, faults);
  if (st != TH_OK) {
    return st;
  }
  if (isfinite(t) == 0) {
    return TH_E_NONFINITE;
  }
  for (k = 0; k < n; ++k) {
    const th_sim_fault* f = &faults[k];
    const int c = f->channel;
    if ((t >= f->t_start) && (t < f->t_end)) {
      mask |= 1U << (unsigned int)c;
      if (f->kind == (int)TH_FAULT_DROPOUT) {
        if (s->started != 0) {
          readings[c] = s->delivered[c];
        }
        fresh[c] = 0;
      } else if (f->kind == (int)TH_FAULT_STUCK) {
        if (s->captured[k] == 0) {
          s->frozen[k] = readings[c];
          s->captured[k] = 1;
        }
        readings[c] = s->frozen[k];
      } else if (f->kind == (int)TH_FAULT_NONFINITE) {
        readings[c] = (th_real)NAN;
      } else {
        readings[c] = readings[c] + f->value;
      }
    }
  }
  for (i = 0; i < TH_MONITOR_CHANNELS; ++i) {
    s->delivered[i] = readings[i];
  }
  s->started = 1;
  if (active != NULL) {
    *active = mask;
  }
  return TH_OK;
}

th_status th_sim_supervisor_options(const th_sim_config* cfg, th_monitor_options* opt) {
  th_status st;
  int i;
  if ((cfg == NULL) || (opt == NULL)) {
    return TH_E_NULL;
  }
  if (cfg->monitor_custom != 0) {
    *opt = cfg->monitor;
    return TH_OK;
  }
  st = th_monitor_default_options(cfg->dt, opt);
  if (st != TH_OK) {
    return st;
  }
  for (i = 0; i < TH_MONITOR_CHANNELS; ++i) {
    th_real sigma = TH_R(0.0);
    if (i < 3) {
      sigma = cfg->noise_leg_length;
    } else if (i < TH_MONITOR_FIRST_WRENCH) {
      sigma = TH_R(0.0);
    } else if (i < (TH_MONITOR_FIRST_WRENCH + 3)) {
      sigma = cfg->noise_force;
    } else {
      sigma = cfg->noise_moment;
    }
    opt->noise[i] += SIM_NOISE_SIGMAS * sigma;
  }
  return TH_OK;
}

th_status th_sim_supervise(const th_sim_config* cfg, th_sim_supervision* sv, const th_cldk_state* cldk, long k,
                           th_real t, th_real readings[6], const th_real wrist_rates[3], th_real h[6],
                           th_sim_stats* acc, th_real columns[3]) {
  th_real raw[TH_MONITOR_CHANNELS];
  th_real prediction[TH_MONITOR_CHANNELS];
  th_real accepted[TH_MONITOR_CHANNELS];
  int fresh[TH_MONITOR_CHANNELS];
  unsigned int active = 0U;
  th_monitor_diag d;
  th_status st;
  int i;
  if ((cfg == NULL) || (sv == NULL) || (cldk == NULL) || (readings == NULL) || (wrist_rates == NULL) ||
      (h == NULL) || (acc == NULL) || (columns == NULL)) {
    return TH_E_NULL;
  }
  for (i = 0; i < TH_MONITOR_CHANNELS; ++i) {
    raw[i] = (i < TH_MONITOR_FIRST_WRENCH) ? readings[i] : h[i - TH_MONITOR_FIRST_WRENCH];
    fresh[i] = 1;
  }
  if (k == 0L) {
    /* The supervisor starts from the readings at the start, before any fault: the robot at rest,
     * checked before the loop starts. */
    th_monitor_options opt;
    st = th_sim_supervisor_options(cfg, &opt);
    if (st == TH_OK) {
      st = th_monitor_init(&sv->monitor, &opt, raw);
    }
    if (st == TH_OK) {
      st = th_sim_faults_init(&sv->faults);
    }
    if (st != TH_OK) {
      return st;
    }
    acc->sensor_channel = -1;
  }
  st = th_sim_faults_apply(&sv->faults, cfg->n_faults, cfg->faults, t, raw, fresh, &active);
  if (st != TH_OK) {
    return st;
  }
  st = th_monitor_predict(&sv->monitor, cldk, wrist_rates, prediction);
  if (st != TH_OK) {
    return st;
  }
  st = th_monitor_check(&sv->monitor, raw, fresh, prediction, accepted, &d);
  if (st != TH_OK) {
    acc->sensor_channel = d.channel;
    return st;
  }
  for (i = 0; i < TH_MONITOR_CHANNELS; ++i) {
    if (i < TH_MONITOR_FIRST_WRENCH) {
      readings[i] = accepted[i];
    } else {
      h[i - TH_MONITOR_FIRST_WRENCH] = accepted[i];
    }
  }
  if (d.degraded != 0U) {
    acc->degraded_cycles++;
    acc->degraded_channels |= d.degraded;
  }
  columns[0] = (th_real)active;
  columns[1] = (th_real)d.degraded;
  columns[2] = (th_real)d.mode;
  return TH_OK;
}
