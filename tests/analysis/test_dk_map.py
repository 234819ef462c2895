"""``tricept dk-map`` (tricept/analysis/dk_map.py): a small map of the shipped model, its files and the
consistency of its numbers; the vectorised kinematics against tricept.model.pose."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.conftest import ASYMMETRIC, harness_of
from tricept.analysis.dk_map import dumps, kinematics_grid, pose_distance, run_dk_map
from tricept.model import load_model
from tricept.model.pose import jac_p_inv, leg_lengths

N = 9


@pytest.fixture(scope="module")
def dk_map(tmp_path_factory):
    out = tmp_path_factory.mktemp("dk_map")
    messages = []
    harness_of(load_model(None))  # the session's harness build, shared with other tests
    result = run_dk_map(None, out, N, messages.append)
    return out, result, messages


def test_files_and_json(dk_map):
    out, result, messages = dk_map
    assert json.loads((out / "dk_map.json").read_text()) == result
    assert result["files"][-1] == "dk_map.json"
    pngs = [f for f in result["files"] if f.endswith(".png")]
    assert len(pngs) == 4 and sorted(p.name for p in out.glob("*.png")) == sorted(pngs)
    for name in result["files"]:
        assert (out / name).stat().st_size > 0, name
    model = load_model(None)
    assert result["model"]["name"] == model.name and result["model"]["sha256"] == model.sha256
    assert sum("grid points" in m for m in messages) >= 9  # progress about every 10 %


def test_counts_consistent(dk_map):
    _, result, _ = dk_map
    real = np.array(result["grid"]["n_real"])
    within = np.array(result["grid"]["n_within"])
    inside = np.array(result["grid"]["x_p_within_limits"])
    assert real.shape == within.shape == inside.shape == (N, N)
    assert len(result["slice"]["alpha"]) == len(result["slice"]["beta"]) == N
    assert np.all(0 <= within) and np.all(within <= real) and np.all(real <= 28)
    # the query pose is a solution: at least one everywhere, one within limits where x_p is
    assert np.all(real >= 1)
    assert np.all(within[inside] >= 1)
    assert np.all(within[~inside] == 0)  # all solutions share q_p: outside the leg limits, none is within
    assert sum(result["histogram_n_real"].values()) == N * N
    assert result["histogram_n_real"] == {str(k): int(np.sum(real == k)) for k in np.unique(real)}
    assert sum(result["histogram_n_within"].values()) == N * N
    assert result["max_n_real"] == real.max()
    region = result["within_region"]
    assert region["grid_points"] == inside.sum() > 0
    assert region["n_real"]["min"] == real[inside].min() and region["n_real"]["max"] == real[inside].max()
    assert region["n_within"]["min"] == within[inside].min()
    t = result["timing_us"]
    assert 0 < t["per_solve_median"] <= t["per_solve_p90"] and t["solves"] == N * N
    solver = result["solver"]
    assert solver["failures"] == [] and solver["query_not_found"] == [], solver
    assert solver["max_residual"] <= 1e-10


def test_home_on_grid(dk_map):
    _, result, _ = dk_map
    model = load_model(None)
    home = result["home"]
    assert home is not None  # odd N: the slice is centred on the home pose
    assert result["slice"]["alpha"][home["j_alpha"]] == pytest.approx(model.home[0], abs=1e-12)
    assert result["slice"]["beta"][home["i_beta"]] == pytest.approx(model.home[1], abs=1e-12)
    assert home["n_within"] >= 1
    assert result["grid"]["n_within"][home["i_beta"]][home["j_alpha"]] == home["n_within"]


def test_slice_covers_limits_region_and_singular_set(dk_map):
    _, result, _ = dk_map
    inside = np.array(result["grid"]["x_p_within_limits"])
    assert not inside[0].any() and not inside[-1].any() and not inside[:, 0].any() and not inside[:, -1].any()
    det = np.array(result["grid"]["det_J_p_inv"])
    assert det.min() < 0 < det.max()  # the singular set crosses the slice
    sweep = result["sweep"]
    assert sweep["singular_s"] and len(sweep["s"]) == len(sweep["n_real"]) == sweep["n_points"]
    near = [v for v in sweep["nearest_other"] if v is not None]
    assert min(near) < 0.05 * max(near)  # another solution comes close at the singular set


def test_kinematics_grid_matches_pose():
    rng = np.random.default_rng(5)
    for path in (None, ASYMMETRIC):
        geom = load_model(path).geometry
        x = rng.uniform(-2, 2, (20, 3))
        q, det = kinematics_grid(geom, x[:, 0], x[:, 1], x[:, 2])
        for k in range(20):
            assert np.allclose(q[k], leg_lengths(geom, x[k]), atol=1e-14, rtol=0)
            assert det[k] == pytest.approx(np.linalg.det(jac_p_inv(geom, x[k])), abs=1e-13)


def test_pose_distance_wraps_and_dumps():
    assert pose_distance((np.pi - 0.01, 0, 1), (-np.pi + 0.01, 0, 1)) == pytest.approx(0.02)
    assert pose_distance((0, 0, 1), (0, 0.1, 0.7)) == pytest.approx(0.3)
    value = {"a": [1, 2.5, None], "b": [[1, 2], [3, 4]], "c": {"d": "x [y]"}, "e": {}}
    assert json.loads(dumps(value)) == value
