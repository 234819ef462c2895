"""The measurement model of kinematic calibration (``tricept.derive.calibration``) and what it
identifies (``tricept.ident.kinematic``), on the shipped model and tests/models/asymmetric.toml.

- Its Jacobian, derived with the implicit-function theorem on the closure, against central
  differences of the whole model (the direct kinematics re-solved at each perturbed point),
  positions and orientations.
- Its value against the toolchain itself: a perturbed robot written as a model file, ``tricept dk``
  on the readings (offsets added by the command) and the model file's generated ``fk``.
- The four structural gauges: each generator is in the Jacobian's null space, each finite
  transformation (``to_gauge``) changes no measurement, and on random poses exactly their four
  fixed parameters are dropped, with and without orientation measurements, each named.
- A deficient pose set (the wrist never moves) loses named parameters.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tricept.cli import main
from tricept.codegen.table import build_named
from tricept.ident import kinematic as kin
from tricept.ident.calibration_poses import perturbed_parameters, readings_of
from tricept.ident.calibrate import model_text
from tricept.model import load_model
from tricept.model.sampling import random_configurations

ROOT = Path(__file__).resolve().parents[2]
MODELS = {"shipped": None, "asymmetric": ROOT / "tests" / "models" / "asymmetric.toml"}
STEP = 1e-6  # central differences
FD_TOLERANCE = 1e-7  # of the largest entry (the differences' truncation is about STEP^2 = 1e-12 of it)


def _setup(name: str, n: int = 12, orientation: bool = False, seed: int = 3):
    model = load_model(MODELS[name])
    rng = np.random.default_rng(seed)
    x = random_configurations(model, n, rng, min_abs_sin_q5=0.2, margin=0.01)
    truth = perturbed_parameters(model, rng, target=(0.03, 0.04, 0.02))
    if orientation:
        truth = kin.Parameters(np.r_[truth.theta, np.zeros(3)], truth.r_i, kin.rotvec_to_rot([0.3, -0.2, 0.5]))
    return model, x, readings_of(model, x), truth


@pytest.mark.parametrize("name", list(MODELS))
@pytest.mark.parametrize("orientation", [False, True])
def test_jacobian_matches_central_differences(name, orientation):
    model, x, rho, p = _setup(name, orientation=orientation)
    ev = kin.evaluate(model, rho, p, x[:, :3])
    n = len(p.theta)
    fd, fd_r = np.zeros_like(ev.jac), np.zeros_like(ev.jac)
    for j in range(n):
        d = np.zeros(n)
        d[j] = STEP
        plus, minus = kin.evaluate(model, rho, p.moved(d), ev.x_p), kin.evaluate(model, rho, p.moved(-d), ev.x_p)
        fd[:, :, j] = (plus.m - minus.m) / (2 * STEP)
        if orientation:
            fd_r[:, :, j] = (kin.rotation_residual(plus.r_pred, ev.r_pred)
                             - kin.rotation_residual(minus.r_pred, ev.r_pred)) / (2 * STEP)
    assert np.abs(fd - ev.jac).max() <= FD_TOLERANCE * np.abs(ev.jac).max()
    if orientation:
        assert np.abs(fd_r - ev.jac_r).max() <= FD_TOLERANCE * np.abs(ev.jac_r).max()


def test_measurement_model_matches_tricept_dk_and_fk_on_a_perturbed_model_file(tmp_path, capsys):
    model, x, rho, truth = _setup("shipped", n=4)
    robot = kin.robot_model(model, truth)
    path = tmp_path / "perturbed.toml"
    path.write_text(model_text(model, truth, ["a perturbed robot"]))
    perturbed = load_model(path)
    assert perturbed.calibration.offsets == robot.calibration.offsets and not perturbed.calibration.is_zero
    fk = build_named(perturbed, "fk")["fk"]
    ev = kin.evaluate(model, rho, truth, x[:, :3])
    for k in range(len(rho)):
        capsys.readouterr()
        assert main(["dk", ",".join(repr(float(v)) for v in rho[k, :3]), "--model", str(path), "--json"]) == 0
        sols = [np.array(s["x_p"]) for s in json.loads(capsys.readouterr().out)["solutions"]]
        x_p = min(sols, key=lambda s: np.linalg.norm(s - ev.x_p[k]))
        assert np.abs(x_p - ev.x_p[k]).max() < 1e-10
        p_e, r_e = fk(np.r_[x_p, rho[k, 3:] + np.array(perturbed.calibration.offsets[3:])])
        m = truth.r_i @ (np.array(p_e).ravel() + np.array(r_e) @ truth.target) + truth.t_i
        assert np.abs(m - ev.m[k]).max() < 1e-10


@pytest.mark.parametrize("name", list(MODELS))
@pytest.mark.parametrize("orientation", [False, True])
def test_the_four_gauges_are_exact_and_the_only_ones(name, orientation):
    model, x, rho, p = _setup(name, n=40, orientation=orientation)
    ev = kin.evaluate(model, rho, p, x[:, :3])
    jac = ev.jac if not orientation else np.concatenate([ev.jac, ev.jac_r], axis=1)
    flat = jac.reshape(-1, jac.shape[-1])
    for g in kin.gauge_generators(p):
        assert np.abs(flat @ g).max() <= 1e-12 * np.abs(flat).max() * np.abs(g).max()
    w, scale = kin.scaled_jacobian(jac)
    ident = kin.identifiability(p, w, scale)
    assert set(ident.dropped_names) == {"offset_q6", kin.base_fix(p), "d_w", "d_e"}
    assert set(ident.gauges) == set(ident.dropped)  # each one named by its gauge
    assert len(ident.kept) == len(p.theta) - 4
    assert min(ident.residuals[list(ident.kept)]) > 1e3 * kin.KEEP_TOLERANCE  # far from the decision
    assert max(ident.residuals[list(ident.dropped)]) < 1e-3 * kin.KEEP_TOLERANCE
    # The finite transformations: any values of the fixed parameters, the same measurements.
    fixed = {"offset_q6": 0.01, kin.base_fix(p): p.value(kin.base_fix(p)) + 2e-3, "d_w": 0.25, "d_e": 0.1}
    moved = kin.to_gauge(p, fixed)
    assert all(abs(moved.value(n) - v) < 1e-15 for n, v in fixed.items())
    ev2 = kin.evaluate(model, rho, moved, ev.x_p)
    assert np.abs(ev2.m - ev.m).max() < 1e-12
    if orientation:
        assert np.abs(ev2.r_pred - ev.r_pred).max() < 1e-12


def test_a_pose_set_with_a_still_wrist_loses_named_parameters():
    model, x, _, p = _setup("shipped", n=40)
    x[:, 3:] = x[0, 3:]
    rho = readings_of(model, x)
    ev = kin.evaluate(model, rho, p, x[:, :3])
    w, scale = kin.scaled_jacobian(ev.jac)
    ident = kin.identifiability(p, w, scale)
    lost = set(ident.dropped_names) - {"offset_q6", "a3_z", "d_w", "d_e"}
    assert {"offset_q4", "offset_q5"} <= lost
    lines = ident.describe_dropped()
    assert any(line.startswith("offset_q4: a combination of") for line in lines)
