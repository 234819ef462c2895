"""Numeric kinematics in numpy (bottom layer), for validating input files without deriving.

The same frames as ``tricept.derive.kinematics`` (spec section 2): ``R_p = R_x(alpha) R_y(beta)``,
``p = R_p [0, 0, r]``, ``o_w = R_p [0, 0, r + d_w]``, ``R_e = R_p R_z(q4) R_y(q5) R_z(q6)``,
``p_e = o_w + R_e [0, 0, d_e]``; SI units, radians. The tests check these against the
generated functions; the harness and the generated C never use them.
"""

from __future__ import annotations

import math
from typing import Protocol, Sequence

import numpy as np


class Geometry(Protocol):
    """What these functions read of a model's geometry (:class:`tricept.model.Geometry` has it):
    structural, so that this module needs nothing from the loader, which imports it."""

    base_joints: Sequence[Sequence[float]]  # a_i, base frame, m
    platform_joints: Sequence[Sequence[float]]  # b_i, platform frame, m
    wrist_offset: float  # d_w, m
    tool_offset: float  # d_e, m


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def platform_rotation(x_p) -> np.ndarray:
    return rot_x(x_p[0]) @ rot_y(x_p[1])


def leg_vectors(geom: Geometry, x_p) -> np.ndarray:
    """Rows ``l_i = p + R_p b_i - a_i``, base frame (Cardan centre to spherical joint)."""
    rp = platform_rotation(x_p)
    b = np.array(geom.platform_joints) + np.array([0.0, 0.0, x_p[2]])
    return b @ rp.T - np.array(geom.base_joints)


def leg_lengths(geom: Geometry, x_p) -> np.ndarray:
    """``q_p = k(x_p)``, m."""
    return np.linalg.norm(leg_vectors(geom, x_p), axis=1)


def passive_angles(geom: Geometry, home_x_p, x_p) -> tuple[np.ndarray, np.ndarray]:
    """The passive joints' swings from the home pose (spec section 4, ``limits.cardan`` and
    ``limits.spherical``), rad, one per leg: ``(cardan, spherical)`` with ``cardan[i]`` the angle
    between the leg axis ``u_i = l_i / q_i`` and its home direction, both in the base frame, and
    ``spherical[i]`` the angle between ``R_p^T u_i`` (the leg seen from the platform) and its home
    value. A leg of zero length (far outside any limit) gives NaN. :func:`passive_angles_grid`
    at one point."""
    return passive_angles_grid(geom, home_x_p, x_p[0], x_p[1], x_p[2])


def passive_angles_grid(geom: Geometry, home_x_p, alpha, beta, r) -> tuple[np.ndarray, np.ndarray]:
    """:func:`passive_angles` over broadcast arrays ``alpha, beta, r`` (rad, rad, m): ``(cardan,
    spherical)`` of shape (..., 3), for maps. Each angle by atan2 of the cross and dot products
    (accurate near 0 and pi, where acos of the dot is not)."""
    a, b, r = np.broadcast_arrays(np.asarray(alpha, float), np.asarray(beta, float), np.asarray(r, float))
    ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
    z = np.zeros_like(a)
    rp = np.stack([np.stack([cb, z, sb], -1), np.stack([sa * sb, ca, -sa * cb], -1),
                   np.stack([-ca * sb, sa, ca * cb], -1)], -2)
    home_rp = platform_rotation(home_x_p)
    home_lv = leg_vectors(geom, home_x_p)
    cardan, spherical = np.empty(a.shape + (3,)), np.empty(a.shape + (3,))
    with np.errstate(invalid="ignore", divide="ignore"):
        for i in range(3):
            u0 = home_lv[i] / np.linalg.norm(home_lv[i])
            local = np.stack([z + geom.platform_joints[i][0], z + geom.platform_joints[i][1],
                              r + geom.platform_joints[i][2]], -1)
            lv = np.einsum("...mk,...k->...m", rp, local) - np.array(geom.base_joints[i])
            u = lv / np.linalg.norm(lv, axis=-1)[..., None]
            v = np.einsum("...mk,...m->...k", rp, u)  # R_p^T u
            for out, w, w0 in ((cardan, u, u0), (spherical, v, home_rp.T @ u0)):
                w0 = np.broadcast_to(w0, w.shape)
                out[..., i] = np.arctan2(np.linalg.norm(np.cross(w, w0), axis=-1), np.einsum("...m,...m->...", w, w0))
    return cardan, spherical


