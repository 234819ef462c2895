"""The exact model (legs as rigid bodies, spec section 3b), generated C checked against an
independent Pinocchio closed-chain reference, its own Lagrangian, finite differences of its
energy, the skew-symmetry of Bdot - 2C, energy conservation and FD(ID(y)) = y; and, with zero
leg centres of mass and inertias, against the approximate model term by term.

Tolerances, relative to the largest entry of the reference output (max(1, .) where an output
can vanish):
- against the Pinocchio reference (an independent KKT solve on the 15-joint tree): 1e-9, the
  issue's bar; the two agree to ~1e-13, their round-off;
- Newton-Euler against the expanded Lagrangian, both symbolic: 1e-12 (~1e-15 seen);
- zero leg parameters, exact minus approximate: 1e-12, the issue's bar;
- finite differences: central, h = 1e-5: truncation and round-off ~1e-9 on outputs ~1e2, bars
  stated per test; T is exactly quadratic in xdot, so its second difference is exact at h = 0.5;
- energy of the free motion under RK4 at dt = 2.5e-4 s over 1 s: the method's error, ~dt^4 times
  the motion's time scales, measured ~1e-9 relative; bar 1e-7.
"""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from tests import pinocchio_exact_reference as ref
from tricept.codegen.table import build_function, function_spec, function_specs
from tricept.derive import dynamics as dyn
from tricept.derive import legs, rnea
from tricept.derive.dynamics import EXACT
from tricept.model import cardan_angles_deg
from tricept.model.sampling import random_configurations

H = 1e-5


def _a(v) -> np.ndarray:
    return np.array(v, dtype=float)


def _rel(a, b) -> float:
    a, b = _a(a).ravel(order="F"), _a(b).ravel(order="F")
    assert a.shape == b.shape, (a.shape, b.shape)
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))


@pytest.fixture(scope="module")
def states(compiled):
    rng = np.random.default_rng(77)
    xs = random_configurations(compiled.model, 200, rng)
    return xs, rng.uniform(-1.5, 1.5, (200, 6)), rng.uniform(-5, 5, (200, 6))


def test_exact_functions_are_generated_only_with_the_exact_keys(model):
    names = {s.suffix for s in function_specs(model=model)}
    assert {"exact_mass_matrix", "exact_coriolis", "exact_gravity", "exact_inverse_dynamics",
            "exact_forward_dynamics", "exact_energy"} <= names
    bare = replace(model, legs=replace(model.legs, exact=None))
    assert not any(n.startswith("exact_") for n in (s.suffix for s in function_specs(model=bare)))


def test_exact_model_matches_the_pinocchio_closed_chain(compiled, states):
    """Every N_exact_* against Pinocchio's 15-joint tree with the three spherical joints as
    point constraints (tests/pinocchio_exact_reference.py), on 100 states."""
    r = ref.build(compiled.model)
    ext = {s: compiled.external(f"exact_{s}") for s in ("mass_matrix", "gravity", "inverse_dynamics",
                                                       "forward_dynamics", "energy", "coriolis")}
    xs, xds, ys = states
    worst = dict.fromkeys(ext, 0.0)
    e0 = None
    for x, xd, y in zip(xs[:100], xds[:100], ys[:100]):
        b = ref.mass_matrix(r, x)
        worst["mass_matrix"] = max(worst["mass_matrix"], _rel(ext["mass_matrix"](x), b))
        worst["gravity"] = max(worst["gravity"], _rel(ext["gravity"](x), ref.gravity(r, x)))
        gamma = ref.inverse_dynamics(r, x, xd, y)
        worst["inverse_dynamics"] = max(worst["inverse_dynamics"], _rel(ext["inverse_dynamics"](x, xd, y), gamma))
        worst["forward_dynamics"] = max(worst["forward_dynamics"],
                                        _rel(ext["forward_dynamics"](x, xd, gamma), ref.forward_dynamics(r, x, xd, gamma)))
        # C xdot from the reference's bias minus its gravity.
        c_xd = ref.inverse_dynamics(r, x, xd, np.zeros(6)) - ref.gravity(r, x)
        worst["coriolis"] = max(worst["coriolis"], _rel(_a(ext["coriolis"](x, xd)) @ xd, c_xd))
        t, u = (float(v) for v in ext["energy"](x, xd))
        t_ref, u_ref = ref.energy(r, x, xd)
        if e0 is None:
            e0 = u - u_ref  # potential energies agree up to a constant
        worst["energy"] = max(worst["energy"], abs(t - t_ref) / max(1.0, abs(t_ref)),
                              abs(u - u_ref - e0) / max(1.0, abs(u_ref)))
    assert max(worst.values()) <= 1e-9, worst


