"""Symbolic kinematics of the Tricept class in CasADi SX (spec section 2).

Frames: ``R_p = R_x(alpha) R_y(beta)``, ``p = R_p [0, 0, r]``, ``o_w = p + R_p [0, 0, d_w]``,
``R_e = R_p R_z(q4) R_y(q5) R_z(q6)``, ``p_e = o_w + R_e [0, 0, d_e]``. SI units, radians.
Every function here is pure: it takes a model and symbols and returns expressions.
"""

from __future__ import annotations

import casadi as ca

from tricept.model import Model
from tricept.model.pose import WRIST_SINGULAR_SIN

SX = ca.SX


def rot_x(a: SX) -> SX:
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))


def rot_y(a: SX) -> SX:
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))


def rot_z(a: SX) -> SX:
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def skew(v: SX) -> SX:
    """Cross-product matrix: ``skew(a) @ b == cross(a, b)``."""
    return ca.vertcat(ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]), ca.horzcat(-v[1], v[0], 0))


def e_z(scale: SX | float = 1.0) -> SX:
    return ca.vertcat(0, 0, scale)


def platform_rotation(x_p: SX) -> SX:
    return ca.mtimes(rot_x(x_p[0]), rot_y(x_p[1]))


def platform_origin(x_p: SX) -> SX:
    return ca.mtimes(platform_rotation(x_p), e_z(x_p[2]))


def leg_vectors(model: Model, x_p: SX) -> list[SX]:
    """``l_i = p + R_p b_i - a_i``, base frame: from Cardan centre to spherical joint."""
    rp, p = platform_rotation(x_p), platform_origin(x_p)
    g = model.geometry
    return [p + ca.mtimes(rp, ca.DM(b)) - ca.DM(a) for a, b in zip(g.base_joints, g.platform_joints)]


def leg_lengths(model: Model, x_p: SX) -> SX:
    """``q_p = k(x_p)``, the inverse kinematics of the parallel structure."""
    return ca.vertcat(*[ca.norm_2(l) for l in leg_vectors(model, x_p)])


def home_leg_axes(model: Model) -> tuple[tuple[tuple[float, ...], ...], tuple[tuple[float, ...], ...]]:
    """``(u, v)`` at the model's home pose: ``u[i]`` the unit leg axis ``u_i`` (base frame) and
    ``v[i] = R_p^T u_i`` (the leg seen from the platform), the directions the passive-joint
    limits are measured from (spec section 4). Each component is the correctly rounded value of
    its exact expression in the model's numbers (mpmath at 40 digits, rounded once), so the
    emitted constants do not depend on the machine's libm or BLAS."""
    import mpmath

    g = model.geometry
    with mpmath.workdps(40):
        alpha, beta, r = (mpmath.mpf(v) for v in model.home[:3])
        ca_, sa, cb, sb = mpmath.cos(alpha), mpmath.sin(alpha), mpmath.cos(beta), mpmath.sin(beta)
        rp = mpmath.matrix([[cb, 0, sb], [sa * sb, ca_, -sa * cb], [-ca_ * sb, sa, ca_ * cb]])  # R_x R_y
        u_out, v_out = [], []
        for a, b in zip(g.base_joints, g.platform_joints):
            lv = rp * mpmath.matrix([b[0], b[1], b[2] + r]) - mpmath.matrix(list(a))
            u = lv / mpmath.norm(lv)
            v = rp.T * u
            u_out.append(tuple(float(c) for c in u))
            v_out.append(tuple(float(c) for c in v))
    return tuple(u_out), tuple(v_out)


def passive_cosines(model: Model, x_p: SX) -> tuple[SX, SX]:
    """``(cos_cardan, cos_spherical)`` (3 each): the cosines of the passive joints' swings from
    home (spec section 4): ``u_i . u_i(home)`` in the base frame (the Cardan joint) and
    ``(R_p^T u_i) . (R_p^T u_i)(home)`` (the spherical joint), with ``u_i = l_i / q_i``. A swing is
    within ``limits.cardan`` (``limits.spherical``) where its cosine is at least the limit's."""
    u_home, v_home = home_leg_axes(model)
    rp = platform_rotation(x_p)
    cos_c, cos_s = [], []
    # From the legs l_i of leg_lengths (the lengths and J_p^-1 share them): (R_p^T l_i) . v0 is
    # l_i . (R_p v0), one rotation of a constant instead of the leg rotated into the platform.
    for leg, u0, v0 in zip(leg_vectors(model, x_p), u_home, v_home):
        q = ca.norm_2(leg)
        cos_c.append(ca.dot(leg, ca.DM(u0)) / q)
        cos_s.append(ca.dot(leg, ca.mtimes(rp, ca.DM(v0))) / q)
    return ca.vertcat(*cos_c), ca.vertcat(*cos_s)


