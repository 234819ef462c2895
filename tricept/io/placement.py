"""Where the demo's tasks go: margins from the limits and the singular sets, and the start pose.

``tricept demo`` runs its CLDK trajectory and its push task about a start pose. The start pose,
every pose of the push task's path (tool and wrist as the controller's straight-line, shorter-
rotation path takes them, on the wrist branch the robot stays on) and the pose where the
surface stops the tool keep these margins:

- ``LIMIT_MARGIN``: this fraction of every limited range kept clear of both its ends (r, each leg
  length, each wrist angle; a passive joint's swing limit is shrunk by the same fraction).
  Judged by :func:`tricept.model.limit_problems` on the model with its limits shrunk, so every
  limit the model knows takes part.
- ``WRIST_MIN_SIN``: ``|sin q5|`` at least this; the wrist's singular set is ``sin q5 = 0``.
- ``PARALLEL_MIN_RCOND``: ``rcond(J_p^-1)`` at least this (1-norm, SI units); the parallel
  singular set is where ``J_p^-1`` loses rank.
- ``TASK_MIN_RCOND``: ``rcond(J_e)`` of the dimensionless J_e (``pose.task_rcond``) at least
  this, ten times the controller's default damping threshold (``controller.min_rcond`` = 1e-4), so the controller never damps on the task.
- ``CARDAN_MIN_DEG``: with the exact leg keys, every leg axis at least this far (degrees) from
  its Cardan axis ``+-c_i``, three times the harness's run-time singular threshold (5 deg).

The start pose is the model's home where that keeps the margins and the task fits about it;
otherwise the nearest of a deterministic set of nearby poses (q5 moved off the singular set,
then r, alpha and beta stepped), and the demo says so. Nothing here derives or writes files.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass

import numpy as np

from tricept.errors import InputError
from tricept.io.scenario import SHIPPED_SCENARIOS, Scenario, parse_scenario
from tricept.model import DEFAULT_HOME_Q5, Limits, Model, cardan_angles_deg, limit_problems, pose
from tricept.model.validate import ValidationError, read_toml

LIMIT_MARGIN = 0.05
WRIST_MIN_SIN = 0.2
PARALLEL_MIN_RCOND = 1e-2
TASK_MIN_RCOND = 1e-3
CARDAN_MIN_DEG = 15.0
# Poses checked along the push task's path (uniform in the path parameter s), and from the
# target to where the surface stops the tool.
PATH_SAMPLES = 41
REST_SAMPLES = 6
# The start-pose search: q5 candidates (rad, tried nearest the home's q5 first), r steps as
# fractions of the radial stroke, and alpha/beta steps (rad).
START_Q5 = (DEFAULT_HOME_Q5, -DEFAULT_HOME_Q5, 1.0, -1.0, math.pi - DEFAULT_HOME_Q5, DEFAULT_HOME_Q5 - math.pi)
START_R_STEPS = (0.0, 0.1, -0.1, 0.2, -0.2, 0.3, -0.3, 0.4, -0.4)
START_ANGLE_STEPS = (0.0, 0.05, -0.05, 0.1, -0.1, 0.2, -0.2)


def shrunk_limits(limits: Limits, fraction: float) -> Limits:
    """``limits`` with every range shrunk by ``fraction`` of its width at both ends, and every
    single-number limit (a passive joint's largest swing) by ``fraction`` of its value. Works on
    every field of :class:`tricept.model.Limits`, whatever limits it holds."""
    def shrink(value):
        if value is None:
            return None
        if isinstance(value, (int, float)):
            return value * (1 - fraction)
        if len(value) == 2 and all(isinstance(v, (int, float)) for v in value):
            pad = fraction * (value[1] - value[0])
            return (value[0] + pad, value[1] - pad)
        return tuple(shrink(v) for v in value)

    return dataclasses.replace(limits, **{f.name: shrink(getattr(limits, f.name)) for f in dataclasses.fields(limits)})


def margin_problems(model: Model, x, fraction: float = LIMIT_MARGIN) -> list[str]:
    """One line for each margin that ``x`` breaks: the model's limits shrunk by ``fraction``
    (:func:`shrunk_limits`), ``WRIST_MIN_SIN``, ``PARALLEL_MIN_RCOND`` and ``TASK_MIN_RCOND``."""
    inner = dataclasses.replace(model, limits=shrunk_limits(model.limits, fraction))
    out = [f"{line} (the demo keeps {fraction:.0%} of each range clear)" for line in limit_problems(inner, x)]
    sin5 = abs(math.sin(x[4]))
    if sin5 < WRIST_MIN_SIN:
        out.append(f"|sin q5| = {sin5:.3g} below WRIST_MIN_SIN = {WRIST_MIN_SIN:g} (q5 = {x[4]:.4g} rad: "
                   "near the wrist's singular set sin q5 = 0)")
    rc_p = pose.rcond(pose.jac_p_inv(model.geometry, x[:3]))
    if not rc_p >= PARALLEL_MIN_RCOND:
        out.append(f"rcond(J_p^-1) = {rc_p:.3g} below PARALLEL_MIN_RCOND = {PARALLEL_MIN_RCOND:g} (x_p = "
                   f"({x[0]:.4g}, {x[1]:.4g}, {x[2]:.4g}): near the parallel singular set)")
    rc_e = pose.task_rcond(model, x)
    if not rc_e >= TASK_MIN_RCOND:
        out.append(f"rcond(J_e) = {rc_e:.3g} (dimensionless, as the controller's) below TASK_MIN_RCOND = "
                   f"{TASK_MIN_RCOND:g}")
    if model.legs.exact is not None:
        angles = cardan_angles_deg(model.geometry, model.legs.exact, x[:3])
        i = int(np.argmin(angles))
        if not angles[i] >= CARDAN_MIN_DEG:
            out.append(f"leg {i + 1}'s axis {angles[i]:.3g} deg from +-c_{i + 1} (legs.cardan_axes[{i}]), below "
                       f"CARDAN_MIN_DEG = {CARDAN_MIN_DEG:g}: near the Cardan joint's singular set")
    return out


def _quat_conj(q: np.ndarray) -> np.ndarray:
    return np.array([q[0], -q[1], -q[2], -q[3]])


def _nearest_configuration(candidate: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """Of the two wrist branches of ``candidate``, with q4 and q6 shifted by whole turns, the
    one nearest ``previous``: where a continuous motion through that pose goes."""
    best = None
    for branch in pose.wrist_branches(candidate):
        for i in (3, 5):
            branch[i] += 2 * math.pi * round((previous[i] - branch[i]) / (2 * math.pi))
        if best is None or np.abs(branch - previous).max() < np.abs(best - previous).max():
            best = branch
    return best


def path_configurations(model: Model, x0, target_position, target_orientation, rest_position=None) -> np.ndarray:
    """The configurations the robot passes through from ``x0`` along the harness's desired path
    (th_path_eval: a straight line to ``target_position`` and the shorter rotation to
    ``target_orientation``), continuous from ``x0``'s wrist branch; then, if given, along the
    straight line from the target to ``rest_position`` (where a surface stops the tool), at the
    target's orientation. Rows: PATH_SAMPLES (+ REST_SAMPLES) configurations x."""
    geom = model.geometry
    x0 = np.asarray(x0, float)
    p0, r0 = pose.tool_pose(geom, x0)
    q0 = pose.rot_to_quat(r0)
    p1 = np.asarray(target_position, float)
    rel = pose.quat_mul(_quat_conj(q0), np.asarray(target_orientation, float) / np.linalg.norm(target_orientation))
    rel = -rel if rel[0] < 0 else rel
    n = float(np.linalg.norm(rel[1:]))
    theta, axis = 2 * math.atan2(n, rel[0]), (rel[1:] / n if n > 0 else np.zeros(3))
    poses = []
    for s in np.linspace(0.0, 1.0, PATH_SAMPLES):
        half = np.concatenate([[math.cos(0.5 * s * theta)], math.sin(0.5 * s * theta) * axis])
        poses.append((p0 + s * (p1 - p0), pose.quat_to_rot(pose.quat_mul(q0, half))))
    if rest_position is not None:
        r1 = poses[-1][1]
        for s in np.linspace(0.0, 1.0, REST_SAMPLES)[1:]:
            poses.append((p1 + s * (np.asarray(rest_position, float) - p1), r1))
    out, previous = [], x0
    for k, (p, r) in enumerate(poses):
        x = x0 if k == 0 else _nearest_configuration(pose.pose_ik(geom, p, r), previous)
        out.append(x)
        previous = x
    return np.array(out)


def path_problems(model: Model, xs: np.ndarray) -> list[str]:
    """The margins (:func:`margin_problems`) that the first offending configuration of ``xs``
    breaks, with its index; or a line if the IK left the path (an unreachable pose)."""
    for k, x in enumerate(xs):
        if not np.all(np.isfinite(x)):
            return [f"path pose {k}: no configuration reaches it"]
        problems = margin_problems(model, x)
        if problems:
            return [f"path pose {k} of {len(xs)} (x = {fmt(x)}): {problems[0]}"]
    for k in range(1, len(xs)):
        step = np.abs(xs[k] - xs[k - 1]).max()
        if step > 0.5:
            return [f"path pose {k}: the configuration jumps by {step:.3g} (a branch change)"]
    return []


def fmt(x) -> str:
    """A configuration, 4 significant digits each."""
    return "(" + ", ".join(f"{v:.4g}" for v in x) + ")"


def start_candidates(model: Model) -> list[np.ndarray]:
    """Start poses to try, in order: the home, then poses near it (q5 off the wrist's singular
    set, r and alpha/beta stepped, q4, q6 and r clipped into the margins), nearest first.
    Deterministic: the same model gives the same list."""
    home = np.array(model.home, dtype=float)
    inner = shrunk_limits(model.limits, LIMIT_MARGIN)
    stroke = model.limits.radial_length[1] - model.limits.radial_length[0]
    q5_lo, q5_hi = inner.wrist[1]
    # Nearest the home's q5 first; of two equally near, the one on the home's side (positive at 0).
    side = 1.0 if home[4] >= 0 else -1.0
    q5s = [home[4]] + sorted((q for q in START_Q5 if q5_lo <= q <= q5_hi),
                             key=lambda q: (round(abs(q - home[4]), 12), -side * q))
    base = home.copy()
    for i in (3, 5):
        base[i] = min(max(base[i], inner.wrist[i - 3][0]), inner.wrist[i - 3][1])
    out = [home]
    seen = {tuple(home)}
    cands = []
    for q5, dr, da, db in itertools.product(q5s, START_R_STEPS, START_ANGLE_STEPS, START_ANGLE_STEPS):
        x = base.copy()
        x[0], x[1], x[4] = home[0] + da, home[1] + db, q5
        x[2] = min(max(home[2] + dr * stroke, inner.radial_length[0]), inner.radial_length[1])
        cost = abs(q5 - home[4]) + abs(dr) * 2 + abs(da) + abs(db)
        cands.append((round(cost, 12), len(cands), tuple(x)))
    for _, _, x in sorted(cands):
        if x not in seen:
            seen.add(x)
            out.append(np.array(x))
    return out


# ------------------------------------------------------------- the demo's push task

# The interaction task, as fractions of the radial stroke: the surface this far ahead of the
# tool along the radial direction, the target this far beyond the surface.
GAP, DEPTH, LATERAL = 0.08, 0.1, 0.06
TURN = 0.2  # rad, about the radial direction
# Task sizes tried from one start (halving each time), and start poses tried before giving up.
TASK_SHRINKS = 8
MAX_TASK_STARTS = 40
PUSH_TEMPLATE = SHIPPED_SCENARIOS / "push.toml"



def _quat_about(axis: np.ndarray, angle: float) -> np.ndarray:
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis / np.linalg.norm(axis)])


