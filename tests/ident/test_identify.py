"""Unit tests of ``tricept identify`` (tricept/ident/identify.py, tricept/ident/signal.py, tricept/ident/consistent.py).

- The filter: the block-wise state-space filter gives the sample-by-sample recursion's numbers
  (to 1e-11); the Butterworth sections' response equals the analytic magnitude
  ``1 / sqrt(1 + (tan(pi f / fs) / tan(pi fc / fs))^(2 n))`` to 1e-12; filtfilt on sines has zero
  phase (quadrature component below 1e-5 of the amplitude, away from the edges) and the gain
  ``|H|^2`` (to 1e-5);
  beyond :func:`tricept.ident.signal.edge_samples` the second central difference of the filtered
  signal is within 3e-4 of the acceleration amplitude.
- The least squares: on a linear problem with known channel noise, the two-step weights recover
  each channel's sigma (within 15 %) and the reported sigmas are honest (the spread of the
  errors over them, over 200 draws, within 15 % of 1).
- Bad logs: each exits 2 with one line naming what is wrong.
- The model writer: a model file written from a model's own bodies loads back to the same
  numbers, exactly.
- The physically consistent step turns a deliberately non-physical estimate into bodies that the
  model validator accepts, and leaves a physical one where it is.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tricept.cli import main
from tricept.derive import parameters as params
from tricept.derive.regressor import base_parameters
from tricept.ident import signal
from tricept.ident.consistent import consistent_parameters
from tricept.ident.identify import REQUIRED, minimum_rows, model_toml, read_log, weighted_least_squares
from tricept.model import load_model

ROOT = Path(__file__).resolve().parents[2]
ASYMMETRIC = ROOT / "tests" / "models" / "asymmetric.toml"


# --------------------------------------------------------------------------- the filter


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5])
def test_butterworth_response_is_the_analytic_magnitude(order):
    fs, fc = 200.0, 5.0
    sos = signal.butterworth_sos(fc, fs, order)
    f = np.linspace(0.01, 99.9, 1000)
    h = signal.sos_response(sos, f, fs)
    assert np.max(np.abs(np.abs(h) - signal.butterworth_gain(f, fc, fs, order))) < 1e-12
    assert abs(signal.butterworth_gain(fc, fc, fs, order) - 1 / math.sqrt(2)) < 1e-15
    assert abs(abs(signal.sos_response(sos, [0.0], fs)[0]) - 1.0) < 1e-14
    # Far below Nyquist the pre-warped digital filter is the analog Butterworth.
    low = f[f < 10.0]
    analog = 1.0 / np.sqrt(1.0 + (low / fc) ** (2 * order))
    assert np.max(np.abs(np.abs(signal.sos_response(sos, low, fs)) - analog)) < 5e-3


@pytest.mark.parametrize("fs,fc", [(200.0, 5.0), (1000.0, 5.0), (100.0, 20.0)])
def test_filtfilt_has_zero_phase_and_the_squared_gain(fs, fc):
    t = np.arange(0.0, 12.0, 1.0 / fs)
    inner = slice(signal.edge_samples(fc, fs), -signal.edge_samples(fc, fs))
    for f in (0.2 * fc, 0.5 * fc, fc, 1.5 * fc):
        phase = 0.4
        x = np.column_stack([np.sin(2 * np.pi * f * t + phase), 3.0 * np.sin(2 * np.pi * f * t + phase)])
        y = signal.filtfilt(x, fc, fs)
        basis = np.column_stack([np.sin(2 * np.pi * f * t + phase), np.cos(2 * np.pi * f * t + phase)])[inner]
        for col, amp in ((0, 1.0), (1, 3.0)):
            in_phase, quadrature = np.linalg.lstsq(basis, y[inner, col], rcond=None)[0] / amp
            assert abs(quadrature) < 1e-5, (f, quadrature)
            assert abs(in_phase - signal.butterworth_gain(f, fc, fs) ** 2) < 1e-5, (f, in_phase)


def test_filtfilt_edges_and_central_differences():
    fs, fc = 200.0, 5.0
    t = np.arange(0.0, 10.0, 1.0 / fs)
    edge = signal.edge_samples(fc, fs)
    assert edge == 120  # three periods of the cutoff
    for f, phase in ((0.1, 0.3), (0.5, 1.1), (1.0, 2.0)):
        w = 2 * np.pi * f
        x = np.cos(w * t + phase)
        xd, xdd = signal.central_differences(signal.filtfilt(x, fc, fs), 1.0 / fs)
        err = np.abs(xdd + w ** 2 * x[1:-1]) / w ** 2  # rows 1 .. n-2
        assert err[edge - 1:-(edge - 1)].max() < 3e-4, f
        assert np.abs(xd + w * np.sin(w * t[1:-1] + phase))[edge - 1:-(edge - 1)].max() / w < 3e-4
    # Central differences are exact on a quadratic.
    q = 1.0 + 2.0 * t - 0.7 * t ** 2
    xd, xdd = signal.central_differences(q, 1.0 / fs)
    assert np.allclose(xd, 2.0 - 1.4 * t[1:-1], atol=1e-9) and np.allclose(xdd, -1.4, atol=1e-6)


def _recursion(sos, x):
    """The sections sample by sample (transposed direct form II), from the first sample's steady state."""
    y = np.array(x, float)
    for b0, b1, b2, _, a1, a2 in sos:
        z2 = (b2 - a2) * y[0]
        z1 = (b1 - a1) * y[0] + z2
        out = np.empty_like(y)
        for k in range(len(y)):
            u = y[k]
            out[k] = v = b0 * u + z1
            z1, z2 = b1 * u - a1 * v + z2, b2 * u - a2 * v
        y = out
    return y


