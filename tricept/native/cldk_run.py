"""``tricept cldk``: the C harness's CLDK along a joint trajectory."""

from __future__ import annotations

import ctypes as C

import numpy as np

from tricept.errors import InputError
from tricept.io.scenario import check_cldk_gain
from tricept.model import CARDAN_SINGULAR_DEG, Model, cardan_angles_deg, limit_problems, pose
from tricept.model.validate import ValidationError
from tricept.native.harness_lib import (SIM_STAGES, TH_CLDK_INVERSE, TH_CLDK_TRANSPOSE, TH_E_RANGE, TH_E_SINGULAR,
                                        TH_INTEGRATOR_EULER, TH_INTEGRATOR_HEUN, CldkOptions, CldkState, Harness,
                                        HarnessError)

VARIANTS = {"inverse": TH_CLDK_INVERSE, "transpose": TH_CLDK_TRANSPOSE}
INTEGRATORS = {"euler": TH_INTEGRATOR_EULER, "heun": TH_INTEGRATOR_HEUN}
OUTPUT_HEADER = ["t", "alpha", "beta", "r", "q4", "q5", "q6", "e1", "e2", "e3",
                 "alpha_dot", "beta_dot", "r_dot", "q4_dot", "q5_dot", "q6_dot"]


def cldk_options(h: Harness, variant: str, dt: float, gain: float | None = None, integrator: str = "euler",
                 min_rcond: float | None = None) -> CldkOptions:
    """The harness's default options; an explicit ``gain`` replaces the transpose variant's
    automatic one (half its stability bound, re-evaluated as the pose moves)."""
    opt = CldkOptions()
    h.check(h.lib.th_cldk_default_options(VARIANTS[variant], dt, C.byref(opt)), "cldk options")
    opt.integrator = INTEGRATORS[integrator]
    if gain is not None:
        opt.gain = gain
        opt.gain_auto = 0
    if min_rcond is not None:
        opt.min_rcond = min_rcond
    return opt


def failure_detail(model: Model, status: int, x: np.ndarray, x_hat: np.ndarray | None = None,
                   stage: int | None = None, functions: dict | None = None) -> str:
    """What a failed step broke, as a phrase ending in "; " (or "" if nothing more is known).

    ``x`` is the true (plant's) state, ``x_hat`` the estimate the controller was given, ``stage``
    the th_sim_stage that failed (None: a CLDK run, where ``x`` is the estimate). Out of the
    limits: every limit broken, naming the joint and the amount. Singular: the Jacobian that was
    (J_e for the controller, J_p^-1 for the CLDK) and its conditioning there."""
    controller = stage == 3
    where = f"in {SIM_STAGES[stage]}: " if stage is not None and 0 <= stage < len(SIM_STAGES) else ""
    first, second = (x_hat, x) if controller and x_hat is not None else (x, x_hat)
    if status == TH_E_RANGE:
        found = limit_problems(model, first)
        if not found and second is not None:
            found = [f"{p} ({'the plant' if controller else 'the CLDK estimate'})" for p in limit_problems(model, second)]
        return where + "; ".join(found) + "; " if found else where
    if status == TH_E_SINGULAR:
        state = x_hat if x_hat is not None else x
        if model.legs.exact is not None:
            # The exact model (plant or controller) refuses a leg near its Cardan singular set.
            near = [(i, a) for s in (state, x) if s is not None
                    for i, a in enumerate(cardan_angles_deg(model.geometry, model.legs.exact, s[:3]))
                    if a < CARDAN_SINGULAR_DEG]
            if near:
                i, angle = near[0]
                return (f"{where}leg {i + 1}'s axis is {angle:.3g} deg from the line of its Cardan axis c_{i + 1} "
                        f"(the exact model treats {CARDAN_SINGULAR_DEG:g} deg as singular); ")
        if controller and functions is not None:
            rcond = pose.rcond(np.array(functions["jac_e"](state)))
            return (f"{where}J_e at x = ({', '.join(f'{v:.4g}' for v in state)}) has reciprocal condition {rcond:.2g} "
                    f"(sin q5 = {np.sin(state[4]):.2g}; the wrist is singular at sin q5 = 0); ")
        jinv = pose.jac_p_inv(model.geometry, state[:3])
        return (f"{where}J_p^-1 at x_p = ({state[0]:.4g}, {state[1]:.4g}, {state[2]:.4g}) has reciprocal condition "
                f"{pose.rcond(jinv):.2g}; ")
    return where