def _lateral(direction: np.ndarray) -> np.ndarray:
    side = np.cross(direction, [1.0, 0.0, 0.0])
    if np.linalg.norm(side) < 0.3:
        side = np.cross(direction, [0.0, 1.0, 0.0])
    return side / np.linalg.norm(side)


@dataclass(frozen=True)
class Placement:
    """Where the demo runs: ``start`` (x, rad and m) is where the CLDK trajectory is centred and
    the push task starts; ``scenario`` the push task; ``note`` empty when ``start`` is the model's
    home, else why the demo starts elsewhere."""

    start: tuple[float, ...]
    scenario: Scenario
    note: str = ""


def _push_from(model: Model, start: np.ndarray, template: dict) -> tuple[Scenario | None, str]:
    """The push task from ``start`` (see :func:`push_scenario`), or None and why it does not fit."""
    p0, r0 = pose.tool_pose(model.geometry, start)
    q0 = pose.rot_to_quat(r0)
    stroke = model.limits.radial_length[1] - model.limits.radial_length[0]
    radial = pose.platform_rotation(start[:3])[:, 2]
    last = "no candidate"
    for sign in (1.0, -1.0):
        direction = sign * radial
        for k in range(TASK_SHRINKS):
            scale = stroke * 0.5 ** k
            surface = p0 + GAP * scale * direction
            target = surface + DEPTH * scale * direction + LATERAL * scale * _lateral(direction)
            quat = pose.quat_mul(_quat_about(direction, TURN * 0.5 ** k), q0)
            # Where the surface stops the tool: the target, pushed back onto the plane.
            rest = target + float(np.dot(surface - target, -direction)) * -direction
            problems = path_problems(model, path_configurations(model, start, target, quat, rest))
            if problems:
                last = problems[0]
                continue
            data = dict(template)
            data["initial"] = {"x": [float(v) for v in start]}
            data["target"] = {**template["target"], "position": target.tolist(), "orientation": quat.tolist()}
            data["environment"] = {"planes": [{**template["environment"]["planes"][0], "point": surface.tolist(),
                                               "normal": (-direction).tolist()}]}
            try:
                return parse_scenario(data, model), ""
            except ValidationError as exc:
                last = exc.problems[0]
    return None, last