@pytest.mark.parametrize("order", [1, 4, 5])
def test_block_filter_is_the_recursion(order):
    rng = np.random.default_rng(order)
    for fs, fc in ((200.0, 5.0), (1000.0, 5.0), (100.0, 30.0)):
        sos = signal.butterworth_sos(fc, fs, order)
        x = 5.0 + rng.normal(size=(700, 2))
        assert np.max(np.abs(signal.sosfilt(sos, x) - _recursion(sos, x))) < 1e-11


def test_butterworth_refuses_a_cutoff_above_nyquist():
    with pytest.raises(ValueError):
        signal.butterworth_sos(60.0, 100.0)


# --------------------------------------------------------------------------- least squares


def test_weighted_least_squares_weights_and_honest_sigmas():
    rng = np.random.default_rng(5)
    m, n_b = 120, 8
    a = rng.normal(size=(m, 6, n_b)) * np.array([100.0, 100.0, 100.0, 1.0, 1.0, 0.1])[None, :, None]
    theta = rng.normal(size=n_b)
    noise = np.array([2.0, 1.0, 3.0, 0.02, 0.05, 0.001])
    z, sig = [], []
    for _ in range(200):
        tau = a @ theta + rng.normal(size=(m, 6)) * noise
        est = weighted_least_squares(a, tau, tuple(f"p{i}" for i in range(n_b)))
        z.append((est.values - theta) / est.sigma)
        sig.append(est.channel_sigma / noise)
    z, sig = np.array(z), np.array(sig)
    assert np.all(np.abs(sig.mean(axis=0) - 1.0) < 0.15)
    assert np.all(np.abs(z.std(axis=0) - 1.0) < 0.15)
    assert est.n_rows == 6 * m and est.covariance.shape == (n_b, n_b)
    assert np.allclose(est.info_factor.T @ est.info_factor @ est.covariance, np.eye(n_b), atol=1e-8)


def test_weighted_least_squares_names_an_unexcited_parameter():
    from tricept.errors import InputError

    rng = np.random.default_rng(1)
    a = rng.normal(size=(40, 6, 4))
    a[:, :, 2] = 0.0
    with pytest.raises(InputError, match="does not excite base parameter c"):
        weighted_least_squares(a, rng.normal(size=(40, 6)), ("a", "b", "c", "d"), "log.csv")
    a[:, :, 2] = 2.0 * a[:, :, 0]
    with pytest.raises(InputError, match="does not excite every base parameter"):
        weighted_least_squares(a, rng.normal(size=(40, 6)), ("a", "b", "c", "d"), "log.csv")


