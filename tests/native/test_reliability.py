"""Reliability: singular configurations, a million-cycle run, hostile numbers at the C API,
and interrupted code generation."""

from __future__ import annotations

import ctypes as C
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import tricept.codegen.tree as tree
from tests.conftest import ROOT, harness_of, rendered
from tricept.codegen.table import build_named
from tricept.io.scenario import SHIPPED_SCENARIOS, parse_scenario
from tricept.model import load_model
from tricept.native.cldk_run import cldk_options
from tricept.native.harness_lib import (TH_E_SINGULAR, TH_OK, CldkState, CtrlParams, CtrlState, FrameMotion,
                                        HarnessError, SimStats)
from tricept.native.sim_run import run_simulation


@pytest.fixture(scope="module")
def harness():
    return harness_of(load_model())


def _quat(r: np.ndarray) -> list[float]:
    w = np.sqrt(1 + np.trace(r)) / 2
    return [float(w), float((r[2, 1] - r[1, 2]) / (4 * w)), float((r[0, 2] - r[2, 0]) / (4 * w)),
            float((r[1, 0] - r[0, 1]) / (4 * w))]


def _wrist_tilt(model, policy: str, q5_from: float = 0.3, q5_to: float = -0.3):
    """Tilt the tool about the platform's y axis from q5_from to the pose of q5_to. The default
    passes through sin q5 = 0, where J_e loses rank."""
    fk = build_named(model, "fk")["fk"]
    x0 = [0.0, 0.0, 0.85, 0.0, q5_from, 0.0]
    p1, r1 = (np.array(v) for v in fk([0.0, 0.0, 0.85, 0.0, q5_to, 0.0]))
    data = tomllib.loads((SHIPPED_SCENARIOS / "free.toml").read_text())
    data["initial"]["x"] = x0
    data["target"]["position"] = [float(v) for v in p1.ravel()]
    data["target"]["orientation"] = _quat(r1)
    data["controller"]["singular_policy"] = policy
    return parse_scenario(data, model), p1.ravel()


def test_damped_policy_drives_through_the_wrist_singularity(harness):
    sc, target = _wrist_tilt(harness.model, "damped")
    stats = SimStats()
    columns, rows = run_simulation(harness, sc, stats)
    c = {n: rows[:, i] for i, n in enumerate(columns)}
    assert np.all(np.isfinite(rows))
    assert np.min(np.abs(c["q5"])) < 1e-3  # it really went through
    assert c["rcond_je"].min() < sc.min_rcond and stats.damped_cycles >= 1
    # Bounded: within twice the peaks of the same 0.6 rad tilt kept clear of the singular set.
    clear, _ = _wrist_tilt(harness.model, "damped", 1.2, 0.6)
    _, clear_rows = run_simulation(harness, clear)
    tau, tau_clear = rows[:, 14:20], clear_rows[:, 14:20]
    assert np.abs(tau[:, :3]).max() <= 2 * np.abs(tau_clear[:, :3]).max()
    assert np.abs(tau[:, 3:]).max() <= 2 * np.abs(tau_clear[:, 3:]).max()
    assert np.max(np.abs(rows[-1, 1:4] - target)) < 1e-6


def test_refuse_policy_stops_with_an_error_not_nan(harness):
    sc, _ = _wrist_tilt(harness.model, "refuse")
    with pytest.raises(HarnessError) as info:
        run_simulation(harness, sc)
    assert info.value.status == TH_E_SINGULAR and "singular" in str(info.value)


def test_a_million_cycles_without_drift(harness):
    """10^6 control cycles of a task that never stops moving (a periodic reference on top of the
    move): the CLDK error keeps its level, quaternions keep unit norm, the reference never flips."""
    data = tomllib.loads((SHIPPED_SCENARIOS / "free.toml").read_text())
    data["simulation"].update(duration=1000.0, output_every=10000)
    data["target"]["oscillation"] = {"position": [0.03, -0.02, 0.04], "rotation": [0.0, 0.2, 0.15],
                                     "frequency": 0.5}
    sc = parse_scenario(data, harness.model)
    stats = SimStats()
    columns, rows = run_simulation(harness, sc, stats)
    assert stats.cycles == 1_000_001
    assert np.all(np.isfinite(rows)) and rows.shape[0] == 101
    assert stats.max_quat_norm_error < 1e-12
    assert stats.reference_sign_flips == 0
    assert 0 < stats.cldk_error_late <= 1.01 * stats.cldk_error_early < 1e-5
    c = {n: rows[:, i] for i, n in enumerate(columns)}
    # Tracking at the end as good as early on: same phase of the periodic reference.
    err = np.sqrt((c["px"] - c["pdx"]) ** 2 + (c["py"] - c["pdy"]) ** 2 + (c["pz"] - c["pdz"]) ** 2)
    assert err[-1] <= 1.01 * err[1] + 1e-12


