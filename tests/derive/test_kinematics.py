"""Kinematics of the compiled generated C, checked against numerical differentiation.

Error bars for central differences with step h: truncation ~ h^2 |f'''| / 6 and round-off
~ eps |f| / h. With h = 1e-5 and unit-scale quantities (lengths ~1 m, angles ~1 rad) both are
~1e-11; the bar FD_TOL = 1e-8 leaves a factor of about 1000 for larger third derivatives and
still fails on any real derivation error (those show up at 1e-3 or above).
"""

from __future__ import annotations

import numpy as np
import pytest

from tricept.derive import sympy_reference
from tricept.model.sampling import random_configurations

H = 1e-5
FD_TOL = 1e-8
N_CONFIGS = 200


def _arr(v) -> np.ndarray:
    return np.array(v, dtype=float)


def _vee(s: np.ndarray) -> np.ndarray:
    return np.array([s[2, 1] - s[1, 2], s[0, 2] - s[2, 0], s[1, 0] - s[0, 1]]) / 2


@pytest.fixture(scope="module")
def configs(compiled):
    return random_configurations(compiled.model, N_CONFIGS, np.random.default_rng(12345))


def test_jac_p_inv_is_derivative_of_ik(compiled, configs):
    ik, jinv = compiled.external("ik"), compiled.external("jac_p_inv")
    worst = 0.0
    for x in configs:
        xp = x[:3]
        fd = np.column_stack([(_arr(ik(xp + H * e)) - _arr(ik(xp - H * e))).ravel() / (2 * H) for e in np.eye(3)])
        worst = max(worst, np.max(np.abs(fd - _arr(jinv(xp)))))
    assert worst < FD_TOL, worst


def test_jac_p_inverts_jac_p_inv(compiled, configs):
    jinv, jac = compiled.external("jac_p_inv"), compiled.external("jac_p")
    worst = 0.0
    for x in configs:
        a, b = _arr(jinv(x[:3])), _arr(jac(x[:3]))
        # Round-off of an inverse grows with the condition number; allow 1e-14 per unit of it.
        bound = 1e-14 * np.linalg.cond(a)
        err = max(np.max(np.abs(b @ a - np.eye(3))), np.max(np.abs(a @ b - np.eye(3))))
        assert err < bound, (x, err, bound)
        worst = max(worst, err)
    assert worst < 1e-11


def test_jac_e_linear_rows_are_fk_derivative(compiled, configs):
    fk, je = compiled.external("fk"), compiled.external("jac_e")
    worst = 0.0
    for x in configs:
        cols = []
        for e in np.eye(6):
            p_plus, _ = fk(x + H * e)
            p_minus, _ = fk(x - H * e)
            cols.append((_arr(p_plus) - _arr(p_minus)).ravel() / (2 * H))
        worst = max(worst, np.max(np.abs(np.column_stack(cols) - _arr(je(x))[:3])))
    assert worst < FD_TOL, worst


def test_jac_e_angular_rows_from_rotation_derivative(compiled, configs):
    """omega column j = vee((R(x + h e_j) - R(x - h e_j)) R^T / 2h)."""
    fk, je = compiled.external("fk"), compiled.external("jac_e")
    worst = 0.0
    for x in configs:
        r = _arr(fk(x)[1])
        cols = [_vee((_arr(fk(x + H * e)[1]) - _arr(fk(x - H * e)[1])) @ r.T / (2 * H)) for e in np.eye(6)]
        worst = max(worst, np.max(np.abs(np.column_stack(cols) - _arr(je(x))[3:])))
    assert worst < FD_TOL, worst


def test_jac_e_dot_xdot_along_xdot(compiled, configs):
    je, jdx = compiled.external("jac_e"), compiled.external("jac_e_dot_xdot")
    rng = np.random.default_rng(7)
    worst = 0.0
    for x in configs:
        xdot = rng.uniform(-1, 1, 6)
        fd = (_arr(je(x + H * xdot)) - _arr(je(x - H * xdot))) / (2 * H) @ xdot
        worst = max(worst, np.max(np.abs(fd - _arr(jdx(x, xdot)).ravel())))
    assert worst < FD_TOL, worst


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def test_ik_pose_inverts_fk(compiled):
    """Away from sin q5 = 0: exact on the q5 > 0 branch, the twin (q4+pi, -q5, q6+pi) otherwise."""
    model = compiled.model
    fk, ikp, ik = compiled.external("fk"), compiled.external("ik_pose"), compiled.external("ik")
    xs = random_configurations(model, N_CONFIGS, np.random.default_rng(99), min_abs_sin_q5=0.05)
    for x in xs:
        p, r = fk(x)
        x_ik, q_ik = (_arr(v).ravel() for v in ikp(p, r))
        expected = x.copy()
        if x[4] < 0:
            expected[3:] = _wrap(np.array([x[3] + np.pi, -x[4], x[5] + np.pi]))
        assert np.max(np.abs(_wrap(x_ik - expected))) < 1e-10, (x, x_ik)
        assert np.max(np.abs(q_ik[:3] - _arr(ik(x_ik[:3])).ravel())) < 1e-12
        assert np.max(np.abs(q_ik[3:] - x_ik[3:])) == 0.0
        p2, r2 = fk(x_ik)
        assert np.max(np.abs(_arr(p2) - _arr(p))) < 1e-10
        assert np.max(np.abs(_arr(r2) - _arr(r))) < 1e-10


