"""The stability bounds that refuse a time step or a gain up front (tricept.model.stability) are the
loops' own: checked against the linear recurrences and against the C harness's closed loop."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.conftest import harness_of
from tricept.errors import InputError
from tricept.io.scenario import load_scenario, rotation_loop, translation_loop
from tricept.model import stability
from tricept.native import sim_run
from tricept.native.harness_lib import HarnessError
from tricept.native.sim_run import run_simulation


def _loop(kc=0.0, dc=0.0, w=None):
    n = np.array([0.0, 0.0, -1.0])
    return stability.Loop(np.full(3, 2500.0), np.full(3, 100.0), np.full(3, 5.0), np.full(3, 300.0),
                          np.full(3, 1000.0), kc * np.outer(n, n), dc * np.outer(n, n),
                          None if w is None else w * np.eye(3))


def test_a_slow_stable_loop_is_not_refused_and_a_hopeless_one_is_named():
    soft = stability.Loop(np.full(3, 2500.0), np.full(3, 100.0), np.full(3, 5.0), np.full(3, 300.0),
                          np.full(3, 1e-4), np.zeros((3, 3)), np.zeros((3, 3)))
    assert stability.stable(soft, 1e-3) and stability.max_stable_dt(soft) > 0.019
    # A barely damped inner loop against a contact damping far above the impedance's: unstable
    # in continuous time, so at every time step.
    weak = stability.Loop(np.full(3, 6e4), np.full(3, 0.0127), np.full(3, 1.1e4), np.full(3, 7.4e4),
                          np.full(3, 5e4), np.diag([0.0, 0.0, 0.11]), np.diag([0.0, 0.0, 6.4e4]))
    assert not stability.stable(weak, 1e-3) and stability.max_stable_dt(weak) == 0.0


def test_the_plant_map_is_exact_for_an_infinitely_heavy_robot():
    """Without inertia the within-period contact term vanishes and RK4 integrates the held
    acceleration exactly: p' = p + dt v + dt^2/2 u."""
    loop = _loop(5e4, 100.0)
    plant = stability._plant_map(loop, 0.01)
    dt = 0.01
    want = np.hstack([np.eye(3), dt * np.eye(3), 0.5 * dt * dt * np.eye(3)])
    assert np.allclose(plant[0:3], want, atol=1e-15)


def test_the_free_inner_loop_bound_is_the_closed_form_one():
    """Without contact the binding constraint is the inner loop's: Jury's test on the double
    integrator under zero-order hold gives dt < min(2 / kd, 2 kd / kp)."""
    assert stability.max_stable_dt(_loop()) == pytest.approx(min(2 / 100, 2 * 100 / 2500), rel=2e-4)


@pytest.mark.parametrize("kc,dc,w", [(0.0, 0.0, None), (5e4, 0.0, None), (5e4, 100.0, None), (2e5, 500.0, None),
                                    (5e4, 100.0, 0.05)])
def test_the_bisection_finds_where_the_recurrence_starts_to_grow(kc, dc, w):
    loop = _loop(kc, dc, w)
    bound = stability.max_stable_dt(loop)
    z0 = np.random.default_rng(0).normal(size=12)
    for factor, grows in ((0.97, False), (1.03, True)):
        m = stability.loop_matrix(loop, factor * bound)
        z, log_gain = z0 / np.linalg.norm(z0), 0.0
        for _ in range(20000):
            z = m @ z
            log_gain += np.log(np.linalg.norm(z))
            z /= np.linalg.norm(z)
        assert (log_gain > 0) == grows, (factor, log_gain)


def test_cldk_gain_bound():
    assert stability.cldk_gain_bound(1e-3) == pytest.approx(2000.0)
    jinv = np.diag([1.0, 2.0, 0.5])
    assert stability.cldk_gain_bound(1e-3, jinv) == pytest.approx(2000.0 / 4.0)


def _swing(harness, sc, dt, monkeypatch) -> float:
    """The contact force's peak-to-peak over the last tenth of the run at ``dt``, the up-front
    check bypassed; infinity if the run fails."""
    monkeypatch.setattr(sim_run, "check_contact_period", lambda *args: None)
    try:
        columns, rows = run_simulation(harness, dataclasses.replace(sc, dt=dt))
    except HarnessError:
        return float("inf")
    fz = rows[:, columns.index("fz")]
    return float(np.ptp(fz[-len(fz) // 10:]))


def test_free_motion_bound_is_the_harness_threshold(shipped_model, monkeypatch):
    """Out of contact the bound is exact: the C closed loop of the shipped free-space task
    reaches its target at 0.98 of it and fails or swings at 1.05 of it."""
    sc = load_scenario("free", shipped_model)
    bound = min(stability.max_stable_dt(translation_loop(sc.gains, sc.impedance, substeps=sc.substeps)),
                stability.max_stable_dt(rotation_loop(sc.gains, sc.impedance, sc.substeps)))
    assert bound == pytest.approx(0.02, rel=1e-3)
    harness = harness_of(shipped_model)
    monkeypatch.setattr(sim_run, "check_contact_period", lambda *args: None)
    columns, rows = run_simulation(harness, dataclasses.replace(sc, dt=0.98 * bound))
    p = rows[-1, [columns.index(k) for k in ("px", "py", "pz")]]
    assert np.max(np.abs(p - np.array(sc.target_position))) < 1e-6
    with pytest.raises(HarnessError):
        run_simulation(harness, dataclasses.replace(sc, dt=1.05 * bound))


def test_contact_bound_against_the_harness(shipped_model, monkeypatch):
    """In contact, with the robot's inertia at the initial and target poses: the C closed loop
    of the push task settles at 0.9 of the bound (force swing over the last tenth below 1e-6 N)
    and oscillates without settling at 1.3 of it (more than 1 N). Measured: it still settles at
    1.1 of the bound and swings by 125 N at 1.2, so the model is conservative by 10-20 %."""
    sc = load_scenario("push", shipped_model)
    harness = harness_of(shipped_model)
    ws = [sim_run.translational_inverse_inertia(harness, x) for x in (sc.x0, sc.target_x)]
    bound = min(stability.max_stable_dt(translation_loop(sc.gains, sc.impedance, sc.planes[0], w, sc.substeps))
                for w in ws)
    without_inertia = stability.max_stable_dt(translation_loop(sc.gains, sc.impedance, sc.planes[0], None,
                                                               sc.substeps))
    assert without_inertia < bound < 0.02  # the robot's own inertia relaxes the contact bound
    assert _swing(harness, sc, 0.9 * bound, monkeypatch) < 1e-6
    assert _swing(harness, sc, 1.3 * bound, monkeypatch) > 1.0
    with pytest.raises(InputError, match=r"simulation.dt: .* in contact with environment.planes\[0\] unstable"):
        monkeypatch.undo()
        run_simulation(harness, dataclasses.replace(sc, dt=1.01 * bound))