finite_or_not = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                          st.floats(min_value=-2.0, max_value=2.0))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(q=st.lists(finite_or_not, min_size=3, max_size=3), qd=st.lists(finite_or_not, min_size=3, max_size=3))
def test_cldk_step_never_returns_nan(harness, q, qd):
    """Any measurement: either a finite estimate, or an error with state and outputs untouched."""
    model = harness.model
    opt = cldk_options(harness, "inverse", 1e-3)
    state = CldkState()
    harness.check(harness.lib.th_cldk_init(C.byref(state), C.byref(opt), (C.c_double * 3)(*model.home[:3])), "init")
    before = bytes(state)
    x_p, xd_p = (C.c_double * 3)(7, 7, 7), (C.c_double * 3)(7, 7, 7)
    status = harness.lib.th_cldk_step(C.byref(state), (C.c_double * 3)(*q), (C.c_double * 3)(*qd), x_p, xd_p)
    if status == TH_OK:
        assert np.all(np.isfinite(list(x_p) + list(xd_p) + list(state.x_p)))
    else:
        assert bytes(state) == before and list(x_p) == [7, 7, 7] and list(xd_p) == [7, 7, 7]


def _params() -> CtrlParams:
    p = CtrlParams()
    for name, v in (("kp_position", 2500), ("kd_position", 100), ("kp_orientation", 2500), ("kd_orientation", 100),
                    ("mass", 5), ("damping", 300), ("stiffness", 1000), ("rot_mass", 0.5), ("rot_damping", 20),
                    ("rot_stiffness", 50)):
        getattr(p, name)[:] = (v, v, v)
    p.dt, p.min_rcond, p.singular_policy, p.damping_factor = 1e-3, 1e-4, 1, 0.05
    return p


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(dx=st.lists(finite_or_not, min_size=6, max_size=6), xd=st.lists(finite_or_not, min_size=6, max_size=6),
       h=st.lists(st.one_of(finite_or_not, st.floats(min_value=-1e3, max_value=1e3)), min_size=6, max_size=6))
def test_controller_step_never_returns_nan(harness, dx, xd, h):
    """Any state, rate and wrench: finite bounded-by-finiteness torques, or an error with the
    state and outputs untouched. Offsets are applied around the home pose so many are valid."""
    model = harness.model
    x = np.array(model.home) + 0.2 * np.array(dx)
    fk = build_named(model, "fk")["fk"]
    p, r = (np.array(v) for v in fk(model.home))
    desired = FrameMotion()
    desired.p[:] = p.ravel()
    desired.quat[:] = _quat(r)
    state = CtrlState()
    harness.check(harness.lib.th_ctrl_init(C.byref(state), C.byref(_params()), C.byref(desired)), "init")
    before = bytes(state)
    tau = (C.c_double * 6)(*([9.0] * 6))
    status = harness.lib.th_ctrl_step(C.byref(state), (C.c_double * 6)(*x), (C.c_double * 6)(*xd),
                                      (C.c_double * 6)(*h), C.byref(desired), tau, None)
    if status == TH_OK:
        assert np.all(np.isfinite(list(tau)))
    else:
        assert bytes(state) == before and list(tau) == [9.0] * 6


def test_interrupted_generation_leaves_the_old_tree(tmp_path, monkeypatch):
    model = load_model()
    files = rendered(model)
    out = tmp_path / "generated_c"
    tree.write_tree(files, out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    real_fsync, calls = tree.os.fsync, []

    def failing_fsync(fd):
        calls.append(fd)
        if len(calls) == 5:
            raise KeyboardInterrupt("interrupted half-way")
        return real_fsync(fd)

    monkeypatch.setattr(tree.os, "fsync", failing_fsync)
    changed = {k: v + "/* changed */\n" for k, v in files.items()}
    with pytest.raises(KeyboardInterrupt):
        tree.write_tree(changed, out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["generated_c"]


def test_generated_paths_come_only_from_validated_names():
    """Every generated file name is the model name plus a fixed suffix: no path separators."""
    files = rendered(load_model())
    assert all("/" not in name and name.startswith("tricept") for name in files)
    assert (ROOT / "generated_c").is_dir()
