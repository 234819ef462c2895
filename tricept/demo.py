"""``tricept demo``: the main job end to end on a model (shipped by default).

Derive and generate the C (written to ``out/generated_c``), build the harness against the
model's generated code (cached, see tricept.harness_lib) and run its C tests, run the CLDK
(both variants) along a demo trajectory from an offset initial estimate, run the shipped
interaction task, plot everything, and print a summary. Everything lands in ``out/``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from codegen.emit import render
from codegen.tree import write_tree
from derive.functions import build_function, function_specs
from tricept.build import run_ctest
from tricept.cldk_run import OUTPUT_HEADER, run_cldk
from tricept.csvio import write_csv
from tricept.harness_lib import ensure_built, load_harness
from tricept.model import load_model
from tricept.plot import plot_result
from tricept.scenario import load_scenario
from tricept.sim_run import run_simulation
from tricept.trajectory import HEADER, demo_motion, joint_trajectory

DEMO_OFFSET = np.array([0.04, -0.03, 0.02, 0.0, 0.0, 0.0])  # initial CLDK estimate error


class _Clock:
    def __init__(self) -> None:
        self.t = time.perf_counter()

    def step(self, message: str) -> None:
        now = time.perf_counter()
        print(f"[demo] {message} ({now - self.t:.2f} s)", flush=True)
        self.t = now


def run_demo(model_path: str | None, out: Path, scenario: str = "push") -> int:
    clock = _Clock()
    print("[demo] deriving the model symbolically (CasADi) and generating C", flush=True)
    model = load_model(model_path)
    built = [(spec, build_function(model, spec)) for spec in function_specs()]
    generated = out / "generated_c"
    write_tree(render(model, built), generated)
    clock.step(f"derived {len(built)} functions and wrote {generated}")
    progress = lambda m: print(f"[demo] {m}", flush=True)  # noqa: E731
    run_ctest(ensure_built(model, progress))
    clock.step("built the harness with CMake and passed its C unit tests")
    harness = load_harness(model, progress)

    t, x, xdot = demo_motion(model, duration=6.0, dt=1e-3)
    traj = joint_trajectory(model, t, x, xdot)
    write_csv(out / "demo_trajectory.csv", HEADER, traj)
    x0 = np.array(model.home) + DEMO_OFFSET
    cldk_summary = {}
    for variant in ("inverse", "transpose"):
        rows = run_cldk(harness, traj, 1e-3, variant, x0)
        write_csv(out / f"cldk_{variant}.csv", OUTPUT_HEADER, rows)
        est_err = np.abs(rows[:, 1:4] - x[:, :3]).max(axis=1)
        cldk_summary[variant] = (est_err[len(est_err) // 2:].max(), np.abs(rows[:, 7:10]).max(axis=1)[-1])
    clock.step("ran the CLDK along the demo trajectory (both variants)")

    sc = load_scenario(scenario, model)
    columns, rows = run_simulation(harness, sc)
    write_csv(out / f"{scenario}.csv", columns, rows)
    clock.step(f"simulated the '{scenario}' interaction task ({len(rows)} control cycles)")
    plots = []
    for csv in (out / f"{scenario}.csv", out / "cldk_inverse.csv", out / "cldk_transpose.csv"):
        plots += plot_result(csv, out / "plots")
    clock.step(f"wrote {len(plots)} plots to {out / 'plots'}")

    c = {n: rows[:, i] for i, n in enumerate(columns)}
    force = np.sqrt(c["fx"] ** 2 + c["fy"] ** 2 + c["fz"] ** 2)
    tangential = np.hypot(c["fx"][-1], c["fy"][-1])
    p_err = np.abs(np.array([c["px"][-1], c["py"][-1], c["pz"][-1]]) - np.array(sc.target_position))
    print(f"\nModel '{model.name}' (sha256 {model.sha256[:12]}), results in {out}/")
    for variant, (est, leg) in cldk_summary.items():
        print(f"  CLDK {variant:<9}: estimate error over the second half {est:.2e} (rad, m); final leg error {leg:.2e} m")
    if sc.planes:
        pl = sc.planes[0]
        k = sc.impedance["stiffness"][2]
        depth = float(np.dot(np.array(pl.point) - np.array(sc.target_position), np.array(pl.normal)))
        expected = k * pl.stiffness * depth / (k + pl.stiffness)
        print(f"  contact force: peak {force.max():.3f} N, final {force[-1]:.4f} N "
              f"(springs in series predict {expected:.4f} N), final tangential {tangential:.1e} N")
    print(f"  final tool position offset from the target: {p_err.max():.3e} m (the surface holds it back)")
    print(f"  peak actuator forces: legs {np.abs(rows[:, 14:17]).max():.1f} N, wrist {np.abs(rows[:, 17:20]).max():.2f} N m")
    return 0
