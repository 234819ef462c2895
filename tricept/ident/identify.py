"""``tricept identify``: the inertial parameters of a robot from a log of its motion and forces.

docs/identification.md has the method, its numbers and what to do with a real robot. In short:

1. **Log** (:func:`read_log`): a CSV with the columns ``t,q1..q6,tau1..tau6`` (any order; other
   columns are ignored, whatever they hold): leg lengths (m), wrist angles (rad), actuator
   forces (N for the legs, N m for the wrist). The time step must be uniform (within
   UNIFORM_TOLERANCE of the mean step; a log with jitter or gaps is refused, not resampled, so
   that no interpolation error reaches the forces). Refused, exit status 2, with one line:
   missing or duplicated columns, a number that is not finite, time not increasing or not
   uniform, too few rows (:func:`minimum_rows`), a constant column, a leg length or wrist angle
   outside the model's limits, a pose whose r leaves the radial limits.
2. **States** (:func:`log_states`): x_p from the leg lengths by the direct kinematics: the first
   row's solution within the limits nearest the model's home pose (``tricept.native.dk``, the C
   harness's solver), then Newton's method on ``k(x_p) = q_p`` (:func:`track_direct_kinematics`:
   rows DK_STRIDE apart one after the other, each from its predecessors extrapolated linearly,
   then all rows at once from the line between those), converged to NEWTON_TOLERANCE on the leg
   lengths; the wrist is ``x_w = q_w``. Velocities come from x, not from the legs. x and the
   forces go through the same zero-phase Butterworth low-pass (:func:`tricept.ident.signal.filtfilt`,
   order 4, cutoff ``--cutoff``, default DEFAULT_CUTOFF Hz), velocities and accelerations are
   central differences of the filtered x, :func:`tricept.ident.signal.edge_samples` rows are dropped at
   each end, and one row in ``d = floor(fs / (2 fc))`` is kept (Gautier's parallel decimation:
   the filtered noise of rows ``1 / (2 fc)`` apart is close to uncorrelated, which the standard
   deviations of step 3 assume).
3. **Weighted least squares** (:func:`weighted_least_squares`) in the actuator space,
   ``tau = J^T(x) Y_b(x, xdot, xddot) pi_b``: ordinary least squares first, then each of the six
   channels weighted by the inverse of its residual standard deviation (Gautier's two-step
   method); ``pi_b_hat`` with the covariance ``sigma_w^2 (W^T W)^-1`` of the weighted problem.
4. **Physically consistent model** (:mod:`tricept.ident.consistent`).
5. **Output**: the identified model file (:func:`model_toml`), a ``NAME.meta.json`` sidecar with
   every number, optional plots.
"""

from __future__ import annotations

import math
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import casadi as ca
import numpy as np

from tricept.errors import InputError, RunError
from tricept.ident import signal
from tricept.io.csvio import read_csv_columns, write_text
from tricept.model import PASSIVE_LIMIT_KEYS, Body, Model, cache_key, load_model, parse_model
from tricept.model.validate import ValidationError
from tricept.version import __version__

POSITIONS = [f"q{i}" for i in range(1, 7)]
FORCES = [f"tau{i}" for i in range(1, 7)]
REQUIRED = ["t"] + POSITIONS + FORCES
UNITS = ["m", "m", "m", "rad", "rad", "rad"]
FORCE_UNITS = ["N", "N", "N", "N m", "N m", "N m"]
DEFAULT_CUTOFF = 5.0  # Hz
UNIFORM_TOLERANCE = 1e-3  # each time step within this fraction of the log's mean step
NEWTON_TOLERANCE = 1e-12  # m, leg-length residual of the direct kinematics
NEWTON_ITERATIONS = 30
DK_STRIDE = 0.05  # s: rows this far apart are solved one after the other, the rows between at once
CHANNEL_SIGMA_FLOOR = 1e-6  # a channel's residual sigma is at least this fraction of its RMS force
RANK_TOLERANCE = 1e-10  # smallest singular value of the column-scaled regressor over the largest

Progress = Callable[[str], None]


# --------------------------------------------------------------------------- the log


@dataclass(frozen=True)
class Log:
    """A validated log: ``t`` (n,), ``q`` and ``tau`` (n, 6); ``rows`` the file's line number of
    each sample (header = 1). ``q`` holds true joint values: the log's readings plus the model's
    calibration offsets (spec section 4)."""

    path: Path
    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    rows: np.ndarray
    sha256: str
    ignored: tuple[str, ...]

    @property
    def dt(self) -> float:
        return float((self.t[-1] - self.t[0]) / (len(self.t) - 1))

    @property
    def fs(self) -> float:
        return 1.0 / self.dt


def decimation(cutoff: float, fs: float) -> int:
    """Keep one row in ``d``: rows 1 / (2 cutoff) apart (at least every row)."""
    return max(1, int(math.floor(fs / (2.0 * cutoff) + 1e-9)))


def minimum_rows(cutoff: float, fs: float, n_b: int) -> int:
    """Rows a log needs: :func:`tricept.ident.signal.edge_samples` dropped at each end, then ``n_b``
    decimated rows (one per base parameter in each of the six channels)."""
    return 2 * signal.edge_samples(cutoff, fs) + decimation(cutoff, fs) * (n_b - 1) + 1


def _parse_csv(path: Path) -> tuple[dict[str, np.ndarray], np.ndarray, str, tuple[str, ...]]:
    table = read_csv_columns(path, REQUIRED, what="log CSV")
    return ({n: table.data[:, i] for i, n in enumerate(REQUIRED)}, table.rows, table.sha256,
            tuple(n for n in table.names if n not in REQUIRED))


