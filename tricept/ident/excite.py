"""``tricept excite``: an excitation trajectory for identifying the base parameters ``pi_b``.

The motion
----------
Each coordinate of ``x = (alpha, beta, r, q4, q5, q6)`` follows a finite Fourier series
(Swevers, Ganseman, Tukel, De Schutter and Van Brussel, IEEE Trans. Robot. Autom. 13(5), 1997)::

    x_k(t) = x0_k + sum_{l=1..H} a_kl / (w l) sin(w l t) - b_kl / (w l) cos(w l t),   w = 2 pi / T
    xdot_k(t) = sum_l a_kl cos(w l t) + b_kl sin(w l t)
    xddot_k(t) = sum_l -a_kl w l sin(w l t) + b_kl w l cos(w l t)

with ``H`` harmonics (``harmonics``, default 5) and period ``T`` (``period``, default 10 s, the
fundamental ``f = 1/T = 0.1 Hz``). ``x0`` is the series' offset, not the start pose: the start
pose is ``x(0) = x0 - sum_l b_l / (w l)``. The coefficients of the first harmonic are not free:
``a_k1 = -sum_{l>=2} a_kl`` and ``b_k1 = -sum_{l>=2} l b_kl``, which make ``xdot(0) = 0`` and
``xddot(0) = 0``, so the motion starts (and, being periodic, ends every period) at rest. Bring
the robot to ``x(0)`` (``Excitation.x_start``, also in the sidecar and printed by the command)
at rest before running it. The written trajectory covers ``periods`` whole periods
at the time step ``dt`` (default 0.01 s), from ``t = 0`` to ``t = periods T`` inclusive.

The criterion
-------------
A robot measures actuator forces, so the regressor is stacked in the actuator space: at each
sample ``tau = J^T gamma = J^T Y_b pi_b``, i.e. the sample's 6 rows are
``W_j = [J_p^T Y_b[0:3, :]; Y_b[3:6, :]]`` (``J_p^T`` applied as ``(J_p^{-1})^{-T}``, a solve with
the generated ``jac_p_inv``, exactly what ``actuator_forces`` does column by column). The
``N`` samples (``samples``, default 60, at ``t_j = j T / N`` over one period) stack into
``W`` (6N x n_b).

Columns are scaled to unit Euclidean norm over the samples (``W D``, ``D = diag(1/|W_:j|)``,
equilibration). This makes the number independent of the parameters' units (kg, kg m,
kg m^2) and of the nominal values (many of which are zero, so they cannot scale anything),
and by van der Sluis' theorem it is within a factor ``sqrt(n_b)`` of the smallest condition
number any column scaling can reach. :func:`condition_number` returns ``cond_2(W D)``;
``scaled=False`` gives the unscaled ``cond_2(W)``, which mixes units and is reported for
reference only.

The objective is smooth: with ``C = D W^T W D`` (the columns' correlation matrix, ``tr C =
n_b``) the optimiser minimises ``log(|C|_F |C^-1|_F)``, the log of the Frobenius-norm condition
number of ``C``. Unlike ``lambda_max / lambda_min`` it is differentiable where eigenvalues
cross (it sums over all of them, ``|C|_F^2 = sum lambda^2``, ``|C^-1|_F^2 = sum lambda^-2``) and
it bounds the target: ``cond_2(W D)^2 = cond_2(C) <= |C|_F |C^-1|_F <= n_b cond_2(C)``. The
scaling ``D`` is re-evaluated at every iterate, so the optimiser's number and the reported one
are the same definition. IPOPT (bundled with CasADi) solves it with a limited-memory Hessian.

``N = 60`` is a compromise: on this project's 2-core machine the default run takes about 12 s
of CPU (100 IPOPT iterations: the cap :data:`MAX_ITER`, an iteration count rather than a time
so that the result does not depend on the machine; most of the improvement comes in the first
40), 15-25 s of wall time while the machine is shared; ``N = 40`` takes about 8 s of CPU and
ends a little worse conditioned (422 against 392 for the shipped model). A solve stopped at the
cap is fine: the result is what passes the dense check below.

The constraints
---------------
At every constraint point (``2 N`` points uniform over the period, which include the ``N``
regressor samples), with the model's limits shrunk by the margins (``margin_length``, default
0.02 m, for legs and r; ``margin_angle``, default 0.05 rad, for the wrist):

- leg lengths ``q_p = ik(x_p)`` within ``limits.leg_length``; ``r`` within
  ``limits.radial_length``; ``q4, q5, q6`` within ``limits.wrist``;
- rates (the model file has none): ``|qdot_i| <= max_leg_rate`` (default 0.5 m/s) for
  ``qdot_p = J_p^{-1} xdot_p``, and ``|qdot_i| <= max_joint_rate`` (default 2 rad/s) for the
  wrist;
- the wrist's singular set: ``s sin(q5) >= 0.2`` (:data:`MIN_SIN_Q5`), ``s`` the sign of
  ``sin(q5)`` at the centre pose, so q5 stays on the home pose's side;
- the parallel singular set: ``s det J_p^{-1}(x_p) >= 0.5 |det J_p^{-1}(home)|``
  (:data:`MIN_DET_RATIO`), ``s`` its sign at home;
- for a model with the exact leg keys (whose base parameters include the legs' inertias), each
  leg axis at least 15 degrees (:data:`MIN_CARDAN_DEG`) from the line of its Cardan axis;
- for a model with ``limits.cardan`` or ``limits.spherical``, each passive joint's swing from
  home (``N_passive_cosines``) at most that limit less ``margin_angle``.

A trajectory can overshoot a bound between constraint points, so at the points the optimiser
keeps a little further inside (a quarter of each margin plus 1 mm or 3 mrad, 2 % of each rate
limit, 0.01 on sin q5, 2 % of the det bound, 1 degree for the Cardan angle: the ``INNER_*``
constants). Afterwards every constraint is checked with the stated limits and margins, without
tolerance, on a dense grid: every written row and at least :data:`CHECK_POINTS` points per
period. Where one is broken, the worst points are added to the constraint points and the
problem re-solved from the result (warm start, at most :data:`MAX_ITER_REFINE` iterations), with
the broken rows kept twice their overshoot further inside, at most :data:`MAX_REFINEMENTS` times;
a trajectory that still breaks one is refused (RunError), never written.

The start
---------
Random coefficients (``numpy.random.default_rng(seed)``), position amplitudes per harmonic of
``span_k / H`` (``span`` 0.3 rad for alpha and beta, half the range of r and of each wrist
angle) about the centre pose: ``model.home``, with q5 moved to the nearest value where
``|sin q5| = 0.4`` if home is closer to the wrist's singular set than that. The parallel and the
wrist coefficients are scaled down (by 0.8 at a time, separately: their constraints do not mix)
until the start meets every constraint, with the optimiser's allowances, on the dense grid. The
start's condition number is reported beside the result's, both on a re-sampling of ``10 N``
points (:data:`DENSE_FACTOR`).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Callable

import casadi as ca
import numpy as np

from tricept.errors import InputError, RunError
from tricept.io.table import Table
from tricept.model import PASSIVE_LIMIT_KEYS, Model, cache_key

DEFAULT_SAMPLES = 60
CONSTRAINT_DENSITY = 2  # constraint points per regressor sample
DENSE_FACTOR = 10  # the reported condition numbers use DENSE_FACTOR * samples points per period
CHECK_POINTS = 2000  # the dense check uses at least this many points per period (and every written row)
MIN_SIN_Q5 = 0.2
START_SIN_Q5 = 0.4  # the start's centre keeps |sin q5| at least this
MIN_DET_RATIO = 0.5
MIN_CARDAN_DEG = 15.0
# Between its constraint points a trajectory can overshoot them: at its constraint points the
# optimiser keeps this much further inside each checked bound (INNER_FRACTION of each margin plus
# INNER_LENGTH m or INNER_ANGLE rad; INNER_RATE of each rate limit; INNER_SIN, INNER_DET of the
# bound on sin q5 and the det ratio; INNER_CARDAN_DEG degrees), so that the dense check passes.
INNER_FRACTION = 0.25
INNER_LENGTH = 0.001
INNER_ANGLE = 0.003
INNER_RATE = 0.02
INNER_SIN = 0.01
INNER_DET = 0.02
INNER_CARDAN_DEG = 1.0
INNER_MIN = 1e-7
MAX_ITER_REFINE = 30  # iterations of each re-solve after a dense check failed
MAX_REFINEMENTS = 4
MAX_ITER = 100
START_SPAN_ANGLE = 0.3  # rad, alpha and beta
START_SHRINK = 0.8
MAX_ROWS = 2_000_000

_IPOPT = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
          "ipopt.hessian_approximation": "limited-memory", "ipopt.max_iter": MAX_ITER, "ipopt.tol": 1e-6,
          "ipopt.acceptable_tol": 1e-4, "ipopt.acceptable_iter": 10, "ipopt.constr_viol_tol": 1e-9}
_WARM = {"ipopt.max_iter": MAX_ITER_REFINE, "ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-5,
         "ipopt.warm_start_bound_push": 1e-8, "ipopt.warm_start_mult_bound_push": 1e-8,
         "ipopt.warm_start_slack_bound_push": 1e-8}


@dataclass(frozen=True)
class ExciteOptions:
    """Options of :func:`optimise` (module notes); :func:`check_options` says what is allowed."""

    harmonics: int = 5
    period: float = 10.0
    periods: int = 1
    dt: float = 0.01
    samples: int = DEFAULT_SAMPLES
    max_leg_rate: float = 0.5
    max_joint_rate: float = 2.0
    margin_length: float = 0.02
    margin_angle: float = 0.05
    seed: int = 0


def _is_int(v) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, bool)


def _is_real(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) and math.isfinite(v)


def check_options(o: ExciteOptions) -> None:
    """Raise InputError, one line per bad option, naming the option (and its flag) and its limit."""
    p: list[str] = []

    def bad(name: str, limit: str) -> None:
        p.append(f"{name} = {getattr(o, name)!r} (--{name.replace('_', '-')}): {limit}")

    if not _is_int(o.harmonics) or not 2 <= o.harmonics <= 20:
        bad("harmonics", "must be an integer from 2 to 20 (the first harmonic is spent starting at rest)")
    if not _is_real(o.period) or not o.period > 0:
        bad("period", "must be a finite number of seconds above 0")
    if not _is_int(o.periods) or not o.periods >= 1:
        bad("periods", "must be an integer of at least 1")
    if not _is_real(o.dt) or not o.dt > 0:
        bad("dt", "must be a finite number of seconds above 0")
    elif _is_real(o.period) and o.period > 0:
        steps = o.period / o.dt
        if not o.dt < o.period:
            bad("dt", f"must be below the period {o.period:g} s")
        elif abs(steps - round(steps)) > 1e-9 * steps:
            bad("dt", f"must divide the period {o.period:g} s into a whole number of steps (period / dt = {steps:.9g})")
        elif _is_int(o.periods) and o.periods >= 1 and round(steps) * o.periods + 1 > MAX_ROWS:
            bad("dt", f"gives {round(steps) * o.periods + 1} rows, more than {MAX_ROWS}")
    if not _is_int(o.samples) or not 10 <= o.samples <= 1000:
        bad("samples", "must be an integer from 10 to 1000")
    elif _is_int(o.harmonics) and o.samples < 4 * o.harmonics:
        bad("samples", f"must be at least 4 x harmonics = {4 * o.harmonics} to resolve the highest harmonic")
    for name in ("max_leg_rate", "max_joint_rate"):
        if not _is_real(getattr(o, name)) or not getattr(o, name) > 0:
            bad(name, "must be a finite number above 0")
    for name in ("margin_length", "margin_angle"):
        if not _is_real(getattr(o, name)) or not getattr(o, name) >= 0:
            bad(name, "must be a finite number of at least 0")
    if not _is_int(o.seed) or not 0 <= o.seed < 2 ** 63:
        bad("seed", "must be an integer from 0 to 2^63 - 1")
    if p:
        raise InputError(*p)


# --------------------------------------------------------------------------- the Fourier series


def _omega(options: ExciteOptions) -> float:
    return 2.0 * math.pi / options.period


def _basis(t: np.ndarray, h: int, period: float) -> tuple[np.ndarray, ...]:
    """(n, H) matrices multiplying a and b in x, xdot, xddot."""
    w = 2.0 * math.pi / period
    wl = w * np.arange(1, h + 1)
    ph = np.outer(np.asarray(t, dtype=float), wl)
    s, c = np.sin(ph), np.cos(ph)
    return s / wl, -c / wl, c, s, -s * wl, c * wl


def _expansion(h: int) -> np.ndarray:
    """E: (x0, vec a, vec b) = E z, z = (x0, vec a[:, 1:], vec b[:, 1:]) (column-major vec),
    with the first harmonic's coefficients fixed by xdot(0) = xddot(0) = 0."""
    nz, nf = 6 + 12 * (h - 1), 6 + 12 * h
    e = np.zeros((nf, nz))
    e[:6, :6] = np.eye(6)
    for part in range(2):  # a, b
        f0, z0 = 6 + 6 * h * part, 6 + 6 * (h - 1) * part
        for k in range(6):
            for l in range(1, h):
                zi = z0 + k + 6 * (l - 1)
                e[f0 + k + 6 * l, zi] = 1.0
                e[f0 + k, zi] = -1.0 if part == 0 else -(l + 1.0)
    return e