def test_ik_pose_at_wrist_singularity_is_finite_and_consistent(compiled):
    """At q5 = 0 only q4 + q6 is defined: the IK picks q4 = 0 and still reproduces the pose."""
    fk, ikp = compiled.external("fk"), compiled.external("ik_pose")
    for x in ([0.1, -0.1, 0.8, 0.7, 0.0, -0.3], [0.0, 0.0, 0.85, -1.2, 0.0, 2.0]):
        x = np.array(x)
        p, r = fk(x)
        x_ik = _arr(ikp(p, r)[0]).ravel()
        assert np.all(np.isfinite(x_ik))
        assert x_ik[3] == 0.0
        assert abs(_wrap(x_ik[5] - (x[3] + x[5]))) < 1e-9
        assert np.max(np.abs(_arr(fk(x_ik)[1]) - _arr(r))) < 1e-10


def test_ik_pose_near_the_wrist_singularity_reproduces_a_noisy_rotation(compiled):
    """Where sin q5 is of the size of rounding (a float build's 1e-7 of noise on R_e, here added
    on purpose), q4 is an angle of noise: the IK's q6 must agree with whichever q4 it took, so
    that the three reproduce the rotation to the noise, on both hemispheres (q5 near 0 and pi)."""
    from tricept.model import pose

    fk, ikp = compiled.external("fk"), compiled.external("ik_pose")
    rng = np.random.default_rng(5)
    xs = random_configurations(compiled.model, 40, rng)
    worst = worst_numeric = 0.0
    for k, x in enumerate(xs):
        x = x.copy()
        x[4] = [0.0, 1e-9, -3e-8, 2e-7, np.pi, np.pi - 4e-8][k % 6]
        p, r = (_arr(v) for v in fk(x))
        r_noisy = r + 1e-7 * rng.standard_normal((3, 3))
        x_ik = _arr(ikp(p, r_noisy)[0]).ravel()
        worst = max(worst, np.max(np.abs(_arr(fk(x_ik)[1]) - r_noisy)))
        x_np = pose.pose_ik(compiled.model.geometry, p.ravel(), r_noisy)
        worst_numeric = max(worst_numeric, np.max(np.abs(_arr(fk(x_np)[1]) - r_noisy)))
    # The reproduction error is a few times the noise; a q6 guessed apart from q4 is off by O(1).
    assert worst < 2e-6 and worst_numeric < 2e-6, (worst, worst_numeric)


def test_rot_stiffness_about_eigenvectors(compiled):
    """Rotation by theta about eigenvector u_i of K_o: K'_o eps = gamma_i sin(theta) u_i."""
    kso = compiled.external("rot_stiffness")
    rng = np.random.default_rng(3)
    for _ in range(50):
        u, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        gammas = rng.uniform(1, 500, 3)
        k_o = u @ np.diag(gammas) @ u.T
        for i in range(3):
            theta = rng.uniform(-3.0, 3.0)
            quat = np.concatenate([[np.cos(theta / 2)], np.sin(theta / 2) * u[:, i]])
            lhs = _arr(kso(quat, k_o)) @ quat[1:]
            assert np.max(np.abs(lhs - gammas[i] * np.sin(theta) * u[:, i])) < 1e-11 * gammas.max()


def test_sympy_derivation_agrees(compiled):
    """The independent sympy derivation of k, J_p^-1 and K'_o matches the generated C."""
    k_ref, jinv_ref = sympy_reference.numeric_kinematics(compiled.model)
    kso_ref = sympy_reference.numeric_rot_stiffness()
    ik, jinv, kso = compiled.external("ik"), compiled.external("jac_p_inv"), compiled.external("rot_stiffness")
    rng = np.random.default_rng(5)
    for x in random_configurations(compiled.model, 100, rng):
        assert np.max(np.abs(_arr(ik(x[:3])).ravel() - np.array(k_ref(*x[:3])).ravel())) < 1e-13
        assert np.max(np.abs(_arr(jinv(x[:3])) - np.array(jinv_ref(*x[:3])))) < 1e-12
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        k_o = rng.normal(size=(3, 3))
        assert np.max(np.abs(_arr(kso(quat, k_o)) - np.array(kso_ref(quat, k_o)))) < 1e-13


def test_jac_e_determinant_closed_form(compiled):
    """det J_e = -(r + d_w)^2 cos(beta) sin(q5): J_e is singular exactly where the wrist is
    (sin q5 = 0) or the spherical coordinates are (cos beta = 0, r + d_w = 0). docs/singularities.md."""
    je = compiled.external("jac_e")
    d_w = compiled.model.geometry.wrist_offset
    for x in random_configurations(compiled.model, 200, np.random.default_rng(31)):
        expected = -(x[2] + d_w) ** 2 * np.cos(x[1]) * np.sin(x[4])
        assert abs(np.linalg.det(_arr(je(x))) - expected) < 1e-12
