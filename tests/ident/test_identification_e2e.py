"""End to end: ``tricept identify`` recovers a "true" robot that differs from the nominal model.

The true plant is the nominal model file with changed bodies (:func:`true_text`): masses scaled
by 0.85 to 1.3, centres of mass moved (off the axes for sleeve, platform, wrist2 and wrist3),
inertias scaled with their masses, a new wrist3 inertia with a product of inertia (a tool and
payload), and the legs' bodies changed too (piston mass x 1.2, both centres of mass moved,
inertias scaled). Its forces are ``tau = J^T gamma`` with gamma from the true model's
``exact_inverse_dynamics`` (the exact plant, legs with their own inertia). The motion is the
excitation of ``tricept excite`` for the nominal model (``tricept.ident.excite.optimise``, default
options: five harmonics, period 10 s, seed 0), computed once for the module; where a test needs
another model or motion, a random Fourier series of the same form
(:func:`tricept.ident.identify.random_motion`).

a. Noise-free, with the analytic x, xdot, xddot at 100 Hz over one period and no filtering
   (:func:`tricept.ident.identify.identify_from_states`): every base parameter within 1e-6 of the
   true one, relative to max(|pi_b|, 1e-6 max|pi_b|) (the floor for the parameters that are
   zero); the physically consistent step keeps them within the same bound. The shipped model
   along the excitation, and tests/models/asymmetric.toml along a random motion (seed 0).
b. Noisy, through the command line: a log at 200 Hz over three periods (30 s), Gaussian noise
   of 1e-5 m on the leg lengths, 1e-4 rad on the wrist angles and 1 % of each channel's RMS on
   the forces, ``tricept identify`` with the default 5 Hz cutoff. Every base parameter within
   4 of its own reported sigmas of the true value; the written model loads and ``tricept
   generate`` accepts it; on a *different* validation motion (seed 7, period 8 s, 800 rows at
   100 Hz, noise-free) the written model's ``J^T gamma`` is within 3 % of the true forces per
   channel (RMS error over the channel's RMS force), at least ten times better than the nominal
   model's.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tricept.cli import main
from tricept.derive import parameters as params
from tricept.derive.regressor import base_parameters
from tricept.ident.consistent import consistent_parameters
from tricept.ident.identify import (changed_robot_text, identify_from_states, predict_tau, random_motion, simulated_log,
                                    write_log)
from tricept.model import load_model

ROOT = Path(__file__).resolve().parents[2]
ASYMMETRIC = ROOT / "tests" / "models" / "asymmetric.toml"
RECOVERY = 1e-6  # noise-free: relative error of every base parameter
FLOOR = 1e-6  # ... relative to max(|pi_b|, FLOOR max|pi_b|)
SIGMAS = 4.0  # noisy: every base parameter within this many of its reported sigmas
VALIDATION = 0.03  # noisy: RMS force error of the identified model over the RMS force, per channel


def true_text(nominal) -> str:
    """The true robot: :func:`tricept.ident.identify.changed_robot_text`."""
    return changed_robot_text(nominal, "the true plant of tests/ident/test_identification_e2e.py")


def _true_model(nominal, tmp_path: Path):
    path = tmp_path / "true.toml"
    path.write_text(true_text(nominal))
    return load_model(path)


def _relative_error(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    return np.abs(estimate - truth) / np.maximum(np.abs(truth), FLOOR * np.abs(truth).max())


@pytest.fixture(scope="module")
def excitation():
    """``tricept excite``'s trajectory for the shipped model (default options)."""
    from tricept.ident.excite import ExciteOptions, optimise

    return optimise(load_model(None), ExciteOptions(seed=0))


