"""Robot model: typed dataclasses and the validating TOML loader.

Conventions (see docs/spec.md, section 2): SI units and radians; the base frame O-xyz has its
origin where the radial link's two rotation axes meet, z towards the mobile platform.
``a_i`` are Cardan centres in the base frame, ``b_i`` spherical-joint centres in the platform
frame. Inertia tensors are about the body's centre of mass, in the body frame, written
``[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]``.

Every rule of the spec's section 4 is checked here; a file that breaks any raises
:class:`ModelError` with one line per problem, each naming the file and the key. This module is
the bottom layer: it imports nothing from derive/, codegen/ or the application, and writes no
files.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tricept.errors import ModelError
from tricept.model import pose
from tricept.model.exact import exact
from tricept.model.validate import (Problems, Section, ValidationError, fail, file_problems, interval, items, number,
                                    read_toml, vector)

BODY_NAMES: tuple[str, ...] = ("gimbal", "sleeve", "platform", "wrist1", "wrist2", "wrist3")
# The optional passive-joint limits of [limits] (spec section 4), rad.
PASSIVE_LIMIT_KEYS = ("cardan", "spherical")
# The exact model's leg keys (spec sections 3b and 4): all together or none.
EXACT_LEG_KEYS = ("cardan_axes", "cylinder_com", "cylinder_inertia", "piston_com", "piston_inertia")
# A Cardan axis must be a unit vector to this tolerance; it is never normalised silently.
CARDAN_UNIT_TOL = 1e-9
# The home pose must keep every leg axis this far from its Cardan singular set u_i = +-c_i.
CARDAN_HOME_MARGIN_DEG = 30.0
# At run time the harness treats a leg axis this close to +-c_i as singular (TH_CARDAN_MIN_SIN).
CARDAN_SINGULAR_DEG = 5.0
# q5 of the default home pose (rad): off the wrist's singular set sin(q5) = 0 (spec section 4).
DEFAULT_HOME_Q5 = 0.5
# The optional [calibration] table's keys (spec section 4): joint zero offsets, m and rad.
CALIBRATION_KEYS = ("leg_length_offsets", "wrist_angle_offsets")
NAME_PATTERN = re.compile(r"[a-z][a-z0-9_]{0,30}")
SHIPPED_MODEL = Path(__file__).resolve().parent.parent / "models" / "tricept.toml"

Vec3 = tuple[float, float, float]
Interval = tuple[float, float]


@dataclass(frozen=True)
class Body:
    """A rigid body: mass (kg), centre of mass (m, body frame), inertia about the CoM (kg m^2)."""

    mass: float
    com: Vec3
    inertia: tuple[float, float, float, float, float, float]

    def inertia_matrix(self) -> np.ndarray:
        """The 3x3 inertia tensor about the centre of mass, in the body frame."""
        ixx, iyy, izz, ixy, ixz, iyz = self.inertia
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


@dataclass(frozen=True)
class Geometry:
    base_joints: tuple[Vec3, Vec3, Vec3]  # a_i, base frame, m
    platform_joints: tuple[Vec3, Vec3, Vec3]  # b_i, platform frame, m
    wrist_offset: float  # d_w, m
    tool_offset: float  # d_e, m


@dataclass(frozen=True)
class Limits:
    """Joint limits (spec section 4). ``cardan`` and ``spherical`` (rad, in (0, pi], None: no
    limit) bound the passive joints' swings from the home pose: the angle of each leg axis
    ``u_i`` from its home direction in the base frame (the Cardan joint), and of ``R_p^T u_i``
    from its home value (the spherical joint); see :func:`tricept.model.pose.passive_angles`."""

    leg_length: Interval  # q_i, m
    radial_length: Interval  # r, m
    wrist: tuple[Interval, Interval, Interval]  # q4, q5, q6, rad
    cardan: float | None = None  # rad, largest swing of u_i from home, base frame
    spherical: float | None = None  # rad, largest swing of R_p^T u_i from home, platform frame


@dataclass(frozen=True)
class ExactLegs:
    """The legs' own bodies for the exact model (spec section 3b), the same for the three legs.

    Inertias are about each body's centre of mass in the leg frame ``z_l = u_i``,
    ``y_l = c_i x u_i / |c_i x u_i|``, ``x_l = y_l x z_l``, written ``[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]``.
    """

    cardan_axes: tuple[Vec3, Vec3, Vec3]  # c_i, base frame, unit
    cylinder_com: float  # m, along u_i from a_i
    cylinder_inertia: tuple[float, float, float, float, float, float]  # kg m^2
    piston_com: float  # m, along u_i from the spherical joint centre (negative: towards the base)
    piston_inertia: tuple[float, float, float, float, float, float]  # kg m^2

    def cylinder_inertia_matrix(self) -> np.ndarray:
        return Body(0.0, (0.0, 0.0, 0.0), self.cylinder_inertia).inertia_matrix()

    def piston_inertia_matrix(self) -> np.ndarray:
        return Body(0.0, (0.0, 0.0, 0.0), self.piston_inertia).inertia_matrix()


@dataclass(frozen=True)
class Legs:
    piston_mass: float  # kg; at b_i under the simplifying assumptions
    cylinder_mass: float  # kg; at a_i under the simplifying assumptions
    exact: ExactLegs | None = None  # the exact model's leg bodies, if the model file gives them


@dataclass(frozen=True)
class Calibration:
    """Joint zero offsets (spec section 4, ``[calibration]``): a sensor's reading plus its offset
    is the true joint value, ``q_i = reading_i + offset_i``. Leg length offsets in m (q1..q3),
    wrist angle offsets in rad (q4..q6); zero unless the model file gives them."""

    leg_length_offsets: Vec3 = (0.0, 0.0, 0.0)  # m
    wrist_angle_offsets: Vec3 = (0.0, 0.0, 0.0)  # rad

    @property
    def offsets(self) -> tuple[float, float, float, float, float, float]:
        """The six offsets in joint order q1..q6 (m, m, m, rad, rad, rad)."""
        return (*self.leg_length_offsets, *self.wrist_angle_offsets)  # type: ignore[return-value]

    @property
    def is_zero(self) -> bool:
        return not any(self.offsets)

    def joints(self, readings) -> np.ndarray:
        """True joint values from readings: an array whose last axis holds q1..q6 (6 entries)
        or the leg lengths q1..q3 only (3 entries), offsets added."""
        r = np.asarray(readings, dtype=float)
        if r.shape[-1:] not in ((6,), (3,)):
            raise ValueError(f"readings: expected 3 or 6 joint values in the last axis, got shape {r.shape}")
        return r + np.array(self.offsets[: r.shape[-1]])


@dataclass(frozen=True)
class Model:
    name: str
    gravity: Vec3
    home: tuple[float, float, float, float, float, float]
    geometry: Geometry
    limits: Limits
    bodies: dict[str, Body]
    legs: Legs
    sha256: str  # of the model's content (content_hash), not its file's bytes; stamped into generated code
    calibration: Calibration = Calibration()  # joint zero offsets: true joint value = reading + offset

    def body(self, name: str) -> Body:
        return self.bodies[name]


# --------------------------------------------------------------------------- helpers


def _non_collinear(points: tuple[Vec3, Vec3, Vec3], key: str) -> None:
    p = np.array(points)
    area2 = np.linalg.norm(np.cross(p[1] - p[0], p[2] - p[0]))
    scale = max(np.linalg.norm(p[1] - p[0]), np.linalg.norm(p[2] - p[0]), 1e-300)
    if area2 <= 1e-9 * scale * scale:
        raise fail(key, "the three joints are collinear or coincide, so J_p is singular everywhere")


def _name(value: Any, key: str) -> str:
    if not isinstance(value, str) or not NAME_PATTERN.fullmatch(value):
        raise fail(key, f"must match [a-z][a-z0-9_]{{0,30}} (it prefixes every C symbol), got {value!r}"[:200])
    return value


def _points(value: Any, key: str) -> tuple[Vec3, Vec3, Vec3]:
    points = items(value, key, 3, vector, "points [x, y, z]", 3)
    _non_collinear(points, key)  # type: ignore[arg-type]
    return points  # type: ignore[return-value]


def _positive_interval(value: Any, key: str) -> Interval:
    lo, hi = interval(value, key)
    if lo <= 0:
        raise fail(key, f"lower limit must be positive, got {lo}")
    return (lo, hi)


def _passive_limit(value: Any, key: str) -> float:
    """A passive joint's range (rad): a cone half-angle about the home direction, in (0, pi]."""
    angle = number(value, key)
    if not 0 < angle <= math.pi:
        raise fail(key, f"must be in (0, pi] rad (a swing from the home direction), got {angle}")
    return angle


