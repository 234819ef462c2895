"""The comparison of docs/impedance.md: the geometrically consistent rotational impedance (19)
against the classical Euler-angle forms, measured in closed-loop simulations of the C harness.

Every case is a shipped scenario (``moment``, ``tilted``) run with ``[impedance] orientation``
set to each form, some with documented overrides (stiffness, moment). Each figure below is read
off the simulated tool frame at the end of a run, when the impedance has settled:

- the rotation of the tool from the desired frame, ``R_e R_d^T`` (base frame), its angle and
  axis; the axis' misalignment with the applied moment, ``acos(|axis . mu| / |mu|)``;
- the effective stiffness about the moment, ``|mu| / angle``, N m/rad;
- for the tilted surface, the rotation's components in the task (desired) frame: the twist
  about the surface normal ``z_t`` and the tilt of the tool's axis from it.

Pure orchestration: the numbers come from ``th_sim_run`` (tricept.native.sim_run).
"""

from __future__ import annotations

import copy
import tomllib
from dataclasses import dataclass
from typing import Callable

import numpy as np

from tricept.io.provenance import json_safe
from tricept.io.scenario import ORIENTATION_FORMS, SHIPPED_SCENARIOS, Scenario, parse_scenario
from tricept.model import Model
from tricept.model.pose import quat_to_rot
from tricept.native.harness_lib import Harness
from tricept.native.sim_run import run_simulation

FORMS = ORIENTATION_FORMS
LABELS = {"quaternion": "quaternion (19)", "euler_zyz": "Euler ZYZ", "euler_zyx": "Euler ZYX"}
ROT_MASS = 0.5  # the shipped scenarios' rot_mass, kg m^2


def critical_damping(stiffness, mass: float = ROT_MASS) -> list[float]:
    """``2 sqrt(m k)`` per axis: no overshoot, the quickest settling."""
    return [float(2 * np.sqrt(mass * k)) for k in stiffness]


def scenario_data(name: str) -> dict:
    return tomllib.loads((SHIPPED_SCENARIOS / f"{name}.toml").read_text())


def variant(model: Model, name: str, form: str, edit: Callable[[dict], None] | None = None) -> Scenario:
    """The shipped scenario ``name`` with ``[impedance] orientation = form``, after ``edit`` of
    its parsed TOML (validated like a file)."""
    data = copy.deepcopy(scenario_data(name))
    data["impedance"]["orientation"] = form
    if edit is not None:
        edit(data)
    return parse_scenario(data, model)


@dataclass(frozen=True)
class Run:
    columns: dict[str, np.ndarray]
    scenario: Scenario

    def quat(self, prefix: str = "q", row: int = -1) -> np.ndarray:
        return np.array([self.columns[f"{prefix}{k}"][row] for k in "wxyz"])

    def series(self, *names: str) -> np.ndarray:
        return np.column_stack([self.columns[n] for n in names])


def simulate(h: Harness, sc: Scenario) -> Run:
    names, rows = run_simulation(h, sc)
    return Run({n: rows[:, i] for i, n in enumerate(names)}, sc)


def rotation_from(q_ref: np.ndarray, q: np.ndarray) -> tuple[float, np.ndarray]:
    """Angle (rad, in [0, pi]) and unit axis (base frame) of ``R(q) R(q_ref)^T``; the axis is
    zero for no rotation."""
    # Quaternion of R(q) R(q_ref)^T = q * conj(q_ref), scalar first.
    w = q[0] * q_ref[0] + q[1:] @ q_ref[1:]
    v = q_ref[0] * q[1:] - q[0] * q_ref[1:] - np.cross(q[1:], q_ref[1:])
    if w < 0:
        w, v = -w, -v
    s = float(np.linalg.norm(v))
    return 2 * float(np.arctan2(s, w)), (v / s if s > 0 else np.zeros(3))


def misalignment(axis: np.ndarray, moment: np.ndarray) -> float:
    """Angle (rad) between a rotation axis and a moment's line (either sense)."""
    c = abs(float(axis @ moment)) / float(np.linalg.norm(moment))
    return float(np.arccos(min(1.0, c)))


