"""End to end: kinematic calibration recovers a robot as built from simulated tracker data.

The true robot is the shipped model with uniform errors of up to 0.5 mm on every coordinate of
the joint positions a_i and b_i, 0.2 mm on d_w and d_e, 0.5 mm on the leg offsets and 1 mrad on
the wrist offsets (``tricept.ident.calibration_poses.perturbed_parameters``, seed SEED); the
instrument 3 m away at a random orientation; the target 5 cm off the tool axis. Through the
command line: ``tricept calibration-poses`` chooses its default 50 poses; the true robot is driven to their
readings and measured with 10 um of Gaussian noise per coordinate; ``tricept calibrate`` writes
the calibrated model and its sidecar. Then:

- on 200 other poses within the limits (``candidate_poses``: where calibration-poses draws
  from, with another seed) the calibrated model's predictions (through the model
  file: its generated ``ik``, ``jac_p`` and ``fk``, not the calibration's own measurement model)
  are within 3x the noise RMS of the measurements, RMS over the poses (the noise RMS of a 3-D
  point is sqrt(3) x 10 um); the nominal model's are reported beside them;
- every identified parameter, the instrument's rotation included, is within 4 of its own
  sigmas of the truth, the truth taken into the calibration's gauge by the exact symmetries
  (``tricept.ident.kinematic.to_gauge``), which the test first checks change no measurement;
- the loop closes: ``tricept generate`` accepts the calibrated file, and ``tricept cldk`` on it,
  fed the true robot's readings along a motion, gives the true tool positions (seen by the
  instrument) to the same accuracy;
- calibrating again with the calibrated file as the nominal model changes nothing.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from tricept.cli import main
from tricept.codegen.table import build_named
from tricept.ident import kinematic as kin
from tricept.ident.calibrate import POSITION, READINGS
from tricept.ident.calibration_poses import candidate_poses, perturbed_parameters, readings_of, simulate_measurements
from tricept.io.csvio import read_csv_columns, write_csv
from tricept.io.trajectory import HEADER, demo_motion, joint_trajectory
from tricept.model import load_model, pose

SEED = 26
NOISE = 10e-6  # m, per coordinate
NOISE_RMS_3D = math.sqrt(3) * NOISE
TARGET = (0.03, 0.04, 0.01)  # m: 5 cm off the tool axis
VALIDATION_POSES = 200
WITHIN_NOISE = 3.0
SIGMAS = 4.0


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("calibration")
    nominal = load_model()
    assert main(["calibration-poses", "--out", str(tmp / "poses.csv"), "--target-offset",
                 ",".join(map(str, TARGET))]) == 0
    readings = read_csv_columns(tmp / "poses.csv", READINGS).data
    rng = np.random.default_rng(SEED)
    truth = perturbed_parameters(nominal, rng, target=TARGET)
    m, _ = simulate_measurements(nominal, truth, readings, NOISE, rng)
    write_csv(tmp / "measurements.csv", list(READINGS + POSITION) + ["sigma"],
              np.column_stack([readings, m, np.full(len(m), NOISE)]))
    out = tmp / "calibrated.toml"
    assert main(["calibrate", str(tmp / "measurements.csv"), "--out", str(out), "--plots", str(tmp / "plots")]) == 0
    meta = json.loads((tmp / "calibrated.meta.json").read_text())
    return {"tmp": tmp, "nominal": nominal, "truth": truth, "out": out, "meta": meta, "readings": readings}


def _predict(model, readings: np.ndarray, rotation, translation, target, x_p_guess) -> np.ndarray:
    """The instrument's view of the target, from a model file's generated functions: Newton on
    the generated ``ik`` with ``jac_p``, then ``fk``."""
    f = build_named(model, "ik", "jac_p", "fk")
    q = model.calibration.joints(readings)
    out = []
    for qk, x_p in zip(q, x_p_guess):
        x_p = np.array(x_p, float)
        for _ in range(30):
            r = np.array(f["ik"](x_p)).ravel() - qk[:3]
            if np.max(np.abs(r)) < 1e-14:
                break
            x_p = x_p - np.array(f["jac_p"](x_p)) @ r
        p_e, r_e = f["fk"](np.r_[x_p, qk[3:]])
        out.append(np.asarray(rotation) @ (np.array(p_e).ravel() + np.array(r_e) @ np.asarray(target))
                   + np.asarray(translation))
    return np.array(out)


def test_calibration_predicts_other_poses_to_the_noise_level(run):
    nominal, truth, meta = run["nominal"], run["truth"], run["meta"]
    calibrated = load_model(run["out"])
    rng = np.random.default_rng(SEED + 1)
    x = candidate_poses(nominal, rng, VALIDATION_POSES)
    assert len(x) == VALIDATION_POSES
    readings = readings_of(nominal, x)
    m, x_p_true = simulate_measurements(nominal, truth, readings, NOISE, rng, x[:, :3])
    ins = meta["instrument"]
    after = np.linalg.norm(_predict(calibrated, readings, ins["rotation"], ins["translation"], meta["target_offset"],
                                    x_p_true) - m, axis=1)
    b = meta["residuals"]["before"]
    before = np.linalg.norm(_predict(nominal, readings, b["instrument"]["rotation"], b["instrument"]["translation"],
                                     b["target_offset"], x[:, :3]) - m, axis=1)
    rms = lambda v: float(np.sqrt(np.mean(v ** 2)))  # noqa: E731
    print(f"validation on {VALIDATION_POSES} poses: nominal RMS {rms(before) * 1e6:.1f} um, worst "
          f"{before.max() * 1e6:.1f} um; calibrated RMS {rms(after) * 1e6:.2f} um, worst {after.max() * 1e6:.2f} um; "
          f"noise RMS {NOISE_RMS_3D * 1e6:.2f} um")
    assert rms(after) <= WITHIN_NOISE * NOISE_RMS_3D
    assert rms(before) > 10 * rms(after)  # the errors were there to be found


def test_every_identified_parameter_is_within_four_sigma_of_the_truth(run):
    nominal, truth, meta = run["nominal"], run["truth"], run["meta"]
    fixed_names = [k["name"] for k in meta["kept_nominal"]]
    assert sorted(fixed_names) == sorted(["offset_q6", kin.base_fix(truth), "d_w", "d_e"])
    start = kin.nominal(nominal)
    fixed = {n: start.value(n) for n in fixed_names}
    gauged = kin.to_gauge(truth, fixed)
    readings = run["readings"]
    x_p = np.array([simulate_measurements(nominal, truth, r[None], 0.0, np.random.default_rng(0))[1][0]
                    for r in readings])
    same = kin.evaluate(nominal, readings, truth, x_p).m - kin.evaluate(nominal, readings, gauged, x_p).m
    assert np.abs(same).max() < 1e-12  # the gauge changes no measurement
    z = {}
    for p in meta["parameters"]:
        z[p["name"]] = (p["calibrated"] - gauged.value(p["name"])) / p["sigma"]
    rot_err = kin.rot_to_rotvec(gauged.r_i.T @ np.array(meta["instrument"]["rotation"]))
    for k, axis in enumerate("xyz"):
        z[f"instrument_r{axis}"] = rot_err[k] / meta["instrument"]["rotation_sigma_rad"][k]
    print("largest |error| / sigma: " + ", ".join(f"{n} {v:+.2f}" for n, v in sorted(z.items(), key=lambda t: -abs(t[1]))[:5]))
    assert len(z) == 31
    bad = {n: v for n, v in z.items() if not abs(v) <= SIGMAS}
    assert not bad


def test_the_calibrated_model_generates_c_and_its_cldk_sees_the_true_pose(run):
    tmp, nominal, truth, meta = run["tmp"], run["nominal"], run["truth"], run["meta"]
    assert main(["generate", "--model", str(run["out"]), "--out", str(tmp / "generated")]) == 0
    true_robot = kin.robot_model(nominal, truth)
    t, x, xdot = demo_motion(nominal, 2.0, 0.002)
    write_csv(tmp / "trajectory.csv", HEADER, joint_trajectory(true_robot, t, x, xdot))
    assert main(["cldk", "--trajectory", str(tmp / "trajectory.csv"), "--variant", "inverse", "--model",
                 str(run["out"]), "--out", str(tmp / "cldk.csv")]) == 0
    est = read_csv_columns(tmp / "cldk.csv", ("alpha", "beta", "r", "q4", "q5", "q6")).data
    calibrated = load_model(run["out"])
    ins = meta["instrument"]
    r_c, t_c, s_c = np.array(ins["rotation"]), np.array(ins["translation"]), np.array(meta["target_offset"])
    err = []
    for xe, xt in zip(est, x):
        p_c, rot_c = pose.tool_pose(calibrated.geometry, xe)
        p_t, rot_t = pose.tool_pose(true_robot.geometry, xt)
        seen_c = r_c @ (p_c + rot_c @ s_c) + t_c
        seen_t = truth.r_i @ (p_t + rot_t @ truth.target) + truth.t_i
        err.append(np.linalg.norm(seen_c - seen_t))
    err = np.array(err[len(err) // 10:])  # once the CLDK has converged from home
    print(f"CLDK on the true readings: target seen within {err.max() * 1e6:.2f} um (max over {len(err)} rows)")
    assert err.max() <= WITHIN_NOISE * NOISE_RMS_3D


def test_calibrating_the_calibrated_model_again_changes_nothing(run):
    """The calibrated file as the nominal model (its [calibration] offsets added to the readings):
    the same measurements give the same robot, to a small fraction of each sigma."""
    tmp, meta = run["tmp"], run["meta"]
    again = tmp / "again.toml"
    assert main(["calibrate", str(tmp / "measurements.csv"), "--model", str(run["out"]), "--out", str(again)]) == 0
    meta2 = json.loads((tmp / "again.meta.json").read_text())
    first = {p["name"]: p for p in meta["parameters"]}
    for p in meta2["parameters"]:
        assert abs(p["calibrated"] - first[p["name"]]["calibrated"]) <= 0.01 * first[p["name"]]["sigma"], p["name"]
    assert abs(meta2["residuals"]["after"]["rms_m"] - meta["residuals"]["after"]["rms_m"]) < 1e-9