def jac_p_inv(geom: Geometry, x_p) -> np.ndarray:
    """``J_p^-1 = dk/dx_p`` (3x3): row i is ``u_i^T dl_i/dx_p`` with ``u_i`` the unit leg axis."""
    alpha, beta = x_p[0], x_p[1]
    drx = np.array([[0.0, 0.0, 0.0], [0.0, -math.sin(alpha), -math.cos(alpha)],
                    [0.0, math.cos(alpha), -math.sin(alpha)]])
    dry = np.array([[-math.sin(beta), 0.0, math.cos(beta)], [0.0, 0.0, 0.0],
                    [-math.cos(beta), 0.0, -math.sin(beta)]])
    rp_a, rp_b = drx @ rot_y(beta), rot_x(alpha) @ dry
    lv = leg_vectors(geom, x_p)
    out = np.empty((3, 3))
    for i, b in enumerate(geom.platform_joints):
        u = lv[i] / np.linalg.norm(lv[i])
        local = np.array(b) + np.array([0.0, 0.0, x_p[2]])
        out[i] = [u @ (rp_a @ local), u @ (rp_b @ local), u @ platform_rotation(x_p)[:, 2]]
    return out


def rcond(m) -> float:
    """Reciprocal 1-norm condition number of a square matrix (0 for a singular one)."""
    try:
        return float(1.0 / (np.linalg.norm(m, 1) * np.linalg.norm(np.linalg.inv(m), 1)))
    except np.linalg.LinAlgError:
        return 0.0


def tool_pose(geom: Geometry, x) -> tuple[np.ndarray, np.ndarray]:
    """``(p_e, R_e)`` of ``x = (alpha, beta, r, q4, q5, q6)``."""
    rp = platform_rotation(x)
    r_e = rp @ rot_z(x[3]) @ rot_y(x[4]) @ rot_z(x[5])
    p_e = rp[:, 2] * (x[2] + geom.wrist_offset) + r_e[:, 2] * geom.tool_offset
    return p_e, r_e


def jac_e(geom: Geometry, x) -> np.ndarray:
    """The geometric Jacobian ``J_e(x)`` (6x6, linear part first, base frame; spec section 2) of
    the equivalent open chain: revolute alpha about x and beta about ``R_x(alpha) y`` through O,
    prismatic r along ``R_p z``, the wrist's revolutes through ``o_w``."""
    rx, rp = rot_x(x[0]), platform_rotation(x)
    p_e, r_e = tool_pose(geom, x)
    o_w = rp[:, 2] * (x[2] + geom.wrist_offset)
    z5 = rp @ rot_z(x[3])[:, 1]
    out = np.zeros((6, 6))
    for col, (axis, centre) in enumerate([(np.array([1.0, 0.0, 0.0]), np.zeros(3)), (rx[:, 1], np.zeros(3))]):
        out[:3, col], out[3:, col] = np.cross(axis, p_e - centre), axis
    out[:3, 2] = rp[:, 2]
    for col, axis in ((3, rp[:, 2]), (4, z5), (5, r_e[:, 2])):
        out[:3, col], out[3:, col] = np.cross(axis, p_e - o_w), axis
    return out


# Below this value of sin(q5) the closed-form IK treats the wrist as singular (q4 and q6 axes
# aligned) and takes q4 = 0 (here and in N_ik_pose, derive/kinematics.py).
WRIST_SINGULAR_SIN = 1e-9