def _set_moment(data: dict, moment_base) -> None:
    data["disturbances"][0]["moment"] = [float(v) for v in moment_base]


def _set_rotational(data: dict, stiffness) -> None:
    data["impedance"]["rot_stiffness"] = [float(k) for k in stiffness]
    data["impedance"]["rot_damping"] = critical_damping(stiffness)


def desired_rotation(name: str) -> np.ndarray:
    return quat_to_rot(scenario_data(name)["target"]["orientation"])


def moment_response(h: Harness, model: Model, form: str, moment_desired, stiffness=None,
                    name: str = "moment") -> dict:
    """The ``moment`` scenario with the moment ``R_d moment_desired`` (and ``stiffness``,
    critically damped): the settled rotation, its misalignment with the moment and the
    effective stiffness."""
    r_d = desired_rotation(name)
    mu = r_d @ np.asarray(moment_desired, float)

    def edit(data):
        _set_moment(data, mu)
        if stiffness is not None:
            _set_rotational(data, stiffness)

    run = simulate(h, variant(model, name, form, edit))
    angle, axis = rotation_from(np.array(run.scenario.target_orientation), run.quat())
    return {"form": form, "moment_desired": [float(v) for v in moment_desired], "angle": angle,
            "axis_desired": (r_d.T @ axis).tolist(), "misalignment": misalignment(axis, mu),
            "effective_stiffness": float(np.linalg.norm(mu)) / angle if angle > 0 else float("inf"),
            "elastic_moment_error": float(np.linalg.norm(run.series("mux_el", "muy_el", "muz_el")[-1] - mu)),
            "min_rate_map_rcond": float(run.columns["rcond_rate_map"].min()), "run": run}


def eigenvector_case(h: Harness, model: Model, form: str, stiffness=(50.0, 80.0, 120.0),
                     moments=(20.0, 55.0, -90.0)) -> list[dict]:
    """A moment about each eigenvector of K_o (the desired frame's axes, i = 0, 1, 2): the
    quaternion form turns by asin(|mu| / gamma_i) about it."""
    out = []
    for i, m in enumerate(moments):
        moment = np.zeros(3)
        moment[i] = m
        res = moment_response(h, model, form, moment, stiffness)
        res.pop("run")
        res["axis_index"] = i
        res["asin"] = float(np.arcsin(abs(m) / stiffness[i]))
        res["error_vs_asin"] = abs(res["angle"] - res["asin"])
        out.append(res)
    return out


def tilted_response(h: Harness, model: Model, form: str, normal_stiffness: float | None = None) -> dict:
    """The ``tilted`` scenario: twist about the surface normal and tilt of the tool's axis from
    it (task frame), the rotation's misalignment with the tangent moment, and the normal force;
    ``normal_stiffness`` replaces the stiffness about the normal (critically damped)."""
    def edit(data):
        if normal_stiffness is not None:
            k = data["impedance"]["rot_stiffness"]
            _set_rotational(data, [k[0], k[1], normal_stiffness])

    sc = variant(model, "tilted", form, edit)
    run = simulate(h, sc)
    twist, tilt = swing_twist(np.array(sc.target_orientation), run.series("qw", "qx", "qy", "qz"))
    mu = np.array(sc.disturbances[0].moment)
    angle, axis = rotation_from(np.array(sc.target_orientation), run.quat())
    normal = np.array(sc.planes[0].normal)
    force = run.series("fx", "fy", "fz")[-1]
    return {"form": form, "twist": float(twist[-1]), "tilt": float(tilt[-1]), "angle": angle,
            "misalignment": misalignment(axis, mu), "normal_force": float(-force @ normal),
            "tangential_force": float(np.linalg.norm(force - (force @ normal) * normal)),
            "twist_series": twist, "tilt_series": tilt, "run": run}


