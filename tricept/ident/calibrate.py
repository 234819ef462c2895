"""``tricept calibrate``: the geometry and joint offsets of a robot from measured target positions.

docs/calibration.md has the method, a procedure for a technician and the measured accuracy.
In short (spec section 8):

1. **Measurements** (:func:`read_measurements`): ``q1..q6`` (joint readings), ``mx, my, mz``
   (the target in the instrument frame, m), optionally ``mqw, mqx, mqy, mqz`` (the target frame's
   orientation, scalar first) and ``sigma`` (m). Refused with one line: a missing column, a
   non-finite number, a non-positive sigma, a quaternion that is not unit (within
   QUATERNION_TOLERANCE), readings outside the limits (with the model's offsets added), a row
   whose leg readings have no direct-kinematics solution within the nominal model's limits.
2. **The nominal fit** (:func:`register`, then :func:`fit` on the instrument and target only):
   the instrument transform by Horn's closed-form registration of the nominal robot's tool points
   on the measured ones, alternated with the target offset's linear least squares; then
   Levenberg-Marquardt on those nine (or twelve) parameters. Its residuals are "before".
3. **Identifiable set** (:func:`tricept.ident.kinematic.identifiability`) on the measured poses; it
   must contain the structural set (the same on STRUCTURAL_POSES random poses), otherwise the
   poses leave parameters unidentifiable and are refused, naming them; too few poses for it are
   refused too.
4. **Levenberg-Marquardt** (:func:`fit`) on the identifiable set from the nominal fit, with
   Huber's loss on each pose's standardised distance (HUBER_K), weights ``1/sigma``; the
   outliers (distance above OUTLIER_K) are reported. The covariance is
   ``s^2 (A^T A)^-1`` of the weighted problem, ``s^2`` the reduced chi-square (at least 1 when
   ``sigma`` is given, so that an optimistic sigma does not make optimistic standard deviations).
5. **Output**: the calibrated model file (the nominal one's bodies, limits and home; new
   ``[geometry]`` and ``[calibration]``), its ``.meta.json`` sidecar (standard deviations,
   residuals before and after, the instrument transform and the target offset), optional plots.
"""

from __future__ import annotations

import math
import time
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np

from tricept.derive.calibration import INSTRUMENT, TARGET, TARGET_ROTATION, UNITS
from tricept.errors import InputError, RunError
from tricept.ident import kinematic as kin
from tricept.io.csvio import read_csv_columns
from tricept.model import Model, load_model, parse_model, pose
from tricept.model.loader import LIMIT_SLACK
from tricept.model.validate import ValidationError
from tricept.version import __version__

Progress = Callable[[str], None]

READINGS = tuple(f"q{i}" for i in range(1, 7))
POSITION = ("mx", "my", "mz")
ORIENTATION = ("mqw", "mqx", "mqy", "mqz")
SIGMA = "sigma"
QUATERNION_TOLERANCE = 1e-3  # |q| may differ from 1 by this much (then it is normalised)
DEFAULT_SIGMA_ROTATION = 1e-4  # rad, of a measured orientation (about a 6-DOF tracker probe's)
HUBER_K = 3.0  # a pose's standardised distance beyond which Huber's loss turns linear
OUTLIER_K = 5.0  # reported as an outlier beyond this (a 3-D Gaussian point: 1.5e-5 of the time)
STRUCTURAL_POSES = 60  # random poses on which the structural identifiable set is found
STRUCTURAL_SEED = 20261224
MAX_ITERATIONS = 60
STEP_TOLERANCE = 1e-10  # in scaled units: the step at which Levenberg-Marquardt stops
# An orientation error of 1 rad weighs like this many metres in the observability indices (their
# rows mix positions and orientations); about the reach of the tool from the wrist.
RADIAN_LENGTH = 0.1
# Chi with 3 degrees of freedom has median sqrt(2.366): a robust noise scale from the median distance.
CHI3_MEDIAN = math.sqrt(2.365973884)


