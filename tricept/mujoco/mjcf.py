"""The robot as a MuJoCo model (MJCF), and the MuJoCo state of a configuration.

The MJCF is the closed chain itself (spec section 6, "The MuJoCo model"), not the equivalent
open chain. Frames and units as in spec section 2 (SI units, radians; base frame O-xyz):

- ``gimbal`` (hinge ``alpha`` about the base x axis) > ``sleeve`` (hinge ``beta`` about the
  gimbal's y axis) > ``platform`` (slide ``r`` along the sleeve's z axis; origin p, orientation
  ``R_p = R_x(alpha) R_y(beta)``) > ``wrist1`` (hinge ``q4`` about z, at ``o_w = p + d_w z_p``) >
  ``wrist2`` (hinge ``q5`` about y) > ``wrist3`` (hinge ``q6`` about z, orientation ``R_e``),
  with the site ``tool`` at ``p_e = o_w + d_e z_e`` in the orientation ``R_e`` on the body
  ``tool``, welded to wrist3 there and carrying the tool-tip sphere: so the ``force``/``torque``
  sensors at the site read the wrench between wrist3 and the tool, which is the contact's (the
  wrench the tool exerts, in the tool frame, about p_e). The tool body holds the compiler's floors
  (:data:`MIN_MASS`, :data:`POINT_INERTIA`) at wrist3's centre of mass, and wrist3 that much less,
  so that the two are exactly the model's wrist3.
- For each leg i: ``cylinder_i`` at ``a_i`` on the hinges ``cardan{i}_1`` (about ``c_i``, fixed
  in the base) and ``cardan{i}_2`` (about the cylinder's y axis, perpendicular to ``c_i`` and to
  the leg axis ``u_i``), and its child ``piston_i`` on the slide ``q{i}`` along ``u_i``, whose
  value is the leg length: the piston frame's origin is the spherical-joint centre. Both bodies'
  frames are the spec's leg frame (section 3b: ``z_l = u_i``, ``y_l = c_i x u_i / |c_i x u_i|``,
  ``x_l = y_l x z_l``). The piston's origin is joined to the platform at ``b_i`` by the
  ``connect`` equality constraint ``leg{i}`` (a spherical joint).
- ``c_i`` is ``[legs] cardan_axes[i]`` where the model gives the exact keys. Otherwise it is
  :func:`default_cardan_axis`: perpendicular to the home leg axis and to the leg's radial
  direction (so 90 degrees from the Cardan singular set ``u_i = +-c_i`` at home).

Every joint's ``ref`` is its home value and the bodies are written at the home pose, so
MuJoCo's ``qpos0`` is the model's home, and each joint's qpos is the spec's coordinate itself
(``alpha``, ..., ``q6``, leg lengths in m); the Cardan angles are measured from home. Six motors
``q1..q6`` (gear 1, ctrl unlimited) take tau (N on the leg slides, N m on the wrist hinges).

Inertias: the model file's six bodies (about the com, body frame; written as principal moments
``diaginertia`` in their principal frame ``quat``, :func:`principal_inertia`). Legs: the
exact keys' cylinder (com at ``cylinder_com`` along ``u_i`` from ``a_i``) and piston (com at
``piston_com`` from the spherical joint), inertias in the leg frame; without them the
approximate model's point masses (cylinder mass at ``a_i``, piston mass at ``b_i``) with the
tiny rotational inertia :data:`POINT_INERTIA` that MuJoCo needs for a body with joints (its
effect on the dynamics is below 1e-9 relative; docs/mujoco.md). The compiler's ``boundmass`` and
``boundinertia`` floor any zero mass or principal moment at :data:`MIN_MASS` and
:data:`POINT_INERTIA`.

The connect constraints are made as stiff as MuJoCo allows (:data:`CONSTRAINT_SOLIMP`,
:data:`CONSTRAINT_SOLREF`, twice the time step, the smallest that MuJoCo's ``refsafe`` keeps);
docs/mujoco.md states what the remaining softness costs.

:func:`mjcf_xml` is deterministic byte for byte (floats written by ``repr``, the shortest text
that reads back to the same double; no dict order involved). :func:`qpos_qvel` gives MuJoCo's
``qpos``/``qvel`` of the whole closed chain for ``(x, xdot)``, in closed form (no iteration).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from tricept.errors import InputError
from tricept.model import Model
from tricept.version import __version__

# Simulation settings written into the MJCF (docs/mujoco.md): time step (s) and integrator. RK4
# keeps a free run's energy to about 1e-6 J over 0.2 s where implicitfast (first order) loses
# about 0.3 J; it costs about three times the time per step.
TIMESTEP = 5e-4
INTEGRATOR = "RK4"
# Connect constraints: the impedance at MuJoCo's largest (mjMAXIMP = 0.9999) over the whole
# width, and a time constant of twice the time step (MuJoCo's refsafe floor), critically damped.
CONSTRAINT_SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)
CONSTRAINT_SOLREF = (2 * TIMESTEP, 1.0)
# Rotational inertia (kg m^2) of the approximate model's point masses, and the floors of the
# compiler's boundinertia and boundmass (kg): MuJoCo refuses a body with joints and no inertia.
POINT_INERTIA = 1e-9
MIN_MASS = 1e-9
# Radius (m) of the collision sphere at the tool point; each plane is written this far behind
# its surface so that contact starts exactly when p_e reaches the plane.
TOOL_TIP_RADIUS = 0.005

# The oldest MuJoCo whose connect constraints include the velocity term Jdot qvel in their
# reference acceleration (3.2 to 3.6 do not: measured, docs/mujoco.md).
MIN_MUJOCO = (3, 7)

BODY_ORDER = ("gimbal", "sleeve", "platform", "wrist1", "wrist2", "wrist3")
X_JOINTS = ("alpha", "beta", "r", "q4", "q5", "q6")
ACTUATORS = ("q1", "q2", "q3", "q4", "q5", "q6")


def require_mujoco():
    """The ``mujoco`` module, or :class:`InputError` naming the install command."""
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise InputError(f"MuJoCo is not installed ({exc}): pip install mujoco "
                         "(tricept is tested with mujoco>=3.7,<4)") from None
    return mujoco


# --------------------------------------------------------------------------- leg frames


@dataclass(frozen=True)
class LegSetup:
    """One leg as exported: ``a`` (base frame, m), ``b`` (platform frame, m), the first Cardan
    axis ``c`` (unit, base frame), the leg frame at home ``frame0`` (3x3, columns x_l, y_l, z_l in
    the base frame), the home leg length ``q0`` (m), and whether ``c`` is the model's own."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    frame0: np.ndarray
    q0: float
    given: bool