def _split(full: np.ndarray, h: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x0 = full[:6].copy()
    a = full[6:6 + 6 * h].reshape(h, 6).T.copy()
    b = full[6 + 6 * h:].reshape(h, 6).T.copy()
    return x0, a, b


def _linear_maps(t: np.ndarray, h: int, period: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(6n x nz) maps from z to x, xdot, xddot at the times t, stacked time by time."""
    sx, cx, sv, cv, sa, ca_ = _basis(t, h, period)
    n = len(t)
    eye = np.eye(6)
    e = _expansion(h)
    ones = np.ones((n, 1))
    lx = np.hstack([np.kron(ones, eye), np.kron(sx, eye), np.kron(cx, eye)]) @ e
    zero = np.zeros((6 * n, 6))
    lv = np.hstack([zero, np.kron(sv, eye), np.kron(cv, eye)]) @ e
    la = np.hstack([zero, np.kron(sa, eye), np.kron(ca_, eye)]) @ e
    return lx, lv, la


@dataclass(frozen=True)
class Excitation:
    """An optimised excitation (module notes). ``condition`` and ``condition_start`` are
    ``cond_2(W D)`` (column-equilibrated) of the result and of the random start on ``10 N``
    samples; the ``*_unscaled`` ones are ``cond_2(W)``; ``stats`` has the rest (solver status,
    iterations, times, the smallest distance to each limit)."""

    model: Model
    options: ExciteOptions
    x0: np.ndarray  # (6) offset of the series
    a: np.ndarray  # (6, H)
    b: np.ndarray  # (6, H)
    condition: float
    condition_start: float
    condition_unscaled: float = math.nan
    condition_unscaled_start: float = math.nan
    stats: dict = field(default_factory=dict, compare=False)

    def __eq__(self, other) -> bool:
        if not isinstance(other, Excitation):
            return NotImplemented
        return (self.model == other.model and self.options == other.options
                and all(np.array_equal(getattr(self, k), getattr(other, k)) for k in ("x0", "a", "b"))
                and (self.condition, self.condition_start) == (other.condition, other.condition_start))

    __hash__ = None  # holds arrays

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x, xdot, xddot at the times ``t``, each (len(t), 6)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        sx, cx, sv, cv, sa, ca_ = _basis(t, self.a.shape[1], self.options.period)
        x = self.x0 + sx @ self.a.T + cx @ self.b.T
        return x, sv @ self.a.T + cv @ self.b.T, sa @ self.a.T + ca_ @ self.b.T

    def times(self) -> np.ndarray:
        """The output sample times: 0 to ``periods * period`` inclusive, step ``dt``."""
        o = self.options
        steps = int(round(o.period / o.dt)) * o.periods
        return np.arange(steps + 1) * o.dt

    def trajectory(self) -> Table:
        """The trajectory CSV (t,q1..q6,qd1..qd6, q readings: the format of ``tricept cldk
        --trajectory``) as a :class:`tricept.io.table.Table`."""
        return tables(self)[0]

    def full(self) -> Table:
        """The companion CSV with every column (+ qdd, x, xdot, xddot) as a Table."""
        return tables(self)[1]

    def to_csv(self, path: str | Path, command: list[str] | None = None) -> Path:
        """Write the trajectory ``path``, its full companion and their sidecars as ``tricept
        excite --out path`` does (:func:`write_trajectory`)."""
        return write_trajectory(self, Path(path), command)

    @property
    def x_start(self) -> np.ndarray:
        """x(0), where the robot must be (at rest) before the motion starts."""
        return self.evaluate(np.zeros(1))[0][0]

    def joint(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, qdot, qddot at the times ``t``, each (len(t), 6): leg lengths ``ik(x_p)``, their rates
        ``J_p^-1 xdot_p`` and accelerations ``J_p^-1 xddot_p + (d/dt J_p^-1) xdot_p``; the wrist's
        are x's."""
        x, xd, xdd = self.evaluate(t)
        f = _functions(self.model)["joint"].map(len(x))
        q, qd, qdd = (np.array(v).T for v in f(x[:, :3].T, xd[:, :3].T, xdd[:, :3].T))
        return (np.hstack([q, x[:, 3:]]), np.hstack([qd, xd[:, 3:]]), np.hstack([qdd, xdd[:, 3:]]))


# --------------------------------------------------------------------------- symbolic pieces

_FUNCTIONS: dict[tuple, dict] = {}


def _rot(axis: int, angle):
    c, s = ca.cos(angle), ca.sin(angle)
    if axis == 0:
        return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))
    return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))


