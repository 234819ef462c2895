"""Stability bounds of the harness's discrete loops, so that a time step or a gain that cannot
work is refused before a run instead of failing in the middle of one (bottom layer: numpy only).

Each bound is that of the loop's linear model, discretised exactly as the C harness runs it:

* CLDK (``harness/src/cldk.c``): the error obeys ``e' = -K M e`` with ``M = I`` (inverse variant)
  or ``M = J_p^-1 J_p^-T`` (transpose variant). Explicit Euler and Heun are both stable iff
  ``K dt lambda_max(M) < 2``. For the transpose variant ``M`` depends on the pose: the bound is
  the one at the initial estimate.
* The control loop (``harness/src/controller.c``), per Cartesian direction: the robot under the
  model-based inner loop is a double integrator driven by the resolved acceleration ``a`` held
  over the control period ``dt``; ``a`` is the PD law (15)-(16) on the compliant frame; the
  compliant frame follows the impedance (17)-(21), advanced by semi-implicit Euler; the contact
  planes feed back the wrench through their stiffness and damping. Rotations are linearised at
  small angles (``eps = theta / 2``, ``K'_o eps = K_o theta``). The closed loop is one linear
  map per control period; it is stable iff its spectral radius is below 1.

The model leaves out the CLDK's lag and the robot's own inertia against the contact
stiffness within one period, so a time step inside the bound is necessary, not sufficient: a
run can still fail, and then the failure names the quantity, the limit and the time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# The time step is refused when the loop's spectral radius is within this of 1: at exactly 1
# nothing decays, and floating-point round-off decides the rest.
RADIUS_MARGIN = 1e-9


@dataclass(frozen=True)
class Loop:
    """One Cartesian part (translation or rotation) of the control loop, per axis gains."""

    kp: np.ndarray  # inner loop stiffness gain, 1/s^2 (rotation: the effective kp / 2)
    kd: np.ndarray  # inner loop damping gain, 1/s
    mass: np.ndarray  # impedance mass (kg or kg m^2)
    damping: np.ndarray
    stiffness: np.ndarray
    contact_stiffness: np.ndarray  # 3x3, added stiffness of the environment (zero for rotation)
    contact_damping: np.ndarray  # 3x3


def loop_matrix(loop: Loop, dt: float) -> np.ndarray:
    """The 12x12 map of ``(p_e, v_e, dp, dv)`` over one control period (see the module doc)."""
    i3 = np.eye(3)
    minv = np.diag(1.0 / loop.mass)
    kp, kd = np.diag(loop.kp), np.diag(loop.kd)
    d, k = np.diag(loop.damping), np.diag(loop.stiffness)
    # Rows of the resolved acceleration a and of the impedance acceleration ddp as linear maps of
    # the state z = (p_e, v_e, dp, dv); the desired frame is at rest at the origin, so c = -dp.
    h = np.hstack([loop.contact_stiffness, loop.contact_damping, np.zeros((3, 6))])
    ddp = minv @ (h - np.hstack([np.zeros((3, 6)), k, d]))
    a = -ddp - kd @ np.hstack([np.zeros((3, 3)), i3, np.zeros((3, 3)), i3]) \
        - kp @ np.hstack([i3, np.zeros((3, 3)), i3, np.zeros((3, 3))])
    z = np.eye(12)
    pos, vel = z[0:3], z[3:6]
    dv_next = z[9:12] + dt * ddp
    dp_next = z[6:9] + dt * dv_next
    return np.vstack([pos + dt * vel + 0.5 * dt * dt * a, vel + dt * a, dp_next, dv_next])


def spectral_radius(m: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(m))))


def stable(loop: Loop, dt: float) -> bool:
    return spectral_radius(loop_matrix(loop, dt)) < 1 - RADIUS_MARGIN


def max_stable_dt(loop: Loop, upper: float = 10.0) -> float:
    """The largest control period for which ``loop`` is stable, to 1e-4 relative: scanned
    upwards by factors of 1.25 from a step where every gain is resolved, then bisected."""
    rates = np.concatenate([loop.kd, np.sqrt(loop.kp), loop.damping / loop.mass,
                            np.sqrt((loop.stiffness + np.diag(loop.contact_stiffness)) / loop.mass)])
    lo = 1e-3 / max(float(np.max(rates)), 1e-12)
    if not stable(loop, lo):
        return 0.0
    hi = lo
    while stable(loop, hi):
        lo, hi = hi, hi * 1.25
        if hi > upper:
            return upper
    while hi - lo > 1e-4 * lo:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(loop, mid) else (lo, mid)
    return lo


def cldk_gain_bound(dt: float, jac_p_inv: np.ndarray | None = None) -> float:
    """The largest stable CLDK gain K (1/s): ``2 / dt`` for the inverse variant (``jac_p_inv``
    None), ``2 / (dt lambda_max(J_p^-1 J_p^-T))`` for the transpose variant at that pose."""
    if jac_p_inv is None:
        return 2.0 / dt
    lam = float(np.max(np.linalg.eigvalsh(jac_p_inv @ jac_p_inv.T)))
    return 2.0 / (dt * lam)
