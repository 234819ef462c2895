"""The command line's contract: documented exit codes (0 ok, 1 --check differences, 2 bad input,
3 a run that failed), one clear line per problem, help on every option with examples, and a
provenance sidecar beside every result with warnings when a file's model is not the one given."""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ASYMMETRIC, ROOT
from tricept.cli import build_parser
from tricept.errors import EXIT_BAD_INPUT, EXIT_DIFF, EXIT_OK, EXIT_RUN_FAILED
from tricept.io.csvio import write_csv
from tricept.io.scenario import SHIPPED_SCENARIOS
from tricept.io.trajectory import HEADER, demo_motion, joint_trajectory
from tricept.model import SHIPPED_MODEL, load_model

PUSH = (SHIPPED_SCENARIOS / "push.toml").read_text()
FREE_TEXT = (SHIPPED_SCENARIOS / "free.toml").read_text()


def _run(args: list[str], cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "tricept.cli", *args], capture_output=True, text=True, cwd=cwd)


def _lines(proc) -> list[str]:
    """The lines of stderr, less the "[tricept] building ..." progress of a first build."""
    assert "Traceback" not in proc.stderr, proc.stderr
    return [line for line in proc.stderr.strip().splitlines() if not line.startswith("[tricept] ")]


def test_every_option_has_help_and_every_command_an_example():
    parser = build_parser()
    subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert set(subs.choices) == {"generate", "docs", "bench", "cldk", "simulate", "dk", "dk-map", "workspace", "plot", "demo",
                                 "exact-study", "params", "excite", "identify", "export", "render",
                                 "calibration-poses", "calibrate"}
    for name, sub in subs.choices.items():
        assert sub.epilog and sub.epilog.startswith("examples:") and f"tricept {name}" in sub.epilog, name
        for action in sub._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            assert action.help and action.help != argparse.SUPPRESS, f"{name} {action.option_strings or action.dest}"
    proc = _run(["simulate", "--help"])
    assert proc.returncode == 0 and "examples:" in proc.stdout and "tricept simulate push" in proc.stdout


def test_check_differences_exit_1_and_a_clean_tree_exits_0(tmp_path):
    out = tmp_path / "gen"
    assert _run(["generate", "--out", str(out)]).returncode == EXIT_OK
    assert _run(["generate", "--check", "--out", str(out)]).returncode == EXIT_OK
    victim = out / "tricept_fk.c"
    victim.write_text(victim.read_text().replace("casadi_real", "double", 1))
    proc = _run(["generate", "--check", "--out", str(out)])
    assert proc.returncode == EXIT_DIFF and "tricept_fk.c: differs" in proc.stderr


def test_a_file_with_several_mistakes_reports_all_of_them(tmp_path):
    text = SHIPPED_MODEL.read_text()
    text = text.replace("tool_offset = 0.15", "tool_ofset = 0.15", 1)  # misspelt required key
    text = text.replace("wrist_offset = 0.2", "wrist_offset = 'far'", 1)  # wrong type
    text = text.replace("mass = 18.0", "mass = -18.0", 1)  # negative mass
    text = text.replace("[legs]", "[legs]\ncolour = 'red'", 1)  # unknown, nothing close
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    proc = _run(["simulate", "push", "--model", str(bad), "--out", str(tmp_path / "r.csv")])
    assert proc.returncode == EXIT_BAD_INPUT
    lines = _lines(proc)
    assert len(lines) == 4, lines
    assert all(line.startswith(f"tricept simulate: error: {bad}: ") for line in lines), lines
    text = "\n".join(lines)
    assert "geometry.tool_ofset: unknown key; did you mean 'tool_offset' (required, missing)?" in text
    assert "tool_offset: missing" not in text  # the misspelling is reported once, as itself
    assert "geometry.wrist_offset: expected a number" in text
    assert "bodies.sleeve.mass: mass must be non-negative" in text
    assert ("legs.colour: unknown key (known keys: cardan_axes, cylinder_com, cylinder_inertia, cylinder_mass, "
            "piston_com, piston_inertia, piston_mass)") in text
    assert not (tmp_path / "r.csv").exists()


def test_a_scenario_with_several_mistakes_reports_all_of_them(tmp_path):
    text = PUSH.replace("move_time = 1.5", "move_tim = 1.5").replace("duration = 3.0", "duration = -3.0")
    text = text.replace("kd_position = [100.0, 100.0, 100.0]", "kd_position = [100.0, 0.0, 100.0]")
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    lines = _lines(_run(["simulate", str(bad), "--out", str(tmp_path / "r.csv")]))
    assert len(lines) == 3, lines
    assert "target.move_tim: unknown key; did you mean 'move_time' (required, missing)?" in lines[2] or \
        any("target.move_tim: unknown key; did you mean 'move_time'" in line for line in lines)
    assert any("simulation.duration: must be positive" in line for line in lines)
    assert any("controller.kd_position[1]: must be positive" in line for line in lines)


