"""The C harness through its Python binding: CLDK, free motion, contact, rotational compliance.
Every number here is computed by the C code; Python only prepares inputs and checks outputs."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from tests.conftest import WIDE_STROKE, harness_of
from tricept.codegen.table import build_named
from tricept.io.scenario import SHIPPED_SCENARIOS, parse_scenario
from tricept.io.trajectory import demo_motion, joint_trajectory
from tricept.model import load_model
from tricept.native.cldk_run import run_cldk
from tricept.native.harness_lib import TH_E_SINGULAR, HarnessError
from tricept.native.sim_run import run_simulation


@pytest.fixture(scope="module")
def harness(model):
    return harness_of(model)


def _functions(model):
    return build_named(model)


@pytest.mark.parametrize("integrator", ["euler", "heun"])
@pytest.mark.parametrize("variant", ["inverse", "transpose"])
def test_cldk_converges_from_offset_estimate(harness, variant, integrator):
    model = harness.model
    x_true = np.array(model.home) + np.array([0.03, -0.02, 0.04, 0, 0, 0])
    x0 = np.array(model.home)
    n = 3000 if variant == "transpose" else 100
    t = np.arange(n) * 1e-3
    traj = joint_trajectory(model, t, np.tile(x_true, (n, 1)), np.zeros((n, 6)))
    rows = run_cldk(harness, traj, 1e-3, variant, x0, integrator=integrator)
    assert np.max(np.abs(rows[-1, 1:4] - x_true[:3])) < 1e-10
    assert np.max(np.abs(rows[-1, 7:10])) < 1e-10


def test_cldk_tracks_a_smooth_trajectory(harness):
    """Inverse variant: 1e-5 once the initial offset is gone; transpose: bounded and finite."""
    model = harness.model
    t, x, xdot = demo_motion(model, duration=6.0, dt=1e-3)
    traj = joint_trajectory(model, t, x, xdot)
    x0 = x[0] + np.array([0.02, -0.02, 0.01, 0, 0, 0])
    inverse = run_cldk(harness, traj, 1e-3, "inverse", x0)
    settled = t > 0.1
    err_inv = np.abs(inverse[:, 1:4] - x[:, :3]).max(axis=1)
    assert err_inv[settled].max() < 1e-5, err_inv[settled].max()
    transpose = run_cldk(harness, traj, 1e-3, "transpose", x0)
    err_tr = np.abs(transpose[:, 1:4] - x[:, :3]).max(axis=1)
    assert np.all(np.isfinite(transpose)) and err_tr.max() < 0.1, err_tr.max()


def test_cldk_near_a_singularity_of_jp(tmp_path):
    """Out and back across a near-singular pose of J_p (inside the wide test strokes), then hold:
    the transpose variant stays finite and recovers; the inverse variant reports the singularity."""
    model = load_model(WIDE_STROKE)
    h = harness_of(model)
    f = _functions(model)
    a, b = np.array([0.0, 0.0, 1.2]), np.array([0.8, -1.3, 1.2])
    period, dt = 4.0, 1e-3
    t = np.arange(int(3 * period / dt) + 1) * dt
    moving = t < 2 * period
    s = np.where(moving, 1.03 * (1 - np.cos(np.pi * t / period)) / 2, 0.0)
    sd = np.where(moving, 1.03 * np.pi / period * np.sin(np.pi * t / period) / 2, 0.0)
    x = np.zeros((len(t), 6))
    x[:, :3] = a + np.outer(s, b - a)
    x[:, 3:] = (0.0, 0.5, 0.0)
    xdot = np.zeros_like(x)
    xdot[:, :3] = np.outer(sd, b - a)
    traj = joint_trajectory(model, t, x, xdot)

    def rcond(xp):
        m = np.array(f["jac_p_inv"](xp))
        return 1 / (np.linalg.norm(m, 1) * np.linalg.norm(np.linalg.inv(m), 1))
    assert min(rcond(xi[:3]) for xi in x[::10]) < 1e-4  # the path really passes near the singular set

    transpose = run_cldk(h, traj, dt, "transpose", x[0])
    err = np.abs(transpose[:, 1:4] - x[:, :3]).max(axis=1)
    assert np.all(np.isfinite(transpose))
    assert err[-1] < 1e-9, err[-1]

    with pytest.raises(HarnessError) as info:
        run_cldk(h, traj, dt, "inverse", x[0])
    assert info.value.status == TH_E_SINGULAR
    assert "singular" in str(info.value)


def _scenario(model, name="free", **overrides):
    data = tomllib.loads((SHIPPED_SCENARIOS / f"{name}.toml").read_text())
    for dotted, value in overrides.items():
        *path, key = dotted.split(".")
        node = data
        for part in path:
            node = node.setdefault(part, {})
        node[key] = value
    return parse_scenario(data, model)


def _columns(columns, rows):
    return {n: rows[:, i] for i, n in enumerate(columns)}


def _quat_angle(q, r):
    """Angle of r^-1 q, accurate near zero."""
    vec = r[0] * q[1:] - q[0] * r[1:] - np.cross(r[1:], q[1:])
    return 2 * np.arctan2(np.linalg.norm(vec), abs(float(q @ r)))


def _rot(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def test_free_space_motion_reaches_the_target(shipped_model):
    h = harness_of(shipped_model)
    sc = _scenario(shipped_model, "free")
    c = _columns(*run_simulation(h, sc))
    p = np.array([c["px"][-1], c["py"][-1], c["pz"][-1]])
    q = np.array([c["qw"][-1], c["qx"][-1], c["qy"][-1], c["qz"][-1]])
    assert np.max(np.abs(p - np.array(sc.target_position))) < 1e-6
    assert _quat_angle(q, np.array(sc.target_orientation)) < 1e-6
    assert np.max(np.abs(np.column_stack([c["fx"], c["fy"], c["fz"]]))) == 0.0
    # The controller worked on the CLDK's estimate, which converged too.
    assert np.max(np.abs([c["cldk_e1"][-1], c["cldk_e2"][-1], c["cldk_e3"][-1]])) < 1e-10


def _springs_in_series(sc) -> float:
    plane = sc.planes[0]
    depth = float(np.dot(np.array(plane.point) - np.array(sc.target_position), np.array(plane.normal)))
    k = sc.impedance["stiffness"][2]
    return k * plane.stiffness * depth / (k + plane.stiffness)


def test_contact_force_is_springs_in_series(shipped_model):
    h = harness_of(shipped_model)
    sc = _scenario(shipped_model, "push")
    c = _columns(*run_simulation(h, sc))
    plane = sc.planes[0]
    expected = _springs_in_series(sc)
    f = np.array([c["fx"][-1], c["fy"][-1], c["fz"][-1]])
    normal_force = -float(f @ np.array(plane.normal))
    assert abs(normal_force - expected) < 0.01 * expected, (normal_force, expected)
    tangential = f + normal_force * np.array(plane.normal)
    assert np.linalg.norm(tangential) < 1e-9 * expected
    q = np.array([c["qw"][-1], c["qx"][-1], c["qy"][-1], c["qz"][-1]])
    assert _quat_angle(q, np.array(sc.target_orientation)) < 1e-6


def _moment_run(model, moment, gammas, damping):
    h = harness_of(model)
    sc = _scenario(model, "free", **{"impedance.rot_stiffness": list(gammas), "impedance.rot_damping": list(damping),
                                     "simulation.duration": 5.0,
                                     "disturbances": [{"start": 0.5, "end": 100.0, "moment": list(moment)}]})
    c = _columns(*run_simulation(h, sc))
    q = np.array([c["qw"][-1], c["qx"][-1], c["qy"][-1], c["qz"][-1]])
    return sc, q


def test_moment_about_an_eigenvector_gives_asin_rotation(shipped_model):
    gammas = np.array([50.0, 80.0, 120.0])
    damping = 2 * np.sqrt(gammas * 0.5)  # critically damped with rot_mass 0.5
    for i, mu in ((0, 20.0), (1, 55.0), (2, -90.0)):
        target = np.array(_scenario(shipped_model, "free").target_orientation)
        u = _rot(target)[:, i]  # the eigenvector of K_o, in the base frame
        sc, q = _moment_run(shipped_model, mu * u, gammas, damping)
        angle = _quat_angle(q, target)
        assert abs(angle - np.arcsin(abs(mu) / gammas[i])) < 1e-6, (i, angle)
        # About u_i: the rotation from desired to tool frame has its axis along u_i.
        rel = np.array([target[0] * q[0] + target[1:] @ q[1:],
                        *(target[0] * q[1:] - q[0] * target[1:] - np.cross(target[1:], q[1:]))])
        axis_base = _rot(target) @ (rel[1:] / np.linalg.norm(rel[1:]))
        assert np.linalg.norm(np.cross(axis_base, u)) < 1e-6


def test_moment_about_a_general_axis_satisfies_kprime_eps_equals_mu(shipped_model):
    gammas = np.array([50.0, 80.0, 120.0])
    damping = 2 * np.sqrt(gammas * 0.5)
    target = np.array(_scenario(shipped_model, "free").target_orientation)
    mu = _rot(target) @ np.array([18.0, -25.0, 30.0])
    sc, q = _moment_run(shipped_model, mu, gammas, damping)
    # Quaternion of R_c^T R_d, with c the (converged) tool frame: eps in the compliant frame.
    qc = q
    rel = np.array([qc[0] * target[0] + qc[1:] @ target[1:],
                    *(qc[0] * target[1:] - target[0] * qc[1:] - np.cross(qc[1:], target[1:]))])
    if rel[0] < 0:
        rel = -rel
    eta, eps = rel[0], rel[1:]
    e_mat = eta * np.eye(3) - np.array([[0, -eps[2], eps[1]], [eps[2], 0, -eps[0]], [-eps[1], eps[0], 0]])
    lhs = 2 * e_mat.T @ np.diag(gammas) @ eps
    mu_c = _rot(qc).T @ mu
    assert np.max(np.abs(lhs - mu_c)) < 1e-6 * np.linalg.norm(mu), (lhs, mu_c)


def test_cli_model_option_rebuilds_the_harness_for_that_model(tmp_path):
    """--model works for cldk and simulate: the harness is built against the asymmetric model."""
    import subprocess
    import sys

    from tests.conftest import ASYMMETRIC, ROOT
    from tricept.io.csvio import write_csv
    from tricept.io.trajectory import HEADER

    model = load_model(ASYMMETRIC)
    t, x, xdot = demo_motion(model, duration=0.5, dt=1e-3)
    traj = tmp_path / "asym_traj.csv"
    write_csv(traj, HEADER, joint_trajectory(model, t, x, xdot))
    out = tmp_path / "asym_cldk.csv"
    proc = subprocess.run([sys.executable, "-m", "tricept.cli", "cldk", "--model", str(ASYMMETRIC), "--trajectory",
                           str(traj), "--variant", "inverse", "--out", str(out)], capture_output=True, text=True,
                          cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    assert np.max(np.abs(rows[-1, 1:4] - x[-1, :3])) < 1e-5

    f = _functions(model)
    p_home = np.array(f["fk"](model.home)[0]).ravel()
    q_home = np.array(f["fk"](model.home)[1])
    w = np.sqrt(1 + np.trace(q_home)) / 2
    quat = [w, (q_home[2, 1] - q_home[1, 2]) / (4 * w), (q_home[0, 2] - q_home[2, 0]) / (4 * w),
            (q_home[1, 0] - q_home[0, 1]) / (4 * w)]
    text = (SHIPPED_SCENARIOS / "free.toml").read_text()
    text = text.replace("x = [0.0, 0.0, 0.85, 0.0, 0.5, 0.0]", "x = [" + ", ".join(map(repr, model.home)) + "]")
    text = text.replace("position = [0.10, 0.04, 1.27]", "position = [" + ", ".join(
        repr(float(v)) for v in p_home + np.array([0.02, -0.03, 0.04])) + "]")
    text = text.replace("orientation = [0.964071895110, -0.024699182655, 0.246167971069, 0.096729837463]",
                        "orientation = [" + ", ".join(repr(float(v)) for v in quat) + "]")
    scenario = tmp_path / "asym_free.toml"
    scenario.write_text(text)
    sim = tmp_path / "asym_sim.csv"
    proc = subprocess.run([sys.executable, "-m", "tricept.cli", "simulate", str(scenario), "--model", str(ASYMMETRIC),
                           "--out", str(sim)], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    data = np.loadtxt(sim, delimiter=",", skiprows=1)
    assert np.max(np.abs(data[-1, 1:4] - (p_home + np.array([0.02, -0.03, 0.04])))) < 1e-6


def test_exact_plant_with_either_controller(shipped_model):
    """On the exact plant (legs as rigid bodies) the exact controller settles on the
    springs-in-series force to 1e-9 relative; the approximate one misses it by a small, nonzero
    amount (it compensates the wrong gravity), and the two runs differ."""
    h = harness_of(shipped_model)
    forces = {}
    for controller in ("approximate", "exact"):
        sc = _scenario(shipped_model, "push", **{"simulation.plant": "exact", "controller.model": controller})
        c = _columns(*run_simulation(h, sc))
        forces[controller] = -float(np.array([c["fx"][-1], c["fy"][-1], c["fz"][-1]]) @ np.array(sc.planes[0].normal))
    expected = _springs_in_series(sc)
    assert abs(forces["exact"] - expected) <= 1e-9 * expected, forces
    assert 1e-6 * expected < abs(forces["approximate"] - expected) < 0.01 * expected, forces


def test_robustness_options_change_the_run_and_noise_is_repeatable(shipped_model):
    """Payload error, sensor noise and delay each change the run; the same seed gives the same
    run bit for bit, another seed another one; without any of them the run is the nominal one."""
    h = harness_of(shipped_model)

    def run(**overrides):
        sc = _scenario(shipped_model, "push", **{"simulation.duration": 1.0, **overrides})
        return run_simulation(h, sc)[1]
    nominal = run()
    assert np.array_equal(run(**{"simulation.payload_scale": 1.0, "simulation.delay_cycles": 0}), nominal)
    for overrides in ({"simulation.payload_scale": 1.2}, {"simulation.delay_cycles": 1},
                      {"sensors.leg_length_noise": 1e-5}, {"sensors.force_noise": 0.5}):
        assert not np.array_equal(run(**overrides), nominal), overrides
    noisy = {"sensors.leg_length_noise": 1e-5, "sensors.force_noise": 0.5, "sensors.moment_noise": 0.05}
    a, b = run(**noisy, **{"sensors.seed": 7}), run(**noisy, **{"sensors.seed": 7})
    assert np.array_equal(a, b)
    assert not np.array_equal(a, run(**noisy, **{"sensors.seed": 8}))
    # The measured force's noise has the requested spread (before contact, at rest: t < 0.05 s).
    free = run(**{"sensors.force_noise": 0.5, "sensors.seed": 3})
    early = free[:50, 8:11].ravel()
    assert 0.3 < np.std(early) < 0.7, np.std(early)