@dataclass(frozen=True)
class Measurements:
    """A measurements file: readings ``rho`` (N, 6), positions ``m`` (N, 3) in m, orientations
    ``r_meas`` (N, 3, 3) or None, ``sigma`` (N,) in m or None, and each row's line number."""

    path: Path
    sha256: str
    lines: np.ndarray
    rho: np.ndarray
    m: np.ndarray
    r_meas: np.ndarray | None
    sigma: np.ndarray | None

    @property
    def orientation(self) -> bool:
        return self.r_meas is not None

    def row(self, k: int) -> str:
        return f"{self.path}: row {int(self.lines[k])}"


def read_measurements(path: Path, model: Model) -> Measurements:
    """Read and check a measurements file (module notes, step 1)."""
    path = Path(path)
    head = read_csv_columns(path, READINGS + POSITION, what="measurements file")
    names = set(head.names)
    present = [c for c in ORIENTATION if c in names]
    if present and len(present) != len(ORIENTATION):
        missing = [c for c in ORIENTATION if c not in names]
        raise InputError(f"{path}: row 1: the orientation columns come together: {','.join(ORIENTATION)} "
                         f"(missing {', '.join(missing)})")
    columns = READINGS + POSITION + (ORIENTATION if present else ()) + ((SIGMA,) if SIGMA in names else ())
    table = read_csv_columns(path, columns, what="measurements file")
    data = table.data
    rho, m = data[:, :6], data[:, 6:9]
    at = 9
    r_meas = None
    if present:
        q = data[:, at:at + 4]
        at += 4
        norm = np.linalg.norm(q, axis=1)
        bad = np.flatnonzero(np.abs(norm - 1) > QUATERNION_TOLERANCE)
        if len(bad):
            k = int(bad[0])
            raise InputError(f"{path}: row {int(table.rows[k])}: the quaternion mqw..mqz has norm {norm[k]:.6g}, "
                             f"not 1 (within {QUATERNION_TOLERANCE:g})")
        r_meas = np.array([pose.quat_to_rot(v) for v in q])
    sigma = None
    if SIGMA in names:
        sigma = data[:, at]
        bad = np.flatnonzero(~(sigma > 0))
        if len(bad):
            k = int(bad[0])
            raise InputError(f"{path}: row {int(table.rows[k])}, column sigma: must be positive (m), got {sigma[k]:g}")
    meas = Measurements(path, table.sha256, table.rows, rho, m, r_meas, sigma)
    _check_readings(meas, model)
    return meas


def _check_readings(meas: Measurements, model: Model) -> None:
    lim = model.limits
    q = model.calibration.joints(meas.rho)
    bounds = [lim.leg_length] * 3 + list(lim.wrist)
    for k in range(len(q)):
        for j, (lo, hi) in enumerate(bounds):
            v = q[k, j]
            if not lo - LIMIT_SLACK <= v <= hi + LIMIT_SLACK:
                unit = "m" if j < 3 else "rad"
                key = "limits.leg_length" if j < 3 else f"limits.wrist[{j - 3}]"
                offset = model.calibration.offsets[j]
                what = f"q{j + 1} = {meas.rho[k, j]:.9g} {unit}" + (f" (+ offset {offset:g})" if offset else "")
                raise InputError(f"{meas.row(k)}: {what} is outside {key} [{lo:g}, {hi:g}] {unit}")


def initial_platform(model: Model, meas: Measurements, progress: Progress = lambda m: None) -> np.ndarray:
    """``x_p`` (N, 3) of the nominal robot at every row: the direct-kinematics solution within the
    limits nearest the home pose (``tricept.native.dk``). Refuses a row without one."""
    from tricept.native.dk import solve
    from tricept.native.harness_lib import load_harness

    h = load_harness(model, progress)
    out = np.empty((len(meas.rho), 3))
    q_p = model.calibration.joints(meas.rho)[:, :3]
    for k, q in enumerate(q_p):
        x_p = solve(h, q).nearest_within(model.home[:3])
        if x_p is None:
            raise InputError(f"{meas.row(k)}: the leg readings ({', '.join(f'{v:.9g}' for v in meas.rho[k, :3])}) m "
                             f"have no direct-kinematics solution within the limits of the nominal model "
                             f"'{model.name}': not a pose of this robot")
        out[k] = x_p
    return out


