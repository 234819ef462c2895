"""MuJoCo as an independent reference: the exported closed chain (tricept export mjcf) loads,
assembles exactly, and its constrained forward dynamics and energies match the generated C.

Tolerances (docs/mujoco.md has the measured numbers): MuJoCo's connect constraints are soft,
with impedance d = 0.9999 (MuJoCo's largest), so mj_forward's acceleration carries a bias of
about (1 - d) / d = 1e-4 times the constraint's own acceleration error: xddot is compared to 1e-4
relative. The rigid limit of the same constraint equations (MuJoCo's M, bias forces, efc_J and
efc_aref with the regulariser R set to zero) has no softness and is compared to 1e-9.
"""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

# MuJoCo before 3.7 leaves the velocity term (Jdot qvel) out of the connect constraints' reference
# acceleration, so its accelerations err by O(xdot^2) (docs/mujoco.md): pyproject.toml asks for 3.7.
mujoco = pytest.importorskip("mujoco", minversion="3.7", reason="MuJoCo is not installed (pip install mujoco): the "
                                                                "MJCF export's tests need it")

from tests.conftest import ODD_LIMITS, ROOT  # noqa: E402
from tricept.cli import main  # noqa: E402
from tricept.errors import EXIT_BAD_INPUT, EXIT_OK  # noqa: E402
from tricept.io.scenario import load_scenario  # noqa: E402
from tricept.model import load_model, pose  # noqa: E402
from tricept.model.sampling import random_configurations  # noqa: E402
from tricept.mujoco.mjcf import (ACTUATORS, BODY_ORDER, POINT_INERTIA, X_JOINTS, StateMap,  # noqa: E402
                                 joint_names, mjcf_xml, qpos_qvel)

N_STATES = 100
SOFT_TOL = 1e-4  # relative xddot, mj_forward with the soft connect constraints
RIGID_TOL = 1e-9  # relative xddot, the same constraint equations in their rigid limit
SOLVER_TOL = 1e-6  # relative xddot, mj_forward's iterative solution against the direct one
CLOSURE_TOL = 1e-9  # m


def _without_exact(model):
    """The model with its exact leg keys removed: the approximate model's point-mass legs (its
    approximate functions do not depend on the exact keys)."""
    return replace(model, legs=replace(model.legs, exact=None))


def _mj(model, planes=()):
    mj_model = mujoco.MjModel.from_xml_string(mjcf_xml(model, planes))
    return mj_model, mujoco.MjData(mj_model), StateMap(model, mj_model)


def _warnings(data) -> int:
    return sum(int(w.number) for w in data.warning)


def _states(model, n, seed):
    """n states within limits: x, xdot (1 rad/s, 1 m/s scale) and tau (legs 200 N, wrist 20 N m)."""
    rng = np.random.default_rng(seed)
    xs = random_configurations(model, n, rng, min_abs_sin_q5=0.05)
    xds = rng.uniform(-1.0, 1.0, (n, 6))
    taus = np.hstack([rng.uniform(-200.0, 200.0, (n, 3)), rng.uniform(-20.0, 20.0, (n, 3))])
    return xs, xds, taus


def _models(shipped_model, asymmetric_model):
    return {"shipped": shipped_model, "asymmetric": asymmetric_model, "odd_limits": load_model(ODD_LIMITS),
            "shipped_without_exact_keys": _without_exact(shipped_model)}


