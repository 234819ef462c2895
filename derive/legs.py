"""The outer legs as rigid bodies: the exact model's leg terms (spec section 3b).

Leg i is a 3-DOF subsystem whose configuration is fixed by the spherical-joint centre
``s = p + R_p b_i`` alone: its cylinder turns in the Cardan joint at ``a`` (first axis ``c``
fixed in the base, second axis ``y_l`` fixed in the cylinder) and its piston slides along the
leg axis ``u = (s - a) / q``, ``q = |s - a|``, without spinning. So the leg's equations need only
``s, sdot, sddot``, and its generalized force on x is ``J_s^T F_s`` with ``J_s = ds/dx_p``: the
Newton-Euler / d'Alembert form that the issue asks for, in place of expanding the Lagrangian.

Leg frame (shared by cylinder and piston, body fixed): ``z_l = u``,
``y_l = c x u / sigma``, ``sigma = |c x u|``, ``x_l = y_l x z_l``. Writing the leg's angular
velocity as ``omega = a c + b y_l`` (the Cardan's two rates) and matching ``udot = omega x u =
P sdot / q`` (``P = I - u u^T``) gives, in leg-frame components,

    omega_l = W sdot,   W = (1/q) [ -y_l^T ; x_l^T ; kappa y_l^T ],   kappa = (c . u) / sigma,

which is singular where ``sigma = 0`` (``u = +-c``, the Cardan singular set). Because
``omega_l = R_l^T omega``, its time derivative is the angular acceleration in leg-frame
components. Centres of mass: cylinder ``a + l_c u``, piston ``s + l_p u``; with
``A_c = (l_c / q) P`` and ``A_p = I + (l_p / q) P`` their velocities are ``A sdot``. The code
works in the standard parameters of :class:`LegInertia` (first moments about the joints and
rotational inertia about them), in which every term below is linear.

By d'Alembert's principle (virtual power over ``sdot``) the force the leg needs at ``s``:

    F_s = A_p^T m_p (a_p - g) + A_c^T m_c (a_c - g) + W^T (I_l alpha_l + omega_l x I_l omega_l),

with ``I_l`` the sum of the two inertias about their centres of mass, in the leg frame. Its mass
matrix in ``s`` is ``M_s = m_p I + (m_p (2 l_p / q + l_p^2 / q^2) + m_c l_c^2 / q^2) P + W^T I_l W``
(``P^2 = P``). The energies are ``T = sdot^T M_s sdot / 2`` and
``U = -m_p g . (s + l_p u) - m_c g . (l_c u)``: the cylinders' potential is measured from their
Cardan centres, which drops the constant ``-m_c g . a`` exactly as the approximate model does,
so that with zero leg centres of mass and inertias every term equals the approximate model's.
docs/exact_model.md shows that ``F_s`` projected through ``J_s`` equals the Euler-Lagrange
equations of ``T - U``; the tests check it symbolically and numerically. Units: SI.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from tricept.derive import kinematics as kin
from tricept.derive.parameters import exact_inertia_matrix
from tricept.model import ExactLegs, Model
from tricept.model.exact import exact, exact_array, rounded

SX = ca.SX


@dataclass(frozen=True)
class LegFrame:
    """One leg's geometry at a configuration: length, axis, leg frame, and the map W."""

    q: SX  # leg length, m
    u: SX  # unit leg axis z_l, base frame
    x_l: SX
    y_l: SX
    sigma: SX  # |c x u|: sin of the angle between u and the line of +-c (0 on the singular set)
    w: SX  # 3x3: omega_l = W sdot, leg-frame components, 1/m


@dataclass(frozen=True)
class LegInertia:
    """What each of the three identical legs weighs, in the standard inertial parameters that the
    dynamics is linear in (the fields may be numbers or CasADi symbols):

    - ``m_p`` (kg): the piston's mass;
    - ``h_p`` (kg m): the piston's first moment along the leg about the spherical joint,
      ``m_p l_p``;
    - ``h_c`` (kg m): the cylinder's first moment along the leg about the Cardan centre,
      ``m_c l_c`` (the cylinder's mass alone moves nothing: its Cardan centre is fixed);
    - ``inertia`` (3x3, kg m^2, leg frame): the piston's rotational inertia about the spherical
      joint plus the cylinder's about the Cardan centre, ``I_p + I_c + (m_p l_p^2 + m_c l_c^2)
      diag(1, 1, 0)``: the piston does not spin in the cylinder, so both turn with the leg frame.

    In these, ``T = m_p |sdot|^2 / 2 + h_p sdot . udot + omega_l^T I omega_l / 2`` and
    ``U = -m_p g . s - (h_p + h_c) g . u``, because ``|udot|^2 = omega_x^2 + omega_y^2`` in the
    leg frame: the centres of mass' offsets along the leg are rotational inertia about the joints."""

    m_p: object
    h_p: object
    h_c: object
    inertia: object

    def across(self, q: SX) -> SX:
        """``2 h_p / q`` (kg): what the piston's first moment adds to the mass across the leg,
        ``M_s = m_p I + across P + W^T I W``."""
        return 2 * self.h_p / q


