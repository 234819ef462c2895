"""``simulation.plant = "mujoco"``: the C controller (through the harness library) in the loop with
MuJoCo's closed chain (tricept.mujoco.plant; docs/mujoco.md, "The MuJoCo plant").

Tolerances: MuJoCo's contact is made the scenario's spring-damper exactly (plane_contact: the
force law holds to machine precision, up to an added mass of about 2 g on the penetration's
acceleration), so the push task's steady force is the springs-in-series value to the same 1 %
as our own plants. In free motion the plants differ only by MuJoCo's constraint softness: its
accelerations err by up to SOFT_TOL = 1e-4 relative (tests/mujoco/test_mjcf.py; measured 1.3e-5),
of accelerations of the order of gravity's, and the inner motion loop turns an acceleration error
da into a position error da / kp: 1e-4 * 9.81 / 2500 = 3.9e-7 m (orientation: the loop's
stiffness on the angle is kp_orientation / 2, so 7.8e-7 rad).
"""

from __future__ import annotations

import importlib.util
from dataclasses import replace

import numpy as np
import pytest

from tests.conftest import harness_of, push_forces
from tricept.cli import main
from tricept.errors import EXIT_BAD_INPUT, EXIT_OK, InputError
from tricept.io.csvio import read_numeric_csv
from tricept.io.scenario import SHIPPED_SCENARIOS, Disturbance, load_scenario
from tricept.native.harness_lib import HarnessError
from tricept.native.sim_run import run_simulation


def _mujoco_ok() -> bool:
    if importlib.util.find_spec("mujoco") is None:
        return False
    import mujoco

    from tricept.mujoco.mjcf import MIN_MUJOCO, mujoco_version

    return mujoco_version(mujoco.__version__) >= MIN_MUJOCO


needs_mujoco = pytest.mark.skipif(not _mujoco_ok(), reason="MuJoCo >= 3.7 is not installed (pip install mujoco): "
                                                           "the MuJoCo plant's tests need it")
SOFT_TOL = 1e-4  # relative acceleration error of MuJoCo's soft connect constraints (test_mjcf.py)


def _scenario_file(tmp_path, name: str = "push", plant: str = "mujoco", duration: float | None = None):
    """A shipped scenario's text with ``simulation.plant`` (and the duration) replaced."""
    text = (SHIPPED_SCENARIOS / f"{name}.toml").read_text()
    assert 'plant = "approximate"' in text and "duration = 3.0" in text
    text = text.replace('plant = "approximate"', f'plant = "{plant}"')
    if duration is not None:
        text = text.replace("duration = 3.0", f"duration = {duration}")
    path = tmp_path / f"{name}_{plant}.toml"
    path.write_text(text)
    return path


def _columns(columns, rows) -> dict:
    return {n: rows[:, i] for i, n in enumerate(columns)}


