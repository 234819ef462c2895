"""The one table of generated functions (spec section 5): codegen owns it.

Each row fixes the public C name suffix, the input and output names, shapes and units, the
group it belongs to and the derivation that builds it (a pure function of ``tricept.derive``).
The order of :func:`function_specs` is the order of the generated header. Adding a function
means one derivation and one row here: the header, the typed documentation, the Python API
(``model.function(name)``) and the tests' loops over the table pick it up.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import casadi as ca

from tricept.derive import dynamics as dyn
from tricept.derive import control, euler, fused
from tricept.derive import kinematics as kin
from tricept.derive import legs
from tricept.derive import parameters as params
from tricept.derive import regressor, rnea
from tricept.derive.reciprocals import shared_reciprocals
from tricept.derive.dynamics import EXACT
from tricept.errors import UnknownFunctionError
from tricept.model import Model
from tricept.model.validate import closest_hint

# Groups of rows, for CodegenConfig.groups: the spec's kinematic and dynamic tables, and the
# fused passes of the control cycle that the C harness calls.
GROUPS: tuple[str, ...] = ("kinematics", "dynamics", "control")


@dataclass(frozen=True)
class Port:
    """An input or output: ``rows`` x ``cols``, numbers or a model's size (:data:`SIZES`)."""

    name: str
    rows: int | str
    cols: int | str = 1
    doc: str = ""


# Sizes that depend on the model: resolved by :func:`function_specs` (with a model) and
# :func:`build_function`.
SIZES: dict[str, Callable[[Model], int]] = {
    "n_p": lambda m: len(params.standard_names(m)),
    "n_b": lambda m: regressor.base_parameters(m).size,
}


def _resolve_port(port: Port, model: Model) -> Port:
    rows = SIZES[port.rows](model) if isinstance(port.rows, str) else port.rows
    cols = SIZES[port.cols](model) if isinstance(port.cols, str) else port.cols
    return replace(port, rows=rows, cols=cols)


@dataclass(frozen=True)
class FunctionSpec:
    """One generated function: ``{model.name}_{suffix}(inputs) -> outputs``."""

    suffix: str
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]
    build: Callable[..., list]  # (model, *input symbols) -> list of output expressions
    doc: str
    group: str = "kinematics"
    needs_exact: bool = False  # generated only for a model with the exact leg keys (spec 3b)


def _ik(m: Model, x_p):
    return [kin.leg_lengths(m, x_p)]


def _jac_p_inv(m: Model, x_p):
    return [kin.jac_p_inv(m, x_p)]


def _jac_p(m: Model, x_p):
    return [kin.jac_p(m, x_p)]


def _ik_pose(m: Model, p_e, r_e):
    return list(kin.ik_pose(m, p_e, r_e))


def _fk(m: Model, x):
    return list(kin.fk(m, x))


def _jac_e(m: Model, x):
    return [kin.jac_e(m, x)]


def _jac_e_dot_xdot(m: Model, x, xdot):
    return [kin.jac_e_dot_xdot(m, x, xdot)]


def _rot_stiffness(m: Model, quat, k_o):
    return [kin.rot_stiffness(quat, k_o)]


def _mass_matrix(m: Model, x):
    return [rnea.mass_matrix_crba(m, x)]


def _coriolis(m: Model, x, xdot):
    return [dyn.christoffel_coriolis(rnea.mass_matrix_crba(m, x), x, xdot)]


def _gravity(m: Model, x, assumptions=dyn.APPROXIMATE):
    """The cheapest of the exact forms, dU/dx, the RNEA at rest and (exact model) the arm's RNEA
    plus the legs' dU/dx, by instruction count once common subexpressions are merged."""
    zero = ca.SX.zeros(6, 1)
    forms = [dyn.gravity_vector(m, x, assumptions), rnea.inverse_dynamics_rnea(m, x, zero, zero, assumptions)]
    if assumptions.exact:
        forms.append(rnea.gravity_exact_split(m, x))
    cost = [ca.Function("g", [x], [ca.cse(f)]).n_instructions() for f in forms]
    return [forms[cost.index(min(cost))]]


def _inverse_dynamics(m: Model, x, xdot, y):
    return [rnea.inverse_dynamics_rnea(m, x, xdot, y)]