# --------------------------------------------------------------------------- the fits


def _horn(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(R, t)`` minimising ``sum |R src_k + t - dst_k|^2`` (Horn 1987, by the SVD)."""
    cs, cd = src.mean(axis=0), dst.mean(axis=0)
    u, _, vt = np.linalg.svd((dst - cd).T @ (src - cs))
    d = np.sign(np.linalg.det(u @ vt)) or 1.0
    r = u @ np.diag([1.0, 1.0, d]) @ vt
    return r, cd - r @ cs


def register(model: Model, meas: Measurements, x_p: np.ndarray, iterations: int = 20) -> kin.Parameters:
    """The nominal robot's parameters with the instrument transform and target offset (and the
    target frame) that fit the measurements best in closed form (module notes, step 2)."""
    # The nominal robot's tool point and frame at each pose (x_p already solves its closure).
    q_w = model.calibration.joints(meas.rho)[:, 3:]
    tools = [pose.tool_pose(model.geometry, np.r_[xp, q]) for xp, q in zip(x_p, q_w)]
    p_e, r_e = np.array([t[0] for t in tools]), np.array([t[1] for t in tools])
    spread = np.linalg.svd(meas.m - meas.m.mean(axis=0), compute_uv=False)
    if len(meas.m) < 3 or spread[1] <= 1e-6 * max(spread[0], 1e-300):
        raise InputError(f"{meas.path}: the measured points lie on a line: they do not fix the instrument's "
                         "orientation (measure poses spread over the workspace)")
    s = np.zeros(3)
    for _ in range(iterations):
        r_i, t_i = _horn(p_e + np.einsum("kij,j->ki", r_e, s), meas.m)
        # m_k - R_I p_e,k = R_I R_e,k s + t_I: linear in (s, t_I).
        a = np.concatenate([np.einsum("ij,kjl->kil", r_i, r_e), np.repeat(np.eye(3)[None], len(r_e), 0)], axis=2)
        b = meas.m - p_e @ r_i.T
        sol, *_ = np.linalg.lstsq(a.reshape(-1, 6), b.reshape(-1), rcond=None)
        s = sol[:3]
    r_i, t_i = _horn(p_e + np.einsum("kij,j->ki", r_e, s), meas.m)
    r_s = None
    if meas.orientation:  # R_meas = R_I R_e R_s: the chordal mean of R_e^T R_I^T R_meas, projected
        u, _, vt = np.linalg.svd(sum(re.T @ r_i.T @ rm for re, rm in zip(r_e, meas.r_meas)))
        r_s = u @ np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt)) or 1.0]) @ vt
    return kin.nominal(model, r_i, t_i, s, r_s, meas.orientation)


@dataclass
class Fit:
    """One Levenberg-Marquardt fit: the parameters, the poses' ``x_p``, the residuals
    ``e`` (N, 3) in m (measured minus predicted) and ``e_r`` (N, 3) in rad or None, each pose's
    standardised distance ``d`` and Huber weight, the free parameters' covariance."""

    params: kin.Parameters
    free: tuple[int, ...]
    x_p: np.ndarray
    e: np.ndarray
    e_r: np.ndarray | None
    d: np.ndarray
    weights: np.ndarray
    covariance: np.ndarray
    chi2_reduced: float
    scale2: float
    iterations: int
    cost: float
    sigma: np.ndarray  # (N,) m, the points' standard deviations used
    evaluation: kin.Evaluation = field(repr=False)

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(np.diag(self.covariance))

    @property
    def distances(self) -> np.ndarray:
        """Each pose's position residual |e|, m."""
        return np.linalg.norm(self.e, axis=1)


def _residuals(meas: Measurements, ev: kin.Evaluation):
    e = meas.m - ev.m
    e_r = kin.rotation_residual(meas.r_meas, ev.r_pred) if meas.orientation else None
    return e, e_r


