"""Lagrangian dynamics of the Tricept class in x = (alpha, beta, r, q4, q5, q6) (spec section 3).

``B(x) xddot + C(x, xdot) xdot + g(x) = gamma - J_e^T h``. The textbook derivation: each body's
kinetic energy from its centre-of-mass velocity and angular velocity, the potential energy
from gravity, ``B = d2T/dxdot2``, ``C`` from the Christoffel symbols of ``B`` and
``g = dU/dx``. Units: kg, m, s, N, N m.

The outer legs enter through :class:`LegAssumptions`. With the simplifying assumptions each
piston is a point mass at ``b_i`` moving with the platform and each cylinder a point mass at
``a_i``, which never moves, so it adds a constant to ``U`` and nothing to the equations; the
legs' rotational kinetic energy is neglected. The approximate model is then exactly the
dynamics of the equivalent open chain with the pistons added to the platform body.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from tricept.derive import kinematics as kin
from tricept.derive import lagrange, legs
from tricept.model import Body, Model
from tricept.model.exact import exact, exact_array, rounded

SX = ca.SX


@dataclass(frozen=True)
class LegAssumptions:
    """How the three outer legs are modelled (the approximate model's simplifying assumptions)."""

    pistons_as_point_masses_at_b: bool = True
    cylinders_as_point_masses_at_a: bool = True
    neglect_leg_rotational_energy: bool = True

    @property
    def exact(self) -> bool:
        """None of the simplifications: the exact model, legs as rigid bodies (spec 3b)."""
        return not (self.pistons_as_point_masses_at_b or self.cylinders_as_point_masses_at_a
                    or self.neglect_leg_rotational_energy)


APPROXIMATE = LegAssumptions()
EXACT = LegAssumptions(False, False, False)


def check_assumptions(assumptions: LegAssumptions) -> None:
    """The two models are derived: all the simplifications (approximate) or none (exact).
    A mixture is refused by name."""
    if assumptions not in (APPROXIMATE, EXACT):
        raise NotImplementedError(f"{assumptions}: only all three simplifying assumptions (the approximate model) or "
                                  "none of them (the exact model, spec section 3b) are derived")


@dataclass(frozen=True)
class BodyMotion:
    """A body's pose in the base frame: origin, orientation, and which coordinates move it."""

    name: str
    origin: SX
    rotation: SX
    n_axes: int  # angular velocity = joint_axes(x)[:, :n_axes] xdot[:n_axes]


def body_motions(model: Model, x: SX) -> list[BodyMotion]:
    """Frames of the bodies in the spec's table (section 3), in chain order."""
    r_a = kin.rot_x(x[0])
    r_p = kin.platform_rotation(x[:3])
    r_4 = ca.mtimes(r_p, kin.rot_z(x[3]))
    r_5 = ca.mtimes(r_4, kin.rot_y(x[4]))
    r_e = ca.mtimes(r_5, kin.rot_z(x[5]))
    o = ca.DM.zeros(3, 1)
    p = kin.platform_origin(x[:3])
    o_w = kin.wrist_centre(model, x[:3])
    return [
        BodyMotion("gimbal", o, r_a, 1),
        BodyMotion("sleeve", o, r_p, 2),
        BodyMotion("platform", p, r_p, 3),
        BodyMotion("wrist1", o_w, r_4, 4),
        BodyMotion("wrist2", o_w, r_5, 5),
        BodyMotion("wrist3", o_w, r_e, 6),
    ]


def _point_masses(model: Model, assumptions: LegAssumptions) -> list[tuple[str, float, tuple]]:
    """(body carrying it, mass, position in that body's frame) of each leg point mass that moves
    with an arm body: the pistons, under the simplifying assumptions; none in the exact model."""
    check_assumptions(assumptions)
    if assumptions.exact:
        return []
    return [("platform", model.legs.piston_mass, b) for b in model.geometry.platform_joints]


def _body_energy(body: Body, motion: BodyMotion, axes: SX, x: SX, xdot: SX, gravity: ca.DM) -> tuple[SX, SX]:
    com = motion.origin + ca.mtimes(motion.rotation, ca.DM(body.com))
    v = ca.jtimes(com, x, xdot)
    omega = ca.mtimes(axes[:, : motion.n_axes], xdot[: motion.n_axes])
    omega_body = ca.mtimes(motion.rotation.T, omega)
    t = 0.5 * body.mass * ca.dot(v, v) + 0.5 * ca.dot(omega_body, ca.mtimes(ca.DM(body.inertia_matrix()),
                                                                             omega_body))
    u = -body.mass * ca.dot(gravity, com)
    return t, u


def energies(model: Model, x: SX, xdot: SX, assumptions: LegAssumptions = APPROXIMATE) -> tuple[SX, SX]:
    """Kinetic energy T (J) and potential energy U (J, zero at the base origin; the cylinders'
    constant share, theirs at the Cardan centres, is left out) of the robot."""
    gravity = ca.DM(model.gravity)
    axes = kin.joint_axes(x)
    motions = {m.name: m for m in body_motions(model, x)}
    t, u = SX(0), SX(0)
    for name, motion in motions.items():
        tb, ub = _body_energy(model.body(name), motion, axes, x, xdot, gravity)
        t, u = t + tb, u + ub
    for carrier, mass, position in _point_masses(model, assumptions):
        point = Body(mass, position, (0.0,) * 6)  # type: ignore[arg-type]
        tb, ub = _body_energy(point, motions[carrier], axes, x, xdot, gravity)
        t, u = t + tb, u + ub
    if assumptions.exact:
        tl, ul = legs.energies(model, x, xdot)
        t, u = t + tl, u + ul
    return t, u


def mass_matrix(model: Model, x: SX, assumptions: LegAssumptions = APPROXIMATE) -> SX:
    """``B(x) = d2T/dxdot2`` (6x6, symmetric positive definite)."""
    xdot = SX.sym("xdot", 6)
    t, _ = energies(model, x, xdot, assumptions)
    b = ca.hessian(t, xdot)[0]
    # T is quadratic in xdot, so its Hessian does not depend on xdot; substitute to prove it.
    return ca.substitute(b, xdot, ca.DM.zeros(6, 1))


def coriolis(model: Model, x: SX, xdot: SX, assumptions: LegAssumptions = APPROXIMATE) -> SX:
    """``C(x, xdot)`` from the Christoffel symbols of B.

    ``C_ij = sum_k c_ijk xdot_k``, ``c_ijk = (dB_ij/dx_k + dB_ik/dx_j - dB_jk/dx_i) / 2``, which
    in matrix form is ``C = (Bdot + D - D^T) / 2`` with ``D = d(B xdot)/dx`` at fixed xdot. Hence
    ``Bdot - 2C = D^T - D`` is skew-symmetric.
    """
    return christoffel_coriolis(mass_matrix(model, x, assumptions), x, xdot)


def christoffel_coriolis(b: SX, x: SX, xdot: SX) -> SX:
    """C from any symbolic expression of B(x), by the Christoffel form above."""
    return lagrange.christoffel(b, x, xdot)


def first_moment(model: Model, x: SX, assumptions: LegAssumptions = APPROXIMATE) -> SX:
    """``M(x) = sum m c(x)`` (kg m, base frame): the moving bodies' first moment about O, so that
    ``U = -g . M`` (the cylinders' constant share at the Cardan centres left out, as in
    :func:`energies`). Each body enters as ``m o + R (m c)``, ``m c`` exact and rounded once."""
    out = SX.zeros(3, 1)
    for motion in body_motions(model, x):
        body = model.body(motion.name)
        h = rounded(exact(body.mass) * exact_array(body.com))
        out += float(body.mass) * motion.origin + ca.mtimes(motion.rotation, ca.DM(h))
    motions = {m.name: m for m in body_motions(model, x)}
    for carrier, mass, position in _point_masses(model, assumptions):
        motion = motions[carrier]
        out += mass * (motion.origin + ca.mtimes(motion.rotation, ca.DM(position)))
    if assumptions.exact:
        out += legs.first_moment(model, x[:3])
    return out


def gravity_vector(model: Model, x: SX, assumptions: LegAssumptions = APPROXIMATE) -> SX:
    """``g(x) = dU/dx = -(dM/dx)^T g`` with ``M`` the first moment (:func:`first_moment`).

    The gravity vector multiplies the Jacobian last, so no product of two of the model's numbers
    is ever formed in floating point (differentiating ``U`` itself would make CasADi fold ``m g_k``
    into one constant, rounded twice): every constant stays the correctly rounded value of its
    exact expression (:mod:`tricept.model.exact`)."""
    return ca.mtimes(ca.jacobian(first_moment(model, x, assumptions), x).T, -ca.DM(model.gravity))


def inverse_dynamics_explicit(model: Model, x: SX, xdot: SX, y: SX,
                              assumptions: LegAssumptions = APPROXIMATE) -> SX:
    """``B y + C xdot + g`` expanded term by term: the reference the fast forms are checked against."""
    return (ca.mtimes(mass_matrix(model, x, assumptions), y) + ca.mtimes(coriolis(model, x, xdot, assumptions), xdot)
            + gravity_vector(model, x, assumptions))


def inverse_dynamics_lagrange_ad(model: Model, x: SX, xdot: SX, y: SX,
                                 assumptions: LegAssumptions = APPROXIMATE) -> SX:
    """Euler-Lagrange equations by algorithmic differentiation of the Lagrangian:
    ``d/dt(dT/dxdot) - dT/dx + dU/dx`` along ``(xdot, y)``, never forming B or C."""
    t, u = energies(model, x, xdot, assumptions)
    momentum = ca.gradient(t, xdot)
    return (ca.jtimes(momentum, x, xdot) + ca.jtimes(momentum, xdot, y) - ca.gradient(t, x)
            + ca.gradient(u, x))


def actuator_forces(model: Model, x: SX, gamma: SX) -> SX:
    """``tau = J^T gamma``: ``tau_p = J_p^T gamma_p``, ``tau_w = gamma_w``.

    Virtual work fixes the mapping: with ``xdot = J qdot``, ``tau . qdot = gamma . xdot`` for all
    qdot gives ``tau = J^T gamma``. ``tau_p`` solves ``(J_p^{-1})^T tau_p = gamma_p`` in closed
    form, ``tau_p = adj(J_p^{-1})^T gamma_p / det``, so ``J_p`` is never formed. (The spec writes
    ``(J_p^{-1})^T gamma_p``; that fails the power balance, see docs/conventions.md.)
    """
    adj, det = kin.adjugate_3x3(kin.jac_p_inv(model, x[:3]))
    # Row slices, so that gamma may be a 6 x k matrix (a regressor's columns: derive.regressor).
    return ca.vertcat(ca.mtimes(adj.T, gamma[:3, :]) / det, gamma[3:, :])


def cholesky_solve(b: SX, rhs: SX) -> SX:
    """``B^{-1} rhs`` for a symmetric positive definite ``B`` by an unrolled Cholesky
    factorisation ``B = L L^T``: fixed size and no pivoting, so the generated code is straight
    lines with one square root and one division per row."""
    n = b.shape[0]
    low: dict[tuple[int, int], SX] = {}
    inv_diag = []
    for j in range(n):
        d = b[j, j] - sum((low[j, k] ** 2 for k in range(j)), SX(0))
        inv_diag.append(1 / ca.sqrt(d))
        for i in range(j + 1, n):
            low[i, j] = (b[i, j] - sum((low[i, k] * low[j, k] for k in range(j)), SX(0))) * inv_diag[j]
    y = []
    for i in range(n):
        y.append((rhs[i] - sum((low[i, k] * y[k] for k in range(i)), SX(0))) * inv_diag[i])
    out = [SX(0)] * n
    for i in reversed(range(n)):
        out[i] = (y[i] - sum((low[k, i] * out[k] for k in range(i + 1, n)), SX(0))) * inv_diag[i]
    return ca.vertcat(*out)
