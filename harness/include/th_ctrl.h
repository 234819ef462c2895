/* Model-based 6-DOF impedance control with the geometrically consistent rotational stiffness (core). */
#ifndef TH_CTRL_H
#define TH_CTRL_H

#include "th_path.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum { TH_SINGULAR_REFUSE = 0, TH_SINGULAR_DAMPED = 1 } th_singular_policy;

/* The rotational part of the impedance (19), docs/impedance.md. The Euler forms are the classical
 * baseline: M_o phiddot + D_o phidot + K_o phi = T^T(phi) mu_c, phi the Euler angles of R_c^T R_d
 * (R_a1(phi_1) R_a2(phi_2) R_a3(phi_3)) and T(phi) their rate map, R_c^T (w_d - w_c) = T phidot;
 * rot_mass, rot_damping and rot_stiffness are then the diagonals on phi_1, phi_2, phi_3. */
typedef enum {
  TH_ORIENTATION_QUATERNION = 0, /* K'_o = 2 E^T(eta, eps) K_o on the unit quaternion (default) */
  TH_ORIENTATION_EULER_ZYZ = 1,  /* R_z R_y R_z: T singular at phi_2 = 0, the identity itself */
  TH_ORIENTATION_EULER_ZYX = 2   /* R_z R_y R_x: T singular at phi_2 = +-pi/2 */
} th_orientation_form;

/* Which dynamic model a controller or a simulated plant uses (spec sections 3 and 3b). */
typedef enum {
  TH_MODEL_APPROXIMATE = 0, /* the legs under the simplifying assumptions */
  TH_MODEL_EXACT = 1        /* the legs as rigid bodies: needs a model file with the exact leg keys */
} th_dynamics_model;

/* The exact model treats a leg axis within 5 degrees of its Cardan axis' line as singular
 * (spec 3b): sin(5 deg). */
#define TH_CARDAN_MIN_SIN TH_R(0.0871557427476581736)

/* *available = 1 if this build's model has the exact model's generated functions, else 0. */
th_status th_exact_model_available(int* available);

/* Room for any model's base inertial parameters pi_b (n_b <= n_p <= 76 for the class: 6 arm bodies
 * of 10 and two leg bodies of 8, docs/identification.md); th_n_base_params gives this model's n_b. */
#define TH_MAX_BASE_PARAMS 76

/* n_b, the number of this build's model's base parameters (N_N_BASE_PARAMS). */
th_status th_n_base_params(int* n);
/* The model file's pi_b (N_BASE_PARAMS_INIT) into pi_b[0 .. n_b - 1]. */
th_status th_model_base_params(th_real pi_b[TH_MAX_BASE_PARAMS]);
/* pi_b of the model carrying a payload on its last wrist body (tool and payload): the model's
 * plus N_payload_base_params(mass kg, com m, inertia about com [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]
 * kg m^2, both in the wrist3 frame). TH_E_PARAM for a negative mass. */
th_status th_payload_base_params(th_real mass, const th_real com[3], const th_real inertia[6],
                                 th_real pi_b[TH_MAX_BASE_PARAMS]);

typedef struct {
  /* inner loop (15)-(16) */
  th_real kp_position[3];
  th_real kd_position[3];
  th_real kp_orientation[3];
  th_real kd_orientation[3];
  /* translational impedance (17)-(18) */
  th_real mass[3];
  th_real damping[3];
  th_real stiffness[3];
  /* rotational impedance (19)-(21) */
  th_real rot_mass[3];
  th_real rot_damping[3];
  th_real rot_stiffness[3];
  th_real dt;                                                /* control period, s */
  th_real min_rcond;   /* J_e reciprocal condition (1-norm) below which the policy applies */
  int singular_policy;
  th_real damping_factor; /* lambda of the damped least-squares inverse, TH_SINGULAR_DAMPED */
  int dynamics_model;     /* th_dynamics_model of the inverse dynamics (default: approximate) */
  /* 1: the inverse dynamics takes its inertial parameters from base_params at run time
   * (N_inverse_dynamics_param), so a new payload is th_ctrl_set_base_params, not a new build.
   * The parameter functions are those of the model file's family: the exact model's where it
   * has the exact leg keys (dynamics_model must then be TH_MODEL_EXACT), else the approximate
   * one's. 0 (default): the generated numbers of dynamics_model. */
  int use_base_params;
  th_real base_params[TH_MAX_BASE_PARAMS]; /* pi_b; default th_model_base_params */
  int orientation; /* th_orientation_form of the rotational impedance (default: the quaternion's) */
  /* 0 (default): the quaternion form on the approximate model's generated numbers runs as one
   * generated pass, N_control_step (derive/control.py), wherever J_e is conditioned at least
   * min_rcond and the orientation error is at most 120 degrees, and as the separate passes
   * elsewhere; 1: always the separate passes (the same results to rounding: for comparison). */
  int separate_passes;
} th_ctrl_params;