def read_log(path: Path, model: Model, cutoff: float = DEFAULT_CUTOFF, n_b: int | None = None) -> Log:
    """Read and check a log (module notes, step 1); every refusal is one InputError line naming
    the file, the row (header = 1) or column, the value and the limit."""
    path = Path(path)
    cols, rows, sha, ignored = _parse_csv(path)
    t = cols["t"]
    n = len(t)
    if n < 3:
        raise InputError(f"{path}: {n} data row{'s' if n != 1 else ''}: far too few (the filter and the least "
                         "squares need thousands at the usual sample rates)")
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        raise InputError(f"{path}: row {rows[k]}, column t: time {t[k]:.9g} s is not after the previous row's "
                         f"{t[k - 1]:.9g} s (time must increase)")
    dt = (t[-1] - t[0]) / (n - 1)
    off = np.abs(steps - dt) > UNIFORM_TOLERANCE * dt
    if np.any(off):
        k = int(np.flatnonzero(off)[0]) + 1
        raise InputError(f"{path}: row {rows[k]}, column t: time step {steps[k - 1]:.9g} s differs from the log's mean "
                         f"step {dt:.9g} s by {100 * abs(steps[k - 1] - dt) / dt:.3g} % (at most "
                         f"{100 * UNIFORM_TOLERANCE:g} %): resample the log to a uniform time step")
    fs = 1.0 / dt
    check_cutoff(cutoff, fs, path)
    if n_b is not None:
        need = minimum_rows(cutoff, fs, n_b)
        if n < need:
            raise InputError(f"{path}: {n} data rows, at least {need} needed at {fs:.6g} Hz with cutoff {cutoff:g} Hz "
                             f"({signal.edge_samples(cutoff, fs)} dropped at each end for the filter's transient, then "
                             f"{n_b} rows one in {decimation(cutoff, fs)} for the {n_b} base parameters)")
    for name in POSITIONS + FORCES:
        if np.ptp(cols[name]) == 0.0:
            what = ("a joint that does not move excites none of the parameters it carries" if name in POSITIONS
                    else "a force that never changes is no measurement")
            raise InputError(f"{path}: column {name} is constant ({cols[name][0]:.9g} in every row): {what}")
    q = model.calibration.joints(np.column_stack([cols[n] for n in POSITIONS]))  # readings + offsets
    tau = np.column_stack([cols[n] for n in FORCES])
    _check_limits(path, model, q, rows)
    return Log(path, t, q, tau, rows, sha, ignored)


def check_cutoff(cutoff: float, fs: float, path: Path | str = "") -> None:
    if not (math.isfinite(cutoff) and cutoff > 0):
        raise InputError(f"--cutoff {cutoff:g}: must be a positive frequency in Hz")
    if cutoff >= 0.5 * fs:
        where = f" of {path}" if path else ""
        raise InputError(f"--cutoff {cutoff:g} Hz: must be below half the sample rate{where}, "
                         f"{0.5 * fs:.6g} Hz")


def _check_limits(path: Path, model: Model, q: np.ndarray, rows: np.ndarray) -> None:
    lim = [model.limits.leg_length] * 3 + list(model.limits.wrist)
    for j in range(6):
        lo, hi = lim[j]
        key = "limits.leg_length" if j < 3 else f"limits.wrist[{j - 3}]"
        bad = np.flatnonzero((q[:, j] < lo) | (q[:, j] > hi))
        if bad.size:
            k = int(bad[0])
            v = q[k, j]
            side, bound = ("above", f"max {hi:g}") if v > hi else ("below", f"min {lo:g}")
            offset = model.calibration.offsets[j]
            what = f" (reading {v - offset:.9g} + calibration offset {offset:g})" if offset else ""
            raise InputError(f"{path}: row {rows[k]}, column {POSITIONS[j]}: {v:.9g} {UNITS[j]}{what} {side} {key} "
                             f"{bound} of model '{model.name}' ({bad.size} row{'s' if bad.size > 1 else ''} outside)")


# --------------------------------------------------------------------------- states

_FUNCTIONS: dict[tuple, ca.Function] = {}


def _functions(model: Model, *names: str) -> dict[str, ca.Function]:
    """The generated table's functions of ``model``, built once per process and model."""
    from tricept.codegen.table import build_named

    key = cache_key(model)
    missing = [n for n in names if key + (n,) not in _FUNCTIONS]
    if missing:
        for n, f in build_named(model, *missing).items():
            _FUNCTIONS[key + (n,)] = f
    return {n: _FUNCTIONS[key + (n,)] for n in names}



@dataclass(frozen=True)
class States:
    """The rows that reach the least squares: ``t`` (m,), ``x, xdot, xddot, tau`` (m, 6), with
    the file's row of each, and how they were made."""

    t: np.ndarray
    x: np.ndarray
    xdot: np.ndarray
    xddot: np.ndarray
    tau: np.ndarray
    rows: np.ndarray
    cutoff: float
    order: int
    edge: int
    decimation: int
    fs: float
    n_log: int
    x_all: np.ndarray = field(repr=False)  # x of every log row, before filtering
    newton_iterations: int = 0


def _newton_function(model: Model) -> ca.Function:
    fs = _functions(model, "ik", "jac_p")
    xp, q = ca.SX.sym("x_p", 3), ca.SX.sym("q_p", 3)
    r = fs["ik"](xp) - q
    return ca.Function("dk_newton", [xp, q], [xp - ca.mtimes(fs["jac_p"](xp), r), ca.norm_inf(r)])


def first_pose(model: Model, q_p: np.ndarray, path: Path | str, row: int, progress: Progress = lambda m: None):
    """The direct-kinematics solution within the limits nearest the model's home pose."""
    from tricept.native.dk import solve
    from tricept.native.harness_lib import load_harness

    x_p = solve(load_harness(model, progress), q_p).nearest_within(model.home[:3])
    if x_p is None:
        raise InputError(f"{path}: row {row}: the leg lengths ({', '.join(f'{v:.9g}' for v in q_p)}) m have no "
                         f"direct-kinematics solution within the limits of model '{model.name}'")
    return x_p


def _newton(step: ca.Function, x: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, float, int]:
    """Newton's method on one row from ``x``: (x_p, leg residual, iterations)."""
    for it in range(1, NEWTON_ITERATIONS + 1):
        nxt, res = step(x, q)
        x = np.array(nxt).ravel()
        if float(res) <= NEWTON_TOLERANCE:
            return x, float(res), it
    return x, float(res), NEWTON_ITERATIONS


