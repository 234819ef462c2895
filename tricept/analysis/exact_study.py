"""``tricept exact-study``: how far the approximate dynamic model is from the exact one, and
what that does to the impedance controller (docs/exact_model.md shows the results).

Four parts, every number written to ``exact_study.json`` (its tables to ``tables.md``) and the
plots to PNG files:

a. over random states (x inside the limits and at least CARDAN_MIN_DEG from every Cardan
   singular set, xdot uniform in [-1, 1], y uniform in [-3, 3] per coordinate, fixed seed) the
   relative differences approximate vs exact of B (Frobenius), g and the inverse dynamics
   gamma (2-norms), each over the exact one's norm, for the whole matrix or vector, its x_p rows
   and its wrist rows (the legs act on x_p only, so the wrist rows should not change);
b. maps over (alpha, beta) at the home r and wrist of the relative difference of g and of gamma
   at a fixed (xdot, y); cells outside the leg limits (or near a Cardan singularity) masked;
c. closed-loop runs of the shipped ``free`` and ``push`` scenarios on the EXACT plant, with the
   approximate and with the exact controller: tracking errors, steady contact force against the
   springs-in-series prediction, peak actuator forces;
   The shipped scenarios are used where they are valid for the model; otherwise (target out of
   reach, tool starting inside the plane) the demo's push task placed about the model's home pose
   (tricept.io.placement.push_scenario) and the same motion without the surface (:func:`study_scenarios`);
d. robustness on ``push`` (exact plant, both controllers): payload scale 0.8 and 1.2, leg-length
   noise, wrench noise, one control period of delay. A run that fails is reported as failed.

Steady-force prediction (springs in series): with the plane's stiffness ``k_e``, its normal
``n`` (unit, into free space) through ``p0`` and the target ``p_t``, the penetration of the target
beyond the plane is ``delta = (p0 - p_t) . n`` and the impedance stiffness along the normal
``K = 1 / (n^T K_imp^-1 n)`` (= ``K_imp,zz`` for the shipped ceiling), so the force along ``-n``
settles at ``F = K k_e delta / (K + k_e)``.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import replace
from pathlib import Path
from typing import Callable

import numpy as np

from tricept.errors import InputError
from tricept.io.placement import push_scenario
from tricept.io.provenance import json_safe, measured_stamp
from tricept.io.scenario import SHIPPED_SCENARIOS, Scenario, load_scenario
from tricept.model import EXACT_LEG_KEYS, Model, cardan_angles_deg, leg_lengths, load_model
from tricept.model.sampling import random_configurations
from tricept.native.harness_lib import HarnessError, load_harness
from tricept.native.sim_run import run_simulation

SEED = 20240613
CARDAN_MIN_DEG = 5.0  # the harness treats a state closer than this to a Cardan singular set as singular
XDOT_RANGE, Y_RANGE = 1.0, 3.0
MAP_XDOT, MAP_Y = 0.5, 2.0  # the map's fixed velocity and acceleration, every coordinate
STEADY_WINDOW = 0.5  # s: the steady force is the mean over the last STEADY_WINDOW of the run
PERCENTILES = {"median": 50, "p90": 90, "p99": 99, "max": 100}
ROBUSTNESS = (  # (case, Scenario fields)
    ("nominal", {}),
    ("payload_scale 0.8", {"payload_scale": 0.8}),
    ("payload_scale 1.2", {"payload_scale": 1.2}),
    ("leg-length noise 1e-5 m", {"noise_leg_length": 1e-5, "noise_seed": 1}),
    ("wrench noise 0.5 N / 0.05 N m", {"noise_force": 0.5, "noise_moment": 0.05, "noise_seed": 1}),
    ("delay 1 cycle", {"delay_cycles": 1}),
)
CONTROLLERS = ("approximate", "exact")
DPI = 100


def _stats(values: np.ndarray) -> dict:
    return {k: float(np.percentile(values, p)) for k, p in PERCENTILES.items()}


def _rel(diff: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Column-wise ||diff|| / ||ref|| of (k, n) arrays (0 where both are 0)."""
    num, den = np.linalg.norm(diff, axis=0), np.linalg.norm(ref, axis=0)
    return np.where(den > 0, num / np.where(den > 0, den, 1), np.where(num > 0, np.inf, 0.0))


