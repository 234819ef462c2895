"""The stability bounds that refuse a time step or a gain up front (tricept.stability) are the
loops' own: checked against the linear recurrences and against the C harness's closed loop."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tricept import stability
from tricept.harness_lib import load_harness
from tricept.scenario import load_scenario, rotation_loop, translation_loop
from tricept.sim_run import run_simulation


def _loop(kc=0.0, dc=0.0):
    n = np.array([0.0, 0.0, -1.0])
    return stability.Loop(np.full(3, 2500.0), np.full(3, 100.0), np.full(3, 5.0), np.full(3, 300.0),
                          np.full(3, 1000.0), kc * np.outer(n, n), dc * np.outer(n, n))


def test_the_free_inner_loop_bound_is_the_closed_form_one():
    """Without contact the binding constraint is the inner loop's: Jury's test on the double
    integrator under zero-order hold gives dt < min(2 / kd, 2 kd / kp)."""
    assert stability.max_stable_dt(_loop()) == pytest.approx(min(2 / 100, 2 * 100 / 2500), rel=2e-4)


@pytest.mark.parametrize("kc,dc", [(0.0, 0.0), (5e4, 0.0), (5e4, 100.0), (2e5, 500.0)])
def test_the_bound_separates_decaying_from_growing_recurrences(kc, dc):
    loop = _loop(kc, dc)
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


def test_the_harness_closed_loop_settles_inside_the_bound_and_oscillates_beyond(shipped_model):
    """The C simulation of the shipped push task: at 0.8 of the predicted bound the contact
    force settles (its oscillation over the last tenth below 1e-6 N); at 1.5 times the bound it
    keeps oscillating by more than 1 N. (Measured: the true threshold lies between 1.05 and 1.2
    times the predicted one; the model leaves out the CLDK's lag and the robot's own inertia.)"""
    sc = load_scenario("push", shipped_model)
    bound = min(stability.max_stable_dt(translation_loop(sc.gains, sc.impedance, sc.planes)),
                stability.max_stable_dt(rotation_loop(sc.gains, sc.impedance)))
    harness = load_harness(shipped_model)
    swing = {}
    for factor in (0.8, 1.5):
        columns, rows = run_simulation(harness, dataclasses.replace(sc, dt=factor * bound))
        fz = rows[:, columns.index("fz")]
        swing[factor] = float(np.ptp(fz[-len(fz) // 10:]))
    assert swing[0.8] < 1e-6 and swing[1.5] > 1.0, swing