def _angle(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Rotation angle between unit quaternions, rows (from the vector part of q1^-1 q2: accurate
    for small angles, where arccos of the dot product is not)."""
    w1, v1, w2, v2 = q1[:, 0], q1[:, 1:], q2[:, 0], q2[:, 1:]
    vec = w1[:, None] * v2 - w2[:, None] * v1 - np.cross(v1, v2)
    return 2 * np.arcsin(np.minimum(np.linalg.norm(vec, axis=1), 1.0))


def test_without_mujoco_the_scenario_is_refused_naming_the_install(tmp_path, monkeypatch, capsys):
    """Runs without MuJoCo too: find_spec is what the scenario loader asks."""
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "mujoco" else real(name, *a))
    path, out = _scenario_file(tmp_path), tmp_path / "r.csv"
    assert main(["simulate", str(path), "--out", str(out)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "simulation.plant" in err[0] and "'mujoco'" in err[0] and "pip install mujoco" in err[0], err
    assert not out.exists()


def test_an_oscillation_is_refused_on_the_mujoco_plant(shipped_model, tmp_path, monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: object() if name == "mujoco" else real(name, *a))
    path = _scenario_file(tmp_path)
    path.write_text(path.read_text().replace("move_time = 1.5", "move_time = 1.5\n\n[target.oscillation]\n"
                                             "position = [0.0, 0.0, 0.01]\nfrequency = 1.0"))
    with pytest.raises(InputError, match=r"target\.oscillation: not supported with simulation\.plant = \"mujoco\""):
        load_scenario(path, shipped_model)


@needs_mujoco
def test_plane_contact_is_the_scenarios_spring_damper(shipped_model):
    """At states in contact (random rates and tau), MuJoCo's normal force is
    ``k delta + b delta' + m_add delta''`` (plane_contact's derivation) to machine precision, and
    the added mass is a few grams."""
    import mujoco

    from tricept.model import pose
    from tricept.mujoco.mjcf import StateMap, mjcf_xml
    from tricept.mujoco.plant import plane_contact

    sc = load_scenario("push", shipped_model)
    mj_model = mujoco.MjModel.from_xml_string(mjcf_xml(shipped_model, sc.planes))
    data, smap = mujoco.MjData(mj_model), StateMap(shipped_model, mj_model)
    (contact,) = plane_contact(mj_model, sc.planes)
    assert contact.added_mass < 0.01
    plane, n = sc.planes[0], np.array(sc.planes[0].normal)
    p_e0, r_e0 = pose.tool_pose(shipped_model.geometry, shipped_model.home)
    rng = np.random.default_rng(3)
    checked = 0
    for depth in (1e-4, 2e-3, 1e-2):
        x = pose.pose_ik(shipped_model.geometry, p_e0 - (np.dot(p_e0 - np.array(plane.point), n) + depth) * n, r_e0)
        for _ in range(4):
            data.qpos[:], data.qvel[:] = smap(x, rng.uniform(-0.2, 0.2, 6))
            data.ctrl[:] = np.r_[rng.uniform(-300, 300, 3), rng.uniform(-5, 5, 3)]
            mujoco.mj_forward(mj_model, data)
            i = data.nefc - 1
            assert data.ncon == 1 and data.efc_type[i] == mujoco.mjtConstraint.mjCNSTR_CONTACT_FRICTIONLESS
            spring = plane.stiffness * -data.efc_pos[i] + plane.damping * -data.efc_vel[i]
            accel = float(data.efc_J[i * mj_model.nv:(i + 1) * mj_model.nv] @ data.qacc)  # of the distance
            law = spring - contact.added_mass * accel
            if law > 0:
                assert abs(data.efc_force[i] - law) <= 1e-12 * law, (data.efc_force[i], law)
                checked += 1
            else:  # unilateral, as th_contact_wrench
                assert data.efc_force[i] == 0.0
    assert checked >= 8


@needs_mujoco
def test_push_settles_at_the_springs_in_series_force(shipped_model):
    from tricept.mujoco.plant import run_mujoco_simulation

    h = harness_of(shipped_model)
    sc = replace(load_scenario("push", shipped_model), plant="mujoco")
    columns, rows = run_mujoco_simulation(h, shipped_model, sc)
    measured, expected = push_forces(_columns(columns, rows), sc)
    exact = push_forces(_columns(*run_simulation(h, replace(sc, plant="exact"))), sc)[0]
    print(f"push on MuJoCo: {measured:.6f} N, expected {expected:.6f} N ({(measured - expected) / expected:+.3%}); "
          f"exact plant {exact:.6f} N")
    assert abs(measured - expected) <= 0.01 * expected
    # The contact law is exact at rest: what is left is the plants' softness (SOFT_TOL).
    assert abs(measured - exact) <= SOFT_TOL * expected


@needs_mujoco
def test_free_motion_tracks_the_exact_plant(shipped_model):
    from tricept.mujoco.plant import run_mujoco_simulation

    h = harness_of(shipped_model)
    sc = replace(load_scenario("free", shipped_model), plant="mujoco", duration=2.0)
    columns, rows = run_mujoco_simulation(h, shipped_model, sc)
    _, own = run_simulation(h, replace(sc, plant="exact"))
    g = float(np.linalg.norm(shipped_model.gravity))
    pos_tol = SOFT_TOL * g / min(sc.gains["kp_position"])
    ang_tol = SOFT_TOL * g / (0.5 * min(sc.gains["kp_orientation"]))
    dp = np.linalg.norm(rows[:, 1:4] - own[:, 1:4], axis=1).max()
    da = _angle(rows[:, 4:8], own[:, 4:8]).max()
    travel = np.linalg.norm(own[:, 1:4] - own[0, 1:4], axis=1).max()
    print(f"free motion, {travel:.3f} m: tool position {dp:.3g} m (bound {pos_tol:.2g}), "
          f"orientation {da:.3g} rad (bound {ang_tol:.2g})")
    assert travel > 0.05 and dp <= pos_tol and da <= ang_tol
    assert np.max(np.abs(rows[:, 8:11])) <= 1e-6  # no contact: h is the tool body's 1e-9 kg


@needs_mujoco
def test_the_cli_writes_the_same_columns_as_the_other_plants(shipped_model, tmp_path, capsys):
    """Same header as the exact plant's, and the first row (same initial state) agrees in every
    column: each means the same."""
    outs = {}
    for plant in ("mujoco", "exact"):
        outs[plant] = tmp_path / f"{plant}.csv"
        assert main(["simulate", str(_scenario_file(tmp_path, plant=plant, duration=0.05)),
                     "--out", str(outs[plant])]) == EXIT_OK
    assert "contact force peak" in capsys.readouterr().out
    (cols_mj, rows_mj), (cols_own, rows_own) = (read_numeric_csv(outs[p]) for p in ("mujoco", "exact"))
    assert cols_mj == cols_own == harness_of(shipped_model).sim_columns()
    assert rows_mj.shape == rows_own.shape == (51, len(cols_own))
    assert np.max(np.abs(rows_mj[0] - rows_own[0])) <= 1e-7, np.abs(rows_mj[0] - rows_own[0]).max()
    assert np.max(np.abs(rows_mj[:, 1:8] - rows_own[:, 1:8])) <= 1e-7


@needs_mujoco
def test_runs_are_deterministic_with_noise_delay_payload_and_a_disturbance(shipped_model):
    from tricept.mujoco.plant import run_mujoco_simulation

    h = harness_of(shipped_model)
    sc = replace(load_scenario("push", shipped_model), plant="mujoco", duration=1.5, payload_scale=1.2,
                 delay_cycles=2, noise_leg_length=1e-6, noise_force=0.2, noise_moment=0.02, noise_seed=5,
                 disturbances=(Disturbance(0.3, 0.5, (5.0, -3.0, 2.0), (0.2, 0.1, -0.1)),))
    first, second = (run_mujoco_simulation(h, shipped_model, sc)[1] for _ in range(2))
    assert np.array_equal(first, second)
    assert np.all(np.isfinite(first)) and np.max(np.abs(first[:, 8:11])) > 10  # it touched the plane


@needs_mujoco
def test_a_disturbance_is_felt_and_measured_as_on_the_exact_plant(shipped_model):
    """The disturbance is added to the measured h and felt as minus it at the tool point."""
    from tricept.mujoco.plant import run_mujoco_simulation

    h = harness_of(shipped_model)
    sc = replace(load_scenario("free", shipped_model), plant="mujoco", duration=0.8,
                 disturbances=(Disturbance(0.2, 0.6, (20.0, -10.0, 30.0), (1.0, -2.0, 0.5)),))
    columns, rows = run_mujoco_simulation(h, shipped_model, sc)
    _, own = run_simulation(h, replace(sc, plant="exact"))
    assert np.max(np.abs(rows[:, 8:14] - own[:, 8:14])) <= 1e-6
    # Both step the wrench on their own time grid (MuJoCo per 0.5 ms step, RK4 at its stages).
    assert np.linalg.norm(rows[:, 1:4] - own[:, 1:4], axis=1).max() <= 5e-6


@needs_mujoco
def test_a_failure_names_the_time_as_on_the_exact_plant(shipped_model):
    """A push far beyond what the robot can hold drives r below its limit: MuJoCo's joint limit
    is reached in the cycle where the exact plant's controller refuses the state."""
    from tricept.mujoco.plant import run_mujoco_simulation

    h = harness_of(shipped_model)
    sc = replace(load_scenario("free", shipped_model), plant="mujoco", duration=1.0,
                 disturbances=(Disturbance(0.1, 1.0, (0.0, 0.0, 3000.0), (0.0, 0.0, 0.0)),))
    with pytest.raises(HarnessError) as mj:
        run_mujoco_simulation(h, shipped_model, sc)
    with pytest.raises(HarnessError) as own:
        run_simulation(h, replace(sc, plant="exact"))
    when = str(own.value).split(":")[0]
    assert str(mj.value).startswith(when) and "simulation failed at t = " in when, (str(mj.value), str(own.value))
    assert mj.value.status == own.value.status and "joint r = " in str(mj.value)