def _wrist_limits(value: Any, key: str) -> tuple[Interval, Interval, Interval]:
    return items(value, key, 3, interval, "intervals [lower, upper] for q4, q5, q6")  # type: ignore[return-value]


def _inertia(value: Any, key: str) -> tuple[float, ...]:
    inertia = vector(value, key, 6)
    eig = np.linalg.eigvalsh(Body(0.0, (0.0, 0.0, 0.0), inertia).inertia_matrix())  # type: ignore[arg-type]
    tol = 1e-12 * max(1.0, float(np.max(np.abs(eig))))
    if eig[0] < -tol:
        raise fail(key, f"not positive semi-definite (principal moments {eig.tolist()})")
    # Physical inertias obey I_a + I_b >= I_c for the principal moments.
    if eig[0] + eig[1] < eig[2] - tol:
        raise fail(key, f"violates the triangle inequality: principal moments {eig[0]:.6g} + {eig[1]:.6g} < "
                        f"{eig[2]:.6g}")
    return inertia


def _mass(value: Any, key: str) -> float:
    mass = number(value, key)
    if mass < 0:
        raise fail(key, f"mass must be non-negative, got {mass}")
    return mass


def _body(sec: Section, name: str) -> Body | None:
    b = sec.section(name, {"mass", "com", "inertia"})
    mass, com, inertia = b.get("mass", _mass), b.get("com", vector, 3), b.get("inertia", _inertia)
    if mass is None or com is None or inertia is None:
        return None
    return Body(mass, com, inertia)  # type: ignore[arg-type]


