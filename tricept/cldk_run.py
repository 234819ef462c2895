"""``tricept cldk``: the C harness's CLDK along a joint trajectory."""

from __future__ import annotations

import ctypes as C

import numpy as np

from tricept.errors import InputError
from tricept.model import Model, check_within_limits
from tricept.validate import ValidationError
from tricept.harness_lib import (TH_CLDK_INVERSE, TH_CLDK_TRANSPOSE, TH_INTEGRATOR_EULER, TH_INTEGRATOR_HEUN,
                                 CldkOptions, CldkState, Harness, HarnessError)

VARIANTS = {"inverse": TH_CLDK_INVERSE, "transpose": TH_CLDK_TRANSPOSE}
INTEGRATORS = {"euler": TH_INTEGRATOR_EULER, "heun": TH_INTEGRATOR_HEUN}
OUTPUT_HEADER = ["t", "alpha", "beta", "r", "q4", "q5", "q6", "e1", "e2", "e3",
                 "alpha_dot", "beta_dot", "r_dot", "q4_dot", "q5_dot", "q6_dot"]


def cldk_options(h: Harness, variant: str, dt: float, x0: np.ndarray, gain: float | None = None,
                 integrator: str = "euler", min_rcond: float | None = None) -> CldkOptions:
    opt = CldkOptions()
    h.check(h.lib.th_cldk_default_options(VARIANTS[variant], dt, C.byref(opt)), "cldk options")
    opt.integrator = INTEGRATORS[integrator]
    if gain is not None:
        opt.gain = gain
    elif variant == "transpose":
        g = C.c_double()
        h.check(h.lib.th_cldk_transpose_gain((C.c_double * 3)(*x0[:3]), dt, C.byref(g)), "transpose gain")
        opt.gain = g.value
    if min_rcond is not None:
        opt.min_rcond = min_rcond
    return opt


def run_cldk(h: Harness, traj: np.ndarray, dt: float, variant: str, x0: np.ndarray, gain: float | None = None,
             integrator: str = "euler") -> np.ndarray:
    """Output rows (OUTPUT_HEADER) for every trajectory row; HarnessError names the row on failure."""
    opt = cldk_options(h, variant, dt, x0, gain, integrator)
    state = CldkState()
    h.check(h.lib.th_cldk_init(C.byref(state), C.byref(opt), (C.c_double * 3)(*x0[:3])), "cldk init")
    out = np.empty((len(traj), len(OUTPUT_HEADER)))
    x_p, xd_p = (C.c_double * 3)(), (C.c_double * 3)()
    q, qd = (C.c_double * 3)(), (C.c_double * 3)()
    for k, row in enumerate(traj):
        q[:] = row[1:4]
        qd[:] = row[7:10]
        st = h.lib.th_cldk_step(C.byref(state), q, qd, x_p, xd_p)
        if st != 0:
            raise HarnessError(st, f"row {k + 2} (t = {row[0]:.6g} s): {h.message(st)}")
        out[k] = [row[0], *x_p, *row[4:7], *state.error, *xd_p, *row[10:13]]
    return out


def parse_x0(text: str | None, model: Model) -> np.ndarray:
    """--x0 as 6 numbers inside the model's limits; the model's home pose if not given."""
    if text is None:
        return np.array(model.home, dtype=float)
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise InputError(f"--x0: expected 6 comma-separated numbers alpha,beta,r,q4,q5,q6, got {text!r}") from None
    if len(values) != 6 or not np.all(np.isfinite(values)):
        raise InputError(f"--x0: expected 6 finite comma-separated numbers, got {text!r}")
    try:
        check_within_limits(model, values, "--x0")
    except ValidationError as exc:
        raise InputError(str(exc)) from None
    return np.array(values)