typedef struct {
  th_ctrl_params par;
  th_real dp[3];        /* p_d - p_c, base frame */
  th_real dv[3];        /* its rate */
  th_real q_dc[4];      /* quaternion of R_c^T R_d (eta >= 0 is not enforced: it is integrated) */
  th_real dw[3];        /* R_c^T (w_d - w_c), compliant frame */
  /* the Euler forms' state instead of q_dc and dw: R(phi) = R_c^T R_d */
  th_real phi[3];
  th_real phidot[3];
  th_frame_motion c;   /* the compliant frame of the last step */
  long steps;
} th_ctrl_state;

typedef struct {
  th_real gamma[6];      /* generalized forces */
  th_real y[6];          /* resolved acceleration */
  th_real p_e[3];
  th_real quat_e[4];
  th_real pos_error[3];  /* p_c - p_e */
  th_real ori_error[3];  /* eps of R_e^T R_c, base frame */
  /* Exact reciprocal 1-norm condition of J_e made dimensionless by the task length L
   * (th_ctrl_task_length: |r + d_w| at the model's home, m): of diag(I/L, I) J_e diag(1, 1, L,
   * 1, 1, 1), so it does not depend on the unit of length; min_rcond is compared with it. */
  th_real rcond_je;
  int damped;           /* nonzero if the damped inverse was used */
  /* The rotational stiffness' moment on the compliant frame, base frame, N m: R_c K'_o eps, or
   * R_c T^-T(phi) K_o phi for the Euler forms (zero where T is singular, rate_map_rcond = 0). */
  th_real elastic_moment[3];
  th_real rate_map_rcond; /* reciprocal 1-norm condition of T(phi); 1 for the quaternion form */
  /* How near the quaternion stiffness' saturation the elastic moment is: ||K_o^-1 K'_o eps||_2,
   * compliant frame (K_o = diag(rot_stiffness)). About an axis of K_o, and about any axis for
   * K_o = gamma I, it is sin(theta) of the rotation theta from the desired frame, so 1 is the
   * largest moment the stiffness can balance (|mu_i| < gamma_i, docs/impedance.md); compare it
   * with TH_ELASTIC_SATURATION_WARN. 0 for the Euler forms, linear in phi: no saturation. */
  th_real elastic_saturation;
} th_ctrl_diag;

/* elastic_saturation at or above this: the elastic moment is within 10 % of the largest the
 * rotational stiffness can balance (a rotation beyond asin(0.9) = 64 degrees about an axis). */
#define TH_ELASTIC_SATURATION_WARN TH_R(0.9)

/* The spec's example gains (docs/spec.md section 7): inner loop kp 2500, kd 100; impedance
 * mass 5, damping 300, stiffness 1000, rot_mass 0.5, rot_damping 20, rot_stiffness 50; damped
 * inverse below rcond TH_DEFAULT_MIN_RCOND with lambda 0.05; control period dt. */
th_status th_ctrl_default_params(th_real dt, th_ctrl_params* par);
th_status th_ctrl_init(th_ctrl_state* s, const th_ctrl_params* par, const th_frame_motion* desired);
/* A running controller's base parameters (n of them, n = th_n_base_params), from the next step
 * on: the run-time update of a payload change (th_payload_base_params). Sets use_base_params.
 * Non-finite values are refused and the state is unchanged. */
th_status th_ctrl_set_base_params(th_ctrl_state* s, const th_real* pi_b, int n);
/* *length = L, the length by which N_tool_kinematics makes J_e dimensionless before its rcond
 * (th_ctrl_diag.rcond_je, min_rcond): |r + d_w| at the model's home, the wrist centre's distance
 * from the base joint there (m; 1.05 for the shipped model). */
th_status th_ctrl_task_length(th_real* length);
/* One control cycle on the estimated state (x, xdot) and measured wrench h, tracking desired:
 * writes the actuator forces tau (and diag, if not NULL), then advances the compliant frame. */
th_status th_ctrl_step(th_ctrl_state* s, const th_real x[6], const th_real xdot[6], const th_real h[6],
                 const th_frame_motion* desired, th_real tau[6], th_ctrl_diag* diag);

#ifdef __cplusplus
}
#endif

#endif /* TH_CTRL_H */