def _stack(meas, ev, e, e_r, sigma, sigma_r, free):
    """The weighted residual vector and Jacobian (rows: 3 or 6 per pose)."""
    n = len(e)
    r = e / sigma[:, None]
    j = ev.jac[:, :, free] / sigma[:, None, None]
    if meas.orientation:
        r = np.concatenate([r, e_r / sigma_r], axis=1)
        j = np.concatenate([j, ev.jac_r[:, :, free] / sigma_r], axis=1)
    return r, j.reshape(n, -1, len(free))


def _huber(d: np.ndarray, k: float | None) -> tuple[np.ndarray, float]:
    if k is None:
        return np.ones_like(d), float(0.5 * np.sum(d ** 2))
    w = np.where(d <= k, 1.0, k / np.maximum(d, 1e-300))
    cost = np.where(d <= k, 0.5 * d ** 2, k * d - 0.5 * k * k)
    return w, float(np.sum(cost))


def fit(model: Model, meas: Measurements, start: kin.Parameters, free: tuple[int, ...], x_p0: np.ndarray,
        sigma: np.ndarray, sigma_rotation: float, robust: bool = True, sigma_given: bool = True) -> Fit:
    """Levenberg-Marquardt on the parameters ``free`` (indices of ``start.names``) from ``start``,
    Huber's loss on each pose's standardised distance with ``robust`` (module notes, step 4)."""
    k_huber = HUBER_K if robust else None

    def state(params: kin.Parameters, x_p: np.ndarray):
        """(evaluation, e, e_r, weighted residuals r, their Jacobian j, distances d, Huber weights w, cost)."""
        ev = kin.evaluate(model, meas.rho, params, x_p)
        e, e_r = _residuals(meas, ev)
        r, j = _stack(meas, ev, e, e_r, sigma, sigma_rotation, free)
        d = np.linalg.norm(r, axis=1)
        return (ev, e, e_r, r, j, d) + _huber(d, k_huber)

    params = start.copy()
    ev, e, e_r, r, j, d, w, cost = state(params, x_p0)
    lam = 1e-3
    it = 0
    for it in range(1, MAX_ITERATIONS + 1):
        # The Huber-weighted problem with unit columns: its normal equations, damped.
        a_s, scale = kin.scaled_jacobian(j * np.sqrt(w)[:, None, None])
        b = (r * np.sqrt(w)[:, None]).reshape(-1)
        h, g = a_s.T @ a_s, a_s.T @ b
        accepted = False
        step_s = np.zeros(len(free))
        for _ in range(30):
            step_s = np.linalg.solve(h + lam * np.eye(len(free)), g)
            full = np.zeros(len(params.theta))
            full[list(free)] = step_s * scale
            trial = params.moved(full)
            try:
                trial_state = state(trial, ev.x_p)
            except kin.DirectKinematicsError:
                lam *= 10
                continue
            if trial_state[-1] <= cost:
                accepted = True
                small = cost - trial_state[-1] <= 1e-15 * max(cost, 1e-300)
                params, (ev, e, e_r, r, j, d, w, cost) = trial, trial_state
                lam = max(lam / 3, 1e-12)
                break
            lam *= 4
        if not accepted or np.max(np.abs(step_s)) <= STEP_TOLERANCE or small:
            break
    a_s, scale = kin.scaled_jacobian(j * np.sqrt(w)[:, None, None])
    dof = a_s.shape[0] - len(free)
    chi2 = float(np.sum(w * d ** 2) / dof) if dof > 0 else float("nan")
    scale2 = max(1.0, chi2) if sigma_given else chi2
    cov = scale2 * (scale[:, None] * np.linalg.pinv(a_s.T @ a_s) * scale[None, :])
    return Fit(params, tuple(free), ev.x_p, e, e_r, d, w, cov, chi2, scale2, it, cost, sigma, ev)


def measurement_indices(names: tuple[str, ...]) -> tuple[int, ...]:
    """The instrument transform's, the target offset's (and the target frame's) indices."""
    return tuple(i for i, n in enumerate(names) if n in INSTRUMENT + TARGET + TARGET_ROTATION)


