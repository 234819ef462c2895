"""The kinematic parameters of calibration: the vector, its measurement model, what can be identified.

Spec section 8 lists the parameters; :mod:`tricept.derive.calibration` derives the measurement
``m(rho; theta)`` of a target on the tool and its Jacobian by the implicit-function theorem.
This module evaluates them over many poses (CasADi's SX virtual machine, mapped: see
docs/calibration.md for why not generated C), converts between ``theta`` and model files, and
finds the identifiable set:

- **Scaled identification Jacobian** ``W = diag(1/sigma) J D``: rows weighted by the
  measurements' standard deviations, each column ``j`` scaled by ``D_j = 1/|J_j|`` (its norm over
  the poses), so that metres, radians and a parameter's lever arm do not decide the rank.
- **Identifiable set** (:func:`identifiability`): the QR factorisation of ``W`` with its columns
  in PARAMETERS' priority order, re-orthogonalised Gram-Schmidt as the base inertial parameters
  are found (``tricept.derive.regressor``): a column is kept when what it adds to the span of the
  kept ones, ``|R_jj|``, is above KEEP_TOLERANCE, and otherwise it is a combination of them and
  stays at its nominal value. The singular values of ``W`` give the observability indices
  O1 to O5 of Sun and Hollerbach (2008).
- **The structural gauges** (GAUGES): the four exact symmetries of the class that no set of tool
  positions can tell apart, each an exact transformation of ``theta`` (:func:`to_gauge`), so that
  a true robot can be compared with a calibrated one in the same gauge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from tricept.derive.calibration import BASE_JOINTS, measurement_functions, parameter_names, priority
from tricept.errors import RunError
from tricept.model import Calibration, Geometry, Model, cache_key
from tricept.model import pose as pose_np

# A column is identifiable when its scaled residual after the kept columns (|R_jj| of the QR
# with unit columns) is above this. The four structural gauges leave 1e-12 or less on any pose
# set; an identifiable parameter of a sensible pose set leaves 1e-3 or more (docs/calibration.md
# has the spectrum), so the decision does not sit near a number that rounding can move.
KEEP_TOLERANCE = 1e-7
DK_TOLERANCE = 1e-13  # m, leg closure of the direct kinematics
DK_ITERATIONS = 30

_FUNCTIONS: dict[tuple, dict[str, ca.Function]] = {}


def functions(model: Model, orientation: bool = False) -> dict[str, ca.Function]:
    """:func:`tricept.derive.calibration.measurement_functions`, built once per process."""
    key = cache_key(model) + (orientation,)
    if key not in _FUNCTIONS:
        _FUNCTIONS[key] = measurement_functions(model, orientation)
    return _FUNCTIONS[key]


def _skew(v) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rotvec_to_rot(v) -> np.ndarray:
    """``exp(S(v))`` by Rodrigues' formula."""
    v = np.asarray(v, float)
    angle = float(np.linalg.norm(v))
    k = _skew(v / angle) if angle > 0 else np.zeros((3, 3))
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def rot_to_rotvec(r) -> np.ndarray:
    """The rotation vector of ``r`` (angle below pi)."""
    q = pose_np.rot_to_quat(r)
    s = float(np.linalg.norm(q[1:]))
    return np.zeros(3) if s == 0 else q[1:] * (2 * math.atan2(s, q[0]) / s)


@dataclass
class Parameters:
    """A point of the calibration's parameter space: ``theta`` (the names of
    :func:`tricept.derive.calibration.parameter_names`; its instrument rotation vector is kept 0,
    the rotation itself in ``r_i``) and, with orientation measurements, the target frame ``r_s``."""

    theta: np.ndarray
    r_i: np.ndarray  # 3x3, instrument from base: m = r_i p + t_i
    r_s: np.ndarray | None = None  # 3x3, target frame in the end-effector frame

    @property
    def orientation(self) -> bool:
        return self.r_s is not None

    @property
    def names(self) -> tuple[str, ...]:
        return parameter_names(self.orientation)

    def value(self, name: str) -> float:
        return float(self.theta[self.names.index(name)])

    @property
    def t_i(self) -> np.ndarray:
        return self.theta[3:6].copy()

    @property
    def target(self) -> np.ndarray:
        return self.theta[6:9].copy()

    def moved(self, step: np.ndarray) -> "Parameters":
        """``theta + step``, the rotation-vector parts folded into ``r_i`` and ``r_s``
        (``R_I exp(S(phi))``, ``R_s exp(S(psi))``) and set back to 0."""
        theta = self.theta + step
        r_i = self.r_i @ rotvec_to_rot(theta[:3])
        theta[:3] = 0.0
        r_s = None
        if self.r_s is not None:
            r_s = self.r_s @ rotvec_to_rot(theta[35:38])
            theta[35:38] = 0.0
        return Parameters(theta, r_i, r_s)

    def copy(self) -> "Parameters":
        return Parameters(self.theta.copy(), self.r_i.copy(), None if self.r_s is None else self.r_s.copy())


