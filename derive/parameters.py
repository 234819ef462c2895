"""The standard inertial parameters of a model: the vector ``pi`` that the dynamics is linear in.

Every arm body of the spec's table (section 3) has ten, about its own frame's origin and in its
own frame, in Pinocchio's order (``pinocchio.Inertia.toDynamicParameters``)::

    m, mx, my, mz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz

``(mx, my, mz) = m com`` (kg m) and ``I = I_com + m S(com)^T S(com)`` (kg m^2): the inertia about
the frame origin, not about the centre of mass. Then the legs, which are identical (one set of
numbers for the three, as the model file has):

- the approximate model: ``piston.m`` (the point mass at each ``b_i``) and ``cylinder.m`` (at each
  ``a_i``, which never moves: its column of the regressor is zero);
- with the exact leg keys (spec 3b), each leg body about its joint in the leg frame: the piston
  about the spherical joint, the cylinder about the Cardan centre, each ``m, mz, Ixx, Ixy, Iyy,
  Ixz, Iyz, Izz``. A leg body's centre of mass lies on the leg axis (spec 4), so its first moment
  is ``mz`` alone: ``m l`` with ``l`` the model's ``piston_com`` or ``cylinder_com``.

The functions here are linear algebra on numbers: no symbols, no derivation. They compute in
exact rationals from the model file's decimal strings (:mod:`tricept.model.exact`): the ``*_exact``
functions and the linear forms (:func:`selector` and what builds on it) return object arrays
of exact values; :func:`standard_values` is their correctly rounded float image.
"""

from __future__ import annotations

import numpy as np

from tricept.model import Body, Model
from tricept.model.exact import exact, exact_array, exact_eye, exact_zeros, rounded

ARM_BODIES = ("gimbal", "sleeve", "platform", "wrist1", "wrist2", "wrist3")
BODY_PARAMETERS = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
LEG_BODY_PARAMETERS = ("m", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
# (row, column) of the inertia entries in BODY_PARAMETERS[4:] order.
INERTIA_ENTRIES = ((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2))
UNITS = {"m": "kg", "mx": "kg m", "my": "kg m", "mz": "kg m"}


def point_inertia(mass, point) -> np.ndarray:
    """Rotational inertia of a point mass about the origin, ``m S(c)^T S(c)`` (the parallel-axis
    term). Exact (an object array) when ``point`` is, in floats otherwise."""
    point = np.asarray(point)
    if point.dtype != object:
        point = point.astype(float)
        return mass * (point @ point * np.eye(3) - np.outer(point, point))
    return mass * (point @ point * exact_eye() - np.outer(point, point))


def to_vector(mass, first_moment, inertia) -> np.ndarray:
    """``(m, h, I)`` -> the ten numbers of BODY_PARAMETERS (any trailing axes ride along)."""
    h, i = np.asarray(first_moment), np.asarray(inertia)
    return np.stack([np.asarray(mass), h[0], h[1], h[2]] + [i[r, c] for r, c in INERTIA_ENTRIES])


def from_vector(v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ten numbers of BODY_PARAMETERS -> ``(m, h, I)`` (the inverse of :func:`to_vector`)."""
    v = np.asarray(v)
    inertia = np.empty((3, 3) + v.shape[1:], dtype=v.dtype)
    for k, (r, c) in enumerate(INERTIA_ENTRIES):
        inertia[r, c] = inertia[c, r] = v[4 + k]
    return v[0], v[1:4], inertia


def body_vector(body: Body) -> np.ndarray:
    """A body of the model file (mass, centre of mass, inertia about it) as its ten standard
    parameters, exact (an object array of Fractions)."""
    mass, com = exact(body.mass), exact_array(body.com)
    return to_vector(mass, mass * com, exact_inertia_matrix(body.inertia) + point_inertia(mass, com))


def exact_inertia_matrix(six) -> np.ndarray:
    """The model file's ``[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]`` as an exact symmetric 3x3."""
    ixx, iyy, izz, ixy, ixz, iyz = (exact(v) for v in six)
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=object)


def _leg_body_vector(mass: float, com: float, inertia) -> np.ndarray:
    """A leg body with its centre of mass ``com`` along the leg axis from its joint, as
    LEG_BODY_PARAMETERS about the joint (leg frame), exact; ``inertia`` in the model file's six."""
    v = body_vector(Body(mass, (0, 0, com), inertia))
    return np.concatenate([v[:1], v[3:]])


def _six(inertia: np.ndarray) -> tuple[float, ...]:
    """3x3 -> the model file's ``[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]``."""
    i = np.asarray(inertia, float)
    return (i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2])


