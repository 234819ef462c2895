"""``tricept simulate``: a scenario run through the C harness's closed loop."""

from __future__ import annotations

import ctypes as C

import numpy as np

from tricept.errors import InputError
from tricept.io.scenario import Scenario, check_contact_period
from tricept.native.cldk_run import cldk_options, failure_detail
from tricept.native.harness_lib import (FAULT_KINDS, MONITOR_CHANNELS, ORIENTATION_FORMS, TH_E_SENSOR,
                                        TH_SINGULAR_DAMPED, TH_SINGULAR_REFUSE, Harness, HarnessError,
                                        MonitorOptions, SimConfig, SimStats, ELASTIC_SATURATION_WARN, as_ptr)


_POLICY = {"damped": TH_SINGULAR_DAMPED, "refuse": TH_SINGULAR_REFUSE}
_MODEL = {"approximate": 0, "exact": 1}  # th_dynamics_model


def sim_config(h: Harness, sc: Scenario) -> SimConfig:
    cfg = SimConfig()
    cfg.duration, cfg.dt, cfg.substeps, cfg.move_time = sc.duration, sc.dt, sc.substeps, sc.move_time
    cfg.output_every = sc.output_every
    cfg.osc_position[:] = sc.oscillation_position
    cfg.osc_rotation[:] = sc.oscillation_rotation
    cfg.osc_frequency = sc.oscillation_frequency
    cfg.x0[:] = sc.x0
    cfg.target_p[:] = sc.target_position
    cfg.target_quat[:] = sc.target_orientation
    for key, value in {**sc.gains, **sc.impedance}.items():
        getattr(cfg.ctrl, key)[:] = value
    cfg.ctrl.dt = sc.dt
    cfg.ctrl.min_rcond = sc.min_rcond
    cfg.ctrl.singular_policy = _POLICY[sc.singular_policy]
    cfg.ctrl.damping_factor = sc.damping_factor
    cfg.ctrl.dynamics_model = _MODEL[sc.controller_model]
    cfg.ctrl.orientation = ORIENTATION_FORMS[sc.orientation]
    if sc.controller_parameters == "runtime":
        mass, com, inertia = sc.controller_payload or (0.0, (0.0, 0.0, 0.0), (0.0,) * 6)
        h.check(h.lib.th_payload_base_params(mass, as_ptr(np.array(com, float)), as_ptr(np.array(inertia, float)),
                                             cfg.ctrl.base_params), "the controller's base parameters (controller.payload)")
        cfg.ctrl.use_base_params = 1
    cfg.plant_model = _MODEL[sc.plant]
    cfg.payload_error = sc.payload_scale - 1
    cfg.noise_leg_length, cfg.noise_force, cfg.noise_moment = sc.noise_leg_length, sc.noise_force, sc.noise_moment
    cfg.noise_seed = sc.noise_seed
    cfg.delay_cycles = sc.delay_cycles
    cfg.cldk = cldk_options(h, sc.cldk_variant, sc.dt, sc.cldk_gain, sc.cldk_integrator)
    cfg.env.n_planes = len(sc.planes)
    for i, pl in enumerate(sc.planes):
        cfg.env.planes[i].point[:] = pl.point
        cfg.env.planes[i].normal[:] = pl.normal
        cfg.env.planes[i].stiffness, cfg.env.planes[i].damping = pl.stiffness, pl.damping
    cfg.env.n_disturbances = len(sc.disturbances)
    for i, d in enumerate(sc.disturbances):
        cfg.env.disturbances[i].t_start, cfg.env.disturbances[i].t_end = d.start, d.end
        cfg.env.disturbances[i].wrench[:] = (*d.force, *d.moment)
    cfg.n_faults = len(sc.faults)
    for i, f in enumerate(sc.faults):
        cfg.faults[i].channel, cfg.faults[i].kind = MONITOR_CHANNELS.index(f.channel), FAULT_KINDS[f.kind]
        cfg.faults[i].t_start, cfg.faults[i].t_end, cfg.faults[i].value = f.start, f.end, f.value
    if sc.supervisor_hold_time is not None or sc.supervisor_wrench != "degrade":
        opt = MonitorOptions()
        h.check(h.lib.th_sim_supervisor_options(C.byref(cfg), C.byref(opt)), "the supervisor's options")
        if sc.supervisor_hold_time is not None:
            opt.hold_cycles = max(1, int(sc.supervisor_hold_time / sc.dt + 0.5))
        opt.wrench_stop = int(sc.supervisor_wrench == "stop")
        cfg.monitor, cfg.monitor_custom = opt, 1
    return cfg