@pytest.mark.parametrize("which", ["shipped", "asymmetric", "odd_limits", "shipped_without_exact_keys"])
def test_loads_names_home_and_runs_without_warnings(shipped_model, asymmetric_model, which):
    model = _models(shipped_model, asymmetric_model)[which]
    mj_model, data, smap = _mj(model)
    names = {kind: [mujoco.mj_id2name(mj_model, obj, i) for i in range(count)]
             for kind, obj, count in (("body", mujoco.mjtObj.mjOBJ_BODY, mj_model.nbody),
                                      ("joint", mujoco.mjtObj.mjOBJ_JOINT, mj_model.njnt),
                                      ("actuator", mujoco.mjtObj.mjOBJ_ACTUATOR, mj_model.nu))}
    legs = [f"{part}_{i}" for i in (1, 2, 3) for part in ("cylinder", "piston")]
    assert set(names["body"]) == {"world", *BODY_ORDER, "tool", *legs}  # tool: welded to wrist3, the F/T sensor's
    assert sorted(names["joint"]) == sorted(joint_names())
    assert names["actuator"] == list(ACTUATORS)
    assert mj_model.neq == 3 and all(mj_model.eq_type == mujoco.mjtEq.mjEQ_CONNECT)
    # qpos0 is home, and so is the keyframe; every actuated joint is the spec's coordinate.
    qpos, _ = qpos_qvel(model, model.home)
    assert np.max(np.abs(mj_model.qpos0 - qpos)) <= 1e-15
    key = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_KEY, "home")
    assert np.max(np.abs(mj_model.key_qpos[key] - mj_model.qpos0)) <= 1e-15
    assert np.allclose(mj_model.opt.gravity, model.gravity, rtol=0, atol=0)
    # A few steps from home, unactuated and with a random push: MuJoCo warns about nothing.
    mujoco.mj_resetData(mj_model, data)
    data.qvel[:] = smap(model.home, np.array([0.1, -0.1, 0.05, 0.3, -0.2, 0.4]))[1]
    for _ in range(40):
        mujoco.mj_step(mj_model, data)
    assert _warnings(data) == 0 and np.all(np.isfinite(data.qpos))


@pytest.mark.parametrize("which", ["shipped", "asymmetric", "odd_limits", "shipped_without_exact_keys"])
def test_assembled_exactly_at_home_and_at_random_states(shipped_model, asymmetric_model, which):
    """Every connect constraint closes to 1e-9 m (efc_pos and the world distance between piston
    end and platform anchor), the legs' rates are consistent (J qvel = 0), and the tool site is
    the spec's p_e, R_e."""
    model = _models(shipped_model, asymmetric_model)[which]
    mj_model, data, smap = _mj(model)
    sites = [(mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, f"leg{i}_end"),
              mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, f"leg{i}_anchor")) for i in (1, 2, 3)]
    tool = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, "tool")
    qpos_of = {n: mj_model.jnt_qposadr[mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, n)]
               for n in joint_names()}
    legs, coords = [qpos_of[f"q{i}"] for i in (1, 2, 3)], [qpos_of[n] for n in X_JOINTS]
    xs, xds, _ = _states(model, 20, seed=11)
    for x, xd in [(np.array(model.home), np.zeros(6)), *zip(xs, xds)]:
        data.qpos[:], data.qvel[:] = smap(x, xd)
        mujoco.mj_forward(mj_model, data)
        assert data.nefc == 9, "only the three connect constraints (no joint limit) are active"
        assert np.max(np.abs(data.efc_pos[:9])) <= CLOSURE_TOL
        assert max(np.linalg.norm(data.site_xpos[e] - data.site_xpos[a]) for e, a in sites) <= CLOSURE_TOL
        assert np.max(np.abs(data.efc_vel[:9])) <= 1e-12 * max(1.0, np.max(np.abs(data.qvel))) * 100
        p_e, r_e = pose.tool_pose(model.geometry, x)
        assert np.max(np.abs(data.site_xpos[tool] - p_e)) <= 1e-12
        assert np.max(np.abs(data.site_xmat[tool].reshape(3, 3) - r_e)) <= 1e-12
        assert np.max(np.abs(data.qpos[legs] - pose.leg_lengths(model.geometry, x[:3]))) <= 1e-14
        assert np.max(np.abs(data.qpos[coords] - x)) == 0.0


