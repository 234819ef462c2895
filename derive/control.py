"""The impedance controller's cycle as one symbolic pass (paper equations (10) and (15)-(21)).

``control_step`` is what ``th_ctrl_step`` (harness/src/controller.c) computes for the quaternion
form with the approximate model's generated numbers, written once in CasADi so that the code
generator shares subexpressions and schedules across the whole cycle: the tool kinematics, the
compliant frame's update, the quaternion error and ``K'_o``, the inner loop's resolved
acceleration and the inverse dynamics with force compensation and the actuator mapping. The C
keeps what is not algebra: the input checks, the limits, the singular-set policy and the state
(it takes this pass where ``J_e`` is well conditioned and the orientation error is below 120
degrees, and its own step otherwise).

Conventions are the harness's: quaternions scalar first; ``q_dc`` the quaternion of
``R_c^T R_d``, ``dw = R_c^T (w_d - w_c)`` in the compliant frame; ``dp = p_d - p_c``; the
impedance advanced by semi-implicit Euler with the exact rotation update.
"""

from __future__ import annotations

import casadi as ca

from tricept.derive import fused
from tricept.derive import kinematics as kin
from tricept.model import Model

SX = ca.SX

# The ports after x, xdot and h, one per field of the C's structures (harness/src/ctrl_fused.c
# passes th_frame_motion's, th_ctrl_state's and th_ctrl_params' own arrays).
DESIRED = ("p", 3), ("v", 3), ("a", 3), ("quat", 4), ("w", 3), ("wdot", 3)  # th_frame_motion's order
STATE = ("dp", 3), ("dv", 3), ("q_dc", 4), ("dw", 3)
GAINS = (("kp_position", 3), ("kd_position", 3), ("kp_orientation", 3), ("kd_orientation", 3), ("mass", 3),
         ("damping", 3), ("stiffness", 3), ("rot_mass", 3), ("rot_damping", 3), ("rot_stiffness", 3), ("dt", 1))


def quat_mul(a: SX, b: SX) -> SX:
    """Hamilton product, scalar first (th_quat_mul)."""
    w = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3]
    x = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2]
    y = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1]
    z = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]
    return ca.vertcat(w, x, y, z)


def quat_conj(q: SX) -> SX:
    return ca.vertcat(q[0], -q[1:])