def nominal(model: Model, r_i=None, t_i=(0.0, 0.0, 0.0), target=(0.0, 0.0, 0.0), r_s=None,
            orientation: bool = False) -> Parameters:
    """The model's parameters (its geometry and calibration offsets) with an instrument
    ``m = r_i p + t_i`` and a target at ``target`` in the end-effector frame."""
    g = model.geometry
    theta = np.concatenate([np.zeros(3), t_i, target, model.calibration.offsets, np.ravel(g.base_joints),
                            np.ravel(g.platform_joints), [g.wrist_offset, g.tool_offset],
                            np.zeros(3) if orientation else []]).astype(float)
    r_i = np.eye(3) if r_i is None else np.asarray(r_i, float)
    if orientation and r_s is None:
        r_s = np.eye(3)
    return Parameters(theta, r_i, None if not orientation else np.asarray(r_s, float))


def robot_model(model: Model, params: Parameters) -> Model:
    """``model`` with the geometry and joint offsets of ``params`` (the instrument and target
    belong to the measurement and are not part of it); its ``sha256`` is left empty: the hash of
    a model is of its file, which the caller writes."""
    th = params.theta
    geometry = Geometry(tuple(tuple(float(v) for v in th[15 + 3 * i:18 + 3 * i]) for i in range(3)),
                        tuple(tuple(float(v) for v in th[24 + 3 * i:27 + 3 * i]) for i in range(3)),
                        float(th[33]), float(th[34]))
    calibration = Calibration(tuple(float(v) for v in th[9:12]), tuple(float(v) for v in th[12:15]))
    return replace(model, geometry=geometry, calibration=calibration, sha256="")


def readings_of(model: Model, x: np.ndarray) -> np.ndarray:
    """The readings (N, 6) at which ``model`` is at the configurations ``x`` (N, 6): the true
    joint values (leg lengths k(x_p), wrist angles) less the model's calibration offsets."""
    q = np.array([pose_np.leg_lengths(model.geometry, xi[:3]) for xi in np.atleast_2d(x)])
    return np.column_stack([q, np.atleast_2d(x)[:, 3:]]) - np.array(model.calibration.offsets)


# --------------------------------------------------------------------------- evaluation


@dataclass
class Evaluation:
    """The measurement model at every pose: ``x_p`` (N, 3), ``m`` (N, 3), ``jac`` (N, 3, n)
    and, with orientation, ``r_pred`` (N, 3, 3) and ``jac_r`` (N, 3, n)."""

    x_p: np.ndarray
    m: np.ndarray
    jac: np.ndarray
    r_pred: np.ndarray | None = None
    jac_r: np.ndarray | None = None


class DirectKinematicsError(RunError):
    """Newton's method on the closure did not converge at some rows (``rows``, 0-based)."""

    def __init__(self, rows: list[int], residual: float):
        self.rows = rows
        super().__init__(f"the direct kinematics did not converge at {len(rows)} pose(s) (leg residual "
                         f"{residual:.3g} m)")


def solve_dk(model: Model, rho: np.ndarray, params: Parameters, x_p0: np.ndarray) -> np.ndarray:
    """``x_p`` (N, 3) solving ``k(x_p; a, b) = rho_p + delta_p`` for every row of ``rho`` (N, 6),
    by Newton's method from ``x_p0`` (N, 3). Raises :class:`DirectKinematicsError`."""
    f = functions(model, params.orientation)["dk_step"]
    n = len(rho)
    mapped = f.map(n)
    theta = np.repeat(params.theta[:, None], n, axis=1)
    x = np.asarray(x_p0, float).T.copy()
    res = np.full(n, np.inf)
    for _ in range(DK_ITERATIONS):
        nxt, r = mapped(np.asarray(rho, float)[:, :3].T, x, theta)
        res = np.array(r).ravel()
        if np.all(res <= DK_TOLERANCE):
            break
        x = np.array(nxt)
    bad = [int(k) for k in np.flatnonzero(~(res <= DK_TOLERANCE))]
    if bad:
        raise DirectKinematicsError(bad, float(np.nanmax(np.where(np.isfinite(res), res, np.inf))))
    return x.T


