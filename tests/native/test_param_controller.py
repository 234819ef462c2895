"""The controller with its inertial parameters at run time (controller.parameters = "runtime",
th_ctrl_set_base_params, th_payload_base_params): a payload is a parameter update, not a build.

The plant's tool carries (payload_scale - 1) times the model's wrist3 (mass and inertia about
its centre of mass scaled, same centre of mass). A controller told exactly that payload settles
on the springs-in-series force to 1e-9 relative, as the exact controller does with no payload;
the generated one misses it by the payload's weight through the surface's normal.
"""

from __future__ import annotations

import ctypes as C

import numpy as np
import pytest

from tests.conftest import harness_of
from tests.native.test_closed_loop import _columns, _scenario, _springs_in_series
from tricept.derive.regressor import base_parameters
from tricept.model.validate import ValidationError
from tricept.native.harness_lib import TH_E_NONFINITE, TH_E_PARAM, TH_MAX_BASE_PARAMS, TH_OK, CtrlState
from tricept.native.sim_run import run_simulation


def _force(h, sc) -> float:
    c = _columns(*run_simulation(h, sc))
    return -float(np.array([c["fx"][-1], c["fy"][-1], c["fz"][-1]]) @ np.array(sc.planes[0].normal))


def _payload(model, extra: float) -> dict:
    w3 = model.body("wrist3")
    return {"controller.payload.mass": extra * w3.mass, "controller.payload.com": list(w3.com),
            "controller.payload.inertia": [extra * v for v in w3.inertia]}


def test_a_payload_told_at_run_time_restores_the_contact_force(shipped_model):
    h = harness_of(shipped_model)
    base = {"simulation.plant": "exact", "controller.model": "exact", "simulation.payload_scale": 1.5}
    told = _scenario(shipped_model, "push", **base, **{"controller.parameters": "runtime"}, **_payload(shipped_model, 0.5))
    expected = _springs_in_series(told)
    generated = _force(h, _scenario(shipped_model, "push", **base))
    runtime = _force(h, told)
    assert abs(runtime - expected) <= 1e-9 * expected, (runtime, expected)
    assert abs(generated - expected) > 1e-3 * expected, (generated, expected)  # the payload matters: the test can fail


def test_runtime_parameters_without_payload_are_the_generated_model(shipped_model):
    """pi_b of the model file through N_inverse_dynamics_param is the generated exact model to
    rounding: the two closed loops agree to 1e-9 m over the whole run."""
    h = harness_of(shipped_model)
    base = {"simulation.plant": "exact", "controller.model": "exact", "simulation.duration": 1.0}
    a = run_simulation(h, _scenario(shipped_model, "push", **base))[1]
    b = run_simulation(h, _scenario(shipped_model, "push", **base, **{"controller.parameters": "runtime"}))[1]
    assert np.max(np.abs(a[:, 1:4] - b[:, 1:4])) <= 1e-9


def test_scenario_refuses_runtime_parameters_of_the_wrong_family(shipped_model):
    with pytest.raises(ValidationError, match="controller.parameters.*exact model's"):
        _scenario(shipped_model, "push", **{"controller.parameters": "runtime"})
    with pytest.raises(ValidationError, match="controller.payload: needs controller.parameters"):
        _scenario(shipped_model, "push", **{"controller.model": "exact"}, **_payload(shipped_model, 0.1))
    with pytest.raises(ValidationError, match="controller.payload.mass"):
        _scenario(shipped_model, "push", **{"controller.model": "exact", "controller.parameters": "runtime",
                                            "controller.payload.mass": -1.0})


def test_c_api_of_base_parameters(shipped_model):
    h = harness_of(shipped_model)
    lib = h.lib
    n = C.c_int()
    assert lib.th_n_base_params(C.byref(n)) == TH_OK and n.value == base_parameters(shipped_model).size
    values = (C.c_double * TH_MAX_BASE_PARAMS)()
    assert lib.th_model_base_params(values) == TH_OK
    assert np.allclose(np.array(values[:n.value]), base_parameters(shipped_model).values, rtol=1e-15, atol=0)
    com, inertia = (C.c_double * 3)(0.0, 0.0, 0.1), (C.c_double * 6)(0.01, 0.01, 0.005, 0, 0, 0)
    with_payload = (C.c_double * TH_MAX_BASE_PARAMS)()
    assert lib.th_payload_base_params(2.0, com, inertia, with_payload) == TH_OK
    assert not np.allclose(with_payload[:n.value], values[:n.value])
    assert lib.th_payload_base_params(-1.0, com, inertia, with_payload) == TH_E_PARAM
    assert lib.th_payload_base_params(float("nan"), com, inertia, with_payload) == TH_E_NONFINITE
    # A running controller refuses a wrong count or a NaN and keeps its parameters.
    state = CtrlState()
    state.par.dynamics_model = 1
    assert lib.th_ctrl_set_base_params(C.byref(state), values, n.value + 1) == TH_E_PARAM
    bad = (C.c_double * TH_MAX_BASE_PARAMS)(*values)
    bad[3] = float("nan")
    assert lib.th_ctrl_set_base_params(C.byref(state), bad, n.value) == TH_E_NONFINITE
    assert state.par.use_base_params == 0