def _energy(m: Model, x, xdot):
    return list(dyn.energies(m, x, xdot))


def _actuator_forces(m: Model, x, gamma):
    return [dyn.actuator_forces(m, x, gamma)]


def _forward_dynamics(m: Model, x, xdot, gamma):
    return [rnea.forward_dynamics(m, x, xdot, gamma)]


def _exact_mass_matrix(m: Model, x):
    return [rnea.mass_matrix_crba(m, x, EXACT)]


def _exact_coriolis(m: Model, x, xdot):
    return [rnea.coriolis_exact(m, x, xdot)]


def _exact_gravity(m: Model, x):
    return _gravity(m, x, EXACT)


def _exact_inverse_dynamics(m: Model, x, xdot, y):
    return [rnea.inverse_dynamics_rnea(m, x, xdot, y, EXACT)]


def _exact_forward_dynamics(m: Model, x, xdot, gamma):
    return [rnea.forward_dynamics(m, x, xdot, gamma, EXACT)]


def _exact_energy(m: Model, x, xdot):
    return list(dyn.energies(m, x, xdot, EXACT))


X = Port("x", 6, doc="(alpha, beta, r, q4, q5, q6): rad, rad, m, rad, rad, rad")
XDOT = Port("xdot", 6, doc="time derivative of x")
X_P = Port("x_p", 3, doc="(alpha, beta, r)")

KINEMATIC_FUNCTIONS: tuple[FunctionSpec, ...] = (
    FunctionSpec("ik", (X_P,), (Port("q_p", 3, doc="leg lengths, m"),), _ik,
                 "Inverse kinematics of the parallel structure, q_p = k(x_p)."),
    FunctionSpec("jac_p_inv", (X_P,), (Port("jac_p_inv", 3, 3),), _jac_p_inv,
                 "Inverse Jacobian J_p^-1 = dk/dx_p: qdot_p = J_p^-1 xdot_p."),
    FunctionSpec("jac_p", (X_P,), (Port("jac_p", 3, 3),), _jac_p,
                 "Jacobian J_p = (J_p^-1)^-1: xdot_p = J_p qdot_p. Inf/NaN-free only off the singular set."),
    FunctionSpec("ik_pose", (Port("p_e", 3, doc="tool point, m"), Port("R_e", 3, 3, doc="tool orientation")),
                 (X, Port("q", 6, doc="(q1, q2, q3, q4, q5, q6)")), _ik_pose,
                 "Closed-form pose inverse kinematics, branch cos(beta) > 0, q5 in [0, pi]."),
    FunctionSpec("fk", (X,), (Port("p_e", 3), Port("R_e", 3, 3)), _fk,
                 "Tool pose from x: p_e (m) and R_e, base frame."),
    FunctionSpec("jac_e", (X,), (Port("jac_e", 6, 6),), _jac_e,
                 "Geometric Jacobian: [pdot_e; omega_e] = J_e xdot, base frame, linear rows first."),
    FunctionSpec("jac_e_dot_xdot", (X, XDOT), (Port("jac_e_dot_xdot", 6),), _jac_e_dot_xdot,
                 "Jdot_e xdot, the velocity-product term of the tool acceleration."),
    FunctionSpec("rot_stiffness", (Port("quat", 4, doc="(eta, eps_x, eps_y, eps_z)"), Port("K_o", 3, 3)),
                 (Port("K_o_prime", 3, 3),), _rot_stiffness,
                 "Geometrically consistent rotational stiffness K'_o = 2 E^T(eta, eps) K_o."),
)