def evaluate(model: Model, rho: np.ndarray, params: Parameters, x_p0: np.ndarray) -> Evaluation:
    """The measurement model at every row of ``rho`` (N, 6): the direct kinematics from ``x_p0``,
    then ``m`` and its Jacobian (module notes)."""
    x_p = solve_dk(model, rho, params, x_p0)
    f = functions(model, params.orientation)["measure"]
    n = len(rho)
    args = [np.asarray(rho, float).T, x_p.T, np.repeat(params.theta[:, None], n, axis=1),
            np.tile(params.r_i, (1, n))]
    if params.orientation:
        args.append(np.tile(params.r_s, (1, n)))
    out = f.map(n)(*args)
    k = len(params.theta)
    m = np.array(out[0]).T
    jac = np.array(out[1]).reshape(3, n, k).transpose(1, 0, 2)
    if not params.orientation:
        return Evaluation(x_p, m, jac)
    r_pred = np.array(out[2]).reshape(3, n, 3).transpose(1, 0, 2)
    jac_r = np.array(out[3]).reshape(3, n, k).transpose(1, 0, 2)
    return Evaluation(x_p, m, jac, r_pred, jac_r)


def rotation_residual(r_meas: np.ndarray, r_pred: np.ndarray) -> np.ndarray:
    """(N, 3): the rotation vector of ``R_pred^T R_meas`` (in the target frame), what the
    prediction must turn by to match the measurement."""
    return np.array([rot_to_rotvec(p.T @ m) for m, p in zip(r_meas, r_pred)])


# --------------------------------------------------------------------------- identifiability


@dataclass(frozen=True)
class Gauge:
    """An exact symmetry of the measurement model: moving ``theta`` along it changes no tool
    position. ``fixes`` is the parameter that the priority order leaves at its nominal value."""

    name: str
    meaning: str
    fixes: str


@dataclass(frozen=True)
class Identifiability:
    """What a pose set identifies. ``kept``/``dropped`` index the parameters (``names``);
    ``dependence[j]`` says which kept ones a dropped column is a combination of; ``gauges``
    names the structural symmetries among the dropped ones; ``residuals`` is each column's
    ``|R_jj|``; ``singular_values`` are those of the kept scaled columns."""

    names: tuple[str, ...]
    kept: tuple[int, ...]
    dropped: tuple[int, ...]
    residuals: np.ndarray
    scale: np.ndarray
    singular_values: np.ndarray
    rows: int
    dependence: dict[int, tuple[str, ...]] = field(default_factory=dict)
    gauges: dict[int, Gauge] = field(default_factory=dict)

    @property
    def kept_names(self) -> tuple[str, ...]:
        return tuple(self.names[j] for j in self.kept)

    @property
    def dropped_names(self) -> tuple[str, ...]:
        return tuple(self.names[j] for j in self.dropped)

    def indices(self) -> dict[str, float]:
        """:func:`observability` of ``singular_values`` over ``rows``."""
        return observability(self.singular_values, self.rows)

    def describe_dropped(self) -> list[str]:
        """One line per parameter kept at its nominal value, saying why."""
        out = []
        for j in self.dropped:
            g = self.gauges.get(j)
            if g is not None:
                out.append(f"{self.names[j]}: {g.meaning}")
            elif self.dependence.get(j):
                out.append(f"{self.names[j]}: a combination of {', '.join(self.dependence[j])} on these poses")
            else:
                out.append(f"{self.names[j]}: no effect on the measurements at these poses")
        return out


def observability(singular_values: np.ndarray, rows: int) -> dict[str, float]:
    """Sun and Hollerbach's observability indices of a scaled identification Jacobian with
    ``rows`` rows and these singular values (largest first): O1 (their geometric mean over
    sqrt(rows): D-optimality), O2 (inverse condition number), O3 (the smallest), O4 (O3 * O2,
    noise amplification) and O5 (1 / sum of 1/sigma_i). Comparable between pose sets when the
    columns are scaled by a fixed :func:`rms_scale`."""
    s = np.asarray(singular_values, float)
    if not len(s) or s[-1] <= 0:
        return {"O1": 0.0, "O2": 0.0, "O3": 0.0, "O4": 0.0, "O5": 0.0}
    return {"O1": float(np.exp(np.mean(np.log(s))) / math.sqrt(rows)), "O2": float(s[-1] / s[0]),
            "O3": float(s[-1]), "O4": float(s[-1] ** 2 / s[0]), "O5": float(1.0 / np.sum(1.0 / s))}