def _constraint_qacc(mj_model, data, soft: bool) -> np.ndarray:
    """qacc of MuJoCo's constraint equations: ``qacc = a0 + M^-1 J^T f`` with
    ``(J M^-1 J^T + R) f = aref - J a0`` (a0 = qacc_smooth), solved directly: with ``soft`` R is
    MuJoCo's own regulariser ``efc_R`` (what mj_forward's solver converges to), else R = 0, the
    rigid limit."""
    n, nv = data.nefc, mj_model.nv
    jac = np.array(data.efc_J[:n * nv]).reshape(n, nv)
    minv_jt = np.zeros((n, nv))
    mujoco.mj_solveM(mj_model, data, minv_jt, jac)
    a0 = np.array(data.qacc_smooth)
    regulariser = np.diag(np.array(data.efc_R[:n])) if soft else 0.0
    force = np.linalg.solve(jac @ minv_jt.T + regulariser, data.efc_aref[:n] - jac @ a0)
    return a0 + minv_jt.T @ force


def _rigid_qacc(mj_model, data) -> np.ndarray:
    return _constraint_qacc(mj_model, data, soft=False)


def _compare_dynamics(model, compiled, fd_name, seed):
    """Worst relative xddot error over N_STATES states: (mj_forward's, the rigid limit's, and
    mj_forward's error over the softness's own effect: ``|qacc_soft - qacc_rigid|`` on x, the
    difference that MuJoCo's regulariser efc_R makes to the same constraint equations, plus
    SOLVER_TOL of |xddot| for mj_forward's iterative solution of them)."""
    mj_model, data, smap = _mj(model)
    mj_model.opt.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
    fdf, jpi = compiled.external(fd_name), compiled.external("jac_p_inv")
    act = [mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in ACTUATORS]
    soft, rigid, softness = [], [], []
    for x, xd, tau in zip(*_states(model, N_STATES, seed)):
        data.qpos[:], data.qvel[:] = smap(x, xd)
        data.ctrl[act] = tau
        mujoco.mj_forward(mj_model, data)
        assert data.nefc == 9 and _warnings(data) == 0
        # gamma = J^-T tau: gamma_p = (J_p^-1)^T tau_p, gamma_w = tau_w (spec section 3).
        gamma = np.concatenate([np.array(jpi(x[:3]), dtype=float).T @ tau[:3], tau[3:]])
        xdd = np.array(fdf(x, xd, gamma), dtype=float).ravel()
        scale = np.linalg.norm(xdd)
        error = np.linalg.norm(data.qacc[smap.x_dofs] - xdd)
        rigid_qacc = _rigid_qacc(mj_model, data)
        soft.append(error / scale)
        rigid.append(np.linalg.norm(rigid_qacc[smap.x_dofs] - xdd) / scale)
        effect = np.linalg.norm((_constraint_qacc(mj_model, data, soft=True) - rigid_qacc)[smap.x_dofs])
        softness.append(error / (effect + SOLVER_TOL * scale))
    return max(soft), max(rigid), max(softness)


@pytest.mark.parametrize("which", ["shipped", "asymmetric"])
def test_forward_dynamics_matches_the_exact_model(which, shipped_model, asymmetric_model, request):
    """Exact keys present: MuJoCo's closed chain against N_exact_forward_dynamics."""
    model = {"shipped": shipped_model, "asymmetric": asymmetric_model}[which]
    compiled = request.getfixturevalue(f"compiled_{which}")
    soft, rigid, _ = _compare_dynamics(model, compiled, "exact_forward_dynamics", seed=5)
    print(f"{which}: xddot worst relative error mj_forward {soft:.3g}, rigid limit {rigid:.3g}")
    assert soft <= SOFT_TOL and rigid <= RIGID_TOL, (soft, rigid)


def test_forward_dynamics_without_exact_keys_matches_the_approximate_model(shipped_model, compiled_shipped):
    """No exact keys: the point-mass legs (with POINT_INERTIA) against N_forward_dynamics."""
    soft, rigid, _ = _compare_dynamics(_without_exact(shipped_model), compiled_shipped, "forward_dynamics", seed=6)
    print(f"approximate: xddot worst relative error mj_forward {soft:.3g}, rigid limit {rigid:.3g}")
    assert soft <= SOFT_TOL and rigid <= RIGID_TOL, (soft, rigid)