def structural(model: Model, params: kin.Parameters) -> tuple[kin.Identifiability, np.ndarray]:
    """The identifiable set on STRUCTURAL_POSES random poses within the limits (fixed seed):
    what a good pose set identifies, with the instrument and target of ``params``; and the
    columns' :func:`tricept.ident.kinematic.rms_scale` there (for the observability indices)."""
    from tricept.model.sampling import random_configurations

    rng = np.random.default_rng(STRUCTURAL_SEED)
    x = random_configurations(model, STRUCTURAL_POSES, rng, min_abs_sin_q5=0.2, margin=0.0)
    ev = kin.evaluate(model, kin.readings_of(model, x), params, x[:, :3])
    jac = ev.jac if not params.orientation else np.concatenate([ev.jac, ev.jac_r * RADIAN_LENGTH], axis=1)
    w, scale = kin.scaled_jacobian(jac)
    return kin.identifiability(params, w, scale), kin.rms_scale(jac)


def identifiable_here(meas: Measurements, params: kin.Parameters, ev: kin.Evaluation, sigma: np.ndarray,
                      sigma_rotation: float, index_scale: np.ndarray) -> kin.Identifiability:
    """The identifiable set of the measured poses (rows weighted by their sigmas), with the
    singular values of the unweighted Jacobian's kept columns scaled by ``index_scale``."""
    jac = ev.jac / sigma[:, None, None]
    if meas.orientation:
        jac = np.concatenate([jac, ev.jac_r / sigma_rotation], axis=1)
    w, scale = kin.scaled_jacobian(jac)
    ident = kin.identifiability(params, w, scale)
    raw = ev.jac if not meas.orientation else np.concatenate([ev.jac, ev.jac_r * RADIAN_LENGTH], axis=1)
    flat = raw.reshape(-1, raw.shape[-1]) * index_scale[None, :]
    sv = np.linalg.svd(flat[:, list(ident.kept)], compute_uv=False)
    return replace(ident, singular_values=sv, rows=flat.shape[0])


# --------------------------------------------------------------------------- the command


@dataclass
class Result:
    """What ``tricept calibrate`` did."""

    model: Model
    measurements: Measurements
    identifiability: kin.Identifiability  # of the measured poses (the same set as the structural one)
    before: Fit
    after: Fit
    calibrated: Model
    out: Path
    files: list[Path]
    seconds: dict[str, float]
    outliers: list[int]

    @property
    def names(self) -> tuple[str, ...]:
        return self.after.params.names

    def sigma_of(self, name: str) -> float:
        """The standard deviation of an identified parameter (a rotation vector's component about
        the base frame's axes for the instrument: ``R_I exp(S(phi))``)."""
        j = self.names.index(name)
        return float(self.after.std[self.after.free.index(j)])

    def estimates(self) -> dict[str, tuple[float, float, float]]:
        """``name: (nominal, calibrated, sigma)`` of each identified parameter (the instrument's
        rotation is reported as the rotation itself, in the sidecar)."""
        nominal = kin.nominal(self.model, orientation=self.measurements.orientation).theta
        out = {}
        for k, j in enumerate(self.after.free):
            name = self.names[j]
            if name in INSTRUMENT[:3] or name in TARGET_ROTATION:
                continue
            out[name] = (float(nominal[j]), float(self.after.params.theta[j]), float(self.after.std[k]))
        return out


def _noise_scale(fit_: Fit) -> float:
    """A robust standard deviation of one coordinate from the poses' distances (m)."""
    return float(np.median(fit_.distances) / CHI3_MEDIAN)