def rms_scale(jac: np.ndarray) -> np.ndarray:
    """Per column, 1 / (the column's RMS over the rows of ``jac`` (..., n)): a parameter's typical
    effect on one measured coordinate becomes 1. Taken once from many random poses, it makes the
    observability indices of different pose sets comparable (a zero column keeps 1)."""
    w = jac.reshape(-1, jac.shape[-1])
    rms = np.sqrt(np.mean(w ** 2, axis=0))
    return np.where(rms > 0, 1.0 / np.where(rms > 0, rms, 1.0), 1.0)


GAUGES = (
    Gauge("base rotation about x",
          "the base frame's turn about the alpha axis (alpha's zero): the instrument's rotation absorbs it",
          fixes=""),  # the last Cardan coordinate it moves: see gauge_generators
    Gauge("platform origin along the radial link",
          "where the platform frame sits on the radial link (r's zero): moving it with the b_i and d_w changes nothing",
          fixes="d_w"),
    Gauge("tool length", "only d_e + target_z is seen: the tool point's place on the tool axis is a convention",
          fixes="d_e"),
    Gauge("q6 zero", "q6's zero turns the target about the tool axis as the target's own angle does", fixes="offset_q6"),
)


def gauge_generators(params: Parameters) -> list[np.ndarray]:
    """The infinitesimal generators (in ``theta``) of the GAUGES at ``params``, in order."""
    names = params.names
    th = params.theta
    n = len(th)
    ix = {k: i for i, k in enumerate(names)}
    out = []
    # Base frame turned by eps about x: a_i -> R_x(-eps) a_i, R_I -> R_I R_x(eps) (phi_x = eps).
    g = np.zeros(n)
    g[ix["instrument_rx"]] = 1.0
    for i in range(3):
        ay, az = th[ix[f"a{i + 1}_y"]], th[ix[f"a{i + 1}_z"]]
        g[ix[f"a{i + 1}_y"]], g[ix[f"a{i + 1}_z"]] = az, -ay
    out.append(g)
    # b_i -> b_i + c e_z, r -> r - c, d_w -> d_w + c.
    g = np.zeros(n)
    for i in range(3):
        g[ix[f"b{i + 1}_z"]] = 1.0
    g[ix["d_w"]] = 1.0
    out.append(g)
    g = np.zeros(n)
    g[ix["d_e"]], g[ix["target_z"]] = 1.0, -1.0
    out.append(g)
    # q6 -> q6 + eps, s -> R_z(-eps) s (and the target frame R_s -> R_z(-eps) R_s: psi = -R_s^T e_z eps).
    g = np.zeros(n)
    g[ix["offset_q6"]] = 1.0
    g[ix["target_x"]], g[ix["target_y"]] = th[ix["target_y"]], -th[ix["target_x"]]
    if params.r_s is not None:
        g[35:38] = -params.r_s.T @ np.array([0.0, 0.0, 1.0])
    out.append(g)
    return out


def base_fix(params: Parameters) -> str:
    """The Cardan coordinate that fixes the base rotation gauge: the last one (in priority
    order) that the turn moves, which is a3_z unless a_3 lies on the x axis' line."""
    names = params.names
    g = gauge_generators(params)[0]
    moved = [names[j] for j in range(len(names)) if names[j] in BASE_JOINTS and abs(g[j]) > 0]
    return moved[-1]


def scaled_jacobian(jac: np.ndarray, sigma: np.ndarray | None = None, scale: np.ndarray | None = None):
    """``(W, D)``: the stacked Jacobian (rows of every pose) weighted by ``1/sigma`` per row and
    scaled per column by ``D`` (default: the inverse column norms; a zero column keeps 1)."""
    w = jac.reshape(-1, jac.shape[-1])
    if sigma is not None:
        w = w / np.asarray(sigma, float).reshape(-1)[:, None]
    if scale is None:
        norms = np.linalg.norm(w, axis=0)
        scale = np.where(norms > 0, 1.0 / np.where(norms > 0, norms, 1.0), 1.0)
    return w * scale[None, :], scale


