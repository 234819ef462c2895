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

Model choice and robustness: ``simulation.plant`` ["approximate"], "exact" (the model the
simulated robot follows) or "mujoco" (the exported MJCF stepped by MuJoCo, the C controller in the
loop, contact by MuJoCo's solver with each plane's stiffness and damping; the MJCF is the exact
model where the model file has the exact leg keys; no
``[target.oscillation]``; docs/mujoco.md, "The MuJoCo plant") and ``controller.model``
["approximate"] or "exact" (the one the controller's inverse dynamics uses), "exact" needing a
model file with the exact leg keys;
``simulation.payload_scale`` [1] the plant's tool and payload (wrist3) mass and inertia over the
model's, which the controller keeps; ``simulation.delay_cycles`` [0] control periods between the
controller's command and the plant (at most 16); ``[sensors]`` ``leg_length_noise`` (m),
``force_noise`` (N), ``moment_noise`` (N m) [0: ideal], standard deviations of white Gaussian
noise on the measured leg lengths and wrench, drawn repeatably from ``seed`` [0].

Sensor faults (docs/harness.md, "Sensor faults and the supervisor"): ``[[faults]]`` tables (at
most 8) with ``channel`` ("q1".."q6", "fx", "fy", "fz", "mux", "muy", "muz"), ``kind``
("dropout", "stuck", "nonfinite", "spike"), ``start`` and ``end`` (s, the window [start, end))
and ``value`` (the spike's offset, m / rad / N / N m; required for a spike, not allowed for the
other kinds), injected into the readings before the measurement supervisor; ``[supervisor]``
``hold_time`` (s) [0.02] the longest a channel may pass on its prediction, and ``wrench``
["degrade"] or "stop": what a wrench channel beyond it does.

Inertial parameters at run time: ``controller.parameters`` ["generated"] or "runtime": the
controller's inverse dynamics from the base parameters ``pi_b`` (``N_inverse_dynamics_param``,
docs/identification.md) instead of the numbers generated into the C; with it,
``[controller.payload]`` ``mass`` (kg), ``com`` [0, 0, 0] (m) and ``inertia`` [zeros] (about its
centre of mass, ``[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]``, kg m^2), both in the wrist3 frame: what the
controller knows the tool carries beyond the model file, added to ``pi_b`` as a run-time
update. The parameter functions are the model file's family, the exact model's where it has
the exact leg keys, so "runtime" needs ``controller.model`` to be that one.

Rotational impedance: ``impedance.orientation`` ["quaternion"], "euler_zyz" or "euler_zyx": the
geometrically consistent form (19) with ``K'_o = 2 E^T(eta, eps) K_o``, or the classical baseline
on the Euler angles ``phi`` of ``R_c^T R_d``, ``M_o phiddot + D_o phidot + K_o phi = T^T(phi) mu_c``,
with ``rot_mass``, ``rot_damping`` and ``rot_stiffness`` the diagonals on ``phi`` (docs/impedance.md).

Loading a scenario derives nothing: the checks against the model (initial state and target
within the limits, tool outside the planes, stable time step and gains) use the numeric
kinematics of :mod:`tricept.model.pose` and the bounds of :mod:`tricept.model.stability`.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from tricept.errors import InputError
from tricept.model import Model, check_within_limits, limit_problems, pose, stability
from tricept.model.loader import _inertia as inertia_value
from tricept.model.loader import _mass as mass_value
from tricept.model.validate import (Problems, Section, ValidationError, choice, fail, file_problems, non_negative,
                                    number, positive, positive_vector, read_toml, vector, whole)

SHIPPED_SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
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
class Fault:
    channel: str  # MONITOR_CHANNELS
    kind: str  # FAULT_KINDS
    start: float
    end: float
    value: float = 0.0  # the spike's offset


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
    target_x: tuple[float, ...] = ()  # the target's closed-form IK, on a wrist branch within the limits
    controller_model: str = "approximate"  # the dynamic model of the controller's inverse dynamics
    payload_scale: float = 1.0  # the plant's wrist3 (tool, payload) mass and inertia over the model's
    noise_leg_length: float = 0.0  # m, std of the measured leg lengths' noise
    noise_force: float = 0.0  # N, std of the measured force's noise
    noise_moment: float = 0.0  # N m, std of the measured moment's noise
    noise_seed: int = 0
    delay_cycles: int = 0  # control periods between the controller's tau and the plant
    controller_parameters: str = "generated"  # "runtime": the inverse dynamics from pi_b (N_inverse_dynamics_param)
    # What the controller knows the tool carries: (mass kg, com m, inertia about it kg m^2), wrist3 frame.
    controller_payload: tuple[float, tuple[float, ...], tuple[float, ...]] | None = None
    orientation: str = "quaternion"  # the rotational impedance's form: ORIENTATION_FORMS
    faults: tuple[Fault, ...] = ()  # sensor faults injected before the measurement supervisor
    supervisor_hold_time: float | None = None  # s; None: th_monitor_default_options' 20 ms
    supervisor_wrench: str = "degrade"  # "stop": a wrench channel beyond its budget stops the run
    source: str = ""  # the file it was read from, for messages


