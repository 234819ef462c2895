"""The plots and numbers of docs/identification.md, from a simulated robot.

    .venv/bin/python examples/identification.py --out docs/identification

1. The "true" robot: the shipped model with changed bodies (the plant of
   tests/ident/test_identification_e2e.py: masses x 0.85 to 1.3, centres of mass moved, a heavier
   wrist3 with a product of inertia, the legs' bodies changed too), written as a model file.
2. The motion: ``tricept excite``'s trajectory for the shipped model (``tricept.ident.excite.optimise``
   with its default options: five harmonics, period 10 s, seed 0).
3. Noise-free recovery: the exact x, xdot, xddot and forces straight into the least squares.
4. The log: 200 Hz over three periods, ``tau = J^T gamma`` of the true robot's exact model,
   noise of 1e-5 m on the legs, 1e-4 rad on the wrist and 1 % of each channel's RMS force.
5. ``tricept identify LOG --out IDENTIFIED.toml --plots OUT``, as a user runs it.
6. Validation on another motion (seed 7, period 8 s): the identified model's forces against
   the true ones, and the nominal model's.
7. For comparison, the same with a random, not optimised, Fourier motion
   (``tricept.ident.identify.random_motion``, seed 0) instead of the excitation.

Writes into OUT: excitation.png, condition.png, identify_fit.png, identify_parameters.png
(redrawn with the true values), validation.png, identification.json (every number) and
tables.md (the tables of the doc); the log and the identified model go to --work.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tricept.analysis.plot import save_figure  # noqa: E402
from tricept.cli import main as tricept_main  # noqa: E402
from tricept.derive import parameters as params  # noqa: E402
from tricept.derive.regressor import base_parameters  # noqa: E402
from tricept.ident.excite import ExciteOptions, optimise  # noqa: E402
from tricept.ident.identify import (FORCE_UNITS, changed_robot_text, identify_from_states,  # noqa: E402
                                    plot_parameters, predict_tau, random_motion, simulated_log, stacked_regressor,
                                    write_log)
from tricept.io.provenance import measured_stamp  # noqa: E402
from tricept.model import load_model  # noqa: E402

SAMPLE_RATE, DURATION = 200.0, 30.0
VALIDATION_SEED, VALIDATION_PERIOD = 7, 8.0


def true_text(nominal) -> str:
    """The true robot: :func:`tricept.ident.identify.changed_robot_text`."""
    return changed_robot_text(nominal, "the true robot of examples/identification.py")


def plot_excitation(t, x, q, path: Path) -> Path:
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(9, 6))
    for j, name in enumerate(("alpha [rad]", "beta [rad]", "r [m]")):
        axes[0].plot(t, x[:, j], label=name)
    for j in range(3):
        axes[0].plot(t, q[:, j], "--", lw=1, label=f"q{j + 1} [m]")
    for j, name in enumerate(("q4", "q5", "q6")):
        axes[1].plot(t, x[:, 3 + j], label=f"{name} [rad]")
    axes[0].set_title("Excitation: parallel structure (x_p and leg lengths)")
    axes[1].set_title("Excitation: wrist")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True)
        ax.legend(loc="upper right", fontsize=7, ncol=3)
    return save_figure(fig, path)


def plot_condition(singular_scaled, names, v_last, path: Path) -> Path:
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    axes[0].semilogy(np.arange(1, len(singular_scaled) + 1), singular_scaled / singular_scaled[0], "o-", ms=3)
    axes[0].set_title(f"Singular values of W (unit columns, one period), cond {singular_scaled[0] / singular_scaled[-1]:.4g}",
                      fontsize=10)
    axes[0].set_xlabel("index")
    axes[0].set_ylabel("s_k / s_1")
    axes[0].grid(True)
    order = np.argsort(-np.abs(v_last))[:10]
    axes[1].barh(np.arange(10)[::-1], np.abs(v_last[order]))
    axes[1].set_yticks(np.arange(10)[::-1])
    axes[1].set_yticklabels([names[i] for i in order], fontsize=8)
    axes[1].set_title("Least excited direction: largest components")
    axes[1].grid(True, axis="x")
    return save_figure(fig, path)


def plot_validation(t, true, identified, nominal, path: Path) -> Path:
    fig, axes = plt.subplots(3, 2, sharex=True, figsize=(10, 8))
    for j in range(6):
        ax = axes[j % 3, j // 3]
        rms = np.sqrt(np.mean(true[:, j] ** 2))
        e_id = 100 * np.sqrt(np.mean((identified[:, j] - true[:, j]) ** 2)) / rms
        e_nom = 100 * np.sqrt(np.mean((nominal[:, j] - true[:, j]) ** 2)) / rms
        ax.plot(t, true[:, j], "k-", lw=1.6, label="true robot")
        ax.plot(t, identified[:, j], "--", lw=1.2, label="identified model")
        ax.plot(t, nominal[:, j], ":", lw=1.2, label="nominal model")
        ax.set_title(f"tau{j + 1} [{FORCE_UNITS[j]}]: RMS error identified {e_id:.2g} %, nominal {e_nom:.2g} %",
                     fontsize=9)
        ax.grid(True)
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 1].set_xlabel("t [s]")
    fig.suptitle("Validation: a different motion (seed 7, period 8 s)")
    return save_figure(fig, path)


def run(out: Path, work: Path) -> dict:
    began = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    work.mkdir(parents=True, exist_ok=True)
    nominal = load_model(None)
    true_path = work / "true.toml"
    true_path.write_text(true_text(nominal))
    plant = load_model(true_path)
    base = base_parameters(nominal)
    truth = base.matrix @ params.standard_values(plant)
    t0 = time.perf_counter()
    motion = optimise(nominal, ExciteOptions(seed=0), progress=lambda m: print(m, file=sys.stderr))
    numbers: dict = {"sample_rate_hz": SAMPLE_RATE, "duration_s": DURATION,
                     "excite": {"condition": motion.condition, "condition_start": motion.condition_start,
                                "condition_unscaled": motion.condition_unscaled,
                                "seconds": time.perf_counter() - t0, "options": "ExciteOptions(seed=0)"}}

    # Noise-free recovery (no filter).
    t0 = time.perf_counter()
    t = np.arange(0.0, 10.0, 0.01)
    x, xd, xdd = motion.evaluate(t)
    est0 = identify_from_states(nominal, x, xd, xdd, predict_tau(plant, x, xd, xdd))
    floor = 1e-6 * np.abs(truth).max()
    rel = np.abs(est0.values - truth) / np.maximum(np.abs(truth), floor)
    numbers["noise_free"] = {"max_relative_error": float(rel.max()), "worst": base.names[int(np.argmax(rel))],
                             "condition_W": est0.condition, "condition_W_unit_columns": est0.condition_scaled,
                             "rows": len(t), "seconds": time.perf_counter() - t0}
    a = stacked_regressor(nominal, x, xd, xdd)
    w = (a / est0.channel_sigma[None, :, None]).reshape(-1, base.size)
    ws = w / np.linalg.norm(w, axis=0)
    _, s, vt = np.linalg.svd(ws, full_matrices=False)
    numbers["noise_free"]["singular_values_unit_columns"] = (s / s[0]).tolist()
    numbers["noise_free"]["singular_values_within_factor_ten"] = int((s / s[0] >= 0.1).sum())
    numbers["noise_free"]["least_excited_direction"] = dict(zip(base.names, vt[-1].tolist()))
    plot_condition(s, base.names, vt[-1], out / "condition.png")

    # The noisy log and the command line.
    log = simulated_log(plant, np.arange(0.0, DURATION, 1.0 / SAMPLE_RATE), motion, seed=1)
    data = write_log(work / "log.csv", log)
    plot_excitation(log["t"], log["x"], log["q_clean"], out / "excitation.png")
    identified_path = work / "identified.toml"
    t0 = time.perf_counter()
    command = ["identify", str(data), "--out", str(identified_path), "--plots", str(out)]
    print("tricept " + " ".join(command), file=sys.stderr)
    if tricept_main(command) != 0:
        raise SystemExit("tricept identify failed")
    numbers["identify_seconds"] = time.perf_counter() - t0
    meta = json.loads(identified_path.with_name(identified_path.stem + ".meta.json").read_text())["identification"]
    rows = meta["base_parameters"]
    estimate = np.array([r["identified"] for r in rows])
    sigma = np.array([r["sigma"] for r in rows])
    consistent = np.array([r["consistent"] for r in rows])
    plot_parameters(base.names, base.values, estimate, sigma, consistent, out / "identify_parameters.png", true=truth)
    z = (estimate - truth) / sigma
    numbers["noisy"] = {"max_abs_error_in_sigma": float(np.abs(z).max()), "worst": base.names[int(np.argmax(np.abs(z)))],
                        "errors_in_sigma": dict(zip(base.names, z.tolist())), **{k: meta[k] for k in
                                                                                 ("filter", "least_squares",
                                                                                  "consistent")}}
    standard = numbers["noisy"]["consistent"].pop("standard_parameters", None) or {}
    names = params.standard_names(nominal)
    nominal_std = dict(zip(names, params.standard_values(nominal).tolist()))
    true_std = dict(zip(names, params.standard_values(plant).tolist()))
    numbers["noisy"]["masses_kg"] = {n[:-2]: {"nominal": nominal_std[n], "true": true_std[n], "identified": standard.get(n)}
                                     for n in names if n.endswith(".m")}
    numbers["noisy"]["base"] = {r["name"]: {"nominal": r["nominal"], "true": float(tv), "identified": r["identified"],
                                            "sigma": r["sigma"], "relative_sigma_percent": r["relative_sigma_percent"],
                                            "consistent": r["consistent"]} for r, tv in zip(rows, truth)}
    ls = numbers["noisy"]["least_squares"]
    numbers["noisy"]["residual_percent_of_rms"] = [100 * a / b for a, b in zip(ls["residual_rms"], ls["tau_rms"])]
    numbers["noisy"]["errors_in_sigma_spread"] = float(np.std(z))
    numbers["noisy"]["beyond_1_sigma"] = int((np.abs(z) > 1).sum())
    numbers["noisy"]["beyond_2_sigma"] = int((np.abs(z) > 2).sum())

    def rel_range(pick):  # over the parameters whose true value is not zero
        v = [r["relative_sigma_percent"] for r, tv in zip(rows, truth)
             if pick(r["name"]) and tv != 0 and r["relative_sigma_percent"] is not None]
        return [min(v), max(v)] if v else None
    numbers["noisy"]["relative_sigma_percent_range"] = {
        "wrist2, wrist3": rel_range(lambda n: n.startswith(("wrist2.", "wrist3."))),
        "parallel-structure inertias": rel_range(lambda n: n == "gimbal.IxxR" or n.startswith(("sleeve.I", "legs.I")))}

    # Validation on another motion.
    identified = load_model(identified_path)
    tv = np.arange(0.0, VALIDATION_PERIOD, 0.01)
    xv, xdv, xddv = random_motion(nominal, seed=VALIDATION_SEED, period=VALIDATION_PERIOD).evaluate(tv)
    tau_true = predict_tau(plant, xv, xdv, xddv)
    tau_id, tau_nom = predict_tau(identified, xv, xdv, xddv), predict_tau(nominal, xv, xdv, xddv)
    plot_validation(tv, tau_true, tau_id, tau_nom, out / "validation.png")
    rms = np.sqrt(np.mean(tau_true ** 2, axis=0))
    numbers["validation"] = {
        "rms_force": rms.tolist(),
        "identified_percent": (100 * np.sqrt(np.mean((tau_id - tau_true) ** 2, axis=0)) / rms).tolist(),
        "nominal_percent": (100 * np.sqrt(np.mean((tau_nom - tau_true) ** 2, axis=0)) / rms).tolist()}

    # The same with a random, not optimised, motion of the same form (for comparison).
    from tricept.ident.identify import run_identify

    random_log = simulated_log(plant, np.arange(0.0, DURATION, 1.0 / SAMPLE_RATE), random_motion(nominal, seed=0),
                               seed=1)
    result = run_identify(write_log(work / "log_random.csv", random_log), None, work / "identified_random.toml")
    z_random = (result.estimate.values - truth) / result.estimate.sigma
    tau_random = predict_tau(result.identified, xv, xdv, xddv)
    numbers["random_motion"] = {
        "condition_W_unit_columns": result.estimate.condition_scaled,
        "max_abs_error_in_sigma": float(np.abs(z_random).max()),
        "sigma_random_over_sigma_excite": dict(zip(base.names, (result.estimate.sigma / sigma).tolist())),
        "validation_identified_percent": (100 * np.sqrt(np.mean((tau_random - tau_true) ** 2, axis=0)) / rms).tolist()}
    for part, key in (("validation", "identified_percent"), ("random_motion", "validation_identified_percent")):
        numbers[part][key + "_range"] = [min(numbers[part][key]), max(numbers[part][key])]
    numbers["seconds"] = time.perf_counter() - began

    (out / "identification.json").write_text(json.dumps({**measured_stamp(), **numbers}, indent=2, sort_keys=True) + "\n")
    (out / "tables.md").write_text(tables(base, rows, truth, z))
    return numbers


def tables(base, rows, truth, z) -> str:
    lines = ["# Tables of docs/identification.md (written by examples/identification.py)", "",
             "## Base parameters of the shipped model", "",
             "| # | base parameter | definition (standard parameters) | value |", "| --- | --- | --- | --- |"]
    for i, (n, d, v) in enumerate(zip(base.names, base.definitions, base.values), start=1):
        lines.append(f"| {i} | `{n}` | `{d}` | {v:.6g} |")
    lines += ["", "## The simulated identification", "",
              "| base parameter | nominal | true | identified | sigma | sigma % | error / sigma | consistent |",
              "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for r, tv, zz in zip(rows, truth, z):
        rel = r["relative_sigma_percent"]
        lines.append(f"| `{r['name']}` | {r['nominal']:.6g} | {tv:.6g} | {r['identified']:.6g} | {r['sigma']:.3g} | "
                     f"{'-' if rel is None else f'{rel:.3g}'} | {zz:+.2f} | {r['consistent']:.6g} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="docs/identification", help="folder for the plots, JSON and tables")
    parser.add_argument("--work", default="build/identification", help="folder for the log and the model files")
    args = parser.parse_args()
    result = run(Path(args.out), Path(args.work))
    print(json.dumps({k: result[k] for k in ("noise_free", "validation", "seconds")}, indent=1))
