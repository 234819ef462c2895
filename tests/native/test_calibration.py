"""Calibration offsets (spec section 4, ``[calibration]``): optional, zero by default, validated,
and added to every reading that comes in (``tricept dk``'s arguments, the ``cldk`` trajectory,
the ``identify`` log, the harness's measurement entry points). On a model with offsets, a
reading r gives what the true joint value r + offset gives on the same model without them."""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import harness_of, render_model
from tricept.cli import main
from tricept.codegen.tree import write_tree
from tricept.errors import ModelError
from tricept.ident.identify import REQUIRED, read_log
from tricept.io.csvio import write_csv
from tricept.io.scenario import load_scenario
from tricept.io.trajectory import HEADER, demo_motion, joint_trajectory
from tricept.model import SHIPPED_MODEL, load_model, pose
from tricept.native.build import build_harness, run_ctest
from tricept.native.cldk_run import run_cldk, start_from_legs
from tricept.native.sim_run import run_simulation

LEG_OFFSETS = (0.012, -0.007, 0.004)
WRIST_OFFSETS = (0.03, -0.02, 0.05)
OFFSETS = np.array(LEG_OFFSETS + WRIST_OFFSETS)


def _with_calibration(tmp: Path, table: str, name: str = "calibrated.toml") -> Path:
    path = tmp / name
    path.write_text(SHIPPED_MODEL.read_text() + "\n[calibration]\n" + table + "\n")
    return path


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory) -> Path:
    return _with_calibration(tmp_path_factory.mktemp("calibrated"),
                             f"leg_length_offsets = {list(LEG_OFFSETS)}\nwrist_angle_offsets = {list(WRIST_OFFSETS)}")


# --------------------------------------------------------------------------- the model file


def test_offsets_are_zero_without_the_table_and_read_with_it(calibrated, tmp_path):
    shipped = load_model()
    assert shipped.calibration.offsets == (0.0,) * 6 and shipped.calibration.is_zero
    model = load_model(calibrated)
    assert model.calibration.leg_length_offsets == LEG_OFFSETS
    assert model.calibration.wrist_angle_offsets == WRIST_OFFSETS
    assert np.array_equal(model.calibration.joints(np.zeros(6)), OFFSETS)
    assert np.array_equal(model.calibration.joints(np.ones((2, 3))), 1 + np.tile(OFFSETS[:3], (2, 1)))
    assert model.sha256 != shipped.sha256  # the offsets are part of the model (and its stamp)
    legs_only = load_model(_with_calibration(tmp_path, "leg_length_offsets = [0.001, 0.0, 0.0]"))
    assert legs_only.calibration.offsets == (0.001, 0.0, 0.0, 0.0, 0.0, 0.0)
    empty = load_model(_with_calibration(tmp_path, "", "empty.toml"))
    assert empty.calibration.is_zero


@pytest.mark.parametrize("table, expected", [
    ("leg_length_offsets = [0.01, 0.02]",
     "calibration.leg_length_offsets: expected a list of 3 numbers, got 2 entries"),
    ("wrist_angle_offsets = [0.0, nan, 0.0]",
     "calibration.wrist_angle_offsets[1]: expected a finite number, got nan"),
    ("leg_length_offsets = [0.0, 0.0, inf]", "calibration.leg_length_offsets[2]: expected a finite number"),
    ("leg_length_offsets = [0.0, -0.6, 0.0]",
     "calibration.leg_length_offsets[1]: |-0.6| m is not below the leg stroke 0.55 m (the span of "
     "limits.leg_length [0.65, 1.2])"),
    ("wrist_angle_offsets = [3.2, 0.0, 0.0]", "calibration.wrist_angle_offsets[0]: |3.2| rad is above the limit pi"),
    ("wrist_angle_offsets = [0.0, 0.0, \"0.1\"]", "calibration.wrist_angle_offsets[2]: expected a number, got str"),
    ("leg_offsets = [0.0, 0.0, 0.0]", "calibration.leg_offsets: unknown key (did you mean 'leg_length_offsets'?)"),
])
def test_a_bad_offset_is_refused_naming_the_key_the_value_and_the_limit(tmp_path, table, expected):
    if "stroke" in expected:
        lo, hi = load_model().limits.leg_length
        assert (lo, hi) == (0.65, 1.2), "the expected message assumes the shipped model's leg limits"
    path = _with_calibration(tmp_path, table)
    with pytest.raises(ModelError) as exc:
        load_model(path)
    lines = str(exc.value).splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{path}: {expected}"), lines