def leg_inertia(model: Model) -> LegInertia:
    """The model's legs in standard parameters (from centres of mass along the leg and inertias
    about them, spec 3b)."""
    legs = exact_legs(model)
    # Exact rationals, rounded once (tricept.model.exact): these are emitted constants.
    m_p, m_c, l_p, l_c = (exact(v) for v in (model.legs.piston_mass, model.legs.cylinder_mass, legs.piston_com,
                                             legs.cylinder_com))
    across = m_p * l_p ** 2 + m_c * l_c ** 2
    inertia = exact_inertia_matrix(legs.cylinder_inertia) + exact_inertia_matrix(legs.piston_inertia)
    inertia[0, 0] += across
    inertia[1, 1] += across
    return LegInertia(float(m_p), float(m_p * l_p), float(m_c * l_c), ca.DM(rounded(inertia)))


def exact_legs(model: Model) -> ExactLegs:
    """The model's exact leg data; a model file without the exact keys cannot give them."""
    if model.legs.exact is None:
        raise ValueError(f"model '{model.name}' has no exact leg keys ([legs] cardan_axes, cylinder_com, "
                         "cylinder_inertia, piston_com, piston_inertia): the exact model needs them")
    return model.legs.exact


def spherical_centres(model: Model, x_p: SX) -> list[SX]:
    """``s_i = p + R_p b_i``, base frame, m."""
    rp, p = kin.platform_rotation(x_p), kin.platform_origin(x_p)
    return [p + ca.mtimes(rp, ca.DM(b)) for b in model.geometry.platform_joints]


def leg_frame(a, c, s: SX) -> LegFrame:
    """The leg frame of a leg with Cardan centre ``a`` and first axis ``c`` (unit) whose spherical
    joint is at ``s``."""
    d = s - ca.DM(a)
    q = ca.sqrt(ca.dot(d, d))
    u = d / q
    cross = ca.cross(ca.DM(c), u)
    sigma = ca.sqrt(ca.dot(cross, cross))
    y_l = cross / sigma
    x_l = ca.cross(y_l, u)
    kappa = ca.dot(ca.DM(c), u) / sigma
    w = ca.vertcat(-y_l.T, x_l.T, kappa * y_l.T) / q
    return LegFrame(q, u, x_l, y_l, sigma, w)


def cardan_sines(model: Model, x_p: SX) -> SX:
    """``sigma_i = |c_i x u_i|`` of the three legs: 0 on the Cardan singular set (spec 3b)."""
    legs = exact_legs(model)
    return ca.vertcat(*[leg_frame(a, c, s).sigma for a, c, s in
                        zip(model.geometry.base_joints, legs.cardan_axes, spherical_centres(model, x_p))])


def _project(u: SX, v: SX) -> SX:
    """``P v = v - (u . v) u``."""
    return v - ca.dot(u, v) * u


def leg_force(p: LegInertia, a, c, s: SX, sdot: SX, sddot: SX, gravity) -> SX:
    """``F_s``: the generalized force (N) the leg needs at its spherical-joint centre to move with
    ``s, sdot, sddot`` under ``gravity`` (m/s^2, base frame), by d'Alembert's principle. The
    arguments may be any expressions: the force is built on symbols and then applied to them."""
    sym = [SX.sym(n, 3) for n in ("s", "sdot", "sddot")]
    f = ca.Function("leg_force", sym, [_leg_force(p, a, c, *sym, gravity)])
    return f(s, sdot, sddot)


