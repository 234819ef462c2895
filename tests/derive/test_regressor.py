"""The dynamics linear in the inertial parameters (derive/regressor.py, spec section 5).

Tolerances: ``Y pi`` and ``Y_b pi_b`` against the model's inverse dynamics to 1e-12 relative
(the issue's target; seen: about 1e-15); the rank of the standard regressor by SVD of its
stacked, column-normalised samples with threshold 1e-10 relative to the largest singular value
(the gap seen is about 1e-2 to 1e-16); Pinocchio's joint-torque regressor to 1e-12; base
parameters from noise-free data by least squares to 1e-6 relative (seen: about 1e-12). The
models: the shipped, asymmetric and irregular ones (exact leg keys: the regressors are the
exact model's), two without the exact keys (the approximate model's), and a hold-out model
whose bodies have random, general inertial parameters.
"""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from tests.conftest import ASYMMETRIC, ODD_LIMITS, ROOT, WIDE_STROKE
from tricept.codegen.table import build_named
from tricept.derive import parameters as params
from tricept.derive import regressor as rg
from tricept.model import Body, load_model
from tricept.model.loader import _inertia as model_inertia
from tricept.model.sampling import random_configurations

RANK_THRESHOLD = 1e-10


def _hold_out():
    """The asymmetric model with every body's centre of mass and inertia made general."""
    model = load_model(ASYMMETRIC)
    rng = np.random.default_rng(314)
    bodies = {}
    for name, body in model.bodies.items():
        # Principal moments s2 + s3, s1 + s3, s1 + s2 of positive second moments s (a physical
        # body: the triangle inequality holds), about randomly turned principal axes.
        second = rng.uniform(0.005, 0.03, 3)
        axes = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        inertia = axes @ np.diag(second.sum() - second) @ axes.T
        six = (inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2])
        model_inertia([float(v) for v in six], f"holdout.{name}.inertia")  # the model file's checks, triangle inequality included
        com = rng.uniform(-0.08, 0.08, 3)
        bodies[name] = Body(body.mass * rng.uniform(0.7, 1.3), tuple(com), six)
    return replace(model, name="holdout", bodies=bodies)


def _models():
    shipped = load_model(None)
    return {
        "shipped": shipped,
        "asymmetric": load_model(ASYMMETRIC),
        "irregular": load_model(ROOT / "tests" / "models" / "irregular.toml"),
        "wide_stroke": load_model(WIDE_STROKE),
        "odd_limits": load_model(ODD_LIMITS),
        "shipped_approximate": replace(shipped, legs=replace(shipped.legs, exact=None)),
        "holdout": _hold_out(),
    }


MODELS = _models()


@pytest.fixture(scope="module", params=sorted(MODELS))
def case(request):
    model = MODELS[request.param]
    reference = "exact_inverse_dynamics" if model.legs.exact is not None else "inverse_dynamics"
    fs = build_named(model, "regressor", "base_regressor", "inverse_dynamics_param", "mass_matrix_param",
                     "gravity_param", reference, reference.replace("inverse_dynamics", "mass_matrix"),
                     reference.replace("inverse_dynamics", "gravity"))
    return model, fs, reference


def _states(model, n, seed):
    rng = np.random.default_rng(seed)
    xs = random_configurations(model, n, rng)
    return [(x, rng.uniform(-2, 2, 6), rng.uniform(-8, 8, 6)) for x in xs]


def _rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    a = a.reshape(b.shape)  # a column DM against a flat array must not broadcast
    return float(np.max(np.abs(a - b)) / max(1e-300, np.max(np.abs(b))))


def test_both_regressors_give_the_inverse_dynamics(case):
    model, fs, reference = case
    pi, pi_b = params.standard_values(model), rg.base_parameters(model).values
    worst = [0.0, 0.0]
    for x, xd, y in _states(model, 200, 1):
        gamma = np.array(fs[reference](x, xd, y)).ravel()
        worst[0] = max(worst[0], _rel(np.array(fs["regressor"](x, xd, y)) @ pi, gamma))
        worst[1] = max(worst[1], _rel(np.array(fs["base_regressor"](x, xd, y)) @ pi_b, gamma))
    assert worst[0] <= 1e-12 and worst[1] <= 1e-12, worst


