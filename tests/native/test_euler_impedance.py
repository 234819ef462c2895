"""The Euler-angle rotational impedance (the classical baseline of docs/impedance.md) and the
comparison with the quaternion form (19).

The rate maps are checked against their definition, ``omega = vee(Rdot R^T)``, by finite
differences, and against the closed forms the doc prints; the closed loop's statics against an
independent Newton solve of ``K_o phi = T^T(phi) mu_c`` written from those closed forms.
"""

from __future__ import annotations

import numpy as np
import pytest

from tricept.analysis import impedance_study as st
from tricept.codegen.table import build_function, function_spec
from tricept.io.scenario import ORIENTATION_FORMS
from tricept.model.pose import quat_to_rot, rot_to_quat, rot_x, rot_y, rot_z
from tricept.model.validate import ValidationError
from tricept.native.harness_lib import ORIENTATION_FORMS as C_FORMS
from tricept.native.harness_lib import load_harness

ROT = {"x": rot_x, "y": rot_y, "z": rot_z}


def closed_form_t(convention: str, phi) -> np.ndarray:
    """The rate maps as docs/impedance.md prints them."""
    s1, c1, s2, c2 = np.sin(phi[0]), np.cos(phi[0]), np.sin(phi[1]), np.cos(phi[1])
    if convention == "zyz":
        return np.array([[0, -s1, c1 * s2], [0, c1, s1 * s2], [1, 0, c2]])
    return np.array([[0, -s1, c1 * c2], [0, c1, s1 * c2], [1, 0, -s2]])


def euler_rotation(convention: str, phi) -> np.ndarray:
    a = convention
    return ROT[a[0]](phi[0]) @ ROT[a[1]](phi[1]) @ ROT[a[2]](phi[2])


@pytest.fixture(scope="module")
def functions(shipped_model):
    return {c: build_function(shipped_model, function_spec(f"euler_{c}_impedance")) for c in ("zyz", "zyx")}


@pytest.fixture(scope="module")
def harness(shipped_model):
    return load_harness(shipped_model)


@pytest.mark.parametrize("convention", ["zyz", "zyx"])
def test_rate_map_is_the_angular_velocity_of_the_rotation(functions, convention):
    f = functions[convention]
    rng = np.random.default_rng(3)
    h = 1e-6
    for _ in range(50):
        phi, phidot = rng.uniform(-np.pi, np.pi, 3), rng.normal(size=3)
        r, t, t_dot_phidot = (np.array(v) for v in f(phi, phidot))
        assert np.allclose(r, euler_rotation(convention, phi), atol=1e-14)
        assert np.allclose(t, closed_form_t(convention, phi), atol=1e-14)
        # omega = vee(Rdot R^T), by central differences along phidot.
        rdot = (euler_rotation(convention, phi + h * phidot) - euler_rotation(convention, phi - h * phidot)) / (2 * h)
        w = rdot @ r.T
        assert np.max(np.abs(w + w.T)) < 1e-8  # skew-symmetric
        assert np.allclose(t @ phidot, [w[2, 1], w[0, 2], w[1, 0]], atol=1e-8)
        tdot = (closed_form_t(convention, phi + h * phidot) - closed_form_t(convention, phi - h * phidot)) / (2 * h)
        assert np.allclose(t_dot_phidot.ravel(), tdot @ phidot, atol=1e-8)
        det = -np.sin(phi[1]) if convention == "zyz" else -np.cos(phi[1])
        assert abs(np.linalg.det(t) - det) < 1e-14


def test_the_forms_are_the_c_enum_in_order():
    assert tuple(C_FORMS) == ORIENTATION_FORMS
    assert [C_FORMS[f] for f in ORIENTATION_FORMS] == [0, 1, 2]


def test_scenario_key_defaults_and_refuses_unknown_forms(shipped_model):
    data = st.scenario_data("free")
    from tricept.io.scenario import parse_scenario

    assert parse_scenario(data, shipped_model).orientation == "quaternion"
    assert st.variant(shipped_model, "free", "euler_zyx").orientation == "euler_zyx"
    with pytest.raises(ValidationError) as exc:
        st.variant(shipped_model, "free", "euler_zxy")
    text = "\n".join(exc.value.problems)
    assert "impedance.orientation" in text and "'euler_zyx'" in text and "euler_zxy" in text


def test_without_a_wrench_every_form_tracks_identically(harness, shipped_model):
    """The impedance state is the deviation of c from d: without a wrench it stays zero in every
    form, so the runs are the same to the last bit of the compliant frame. (On the same code path:
    the quaternion form's generated whole-cycle pass rounds differently, tests/native/test_fused_control.py.)"""
    runs = {f: st.simulate(harness, st.variant(shipped_model, "free", f)) for f in ORIENTATION_FORMS}
    runs["quaternion"] = st.Run(dict(zip(*_separate(harness, st.variant(shipped_model, "free", "quaternion")))),
                                runs["quaternion"].scenario)
    ref = runs["quaternion"].series("qcw", "qcx", "qcy", "qcz", "px", "py", "pz", "tau1", "tau4")
    for form in ("euler_zyz", "euler_zyx"):
        other = runs[form].series("qcw", "qcx", "qcy", "qcz", "px", "py", "pz", "tau1", "tau4")
        assert np.max(np.abs(other - ref)) < 1e-12, form
        assert np.max(np.abs(runs[form].series("mux_el", "muy_el", "muz_el"))) == 0


def _separate(harness, sc):
    """(names, columns) of a run on the controller's separate passes."""
    from tricept.native.sim_run import run_simulation

    names, rows = run_simulation(harness, sc, separate_passes=True)
    return names, [rows[:, i] for i in range(rows.shape[1])]


