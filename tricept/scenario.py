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
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from derive.functions import build_named
from tricept.errors import InputError
from tricept.model import Model, check_within_limits as _within_limits
from tricept.validate import (ValidationError, choice, fail, number, positive, positive_vector, read_toml, table,
                              vector)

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


def parse_scenario(data: dict, model: Model) -> Scenario:
    """Validate a parsed scenario against ``model``; raises ValidationError naming the key."""
    table(data, "", {"simulation", "target", "controller", "impedance"},
          {"initial", "environment", "disturbances", "cldk"})
    sim = table(data["simulation"], "simulation", {"duration", "dt"}, {"plant", "substeps", "output_every"})
    duration = positive(sim["duration"], "simulation.duration")
    dt = positive(sim["dt"], "simulation.dt")
    if dt > duration:
        raise fail("simulation.dt", f"time step {dt} s is longer than the simulation ({duration} s)")
    if duration / dt > 2e7:
        raise fail("simulation.duration", f"{duration / dt:.3g} control steps: more than 2e7")
    plant = choice(sim.get("plant", "approximate"), "simulation.plant", ("approximate",))
    substeps = sim.get("substeps", 4)
    if isinstance(substeps, bool) or not isinstance(substeps, int) or not 1 <= substeps <= 1000:
        raise fail("simulation.substeps", f"expected a whole number from 1 to 1000, got {substeps!r}")

    output_every = sim.get("output_every", 1)
    if isinstance(output_every, bool) or not isinstance(output_every, int) or not output_every >= 1:
        raise fail("simulation.output_every", f"expected a whole number >= 1, got {output_every!r}")

    init = table(data.get("initial", {}), "initial", set(), {"x"})
    x0 = np.array(vector(init["x"], "initial.x", 6)) if "x" in init else np.array(model.home)
    _within_limits(model, x0, "initial.x")

    tgt = table(data["target"], "target", {"position", "orientation", "move_time"}, {"oscillation"})
    position = vector(tgt["position"], "target.position", 3)
    orientation = _unit_quaternion(tgt["orientation"], "target.orientation")
    move_time = positive(tgt["move_time"], "target.move_time")
    osc = table(tgt.get("oscillation", {}), "target.oscillation", set(), {"position", "rotation", "frequency"})
    osc_position = vector(osc.get("position", [0.0, 0.0, 0.0]), "target.oscillation.position", 3)
    osc_rotation = vector(osc.get("rotation", [0.0, 0.0, 0.0]), "target.oscillation.rotation", 3)
    osc_frequency = number(osc.get("frequency", 0.0), "target.oscillation.frequency")
    if osc_frequency < 0:
        raise fail("target.oscillation.frequency", f"must be non-negative, got {osc_frequency}")
    if np.linalg.norm(osc_rotation) >= np.pi / 2:
        raise fail("target.oscillation.rotation", "amplitude must stay below pi/2 rad")

    ctl = table(data["controller"], "controller", set(GAIN_KEYS), {"min_rcond", "singular_policy", "damping_factor"})
    gains = {k: positive_vector(ctl[k], f"controller.{k}", 3) for k in GAIN_KEYS}
    min_rcond = number(ctl.get("min_rcond", 1e-4), "controller.min_rcond")
    if not 0 <= min_rcond < 1:
        raise fail("controller.min_rcond", f"must be in [0, 1), got {min_rcond}")
    policy = choice(ctl.get("singular_policy", "damped"), "controller.singular_policy", ("damped", "refuse"))
    damping_factor = positive(ctl.get("damping_factor", 0.05), "controller.damping_factor")

    imp = table(data["impedance"], "impedance", set(IMPEDANCE_KEYS))
    impedance = {k: positive_vector(imp[k], f"impedance.{k}", 3) for k in IMPEDANCE_KEYS}

    cl = table(data.get("cldk", {}), "cldk", set(), {"variant", "gain", "integrator"})
    variant = choice(cl.get("variant", "inverse"), "cldk.variant", ("inverse", "transpose"))
    gain = positive(cl["gain"], "cldk.gain") if "gain" in cl else None
    integrator = choice(cl.get("integrator", "euler"), "cldk.integrator", ("euler", "heun"))

    fk = build_named(model, "fk", "ik_pose")
    p0 = np.array(fk["fk"](x0)[0]).ravel()

    env = table(data.get("environment", {}), "environment", set(), {"planes"})
    planes_raw = env.get("planes", [])
    if not isinstance(planes_raw, list) or len(planes_raw) > MAX_PLANES:
        raise fail("environment.planes", f"expected at most {MAX_PLANES} [[environment.planes]] tables")
    planes = []
    for i, pl in enumerate(planes_raw):
        key = f"environment.planes[{i}]"
        table(pl, key, {"point", "normal", "stiffness", "damping"})
        point = vector(pl["point"], f"{key}.point", 3)
        normal = np.array(vector(pl["normal"], f"{key}.normal", 3))
        if not np.linalg.norm(normal) > 1e-12:
            raise fail(f"{key}.normal", "must be a nonzero vector (it points into free space)")
        normal = normal / np.linalg.norm(normal)
        stiffness = positive(pl["stiffness"], f"{key}.stiffness")
        damping = number(pl["damping"], f"{key}.damping")
        if damping < 0:
            raise fail(f"{key}.damping", f"must be non-negative, got {damping}")
        if np.dot(p0 - np.array(point), normal) < 0:
            raise fail(key, f"the tool starts inside this plane ({-np.dot(p0 - np.array(point), normal):.4g} m deep)")
        planes.append(Plane(point, tuple(normal), stiffness, damping))  # type: ignore[arg-type]

    dist_raw = data.get("disturbances", [])
    if not isinstance(dist_raw, list) or len(dist_raw) > MAX_DISTURBANCES:
        raise fail("disturbances", f"expected at most {MAX_DISTURBANCES} [[disturbances]] tables")
    disturbances = []
    for i, d in enumerate(dist_raw):
        key = f"disturbances[{i}]"
        table(d, key, {"start", "end"}, {"force", "moment"})
        start, end = number(d["start"], f"{key}.start"), number(d["end"], f"{key}.end")
        if not start < end:
            raise fail(key, f"start ({start}) must be before end ({end})")
        force = vector(d.get("force", [0.0, 0.0, 0.0]), f"{key}.force", 3)
        moment = vector(d.get("moment", [0.0, 0.0, 0.0]), f"{key}.moment", 3)
        disturbances.append(Disturbance(start, end, force, moment))  # type: ignore[arg-type]

    # The target must be a pose the robot can take: its closed-form IK inside every limit.
    r_target = _quat_to_rot(np.array(orientation))
    x_target = np.array(fk["ik_pose"](np.array(position), r_target)[0]).ravel()
    p_check = np.array(fk["fk"](x_target)[0]).ravel()
    if not np.all(np.isfinite(x_target)) or np.linalg.norm(p_check - np.array(position)) > 1e-9:
        raise fail("target", "unreachable: no configuration puts the tool at this pose")
    problems = []
    for candidate in wrist_branches(x_target):
        try:
            _within_limits(model, candidate, "target")
            break
        except ValidationError as exc:
            problems.append(str(exc).split(": ", 1)[1])
    else:
        raise fail("target", f"unreachable within the limits: {problems[0]}")

    return Scenario(duration, dt, plant, substeps, tuple(x0), position, orientation, move_time,  # type: ignore[arg-type]
                    gains, impedance, min_rcond, policy, damping_factor, variant, gain, integrator,
                    tuple(planes), tuple(disturbances), output_every, osc_position, osc_rotation,  # type: ignore[arg-type]
                    osc_frequency)


def _wrap(angle: float) -> float:
    return float((angle + np.pi) % (2 * np.pi) - np.pi)


def wrist_branches(x: np.ndarray) -> list[np.ndarray]:
    """The two wrist solutions of one pose: the IK's (q5 >= 0) and (q4 + pi, -q5, q6 + pi)."""
    other = np.array(x, dtype=float)
    other[3], other[4], other[5] = _wrap(x[3] + np.pi), -x[4], _wrap(x[5] + np.pi)
    return [np.array(x, dtype=float), other]


def _quat_to_rot(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def resolve_scenario_path(name: str) -> Path:
    """A path, or the name of a shipped scenario (``push``, ``free``)."""
    path = Path(name)
    if path.exists() or path.suffix:
        return path
    shipped = SHIPPED_SCENARIOS / f"{name}.toml"
    return shipped if shipped.exists() else path


def load_scenario(path: str | Path, model: Model) -> Scenario:
    path = resolve_scenario_path(str(path))
    _, data = read_toml(path, "scenario")
    try:
        return parse_scenario(data, model)
    except ValidationError as exc:
        raise InputError(f"{path}: {exc}") from None