# --------------------------------------------------------------------------- bad logs

FS = 100.0  # Hz: with the 5 Hz cutoff, 60 rows dropped at each end, one in 10 kept


def _rows(n: int) -> np.ndarray:
    t = np.arange(n) / FS
    cols = [t]
    for i in range(3):
        cols.append(0.9 + 0.05 * np.sin(2 * np.pi * 0.3 * t + i))
    for i in range(3):
        cols.append(0.5 + 0.3 * np.sin(2 * np.pi * 0.2 * t + i))
    for i in range(6):
        cols.append(100.0 * np.sin(2 * np.pi * 0.25 * t + i))
    return np.column_stack(cols)


def _write(path: Path, data: np.ndarray, header=None) -> Path:
    header = REQUIRED if header is None else header
    lines = [",".join(header)] + [",".join(repr(float(v)) for v in row) for row in data]
    path.write_text("\n".join(lines) + "\n")
    return path


def _run(capsys, *args) -> tuple[int, list[str]]:
    code = main(["identify", *map(str, args)])
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    return code, err


def _bad(tmp_path, capsys, data, header=None, extra=()) -> str:
    log = _write(tmp_path / "log.csv", data, header)
    code, err = _run(capsys, log, "--out", tmp_path / "out.toml", *extra)
    assert code == 2, err
    assert len(err) == 1, err
    assert not (tmp_path / "out.toml").exists()
    return err[0]


def test_minimum_rows():
    n_b = base_parameters(load_model(None)).size
    assert minimum_rows(5.0, FS, n_b) == 2 * 60 + 10 * (n_b - 1) + 1


def test_too_few_rows(tmp_path, capsys):
    n_b = base_parameters(load_model(None)).size
    need = minimum_rows(5.0, FS, n_b)
    line = _bad(tmp_path, capsys, _rows(need - 1))
    assert f"{need - 1} data rows, at least {need} needed at 100 Hz with cutoff 5 Hz" in line
    assert "log.csv" in line


def test_nan(tmp_path, capsys):
    data = _rows(800)
    data[10, 3] = np.nan
    line = _bad(tmp_path, capsys, data)
    assert "row 12, column q3: not a finite number (nan)" in line


def test_non_monotonic_time(tmp_path, capsys):
    data = _rows(800)
    data[50, 0] = data[49, 0]
    line = _bad(tmp_path, capsys, data)
    assert "row 52, column t:" in line and "is not after the previous row's" in line


def test_non_uniform_time(tmp_path, capsys):
    data = _rows(800)
    data[300:, 0] += 0.3 / FS
    line = _bad(tmp_path, capsys, data)
    assert "row 302, column t: time step" in line and "resample" in line


def test_constant_column(tmp_path, capsys):
    data = _rows(800)
    data[:, 5] = 0.5
    line = _bad(tmp_path, capsys, data)
    assert "column q5 is constant (0.5 in every row)" in line


def test_missing_column(tmp_path, capsys):
    data = _rows(800)
    header = list(REQUIRED)
    header[10] = "torque4"
    line = _bad(tmp_path, capsys, data, header)
    assert "row 1: missing column tau4" in line


def test_leg_length_outside_the_limits(tmp_path, capsys):
    data = _rows(800)
    data[300, 2] = 1.3
    line = _bad(tmp_path, capsys, data)
    assert "row 302, column q2: 1.3 m above limits.leg_length max 1.2 of model 'tricept'" in line


def test_cutoff_above_half_the_sample_rate(tmp_path, capsys):
    line = _bad(tmp_path, capsys, _rows(800), extra=("--cutoff", "60"))
    assert "--cutoff 60 Hz: must be below half the sample rate" in line and "50 Hz" in line


