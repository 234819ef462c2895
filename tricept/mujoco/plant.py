"""``simulation.plant = "mujoco"``: the C controller in the loop with MuJoCo (docs/mujoco.md, "The
MuJoCo plant").

The simulated robot is the exported closed chain (:func:`tricept.mujoco.mjcf.mjcf_xml`, the
scenario's planes included) stepped by MuJoCo. Everything else is the harness library's C,
called once per control period in the order of ``th_sim_run`` (harness/src/sim.c), with no
Python copy of any of it:

- sensors: the leg lengths and wrist angles from MuJoCo's ``jointpos`` sensors ``q1..q6``, the
  leg and wrist rates from ``qvel`` of those joints, the wrench ``h`` from the force-torque
  sensors ``tool_force``/``tool_torque`` (site ``tool`` on the welded body ``tool``: the wrench
  wrist3 exerts on the tool, which is the one the tool exerts on the environment, in the tool
  frame and about the tool point; turned into the base frame); sensor noise added as configured;
- readings = true value - calibration offset (the offsets from ``th_readings_to_joints``);
  ``th_sim_supervise`` (the scenario's sensor faults, then the measurement supervisor);
  ``th_cldk_step`` on the leg readings, ``th_readings_to_joints`` for the wrist;
- ``th_path_eval`` for the desired motion, ``th_ctrl_step`` for tau;
- tau (delayed by ``delay_cycles`` as th_sim_run does) into ``data.ctrl``, held over the period
  of ``n = ceil(dt / TIMESTEP)`` MuJoCo steps of ``dt / n`` each.

Contact: each plane's geom has priority over the tool tip, ``condim = 1`` (frictionless, like
th_contact_wrench) and the direct ``solref`` of :func:`plane_contact` that makes MuJoCo's soft
contact the scenario's spring-damper in N/m and N s/m. Disturbances are ``xfrc_applied`` on the
tool body; ``payload_scale`` scales wrist3's (and the tool body's) mass and inertia.
"""

from __future__ import annotations

import ctypes as C
import math
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from tricept.errors import InputError
from tricept.io.scenario import Scenario, check_contact_period
from tricept.model import Model, pose
from tricept.mujoco.mjcf import ACTUATORS, MIN_MUJOCO, TIMESTEP, StateMap, mjcf_xml, mujoco_version, require_mujoco
from tricept.native.cldk_run import failure_detail
from tricept.native.harness_lib import (MONITOR_CHANNELS, STAGE_CLDK, STAGE_CONTROLLER, STAGE_MONITOR, STAGE_PATH,
                                        STAGE_PLANT, TH_E_DIVERGED, TH_E_RANGE, TH_E_SENSOR, CldkState, CtrlDiag,
                                        CtrlState, FrameMotion, Harness, HarnessError, SimStats, SimSupervision,
                                        as_ptr)
from tricept.native.sim_run import sim_config, translational_inverse_inertia

# The contact's impedance d, constant over the penetration: MuJoCo's smallest (mjMINIMP). The
# force law is then f = K delta + B delta' + M_add delta'' with M_add = d / ((1 - d) A), A the
# contact's approximate inverse inertia (plane_contact): d this small keeps M_add to grams.
CONTACT_IMPEDANCE = 1e-4
CONTACT_SOLIMP_WIDTH = 1e-3  # m; irrelevant while d0 = dwidth


@dataclass(frozen=True)
class PlaneContact:
    """How one plane's contact is set in MuJoCo: ``solref`` (direct form), ``solimp``, MuJoCo's
    approximate inverse inertia of the contact ``diag_approx`` (1/kg) and the added mass
    ``added_mass`` (kg) that MuJoCo's soft contact puts on the penetration's acceleration."""

    geom: str
    solref: tuple[float, float]
    solimp: tuple[float, float, float, float, float]
    diag_approx: float
    added_mass: float