# The numbers written into the MJCF are computed in plain Python floats, one IEEE operation at a
# time in a fixed order: numpy's BLAS-backed products and norms may round differently with the
# CPU kernel that OpenBLAS picks (OPENBLAS_CORETYPE), which would break byte-for-byte output.
Vec = tuple[float, float, float]
Mat = tuple[Vec, Vec, Vec]  # rows


def _dot(a: Sequence[float], b: Sequence[float]) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a: Sequence[float], b: Sequence[float]) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _norm(a: Sequence[float]) -> float:
    return math.sqrt(_dot(a, a))


def _unit(a: Sequence[float]) -> Vec:
    n = _norm(a)
    return (a[0] / n, a[1] / n, a[2] / n)


def _lin(*terms: tuple[float, Sequence[float]]) -> Vec:
    """``sum(k * v)`` of ``(k, v)`` pairs, in order."""
    out = [0.0, 0.0, 0.0]
    for k, v in terms:
        for j in range(3):
            out[j] += k * v[j]
    return (out[0], out[1], out[2])


def _matvec(m: Mat, v: Sequence[float]) -> Vec:
    return (_dot(m[0], v), _dot(m[1], v), _dot(m[2], v))


def _matmul(a: Mat, b: Mat) -> Mat:
    cols = [(b[0][k], b[1][k], b[2][k]) for k in range(3)]
    return tuple(tuple(_dot(row, col) for col in cols) for row in a)  # type: ignore[return-value]


def _transpose(m: Mat) -> Mat:
    return tuple(tuple(m[r][k] for r in range(3)) for k in range(3))  # type: ignore[return-value]


def _rot(axis: int, angle: float) -> Mat:
    """R_x, R_y or R_z (axis 0, 1, 2) of ``angle`` (rad), as in spec section 2."""
    c, s = math.cos(angle), math.sin(angle)
    if axis == 0:
        return ((1.0, 0.0, 0.0), (0.0, c, -s), (0.0, s, c))
    if axis == 1:
        return ((c, 0.0, s), (0.0, 1.0, 0.0), (-s, 0.0, c))
    return ((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0))