def quat_to_rot(q: SX) -> SX:
    """Rotation matrix of a unit quaternion (th_quat_to_rot)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        ca.horzcat(2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        ca.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


def quat_integrate(q: SX, w: SX, dt: SX) -> SX:
    """``exp(w dt / 2) q``, normalised (th_quat_integrate): exact for a constant ``w``."""
    n = ca.norm_2(w)
    half = 0.5 * n * dt
    k = ca.if_else(n > 0, ca.sin(half) / n, 0.5 * dt)
    out = quat_mul(ca.vertcat(ca.cos(half), k * w), q)
    return out / ca.norm_2(out)


def error_vector(r_e: SX, r_c: SX) -> tuple[SX, SX]:
    """``(R_e eps, eta)`` with ``(eta, eps)`` the shorter unit quaternion of ``R = R_e^T R_c``
    (eta >= 0): ``R - R^T = 4 eta S(eps)``, ``eta = sqrt(1 + tr R) / 2``. Taken from
    ``M = R_c R_e^T = R_e R R_e^T`` (``M - M^T = 4 eta S(R_e eps)``, the same trace), so eps comes
    out in the base frame without a rotation. Well conditioned for ``eta >= 1/2`` (a rotation of
    at most 120 degrees), where the controller takes this pass."""
    r = ca.mtimes(r_c, r_e.T)
    one_plus_trace = 1 + ca.trace(r)
    eta = 0.5 * ca.sqrt(ca.if_else(one_plus_trace > 0, one_plus_trace, 0))
    vee = ca.vertcat(r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1])
    return vee / (4 * eta), eta


def control_step(model: Model, x: SX, xdot: SX, h: SX, *ports: SX) -> list[SX]:
    """One impedance-control cycle; the outputs in the order of ``codegen.table``'s row
    ``control_step``: tau, gamma, y, rcond of J_s, q_p, the passive joints' cosines, p_e, R_e, the position and orientation
    errors of the inner loop, the elastic moment (base frame), its saturation
    ``||K_o^-1 K'_o eps||``, the compliant frame (th_frame_motion's fields), the next impedance
    state (th_ctrl_state's) and the orientation error's ``eta`` (the pass is valid for ``eta >= 1/2``)."""
    # One port per field (DESIRED, STATE, GAINS), so that the C passes its structures' own arrays.
    names = [n for n, _ in DESIRED + STATE + GAINS]
    if len(ports) != len(names):
        raise ValueError(f"control_step takes {len(names)} ports after x, xdot, h, not {len(ports)}")
    d = dict(zip([n for n, _ in DESIRED], ports[:len(DESIRED)]))
    s = dict(zip([n for n, _ in STATE], ports[len(DESIRED):len(DESIRED) + len(STATE)]))
    g = dict(zip([n for n, _ in GAINS], ports[len(DESIRED) + len(STATE):]))
    dt = g["dt"]
    p_e, r_e = kin.fk(model, x)
    j_e = kin.jac_e(model, x)
    jdx = kin.jac_e_dot_xdot(model, x, xdot)
    j_inv, rcond = fused.jac_e_inverse(model, x)
    v_e = ca.mtimes(j_e, xdot)
    f, mu = h[:3], h[3:]

    # Translational impedance (17)-(18): the compliant frame lags the desired one under f.
    ddp = (f - g["damping"] * s["dv"] - g["stiffness"] * s["dp"]) / g["mass"]
    c_p, c_v, c_a = d["p"] - s["dp"], d["v"] - s["dv"], d["a"] - ddp

    # Rotational impedance (19)-(21) in the compliant frame: R_c = R_d (R_c^T R_d)^T.
    q_c = quat_mul(d["quat"], quat_conj(s["q_dc"]))
    q_c = q_c / ca.norm_2(q_c)
    r_c = quat_to_rot(q_c)
    mu_c = ca.mtimes(r_c.T, mu)
    k_o = ca.diag(g["rot_stiffness"])
    kpe = ca.mtimes(kin.rot_stiffness(s["q_dc"], k_o), s["q_dc"][1:])  # K'_o eps, (21)
    saturation = ca.norm_2(kpe / g["rot_stiffness"])
    dwdot = (mu_c - g["rot_damping"] * s["dw"] - kpe) / g["rot_mass"]
    c_w = d["w"] - ca.mtimes(r_c, s["dw"])
    c_wdot = d["wdot"] - ca.mtimes(r_c, ca.cross(ca.mtimes(r_c.T, c_w), s["dw"]) + dwdot)

    # Inner motion loop (15)-(16) and the resolved acceleration y = J_e^-1 (a - Jdot_e xdot).
    eps_base, eta_ec = error_vector(r_e, r_c)
    a = ca.vertcat(c_a + g["kd_position"] * (c_v - v_e[:3]) + g["kp_position"] * (c_p - p_e),
                   c_wdot + g["kd_orientation"] * (c_w - v_e[3:]) + g["kp_orientation"] * eps_base)
    y = ca.mtimes(j_inv, a - jdx)

    # Inverse dynamics with force compensation J_e^T h (10) and the actuator mapping.
    gamma, tau = fused.inverse_dynamics_tau(model, x, xdot, y, ca.mtimes(j_e.T, h))

    # The impedance deviation advanced (semi-implicit Euler; exact rotation update).
    dv_next = s["dv"] + dt * ddp
    dp_next = s["dp"] + dt * dv_next
    dw_next = s["dw"] + dt * dwdot
    q_next = quat_integrate(s["q_dc"], dw_next, dt)
    cos_cardan, cos_spherical = kin.passive_cosines(model, x[:3])  # for the limits, with the legs'
    return [tau, gamma, y, rcond, kin.leg_lengths(model, x[:3]), ca.vertcat(cos_cardan, cos_spherical), p_e, r_e,
            c_p - p_e, eps_base, ca.mtimes(r_c, kpe), saturation, c_p, c_v, c_a, q_c, c_w, c_wdot,
            dp_next, dv_next, q_next, dw_next, eta_ec]