def _leg_force(p: LegInertia, a, c, s: SX, sdot: SX, sddot: SX, gravity) -> SX:
    f = leg_frame(a, c, s)
    g = ca.DM(gravity)
    # From u = d / q: q udot = P sdot and q uddot = P sddot - 2 qdot udot - q |udot|^2 u.
    udot = _project(f.u, sdot) / f.q
    qdot = ca.dot(f.u, sdot)
    uddot = (_project(f.u, sddot) - 2 * qdot * udot) / f.q - ca.dot(udot, udot) * f.u
    # Piston: m_p (sddot - g) + h_p uddot, with A_p^T = I + (l_p / q) P acting on m_p (sddot - g); the
    # rest of A_p^T and A_c^T is the rotational inertia's (see LegInertia).
    force = p.m_p * (sddot - g) + p.h_p * uddot + _project(f.u, p.h_p * (sddot - g) - p.h_c * g) / f.q
    inertia = p.inertia
    omega = ca.mtimes(f.w, sdot)
    # omega_l holds the components in a body-fixed frame, so their rates are alpha_l.
    alpha = ca.jtimes(omega, ca.vertcat(s, sdot), ca.vertcat(sdot, sddot))
    moment = ca.mtimes(inertia, alpha) + ca.cross(omega, ca.mtimes(inertia, omega))
    return force + ca.mtimes(f.w.T, moment)


def leg_mass_matrix(p: LegInertia, a, c, s: SX) -> SX:
    """``M_s`` (3x3, kg): the leg's kinetic energy is ``sdot^T M_s sdot / 2``."""
    w = SX.sym("w", 3)
    return ca.jacobian(leg_momentum(p, a, c, s, w), w)


def leg_potential(p: LegInertia, a, c, s: SX, gravity) -> SX:
    """``U`` of one leg (J), cylinder measured from its Cardan centre (see the module notes)."""
    f = leg_frame(a, c, s)
    g = ca.DM(gravity)
    return -p.m_p * ca.dot(g, s) - (p.h_p + p.h_c) * ca.dot(g, f.u)


def first_moment(model: Model, x_p: SX) -> SX:
    """The legs' share of the robot's first moment about O (kg m, base frame):
    ``sum_i m_p s_i + (h_p + h_c) u_i``, the cylinders' masses at the fixed ``a_i`` left out (see
    :func:`leg_potential`). ``h_p + h_c`` exact, rounded once."""
    legs = exact_legs(model)
    m_p = exact(model.legs.piston_mass)
    h = m_p * exact(legs.piston_com) + exact(model.legs.cylinder_mass) * exact(legs.cylinder_com)
    out = SX.zeros(3, 1)
    for a, c, s in zip(model.geometry.base_joints, legs.cardan_axes, spherical_centres(model, x_p)):
        out += float(m_p) * s + float(h) * leg_frame(a, c, s).u
    return out


def _legs(model: Model, x_p: SX, inertia: LegInertia | None = None):
    """(the legs' inertia, the model's by default; (a_i, c_i, s_i) of each leg)."""
    return inertia or leg_inertia(model), zip(model.geometry.base_joints, exact_legs(model).cardan_axes,
                                   spherical_centres(model, x_p))


def generalized_forces(model: Model, x: SX, xdot: SX, y: SX, gravity=None) -> SX:
    """The legs' share of ``B y + C xdot + g`` (6; the wrist rows are zero): ``sum J_s^T F_s``,
    with ``sdot = J_s xdot_p`` and ``sddot = J_s y_p + Jdot_s xdot_p``. ``gravity`` defaults to the
    model's."""
    gravity = model.gravity if gravity is None else gravity
    x_p, xdot_p, y_p = x[:3], xdot[:3], y[:3]
    legs, joints = _legs(model, x_p)
    out = SX.zeros(3, 1)
    for a, c, s in joints:
        sdot = ca.jtimes(s, x_p, xdot_p)
        sddot = ca.jtimes(sdot, x_p, xdot_p) + ca.jtimes(s, x_p, y_p)
        out += ca.jtimes(s, x_p, leg_force(legs, a, c, s, sdot, sddot, gravity), True)
    return ca.vertcat(out, SX.zeros(3, 1))


def mass_matrix(model: Model, x: SX, inertia: LegInertia | None = None) -> SX:
    """The legs' share of B (6x6; zero outside the x_p block): ``sum J_s^T M_s J_s``; ``inertia``
    defaults to the model's legs."""
    x_p = x[:3]
    legs, joints = _legs(model, x_p, inertia)
    block = SX.zeros(3, 3)
    for a, c, s in joints:
        j = ca.jacobian(s, x_p)
        block += ca.mtimes([j.T, kin.symmetric(leg_mass_matrix(legs, a, c, s)), j])
    return ca.diagcat(kin.symmetric(block), SX.zeros(3, 3))


