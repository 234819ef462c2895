"""``tricept calibrate`` and ``tricept calibration-poses``: bad input refused with one line that
names the row, column or option (exit 2, nothing written); outliers reported; orientation
measurements used; the noise estimated where no sigma is given.

The measurements are of a true robot (``perturbed_parameters`` of the shipped model, seed 11) at
the poses ``choose_poses`` picks, with 10 um of noise, made once for the module.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from tricept.cli import main
from tricept.ident import calibrate as cal
from tricept.ident import kinematic as kin
from tricept.ident.calibration_poses import choose_poses, perturbed_parameters, simulate_measurements
from tricept.io.csvio import write_csv
from tricept.model import load_model, pose

NOISE = 10e-6


@pytest.fixture(scope="module")
def data():
    model = load_model()
    poses = choose_poses(model, 40, seed=5, target=(0.03, 0.04, 0.0))
    rng = np.random.default_rng(11)
    truth = perturbed_parameters(model, rng, target=(0.03, 0.04, 0.0))
    m, x_p = simulate_measurements(model, truth, poses.readings, NOISE, rng, poses.x[:, :3])
    header = list(cal.READINGS + cal.POSITION) + ["sigma"]
    return {"model": model, "poses": poses, "truth": truth, "x_p": x_p, "header": header,
            "rows": np.column_stack([poses.readings, m, np.full(len(m), NOISE)])}


def _text(header, rows) -> str:
    return ",".join(header) + "\n" + "\n".join(",".join(repr(float(v)) for v in r) for r in rows) + "\n"


def _edit(data, row=None, col=None, value=None, rows=None, header=None):
    rows = np.array(data["rows"] if rows is None else rows, dtype=object)
    if row is not None:
        rows[row, data["header"].index(col)] = value
    head = data["header"] if header is None else header
    return ",".join(head) + "\n" + "\n".join(",".join(v if isinstance(v, str) else repr(float(v)) for v in r)
                                             for r in rows) + "\n"


def _still_wrist(data):
    rows = np.array(data["rows"])
    rows[:, 3:6] = rows[0, 3:6]
    return _text(data["header"], rows)


CASES = [
    ("nan", lambda d: _edit(d, 3, "mx", "nan"), "row 5, column mx: not a finite number"),
    ("sigma_zero", lambda d: _edit(d, 2, "sigma", 0.0), "row 4, column sigma: must be positive"),
    ("missing_column", lambda d: _text(d["header"][:8] + ["sigma"], np.delete(d["rows"], 8, axis=1)),
     "missing column mz"),
    ("partial_orientation", lambda d: _text(d["header"] + ["mqw"], np.column_stack([d["rows"], np.ones(len(d["rows"]))])),
     "the orientation columns come together"),
    ("quaternion_norm", lambda d: _text(d["header"] + ["mqw", "mqx", "mqy", "mqz"],
                                        np.column_stack([d["rows"], np.tile([2.0, 0, 0, 0], (len(d["rows"]), 1))])),
     "row 2: the quaternion mqw..mqz has norm 2, not 1"),
    ("too_few", lambda d: _text(d["header"], d["rows"][:10]),
     "10 poses give 30 equations for 31 identifiable parameters: at least 11 poses are needed"),
    ("outside_limits", lambda d: _edit(d, 6, "q5", 2.5), "row 8: q5 = 2.5 rad is outside limits.wrist[1] [-2, 2] rad"),
    ("unreachable", lambda d: _edit(d, 1, "q1", 0.65, rows=_set_legs(d, 1, (0.65, 1.2, 1.2))),
     "row 3: the leg readings (0.65, 1.2, 1.2) m have no direct-kinematics solution within the limits"),
    ("still_wrist", _still_wrist, "parameter(s) unidentifiable: offset_q4, offset_q5"),
]


def _set_legs(d, row, legs):
    rows = np.array(d["rows"])
    rows[row, :3] = legs
    return rows


@pytest.mark.parametrize("case,make,phrase", CASES, ids=[c[0] for c in CASES])
def test_bad_measurements_are_refused_with_one_line(tmp_path, capsys, data, case, make, phrase):
    path = tmp_path / "measurements.csv"
    path.write_text(make(data))
    out = tmp_path / "calibrated.toml"
    capsys.readouterr()
    assert main(["calibrate", str(path), "--out", str(out)]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if not line.startswith("[tricept] ")]
    assert len(err) == 1 and err[0].startswith("tricept calibrate: error: "), err
    assert phrase in err[0], err[0]
    assert not out.exists() and not (tmp_path / "calibrated.meta.json").exists()


@pytest.mark.parametrize("args,phrase", [
    (["calibrate", "m.csv", "--sigma", "-1"], "--sigma: must be a positive number of metres"),
    (["calibration-poses", "--n", "5"], "--n 5: at least 11 poses are needed for the 31 identifiable parameters"),
    (["calibration-poses", "--target-offset", "1,2"], "--target-offset 1,2: expected three finite"),
])
def test_bad_options_are_refused_with_one_line(tmp_path, capsys, data, args, phrase):
    (tmp_path / "m.csv").write_text(_text(data["header"], data["rows"]))
    out = tmp_path / ("c.toml" if args[0] == "calibrate" else "poses.csv")
    capsys.readouterr()
    args = [a if a != "m.csv" else str(tmp_path / a) for a in args]
    assert main(args + ["--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    err = [line for line in err if not line.startswith("[tricept] ")]
    assert len(err) == 1 and phrase in err[0], err
    assert not out.exists()


def test_an_outlier_is_reported_and_does_not_spoil_the_fit(tmp_path, data):
    rows = np.array(data["rows"])
    rows[7, 6] += 2e-3  # a reflector knocked off its nest: 2 mm
    path = tmp_path / "m.csv"
    path.write_text(_text(data["header"], rows))
    result = cal.run_calibrate(path, None, tmp_path / "c.toml")
    assert result.outliers == [7]
    clean = cal.run_calibrate(_write(tmp_path / "clean.csv", data), None, tmp_path / "clean.toml")
    # With Huber's loss the 2 mm row moves no robot parameter by more than one of its sigmas.
    for name, (_, v, s) in clean.estimates().items():
        assert abs(result.estimates()[name][1] - v) <= s, name
    meta = json.loads((tmp_path / "c.meta.json").read_text())
    assert [o["row"] for o in meta["outliers"]] == [9]  # the file's line: header = 1


def _write(path, data):
    path.write_text(_text(data["header"], data["rows"]))
    return path


def test_orientation_measurements_are_used(tmp_path, data):
    model, truth, poses = data["model"], data["truth"], data["poses"]
    r_s = kin.rotvec_to_rot([0.1, -0.2, 0.3])
    p = kin.Parameters(np.r_[truth.theta, np.zeros(3)], truth.r_i, r_s)
    ev = kin.evaluate(model, poses.readings, p, data["x_p"])
    rng = np.random.default_rng(3)
    noisy = [r @ kin.rotvec_to_rot(rng.normal(scale=1e-4, size=3)) for r in ev.r_pred]
    quats = np.array([pose.rot_to_quat(r) for r in noisy])
    path = tmp_path / "m.csv"
    path.write_text(_text(data["header"] + ["mqw", "mqx", "mqy", "mqz"], np.column_stack([data["rows"], quats])))
    result = cal.run_calibrate(path, None, tmp_path / "c.toml")
    assert result.measurements.orientation and len(result.identifiability.kept) == 34
    assert set(result.identifiability.dropped_names) == {"offset_q6", "a3_z", "d_w", "d_e"}
    gauged = kin.to_gauge(p, {n: kin.nominal(model, orientation=True).value(n)
                              for n in result.identifiability.dropped_names})
    for name, (_, v, s) in result.estimates().items():
        assert abs(v - gauged.value(name)) <= 4 * s, name
    rot = kin.rot_to_rotvec(gauged.r_s.T @ result.after.params.r_s)
    for k, axis in enumerate("xyz"):
        assert abs(rot[k]) <= 4 * result.sigma_of(f"target_r{axis}")
    meta = json.loads((tmp_path / "c.meta.json").read_text())
    assert meta["residuals"]["after"]["rotation_rms_rad"] < 2e-4


def test_without_sigma_the_noise_is_estimated(tmp_path, data):
    path = tmp_path / "m.csv"
    path.write_text(_text(data["header"][:-1], data["rows"][:, :-1]))
    result = cal.run_calibrate(path, None, tmp_path / "c.toml")
    per_coordinate = float(result.after.sigma[0])
    assert 0.7 * NOISE < per_coordinate < 1.3 * NOISE
    assert 0.5 < result.after.chi2_reduced < 1.5