def run_calibrate(data: Path, model_path: str | Path | None, out: Path, sigma: float | None = None,
                  sigma_rotation: float = DEFAULT_SIGMA_ROTATION, robust: bool = True, plots: Path | None = None,
                  progress: Progress = lambda m: None, command: list[str] | None = None) -> Result:
    """``tricept calibrate`` (module notes)."""
    from tricept.io.csvio import check_output_path, write_text
    from tricept.io.provenance import write_sidecar

    t0 = time.perf_counter()
    seconds = {}
    out = Path(out)
    check_output_path(out)
    if plots is not None and Path(plots).exists() and not Path(plots).is_dir():
        raise InputError(f"--plots {plots}: exists and is not a folder")
    if sigma is not None and not (math.isfinite(sigma) and sigma > 0):
        raise InputError(f"--sigma: must be a positive number of metres, got {sigma:g}")
    if not (math.isfinite(sigma_rotation) and sigma_rotation > 0):
        raise InputError(f"--sigma-rotation: must be a positive number of radians, got {sigma_rotation:g}")
    model = load_model(model_path)
    meas = read_measurements(Path(data), model)
    n = len(meas.rho)
    progress(f"{meas.path}: {n} poses" + (", with orientations" if meas.orientation else ""))
    x_p0 = initial_platform(model, meas, progress)
    seconds["read"] = time.perf_counter() - t0

    t1 = time.perf_counter()
    start = register(model, meas, x_p0)
    sigma_given = meas.sigma is not None or sigma is not None
    sig = meas.sigma if meas.sigma is not None else np.full(n, 1.0 if sigma is None else sigma)
    mfree = measurement_indices(start.names)
    before = fit(model, meas, start, mfree, x_p0, sig, sigma_rotation, robust=False, sigma_given=sigma_given)
    if not sigma_given:  # the noise from the data: a robust scale of the nominal fit is too large; refit below
        sig = np.full(n, max(_noise_scale(before), 1e-12))
    seconds["nominal_fit"] = time.perf_counter() - t1

    t1 = time.perf_counter()
    struct, index_scale = structural(model, before.params)
    here = identifiable_here(meas, before.params, before.evaluation, sig, sigma_rotation, index_scale)
    lost = [j for j in struct.kept if j not in here.kept]
    # A pose set never identifies more than the structural set (its rank is the generic one);
    # if rounding on an unlucky set says otherwise, the structural set decides.
    here = here if here.kept == struct.kept or lost else struct
    rows = n * (6 if meas.orientation else 3)
    if rows <= len(struct.kept):
        per = 6 if meas.orientation else 3
        raise InputError(f"{meas.path}: {n} poses give {rows} equations for {len(struct.kept)} identifiable "
                         f"parameters: at least {len(struct.kept) // per + 1} poses are needed "
                         "(tricept calibration-poses chooses them)")
    if lost:
        raise InputError(f"{meas.path}: these {n} poses leave {len(lost)} parameter(s) unidentifiable: "
                         f"{', '.join(struct.names[j] for j in lost)} (measure more varied poses: tricept "
                         "calibration-poses chooses them)")
    seconds["identifiability"] = time.perf_counter() - t1

    t1 = time.perf_counter()
    progress(f"Levenberg-Marquardt on {len(struct.kept)} parameters ({', '.join(struct.dropped_names)} kept nominal)")
    after = fit(model, meas, before.params, struct.kept, before.x_p, sig, sigma_rotation, robust, sigma_given)
    if not sigma_given:
        sig = np.full(n, max(_noise_scale(after), 1e-12))
        after = fit(model, meas, after.params, struct.kept, after.x_p, sig, sigma_rotation, robust, False)
    seconds["calibration_fit"] = time.perf_counter() - t1
    outliers = [int(k) for k in np.flatnonzero(after.d > OUTLIER_K)]

    header = [f"Calibrated by tricept calibrate (tricept {__version__}) from {meas.path.name}",
              f"(sha256 {meas.sha256}), {n} poses; nominal model '{model.name}' (sha256 {model.sha256}).",
              "[geometry] and [calibration] are identified; the rest is the nominal model's.",
              f"Kept at their nominal values: {', '.join(struct.dropped_names)} (see the sidecar).",
              f"Position residual RMS {_rms(before.distances):.3g} m before, {_rms(after.distances):.3g} m after;",
              f"every number: {out.stem}.meta.json; the method: docs/calibration.md."]
    text = model_text(model, after.params, header)
    try:
        parse_model(tomllib.loads(text))
    except (ValidationError, tomllib.TOMLDecodeError) as exc:
        raise RunError(f"{out}: the calibrated model is refused by the model validator: {exc} (the nominal "
                       "home or limits do not hold for the calibrated geometry)") from None
    write_text(out, text)
    calibrated = load_model(out)
    result = Result(model, meas, here, before, after, calibrated, out, [out], seconds, outliers)
    sidecar = write_sidecar(out, model, command, **summary_json(result))
    result.files.append(sidecar)
    if plots is not None:
        progress(f"plots into {plots}")
        result.files += plot_results(result, Path(plots))
    seconds["total"] = time.perf_counter() - t0
    return result


