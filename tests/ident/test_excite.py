"""``tricept excite``: the excitation trajectory for identification (tricept/ident/excite.py).

The optimisations run with reduced options (3 harmonics, 12 samples: about 3 s of CPU each; with
so few points both models need a refinement of the constraint points, so that path runs too) so that the
file stays fast; the default path (5 harmonics, 60 samples, about 12 s of CPU) is the same code
with more of everything. The command's subprocesses run with a single-threaded OpenBLAS: the
problem is small and the machine shared. Every limit is checked here independently of the module's own constraint
function, with the numeric kinematics of tricept.model.pose on a grid denser than the written one.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from tests.conftest import ASYMMETRIC, ROOT
from tricept.codegen.table import build_named
from tricept.derive.regressor import base_parameters
from tricept.errors import EXIT_BAD_INPUT, EXIT_OK, InputError, RunError
from tricept.ident import excite
from tricept.ident.excite import ExciteOptions, condition_number, optimise, write_trajectory
from tricept.io.csvio import read_numeric_csv
from tricept.io.trajectory import HEADER
from tricept.model import cardan_angles_deg, load_model, pose

FAST = ExciteOptions(harmonics=3, samples=12)
FAST_FLAGS = ["--harmonics", "3", "--samples", "12"]


@pytest.fixture(scope="module")
def shipped():
    return optimise(load_model(None), FAST)


@pytest.fixture(scope="module")
def asymmetric():
    return optimise(load_model(ASYMMETRIC), FAST)


def _run(args: list[str]) -> subprocess.CompletedProcess:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, "-m", "tricept.cli", *args], capture_output=True, text=True, cwd=ROOT,
                          env=env)


def _lines(text: str) -> list[str]:
    return [line for line in text.strip().splitlines() if not line.startswith("[tricept] ")]


def _assert_within_limits(exc: excite.Excitation, points: int = 4001) -> None:
    """Every constraint of the module notes, with its margin, on a dense grid and the written rows."""
    model, o = exc.model, exc.options
    lim, geom = model.limits, model.geometry
    t = np.unique(np.concatenate([np.linspace(0.0, o.period, points), exc.times()[:: max(1, len(exc.times()) // 500)]]))
    x, xd, _ = exc.evaluate(t)
    q = np.array([pose.leg_lengths(geom, xi[:3]) for xi in x])
    jinv = np.array([pose.jac_p_inv(geom, xi[:3]) for xi in x])
    qd = np.einsum("nij,nj->ni", jinv, xd[:, :3])
    ml, ma = o.margin_length, o.margin_angle
    assert q.min() >= lim.leg_length[0] + ml and q.max() <= lim.leg_length[1] - ml, (q.min(), q.max())
    assert x[:, 2].min() >= lim.radial_length[0] + ml and x[:, 2].max() <= lim.radial_length[1] - ml
    for i, (lo, hi) in enumerate(lim.wrist):
        assert x[:, 3 + i].min() >= lo + ma and x[:, 3 + i].max() <= hi - ma, i
    assert np.abs(qd).max() <= o.max_leg_rate
    assert np.abs(xd[:, 3:]).max() <= o.max_joint_rate
    assert np.abs(np.sin(x[:, 4])).min() >= excite.MIN_SIN_Q5
    assert len(set(np.sign(np.sin(x[:, 4])))) == 1
    det = np.linalg.det(jinv)
    det_home = np.linalg.det(pose.jac_p_inv(geom, np.array(model.home)[:3]))
    assert np.all(det * np.sign(det_home) >= excite.MIN_DET_RATIO * abs(det_home))
    if model.legs.exact is not None:
        angles = np.array([cardan_angles_deg(geom, model.legs.exact, xi[:3]) for xi in x[::4]])
        assert angles.min() >= excite.MIN_CARDAN_DEG


def test_fourier_series_derivatives_rest_and_period():
    model = load_model(None)
    rng = np.random.default_rng(5)
    o = ExciteOptions(harmonics=4, period=8.0)
    z = np.concatenate([np.array(model.home), 0.05 * rng.standard_normal(12 * 3)])
    exc = excite._excitation(model, o, z)
    t = np.linspace(0.3, 7.7, 9)
    h = 1e-5
    x, xd, xdd = exc.evaluate(t)
    xp, xdp, _ = exc.evaluate(t + h)
    xm, xdm, _ = exc.evaluate(t - h)
    np.testing.assert_allclose((xp - xm) / (2 * h), xd, atol=1e-8)
    np.testing.assert_allclose((xdp - xdm) / (2 * h), xdd, atol=1e-8)
    x0, xd0, xdd0 = exc.evaluate(np.array([0.0, o.period]))
    np.testing.assert_allclose(xd0, 0.0, atol=1e-14)
    np.testing.assert_allclose(xdd0, 0.0, atol=1e-13)
    np.testing.assert_allclose(x0[1], x0[0], atol=1e-12)
    np.testing.assert_allclose(exc.x_start, x0[0])
    # The series of the module notes, term by term.
    w, k, tt = 2 * math.pi / o.period, 4, 1.234
    ref = exc.x0[k] + sum(exc.a[k, l] / (w * (l + 1)) * math.sin(w * (l + 1) * tt)
                          - exc.b[k, l] / (w * (l + 1)) * math.cos(w * (l + 1) * tt) for l in range(4))
    assert exc.evaluate(np.array([tt]))[0][0, k] == pytest.approx(ref, abs=1e-14)


def test_stacked_regressor_is_the_actuator_forces_of_each_column():
    model = load_model(ASYMMETRIC)
    # With the exact leg keys the base parameters cover the legs' bodies: Y_b pi_b is the exact model's.
    dynamics = "exact_inverse_dynamics" if model.legs.exact is not None else "inverse_dynamics"
    fs = build_named(model, "base_regressor", "actuator_forces", dynamics)
    base = base_parameters(model)
    rng = np.random.default_rng(1)
    x = np.array(model.home) + 0.05 * rng.standard_normal((3, 6))
    xd, xdd = rng.standard_normal((3, 6)), rng.standard_normal((3, 6))
    w = excite.stacked_regressor(model, x, xd, xdd)
    assert w.shape == (18, base.size)
    for j in range(3):
        yb = np.array(fs["base_regressor"](x[j], xd[j], xdd[j]))
        cols = np.column_stack([np.array(fs["actuator_forces"](x[j], yb[:, c])).ravel() for c in range(base.size)])
        np.testing.assert_allclose(w[6 * j:6 * j + 6], cols, rtol=1e-10, atol=1e-10)
        tau = np.array(fs["actuator_forces"](x[j], fs[dynamics](x[j], xd[j], xdd[j]))).ravel()
        np.testing.assert_allclose(w[6 * j:6 * j + 6] @ base.values, tau, rtol=1e-8, atol=1e-8)
    scaled = w / np.linalg.norm(w, axis=0)
    s = np.linalg.svd(scaled, compute_uv=False)
    assert condition_number(model, x, xd, xdd) == pytest.approx(s[0] / s[-1], rel=1e-12)
    s = np.linalg.svd(w, compute_uv=False)
    assert condition_number(model, x, xd, xdd, scaled=False) == pytest.approx(s[0] / s[-1], rel=1e-12)


@pytest.mark.parametrize("which", ["shipped", "asymmetric"])
def test_result_respects_every_limit_and_beats_the_start(which, request):
    exc = request.getfixturevalue(which)
    _assert_within_limits(exc)
    assert exc.a.shape == exc.b.shape == (6, FAST.harmonics) and exc.x0.shape == (6,)
    assert exc.condition < exc.condition_start / 5, (exc.condition, exc.condition_start)
    assert exc.condition_unscaled < exc.condition_unscaled_start
    # The reported number is numpy's SVD on 10x the optimisation's samples; denser agrees.
    t = np.arange(excite.DENSE_FACTOR * FAST.samples) * (FAST.period / (excite.DENSE_FACTOR * FAST.samples))
    assert condition_number(exc.model, *exc.evaluate(t)) == pytest.approx(exc.condition, rel=1e-9)
    t = np.linspace(0, FAST.period, 2000, endpoint=False)
    assert condition_number(exc.model, *exc.evaluate(t)) < exc.condition_start / 5


def test_joint_rows_are_the_kinematics_of_x(shipped):
    t = shipped.times()
    assert len(t) == 1001 and t[-1] == pytest.approx(10.0)
    q, qd, qdd = shipped.joint(t)
    x, xd, _ = shipped.evaluate(t)
    geom = shipped.model.geometry
    for k in (0, 250, 777):
        np.testing.assert_allclose(q[k, :3], pose.leg_lengths(geom, x[k, :3]), atol=1e-12)
        np.testing.assert_allclose(qd[k, :3], pose.jac_p_inv(geom, x[k, :3]) @ xd[k, :3], atol=1e-12)
    h, some = 1e-5, t[::37]
    qp, qdp, _ = shipped.joint(some + h)
    qm, qdm, _ = shipped.joint(some - h)
    np.testing.assert_allclose((qp - qm) / (2 * h), qd[::37], atol=1e-8)
    np.testing.assert_allclose((qdp - qdm) / (2 * h), qdd[::37], atol=1e-7)


def test_cli_writes_a_trajectory_that_cldk_accepts(shipped, tmp_path):
    out = tmp_path / "excite.csv"
    proc = _run(["excite", *FAST_FLAGS, "--periods", "2", "--out", str(out)])
    assert proc.returncode == EXIT_OK, proc.stderr
    assert "Traceback" not in proc.stderr and _lines(proc.stderr) == []
    summary = proc.stdout
    assert str(out) in summary and "condition number" in summary and "n_b 43" in summary and "12 samples" in summary
    names, data = read_numeric_csv(out)
    assert names == HEADER
    assert len(data) == 2001 and data[0, 0] == 0.0 and data[-1, 0] == pytest.approx(20.0)
    steps = np.diff(data[:, 0])
    np.testing.assert_allclose(steps, 0.01, rtol=1e-9)
    full_names, full = read_numeric_csv(excite.full_path(out))
    assert full_names == excite.FULL_HEADER and full_names[:13] == HEADER
    assert full_names[13:] == ([f"qdd{i}" for i in range(1, 7)] + [f"x{i}" for i in range(1, 7)]
                               + [f"xd{i}" for i in range(1, 7)] + [f"xdd{i}" for i in range(1, 7)])
    np.testing.assert_array_equal(full[:, :13], data)
    meta = json.loads(out.with_name("excite.meta.json").read_text())
    assert meta["command"][:2] == ["tricept", "excite"] and meta["model"] == "tricept"
    ex = meta["excite"]
    assert ex["options"] == {**vars(FAST), "periods": 2}
    assert ex["condition"]["scaled"] < ex["condition"]["scaled_start"]
    assert {"unscaled", "unscaled_start"} <= set(ex["condition"])
    # Deterministic for a seed: the command in another process gives the fixture's coefficients.
    np.testing.assert_array_equal(np.array(ex["fourier"]["a"]), shipped.a)
    np.testing.assert_array_equal(np.array(ex["fourier"]["b"]), shipped.b)
    np.testing.assert_array_equal(np.array(ex["fourier"]["x0"]), shipped.x0)
    assert ex["condition"]["scaled"] == shipped.condition
    np.testing.assert_allclose(data[:1001, 1:], data[1000:, 1:], atol=1e-12)  # two identical periods
    # At rest at the start, and the 13 columns are cldk's: it runs and tracks x.
    np.testing.assert_allclose(data[0, 7:], 0.0, atol=1e-12)
    x0 = ",".join(repr(v) for v in ex["x_start"])
    np.testing.assert_allclose(full[0, 19:25], ex["x_start"], atol=1e-15)
    est = tmp_path / "x.csv"
    proc = _run(["cldk", "--trajectory", str(out), "--variant", "inverse", "--out", str(est), f"--x0={x0}"])
    assert proc.returncode == EXIT_OK, proc.stderr
    _, xs = read_numeric_csv(est)
    assert len(xs) == len(data)
    np.testing.assert_allclose(xs[:, 1:7], full[:, 19:25], atol=2e-3)


@pytest.mark.parametrize("flags, start", [
    (["--harmonics", "1"], "harmonics = 1 (--harmonics): must be an integer from 2 to 20"),
    (["--period", "-1"], "period = -1.0 (--period): must be a finite number of seconds above 0"),
    (["--dt", "0.03"], "dt = 0.03 (--dt): must divide the period 10 s into a whole number of steps"),
    (["--dt", "20"], "dt = 20.0 (--dt): must be below the period 10 s"),
    (["--periods", "0"], "periods = 0 (--periods): must be an integer of at least 1"),
    (["--max-leg-rate", "0"], "max_leg_rate = 0.0 (--max-leg-rate): must be a finite number above 0"),
    (["--max-joint-rate", "nan"], "max_joint_rate = nan (--max-joint-rate): must be a finite number above 0"),
    (["--samples", "8"], "samples = 8 (--samples): must be an integer from 10 to 1000"),
    (["--seed", "-3"], "seed = -3 (--seed): must be an integer from 0 to 2^63 - 1"),
    (["--margin-length", "0.26"], "margin_length (--margin-length) = 0.26: leaves nothing of limits.radial_length"),
    (["--harmonics", "two"], "tricept excite: error: argument --harmonics: invalid int value: 'two'"),
])
def test_bad_options_exit_2_with_one_line(flags, start, tmp_path, capsys):
    from tricept.cli import main

    out = tmp_path / "t.csv"
    try:
        rc = main(["excite", "--out", str(out), *flags])
    except SystemExit as exc:  # argparse's own errors
        rc = exc.code
    err = _lines(capsys.readouterr().err)
    assert rc == EXIT_BAD_INPUT and len(err) == 1, err
    assert start in err[0] and err[0].startswith("tricept excite: error: "), err[0]
    assert not out.exists() and not excite.full_path(out).exists()


def test_bad_options_in_python_name_the_option():
    with pytest.raises(InputError, match=r"harmonics = 0 \(--harmonics\)"):
        optimise(load_model(None), ExciteOptions(harmonics=0))
    with pytest.raises(InputError) as info:
        excite.check_options(ExciteOptions(dt=0.0, margin_angle=-1.0, samples=10, harmonics=5))
    assert [p.split(" (")[0] for p in info.value.problems] == ["dt = 0.0", "samples = 10", "margin_angle = -1.0"]


def test_a_trajectory_that_breaks_a_limit_is_refused_not_written(shipped, tmp_path):
    wild = replace(shipped, a=3.0 * shipped.a, b=3.0 * shipped.b)
    out = tmp_path / "wild.csv"
    with pytest.raises(RunError) as info:
        write_trajectory(wild, out)
    assert any("breaks" in p for p in str(info.value).splitlines())
    assert not out.exists() and not excite.full_path(out).exists()


def test_the_start_depends_on_the_seed_only():
    model = load_model(None)
    centre = excite._centre(model, FAST)
    bounds = excite._bounds(model, FAST, centre)
    z0 = excite._start(model, FAST, centre, bounds)
    np.testing.assert_array_equal(z0, excite._start(model, FAST, centre, bounds))
    assert not np.array_equal(z0, excite._start(model, replace(FAST, seed=1), centre, bounds))
    np.testing.assert_array_equal(z0[:6], model.home)


def test_a_home_on_the_wrist_singular_set_moves_the_centre(tmp_path):
    """A home with the wrist straight (sin q5 = 0): the start is centred where |sin q5| = 0.4
    instead, and meets every constraint."""
    text = (ROOT / "tricept/models/tricept.toml").read_text()
    lines = [line if not line.startswith("home =") else "home = [0.0, 0.0, 0.85, 0.0, 0.0, 0.0]"
             for line in text.splitlines()]
    path = tmp_path / "singular_home.toml"
    path.write_text("\n".join(lines) + "\n")
    model = load_model(path)
    assert model.home[4] == 0.0
    centre = excite._centre(model, FAST)
    assert centre[4] == pytest.approx(math.asin(excite.START_SIN_Q5))
    np.testing.assert_array_equal(np.delete(centre, 4), np.delete(np.array(model.home), 4))
    bounds = excite._bounds(model, FAST, centre)
    start = excite._excitation(model, FAST, excite._start(model, FAST, centre, bounds))
    _assert_within_limits(start)
    assert np.ptp(start.evaluate(start.times())[0], axis=0).min() > 0  # every coordinate moves