def _quat_of(m: Mat) -> tuple[float, float, float, float]:
    """Unit quaternion (scalar first, w >= 0) of a rotation matrix (Shepperd's method)."""
    tr = m[0][0] + m[1][1] + m[2][2]
    k = max(range(4), key=lambda j: (tr, m[0][0], m[1][1], m[2][2])[j])
    if k == 0:
        s = 2.0 * math.sqrt(max(1.0 + tr, 0.0))
        q = (s / 4, (m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s)
    elif k == 1:
        s = 2.0 * math.sqrt(max(1.0 + m[0][0] - m[1][1] - m[2][2], 0.0))
        q = ((m[2][1] - m[1][2]) / s, s / 4, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s)
    elif k == 2:
        s = 2.0 * math.sqrt(max(1.0 + m[1][1] - m[0][0] - m[2][2], 0.0))
        q = ((m[0][2] - m[2][0]) / s, (m[0][1] + m[1][0]) / s, s / 4, (m[1][2] + m[2][1]) / s)
    else:
        s = 2.0 * math.sqrt(max(1.0 + m[2][2] - m[0][0] - m[1][1], 0.0))
        q = ((m[1][0] - m[0][1]) / s, (m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, s / 4)
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    sign = -1.0 if q[0] < 0 else 1.0
    return (sign * q[0] / n, sign * q[1] / n, sign * q[2] / n, sign * q[3] / n)


def _home_legs(model: Model) -> tuple[Mat, list[Vec]]:
    """``R_p`` at home and the home leg vectors ``l_i = p + R_p b_i - a_i`` (base frame, m)."""
    home = model.home
    rp = _matmul(_rot(0, home[0]), _rot(1, home[1]))
    out = []
    for a, b in zip(model.geometry.base_joints, model.geometry.platform_joints):
        s = _matvec(rp, (b[0], b[1], b[2] + home[2]))
        out.append((s[0] - a[0], s[1] - a[1], s[2] - a[2]))
    return rp, out


def default_cardan_axis(model: Model, i: int) -> np.ndarray:
    """The first Cardan axis of leg ``i`` (0-based) where the model has no ``cardan_axes``:
    ``u_0 x rho / |u_0 x rho|`` with ``u_0`` the home leg axis and ``rho`` the radial direction of
    ``a_i`` (its part perpendicular to the home radial-link axis ``R_p z``). For the usual
    Tricept (legs in vertical planes through the axis) it is horizontal and tangent to the base
    circle, counter-clockwise, like the shipped model's ``cardan_axes``, and 90 degrees from the
    leg axis at home. If ``rho`` vanishes or is parallel to ``u_0``, the coordinate axis least
    aligned with ``u_0`` takes its place."""
    return np.array(_default_cardan_axis(model, i))


def _default_cardan_axis(model: Model, i: int) -> Vec:
    rp, lv = _home_legs(model)
    u0 = _unit(lv[i])
    z = (rp[0][2], rp[1][2], rp[2][2])
    a = tuple(float(v) for v in model.geometry.base_joints[i])
    rho = _lin((1.0, a), (-_dot(a, z), z))
    c = _cross(u0, rho)
    if _norm(c) <= 1e-6 * max(_norm(rho), 1e-300):
        k = min(range(3), key=lambda j: abs(u0[j]))
        c = _cross(u0, tuple(1.0 if j == k else 0.0 for j in range(3)))
    return _unit(c)


def _leg_frames(model: Model) -> list[tuple[Vec, Vec, Mat, float]]:
    """Per leg ``(a_i, c_i, frame0, q0)``: ``frame0`` the home leg frame as rows ``x_l, y_l, z_l``
    (the transpose of the body's rotation matrix), ``q0`` the home leg length."""
    _, lv = _home_legs(model)
    exact = model.legs.exact
    out = []
    for i in range(3):
        c = tuple(float(v) for v in exact.cardan_axes[i]) if exact is not None else _default_cardan_axis(model, i)
        q0 = _norm(lv[i])
        z = (lv[i][0] / q0, lv[i][1] / q0, lv[i][2] / q0)
        y = _unit(_cross(c, z))
        x = _cross(y, z)
        out.append((tuple(float(v) for v in model.geometry.base_joints[i]), c, (x, y, z), q0))
    return out  # type: ignore[return-value]


def leg_setups(model: Model) -> list[LegSetup]:
    """The three legs' :class:`LegSetup` (home pose, Cardan axes)."""
    return [LegSetup(np.array(a), np.array(model.geometry.platform_joints[i], float), np.array(c),
                     np.array(rows).T, q0, model.legs.exact is not None)
            for i, (a, c, rows, q0) in enumerate(_leg_frames(model))]


# --------------------------------------------------------------------------- the MJCF text


def _num(v: float) -> str:
    v = float(v)
    if not math.isfinite(v):
        raise ValueError(f"non-finite number {v} in the MJCF")
    return repr(v + 0.0)  # + 0.0 turns -0.0 into 0.0


def _vec(values: Iterable[float]) -> str:
    return " ".join(_num(v) for v in values)


def _quat(rot: Mat) -> str:
    return _vec(_quat_of(rot))


def principal_inertia(inertia: Sequence[float]) -> tuple[Vec, Mat]:
    """``(moments, axes)`` of an inertia ``[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]`` (kg m^2): the principal
    moments and the rotation (rows of the matrix, its columns the principal axes, det +1) with
    ``I = axes diag(moments) axes^T``. Cyclic Jacobi rotations in plain Python floats, to
    machine precision: MuJoCo's own diagonalisation of ``fullinertia`` was found accurate only to
    about 1e-7 relative in versions 3.7 and 3.8 (good in 3.17), which the xddot comparison sees."""
    ixx, iyy, izz, ixy, ixz, iyz = (float(v) for v in inertia)
    a = [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]
    v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    for _ in range(50):
        scale = abs(a[0][0]) + abs(a[1][1]) + abs(a[2][2])
        if abs(a[0][1]) + abs(a[0][2]) + abs(a[1][2]) <= 1e-18 * scale:
            break
        for p, q in ((0, 1), (0, 2), (1, 2)):
            if a[p][q] == 0.0:
                continue
            theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q])
            t = (1.0 if theta >= 0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
            c = 1.0 / math.sqrt(t * t + 1.0)
            s = t * c
            for m in (a, v):  # columns: M P
                for k in range(3):
                    mkp, mkq = m[k][p], m[k][q]
                    m[k][p], m[k][q] = c * mkp - s * mkq, s * mkp + c * mkq
            for k in range(3):  # rows: P^T A
                apk, aqk = a[p][k], a[q][k]
                a[p][k], a[q][k] = c * apk - s * aqk, s * apk + c * aqk
    det = _dot(v[0], _cross(v[1], v[2]))
    if det < 0:
        for k in range(3):
            v[k][2] = -v[k][2]
    return (a[0][0], a[1][1], a[2][2]), tuple(tuple(row) for row in v)  # type: ignore[return-value]


def _inertial(mass: float, com: Sequence[float], inertia: Sequence[float]) -> str:
    """An ``inertial`` element: mass (kg), com (body frame, m), inertia about the com
    ``[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]`` (body frame), written as principal moments
    (``diaginertia``) in the principal frame (``quat``): :func:`principal_inertia`."""
    moments, axes = principal_inertia(inertia)
    moments = tuple(max(m, 0.0) for m in moments)  # a zero moment may come out as -1e-20
    quat = "" if axes == ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)) else f' quat="{_quat(axes)}"'
    return f'<inertial pos="{_vec(com)}"{quat} mass="{_num(mass)}" diaginertia="{_vec(moments)}"/>'


