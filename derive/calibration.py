"""The measurement model of kinematic calibration (spec section 8), in CasADi SX.

An instrument measures a target fixed to the tool, in the instrument's frame, at poses where the
joint readings ``rho`` (6) are logged. With the parameters ``theta`` (PARAMETERS, below):

- true joint values ``q = rho + delta`` (the six zero offsets, spec section 4);
- ``x_p`` solves the direct kinematics ``k(x_p; a, b) = q_p`` of the parallel structure
  (spec section 2, ``k_i = |R_p (b_i + [0, 0, r]) - a_i|``), near the nominal robot's solution;
- the tool pose ``(p_e, R_e)`` from ``x = (x_p, q_w)`` with ``d_w`` and ``d_e``;
- the target ``t = p_e + R_e s`` and its measurement ``m = R_I t + t_I``, where
  ``R_I = R_I0 (I + S(phi))``: the instrument's rotation is carried as a reference ``R_I0`` (an
  input, updated outside) and a rotation vector ``phi`` in the base frame, always evaluated at
  ``phi = 0``, where ``I + S(phi)`` and ``exp(S(phi))`` agree to first order, so the value and
  the Jacobian are exact there.

``x_p`` is an input, not a function of ``theta`` in closed form. Its derivatives come from the
implicit-function theorem on the closure ``c(x_p, theta) = k(x_p; a, b) - (rho_p + delta_p) = 0``:
``dx_p/dtheta = -(dc/dx_p)^-1 dc/dtheta``, and ``dm/dtheta = dm/dtheta|x_p + dm/dx_p dx_p/dtheta``
(``dc/dx_p = J_p^-1`` of the robot with these parameters, inverted by its adjugate).

With ``orientation`` the target also has a frame, ``R_t = R_e R_s0 (I + S(psi))`` in the base
frame (``psi``, 3 more parameters after PARAMETERS, in the target frame), measured as
``R_I R_t``; its residual is the rotation vector of ``R_meas^T R_pred`` to first order,
``vee(R_meas^T R_pred - R_pred^T R_meas) / 2``.

Every function here is pure: a model in, CasADi functions out. Nothing is written.
"""

from __future__ import annotations

import casadi as ca

from tricept.derive.kinematics import adjugate_3x3, platform_rotation, skew, wrist_rotation
from tricept.model import Model

SX = ca.SX

# The parameters of spec section 8, in the order that decides which of two dependent ones is
# kept (the earlier; with orientation measurements the target frame's rotation comes after the
# target's position, see priority): the measurement's own first (the instrument transform, the target offset),
# then the joint offsets, then the geometry, with d_w and d_e last. So the base frame's rotation
# about x is fixed by the last Cardan coordinate it moves, the platform origin's place along the
# radial link by d_w, the tool length by d_e against the target's z, and q6's zero by the
# target's angle about the tool axis (tricept.ident.kinematic names the four).
INSTRUMENT = ("instrument_rx", "instrument_ry", "instrument_rz", "instrument_tx", "instrument_ty", "instrument_tz")
TARGET = ("target_x", "target_y", "target_z")
OFFSETS = ("offset_q1", "offset_q2", "offset_q3", "offset_q4", "offset_q5", "offset_q6")
BASE_JOINTS = tuple(f"a{i}_{c}" for i in (1, 2, 3) for c in "xyz")
PLATFORM_JOINTS = tuple(f"b{i}_{c}" for i in (1, 2, 3) for c in "xyz")
LENGTHS = ("d_w", "d_e")
PARAMETERS = INSTRUMENT + TARGET + OFFSETS + BASE_JOINTS + PLATFORM_JOINTS + LENGTHS
TARGET_ROTATION = ("target_rx", "target_ry", "target_rz")
# Units of each parameter, for messages and the sidecar.
UNITS = {**{n: "rad" for n in INSTRUMENT[:3] + OFFSETS[3:] + TARGET_ROTATION},
         **{n: "m" for n in INSTRUMENT[3:] + TARGET + OFFSETS[:3] + BASE_JOINTS + PLATFORM_JOINTS + LENGTHS}}


def parameter_names(orientation: bool = False) -> tuple[str, ...]:
    """The calibration parameters, in the order of ``theta``."""
    return PARAMETERS + (TARGET_ROTATION if orientation else ())


def priority(names: tuple[str, ...]) -> list[int]:
    """The indices of ``names`` in priority order: PARAMETERS' with the target frame's rotation
    (stored last) beside the target's position."""
    order = INSTRUMENT + TARGET + TARGET_ROTATION + OFFSETS + BASE_JOINTS + PLATFORM_JOINTS + LENGTHS
    return sorted(range(len(names)), key=lambda j: order.index(names[j]))


class _Split:
    """The named pieces of a symbolic ``theta``."""

    def __init__(self, theta: SX):
        self.phi, self.t_i, self.s, self.delta = theta[0:3], theta[3:6], theta[6:9], theta[9:15]
        self.a = [theta[15 + 3 * i:18 + 3 * i] for i in range(3)]
        self.b = [theta[24 + 3 * i:27 + 3 * i] for i in range(3)]
        self.d_w, self.d_e = theta[33], theta[34]
        self.psi = theta[35:38] if theta.numel() > len(PARAMETERS) else None