def track_direct_kinematics(model: Model, q_p: np.ndarray, x_p0: np.ndarray, rows=None, path: Path | str = "",
                            dt: float | None = None) -> tuple[np.ndarray, int]:
    """x_p of every row of ``q_p`` (n, 3), starting at ``x_p0`` (a solution for row 0), by
    Newton's method on ``k(x_p) = q_p``: first along every row DK_STRIDE seconds apart (each from
    its predecessor, extrapolated linearly), then on every row at once from the line between
    those. Returns (x_p (n, 3), Newton iterations)."""
    step = _newton_function(model)
    n = len(q_p)
    stride = 1 if dt is None else max(1, int(round(DK_STRIDE / dt)))
    coarse = np.unique(np.concatenate([np.arange(0, n, stride), [n - 1]]))
    xs = np.empty((len(coarse), 3))
    total = 0

    def fail(k: int, res: float):
        row = rows[k] if rows is not None else k
        return RunError(f"{path}: row {row}: the direct kinematics did not converge from the previous rows (leg "
                        f"residual {res:.3g} m after {NEWTON_ITERATIONS} Newton steps): a jump in the leg lengths, "
                        "or a singular pose")

    prev2 = prev = np.asarray(x_p0, float)
    for i, k in enumerate(coarse):
        guess = prev + (prev - prev2) * ((k - coarse[i - 1]) / max(coarse[i - 1] - coarse[i - 2], 1)) if i >= 2 else prev
        x, res, it = _newton(step, guess, q_p[k])
        total += it
        if res > NEWTON_TOLERANCE:
            raise fail(int(k), res)
        xs[i] = x
        prev2, prev = prev, x
    if len(coarse) == n:
        return xs, total
    x = np.column_stack([np.interp(np.arange(n), coarse, xs[:, j]) for j in range(3)])
    mapped = step.map(n)
    for it in range(NEWTON_ITERATIONS):
        nxt, res = mapped(x.T, np.asarray(q_p, float).T)
        x = np.array(nxt).T
        total += n
        res = np.array(res).ravel()
        if np.all(res <= NEWTON_TOLERANCE):
            break
    else:
        k = int(np.flatnonzero(res > NEWTON_TOLERANCE)[0])
        raise fail(k, float(res[k]))
    return x, total


def log_states(log: Log, model: Model, cutoff: float = DEFAULT_CUTOFF, order: int = signal.DEFAULT_ORDER,
               progress: Progress = lambda m: None, x_p0: np.ndarray | None = None) -> States:
    """The rows for the least squares from a log (module notes, step 2). ``x_p0``: the first
    row's x_p (default: :func:`first_pose`)."""
    n = len(log.t)
    if x_p0 is None:
        x_p0 = first_pose(model, log.q[0, :3], log.path, int(log.rows[0]), progress)
    progress(f"direct kinematics of {n} rows (Newton's method from row to row)")
    x_p, iterations = track_direct_kinematics(model, log.q[:, :3], x_p0, log.rows, log.path, log.dt)
    lo, hi = model.limits.radial_length
    bad = np.flatnonzero((x_p[:, 2] < lo) | (x_p[:, 2] > hi))
    if bad.size:
        k = int(bad[0])
        raise InputError(f"{log.path}: row {log.rows[k]}: the leg lengths give r = {x_p[k, 2]:.9g} m, outside "
                         f"limits.radial_length [{lo:g}, {hi:g}] of model '{model.name}'")
    x = np.column_stack([x_p, log.q[:, 3:]])
    fs, dt = log.fs, log.dt
    progress(f"zero-phase Butterworth low-pass, order {order}, cutoff {cutoff:g} Hz at {fs:.6g} Hz")
    filtered = signal.filtfilt(np.column_stack([x, log.tau]), cutoff, fs, order)
    xf, tf = filtered[:, :6], filtered[:, 6:]
    xd, xdd = signal.central_differences(xf, dt)  # rows 1 .. n-2
    edge, d = max(1, signal.edge_samples(cutoff, fs)), decimation(cutoff, fs)
    keep = np.arange(edge, n - edge, d)
    return States(log.t[keep], xf[keep], xd[keep - 1], xdd[keep - 1], tf[keep], log.rows[keep], cutoff, order, edge,
                  d, fs, n, x, iterations)


# --------------------------------------------------------------------------- least squares


def actuator_regressor(model: Model) -> ca.Function:
    """``A(x, xdot, xddot) = J^T Y_b`` (6 x n_b): ``tau = A pi_b`` (``tau_p = J_p^T gamma_p``,
    ``tau_w = gamma_w``)."""
    from tricept.derive.regressor import actuator_base_regressor

    key = cache_key(model) + ("actuator_regressor",)
    if key not in _FUNCTIONS:
        x, xd, y = ca.SX.sym("x", 6), ca.SX.sym("xdot", 6), ca.SX.sym("y", 6)
        _FUNCTIONS[key] = ca.Function("actuator_regressor", [x, xd, y],
                                      [ca.cse(actuator_base_regressor(model, x, xd, y))])
    return _FUNCTIONS[key]


def stacked_regressor(model: Model, x: np.ndarray, xdot: np.ndarray, xddot: np.ndarray,
                      function: ca.Function | None = None) -> np.ndarray:
    """``J^T Y_b`` at each row of (m, 6) arrays: (m, 6, n_b)."""
    f = function if function is not None else actuator_regressor(model)
    m = len(x)
    out = np.array(f.map(m)(np.asarray(x, float).T, np.asarray(xdot, float).T, np.asarray(xddot, float).T))
    n_b = out.shape[1] // m
    return out.reshape(6, m, n_b).transpose(1, 0, 2)