def _tool_split(b) -> tuple[float, Sequence[float], Sequence[float]] | None:
    """wrist3's ``(mass, com, inertia)`` less what the ``tool`` body carries: the compiler's floors
    :data:`MIN_MASS` and :data:`POINT_INERTIA` (it floors even a massless body), which the tool body
    holds at wrist3's centre of mass with isotropic inertia, so the two together are exactly the
    model's wrist3. None (wrist3 written whole) when wrist3 is too light to give that much."""
    if b.mass < 2 * MIN_MASS or min(principal_inertia(b.inertia)[0]) < 2 * POINT_INERTIA:
        return None
    i = tuple(float(v) for v in b.inertia)
    return b.mass - MIN_MASS, b.com, (i[0] - POINT_INERTIA, i[1] - POINT_INERTIA, i[2] - POINT_INERTIA, *i[3:])


def _capsule(name: str, start: Sequence[float], end: Sequence[float], radius: float, rgba: str) -> str | None:
    if _norm(_lin((1.0, end), (-1.0, start))) < 1e-6:
        return None
    return (f'<geom name="{name}" class="visual" type="capsule" fromto="{_vec(start)} {_vec(end)}" '
            f'size="{_num(radius)}" rgba="{rgba}"/>')


def _spread(points: Sequence[Sequence[float]]) -> tuple[Vec, float]:
    """The centroid of three points and their largest distance from it."""
    centre = _lin(*((1.0 / 3.0, p) for p in points))
    return centre, max(_norm(_lin((1.0, p), (-1.0, centre))) for p in points)


