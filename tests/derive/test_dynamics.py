"""The dynamic model's generated C, checked against finite differences, its own Lagrangian
expansion, Pinocchio, energy conservation and the power balance.

Finite-difference bars: central differences with step h have truncation ~h^2 |f'''| / 6 and
round-off ~eps |f| / h. Here |f| reaches ~1e3 (J, N, N m), so with h = 1e-5 round-off is
~2e-8 and truncation ~2e-8; bars are stated per test, a factor of ~50 above that.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from tests import pinocchio_reference
from tricept.derive import dynamics as dyn
from tricept.model.sampling import random_configurations

H = 1e-5


def _a(v) -> np.ndarray:
    return np.array(v, dtype=float)


@pytest.fixture(scope="module")
def states(compiled):
    rng = np.random.default_rng(2024)
    xs = random_configurations(compiled.model, 500, rng)
    return xs, rng.uniform(-1.5, 1.5, (500, 6)), rng.uniform(-5, 5, (500, 6))


def test_mass_matrix_symmetric_positive_definite(compiled, states):
    bfun = compiled.external("mass_matrix")
    xs, _, _ = states
    worst_min_eig = np.inf
    for x in xs:
        b = _a(bfun(x))
        assert np.max(np.abs(b - b.T)) <= 1e-14 * np.max(np.abs(b))
        eig = np.linalg.eigvalsh(b)
        assert eig[0] > 0, (x, eig)
        worst_min_eig = min(worst_min_eig, eig[0])
    assert worst_min_eig > 1e-4  # the lightest direction (wrist roll) still has inertia


def test_mass_matrix_is_hessian_of_kinetic_energy(compiled, states):
    """T is exactly quadratic in xdot, so the second difference has no truncation error at
    any step; h = 0.5 keeps round-off (~eps T / h^2) near 1e-13."""
    bfun, efun = compiled.external("mass_matrix"), compiled.external("energy")
    xs, xds, _ = states
    h = 0.5
    eye = np.eye(6)
    for x, xd in zip(xs[:100], xds[:100]):
        def t(v):
            return float(efun(x, v)[0])
        fd = np.empty((6, 6))
        for i in range(6):
            for j in range(6):
                fd[i, j] = (t(xd + h * eye[i] + h * eye[j]) - t(xd + h * eye[i] - h * eye[j])
                            - t(xd - h * eye[i] + h * eye[j]) + t(xd - h * eye[i] - h * eye[j])) / (4 * h * h)
        b = _a(bfun(x))
        assert np.max(np.abs(fd - b)) < 1e-10 * max(1.0, np.max(np.abs(b))), x
        assert abs(t(xd) - 0.5 * xd @ b @ xd) < 1e-12 * max(1.0, t(xd))


def test_gravity_is_gradient_of_potential(compiled, states):
    gfun, efun = compiled.external("gravity"), compiled.external("energy")
    xs, _, _ = states
    zero = np.zeros(6)
    worst = 0.0
    for x in xs:
        fd = np.array([(float(efun(x + H * e, zero)[1]) - float(efun(x - H * e, zero)[1])) / (2 * H)
                       for e in np.eye(6)])
        worst = max(worst, np.max(np.abs(fd - _a(gfun(x)).ravel())))
    assert worst < 1e-6, worst


def test_coriolis_matches_christoffel_form_of_fd_mass_matrix(compiled, states):
    """C xdot = Bdot xdot - 1/2 d(xdot^T B xdot)/dx, with both derivatives of B by differences."""
    bfun, cfun = compiled.external("mass_matrix"), compiled.external("coriolis")
    xs, xds, _ = states
    worst = 0.0
    for x, xd in zip(xs[:200], xds[:200]):
        b_dot = (_a(bfun(x + H * xd)) - _a(bfun(x - H * xd))) / (2 * H)
        grad = np.array([(xd @ _a(bfun(x + H * e)) @ xd - xd @ _a(bfun(x - H * e)) @ xd) / (2 * H)
                         for e in np.eye(6)])
        fd = b_dot @ xd - 0.5 * grad
        worst = max(worst, np.max(np.abs(fd - _a(cfun(x, xd)) @ xd)))
    assert worst < 1e-6, worst


def test_bdot_minus_two_c_is_skew_symmetric(compiled, states):
    bfun, cfun = compiled.external("mass_matrix"), compiled.external("coriolis")
    xs, xds, _ = states
    worst = 0.0
    for x, xd in zip(xs[:200], xds[:200]):
        n = (_a(bfun(x + H * xd)) - _a(bfun(x - H * xd))) / (2 * H) - 2 * _a(cfun(x, xd))
        worst = max(worst, np.max(np.abs(n + n.T)))
    assert worst < 1e-6, worst


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b))))


def test_inverse_dynamics_equals_explicit_sum(compiled, states):
    """RNEA against B y + C xdot + g from the generated B, C, g and from the Lagrangian
    expansion in-process; 1e-12 relative to the largest generalized force (>= 1 N)."""
    idf = compiled.external("inverse_dynamics")
    bfun, cfun, gfun = (compiled.external(s) for s in ("mass_matrix", "coriolis", "gravity"))
    m = compiled.model
    x_s, xd_s, y_s = ca.SX.sym("x", 6), ca.SX.sym("xd", 6), ca.SX.sym("y", 6)
    expanded = ca.Function("id_explicit", [x_s, xd_s, y_s], [dyn.inverse_dynamics_explicit(m, x_s, xd_s, y_s)])
    lagrange = ca.Function("id_ad", [x_s, xd_s, y_s], [dyn.inverse_dynamics_lagrange_ad(m, x_s, xd_s, y_s)])
    xs, xds, ys = states
    for x, xd, y in zip(xs, xds, ys):
        got = _a(idf(x, xd, y)).ravel()
        from_parts = _a(bfun(x)) @ y + _a(cfun(x, xd)) @ xd + _a(gfun(x)).ravel()
        assert _rel(got, from_parts) < 1e-12
        assert _rel(got, _a(expanded(x, xd, y)).ravel()) < 1e-12
        assert _rel(got, _a(lagrange(x, xd, y)).ravel()) < 1e-12


def test_inverse_dynamics_matches_pinocchio(compiled, states):
    pm, _ = pinocchio_reference.build(compiled.model)
    data = pm.createData()
    idf, bfun, gfun = (compiled.external(s) for s in ("inverse_dynamics", "mass_matrix", "gravity"))
    xs, xds, ys = states
    for x, xd, y in zip(xs, xds, ys):
        assert _rel(_a(idf(x, xd, y)).ravel(), pin.rnea(pm, data, x, xd, y)) < 1e-10
        m_pin = pin.crba(pm, data, x)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        assert _rel(_a(bfun(x)), m_pin) < 1e-10
        assert _rel(_a(gfun(x)).ravel(), pin.computeGeneralizedGravity(pm, data, x)) < 1e-10


def test_fk_and_jac_e_match_pinocchio(compiled, states):
    """The kinematics against the same independent chain: tool pose and world-aligned Jacobian."""
    pm, tool = pinocchio_reference.build(compiled.model)
    data = pm.createData()
    fk, je = compiled.external("fk"), compiled.external("jac_e")
    xs, _, _ = states
    for x in xs[:200]:
        pin.forwardKinematics(pm, data, x)
        pin.updateFramePlacements(pm, data)
        pose = data.oMf[tool]
        p, r = fk(x)
        assert np.max(np.abs(_a(p).ravel() - pose.translation)) < 1e-12
        assert np.max(np.abs(_a(r) - pose.rotation)) < 1e-12
        j_pin = pin.computeFrameJacobian(pm, data, x, tool, pin.LOCAL_WORLD_ALIGNED)
        assert np.max(np.abs(_a(je(x)) - j_pin)) < 1e-12


def _simulate_energy(compiled, x0, xd0, duration, dt):
    """RK4 of the unforced model B xddot = -C xdot - g; returns the total energies along it."""
    bfun, cfun, gfun, efun = (compiled.external(s) for s in ("mass_matrix", "coriolis", "gravity", "energy"))

    def f(s):
        x, xd = s[:6], s[6:]
        xdd = np.linalg.solve(_a(bfun(x)), -_a(cfun(x, xd)) @ xd - _a(gfun(x)).ravel())
        return np.concatenate([xd, xdd])

    s = np.concatenate([x0, xd0])
    energies = []
    for _ in range(int(round(duration / dt))):
        k1 = f(s)
        k2 = f(s + dt / 2 * k1)
        k3 = f(s + dt / 2 * k2)
        k4 = f(s + dt * k3)
        s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t, u = efun(s[:6], s[6:])
        energies.append((float(t), float(u)))
    return np.array(energies), s


@pytest.mark.parametrize("with_gravity", [False, True], ids=["no_gravity", "gravity"])
def test_unforced_motion_conserves_energy(compiled, with_gravity, tmp_path_factory):
    """2 s of RK4 at 0.5 ms: RK4's global energy drift is O(dt^4), ~1e-10 relative here."""
    if not with_gravity:
        from dataclasses import replace

        from tests.conftest import _compiled, render_model
        from tricept.codegen.tree import write_tree

        # The approximate model's functions are what this checks: the exact ones, which have their
        # own energy test (tests/derive/test_exact.py), are left out of this tree.
        model = replace(compiled.model, gravity=(0.0, 0.0, 0.0), name=compiled.model.name + "_g0",
                        legs=replace(compiled.model.legs, exact=None))
        tree = tmp_path_factory.mktemp("g0") / "out"
        write_tree(render_model(model), tree)
        compiled = _compiled(model, tree, tmp_path_factory.mktemp("g0lib"))
    x0 = np.array(compiled.model.home)
    xd0 = np.array([0.3, -0.25, 0.05, 0.8, -0.6, 1.2])
    e, _ = _simulate_energy(compiled, x0, xd0, 2.0, 5e-4)
    total = e[:, 0] + e[:, 1]
    t0, u0 = compiled.external("energy")(x0, xd0)
    e0 = float(t0) + float(u0)
    scale = float(t0) if not with_gravity else abs(e0) + float(t0)
    assert np.max(np.abs(total - e0)) / scale < 1e-8
    if not with_gravity:
        assert np.max(np.abs(e[:, 1])) == 0.0