@dataclass(frozen=True)
class Estimate:
    """The weighted least-squares estimate of the base parameters."""

    names: tuple[str, ...]
    values: np.ndarray  # pi_b_hat
    sigma: np.ndarray  # standard deviations
    covariance: np.ndarray
    info_factor: np.ndarray  # F, F^T F = covariance^-1
    channel_sigma: np.ndarray  # (6,) residual standard deviation of each channel after step 1: the weights' inverse
    residual_rms: np.ndarray  # (6,) RMS of tau - A pi_b_hat, per channel (N, N m)
    tau_rms: np.ndarray  # (6,) RMS of the forces, per channel
    predicted: np.ndarray  # (m, 6) A pi_b_hat
    condition: float  # of the weighted regressor W
    condition_scaled: float  # of W with unit columns
    sigma_w: float  # residual standard deviation of the weighted problem (about 1)
    n_rows: int  # equations: 6 m

    @property
    def relative_sigma(self) -> np.ndarray:
        """100 sigma / |pi_b_hat| (percent; inf for an estimate of exactly zero)."""
        with np.errstate(divide="ignore"):
            return 100.0 * self.sigma / np.abs(self.values)


def _r_factor(m: np.ndarray, block: int = 256) -> np.ndarray:
    """The triangular factor R of ``m = Q R``, by QR of blocks of rows (small LAPACK calls: fast
    on a busy machine, where one large multithreaded call is not)."""
    r = np.zeros((0, m.shape[1]))
    for i in range(0, m.shape[0], block):
        r = np.linalg.qr(np.vstack([r, m[i:i + block]]), mode="r")
    return r


def _scaled_solve(w: np.ndarray, y: np.ndarray, names, source: str):
    """Least squares ``w theta = y`` with unit columns: (theta, column norms, singular values and
    V^T of the scaled ``w``)."""
    norms = np.linalg.norm(w, axis=0)
    if np.any(norms == 0):
        dead = [names[i] for i in np.flatnonzero(norms == 0)]
        raise InputError(f"{source}: the motion does not excite base parameter{'s' if len(dead) > 1 else ''} "
                         f"{', '.join(dead)} at all (their regressor columns are zero)")
    n = w.shape[1]
    r_aug = _r_factor(np.column_stack([w / norms, y]))
    u, s, vt = np.linalg.svd(r_aug[:n, :n])
    if s[-1] < RANK_TOLERANCE * s[0]:
        weak = np.flatnonzero(s < RANK_TOLERANCE * s[0])
        v = np.abs(vt[weak]).max(axis=0)
        worst = [names[i] for i in np.argsort(-v)[:3]]
        raise InputError(f"{source}: the motion does not excite every base parameter: the scaled regressor's "
                         f"condition number is {s[0] / s[-1]:.3g} (rank {len(s) - len(weak)} of {len(s)}); "
                         f"not separable: {', '.join(worst)}; use a richer excitation (tricept excite)")
    theta = (vt.T @ ((u.T @ r_aug[:n, n]) / s)) / norms
    return theta, norms, s, vt


def _channel_sigma(a_j: np.ndarray, tau_j: np.ndarray) -> float:
    """Residual standard deviation of one channel's own ordinary least squares, ``||rho_j|| /
    sqrt(m - rank_j)`` (0 if the channel has no more rows than its rank)."""
    norms = np.linalg.norm(a_j, axis=0)
    seen = norms > 1e-12 * max(norms.max(), 1e-300)
    if not np.any(seen):
        return float(np.sqrt(np.mean(tau_j ** 2)))
    cols = a_j[:, seen] / norms[seen]
    r = _r_factor(np.column_stack([cols, tau_j]))
    k = cols.shape[1]
    sv = np.linalg.svd(r[:k, :k], compute_uv=False)
    rank = int(np.sum(sv > RANK_TOLERANCE * sv[0]))
    dof = len(tau_j) - rank
    if dof <= 0:
        return 0.0
    u, sv, vt = np.linalg.svd(r[:k, :k])
    keep = sv > RANK_TOLERANCE * sv[0]
    qty = r[:k, k]
    # Residual^2 = |R_aug[k, k]|^2 (outside the columns' span) + the part of Q^T y outside the kept rank.
    outside = float(np.sum((u[:, ~keep].T @ qty) ** 2)) + float(r[k, k] ** 2 if r.shape[0] > k else 0.0)
    return float(np.sqrt(outside / dof))


def weighted_least_squares(a: np.ndarray, tau: np.ndarray, names: tuple[str, ...], source: str = "the data") -> Estimate:
    """Gautier's two-step weighted least squares of ``tau = A pi_b`` (module notes, step 3):
    ``a`` (m, 6, n_b), ``tau`` (m, 6). First each channel ``j`` alone, ``A_j pi_b = tau_j``, by
    ordinary least squares (the parameters it does not see dropped by a rank-revealing solve):
    its residual standard deviation ``sigma_j = ||rho_j|| / sqrt(m - rank_j)`` (at least
    CHANNEL_SIGMA_FLOOR of its RMS force). Then the six channels together, each row divided by
    its channel's ``sigma_j``: the weighted problem ``W pi_b = y`` gives ``pi_b_hat`` and the
    covariance ``sigma_w^2 (W^T W)^-1``, ``sigma_w^2 = ||y - W pi_b_hat||^2 / (6 m - n_b)`` (about
    1 when the weights are right)."""
    a, tau = np.asarray(a, float), np.asarray(tau, float)
    m, _, n_b = a.shape
    if 6 * m <= n_b:
        raise InputError(f"{source}: {m} rows give {6 * m} equations for {n_b} base parameters: too few")
    tau_rms = np.sqrt(np.mean(tau ** 2, axis=0))
    sig = np.array([_channel_sigma(a[:, j, :], tau[:, j]) for j in range(6)])
    sig = np.maximum(sig, np.maximum(CHANNEL_SIGMA_FLOOR * tau_rms, 1e-300))
    w = (a / sig[None, :, None]).reshape(6 * m, n_b)
    y = (tau / sig[None, :]).reshape(6 * m)
    theta, norms, s, vt = _scaled_solve(w, y, names, source)
    r = y - w @ theta
    sigma_w = float(np.sqrt(r @ r / (6 * m - n_b)))
    # W = Ws diag(norms), Ws = U S V^T: (W^T W)^-1 = diag(1/norms) V S^-2 V^T diag(1/norms).
    vs = (vt.T / s) / norms[:, None]
    cov = sigma_w ** 2 * vs @ vs.T
    info = (s[:, None] * vt) * norms[None, :] / sigma_w  # F^T F = cov^-1
    predicted = a @ theta
    resid = tau - predicted
    cond = np.linalg.svd((s[:, None] * vt) * norms[None, :], compute_uv=False)  # W's, from its R factor
    return Estimate(tuple(names), theta, np.sqrt(np.diag(cov)), cov, info, sig, np.sqrt(np.mean(resid ** 2, axis=0)),
                    tau_rms, predicted, float(cond[0] / cond[-1]), float(s[0] / s[-1]), sigma_w, 6 * m)