def leg_lengths(geom: Geometry, x_p: tuple[float, float, float]) -> np.ndarray:
    """Numeric q_p = k(x_p), for validation and sampling (the symbolic one is in derive/)."""
    return pose.leg_lengths(geom, x_p)


# --------------------------------------------------------------------------- loader


def parse_model(data: dict, sha256: str = "") -> Model:
    """Validate an already parsed TOML document and build a :class:`Model`.

    Every key is checked; raises :class:`tricept.model.validate.ValidationError` with one
    ``key: problem`` line for each problem found."""
    p = Problems()
    top = Section(p, data, "", {"name", "gravity", "geometry", "limits", "bodies", "legs"}, {"home", "calibration"},
                  tables={"legs"})
    if not isinstance(data, dict):
        p.check()
    name = top.get("name", _name)
    gravity = top.get("gravity", vector, 3)

    g = top.section("geometry", {"base_joints", "platform_joints", "wrist_offset", "tool_offset"})
    base, platform = g.get("base_joints", _points), g.get("platform_joints", _points)
    wrist_offset, tool_offset = g.get("wrist_offset", number), g.get("tool_offset", number)
    geometry = None
    if None not in (base, platform, wrist_offset, tool_offset):
        geometry = Geometry(base, platform, wrist_offset, tool_offset)  # type: ignore[arg-type]

    lim = top.section("limits", {"leg_length", "radial_length", "wrist"}, set(PASSIVE_LIMIT_KEYS))
    leg, radial, wrist = (lim.get("leg_length", _positive_interval), lim.get("radial_length", _positive_interval),
                          lim.get("wrist", _wrist_limits))
    passive = [lim.get(k, _passive_limit) for k in PASSIVE_LIMIT_KEYS]
    limits = None
    if None not in (leg, radial, wrist) and all(v is not None or not lim.has(k) for k, v in zip(PASSIVE_LIMIT_KEYS,
                                                                                                  passive)):
        # The home pose is within the passive limits by their definition (a swing of 0 there).
        limits = Limits(leg, radial, wrist, *passive)  # type: ignore[arg-type]
    if radial is not None and wrist_offset is not None and radial[0] + wrist_offset <= 0:
        # The pose IK takes the wrist centre on the positive radial half-line.
        p.add("geometry.wrist_offset", "r + d_w must stay positive over limits.radial_length")

    b = top.section("bodies", set(BODY_NAMES))
    bodies = {n: _body(b, n) for n in BODY_NAMES}

    legs_t = Section(p, top.data.get("legs"), "legs", {"piston_mass", "cylinder_mass"}, set(EXACT_LEG_KEYS),
                     report="legs" in top.data)
    piston, cylinder = legs_t.get("piston_mass", _mass), legs_t.get("cylinder_mass", _mass)
    exact = _exact_legs(legs_t)

    home = top.get("home", vector, 6)
    if home is None and not top.has("home") and radial is not None and wrist is not None:
        home = default_home(radial, wrist)
    home_ok = home is not None and geometry is not None and limits is not None and \
        p.take(_check_home, home, geometry, limits) is not None
    if home_ok and exact is not None:
        # Judged only on a home pose inside the limits: a refused one would only cascade.
        p.take(_check_cardan_home, home, geometry, exact)
    calibration = _calibration(top.section("calibration", set(), set(CALIBRATION_KEYS)), leg)
    p.check()
    return Model(name, gravity, home, geometry, limits, bodies, Legs(piston, cylinder, exact),  # type: ignore[arg-type]
                 sha256, calibration)