DYNAMIC_FUNCTIONS: tuple[FunctionSpec, ...] = (
    FunctionSpec("mass_matrix", (X,), (Port("B", 6, 6, doc="kg, kg m, kg m^2 by entry"),), _mass_matrix,
                 "Mass matrix B(x) = d2T/dxdot2 (by the composite-rigid-body algorithm on the chain)."),
    FunctionSpec("coriolis", (X, XDOT), (Port("C", 6, 6),), _coriolis,
                 "Coriolis/centrifugal matrix C(x, xdot) from the Christoffel symbols of B."),
    FunctionSpec("gravity", (X,), (Port("g", 6, doc="N (r row), N m (angle rows)"),), _gravity,
                 "Gravity vector g(x) = dU/dx."),
    FunctionSpec("inverse_dynamics", (X, XDOT, Port("y", 6, doc="acceleration xddot")),
                 (Port("gamma", 6, doc="generalized forces in x"),), _inverse_dynamics,
                 "B y + C xdot + g by recursive Newton-Euler over the equivalent chain."),
    FunctionSpec("energy", (X, XDOT), (Port("T", 1, doc="kinetic energy, J"),
                                       Port("U", 1, doc="potential energy, J, zero at the base origin")),
                 _energy, "Kinetic and potential energy of the approximate model."),
    FunctionSpec("actuator_forces", (X, Port("gamma", 6)), (Port("tau", 6, doc="leg forces N, wrist torques N m"),),
                 _actuator_forces, "Actuator forces tau = J^T gamma (tau_p = J_p^T gamma_p, solved, J_p never formed)."),
    FunctionSpec("forward_dynamics", (X, XDOT, Port("gamma", 6, doc="generalized forces in x")),
                 (Port("xddot", 6, doc="acceleration"),), _forward_dynamics,
                 "Forward dynamics xddot = B^-1 (gamma - C xdot - g), by a fixed-size Cholesky factorisation of B."),
)

Y_ACC = Port("y", 6, doc="acceleration xddot")
PI_B = Port("pi_b", "n_b", doc="base parameters (header: N_BASE_PARAMS_INIT; docs/identification.md)")

# The linear-in-parameters form gamma = Y pi = Y_b pi_b (derive/regressor.py). With the exact leg
# keys it is the exact model's (spec 5), else the approximate one's.
PARAMETER_FUNCTIONS: tuple[FunctionSpec, ...] = (
    FunctionSpec("regressor", (X, XDOT, Y_ACC), (Port("Y", 6, "n_p", doc="standard parameters' regressor"),),
                 lambda m, *a: [regressor.regressor(m, *a)],
                 "Regressor Y(x, xdot, y): gamma = Y pi in the standard inertial parameters (N_PARAMS_INIT)."),
    FunctionSpec("base_regressor", (X, XDOT, Y_ACC), (Port("Y_b", 6, "n_b", doc="base parameters' regressor"),),
                 lambda m, *a: [regressor.base_regressor(m, *a)],
                 "Base regressor Y_b(x, xdot, y): gamma = Y_b pi_b, full column rank."),
    FunctionSpec("inverse_dynamics_param", (X, XDOT, Y_ACC, PI_B), (Port("gamma", 6, doc="generalized forces in x"),),
                 lambda m, *a: [regressor.inverse_dynamics_param(m, *a)],
                 "B y + C xdot + g with the base parameters as an input (= Y_b pi_b), one Newton-Euler pass."),
    FunctionSpec("mass_matrix_param", (X, PI_B), (Port("B", 6, 6),), lambda m, *a: [regressor.mass_matrix_param(m, *a)],
                 "Mass matrix B(x) with the base parameters as an input."),
    FunctionSpec("gravity_param", (X, PI_B), (Port("g", 6),), lambda m, *a: [regressor.gravity_param(m, *a)],
                 "Gravity vector g(x) with the base parameters as an input."),
)

