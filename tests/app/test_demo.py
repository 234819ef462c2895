"""``tricept demo`` works for any valid model: its interaction task is placed from the model's
own home pose and workspace, and a demo that fails writes nothing."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from tests.conftest import ASYMMETRIC, ODD_LIMITS, ROOT, WIDE_STROKE, push_forces
from tricept import demo
from tricept.io import placement
from tricept.io.csvio import read_numeric_csv
from tricept.model import limit_problems, load_model, pose
from tricept.native.harness_lib import HarnessError


@pytest.mark.parametrize("path", [None, ASYMMETRIC, WIDE_STROKE, ODD_LIMITS],
                         ids=["shipped", "asymmetric", "wide_stroke", "odd_limits"])
def test_the_push_task_is_placed_for_the_model(path):
    model = load_model(path)
    sc = placement.push_scenario(model)
    p0, _ = pose.tool_pose(model.geometry, np.array(model.home))
    (plane,) = sc.planes
    n = np.array(plane.normal)
    gap = float(np.dot(p0 - np.array(plane.point), n))
    beyond = float(np.dot(np.array(plane.point) - np.array(sc.target_position), n))
    assert gap > 0 and beyond > 0  # the tool starts in free space, the target lies past the surface
    x_target = pose.pose_ik(model.geometry, sc.target_position, pose.quat_to_rot(sc.target_orientation))
    assert any(not limit_problems(model, b) for b in pose.wrist_branches(x_target))
    assert sc.x0 == tuple(model.home)


def test_demo_runs_on_another_geometry(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "tricept.cli", "demo", "--model", str(ASYMMETRIC), "--out", str(out)],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Model 'asym'" in proc.stdout
    for name in ("push.csv", "push.meta.json", "cldk_inverse.csv", "cldk_transpose.csv", "demo_trajectory.csv",
                 "generated_c/asym.h", "plots/push_contact_force.png"):
        assert (out / name).exists(), name
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out.")]
    # The task is the springs in series: the final normal force is K k_e d / (K + k_e).
    sc = placement.push_scenario(load_model(ASYMMETRIC))
    names, rows = read_numeric_csv(out / "push.csv")
    c = {n: rows[:, i] for i, n in enumerate(names)}
    force, expected = push_forces(c, sc)
    assert force == pytest.approx(expected, rel=1e-6)


def test_a_failed_demo_writes_nothing(tmp_path, monkeypatch):
    def fail(*args, **kwargs):
        raise HarnessError(8, "simulation failed at t = 1 s (cycle 1000): the result came out non-finite")

    monkeypatch.setattr(demo, "run_simulation", fail)
    out = tmp_path / "out"
    with pytest.raises(HarnessError):
        demo.run_demo(None, out)
    assert list(tmp_path.iterdir()) == []


def test_a_demo_refused_up_front_writes_nothing(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text((ROOT / "tricept/models/tricept.toml").read_text().replace("mass = 18.0", "mass = -1.0"))
    proc = subprocess.run([sys.executable, "-m", "tricept.cli", "demo", "--model", str(bad), "--out",
                           str(tmp_path / "out")], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2 and "bodies.sleeve.mass" in proc.stderr and "Traceback" not in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]
