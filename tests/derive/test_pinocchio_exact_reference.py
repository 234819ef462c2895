"""Self-checks of the exact-model closed-chain reference (tests/pinocchio_exact_reference.py).

Fast (a few seconds): a handful of random states per model, both models with exact leg keys.
Tolerances are relative to the largest entry of the reference value (or 1, if larger):
- kinematic consistency (loop residuals, leg frames = the spec's [x_l, y_l, z_l]): 1e-12 absolute;
- FD(ID(y)) = y, KKT against B^-1 (gamma - bias), Pinocchio's constraintDynamics against the KKT: 1e-11;
- B against the Hessian of T in xdot (exact polarisation of a quadratic form): 1e-11;
- g against the central-difference gradient of U (h = 1e-6): 1e-8;
- bias = Bdot xdot - dT/dx + g, with Bdot and dB/dx by central differences (h = 1e-6): 1e-7;
- zero leg coms and inertias against the approximate open chain (tests/pinocchio_reference.py): 1e-12.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from tests import pinocchio_exact_reference as ex
from tests import pinocchio_reference
from tests.conftest import ASYMMETRIC
from tricept.model import SHIPPED_MODEL, load_model
from tricept.model.sampling import random_configurations

MODELS = {"shipped": SHIPPED_MODEL, "asymmetric": ASYMMETRIC}
N_STATES = 6


def _rel(got, want) -> float:
    got, want = np.asarray(got, float), np.asarray(want, float)
    return float(np.max(np.abs(got - want)) / max(1.0, float(np.max(np.abs(want)))))


@pytest.fixture(scope="module", params=list(MODELS))
def case(request):
    model = load_model(MODELS[request.param])
    rng = np.random.default_rng(7)
    xs = random_configurations(model, N_STATES, rng, min_abs_sin_q5=0.1, margin=0.02)
    states = [(x, rng.uniform(-1, 1, 6), rng.uniform(-5, 5, 6)) for x in xs]
    return model, ex.build(model), states


def test_full_state_is_consistent(case):
    _, ref, states = case
    for x, xd, _ in states:
        q, v = ex.full_state(ref, x, xd)
        assert np.max(np.abs(ex.constraint_residual(ref, q))) < 1e-12
        assert np.max(np.abs(ex.constraint_jacobian(ref, q) @ v)) < 1e-12
        # Leg joint rates against a finite difference of the leg joint positions along xdot.
        h = 1e-6
        dq = (ex.full_configuration(ref, x + h * xd) - ex.full_configuration(ref, x - h * xd)) / (2 * h)
        assert _rel(v, dq) < 1e-8
        pin.framesForwardKinematics(ref.model, ref.data, q)
        for i, jid in enumerate(ref.piston_joints):
            s = ref.data.oMi[jid].translation
            u = (s - ref.base_joints[i]) / np.linalg.norm(s - ref.base_joints[i])
            frame = ex.leg_frame(ref.cardan_axes[i], u)
            assert np.max(np.abs(ref.data.oMi[jid].rotation - frame)) < 1e-12  # piston
            assert np.max(np.abs(ref.data.oMi[jid - 1].rotation - frame)) < 1e-12  # cylinder


def test_forward_dynamics_inverts_inverse_dynamics(case):
    _, ref, states = case
    for x, xd, y in states:
        gamma = ex.inverse_dynamics(ref, x, xd, y)
        assert _rel(ex.forward_dynamics(ref, x, xd, gamma), y) < 1e-11


def test_forward_dynamics_matches_mass_matrix_and_bias(case):
    _, ref, states = case
    rng = np.random.default_rng(3)
    for x, xd, _ in states:
        gamma = rng.uniform(-50, 50, 6)
        bias = ex.inverse_dynamics(ref, x, xd, np.zeros(6))
        want = np.linalg.solve(ex.mass_matrix(ref, x), gamma - bias)
        assert _rel(ex.forward_dynamics(ref, x, xd, gamma), want) < 1e-11
        # Pinocchio's own constrained dynamics (mu = 0, no Baumgarte) on the same closed chain.
        assert _rel(ex.forward_dynamics_pinocchio(ref, x, xd, gamma), want) < 1e-11
        assert _rel(ex.forward_dynamics_pinocchio(ref, x, xd, gamma, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED),
                    want) < 1e-11


def test_mass_matrix_is_hessian_of_kinetic_energy(case):
    _, ref, states = case
    for x, _, _ in states:
        b = ex.mass_matrix(ref, x)
        assert _rel(b, b.T) < 1e-14
        assert np.min(np.linalg.eigvalsh(b)) > 0
        e = np.eye(6)
        t = lambda v: ex.energy(ref, x, v)[0]  # noqa: E731
        hess = np.array([[t(e[j] + e[k]) - t(e[j] - e[k]) for k in range(6)] for j in range(6)]) / 2.0
        assert _rel(hess, b) < 1e-11


def test_gravity_is_gradient_of_potential(case):
    _, ref, states = case
    h = 1e-6
    for x, _, _ in states:
        e = np.eye(6)
        grad = np.array([(ex.energy(ref, x + h * e[k], np.zeros(6))[1] - ex.energy(ref, x - h * e[k], np.zeros(6))[1])
                         / (2 * h) for k in range(6)])
        assert _rel(grad, ex.gravity(ref, x)) < 1e-8


def test_velocity_terms_follow_lagrange(case):
    """C xdot = Bdot xdot - dT/dx: checks the legs' velocity-product accelerations."""
    _, ref, states = case
    h = 1e-6
    e = np.eye(6)
    for x, xd, _ in states:
        bias = ex.inverse_dynamics(ref, x, xd, np.zeros(6)) - ex.gravity(ref, x)
        db = [(ex.mass_matrix(ref, x + h * e[k]) - ex.mass_matrix(ref, x - h * e[k])) / (2 * h) for k in range(6)]
        bdot = sum(db[k] * xd[k] for k in range(6))
        dtdx = np.array([0.5 * xd @ db[k] @ xd for k in range(6)])
        assert _rel(bias, bdot @ xd - dtdx) < 1e-7


