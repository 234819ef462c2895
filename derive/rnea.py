"""Symbolic recursive Newton-Euler inverse dynamics over the equivalent open chain.

Under the simplifying leg assumptions the approximate model is the dynamics of the chain
``R_x(alpha) - R_y(beta) - P_z(r) - [d_w along z] - R_z(q4) - R_y(q5) - R_z(q6)`` with the
pistons lumped into the platform body, so RNEA gives ``B y + C xdot + g`` exactly without
forming B or C. Everything runs in body frames; the pistons are folded into the platform's
inertia numerically, at derivation time, so the generated code carries one rigid body there.
Before the recursions see it, the chain's inertial parameters are regrouped into base
parameters (:func:`regroup`): the same B, C and g from fewer non-zero parameters, hence fewer
operations. Gravity enters as a base acceleration ``-g``.

The chain's numbers (pistons folded in, shifts, regrouping) are computed in exact rationals from
the model file's decimal strings and rounded once where they enter CasADi (:mod:`tricept.model.exact`),
so each regrouped constant is the correctly rounded value of its exact expression on any machine.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Callable

import casadi as ca
import numpy as np

from tricept.derive import dynamics as dyn
from tricept.derive import kinematics as kin
from tricept.derive import legs as leg_bodies
from tricept.derive import parameters as params
from tricept.derive.dynamics import APPROXIMATE, EXACT, LegAssumptions, check_assumptions
from tricept.derive.memo import per_model
from tricept.model import Body, Model
from tricept.model.exact import exact_array, exact_eye, rounded

SX = ca.SX
_ROT = {0: kin.rot_x, 1: kin.rot_y, 2: kin.rot_z}


@dataclass(frozen=True)
class ChainLink:
    """One joint and the body it carries, in the parent body's frame.

    The inertial fields are numbers, or linear forms over a parameter vector (a trailing axis of
    coefficients: mass (n,), first moment (3, n), inertia (3, 3, n)), or CasADi expressions."""

    body: str
    kind: str  # "R" revolute or "P" prismatic
    axis: int  # 0, 1, 2: x, y, z of the joint frame
    offset: tuple[float, float, float]  # joint frame origin in the parent frame at q = 0, m
    mass: Any  # kg
    first_moment: Any  # m * com about the frame origin, kg m
    inertia_origin: Any  # 3x3 rotational inertia about the frame origin, kg m^2


_LAYOUT = (("gimbal", "R", 0), ("sleeve", "R", 1), ("platform", "P", 2), ("wrist1", "R", 2), ("wrist2", "R", 1),
           ("wrist3", "R", 2))


def _shifted(mass, moment, inertia, p) -> tuple:
    """(m, h, I) about a new origin from which the old one is at ``p`` (same axes): the
    parallel-axis shift, linear in (m, h, I), so it works on forms (any trailing axes); exact
    when its arguments are."""
    p = exact_array(p) if np.asarray(moment).dtype == object else np.asarray(p, float)
    sp = _skew(p)
    sh = _skew(moment)
    mass = np.asarray(mass)
    return (mass, moment + np.multiply.outer(p, mass),
            inertia - np.einsum("ij,jk...->ik...", sp, sh) - np.einsum("ij...,jk->ik...", sh, sp)
            - np.multiply.outer(sp @ sp, mass))


def _skew(v) -> np.ndarray:
    v = np.asarray(v)
    z = np.zeros_like(v[0])
    return np.array([[z, -v[2], v[1]], [v[2], z, -v[0]], [-v[1], v[0], z]])


@per_model
def chain_forms(model: Model, pistons: bool = True) -> list[ChainLink]:
    """The equivalent open chain, its inertial fields linear forms over the standard parameters
    ``pi`` (:mod:`tricept.derive.parameters`): with ``pistons``, each piston's mass as a point
    mass at ``b_i`` on the platform (the approximate model's lumping; in the exact model the same
    share of the legs' dynamics, see :func:`tricept.derive.parameters.leg_forms`).

    The platform link's frame origin is put at the wrist centre, ``d_w`` along the radial axis
    from the platform frame's, so that the prismatic joint's offset is ``r + d_w`` and the wrist
    joints all sit at the origin of their parent: no lever arm is left to propagate in the wrist.
    """
    wrist_centre = exact_array([0, 0, model.geometry.wrist_offset])
    links = []
    for name, kind, axis in _LAYOUT:
        mass, moment, inertia = params.body_forms(model, name)
        offset = (0.0, 0.0, 0.0)
        if name == "platform":
            offset = tuple(wrist_centre)
            mass, moment, inertia = _shifted(mass, moment, inertia, -wrist_centre)
            if pistons:
                m_p = params.selector(model, ("piston.m",))[0]
                for b in model.geometry.platform_joints:
                    rho = exact_array(b) - wrist_centre
                    mass = mass + m_p
                    moment = moment + np.multiply.outer(rho, m_p)
                    inertia = inertia + np.multiply.outer(params.point_inertia(1, rho), m_p)
        links.append(ChainLink(name, kind, axis, offset, mass, moment, inertia))
    return links


def evaluate(links: list[ChainLink], values: np.ndarray) -> list[ChainLink]:
    """Links whose fields are forms over a parameter vector, at ``values`` (numbers: exact values
    give exact fields, floats float ones)."""
    return [replace(k, mass=k.mass @ values, first_moment=k.first_moment @ values,
                    inertia_origin=k.inertia_origin @ values) for k in links]


def round_links(links: list[ChainLink]) -> list[ChainLink]:
    """Exact links with every field rounded once to float (offsets included)."""
    return [replace(k, offset=tuple(float(v) for v in k.offset), mass=float(k.mass),
                    first_moment=rounded(np.asarray(k.first_moment)),
                    inertia_origin=rounded(np.asarray(k.inertia_origin))) for k in links]


@per_model
def exact_chain(model: Model, assumptions: LegAssumptions = APPROXIMATE) -> list[ChainLink]:
    """:func:`chain` in exact rationals (object arrays of Fractions)."""
    check_assumptions(assumptions)
    return evaluate(chain_forms(model, pistons=not assumptions.exact), params.standard_values_exact(model))


def chain(model: Model, assumptions: LegAssumptions = APPROXIMATE) -> list[ChainLink]:
    """The equivalent open chain of the model, in numbers: pistons lumped into the platform under
    the simplifying assumptions, the arm bodies alone for the exact model (whose legs are added by
    :mod:`tricept.derive.legs`). See :func:`chain_forms`. Each number is the correctly rounded
    value of its exact expression."""
    return round_links(exact_chain(model, assumptions))


@per_model
def regrouped_chain(model: Model, assumptions: LegAssumptions = APPROXIMATE) -> list[ChainLink]:
    """``regroup(chain(model))`` regrouped in exact arithmetic and rounded once: what the generated
    recursions carry."""
    return regroup(exact_chain(model, assumptions), exact_result=False)


def regroup(links: list[ChainLink], exact_result: bool = True) -> list[ChainLink]:
    """The chain with its inertial parameters regrouped into base parameters.

    Works from the tip down, moving into the parent whatever part of a body's inertia cannot
    notice the body's own joint, so that the kinetic and potential energy, and hence ``B``, ``C``,
    ``g`` and every joint force, are exactly those of ``links`` (Khalil and Kleinfinger's
    regrouping):

    - revolute joint about unit axis ``e`` through the frame origin: the mass, the first moment
      along ``e`` and a rotational inertia ``a (1 - e e^T)`` are invariant under the joint's
      rotation and blind to its rate, so they move rigidly to the parent; ``a`` is chosen to
      zero one diagonal entry. The body left behind is massless, with a first moment normal to
      ``e`` and five inertia entries;
    - prismatic joint: the body turns with its parent, so its whole rotational inertia about the
      frame origin moves to the parent; the body left behind has a mass and a first moment only;
    - what reaches the first link's parent, the fixed base, drops out.

    Every rule is linear in (m, h, I), so ``links`` may hold numbers or linear forms over a
    parameter vector (:func:`chain_forms`): the forms' regrouped entries are the base-parameter
    candidates (:mod:`tricept.derive.regressor`). The regrouped bodies need not be physical (a
    diagonal inertia entry may be negative); only the joint projections of the wrenches computed
    with them are. Units as :class:`ChainLink`. Exact fields (:mod:`tricept.model.exact`) are regrouped
    exactly; with ``exact_result`` false the numbers are then rounded once to float.
    """
    numbers = np.ndim(links[0].mass) == 0
    if numbers:
        links = [replace(k, mass=np.array([k.mass]), first_moment=np.asarray(k.first_moment)[:, None],
                         inertia_origin=np.asarray(k.inertia_origin)[..., None]) for k in links]
    links = list(links)
    exact_fields = np.asarray(links[0].first_moment).dtype == object
    eye = exact_eye() if exact_fields else np.eye(3)
    for i in reversed(range(len(links))):
        link = links[i]
        mass, moment, inertia = (np.array(v) for v in (link.mass, link.first_moment, link.inertia_origin))
        if link.kind == "R":
            e = eye[link.axis]
            kept = [k for k in range(3) if k != link.axis][1]
            moved_inertia = np.multiply.outer(eye - np.outer(e, e), inertia[kept, kept])
            moved = (mass, np.multiply.outer(e, e @ moment), moved_inertia)
            links[i] = replace(link, mass=np.zeros_like(mass), first_moment=moment - moved[1],
                               inertia_origin=inertia - moved_inertia)
        else:
            moved = (np.zeros_like(mass), np.zeros_like(moment), inertia)
            links[i] = replace(link, inertia_origin=np.zeros_like(inertia))
        if i > 0:
            # Invariant under the joint's own motion, so the parent frame sees it at q = 0: a shift by the offset.
            m, h, rot_inertia = _shifted(*moved, link.offset)
            parent = links[i - 1]
            links[i - 1] = replace(parent, mass=parent.mass + m, first_moment=parent.first_moment + h,
                                   inertia_origin=parent.inertia_origin + rot_inertia)
    if numbers:
        links = evaluate(links, np.array([1], dtype=object) if exact_fields else np.array([1.0]))
    if not exact_result:
        links = round_links(links)
    return links


def _unit(axis: int) -> ca.DM:
    e = ca.DM.zeros(3, 1)
    e[axis] = 1
    return e


def _link_frame(link: ChainLink, q: SX) -> tuple[SX, SX]:
    """(E, p): rotation parent->child and child origin in the parent frame at coordinate q."""
    if link.kind == "R":
        return _ROT[link.axis](q), ca.DM([float(v) for v in link.offset])
    return ca.DM.eye(3), ca.DM([float(v) for v in link.offset]) + _unit(link.axis) * q


def inverse_dynamics_rnea(model: Model, x: SX, xdot: SX, y: SX, assumptions: LegAssumptions = APPROXIMATE,
                          gravity: bool = True) -> SX:
    """``gamma = B(x) y + C(x, xdot) xdot + g(x)`` by one forward and one backward pass over the
    regrouped chain (:func:`regroup`); in the exact model plus each leg's Newton-Euler force
    projected through its spherical-joint Jacobian (:func:`tricept.derive.legs.generalized_forces`)."""
    g = model.gravity if gravity else (0.0, 0.0, 0.0)
    legs = None
    if assumptions.exact:
        def legs(omega, omega_dot, acc):
            return leg_bodies.platform_wrench(model, x, xdot, omega, omega_dot, acc, g)
    return newton_euler(regrouped_chain(model, assumptions), g, x, xdot, y, platform_legs=legs)


def newton_euler(links: list[ChainLink], gravity: tuple[float, float, float], x: SX, xdot: SX, y: SX,
                 platform_legs: Callable[[SX, SX, SX], tuple[SX, SX]] | None = None) -> SX:
    """Joint forces of the chain ``links`` by recursive Newton-Euler, in body frames.

    ``platform_legs(omega, omega_dot, acc)``, if given, returns a wrench (force, moment about the
    origin, in the frame) that the platform link must supply on top of its own body's, from its
    motion in its frame (``acc``: origin acceleration minus gravity): the exact model's legs.

    Gravity ``gravity`` (m/s^2, base frame) enters as a base acceleration ``-g``. Every link is
    taken about its frame origin; its fields may be numbers or CasADi expressions. Only the projections of the wrenches on the joint axes are
    physical when ``links`` is regrouped; the full wrenches are intermediate quantities.
    """
    omega, omega_dot = SX.zeros(3, 1), SX.zeros(3, 1)
    acc = -ca.DM(gravity)
    frames = []  # (E_i parent->child rotation, p_i offset in parent frame) of each link
    wrenches = []
    for i, link in enumerate(links):
        e = _unit(link.axis)
        rot, p = _link_frame(link, x[i])
        # Origin acceleration from the parent's motion, then into this frame.
        acc = ca.mtimes(rot.T, acc + ca.cross(omega_dot, p) + ca.cross(omega, ca.cross(omega, p)))
        omega_parent = ca.mtimes(rot.T, omega)
        omega_dot = ca.mtimes(rot.T, omega_dot)
        if link.kind == "R":
            omega = omega_parent + e * xdot[i]
            omega_dot = omega_dot + e * y[i] + ca.cross(omega_parent, e * xdot[i])
        else:
            omega = omega_parent
            acc = acc + e * y[i] + 2 * ca.cross(omega, e * xdot[i])
        force, moment = _body_wrench(link, omega, omega_dot, acc)
        if platform_legs is not None and link.body == "platform":
            f_legs, n_legs = platform_legs(omega, omega_dot, acc)
            force, moment = force + f_legs, moment + n_legs
        wrenches.append((force, moment))
        frames.append((rot, p))

    gamma = [None] * len(links)
    f_child, n_child = SX.zeros(3, 1), SX.zeros(3, 1)
    for i in reversed(range(len(links))):
        force, moment = wrenches[i]
        if i + 1 < len(links):
            rot, p = frames[i + 1]
            f_in = ca.mtimes(rot, f_child)
            force = force + f_in
            moment = moment + ca.mtimes(rot, n_child) + ca.cross(p, f_in)
        f_child, n_child = force, moment
        gamma[i] = force[links[i].axis] if links[i].kind == "P" else moment[links[i].axis]
    return ca.vertcat(*gamma)


def _as_casadi(v) -> Any:
    """A link's field for the recursions: CasADi expressions as they are, numbers as DM."""
    return v if isinstance(v, (ca.SX, ca.DM)) else ca.DM(np.asarray(rounded(np.asarray(v)), float))


def _body_wrench(link: ChainLink, omega: SX, omega_dot: SX, acc: SX) -> tuple[SX, SX]:
    """(force, moment about the frame origin) the link's body needs for its motion."""
    h, inertia = _as_casadi(link.first_moment), _as_casadi(link.inertia_origin)
    force = link.mass * acc + ca.cross(omega_dot, h) + ca.cross(omega, ca.cross(omega, h))
    moment = ca.mtimes(inertia, omega_dot) + ca.cross(omega, ca.mtimes(inertia, omega)) + ca.cross(h, acc)
    return force, moment


def mass_matrix_rnea(model: Model, x: SX, assumptions: LegAssumptions = APPROXIMATE) -> SX:
    """B(x) as the Jacobian of the gravity- and velocity-free RNEA with respect to y.

    The same matrix as ``d2T/dxdot2`` (the tests check it), in about a third of the operations:
    the chain's recursive structure is shared between the columns.
    """
    y = SX.sym("y", 6)
    return ca.jacobian(inverse_dynamics_rnea(model, x, SX.zeros(6, 1), y, assumptions, gravity=False), y)


def mass_matrix_crba(model: Model, x: SX, assumptions: LegAssumptions = APPROXIMATE, with_legs: bool = True) -> SX:
    """B(x) by the composite-rigid-body algorithm over the equivalent chain.

    Backward pass: the subtree inertia of each link about its frame origin, (mass m, first
    moment h, rotational inertia I), moved into the parent frame with
    ``h' = E h + m p``, ``I' = E I E^T - S(p) S(E h) - S(E h) S(p) - m S(p)^2``. Then, for each
    joint i, the wrench of a unit acceleration of joint i on its subtree is carried up the
    chain; its projection on joint j's axis is ``B_ji``. Only the upper triangle is computed;
    symmetry gives the rest. The chain is regrouped (:func:`regroup`), which leaves B unchanged.
    """
    out = crba(regrouped_chain(model, assumptions), x)
    return out + leg_bodies.mass_matrix(model, x) if assumptions.exact and with_legs else out


def crba(links: list[ChainLink], x: SX) -> SX:
    """B(x) of the chain ``links`` by the composite-rigid-body algorithm (see :func:`mass_matrix_crba`)."""
    n = len(links)
    frames = [_link_frame(link, x[i]) for i, link in enumerate(links)]
    comp = [None] * n
    m_c, h_c, i_c = 0.0, SX.zeros(3, 1), SX.zeros(3, 3)
    for i in reversed(range(n)):
        link = links[i]
        m_c = m_c + link.mass
        h_c = h_c + _as_casadi(link.first_moment)
        i_c = i_c + _as_casadi(link.inertia_origin)
        comp[i] = (m_c, h_c, i_c)
        if i > 0:
            rot, p = frames[i]
            h_r = ca.mtimes(rot, h_c)
            sp, sh = kin.skew(p), kin.skew(h_r)
            i_c = kin.symmetric(ca.mtimes([rot, i_c, rot.T]) - ca.mtimes(sp, sh) - ca.mtimes(sh, sp)
                              - m_c * ca.mtimes(sp, sp))
            h_c = h_r + m_c * p
    b = [[None] * n for _ in range(n)]
    for i in range(n):
        m_i, h_i, i_i = comp[i]
        e = _unit(links[i].axis)
        if links[i].kind == "R":
            f, nm = ca.cross(e, h_i), ca.mtimes(i_i, e)
        else:
            f, nm = m_i * e, ca.cross(h_i, e)
        for j in range(i, -1, -1):
            b[j][i] = nm[links[j].axis] if links[j].kind == "R" else f[links[j].axis]
            if j > 0:
                rot, p = frames[j]
                f = ca.mtimes(rot, f)
                nm = ca.mtimes(rot, nm) + ca.cross(p, f)
    for i in range(n):
        for j in range(i):
            b[i][j] = b[j][i]
    return ca.vertcat(*[ca.horzcat(*row) for row in b])


def gravity_exact_split(model: Model, x: SX) -> SX:
    """The exact model's ``g(x)``: the arm chain's by Newton-Euler at rest plus the legs' as
    ``-(dM_legs/dx)^T g`` (:func:`tricept.derive.legs.first_moment`); often the cheapest form,
    and like the others it never multiplies two of the model's numbers in floating point."""
    zero = SX.zeros(6, 1)
    arm = newton_euler(regrouped_chain(model, EXACT), model.gravity, x, zero, zero)
    return arm + ca.mtimes(ca.jacobian(leg_bodies.first_moment(model, x[:3]), x).T, -ca.DM(model.gravity))


def coriolis_exact(model: Model, x: SX, xdot: SX) -> SX:
    """The exact model's Christoffel-form C: the arm chain's from its CRBA mass matrix, plus the
    legs' pulled back through their spherical-joint centres (:func:`tricept.derive.legs.coriolis`).
    Equal to the Christoffel form of the whole exact B, in a fraction of the operations."""
    return (dyn.christoffel_coriolis(mass_matrix_crba(model, x, EXACT, with_legs=False), x, xdot)
            + leg_bodies.coriolis(model, x, xdot))


def payload_dynamics(model: Model, x: SX, xdot: SX) -> list[SX]:
    """``[B_3, h_3]``: the mass matrix and the bias ``C xdot + g`` of the last wrist body (tool and
    payload) alone. The dynamics is linear in each body's inertial parameters, so a plant whose
    payload is ``1 + e`` times the model's has ``B + e B_3`` and ``C xdot + g + e h_3``, in either
    model (the legs do not carry the payload)."""
    zero = Body(0.0, (0.0, 0.0, 0.0), (0.0,) * 6)
    alone = replace(model, bodies={n: (b if n == "wrist3" else zero) for n, b in model.bodies.items()},
                    legs=replace(model.legs, piston_mass=0.0, exact=None))
    return [mass_matrix_crba(alone, x), inverse_dynamics_rnea(alone, x, xdot, SX.zeros(6, 1))]


def forward_dynamics(model: Model, x: SX, xdot: SX, gamma: SX, assumptions: LegAssumptions = APPROXIMATE) -> SX:
    """``xddot = B^{-1} (gamma - C xdot - g)``: the bias ``C xdot + g`` is the RNEA at zero
    acceleration, ``B`` the CRBA's, solved by a fixed-size Cholesky factorisation."""
    bias = inverse_dynamics_rnea(model, x, xdot, SX.zeros(6, 1), assumptions)
    return dyn.cholesky_solve(mass_matrix_crba(model, x, assumptions), gamma - bias)