GAIN_KEYS = ("kp_position", "kd_position", "kp_orientation", "kd_orientation")
IMPEDANCE_KEYS = ("mass", "damping", "stiffness", "rot_mass", "rot_damping", "rot_stiffness")
# The rotational impedance's forms (th_orientation_form): the quaternion's (19) and the Euler-angle baselines.
ORIENTATION_FORMS = ("quaternion", "euler_zyz", "euler_zyx")
MAX_PLANES = MAX_DISTURBANCES = MAX_FAULTS = 8
# The measurement supervisor's channels (th_monitor_channel) and the fault kinds (th_fault_kind).
FAULT_CHANNELS = ("q1", "q2", "q3", "q4", "q5", "q6", "fx", "fy", "fz", "mux", "muy", "muz")
FAULT_KINDS = ("dropout", "stuck", "nonfinite", "spike")
# Rows a simulation may write (55 doubles each: 1e6 rows are 440 MB in memory and on disk).
MAX_ROWS = 1_000_000


def _unit_quaternion(value, key: str) -> tuple[float, ...]:
    quat = vector(value, key, 4)
    norm = float(np.linalg.norm(quat))
    if abs(norm - 1) > UNIT_QUAT_TOL:
        raise fail(key, f"not a unit quaternion (norm {norm:.9g}); scalar first (eta, eps_x, eps_y, eps_z)")
    return quat


DYNAMICS_MODELS = ("approximate", "exact")
MAX_DELAY_CYCLES = 16  # TH_MAX_DELAY


def _dynamics_model(value, key: str, model: Model) -> str:
    out = choice(value, key, DYNAMICS_MODELS)
    if out == "exact" and model.legs.exact is None:
        raise fail(key, f"'exact' needs the exact model, and model '{model.name}' has no exact leg keys ([legs] "
                        "cardan_axes, cylinder_com, cylinder_inertia, piston_com, piston_inertia; spec section 4)")
    return out


PLANTS = DYNAMICS_MODELS + ("mujoco",)


def _plant(value, key: str, model: Model) -> str:
    """``simulation.plant``: one of our dynamic models, or "mujoco" where MuJoCo is importable
    (looked up, not imported: tricept.mujoco.plant runs it)."""
    out = choice(value, key, PLANTS)
    if out == "mujoco":
        if importlib.util.find_spec("mujoco") is None:
            raise fail(key, "'mujoco' needs MuJoCo, which is not installed: pip install mujoco "
                            "(tricept is tested with mujoco>=3.7,<4)")
        return out
    return _dynamics_model(out, key, model)


def _rotation_amplitude(value, key: str) -> tuple[float, ...]:
    rot = vector(value, key, 3)
    if np.linalg.norm(rot) >= np.pi / 2:
        raise fail(key, "amplitude must stay below pi/2 rad")
    return rot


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


def _fault(sec: Section) -> Fault | None:
    channel = sec.get("channel", choice, FAULT_CHANNELS)
    kind = sec.get("kind", choice, FAULT_KINDS)
    start, end = sec.get("start", non_negative), sec.get("end", number)
    value = sec.get("value", number)
    if start is not None and end is not None and not start < end:
        sec.problems.add(sec.key, f"start ({start}) must be before end ({end})")
        return None
    if kind == "spike" and value is None and not sec.has("value"):
        sec.problems.add(sec.dotted("value"), "required for kind = \"spike\" (the offset added to the reading)")
        return None
    if kind is not None and kind != "spike" and sec.has("value"):
        sec.problems.add(sec.dotted("value"), f"only a spike has a value, not kind = {kind!r}")
        return None
    if None in (channel, kind, start, end) or (kind == "spike" and value is None):
        return None
    return Fault(channel, kind, start, end, value if value is not None else 0.0)  # type: ignore[arg-type]


