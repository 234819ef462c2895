"""Fused functions for the control cycle: each computes in one pass what the cycle would
otherwise get from several of the spec's functions, so sines, rotations and Jacobians are
formed once. They are extensions beside the spec's table, verified against it in the tests.
"""

from __future__ import annotations

import casadi as ca

from tricept.derive import dynamics as dyn
from tricept.derive import kinematics as kin
from tricept.derive import rnea
from tricept.derive.dynamics import APPROXIMATE, LegAssumptions
from tricept.model import Model
from tricept.model import pose

SX = ca.SX


def _max(a: SX, b: SX) -> SX:
    # A select, not fmax: C's fmax is a libm call on common targets, and the arguments here
    # are sums of absolute values (never NaN where the result is used).
    return ca.if_else(a >= b, a, b)


def _largest(values: list[SX]) -> SX:
    out = values[0]
    for v in values[1:]:
        out = _max(out, v)
    return out


def _norm1(m: SX) -> SX:
    """The 1-norm (largest column sum of absolute values) of a matrix."""
    return _largest([ca.sum1(ca.fabs(m[:, j])) for j in range(m.shape[1])])


def cldk_inverse_rate(model: Model, x_p: SX, q_pd: SX, qdot_pd: SX, gain: SX) -> list[SX]:
    """``[xdot_p, e, rcond]`` of the inverse CLDK: ``xdot_p = J_p (qdot_pd + K e)``.

    ``rcond = |det A| / (||A||_1 ||adj A||_1)`` is the exact reciprocal 1-norm condition number
    of ``A = J_p^{-1}`` (0 where A is singular); the caller must refuse ``xdot_p`` when it is small.
    """
    e = q_pd - kin.leg_lengths(model, x_p)
    a = kin.jac_p_inv(model, x_p)
    adj, det = kin.adjugate_3x3(a)
    denom = _norm1(a) * _norm1(adj)
    rcond = ca.if_else(denom > 0, ca.fabs(det) / denom, 0)
    xdot_p = ca.mtimes(adj, qdot_pd + gain * e) / det
    return [xdot_p, e, rcond]


def cldk_transpose_rate(model: Model, x_p: SX, q_pd: SX, gain: SX) -> list[SX]:
    """``[xdot_p, e]`` of the transpose CLDK: ``xdot_p = (J_p^{-1})^T K e``."""
    e = q_pd - kin.leg_lengths(model, x_p)
    return [ca.mtimes(kin.jac_p_inv(model, x_p).T, gain * e), e]


def jac_e_inverse(model: Model, x: SX) -> tuple[SX, SX]:
    """``(J_e^{-1}, rcond)`` in closed form, by the spherical wrist's block structure.

    The wrist centre ``o_w`` moves with ``x_p`` only, so its Jacobian is block lower
    triangular, ``J_w = [[A, 0], [C, D]]`` with ``A = d o_w / d x_p`` and ``[C, D]`` the joint
    axes; the tool point adds ``v_e = v_w - S(p_e - o_w) omega``, i.e. ``J_e = T J_w`` with
    ``T = [[I, -S(r)], [0, I]]``, ``r = p_e - o_w``. Hence ``J_e^{-1} = J_w^{-1} T^{-1}``,
    ``J_w^{-1} = [[A^-1, 0], [-D^-1 C A^-1, D^-1]]`` and ``T^{-1} = [[I, S(r)], [0, I]]``,
    with the 3x3 inverses by adjugates. ``det A = (r + d_w)^2 cos(beta)`` (up to sign) and
    ``det D = -sin(q5)``: J_e is singular exactly where ``cos beta = 0`` or ``sin q5 = 0``
    (``r + d_w > 0`` is enforced by the model loader). ``rcond = 1 / (||J_s||_1 ||J_s^-1||_1)``
    is the exact reciprocal 1-norm condition number of the dimensionless ``J_s`` (:func:`task_scaled`),
    0 on the singular sets, where ``J_e^{-1}`` is not finite and must not be used.
    """
    x_p = x[:3]
    o_w = kin.wrist_centre(model, x_p)
    p_e, _ = kin.fk(model, x)
    axes = kin.joint_axes(x)
    adj_a, det_a = kin.adjugate_3x3(ca.jacobian(o_w, x_p))
    adj_d, det_d = kin.adjugate_3x3(axes[:, 3:])
    a_inv, d_inv = adj_a / det_a, adj_d / det_d
    s_r = kin.skew(p_e - o_w)
    lower = -ca.mtimes([d_inv, axes[:, :3], a_inv])
    inv = ca.vertcat(ca.horzcat(a_inv, ca.mtimes(a_inv, s_r)), ca.horzcat(lower, ca.mtimes(lower, s_r) + d_inv))
    norm_s, norm_s_inv = task_scaled_norms(model, kin.jac_e(model, x), inv)
    rcond = ca.if_else(ca.fabs(det_a * det_d) > 0, 1 / (norm_s * norm_s_inv), 0)
    return inv, rcond


def _task_scales(model: Model) -> tuple[list, list, list, list]:
    """``(row, col, row_inv, col_inv)`` with ``J_s = diag(row) J_e diag(col)`` (:func:`task_scaled`):
    the linear rows over ``L``, the r column times ``L``; the inverses written with ``L`` and
    ``1/L`` themselves (``1/(1/L)`` need not round to ``L``)."""
    length = pose.task_length(model)
    return [1 / length] * 3 + [1] * 3, [1, 1, length, 1, 1, 1], [length] * 3 + [1] * 3, [1, 1, 1 / length, 1, 1, 1]