def model_text(model: Model, params: kin.Parameters, header: list[str]) -> str:
    """The text of ``model``'s file with the geometry and joint offsets of ``params`` (its
    bodies, limits, home and the rest unchanged); ``header`` lines become comments."""
    from tricept.ident.identify import model_toml

    return model_toml(kin.robot_model(model, params), model.bodies, _leg_body(model, "piston"),
                      _leg_body(model, "cylinder"), header)


def _leg_body(model: Model, which: str) -> tuple:
    ex = model.legs.exact
    mass = model.legs.piston_mass if which == "piston" else model.legs.cylinder_mass
    if ex is None:
        return (mass,)
    return (mass, getattr(ex, f"{which}_com"), getattr(ex, f"{which}_inertia"))


def _rms(v: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(v))))


def summary_json(result: Result) -> dict:
    """The sidecar's keys beside its provenance (spec section 8: ``instrument`` with ``m =
    rotation p + translation``, ``target_offset``, the standard deviations in ``parameters``, the
    ``residuals`` before and after)."""
    after, before, meas = result.after, result.before, result.measurements
    out = {
        "measurements": {"file": meas.path.name, "sha256": meas.sha256, "poses": len(meas.rho),
                         "orientation": meas.orientation, "sigma_column": meas.sigma is not None},
        "instrument": {"rotation": after.params.r_i.tolist(), "translation": after.params.t_i.tolist(),
                       "rotation_sigma_rad": [result.sigma_of(n) for n in INSTRUMENT[:3]]},
        "target_offset": after.params.target.tolist(),
        "parameters": [{"name": n, "unit": UNITS[n], "nominal": v0, "calibrated": v, "sigma": s}
                       for n, (v0, v, s) in result.estimates().items()],
        "kept_nominal": [{"name": result.identifiability.names[j], "why": line}
                         for j, line in zip(result.identifiability.dropped, result.identifiability.describe_dropped())],
        "observability": result.identifiability.indices(),
        "residuals": {
            "before": {"rms_m": _rms(before.distances), "max_m": float(before.distances.max()),
                       "per_pose_m": before.distances.tolist(),
                       "instrument": {"rotation": before.params.r_i.tolist(), "translation": before.params.t_i.tolist()},
                       "target_offset": before.params.target.tolist()},
            "after": {"rms_m": _rms(after.distances), "max_m": float(after.distances.max()),
                      "per_pose_m": after.distances.tolist(), "standardised": after.d.tolist()},
        },
        "outliers": [{"row": int(meas.lines[k]), "distance_m": float(after.distances[k]),
                      "standardised": float(after.d[k])} for k in result.outliers],
        "fit": {"iterations": after.iterations, "chi2_reduced": after.chi2_reduced,
                "covariance_scale": after.scale2, "loss": "huber" if HUBER_K else "squares", "huber_k": HUBER_K,
                "outlier_k": OUTLIER_K},
        "calibrated_model_sha256": result.calibrated.sha256,
    }
    if meas.orientation:
        out["target_rotation"] = after.params.r_s.tolist()
        for key, f in (("before", before), ("after", after)):
            ang = np.linalg.norm(f.e_r, axis=1)
            out["residuals"][key]["rotation_rms_rad"] = _rms(ang)
            out["residuals"][key]["rotation_max_rad"] = float(ang.max())
    return out