def test_an_unstable_time_step_is_refused_with_its_bound(tmp_path):
    """Out of contact the loader refuses it; in contact (where the bound depends on the robot's
    inertia) the simulation refuses it before it starts. Either way exit 2, nothing written."""
    bad = tmp_path / "fast.toml"
    bad.write_text(PUSH.replace("dt = 0.001", "dt = 0.03"))
    proc = _run(["simulate", str(bad), "--out", str(tmp_path / "r.csv")])
    assert proc.returncode == EXIT_BAD_INPUT
    (line,) = _lines(proc)
    assert f"{bad}: simulation.dt: 0.03 s makes the translational control loop unstable" in line, line
    assert "needs dt < 0.02 s" in line, line

    bad.write_text(PUSH.replace("dt = 0.001", "dt = 0.015"))
    proc = _run(["simulate", str(bad), "--out", str(tmp_path / "r.csv")])
    assert proc.returncode == EXIT_BAD_INPUT
    (line,) = _lines(proc)
    assert (f"{bad}: simulation.dt: 0.015 s makes the translational control loop in contact with "
            "environment.planes[0] unstable") in line, line
    assert re.search(r"needs dt < 0\.013\d* s", line), line
    assert not (tmp_path / "r.csv").exists()


def _trajectory(tmp_path: Path, model_path=None, rows: int = 50) -> Path:
    model = load_model(model_path)
    t, x, xdot = demo_motion(model, duration=(rows - 1) * 1e-3, dt=1e-3)
    path = tmp_path / "traj.csv"
    write_csv(path, HEADER, joint_trajectory(model, t, x, xdot))
    return path


@pytest.mark.parametrize("variant,gain,bound", [("inverse", "2500", "K < 2000 /s"),
                                                ("transpose", "1e6", "at the initial estimate")])
def test_an_unstable_gain_is_refused_with_its_bound(tmp_path, variant, gain, bound):
    traj = _trajectory(tmp_path)
    proc = _run(["cldk", "--trajectory", str(traj), "--variant", variant, "--gain", gain,
                 "--out", str(tmp_path / "x.csv")])
    assert proc.returncode == EXIT_BAD_INPUT
    (line,) = _lines(proc)
    assert line.startswith(f"tricept cldk: error: --gain: {float(gain):g} /s is unstable at dt = 0.001 s"), line
    assert bound in line
    assert not (tmp_path / "x.csv").exists()


def test_a_run_that_fails_exits_3_naming_the_joint_the_limit_and_the_time(tmp_path):
    """A large disturbance pushes the robot out of its leg stroke mid-run."""
    text = PUSH + "\n[[disturbances]]\nstart = 0.5\nend = 3.0\nforce = [3000.0, 0.0, 0.0]\n"
    sc = tmp_path / "shove.toml"
    sc.write_text(text)
    out = tmp_path / "r.csv"
    proc = _run(["simulate", str(sc), "--out", str(out)])
    assert proc.returncode == EXIT_RUN_FAILED, proc.stderr
    (line,) = _lines(proc)
    assert line.startswith("tricept simulate: failed: simulation failed at t = "), line
    assert re.search(r"(leg \d length [\d.]+ m above limits.leg_length max|r = [\d.]+ m)", line), line
    assert "TH_E_RANGE" in line and " m " in line and "(by " in line, line
    assert not out.exists()


def test_results_carry_a_sidecar_and_a_foreign_model_is_warned_about(tmp_path):
    traj = _trajectory(tmp_path, ASYMMETRIC)
    from tricept.io.provenance import write_sidecar

    write_sidecar(traj, load_model(ASYMMETRIC), command=["made", "by", "a", "test"])
    out = tmp_path / "x.csv"
    proc = _run(["cldk", "--trajectory", str(traj), "--variant", "inverse", "--out", str(out)])
    assert proc.returncode == EXIT_OK, proc.stderr
    warning = _lines(proc)
    assert any(line.startswith("tricept cldk: warning: ") and "made with model 'asym'" in line
               and "the shipped model 'tricept'" in line for line in warning), warning
    meta = json.loads((tmp_path / "x.meta.json").read_text())
    assert meta["model"] == "tricept" and meta["model_sha256"] == load_model().sha256
    assert meta["command"][:2] == ["tricept", "cldk"] and meta["tricept"] and meta["casadi"] == "3.8.2"

    proc = _run(["cldk", "--trajectory", str(traj), "--variant", "inverse", "--out", str(out),
                 "--model", str(ASYMMETRIC)])
    assert proc.returncode == EXIT_OK and "warning" not in proc.stderr, proc.stderr
    plots = tmp_path / "plots"
    proc = _run(["plot", str(out), "--out", str(plots), "--model", str(SHIPPED_MODEL)])
    assert proc.returncode == EXIT_OK and "tricept plot: warning:" in proc.stderr and "made with model 'asym'" in \
        proc.stderr, proc.stderr

    sim = tmp_path / "push.csv"
    assert _run(["simulate", "push", "--out", str(sim)]).returncode == EXIT_OK
    meta = json.loads((tmp_path / "push.meta.json").read_text())
    assert meta["model"] == "tricept" and meta["scenario"].endswith("push.toml")