def _array_of_tables(top: Section, name: str, limit: int, what: str) -> list:
    raw = top.data.get(name, [])
    if not isinstance(raw, list):
        kind = "a single table" if isinstance(raw, dict) else type(raw).__name__
        top.problems.add(top.dotted(name), f"expected an array of tables, written [[{what}]], got {kind}")
        return []
    if len(raw) > limit:
        top.problems.add(top.dotted(name), f"expected at most {limit} [[{what}]] tables, got {len(raw)}")
        return []
    return raw


def _reachable_target(model: Model, position, orientation) -> np.ndarray:
    """The target must be a pose the robot can take: its closed-form IK inside every limit.
    Returns that IK, on the first wrist branch within the limits."""
    r_target = pose.quat_to_rot(orientation)
    x_target = pose.pose_ik(model.geometry, position, r_target)
    p_check, _ = pose.tool_pose(model.geometry, x_target)
    if not np.all(np.isfinite(x_target)) or np.linalg.norm(p_check - np.array(position)) > 1e-9:
        raise fail("target", "unreachable: no configuration puts the tool at this pose")
    branches = pose.wrist_branches(x_target)
    problems = [limit_problems(model, candidate) for candidate in branches]
    if all(problems):
        raise fail("target", f"unreachable within the limits: {problems[0][0]}")
    return branches[[bool(p) for p in problems].index(False)]


def translation_loop(gains, impedance, plane: Plane | None = None, inverse_inertia=None,
                     substeps: int = 4) -> stability.Loop:
    """The translational control loop of the stability check, free or in contact with ``plane``
    (``inverse_inertia``: the robot's translational task-space inverse inertia there, 1/kg)."""
    kc, dc = np.zeros((3, 3)), np.zeros((3, 3))
    if plane is not None:
        n = np.array(plane.normal)
        kc, dc = plane.stiffness * np.outer(n, n), plane.damping * np.outer(n, n)
    return stability.Loop(np.array(gains["kp_position"]), np.array(gains["kd_position"]),
                          np.array(impedance["mass"]), np.array(impedance["damping"]),
                          np.array(impedance["stiffness"]), kc, dc, inverse_inertia, substeps)


def rotation_loop(gains, impedance, substeps: int = 4) -> stability.Loop:
    """The rotational control loop of the stability check (no contact moments; eps = theta / 2
    halves the inner loop's stiffness)."""
    zero = np.zeros((3, 3))
    return stability.Loop(0.5 * np.array(gains["kp_orientation"]), np.array(gains["kd_orientation"]),
                          np.array(impedance["rot_mass"]), np.array(impedance["rot_damping"]),
                          np.array(impedance["rot_stiffness"]), zero, zero, None, substeps)


def _refuse_period(dt: float, loop: stability.Loop, what: str, key: str) -> None:
    if stability.stable(loop, dt):
        return
    radius = stability.spectral_radius(stability.loop_matrix(loop, dt))
    bound = stability.max_stable_dt(loop)
    if bound == 0:
        raise fail(key, f"the {what} is unstable at every time step (spectral radius {radius:.3g} at dt = {dt:g} s): "
                        "the inner loop's gains are too weak for the impedance or the surface")
    raise fail(key, f"{dt:g} s makes the {what} unstable (spectral radius {radius:.3g}): with these controller "
                    f"gains and impedance it needs dt < {bound:.4g} s")


def check_control_period(dt: float, gains, impedance, substeps: int = 4, key: str = "simulation.dt") -> None:
    """Refuse a control period at which the discrete control loop, out of contact, is unstable,
    naming the bound. (In contact the bound depends on the robot's inertia: see
    :func:`check_contact_period`, which the simulation runs before it starts.)"""
    _refuse_period(dt, translation_loop(gains, impedance, substeps=substeps), "translational control loop", key)
    _refuse_period(dt, rotation_loop(gains, impedance, substeps), "rotational control loop", key)


def check_contact_period(sc: Scenario, inverse_inertias) -> None:
    """Refuse a scenario whose control period is unstable in contact with any of its planes,
    given the robot's translational task-space inverse inertia at the poses where it may touch."""
    for i, plane in enumerate(sc.planes):
        for w in inverse_inertias:
            loop = translation_loop(sc.gains, sc.impedance, plane, w, sc.substeps)
            try:
                _refuse_period(sc.dt, loop, f"translational control loop in contact with environment.planes[{i}]",
                               "simulation.dt")
            except ValidationError as exc:
                raise InputError(*(f"{sc.source}: {line}" if sc.source else line for line in exc.problems)) from None