def identifiability(params: Parameters, w: np.ndarray, scale: np.ndarray,
                    free: tuple[int, ...] | None = None) -> Identifiability:
    """The identifiable set of the scaled Jacobian ``w`` (module notes), among the columns
    ``free`` (default: all), in priority order."""
    names = params.names
    n = w.shape[1]
    free = tuple(range(n)) if free is None else tuple(free)
    free = tuple(j for j in priority(names) if j in free)
    basis = np.zeros((w.shape[0], 0))
    kept, dropped = [], []
    residuals = np.zeros(n)
    for j in free:
        col = w[:, j]
        norm = float(np.linalg.norm(col))
        if norm == 0:
            dropped.append(j)
            continue
        col = col / norm
        res = col - basis @ (basis.T @ col)
        res -= basis @ (basis.T @ res)  # twice is enough
        residuals[j] = float(np.linalg.norm(res))
        if residuals[j] > KEEP_TOLERANCE:
            kept.append(j)
            basis = np.column_stack([basis, res / residuals[j]])
        else:
            dropped.append(j)
    dependence = {}
    for j in dropped:
        if not np.linalg.norm(w[:, j]):
            continue
        coef, *_ = np.linalg.lstsq(w[:, kept], w[:, j], rcond=None)
        big = np.flatnonzero(np.abs(coef) > 1e-6 * np.abs(coef).max())
        dependence[j] = tuple(names[kept[k]] for k in big)
    gauges = {}
    fixes = {g.fixes or base_fix(params): g for g in GAUGES}
    gens = gauge_generators(params)
    for j in dropped:
        g = fixes.get(names[j])
        if g is not None:
            gen = gens[GAUGES.index(g)] / scale  # in the scaled columns' coordinates
            if np.linalg.norm(w @ gen) <= 1e-6 * np.linalg.norm(gen) * max(1.0, np.linalg.norm(w, 2)):
                gauges[j] = g
    sv = np.linalg.svd(w[:, kept], compute_uv=False) if kept else np.zeros(0)
    return Identifiability(names, tuple(sorted(kept)), tuple(sorted(dropped)), residuals, scale, sv, w.shape[0], dependence, gauges)


def to_gauge(params: Parameters, fixed: dict[str, float]) -> Parameters:
    """``params`` moved along the GAUGES, exactly (finite transformations, not the generators),
    until each gauge's fixed parameter has the value ``fixed[name]``: the same robot and
    measurements in the calibrated model's gauge, for comparing a true robot with an estimate.
    ``fixed`` holds the four gauges' fixed parameters (GAUGES, :func:`base_fix`)."""
    p = params.copy()
    th = p.theta
    ix = {k: i for i, k in enumerate(p.names)}
    # Base turn: a_i -> R_x(-eps) a_i, R_I -> R_I R_x(eps), with eps putting the fixed coordinate in place.
    base = base_fix(params)
    k = int(base[1]) - 1
    ay, az = th[ix[f"a{k + 1}_y"]], th[ix[f"a{k + 1}_z"]]
    rho, ang = math.hypot(ay, az), math.atan2(az, ay)
    target = fixed[base] / rho
    if not abs(target) <= 1:
        raise ValueError(f"{base} = {fixed[base]} is out of reach of a turn of a_{k + 1} about x")
    if base.endswith("_z"):  # rotated (ay, az) = rho (cos(ang - eps), sin(ang - eps))
        options = (math.asin(target), math.pi - math.asin(target))
    else:
        options = (math.acos(target), -math.acos(target))
    new = min(options, key=lambda v: abs(pose_np.wrap_angle(v - ang)))
    eps = pose_np.wrap_angle(ang - new)
    rx = pose_np.rot_x(-eps)
    for i in range(3):
        a = rx @ th[ix[f"a{i + 1}_x"]:ix[f"a{i + 1}_x"] + 3]
        th[ix[f"a{i + 1}_x"]:ix[f"a{i + 1}_x"] + 3] = a
    p.r_i = p.r_i @ pose_np.rot_x(eps)
    # Platform origin: b_iz + c, d_w + c.
    c = fixed["d_w"] - th[ix["d_w"]]
    for i in range(3):
        th[ix[f"b{i + 1}_z"]] += c
    th[ix["d_w"]] += c
    # Tool length: d_e + target_z constant.
    c = fixed["d_e"] - th[ix["d_e"]]
    th[ix["d_e"]] += c
    th[ix["target_z"]] -= c
    # q6's zero: q6 -> q6 + eps, s -> R_z(-eps) s, R_s -> R_z(-eps) R_s.
    eps = fixed["offset_q6"] - th[ix["offset_q6"]]
    th[ix["offset_q6"]] += eps
    rz = pose_np.rot_z(-eps)
    th[6:9] = rz @ th[6:9]
    if p.r_s is not None:
        p.r_s = rz @ p.r_s
    return p