def test_param_functions_equal_the_model_functions_at_its_parameters(case):
    model, fs, reference = case
    pi_b = rg.base_parameters(model).values
    mass, gravity = reference.replace("inverse_dynamics", "mass_matrix"), reference.replace("inverse_dynamics", "gravity")
    for x, xd, y in _states(model, 50, 2):
        assert _rel(fs["inverse_dynamics_param"](x, xd, y, pi_b), fs[reference](x, xd, y)) <= 1e-12
        assert _rel(fs["mass_matrix_param"](x, pi_b), fs[mass](x)) <= 1e-12
        assert _rel(fs["gravity_param"](x, pi_b), fs[gravity](x)) <= 1e-12


def test_param_functions_are_the_base_regressor_times_any_parameters(case):
    """Linear in pi_b, for parameters that are not the model's: Y_b pi_b, B from y = unit
    vectors, g at rest."""
    model, fs, _ = case
    rng = np.random.default_rng(3)
    n_b = rg.base_parameters(model).size
    for x, xd, y in _states(model, 20, 4):
        pi_b = rng.normal(size=n_b)
        y_b = np.array(fs["base_regressor"](x, xd, y))
        assert _rel(fs["inverse_dynamics_param"](x, xd, y, pi_b), y_b @ pi_b) <= 1e-12
        b = np.column_stack([np.array(fs["base_regressor"](x, np.zeros(6), e)) @ pi_b
                             - np.array(fs["base_regressor"](x, np.zeros(6), np.zeros(6))) @ pi_b for e in np.eye(6)])
        assert _rel(fs["mass_matrix_param"](x, pi_b), b) <= 1e-11
        assert _rel(fs["gravity_param"](x, pi_b), np.array(fs["base_regressor"](x, np.zeros(6), np.zeros(6))) @ pi_b) <= 1e-12


def _stacked(model, f, n=80, seed=5):
    rows = [np.array(f(x, xd, y)) for x, xd, y in _states(model, n, seed)]
    return np.vstack(rows)


def test_base_regressor_has_full_rank_and_n_b_is_the_rank_of_the_full_regressor(case):
    model, fs, _ = case
    n_b = rg.base_parameters(model).size
    full, base = _stacked(model, fs["regressor"]), _stacked(model, fs["base_regressor"])
    norms = np.linalg.norm(full, axis=0)
    s_full = np.linalg.svd(full[:, norms > 0] / norms[norms > 0], compute_uv=False)
    rank = int(np.sum(s_full > RANK_THRESHOLD * s_full[0]))
    s_base = np.linalg.svd(base / np.linalg.norm(base, axis=0), compute_uv=False)
    assert base.shape[1] == n_b == rank, (n_b, rank, s_full[max(0, rank - 2):rank + 2])
    assert s_base[-1] > 1e-6 * s_base[0], s_base[-1] / s_base[0]  # full column rank, well clear of the threshold


def test_base_parameters_from_noise_free_data_by_least_squares(case):
    model, fs, reference = case
    base = rg.base_parameters(model)
    states = _states(model, 60, 6)
    w = np.vstack([np.array(fs["base_regressor"](*s)) for s in states])
    gamma = np.concatenate([np.array(fs[reference](*s)).ravel() for s in states])
    estimate = np.linalg.lstsq(w, gamma, rcond=None)[0]
    floor = 1e-6 * np.max(np.abs(base.values))
    assert np.max(np.abs(estimate - base.values) / np.maximum(np.abs(base.values), floor)) <= 1e-6


def test_base_parameters_are_the_regrouping_combinations(case):
    """pi_b = K pi, and K's rows are what the header and the docs call their definitions."""
    model, _, _ = case
    base = rg.base_parameters(model)
    assert np.allclose(base.matrix @ params.standard_values(model), base.values, rtol=0, atol=1e-13)
    assert len(base.definitions) == base.size == len(set(base.names))


