/* The two ways th_ctrl_step (controller.c) takes a control cycle, internal to the harness core.
 * Each lives in a translation unit of its own (ctrl_fused.c, ctrl_separate.c), so that no
 * compiler inlines one into the other's caller: the stack of a cycle is the larger path's, not
 * the sum. Both take checked inputs (non-NULL, finite, a valid desired motion). */
#ifndef TH_CTRL_STEPS_H
#define TH_CTRL_STEPS_H

#include "th_ctrl.h"

/* The quaternion form on the approximate model's generated numbers as one generated pass
 * (N_control_step). *taken = 0 where it does not apply (J_e below min_rcond, an orientation error
 * above 120 degrees, a result that is not finite): nothing written, the caller takes the separate
 * passes. A status other than TH_OK (a leg beyond its limits, a failing generated function) is
 * the step's, with nothing written. */
th_status th_ctrl_fused_step(th_ctrl_state* s, const th_real x[6], const th_real xdot[6], const th_real h[6],
                             const th_frame_motion* d, th_real tau[6], th_ctrl_diag* diag, int* taken);

/* The separate passes: generated tool kinematics, the impedance in C, the singular-set policy,
 * the generated inverse dynamics; every orientation form and dynamics model. */
th_status th_ctrl_separate_step(th_ctrl_state* s, const th_real x[6], const th_real xdot[6], const th_real h[6],
                                const th_frame_motion* d, th_real tau[6], th_ctrl_diag* diag);

#endif
