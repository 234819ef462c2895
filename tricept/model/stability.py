"""Stability bounds of the harness's discrete loops, so that a time step or a gain that cannot
work is refused before a run instead of failing in the middle of one (bottom layer: numpy only).

Each bound is that of the loop's linear model, discretised exactly as the C harness runs it:

* CLDK (``harness/src/cldk.c``): the error obeys ``e' = -K M e`` with ``M = I`` (inverse variant)
  or ``M = J_p^-1 J_p^-T`` (transpose variant). Explicit Euler and Heun are both stable iff
  ``K dt lambda_max(M) < 2``. For the transpose variant ``M`` depends on the pose: the bound is
  the one at the initial estimate.
* The control loop (``harness/src/controller.c``), per Cartesian part: the PD law (15)-(16) on
  the compliant frame gives the resolved acceleration ``a``; the compliant frame follows the
  impedance (17)-(21), advanced by semi-implicit Euler; a contact plane feeds the measured
  wrench back through its stiffness and damping. The robot under the model-based inner loop is
  a double integrator driven by ``a``, held with the torques over the control period ``dt``,
  plus, within the period, the change of the contact force since it was measured acting on the
  robot's own inertia (its task-space inverse inertia ``J_e B^-1 J_e^T`` at the contact pose),
  integrated by RK4 with the plant's substeps. Rotations are linearised at small angles
  (``eps = theta / 2``, ``K'_o eps = K_o theta``). The closed loop is one linear map per control
  period; it is stable iff its spectral radius is below 1.

Without contact the map does not depend on the robot and the bound is Jury's
``dt < min(2 / K_D, 2 K_D / K_P)``. With contact it does; given no inertia (None) the contact
force is taken as compensated exactly within the period, which is stricter than the robot.
What the model leaves out (the CLDK's lag, the unilateral contact, the nonlinearity) can still
make a run inside the bound fail; then the failure names the quantity, the limit and the time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# A loop is unstable when its spectral radius exceeds 1 by more than round-off: a slow but
# stable mode (a soft impedance) has a radius just below 1 and must not be refused.
RADIUS_TOL = 1e-10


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
    inverse_inertia: np.ndarray | None = None  # 3x3, 1/kg: the robot's, at the contact pose
    substeps: int = 4  # RK4 steps of the plant per control period


def _plant_map(loop: Loop, dt: float) -> np.ndarray:
    """The plant over one control period as a 6x9 map of ``(p, v, u)``: ``p'' = u - W Kc p -
    W Dc v`` with ``u`` held, integrated by ``substeps`` RK4 steps (exact for W = 0)."""
    w = np.zeros((3, 3)) if loop.inverse_inertia is None else np.asarray(loop.inverse_inertia)
    a = np.zeros((9, 9))
    a[0:3, 3:6] = np.eye(3)
    a[3:6, 0:3] = -w @ loop.contact_stiffness
    a[3:6, 3:6] = -w @ loop.contact_damping
    a[3:6, 6:9] = np.eye(3)
    ha = a * (dt / loop.substeps)
    step = np.eye(9) + ha + ha @ ha / 2 + ha @ ha @ ha / 6 + ha @ ha @ ha @ ha / 24
    return np.linalg.matrix_power(step, loop.substeps)[0:6]


def loop_matrix(loop: Loop, dt: float) -> np.ndarray:
    """The 12x12 map of ``(p_e, v_e, dp, dv)`` over one control period (see the module doc)."""
    i3, z3 = np.eye(3), np.zeros((3, 3))
    w = np.zeros((3, 3)) if loop.inverse_inertia is None else np.asarray(loop.inverse_inertia)
    minv = np.diag(1.0 / loop.mass)
    kp, kd = np.diag(loop.kp), np.diag(loop.kd)
    d, k = np.diag(loop.damping), np.diag(loop.stiffness)
    # Linear maps of the state z = (p_e, v_e, dp, dv) at a sample. The desired frame rests at
    # the origin, so the compliant frame is c = -dp; h is the measured contact wrench.
    h = np.hstack([loop.contact_stiffness, loop.contact_damping, z3, z3])
    ddp = minv @ (h - np.hstack([z3, z3, k, d]))
    a = -ddp - kd @ np.hstack([z3, i3, z3, i3]) - kp @ np.hstack([i3, z3, i3, z3])
    # The torques hold a + W h_k; the plant meets a + W (h_k - h(t)) within the period.
    u = a + w @ h
    plant = _plant_map(loop, dt) @ np.vstack([np.eye(12)[0:6], u])
    dv_next = np.eye(12)[9:12] + dt * ddp
    dp_next = np.eye(12)[6:9] + dt * dv_next
    return np.vstack([plant, dp_next, dv_next])


def spectral_radius(m: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(m))))


def stable(loop: Loop, dt: float) -> bool:
    return spectral_radius(loop_matrix(loop, dt)) <= 1 + RADIUS_TOL


def max_stable_dt(loop: Loop, upper: float = 10.0) -> float:
    """The largest control period for which ``loop`` is stable, to 1e-4 relative: scanned
    upwards by factors of 1.25 from a step where every gain is resolved, then bisected. 0 if
    the loop is unstable even at that smallest step (its continuous form is unstable)."""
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