def _calibration(sec: Section, leg_length: Interval | None) -> Calibration:
    """``[calibration]`` (spec section 4), each key optional (zero). A leg offset must be smaller
    in size than the leg's stroke (``limits.leg_length``'s span), a wrist offset at most pi: a
    larger one is a unit or sign mistake, not a zero offset."""
    stroke = leg_length[1] - leg_length[0] if leg_length is not None else None

    def legs(value: Any, key: str) -> Vec3:
        out = vector(value, key, 3)
        p = Problems()
        for i, v in enumerate(out):
            if stroke is not None and not abs(v) < stroke:
                p.add(f"{key}[{i}]", f"|{v:g}| m is not below the leg stroke {stroke:g} m "
                                     f"(the span of limits.leg_length [{leg_length[0]:g}, {leg_length[1]:g}])")
        p.check()
        return out  # type: ignore[return-value]

    def wrist(value: Any, key: str) -> Vec3:
        out = vector(value, key, 3)
        p = Problems()
        for i, v in enumerate(out):
            if not abs(v) <= math.pi:
                p.add(f"{key}[{i}]", f"|{v:g}| rad is above the limit pi (an angle offset is at most half a turn)")
        p.check()
        return out  # type: ignore[return-value]

    zero = (0.0, 0.0, 0.0)
    return Calibration(sec.get("leg_length_offsets", legs, default=zero) or zero,
                       sec.get("wrist_angle_offsets", wrist, default=zero) or zero)


def default_home(radial: Interval, wrist: tuple[Interval, Interval, Interval]) -> tuple[float, ...]:
    """The home pose of a model file without ``home`` (spec section 4): alpha = beta = 0, r
    mid-range, q4 = q6 = 0, q5 = DEFAULT_HOME_Q5 (off the wrist's singular set), each wrist angle
    clipped into its limits."""
    wrist_home = [min(max(v, lo), hi) for v, (lo, hi) in zip((0.0, DEFAULT_HOME_Q5, 0.0), wrist)]
    return (0.0, 0.0, 0.5 * (radial[0] + radial[1]), *wrist_home)


def _unit_axes(value: Any, key: str) -> tuple[Vec3, Vec3, Vec3]:
    axes = items(value, key, 3, vector, "unit vectors [cx, cy, cz]", 3)
    for i, c in enumerate(axes):
        norm = float(np.linalg.norm(c))
        if abs(norm - 1.0) > CARDAN_UNIT_TOL:
            raise fail(f"{key}[{i}]", f"must be a unit vector within {CARDAN_UNIT_TOL:g} (it is not normalised "
                                      f"silently: its sign and direction pick the Cardan branch), got norm {norm:.12g}")
    return axes  # type: ignore[return-value]


