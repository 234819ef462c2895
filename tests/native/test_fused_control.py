"""The control cycle generated whole (N_control_step, derive/control.py) is th_ctrl_step's
separate passes: one step from the same state gives the same torques, diagnostics and next state
to rounding, on random states, impedance deviations, desired motions and wrenches; where it does
not apply (J_e below min_rcond, an orientation error above 120 degrees, the Euler forms, the exact
model) th_ctrl_step takes the separate passes, bit for bit; and a whole closed-loop run agrees."""

from __future__ import annotations

import ctypes as C

import numpy as np
import pytest

from tests.conftest import harness_of
from tricept.model import pose
from tricept.model.sampling import random_configurations
from tricept.native.harness_lib import CtrlDiag, CtrlParams, CtrlState, FrameMotion
from tricept.native.sim_run import run_simulation

D6 = C.c_double * 6


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def _step(h, x, xdot, wrench, state: CtrlState, desired: FrameMotion):
    tau, diag = D6(), CtrlDiag()
    st = h.lib.th_ctrl_step(C.byref(state), D6(*x), D6(*xdot), D6(*wrench), C.byref(desired), tau, C.byref(diag))
    return st, np.array(tau), diag


def _case(h, rng, separate: int, x, orientation: int = 0, model_kind: int = 0, error_angle: float = 0.2):
    """(state, desired, xdot, wrench) of one random step, the same for both paths (same rng)."""
    par, state, d = CtrlParams(), CtrlState(), FrameMotion()
    assert h.lib.th_ctrl_default_params(C.c_double(1e-3), C.byref(par)) == 0
    par.separate_passes, par.orientation, par.dynamics_model = separate, orientation, model_kind
    p_e, r_e = pose.tool_pose(h.model.geometry, x)
    axis = _unit(rng.normal(size=3))
    half = 0.5 * error_angle
    q_err = np.concatenate([[np.cos(half)], np.sin(half) * axis])  # desired = tool turned by error_angle
    d.p[:] = p_e + rng.normal(scale=0.01, size=3)
    d.quat[:] = pose.quat_mul(pose.rot_to_quat(r_e), q_err)
    d.v[:], d.a[:], d.w[:], d.wdot[:] = (rng.normal(scale=0.2, size=3) for _ in range(4))
    assert h.lib.th_ctrl_init(C.byref(state), C.byref(par), C.byref(d)) == 0
    state.dp[:], state.dv[:], state.dw[:] = (rng.normal(scale=0.01, size=3) for _ in range(3))
    q_dc = np.concatenate([[1.0], rng.normal(scale=0.05, size=3)])
    state.q_dc[:] = q_dc / np.linalg.norm(q_dc)
    state.phi[:], state.phidot[:] = rng.normal(scale=0.05, size=3), rng.normal(scale=0.05, size=3)
    return state, d, rng.normal(scale=0.3, size=6), np.concatenate([rng.normal(scale=20, size=3),
                                                                     rng.normal(scale=2, size=3)])


def _both(h, x, seed, **kw):
    out = []
    for separate in (0, 1):
        state, d, xdot, wrench = _case(h, np.random.default_rng(seed), separate, x, **kw)
        st, tau, diag = _step(h, x, xdot, wrench, state, d)
        out.append((st, tau, diag, state))
    return out


def _diag_vector(diag: CtrlDiag) -> np.ndarray:
    return np.concatenate([diag.gamma, diag.y, diag.p_e, diag.pos_error, diag.ori_error, [diag.rcond_je],
                           diag.elastic_moment, [diag.elastic_saturation]])


def _state_vector(s: CtrlState) -> np.ndarray:
    c = s.c
    return np.concatenate([s.dp, s.dv, s.q_dc, s.dw, c.p, c.v, c.a, c.quat, c.w, c.wdot, [s.steps]])


def _rel(a, b) -> float:
    return float(np.max(np.abs(a - b)) / (1.0 + np.max(np.abs(b))))


@pytest.mark.parametrize("which", ["shipped", "asymmetric"])
def test_one_fused_step_is_the_separate_passes(which, shipped_model, asymmetric_model):
    model = shipped_model if which == "shipped" else asymmetric_model
    h = harness_of(model)
    xs = random_configurations(model, 200, np.random.default_rng(5))
    worst, compared, differ = {"tau": 0.0, "diag": 0.0, "state": 0.0}, 0, 0
    for i, x in enumerate(xs):
        if abs(np.sin(x[4])) < 0.05:
            continue
        (st_f, tau_f, diag_f, s_f), (st_s, tau_s, diag_s, s_s) = _both(h, x, i)
        assert st_f == st_s
        if st_f != 0:
            continue
        assert diag_f.damped == diag_s.damped == 0
        compared += 1
        differ += tau_f.tobytes() != tau_s.tobytes()  # the fused pass did run: other code, other rounding
        worst["tau"] = max(worst["tau"], _rel(tau_f, tau_s))
        worst["diag"] = max(worst["diag"], _rel(_diag_vector(diag_f), _diag_vector(diag_s)))
        worst["state"] = max(worst["state"], _rel(_state_vector(s_f), _state_vector(s_s)))
        # the quaternion of R_e is unique up to sign
        assert min(np.max(np.abs(np.array(diag_f.quat_e) - diag_s.quat_e)),
                   np.max(np.abs(np.array(diag_f.quat_e) + diag_s.quat_e))) < 1e-12
    assert compared >= 150 and differ >= compared // 2, (compared, differ)
    assert all(v < 1e-11 for v in worst.values()), worst


def test_where_it_does_not_apply_the_step_is_the_separate_passes_bit_for_bit(shipped_model):
    """Below min_rcond (a wrist at sin q5 = 1e-6: the damped inverse), beyond 120 degrees of
    orientation error, the Euler forms and the exact model: identical bytes either way."""
    h = harness_of(shipped_model)
    x = np.array(shipped_model.home)
    singular = x.copy()
    singular[4] = 1e-6
    cases = [dict(x=singular), dict(x=x, error_angle=2.5), dict(x=x, orientation=1), dict(x=x, orientation=2)]
    if shipped_model.legs.exact is not None:
        cases.append(dict(x=x, model_kind=1))
    for k, case in enumerate(cases):
        x_case = case.pop("x")
        (st_f, tau_f, diag_f, s_f), (st_s, tau_s, diag_s, s_s) = _both(h, x_case, 100 + k, **case)
        assert st_f == st_s == 0, case
        assert tau_f.tobytes() == tau_s.tobytes() and bytes(diag_f) == bytes(diag_s), case
        s_f.par.separate_passes = s_s.par.separate_passes
        assert bytes(s_f) == bytes(s_s), case
    assert _both(h, singular, 100)[0][2].damped == 1  # the policy's damped inverse did apply


def test_a_closed_loop_run_agrees(shipped_model):
    """push on the exact plant: contact, a moving target and the impedance in the loop."""
    from tests.native.test_closed_loop import _scenario
    h = harness_of(shipped_model)
    sc = _scenario(shipped_model, "push", **{"simulation.duration": 1.0})
    _, fused = run_simulation(h, sc)
    _, separate = run_simulation(h, sc, separate_passes=True)
    assert not np.array_equal(fused, separate)  # the two paths are different code
    assert _rel(fused, separate) < 1e-9
