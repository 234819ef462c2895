"""Robot model: typed dataclasses and the validating TOML loader.

Conventions (see docs/spec.md, section 2): SI units and radians; the base frame O-xyz has its
origin where the radial link's two rotation axes meet, z towards the mobile platform.
``a_i`` are Cardan centres in the base frame, ``b_i`` spherical-joint centres in the platform
frame. Inertia tensors are about the body's centre of mass, in the body frame, written
``[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]``.

Every rule of the spec's section 4 is checked here; a violation raises :class:`ModelError`
whose message names the offending key. Nothing in this module writes files.
"""

from __future__ import annotations

import hashlib
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tricept.errors import InputError
from tricept.validate import ValidationError, read_toml
from tricept.validate import fail as _fail
from tricept.validate import interval as _interval
from tricept.validate import number as _number
from tricept.validate import table as _table
from tricept.validate import vector as _vector

BODY_NAMES: tuple[str, ...] = ("gimbal", "sleeve", "platform", "wrist1", "wrist2", "wrist3")
NAME_PATTERN = re.compile(r"[a-z][a-z0-9_]{0,30}")
SHIPPED_MODEL = Path(__file__).resolve().parent / "models" / "tricept.toml"

Vec3 = tuple[float, float, float]
Interval = tuple[float, float]


class ModelError(InputError):
    """A model file that breaks the contract; the message names the key and the problem."""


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
    leg_length: Interval  # q_i, m
    radial_length: Interval  # r, m
    wrist: tuple[Interval, Interval, Interval]  # q4, q5, q6, rad


@dataclass(frozen=True)
class Legs:
    piston_mass: float  # kg, lumped at b_i under the simplifying assumptions
    cylinder_mass: float  # kg, lumped at a_i under the simplifying assumptions


@dataclass(frozen=True)
class Model:
    name: str
    gravity: Vec3
    home: tuple[float, float, float, float, float, float]
    geometry: Geometry
    limits: Limits
    bodies: dict[str, Body]
    legs: Legs
    sha256: str  # of the model file's bytes; stamped into generated code

    def body(self, name: str) -> Body:
        return self.bodies[name]


# --------------------------------------------------------------------------- helpers


def _non_collinear(points: tuple[Vec3, Vec3, Vec3], key: str) -> None:
    p = np.array(points)
    area2 = np.linalg.norm(np.cross(p[1] - p[0], p[2] - p[0]))
    scale = max(np.linalg.norm(p[1] - p[0]), np.linalg.norm(p[2] - p[0]), 1e-300)
    if area2 <= 1e-9 * scale * scale:
        raise _fail(key, "the three joints are collinear or coincide, so J_p is singular everywhere")


def _body(data: Any, key: str) -> Body:
    _table(data, key, {"mass", "com", "inertia"})
    mass = _number(data["mass"], f"{key}.mass")
    if mass < 0:
        raise _fail(f"{key}.mass", f"mass must be non-negative, got {mass}")
    com = _vector(data["com"], f"{key}.com", 3)
    inertia = _vector(data["inertia"], f"{key}.inertia", 6)
    body = Body(mass, com, inertia)  # type: ignore[arg-type]
    eig = np.linalg.eigvalsh(body.inertia_matrix())
    tol = 1e-12 * max(1.0, float(np.max(np.abs(eig))))
    if eig[0] < -tol:
        raise _fail(f"{key}.inertia", f"not positive semi-definite (principal moments {eig.tolist()})")
    # Physical inertias obey I_a + I_b >= I_c for the principal moments.
    if eig[0] + eig[1] < eig[2] - tol:
        raise _fail(
            f"{key}.inertia",
            f"violates the triangle inequality: principal moments {eig[0]:.6g} + {eig[1]:.6g} < {eig[2]:.6g}",
        )
    return body


def leg_lengths(geom: Geometry, x_p: tuple[float, float, float]) -> np.ndarray:
    """Numeric q_p = k(x_p), for validation and sampling (the symbolic one is in derive/)."""
    alpha, beta, r = x_p
    ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rp = rx @ ry
    p = rp @ np.array([0.0, 0.0, r])
    return np.array(
        [np.linalg.norm(p + rp @ np.array(b) - np.array(a)) for a, b in zip(geom.base_joints, geom.platform_joints)]
    )


# --------------------------------------------------------------------------- loader


