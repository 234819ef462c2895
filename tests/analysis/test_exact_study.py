"""``tricept exact-study`` (tricept/analysis/exact_study.py): a small run of every part, its structure and
a few physical facts. The closed-loop runs are the full shipped scenarios (about 0.1 s each)."""

from __future__ import annotations

import json

import pytest

from tests.conftest import WIDE_STROKE
from tricept.analysis.exact_study import CONTROLLERS, PERCENTILES, ROBUSTNESS, run_exact_study
from tricept.cli import main
from tricept.model import EXACT_LEG_KEYS


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("exact_study")
    return out, run_exact_study(None, out, n_states=50, progress=lambda m: None, grid=11)


def test_structure_and_files(study):
    out, result = study
    assert json.loads((out / "exact_study.json").read_text()) == result
    for name in result["files"]:
        assert (out / name).stat().st_size > 0, name
    pngs = [f for f in result["files"] if f.endswith(".png")]
    assert len(pngs) == 7 and sorted(p.name for p in out.glob("*.png")) == sorted(pngs)
    assert result["states"]["n_states"] == 50
    for stats in result["states"]["relative"].values():
        assert set(stats) == set(PERCENTILES)
        assert stats["median"] <= stats["p90"] <= stats["p99"] <= stats["max"]
    assert len(result["maps"]["g_map"]) == 11 and len(result["maps"]["g_map"][0]) == 11
    assert result["maps"]["cells"]["ok"] > 0 and result["maps"]["cells"]["outside leg limits"] > 0
    for case, _ in ROBUSTNESS:
        for ctl in CONTROLLERS:
            assert "failed" in result["robustness"][case][ctl]


def test_wrist_rows_unchanged_x_p_rows_changed(study):
    rel = study[1]["states"]["relative"]
    for q in ("B", "g", "gamma"):
        assert rel[f"{q} wrist rows"]["max"] < 1e-13, q
        assert rel[f"{q} x_p rows"]["median"] > 1e-3, q  # the legs' inertia is not negligible


def test_exact_controller_steady_force(study):
    push = study[1]["closed_loop"]["push"]
    assert push["prediction"]["force"] == pytest.approx(1000 * 50000 * 0.05 / 51000, rel=1e-12)
    exact = push["exact"]
    assert not exact["failed"]
    assert abs(exact["steady_force"]["relative_error"]) < 0.01
    assert exact["steady_force"]["in_contact_whole_window"]
    assert not push["approximate"]["failed"]


def test_exact_controller_tracks_free_motion_better(study):
    free = study[1]["closed_loop"]["free"]
    assert not free["approximate"]["failed"] and not free["exact"]["failed"]
    a, e = free["approximate"]["position_error_desired"], free["exact"]["position_error_desired"]
    assert e["after_move_rms"] < a["after_move_rms"]


def test_cli_refuses_a_model_without_exact_keys(tmp_path, capsys):
    out = tmp_path / "study"
    assert main(["exact-study", "--model", str(WIDE_STROKE), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert all(k in err for k in EXACT_LEG_KEYS) and str(WIDE_STROKE) in err
    assert not out.exists()


def test_a_model_the_shipped_scenarios_do_not_fit_gets_the_demo_task(tmp_path):
    """On the asymmetric model the shipped push scenario is invalid (the tool would start inside
    the plane): the study places the demo's push task instead, and the exact controller on the
    exact plant still meets the springs-in-series force along the tilted normal."""
    from tests.conftest import ASYMMETRIC

    lines = []
    result = run_exact_study(ASYMMETRIC, tmp_path, n_states=20, progress=lines.append, grid=5)
    assert any("do not fit model 'asym'" in line for line in lines), lines
    exact = result["closed_loop"]["push"]["exact"]["steady_force"]
    assert abs(exact["relative_error"]) < 0.01, exact
    approximate = result["closed_loop"]["push"]["approximate"]["steady_force"]
    assert approximate["relative_error"] != exact["relative_error"]