def contact_solref(stiffness: float, damping: float, diag_approx: float,
                   impedance: float = CONTACT_IMPEDANCE) -> tuple[float, float]:
    """MuJoCo's direct ``solref = (-k, -b)`` that makes a contact of impedance ``d`` (constant:
    ``solimp = (d, d, ...)``) the spring-damper ``stiffness`` (N/m), ``damping`` (N s/m).

    MuJoCo (engine_core_constraint.c, mj_makeImpedance) sets for the direct form K' = k / d^2,
    B' = b / d, the reference acceleration ``aref = -B' v - K' d r`` (r = efc_pos, the signed
    distance, v its rate) and the regulariser ``R = (1 - d) / d * A`` with ``A`` the row's
    approximate inverse inertia (efc_diagA from body_invweight0, computed once at qpos0 by
    mj_setConst). Its soft-constraint solution satisfies ``J qacc = aref - R f`` row by row (the
    solver's optimality condition, whatever the other rows), so with the penetration
    delta = -r the normal force is ``f = (K' d delta + B' delta' + delta'') / R``:
    ``f = k / ((1 - d) A) delta + b / ((1 - d) A) delta' + d / ((1 - d) A) delta''``.
    Hence ``k = stiffness (1 - d) A`` and ``b = damping (1 - d) A``, exactly, at any pose; the
    last term is an added mass ``d / ((1 - d) A)``, kept small by d."""
    scale = (1.0 - impedance) * diag_approx
    return (-stiffness * scale, -damping * scale)


def plane_contact(mj_model, planes: Sequence, impedance: float = CONTACT_IMPEDANCE) -> list[PlaneContact]:
    """Sets ``geom_solref``/``geom_solimp`` of the exported planes ``plane1..`` (which have priority
    over the tool tip, so theirs are the contact's) to honour each plane's ``stiffness`` and
    ``damping``, and returns what was set. Call after any change of masses (and mj_setConst)."""
    mujoco = require_mujoco()
    tip = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_GEOM, "tool_tip")
    out = []
    for k, plane in enumerate(planes, start=1):
        name = f"plane{k}"
        g = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_GEOM, name)
        if g < 0 or tip < 0:
            raise ValueError(f"the MuJoCo model has no geom {name if g < 0 else 'tool_tip'}")
        # mj_diagApprox of a frictionless contact: the translational invweight0 of both bodies.
        diag = float(mj_model.body_invweight0[mj_model.geom_bodyid[tip], 0] +
                     mj_model.body_invweight0[mj_model.geom_bodyid[g], 0])
        solref = contact_solref(plane.stiffness, plane.damping, diag, impedance)
        solimp = (impedance, impedance, CONTACT_SOLIMP_WIDTH, 0.5, 2.0)
        mj_model.geom_solref[g] = solref
        mj_model.geom_solimp[g] = solimp
        out.append(PlaneContact(name, solref, solimp, diag, impedance / ((1.0 - impedance) * diag)))
    return out


def _require_recent_mujoco():
    mujoco = require_mujoco()
    if mujoco_version(mujoco.__version__) < MIN_MUJOCO:
        raise InputError(f"simulation.plant = 'mujoco' needs mujoco>={'.'.join(map(str, MIN_MUJOCO))} (installed: "
                         f"{mujoco.__version__}, whose connect constraints drop their velocity term; docs/mujoco.md): "
                         "pip install 'mujoco>=3.7,<4'")
    return mujoco


def equivalent_plant(model: Model) -> str:
    """Our own dynamic model that the exported MJCF is: the exact one where the model file has the
    exact leg keys, else the approximate one (docs/mujoco.md, "Inertias")."""
    return "exact" if model.legs.exact is not None else "approximate"


def refuse_unsupported(sc: Scenario) -> None:
    """InputError for what the MuJoCo plant cannot do: the oscillation is composed inside
    th_sim_run (harness/src/sim.c, static), which this loop cannot call."""
    if any(sc.oscillation_position) or any(sc.oscillation_rotation):
        where = f"{sc.source}: " if sc.source else ""
        raise InputError(f"{where}target.oscillation: not supported with simulation.plant = \"mujoco\" (the harness "
                         "composes the oscillation inside th_sim_run only); remove it or use plant = \"approximate\" "
                         "or \"exact\"")