def _exact_legs(legs: Section) -> ExactLegs | None:
    """The exact model's leg bodies: all five keys or none of them (spec section 4)."""
    present = [k for k in EXACT_LEG_KEYS if legs.has(k)]
    if not present:
        return None
    if len(present) < len(EXACT_LEG_KEYS):
        missing = [k for k in EXACT_LEG_KEYS if k not in present]
        for k in missing:
            legs.problems.add(legs.dotted(k), f"missing: the exact model's leg keys come all together or none "
                                              f"(given: {', '.join(present)})")
        return None
    values = (legs.get("cardan_axes", _unit_axes), legs.get("cylinder_com", number),
              legs.get("cylinder_inertia", _inertia), legs.get("piston_com", number), legs.get("piston_inertia", _inertia))
    if any(v is None for v in values):
        return None
    return ExactLegs(*values)  # type: ignore[arg-type]


def cardan_angles_deg(geometry: Geometry, exact: ExactLegs, x_p) -> np.ndarray:
    """For each leg, the angle (degrees, in [0, 90]) between its axis ``u_i`` and the line of
    ``+-c_i``: the distance from the Cardan joint's singular set (spec section 3b)."""
    lv = pose.leg_vectors(geometry, x_p)
    out = np.empty(3)
    for i in range(3):
        u = lv[i] / np.linalg.norm(lv[i])
        out[i] = math.degrees(math.acos(min(1.0, abs(float(np.dot(u, exact.cardan_axes[i]))))))
    return out


def _check_cardan_home(home: tuple[float, ...], geometry: Geometry, exact: ExactLegs) -> None:
    p = Problems()
    for i, angle in enumerate(cardan_angles_deg(geometry, exact, home[:3])):
        if angle < CARDAN_HOME_MARGIN_DEG:
            p.add(f"legs.cardan_axes[{i}]", f"the home pose puts leg {i + 1}'s axis {angle:.3g} deg from +-c_{i + 1}, "
                                            f"the Cardan joint's singular set; at least {CARDAN_HOME_MARGIN_DEG:g} deg "
                                            "is needed")
    p.check()


def _check_home(home: tuple[float, ...], geometry: Geometry, limits: Limits) -> bool:
    p = Problems()
    lo, hi = limits.radial_length
    if not lo <= home[2] <= hi:
        p.add("home[2]", f"r = {home[2]} outside limits.radial_length [{lo}, {hi}]")
    for i in range(3):
        lo, hi = limits.wrist[i]
        if not lo <= home[3 + i] <= hi:
            p.add(f"home[{3 + i}]", f"q{4 + i} = {home[3 + i]} outside limits.wrist[{i}] [{lo}, {hi}]")
    r_ok = limits.radial_length[0] <= home[2] <= limits.radial_length[1]
    for problem in leg_limit_problems(geometry, limits, home) if r_ok else []:  # legs follow from r
        p.add("home", problem)
    p.check()
    return True


# Limits are judged with this slack (m, rad), as in the harness (TH_LIMIT_SLACK in a double
# build, harness/src/th_model.h): a pose on a limit, as rounding recovers it (the direct
# kinematics of a robot resting against a stop, a home pose on a limit), is within it.
LIMIT_SLACK = 1e-9


def _within(v: float, lo: float, hi: float) -> bool:
    return lo - LIMIT_SLACK <= v <= hi + LIMIT_SLACK  # false for NaN


def leg_limit_problems(geometry: Geometry, limits: Limits, x) -> list[str]:
    """One line for each leg whose length at ``x`` is outside ``limits.leg_length`` (by more
    than LIMIT_SLACK)."""
    lo, hi = limits.leg_length
    out = []
    for i, qi in enumerate(pose.leg_lengths(geometry, x[:3])):
        if _within(qi, lo, hi):
            continue
        if qi > hi:
            out.append(f"leg {i + 1} length {qi:.6g} m above limits.leg_length max {hi:g} "
                       f"(by {qi - hi:.3g} m)")
        elif qi < lo:
            out.append(f"leg {i + 1} length {qi:.6g} m below limits.leg_length min {lo:g} "
                       f"(by {lo - qi:.3g} m)")
    return out


