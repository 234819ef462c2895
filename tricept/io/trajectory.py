"""Joint trajectories for the CLDK (spec section 6): load, validate, and make a demo one.

Nothing here derives: the demo trajectory's leg lengths and rates come from the numeric
kinematics of :mod:`tricept.model.pose`."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from tricept.errors import InputError
from tricept.io.csvio import read_numeric_csv
from tricept.io.placement import shrunk_limits
from tricept.model import Model, limit_problems, pose

HEADER = ["t"] + [f"q{i}" for i in range(1, 7)] + [f"qd{i}" for i in range(1, 7)]
# Relative tolerance on the time step: CSV round-off of t, not a real irregularity.
UNIFORM_RTOL = 1e-6


def load_trajectory(path: Path, model: Model) -> tuple[np.ndarray, float]:
    """(rows, dt) of a trajectory CSV, refused with a message naming the row if it is bad. The q
    columns are readings and are returned as such; they are checked against the limits as joint
    values, with the model's calibration offsets added (spec section 4)."""
    _, data = read_numeric_csv(path, HEADER)
    if len(data) < 2:
        raise InputError(f"{path}: need at least 2 rows to know the time step, got {len(data)}")
    steps = np.diff(data[:, 0])
    dt = (data[-1, 0] - data[0, 0]) / (len(data) - 1)
    if not dt > 0:
        raise InputError(f"{path}: time must increase (t from {data[0, 0]} to {data[-1, 0]})")
    bad = np.nonzero(np.abs(steps - dt) > UNIFORM_RTOL * dt)[0]
    if bad.size:
        k = int(bad[0])
        raise InputError(f"{path}: row {k + 3}: non-uniform time step {steps[k]:.9g} s (the mean is {dt:.9g} s)")
    q = model.calibration.joints(data[:, 1:7])
    offsets = model.calibration.offsets
    what = lambda j, k: f" (reading {data[k, 1 + j]:.6g} + calibration offset {offsets[j]:g})" if offsets[j] else ""
    lo, hi = model.limits.leg_length
    for col in range(3):
        out = np.nonzero((q[:, col] < lo) | (q[:, col] > hi))[0]
        if out.size:
            k = int(out[0])
            raise InputError(f"{path}: row {k + 2}, column q{col + 1}: {q[k, col]:.6g} m{what(col, k)} outside "
                             f"limits.leg_length [{lo}, {hi}]")
    for col in range(3):
        lo, hi = model.limits.wrist[col]
        out = np.nonzero((q[:, 3 + col] < lo) | (q[:, 3 + col] > hi))[0]
        if out.size:
            k = int(out[0])
            raise InputError(f"{path}: row {k + 2}, column q{4 + col}: {q[k, 3 + col]:.6g} rad{what(3 + col, k)} "
                             f"outside limits.wrist[{col}] [{lo}, {hi}]")
    return data, float(dt)


def joint_trajectory(model: Model, t: np.ndarray, x: np.ndarray, xdot: np.ndarray) -> np.ndarray:
    """Trajectory rows (t, q, qdot) of the motion x(t), xdot(t): q_p = k(x_p), qdot_p = J_p^-1 xdot_p,
    with q as the sensors read it, each joint value less the model's calibration offset (spec
    section 4; a model without ``[calibration]`` reads the joint values themselves)."""
    g = model.geometry
    q_p = np.array([pose.leg_lengths(g, xi[:3]) for xi in x])
    qd_p = np.array([pose.jac_p_inv(g, xi[:3]) @ xdi[:3] for xi, xdi in zip(x, xdot)])
    readings = np.column_stack([q_p, x[:, 3:]]) - np.array(model.calibration.offsets)
    return np.column_stack([t, readings, qd_p, xdot[:, 3:]])


DEMO_AMPLITUDE = np.array([0.15, 0.12, 0.08, 0.6, 0.3, 0.8])  # rad, rad, m, rad, rad, rad
DEMO_FREQUENCY = np.array([0.5, 0.35, 0.4, 0.3, 0.45, 0.25])  # Hz
# The demo motion keeps this fraction of each limited range clear of its ends, and J_p^-1 this
# well conditioned, so that any valid model's CLDK runs it.
DEMO_MARGIN = 0.02
DEMO_MIN_RCOND = 1e-2


def _fits(model: Model, x: np.ndarray) -> bool:
    inner = shrunk_limits(model.limits, DEMO_MARGIN)
    for values, (lo, hi) in [(x[:, 2], inner.radial_length), *((x[:, 3 + i], w) for i, w in enumerate(inner.wrist))]:
        if values.min() < lo or values.max() > hi:
            return False
    # Every limit the model knows (legs, passive joints), judged by limit_problems.
    inner_model = replace(model, limits=inner)
    for xi in x[::10]:
        if limit_problems(inner_model, xi):
            return False
        jinv = pose.jac_p_inv(model.geometry, xi[:3])
        if pose.rcond(jinv) < DEMO_MIN_RCOND:
            return False
    return True


def demo_motion(model: Model, duration: float, dt: float,
                centre=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A smooth motion about ``centre`` (default: the home pose) exercising every coordinate:
    (t, x, xdot).

    Sinusoids of DEMO_AMPLITUDE at DEMO_FREQUENCY, scaled down (by 0.7 at a time) until the whole
    motion keeps clear of the model's limits and of the parallel singular set."""
    t = np.arange(int(round(duration / dt)) + 1) * dt
    w = 2 * np.pi * DEMO_FREQUENCY
    home = np.array(model.home if centre is None else centre, dtype=float)
    for k in range(20):
        amp = DEMO_AMPLITUDE * 0.7 ** k
        x = home + amp * np.sin(np.outer(t, w))
        if _fits(model, x):
            return t, x, amp * w * np.cos(np.outer(t, w))
    raise InputError(f"model '{model.name}': the pose {tuple(home)} is too close to the limits for a "
                     "demo motion about it")