def test_power_balance(compiled, states):
    """tau . qdot = gamma . xdot with qdot_p = J_p^-1 xdot_p, qdot_w = xdot_w."""
    tauf, jinv = compiled.external("actuator_forces"), compiled.external("jac_p_inv")
    xs, xds, ys = states
    rng = np.random.default_rng(11)
    for x, xd in zip(xs, xds):
        gamma = rng.uniform(-500, 500, 6)
        tau = _a(tauf(x, gamma)).ravel()
        qd = np.concatenate([_a(jinv(x[:3])) @ xd[:3], xd[3:]])
        assert abs(tau @ qd - gamma @ xd) <= 1e-11 * np.abs(gamma).max() * max(1.0, np.abs(xd).max())
        assert np.all(tau[3:] == gamma[3:])


def test_mass_matrix_forms_agree(compiled, states):
    """The generated B (composite-rigid-body algorithm) equals the RNEA-Jacobian form and the
    Lagrangian Hessian, built in-process: three derivations of one matrix."""
    from tricept.derive import rnea

    m = compiled.model
    x_s = ca.SX.sym("x", 6)
    hessian = ca.Function("b_hess", [x_s], [dyn.mass_matrix(m, x_s)])
    rnea_jac = ca.Function("b_rnea", [x_s], [rnea.mass_matrix_rnea(m, x_s)])
    bfun = compiled.external("mass_matrix")
    xs, _, _ = states
    for x in xs[:200]:
        b = _a(bfun(x))
        assert _rel(b, _a(hessian(x))) < 1e-12
        assert _rel(b, _a(rnea_jac(x))) < 1e-12


