"""The quaternion stiffness' saturation (docs/impedance.md: the elastic moment is at most gamma_i
about an axis of K_o, so |mu_i| >= gamma_i has no equilibrium) is flagged by the controller's
diagnostics and by `tricept simulate`; and J_e's conditioning, which switches the damped inverse,
is that of the dimensionless J_e (docs/singularities.md), so it does not depend on the unit of
length."""

from __future__ import annotations

import ctypes as C
import json
import tomllib

import numpy as np
import pytest

from tests.conftest import harness_of
from tricept.cli import main
from tricept.io.provenance import read_sidecar
from tricept.io.scenario import SHIPPED_SCENARIOS, parse_scenario
from tricept.model import load_model, pose
from tricept.native.harness_lib import ELASTIC_SATURATION_WARN, CtrlDiag, CtrlParams, CtrlState, FrameMotion, SimStats
from tricept.native.sim_run import run_simulation, saturation_warning


@pytest.fixture(scope="module")
def harness():
    return harness_of(load_model())


def _moment_about_tool_axis(load: float) -> dict:
    """moment.toml with a moment of load * gamma about the desired frame's z axis (the tool axis,
    so the wrist turns mostly by q6, far from its limits), 5 s."""
    data = tomllib.loads((SHIPPED_SCENARIOS / "moment.toml").read_text())
    gamma = data["impedance"]["rot_stiffness"][2]
    r_d = pose.quat_to_rot(np.array(data["target"]["orientation"]))
    data["simulation"]["duration"] = 5.0
    data["disturbances"][0]["moment"] = [float(v) for v in r_d @ [0.0, 0.0, load * gamma]]
    return data


@pytest.mark.parametrize("load", [0.8, 0.95])
def test_a_moment_near_the_limit_is_flagged(harness, load):
    sc = parse_scenario(_moment_about_tool_axis(load), harness.model)
    stats = SimStats()
    run_simulation(harness, sc, stats)
    # settled about an axis of K_o: the saturation is |mu| / gamma = sin(theta)
    assert stats.max_elastic_saturation == pytest.approx(load, abs=2e-3)
    warning = saturation_warning(stats)
    if load < ELASTIC_SATURATION_WARN:
        assert stats.t_elastic_saturation == -1 and warning is None
    else:
        # the moment starts at t = 2 s; sin(theta) passes 0.9 while the tool turns
        assert 2.0 < stats.t_elastic_saturation < 3.0
        assert f"t = {stats.t_elastic_saturation:.6g} s" in warning


def test_simulate_warns_and_records_it_in_the_sidecar(harness, tmp_path, capsys):
    data = _moment_about_tool_axis(0.95)
    lines = [f"[{k}]\n" + "".join(f"{kk} = {json.dumps(vv)}\n" for kk, vv in v.items())
             for k, v in data.items() if isinstance(v, dict)]
    lines += ["[[disturbances]]\n" + "".join(f"{kk} = {json.dumps(vv)}\n" for kk, vv in d.items())
              for d in data["disturbances"]]
    scenario = tmp_path / "near_limit.toml"
    scenario.write_text("\n".join(lines))
    out = tmp_path / "near_limit.csv"
    assert main(["simulate", str(scenario), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "elastic moment" in err and "first at t = 2." in err
    meta = read_sidecar(out)
    sat = meta["elastic_saturation"]
    assert sat["threshold"] == ELASTIC_SATURATION_WARN and sat["max"] > 0.94 and 2.0 < sat["first_above_s"] < 3.0


def _diag_at(harness, x) -> CtrlDiag:
    lib = harness.lib
    par, s, d, diag = CtrlParams(), CtrlState(), FrameMotion(), CtrlDiag()
    assert lib.th_ctrl_default_params(C.c_double(1e-3), C.byref(par)) == 0
    p_e, r_e = pose.tool_pose(harness.model.geometry, x)
    d.p[:] = p_e
    d.quat[:] = pose.rot_to_quat(r_e)
    assert lib.th_ctrl_init(C.byref(s), C.byref(par), C.byref(d)) == 0
    tau, zero = (C.c_double * 6)(), (C.c_double * 6)()
    xs = (C.c_double * 6)(*x)
    assert lib.th_ctrl_step(C.byref(s), xs, zero, zero, C.byref(d), tau, C.byref(diag)) == 0
    return diag


def test_rcond_je_is_that_of_the_dimensionless_jacobian(harness):
    """rcond_je = rcond(diag(I/L, I) J_e diag(1, 1, L, 1, 1, 1)), L = |r + d_w| at home, which is
    the same matrix when lengths are in mm (J_e's linear rows times 1000, its r column over 1000,
    L times 1000); the unscaled rcond is not."""
    model = harness.model
    length = C.c_double()
    assert harness.lib.th_ctrl_task_length(C.byref(length)) == 0
    assert length.value == pytest.approx(abs(model.home[2] + model.geometry.wrist_offset), rel=1e-15)

    def scaled(j, ell):
        return np.diag([1 / ell] * 3 + [1] * 3) @ j @ np.diag([1, 1, ell, 1, 1, 1])

    rng = np.random.default_rng(28)
    home = np.array(model.home)
    for _ in range(20):
        x = home + rng.uniform(-1, 1, 6) * [0.2, 0.2, 0.1, 1.0, 0.4, 1.0]
        j = np.array(pose.jac_e(model.geometry, x))
        diag = _diag_at(harness, x)
        assert diag.rcond_je == pytest.approx(pose.rcond(scaled(j, length.value)), rel=1e-9)
        to_mm = np.diag([1000.0] * 3 + [1] * 3) @ j @ np.diag([1, 1, 1e-3, 1, 1, 1])
        assert pose.rcond(scaled(to_mm, 1000 * length.value)) == pytest.approx(diag.rcond_je, rel=1e-9)
    assert pose.rcond(to_mm) != pytest.approx(pose.rcond(j), rel=1e-2)