def identify_from_states(model: Model, x, xdot, xddot, tau, source: str = "the data") -> Estimate:
    """The weighted least-squares estimate from states and forces directly (no filtering): (m, 6)
    arrays ``x, xdot, xddot`` and actuator forces ``tau``. For simulated data, or a log already
    filtered elsewhere."""
    from tricept.derive.regressor import base_parameters

    base = base_parameters(model)
    a = stacked_regressor(model, x, xdot, xddot)
    return weighted_least_squares(a, tau, base.names, source)


# --------------------------------------------------------------------------- the model file


def _f(v: float) -> str:
    v = float(v)
    if not math.isfinite(v):
        raise RunError(f"cannot write a model file with a non-finite number ({v})")
    return repr(v + 0.0)  # -0.0 -> 0.0


def _list(values) -> str:
    return "[" + ", ".join(_f(v) for v in values) + "]"


def _lists(rows) -> str:
    return "[" + ", ".join(_list(r) for r in rows) + "]"


def model_toml(model: Model, bodies: dict[str, Body], piston: tuple, cylinder: tuple, header: list[str]) -> str:
    """The text of a model file (spec section 4): ``model``'s name, gravity, home, geometry,
    limits, Cardan axes and calibration offsets; ``bodies`` (the six arm bodies); ``piston`` and ``cylinder`` as
    (mass, com along the leg, inertia about the com). ``header`` lines become comments. Floats
    are written with ``repr`` (round-trip exact)."""
    from tricept.model import BODY_NAMES

    g, lim = model.geometry, model.limits
    out = [f"# {h}" if h else "#" for h in header]
    out += [f'name = "{model.name}"', f"gravity = {_list(model.gravity)}", f"home = {_list(model.home)}", "",
            "[geometry]", f"base_joints = {_lists(g.base_joints)}", f"platform_joints = {_lists(g.platform_joints)}",
            f"wrist_offset = {_f(g.wrist_offset)}", f"tool_offset = {_f(g.tool_offset)}", "",
            "[limits]", f"leg_length = {_list(lim.leg_length)}", f"radial_length = {_list(lim.radial_length)}",
            f"wrist = {_lists(lim.wrist)}"]
    out += [f"{key} = {_f(getattr(lim, key))}" for key in PASSIVE_LIMIT_KEYS if getattr(lim, key) is not None]
    for name in BODY_NAMES:
        b = bodies[name]
        out += ["", f"[bodies.{name}]", f"mass = {_f(b.mass)}", f"com = {_list(b.com)}", f"inertia = {_list(b.inertia)}"]
    out += ["", "[legs]", f"piston_mass = {_f(piston[0])}", f"cylinder_mass = {_f(cylinder[0])}"]
    exact = model.legs.exact
    if exact is not None:
        out += [f"cardan_axes = {_lists(exact.cardan_axes)}", f"cylinder_com = {_f(cylinder[1])}",
                f"cylinder_inertia = {_list(cylinder[2])}", f"piston_com = {_f(piston[1])}",
                f"piston_inertia = {_list(piston[2])}"]
    cal = model.calibration
    if not cal.is_zero:  # the joint zero offsets belong to the robot, not to its dynamics: kept as they are
        out += ["", "[calibration]", f"leg_length_offsets = {_list(cal.leg_length_offsets)}",
                f"wrist_angle_offsets = {_list(cal.wrist_angle_offsets)}"]
    return "\n".join(out) + "\n"


# --------------------------------------------------------------------------- the command


@dataclass
class Result:
    """What ``tricept identify`` did: every number of its summary and sidecar."""

    model: Model
    base: object  # tricept.derive.regressor.BaseParameters of the nominal model
    states: States
    estimate: Estimate
    consistent: object  # tricept.ident.consistent.Consistent
    out: Path
    identified: Model
    predicted_consistent: np.ndarray  # (m, 6) tau of the written model at the rows used
    files: list[Path]
    seconds: dict[str, float]
    log: Log


def predict_tau(model: Model, x, xdot, xddot) -> np.ndarray:
    """Actuator forces (m, 6) of ``model`` along (m, 6) states: ``J^T gamma``, gamma from the
    exact model's inverse dynamics when the model file has the exact leg keys (else the
    approximate one's)."""
    name = "exact_inverse_dynamics" if model.legs.exact is not None else "inverse_dynamics"
    fs = _functions(model, name, "actuator_forces")
    m = len(x)
    xt = np.asarray(x, float).T
    gamma = fs[name].map(m)(xt, np.asarray(xdot, float).T, np.asarray(xddot, float).T)
    return np.array(fs["actuator_forces"].map(m)(xt, gamma)).T