def _disc(name: str, points: Sequence[Sequence[float]], thickness: float, rgba: str) -> str:
    """A thin cylinder at the centroid of three points, through the farthest of them, normal to
    their plane."""
    centre, radius = _spread(points)
    normal = _unit(_cross(_lin((1.0, points[1]), (-1.0, points[0])), _lin((1.0, points[2]), (-1.0, points[0]))))
    return (f'<geom name="{name}" class="visual" type="cylinder" pos="{_vec(centre)}" zaxis="{_vec(normal)}" '
            f'size="{_num(radius)} {_num(thickness / 2)}" rgba="{rgba}"/>')


STEEL, DARK, ORANGE, BLUE, TOOL = "0.7 0.7 0.75 1", "0.3 0.3 0.35 1", "0.9 0.55 0.1 1", "0.2 0.4 0.8 1", "0.8 0.1 0.1 1"


def mjcf_xml(model: Model, planes: Sequence = ()) -> str:
    """The MJCF text of ``model`` (module docstring; docs/mujoco.md), deterministic byte for byte.

    ``planes``: objects with ``.point``, ``.normal`` (unit, into free space), ``.stiffness``
    (N/m) and ``.damping`` (N s/m), as :class:`tricept.io.scenario.Plane`; each becomes a plane
    geom that collides with the tool-tip sphere (nothing else collides). Their contact is
    frictionless (``condim = 1``, as the harness's planes) and the plane's parameters rule it
    (``priority = 1``), at MuJoCo's default solref/solimp: the scenario's stiffness and damping
    are recorded in a comment; :func:`tricept.mujoco.plant.plane_contact` sets the solref/solimp
    that make them N/m and N s/m (docs/mujoco.md says why MuJoCo's direct form ``-stiffness
    -damping`` is not)."""
    geom, home = model.geometry, tuple(float(v) for v in model.home)
    legs = _leg_frames(model)
    a_pts, b_pts = geom.base_joints, geom.platform_joints
    scale = max(_spread(a_pts)[1], _spread(b_pts)[1], 1e-3)
    # Cylinder and piston drawn this long: together they span the longest leg, and neither pokes
    # past the other joint at the shortest.
    leg_draw = min(0.55 * model.limits.leg_length[1], 0.95 * model.limits.leg_length[0])
    d_w, d_e = geom.wrist_offset, geom.tool_offset
    out: list[str] = []
    ind = [0]

    def add(line: str | None) -> None:
        if line is not None:
            out.append("  " * ind[0] + line)

    def open_(line: str) -> None:
        add(line)
        ind[0] += 1

    def close(tag: str) -> None:
        ind[0] -= 1
        add(f"</{tag}>")

    def body(name: str) -> None:
        b = model.bodies[name]
        add(_inertial(b.mass, b.com, b.inertia))

    open_(f'<mujoco model="{model.name}">')
    add(f"<!-- generated by tricept {__version__} (tricept export mjcf) from model '{model.name}', "
        f"content sha256 {model.sha256 or 'unknown'}; docs/mujoco.md -->")
    add(f'<compiler angle="radian" autolimits="true" inertiafromgeom="false" boundmass="{_num(MIN_MASS)}" '
        f'boundinertia="{_num(POINT_INERTIA)}"/>')
    open_(f'<option timestep="{_num(TIMESTEP)}" integrator="{INTEGRATOR}" gravity="{_vec(model.gravity)}">')
    add('<flag energy="enable"/>')
    close("option")
    open_("<default>")
    open_('<default class="visual">')
    add('<geom contype="0" conaffinity="0" group="1"/>')
    close("default")
    add(f'<equality solref="{_vec(CONSTRAINT_SOLREF)}" solimp="{_vec(CONSTRAINT_SOLIMP)}"/>')
    close("default")

    open_("<worldbody>")
    add(_disc("base", a_pts, 0.05 * scale, DARK))
    for k, plane in enumerate(planes, start=1):
        n = _unit(tuple(float(v) for v in plane.normal))
        add(f"<!-- plane {k}: scenario stiffness {_num(plane.stiffness)} N/m, damping {_num(plane.damping)} N s/m; "
            f"written {_num(TOOL_TIP_RADIUS)} m behind its surface (the tool-tip sphere's radius) -->")
        add(f'<geom name="plane{k}" type="plane" pos="{_vec(_lin((1.0, plane.point), (-TOOL_TIP_RADIUS, n)))}" '
            f'zaxis="{_vec(n)}" size="{_num(4 * scale + 1.0)} {_num(4 * scale + 1.0)} {_num(0.1 * scale + 0.01)}" '
            f'contype="1" conaffinity="1" condim="1" priority="1" rgba="0.5 0.6 0.5 0.5"/>')

    open_(f'<body name="gimbal" quat="{_quat(_rot(0, home[0]))}">')
    add(f'<joint name="alpha" type="hinge" axis="1 0 0" ref="{_num(home[0])}"/>')
    body("gimbal")
    add(_capsule("gimbal", [-0.3 * scale, 0, 0], [0.3 * scale, 0, 0], 0.08 * scale, DARK))
    open_(f'<body name="sleeve" quat="{_quat(_rot(1, home[1]))}">')
    add(f'<joint name="beta" type="hinge" axis="0 1 0" ref="{_num(home[1])}"/>')
    body("sleeve")
    add(_capsule("sleeve", [0, 0, -0.3 * scale], [0, 0, 0.3 * scale], 0.12 * scale, STEEL))
    open_(f'<body name="platform" pos="0 0 {_num(home[2])}">')
    add(f'<joint name="r" type="slide" axis="0 0 1" ref="{_num(home[2])}" '
        f'range="{_vec(model.limits.radial_length)}"/>')
    body("platform")
    add(_disc("platform", b_pts, 0.04 * scale, STEEL))
    add(_capsule("radial_link", [0, 0, 0], [0, 0, -model.limits.radial_length[0]], 0.07 * scale, STEEL))
    add(_capsule("wrist_column", [0, 0, 0], [0, 0, d_w], 0.07 * scale, STEEL))
    for i, b in enumerate(b_pts, start=1):
        add(f'<site name="leg{i}_anchor" pos="{_vec(b)}" size="{_num(0.04 * scale)}"/>')
    wrist_rot = [_rot(2, home[3]), _rot(1, home[4]), _rot(2, home[5])]
    wrist_axes = ["0 0 1", "0 1 0", "0 0 1"]
    for k in range(3):
        pos = f' pos="0 0 {_num(d_w)}"' if k == 0 else ""
        open_(f'<body name="wrist{k + 1}"{pos} quat="{_quat(wrist_rot[k])}">')
        add(f'<joint name="q{k + 4}" type="hinge" axis="{wrist_axes[k]}" ref="{_num(home[3 + k])}" '
            f'range="{_vec(model.limits.wrist[k])}"/>')
        if k < 2:
            body(f"wrist{k + 1}")
    w3, w3_split = model.bodies["wrist3"], _tool_split(model.bodies["wrist3"])
    add(_inertial(*w3_split) if w3_split else _inertial(w3.mass, w3.com, w3.inertia))
    add(f'<geom name="wrist" class="visual" type="sphere" size="{_num(0.1 * scale)}" rgba="{BLUE}"/>')
    add(_capsule("tool", [0, 0, 0], [0, 0, d_e], 0.03 * scale, TOOL))
    # The force-torque sensor's body: welded to wrist3 at the tool point, so the sensors read the
    # wrench between it and wrist3, which is the contact's (module docstring).
    open_(f'<body name="tool" pos="0 0 {_num(d_e)}">')
    add(f'<inertial pos="{_vec(_lin((1.0, w3.com), (-d_e, (0.0, 0.0, 1.0))))}" mass="{_num(MIN_MASS)}" '
        f'diaginertia="{_vec([POINT_INERTIA] * 3)}"/>')
    add(f'<site name="tool" size="{_num(0.02 * scale)}"/>')
    add(f'<geom name="tool_tip" type="sphere" size="{_num(TOOL_TIP_RADIUS)}" contype="1" conaffinity="1" '
        f'rgba="{TOOL}"/>')
    close("body")
    for k in (3, 2, 1):
        close("body")
    close("body")  # platform
    close("body")  # sleeve
    close("body")  # gimbal

    exact = model.legs.exact
    for i, (a, c, rows, q0) in enumerate(legs, start=1):
        open_(f'<body name="cylinder_{i}" pos="{_vec(a)}" quat="{_quat(_transpose(rows))}">')
        add(f'<joint name="cardan{i}_1" type="hinge" axis="{_vec(_matvec(rows, c))}"/>')
        add(f'<joint name="cardan{i}_2" type="hinge" axis="0 1 0"/>')
        if exact is not None:
            add(_inertial(model.legs.cylinder_mass, [0, 0, exact.cylinder_com], exact.cylinder_inertia))
        else:
            add(_inertial(model.legs.cylinder_mass, [0, 0, 0], [POINT_INERTIA] * 3 + [0, 0, 0]))
        add(_capsule(f"cylinder_{i}", [0, 0, 0], [0, 0, leg_draw], 0.06 * scale, ORANGE))
        open_(f'<body name="piston_{i}" pos="0 0 {_num(q0)}">')
        add(f'<joint name="q{i}" type="slide" axis="0 0 1" ref="{_num(q0)}" '
            f'range="{_vec(model.limits.leg_length)}"/>')
        if exact is not None:
            add(_inertial(model.legs.piston_mass, [0, 0, exact.piston_com], exact.piston_inertia))
        else:
            add(_inertial(model.legs.piston_mass, [0, 0, 0], [POINT_INERTIA] * 3 + [0, 0, 0]))
        add(_capsule(f"piston_{i}", [0, 0, 0], [0, 0, -leg_draw], 0.035 * scale, STEEL))
        add(f'<site name="leg{i}_end" size="{_num(0.03 * scale)}"/>')
        close("body")
        close("body")
    close("worldbody")

    open_("<equality>")
    for i in range(1, 4):
        add(f'<connect name="leg{i}" body1="piston_{i}" body2="platform" anchor="0 0 0"/>')
    close("equality")
    open_("<actuator>")
    for name in ACTUATORS:
        add(f'<motor name="{name}" joint="{name}" gear="1"/>')
    close("actuator")
    open_("<sensor>")
    for name in ACTUATORS:
        add(f'<jointpos name="{name}" joint="{name}"/>')
    add('<force name="tool_force" site="tool"/>')
    add('<torque name="tool_torque" site="tool"/>')
    close("sensor")
    open_("<keyframe>")
    add(f'<key name="home" qpos="{_vec(_home_qpos_in_xml_order(model, legs))}"/>')
    close("keyframe")
    close("mujoco")
    return "\n".join(out) + "\n"