@pytest.mark.parametrize("path", [None, ASYMMETRIC], ids=["shipped", "asymmetric"])
def test_noise_free_recovery(tmp_path, path, request):
    nominal = load_model(path)
    plant = _true_model(nominal, tmp_path)
    base = base_parameters(nominal)
    truth = base.matrix @ params.standard_values(plant)  # same geometry: the same K
    assert np.max(np.abs(truth - base.values)) > 0.1  # the plant is not the nominal model
    motion = request.getfixturevalue("excitation") if path is None else random_motion(nominal, seed=0)
    t = np.arange(0.0, 10.0, 0.01)
    x, xd, xdd = motion.evaluate(t)
    tau = predict_tau(plant, x, xd, xdd)
    est = identify_from_states(nominal, x, xd, xdd, tau)
    err = _relative_error(est.values, truth)
    worst = int(np.argmax(err))
    print(f"{nominal.name}: noise-free base parameters, largest relative error {err[worst]:.3g} "
          f"({base.names[worst]}), condition number of W {est.condition:.4g} (unit columns {est.condition_scaled:.4g})")
    assert err[worst] <= RECOVERY, base.names[worst]
    cons = consistent_parameters(nominal, base, est.values, est.info_factor, est.sigma)
    err_c = _relative_error(cons.k_pi, truth)
    print(f"{nominal.name}: physically consistent model, largest relative error {err_c.max():.3g} ({cons.status})")
    assert err_c.max() <= RECOVERY, base.names[int(np.argmax(err_c))]


def test_noisy_log_through_the_command_line(tmp_path, capsys, excitation):
    nominal = load_model(None)
    plant = _true_model(nominal, tmp_path)
    base = base_parameters(nominal)
    truth = base.matrix @ params.standard_values(plant)
    log = simulated_log(plant, np.arange(0.0, 30.0, 1.0 / 200.0), excitation, seed=1)
    data = write_log(tmp_path / "log.csv", log)
    out, plots = tmp_path / "identified.toml", tmp_path / "plots"
    code = main(["identify", str(data), "--out", str(out), "--plots", str(plots)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "base parameter" in captured.out and "condition number of W" in captured.out

    meta = json.loads((tmp_path / "identified.meta.json").read_text())["identification"]
    rows = meta["base_parameters"]
    assert [r["name"] for r in rows] == list(base.names)
    estimate = np.array([r["identified"] for r in rows])
    sigma = np.array([r["sigma"] for r in rows])
    z = (estimate - truth) / sigma
    worst = int(np.argmax(np.abs(z)))
    print(f"noisy: largest |error| {abs(z[worst]):.2f} sigma ({base.names[worst]}); condition number of W "
          f"{meta['least_squares']['condition_number_W']:.4g}; consistent step: Mahalanobis distance "
          f"{meta['consistent']['mahalanobis_distance']:.3g}, max {meta['consistent']['max_abs_z']:.3g} sigma")
    assert np.all(np.abs(z) <= SIGMAS), base.names[worst]
    assert {p.name for p in plots.iterdir()} == {"identify_fit.png", "identify_parameters.png"}

    identified = load_model(out)
    assert (identified.name, identified.geometry, identified.limits, identified.gravity, identified.home) == \
        (nominal.name, nominal.geometry, nominal.limits, nominal.gravity, nominal.home)
    assert identified.legs.exact.cardan_axes == nominal.legs.exact.cardan_axes
    assert main(["generate", "--model", str(out), "--out", str(tmp_path / "c")]) == 0

    tv = np.arange(0.0, 8.0, 0.01)
    xv, xdv, xddv = random_motion(nominal, seed=7, period=8.0).evaluate(tv)
    tau_true = predict_tau(plant, xv, xdv, xddv)
    rms = np.sqrt(np.mean(tau_true ** 2, axis=0))
    err_id = np.sqrt(np.mean((predict_tau(identified, xv, xdv, xddv) - tau_true) ** 2, axis=0)) / rms
    err_nom = np.sqrt(np.mean((predict_tau(nominal, xv, xdv, xddv) - tau_true) ** 2, axis=0)) / rms
    print("validation RMS force error, identified: " + ", ".join(f"{100 * e:.3g} %" for e in err_id)
          + "; nominal: " + ", ".join(f"{100 * e:.3g} %" for e in err_nom))
    assert np.all(err_id <= VALIDATION)
    assert np.all(err_id <= 0.1 * err_nom)
