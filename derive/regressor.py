"""The dynamics linear in the inertial parameters: ``gamma = Y(x, xdot, y) pi = Y_b pi_b``.

``pi`` are the standard parameters (:mod:`tricept.derive.parameters`). The base parameters
``pi_b`` come in two steps:

1. **Regrouping** (:func:`tricept.derive.rnea.regroup`, the same one that the generated dynamics
   uses): run on linear forms over ``pi``, it turns each link's ten parameters into linear
   combinations of ``pi``; with the exact legs' seven (:func:`parameters.leg_forms`) they are the
   *candidates*. Whatever is zero after regrouping is gone by the rules.
2. **Numerical elimination**: the rules of step 1 are those of any serial chain, so a few
   candidates may still not be seen (the first joint's inertia across its axis) or be seen only
   in a fixed combination with others. The candidates' regressor is stacked over random states
   within the limits; going through the candidates in order, one is kept if its column is not in
   the span of the columns kept so far (relative residual above :data:`KEEP_TOLERANCE`), and a
   dependent one is written as that combination (least squares). Every ``pi_b`` is then a kept
   candidate plus those combinations: ``pi_b = K pi``.

With ``pi_b`` the recursions run on links whose fields are the base parameters themselves, so
``N_inverse_dynamics_param`` is one Newton-Euler pass with inputs where the numeric one has
constants. Units: SI; the parameters' units are those of :data:`parameters.UNITS`
(kg, kg m, kg m^2).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from fractions import Fraction

import casadi as ca
import numpy as np

from tricept.derive import dynamics as dyn
from tricept.derive import legs as leg_bodies
from tricept.derive import parameters as params
from tricept.derive import rnea
from tricept.derive.memo import per_model
from tricept.model import Model
from tricept.model.exact import rounded
from tricept.model.sampling import random_configurations

SX = ca.SX
KEEP_TOLERANCE = 1e-8  # relative residual of a candidate's column against the kept ones (columns scaled to 1)
ZERO_TOLERANCE = 1e-12  # a column this small relative to the largest is no column
_SAMPLES = 60
_LEG_LABELS = ("legs.mz_piston", "legs.mz_cylinder") + tuple(f"legs.{p}" for p in params.BODY_PARAMETERS[4:])


@dataclass(frozen=True)
class Candidates:
    """The regrouped parameters that survive the rules: ``forms`` (n_c x n_p), the linear form
    over ``pi`` of each (exact: an object array of rationals, :mod:`tricept.model.exact`); ``slots`` where each goes: ``(link, entry)`` of the chain (entry in
    BODY_PARAMETERS order) or ``(-1, k)`` the k-th of :func:`parameters.leg_forms`."""

    labels: tuple[str, ...]
    forms: np.ndarray
    slots: tuple[tuple[int, int], ...]


@dataclass(frozen=True)
class BaseParameters:
    """A minimal set of base parameters: ``pi_b = K pi``, ``values = K pi_model``. ``matrix`` and
    ``values`` are floats, each the correctly rounded value of its exact rational (computed from
    the model file's decimal strings, never by BLAS)."""

    names: tuple[str, ...]  # the candidate's label, with an R where it combines several standard parameters
    kept: tuple[int, ...]  # indices into Candidates
    matrix: np.ndarray  # K, n_b x n_p
    values: np.ndarray
    definitions: tuple[str, ...]  # each base parameter in standard ones, human readable
    dropped: tuple[str, ...]  # candidates not seen at all (zero columns)
    combined: tuple[str, ...]  # candidates seen only in the combinations of the definitions
    # How far each floating-point decision sat from its threshold (the decisions, not the digits,
    # are what is emitted, so they must not be close calls): the relative column norms of the
    # dropped (largest) and of the others (smallest), and the relative residuals of the kept
    # candidates (smallest) and of the dependent ones (largest; 0 where there are none).
    margins: dict[str, float] = field(default_factory=dict)

    @property
    def size(self) -> int:
        return len(self.names)


@per_model
def candidates(model: Model) -> Candidates:
    """The regrouped chain's (and exact legs') nonzero entries, as linear forms over ``pi``."""
    labels, forms, slots = [], [], []
    for i, link in enumerate(rnea.regroup(rnea.chain_forms(model, pistons=True))):
        vec = params.to_vector(link.mass, link.first_moment, link.inertia_origin)
        for k, name in enumerate(params.BODY_PARAMETERS):
            if np.any(vec[k] != 0.0):
                labels.append(f"{link.body}.{name}")
                forms.append(vec[k])
                slots.append((i, k))
    if model.legs.exact is not None:
        for k, row in enumerate(params.leg_forms(model)):
            labels.append(_LEG_LABELS[k])
            forms.append(row)
            slots.append((-1, k))
    return Candidates(tuple(labels), np.array(forms), tuple(slots))


def _links(model: Model, cand: Candidates, values: SX, keep: tuple[int, ...]) -> tuple[list, object]:
    """Chain links and leg inertia whose fields are ``values[j]`` for each candidate ``keep[j]``
    and zero for every other one."""
    template = rnea.chain_forms(model, pistons=True)
    entries = [[SX(0)] * 10 for _ in template]
    legs = [SX(0)] * 8
    for j, c in enumerate(keep):
        link, k = cand.slots[c]
        if link < 0:
            legs[k] = values[j]
        else:
            entries[link][k] = values[j]
    links = [replace(t, mass=e[0], first_moment=ca.vertcat(*e[1:4]), inertia_origin=_symmetric(e[4:]))
             for t, e in zip(template, entries)]
    leg = None if model.legs.exact is None else leg_bodies.LegInertia(0.0, legs[0], legs[1], _symmetric(legs[2:]))
    return links, leg


def _symmetric(entries: list) -> SX:
    """The 3x3 inertia of its six entries in INERTIA_ENTRIES order."""
    inertia = SX.zeros(3, 3)
    for value, (r, c) in zip(entries, params.INERTIA_ENTRIES):
        inertia[r, c] = inertia[c, r] = value
    return inertia


def _inverse_dynamics(model: Model, links, leg, x: SX, xdot: SX, y: SX, gravity: bool = True) -> SX:
    g = model.gravity if gravity else (0.0, 0.0, 0.0)
    platform_legs = None
    if leg is not None:
        def platform_legs(omega, omega_dot, acc):
            return leg_bodies.platform_wrench(model, x, xdot, omega, omega_dot, acc, g, leg)
    return rnea.newton_euler(links, g, x, xdot, y, platform_legs=platform_legs)


def _mass_matrix(model: Model, links, leg, x: SX) -> SX:
    b = rnea.crba(links, x)
    return b if leg is None else b + leg_bodies.mass_matrix(model, x, leg)


def candidate_inverse_dynamics(model: Model, x: SX, xdot: SX, y: SX, theta: SX) -> SX:
    """``gamma`` with every candidate (:func:`candidates`) an input ``theta``."""
    cand = candidates(model)
    links, leg = _links(model, cand, theta, tuple(range(len(cand.labels))))
    return _inverse_dynamics(model, links, leg, x, xdot, y)


def regressor(model: Model, x: SX, xdot: SX, y: SX) -> SX:
    """``Y`` (6 x n_p): ``gamma = Y pi`` in the standard parameters. The candidates' regressor
    times their forms, which is the chain rule through the (linear) regrouping."""
    cand = candidates(model)
    theta = SX.sym("theta", len(cand.labels))
    y_theta = ca.jacobian(candidate_inverse_dynamics(model, x, xdot, y, theta), theta)
    return ca.mtimes(y_theta, ca.DM(rounded(cand.forms)))


def _format_form(row: np.ndarray, names: tuple[str, ...]) -> str:
    terms = []
    for coef, name in zip((float(c) for c in row), names):
        if abs(coef) < 1e-15:
            continue
        if abs(coef - 1.0) < 1e-15:
            terms.append(f"+ {name}")
        elif abs(coef + 1.0) < 1e-15:
            terms.append(f"- {name}")
        else:
            terms.append(f"{'-' if coef < 0 else '+'} {abs(coef):.10g} {name}")
    text = " ".join(terms) or "0"
    return text[2:] if text.startswith("+ ") else text


@per_model
def base_parameters(model: Model) -> BaseParameters:
    """The model's base parameters (module notes). Deterministic: fixed random states."""
    return _base_parameters(model)


def _base_parameters(model: Model) -> BaseParameters:
    cand = candidates(model)
    n_c = len(cand.labels)
    x, xd, yy, theta = SX.sym("x", 6), SX.sym("xd", 6), SX.sym("y", 6), SX.sym("theta", n_c)
    f = ca.Function("y_theta", [x, xd, yy], [ca.jacobian(candidate_inverse_dynamics(model, x, xd, yy, theta), theta)])
    w = stacked(model, f, _SAMPLES, np.random.default_rng(20261213))
    norms = np.linalg.norm(w, axis=0)
    kept: list[int] = []
    dependent: dict[int, np.ndarray] = {}
    dropped = []
    basis = np.zeros((w.shape[0], 0))
    residuals = []
    for j in range(n_c):
        if norms[j] <= ZERO_TOLERANCE * norms.max():
            dropped.append(j)
            continue
        col = w[:, j] / norms[j]
        residual = col - basis @ (basis.T @ col)
        residual -= basis @ (basis.T @ residual)  # twice is enough (Gram-Schmidt, re-orthogonalised)
        residuals.append(float(np.linalg.norm(residual)))
        if residuals[-1] > KEEP_TOLERANCE:
            kept.append(j)
            basis = np.column_stack([basis, residual / residuals[-1]])
        else:
            dependent[j] = _exact_least_squares(w[:, kept], w[:, j])
    relative = norms / norms.max()
    margins = {"dropped_norm_max": float(max((relative[j] for j in dropped), default=0.0)),
               "seen_norm_min": float(min(relative[j] for j in range(n_c) if j not in dropped)),
               "kept_residual_min": min(r for r in residuals if r > KEEP_TOLERANCE),
               "dependent_residual_max": max((r for r in residuals if r <= KEEP_TOLERANCE), default=0.0)}
    matrix = cand.forms[kept].copy()
    for j, beta in dependent.items():
        matrix = matrix + np.outer(beta, cand.forms[j])
    std = params.standard_names(model)
    definitions = tuple(_format_form(row, std) for row in matrix)
    # A base parameter that is one standard parameter has its name; a combination carries an R, as in
    # Khalil and Dombre (gimbal.myR = gimbal.my + sleeve.my).
    names = tuple(d if d in std else cand.labels[j] + "R" for j, d in zip(kept, definitions))
    values = rounded(matrix @ params.standard_values_exact(model))
    return BaseParameters(names, tuple(kept), rounded(matrix), values, definitions,
                          tuple(cand.labels[j] for j in dropped), tuple(cand.labels[j] for j in dependent), margins)


def _exact_least_squares(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``argmin |a x - b|`` from the normal equations in exact rationals (object array): the
    sampled columns are floats, but no BLAS summation order decides the coefficients, which are
    emitted. Gauss-Jordan with the largest pivot of each column."""
    af = [[Fraction(v) for v in row] for row in np.asarray(a, float)]
    bf = [Fraction(v) for v in np.asarray(b, float)]
    n = len(af[0])
    m = [[sum((af[k][i] * af[k][j] for k in range(len(af))), Fraction(0)) for j in range(n)]
         + [sum((af[k][i] * bf[k] for k in range(len(af))), Fraction(0))] for i in range(n)]
    for c in range(n):
        piv = max(range(c, n), key=lambda r: abs(m[r][c]))
        m[c], m[piv] = m[piv], m[c]
        for r in range(n):
            if r != c and m[r][c] != 0:
                f = m[r][c] / m[c][c]
                m[r] = [x - f * y for x, y in zip(m[r], m[c])]
    return np.array([m[i][n] / m[i][i] for i in range(n)], dtype=object)


def stacked(model: Model, f: ca.Function, n: int, rng: np.random.Generator) -> np.ndarray:
    """``f(x, xdot, y)`` stacked over ``n`` random states: x within the limits, rates and
    accelerations of the order of a fast motion (1 rad/s or m/s, 5 rad/s^2 or m/s^2)."""
    fm = f.map(n)
    xs = random_configurations(model, n, rng).T
    xds, ys = rng.uniform(-1.0, 1.0, (6, n)), rng.uniform(-5.0, 5.0, (6, n))
    out = np.array(fm(xs, xds, ys))  # 6 x (n * cols)
    cols = out.shape[1] // n
    return np.vstack([out[:, k * cols:(k + 1) * cols] for k in range(n)])


def base_links(model: Model, pi_b: SX):
    """Chain links and leg inertia whose parameters are the base parameters ``pi_b``."""
    base = base_parameters(model)
    return _links(model, candidates(model), pi_b, base.kept)


def base_regressor(model: Model, x: SX, xdot: SX, y: SX) -> SX:
    """``Y_b`` (6 x n_b): ``gamma = Y_b pi_b``."""
    pi_b = SX.sym("pi_b", base_parameters(model).size)
    return ca.jacobian(inverse_dynamics_param(model, x, xdot, y, pi_b), pi_b)


def actuator_base_regressor(model: Model, x: SX, xdot: SX, y: SX) -> SX:
    """``J^T Y_b`` (6 x n_b): ``tau = J^T Y_b pi_b``, the actuator forces' regressor (what a robot
    measures), by the actuator mapping of :func:`tricept.derive.dynamics.actuator_forces` applied
    to every column."""
    return dyn.actuator_forces(model, x, base_regressor(model, x, xdot, y))


def inverse_dynamics_param(model: Model, x: SX, xdot: SX, y: SX, pi_b: SX) -> SX:
    """``B y + C xdot + g`` with the base parameters as an input: one Newton-Euler pass."""
    links, leg = base_links(model, pi_b)
    return _inverse_dynamics(model, links, leg, x, xdot, y)


def mass_matrix_param(model: Model, x: SX, pi_b: SX) -> SX:
    """``B(x)`` with the base parameters as an input: the composite-rigid-body algorithm."""
    links, leg = base_links(model, pi_b)
    return _mass_matrix(model, links, leg, x)


def gravity_param(model: Model, x: SX, pi_b: SX) -> SX:
    """``g(x)`` with the base parameters as an input: the Newton-Euler pass at rest."""
    links, leg = base_links(model, pi_b)
    zero = SX.zeros(6, 1)
    return _inverse_dynamics(model, links, leg, x, zero, zero)


def payload_base_delta(model: Model, mass: SX, com: SX, inertia: SX) -> SX:
    """``Delta pi_b`` (n_b) of a payload rigidly fixed to the last wrist body (tool and payload,
    spec section 3): ``mass`` (kg), centre of mass ``com`` (m, wrist3 frame), ``inertia`` about
    it, ``[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]`` (kg m^2, wrist3 frame, the model file's order). Adding
    it to the model's ``pi_b`` gives the base parameters of the robot carrying it."""
    ixx, iyy, izz, ixy, ixz, iyz = (inertia[k] for k in range(6))
    i_com = ca.vertcat(ca.horzcat(ixx, ixy, ixz), ca.horzcat(ixy, iyy, iyz), ca.horzcat(ixz, iyz, izz))
    i_origin = i_com + mass * (ca.dot(com, com) * ca.DM.eye(3) - ca.mtimes(com, com.T))
    h = mass * com
    delta = ca.vertcat(mass, h, *[i_origin[r, c] for r, c in params.INERTIA_ENTRIES])
    base = base_parameters(model)
    columns = [params.index(model, f"wrist3.{p}") for p in params.BODY_PARAMETERS]
    return ca.mtimes(ca.DM(base.matrix[:, columns]), delta)
