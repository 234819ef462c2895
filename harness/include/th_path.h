/* The desired motion of the tool frame (core). */
#ifndef TH_PATH_H
#define TH_PATH_H

#include "th_status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  th_real p[3];    /* position */
  th_real v[3];    /* velocity */
  th_real a[3];    /* acceleration */
  th_real quat[4]; /* orientation */
  th_real w[3];    /* angular velocity, base frame */
  th_real wdot[3]; /* angular acceleration, base frame */
} th_frame_motion;

/* Quintic-in-time straight line from p0 to p1 and slerp from quat0 to quat1 (shorter way),
 * at rest at both ends; holds the end pose after move_time. */
th_status th_path_eval(const th_real p0[3], const th_real quat0[4], const th_real p1[3], const th_real quat1[4],
                 th_real move_time, th_real t, th_frame_motion* out);

#ifdef __cplusplus
}
#endif

#endif /* TH_PATH_H */
