"""A second, independent derivation of the kinematics in sympy.

It shares no code with :mod:`derive.kinematics`: rotations come from sympy's quaternion
algebra (axis-angle products), the platform origin from its closed form
``p = r [sin b, -sin a cos b, cos a cos b]``, and ``K'_o`` column by column from
``2 (eta k_j + eps x k_j)``. The tests compare both derivations at random points; the docs
renderer prints these expressions. Pure: nothing here writes files.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from sympy.algebras.quaternion import Quaternion

from tricept.model import Model

alpha, beta, r = sp.symbols("alpha beta r", real=True)
q4, q5, q6 = sp.symbols("q_4 q_5 q_6", real=True)
d_w, d_e = sp.symbols("d_w d_e", real=True)
X_P = sp.Matrix([alpha, beta, r])


def axis_rotation(axis: tuple[int, int, int], angle: sp.Expr) -> sp.Matrix:
    """Active rotation matrix about a unit axis, from the unit quaternion of that rotation."""
    return Quaternion.from_axis_angle(axis, angle).to_rotation_matrix()


def platform_rotation() -> sp.Matrix:
    product = axis_rotation((1, 0, 0), alpha) * axis_rotation((0, 1, 0), beta)
    # The quaternion route yields half angles; expanded back they read as R_x(alpha) R_y(beta).
    return product.applyfunc(lambda e: sp.expand(sp.expand_trig(sp.simplify(e))))


def platform_origin() -> sp.Matrix:
    return r * sp.Matrix([sp.sin(beta), -sp.sin(alpha) * sp.cos(beta), sp.cos(alpha) * sp.cos(beta)])


@dataclass(frozen=True)
class LegSymbols:
    a: sp.Matrix  # Cardan centre, base frame
    b: sp.Matrix  # spherical joint, platform frame


def leg_symbols(i: int) -> LegSymbols:
    a = sp.Matrix(sp.symbols(f"a_{i}x a_{i}y a_{i}z", real=True))
    b = sp.Matrix(sp.symbols(f"b_{i}x b_{i}y b_{i}z", real=True))
    return LegSymbols(a, b)


def leg_vector(leg: LegSymbols) -> sp.Matrix:
    """``l_i = p + R_p b_i - a_i`` in the base frame."""
    return platform_origin() + platform_rotation() * leg.b - leg.a


def leg_length(leg: LegSymbols) -> sp.Expr:
    l = leg_vector(leg)
    return sp.sqrt((l.T * l)[0, 0])


def leg_lengths_generic() -> sp.Matrix:
    return sp.Matrix([leg_length(leg_symbols(i)) for i in (1, 2, 3)])


def jac_p_inv_generic() -> sp.Matrix:
    return leg_lengths_generic().jacobian(X_P)


def skew(v: sp.Matrix) -> sp.Matrix:
    return sp.Matrix([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def rot_stiffness_generic() -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """``(quat, K_o, K'_o)`` with ``K'_o[:, j] = 2 (eta K_o[:, j] + eps x K_o[:, j])``."""
    eta = sp.Symbol("eta", real=True)
    eps = sp.Matrix(sp.symbols("epsilon_x epsilon_y epsilon_z", real=True))
    k = sp.Matrix(3, 3, lambda i, j: sp.Symbol(f"k_{i + 1}{j + 1}", real=True))
    cols = [2 * (eta * k[:, j] + eps.cross(k[:, j])) for j in range(3)]
    return sp.Matrix([eta, *eps]), k, sp.Matrix.hstack(*cols)


def _substitutions(model: Model) -> dict:
    subs = {}
    for i, (a, b) in enumerate(zip(model.geometry.base_joints, model.geometry.platform_joints), start=1):
        leg = leg_symbols(i)
        subs.update(dict(zip(leg.a, a)))
        subs.update(dict(zip(leg.b, b)))
    return subs


def numeric_kinematics(model: Model):
    """``(k, J_p^{-1})`` of the model as numpy callables of ``(alpha, beta, r)``."""
    subs = _substitutions(model)
    k = leg_lengths_generic().subs(subs)
    jac = k.jacobian(X_P)
    return sp.lambdify((alpha, beta, r), k, "numpy"), sp.lambdify((alpha, beta, r), jac, "numpy")


def numeric_rot_stiffness():
    """``K'_o`` as a numpy callable of ``(quat (4,), K_o (3, 3))``."""
    quat, k, kp = rot_stiffness_generic()
    f = sp.lambdify((list(quat), list(k)), kp, "numpy")
    return lambda qv, kv: f(list(qv), list(kv.reshape(-1)))


def wrist_rotation() -> sp.Matrix:
    return axis_rotation((0, 0, 1), q4) * axis_rotation((0, 1, 0), q5) * axis_rotation((0, 0, 1), q6)


def platform_point_jacobian(leg: LegSymbols) -> sp.Matrix:
    """``d(p + R_p b_i)/dx_p`` (3x3): row i of J_p^{-1} is ``l_i^T`` times this over ``q_i``."""
    s_i = platform_origin() + platform_rotation() * leg.b
    return s_i.jacobian(X_P).applyfunc(sp.simplify)


alpha_d, beta_d, r_d, q4_d, q5_d, q6_d = sp.symbols(
    r"\dot{\alpha} \dot{\beta} \dot{r} \dot{q}_4 \dot{q}_5 \dot{q}_6", real=True)
X_DOT = sp.Matrix([alpha_d, beta_d, r_d, q4_d, q5_d, q6_d])


def body_angular_velocities() -> dict[str, sp.Matrix]:
    """Angular velocity of each body of the spec's table, base frame: the sum of the unit axes
    of the rotations that move it, times their rates."""
    r_a = axis_rotation((1, 0, 0), alpha)
    r_p = platform_rotation()
    r_4 = r_p * axis_rotation((0, 0, 1), q4)
    r_5 = r_4 * axis_rotation((0, 1, 0), q5)
    r_e = r_5 * axis_rotation((0, 0, 1), q6)
    w_sleeve = sp.Matrix([1, 0, 0]) * alpha_d + r_a[:, 1] * beta_d
    w_1 = w_sleeve + r_p[:, 2] * q4_d
    w_2 = w_1 + r_4[:, 1] * q5_d
    w_3 = w_2 + r_e[:, 2] * q6_d
    raw = {"gimbal": sp.Matrix([1, 0, 0]) * alpha_d, "sleeve": w_sleeve, "platform": w_sleeve,
           "wrist1": w_1, "wrist2": w_2, "wrist3": w_3}
    return {k: v.applyfunc(lambda e: sp.collect(sp.expand(sp.expand_trig(e)), list(X_DOT))) for k, v in raw.items()}


def piston_velocity(i: int) -> sp.Matrix:
    """Velocity of piston i's point mass at ``p + R_p b_i`` (base frame)."""
    s_i = platform_origin() + platform_rotation() * leg_symbols(i).b
    v = s_i.jacobian(X_P) * X_DOT[:3, :]
    return v.applyfunc(lambda e: sp.collect(sp.expand(e), list(X_DOT)))