def closure(x_p: SX, rho_p: SX, th: _Split) -> SX:
    """``k(x_p; a, b) - (rho_p + delta_p)`` (3): zero where ``x_p`` explains the leg readings."""
    rp = platform_rotation(x_p)
    radial = ca.vertcat(0, 0, x_p[2])
    legs = [ca.norm_2(ca.mtimes(rp, th.b[i] + radial) - th.a[i]) for i in range(3)]
    return ca.vertcat(*legs) - (rho_p + th.delta[:3])


def tool_pose(x_p: SX, q_w: SX, th: _Split) -> tuple[SX, SX]:
    """``(p_e, R_e)`` with the parameters' ``d_w`` and ``d_e`` (spec section 2)."""
    rp = platform_rotation(x_p)
    r_e = ca.mtimes(rp, wrist_rotation(q_w))
    p_e = ca.mtimes(rp, ca.vertcat(0, 0, x_p[2] + th.d_w)) + r_e[:, 2] * th.d_e
    return p_e, r_e


def _implicit(x_p: SX, value: SX, c: SX, theta: SX) -> SX:
    """``d value / d theta`` with ``x_p(theta)`` defined by ``c(x_p, theta) = 0``."""
    adj, det = adjugate_3x3(ca.jacobian(c, x_p))
    dx_p = -ca.mtimes(adj, ca.jacobian(c, theta)) / det
    return ca.jacobian(value, theta) + ca.mtimes(ca.jacobian(value, x_p), dx_p)


def measurement_functions(model: Model, orientation: bool = False) -> dict[str, ca.Function]:
    """The calibration's CasADi functions (module notes); ``model`` only names them.

    - ``measure(rho, x_p, theta, R_I0[, R_s0]) -> (m, dm/dtheta[, e_R, de_R/dtheta, R_pred])``:
      ``m`` (3) and its total Jacobian (3 x n); with ``orientation`` also the predicted target
      frame ``R_pred = R_I0 R_e R_s0`` (3x3, at ``phi = psi = 0``) and ``de_R/dtheta`` (3 x n),
      the Jacobian of the rotation vector of ``R_pred(theta)^T R_pred(theta + d)`` (target frame):
      ``R_pred(theta + d) ~ R_pred (I + S(de_R/dtheta d))``.
    - ``dk_step(rho_p, x_p, theta) -> (x_p_next, |c|_inf)``: one Newton step on the closure.
    """
    n = len(parameter_names(orientation))
    rho, x_p, theta = SX.sym("rho", 6), SX.sym("x_p", 3), SX.sym("theta", n)
    r_i0 = SX.sym("R_I0", 3, 3)
    th = _Split(theta)
    c = closure(x_p, rho[:3], th)
    q_w = rho[3:] + th.delta[3:]
    p_e, r_e = tool_pose(x_p, q_w, th)
    r_i = ca.mtimes(r_i0, ca.DM.eye(3) + skew(th.phi))
    m = ca.mtimes(r_i, p_e + ca.mtimes(r_e, th.s)) + th.t_i
    ins, outs = [rho, x_p, theta, r_i0], [m, _implicit(x_p, m, c, theta)]
    names_in, names_out = ["rho", "x_p", "theta", "R_I0"], ["m", "dm_dtheta"]
    if orientation:
        r_s0 = SX.sym("R_s0", 3, 3)
        r_pred0 = ca.mtimes([r_i0, r_e, r_s0])  # the prediction at phi = psi = 0
        r_pred = ca.mtimes([r_i, r_e, r_s0, ca.DM.eye(3) + skew(th.psi)])
        # The rotation vector of A^T R_pred to first order, vee(A^T R_pred - R_pred^T A) / 2, with
        # A held fixed while differentiating and then set to the prediction itself.
        held = SX.sym("A", 3, 3)
        w = ca.mtimes(held.T, r_pred)
        e_r = ca.vertcat(w[2, 1] - w[1, 2], w[0, 2] - w[2, 0], w[1, 0] - w[0, 1]) / 2
        jac_r = ca.substitute(_implicit(x_p, e_r, c, theta), held, r_pred0)
        ins.append(r_s0)
        names_in.append("R_s0")
        outs += [r_pred0, jac_r]
        names_out += ["R_pred", "deR_dtheta"]
    measure = ca.Function(f"{model.name}_calibration_measure", ins, outs, names_in, names_out)
    adj, det = adjugate_3x3(ca.jacobian(c, x_p))
    step = ca.Function(f"{model.name}_calibration_dk_step", [rho[:3], x_p, theta],
                       [x_p - ca.mtimes(adj, c) / det, ca.norm_inf(c)], ["rho_p", "x_p", "theta"], ["x_p_next", "residual"])
    return {"measure": measure, "dk_step": step}