def translational_inverse_inertia(h: Harness, x, plant: str = "approximate") -> np.ndarray:
    """``(J_e B^-1 J_e^T)`` of the tool point's translation at ``x`` (3x3, 1/kg): how the robot
    (of the ``plant`` model) accelerates under a force at the tool."""
    jac = np.array(h.functions["jac_e"](x))
    b = np.array(h.functions["exact_mass_matrix" if plant == "exact" else "mass_matrix"](x))
    return (jac @ np.linalg.solve(b, jac.T))[:3, :3]


def elastic_saturation(stats: SimStats) -> dict:
    """The run's rotational-stiffness saturation for the sidecar: ``max`` of
    ``th_ctrl_diag.elastic_saturation`` over every cycle (``||K_o^-1 K'_o eps||``, sin of the
    rotation about an axis of K_o: 1 is the largest moment the quaternion stiffness balances,
    docs/impedance.md; 0 for the Euler forms), the ``threshold`` (TH_ELASTIC_SATURATION_WARN) and
    ``first_above_s``, the time it first reached the threshold (None if never)."""
    t = float(stats.t_elastic_saturation)
    return {"max": float(stats.max_elastic_saturation), "threshold": ELASTIC_SATURATION_WARN,
            "first_above_s": t if t >= 0 else None}


def saturation_warning(stats: SimStats) -> str | None:
    """One line when the elastic moment came within 10 % of the stiffness' limit, else None."""
    sat = elastic_saturation(stats)
    if sat["first_above_s"] is None:
        return None
    return (f"the rotational stiffness' elastic moment reached {sat['max']:.3g} of its limit (threshold "
            f"{ELASTIC_SATURATION_WARN:g}), first at t = {sat['first_above_s']:.6g} s: a moment |mu_i| >= gamma_i "
            "(rot_stiffness) about an axis of K_o has no equilibrium (docs/impedance.md)")


def run_simulation(h: Harness, sc: Scenario, stats: SimStats | None = None,
                   separate_passes: bool = False) -> tuple[list[str], np.ndarray]:
    """(column names, rows); HarnessError names the time of a failure. ``stats``, if given, is
    filled with the whole-run statistics. Before the run, a control period that is unstable in
    contact with a plane (at the initial or the target pose) is refused with InputError.
    ``separate_passes``: the controller never takes its generated whole-cycle pass
    (th_ctrl_params.separate_passes; the same results to rounding), for comparisons of code paths."""
    if sc.plant not in _MODEL:
        raise InputError(f"simulation.plant = {sc.plant!r}: th_sim_run simulates our own models only (the MuJoCo "
                         "plant runs in tricept.mujoco.plant.run_mujoco_simulation)")
    if sc.planes:
        poses = [sc.x0] + ([sc.target_x] if sc.target_x else [])
        check_contact_period(sc, [translational_inverse_inertia(h, x, sc.plant) for x in poses])
    cfg = sim_config(h, sc)
    cfg.ctrl.separate_passes = int(separate_passes)
    rows = C.c_long()
    h.check(h.lib.th_sim_rows(C.byref(cfg), C.byref(rows)), "simulation size")
    columns = h.sim_columns()
    out = np.zeros((rows.value, len(columns)))
    done = C.c_long()
    run_stats = stats if stats is not None else SimStats()
    st = h.lib.th_sim_run(C.byref(cfg), as_ptr(out), rows.value, C.byref(done), C.byref(run_stats))
    if st != 0:
        detail = failure_detail(h.model, st, np.array(run_stats.x_last), np.array(run_stats.x_hat_last),
                                run_stats.stage_last, h.functions)
        if st == TH_E_SENSOR and 0 <= run_stats.sensor_channel < len(MONITOR_CHANNELS):
            detail += (f"sensor {MONITOR_CHANNELS[run_stats.sensor_channel]} failed for longer than the hold budget; ")
        raise HarnessError(st, f"simulation failed at t = {run_stats.t_last:.6g} s (cycle {run_stats.cycles}): "
                               f"{detail}{h.describe(st)}")
    return columns, out