# The exact model, legs as rigid bodies (spec sections 3b and 5): only for a model file with the
# exact leg keys. Not finite on the Cardan singular set u_i = +-c_i (see cardan_sines).
EXACT_FUNCTIONS: tuple[FunctionSpec, ...] = tuple(replace(s, needs_exact=True) for s in (
    FunctionSpec("exact_mass_matrix", (X,), (Port("B", 6, 6, doc="kg, kg m, kg m^2 by entry"),), _exact_mass_matrix,
                 "Exact model: mass matrix B(x), the chain's by the composite-rigid-body algorithm plus each leg's "
                 "J_s^T M_s J_s."),
    FunctionSpec("exact_coriolis", (X, XDOT), (Port("C", 6, 6),), _exact_coriolis,
                 "Exact model: C(x, xdot) from the Christoffel symbols of B (Bdot - 2C skew-symmetric)."),
    FunctionSpec("exact_gravity", (X,), (Port("g", 6, doc="N (r row), N m (angle rows)"),), _exact_gravity,
                 "Exact model: gravity vector g(x) = dU/dx."),
    FunctionSpec("exact_inverse_dynamics", (X, XDOT, Port("y", 6, doc="acceleration xddot")),
                 (Port("gamma", 6, doc="generalized forces in x"),), _exact_inverse_dynamics,
                 "Exact model: B y + C xdot + g by recursive Newton-Euler, each leg's force entering at the platform."),
    FunctionSpec("exact_forward_dynamics", (X, XDOT, Port("gamma", 6, doc="generalized forces in x")),
                 (Port("xddot", 6, doc="acceleration"),), _exact_forward_dynamics,
                 "Exact model: xddot = B^-1 (gamma - C xdot - g), by a fixed-size Cholesky factorisation of B."),
    FunctionSpec("exact_energy", (X, XDOT), (Port("T", 1, doc="kinetic energy, J"),
                                             Port("U", 1, doc="potential energy, J, zero at the base origin and "
                                                              "the cylinders' at their Cardan centres")),
                 _exact_energy, "Exact model: kinetic and potential energy, legs included."),
))


Q_PD = Port("q_pd", 3, doc="measured leg lengths, m")
PAYLOAD = (Port("mass", 1, doc="payload mass, kg"), Port("com", 3, doc="its centre of mass, m, wrist3 frame"),
           Port("inertia", 6, doc="about its centre of mass, [Ixx, Iyy, Izz, Ixy, Ixz, Iyz], kg m^2, wrist3 frame"))
GAIN = Port("gain", 1, doc="CLDK gain K, 1/s")