def parse_model(data: dict, sha256: str = "") -> Model:
    """Validate an already parsed TOML document and build a :class:`Model`.

    Raises :class:`tricept.validate.ValidationError` naming the key."""
    _table(data, "", {"name", "gravity", "geometry", "limits", "bodies", "legs"}, {"home"})

    name = data["name"]
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        raise _fail("name", f"must match [a-z][a-z0-9_]{{0,30}} (it prefixes every C symbol), got {name!r}")
    gravity = _vector(data["gravity"], "gravity", 3)

    g = _table(data["geometry"], "geometry", {"base_joints", "platform_joints", "wrist_offset", "tool_offset"})
    joints = {}
    for key in ("base_joints", "platform_joints"):
        value = g[key]
        if not isinstance(value, list) or len(value) != 3:
            raise _fail(f"geometry.{key}", "expected a list of 3 points [x, y, z]")
        joints[key] = tuple(_vector(v, f"geometry.{key}[{i}]", 3) for i, v in enumerate(value))
        _non_collinear(joints[key], f"geometry.{key}")
    geometry = Geometry(
        base_joints=joints["base_joints"],  # type: ignore[arg-type]
        platform_joints=joints["platform_joints"],  # type: ignore[arg-type]
        wrist_offset=_number(g["wrist_offset"], "geometry.wrist_offset"),
        tool_offset=_number(g["tool_offset"], "geometry.tool_offset"),
    )

    lim = _table(data["limits"], "limits", {"leg_length", "radial_length", "wrist"})
    wrist = lim["wrist"]
    if not isinstance(wrist, list) or len(wrist) != 3:
        raise _fail("limits.wrist", "expected a list of 3 intervals [lower, upper] for q4, q5, q6")
    limits = Limits(
        leg_length=_interval(lim["leg_length"], "limits.leg_length"),
        radial_length=_interval(lim["radial_length"], "limits.radial_length"),
        wrist=tuple(_interval(w, f"limits.wrist[{i}]") for i, w in enumerate(wrist)),  # type: ignore[arg-type]
    )
    if limits.leg_length[0] <= 0:
        raise _fail("limits.leg_length", f"lower limit must be positive, got {limits.leg_length[0]}")
    if limits.radial_length[0] <= 0:
        raise _fail("limits.radial_length", f"lower limit must be positive, got {limits.radial_length[0]}")
    if limits.radial_length[0] + geometry.wrist_offset <= 0:
        # The pose IK takes the wrist centre on the positive radial half-line.
        raise _fail("geometry.wrist_offset", "r + d_w must stay positive over limits.radial_length")

    b = _table(data["bodies"], "bodies", set(BODY_NAMES))
    bodies = {n: _body(b[n], f"bodies.{n}") for n in BODY_NAMES}

    legs_t = _table(data["legs"], "legs", {"piston_mass", "cylinder_mass"})
    legs = Legs(
        piston_mass=_number(legs_t["piston_mass"], "legs.piston_mass"),
        cylinder_mass=_number(legs_t["cylinder_mass"], "legs.cylinder_mass"),
    )
    for key, m in (("legs.piston_mass", legs.piston_mass), ("legs.cylinder_mass", legs.cylinder_mass)):
        if m < 0:
            raise _fail(key, f"mass must be non-negative, got {m}")

    if "home" in data:
        home = _vector(data["home"], "home", 6)
    else:
        home = (0.0, 0.0, 0.5 * sum(limits.radial_length), 0.0, 0.0, 0.0)
    _check_home(home, geometry, limits)

    return Model(name, gravity, home, geometry, limits, bodies, legs, sha256)  # type: ignore[arg-type]


def _check_home(home: tuple[float, ...], geometry: Geometry, limits: Limits) -> None:
    lo, hi = limits.radial_length
    if not lo <= home[2] <= hi:
        raise _fail("home[2]", f"r = {home[2]} outside limits.radial_length [{lo}, {hi}]")
    for i in range(3):
        lo, hi = limits.wrist[i]
        if not lo <= home[3 + i] <= hi:
            raise _fail(f"home[{3 + i}]", f"q{4 + i} = {home[3 + i]} outside limits.wrist[{i}] [{lo}, {hi}]")
    q = leg_lengths(geometry, home[:3])  # type: ignore[arg-type]
    lo, hi = limits.leg_length
    for i, qi in enumerate(q):
        if not lo <= qi <= hi:
            raise _fail("home", f"leg {i + 1} length {qi:.6g} m outside limits.leg_length [{lo}, {hi}]")


def check_within_limits(model: Model, x, key: str) -> None:
    """Raise ValidationError naming ``key`` if x leaves the radial, wrist or leg limits."""
    lim = model.limits
    if not lim.radial_length[0] <= x[2] <= lim.radial_length[1]:
        raise _fail(key, f"r = {x[2]:.6g} m outside the model's radial_length {list(lim.radial_length)}")
    for i, (lo, hi) in enumerate(lim.wrist):
        if not lo <= x[3 + i] <= hi:
            raise _fail(key, f"q{4 + i} = {x[3 + i]:.6g} rad outside the model's wrist limits [{lo}, {hi}]")
    q = leg_lengths(model.geometry, tuple(x[:3]))
    lo, hi = lim.leg_length
    for i, qi in enumerate(q):
        if not lo <= qi <= hi:
            raise _fail(key, f"leg {i + 1} length {qi:.6g} m outside the model's leg_length [{lo}, {hi}]")


def load_model(path: str | Path | None = None) -> Model:
    """Read and validate a model file; ``None`` loads the shipped model.

    Raises :class:`ModelError` with a one-line message naming the file and the key.
    """
    path = Path(path) if path is not None else SHIPPED_MODEL
    raw, data = read_toml(path, "model file", ModelError)
    try:
        return parse_model(data, hashlib.sha256(raw).hexdigest())
    except (ModelError, ValidationError) as exc:
        raise ModelError(f"{path}: {exc}") from None