def _home_qpos_in_xml_order(model: Model, legs) -> list[float]:
    """qpos0 in the order the joints are written (MuJoCo numbers them so): x, then per leg the
    two Cardan angles (0 at home) and the leg length."""
    out = [float(v) for v in model.home]
    for leg in legs:
        out += [0.0, 0.0, leg[3]]
    return out


# --------------------------------------------------------------------------- MuJoCo state


def check_loads(text: str) -> str | None:
    """Compile the MJCF ``text`` in MuJoCo and one ``mj_forward`` at ``qpos0``: a one-line summary
    (bodies, joints, constraint violation at home), or None when MuJoCo is not installed. Raises
    :class:`tricept.errors.RunError` if MuJoCo refuses the text or warns (a bug of the export)."""
    try:
        import mujoco
    except ImportError:
        return None
    from tricept.errors import RunError

    try:
        mj_model = mujoco.MjModel.from_xml_string(text)
    except ValueError as exc:
        raise RunError(f"MuJoCo {mujoco.__version__} refused the exported MJCF: {exc}") from None
    data = mujoco.MjData(mj_model)
    mujoco.mj_forward(mj_model, data)
    warnings = sum(int(w.number) for w in data.warning)
    if warnings:
        raise RunError(f"MuJoCo {mujoco.__version__} warned {warnings} times on the exported MJCF at home")
    violation = float(np.max(np.abs(data.efc_pos[:data.nefc]))) if data.nefc else 0.0
    summary = (f"loads in MuJoCo {mujoco.__version__}: {mj_model.nbody - 1} bodies, {mj_model.njnt} joints, "
               f"{mj_model.neq} connect constraints, closure error at home {violation:.2g} m")
    if mujoco_version(mujoco.__version__) < MIN_MUJOCO:
        summary += (f" (warning: MuJoCo before {'.'.join(map(str, MIN_MUJOCO))} drops the connect constraints' "
                    "velocity term, so its accelerations err by O(xdot^2): docs/mujoco.md)")
    return summary