def coriolis(model: Model, x: SX, xdot: SX) -> SX:
    """The legs' share of the Christoffel-form C (6x6; zero outside the x_p block).

    The legs' kinetic energy is the pull-back through ``s(x_p)`` of ``sdot^T M_s sdot / 2``, and
    Christoffel symbols of the first kind pull back as
    ``Gamma_x = J_s^T Gamma_s J_s J_s + M_s d2s/dx_p2``, so
    ``C = sum J_s^T C_s(s, sdot) J_s + J_s^T M_s Jdot_s``, with ``C_s = (Mdot_s + D - D^T) / 2``
    the Christoffel form of ``M_s`` in s, ``D = d(M_s sdot)/ds``. Both come from the leg's
    momentum ``M_s w`` (:func:`leg_momentum`, never the matrix): the derivatives of three
    numbers in three coordinates instead of a 6x6 matrix in six."""
    x_p, xdot_p = x[:3], xdot[:3]
    legs, joints = _legs(model, x_p)
    s_sym, v_sym, w_sym = SX.sym("s", 3), SX.sym("sdot", 3), SX.sym("w", 3)
    block = SX.zeros(3, 3)
    for a, c, s in joints:
        p_w = leg_momentum(legs, a, c, s_sym, w_sym)
        m_s = ca.jacobian(p_w, w_sym)
        m_dot = ca.jacobian(ca.jtimes(p_w, s_sym, v_sym), w_sym)
        d = ca.jacobian(ca.substitute(p_w, w_sym, v_sym), s_sym)
        leg = ca.Function("leg", [s_sym, v_sym], [0.5 * (m_dot + d - d.T), m_s])
        j = ca.jacobian(s, x_p)
        c_leg, m_leg = leg(s, ca.mtimes(j, xdot_p))
        block += ca.mtimes([j.T, c_leg, j]) + ca.mtimes([j.T, m_leg, ca.jtimes(j, x_p, xdot_p)])
    return ca.diagcat(block, SX.zeros(3, 3))


def leg_momentum(p: LegInertia, a, c, s: SX, w: SX) -> SX:
    """``M_s w`` (kg m/s for a velocity w) without forming ``M_s``:
    ``m_p w + across(q) P w + W^T I_l W w`` (:meth:`LegInertia.across`)."""
    f = leg_frame(a, c, s)
    return p.m_p * w + p.across(f.q) * _project(f.u, w) + ca.mtimes(f.w.T, ca.mtimes(p.inertia, ca.mtimes(f.w, w)))


def energies(model: Model, x: SX, xdot: SX) -> tuple[SX, SX]:
    """The legs' kinetic and potential energy (J): ``T = m_p |sdot|^2 / 2 + h_p sdot . udot +
    omega_l^T I omega_l / 2`` (:class:`LegInertia`; the same as ``sdot^T M_s sdot / 2``)."""
    x_p, xdot_p = x[:3], xdot[:3]
    legs, joints = _legs(model, x_p)
    t, u = SX(0), SX(0)
    for a, c, s in joints:
        f = leg_frame(a, c, s)
        sdot = ca.jtimes(s, x_p, xdot_p)
        udot = _project(f.u, sdot) / f.q
        omega = ca.mtimes(f.w, sdot)
        t += 0.5 * legs.m_p * ca.dot(sdot, sdot) + legs.h_p * ca.dot(sdot, udot) \
            + 0.5 * ca.dot(omega, ca.mtimes(legs.inertia, omega))
        u += leg_potential(legs, a, c, s, model.gravity)
    return t, u


# ------------------------------------------------------------------ the fast form, for the RNEA
#
# The same F_s in closed form, in any frame in which the Cardan centre, its axis, gravity and the
# motion of s are expressed (the RNEA's platform frame, where s is a constant point). With the
# leg-frame components v = R_l^T sdot, w = R_l^T sddot and the Cardan rates a, b
# (omega = a c + b y_l): b = v1 / q, a sigma = v2 / q, qdot = v3, and differentiating them with
# ydot = omega x y_l, xdot_l = omega x x_l, sigmadot = b (c . u):
#     adot = w2 / (q sigma) - 2 a b (c . u) / sigma - 2 a v3 / q,
#     bdot = a^2 sigma (c . u) + w1 / q - 2 b v3 / q,
#     alpha_l = (-adot sigma - a b (c . u), bdot, adot (c . u) - a b sigma),
#     uddot_l = (alpha_y + omega_z omega_x, -alpha_x + omega_z omega_y, -(omega_x^2 + omega_y^2)),
# so no derivative of the frame is ever formed.


def _reciprocal_sqrt(square: SX) -> tuple[SX, SX]:
    """``(1 / sqrt(square), sqrt(square))``. Written ``sqrt(square) / square`` because CasADi folds
    ``v * (1 / r)`` into ``v / r``: one division then serves every product with the reciprocal."""
    root = ca.sqrt(square)
    return root / square, root