@pytest.mark.parametrize("index", range(3))
def test_forward_dynamics_matches_on_drawn_models(index, monkeypatch):
    """Any valid model: the first three that tests/app/test_demo_models.py draws in this session
    (the seed is printed; TRICEPT_DEMO_MODELS_SEED replays it), each against its own in-process
    derivation: N_exact_forward_dynamics where the draw has the exact keys, N_forward_dynamics
    where it has not. Without them the legs' point masses carry POINT_INERTIA, which the
    approximate model neglects: on drawn robots it alone shows in the rigid limit, up to about
    1e-8 relative, linearly in it (1.2e-8, 1.2e-9, 1.2e-10, 1.2e-11 at 1e-9 .. 1e-12 kg m^2 on
    one draw); so there the rigid limit is checked with POINT_INERTIA / 1000."""
    from tests.app.test_demo_models import placed_models, session_seed
    from tests.conftest import functions_of

    seed = session_seed()
    _, _, model, _, drawn = placed_models(seed, 3)[index]
    functions = functions_of(model)

    class InProcess:
        external = staticmethod(lambda name: functions[name])

    exact = model.legs.exact is not None
    fd_name = "exact_forward_dynamics" if exact else "forward_dynamics"
    soft, rigid, softness = _compare_dynamics(model, InProcess, fd_name, seed=7)
    if not exact:
        from tricept.mujoco import mjcf

        monkeypatch.setattr(mjcf, "POINT_INERTIA", POINT_INERTIA / 1000)
        _, rigid_small, _ = _compare_dynamics(model, InProcess, fd_name, seed=7)
        print(f"point masses: rigid limit {rigid:.3g} with POINT_INERTIA, {rigid_small:.3g} with a thousandth")
        rigid = rigid_small
    print(f"TRICEPT_DEMO_MODELS_SEED={seed} model {index} {drawn}: {fd_name} worst relative error "
          f"mj_forward {soft:.3g} ({softness:.3g} of the softness's own effect), rigid limit {rigid:.3g}")
    # Relative to |xddot| the softness can leave more than 1e-4 on a drawn robot (up to 1e-3 seen):
    # the bound is the softness's own effect, computed from MuJoCo's regulariser, and the rigid
    # limit is exact.
    assert softness <= 1 and rigid <= RIGID_TOL, (soft, softness, rigid)


def _energies(mj_model, data):
    mujoco.mj_energyPos(mj_model, data)
    mujoco.mj_energyVel(mj_model, data)
    return float(data.energy[1]), float(data.energy[0])


@pytest.mark.parametrize("which", ["shipped", "asymmetric", "approximate"])
def test_energies_match_the_generated_ones(which, shipped_model, asymmetric_model, request):
    """Kinetic energy equal (1e-12 relative); potential energy differences from home equal (the
    potentials' constants differ: MuJoCo counts the fixed cylinder masses, the spec does not)."""
    model = {"shipped": shipped_model, "asymmetric": asymmetric_model,
             "approximate": _without_exact(shipped_model)}[which]
    compiled = request.getfixturevalue("compiled_asymmetric" if which == "asymmetric" else "compiled_shipped")
    efun = compiled.external("energy" if which == "approximate" else "exact_energy")
    mj_model, data, smap = _mj(model)
    assert mj_model.opt.enableflags & mujoco.mjtEnableBit.mjENBL_ENERGY
    cardan_dofs = [mj_model.jnt_dofadr[mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, f"cardan{i}_{k}")]
                   for i in (1, 2, 3) for k in (1, 2)]
    home = np.array(model.home)
    data.qpos[:], data.qvel[:] = smap(home)
    mujoco.mj_kinematics(mj_model, data)
    mujoco.mj_comPos(mj_model, data)
    _, u_home_mj = _energies(mj_model, data)
    u_home = float(efun(home, np.zeros(6))[1])
    for x, xd, _ in zip(*_states(model, N_STATES, seed=7)):
        data.qpos[:], data.qvel[:] = smap(x, xd)
        mujoco.mj_forward(mj_model, data)
        t_mj, u_mj = _energies(mj_model, data)
        t, u = (float(v) for v in efun(x, xd))
        # Without the exact keys each leg's two bodies carry POINT_INERTIA: at most
        # POINT_INERTIA |omega|^2 per leg more kinetic energy, |omega| <= |theta1dot| + |theta2dot|.
        cardan = np.abs(data.qvel[cardan_dofs]).reshape(3, 2).sum(axis=1)
        extra = POINT_INERTIA * float(np.sum(cardan ** 2)) if model.legs.exact is None else 0.0
        assert abs(t_mj - t) <= 1e-12 * t + extra, (t_mj, t, extra)
        assert abs((u_mj - u_home_mj) - (u - u_home)) <= 1e-12 * (abs(u) + abs(u_home)), (u_mj - u_home_mj, u - u_home)