def run_identify(data: Path, model_path: str | Path | None, out: Path, cutoff: float = DEFAULT_CUTOFF,
                 plots: Path | None = None, progress: Progress = lambda m: None,
                 command: list[str] | None = None) -> Result:
    """``tricept identify`` (module notes): read and check the log, identify, write ``out`` (the
    model file), its sidecar ``out.meta.json`` and, with ``plots``, PNG figures."""
    from tricept.derive.regressor import base_parameters
    from tricept.ident.consistent import consistent_parameters
    from tricept.io.csvio import check_output_path
    from tricept.io.provenance import write_sidecar

    seconds = {}
    t0 = time.perf_counter()
    out = Path(out)
    check_output_path(out)
    if plots is not None and Path(plots).exists() and not Path(plots).is_dir():
        raise InputError(f"--plots {plots}: exists and is not a folder")
    model = load_model(model_path)
    base = base_parameters(model)
    log = read_log(Path(data), model, cutoff, base.size)
    progress(f"{log.path}: {len(log.t)} rows at {log.fs:.6g} Hz over {log.t[-1] - log.t[0]:.6g} s"
             + (f" (ignored columns: {', '.join(log.ignored)})" if log.ignored else ""))
    seconds["read"] = time.perf_counter() - t0

    t1 = time.perf_counter()
    states = log_states(log, model, cutoff, progress=progress)
    seconds["states"] = time.perf_counter() - t1
    progress(f"least squares on {len(states.t)} rows x 6 channels ({states.edge} dropped at each end, one in "
             f"{states.decimation} kept) for {base.size} base parameters")
    t1 = time.perf_counter()
    est = identify_from_states(model, states.x, states.xdot, states.xddot, states.tau, str(log.path))
    seconds["least_squares"] = time.perf_counter() - t1

    progress("physically consistent parameters (IPOPT)")
    t1 = time.perf_counter()
    cons = consistent_parameters(model, base, est.values, est.info_factor, est.sigma)
    seconds["consistent"] = time.perf_counter() - t1

    header = [f"Identified by tricept identify (tricept {__version__}) from the log {log.path.name}",
              f"(sha256 {log.sha256}), {len(log.t)} rows at {log.fs:.6g} Hz.",
              f"Nominal model '{model.name}' (sha256 {model.sha256}): geometry, limits, gravity, home and",
              "Cardan axes are its own; the bodies' masses, centres of mass and inertias are identified.",
              f"Filter: zero-phase Butterworth order {states.order}, cutoff {cutoff:g} Hz; {states.edge} rows dropped "
              f"at each end, one in {states.decimation} kept ({len(states.t)} rows).",
              f"Weighted least squares on {base.size} base parameters, condition number of W {est.condition:.4g};",
              f"physically consistent step with lambda = {cons.lam:g}: K pi is {cons.mahalanobis:.4g} "
              "(Mahalanobis) from the estimate.",
              f"Every number of the identification: the sidecar {out.stem}.meta.json; the method: "
              "docs/identification.md."]
    text = model_toml(model, cons.bodies, cons.piston, cons.cylinder, header)
    try:  # the validator, before anything is written
        parse_model(tomllib.loads(text))
    except (ValidationError, tomllib.TOMLDecodeError) as exc:
        raise RunError(f"{out}: the identified model would be refused by the model validator (a bug in tricept): "
                       f"{exc}") from None
    write_text(out, text)
    identified = load_model(out)
    pred = predict_tau(identified, states.x, states.xdot, states.xddot)
    files = [out]
    summary = _summary_json(log, states, base, est, cons, pred, model)
    summary["identified_model_sha256"] = identified.sha256
    sidecar = write_sidecar(out, model, command, identification=summary)
    files.append(sidecar)
    if plots is not None:
        progress(f"plots into {plots}")
        files += plot_results(Path(plots), states, est, cons, base, model, pred)
    seconds["total"] = time.perf_counter() - t0
    return Result(model, base, states, est, cons, out, identified, pred, files, seconds, log)


def _summary_json(log: Log, states: States, base, est: Estimate, cons, pred: np.ndarray, model: Model) -> dict:
    resid_c = np.sqrt(np.mean((states.tau - pred) ** 2, axis=0))
    return {
        "data": {"file": log.path.name, "sha256": log.sha256, "rows": len(log.t), "sample_rate_hz": log.fs,
                 "ignored_columns": list(log.ignored)},
        "filter": {"kind": "Butterworth low-pass, forward and backward (zero phase), odd-reflection padding",
                   "order": states.order, "cutoff_hz": states.cutoff, "edge_rows_dropped_each_end": states.edge,
                   "decimation": states.decimation, "rows_used": len(states.t)},
        "least_squares": {"equations": est.n_rows, "condition_number_W": est.condition,
                          "condition_number_W_unit_columns": est.condition_scaled, "sigma_w": est.sigma_w,
                          "channel_sigma": est.channel_sigma.tolist(), "residual_rms": est.residual_rms.tolist(),
                          "tau_rms": est.tau_rms.tolist()},
        "consistent": {"lambda": cons.lam, "ipopt_status": cons.status, "mahalanobis_distance": cons.mahalanobis,
                       "max_abs_z": float(np.max(np.abs(cons.z))), "divergence_from_nominal": cons.divergence,
                       "residual_rms": resid_c.tolist(),
                       "standard_parameters": dict(zip(_standard_names(model), cons.pi.tolist()))},
        "base_parameters": [
            {"name": n, "definition": d, "nominal": float(v0), "identified": float(v), "sigma": float(s),
             "relative_sigma_percent": float(r) if math.isfinite(r) else None, "consistent": float(c),
             "consistent_minus_identified_in_sigma": float(z) if math.isfinite(z) else None}
            for n, d, v0, v, s, r, c, z in zip(base.names, base.definitions, base.values, est.values, est.sigma,
                                               est.relative_sigma, cons.k_pi, cons.z)],
    }


def _standard_names(model: Model) -> tuple[str, ...]:
    from tricept.derive.parameters import standard_names

    return standard_names(model)