def test_extra_columns_are_ignored(tmp_path):
    data = _rows(800)
    header = REQUIRED[:4] + ["note"] + REQUIRED[4:]
    lines = [",".join(header)] + [",".join([*(repr(float(v)) for v in row[:4]), "text", *(repr(float(v)) for v in
                                                                                          row[4:])]) for row in data]
    (tmp_path / "log.csv").write_text("\n".join(lines) + "\n")
    log = read_log(tmp_path / "log.csv", load_model(None), 5.0, 43)
    assert log.ignored == ("note",) and log.q.shape == (800, 6) and np.allclose(log.q, data[:, 1:7])


# --------------------------------------------------------------------------- the model writer


def _legs(model):
    ex = model.legs.exact
    return ((model.legs.piston_mass, ex.piston_com, ex.piston_inertia),
            (model.legs.cylinder_mass, ex.cylinder_com, ex.cylinder_inertia))


@pytest.mark.parametrize("path", [None, ASYMMETRIC], ids=["shipped", "asymmetric"])
def test_model_writer_round_trip(tmp_path, path):
    model = load_model(path)
    piston, cylinder = _legs(model)
    text = model_toml(model, model.bodies, piston, cylinder, ["a header line", "", "another"])
    assert text.startswith("# a header line\n#\n# another\n")
    out = tmp_path / "m.toml"
    out.write_text(text)
    again = load_model(out)
    for field in ("name", "gravity", "home", "geometry", "limits", "bodies", "legs"):
        assert getattr(again, field) == getattr(model, field), field
    assert np.array_equal(params.standard_values(again), params.standard_values(model))


# --------------------------------------------------------------------------- the consistent step


def _index(names, stem: str) -> int:
    return next(i for i, n in enumerate(names) if n in (stem, stem + "R"))


def _physical(model_text: str, tmp_path: Path):
    out = tmp_path / "consistent.toml"
    out.write_text(model_text)
    return load_model(out)  # the validator: masses >= 0, inertias positive semi-definite, triangle inequality


def test_consistent_step_makes_a_non_physical_estimate_physical(tmp_path):
    model = load_model(None)
    base = base_parameters(model)
    # Two sums of inertias that no physical body can give, and a negative mass (base parameters
    # named by their leading standard parameter, with an R where they regroup several).
    picks = [_index(base.names, name) for name in ("wrist3.Izz", "legs.Izz", "platform.m")]
    estimate = base.values.copy()
    estimate[picks] = (-0.02, -0.5, -3.0)
    sigma = 0.01 * np.maximum(np.abs(base.values), 1e-3 * np.abs(base.values).max())
    cons = consistent_parameters(model, base, estimate, np.diag(1.0 / sigma), sigma)
    physical = _physical(model_toml(model, cons.bodies, cons.piston, cons.cylinder, ["test"]), tmp_path)
    assert np.allclose(base.matrix @ params.standard_values(physical), cons.k_pi, rtol=1e-9, atol=1e-12)
    assert np.all(cons.k_pi[picks] > 0.0)
    assert cons.min_margin > -1e-3  # every body keeps its margin eps on S_c
    assert all(b.mass > 0 for b in physical.bodies.values())


def test_consistent_step_keeps_a_physical_estimate(tmp_path):
    model = load_model(ASYMMETRIC)
    base = base_parameters(model)
    rng = np.random.default_rng(3)
    # A physical model near the nominal one: its base parameters, observed with 0.1 % sigmas.
    pi = params.standard_values(model)
    truth = base.matrix @ pi
    sigma = 1e-3 * np.maximum(np.abs(truth), 1e-3 * np.abs(truth).max())
    estimate = truth + 0.1 * sigma * rng.normal(size=truth.size)
    cons = consistent_parameters(model, base, estimate, np.diag(1.0 / sigma), sigma)
    assert cons.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert np.max(np.abs(cons.z)) < 0.2  # the regulariser moves nothing the data see
    _physical(model_toml(model, cons.bodies, cons.piston, cons.cylinder, ["test"]), tmp_path)