def _cardan_ok(model: Model, x: np.ndarray) -> bool:
    return bool(cardan_angles_deg(model.geometry, model.legs.exact, x[:3]).min() >= CARDAN_MIN_DEG)


def check_exact_model(model: Model, source: str = "") -> None:
    if model.legs.exact is None:
        where = f"{source}: " if source else ""
        raise InputError(f"{where}model '{model.name}' has no exact leg keys: the exact-model study needs [legs] "
                         f"{', '.join(EXACT_LEG_KEYS)} (spec sections 3b and 4)")


# ---------------------------------------------------------------- a. random states

def _evaluate(functions: dict, xs: np.ndarray, xdots: np.ndarray, ys: np.ndarray) -> dict:
    """Approximate and exact B, g, gamma at the columns of (6, n) arrays."""
    n = xs.shape[1]
    out = {}
    for kind, prefix in (("approx", ""), ("exact", "exact_")):
        b = np.array(functions[prefix + "mass_matrix"].map(n)(xs))  # (6, 6 n)
        out[kind] = {"B": b.reshape(6, n, 6).transpose(1, 0, 2),  # (n, 6, 6)
                     "g": np.array(functions[prefix + "gravity"].map(n)(xs)),
                     "gamma": np.array(functions[prefix + "inverse_dynamics"].map(n)(xs, xdots, ys))}
    return out