def place_demo(model: Model) -> Placement:
    """The demo's start pose and push task for ``model``, keeping the margins of
    this module's margins at the start, along the task's path and where the surface stops the
    tool. The start is the home if it keeps them and the task fits about it; otherwise the first
    of :func:`start_candidates` that does. Deterministic; derives nothing.
    Raises InputError saying why if no start pose within MAX_TASK_STARTS leaves room for the task."""
    _, template = read_toml(PUSH_TEMPLATE, "scenario")
    home = np.array(model.home, dtype=float)
    home_problems = margin_problems(model, home)
    why, tried, candidates, last_problem = "", 0, start_candidates(model), ""
    for x in candidates:
        problems = margin_problems(model, x)
        if problems:
            last_problem = problems[0]
            continue
        scenario, why_not = _push_from(model, x, template)
        if scenario is not None:
            note = ""
            if tuple(x) != tuple(home):
                reason = home_problems[0] if home_problems else f"the push task does not fit about it: {why}"
                note = (f"the home pose {fmt(home)} cannot start the demo: {reason}; starting from the "
                        f"nearby pose {fmt(x)} instead")
            return Placement(tuple(float(v) for v in x), scenario, note)
        why = why or why_not
        tried += 1
        if tried >= MAX_TASK_STARTS:
            break
    head = f"model '{model.name}': no room for the demo's push task (its margins: README, tricept/io/py)"
    if not tried:
        raise InputError(f"{head}: the home pose {fmt(home)} breaks a margin ({home_problems[0]}), and so "
                         f"does each of the {len(candidates) - 1} start poses tried near it (the last: {last_problem})")
    raise InputError(f"{head}: from each of {tried} start poses that keep the margins the task's path breaks one "
                     f"(the first: {why})")


def push_scenario(model: Model) -> Scenario:
    """The shipped push task (gains, impedance, surface stiffness, timing) placed for ``model``:
    from the demo's start pose (the home pose unless that is singular or leaves no room, see
    :func:`place_demo`) the tool moves along the radial direction, a little sideways and turning
    about that direction, onto a plane across its path; the target lies beyond the plane.

    Distances scale with the model's radial stroke; they shrink (by half at a time) until the
    start, the path and the rest pose keep the margins of this module's margins, and the task
    is tried retracting if extending cannot work."""
    return place_demo(model).scenario