def mujoco_version(text: str) -> tuple[int, ...]:
    """``(major, minor, patch)`` of a version string such as ``mujoco.__version__``."""
    parts = []
    for piece in text.split(".")[:3]:
        digits = "".join(ch for ch in piece if ch.isdigit())
        parts.append(int(digits or 0))
    return tuple(parts)



def load_mj_model(model: Model, planes: Sequence = ()):
    """``mujoco.MjModel`` of :func:`mjcf_xml` (raises :class:`InputError` without MuJoCo)."""
    mujoco = require_mujoco()
    return mujoco.MjModel.from_xml_string(mjcf_xml(model, planes))


def joint_names() -> tuple[str, ...]:
    """Every joint of the export: x's six, then per leg ``cardan{i}_1, cardan{i}_2, q{i}``; the
    order of :func:`leg_joint_map`'s output."""
    return X_JOINTS + tuple(n for i in range(1, 4) for n in (f"cardan{i}_1", f"cardan{i}_2", f"q{i}"))


def leg_joint_map(model: Model):
    """``casadi.Function`` ``x (6) -> (j (15), dj/dx (15x6))``: every joint value of the export
    (order :func:`joint_names`) in closed form, and its Jacobian (``jdot = dj/dx xdot``).

    Per leg: ``s = p + R_p b``, ``q = |s - a|``, ``u = (s - a) / q``, ``y = c x u / |c x u|``; the
    first Cardan angle turns the home ``y_0`` into ``y`` about ``c``: ``theta_1 = atan2(c . (y_0 x
    y), y_0 . y)``; with ``R_1`` that turn applied to the home leg frame, ``theta_2 = atan2(u . x_1,
    u . z_1)`` turns ``z_1`` into ``u`` about ``y``. Singular where ``u = +-c`` (spec 3b)."""
    import casadi as ca

    from tricept.derive import kinematics as kin

    x = ca.SX.sym("x", 6)
    values = [x[k] for k in range(6)]
    for leg, lv in zip(leg_setups(model), kin.leg_vectors(model, x[:3])):
        c = ca.DM(leg.c)
        q = ca.norm_2(lv)
        u = lv / q
        cu = ca.cross(c, u)
        y = cu / ca.norm_2(cu)
        x0, y0, z0 = (ca.DM(leg.frame0[:, k]) for k in range(3))
        cos1, sin1 = ca.dot(y0, y), ca.dot(c, ca.cross(y0, y))
        rot = cos1 * ca.DM.eye(3) + sin1 * kin.skew(c) + (1 - cos1) * ca.mtimes(c, c.T)
        x1, z1 = ca.mtimes(rot, x0), ca.mtimes(rot, z0)
        values += [ca.atan2(sin1, cos1), ca.atan2(ca.dot(u, x1), ca.dot(u, z1)), q]
    j = ca.vertcat(*values)
    return ca.Function("mjcf_joints", [x], [j, ca.jacobian(j, x)], ["x"], ["j", "dj_dx"])