def test_payload_delta_equals_a_model_carrying_it():
    """pi_b + delta(payload) is the pi_b of the model file whose wrist3 carries the payload."""
    model = MODELS["holdout"]
    mass, com, inertia = 2.5, np.array([0.02, -0.01, 0.12]), np.array([0.004, 0.005, 0.003, 1e-4, -2e-4, 3e-4])
    f = build_named(model, "payload_base_params")["payload_base_params"]
    delta = np.array(f(mass, com, inertia)).ravel()
    w3 = model.body("wrist3")
    total = w3.mass + mass
    c = (w3.mass * np.array(w3.com) + mass * com) / total
    i_about = lambda body_mass, body_com, body_i: body_i + params.point_inertia(body_mass, np.asarray(body_com) - c)
    i_total = i_about(w3.mass, w3.com, w3.inertia_matrix()) + i_about(mass, com, Body(0, (0, 0, 0), tuple(inertia)).inertia_matrix())
    carried = replace(model, bodies={**model.bodies, "wrist3": Body(total, tuple(c), (
        i_total[0, 0], i_total[1, 1], i_total[2, 2], i_total[0, 1], i_total[0, 2], i_total[1, 2]))})
    want = rg.base_parameters(carried).values - rg.base_parameters(model).values
    assert np.max(np.abs(delta - want)) <= 1e-12 * max(1.0, np.max(np.abs(want)))
    assert np.max(np.abs(delta)) > 0.1  # the payload changes pi_b: the test above can fail


@pytest.mark.parametrize("name", ["wide_stroke", "shipped_approximate", "holdout_approximate"])
def test_standard_regressor_is_pinocchios_on_the_equivalent_chain(name):
    """Approximate model: Pinocchio's joint-torque regressor of the chain (tests/pinocchio_reference.py,
    body frames = the spec's) after the mapping: the six arm bodies' columns are Pinocchio's
    (same parameters, same order: m, m c, inertia about the joint frame's origin); piston.m's column
    is the platform's columns times a unit point mass at each b_i; cylinder.m's is zero."""
    pin = pytest.importorskip("pinocchio")
    from tests import pinocchio_reference

    model = MODELS["holdout"] if name == "holdout_approximate" else MODELS[name]
    model = replace(model, legs=replace(model.legs, exact=None))
    pm, _ = pinocchio_reference.build(model)
    data = pm.createData()
    ours = build_named(model, "regressor")["regressor"]
    names = params.standard_names(model)
    mapping = np.zeros((60, len(names)))
    mapping[:, :60] = np.eye(60)
    platform = slice(20, 30)
    for b in model.geometry.platform_joints:
        mapping[platform, names.index("piston.m")] += params.to_vector(1.0, np.array(b), params.point_inertia(1.0, b))
    worst = 0.0
    for x, xd, y in _states(model, 40, 7):
        y_pin = pin.computeJointTorqueRegressor(pm, data, x, xd, y)
        worst = max(worst, _rel(np.array(ours(x, xd, y)), y_pin @ mapping))
    assert worst <= 1e-12, worst


def test_the_generated_header_carries_pi_and_pi_b(compiled_shipped):
    header = (compiled_shipped.tree / "tricept.h").read_text()
    base = rg.base_parameters(compiled_shipped.model)
    assert f"#define TRICEPT_N_BASE_PARAMS {base.size}" in header
    assert f"#define TRICEPT_N_PARAMS {len(params.standard_names(compiled_shipped.model))}" in header
    for name, definition in zip(base.names, base.definitions):
        assert f"{name} = {definition}" in header


def test_candidates_without_the_regrouping_would_be_rank_deficient():
    """The elimination is needed and does something: the regrouped candidates include columns that
    no state can see (the first joint's inertia across its axis), which it drops."""
    model = MODELS["shipped"]
    base = rg.base_parameters(model)
    assert base.dropped and len(rg.candidates(model).labels) == base.size + len(base.dropped) + len(base.combined)
    x, xd, y, theta = (ca.SX.sym(n, k) for n, k in (("x", 6), ("xd", 6), ("y", 6), ("t", len(rg.candidates(model).labels))))
    f = ca.Function("yt", [x, xd, y], [ca.jacobian(rg.candidate_inverse_dynamics(model, x, xd, y, theta), theta)])
    w = _stacked(model, f)
    assert np.linalg.matrix_rank(w / np.maximum(np.linalg.norm(w, axis=0), 1e-300)) == base.size < w.shape[1]
