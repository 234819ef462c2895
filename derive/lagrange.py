"""Lagrangian mechanics shared by the models: the Christoffel form of C from a mass matrix."""

from __future__ import annotations

import casadi as ca

SX = ca.SX


def christoffel(b: SX, q: SX, qdot: SX) -> SX:
    """``C(q, qdot)`` from the Christoffel symbols of the mass matrix ``b(q)``.

    ``C_ij = sum_k c_ijk qdot_k``, ``c_ijk = (dB_ij/dq_k + dB_ik/dq_j - dB_jk/dq_i) / 2``, which
    in matrix form is ``C = (Bdot + D - D^T) / 2`` with ``D = d(B qdot)/dq`` at fixed qdot. Hence
    ``Bdot - 2C = D^T - D`` is skew-symmetric.
    """
    b_dot = ca.jtimes(b, q, qdot)
    d = ca.jacobian(ca.mtimes(b, qdot), q)
    return 0.5 * (b_dot + d - d.T)