class StateMap:
    """MuJoCo's ``qpos``/``qvel`` of the exported closed chain for ``(x, xdot)``
    (:meth:`__call__`), with the compiled ``mj_model`` (:attr:`mj_model`) whose joints it looked
    up by name. Build once per model: :func:`state_map`."""

    def __init__(self, model: Model, mj_model=None):
        mujoco = require_mujoco()
        self.model = model
        self.mj_model = mj_model if mj_model is not None else load_mj_model(model)
        self._map = leg_joint_map(model)
        ids = [mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in joint_names()]
        if min(ids) < 0:
            missing = [n for n, i in zip(joint_names(), ids) if i < 0]
            raise ValueError(f"the MuJoCo model has no joint {missing}")
        self.qpos_index = np.array([self.mj_model.jnt_qposadr[i] for i in ids])
        self.dof_index = np.array([self.mj_model.jnt_dofadr[i] for i in ids])
        # The six coordinates x in qvel (alpha, beta, r, q4, q5, q6) and the actuated q1..q6.
        self.x_dofs = self.dof_index[:6]

    def __call__(self, x, xdot=None) -> tuple[np.ndarray, np.ndarray]:
        x = np.asarray(x, dtype=float).reshape(6)
        xdot = np.zeros(6) if xdot is None else np.asarray(xdot, dtype=float).reshape(6)
        j, jac = (np.array(v, dtype=float) for v in self._map(x))
        qpos, qvel = np.zeros(self.mj_model.nq), np.zeros(self.mj_model.nv)
        qpos[self.qpos_index] = j.ravel()
        qvel[self.dof_index] = jac @ xdot
        return qpos, qvel


_STATE_MAPS: dict[str, StateMap] = {}


def state_map(model: Model) -> StateMap:
    """:class:`StateMap` of ``model``, built once per process for equal models."""
    key = repr(model)
    if key not in _STATE_MAPS:
        _STATE_MAPS[key] = StateMap(model)
    return _STATE_MAPS[key]


def qpos_qvel(model: Model, x, xdot=None) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo's ``(qpos, qvel)`` of :func:`mjcf_xml`'s model at configuration ``x`` (alpha, beta,
    r, q4, q5, q6; rad, m) and rate ``xdot`` (default 0): the closed chain assembled exactly (the
    legs' Cardan angles and lengths in closed form, their rates by the derivative of that map,
    :func:`leg_joint_map`), ordered as MuJoCo orders the exported joints (looked up by name)."""
    return state_map(model)(x, xdot)