def jac_p_inv(model: Model, x_p: SX) -> SX:
    """``J_p^{-1} = dk/dx_p`` (3x3): maps ``xdot_p`` to leg rates."""
    return ca.jacobian(leg_lengths(model, x_p), x_p)


def symmetric(m: SX) -> SX:
    """A square ``m`` that is symmetric in exact arithmetic, rebuilt from its upper triangle: CasADi
    cannot see that ``(E I E^T)_10`` equals ``(E I E^T)_01``, so left alone it computes both (and
    everything built on them twice)."""
    n = m.shape[0]
    return ca.vertcat(*[ca.horzcat(*[m[min(i, j), max(i, j)] for j in range(n)]) for i in range(n)])


def adjugate_3x3(m: SX) -> tuple[SX, SX]:
    """``(adj m, det m)`` in closed form: ``m^{-1} = adj m / det m``, short straight-line code
    with no pivoting branches."""
    adj = ca.horzcat(
        ca.cross(m[:, 1], m[:, 2]), ca.cross(m[:, 2], m[:, 0]), ca.cross(m[:, 0], m[:, 1])
    ).T
    return adj, ca.dot(m[:, 0], ca.cross(m[:, 1], m[:, 2]))


def inverse_3x3(m: SX) -> SX:
    """Closed-form inverse by the adjugate."""
    adj, det = adjugate_3x3(m)
    return adj / det


def jac_p(model: Model, x_p: SX) -> SX:
    """``J_p = (J_p^{-1})^{-1}``; singular where the legs' lines lose independence."""
    return inverse_3x3(jac_p_inv(model, x_p))


def wrist_rotation(q_w: SX) -> SX:
    """``R_z(q4) R_y(q5) R_z(q6)``: the wrist relative to the platform (ZYZ Euler angles)."""
    return ca.mtimes([rot_z(q_w[0]), rot_y(q_w[1]), rot_z(q_w[2])])


def wrist_centre(model: Model, x_p: SX) -> SX:
    return ca.mtimes(platform_rotation(x_p), e_z(x_p[2] + model.geometry.wrist_offset))


def fk(model: Model, x: SX) -> tuple[SX, SX]:
    """Tool pose ``(p_e, R_e)`` in the base frame from ``x = (alpha, beta, r, q4, q5, q6)``."""
    r_e = ca.mtimes(platform_rotation(x[:3]), wrist_rotation(x[3:]))
    p_e = wrist_centre(model, x[:3]) + ca.mtimes(r_e, e_z(model.geometry.tool_offset))
    return p_e, r_e


def joint_axes(x: SX) -> SX:
    """Unit axes (base frame, 3x6) of the angular velocity contributed by each coordinate.

    ``omega_e = sum_j axes[:, j] xdot_j``: alpha turns about x_0, beta about R_x(alpha) y,
    r translates (no rotation), q4 about R_p z, q5 about R_p R_z(q4) y, q6 about R_e z.
    """
    r_a = rot_x(x[0])
    r_p = ca.mtimes(r_a, rot_y(x[1]))
    r_4 = ca.mtimes(r_p, rot_z(x[3]))
    r_5 = ca.mtimes(r_4, rot_y(x[4]))
    r_e = ca.mtimes(r_5, rot_z(x[5]))
    zero = ca.DM.zeros(3, 1)
    return ca.horzcat(ca.DM([1, 0, 0]), r_a[:, 1], zero, r_p[:, 2], r_4[:, 1], r_e[:, 2])


def jac_e(model: Model, x: SX) -> SX:
    """Geometric Jacobian (6x6): ``[pdot_e; omega_e] = J_e xdot``, base frame, linear first."""
    p_e, _ = fk(model, x)
    return ca.vertcat(ca.jacobian(p_e, x), joint_axes(x))