def test_a_singular_wrist_under_the_refuse_policy_names_j_e(tmp_path):
    """Crossing sin q5 = 0 with singular_policy = "refuse": the controller's J_e is named, with
    its conditioning and sin q5, not the parallel structure's J_p."""
    from tricept.model import pose

    model = load_model()
    p, r = pose.tool_pose(model.geometry, [0.0, 0.0, 0.85, 0.0, -0.3, 0.0])
    q = pose.rot_to_quat(r)
    text = FREE_TEXT.replace("x = [0.0, 0.0, 0.85, 0.0, 0.5, 0.0]", "x = [0.0, 0.0, 0.85, 0.0, 0.3, 0.0]")
    text = re.sub(r"position = \[.*\]", f"position = [{', '.join(repr(float(v)) for v in p)}]", text, count=1)
    text = re.sub(r"orientation = \[.*\]", f"orientation = [{', '.join(repr(float(v)) for v in q)}]", text, count=1)
    text = text.replace("[controller]\n", '[controller]\nsingular_policy = "refuse"\n', 1)
    sc = tmp_path / "cross.toml"
    sc.write_text(text)
    proc = _run(["simulate", str(sc), "--out", str(tmp_path / "r.csv")])
    assert proc.returncode == EXIT_RUN_FAILED, proc.stderr
    (line,) = _lines(proc)
    assert "in the controller: J_e at x = (" in line and "sin q5 = " in line and "TH_E_SINGULAR" in line, line


@pytest.mark.parametrize("text,phrase", [
    (PUSH.replace("[[environment.planes]]", "[environment.planes]"),
     "environment.planes: expected an array of tables, written [[environment.planes]], got a single table"),
    ("disturbances = 5\n" + PUSH, "disturbances: expected an array of tables, written [[disturbances]], got int"),
])
def test_arrays_of_tables_are_named_as_such(tmp_path, text, phrase):
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    proc = _run(["simulate", str(bad), "--out", str(tmp_path / "r.csv")])
    assert proc.returncode == EXIT_BAD_INPUT
    (line,) = _lines(proc)
    assert phrase in line, line


def test_the_exact_model_needs_the_exact_keys(tmp_path):
    """A scenario that asks for the exact model of a model file without the exact leg keys is
    refused naming the scenario key and the missing model keys."""
    text = SHIPPED_MODEL.read_text()
    model = tmp_path / "approximate_only.toml"
    model.write_text(text[:text.index("cardan_axes")])
    scenario = tmp_path / "exact.toml"
    scenario.write_text(PUSH.replace('plant = "approximate"', 'plant = "exact"'))
    proc = _run(["simulate", str(scenario), "--model", str(model), "--out", str(tmp_path / "r.csv")])
    assert proc.returncode == EXIT_BAD_INPUT
    (line,) = _lines(proc)
    assert "simulation.plant: 'exact' needs the exact model" in line and "cardan_axes" in line, line


def test_bench_and_abi_failures_are_one_line_with_exit_3(tmp_path, monkeypatch, capsys):
    from tricept import cli
    from tricept.native import harness_lib

    proc = _run(["bench", "--no-pinocchio", "--work", "/proc/no/such/folder"])
    assert proc.returncode == EXIT_RUN_FAILED
    (line,) = _lines(proc)
    assert line.startswith("tricept bench: failed: --work /proc/no/such/folder: cannot create the build folder"), line

    class Stale(harness_lib.SimStats):
        _fields_ = [("extra", harness_lib.C.c_double)]  # a binding that no longer matches the library

    monkeypatch.setattr(harness_lib, "_MIRRORS", harness_lib._MIRRORS[:-1] + (Stale,))
    code = cli.main(["simulate", "push", "--out", str(tmp_path / "r.csv")])
    err = [line for line in capsys.readouterr().err.splitlines() if not line.startswith("[tricept] ")]
    assert code == EXIT_RUN_FAILED and len(err) == 1, err
    assert "Stale is" in err[0] and "bytes in C" in err[0] and "a stale build" in err[0], err
    assert not (tmp_path / "r.csv").exists()


def test_an_unforeseen_error_is_one_line_with_exit_3(tmp_path, monkeypatch, capsys):
    from tricept import cli
    from tricept.analysis import plot

    def broken(*args, **kwargs):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setattr(plot, "plot_result", broken)
    monkeypatch.delenv("TRICEPT_TRACEBACK", raising=False)
    code = cli.main(["plot", str(tmp_path / "x.csv"), "--out", str(tmp_path / "plots")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == EXIT_RUN_FAILED and len(err) == 1, err
    assert "internal error ZeroDivisionError: division by zero" in err[0] and "TRICEPT_TRACEBACK=1" in err[0]


def test_calibration_poses_help_gives_the_library_default():
    from tricept.cli import DEFAULT_POSES
    from tricept.ident.calibration_poses import DEFAULT_POSES as LIBRARY

    assert DEFAULT_POSES == LIBRARY