def limit_problems(model: Model, x) -> list[str]:
    """Every limit of the model that ``x`` breaks, one line each, naming the joint, the value,
    the limit and the amount, e.g. ``leg 2 length 1.43 m above limits.leg_length max 1.4``.
    A value within LIMIT_SLACK of its limit is within it."""
    lim = model.limits
    out = []
    lo, hi = lim.radial_length
    if not _within(x[2], lo, hi):
        side, bound = ("above", f"max {hi:g}") if x[2] > hi else ("below", f"min {lo:g}")
        out.append(f"r = {x[2]:.6g} m {side} limits.radial_length {bound} (by {max(x[2] - hi, lo - x[2]):.3g} m)")
    for i, (lo, hi) in enumerate(lim.wrist):
        v = x[3 + i]
        if not _within(v, lo, hi):
            side, bound = ("above", f"max {hi:g}") if v > hi else ("below", f"min {lo:g}")
            out.append(f"q{4 + i} = {v:.6g} rad {side} limits.wrist[{i}] {bound} (by {max(v - hi, lo - v):.3g} rad)")
    if not _within(x[2], *lim.radial_length):
        return out  # the legs' lengths and swings follow from r: judged only once r is within its limits
    return out + leg_limit_problems(model.geometry, lim, x) + passive_limit_problems(model, x)


# The passive limits' names in messages, by key of [limits].
_PASSIVE_NAMES = {"cardan": "Cardan swing", "spherical": "spherical-joint swing"}


def passive_limit_problems(model: Model, x) -> list[str]:
    """One line for each leg whose Cardan or spherical joint at ``x`` has swung further from its
    home direction than ``limits.cardan`` or ``limits.spherical`` (rad; nothing without them),
    e.g. ``leg 2 Cardan swing 0.81 rad above limits.cardan 0.7 (by 0.11 rad)``."""
    lim = model.limits
    bounds = {k: getattr(lim, k) for k in PASSIVE_LIMIT_KEYS if getattr(lim, k) is not None}
    if not bounds:
        return []
    angles = dict(zip(PASSIVE_LIMIT_KEYS, pose.passive_angles(model.geometry, model.home[:3], x[:3])))
    out = []
    for i in range(3):
        for key, bound in bounds.items():
            angle = float(angles[key][i])
            if not angle <= bound + LIMIT_SLACK:  # NaN (a leg of zero length) counts as outside
                out.append(f"leg {i + 1} {_PASSIVE_NAMES[key]} {angle:.6g} rad above limits.{key} {bound:g} "
                           f"(by {angle - bound:.3g} rad)")
    return out


def check_within_limits(model: Model, x, key: str) -> np.ndarray:
    """``x`` as an array; raise ValidationError naming ``key``, one line per limit, if it leaves
    the radial, wrist, leg or passive-joint limits."""
    problems = limit_problems(model, x)
    if problems:
        raise ValidationError(*(f"{key}: {line}" for line in problems))
    return np.asarray(x, dtype=float)


def cache_key(model: Model) -> tuple:
    """A hashable key for what is derived from ``model`` (the dataclass holds a dict, so it is not
    hashable itself): its name, its file's hash and every field's value."""
    return (model.name, model.sha256, repr(model))


def _canonical(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _canonical(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value):
        return {"n": str(exact(value))}  # 1.2, 1.20, 1.2e0 and 12e-1 are all "6/5"
    return value if isinstance(value, (str, bool)) else repr(value)


def content_hash(data: dict) -> str:
    """SHA-256 of a parsed model file's content: keys sorted, numbers by their exact value, so
    that the comments, the layout, the order of keys and tables and the way a number is written do
    not change it (nor, hence, the generated code it is stamped into). Hex digits."""
    text = json.dumps(_canonical(data), sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode()).hexdigest()


def load_model(path: str | Path | None = None) -> Model:
    """Read and validate a model file; ``None`` loads the shipped model.

    Raises :class:`ModelError` with one line per problem, each naming the file and the key.
    """
    path = Path(path) if path is not None else SHIPPED_MODEL
    _, data = read_toml(path, "model file", ModelError)
    try:
        return parse_model(data, content_hash(data))
    except ValidationError as exc:
        raise file_problems(path, exc, ModelError) from None
