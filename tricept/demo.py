"""``tricept demo``: the main job end to end on a model (shipped by default).

Derive and generate the C once (written to ``out/generated_c``), build the harness against it
(cached by content, see tricept.native.build) and run its C tests, run the CLDK (both variants) along a
demo trajectory from an offset initial estimate, run an interaction task placed from the
model's own home pose and workspace, plot everything, draw the push simulation as ``robot.gif``
(a rendering failure is reported and the other results kept), and print a summary.

Both start from the home pose, or, where the home is on or near a singular set or a limit, from
the nearest pose that keeps the margins of :mod:`tricept.io.placement` (the demo says which and
why). A model that leaves no room for the task is refused (InputError, exit 2) before anything
is derived, built or written.

Everything is written to a staging folder beside ``out`` and moved into ``out`` only when every
step has succeeded: a failed demo writes nothing.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from tricept.analysis.plot import plot_result
from tricept.codegen.generate import generate
from tricept.codegen.tree import TreeError, foreign_files, write_tree
from tricept.errors import InputError
from tricept.io.csvio import write_csv
from tricept.io.placement import place_demo
from tricept.io.provenance import write_sidecar
from tricept.io.scenario import check_contact_period
from tricept.io.trajectory import DEMO_FREQUENCY, HEADER, demo_motion, joint_trajectory
from tricept.model import check_within_limits, load_model
from tricept.model.validate import ValidationError
from tricept.native.build import ensure_built, run_ctest
from tricept.native.cldk_run import OUTPUT_HEADER, run_cldk
from tricept.native.harness_lib import load_harness
from tricept.native.sim_run import run_simulation, translational_inverse_inertia

# Initial CLDK estimate error, as a fraction of the demo motion's amplitude in (alpha, beta, r).
DEMO_OFFSET = np.array([0.27, -0.25, 0.25, 0.0, 0.0, 0.0])
# out/robot.gif, the push simulation drawn (tricept render): small, so that it takes a few seconds.
DEMO_GIF_FPS, DEMO_GIF_SIZE = 12.0, (320, 240)

class _Clock:
    def __init__(self) -> None:
        self.t = time.perf_counter()

    def step(self, message: str) -> None:
        now = time.perf_counter()
        print(f"[demo] {message} ({now - self.t:.2f} s)", flush=True)
        self.t = now


def _stage(out: Path) -> Path:
    """An empty staging folder in ``out``'s nearest existing parent (on the same file system, so
    moves are renames; creating no folder that a failed demo would leave behind)."""
    anchor = out.parent
    while not anchor.exists() and anchor != anchor.parent:
        anchor = anchor.parent
    return Path(tempfile.mkdtemp(prefix=f".{out.name}.demo-", dir=anchor))


def _publish(staging: Path, out: Path) -> None:
    """Move every item of ``staging`` into ``out``, replacing items of the same name."""
    out.mkdir(parents=True, exist_ok=True)
    for item in sorted(staging.iterdir()):
        target = out / item.name
        if target.is_dir() and not target.is_symlink():
            shutil.rmtree(target)
        elif target.exists() or target.is_symlink():
            target.unlink()
        os.replace(item, target)


def _render_gif(model, staging: Path, out: Path, planes) -> str:
    """Render the push simulation to ``staging/robot.gif`` (tricept.mujoco.render); the line to
    print. A failure is that line, not an exception: a picture is not worth the other results."""
    try:
        from tricept.mujoco.render import render_result

        result = render_result(model, staging / "push.csv", staging / "robot.gif", fps=DEMO_GIF_FPS,
                               size=DEMO_GIF_SIZE, planes=planes, progress=False,
                               note=lambda m: print(f"[demo] {m}", flush=True))
    except Exception as exc:  # noqa: BLE001 - whatever broke, the demo's results stay
        first = (str(exc).strip().splitlines() or [""])[0][:200]
        return f"could not render {out / 'robot.gif'} ({type(exc).__name__}: {first}); the other results are kept"
    return (f"rendered the push simulation to {out / 'robot.gif'} ({result.frames} frames, {result.size[0]}x"
            f"{result.size[1]}, {result.renderer}, {result.bytes / 1e6:.2f} MB)")


def run_demo(model_path: str | None, out: Path) -> int:
    clock = _Clock()
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a folder")
    if (out / "generated_c").is_dir() and foreign_files(out / "generated_c"):
        raise InputError(f"--out {out}: {out / 'generated_c'} holds files that tricept did not generate")
    model = load_model(model_path)
    # Everything the demo will run is checked before anything is derived or written.
    placed = place_demo(model)
    scenario = placed.scenario
    if placed.note:
        print(f"[demo] {placed.note}", flush=True)
    t, x, xdot = demo_motion(model, duration=6.0, dt=1e-3, centre=placed.start)
    x0 = np.array(placed.start) + DEMO_OFFSET * xdot[0] / (2 * np.pi * DEMO_FREQUENCY)
    try:
        check_within_limits(model, x0, "the demo's initial CLDK estimate")
    except ValidationError as exc:
        raise InputError(*(f"model '{model.name}': {line}" for line in exc.problems)) from None

    staging = _stage(out)
    try:
        print("[demo] deriving the model symbolically (CasADi) and generating C", flush=True)
        generated = generate(model)
        # The contact's stability depends on the robot's inertia: judged before anything is built.
        check_contact_period(scenario, [translational_inverse_inertia(generated, xs, scenario.plant)  # type: ignore[arg-type]
                                        for xs in (scenario.x0, scenario.target_x)])
        write_tree(generated.files, staging / "generated_c")
        clock.step(f"derived {len(generated.functions)} functions and wrote {out / 'generated_c'}")
        progress = lambda m: print(f"[demo] {m}", flush=True)  # noqa: E731
        build = ensure_built(generated, progress, full=True)
        run_ctest(build)
        clock.step("built the harness with CMake and passed its C unit tests")
        harness = load_harness(generated, progress)

        traj = joint_trajectory(model, t, x, xdot)
        write_csv(staging / "demo_trajectory.csv", HEADER, traj)
        write_sidecar(staging / "demo_trajectory.csv", model)
        cldk_summary = {}
        for variant in ("inverse", "transpose"):
            rows = run_cldk(harness, traj, 1e-3, variant, x0)
            write_csv(staging / f"cldk_{variant}.csv", OUTPUT_HEADER, rows)
            write_sidecar(staging / f"cldk_{variant}.csv", model)
            est_err = np.abs(rows[:, 1:4] - x[:, :3]).max(axis=1)
            cldk_summary[variant] = (est_err[len(est_err) // 2:].max(), np.abs(rows[:, 7:10]).max(axis=1)[-1])
        clock.step("ran the CLDK along the demo trajectory (both variants)")

        columns, rows = run_simulation(harness, scenario)
        write_csv(staging / "push.csv", columns, rows)
        write_sidecar(staging / "push.csv", model, planes=[
            {"point": list(pl.point), "normal": list(pl.normal), "stiffness": pl.stiffness, "damping": pl.damping}
            for pl in scenario.planes])  # so that `tricept render push.csv` draws them
        clock.step(f"simulated the push interaction task ({len(rows)} control cycles)")
        plots = []
        for csv in ("push.csv", "cldk_inverse.csv", "cldk_transpose.csv"):
            plots += plot_result(staging / csv, staging / "plots")
        clock.step(f"wrote {len(plots)} plots to {out / 'plots'}")
        clock.step(_render_gif(model, staging, out, scenario.planes))
        _publish(staging, out)
    except TreeError as exc:
        raise InputError(str(exc)) from None
    finally:
        shutil.rmtree(staging, ignore_errors=True)

    c = {n: rows[:, i] for i, n in enumerate(columns)}
    force = np.sqrt(c["fx"] ** 2 + c["fy"] ** 2 + c["fz"] ** 2)
    p_err = np.linalg.norm(np.array([c["px"][-1], c["py"][-1], c["pz"][-1]]) - np.array(scenario.target_position))
    print(f"\nModel '{model.name}' (sha256 {model.sha256[:12]}), results in {out}/")
    for variant, (est, leg) in cldk_summary.items():
        print(f"  CLDK {variant:<9}: estimate error over the second half {est:.2e} (rad, m); final leg error {leg:.2e} m")
    pl = scenario.planes[0]
    normal = np.array(pl.normal)
    k = float(normal @ np.diag(scenario.impedance["stiffness"]) @ normal)
    depth = float(np.dot(np.array(pl.point) - np.array(scenario.target_position), normal))
    expected = k * pl.stiffness * depth / (k + pl.stiffness)
    normal_force = -np.array([c["fx"][-1], c["fy"][-1], c["fz"][-1]]) @ normal
    tangential = np.linalg.norm(np.array([c["fx"][-1], c["fy"][-1], c["fz"][-1]]) + normal_force * normal)
    print(f"  contact force: peak {force.max():.3f} N, final normal {normal_force:.4f} N "
          f"(springs in series predict {expected:.4f} N), final tangential {tangential:.1e} N")
    print(f"  final tool position offset from the target: {p_err:.3e} m (the surface holds it back)")
    print(f"  peak actuator forces: legs {np.abs(rows[:, 14:17]).max():.1f} N, wrist {np.abs(rows[:, 17:20]).max():.2f} N m")
    return 0
