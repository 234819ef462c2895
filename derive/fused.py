"""Fused functions for the control cycle: each computes in one pass what the cycle would
otherwise get from several of the spec's functions, so sines, rotations and Jacobians are
formed once. They are extensions beside the spec's table, verified against it in the tests.
"""

from __future__ import annotations

import casadi as ca

from tricept.derive import dynamics as dyn
from tricept.derive import kinematics as kin
from tricept.derive import rnea
from tricept.model import Model

SX = ca.SX


def _norm1(m: SX) -> SX:
    cols = [ca.sum1(ca.fabs(m[:, j])) for j in range(m.shape[1])]
    return ca.fmax(ca.fmax(cols[0], cols[1]), cols[2])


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


def tool_kinematics(model: Model, x: SX, xdot: SX) -> list[SX]:
    """``[p_e, R_e, J_e, Jdot_e xdot]``: everything the controller needs of the kinematics."""
    p_e, r_e = kin.fk(model, x)
    j_e = kin.jac_e(model, x)
    return [p_e, r_e, j_e, ca.jtimes(ca.mtimes(j_e, xdot), x, xdot)]


def inverse_dynamics_tau(model: Model, x: SX, xdot: SX, y: SX, gamma_ext: SX) -> list[SX]:
    """``[gamma, tau]`` with ``gamma = B y + C xdot + g + gamma_ext`` and ``tau = J^T gamma``."""
    gamma = rnea.inverse_dynamics_rnea(model, x, xdot, y) + gamma_ext
    return [gamma, dyn.actuator_forces(model, x, gamma)]