# Extensions beyond the spec's table: fused passes for the control cycle (derive/fused.py).
FUSED_FUNCTIONS: tuple[FunctionSpec, ...] = (
    FunctionSpec("cldk_inverse_rate", (X_P, Q_PD, Port("qdot_pd", 3, doc="measured leg rates, m/s"), GAIN),
                 (Port("xdot_p", 3), Port("e", 3, doc="q_pd - k(x_p), m"),
                  Port("rcond", 1, doc="reciprocal 1-norm condition of J_p^-1")),
                 lambda m, *a: fused.cldk_inverse_rate(m, *a),
                 "Inverse CLDK rate J_p (qdot_pd + K e) with the error and the conditioning of J_p^-1."),
    FunctionSpec("cldk_transpose_rate", (X_P, Q_PD, GAIN), (Port("xdot_p", 3), Port("e", 3)),
                 lambda m, *a: fused.cldk_transpose_rate(m, *a),
                 "Transpose CLDK rate (J_p^-1)^T K e with the error."),
    FunctionSpec("tool_kinematics", (X, XDOT), (Port("p_e", 3), Port("R_e", 3, 3), Port("jac_e", 6, 6),
                                                Port("jac_e_dot_xdot", 6),
                                                Port("jac_e_inv", 6, 6, doc="J_e^-1 by 3x3 blocks; not finite where rcond = 0"),
                                                Port("rcond", 1, doc="reciprocal 1-norm condition of J_e"),
                                                Port("q_p", 3, doc="leg lengths, m")),
                 lambda m, *a: fused.tool_kinematics(m, *a),
                 "fk, J_e, Jdot_e xdot, J_e^-1 in closed form with its conditioning, and the leg lengths, in one pass."),
    FunctionSpec("workspace_pose", (X,), (Port("p_e", 3), Port("o_w", 3, doc="wrist centre, m"),
                                          Port("q_p", 3, doc="leg lengths, m"),
                                          Port("det_jp_inv", 1, doc="det J_p^-1, m^2"),
                                          Port("rcond_jp", 1, doc="reciprocal 1-norm condition of J_p^-1"),
                                          Port("det_je", 1, doc="det J_e, m^2"),
                                          Port("rcond_je", 1, doc="reciprocal 1-norm condition of J_e"),
                                          Port("w_v", 1, doc="sqrt(det(J_v J_v^T)), m^2")),
                 lambda m, x: fused.workspace_pose(m, x),
                 "Workspace sweep: tool point, wrist centre, leg lengths, det and conditioning of J_p^-1 and J_e, "
                 "and the translational manipulability, in one pass."),
    FunctionSpec("inverse_dynamics_tau", (X, XDOT, Port("y", 6), Port("gamma_ext", 6, doc="added to gamma")),
                 (Port("gamma", 6), Port("tau", 6)), lambda m, *a: fused.inverse_dynamics_tau(m, *a),
                 "gamma = B y + C xdot + g + gamma_ext and tau = J^T gamma in one pass."),
    FunctionSpec("control_step",
                 (X, XDOT, Port("h", 6, doc="measured wrench on the tool (f, mu), base frame, N, N m"),
                  *(Port(f"d_{n}", k, doc=f"desired {n}") for n, k in control.DESIRED),
                  *(Port(n, k, doc="impedance deviation") for n, k in control.STATE),
                  *(Port(f"par_{n}", k, doc=f"th_ctrl_params' {n}") for n, k in control.GAINS)),
                 (Port("tau", 6), Port("gamma", 6), Port("y", 6, doc="resolved acceleration"),
                  Port("rcond", 1, doc="reciprocal 1-norm condition of the dimensionless J_e"),
                  Port("q_p", 3, doc="leg lengths, m"),
                  Port("passive_cosines", 6, doc="cos_cardan, cos_spherical (N_passive_cosines)"),
                  Port("p_e", 3), Port("R_e", 3, 3),
                  Port("pos_error", 3, doc="p_c - p_e, m"),
                  Port("ori_error", 3, doc="eps of R_e^T R_c, base frame"),
                  Port("elastic_moment", 3, doc="R_c K'_o eps, base frame, N m"),
                  Port("saturation", 1, doc="||K_o^-1 K'_o eps||"),
                  *(Port(f"c_{n}", k, doc=f"compliant frame's {n}") for n, k in control.DESIRED),
                  *(Port(f"{n}_next", k, doc="one period on") for n, k in control.STATE),
                  Port("eta", 1, doc="eta of the orientation error; the pass holds for eta >= 1/2")),
                 lambda m, *a: control.control_step(m, *a),
                 "One impedance-control cycle, quaternion form, approximate model: tool kinematics, impedance "
                 "(17)-(21), inner loop (15)-(16), inverse dynamics with force compensation (10) and tau = J^T gamma."),
    FunctionSpec("payload_dynamics", (X, XDOT), (Port("B_3", 6, 6), Port("h_3", 6)),
                 lambda m, *a: rnea.payload_dynamics(m, *a),
                 "Simulation: mass matrix and bias C xdot + g of the tool and payload body (wrist3) alone."),
    FunctionSpec("payload_base_params", PAYLOAD, (Port("delta_pi_b", "n_b", doc="change of pi_b"),),
                 lambda m, *a: [regressor.payload_base_delta(m, *a)],
                 "The change of the base parameters when the tool carries a payload: pi_b + delta_pi_b."),
    *(FunctionSpec(f"euler_{c}_impedance", (Port("phi", 3, doc=f"Euler angles ({c.upper()}) of R_c^T R_d, rad"),
                                             Port("phidot", 3, doc="their rates, rad/s")),
                   (Port("R", 3, 3, doc="R(phi) = R_c^T R_d"),
                    Port("T", 3, 3, doc="rate map: R_c^T (w_d - w_c) = T phidot"),
                    Port("T_dot_phidot", 3, doc="Tdot phidot, rad/s^2")),
                   lambda m, phi, phidot, c=c: euler.euler_impedance(c, phi, phidot),
                   f"Classical rotational impedance, {c.upper()} Euler angles: R(phi), the rate map T(phi) and "
                   "Tdot phidot (derive/euler.py).")
      for c in euler.CONVENTIONS),
    FunctionSpec("passive_cosines", (X_P,),
                 (Port("cos_cardan", 3, doc="u_i . u_i(home): cosine of each Cardan joint's swing from home"),
                  Port("cos_spherical", 3, doc="(R_p^T u_i) . (R_p^T u_i)(home): cosine of each spherical joint's "
                                               "swing from home")),
                 lambda m, x_p: list(kin.passive_cosines(m, x_p)),
                 "Passive-joint swings from home, as cosines, for limits.cardan and limits.spherical (header: "
                 "CARDAN_LIMIT_COS, SPHERICAL_LIMIT_COS)."),
    FunctionSpec("cardan_sines", (X_P,), (Port("sigma", 3, doc="|c_i x u_i|, sine of the leg axis' angle to +-c_i"),),
                 lambda m, x_p: [legs.cardan_sines(m, x_p)],
                 "Distance of each leg from its Cardan joint's singular set u_i = +-c_i (exact model).",
                 needs_exact=True),
    FunctionSpec("exact_inverse_dynamics_tau", (X, XDOT, Port("y", 6), Port("gamma_ext", 6, doc="added to gamma")),
                 (Port("gamma", 6), Port("tau", 6)), lambda m, *a: fused.inverse_dynamics_tau(m, *a, EXACT),
                 "Exact model: gamma = B y + C xdot + g + gamma_ext and tau = J^T gamma in one pass.",
                 needs_exact=True),
)


