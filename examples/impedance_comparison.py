"""The plots and numbers of docs/impedance.md: the quaternion-based rotational impedance (19)
against the classical Euler-angle forms, in closed-loop simulations of the shipped model.

    .venv/bin/python examples/impedance_comparison.py --out docs/impedance

Runs the shipped scenarios ``moment`` and ``tilted`` (tricept/scenarios/) with
``[impedance] orientation`` set to each form (tricept/analysis/impedance_study.py says what is measured),
and writes into OUT: general_axis.png, near_singularity.png, tilted.png, impedance.json (every
number) and tables.md (the tables of the doc). About 90 simulations of 7-8 s, some 30 s.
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

from tricept.analysis import impedance_study as st  # noqa: E402
from tricept.analysis.plot import orientation_error, save_figure  # noqa: E402
from tricept.io.provenance import measured_stamp  # noqa: E402
from tricept.model import load_model  # noqa: E402
from tricept.native.harness_lib import load_harness  # noqa: E402

COLORS = {"quaternion": "tab:blue", "euler_zyz": "tab:red", "euler_zyx": "tab:green"}


def plot_general_axis(res: dict, path: Path) -> Path:
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for form in st.FORMS:
        sweep = res["magnitude_sweep"][form]
        mu = [np.linalg.norm(r["moment_desired"]) for r in sweep]
        axes[0].plot(mu, [np.degrees(r["angle"]) for r in sweep], "o-", color=COLORS[form], label=st.LABELS[form])
        axes[1].plot(mu, [np.degrees(r["misalignment"]) for r in sweep], "o-", color=COLORS[form],
                     label=st.LABELS[form])
    mu = np.linspace(0, 50, 200)
    axes[0].plot(mu, np.degrees(np.arcsin(mu / 50)), "k:", label="asin(|mu| / 50)")
    axes[0].set(xlabel="|mu| [N m]", ylabel="rotation of the tool [deg]",
                title="static moment about R_d [12, -9, 15] / |.|")
    axes[1].set(xlabel="|mu| [N m]", ylabel="angle between rotation axis and moment [deg]",
                title="misalignment (isotropic K_o = 50 I)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    return save_figure(fig, path)


def plot_near_singularity(res: dict, path: Path) -> Path:
    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    for form in st.FORMS:
        sweep = res["direction_sweep"][form]
        axes[0, 0].semilogy([r["psi_deg"] for r in sweep],
                            [min(r["effective_stiffness"], 1e6) for r in sweep], "o-", color=COLORS[form],
                            label=st.LABELS[form])
        run = res["runs"][("near_singular", form)]
        t = run.columns["t"]
        angle = orientation_error(run.columns, ["qw", "qx", "qy", "qz"], ["qdw", "qdx", "qdy", "qdz"])
        axes[0, 1].plot(t, np.degrees(angle), color=COLORS[form], label=st.LABELS[form])
        axes[1, 0].plot(t, np.linalg.norm(run.series("mux_el", "muy_el", "muz_el"), axis=1), color=COLORS[form],
                        label=st.LABELS[form])
        tau = run.series("tau4", "tau5", "tau6")
        for j, style in enumerate(("-", "--", ":")):
            axes[1, 1].plot(t, tau[:, j], style, color=COLORS[form], lw=1, label=st.LABELS[form] if j == 0 else None)
    axes[0, 0].set(xlabel="moment direction psi from the desired x axis [deg]",
                   ylabel="|mu| / rotation [N m/rad] (capped at 1e6)",
                   title="effective stiffness, |mu| = 15 N m, K_o = 50 I")
    axes[0, 1].set(xlabel="t [s]", ylabel="rotation of the tool [deg]", title="psi = 1 deg: rotation from the desired frame")
    axes[1, 0].set(xlabel="t [s]", ylabel="|elastic moment| [N m]", title="psi = 1 deg: the stiffness' moment")
    axes[1, 1].set(xlabel="t [s]", ylabel="wrist torques [N m]", title="psi = 1 deg: wrist torques (tau4 -, tau5 --, tau6 :)")
    for ax in axes.ravel():
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    return save_figure(fig, path)


def plot_tilted(res: dict, path: Path) -> Path:
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for form in st.FORMS:
        run = res["runs"][("tilted", form)]
        t = run.columns["t"]
        r = res["tilted"][form]
        axes[0].plot(t, np.degrees(r["twist_series"]), color=COLORS[form], label=st.LABELS[form])
        axes[1].plot(t, np.degrees(r["tilt_series"]), color=COLORS[form], label=st.LABELS[form])
        normal = np.array(run.scenario.planes[0].normal)
        axes[2].plot(t, -run.series("fx", "fy", "fz") @ normal, color=COLORS[form], label=st.LABELS[form])
    axes[0].set(xlabel="t [s]", ylabel="twist about the normal z_t [deg]", title="twist (stiffness 200 N m/rad)")
    axes[1].set(xlabel="t [s]", ylabel="tilt of the tool axis from z_t [deg]", title="tilt (stiffness 10 N m/rad)")
    axes[2].set(xlabel="t [s]", ylabel="normal force [N]", title="contact force on the tilted surface")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    return save_figure(fig, path)


def _g(v: float, digits: int = 4) -> str:
    if isinstance(v, str) or not np.isfinite(v):
        return "inf"
    return f"{v:.{digits}g}"


def tables(res: dict) -> str:
    lines = ["<!-- written by examples/impedance_comparison.py -->", "",
             "**Static moment about a general axis** (`moment`, mu = R_d [12, -9, 15] N m, |mu| = 21.21 N m, "
             "K_o = 50 I):", "",
             "| form | rotation [rad] | misalignment of axis and moment [rad] | [deg] | |mu| / rotation [N m/rad] |",
             "| --- | --- | --- | --- | --- |"]
    for form in st.FORMS:
        r = res["general_axis"][form]
        lines.append(f"| {st.LABELS[form]} | {_g(r['angle'], 6)} | {_g(r['misalignment'], 3)} | "
                     f"{_g(np.degrees(r['misalignment']), 3)} | {_g(r['effective_stiffness'])} |")
    lines += ["", "**Moment about each eigenvector of K_o** (`moment` with K_o = diag(50, 80, 120), mu_i = 20, 55, "
              "-90 N m about the desired x, y, z axes):", "",
              "| form | axis | rotation [rad] | asin(|mu_i| / gamma_i) [rad] | difference [rad] | misalignment [rad] |",
              "| --- | --- | --- | --- | --- | --- |"]
    for form in st.FORMS:
        for r in res["eigenvector"][form]:
            lines.append(f"| {st.LABELS[form]} | {'xyz'[r['axis_index']]} | {_g(r['angle'], 8)} | {_g(r['asin'], 8)} | "
                         f"{_g(r['error_vs_asin'], 2)} | {_g(r['misalignment'], 2)} |")
    lines += ["", "**Near the ZYZ singularity** (`moment`, |mu| = 15 N m in the desired x-y plane at psi from x, "
              "K_o = 50 I): |mu| / rotation in N m/rad, and the largest commanded wrist torque in N m:", "",
              "| psi [deg] | " + " | ".join(f"{st.LABELS[f]} stiffness | max wrist tau" for f in st.FORMS) + " |",
              "| --- |" + " --- | --- |" * len(st.FORMS)]
    for k, psi in enumerate(r["psi_deg"] for r in res["direction_sweep"]["quaternion"]):
        cells = []
        for form in st.FORMS:
            r = res["direction_sweep"][form][k]
            cells += [_g(r["effective_stiffness"]), _g(r["max_abs_wrist_tau"])]
        lines.append(f"| {psi:g} | " + " | ".join(cells) + " |")
    lines += ["", "**Tilted surface** (`tilted`, K_o = diag(10, 10, 200) in the task frame, 3 N m about "
              "(x_t + y_t) / sqrt 2, 29.41 N expected on the normal):", "",
              "| form | twist about the normal [rad] | tilt from the normal [rad] | misalignment [rad] | "
              "normal force [N] | tangential force [N] |", "| --- | --- | --- | --- | --- | --- |"]
    for form in st.FORMS:
        r = res["tilted"][form]
        lines.append(f"| {st.LABELS[form]} | {_g(r['twist'], 3)} | {_g(r['tilt'], 6)} | {_g(r['misalignment'], 3)} | "
                     f"{_g(r['normal_force'], 6)} | {_g(r['tangential_force'], 2)} |")
    lines += ["", "Twist about the normal [rad] with the normal's stiffness raised:", "",
              "| form | 200 N m/rad | 2000 N m/rad | 20000 N m/rad |", "| --- | --- | --- | --- |"]
    for form in st.FORMS:
        r = res["tilted"][form]
        by = r["twist_by_normal_stiffness"]
        lines.append(f"| {st.LABELS[form]} | {_g(r['twist'], 3)} | {_g(by[2000.0], 3)} | {_g(by[20000.0], 3)} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path("docs/impedance"), help="output folder")
    parser.add_argument("--model", default=None, help="model file (default: the shipped model)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    model = load_model(args.model)
    h = load_harness(model, progress=lambda s: print(f"[impedance] {s}", file=sys.stderr))
    res = st.study(h, model, progress=lambda s: print(f"[impedance] {s}", file=sys.stderr, flush=True))
    plot_general_axis(res, args.out / "general_axis.png")
    plot_near_singularity(res, args.out / "near_singularity.png")
    plot_tilted(res, args.out / "tilted.png")
    (args.out / "impedance.json").write_text(json.dumps({**measured_stamp(), **st.to_json(res)}, indent=1) + "\n")
    (args.out / "tables.md").write_text(tables(res))
    print(f"[impedance] wrote {args.out} in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