def test_a_calibration_that_is_not_a_table_is_refused(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("calibration = 0.1\n" + SHIPPED_MODEL.read_text())  # a top-level key, before any table
    with pytest.raises(ModelError, match="calibration: expected a table, got float"):
        load_model(path)


def test_the_identified_model_file_keeps_the_offsets(calibrated, tmp_path):
    from tricept.ident.identify import model_toml

    model = load_model(calibrated)
    legs, ex = model.legs, model.legs.exact
    piston = (legs.piston_mass, ex.piston_com, ex.piston_inertia) if ex else (legs.piston_mass,)
    cylinder = (legs.cylinder_mass, ex.cylinder_com, ex.cylinder_inertia) if ex else (legs.cylinder_mass,)
    text = model_toml(model, model.bodies, piston, cylinder, ["identified"])
    out = tmp_path / "identified.toml"
    out.write_text(text)
    assert load_model(out).calibration == model.calibration
    assert "[calibration]" not in model_toml(load_model(), model.bodies, piston, cylinder, [])


# --------------------------------------------------------------------------- readings in Python


def test_the_trajectory_holds_readings_and_is_checked_as_joint_values(calibrated):
    from tricept.io.trajectory import load_trajectory

    model, zero = load_model(calibrated), load_model()
    t, x, xdot = demo_motion(zero, 0.05, 1e-3)
    readings, true = joint_trajectory(model, t, x, xdot), joint_trajectory(zero, t, x, xdot)
    assert np.allclose(readings[:, 1:7], true[:, 1:7] - OFFSETS, rtol=0, atol=1e-15)
    assert np.array_equal(readings[:, 7:], true[:, 7:])  # rates have no offsets


def test_the_identify_log_gets_the_offsets(calibrated, tmp_path):
    model, zero = load_model(calibrated), load_model()
    t, x, xdot = demo_motion(zero, 0.2, 1e-3)
    traj = joint_trajectory(zero, t, x, xdot)
    rng = np.random.default_rng(1)
    log = tmp_path / "log.csv"
    write_csv(log, REQUIRED, np.column_stack([t, traj[:, 1:7], rng.normal(size=(len(t), 6))]))
    assert np.array_equal(read_log(log, zero, cutoff=20.0).q, traj[:, 1:7])
    assert np.allclose(read_log(log, model, cutoff=20.0).q, traj[:, 1:7] + OFFSETS, rtol=0, atol=1e-15)


def test_a_simulated_log_holds_readings_that_read_back_as_joint_values(calibrated, tmp_path):
    from tricept.ident.identify import random_motion, simulated_log, write_log

    model, zero = load_model(calibrated), load_model()
    t, motion = np.arange(0.0, 0.5, 1e-3), random_motion(zero, seed=0)
    logs = {}
    for name, plant in (("cal", model), ("zero", zero)):
        log = simulated_log(plant, t, motion, noise_q=(0.0,) * 6, noise_tau=0.0)
        logs[name] = read_log(write_log(tmp_path / f"{name}.csv", log), plant, cutoff=20.0)
        assert np.allclose(log["q"], log["q_clean"])
    raw_cal, raw_zero = np.loadtxt(tmp_path / "cal.csv", delimiter=",", skiprows=1), \
        np.loadtxt(tmp_path / "zero.csv", delimiter=",", skiprows=1)
    assert np.allclose(raw_cal[:, 1:7], raw_zero[:, 1:7] - OFFSETS, rtol=0, atol=1e-14)  # the file: readings
    assert np.allclose(logs["cal"].q, logs["zero"].q, rtol=0, atol=1e-14)  # read back: joint values


# --------------------------------------------------------------------------- readings through the harness


@pytest.fixture(scope="module")
def harnesses(calibrated):
    return harness_of(load_model(calibrated)), harness_of(load_model())


def test_dk_takes_readings(calibrated, harnesses, capsys):
    q_true = pose.leg_lengths(load_model().geometry, load_model().home[:3])
    readings = q_true - OFFSETS[:3]
    assert main(["dk", ",".join(f"{v:.17g}" for v in readings), "--model", str(calibrated), "--json"]) == 0
    with_offsets = json.loads(capsys.readouterr().out)["solutions"]
    assert main(["dk", ",".join(f"{v:.17g}" for v in q_true), "--json"]) == 0
    plain = json.loads(capsys.readouterr().out)["solutions"]
    assert len(with_offsets) == len(plain) > 0
    for a, b in zip(with_offsets, plain):
        assert a["within_limits"] == b["within_limits"]
        assert np.allclose(a["x_p"], b["x_p"], rtol=0, atol=1e-12)


def test_cldk_and_its_start_take_readings(calibrated, harnesses):
    h_cal, h_zero = harnesses
    model, zero = load_model(calibrated), load_model()
    t, x, xdot = demo_motion(zero, 0.3, 1e-3)
    readings, true = joint_trajectory(model, t, x, xdot), joint_trajectory(zero, t, x, xdot)
    x0_cal, x0_zero = start_from_legs(h_cal, readings[0], "inverse", 1e-3), start_from_legs(h_zero, true[0], "inverse", 1e-3)
    assert np.allclose(x0_cal, x0_zero, rtol=0, atol=1e-12)
    assert np.allclose(x0_zero, x[0], rtol=0, atol=1e-9)
    out_cal = run_cldk(h_cal, readings, 1e-3, "inverse", x0_cal)
    out_zero = run_cldk(h_zero, true, 1e-3, "inverse", x0_zero)
    assert np.allclose(out_cal, out_zero, rtol=0, atol=1e-10)
    # The same readings taken as joint values by the model without offsets is a different motion.
    assert np.abs(run_cldk(h_zero, readings, 1e-3, "inverse", x0_zero)[:, 4:7] - out_zero[:, 4:7]).max() > 1e-2


def test_the_simulated_sensors_read_through_the_offsets(calibrated, harnesses):
    """The simulation's sensors give readings (joint value less offset) that the harness turns
    back into joint values: the same closed loop as on the model without offsets."""
    h_cal, h_zero = harnesses
    runs = []
    for h in (h_cal, h_zero):
        sc = load_scenario("push", h.model)
        runs.append(run_simulation(h, replace(sc, duration=0.3))[1])
    assert runs[0].shape == runs[1].shape
    assert np.allclose(runs[0], runs[1], rtol=1e-9, atol=1e-9)


def test_the_c_tests_pass_on_a_model_with_offsets(calibrated, tmp_path):
    """The whole ctest suite holds for a model with offsets (the C tests that feed the CLDK
    computed leg lengths turn them into readings first, check.h's CHECK_AS_READINGS), and
    harness/tests/test_calibration.c checks th_readings_to_joints and the CLDK from readings."""
    model = load_model(calibrated)
    write_tree(render_model(model), tmp_path / "gen")
    out = run_ctest(build_harness(model, tmp_path / "gen", tmp_path / "build", target="test_calibration"),
                    verbose=True)
    assert "100% tests passed" in out, out
    assert re.search(r"calibration: \d+ checks, 0 failed", out), out