@pytest.mark.parametrize("which", ["shipped", "asymmetric"])
def test_free_run_conserves_energy(which, shipped_model, asymmetric_model):
    """0.2 s unactuated under gravity from home with a push (400 RK4 steps of 0.5 ms): T + U
    constant to 1e-7 of the largest kinetic energy (measured: 7e-9 shipped, 1.1e-8 asymmetric)."""
    model = {"shipped": shipped_model, "asymmetric": asymmetric_model}[which]
    mj_model, data, smap = _mj(model)
    data.qpos[:], data.qvel[:] = smap(model.home, np.array([0.3, -0.2, 0.1, 0.8, -0.5, 1.0]))
    mujoco.mj_forward(mj_model, data)
    e0, kinetic, drift = float(np.sum(data.energy)), [], 0.0
    for _ in range(int(round(0.2 / mj_model.opt.timestep))):
        mujoco.mj_step(mj_model, data)
        assert data.nefc == 9
        kinetic.append(float(data.energy[1]))
        drift = max(drift, abs(float(np.sum(data.energy)) - e0))
    print(f"{which}: energy drift {drift:.3g} J over 0.2 s, kinetic energy up to {max(kinetic):.3g} J")
    assert _warnings(data) == 0
    assert drift <= 1e-7 * max(kinetic), (drift, max(kinetic))


def test_planes_collide_with_the_tool_tip_only(shipped_model):
    scenario = load_scenario("push", shipped_model)
    mj_model, data, smap = _mj(shipped_model, scenario.planes)
    planes = [i for i in range(mj_model.ngeom) if mj_model.geom_type[i] == mujoco.mjtGeom.mjGEOM_PLANE]
    assert len(planes) == len(scenario.planes) >= 1
    colliding = {mujoco.mj_id2name(mj_model, mujoco.mjtObj.mjOBJ_GEOM, i) for i in range(mj_model.ngeom)
                 if mj_model.geom_contype[i] or mj_model.geom_conaffinity[i]}
    assert colliding == {"tool_tip"} | {f"plane{k}" for k in range(1, len(planes) + 1)}
    # The tool point 1 mm into the first plane: one contact, 1 mm deep (the plane is written
    # behind its surface by the tip sphere's radius).
    plane, n = scenario.planes[0], np.array(scenario.planes[0].normal)
    p_e0, r_e0 = pose.tool_pose(shipped_model.geometry, shipped_model.home)
    p_e = p_e0 - (np.dot(p_e0 - np.array(plane.point), n) + 1e-3) * n  # moved along n to 1 mm deep
    x = pose.pose_ik(shipped_model.geometry, p_e, r_e0)
    data.qpos[:], data.qvel[:] = smap(x)
    mujoco.mj_forward(mj_model, data)
    assert data.ncon == 1 and abs(data.contact[0].dist + 1e-3) <= 1e-9