def jac_e_dot_xdot(model: Model, x: SX, xdot: SX) -> SX:
    """``Jdot_e xdot = (d/dt J_e) xdot`` along ``x(t)`` with velocity ``xdot``: the second
    directional derivative of ``p_e`` along ``xdot`` and the derivative of ``omega = A(x) xdot``
    (A the joint axes), forward over forward, without forming ``dJ_e/dx``: 273 operations on the
    shipped model where differentiating ``J_e xdot`` took 302."""
    p_e, _ = fk(model, x)
    return ca.vertcat(ca.jtimes(ca.jtimes(p_e, x, xdot), x, xdot),
                      ca.jtimes(ca.mtimes(joint_axes(x), xdot), x, xdot))


def rot_stiffness(quat: SX, k_o: SX) -> SX:
    """``K'_o = 2 E^T(eta, eps) K_o`` with ``E = eta I - S(eps)``; quaternion scalar first."""
    eta, eps = quat[0], quat[1:]
    e_mat = eta * ca.DM.eye(3) - skew(eps)
    return 2 * ca.mtimes(e_mat.T, k_o)




def ik_pose(model: Model, p_e: SX, r_e: SX) -> tuple[SX, SX]:
    """Closed-form inverse kinematics from the tool pose to ``x`` and ``q``.

    The wrist centre ``o_w = p_e - d_e R_e e_z`` lies on the radial line,
    ``o_w = (r + d_w) [sin b, -sin a cos b, cos a cos b]``, so with ``r + d_w > 0`` (enforced
    by the model loader): ``r = |o_w| - d_w``, ``alpha = atan2(-o_y, o_z)``,
    ``beta = atan2(o_x, sqrt(o_y^2 + o_z^2))`` (the branch ``cos beta > 0``).

    The wrist rotation ``R_w = R_p^T R_e = R_z(q4) R_y(q5) R_z(q6)`` is inverted on the branch
    ``q5 in [0, pi]``. Its singular set is ``sin q5 = 0``: only ``q4 + q6`` (at q5 = 0) or
    ``q6 - q4`` (at q5 = pi) is defined, and there ``q4 = 0`` is chosen. The other branch is
    ``(q4 + pi, -q5, q6 + pi)``.

    Near that set ``q4 = atan2(r23, r13)`` is the angle of a vector of rounding-error size (in
    float, 1e-7 of noise beside ``sin q5`` of the same order), so ``q6`` is not taken from the
    third row, which would be a second independent guess, but from the well-conditioned sum
    ``q4 + q6 = atan2(r21 - r12, r11 + r22)`` (both scaled by ``1 + cos q5``) on the
    hemisphere ``cos q5 >= 0``, and from the difference ``q4 - q6 = atan2(-(r21 + r12), r22 -
    r11)`` (scaled by ``1 - cos q5``) on the other: whatever ``q4`` the noise gives, the three
    angles reproduce ``R_w`` to rounding.
    """
    d_w, d_e = model.geometry.wrist_offset, model.geometry.tool_offset
    o_w = p_e - d_e * r_e[:, 2]
    r = ca.norm_2(o_w) - d_w
    alpha = ca.atan2(-o_w[1], o_w[2])
    beta = ca.atan2(o_w[0], ca.sqrt(o_w[1] ** 2 + o_w[2] ** 2))
    x_p = ca.vertcat(alpha, beta, r)
    r_w = ca.mtimes(platform_rotation(x_p).T, r_e)

    s5 = ca.sqrt(r_w[0, 2] ** 2 + r_w[1, 2] ** 2)
    q5 = ca.atan2(s5, r_w[2, 2])
    regular = s5 > WRIST_SINGULAR_SIN
    q4 = ca.if_else(regular, ca.atan2(r_w[1, 2], r_w[0, 2]), 0)
    q4_plus_q6 = ca.atan2(r_w[1, 0] - r_w[0, 1], r_w[0, 0] + r_w[1, 1])
    q4_minus_q6 = ca.atan2(-(r_w[1, 0] + r_w[0, 1]), r_w[1, 1] - r_w[0, 0])
    q6_unwrapped = ca.if_else(r_w[2, 2] >= 0, q4_plus_q6 - q4, q4 - q4_minus_q6)
    q6 = ca.atan2(ca.sin(q6_unwrapped), ca.cos(q6_unwrapped))

    x = ca.vertcat(x_p, q4, q5, q6)
    q = ca.vertcat(leg_lengths(model, x_p), q4, q5, q6)
    return x, q
