"""``tricept bench --target commands``: wall time of warm command-line commands.

Each command runs in a fresh interpreter, as a user runs it (``python -m tricept.cli ...``),
once to warm the build cache (not timed: it may derive and build), then ``repeats`` times;
the figures are the median, minimum and maximum wall times in seconds. As in an installed
package (pip writes bytecode at install), the interpreters keep compiled bytecode, in a
folder of the benchmark's own (``PYTHONPYCACHEPREFIX``), even where the environment sets
``PYTHONDONTWRITEBYTECODE`` (which costs every run some 25 ms of compiling). A warm command on an
unchanged model must not derive (see ``tricept.native.build.ensure_built_for_model``); the issue's
targets on the development machine are ``dk`` <= 0.3 s and ``simulate push`` <= 1 s. Timings
are reported, never asserted in tests.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from tricept.errors import RunError
from tricept.model import load_model, pose

# The targets of issue 23 (s, wall, warm): reported beside the figures, not enforced.
TARGETS = {"dk": 0.3, "simulate push": 1.0}


def _commands(model_path: str | None, work: Path) -> dict[str, list[str]]:
    from tricept.io.csvio import write_csv
    from tricept.io.trajectory import HEADER, demo_motion, joint_trajectory

    model = load_model(model_path)
    t, x, xdot = demo_motion(model, 1.0, 1e-3)
    trajectory = work / "trajectory.csv"
    write_csv(trajectory, HEADER, joint_trajectory(model, t, x, xdot))
    q_p = ",".join(f"{v:.12g}" for v in pose.leg_lengths(model.geometry, model.home[:3]))
    with_model = ["--model", str(Path(model_path).resolve())] if model_path else []
    return {
        "dk": ["dk", q_p, *with_model],
        "simulate push": ["simulate", "push", *with_model, "--out", str(work / "push.csv")],
        "cldk": ["cldk", "--trajectory", str(trajectory), "--variant", "inverse", *with_model,
                 "--out", str(work / "cldk.csv")],
    }


def _wall(argv: list[str], env: dict[str, str]) -> float:
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "tricept.cli", *argv], capture_output=True, text=True, env=env)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise RunError(f"tricept {' '.join(argv)} failed (exit {proc.returncode}):\n{proc.stderr[-2000:]}")
    return wall


def run_command_bench(model_path: str | None = None, repeats: int = 7, progress=print) -> dict:
    """``{command: {"median_s", "min_s", "max_s", "runs", "target_s"}}`` for the warm commands."""
    if repeats < 1:
        raise RunError(f"repeats {repeats}: must be at least 1")
    out: dict = {}
    with tempfile.TemporaryDirectory(prefix="tricept-bench-commands-") as tmp:
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        env["PYTHONPYCACHEPREFIX"] = str(Path(tmp) / "pycache")
        for name, argv in _commands(model_path, Path(tmp)).items():
            progress(f"tricept {name}: warming the cache")
            _wall(argv, env)
            runs = [_wall(argv, env) for _ in range(repeats)]
            out[name] = {"median_s": statistics.median(runs), "min_s": min(runs), "max_s": max(runs),
                         "runs": runs, "target_s": TARGETS.get(name)}
    return out


def format_command_table(result: dict) -> str:
    lines = [f"{'warm command':<16}{'median s':>10}{'min s':>8}{'max s':>8}{'target s':>10}  runs"]
    for name, r in result.items():
        target = f"{r['target_s']:.2f}" if r["target_s"] is not None else "-"
        lines.append(f"{name:<16}{r['median_s']:>10.3f}{r['min_s']:>8.3f}{r['max_s']:>8.3f}{target:>10}  {len(r['runs'])}")
    return "\n".join(lines)