def pose_ik(geom: Geometry, p_e, r_e) -> np.ndarray:
    """Closed-form ``x`` of a tool pose on the branch ``cos(beta) > 0``, ``q5 in [0, pi]``
    (as ``N_ik_pose``, derive/kinematics.py: at the wrist's singular set ``sin q5 = 0`` it takes
    ``q4 = 0``, and ``q6`` comes from the well-conditioned sum or difference of q4 and q6)."""
    p_e, r_e = np.asarray(p_e, float), np.asarray(r_e, float)
    o_w = p_e - geom.tool_offset * r_e[:, 2]
    r = float(np.linalg.norm(o_w)) - geom.wrist_offset
    alpha = math.atan2(-o_w[1], o_w[2])
    beta = math.atan2(o_w[0], math.hypot(o_w[1], o_w[2]))
    r_w = platform_rotation((alpha, beta)).T @ r_e
    s5 = math.hypot(r_w[0, 2], r_w[1, 2])
    q5 = math.atan2(s5, r_w[2, 2])
    q4 = math.atan2(r_w[1, 2], r_w[0, 2]) if s5 > WRIST_SINGULAR_SIN else 0.0
    if r_w[2, 2] >= 0:
        q6 = math.atan2(r_w[1, 0] - r_w[0, 1], r_w[0, 0] + r_w[1, 1]) - q4
    else:
        q6 = q4 - math.atan2(-(r_w[1, 0] + r_w[0, 1]), r_w[1, 1] - r_w[0, 0])
    q6 = math.atan2(math.sin(q6), math.cos(q6))
    return np.array([alpha, beta, r, q4, q5, q6])


def wrap_angle(angle: float) -> float:
    """``angle`` in [-pi, pi)."""
    return float((angle + math.pi) % (2 * math.pi) - math.pi)


def wrist_branches(x) -> list[np.ndarray]:
    """The two wrist solutions of one pose: ``x`` and ``(q4 + pi, -q5, q6 + pi)``."""
    other = np.array(x, dtype=float)
    other[3], other[4], other[5] = wrap_angle(x[3] + math.pi), -x[4], wrap_angle(x[5] + math.pi)
    return [np.array(x, dtype=float), other]


def quat_to_rot(q) -> np.ndarray:
    """Rotation matrix of a quaternion, scalar first ``(eta, eps_x, eps_y, eps_z)``."""
    w, x, y, z = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def quat_mul(a, b) -> np.ndarray:
    """The Hamilton product ``a b`` of two quaternions, scalar first."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.concatenate([[a[0] * b[0] - a[1:] @ b[1:]], a[0] * b[1:] + b[0] * a[1:] + np.cross(a[1:], b[1:])])


def rot_to_quat(r) -> np.ndarray:
    """Unit quaternion (scalar first, eta >= 0) of a rotation matrix (Shepperd's method)."""
    r = np.asarray(r, float)
    tr = np.trace(r)
    cands = [tr, r[0, 0], r[1, 1], r[2, 2]]
    k = int(np.argmax(cands))
    if k == 0:
        s = 2 * math.sqrt(max(1 + tr, 0.0))
        q = [s / 4, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    elif k == 1:
        s = 2 * math.sqrt(max(1 + r[0, 0] - r[1, 1] - r[2, 2], 0.0))
        q = [(r[2, 1] - r[1, 2]) / s, s / 4, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
    elif k == 2:
        s = 2 * math.sqrt(max(1 + r[1, 1] - r[0, 0] - r[2, 2], 0.0))
        q = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, s / 4, (r[1, 2] + r[2, 1]) / s]
    else:
        s = 2 * math.sqrt(max(1 + r[2, 2] - r[0, 0] - r[1, 1], 0.0))
        q = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, s / 4]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


def task_length(model) -> float:
    """``L = |r + d_w|`` at the model's home (m): the wrist centre's distance from the base joint
    there. It makes J_e dimensionless for its condition number, ``J_s = diag(I/L, I) J_e
    diag(1, 1, L, 1, 1, 1)`` (derive/fused.py: jac_e_inverse; the controller's singular-set switch
    and the workspace sweep), so that the switch does not depend on the unit of length. The sum is
    exact, rounded once."""
    from tricept.model.exact import exact

    return float(abs(exact(model.home[2]) + exact(model.geometry.wrist_offset)))


def task_rcond(model, x) -> float:
    """Reciprocal 1-norm condition of J_e made dimensionless by :func:`task_length`, the number
    the controller's singular-set switch compares with ``min_rcond`` (the generated
    ``N_tool_kinematics``' rcond; derive/fused.py: task_scaled)."""
    length = task_length(model)
    j_s = np.diag([1 / length] * 3 + [1.0] * 3) @ jac_e(model.geometry, x) @ np.diag([1, 1, length, 1, 1, 1])
    return rcond(j_s)