def test_newton_euler_equals_the_lagrangian(model):
    """The generated form (each leg's d'Alembert force in the RNEA's platform frame) against the
    Euler-Lagrange equations of the exact T - U, expanded by algorithmic differentiation; and the
    legs' closed-form force against its jtimes form."""
    x, xd, y = (ca.SX.sym(n, 6) for n in ("x", "xd", "y"))
    f = ca.Function("f", [x, xd, y], [rnea.inverse_dynamics_rnea(model, x, xd, y, EXACT),
                                      dyn.inverse_dynamics_lagrange_ad(model, x, xd, y, EXACT),
                                      rnea.mass_matrix_crba(model, x, EXACT), dyn.mass_matrix(model, x, EXACT),
                                      legs.generalized_forces(model, x, xd, y)
                                      + rnea.newton_euler(rnea.regroup(rnea.chain(model, EXACT)), model.gravity,
                                                          x, xd, y)])
    rng = np.random.default_rng(5)
    for xv in random_configurations(model, 100, rng):
        ne, la, b_crba, b_hess, jt = (_a(v) for v in f(xv, rng.uniform(-2, 2, 6), rng.uniform(-5, 5, 6)))
        assert _rel(ne, la) <= 1e-12
        assert _rel(b_crba, b_hess) <= 1e-12
        assert _rel(jt, la) <= 1e-12


def test_mass_matrix_is_symmetric_positive_definite_and_the_hessian_of_t(compiled, states):
    bfun, efun = compiled.external("exact_mass_matrix"), compiled.external("exact_energy")
    xs, xds, _ = states
    eye, h = np.eye(6), 0.5
    for x, xd in zip(xs[:40], xds[:40]):
        b = _a(bfun(x))
        assert np.max(np.abs(b - b.T)) <= 1e-14 * np.max(np.abs(b))
        assert np.linalg.eigvalsh(b)[0] > 0
        fd = np.empty((6, 6))
        for i in range(6):
            for j in range(6):
                def t(v):
                    return float(efun(x, v)[0])
                fd[i, j] = (t(xd + h * eye[i] + h * eye[j]) - t(xd + h * eye[i] - h * eye[j])
                            - t(xd - h * eye[i] + h * eye[j]) + t(xd - h * eye[i] - h * eye[j])) / (4 * h * h)
        assert _rel(fd, b) <= 1e-10


def test_gravity_is_the_gradient_of_the_potential(compiled, states):
    gfun, efun = compiled.external("exact_gravity"), compiled.external("exact_energy")
    xs, _, _ = states
    for x in xs[:60]:
        fd = np.array([(float(efun(x + H * e, np.zeros(6))[1]) - float(efun(x - H * e, np.zeros(6))[1])) / (2 * H)
                       for e in np.eye(6)])
        assert _rel(fd, gfun(x)) <= 1e-7  # |U| ~ 1e3 J: round-off ~eps |U| / H = 2e-8


def test_bdot_minus_two_c_is_skew_symmetric(compiled, states):
    bfun, cfun = compiled.external("exact_mass_matrix"), compiled.external("exact_coriolis")
    xs, xds, _ = states
    for x, xd in zip(xs[:60], xds[:60]):
        b_dot = (_a(bfun(x + H * xd)) - _a(bfun(x - H * xd))) / (2 * H)
        n = b_dot - 2 * _a(cfun(x, xd))
        assert np.max(np.abs(n + n.T)) <= 1e-7 * max(1.0, np.max(np.abs(b_dot)))


def test_inverse_dynamics_is_b_y_plus_c_xdot_plus_g_and_forward_dynamics_inverts_it(compiled, states):
    idf, fdf = compiled.external("exact_inverse_dynamics"), compiled.external("exact_forward_dynamics")
    bfun, cfun, gfun = (compiled.external(f"exact_{s}") for s in ("mass_matrix", "coriolis", "gravity"))
    xs, xds, ys = states
    for x, xd, y in zip(xs, xds, ys):
        gamma = _a(idf(x, xd, y)).ravel()
        explicit = _a(bfun(x)) @ y + _a(cfun(x, xd)) @ xd + _a(gfun(x)).ravel()
        assert _rel(gamma, explicit) <= 1e-12
        assert _rel(fdf(x, xd, gamma), y) <= 1e-9


def _rk4_energy(compiled, x, xd, duration: float, dt: float) -> np.ndarray:
    fdf, efun = compiled.external("exact_forward_dynamics"), compiled.external("exact_energy")
    zero = np.zeros(6)

    def f(s):
        return np.concatenate([s[6:], _a(fdf(s[:6], s[6:], zero)).ravel()])
    s = np.concatenate([x, xd])
    energy = []
    for _ in range(int(round(duration / dt))):
        k1 = f(s)
        k2 = f(s + 0.5 * dt * k1)
        k3 = f(s + 0.5 * dt * k2)
        k4 = f(s + dt * k3)
        s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t, u = (float(v) for v in efun(s[:6], s[6:]))
        energy.append(t + u)
    return np.array(energy)