def swing_twist(q_task: np.ndarray, quats: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Of the tool's rotation in the task frame, ``R_t^T R_e`` (one row of ``quats`` each): the
    twist about the task's z axis (rad, the angle of the swing-twist decomposition's twist,
    ``2 atan2(q_z, q_w)``) and the tilt of the tool's z axis from it (rad)."""
    w0, v0 = q_task[0], q_task[1:]
    w, v = quats[:, 0], quats[:, 1:]
    # conj(q_task) * q, scalar first.
    rw = w0 * w + v @ v0
    rv = w0 * v - w[:, None] * v0 - np.cross(v0, v)
    sign = np.where(rw < 0, -1.0, 1.0)
    rw, rv = rw * sign, rv * sign[:, None]
    twist = 2 * np.arctan2(rv[:, 2], rw)
    # cos(tilt) = R[2, 2] = (w^2 + z^2) - (x^2 + y^2), so tilt / 2 has these sides.
    tilt = 2 * np.arctan2(np.hypot(rv[:, 0], rv[:, 1]), np.hypot(rw, rv[:, 2]))
    return twist, tilt


def direction_sweep(h: Harness, model: Model, form: str, degrees=(0.0, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 45.0, 90.0),
                    magnitude: float = 15.0) -> list[dict]:
    """Near the ZYZ form's singularity (phi_2 = 0: no displacement at all): the ``moment``
    scenario with a moment of ``magnitude`` in the desired x-y plane at ``psi`` degrees from x.
    Each result keeps its ``"run"``."""
    out = []
    for psi in degrees:
        a = np.radians(psi)
        res = moment_response(h, model, form, magnitude * np.array([np.cos(a), np.sin(a), 0.0]))
        run = res["run"]
        res["psi_deg"] = psi
        res["max_abs_wrist_tau"] = float(np.abs(run.series("tau4", "tau5", "tau6")).max())
        res["max_abs_leg_tau"] = float(np.abs(run.series("tau1", "tau2", "tau3")).max())
        out.append(res)
    return out


def study(h: Harness, model: Model, progress: Callable[[str], None] = lambda s: None) -> dict:
    """Every case of docs/impedance.md for each form; runs are kept under ``"runs"`` for plots."""
    res: dict = {"general_axis": {}, "eigenvector": {}, "direction_sweep": {}, "tilted": {}, "magnitude_sweep": {},
                 "runs": {}}
    for form in FORMS:
        progress(f"{form}: moment about a general axis, scaled")
        res["magnitude_sweep"][form] = []
        for scale in (0.1, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0):
            r = moment_response(h, model, form, scale * np.array([12.0, -9.0, 15.0]))
            run = r.pop("run")
            if scale == 1.0:  # the shipped moment itself
                res["runs"][("general", form)] = run
                res["general_axis"][form] = dict(r)
            r["scale"] = scale
            res["magnitude_sweep"][form].append(r)
        progress(f"{form}: moments about the eigenvectors of K_o")
        res["eigenvector"][form] = eigenvector_case(h, model, form)
        progress(f"{form}: moment directions near the ZYZ singularity")
        sweep = direction_sweep(h, model, form)
        for r in sweep:
            run = r.pop("run")
            if r["psi_deg"] == 1.0:  # the run the plots show
                res["runs"][("near_singular", form)] = run
        res["direction_sweep"][form] = sweep
        progress(f"{form}: the tilted surface")
        r = tilted_response(h, model, form)
        res["runs"][("tilted", form)] = r.pop("run")
        r["twist_by_normal_stiffness"] = {}
        for k in (2000.0, 20000.0):
            r["twist_by_normal_stiffness"][k] = tilted_response(h, model, form, k)["twist"]
        res["tilted"][form] = r
    return res


def to_json(res: dict) -> dict:
    """The numbers of :func:`study`, without the runs and the time series."""
    def numbers(v):
        if isinstance(v, dict):
            return {k: numbers(x) for k, x in v.items() if k not in ("runs", "twist_series", "tilt_series")}
        return [numbers(x) for x in v] if isinstance(v, list) else v
    return json_safe(numbers(res))