def format_summary(result: Result) -> str:
    """What ``tricept calibrate`` prints."""
    est = result.estimates()
    width = max(len(n) for n in est)
    lines = [f"{'parameter':<{width}}  {'unit':>4}  {'nominal':>13}  {'calibrated':>13}  {'change':>11}  {'sigma':>9}"]
    for name, (v0, v, s) in est.items():
        lines.append(f"{name:<{width}}  {UNITS[name]:>4}  {v0:13.7g}  {v:13.7g}  {v - v0:11.3e}  {s:9.2e}")
    lines.append("kept at their nominal values:")
    lines += [f"  {line}" for line in result.identifiability.describe_dropped()]
    b, a = result.before.distances, result.after.distances
    lines.append(f"position residuals over {len(a)} poses: RMS {_rms(b) * 1e6:.1f} um, worst {b.max() * 1e6:.1f} um "
                 f"with the nominal model; RMS {_rms(a) * 1e6:.2f} um, worst {a.max() * 1e6:.2f} um calibrated "
                 f"(reduced chi-square {result.after.chi2_reduced:.3g})")
    idx = result.identifiability.indices()
    lines.append(f"observability of these poses: O1 {idx['O1']:.3g}, O2 {idx['O2']:.3g}, O3 {idx['O3']:.3g} "
                 "(columns scaled by their RMS effect over random poses; docs/calibration.md)")
    if result.outliers:
        meas = result.measurements
        lines.append(f"outliers (standardised distance above {OUTLIER_K:g}, down-weighted by the Huber loss): "
                     + ", ".join(f"row {int(meas.lines[k])} ({a[k] * 1e6:.1f} um)" for k in result.outliers))
    lines.append(f"{result.out}: calibrated model; {result.files[1]}: every number")
    return "\n".join(lines)


# --------------------------------------------------------------------------- plots


def plot_results(result: Result, folder: Path, truth: dict[str, float] | None = None) -> list[Path]:
    """``residuals.png`` (each pose's position residual before and after) and
    ``parameters.png`` (each identified robot parameter's change from nominal with its 1-sigma
    bar, or with ``truth`` (name: value, in the calibration's gauge) its error)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    files = []
    b, a = result.before.distances * 1e6, result.after.distances * 1e6
    fig, ax = plt.subplots(figsize=(8, 3.5), constrained_layout=True)
    k = np.arange(1, len(a) + 1)
    ax.bar(k - 0.2, b, 0.4, label=f"nominal model (RMS {_rms(b):.0f} um)")
    ax.bar(k + 0.2, a, 0.4, label=f"calibrated (RMS {_rms(a):.1f} um)")
    ax.set_yscale("log")
    ax.set_xlabel("pose")
    ax.set_ylabel("|measured - predicted| [um]")
    ax.set_title("Position residual per pose")
    ax.set_ylim(top=30 * max(float(b.max()), float(a.max())))
    ax.legend(ncol=2, loc="upper center")
    files.append(folder / "residuals.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)

    est = {n: v for n, v in result.estimates().items() if n not in INSTRUMENT + TARGET}  # the robot's own
    names = list(est)
    change = np.array([(v - v0) for v0, v, _ in est.values()])
    sig = np.array([s for _, _, s in est.values()])
    fig, ax = plt.subplots(figsize=(8, 0.22 * len(names) + 1.5), constrained_layout=True)
    y = np.arange(len(names))
    if truth:  # the error of each estimate, with its 1-sigma bar
        err = np.array([est[n][1] - truth[n] for n in names])
        ax.errorbar(err * 1e3, y, xerr=sig * 1e3, fmt="o", ms=3, capsize=2, label="calibrated - true, 1 sigma")
        ax.set_xlabel("error [mm or mrad]")
    else:
        ax.errorbar(change * 1e3, y, xerr=sig * 1e3, fmt="o", ms=3, capsize=2, label="calibrated - nominal, 1 sigma")
        ax.set_xlabel("change from nominal [mm or mrad]")
    ax.set_yticks(y, [f"{n} [{'mm' if UNITS[n] == 'm' else 'mrad'}]" for n in names], fontsize=7)
    ax.invert_yaxis()
    ax.axvline(0, color="0.7", lw=0.8)
    ax.set_title("Identified robot parameters")
    ax.legend(fontsize=8)
    files.append(folder / "parameters.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    return files