def format_summary(result: Result) -> str:
    """The table that ``tricept identify`` prints, and its figures of merit."""
    base, est, cons = result.base, result.estimate, result.consistent
    width = max(len(n) for n in base.names)
    lines = [f"{'base parameter':<{width}}  {'nominal':>12}  {'identified':>12}  {'sigma':>10}  {'%':>8}  "
             f"{'consistent':>12}"]
    for n, v0, v, s, r, c in zip(base.names, base.values, est.values, est.sigma, est.relative_sigma, cons.k_pi):
        rel = f"{r:8.3g}" if math.isfinite(r) and r < 1e6 else f"{'>1e6':>8}"
        lines.append(f"{n:<{width}}  {v0:12.6g}  {v:12.6g}  {s:10.3g}  {rel}  {c:12.6g}")
    st = result.states
    lines.append(f"{len(st.t)} rows x 6 channels from {st.n_log} log rows (cutoff {st.cutoff:g} Hz, {st.edge} dropped "
                 f"at each end, one in {st.decimation}); condition number of W {est.condition:.4g} "
                 f"(unit columns {est.condition_scaled:.4g}); sigma_w {est.sigma_w:.4g}")
    lines.append("residual RMS per channel (tau1..tau6, N and N m): "
                 + ", ".join(f"{v:.3g}" for v in est.residual_rms)
                 + "; of the RMS force: " + ", ".join(f"{100 * v / t:.2g} %" for v, t in zip(est.residual_rms, est.tau_rms)))
    resid_c = np.sqrt(np.mean((st.tau - result.predicted_consistent) ** 2, axis=0))
    lines.append(f"physically consistent model (lambda {cons.lam:g}, IPOPT {cons.status}): K pi within "
                 f"{np.max(np.abs(cons.z)):.3g} sigma of the estimate (Mahalanobis distance {cons.mahalanobis:.3g} "
                 f"for {base.size} parameters); its residual RMS: " + ", ".join(f"{v:.3g}" for v in resid_c))
    from tricept.ident.consistent import GOOD_STATUS

    if cons.status not in GOOD_STATUS:
        lines.append(f"warning: IPOPT did not converge ({cons.status}): the model written is physical but may not be "
                     "the one closest to the estimate")
    lines.append(f"{result.out}: identified model; {result.files[1]}: every number")
    return "\n".join(lines)


# --------------------------------------------------------------------------- simulated logs


@dataclass(frozen=True)
class FourierMotion:
    """A finite Fourier series motion, the form of ``tricept excite`` (Swevers et al. 1997):
    ``x_k(t) = x0_k + sum_l a_kl / (w l) sin(w l t) - b_kl / (w l) cos(w l t)``, ``w = 2 pi / period``.
    :func:`random_motion` makes one for tests and docs; ``tricept excite`` optimises one."""

    x0: np.ndarray  # (6,)
    a: np.ndarray  # (6, H)
    b: np.ndarray  # (6, H)
    period: float

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x, xdot, xddot at the times ``t``, each (len(t), 6)."""
        t = np.atleast_1d(np.asarray(t, float))[:, None]
        w = 2 * np.pi / self.period
        wl = w * np.arange(1, self.a.shape[1] + 1)[None, :]
        s, c = np.sin(wl * t), np.cos(wl * t)
        x = self.x0 + (s / wl) @ self.a.T - (c / wl) @ self.b.T
        return x, c @ self.a.T + s @ self.b.T, (-s * wl) @ self.a.T + (c * wl) @ self.b.T


def changed_robot_text(nominal: Model, note: str) -> str:
    """A model file of a robot that differs from ``nominal`` (with the exact leg keys) as a real
    one would: masses 0.85 to 1.3 times, centres of mass moved by up to 2 cm, the tool's inertia
    reshaped with a product of inertia, the legs' bodies changed. The simulated plant of the
    end-to-end test and of examples/identification.py."""
    changes = {  # body: (mass factor, com shift)
        "gimbal": (1.2, (0.0, 0.0, 0.0)), "sleeve": (0.9, (0.01, 0.0, 0.02)), "platform": (1.1, (0.0, 0.01, 0.02)),
        "wrist1": (0.85, (0.0, 0.0, 0.0)), "wrist2": (1.15, (0.005, 0.0, 0.01)), "wrist3": (1.3, (0.01, -0.005, 0.02)),
    }
    bodies = {}
    for name, body in nominal.bodies.items():
        k, shift = changes[name]
        inertia = tuple(k * v for v in body.inertia)
        if name == "wrist3":
            inertia = (1.5 * inertia[0], 1.3 * inertia[1], 1.4 * inertia[2], 0.002, 0.0, 0.0)
        bodies[name] = Body(k * body.mass, tuple(c + s for c, s in zip(body.com, shift)), inertia)
    ex = nominal.legs.exact
    piston = (1.2 * nominal.legs.piston_mass, ex.piston_com + 0.02, tuple(1.2 * v for v in ex.piston_inertia))
    cylinder = (0.9 * nominal.legs.cylinder_mass, ex.cylinder_com + 0.02, tuple(0.9 * v for v in ex.cylinder_inertia))
    return model_toml(nominal, bodies, piston, cylinder, [note])


def random_motion(model: Model, seed: int = 0, period: float = 10.0, harmonics: int = 5,
                  span=(0.3, 0.3, 0.2, 1.5, 0.9, 2.0), margin: float = 0.01) -> FourierMotion:
    """A random Fourier motion about the model's home pose (not optimised: a stand-in for
    ``tricept excite`` in tests and docs). Coefficients ``N(0, 1)``; each coordinate centred on the
    home pose and scaled to the half range ``span`` (rad, rad, m, rad, rad, rad), then all shrunk
    together by 3 % steps until the legs, r and the wrist stay ``margin`` inside the limits."""
    from tricept.model import leg_lengths

    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(6, harmonics)), rng.normal(size=(6, harmonics))
    x0 = np.array(model.home, float)
    t = np.linspace(0.0, period, 801)
    raw = FourierMotion(np.zeros(6), a, b, period).evaluate(t)[0]
    scale = np.asarray(span, float) / (0.5 * (raw.max(axis=0) - raw.min(axis=0)))
    lim = model.limits
    bounds = [lim.radial_length] + list(lim.wrist)
    for shrink in 0.97 ** np.arange(80):
        k = scale * shrink
        k = k[:, None]
        motion = FourierMotion(np.zeros(6), a * k, b * k, period)
        raw = motion.evaluate(t)[0]
        centre = 0.5 * (raw.max(axis=0) + raw.min(axis=0))
        motion = FourierMotion(x0 - centre, a * k, b * k, period)
        x = motion.evaluate(t)[0]
        q = np.array([leg_lengths(model.geometry, tuple(r[:3])) for r in x[::2]])
        ok = q.min() >= lim.leg_length[0] + margin and q.max() <= lim.leg_length[1] - margin
        for j, (lo, hi) in zip(range(2, 6), bounds):
            ok = ok and x[:, j].min() >= lo + margin and x[:, j].max() <= hi - margin
        if ok:
            return motion
    raise RunError(f"no random motion of seed {seed} fits the limits of model '{model.name}'")


def simulated_log(plant: Model, t, motion, noise_q=(1e-5, 1e-5, 1e-5, 1e-4, 1e-4, 1e-4), noise_tau: float = 0.01,
                  seed: int = 0) -> dict[str, np.ndarray]:
    """A log of ``plant`` along ``motion`` (anything with ``evaluate(t) -> x, xdot, xddot``):
    ``q = (ik(x_p), x_w)`` as the sensors read it (less the plant's calibration offsets, which
    :func:`read_log` adds back) plus Gaussian noise of ``noise_q`` (m, rad; per joint), ``tau = J^T
    gamma`` of the plant's inverse dynamics (the exact model's when it has the exact keys) plus
    Gaussian noise of ``noise_tau`` times each channel's RMS. Returns ``t, x, xdot, xddot, q,
    tau`` (noisy) and ``q_clean, tau_clean``."""
    t = np.asarray(t, float)
    x, xd, xdd = motion.evaluate(t)
    tau = predict_tau(plant, x, xd, xdd)
    ik = _functions(plant, "ik")["ik"]
    q = np.column_stack([np.array(ik.map(len(t))(x[:, :3].T)).T, x[:, 3:]]) - np.array(plant.calibration.offsets)
    rng = np.random.default_rng(seed)
    qn = q + rng.normal(size=q.shape) * np.asarray(noise_q, float)
    taun = tau + rng.normal(size=tau.shape) * noise_tau * np.sqrt(np.mean(tau ** 2, axis=0))
    return {"t": t, "x": x, "xdot": xd, "xddot": xdd, "q": qn, "tau": taun, "q_clean": q, "tau_clean": tau}


def write_log(path: Path, log: dict[str, np.ndarray]) -> Path:
    """Write ``t, q1..q6, tau1..tau6`` of :func:`simulated_log` as a log CSV."""
    from tricept.io.csvio import write_csv

    write_csv(Path(path), REQUIRED, np.column_stack([log["t"], log["q"], log["tau"]]))
    return Path(path)


# --------------------------------------------------------------------------- plots


def plot_fit(t: np.ndarray, tau: np.ndarray, predictions: dict[str, np.ndarray], path: Path, title: str) -> Path:
    """Measured vs predicted forces, one panel per actuator."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tricept.analysis.plot import save_figure

    fig, axes = plt.subplots(3, 2, sharex=True, figsize=(10, 8))
    for j in range(6):
        ax = axes[j % 3, j // 3]
        ax.plot(t, tau[:, j], "k-", lw=1.6, label="measured (filtered)")
        for (label, p), style in zip(predictions.items(), ("--", ":")):
            ax.plot(t, p[:, j], style, lw=1.2, label=label)
        rms = np.sqrt(np.mean(tau[:, j] ** 2))
        errs = ", ".join(f"{100 * np.sqrt(np.mean((p[:, j] - tau[:, j]) ** 2)) / rms:.2g} %" for p in predictions.values())
        ax.set_title(f"tau{j + 1} [{FORCE_UNITS[j]}]: RMS error {errs}", fontsize=9)
        ax.grid(True)
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 1].set_xlabel("t [s]")
    fig.suptitle(title)
    return save_figure(fig, path)