def random_states(model: Model, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """(x, xdot, y) as (6, n) arrays, and how many configurations were drawn and refused for
    lying within CARDAN_MIN_DEG of a Cardan singular set."""
    xs, refused = [], 0
    while len(xs) < n:
        for x in random_configurations(model, n - len(xs), rng):
            if _cardan_ok(model, x):
                xs.append(x)
            else:
                refused += 1
    x = np.array(xs).T
    xdot = rng.uniform(-XDOT_RANGE, XDOT_RANGE, (6, n))
    y = rng.uniform(-Y_RANGE, Y_RANGE, (6, n))
    return x, xdot, y, refused


def state_differences(model: Model, functions: dict, n_states: int, seed: int = SEED) -> dict:
    x, xdot, y, refused = random_states(model, n_states, np.random.default_rng(seed))
    ev = _evaluate(functions, x, xdot, y)
    a, e = ev["approx"], ev["exact"]
    p, w = slice(0, 3), slice(3, 6)
    bd, be = (a["B"] - e["B"]).reshape(n_states, 36).T, e["B"].reshape(n_states, 36).T
    bdr = lambda rows: (a["B"][:, rows, :] - e["B"][:, rows, :]).reshape(n_states, 18).T  # noqa: E731
    ber = lambda rows: e["B"][:, rows, :].reshape(n_states, 18).T  # noqa: E731
    rel = {
        "B": _rel(bd, be), "B x_p rows": _rel(bdr(p), ber(p)), "B wrist rows": _rel(bdr(w), ber(w)),
        "g": _rel(a["g"] - e["g"], e["g"]), "g x_p rows": _rel(a["g"][p] - e["g"][p], e["g"][p]),
        "g wrist rows": _rel(a["g"][w] - e["g"][w], e["g"][w]),
        "gamma": _rel(a["gamma"] - e["gamma"], e["gamma"]),
        "gamma x_p rows": _rel(a["gamma"][p] - e["gamma"][p], e["gamma"][p]),
        "gamma wrist rows": _rel(a["gamma"][w] - e["gamma"][w], e["gamma"][w]),
    }
    absolute = {"B wrist rows": float(np.abs(bdr(w)).max()), "g wrist rows": float(np.abs(a["g"][w] - e["g"][w]).max()),
                "gamma wrist rows": float(np.abs(a["gamma"][w] - e["gamma"][w]).max()),
                "gamma x_p rows": float(np.abs(a["gamma"][p] - e["gamma"][p]).max())}
    worst = int(np.argmax(rel["gamma"]))
    return {"n_states": n_states, "seed": seed, "refused_near_cardan_singularity": refused,
            "xdot_range": [-XDOT_RANGE, XDOT_RANGE], "y_range": [-Y_RANGE, Y_RANGE],
            "relative": {k: _stats(v) for k, v in rel.items()},
            "max_abs_difference": absolute,
            "worst_gamma_state": {"x": x[:, worst].tolist(), "xdot": xdot[:, worst].tolist(), "y": y[:, worst].tolist(),
                                  "relative": float(rel["gamma"][worst]),
                                  "min_cardan_angle_deg": float(cardan_angles_deg(
                                      model.geometry, model.legs.exact, x[:3, worst]).min())},
            "_samples": rel}


# ---------------------------------------------------------------- b. (alpha, beta) maps

def _valid_cell(model: Model, x: np.ndarray) -> str:
    q = leg_lengths(model.geometry, tuple(x[:3]))
    lo, hi = model.limits.leg_length
    if np.any(q < lo) or np.any(q > hi):
        return "leg limits"
    return "ok" if _cardan_ok(model, x) else "cardan"


def tilt_maps(model: Model, functions: dict, grid: int = 41) -> dict:
    """Relative g and gamma differences over (alpha, beta) at the home r and wrist; the grid spans
    the box of the reachable tilts (found on a fine scan) with one cell of margin."""
    home = np.array(model.home)
    scan = np.linspace(-1.5, 1.5, 121)
    reach = [(a, b) for a in scan for b in scan
             if _valid_cell(model, np.array([a, b, *home[2:]])) != "leg limits"]
    ar, br = np.array(reach).T
    step = scan[1] - scan[0]
    alphas = np.linspace(ar.min() - step, ar.max() + step, grid)
    betas = np.linspace(br.min() - step, br.max() + step, grid)
    xs, status = [], []
    for b in betas:
        for a in alphas:
            x = np.array([a, b, *home[2:]])
            xs.append(x)
            status.append(_valid_cell(model, x))
    x = np.array(xs).T
    n = x.shape[1]
    ok = np.array([s == "ok" for s in status])
    ev = _evaluate(functions, x[:, ok], np.full((6, ok.sum()), MAP_XDOT), np.full((6, ok.sum()), MAP_Y))
    a, e = ev["approx"], ev["exact"]
    maps = {}
    for name in ("g", "gamma"):
        vals = np.full(n, np.nan)
        vals[ok] = _rel(a[name] - e[name], e[name])
        maps[name] = vals.reshape(grid, grid)  # [beta index, alpha index]
    out = {"grid": grid, "alpha": alphas.tolist(), "beta": betas.tolist(), "r": float(home[2]),
           "wrist": home[3:].tolist(), "xdot": MAP_XDOT, "y": MAP_Y,
           "cells": {"ok": int(ok.sum()), "outside leg limits": status.count("leg limits"),
                     f"within {CARDAN_MIN_DEG:g} deg of a Cardan singularity": status.count("cardan")}}
    at_home = _evaluate(functions, home[:, None], np.full((6, 1), MAP_XDOT), np.full((6, 1), MAP_Y))
    for name, m in maps.items():
        i = int(np.nanargmax(m))
        out[f"{name}_max"] = {"value": float(np.nanmax(m)), "alpha": float(alphas[i % grid]),
                              "beta": float(betas[i // grid])}
        out[f"{name}_min"] = float(np.nanmin(m))
        out[f"{name}_at_home"] = float(_rel(at_home["approx"][name] - at_home["exact"][name],
                                            at_home["exact"][name])[0])
        out[f"{name}_map"] = [[None if math.isnan(v) else float(v) for v in row] for row in m]
    return out


# ---------------------------------------------------------------- c., d. closed loop

def springs_in_series(sc: Scenario) -> dict:
    """The steady force along -n of the scenario's first plane (module docstring)."""
    pl = sc.planes[0]
    n = np.array(pl.normal)
    delta = float(np.dot(np.array(pl.point) - np.array(sc.target_position), n))
    k_imp = 1 / float(n @ np.linalg.solve(np.diag(sc.impedance["stiffness"]), n))
    force = k_imp * pl.stiffness * delta / (k_imp + pl.stiffness)
    return {"K": k_imp, "k_e": pl.stiffness, "delta": delta, "force": force}


def _angle_between(q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Rotation angle of r^-1 q for rows of unit quaternions (scalar first)."""
    dot = np.abs(np.sum(q * r, axis=1))
    vec = r[:, :1] * q[:, 1:] - q[:, :1] * r[:, 1:] - np.cross(r[:, 1:], q[:, 1:])
    return 2 * np.arctan2(np.linalg.norm(vec, axis=1), dot)


def _rms(v: np.ndarray) -> float:
    return float(np.sqrt(np.mean(v ** 2))) if len(v) else float("nan")


def closed_loop(h, sc: Scenario) -> tuple[dict, dict | None]:
    """Figures of one run, and its columns (None if it failed)."""
    try:
        columns, rows = run_simulation(h, sc)
    except (HarnessError, InputError) as exc:
        return {"failed": True, "error": str(exc)}, None
    c = {n: rows[:, i] for i, n in enumerate(columns)}
    t = c["t"]
    p = np.column_stack([c["px"], c["py"], c["pz"]])
    pd = np.column_stack([c["pdx"], c["pdy"], c["pdz"]])
    pc = np.column_stack([c["pcx"], c["pcy"], c["pcz"]])
    q = np.column_stack([c["qw"], c["qx"], c["qy"], c["qz"]])
    qd = np.column_stack([c["qdw"], c["qdx"], c["qdy"], c["qdz"]])
    qc = np.column_stack([c["qcw"], c["qcx"], c["qcy"], c["qcz"]])
    e_d, e_c = np.linalg.norm(p - pd, axis=1), np.linalg.norm(p - pc, axis=1)
    o_d, o_c = _angle_between(q, qd), _angle_between(q, qc)
    during, after = t <= sc.move_time, t > sc.move_time
    tau = np.column_stack([c[f"tau{i}"] for i in range(1, 7)])
    out = {"failed": False,
           "position_error_desired": {"during_move_max": float(e_d[during].max()), "during_move_rms": _rms(e_d[during]),
                                      "after_move_max": float(e_d[after].max()), "after_move_rms": _rms(e_d[after]),
                                      "final": float(e_d[-1])},
           "orientation_error_desired": {"during_move_max": float(o_d[during].max()),
                                         "after_move_max": float(o_d[after].max()), "final": float(o_d[-1])},
           "position_error_compliant": {"max": float(e_c.max()), "rms": _rms(e_c), "final": float(e_c[-1])},
           "orientation_error_compliant": {"max": float(o_c.max()), "final": float(o_c[-1])},
           "peak_tau_legs": float(np.abs(tau[:, :3]).max()), "peak_tau_wrist": float(np.abs(tau[:, 3:]).max())}
    if sc.planes:
        # fx, fy, fz are the MEASURED wrench (with the sensor noise, if any); the true contact
        # force's mean over the window is k_e mean(penetration) + d_e (mean penetration rate).
        pl = sc.planes[0]
        n = np.array(pl.normal)
        steady = t >= t[-1] - STEADY_WINDOW + 1e-12
        fn = -(np.column_stack([c["fx"], c["fy"], c["fz"]]) @ n)
        pen = (np.array(pl.point) - p) @ n
        ts, ps = t[steady], pen[steady]
        true = pl.stiffness * float(ps.mean()) + pl.damping * float((ps[-1] - ps[0]) / (ts[-1] - ts[0]))
        pred = springs_in_series(sc)["force"]
        mean = float(fn[steady].mean())
        out["steady_force"] = {"mean_fz": float(c["fz"][steady].mean()), "mean_normal": mean,
                               "std_normal": float(fn[steady].std()), "prediction": pred,
                               "error": mean - pred, "relative_error": (mean - pred) / pred,
                               "true_mean_normal": true, "true_error": true - pred,
                               "true_relative_error": (true - pred) / pred,
                               "in_contact_whole_window": bool(np.all(ps > 0)),
                               "peak_normal": float(fn.max())}
    # The contact-force trace is the force along the plane's normal (fz for the shipped ceiling).
    force = fn if sc.planes else c["fz"]
    return out, {"t": t, "fz": force, "e_d": e_d, "e_c": e_c, "o_d": o_d}


# ---------------------------------------------------------------- plots

def _plots(result: dict, samples: dict, traces: dict, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tricept.analysis.plot import save_figure

    def save(fig, name: str) -> Path:
        return save_figure(fig, out / name, DPI)

    paths = []
    # a. percentile bars, log scale (an exact 0 is drawn at the floor)
    floor = 1e-18
    names = list(result["states"]["relative"])
    fig, ax = plt.subplots(figsize=(9, 4))
    width = 0.2
    for j, key in enumerate(PERCENTILES):
        vals = [max(result["states"]["relative"][n][key], floor) for n in names]
        ax.bar(np.arange(len(names)) + (j - 1.5) * width, vals, width, label=key)
    ax.set_yscale("log")
    ax.set_xticks(np.arange(len(names)), names, rotation=30, ha="right")
    ax.set_ylabel("|approx - exact| / |exact|")
    ax.set_title(f"a. Relative difference, approximate vs exact model, {result['states']['n_states']} random states "
                 f"(floor {floor:g} = exactly 0)", fontsize=9)
    ax.grid(True, axis="y", which="major")
    ax.legend(fontsize=8)
    paths.append(save(fig, "a_relative_differences.png"))

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.5))
    for ax, n in zip(axes, ("g", "gamma")):
        v = samples[n]
        ax.hist(np.log10(np.maximum(v, floor)), bins=40)
        ax.set_xlabel(f"log10 relative difference of {n}")
        ax.set_ylabel("states")
        ax.grid(True)
    axes[0].set_title("a. gravity g", fontsize=9)
    axes[1].set_title("a. inverse dynamics gamma", fontsize=9)
    paths.append(save(fig, "a_histograms.png"))

    # b. maps
    mp = result["maps"]
    id_title = f"inverse dynamics, xdot = {MAP_XDOT:g}, y = {MAP_Y:g} (all coords)"
    for n, title in (("g", "gravity g"), ("gamma", id_title)):
        m = np.array([[np.nan if v is None else v for v in row] for row in mp[f"{n}_map"]])
        fig, ax = plt.subplots(figsize=(5.6, 4.6))
        im = ax.pcolormesh(mp["alpha"], mp["beta"], np.ma.masked_invalid(m) * 100, shading="nearest", cmap="viridis")
        fig.colorbar(im, ax=ax, label="relative difference [%]")
        ax.set_xlabel("alpha [rad]")
        ax.set_ylabel("beta [rad]")
        ax.set_title(f"b. {title}\nr = {mp['r']:g} m, wrist at home; blank: outside the leg limits", fontsize=9)
        ax.set_aspect("equal")
        paths.append(save(fig, f"b_{n}_map.png"))

    # c. controller comparison on the exact plant
    pred = result["closed_loop"]["push"]["prediction"]["force"]
    fig, axes = plt.subplots(2, 1, figsize=(8, 6))
    late = []
    for ctl in CONTROLLERS:
        tr = traces.get(("push", ctl))
        if tr is not None:
            axes[0].plot(tr["t"], tr["fz"], label=f"{ctl} controller")
            axes[1].plot(tr["t"], tr["fz"] - pred, label=f"{ctl} controller")
            late.append(tr["fz"][tr["t"] >= 1.5] - pred)
    if late:
        lo, hi = min(v.min() for v in late), max(v.max() for v in late)
        pad = 0.1 * max(hi - lo, 1e-3)
        axes[1].set_ylim(lo - pad, hi + pad)
    axes[0].axhline(pred, color="k", ls=":", label=f"springs in series {pred:.4g} N")
    axes[0].set_ylabel("normal force [N]")
    axes[0].set_title("c. push on the exact plant: contact force", fontsize=9)
    axes[1].set_ylabel("normal force - prediction [N]")
    axes[1].set_xlim(1.5, None)
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True)
        ax.legend(fontsize=8)
    paths.append(save(fig, "c_contact_force.png"))

    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    for ctl in CONTROLLERS:
        tr = traces.get(("free", ctl))
        if tr is not None:
            axes[0].semilogy(tr["t"], np.maximum(tr["e_d"], 1e-12), label=f"{ctl} controller")
            axes[1].semilogy(tr["t"], np.maximum(tr["o_d"], 1e-12), label=f"{ctl} controller")
    axes[0].set_ylabel("|p_e - p_d| [m]")
    axes[0].set_title("c. free motion on the exact plant: tracking error (move ends at the dotted line)", fontsize=9)
    axes[1].set_ylabel("orientation error [rad]")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.axvline(result["closed_loop"]["free"]["move_time"], color="k", ls=":")
        ax.grid(True)
        ax.legend(fontsize=8)
    paths.append(save(fig, "c_tracking_error.png"))

    # d. robustness: steady-force error per case
    cases = [c for c, _ in ROBUSTNESS]
    fig, ax = plt.subplots(figsize=(8, 3.8))
    for j, ctl in enumerate(CONTROLLERS):
        vals = [result["robustness"][c][ctl].get("steady_force", {}).get("error", np.nan) for c in cases]
        ax.bar(np.arange(len(cases)) + (j - 0.5) * 0.35, vals, 0.35, label=f"{ctl} controller")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xticks(np.arange(len(cases)), cases, rotation=20, ha="right", fontsize=8)
    ax.set_ylabel("steady force - prediction [N]")
    ax.set_title("d. push on the exact plant: steady-force error (mean of the last 0.5 s); a missing bar: failed",
                 fontsize=9)
    ax.grid(True, axis="y")
    ax.legend(fontsize=8)
    paths.append(save(fig, "d_steady_force_error.png"))
    return paths


# ---------------------------------------------------------------- the study

def study_scenarios(model: Model, progress: Callable[[str], None] = print) -> tuple[Scenario, Scenario]:
    """(free, push): the shipped scenarios where they fit the model; otherwise the demo's push
    task placed about the model's home pose (tricept.io.placement.push_scenario) and the same motion
    without the surface, so that the study runs on any valid model with the exact leg keys."""
    try:
        return (load_scenario(SHIPPED_SCENARIOS / "free.toml", model),
                load_scenario(SHIPPED_SCENARIOS / "push.toml", model))
    except InputError as exc:
        progress(f"the shipped scenarios do not fit model '{model.name}' ({exc.problems[0]}); using the demo's "
                 "push task placed about its home pose, and the same motion without the surface")
    push = push_scenario(model)
    return replace(push, planes=(), source="demo push task without the surface"), push


def run_exact_study(model_path, out_dir, n_states: int = 2000, progress: Callable[[str], None] = print,
                    grid: int = 41) -> dict:
    """Run parts a-d (module docstring) on the model file ``model_path`` (None: the shipped one),
    write the PNGs and ``exact_study.json`` into ``out_dir`` and return the JSON's dict."""
    t_start = time.perf_counter()
    model = load_model(model_path)
    check_exact_model(model, str(model_path or ""))
    if n_states < 1:
        raise InputError(f"--states {n_states}: must be at least 1")
    if grid < 3:
        raise InputError(f"grid {grid}: must be at least 3")
    free, push = study_scenarios(model, progress)
    out = Path(out_dir)
    h = load_harness(model, progress)
    functions = h.functions

    progress(f"a. {n_states} random states")
    states = state_differences(model, functions, n_states)
    samples = states.pop("_samples")
    progress(f"b. {grid}x{grid} (alpha, beta) maps")
    maps = tilt_maps(model, functions, grid)

    progress("c. free and push on the exact plant, both controllers")
    traces = {}
    closed = {}
    for name, sc in (("free", free), ("push", push)):
        closed[name] = {"move_time": sc.move_time, "duration": sc.duration}
        if sc.planes:
            closed[name]["prediction"] = springs_in_series(sc)
        for ctl in CONTROLLERS:
            figures, tr = closed_loop(h, replace(sc, plant="exact", controller_model=ctl))
            closed[name][ctl] = figures
            traces[(name, ctl)] = tr
            if figures["failed"]:
                progress(f"   {name}, {ctl} controller FAILED: {figures['error']}")

    progress("d. robustness cases on push")
    robust = {}
    for case, fields in ROBUSTNESS:
        robust[case] = {"fields": fields}
        for ctl in CONTROLLERS:
            figures, _ = closed_loop(h, replace(push, plant="exact", controller_model=ctl, **fields))
            robust[case][ctl] = figures
            if figures["failed"]:
                progress(f"   {case}, {ctl} controller FAILED: {figures['error']}")

    result = {"model": {"name": model.name, "sha256": model.sha256,
                        "file": str(model_path) if model_path else "tricept/models/tricept.toml"},
              "cardan_min_deg": CARDAN_MIN_DEG, "steady_window_s": STEADY_WINDOW,
              "states": states, "maps": maps, "closed_loop": closed, "robustness": robust}
    out.mkdir(parents=True, exist_ok=True)
    progress("plots")
    paths = _plots(result, samples, traces, out)
    result["files"] = [p.name for p in paths] + ["exact_study.json", "tables.md"]
    result["wall_time_s"] = time.perf_counter() - t_start
    result = json_safe({**measured_stamp(), **result})
    (out / "exact_study.json").write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    (out / "tables.md").write_text(format_tables(result), encoding="utf-8")
    return result


def _g(v, fmt: str = ".3g") -> str:
    return "n/a" if v is None else format(v, fmt)


def format_tables(result: dict) -> str:
    """Markdown tables of parts a, c and d (docs/exact_model.md)."""
    lines = ["| quantity | median | p90 | p99 | max |", "| --- | --- | --- | --- | --- |"]
    for name, s in result["states"]["relative"].items():
        lines.append(f"| {name} | " + " | ".join(_g(s[k]) for k in PERCENTILES) + " |")
    lines += ["", "| free, exact plant | pos. err. during move max / RMS [mm] | pos. err. after move max / RMS [mm] | "
                  "final [mm] | orient. err. during / after move max [mrad] | peak abs tau1..3 [N] | "
                  "peak abs tau4..6 [N m] |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for ctl in CONTROLLERS:
        r = result["closed_loop"]["free"][ctl]
        if r["failed"]:
            lines.append(f"| {ctl} controller | **failed**: {r['error']} | | | | | |")
            continue
        pe, oe = r["position_error_desired"], r["orientation_error_desired"]
        lines.append(f"| {ctl} controller | {pe['during_move_max'] * 1e3:.3g} / {pe['during_move_rms'] * 1e3:.3g} | "
                     f"{pe['after_move_max'] * 1e3:.3g} / {pe['after_move_rms'] * 1e3:.3g} | {pe['final'] * 1e3:.3g} | "
                     f"{oe['during_move_max'] * 1e3:.3g} / {oe['after_move_max'] * 1e3:.3g} | "
                     f"{r['peak_tau_legs']:.4g} | {r['peak_tau_wrist']:.4g} |")
    pred = result["closed_loop"]["push"]["prediction"]
    lines += ["", f"Prediction: K k_e delta / (K + k_e) = {pred['K']:g} * {pred['k_e']:g} * {pred['delta']:.6g} / "
                  f"({pred['K']:g} + {pred['k_e']:g}) = {pred['force']:.10g} N.", ""]
    lines += ["| push, exact plant | steady force along the normal (fz for the ceiling), mean of last 0.5 s [N] | "
              "minus prediction [N] | "
              "inner-loop err. max / RMS [mm] | orient. err. vs compliant frame max [mrad] | peak abs tau1..3 [N] | "
              "peak abs tau4..6 [N m] |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for ctl in CONTROLLERS:
        r = result["closed_loop"]["push"][ctl]
        if r["failed"]:
            lines.append(f"| {ctl} controller | **failed**: {r['error']} | | | | | |")
            continue
        sf, pc = r["steady_force"], r["position_error_compliant"]
        lines.append(f"| {ctl} controller | {sf['mean_normal']:.10g} | {sf['error']:+.3g} "
                     f"({sf['relative_error'] * 100:+.3g} %) | {pc['max'] * 1e3:.3g} / {pc['rms'] * 1e3:.3g} | "
                     f"{r['orientation_error_compliant']['max'] * 1e3:.3g} | {r['peak_tau_legs']:.4g} | "
                     f"{r['peak_tau_wrist']:.4g} |")
    lines += ["", "| case (push, exact plant) | controller | measured normal force, mean [N] | minus prediction [N] | "
                  "std of measured [N] | true force minus prediction [N] | inner-loop err. max / RMS [mm] | "
                  "orient. err. max [mrad] | peak abs tau1..3 [N] | peak abs tau4..6 [N m] |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for case, _ in ROBUSTNESS:
        for ctl in CONTROLLERS:
            r = result["robustness"][case][ctl]
            if r["failed"]:
                lines.append(f"| {case} | {ctl} | **failed**: {r['error']} | | | | | | | |")
                continue
            sf, pc = r["steady_force"], r["position_error_compliant"]
            lines.append(f"| {case} | {ctl} | {sf['mean_normal']:.6g} | {sf['error']:+.3g} "
                         f"({sf['relative_error'] * 100:+.2g} %) | {sf['std_normal']:.2g} | {sf['true_error']:+.3g} | "
                         f"{pc['max'] * 1e3:.3g} / {pc['rms'] * 1e3:.3g} | "
                         f"{r['orientation_error_compliant']['max'] * 1e3:.3g} | {r['peak_tau_legs']:.4g} | "
                         f"{r['peak_tau_wrist']:.4g} |")
    return "\n".join(lines) + "\n"