class MujocoPlant:
    """The MuJoCo side of the loop: the compiled model (payload scaled, contacts set), its data at
    the scenario's initial state, and the addresses of the sensors and joints."""

    def __init__(self, model: Model, sc: Scenario):
        mujoco = self.mujoco = _require_recent_mujoco()
        m = self.m = mujoco.MjModel.from_xml_string(mjcf_xml(model, sc.planes))
        self.steps = max(1, math.ceil(sc.dt / TIMESTEP - 1e-9))
        m.opt.timestep = sc.dt / self.steps
        self.d = mujoco.MjData(m)
        obj = mujoco.mjtObj
        self.wrist3 = mujoco.mj_name2id(m, obj.mjOBJ_BODY, "wrist3")
        self.tool = mujoco.mj_name2id(m, obj.mjOBJ_BODY, "tool")
        self.site = mujoco.mj_name2id(m, obj.mjOBJ_SITE, "tool")
        if sc.payload_scale != 1.0:
            for b in (self.wrist3, self.tool):
                m.body_mass[b] *= sc.payload_scale
                m.body_inertia[b] *= sc.payload_scale
            mujoco.mj_setConst(m, self.d)
        self.contacts = plane_contact(m, sc.planes)
        self.smap = StateMap(model, m)
        sensor = {mujoco.mj_id2name(m, obj.mjOBJ_SENSOR, i): int(m.sensor_adr[i]) for i in range(m.nsensor)}
        self.q_sensor = np.array([sensor[n] for n in ACTUATORS])
        self.force_sensor = np.arange(sensor["tool_force"], sensor["tool_force"] + 3)
        self.torque_sensor = np.arange(sensor["tool_torque"], sensor["tool_torque"] + 3)
        joint = {n: mujoco.mj_name2id(m, obj.mjOBJ_JOINT, n) for n in ("alpha", "beta", "r", *ACTUATORS)}
        self.x_qpos = np.array([m.jnt_qposadr[joint[n]] for n in ("alpha", "beta", "r", "q4", "q5", "q6")])
        self.x_dof = np.array([m.jnt_dofadr[joint[n]] for n in ("alpha", "beta", "r", "q4", "q5", "q6")])
        self.q_dof = np.array([m.jnt_dofadr[joint[n]] for n in ACTUATORS])
        self.limit_type = int(mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT)
        self.warning_kinds = [int(getattr(mujoco.mjtWarning, n)) for n in dir(mujoco.mjtWarning)
                              if n.startswith("mjWARN_")]
        # The tool body's centre of mass from the tool point, in its frame (xfrc_applied acts there).
        self.com_from_tool = np.array(m.body_ipos[self.tool]) - np.array(m.site_pos[self.site])
        self.d.qpos[:], self.d.qvel[:] = self.smap(sc.x0)
        self.disturbances = [(d.start, d.end, np.array([*d.force, *d.moment], float)) for d in sc.disturbances]

    def warnings(self) -> int:
        """How often MuJoCo has warned (every kind, the bad-state ones included: MuJoCo resets
        the state on a bad acceleration and warns)."""
        return sum(self.d.warning[i].number for i in self.warning_kinds)

    def disturbance(self, t: float) -> np.ndarray:
        """The disturbances' wrench at t (added to h), as th_contact_wrench sums them."""
        w = np.zeros(6)
        for start, end, wrench in self.disturbances:
            if start <= t < end:
                w += wrench
        return w

    def apply_disturbance(self, t: float, tool_rot: np.ndarray) -> None:
        """``xfrc_applied`` on the tool body: minus the disturbance wrench, its moment moved from
        the tool point to the body's centre of mass (where MuJoCo applies it)."""
        if not self.disturbances:
            return
        w = self.disturbance(t)
        lever = tool_rot @ self.com_from_tool  # centre of mass - tool point, base frame
        self.d.xfrc_applied[self.tool, :3] = -w[:3]
        self.d.xfrc_applied[self.tool, 3:] = -w[3:] + np.cross(lever, w[:3])

    def active_limits(self) -> list[str]:
        d, m = self.d, self.m
        rows = np.nonzero(d.efc_type[:d.nefc] == self.limit_type)[0]
        names = []
        for j in sorted({int(d.efc_id[i]) for i in rows}):
            name = self.mujoco.mj_id2name(m, self.mujoco.mjtObj.mjOBJ_JOINT, j)
            value = float(d.qpos[m.jnt_qposadr[j]])
            lo, hi = (float(v) for v in m.jnt_range[j])
            names.append(f"joint {name} = {value:.6g} reached MuJoCo's limit [{lo:g}, {hi:g}]")
        return names


