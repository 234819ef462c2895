"""``tricept calibration-poses``: where to measure, and simulated measurements of a robot as built.

**Poses** (:func:`choose_poses`): CANDIDATES random configurations within every limit (the
passive joints' too) with MARGIN of room, away from the singular sets (``|sin q5| >=
MIN_SIN_Q5``; ``J_p^-1`` no worse conditioned than MIN_RCOND_RATIO of its value at home; with the
exact leg keys every leg axis at least CARDAN_MARGIN_DEG from its Cardan singular set), and whose
leg readings the direct kinematics maps back to them (the solution within the limits nearest
home, as ``tricept calibrate`` picks it). Among them, N are chosen to maximise the observability
index O1 of the identifiable parameters' scaled Jacobian (the D-optimal design: the volume of the
confidence ellipsoid shrinks as ``det(W^T W)`` grows): greedily, then by Fedorov exchanges until no
swap improves ``log det``. Written as the readings an operator drives the robot to (true joint
values minus the model's offsets).

**A robot as built** (:func:`perturbed_parameters`, :func:`simulate_measurements`): the tests'
and the examples' true robot, its instrument and its tracker readings at given poses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tricept.errors import InputError
from tricept.ident import kinematic as kin
from tricept.ident.kinematic import readings_of
from tricept.model import Model, pose
from tricept.model.sampling import random_configurations

CANDIDATES = 1500
MARGIN = 0.01  # m or rad of room inside every limit
MIN_SIN_Q5 = math.sin(0.2)
MIN_RCOND_RATIO = 0.3
CARDAN_MARGIN_DEG = 15.0
DEFAULT_POSES = 50
EXCHANGE_PASSES = 4
HEADER = ["pose", "q1", "q2", "q3", "q4", "q5", "q6", "alpha", "beta", "r"]


@dataclass(frozen=True)
class PoseSet:
    """The chosen poses: ``x`` (N, 6) and the ``readings`` (N, 6) that reach them, the
    identifiable set, the chosen set's observability indices and the median O1 of random sets of
    N candidates (columns scaled by their RMS over the candidates)."""

    x: np.ndarray
    readings: np.ndarray
    identifiability: kin.Identifiability
    indices: dict
    o1_random_median: float
    candidates: int

    @property
    def o1(self) -> float:
        return self.indices["O1"]

    def rows(self) -> np.ndarray:
        k = np.arange(1, len(self.x) + 1)[:, None]
        return np.hstack([k, self.readings, self.x[:, :3]])


def minimum_poses(n_identifiable: int, per_pose: int = 3) -> int:
    """The fewest poses whose equations outnumber the identifiable parameters."""
    return n_identifiable // per_pose + 1


def candidate_poses(model: Model, rng: np.random.Generator, count: int) -> np.ndarray:
    """``count`` random configurations (rows of x) within every limit with MARGIN of room and
    away from the singular sets (module notes): where a calibrated model is meant to work."""
    from tricept.model.loader import cardan_angles_deg

    home_rcond = pose.rcond(pose.jac_p_inv(model.geometry, model.home[:3]))
    out: list[np.ndarray] = []
    while len(out) < count:
        for xi in random_configurations(model, count, rng, min_abs_sin_q5=MIN_SIN_Q5, margin=MARGIN):
            if pose.rcond(pose.jac_p_inv(model.geometry, xi[:3])) < MIN_RCOND_RATIO * home_rcond:
                continue
            if model.legs.exact is not None and \
                    not np.all(cardan_angles_deg(model.geometry, model.legs.exact, xi[:3]) >= CARDAN_MARGIN_DEG):
                continue
            out.append(xi)
    return np.array(out[:count])


def _info_blocks(model: Model, x: np.ndarray, params: kin.Parameters, scale: np.ndarray | None = None):
    """``(J, identifiability, scale)``: the identifiable columns of the Jacobian at ``x``, each
    scaled by ``scale`` (default: :func:`tricept.ident.kinematic.rms_scale` over ``x``)."""
    rho = readings_of(model, x)
    ev = kin.evaluate(model, rho, params, x[:, :3])
    w, unit = kin.scaled_jacobian(ev.jac)
    ident = kin.identifiability(params, w, unit)
    scale = kin.rms_scale(ev.jac) if scale is None else scale
    return (ev.jac * scale[None, None, :])[:, :, list(ident.kept)], ident, scale


def _logdet(m: np.ndarray) -> float:
    sign, value = np.linalg.slogdet(m)
    return value if sign > 0 else -np.inf


def _gains(j: np.ndarray, inv: np.ndarray) -> np.ndarray:
    """``log det(I + J_k M^-1 J_k^T)`` for every candidate k: what adding it adds to ``log det M``."""
    return np.linalg.slogdet(np.eye(3)[None] + (j @ inv) @ j.transpose(0, 2, 1))[1]


def _d_optimal(j: np.ndarray, n: int) -> list[int]:
    """Indices of ``n`` rows of ``j`` (C, 3, p) maximising ``log det sum J_k^T J_k``: greedy
    from a small ridge, then Fedorov exchanges."""
    c, _, p = j.shape
    ridge = 1e-9 * np.eye(p) * float(np.mean(np.einsum("kij,kij->", j, j)) / c)
    chosen: list[int] = []
    info = ridge.copy()
    for _ in range(n):
        inv = np.linalg.inv(info)
        # log det(M + J^T J) - log det M = log det(I + J M^-1 J^T), a 3x3 determinant per candidate.
        gain = _gains(j, inv)
        gain[chosen] = -np.inf
        best = int(np.argmax(gain))
        chosen.append(best)
        info += j[best].T @ j[best]
    current = _logdet(info)
    for _ in range(EXCHANGE_PASSES):
        improved = False
        for slot in range(n):
            out = chosen[slot]
            without = info - j[out].T @ j[out]
            inv = np.linalg.inv(without)
            gain = _gains(j, inv)
            gain[chosen] = -np.inf
            best = int(np.argmax(gain))
            value = _logdet(without) + gain[best]
            if value > current + 1e-9:
                chosen[slot] = best
                info = without + j[best].T @ j[best]
                current = _logdet(info)
                improved = True
        if not improved:
            break
    return chosen


def choose_poses(model: Model, n: int = DEFAULT_POSES, seed: int = 0, target=(0.0, 0.0, 0.0),
                 progress=lambda m: None) -> PoseSet:
    """``n`` measurement poses for ``model`` (module notes), the target at ``target`` (m, in
    the end-effector frame: where the tracker's reflector will be, roughly)."""
    from tricept.native.dk import solve
    from tricept.native.harness_lib import load_harness

    rng = np.random.default_rng(seed)
    params = kin.nominal(model, target=target)
    cand = candidate_poses(model, rng, CANDIDATES)
    j, ident, scale = _info_blocks(model, cand, params)
    least = minimum_poses(len(ident.kept))
    if n < least:
        raise InputError(f"--n {n}: at least {least} poses are needed for the {len(ident.kept)} identifiable "
                         "parameters (3 equations each, more equations than parameters)")
    if n > len(cand):
        raise InputError(f"--n {n}: at most {len(cand)} poses can be chosen from the {len(cand)} candidates "
                         "found within the limits")
    progress(f"choosing {n} of {len(cand)} candidate poses for {len(ident.kept)} identifiable parameters")
    h = load_harness(model, progress)
    usable = np.ones(len(cand), bool)
    while True:
        idx = np.flatnonzero(usable)
        chosen = [int(idx[k]) for k in _d_optimal(j[idx], n)]
        # The direct kinematics must lead back to each pose (the nearest solution to home within limits).
        bad = []
        q_p = model.calibration.joints(readings_of(model, cand[chosen]))[:, :3]
        for k, q in zip(chosen, q_p):
            x_p = solve(h, q).nearest_within(model.home[:3])
            if x_p is None or np.max(np.abs(x_p - cand[k, :3])) > 1e-7:
                bad.append(k)
        if not bad:
            break
        usable[bad] = False
        if usable.sum() < n:
            raise InputError(f"--n {n}: only {usable.sum()} candidate poses are reached back by the direct kinematics")
    chosen = sorted(chosen)
    x = cand[chosen]

    def indices(rows: np.ndarray) -> dict[str, float]:
        flat = rows.reshape(-1, rows.shape[-1])
        return kin.observability(np.linalg.svd(flat, compute_uv=False), flat.shape[0])

    rand = [indices(j[rng.choice(len(cand), n, replace=False)])["O1"] for _ in range(20)]
    chosen_ident = _info_blocks(model, x, params, scale)[1]
    return PoseSet(x, readings_of(model, x), chosen_ident, indices(j[chosen]), float(np.median(rand)), len(cand))


# --------------------------------------------------------------------------- a robot as built


def perturbed_parameters(model: Model, rng: np.random.Generator, joints: float = 0.5e-3, lengths: float = 0.2e-3,
                         legs: float = 0.5e-3, wrist: float = 1e-3, target=(0.03, 0.04, 0.0),
                         instrument_distance: float = 3.0) -> kin.Parameters:
    """A robot as built: ``model``'s parameters with uniform errors of up to ``joints`` (m) on every
    a_i and b_i coordinate, ``lengths`` on d_w and d_e, ``legs`` on the leg offsets and ``wrist``
    (rad) on the wrist offsets; an instrument at a random orientation ``instrument_distance`` m
    away; the target at ``target`` in the end-effector frame (5 cm off the tool axis by default)."""
    p = kin.nominal(model, target=target)
    th = p.theta
    th[15:33] += rng.uniform(-joints, joints, 18)
    th[33:35] += rng.uniform(-lengths, lengths, 2)
    th[9:12] += rng.uniform(-legs, legs, 3)
    th[12:15] += rng.uniform(-wrist, wrist, 3)
    q = rng.normal(size=4)
    r_i = pose.quat_to_rot(q / np.linalg.norm(q))
    direction = rng.normal(size=3)
    th[3:6] = instrument_distance * direction / np.linalg.norm(direction)
    return kin.Parameters(th, r_i, None)


def simulate_measurements(model: Model, truth: kin.Parameters, readings: np.ndarray, noise: float,
                          rng: np.random.Generator, x_p_guess: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(m, x_p)``: the tracker's readings (N, 3) of the true robot ``truth`` (a
    :func:`perturbed_parameters`) at the joint ``readings`` (N, 6), with Gaussian noise of
    ``noise`` (m) on each coordinate, and the true robot's ``x_p`` there (from the nominal
    ``model``'s pose, or ``x_p_guess``)."""
    readings = np.atleast_2d(readings)
    if x_p_guess is None:
        q = model.calibration.joints(readings)
        x_p_guess = np.array([_nominal_x_p(model, qi[:3]) for qi in q])
    ev = kin.evaluate(model, readings, truth, x_p_guess)
    return ev.m + rng.normal(scale=noise, size=ev.m.shape), ev.x_p


def _nominal_x_p(model: Model, q_p) -> np.ndarray:
    """The nominal model's ``x_p`` for true leg lengths ``q_p`` by Newton's method from home."""
    x = np.array(model.home[:3], float)
    for _ in range(50):
        r = pose.leg_lengths(model.geometry, x) - q_p
        if np.max(np.abs(r)) < 1e-14:
            break
        x = x - np.linalg.solve(pose.jac_p_inv(model.geometry, x), r)
    return x
