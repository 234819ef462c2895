"""Sensor faults in the closed loop (docs/harness.md, "Sensor faults and the supervisor"): the
simulation injects dropouts, stuck values, non-finite values and spikes into the readings, and
the measurement supervisor (harness/src/monitor.c) holds, degrades or stops. Every number comes
from the C harness; the fault times, channels and magnitudes are derived from a fault-free run
and the model's limits."""

from __future__ import annotations

import ctypes as C
import tomllib
from dataclasses import replace

import numpy as np
import pytest

from tests.conftest import harness_of
from tricept.io.scenario import SHIPPED_SCENARIOS, Fault, load_scenario, parse_scenario
from tricept.model.validate import ValidationError
from tricept.native.harness_lib import (MONITOR_CHANNELS, STAGE_MONITOR, TH_E_SENSOR, TH_OK, HarnessError,
                                        MonitorOptions, SimStats, as_ptr)
from tricept.native.sim_run import run_simulation, sim_config

SHORT = 5  # cycles of a short fault window
KINDS = ("dropout", "stuck", "nonfinite", "spike")
WRENCH = MONITOR_CHANNELS[6:]


@pytest.fixture(scope="module")
def harness(shipped_model):
    return harness_of(shipped_model)


@pytest.fixture(scope="module")
def defaults(harness):
    opt = MonitorOptions()
    sc = load_scenario("free", harness.model)
    assert harness.lib.th_monitor_default_options(sc.dt, C.byref(opt)) == TH_OK
    return opt


def run_raw(h, sc):
    """th_sim_run without raising: (status, columns as a dict of the valid rows, stats)."""
    cfg = sim_config(h, sc)
    n = C.c_long()
    h.check(h.lib.th_sim_rows(C.byref(cfg), C.byref(n)), "rows")
    names = h.sim_columns()
    out = np.zeros((n.value, len(names)))
    done, stats = C.c_long(), SimStats()
    st = h.lib.th_sim_run(C.byref(cfg), as_ptr(out), n.value, C.byref(done), C.byref(stats))
    rows = out[:done.value]
    return st, {name: rows[:, i] for i, name in enumerate(names)}, rows, stats