def _functions(model: Model) -> dict:
    """The SX Functions this module uses, built once per model."""
    key = cache_key(model)
    if key in _FUNCTIONS:
        return _FUNCTIONS[key]
    from tricept.codegen.table import build_named
    from tricept.derive.regressor import base_parameters

    fs = build_named(model, "base_regressor", "ik", "jac_p_inv")
    n_b = base_parameters(model).size
    x, xd, y = ca.SX.sym("x", 6), ca.SX.sym("xd", 6), ca.SX.sym("y", 6)
    yb = fs["base_regressor"](x, xd, y)
    jinv = fs["jac_p_inv"](x[:3])
    w = ca.vertcat(ca.solve(jinv.T, yb[:3, :]), yb[3:, :])  # tau_p = J_p^T gamma_p = J_p^-T gamma_p
    out = {"n_b": n_b,
           "w": ca.Function("excite_w", [x, xd, y], [w]),
           "w_t": ca.Function("excite_w_t", [x, xd, y], [w.T])}

    # Constraint rows at one point (x, xdot); labels and units for messages.
    q = fs["ik"](x[:3])
    qd = ca.mtimes(jinv, xd[:3])
    rows = [q, qd, x[2:6], xd[3:6], ca.sin(x[4]), ca.det(jinv)]
    labels = ([f"leg {i} length" for i in (1, 2, 3)] + [f"leg {i} rate" for i in (1, 2, 3)] + ["r"]
              + [f"q{i}" for i in (4, 5, 6)] + [f"q{i} rate" for i in (4, 5, 6)] + ["sin q5", "det J_p^-1"])
    units = ["m"] * 3 + ["m/s"] * 3 + ["m"] + ["rad"] * 3 + ["rad/s"] * 3 + ["", ""]
    group = [0] * 6 + [0] + [1] * 3 + [1] * 3 + [1, 0]  # 0: parallel coefficients, 1: wrist
    if model.legs.exact is not None:
        rp = ca.mtimes(_rot(0, x[0]), _rot(1, x[1]))
        p = ca.mtimes(rp, ca.vertcat(0, 0, x[2]))
        for i in range(3):
            lv = p + ca.mtimes(rp, ca.DM(model.geometry.platform_joints[i])) - ca.DM(model.geometry.base_joints[i])
            c = ca.DM(model.legs.exact.cardan_axes[i])
            rows.append(ca.dot(c, lv) ** 2 / ca.dot(lv, lv))
        labels += [f"leg {i} cos^2(angle to its Cardan axis)" for i in (1, 2, 3)]
        units += [""] * 3
        group += [0] * 3
    out["n_cardan"] = 3 if model.legs.exact is not None else 0
    # The passive joints' limits (spec section 4), as cosines of each swing from home (the
    # generated N_passive_cosines), after the Cardan rows.
    passive = [(k, key) for k, key in enumerate(PASSIVE_LIMIT_KEYS) if getattr(model.limits, key) is not None]
    if passive:
        cosines = build_named(model, "passive_cosines")["passive_cosines"](x[:3])
        for k, key in passive:
            rows.append(cosines[k])
            labels += [f"leg {i} cos({'Cardan' if key == 'cardan' else 'spherical-joint'} swing)" for i in (1, 2, 3)]
            units += [""] * 3
            group += [0] * 3
    out["passive"] = [key for _, key in passive]
    out["constraints"] = ca.Function("excite_g", [x, xd], [ca.vertcat(*rows)])
    out["labels"], out["units"], out["group"] = labels, units, np.array(group)

    out["joint"] = _joint_function(fs)
    _FUNCTIONS[key] = out
    return out