def test_zero_leg_inertia_equals_approximate_open_chain(case):
    """Spec 3b: with cylinder_com = piston_com = 0 and zero leg inertias, the exact model is the
    approximate one (pistons as point masses at b_i on the platform, cylinders fixed at a_i)."""
    model, _, states = case
    zero = (0.0,) * 6
    legs = replace(model.legs, exact=replace(model.legs.exact, cylinder_com=0.0, piston_com=0.0,
                                             cylinder_inertia=zero, piston_inertia=zero))
    reduced = replace(model, legs=legs)
    ref = ex.build(reduced)
    pm, _ = pinocchio_reference.build(reduced)
    data = pm.createData()
    for x, xd, y in states:
        m = pin.crba(pm, data, x)
        m = np.triu(m) + np.triu(m, 1).T
        assert _rel(ex.mass_matrix(ref, x), m) < 1e-12
        assert _rel(ex.gravity(ref, x), pin.computeGeneralizedGravity(pm, data, x)) < 1e-12
        assert _rel(ex.inverse_dynamics(ref, x, xd, y), pin.rnea(pm, data, x, xd, y)) < 1e-12
        gamma = pin.rnea(pm, data, x, xd, y)
        assert _rel(ex.forward_dynamics(ref, x, xd, gamma), y) < 1e-11


def test_flipping_cardan_axes_flips_ixz_iyz(case):
    """Spec 3b: -c_i turns the leg frame by pi about z_l, i.e. negates the leg inertias' Ixz, Iyz."""
    model, ref, states = case
    exact = model.legs.exact
    flip = lambda i: (*i[:4], -i[4], -i[5])  # noqa: E731
    flipped_axes = replace(model, legs=replace(model.legs, exact=replace(
        exact, cardan_axes=tuple(tuple(-v for v in c) for c in exact.cardan_axes))))
    flipped_inertias = replace(model, legs=replace(model.legs, exact=replace(
        exact, cylinder_inertia=flip(exact.cylinder_inertia), piston_inertia=flip(exact.piston_inertia))))
    ref_a, ref_i = ex.build(flipped_axes), ex.build(flipped_inertias)
    for x, xd, y in states:
        assert _rel(ex.mass_matrix(ref_a, x), ex.mass_matrix(ref_i, x)) < 1e-12
        assert _rel(ex.inverse_dynamics(ref_a, x, xd, y), ex.inverse_dynamics(ref_i, x, xd, y)) < 1e-12


def test_benchmark_params_layout(case):
    """tricept/bench/exact.py's PARAMS text, in the order bench_pinocchio_exact.cpp reads it."""
    from tricept.bench.exact import PARAMS_TAG, pinocchio_exact_params

    model, _, _ = case
    tag, *numbers = pinocchio_exact_params(model).split()
    assert tag == PARAMS_TAG
    values = np.array(numbers, float)
    assert values.size == 3 + 1 + 6 * 10 + 3 * 9 + 8 + 8
    assert list(values[:3]) == list(model.gravity) and values[3] == model.geometry.wrist_offset
    legs = values[64:91].reshape(3, 9)
    assert np.array_equal(legs[:, 6:], np.array(model.legs.exact.cardan_axes))
    assert np.array_equal(legs[:, :3], np.array(model.geometry.base_joints))
    assert values[91] == model.legs.cylinder_mass and values[99] == model.legs.piston_mass
    assert values[100] == model.legs.exact.piston_com
