"""Joint trajectories for the CLDK (spec section 6): load, validate, and make a demo one."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

from derive.functions import build_named
from tricept.csvio import read_numeric_csv
from tricept.errors import InputError
from tricept.model import Model

HEADER = ["t"] + [f"q{i}" for i in range(1, 7)] + [f"qd{i}" for i in range(1, 7)]
# Relative tolerance on the time step: CSV round-off of t, not a real irregularity.
UNIFORM_RTOL = 1e-6


def load_trajectory(path: Path, model: Model) -> tuple[np.ndarray, float]:
    """(rows, dt) of a trajectory CSV, refused with a message naming the row if it is bad."""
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
    lo, hi = model.limits.leg_length
    for col in range(3):
        out = np.nonzero((data[:, 1 + col] < lo) | (data[:, 1 + col] > hi))[0]
        if out.size:
            k = int(out[0])
            raise InputError(f"{path}: row {k + 2}, column q{col + 1}: {data[k, 1 + col]:.6g} m outside "
                             f"limits.leg_length [{lo}, {hi}]")
    for col in range(3):
        lo, hi = model.limits.wrist[col]
        out = np.nonzero((data[:, 4 + col] < lo) | (data[:, 4 + col] > hi))[0]
        if out.size:
            k = int(out[0])
            raise InputError(f"{path}: row {k + 2}, column q{4 + col}: {data[k, 4 + col]:.6g} rad outside "
                             f"limits.wrist[{col}] [{lo}, {hi}]")
    return data, float(dt)


def joint_trajectory(model: Model, t: np.ndarray, x: np.ndarray, xdot: np.ndarray) -> np.ndarray:
    """Trajectory rows (t, q, qdot) of the motion x(t), xdot(t): q_p = k(x_p), qdot_p = J_p^-1 xdot_p."""
    fns = build_named(model, "ik", "jac_p_inv")
    ik = fns["ik"].map(len(t))
    jinv = fns["jac_p_inv"]
    q_p = np.array(ik(x[:, :3].T)).T
    qd_p = np.array([np.array(jinv(xi[:3])) @ xdi[:3] for xi, xdi in zip(x, xdot)])
    return np.column_stack([t, q_p, x[:, 3:], qd_p, xdot[:, 3:]])


def demo_motion(model: Model, duration: float, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A smooth motion about the home pose exercising every coordinate: (t, x, xdot)."""
    t = np.arange(int(round(duration / dt)) + 1) * dt
    amp = np.array([0.15, 0.12, 0.08, 0.6, 0.3, 0.8])
    freq = np.array([0.5, 0.35, 0.4, 0.3, 0.45, 0.25])  # Hz
    w = 2 * np.pi * freq
    home = np.array(model.home)
    x = home + amp * np.sin(np.outer(t, w))
    xdot = amp * w * np.cos(np.outer(t, w))
    return t, x, xdot