def test_fused_functions_equal_their_parts(compiled, states):
    """Each fused extension equals the composition of the spec's functions."""
    ext = {s: compiled.external(s) for s in ("ik", "jac_p_inv", "jac_p", "fk", "jac_e", "jac_e_dot_xdot",
                                               "inverse_dynamics", "actuator_forces", "cldk_inverse_rate",
                                               "cldk_transpose_rate", "tool_kinematics", "inverse_dynamics_tau")}
    xs, xds, ys = states
    rng = np.random.default_rng(17)
    for x, xd, y in zip(xs[:200], xds[:200], ys[:200]):
        q_pd = _a(ext["ik"](x[:3])).ravel() + rng.normal(scale=1e-3, size=3)
        qd_pd = rng.normal(size=3)
        gain = 500.0
        jinv, jp = _a(ext["jac_p_inv"](x[:3])), _a(ext["jac_p"](x[:3]))
        e = q_pd - _a(ext["ik"](x[:3])).ravel()
        xdot_p, e_out, rcond = (_a(v) for v in ext["cldk_inverse_rate"](x[:3], q_pd, qd_pd, gain))
        assert _rel(xdot_p.ravel(), jp @ (qd_pd + gain * e)) < 1e-12
        assert np.max(np.abs(e_out.ravel() - e)) < 1e-15
        exact = 1 / (np.linalg.norm(jinv, 1) * np.linalg.norm(np.linalg.inv(jinv), 1))
        assert abs(rcond.item() - exact) < 1e-12 * exact
        xdot_t, _ = (_a(v) for v in ext["cldk_transpose_rate"](x[:3], q_pd, gain))
        assert _rel(xdot_t.ravel(), jinv.T @ (gain * e)) < 1e-12
        p, r, j, jdx, jinv_e, rcond_e, q_p = (_a(v) for v in ext["tool_kinematics"](x, xd))
        p0, r0 = (_a(v) for v in ext["fk"](x))
        assert np.max(np.abs(p - p0)) < 1e-15 and np.max(np.abs(r - r0)) < 1e-15
        assert _rel(j, _a(ext["jac_e"](x))) < 1e-14 and _rel(jdx, _a(ext["jac_e_dot_xdot"](x, xd))) < 1e-12
        # The closed-form block inverse is the inverse, and its rcond the exact one of J_e made
        # dimensionless by the task length L (rows m/s over L, the r column times L).
        j0 = _a(ext["jac_e"](x))
        length = abs(compiled.model.home[2] + compiled.model.geometry.wrist_offset)
        j_s = np.diag([1 / length] * 3 + [1] * 3) @ j0 @ np.diag([1, 1, length, 1, 1, 1])
        exact_e = 1 / (np.linalg.norm(j_s, 1) * np.linalg.norm(np.linalg.inv(j_s), 1))
        assert _rel(jinv_e, np.linalg.inv(j0)) < 1e-10 / exact_e * 1e-4
        assert abs(rcond_e.item() - exact_e) < 1e-10 * exact_e
        assert np.max(np.abs(q_p.ravel() - _a(ext["ik"](x[:3])).ravel())) < 1e-15
        g_ext = rng.normal(size=6)
        gamma, tau = (_a(v).ravel() for v in ext["inverse_dynamics_tau"](x, xd, y, g_ext))
        gamma0 = _a(ext["inverse_dynamics"](x, xd, y)).ravel() + g_ext
        assert _rel(gamma, gamma0) < 1e-12
        assert _rel(tau, _a(ext["actuator_forces"](x, gamma0)).ravel()) < 1e-12


def test_forward_dynamics_inverts_the_inverse_dynamics(compiled):
    """FD(x, xdot, ID(x, xdot, y)) = y for the generated C over random states, and B xddot plus
    the bias gives back gamma (the Cholesky solve of N_forward_dynamics)."""
    rng = np.random.default_rng(21)
    fd, inv = compiled.external("forward_dynamics"), compiled.external("inverse_dynamics")
    for x in random_configurations(compiled.model, 100, rng, min_abs_sin_q5=0.05):
        xdot, y = rng.uniform(-2, 2, 6), rng.uniform(-5, 5, 6)
        gamma = np.array(inv(x, xdot, y)).ravel()
        back = np.array(fd(x, xdot, gamma)).ravel()
        assert np.max(np.abs(back - y)) <= 1e-9 * max(1.0, np.max(np.abs(y))), (x, back - y)