def plot_parameters(names, nominal, estimate, sigma, consistent, path: Path, true=None) -> Path:
    """Each base parameter, identified with its 2-sigma bar, against the nominal (and the
    consistent model's, and the true one if known), each scaled by max(|nominal|, |identified|,
    1e-3 max |nominal|) so that all fit one axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tricept.analysis.plot import save_figure

    nominal, estimate, sigma, consistent = (np.asarray(v, float) for v in (nominal, estimate, sigma, consistent))
    scale = np.maximum(np.maximum(np.abs(nominal), np.abs(estimate)), 1e-3 * np.abs(nominal).max())
    y = np.arange(len(names))[::-1]
    fig, ax = plt.subplots(figsize=(8, 0.22 * len(names) + 1.5))
    ax.errorbar(estimate / scale, y, xerr=2 * sigma / scale, fmt="o", ms=4, capsize=2, label="identified, 2 sigma")
    ax.plot(nominal / scale, y, "kx", ms=5, label="nominal model file")
    ax.plot(consistent / scale, y, "g+", ms=7, label="physically consistent")
    if true is not None:
        ax.plot(np.asarray(true, float) / scale, y, "r|", ms=9, label="true (simulation)")
    ax.set_yticks(y)
    ax.set_yticklabels(names, fontsize=7)
    ax.set_xlabel("value / max(|nominal|, |identified|, 1e-3 max|nominal|)")
    ax.set_xlim(-1.6, 1.6)
    ax.grid(True, axis="x")
    ax.legend(loc="upper left", fontsize=7)
    ax.set_title("Base parameters")
    return save_figure(fig, path)


def plot_results(out: Path, states: States, est: Estimate, cons, base, model: Model, pred: np.ndarray) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    return [plot_fit(states.t, states.tau, {"least squares pi_b_hat": est.predicted, "consistent model file": pred},
                     out / "identify_fit.png", "Measured vs predicted actuator forces (rows of the identification)"),
            plot_parameters(base.names, base.values, est.values, est.sigma, cons.k_pi, out / "identify_parameters.png")]