def test_free_motion_conserves_energy(compiled):
    """Unforced motion from the home pose under gravity: T + U constant to RK4's accuracy."""
    x0 = np.array(compiled.model.home)
    xd0 = np.array([0.3, -0.2, 0.1, 0.8, -0.5, 1.0])
    t, u = (float(v) for v in compiled.external("exact_energy")(x0, xd0))
    energy = _rk4_energy(compiled, x0, xd0, 1.0, 2.5e-4)
    scale = abs(t) + abs(u)
    assert np.max(np.abs(energy - (t + u))) <= 1e-7 * scale, np.max(np.abs(energy - (t + u))) / scale


def _zero_legs(model):
    zero = replace(model.legs.exact, cylinder_com=0.0, piston_com=0.0, cylinder_inertia=(0.0,) * 6,
                   piston_inertia=(0.0,) * 6)
    return replace(model, legs=replace(model.legs, exact=zero))


PAIRS = [("mass_matrix", "exact_mass_matrix"), ("coriolis", "exact_coriolis"), ("gravity", "exact_gravity"),
         ("inverse_dynamics", "exact_inverse_dynamics"), ("forward_dynamics", "exact_forward_dynamics"),
         ("energy", "exact_energy"), ("inverse_dynamics_tau", "exact_inverse_dynamics_tau")]


@pytest.mark.parametrize("approximate,exact", PAIRS, ids=[p[1] for p in PAIRS])
def test_zero_leg_parameters_give_the_approximate_model(model, approximate, exact):
    """With cylinder_com = piston_com = 0 and zero leg inertias, every exact function equals its
    approximate counterpart, output by output (potential energies included: both leave out the
    cylinders' constant share)."""
    zero = _zero_legs(model)
    fa, fe = build_function(zero, function_spec(approximate)), build_function(zero, function_spec(exact))
    rng = np.random.default_rng(3)
    for x in random_configurations(model, 50, rng):
        args = [x, rng.uniform(-1.5, 1.5, 6), rng.uniform(-5, 5, 6), rng.uniform(-50, 50, 6), np.array([1.2])]
        inputs = args[:fa.n_in()]
        for out_a, out_e in zip(fa(*inputs) if fa.n_out() > 1 else [fa(*inputs)],
                                fe(*inputs) if fe.n_out() > 1 else [fe(*inputs)]):
            assert _rel(out_e, out_a) <= 1e-12, (approximate, x)


def test_the_exact_model_differs_from_the_approximate_one(compiled, states):
    """Guard against a test that cannot fail: with the model's leg bodies the two models differ by
    percents on x_p's rows and not at all on the wrist's."""
    ida, ide = compiled.external("inverse_dynamics"), compiled.external("exact_inverse_dynamics")
    xs, xds, ys = states
    rel, wrist = [], []
    for x, xd, y in zip(xs, xds, ys):
        a, e = _a(ida(x, xd, y)).ravel(), _a(ide(x, xd, y)).ravel()
        rel.append(np.linalg.norm(a - e) / np.linalg.norm(e))
        wrist.append(np.max(np.abs(a[3:] - e[3:])) / max(1.0, np.max(np.abs(e))))
    assert np.median(rel) > 0.005 and max(wrist) <= 1e-12


def test_payload_dynamics_is_the_payload_body_alone(compiled, states):
    """B_3 and h_3 of N_payload_dynamics are what the whole model's B and C xdot + g gain when the
    tool and payload body (wrist3) is scaled: the plant's payload error in the simulation."""
    from tricept.codegen.table import build_function, function_spec
    model = compiled.model
    w3 = model.body("wrist3")
    heavier = replace(model, bodies={**model.bodies, "wrist3": replace(w3, mass=1.2 * w3.mass,
                                                                         inertia=tuple(1.2 * v for v in w3.inertia))})
    b_h, id_h = (build_function(heavier, function_spec(s)) for s in ("exact_mass_matrix", "exact_inverse_dynamics"))
    b, idf = compiled.external("exact_mass_matrix"), compiled.external("exact_inverse_dynamics")
    pay = compiled.external("payload_dynamics")
    xs, xds, _ = states
    zero = np.zeros(6)
    for x, xd in zip(xs[:50], xds[:50]):
        b3, h3 = pay(x, xd)
        assert _rel(_a(b(x)) + 0.2 * _a(b3), b_h(x)) <= 1e-12
        assert _rel(_a(idf(x, xd, zero)) + 0.2 * _a(h3), id_h(x, xd, zero)) <= 1e-12