def test_the_force_torque_sensor_reads_the_contact_wrench(shipped_model):
    """The site ``tool`` sits on the body ``tool``, welded to wrist3 at the tool point and carrying
    the tip: together the two bodies are the model's wrist3 (mass, centre of mass), and the
    sensors read the wrench the tool exerts on the plane (site frame, about the tool point), not
    wrist3's joint reaction: to what the tool body's 1e-9 kg and 1e-9 kg m^2 need to accelerate
    (1e-7 here, against a 140 N contact)."""
    scenario = load_scenario("push", shipped_model)
    mj_model, data, smap = _mj(shipped_model, scenario.planes)
    w3, tool = (mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, n) for n in ("wrist3", "tool"))
    site = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, "tool")
    assert mj_model.body_parentid[tool] == w3 and mj_model.body_jntnum[tool] == 0 and mj_model.site_bodyid[site] == tool
    body = shipped_model.bodies["wrist3"]
    assert abs(mj_model.body_mass[w3] + mj_model.body_mass[tool] - body.mass) <= 1e-15 * body.mass
    plane, n = scenario.planes[0], np.array(scenario.planes[0].normal)
    p_e0, r_e0 = pose.tool_pose(shipped_model.geometry, shipped_model.home)
    x = pose.pose_ik(shipped_model.geometry, p_e0 - (np.dot(p_e0 - np.array(plane.point), n) + 2e-3) * n, r_e0)
    data.qpos[:], data.qvel[:] = smap(x)
    data.ctrl[:] = [300.0, 300.0, 300.0, 2.0, -1.0, 0.5]
    mujoco.mj_forward(mj_model, data)
    assert mj_model.geom_bodyid[data.contact[0].geom[1]] == tool
    assert (mj_model.geom_condim[data.contact[0].geom[0]], data.contact[0].dim) == (1, 1)  # frictionless
    on_tool = np.zeros(6)
    mujoco.mj_contactForce(mj_model, data, 0, on_tool)  # contact frame, on geom2 (the tip) from geom1
    on_tool = data.contact[0].frame.reshape(3, 3).T @ on_tool[:3]
    rot = data.site_xmat[site].reshape(3, 3)
    force, torque = rot @ data.sensor("tool_force").data, rot @ data.sensor("tool_torque").data
    assert np.linalg.norm(on_tool) > 10.0
    assert np.max(np.abs(force + on_tool)) <= 1e-6 and np.max(np.abs(torque)) <= 1e-6, (force, on_tool, torque)


def test_cli_writes_a_file_that_loads_and_refuses_a_bad_model(tmp_path, capsys):
    out = tmp_path / "robot.xml"
    assert main(["export", "mjcf", "--out", str(out)]) == EXIT_OK
    assert "loads in MuJoCo" in capsys.readouterr().out
    mj_model = mujoco.MjModel.from_xml_path(str(out))
    assert mj_model.nu == 6 and mj_model.neq == 3
    bad = tmp_path / "bad.xml"
    assert main(["export", "mjcf", "--model", str(tmp_path / "missing.toml"), "--out", str(bad)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "missing.toml" in err and len(err.strip().splitlines()) == 1 and not bad.exists()


def test_export_is_deterministic_byte_for_byte(tmp_path, shipped_model, asymmetric_model):
    """Two exports are identical, also from a fresh interpreter with another hash seed."""
    first, second = tmp_path / "a.xml", tmp_path / "b.xml"
    assert main(["export", "mjcf", "--model", str(ROOT / "tests/models/asymmetric.toml"), "--out", str(first)]) == 0
    code = ("import sys; from tricept.model import load_model; from tricept.mujoco.mjcf import mjcf_xml; "
            "sys.stdout.write(mjcf_xml(load_model(sys.argv[1])))")
    proc = subprocess.run([sys.executable, "-c", code, str(ROOT / "tests/models/asymmetric.toml")],
                          capture_output=True, text=True, env={"PYTHONHASHSEED": "12345", "PATH": ""}, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    second.write_text(proc.stdout)
    assert first.read_bytes() == second.read_bytes()
    assert mjcf_xml(shipped_model) == mjcf_xml(shipped_model)
    assert mjcf_xml(shipped_model) != mjcf_xml(asymmetric_model)
