/* A controller's use of the installed package: the model's generated code through its typed
 * entry points, and the core (CLDK, desired path, impedance controller) for a few cycles at
 * rest at the home pose. Prints the actuator forces and checks that they are gravity's.
 * Builds with find_package(tricept CONFIG) or pkg-config; no heap, no global state. */
#include <math.h>
#include <stdio.h>

#include "th_cldk.h"
#include "th_ctrl.h"
#include "th_path.h"
#include "tricept-model.h"

#if TH_REAL_IS_FLOAT
#define SQRT sqrtf
#else
#define SQRT sqrt
#endif

int main(void) {
  const th_real home[6] = TM_MACRO(HOME_INIT);
  const th_real zero[6] = {0, 0, 0, 0, 0, 0};
  th_real p_e[3], r_e[9], q[6], x[6], q_p[3], x_p[3], xdot_p[3], xdot[6], tau[6], g[6], tau_g[6];
  th_real quat[4] = {1, 0, 0, 0};
  th_cldk_options copt;
  th_cldk_state cldk;
  th_ctrl_params par;
  th_ctrl_state ctrl;
  th_frame_motion desired;
  const th_real dt = TH_R(0.001);
  int k, i;

  /* The desired pose is the home pose's tool pose, from the closed-form IK's own branch. */
  if (TM_FN(fk_eval)(home, p_e, r_e) != 0 || TM_FN(ik_pose_eval)(p_e, r_e, x, q) != 0) return 1;
  if (TM_FN(ik_eval)(home, q_p) != 0) return 1;
  {
    /* R_e's quaternion by the trace form (any home pose whose tool is not turned by nearly
     * 180 degrees from the base frame). */
    const th_real tr = r_e[0] + r_e[4] + r_e[8];
    if (!(tr > TH_R(-0.9))) {
      printf("home orientation too close to a half turn for this example\n");
      return 1;
    }
    quat[0] = TH_R(0.5) * SQRT(TH_R(1.0) + tr);
    quat[1] = (r_e[5] - r_e[7]) / (TH_R(4.0) * quat[0]);
    quat[2] = (r_e[6] - r_e[2]) / (TH_R(4.0) * quat[0]);
    quat[3] = (r_e[1] - r_e[3]) / (TH_R(4.0) * quat[0]);
    if (th_path_eval(p_e, quat, p_e, quat, TH_R(1.0), TH_R(0.0), &desired) != TH_OK) return 1;
  }
  if (th_cldk_default_options(TH_CLDK_INVERSE, dt, &copt) != TH_OK || th_cldk_init(&cldk, &copt, home) != TH_OK)
    return 1;
  if (th_ctrl_default_params(dt, &par) != TH_OK || th_ctrl_init(&ctrl, &par, &desired) != TH_OK) return 1;
  for (k = 0; k < 5; ++k) {
    th_status st = th_cldk_step(&cldk, q_p, zero, x_p, xdot_p);
    if (st != TH_OK) {
      const char* why;
      th_status_message(st, &why);
      printf("cldk: %s\n", why);
      return 1;
    }
    for (i = 0; i < 3; ++i) {
      x[i] = x_p[i];
      x[3 + i] = home[3 + i];
      xdot[i] = xdot_p[i];
      xdot[3 + i] = 0;
    }
    st = th_ctrl_step(&ctrl, x, xdot, zero, &desired, tau, 0);
    if (st != TH_OK) {
      const char* why;
      th_status_message(st, &why);
      printf("controller: %s\n", why);
      return 1;
    }
  }
  /* At rest on target the controller's forces are gravity's, mapped to the actuators. */
  if (TM_FN(gravity_eval)(home, g) != 0 || TM_FN(actuator_forces_eval)(home, g, tau_g) != 0) return 1;
  printf("model %s, %s: tau =", TM_NAME, sizeof(th_real) == sizeof(float) ? "float" : "double");
  for (i = 0; i < 6; ++i) printf(" %.6g", (double)tau[i]);
  printf("\n");
  for (i = 0; i < 6; ++i) {
    const th_real scale = TH_R(1.0) + (tau_g[i] < 0 ? -tau_g[i] : tau_g[i]);
    const th_real err = tau[i] > tau_g[i] ? tau[i] - tau_g[i] : tau_g[i] - tau[i];
    if (!(err <= TH_R(1e-3) * scale)) {
      printf("tau[%d] = %g, gravity's %g\n", i, (double)tau[i], (double)tau_g[i]);
      return 1;
    }
  }
  return 0;
}