def leg_force_closed_form(p: LegInertia, a: SX, c: SX, s: SX, sdot: SX, sddot_g: SX, g: SX) -> SX:
    """``F_s`` (N) of one leg, every vector in one common frame: Cardan centre ``a``, unit axis
    ``c``, spherical-joint centre ``s``, its velocity, its acceleration minus gravity
    ``sddot_g = sddot - g`` (as the RNEA propagates it), and gravity ``g``."""
    d = s - a
    iq, q = _reciprocal_sqrt(ca.dot(d, d))
    u = d * iq
    cross = ca.cross(c, u)
    cu = ca.dot(c, u)
    isig, sigma = _reciprocal_sqrt(ca.dot(cross, cross))
    y_l = cross * isig
    x_l = ca.cross(y_l, u)
    frame = ca.horzcat(x_l, y_l, u)
    v = ca.mtimes(frame.T, sdot)
    w_g = ca.mtimes(frame.T, sddot_g)  # (sddot - g) in the leg frame
    g_l = ca.vertcat(ca.dot(x_l, g), ca.dot(y_l, g))  # only the components across the leg are needed
    w = w_g[:2] + g_l
    b = v[0] * iq
    a_sig = v[1] * iq
    rate_a = a_sig * isig
    kappa = cu * isig
    omega = ca.vertcat(-a_sig, b, kappa * a_sig)
    adot = w[1] * iq * isig - 2 * rate_a * b * kappa - 2 * rate_a * v[2] * iq
    bdot = rate_a * a_sig * cu + w[0] * iq - 2 * b * v[2] * iq
    ab = rate_a * b
    alpha = ca.vertcat(-adot * sigma - ab * cu, bdot, adot * cu - ab * sigma)
    uddot = ca.vertcat(alpha[1] + omega[2] * omega[0], -alpha[0] + omega[2] * omega[1],
                       -(omega[0] ** 2 + omega[1] ** 2))
    piston = p.m_p * w_g + p.h_p * uddot
    # The first moments' share of A_p^T and A_c^T, across the leg (the rest is in the inertia).
    across = (p.h_p * w_g[:2] - p.h_c * g_l) * iq
    force_l = ca.vertcat(piston[:2] + across, piston[2])
    moment = ca.mtimes(p.inertia, alpha) + ca.cross(omega, ca.mtimes(p.inertia, omega))
    # W^T in leg-frame components: (M2, -M1 + kappa M3, 0) / q.
    force_l = force_l + ca.vertcat(moment[1] * iq, (kappa * moment[2] - moment[0]) * iq, 0)
    return ca.mtimes(frame, force_l)


def platform_wrench(model: Model, x: SX, xdot: SX, omega: SX, omega_dot: SX, acc: SX, gravity,
                    inertia: LegInertia | None = None) -> tuple[SX, SX]:
    """The legs' forces on the platform link of the RNEA, as the (force, moment about its origin)
    that link must supply, in its frame.

    The link's frame has orientation ``R_p`` and origin at the wrist centre, ``r + d_w`` up the
    radial axis, so each spherical-joint centre is the constant point ``b_i - d_w e_z`` in it.
    ``omega``, ``omega_dot`` are the platform's angular velocity and acceleration and ``acc`` the
    origin's acceleration minus gravity, all in that frame (as the RNEA has them). ``inertia``
    defaults to the model's legs (:func:`leg_inertia`)."""
    legs, inertia = exact_legs(model), inertia or leg_inertia(model)
    rot_t = kin.platform_rotation(x[:3]).T
    length = x[2] + model.geometry.wrist_offset
    g = ca.mtimes(rot_t, ca.DM(gravity))
    v_origin = ca.cross(omega, kin.e_z(length)) + kin.e_z(xdot[2])
    force, moment = SX.zeros(3, 1), SX.zeros(3, 1)
    omega_sq = ca.dot(omega, omega)
    for a, c, b in zip(model.geometry.base_joints, legs.cardan_axes, model.geometry.platform_joints):
        rho = ca.DM(rounded(exact_array(b) - exact_array([0, 0, model.geometry.wrist_offset])))
        sdot = v_origin + ca.cross(omega, rho)
        # omega x (omega x rho) = omega (omega . rho) - rho |omega|^2, |omega|^2 shared by the legs.
        sddot_g = acc + ca.cross(omega_dot, rho) + omega * ca.dot(omega, rho) - rho * omega_sq
        f = leg_force_closed_form(inertia, ca.mtimes(rot_t, ca.DM(a)) - kin.e_z(length), ca.mtimes(rot_t, ca.DM(c)),
                                  rho, sdot, sddot_g, g)
        force += f
        moment += ca.cross(rho, f)
    return force, moment
