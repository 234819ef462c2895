"""``tricept workspace`` (tricept/analysis/workspace.py, harness/src/workspace.c): the batched C
evaluation against an independent numpy one (tricept.model.pose) and CasADi's J_e, on random poses
inside and outside the limits of several models; the limit flags against limit_problems; the
direct-kinematics counts against tricept.native.dk.solve; the command end to end and its bad arguments."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from tests.conftest import ASYMMETRIC, ODD_LIMITS, ROOT, WIDE_STROKE, harness_of
from tricept.analysis import workspace as ws
from tricept.codegen.table import build_function, function_spec
from tricept.model import leg_limit_problems, limit_problems, load_model
from tricept.model.pose import jac_p_inv, leg_lengths, platform_rotation, rcond, tool_pose
from tricept.native.dk import solve
from tricept.native.harness_lib import HarnessError

MODELS = {"shipped": None, "asymmetric": ASYMMETRIC, "wide_stroke": WIDE_STROKE}


def _random_poses(model, n: int, seed: int = 1) -> np.ndarray:
    """Poses about home: a third small steps (mostly within the limits), the rest larger ones
    (often outside: legs, r and wrist)."""
    rng = np.random.default_rng(seed)
    home = np.array(model.home, float)
    (rlo, rhi), wl = model.limits.radial_length, model.limits.wrist
    span = np.array([1.0, 1.0, rhi - rlo, *(h - lo for lo, h in wl)])
    scale = np.where(np.arange(n) % 3 == 0, 0.1, 1.2)[:, None]
    return home + scale * span * (rng.random((n, 6)) - 0.5)


@pytest.fixture(scope="module", params=list(MODELS), ids=list(MODELS))
def case(request):
    model = load_model(MODELS[request.param])
    return model, ws.Evaluator(harness_of(model))


def test_batched_c_matches_numpy_and_casadi(case):
    model, ev = case
    x = _random_poses(model, 150)
    out = ev.eval(x)
    assert out.shape == (len(x), len(ws.COLUMNS)) and np.isfinite(out).all()
    jac_e = build_function(model, function_spec("jac_e")).map(len(x))(x.T)
    jac_e = np.array(jac_e).reshape(6, 6, len(x), order="F").transpose(2, 0, 1)
    c = ws.COL
    g = model.geometry
    for k, xk in enumerate(x):
        o = out[k]
        np.testing.assert_allclose(o[c["q1"]:c["q3"] + 1], leg_lengths(g, xk[:3]), rtol=0, atol=1e-12)
        jp = jac_p_inv(g, xk[:3])
        assert o[c["det_jp_inv"]] == pytest.approx(np.linalg.det(jp), rel=1e-9, abs=1e-12)
        assert o[c["rcond_jp"]] == pytest.approx(rcond(jp), rel=1e-9, abs=1e-14)
        p_e, r_e = tool_pose(g, xk)
        np.testing.assert_allclose(o[c["pex"]:c["pez"] + 1], p_e, rtol=0, atol=1e-12)
        o_w = platform_rotation(xk[:3])[:, 2] * (xk[2] + g.wrist_offset)
        np.testing.assert_allclose(o[c["owx"]:c["owz"] + 1], o_w, rtol=0, atol=1e-12)
        je = jac_e[k]
        assert o[c["det_je"]] == pytest.approx(np.linalg.det(je), rel=1e-9, abs=1e-12)
        assert o[c["w_e"]] == pytest.approx(abs(np.linalg.det(je)), rel=1e-9, abs=1e-12)
        # J_e made dimensionless by L = |r + d_w| at home (the controller's rcond_je; w_v of its rows)
        ell = abs(model.home[2] + g.wrist_offset)
        js = np.diag([1 / ell] * 3 + [1] * 3) @ je @ np.diag([1, 1, ell, 1, 1, 1])
        assert o[c["rcond_je"]] == pytest.approx(rcond(js), rel=1e-9, abs=1e-14)
        jv = js[:3]
        assert o[c["w_v"]] == pytest.approx(math.sqrt(max(np.linalg.det(jv @ jv.T), 0.0)), rel=1e-9, abs=1e-12)
    jp_c, je_c = ev.jacobians(x[:10])
    for k in range(10):
        np.testing.assert_allclose(jp_c[k], jac_p_inv(g, x[k, :3]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(je_c[k], jac_e[k], rtol=0, atol=1e-12)


def test_limit_flags_match_limit_problems(case):
    model, ev = case
    x = _random_poses(model, 600, seed=2)
    out = ev.eval(x)
    flags = out[:, ws.COL["flags"]].astype(int)
    inside = ws.within(out)
    assert inside.any() and (~inside).any()
    lo, hi = model.limits.leg_length
    rlo, rhi = model.limits.radial_length
    for k, xk in enumerate(x):
        problems = limit_problems(model, xk)
        assert inside[k] == (not problems), (xk, problems, flags[k])
        assert bool(flags[k] & ws.RADIAL_OUT) == any("radial_length" in p for p in problems)
        # limit_problems judges the legs only once r is within its limits (one mistake, one line);
        # the flag is set on the legs' own lengths whatever r is.
        assert bool(flags[k] & ws.LEG_OUT) == bool(leg_limit_problems(model.geometry, model.limits, xk))
        assert bool(flags[k] & ws.WRIST_OUT) == any("limits.wrist" in p for p in problems)
        q = leg_lengths(model.geometry, xk[:3])
        margin = min(np.min(q - lo), np.min(hi - q), xk[2] - rlo, rhi - xk[2])
        assert out[k, ws.COL["margin"]] == pytest.approx(margin, abs=1e-12)
    assert not (flags & ws.UNDEFINED).any()


def test_errors_and_the_wrist_singular_set(case):
    model, ev = case
    x = np.array([model.home, model.home], float)
    x[1, 4] = 0.0  # sin q5 = 0
    out = ev.eval(x)
    assert out[1, ws.COL["rcond_je"]] == 0 and out[1, ws.COL["w_e"]] < 1e-14
    x[0, 2] = math.nan
    with pytest.raises(HarnessError, match="TH_E_NONFINITE"):
        ev.eval(x)
    lo, hi = model.limits.wrist[1]
    assert all(lo <= v <= hi and abs(math.sin(v)) < 1e-12 for v in ws.wrist_singular_q5(model))


def test_wrist_singular_values():
    assert ws.wrist_singular_q5(load_model(None)) == [0.0]
    lo, hi = load_model(ODD_LIMITS).limits.wrist[1]
    assert ws.wrist_singular_q5(load_model(ODD_LIMITS)) == [k * math.pi for k in range(-3, 4) if lo <= k * math.pi <= hi]


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """The command in this process, on the session's harness for the model (the same library
    load_harness would build; this saves deriving the model once more)."""
    import contextlib
    import io

    import tricept.native.harness_lib
    from tricept import cli

    out = tmp_path_factory.mktemp("workspace")
    shared = harness_of(load_model(ASYMMETRIC))

    def load(model, progress=lambda m: None):
        assert model.sha256 == shared.model.sha256
        return shared

    stdout, stderr = io.StringIO(), io.StringIO()
    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        mp.setattr(tricept.native.harness_lib, "load_harness", load)
        code = cli.main(["workspace", "--model", str(ASYMMETRIC), "--out", str(out), "--quick"])
    assert code == 0, stderr.getvalue()
    return out, subprocess.CompletedProcess([], code, stdout.getvalue(), stderr.getvalue())


def _read(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], float)


def test_cli_end_to_end(quick_run):
    out, proc = quick_run
    summary = json.loads((out / "workspace.json").read_text())
    model = load_model(ASYMMETRIC)
    assert summary["model"]["sha256"] == model.sha256
    for name in summary["files"]:
        assert (out / name).is_file(), name
    pngs = [n for n in summary["files"] if n.endswith(".png")]
    csvs = [n for n in summary["files"] if n.endswith(".csv")]
    assert len(pngs) >= 6 and len(csvs) >= 7
    for name in pngs:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for name in csvs:
        header, rows = _read(out / name)
        assert header and all(header) and rows.shape[1] == len(header) and len(rows) > 0, name
        meta = json.loads((out / name.replace(".csv", ".meta.json")).read_text())
        assert meta["model_sha256"] == model.sha256 and meta["options"]["resolution"] == ws.QUICK.resolution
    header, grid = _read(out / "workspace_grid.csv")
    assert len(grid) == ws.QUICK.resolution ** 3
    col = {h: i for i, h in enumerate(header)}
    inside = grid[:, col["x_p_within"]] == 1
    assert summary["grid"]["x_p_within_legs_and_r"] == int(inside.sum()) > 0
    assert summary["sweep"]["poses"] == int(inside.sum()) * ws.QUICK.wrist_resolution ** 2
    assert summary["sweep"]["within_limits"] == int(grid[:, col["wrist_within"]].sum())
    assert summary["sweep"]["poses_per_s"] > 0 and summary["sweep"]["undefined"] == 0
    for k in np.flatnonzero(inside)[:20]:
        assert not [p for p in limit_problems(model, [*grid[k, :3], *model.home[3:]])]
    header, sl = _read(out / "workspace_slice_q4_q5.csv")
    assert header[:6] == list(ws.X_COLUMNS) and header[6:] == list(ws.COLUMNS)
    assert len(sl) == ws.QUICK.map_resolution ** 2
    assert summary["rcond_jp"]["min"] > 0 and summary["tool_point"]["voxels"]["volume_m3"] > 0
    assert "poses" in proc.stdout


def test_dk_counts_against_solve(quick_run):
    out, _ = quick_run
    model = load_model(ASYMMETRIC)
    h = harness_of(model)
    header, rows = _read(out / "workspace_dk.csv")
    col = {n: i for i, n in enumerate(header)}
    assert len(rows) == ws.QUICK.dk_resolution ** 3
    for k in (0, len(rows) // 2, len(rows) - 1, len(rows) // 3):
        q = rows[k, col["q1"]:col["q3"] + 1]
        np.testing.assert_allclose(q, leg_lengths(model.geometry, rows[k, :3]), atol=1e-12)
        res = solve(h, q)
        assert rows[k, col["n_real"]] == len(res.solutions)
        assert rows[k, col["n_within"]] == len(res.within_limits)


def test_bench_figure_is_positive():
    result = ws.bench_throughput(load_model(None), repeats=3, poses_per_repeat=20_000)
    assert result["poses_per_s_median"] > 0 and result["poses_per_s_min"] <= result["poses_per_s_max"]


@pytest.mark.parametrize("args, words", [
    (["--resolution", "1"], ["--resolution 1", "between 3 and 201"]),
    (["--dk-resolution", "100"], ["--dk-resolution 100", "between 2 and 41"]),
    (["--wrist-resolution", "0"], ["--wrist-resolution 0", "between 2 and 181"]),
    (["--map-resolution", "2"], ["--map-resolution 2", "between 5 and 801"]),
    (["--resolution", "many"], ["--resolution", "invalid int value"]),
], ids=["resolution", "dk", "wrist", "map", "not-an-int"])
def test_bad_arguments(tmp_path, args, words):
    proc = subprocess.run([sys.executable, "-m", "tricept.cli", "workspace", "--out", str(tmp_path / "o"), *args],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2, proc.stderr
    for w in words:
        assert w in proc.stderr
    assert not (tmp_path / "o").exists()


def test_bad_out_and_model(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    proc = subprocess.run([sys.executable, "-m", "tricept.cli", "workspace", "--out", str(f), "--quick"],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2 and "--out" in proc.stderr
    proc = subprocess.run([sys.executable, "-m", "tricept.cli", "workspace", "--out", str(tmp_path / "o"), "--model",
                           str(tmp_path / "missing.toml")], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2 and "missing.toml" in proc.stderr
    with pytest.raises(ws.InputError, match="--resolution 200 with --wrist-resolution 181"):
        ws.check_options(ws.WorkspaceOptions(resolution=200, wrist_resolution=181))