def function_specs(groups: tuple[str, ...] | frozenset[str] = GROUPS,
                   model: Model | None = None) -> tuple[FunctionSpec, ...]:
    """The functions of ``groups``, in header order: the spec's table, the exact model's, then the
    fused extensions. With ``model``, only those it can have: the exact model's need the exact
    leg keys."""
    rows = KINEMATIC_FUNCTIONS + tuple(replace(s, group="dynamics") for s in DYNAMIC_FUNCTIONS + PARAMETER_FUNCTIONS
                                       + EXACT_FUNCTIONS) + \
        tuple(replace(s, group="control") for s in FUSED_FUNCTIONS)
    if model is None:
        return tuple(s for s in rows if s.group in groups)
    return tuple(resolve(s, model) for s in rows if s.group in groups and has_function(model, s))


def resolve(spec: FunctionSpec, model: Model) -> FunctionSpec:
    """The row with its model-dependent sizes (:data:`SIZES`) made numbers for ``model``."""
    return replace(spec, inputs=tuple(_resolve_port(p, model) for p in spec.inputs),
                   outputs=tuple(_resolve_port(p, model) for p in spec.outputs))


def has_function(model: Model, spec: FunctionSpec) -> bool:
    """Whether ``model`` has the function: the exact model's need the exact leg keys."""
    return not spec.needs_exact or model.legs.exact is not None


def function_spec(name: str) -> FunctionSpec:
    """The row named ``name`` (the suffix, without the model prefix)."""
    specs = {s.suffix: s for s in function_specs()}
    if name not in specs:
        raise UnknownFunctionError(f"no generated function '{name}'{closest_hint(name, specs)}; the table has: "
                                   f"{', '.join(specs)}")
    return specs[name]


def build_function(model: Model, spec: FunctionSpec) -> ca.Function:
    """Build the SX Function ``{model.name}_{spec.suffix}``, with common subexpressions merged."""
    if not has_function(model, spec):
        raise UnknownFunctionError(f"{model.name}_{spec.suffix} is a function of the exact model: the model file needs "
                                   "the exact leg keys ([legs] cardan_axes, cylinder_com, cylinder_inertia, piston_com, "
                                   "piston_inertia; spec sections 3b and 4)")
    spec = resolve(spec, model)
    syms = [ca.SX.sym(p.name, p.rows, p.cols) for p in spec.inputs]
    outs = spec.build(model, *syms)
    outs = [ca.densify(o) for o in ca.cse(outs)]
    for port, out in zip(spec.outputs, outs):
        if out.shape != (port.rows, port.cols):
            raise AssertionError(f"{spec.suffix}.{port.name}: built {out.shape}, spec {(port.rows, port.cols)}")
    return shared_reciprocals(ca.Function(
        f"{model.name}_{spec.suffix}", syms, outs,
        [p.name for p in spec.inputs], [p.name for p in spec.outputs],
    ))


def build_named(model: Model, *suffixes: str) -> dict[str, ca.Function]:
    """``{suffix: Function}`` for the named functions (all of them if none is named)."""
    specs = [function_spec(n) for n in suffixes] if suffixes else list(function_specs(model=model))
    return {s.suffix: build_function(model, s) for s in specs}