def _scaled_column_sums(a: SX, row: list, col: list) -> list[SX]:
    """The column sums of ``diag(row) a diag(col)`` for ``a >= 0`` and positive scales, each row
    scale applied once to the sum of the rows that share it (a scale of 1 costs nothing)."""
    scales = list(dict.fromkeys(row))
    return [col[j] * sum((s * ca.sum1(a[[i for i in range(len(row)) if row[i] == s], j]) for s in scales), SX(0))
            for j in range(a.shape[1])]


def task_scaled_norms(model: Model, j_e: SX, j_e_inv: SX) -> tuple[SX, SX]:
    """``(||J_s||_1, ||J_s^-1||_1)`` of :func:`task_scaled` without forming J_s: the scalings are
    diagonal and positive, so each column sum of absolute values is the unscaled one's row groups
    weighted (:func:`_scaled_column_sums`): 12 products instead of 72 (the same norms up to
    rounding)."""
    row, col, row_inv, col_inv = _task_scales(model)
    # J_s^-1 = diag(col_inv) J_e^-1 diag(row_inv)
    return (_largest(_scaled_column_sums(ca.fabs(j_e), row, col)),
            _largest(_scaled_column_sums(ca.fabs(j_e_inv), col_inv, row_inv)))


def task_scaled(model: Model, j_e: SX, j_e_inv: SX) -> tuple[SX, SX]:
    """``(J_s, J_s^-1)``, J_e made dimensionless by the task length ``L`` (tricept.model.pose.
    task_length): ``J_s = diag(I/L, I) J_e diag(1, 1, L, 1, 1, 1)``, its inverse
    ``diag(1, 1, 1/L, 1, 1, 1) J_e^-1 diag(L I, I)``. J_e's columns mix rad and m (r) and its rows
    m/s and rad/s, so its condition number depends on the unit of length; J_s's does not."""
    row, col, row_inv, col_inv = _task_scales(model)
    def diag(v: list) -> SX:
        return ca.diag(ca.vertcat(*v))
    return ca.mtimes([diag(row), j_e, diag(col)]), ca.mtimes([diag(col_inv), j_e_inv, diag(row_inv)])


def tool_kinematics(model: Model, x: SX, xdot: SX) -> list[SX]:
    """``[p_e, R_e, J_e, Jdot_e xdot, J_e^{-1}, rcond, q_p]``: everything the controller needs of
    the kinematics in one pass (J_e^{-1} and rcond as in :func:`jac_e_inverse`; q_p the leg
    lengths, for the limit check)."""
    p_e, r_e = kin.fk(model, x)
    j_e = kin.jac_e(model, x)
    inv, rcond = jac_e_inverse(model, x)
    return [p_e, r_e, j_e, ca.jtimes(ca.mtimes(j_e, xdot), x, xdot), inv, rcond, kin.leg_lengths(model, x[:3])]


def workspace_pose(model: Model, x: SX) -> list[SX]:
    """``[p_e, o_w, q_p, det J_p^-1, rcond J_p^-1, det J_e, rcond J_e, w_v]``: what a workspace
    sweep (tricept workspace) needs of one pose, in one pass. The reciprocal conditions are the
    exact 1-norm ones of :func:`cldk_inverse_rate` and of the dimensionless
    ``J_s = diag(I/L, I) J_e diag(1, 1, L, 1, 1, 1)``, ``L = |r + d_w|`` at home (the controller's
    rcond_je; 0 where singular); ``det J_e = det A det D`` by the wrist's block structure
    (:func:`jac_e_inverse`); ``w_v = sqrt(det(J_v J_v^T))``, Yoshikawa's measure of the tool
    point's translation with ``J_v`` the linear rows of J_s (dimensionless: J_e's own mix m/rad
    and m/m columns, so its determinant has no unit)."""
    x_p = x[:3]
    p_e, _ = kin.fk(model, x)
    o_w = kin.wrist_centre(model, x_p)
    a = kin.jac_p_inv(model, x_p)
    adj, det_jp = kin.adjugate_3x3(a)
    denom = _norm1(a) * _norm1(adj)
    rcond_jp = ca.if_else(denom > 0, ca.fabs(det_jp) / denom, 0)
    axes = kin.joint_axes(x)
    _, det_a = kin.adjugate_3x3(ca.jacobian(o_w, x_p))
    _, det_d = kin.adjugate_3x3(axes[:, 3:])
    inv, rcond_je = jac_e_inverse(model, x)
    j_s, _ = task_scaled(model, kin.jac_e(model, x), inv)
    j_v = j_s[:3, :]
    _, det_vv = kin.adjugate_3x3(ca.mtimes(j_v, j_v.T))
    w_v = ca.sqrt(ca.if_else(det_vv > 0, det_vv, 0))
    return [p_e, o_w, kin.leg_lengths(model, x_p), det_jp, rcond_jp, det_a * det_d, rcond_je, w_v]


def inverse_dynamics_tau(model: Model, x: SX, xdot: SX, y: SX, gamma_ext: SX,
                         assumptions: LegAssumptions = APPROXIMATE) -> list[SX]:
    """``[gamma, tau]`` with ``gamma = B y + C xdot + g + gamma_ext`` and ``tau = J^T gamma``, of
    the approximate model or (``assumptions`` EXACT) the exact one."""
    gamma = rnea.inverse_dynamics_rnea(model, x, xdot, y, assumptions) + gamma_ext
    return [gamma, dyn.actuator_forces(model, x, gamma)]