def test_cardan_sines_are_the_distance_to_the_singular_set(compiled, states):
    sines = compiled.external("cardan_sines")
    xs, _, _ = states
    for x in xs[:50]:
        angles = cardan_angles_deg(compiled.model.geometry, compiled.model.legs.exact, x[:3])
        assert np.allclose(_a(sines(x[:3])).ravel(), np.sin(np.radians(angles)), rtol=1e-12, atol=1e-14)


def _singular_pose(model) -> np.ndarray:
    """An x_p (limits ignored) where leg 1's axis lies along its Cardan axis: Newton on
    (alpha, beta) at r fixed for s_1 - a_1 parallel to c_1."""
    from tricept.model import pose
    c = np.array(model.legs.exact.cardan_axes[0])
    basis = np.linalg.svd(c.reshape(1, 3))[2][1:]  # two unit vectors normal to c
    x_p = np.array([0.0, 0.0, 0.4])

    def residual(v):
        lv = pose.leg_vectors(model.geometry, np.array([v[0], v[1], v[2]]))[0]
        return np.concatenate([basis @ lv, [lv @ c - 0.3]])
    for _ in range(50):
        r = residual(x_p)
        jac = np.array([(residual(x_p + 1e-7 * e) - r) / 1e-7 for e in np.eye(3)]).T
        x_p = x_p - np.linalg.lstsq(jac, r, rcond=None)[0]
    assert np.max(np.abs(residual(x_p))) < 1e-9
    return x_p


def test_harness_refuses_a_state_near_the_cardan_singularity(compiled_shipped):
    """th_plant_accel on the exact model: TH_E_SINGULAR within 5 degrees of u_1 = c_1, TH_OK at
    6 degrees (the harness threshold, spec 3b)."""
    import ctypes as C

    from tests.conftest import harness_of
    from tricept.native.harness_lib import as_ptr

    h = harness_of(compiled_shipped.model)
    model = compiled_shipped.model
    singular = _singular_pose(model)
    home = np.array(model.home)
    zero, out = np.zeros(6), np.zeros(6)

    def status(x_p):
        x = np.concatenate([x_p, home[3:]])
        return h.lib.th_plant_accel(C.c_int(1), as_ptr(x), as_ptr(zero), as_ptr(zero), as_ptr(zero), as_ptr(out))

    def angle(x_p):
        return cardan_angles_deg(model.geometry, model.legs.exact, x_p)[0]

    # Walk from the singular pose towards home and find poses at 4 and 6 degrees.
    path = [singular + t * (home[:3] - singular) for t in np.linspace(0, 1, 20001)]
    angles = np.array([angle(p) for p in path])
    four, six = path[int(np.argmax(angles >= 4.0))], path[int(np.argmax(angles >= 6.0))]
    assert status(singular) == 4 and status(four) == 4  # TH_E_SINGULAR
    assert status(six) == 0, (angle(six), math.degrees(0))


def test_flipping_every_cardan_axis_flips_the_leg_products_of_inertia(model):
    """Spec 3b: the sign of c_i picks the Cardan branch; flipping it turns the leg frame by pi
    about z_l, which flips the leg inertias' Ixz and Iyz. So negating every c_i together with the
    Ixz and Iyz of both leg bodies describes the same robot: B and the inverse dynamics agree."""
    def flip(inertia):
        ixx, iyy, izz, ixy, ixz, iyz = inertia
        return (ixx, iyy, izz, ixy, -ixz, -iyz)
    e = model.legs.exact
    flipped = replace(model, legs=replace(model.legs, exact=replace(
        e, cardan_axes=tuple(tuple(-v for v in c) for c in e.cardan_axes),
        cylinder_inertia=flip(e.cylinder_inertia), piston_inertia=flip(e.piston_inertia))))
    only_axes = replace(model, legs=replace(model.legs, exact=replace(
        e, cardan_axes=tuple(tuple(-v for v in c) for c in e.cardan_axes))))
    fs = {k: build_function(v, function_spec("exact_inverse_dynamics"))
          for k, v in (("model", model), ("flipped", flipped), ("only", only_axes))}
    rng = np.random.default_rng(9)
    changed = 0.0
    for x in random_configurations(model, 30, rng):
        args = (x, rng.uniform(-1.5, 1.5, 6), rng.uniform(-5, 5, 6))
        assert _rel(fs["flipped"](*args), fs["model"](*args)) <= 1e-12
        changed = max(changed, _rel(fs["only"](*args), fs["model"](*args)))
    products = any(abs(v) > 0 for v in (*e.cylinder_inertia[4:], *e.piston_inertia[4:]))
    assert (changed > 1e-9) is products, changed  # axes alone matter exactly when Ixz or Iyz do