def _newton_equilibrium(convention, k, mu_d, phi0):
    """phi with K phi = T^T(phi) mu_c, mu_c = R(phi) mu_d (mu_d: the moment in the desired frame,
    since R_c = R_d R(phi)^T), by Newton with a finite-difference Jacobian."""
    def residual(phi):
        return k * phi - closed_form_t(convention, phi).T @ (euler_rotation(convention, phi) @ mu_d)

    phi = np.array(phi0, float)
    for _ in range(50):
        r = residual(phi)
        if np.max(np.abs(r)) < 1e-13:
            break
        jac = np.column_stack([(residual(phi + 1e-7 * e) - residual(phi - 1e-7 * e)) / 2e-7 for e in np.eye(3)])
        phi = phi - np.linalg.solve(jac, r)
    assert np.max(np.abs(residual(phi))) < 1e-11
    return phi


@pytest.mark.parametrize("form", ["euler_zyx", "euler_zyz"])
def test_static_moment_settles_on_the_euler_equilibrium(harness, shipped_model, form):
    convention = form.split("_")[1]
    mu_d = np.array([12.0, -9.0, 15.0])
    res = st.moment_response(harness, shipped_model, form, mu_d)
    run = res["run"]
    # Start Newton from the simulated state's rotation, read as Euler angles by a generic fit.
    q_d = np.array(run.scenario.target_orientation)
    r_rel = quat_to_rot(run.quat()).T @ quat_to_rot(q_d)  # R_c^T R_d = R(phi), tool = compliant frame
    best = None
    for start in np.random.default_rng(0).uniform(-np.pi, np.pi, (200, 3)):
        if best is None or np.linalg.norm(euler_rotation(convention, start) - r_rel) < \
                np.linalg.norm(euler_rotation(convention, best) - r_rel):
            best = start
    phi = _newton_equilibrium(convention, 50.0, mu_d, best)
    r_eq = quat_to_rot(q_d) @ euler_rotation(convention, phi).T
    angle, _ = st.rotation_from(rot_to_quat(r_eq), run.quat())
    assert angle < 1e-7, angle
    assert res["elastic_moment_error"] < 1e-6 * np.linalg.norm(mu_d)


def test_quaternion_form_turns_about_each_eigenvector_by_asin(harness, shipped_model):
    for r in st.eigenvector_case(harness, shipped_model, "quaternion"):
        assert r["error_vs_asin"] < 1e-6, r
        assert r["misalignment"] < 1e-6, r


def test_general_axis_quaternion_aligned_euler_not(harness, shipped_model):
    out = {f: st.moment_response(harness, shipped_model, f, [12.0, -9.0, 15.0]) for f in ORIENTATION_FORMS}
    assert out["quaternion"]["misalignment"] < 1e-6
    assert abs(out["quaternion"]["angle"] - np.arcsin(np.linalg.norm([12.0, -9.0, 15.0]) / 50)) < 1e-6
    assert out["euler_zyx"]["misalignment"] > 1e-2 and out["euler_zyz"]["misalignment"] > 0.1


def test_zyz_does_not_comply_about_x_at_its_singularity(harness, shipped_model):
    """At phi = 0 the ZYZ rate map has no column about x: a moment about x moves nothing, while
    one about y turns the tool by exactly mu / gamma_2 (linear in phi_2)."""
    about_x = st.moment_response(harness, shipped_model, "euler_zyz", [15.0, 0.0, 0.0])
    assert about_x["angle"] < 1e-9
    about_y = st.moment_response(harness, shipped_model, "euler_zyz", [0.0, 15.0, 0.0])
    assert abs(about_y["angle"] - 15.0 / 50.0) < 1e-6
    quat = st.moment_response(harness, shipped_model, "quaternion", [15.0, 0.0, 0.0])
    assert abs(quat["angle"] - np.arcsin(15.0 / 50.0)) < 1e-6


def test_tilted_surface_only_the_euler_forms_twist_about_the_stiff_normal(harness, shipped_model):
    res = {f: st.tilted_response(harness, shipped_model, f) for f in ORIENTATION_FORMS}
    expected_force = 1000.0 * 50000.0 * 0.03 / 51000.0
    for form, r in res.items():
        # Surface point to target along the inward normal: 0.03 m, so springs in series.
        assert abs(r["normal_force"] - expected_force) < 1e-3 * expected_force, form
        assert r["tangential_force"] < 1e-6
    assert abs(res["quaternion"]["twist"]) < 1e-9
    assert abs(res["quaternion"]["tilt"] - np.arcsin(3.0 / 10.0)) < 1e-6
    for form in ("euler_zyz", "euler_zyx"):
        assert abs(res[form]["twist"]) > 1e-2, form
        # Ten times the normal's stiffness does not remove the twist: it is not the stiffness'.
        stiffer = st.tilted_response(harness, shipped_model, form, normal_stiffness=2000.0)
        assert abs(stiffer["twist"]) > 0.9 * abs(res[form]["twist"]), form


def test_the_docs_tables_are_the_example_scripts():
    """docs/impedance.md quotes every row of docs/impedance/tables.md, which
    examples/impedance_comparison.py writes: a rerun that changes a number shows here."""
    from tests.conftest import ROOT

    doc = (ROOT / "docs" / "impedance.md").read_text()
    rows = [line for line in (ROOT / "docs" / "impedance" / "tables.md").read_text().splitlines()
            if line.startswith("| ") and not line.startswith(("| form", "| psi", "| ---"))]
    assert len(rows) >= 27
    assert [r for r in rows if r not in doc] == []
