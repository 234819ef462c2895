/* Measurement supervisor (core): every control cycle, before the CLDK and the controller, it
 * judges each sensor reading against a prediction and passes on only finite values: the reading
 * when it is fresh, finite and within a gate of the prediction, else the prediction (the channel
 * is degraded for that cycle). A channel degraded for longer than the hold budget makes
 * th_monitor_check return TH_E_SENSOR ("stop": the firmware brakes), except a wrench channel,
 * which by default degrades to 0 (docs/harness.md, "Sensor faults and the supervisor"). */
#ifndef TH_MONITOR_H
#define TH_MONITOR_H

#include "th_cldk.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The supervised channels, in the order of every array of this header: the three leg length
 * readings q1..q3 (m, the CLDK's input), the three wrist angle readings q4..q6 (rad) and the
 * measured wrench h = [f; mu] (N, N m). */
typedef enum {
  TH_CH_Q1 = 0,
  TH_CH_Q2 = 1,
  TH_CH_Q3 = 2,
  TH_CH_Q4 = 3,
  TH_CH_Q5 = 4,
  TH_CH_Q6 = 5,
  TH_CH_FX = 6,
  TH_CH_FY = 7,
  TH_CH_FZ = 8,
  TH_CH_MUX = 9,
  TH_CH_MUY = 10,
  TH_CH_MUZ = 11
} th_monitor_channel;

#define TH_MONITOR_CHANNELS 12
#define TH_MONITOR_FIRST_WRENCH 6

/* What th_monitor_check did with a channel this cycle (th_monitor_diag.reason). */
typedef enum {
  TH_READING_ACCEPTED = 0,  /* fresh, finite, within the gate: passed on */
  TH_READING_STALE = 1,     /* not fresh (no new sample): the prediction was passed on */
  TH_READING_NONFINITE = 2, /* NaN or infinite: the prediction was passed on */
  TH_READING_GATE = 3,      /* farther from the prediction than the gate: the prediction was passed on */
  TH_READING_FROZEN = 4     /* equal to the previous reading while the prediction moved more than the
                             * noise bound: a stuck sensor; the prediction was passed on */
} th_reading_verdict;

/* The supervisor's overall verdict of a cycle (th_monitor_diag.mode). */
typedef enum {
  TH_MONITOR_NORMAL = 0,  /* every reading accepted */
  TH_MONITOR_HOLD = 1,    /* some channel passed on its prediction, within its hold budget */
  TH_MONITOR_DEGRADE = 2, /* some wrench channel beyond its budget passed on as 0 */
  TH_MONITOR_STOP = 3     /* TH_E_SENSOR: a channel beyond its budget that may not degrade */
} th_monitor_mode;

typedef struct {
  th_real dt; /* control period, s (> 0) */
  /* Bound on each channel's noise and quantisation (>= 0; m, rad, N, N m), and the largest
   * plausible rate (> 0; per s) at which the true value departs from its prediction: for the
   * legs and the wrist, whose predictions follow the measured rates, the rates' error plus what
   * the acceleration adds over a cycle; for the wrench, predicted constant, its own largest rate.
   * The gate of a channel substituted n cycles in a row is noise + rate dt (n + 1). */
  th_real noise[TH_MONITOR_CHANNELS];
  th_real rate[TH_MONITOR_CHANNELS];
  int hold_cycles; /* the hold budget: consecutive cycles a channel may pass on its prediction (>= 1) */
  int wrench_stop; /* 0 (default): a wrench channel beyond its budget degrades to 0; nonzero: stop */
} th_monitor_options;

typedef struct {
  th_monitor_options opt;
  th_real last[TH_MONITOR_CHANNELS]; /* the value passed on last cycle (a wrench channel's last
                                       * accepted one while it is zeroed) */
  th_real raw[TH_MONITOR_CHANNELS];  /* the last fresh, finite reading (for the frozen check) */
  int raw_valid[TH_MONITOR_CHANNELS];
  int count[TH_MONITOR_CHANNELS];    /* consecutive cycles the channel passed on its prediction */
  long cycles;
} th_monitor_state;

typedef struct {
  unsigned int degraded; /* bit i: channel i passed on its prediction (or 0) this cycle */
  unsigned int zeroed;   /* bit i: wrench channel i beyond its budget, passed on as 0 */
  int reason[TH_MONITOR_CHANNELS]; /* th_reading_verdict of each channel */
  int count[TH_MONITOR_CHANNELS];  /* consecutive substitutions, this cycle included */
  int mode;    /* th_monitor_mode */
  int channel; /* TH_E_SENSOR: the first channel beyond its budget; else -1 */
} th_monitor_diag;

/* Defaults for control period dt: noise bounds 1e-5 m on the legs, 1e-4 rad on the wrist, 1 N
 * and 0.1 N m on the wrench; rates 0.5 m/s (legs: an acceleration of 1000 m/s^2 departs from
 * the rate's prediction by 0.5 a dt per s at 1 ms), 5 rad/s (wrist: a light wrist under a step
 * torque reaches 1e4 rad/s^2), 1e6 N/s and 1e5 N m/s
 * (wrench: an impact on a stiff surface changes h that fast); hold budget 20 ms worth of cycles
 * (at least 1); wrench channels degrade. */
th_status th_monitor_default_options(th_real dt, th_monitor_options* opt);
/* Starts the supervisor from initial, the readings at the start (the robot at rest, checked
 * before the loop starts: all finite), which the first predictions of the wrist and the wrench
 * build on. TH_E_PARAM for an option out of range, TH_E_NONFINITE for a non-finite option or
 * initial value. */
th_status th_monitor_init(th_monitor_state* s, const th_monitor_options* opt,
                          const th_real initial[TH_MONITOR_CHANNELS]);
/* The prediction of this cycle's readings: the legs' k(x_p) at the CLDK's estimate for the next
 * measurement (cldk->x_p, already advanced by dt) less the calibration offsets; the wrist's last
 * value plus wrist_rates (rad/s, the measured q4..q6 rates) times dt; the wrench's last value.
 * TH_E_NONFINITE for a non-finite rate, TH_E_GENERATED or TH_E_DIVERGED if k(x_p) fails. */
th_status th_monitor_predict(const th_monitor_state* s, const th_cldk_state* cldk, const th_real wrist_rates[3],
                             th_real prediction[TH_MONITOR_CHANNELS]);
/* One cycle: readings (anything, NaN included) with fresh[i] nonzero for a new sample, and the
 * finite prediction (th_monitor_predict, or the caller's own) give accepted, finite in every
 * channel, and diag (may be NULL). TH_OK also when channels are degraded (diag says which);
 * TH_E_SENSOR when a channel is beyond its hold budget and may not degrade: then accepted and the
 * state are untouched, and diag (if not NULL) is written (mode TH_MONITOR_STOP, the channel).
 * TH_E_NONFINITE for a non-finite prediction. A good reading resets the channel's count.
 * readings and accepted may be the same array. */
th_status th_monitor_check(th_monitor_state* s, const th_real readings[TH_MONITOR_CHANNELS],
                           const int fresh[TH_MONITOR_CHANNELS], const th_real prediction[TH_MONITOR_CHANNELS],
                           th_real accepted[TH_MONITOR_CHANNELS], th_monitor_diag* diag);

#ifdef __cplusplus
}
#endif

#endif /* TH_MONITOR_H */
