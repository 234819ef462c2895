"""Simulation scenarios (spec section 7): typed dataclasses and the validating TOML loader.

Beyond the spec's minimum keys, a scenario may set (defaults in brackets):
``simulation.substeps`` [4] plant RK4 steps per control period; ``initial.x`` [model home];
``controller.min_rcond`` [1e-4], ``controller.singular_policy`` ["damped"] or "refuse",
``controller.damping_factor`` [0.05]; ``[cldk]`` ``variant`` ["inverse"], ``gain`` [automatic],
``integrator`` ["euler"]; ``[[disturbances]]`` with ``start``, ``end`` (s) and ``force``,
``moment`` [zeros]: a wrench added to h, the wrench the tool exerts on the environment;
``simulation.output_every`` [1] to write every n-th cycle of a long run; ``[target.oscillation]``
``position`` (m), ``rotation`` (rad, a rotation vector in the base frame, |.| < pi/2) and
``frequency`` (Hz) [none]: a periodic motion added to the desired pose (see th_sim_config).

Loading a scenario derives nothing: the checks against the model (initial state and target
within the limits, tool outside the planes, stable time step and gains) use the numeric
kinematics of :mod:`tricept.pose` and the bounds of :mod:`tricept.stability`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tricept import pose, stability
from tricept.model import Model, limit_problems
from tricept.validate import (Problems, Section, ValidationError, choice, fail, file_problems, non_negative, number,
                              positive, positive_vector, read_toml, vector, whole)

SHIPPED_SCENARIOS = Path(__file__).resolve().parent / "scenarios"
UNIT_QUAT_TOL = 1e-6


@dataclass(frozen=True)
class Plane:
    point: tuple[float, float, float]
    normal: tuple[float, float, float]  # unit, into free space
    stiffness: float
    damping: float


@dataclass(frozen=True)
class Disturbance:
    start: float
    end: float
    force: tuple[float, float, float]
    moment: tuple[float, float, float]


@dataclass(frozen=True)
class Scenario:
    duration: float
    dt: float
    plant: str
    substeps: int
    x0: tuple[float, ...]
    target_position: tuple[float, float, float]
    target_orientation: tuple[float, float, float, float]
    move_time: float
    gains: dict[str, tuple[float, float, float]]  # kp_position, kd_position, kp_orientation, kd_orientation
    impedance: dict[str, tuple[float, float, float]]  # mass, damping, stiffness, rot_*
    min_rcond: float
    singular_policy: str
    damping_factor: float
    cldk_variant: str
    cldk_gain: float | None
    cldk_integrator: str
    planes: tuple[Plane, ...] = ()
    disturbances: tuple[Disturbance, ...] = field(default_factory=tuple)
    output_every: int = 1
    oscillation_position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    oscillation_rotation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    oscillation_frequency: float = 0.0


GAIN_KEYS = ("kp_position", "kd_position", "kp_orientation", "kd_orientation")
IMPEDANCE_KEYS = ("mass", "damping", "stiffness", "rot_mass", "rot_damping", "rot_stiffness")
MAX_PLANES = MAX_DISTURBANCES = 8


def _unit_quaternion(value, key: str) -> tuple[float, ...]:
    quat = vector(value, key, 4)
    norm = float(np.linalg.norm(quat))
    if abs(norm - 1) > UNIT_QUAT_TOL:
        raise fail(key, f"not a unit quaternion (norm {norm:.9g}); scalar first (eta, eps_x, eps_y, eps_z)")
    return quat


def _plant(value, key: str) -> str:
    if value == "exact":
        # The spec names it; the exact model with the legs' own inertia is not generated yet.
        raise fail(key, "'exact' is not available in this version of tricept (the exact model of spec section 3b "
                        "is not generated yet); use 'approximate'")
    return choice(value, key, ("approximate",))


def _rotation_amplitude(value, key: str) -> tuple[float, ...]:
    rot = vector(value, key, 3)
    if np.linalg.norm(rot) >= np.pi / 2:
        raise fail(key, "amplitude must stay below pi/2 rad")
    return rot


def _within_limits(model: Model, x, key: str) -> np.ndarray:
    problems = limit_problems(model, x)
    if problems:
        raise ValidationError(*(f"{key}: {line}" for line in problems))
    return np.asarray(x, dtype=float)


def _plane(sec: Section, p0: np.ndarray | None) -> Plane | None:
    point, normal = sec.get("point", vector, 3), sec.get("normal", vector, 3)
    stiffness, damping = sec.get("stiffness", positive), sec.get("damping", non_negative)
    if normal is not None and not np.linalg.norm(normal) > 1e-12:
        sec.problems.add(sec.dotted("normal"), "must be a nonzero vector (it points into free space)")
        normal = None
    if None in (point, normal, stiffness, damping):
        return None
    n = np.array(normal) / np.linalg.norm(normal)
    if p0 is not None and np.dot(p0 - np.array(point), n) < 0:
        sec.problems.add(sec.key, f"the tool starts inside this plane ({-np.dot(p0 - np.array(point), n):.4g} m deep)")
        return None
    return Plane(point, tuple(n), stiffness, damping)  # type: ignore[arg-type]


def _disturbance(sec: Section) -> Disturbance | None:
    start, end = sec.get("start", number), sec.get("end", number)
    force = sec.get("force", vector, 3, default=(0.0, 0.0, 0.0))
    moment = sec.get("moment", vector, 3, default=(0.0, 0.0, 0.0))
    if start is not None and end is not None and not start < end:
        sec.problems.add(sec.key, f"start ({start}) must be before end ({end})")
        return None
    if None in (start, end, force, moment):
        return None
    return Disturbance(start, end, force, moment)  # type: ignore[arg-type]


def _array_of_tables(top: Section, name: str, limit: int, what: str) -> list:
    raw = top.data.get(name, [])
    if not isinstance(raw, list) or len(raw) > limit:
        top.problems.add(top.dotted(name), f"expected at most {limit} [[{what}]] tables")
        return []
    return raw


def _reachable_target(model: Model, position, orientation) -> None:
    """The target must be a pose the robot can take: its closed-form IK inside every limit."""
    r_target = pose.quat_to_rot(orientation)
    x_target = pose.pose_ik(model.geometry, position, r_target)
    p_check, _ = pose.tool_pose(model.geometry, x_target)
    if not np.all(np.isfinite(x_target)) or np.linalg.norm(p_check - np.array(position)) > 1e-9:
        raise fail("target", "unreachable: no configuration puts the tool at this pose")
    problems = [limit_problems(model, candidate) for candidate in pose.wrist_branches(x_target)]
    if all(problems):
        raise fail("target", f"unreachable within the limits: {problems[0][0]}")


def translation_loop(gains, impedance, planes) -> stability.Loop:
    """The translational control loop of the stability check, with every plane in contact."""
    kc, dc = np.zeros((3, 3)), np.zeros((3, 3))
    for pl in planes:
        n = np.array(pl.normal)
        kc += pl.stiffness * np.outer(n, n)
        dc += pl.damping * np.outer(n, n)
    return stability.Loop(np.array(gains["kp_position"]), np.array(gains["kd_position"]),
                          np.array(impedance["mass"]), np.array(impedance["damping"]),
                          np.array(impedance["stiffness"]), kc, dc)


def rotation_loop(gains, impedance) -> stability.Loop:
    """The rotational control loop of the stability check (no contact moments; eps = theta / 2
    halves the inner loop's stiffness)."""
    zero = np.zeros((3, 3))
    return stability.Loop(0.5 * np.array(gains["kp_orientation"]), np.array(gains["kd_orientation"]),
                          np.array(impedance["rot_mass"]), np.array(impedance["rot_damping"]),
                          np.array(impedance["rot_stiffness"]), zero, zero)


def check_control_period(dt: float, gains, impedance, planes, key: str = "simulation.dt") -> None:
    """Refuse a control period at which the discrete control loop is unstable, naming the bound."""
    for what, loop in (("translational", translation_loop(gains, impedance, planes)),
                       ("rotational", rotation_loop(gains, impedance))):
        if not stability.stable(loop, dt):
            bound = stability.max_stable_dt(loop)
            contact = " with the contact planes" if planes and what == "translational" else ""
            raise fail(key, f"{dt:g} s makes the {what} control loop unstable{contact} (spectral radius "
                            f"{stability.spectral_radius(stability.loop_matrix(loop, dt)):.3g}): with these "
                            f"controller gains and impedance it needs dt < {bound:.4g} s")


def check_cldk_gain(gain: float, dt: float, variant: str, model: Model, x0, key: str) -> None:
    """Refuse a CLDK gain whose Euler/Heun error dynamics are unstable at ``x0``."""
    jinv = pose.jac_p_inv(model.geometry, x0) if variant == "transpose" else None
    bound = stability.cldk_gain_bound(dt, jinv)
    if not gain < bound * (1 - stability.RADIUS_MARGIN):
        where = " at the initial estimate (K dt lambda_max(J_p^-1 J_p^-T) < 2)" if jinv is not None else \
            " (the error dynamics need K dt < 2)"
        raise fail(key, f"{gain:g} /s is unstable at dt = {dt:g} s for the {variant} variant{where}: "
                        f"it needs K < {bound:.4g} /s")


def parse_scenario(data: dict, model: Model) -> Scenario:
    """Validate a parsed scenario against ``model``; raises ValidationError with one line per
    problem found."""
    p = Problems()
    top = Section(p, data, "", {"simulation", "target", "controller", "impedance"},
                  {"initial", "environment", "disturbances", "cldk"})
    if not isinstance(data, dict):
        p.check()
    sim = top.section("simulation", {"duration", "dt"}, {"plant", "substeps", "output_every"})
    duration, dt = sim.get("duration", positive), sim.get("dt", positive)
    if duration is not None and dt is not None:
        if dt > duration:
            p.add("simulation.dt", f"time step {dt} s is longer than the simulation ({duration} s)")
        elif duration / dt > 2e7:
            p.add("simulation.duration", f"{duration / dt:.3g} control steps: more than 2e7")
    plant = sim.get("plant", _plant, default="approximate")
    substeps = sim.get("substeps", whole, 1, 1000, default=4)
    output_every = sim.get("output_every", whole, 1, default=1)

    init = top.section("initial", set(), {"x"})
    x0 = init.get("x", vector, 6, default=tuple(model.home))
    if x0 is not None:
        x0 = p.take(_within_limits, model, x0, "initial.x")

    tgt = top.section("target", {"position", "orientation", "move_time"}, {"oscillation"})
    position, orientation = tgt.get("position", vector, 3), tgt.get("orientation", _unit_quaternion)
    move_time = tgt.get("move_time", positive)
    osc = tgt.section("oscillation", set(), {"position", "rotation", "frequency"})
    osc_position = osc.get("position", vector, 3, default=(0.0, 0.0, 0.0))
    osc_rotation = osc.get("rotation", _rotation_amplitude, default=(0.0, 0.0, 0.0))
    osc_frequency = osc.get("frequency", non_negative, default=0.0)

    ctl = top.section("controller", set(GAIN_KEYS), {"min_rcond", "singular_policy", "damping_factor"})
    gains = {k: ctl.get(k, positive_vector, 3) for k in GAIN_KEYS}
    min_rcond = ctl.get("min_rcond", number, default=1e-4)
    if min_rcond is not None and not 0 <= min_rcond < 1:
        p.add("controller.min_rcond", f"must be in [0, 1), got {min_rcond}")
    policy = ctl.get("singular_policy", choice, ("damped", "refuse"), default="damped")
    damping_factor = ctl.get("damping_factor", positive, default=0.05)

    imp = top.section("impedance", set(IMPEDANCE_KEYS))
    impedance = {k: imp.get(k, positive_vector, 3) for k in IMPEDANCE_KEYS}

    cl = top.section("cldk", set(), {"variant", "gain", "integrator"})
    variant = cl.get("variant", choice, ("inverse", "transpose"), default="inverse")
    gain = cl.get("gain", positive)
    integrator = cl.get("integrator", choice, ("euler", "heun"), default="euler")

    p0 = pose.tool_pose(model.geometry, x0)[0] if x0 is not None else None
    env = top.section("environment", set(), {"planes"})
    planes = [_plane(Section(p, pl, f"environment.planes[{i}]", {"point", "normal", "stiffness", "damping"}), p0)
              for i, pl in enumerate(_array_of_tables(env, "planes", MAX_PLANES, "environment.planes"))]
    disturbances = [_disturbance(Section(p, d, f"disturbances[{i}]", {"start", "end"}, {"force", "moment"}))
                    for i, d in enumerate(_array_of_tables(top, "disturbances", MAX_DISTURBANCES, "disturbances"))]

    if position is not None and orientation is not None:
        p.take(_reachable_target, model, position, orientation)
    # Stability is judged only on a scenario whose every other part is valid: its bound is
    # meaningless for gains that are themselves refused.
    if not p.lines:
        p.take(check_control_period, dt, gains, impedance, planes)
        if gain is not None:
            p.take(check_cldk_gain, gain, dt, variant, model, x0, "cldk.gain")
    p.check()
    return Scenario(duration, dt, plant, substeps, tuple(x0), position, orientation, move_time,  # type: ignore[arg-type]
                    gains, impedance, min_rcond, policy, damping_factor, variant, gain, integrator,  # type: ignore[arg-type]
                    tuple(planes), tuple(disturbances), output_every, osc_position, osc_rotation,  # type: ignore[arg-type]
                    osc_frequency)


def wrist_branches(x: np.ndarray) -> list[np.ndarray]:
    """The two wrist solutions of one pose (see :func:`tricept.pose.wrist_branches`)."""
    return pose.wrist_branches(x)


def resolve_scenario_path(name: str) -> Path:
    """A path, or the name of a shipped scenario (``push``, ``free``)."""
    path = Path(name)
    if path.exists() or path.suffix:
        return path
    shipped = SHIPPED_SCENARIOS / f"{name}.toml"
    return shipped if shipped.exists() else path


def load_scenario(path: str | Path, model: Model) -> Scenario:
    """Read and validate a scenario file against ``model``. Derives nothing. Raises InputError
    with one line per problem, each naming the file and the key."""
    path = resolve_scenario_path(str(path))
    _, data = read_toml(path, "scenario")
    try:
        return parse_scenario(data, model)
    except ValidationError as exc:
        raise file_problems(path, exc) from None