def run_cldk(h: Harness, traj: np.ndarray, dt: float, variant: str, x0: np.ndarray, gain: float | None = None,
             integrator: str = "euler") -> np.ndarray:
    """Output rows (OUTPUT_HEADER) for every trajectory row; HarnessError names the row, the time
    and what was broken on failure. The trajectory's q columns are readings (spec section 4):
    th_cldk_step adds the leg length offsets, and the wrist columns get theirs here."""
    opt = cldk_options(h, variant, dt, gain, integrator)
    wrist_offsets = np.array(h.model.calibration.wrist_angle_offsets)
    state = CldkState()
    h.check(h.lib.th_cldk_init(C.byref(state), C.byref(opt), (C.c_double * 3)(*x0[:3])), "cldk init")
    out = np.empty((len(traj), len(OUTPUT_HEADER)))
    x_p, xd_p = (C.c_double * 3)(), (C.c_double * 3)()
    q, qd = (C.c_double * 3)(), (C.c_double * 3)()
    for k, row in enumerate(traj):
        q[:] = row[1:4]
        qd[:] = row[7:10]
        st = h.lib.th_cldk_step(C.byref(state), q, qd, x_p, xd_p)
        wrist = row[4:7] + wrist_offsets
        if st != 0:
            estimate = np.array([*state.x_p, *wrist])
            raise HarnessError(st, f"row {k + 2} (t = {row[0]:.6g} s): "
                                   f"{failure_detail(h.model, st, estimate)}{h.describe(st)}")
        out[k] = [row[0], *x_p, *wrist, *state.error, *xd_p, *row[10:13]]
    return out


def start_from_legs(h: Harness, row: np.ndarray, variant: str, dt: float) -> np.ndarray:
    """The initial estimate x from a trajectory row's leg lengths alone (th_cldk_init_from_legs:
    the direct-kinematics solution within limits nearest the home pose) and its wrist angles;
    the row holds readings, to which the harness (legs) and this (wrist) add the model's
    calibration offsets."""
    opt = cldk_options(h, variant, dt)
    state, n_within = CldkState(), C.c_int()
    q = (C.c_double * 3)(*row[1:4])
    st = h.lib.th_cldk_init_from_legs(C.byref(state), C.byref(opt), q, None, C.byref(n_within))
    if st != 0:
        raise HarnessError(st, f"row 2 (t = {row[0]:.6g} s): starting from the leg lengths q_p = "
                               f"({', '.join(f'{v:.6g}' for v in row[1:4])}) m without --x0: {h.describe(st)}")
    return np.array([*state.x_p, *h.model.calibration.joints(row[1:7])[3:]])


def check_gain(gain: float | None, dt: float, variant: str, model: Model, x0: np.ndarray | None) -> None:
    """Refuse a --gain that is not positive or whose error dynamics are unstable at dt at the
    initial estimate x0 (None: not known yet, only the sign is checked)."""
    if gain is None:
        return
    if not gain > 0:
        raise InputError(f"--gain: must be positive, got {gain}")
    if x0 is None:
        return
    try:
        check_cldk_gain(gain, dt, variant, model, x0, "--gain")
    except ValidationError as exc:
        raise InputError(*exc.problems) from None


def parse_x0(text: str | None, model: Model) -> np.ndarray | None:
    """--x0 as 6 numbers inside the model's limits; None if not given (start from the legs)."""
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise InputError(f"--x0: expected 6 comma-separated numbers alpha,beta,r,q4,q5,q6, got {text!r}") from None
    if len(values) != 6 or not np.all(np.isfinite(values)):
        raise InputError(f"--x0: expected 6 finite comma-separated numbers, got {text!r}")
    problems = limit_problems(model, values)
    if problems:
        raise InputError(*(f"--x0: {p}" for p in problems))
    return np.array(values)