def run_mujoco_simulation(harness: Harness, model: Model, sc: Scenario) -> tuple[list[str], np.ndarray]:
    """(column names, rows) of ``sc`` on the MuJoCo plant: ``harness.sim_columns()``, each with the
    meaning it has for the other plants. HarnessError names the time of a failure (a C call's
    status; the plant: MuJoCo reaching a joint limit, TH_E_RANGE, or diverging, TH_E_DIVERGED).
    InputError before the run for what the plant cannot do (:func:`refuse_unsupported`), without
    MuJoCo, and for a control period unstable in contact (as run_simulation)."""
    h, lib = harness, harness.lib
    refuse_unsupported(sc)
    own = replace(sc, plant=equivalent_plant(model))  # our model that the MJCF is: for the checks and config
    if sc.planes:
        poses = [sc.x0] + ([sc.target_x] if sc.target_x else [])
        check_contact_period(own, [translational_inverse_inertia(h, x, own.plant) for x in poses])
    plant = MujocoPlant(model, sc)
    mujoco, m, d = plant.mujoco, plant.m, plant.d
    cfg = sim_config(h, own)
    rows_c = C.c_long()
    h.check(lib.th_sim_rows(C.byref(cfg), C.byref(rows_c)), "simulation size")
    columns = h.sim_columns()
    out = np.zeros((rows_c.value, len(columns)))
    cycles = int(math.floor(sc.duration / sc.dt + 0.5))  # th_sim_run's count (sim_cycles)

    zeros, offsets = np.zeros(6), np.zeros(6)
    h.check(lib.th_readings_to_joints(as_ptr(zeros), as_ptr(offsets)), "the calibration offsets")
    x0 = np.array(sc.x0, dtype=float)
    fk = getattr(lib, f"{model.name}_fk_eval")
    fk.argtypes, fk.restype = [C.POINTER(C.c_double)] * 3, C.c_int
    p0, r0 = np.zeros(3), np.zeros(9)
    if fk(as_ptr(x0), as_ptr(p0), as_ptr(r0)) != 0:
        raise HarnessError(7, "the generated fk failed at the initial state")
    quat0 = pose.rot_to_quat(r0.reshape(3, 3).T)  # r0 is column-major
    target_p, target_quat = np.array(sc.target_position, float), np.array(sc.target_orientation, float)
    cldk, ctrl, desired, diag = CldkState(), CtrlState(), FrameMotion(), CtrlDiag()
    h.check(lib.th_cldk_init(C.byref(cldk), C.byref(cfg.cldk), as_ptr(x0)), "the CLDK's start")
    h.check(lib.th_path_eval(as_ptr(p0), as_ptr(quat0), as_ptr(target_p), as_ptr(target_quat), sc.move_time, 0.0,
                             C.byref(desired)), "the desired path at t = 0")
    h.check(lib.th_ctrl_init(C.byref(ctrl), C.byref(cfg.ctrl), C.byref(desired)), "the controller's start")

    rng = np.random.default_rng(sc.noise_seed)
    delay = sc.delay_cycles
    tau_queue = np.zeros((delay + 1, 6))
    readings, joints = np.zeros(6), np.zeros(6)
    x_hat, xdot_hat, tau = np.zeros(6), np.zeros(6), np.zeros(6)
    qdot_p, h_meas, wrist_rates, monitor_cols = np.zeros(3), np.zeros(6), np.zeros(3), np.zeros(3)
    supervision, run_stats = SimSupervision(), SimStats()
    # The arrays above are only ever updated in place, so their pointers stay valid.
    (readings_p, joints_p, x_hat_p, xdot_hat_p, tau_p, qdot_p_p, h_p, p0_p, quat0_p, tp_p, tq_p, wrist_rates_p,
     monitor_cols_p) = (as_ptr(a) for a in (readings, joints, x_hat, xdot_hat, tau, qdot_p, h_meas, p0, quat0,
                                             target_p, target_quat, wrist_rates, monitor_cols))
    cldk_r, ctrl_r, desired_r, diag_r = C.byref(cldk), C.byref(ctrl), C.byref(desired), C.byref(diag)
    warnings0 = plant.warnings()
    ts = m.opt.timestep

    def fail(status: int, t: float, k: int, x: np.ndarray, xh: np.ndarray, stage: int, extra: str = "") -> HarnessError:
        detail = extra or failure_detail(model, status, x, xh, stage, h.functions)
        return HarnessError(status, f"simulation failed at t = {t:.6g} s (cycle {k}): {detail}{h.describe(status)}")

    for k in range(cycles + 1):
        t = k * sc.dt
        # Sensors: MuJoCo's state at t under the tau held since the last period.
        if plant.disturbances:
            mujoco.mj_kinematics(m, d)
            plant.apply_disturbance(t, d.xmat[plant.tool].reshape(3, 3))
        mujoco.mj_forward(m, d)
        x_plant = d.qpos[plant.x_qpos].copy()
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))) or plant.warnings() != warnings0:
            raise fail(TH_E_DIVERGED, t, k, x_plant, x_plant, STAGE_PLANT, "in the plant: MuJoCo diverged; ")
        limits = plant.active_limits()
        if limits:
            raise fail(TH_E_RANGE, t, k, x_plant, x_plant, STAGE_PLANT, "in the plant: " + "; ".join(limits) + "; ")
        q = d.sensordata[plant.q_sensor]
        qvel = d.qvel[plant.q_dof]
        rot = d.site_xmat[plant.site].reshape(3, 3)
        h_meas[:3] = rot @ d.sensordata[plant.force_sensor]
        h_meas[3:] = rot @ d.sensordata[plant.torque_sensor]
        q_p = q[:3].copy()
        if sc.noise_leg_length > 0:
            q_p += sc.noise_leg_length * rng.standard_normal(3)
        if sc.noise_force > 0 or sc.noise_moment > 0:
            h_meas += np.repeat([sc.noise_force, sc.noise_moment], 3) * rng.standard_normal(6)
        readings[:3] = q_p - offsets[:3]
        readings[3:] = q[3:] - offsets[3:]
        qdot_p[:] = qvel[:3]
        wrist_rates[:] = qvel[3:]
        st = lib.th_sim_supervise(C.byref(cfg), C.byref(supervision), cldk_r, k, t, readings_p, wrist_rates_p, h_p,
                                  C.byref(run_stats), monitor_cols_p)
        if st != 0:
            channel = run_stats.sensor_channel
            extra = (f"in the measurement supervisor: sensor {MONITOR_CHANNELS[channel]} failed for longer than the "
                     "hold budget; " if st == TH_E_SENSOR and 0 <= channel < len(MONITOR_CHANNELS) else "")
            raise fail(st, t, k, x_plant, x_plant, STAGE_MONITOR, extra)
        st = lib.th_cldk_step(cldk_r, readings_p, qdot_p_p, x_hat_p, xdot_hat_p)
        if st != 0:
            raise fail(st, t, k, x_plant, x_plant, STAGE_CLDK)
        st = lib.th_readings_to_joints(readings_p, joints_p)
        if st != 0:
            raise fail(st, t, k, x_plant, x_plant, STAGE_CLDK)
        x_hat[3:] = joints[3:]
        xdot_hat[3:] = qvel[3:]
        st = lib.th_path_eval(p0_p, quat0_p, tp_p, tq_p, sc.move_time, t, desired_r)
        if st != 0:
            raise fail(st, t, k, x_plant, x_hat, STAGE_PATH)
        st = lib.th_ctrl_step(ctrl_r, x_hat_p, xdot_hat_p, h_p, desired_r, tau_p, diag_r)
        if st != 0:
            raise fail(st, t, k, x_plant, x_hat, STAGE_CONTROLLER)
        if k % sc.output_every == 0:
            row = out[k // sc.output_every]
            row[0] = t
            row[1:4] = d.site_xpos[plant.site]
            row[4:8] = pose.rot_to_quat(d.site_xmat[plant.site].reshape(3, 3))
            row[8:14] = h_meas
            row[14:20] = tau
            row[20:23], row[23:27] = desired.p[:], desired.quat[:]
            row[27:30], row[30:34] = ctrl.c.p[:], ctrl.c.quat[:]
            row[34:40] = x_plant
            row[40:43] = x_hat[:3]
            row[43:46] = cldk.error[:]
            row[46], row[47] = diag.rcond_je, diag.damped
            row[48:51] = diag.elastic_moment[:]
            row[51] = diag.rate_map_rcond
            row[52:55] = monitor_cols
        if k < cycles:
            applied = tau
            if delay > 0:
                # As th_sim_run: tau of cycle k reaches the plant at cycle k + delay; until then the
                # first command is held.
                tau_queue[k % (delay + 1)] = tau
                applied = tau_queue[0 if k < delay else (k + 1) % (delay + 1)]
            d.ctrl[:] = applied
            tool_rot = d.xmat[plant.tool].reshape(3, 3).copy()
            for j in range(plant.steps):
                if j:
                    plant.apply_disturbance(t + j * ts, tool_rot)
                mujoco.mj_step(m, d)
    return columns, out