def _joint_function(fs: dict) -> ca.Function:
    xp, vp, ap = ca.SX.sym("x_p", 3), ca.SX.sym("xd_p", 3), ca.SX.sym("xdd_p", 3)
    q = fs["ik"](xp)
    jinv = fs["jac_p_inv"](xp)
    qd = ca.mtimes(jinv, vp)
    qdd = ca.mtimes(jinv, ap) + ca.jtimes(qd, xp, vp)
    return ca.Function("excite_joint", [xp, vp, ap], [q, qd, qdd])


def stacked_regressor(model: Model, x: np.ndarray, xd: np.ndarray, xdd: np.ndarray) -> np.ndarray:
    """W (6n x n_b): the actuator-space base regressor ``J^T Y_b`` of each sample, stacked
    sample by sample (rows tau1..tau6 of sample 0, then of sample 1, ...)."""
    x, xd, xdd = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (x, xd, xdd))
    if not (x.shape == xd.shape == xdd.shape and x.shape[1] == 6):
        raise InputError(f"x, xd, xdd: expected three (n, 6) arrays, got {x.shape}, {xd.shape}, {xdd.shape}")
    n = len(x)
    fns = _functions(model)
    out = np.array(fns["w"].map(n)(x.T, xd.T, xdd.T))  # 6 x (n n_b)
    n_b = fns["n_b"]
    return out.reshape(6, n, n_b).transpose(1, 0, 2).reshape(6 * n, n_b)