def check_cldk_gain(gain: float, dt: float, variant: str, model: Model, x0, key: str) -> None:
    """Refuse a CLDK gain whose Euler/Heun error dynamics are unstable at ``x0``."""
    jinv = pose.jac_p_inv(model.geometry, x0) if variant == "transpose" else None
    bound = stability.cldk_gain_bound(dt, jinv)
    if not gain < bound:
        where = " at the initial estimate (K dt lambda_max(J_p^-1 J_p^-T) < 2)" if jinv is not None else \
            " (the error dynamics need K dt < 2)"
        raise fail(key, f"{gain:g} /s is unstable at dt = {dt:g} s for the {variant} variant{where}: "
                        f"it needs K < {bound:.4g} /s")


def parse_scenario(data: dict, model: Model) -> Scenario:
    """Validate a parsed scenario against ``model``; raises ValidationError with one line per
    problem found."""
    p = Problems()
    top = Section(p, data, "", {"simulation", "target", "controller", "impedance"},
                  {"initial", "environment", "disturbances", "cldk", "sensors", "faults", "supervisor"})
    if not isinstance(data, dict):
        p.check()
    sim = top.section("simulation", {"duration", "dt"}, {"plant", "substeps", "output_every", "payload_scale",
                                                         "delay_cycles"})
    duration, dt = sim.get("duration", positive), sim.get("dt", positive)
    if duration is not None and dt is not None:
        if dt > duration:
            p.add("simulation.dt", f"time step {dt} s is longer than the simulation ({duration} s)")
        elif duration / dt > 2e7:
            p.add("simulation.duration", f"{duration / dt:.3g} control steps: more than 2e7")
    plant = sim.get("plant", _plant, model, default="approximate")
    payload_scale = sim.get("payload_scale", positive, default=1.0)
    delay_cycles = sim.get("delay_cycles", whole, 0, MAX_DELAY_CYCLES, default=0)
    sens = top.section("sensors", set(), {"leg_length_noise", "force_noise", "moment_noise", "seed"})
    noise = tuple(sens.get(k, non_negative, default=0.0) for k in ("leg_length_noise", "force_noise", "moment_noise"))
    seed = sens.get("seed", whole, 0, 2 ** 32 - 1, default=0)
    substeps = sim.get("substeps", whole, 1, 1000, default=4)
    output_every = sim.get("output_every", whole, 1, default=1)

    init = top.section("initial", set(), {"x"})
    x0 = init.get("x", vector, 6, default=tuple(model.home))
    if x0 is not None:
        x0 = p.take(check_within_limits, model, x0, "initial.x")

    tgt = top.section("target", {"position", "orientation", "move_time"}, {"oscillation"})
    position, orientation = tgt.get("position", vector, 3), tgt.get("orientation", _unit_quaternion)
    move_time = tgt.get("move_time", positive)
    osc = tgt.section("oscillation", set(), {"position", "rotation", "frequency"})
    osc_position = osc.get("position", vector, 3, default=(0.0, 0.0, 0.0))
    osc_rotation = osc.get("rotation", _rotation_amplitude, default=(0.0, 0.0, 0.0))
    osc_frequency = osc.get("frequency", non_negative, default=0.0)
    if plant == "mujoco" and (any(osc_position or ()) or any(osc_rotation or ())):
        p.add("target.oscillation", "not supported with simulation.plant = \"mujoco\" (the harness composes the "
                                    "oscillation inside th_sim_run only)")

    ctl = top.section("controller", set(GAIN_KEYS), {"min_rcond", "singular_policy", "damping_factor", "model",
                                                      "parameters", "payload"})
    controller_model = ctl.get("model", _dynamics_model, model, default="approximate")
    parameters = ctl.get("parameters", choice, ("generated", "runtime"), default="generated")
    family = "approximate" if model.legs.exact is None else "exact"
    if parameters == "runtime" and controller_model is not None and controller_model != family:
        p.add("controller.parameters", f"'runtime' uses the model's parameter functions, which are the {family} "
                                       f"model's (model '{model.name}' {'has no' if family == 'approximate' else 'has the'} "
                                       f"exact leg keys): set controller.model = \"{family}\"")
    payload = None
    if ctl.has("payload"):
        pay = ctl.section("payload", {"mass"}, {"com", "inertia"})
        mass, com = pay.get("mass", mass_value), pay.get("com", vector, 3, default=(0.0, 0.0, 0.0))
        inertia = pay.get("inertia", inertia_value, default=(0.0,) * 6)
        if parameters != "runtime":
            p.add("controller.payload", "needs controller.parameters = \"runtime\" (the generated numbers cannot "
                                        "change at run time)")
        elif None not in (mass, com, inertia):
            payload = (mass, tuple(com), tuple(inertia))
    gains = {k: ctl.get(k, positive_vector, 3) for k in GAIN_KEYS}
    min_rcond = ctl.get("min_rcond", number, default=1e-4)
    if min_rcond is not None and not 0 <= min_rcond < 1:
        p.add("controller.min_rcond", f"must be in [0, 1), got {min_rcond}")
    policy = ctl.get("singular_policy", choice, ("damped", "refuse"), default="damped")
    damping_factor = ctl.get("damping_factor", positive, default=0.05)

    imp = top.section("impedance", set(IMPEDANCE_KEYS), {"orientation"})
    impedance = {k: imp.get(k, positive_vector, 3) for k in IMPEDANCE_KEYS}
    rot_form = imp.get("orientation", choice, ORIENTATION_FORMS, default="quaternion")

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

    faults = [_fault(Section(p, f, f"faults[{i}]", {"channel", "kind", "start", "end"}, {"value"}))
              for i, f in enumerate(_array_of_tables(top, "faults", MAX_FAULTS, "faults"))]
    sup = top.section("supervisor", set(), {"hold_time", "wrench"})
    hold_time = sup.get("hold_time", positive)
    wrench = sup.get("wrench", choice, ("degrade", "stop"), default="degrade")
    if hold_time is not None and dt is not None and not hold_time >= dt:
        p.add("supervisor.hold_time", f"{hold_time:g} s is shorter than one control period (simulation.dt = {dt:g} s)")

    x_target = None
    if position is not None and orientation is not None:
        x_target = p.take(_reachable_target, model, position, orientation)
    if duration is not None and dt is not None and output_every is not None:
        rows = int(duration / dt + 0.5) // output_every + 1
        if rows > MAX_ROWS:
            p.add("simulation.output_every", f"{rows} output rows of {duration:g} s at dt = {dt:g} s: more than "
                                             f"{MAX_ROWS}; write every n-th cycle with output_every >= "
                                             f"{-(-rows // MAX_ROWS) * output_every}")
    # Each stability bound is judged as soon as its own inputs are valid: a bound computed from
    # gains that are themselves refused would mean nothing.
    dt_ok = dt is not None and (duration is None or dt <= duration)
    if dt_ok and substeps is not None and None not in gains.values() and None not in impedance.values():
        p.take(check_control_period, dt, gains, impedance, substeps)
    if gain is not None and dt_ok and variant is not None and x0 is not None:
        p.take(check_cldk_gain, gain, dt, variant, model, x0, "cldk.gain")
    p.check()
    return Scenario(duration, dt, plant, substeps, tuple(x0), position, orientation, move_time,  # type: ignore[arg-type]
                    gains, impedance, min_rcond, policy, damping_factor, variant, gain, integrator,  # type: ignore[arg-type]
                    tuple(planes), tuple(disturbances), output_every, osc_position, osc_rotation,  # type: ignore[arg-type]
                    osc_frequency, tuple(x_target), controller_model=controller_model,  # type: ignore[arg-type]
                    payload_scale=payload_scale, noise_leg_length=noise[0], noise_force=noise[1],  # type: ignore[arg-type]
                    noise_moment=noise[2], noise_seed=seed, delay_cycles=delay_cycles,  # type: ignore[arg-type]
                    controller_parameters=parameters, controller_payload=payload,  # type: ignore[arg-type]
                    orientation=rot_form, faults=tuple(faults), supervisor_hold_time=hold_time,  # type: ignore[arg-type]
                    supervisor_wrench=wrench)  # type: ignore[arg-type]


def resolve_scenario_path(name: str) -> Path:
    """A path, or the name of a shipped scenario (a file of tricept/scenarios: ``push``, ``free``,
    ``moment``, ``tilted``)."""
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
        return replace(parse_scenario(data, model), source=str(path))
    except ValidationError as exc:
        raise file_problems(path, exc) from None