@pytest.fixture(scope="module")
def moving_leg(harness):
    """The free-space task, long enough to pass its fastest point, its fault-free run, and the
    leg and cycle where a leg moves fastest (from the plant's state through k(x_p))."""
    h = harness
    sc = replace(load_scenario("free", h.model), duration=1.2)
    st, col, rows, _ = run_raw(h, sc)
    assert st == TH_OK
    x = rows[:, 34:37]
    q = np.array([np.array(h.functions["ik"](xp)).ravel() for xp in x])
    speed = np.abs(np.diff(q, axis=0)) / sc.dt
    k, leg = np.unravel_index(np.argmax(speed[: len(speed) * 3 // 4]), speed.shape)
    return sc, col, rows, int(leg), int(k), float(speed[k, leg])


def leg_stroke(model) -> float:
    lo, hi = model.limits.leg_length
    return hi - lo


def fault_at(sc, channel: str, kind: str, k0: int, cycles: int, value: float = 0.0) -> Fault:
    """A fault on ``channel`` over cycles k0 .. k0 + cycles - 1 (the window's edges half a cycle off the grid)."""
    return Fault(channel, kind, (k0 - 0.5) * sc.dt, (k0 + cycles - 0.5) * sc.dt, value)


def test_no_fault_no_degradation(harness):
    """Fault-free runs of both shipped scenarios, ideal and with sensor noise, never degrade:
    the supervisor passes the readings through unchanged."""
    for name in ("push", "free"):
        sc = load_scenario(name, harness.model)
        for noisy in (sc, replace(sc, noise_leg_length=2e-6, noise_force=0.5, noise_moment=0.05, noise_seed=3)):
            st, col, rows, stats = run_raw(harness, noisy)
            assert st == TH_OK and stats.degraded_cycles == 0 and stats.sensor_channel == -1, (name, stats.degraded_cycles)
            assert not np.any(col["degraded"]) and not np.any(col["faults"]) and not np.any(col["monitor"])


@pytest.mark.parametrize("kind", KINDS)
def test_a_short_fault_on_a_moving_leg_recovers(harness, defaults, moving_leg, kind):
    sc, base, base_rows, leg, k0, speed = moving_leg
    assert speed * sc.dt > 2 * defaults.noise[leg], "the chosen leg must move more than its noise bound a cycle"
    channel = MONITOR_CHANNELS[leg]
    spike = 0.05 * leg_stroke(harness.model)
    st, col, rows, stats = run_raw(harness, replace(sc, faults=(fault_at(sc, channel, kind, k0, SHORT, spike),)))
    assert st == TH_OK and len(rows) == len(base_rows)
    assert np.all(np.isfinite(rows[:, 14:20])), "tau finite at every row"
    bit = 1 << leg
    degraded = np.nonzero(col["degraded"].astype(int) & bit)[0]
    faulted = np.nonzero(col["faults"].astype(int) & bit)[0]
    assert list(faulted) == list(range(k0, k0 + SHORT))
    # Detected at once (dropout, NaN, spike) or one cycle late (a stuck value equals the truth at first).
    first = k0 + (1 if kind == "stuck" else 0)
    assert list(degraded) == list(range(first, k0 + SHORT)), (kind, degraded)
    assert set(np.unique(col["monitor"])) == {0.0, 1.0}  # normal and hold, never degrade or stop
    assert stats.degraded_channels == bit and stats.degraded_cycles == len(degraded)
    # Tracking at the end as without the fault.
    for name in ("px", "py", "pz", "alpha_hat", "beta_hat", "r_hat"):
        assert abs(col[name][-1] - base[name][-1]) < 1e-6, (name, col[name][-1] - base[name][-1])


@pytest.mark.parametrize("kind", KINDS)
def test_a_long_fault_on_a_moving_leg_stops_within_the_hold_budget(harness, defaults, moving_leg, kind):
    sc, _, _, leg, k0, _ = moving_leg
    channel = MONITOR_CHANNELS[leg]
    spike = 0.05 * leg_stroke(harness.model)
    long_window = 10 * defaults.hold_cycles
    st, col, rows, stats = run_raw(harness, replace(sc, faults=(fault_at(sc, channel, kind, k0, long_window, spike),)))
    assert st == TH_E_SENSOR and stats.stage_last == STAGE_MONITOR and stats.sensor_channel == leg
    detect = 1 if kind == "stuck" else 0
    stop_cycle = k0 + detect + defaults.hold_cycles  # the (hold + 1)-th substitution in a row stops
    assert stats.t_last == pytest.approx(stop_cycle * sc.dt, abs=1e-9), (kind, stats.t_last, stop_cycle * sc.dt)
    assert stats.t_last - (k0 * sc.dt) <= (defaults.hold_cycles + 1) * sc.dt + 1e-9
    # The log before the stop is valid: every row up to the failed cycle, tau finite, held.
    assert len(rows) == stop_cycle and np.all(np.isfinite(rows))
    assert np.all(col["monitor"][k0 + detect:] == 1)
    with pytest.raises(HarnessError) as err:
        run_simulation(harness, replace(sc, faults=(fault_at(sc, channel, kind, k0, long_window, spike),)))
    assert err.value.status == TH_E_SENSOR and f"sensor {channel} failed" in str(err.value)


def test_a_long_dropout_of_a_wrist_reading_stops(harness, defaults, moving_leg):
    sc, _, _, _, k0, _ = moving_leg
    st, _, _, stats = run_raw(harness, replace(sc, faults=(fault_at(sc, "q5", "dropout", k0, 5 * defaults.hold_cycles),)))
    assert st == TH_E_SENSOR and stats.sensor_channel == MONITOR_CHANNELS.index("q5")
    assert stats.t_last == pytest.approx((k0 + defaults.hold_cycles) * sc.dt, abs=1e-9)


@pytest.mark.parametrize("channel", WRENCH)
def test_a_non_finite_wrench_never_reaches_tau_and_degrades_to_zero(harness, defaults, channel):
    """In contact (the push task), a NaN on a wrench channel for much longer than the hold budget:
    held, then that component passed on as 0 (degrade), never stop; back to normal after it."""
    sc = replace(load_scenario("push", harness.model), duration=2.4)
    st, base, _, _ = run_raw(harness, sc)
    assert st == TH_OK
    i = MONITOR_CHANNELS.index(channel)
    force = np.abs(base["fz"])
    k0 = int(np.argmax(force > 0.5 * force.max()))  # well into the contact
    assert force[k0] > 0
    window = 10 * defaults.hold_cycles
    st, col, rows, stats = run_raw(harness, replace(sc, faults=(fault_at(sc, channel, "nonfinite", k0, window),)))
    assert st == TH_OK, harness.describe(st)
    assert np.all(np.isfinite(rows)), "nothing non-finite in the log, tau included"
    mode = col["monitor"]
    assert np.all(mode[k0:k0 + defaults.hold_cycles] == 1) and np.all(mode[k0 + defaults.hold_cycles:k0 + window] == 2)
    assert np.all(col[channel][k0 + defaults.hold_cycles:k0 + window] == 0)
    assert np.all(mode[k0 + window + 2:] == 0), "recovers once the readings are good again"
    assert stats.degraded_channels == 1 << i


def test_a_short_non_finite_wrench_reading_recovers(harness, defaults):
    sc = replace(load_scenario("push", harness.model), duration=2.4)
    st, base, _, _ = run_raw(harness, sc)
    k0 = int(np.argmax(np.abs(base["fz"]) > 0.5 * np.abs(base["fz"]).max()))
    st, col, rows, _ = run_raw(harness, replace(sc, faults=(fault_at(sc, "fz", "nonfinite", k0, SHORT),)))
    assert st == TH_OK and np.all(np.isfinite(rows[:, 14:20]))
    assert abs(col["fz"][-1] - base["fz"][-1]) < 1e-3 * max(1.0, abs(base["fz"][-1]))
    assert abs(col["pz"][-1] - base["pz"][-1]) < 1e-6


def test_wrench_stop_policy(harness, defaults):
    """With [supervisor] wrench = "stop" a wrench channel beyond its budget stops like a leg."""
    sc = replace(load_scenario("push", harness.model), duration=1.0, supervisor_wrench="stop")
    k0 = 500
    st, _, _, stats = run_raw(harness, replace(sc, faults=(fault_at(sc, "mux", "dropout", k0, 5 * defaults.hold_cycles),)))
    assert st == TH_E_SENSOR and stats.sensor_channel == MONITOR_CHANNELS.index("mux")
    assert stats.t_last == pytest.approx((k0 + defaults.hold_cycles) * sc.dt, abs=1e-9)


def _push_with(extra: str) -> dict:
    return tomllib.loads((SHIPPED_SCENARIOS / "push.toml").read_text() + extra)


def test_faults_from_the_scenario_file(harness):
    model = harness.model
    spike = 0.05 * leg_stroke(model)
    sc = parse_scenario(_push_with(f'\n[supervisor]\nhold_time = 0.005\n\n[[faults]]\nchannel = "q2"\nkind = "spike"\n'
                                   f'start = 0.5\nend = 0.6\nvalue = {spike}\n'), model)
    assert sc.faults == (Fault("q2", "spike", 0.5, 0.6, spike),) and sc.supervisor_hold_time == 0.005
    with pytest.raises(HarnessError) as err:
        run_simulation(harness, replace(sc, duration=0.7))
    assert err.value.status == TH_E_SENSOR and "t = 0.505 s" in str(err.value), str(err.value)


@pytest.mark.parametrize("table, message", [
    ('channel = "q7"\nkind = "dropout"\nstart = 0.1\nend = 0.2', "faults[0].channel: must be one of"),
    ('channel = "q1"\nkind = "freeze"\nstart = 0.1\nend = 0.2', "faults[0].kind: must be one of"),
    ('channel = "q1"\nkind = "spike"\nstart = 0.1\nend = 0.2', "faults[0].value: required for kind = \"spike\""),
    ('channel = "q1"\nkind = "stuck"\nstart = 0.1\nend = 0.2\nvalue = 1.0', "faults[0].value: only a spike"),
    ('channel = "fx"\nkind = "nonfinite"\nstart = 0.3\nend = 0.2', "faults[0]: start (0.3) must be before end (0.2)"),
    ('channel = "fx"\nkind = "nonfinite"\nstart = -0.1\nend = 0.2', "faults[0].start"),
    ('channel = "fx"\nkind = "nonfinite"\nend = 0.2', "faults[0]"),
])
def test_bad_fault_tables_are_refused_naming_the_key(harness, table, message):
    with pytest.raises(ValidationError) as err:
        parse_scenario(_push_with(f"\n[[faults]]\n{table}\n"), harness.model)
    assert any(message in line for line in err.value.problems), err.value.problems


def test_too_many_faults_and_a_short_hold_time_are_refused(harness):
    many = "".join('\n[[faults]]\nchannel = "q1"\nkind = "dropout"\nstart = 0.1\nend = 0.2\n' for _ in range(9))
    with pytest.raises(ValidationError) as err:
        parse_scenario(_push_with(many), harness.model)
    assert any("at most 8 [[faults]]" in line for line in err.value.problems)
    with pytest.raises(ValidationError) as err:
        parse_scenario(_push_with("\n[supervisor]\nhold_time = 0.0001\n"), harness.model)
    assert any("supervisor.hold_time" in line for line in err.value.problems)