def condition_number(model: Model, x: np.ndarray, xd: np.ndarray, xdd: np.ndarray, scaled: bool = True) -> float:
    """``cond_2`` of the stacked actuator-space base regressor over the samples (x, xd, xdd, each
    (n, 6)), its columns scaled to unit norm (``scaled=False``: unscaled). ``inf`` if a column
    is zero or the matrix is rank deficient."""
    w = stacked_regressor(model, x, xd, xdd)
    if scaled:
        norms = np.linalg.norm(w, axis=0)
        if not np.all(norms > 0):
            return math.inf
        w = w / norms
    s = np.linalg.svd(w, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else math.inf


# --------------------------------------------------------------------------- constraints


@dataclass(frozen=True)
class _Bounds:
    lo: np.ndarray
    hi: np.ndarray
    labels: list
    units: list
    group: np.ndarray
    describe: list  # the limit each row stands for, for messages
    inner: np.ndarray  # the optimiser's extra allowance inside each bound (module notes)

    def optimiser(self) -> tuple[np.ndarray, np.ndarray]:
        return self.lo + self.inner, self.hi - self.inner


def _centre(model: Model, o: ExciteOptions) -> np.ndarray:
    centre = np.array(model.home, dtype=float)
    lo, hi = model.limits.wrist[1]
    lo, hi = lo + o.margin_angle, hi - o.margin_angle
    q5 = centre[4]
    if abs(math.sin(q5)) < START_SIN_Q5:
        base = math.asin(START_SIN_Q5)
        candidates = sorted((c for c in (base, -base, math.pi - base, base - math.pi) if lo <= c <= hi),
                            key=lambda c: (abs(c - q5), -c))
        if not candidates:
            raise InputError(f"limits.wrist[1] [{model.limits.wrist[1][0]}, {model.limits.wrist[1][1]}]: no q5 with "
                             f"|sin q5| >= {START_SIN_Q5} within it less margin_angle {o.margin_angle:g}; the "
                             "excitation keeps the wrist away from its singular set sin q5 = 0")
        centre[4] = candidates[0]
    return centre


def _bounds(model: Model, o: ExciteOptions, centre: np.ndarray) -> _Bounds:
    from tricept.model import pose

    fns = _functions(model)
    lim = model.limits
    problems = []

    def shrink(key: str, interval, margin: float, name: str) -> tuple[float, float]:
        lo, hi = interval[0] + margin, interval[1] - margin
        if not lo < hi:
            problems.append(f"{name} = {margin:g}: leaves nothing of {key} [{interval[0]:g}, {interval[1]:g}]")
        return lo, hi

    leg = shrink("limits.leg_length", lim.leg_length, o.margin_length, "margin_length (--margin-length)")
    rad = shrink("limits.radial_length", lim.radial_length, o.margin_length, "margin_length (--margin-length)")
    wrist = [shrink(f"limits.wrist[{i}]", lim.wrist[i], o.margin_angle, "margin_angle (--margin-angle)")
             for i in range(3)]
    if problems:
        raise InputError(*dict.fromkeys(problems))
    jinv_home = pose.jac_p_inv(model.geometry, centre[:3])
    det_home = float(np.linalg.det(jinv_home))
    if det_home == 0:
        raise InputError(f"home {tuple(model.home)}: J_p^-1 is singular there; the excitation keeps det J_p^-1 above "
                         f"{MIN_DET_RATIO} x its home value")
    s_det = math.copysign(1.0, det_home)
    s_q5 = math.copysign(1.0, math.sin(centre[4]))
    inf = math.inf
    lo = [leg[0]] * 3 + [-o.max_leg_rate] * 3 + [rad[0]] + [w[0] for w in wrist] + [-o.max_joint_rate] * 3
    hi = [leg[1]] * 3 + [o.max_leg_rate] * 3 + [rad[1]] + [w[1] for w in wrist] + [o.max_joint_rate] * 3
    desc = ([f"limits.leg_length [{lim.leg_length[0]:g}, {lim.leg_length[1]:g}] less margin_length "
             f"{o.margin_length:g}"] * 3 + [f"max_leg_rate {o.max_leg_rate:g}"] * 3
            + [f"limits.radial_length [{lim.radial_length[0]:g}, {lim.radial_length[1]:g}] less margin_length "
               f"{o.margin_length:g}"]
            + [f"limits.wrist[{i}] [{lim.wrist[i][0]:g}, {lim.wrist[i][1]:g}] less margin_angle {o.margin_angle:g}"
               for i in range(3)] + [f"max_joint_rate {o.max_joint_rate:g}"] * 3)
    # sin q5 and det J_p^-1 keep the sign they have at the centre pose.
    if s_q5 > 0:
        lo.append(MIN_SIN_Q5), hi.append(inf)
    else:
        lo.append(-inf), hi.append(-MIN_SIN_Q5)
    desc.append(f"|sin q5| >= {MIN_SIN_Q5} (the wrist's singular set), on the home pose's side")
    bound = MIN_DET_RATIO * abs(det_home)
    if s_det > 0:
        lo.append(bound), hi.append(inf)
    else:
        lo.append(-inf), hi.append(-bound)
    desc.append(f"|det J_p^-1| >= {MIN_DET_RATIO} x its home value {abs(det_home):.4g}, its home sign")
    extra = fns["n_cardan"]
    cos2 = math.cos(math.radians(MIN_CARDAN_DEG)) ** 2
    lo += [-inf] * extra
    hi += [cos2] * extra
    desc += [f"{MIN_CARDAN_DEG:g} deg from the Cardan axis' line (cos^2 <= {cos2:.4g})"] * extra
    in_len = INNER_FRACTION * o.margin_length + INNER_LENGTH
    in_ang = INNER_FRACTION * o.margin_angle + INNER_ANGLE
    inner = ([in_len] * 3 + [INNER_RATE * o.max_leg_rate] * 3 + [in_len] + [in_ang] * 3
             + [INNER_RATE * o.max_joint_rate] * 3 + [INNER_SIN, INNER_DET * abs(det_home)]
             + [cos2 - math.cos(math.radians(MIN_CARDAN_DEG + INNER_CARDAN_DEG)) ** 2] * extra)
    for key in fns["passive"]:
        # swing <= limit - margin_angle as cos(swing) >= cos(limit - margin_angle); the optimiser
        # keeps in_ang further inside, in angle (module notes).
        bound = getattr(lim, key)
        top = bound - o.margin_angle
        if not top > 0:
            raise InputError(f"margin_angle (--margin-angle) = {o.margin_angle:g}: leaves nothing of limits.{key} "
                             f"{bound:g} rad")
        lo += [math.cos(top)] * 3
        hi += [inf] * 3
        desc += [f"limits.{key} {bound:g} rad less margin_angle {o.margin_angle:g} (cos >= {math.cos(top):.6g})"] * 3
        inner += [math.cos(max(top - in_ang, 0.0)) - math.cos(top)] * 3
    # IPOPT meets a bound to within its tolerance: never less than INNER_MIN inside.
    inner = np.maximum(np.array(inner), INNER_MIN)
    # A range too narrow for the allowance keeps a sliver of it.
    width = np.array(hi) - np.array(lo)
    inner = np.where(np.isfinite(width), np.minimum(inner, 0.25 * width), inner)
    return _Bounds(np.array(lo), np.array(hi), fns["labels"], fns["units"], fns["group"], desc, inner)


def _constraint_values(model: Model, x: np.ndarray, xd: np.ndarray) -> np.ndarray:
    """(n, m) constraint rows at each point."""
    f = _functions(model)["constraints"]
    return np.array(f.map(len(x))(x.T, xd.T)).T


def _violations(bounds: _Bounds, values: np.ndarray, inner: bool = False) -> np.ndarray:
    """(n, m) amount by which each bound (``inner``: the optimiser's) is broken (0 where met)."""
    lo, hi = bounds.optimiser() if inner else (bounds.lo, bounds.hi)
    return np.maximum(np.maximum(lo - values, values - hi), 0.0)


def _check_dense(exc: Excitation, bounds: _Bounds,
                 every_row: bool = False) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Problems (one line each, the worst point of each broken row), the times (within one period)
    of every local worst violation and each row's largest violation, on the check grid: the
    written rows of one period and CHECK_POINTS more (``every_row``: and every written row of
    every period, which the motion repeats up to rounding)."""
    t = _check_times(exc.options)
    if every_row:
        t = np.union1d(t, exc.times())
    x, xd, _ = exc.evaluate(t)
    values = _constraint_values(exc.model, x, xd)
    viol = _violations(bounds, values)
    problems, worst = [], []
    for j in np.nonzero(viol.max(axis=0) > 0)[0]:
        k = int(np.argmax(viol[:, j]))
        unit = f" {bounds.units[j]}" if bounds.units[j] else ""
        problems.append(f"{bounds.labels[j]} = {values[k, j]:.6g}{unit} at t = {t[k]:.6g} s breaks "
                        f"{bounds.describe[j]} (by {viol[k, j]:.3g}{unit})")
        v = viol[:, j]
        peaks = np.nonzero((v > 0) & (v >= np.roll(v, 1)) & (v >= np.roll(v, -1)))[0]
        worst.extend(t[peaks])
    period = exc.options.period
    return problems, np.unique(np.mod(np.array(worst), period)), viol.max(axis=0)


def _check_times(o: ExciteOptions) -> np.ndarray:
    """One period: CHECK_POINTS (or 200 per harmonic) uniform points and the written rows' times."""
    n = max(CHECK_POINTS, 200 * o.harmonics)
    return np.union1d(np.arange(n) * (o.period / n), np.arange(int(round(o.period / o.dt))) * o.dt)


def _margins(exc: Excitation, bounds: _Bounds) -> dict:
    """The smallest slack of each constraint row on the written rows (and check grid)."""
    t = np.union1d(_check_times(exc.options), exc.times())
    x, xd, _ = exc.evaluate(t)
    v = _constraint_values(exc.model, x, xd)
    slack = np.minimum(v - bounds.lo, bounds.hi - v).min(axis=0)
    return {label: float(s) for label, s in zip(bounds.labels, slack)}


# --------------------------------------------------------------------------- optimisation


def _sample_times(o: ExciteOptions, n: int) -> np.ndarray:
    return np.arange(n) * (o.period / n)


def _excitation(model: Model, o: ExciteOptions, z: np.ndarray, cond=(math.nan,) * 4, stats=None) -> Excitation:
    x0, a, b = _split(_expansion(o.harmonics) @ z, o.harmonics)
    return Excitation(model, o, x0, a, b, cond[0], cond[1], cond[2], cond[3], dict(stats or {}))


def _conditions(model: Model, o: ExciteOptions, z: np.ndarray) -> tuple[float, float]:
    exc = _excitation(model, o, z)
    x, xd, xdd = exc.evaluate(_sample_times(o, DENSE_FACTOR * o.samples))
    return condition_number(model, x, xd, xdd), condition_number(model, x, xd, xdd, scaled=False)


def _start(model: Model, o: ExciteOptions, centre: np.ndarray, bounds: _Bounds) -> np.ndarray:
    """A random start about the centre pose, scaled down until it meets every constraint."""
    h = o.harmonics
    rng = np.random.default_rng(o.seed)
    lim = model.limits
    span = np.array([START_SPAN_ANGLE, START_SPAN_ANGLE, 0.5 * (lim.radial_length[1] - lim.radial_length[0]),
                     *(0.5 * (w[1] - w[0]) for w in lim.wrist)])
    w = _omega(o)
    wl = w * np.arange(2, h + 1)
    amp_a = rng.uniform(-1.0, 1.0, (6, h - 1)) * (span[:, None] / h) * wl
    amp_b = rng.uniform(-1.0, 1.0, (6, h - 1)) * (span[:, None] / h) * wl
    # x0, the series' mean, is the centre; the start pose x(0) is off it by the b terms.
    t = _check_times(o)
    scale = [1.0, 1.0]
    rows = [bounds.group == g for g in (0, 1)]
    for group, coords in ((0, slice(0, 3)), (1, slice(3, 6))):
        for _ in range(200):
            sa, sb = amp_a.copy(), amp_b.copy()
            for g, c in ((0, slice(0, 3)), (1, slice(3, 6))):
                f = scale[g] if g <= group else 0.0
                sa[c] *= f
                sb[c] *= f
            z = np.concatenate([centre, sa.T.ravel(), sb.T.ravel()])
            exc = _excitation(model, o, z)
            x, xd, _ = exc.evaluate(t)
            viol = _violations(bounds, _constraint_values(model, x, xd), inner=True)
            if not viol[:, rows[group]].any():
                break
            if scale[group] < 1e-9:
                j = int(np.nonzero(rows[group] & (viol.max(axis=0) > 0))[0][0])
                raise InputError(f"home {tuple(float(v) for v in model.home)}: the centre pose "
                                 f"{tuple(round(float(v), 6) for v in centre)} breaks {bounds.describe[j]} "
                                 f"({bounds.labels[j]}); the excitation needs a home pose clear of it")
            scale[group] *= START_SHRINK
    sa, sb = amp_a.copy(), amp_b.copy()
    sa[:3] *= scale[0]
    sb[:3] *= scale[0]
    sa[3:] *= scale[1]
    sb[3:] *= scale[1]
    return np.concatenate([centre, sa.T.ravel(), sb.T.ravel()])


def _objective(m: ca.MX) -> ca.MX:
    d = ca.sqrt(ca.diag(m))
    c = m / ca.mtimes(d, d.T)
    return 0.5 * ca.log(ca.sumsqr(c)) + 0.5 * ca.log(ca.sumsqr(ca.inv(c)))


def _solver(model: Model, o: ExciteOptions, constraint_times: np.ndarray, warm: bool = False):
    fns = _functions(model)
    n = o.samples
    nz = 6 + 12 * (o.harmonics - 1)
    z = ca.MX.sym("z", nz)
    lx, lv, la = (ca.sparsify(ca.DM(m)) for m in _linear_maps(_sample_times(o, n), o.harmonics, o.period))
    # W^T (n_b x 6N) is the map of the per-sample W_j^T side by side; M = W^T W.
    w_t = fns["w_t"].map(n)(*(ca.reshape(ca.mtimes(l, z), 6, n) for l in (lx, lv, la)))
    m = ca.mtimes(w_t, w_t.T)
    nc = len(constraint_times)
    cx, cv, _ = (ca.sparsify(ca.DM(mat)) for mat in _linear_maps(constraint_times, o.harmonics, o.period))
    g = fns["constraints"].map(nc)(ca.reshape(ca.mtimes(cx, z), 6, nc), ca.reshape(ca.mtimes(cv, z), 6, nc))
    nlp = {"x": z, "f": _objective(m), "g": ca.vec(g)}
    return ca.nlpsol("excite", "ipopt", nlp, {**_IPOPT, **(_WARM if warm else {})}), nc


def optimise(model: Model, options: ExciteOptions = ExciteOptions(),
             progress: Callable[[str], None] | None = None) -> Excitation:
    """The excitation of ``model`` (module notes). InputError for bad options or a model whose
    home pose leaves no room; RunError if the optimised trajectory cannot be made to meet every
    constraint on the dense check, or is not better conditioned than the start."""
    say = progress or (lambda _m: None)
    o = options
    check_options(o)
    began = time.perf_counter()
    fns = _functions(model)
    n_b = fns["n_b"]
    if 6 * o.samples < n_b:
        raise InputError(f"samples = {o.samples} (--samples): 6 x samples rows must be at least n_b = {n_b}")
    centre = _centre(model, o)
    bounds = _bounds(model, o, centre)
    z0 = _start(model, o, centre, bounds)
    cond_start = _conditions(model, o, z0)
    say(f"excite: {n_b} base parameters, {o.samples} samples, {CONSTRAINT_DENSITY * o.samples} constraint points; "
        f"random start (seed {o.seed}) condition {cond_start[0]:.4g} (unscaled {cond_start[1]:.4g})")
    ct = _sample_times(o, CONSTRAINT_DENSITY * o.samples)
    inner = bounds.inner.copy()
    z = z0
    rounds, iterations, statuses = 0, 0, []
    lam: dict[float, np.ndarray] = {}
    while True:
        lo, hi = bounds.lo + inner, bounds.hi - inner
        solver, nc = _solver(model, o, ct, warm=rounds > 0)
        t0 = time.perf_counter()
        warm = {}
        if rounds:
            warm = {"lam_x0": lam_x, "lam_g0": np.concatenate([lam.get(t, np.zeros(len(lo))) for t in ct])}
        sol = solver(x0=z, lbg=np.tile(lo, nc), ubg=np.tile(hi, nc), **warm)
        st = solver.stats()
        z = np.array(sol["x"]).ravel()
        lam_x = np.array(sol["lam_x"]).ravel()
        lam = dict(zip(ct, np.array(sol["lam_g"]).reshape(nc, len(lo))))
        iterations += int(st.get("iter_count", 0))
        statuses.append(st.get("return_status", "?"))
        say(f"excite: ipopt {statuses[-1]} after {st.get('iter_count', '?')} iterations "
            f"({time.perf_counter() - t0:.1f} s), {nc} constraint points")
        exc = _excitation(model, o, z)
        problems, worst, by_row = _check_dense(exc, bounds)
        if not problems:
            break
        if rounds >= MAX_REFINEMENTS or not np.all(np.isfinite(z)):
            raise RunError(*(f"excitation after {rounds + 1} solve(s) ({statuses[-1]}): {p}" for p in problems))
        rounds += 1
        # The broken rows keep twice their overshoot further inside, at the old and new points.
        inner = inner + 2.0 * by_row
        ct = np.unique(np.concatenate([ct, worst]))
        say(f"excite: dense check: {len(problems)} constraint(s) broken between points; refining with "
            f"{len(worst)} more points")
    cond = _conditions(model, o, z)
    if not cond[0] < cond_start[0]:
        raise RunError(f"excitation: the optimised condition number {cond[0]:.6g} is not below the start's "
                       f"{cond_start[0]:.6g} (ipopt {statuses[-1]}); try another --seed")
    stats = {"ipopt_status": statuses, "iterations": iterations, "refinements": rounds,
             "constraint_points": int(len(ct)), "n_b": n_b, "seconds": time.perf_counter() - began,
             "centre": centre.tolist(), "dense_samples": DENSE_FACTOR * o.samples}
    exc = _excitation(model, o, z, (cond[0], cond_start[0], cond[1], cond_start[1]), stats)
    exc.stats["min_slack"] = _margins(exc, bounds)
    say(f"excite: condition {cond[0]:.4g} (start {cond_start[0]:.4g}), unscaled {cond[1]:.4g} "
        f"(start {cond_start[1]:.4g}), {stats['seconds']:.1f} s")
    return exc


def verify(excitation: Excitation) -> None:
    """RunError, one line per broken constraint, if the excitation's written rows (or the dense
    check grid) break any constraint of the module notes."""
    model, o = excitation.model, excitation.options
    bounds = _bounds(model, o, _centre(model, o))
    problems, _, _ = _check_dense(excitation, bounds, every_row=True)
    if problems:
        raise RunError(*(f"excitation: {p}" for p in problems))


# --------------------------------------------------------------------------- output

JOINT_HEADER = ["t"] + [f"q{i}" for i in range(1, 7)] + [f"qd{i}" for i in range(1, 7)]
FULL_HEADER = (JOINT_HEADER + [f"qdd{i}" for i in range(1, 7)] + [f"x{i}" for i in range(1, 7)]
               + [f"xd{i}" for i in range(1, 7)] + [f"xdd{i}" for i in range(1, 7)])


def full_path(path: Path) -> Path:
    """The companion CSV with every column (FULL_HEADER) beside the trajectory ``path``."""
    path = Path(path)
    return path.with_name(path.stem + ".full" + (path.suffix or ".csv"))


def rows(excitation: Excitation) -> np.ndarray:
    """FULL_HEADER rows at ``excitation.times()``."""
    t = excitation.times()
    x, xd, xdd = excitation.evaluate(t)
    q, qd, qdd = excitation.joint(t)
    return np.column_stack([t, q, qd, qdd, x, xd, xdd])


def write_trajectory(excitation: Excitation, path: Path, command: list[str] | None = None) -> Path:
    """Write the trajectory CSV ``path`` (JOINT_HEADER: the 13 columns of ``tricept cldk
    --trajectory``, uniform step), the companion :func:`full_path` with every column
    (FULL_HEADER: + qdd, x, xdot, xddot) and a sidecar beside each with the options, the
    condition numbers and the Fourier coefficients. The constraints are checked again first
    (RunError, nothing written, if one is broken). Returns ``path``."""
    from tricept.io.csvio import check_output_path

    path = Path(path)
    full = full_path(path)
    check_output_path(path)
    check_output_path(full)
    verify(excitation)
    joint, every = tables(excitation)
    every.to_csv(full, command)
    replace(joint, sidecar={**joint.sidecar, "full": str(full)}).to_csv(path, command)
    return path


def tables(excitation: Excitation) -> tuple[Table, Table]:
    """The two CSVs :func:`write_trajectory` writes, as :class:`tricept.io.table.Table`: the
    trajectory (JOINT_HEADER, q readings) and the full one (FULL_HEADER), each with its sidecar's
    keys; the trajectory's sidecar names the full file (``full``) when written."""
    data = rows(excitation).copy()
    e = excitation
    # The q columns are what the robot's sensors read (spec section 4): joint value less offset.
    data[:, 1:7] -= np.array(e.model.calibration.offsets)
    from tricept.derive.regressor import base_parameters

    meta = {"excite": {
        "options": asdict(e.options),
        "condition": {"scaled": e.condition, "scaled_start": e.condition_start, "unscaled": e.condition_unscaled,
                      "unscaled_start": e.condition_unscaled_start,
                      "samples": DENSE_FACTOR * e.options.samples,
                      "definition": "cond_2 of the actuator-space base regressor J^T Y_b stacked over samples "
                                    "uniform over one period; scaled: columns to unit norm"},
        "fourier": {"x0": e.x0.tolist(), "a": e.a.tolist(), "b": e.b.tolist(),
                    "omega": _omega(e.options),
                    "formula": "x_k(t) = x0_k + sum_l a_kl/(w l) sin(w l t) - b_kl/(w l) cos(w l t)"},
        "x_start": e.x_start.tolist(),
        "start": "bring the robot to x_start at rest first; the motion starts and ends each period at rest",
        "base_parameters": list(base_parameters(e.model).names),
        "constraints": {"min_sin_q5": MIN_SIN_Q5, "min_det_ratio": MIN_DET_RATIO,
                        "min_cardan_deg": MIN_CARDAN_DEG if e.model.legs.exact is not None else None},
        "stats": {k: v for k, v in e.stats.items()},
        "joint_columns": "q1..q6 are readings: the joint values less the model's [calibration] offsets",
    }}
    return (Table(tuple(JOINT_HEADER), data[:, :len(JOINT_HEADER)], e.model, meta),
            Table(tuple(FULL_HEADER), data, e.model, meta))