def standard_names(model: Model) -> tuple[str, ...]:
    """Names of the standard parameters, ``body.parameter``, in the order of ``pi``."""
    names = [f"{b}.{p}" for b in ARM_BODIES for p in BODY_PARAMETERS]
    if model.legs.exact is None:
        return tuple(names + ["piston.m", "cylinder.m"])
    return tuple(names + [f"{b}.{p}" for b in ("piston", "cylinder") for p in LEG_BODY_PARAMETERS])


def standard_values(model: Model) -> np.ndarray:
    """The model file's standard parameters ``pi`` (SI units, the order of :func:`standard_names`),
    each the correctly rounded value of :func:`standard_values_exact`."""
    return rounded(standard_values_exact(model))


def standard_values_exact(model: Model) -> np.ndarray:
    """``pi`` in exact rationals from the model file's decimal strings (an object array)."""
    arm = [body_vector(model.body(b)) for b in ARM_BODIES]
    legs, ex = model.legs, model.legs.exact
    if ex is None:
        return np.concatenate(arm + [exact_array([legs.piston_mass, legs.cylinder_mass])])
    return np.concatenate(arm + [_leg_body_vector(legs.piston_mass, ex.piston_com, ex.piston_inertia),
                                 _leg_body_vector(legs.cylinder_mass, ex.cylinder_com, ex.cylinder_inertia)])


def index(model: Model, name: str) -> int:
    """Position of the standard parameter ``name`` in ``pi``."""
    return standard_names(model).index(name)


def selector(model: Model, names: tuple[str, ...]) -> np.ndarray:
    """The 0/1 matrix (len(names) x n_p) that picks ``names`` out of ``pi``: a linear form over ``pi``
    for each of them (exact: an object array of ints)."""
    all_names = standard_names(model)
    out = exact_zeros((len(names), len(all_names)))
    for row, name in enumerate(names):
        out[row, all_names.index(name)] = 1
    return out


def body_forms(model: Model, body: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(m, h, I)`` of an arm body as linear forms over ``pi``: shapes (n_p,), (3, n_p), (3, 3, n_p)."""
    return from_vector(selector(model, tuple(f"{body}.{p}" for p in BODY_PARAMETERS)))


def leg_forms(model: Model) -> np.ndarray:
    """The exact legs' :class:`tricept.derive.legs.LegInertia` entries but the piston's mass, as
    linear forms over ``pi`` (7 x n_p): ``h_p, h_c`` and the summed rotational inertia about the
    joints in INERTIA_ENTRIES order (the piston's plus the cylinder's: they turn together). The
    piston's mass moves with ``s`` alone, as a point mass at ``b_i`` on the platform would, so
    the chain carries it (:func:`tricept.derive.rnea.chain_forms`)."""
    rows = [selector(model, ("piston.mz", "cylinder.mz"))]
    rows.append(selector(model, tuple(f"piston.{p}" for p in LEG_BODY_PARAMETERS[2:]))
                + selector(model, tuple(f"cylinder.{p}" for p in LEG_BODY_PARAMETERS[2:])))
    return np.vstack(rows)


def vector_to_body(v: np.ndarray) -> Body:
    """Ten standard parameters -> a body of the model file (mass, centre of mass, inertia about it).
    Needs ``m > 0``; the body is physical when its pseudo-inertia is positive semi-definite."""
    m, h, i = from_vector(np.asarray(v, float))
    com = h / m
    return Body(float(m), tuple(float(c) for c in com), _six(i - point_inertia(m, com)))  # type: ignore[arg-type]


def leg_vector_to_body(v: np.ndarray) -> tuple[float, float, tuple[float, ...]]:
    """LEG_BODY_PARAMETERS -> (mass, centre of mass along the leg, inertia about it, model file order)."""
    m, mz = float(v[0]), float(v[1])
    body = vector_to_body(np.concatenate([[m, 0.0, 0.0, mz], v[2:]]))
    return m, body.com[2], body.inertia
