"""Bad input at every door of the command line: each is refused with one line that names the
problem, exit status 2, and nothing is written to the output path."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import ROOT
from tricept.io.scenario import SHIPPED_SCENARIOS
from tricept.io.trajectory import HEADER, demo_motion, joint_trajectory
from tricept.model import SHIPPED_MODEL, load_model

PUSH = (SHIPPED_SCENARIOS / "push.toml").read_text()


def _good_trajectory_text() -> str:
    model = load_model()
    t, x, xdot = demo_motion(model, duration=0.05, dt=1e-3)
    rows = joint_trajectory(model, t, x, xdot)
    return ",".join(HEADER) + "\n" + "\n".join(",".join(f"{v:.17g}" for v in r) for r in rows) + "\n"


GOOD_TRAJ = _good_trajectory_text()
TRAJ_LINES = GOOD_TRAJ.splitlines()


def _traj_with(row: int, col: int, value: str) -> str:
    """The good trajectory with field ``col`` of file line ``row`` (the header is line 1) replaced."""
    lines = list(TRAJ_LINES)
    fields = lines[row - 1].split(",")
    fields[col] = value
    lines[row - 1] = ",".join(fields)
    return "\n".join(lines) + "\n"


def _scenario_edit(old: str, new: str) -> str:
    assert old in PUSH, old
    return PUSH.replace(old, new, 1)


# (id, what file is bad, its content (str or bytes), extra CLI args, phrase expected in the message)
CASES = [
    # trajectory CSVs
    ("traj_header", "traj", GOOD_TRAJ.replace("qd6", "qd7", 1), [], "header must be"),
    ("traj_header_order", "traj", GOOD_TRAJ.replace("t,q1,q2", "t,q2,q1", 1), [], "header must be"),
    ("traj_nan", "traj", _traj_with(3, 2, "nan"), [], "row 3, column q2: not a finite number"),
    ("traj_inf", "traj", _traj_with(5, 9, "inf"), [], "row 5, column qd3: not a finite number"),
    ("traj_text", "traj", _traj_with(4, 1, "abc"), [], "row 4, column q1: not a number"),
    ("traj_short_row", "traj", GOOD_TRAJ.replace(TRAJ_LINES[5], TRAJ_LINES[5].rsplit(",", 1)[0], 1), [],
     "row 6: 12 fields"),
    ("traj_non_uniform", "traj", _traj_with(11, 0, "0.00875"), [], "non-uniform time step"),
    ("traj_decreasing", "traj", "\n".join([TRAJ_LINES[0], TRAJ_LINES[2], TRAJ_LINES[1]]) + "\n", [],
     "time must increase"),
    ("traj_one_row", "traj", "\n".join(TRAJ_LINES[:2]) + "\n", [], "at least 2 rows"),
    ("traj_header_only", "traj", TRAJ_LINES[0] + "\n", [], "no data rows"),
    ("traj_empty", "traj", "", [], "empty file"),
    ("traj_binary", "traj", b"\x7fELF\x02\x01\x01\x00\x00\x00", [], "not a text file"),
    ("traj_latin1", "traj", "t,q1\n\xe9\n".encode("latin-1"), [], "not a UTF-8 text file"),
    ("traj_leg_limit", "traj", _traj_with(2, 1, "5.0"), [], "row 2, column q1: 5 m outside limits.leg_length"),
    ("traj_wrist_limit", "traj", _traj_with(2, 5, "2.5"), [], "row 2, column q5: 2.5 rad outside limits.wrist[1]"),
    # command-line arguments of cldk
    ("x0_shape", "traj", GOOD_TRAJ, ["--x0", "0,0,0.85"], "--x0: expected 6 finite"),
    ("x0_nan", "traj", GOOD_TRAJ, ["--x0", "0,0,nan,0,0.5,0"], "--x0: expected 6 finite"),
    ("x0_text", "traj", GOOD_TRAJ, ["--x0", "a,b,c,d,e,f"], "--x0: expected 6 comma-separated"),
    ("x0_radial", "traj", GOOD_TRAJ, ["--x0", "0,0,5,0,0.5,0"], "--x0: r = 5 m above limits.radial_length max 1.1"),
    ("gain_negative", "traj", GOOD_TRAJ, ["--gain", "-3"], "--gain: must be positive"),
    ("gain_nan", "traj", GOOD_TRAJ, ["--gain", "nan"], "--gain: must be positive"),
    ("traj_missing", "none", None, [], "cannot read"),
    # scenarios
    ("sc_unknown_key", "scenario", _scenario_edit("[simulation]\n", "[simulation]\nspeed = 2.0\n"), [],
     "simulation.speed: unknown key"),
    ("sc_missing_key", "scenario", _scenario_edit("move_time = 1.5\n", ""), [], "target.move_time: missing"),
    ("sc_dt_too_long", "scenario", _scenario_edit("dt = 0.001", "dt = 5.0"), [], "longer than the simulation"),
    ("sc_dt_negative", "scenario", _scenario_edit("dt = 0.001", "dt = -0.001"), [], "simulation.dt: must be positive"),
    ("sc_duration_nan", "scenario", _scenario_edit("duration = 3.0", "duration = nan"), [],
     "simulation.duration: expected a finite number"),
    ("sc_plant", "scenario", _scenario_edit('plant = "approximate"', 'plant = "exakt"'), [], "simulation.plant"),
    ("sc_controller_model", "scenario", _scenario_edit('[controller]', '[controller]\nmodel = "rigid"'), [],
     "controller.model"),
    ("sc_payload", "scenario", _scenario_edit('plant = "approximate"', 'plant = "approximate"\npayload_scale = -1.2'),
     [], "simulation.payload_scale"),
    ("sc_delay", "scenario", _scenario_edit('plant = "approximate"', 'plant = "approximate"\ndelay_cycles = 17'), [],
     "simulation.delay_cycles"),
    ("sc_noise", "scenario", _scenario_edit('[controller]', '[sensors]\nforce_noise = -0.5\n\n[controller]'), [],
     "sensors.force_noise"),
    ("sc_substeps", "scenario", _scenario_edit("substeps = 4", "substeps = 0"), [], "simulation.substeps"),
    ("sc_quat_not_unit", "scenario", _scenario_edit("orientation = [0.964071895110", "orientation = [0.9"), [],
     "not a unit quaternion"),
    ("sc_quat_shape", "scenario", _scenario_edit("orientation = [0.964071895110, ", "orientation = ["), [],
     "target.orientation: expected a list of 4"),
    ("sc_gain_zero", "scenario", _scenario_edit("kp_position = [2500.0, 2500.0, 2500.0]",
                                                "kp_position = [2500.0, 0.0, 2500.0]"), [],
     "controller.kp_position[1]: must be positive"),
    ("sc_mass_negative", "scenario", _scenario_edit("mass = [5.0, 5.0, 5.0]", "mass = [5.0, -5.0, 5.0]"), [],
     "impedance.mass[1]: must be positive"),
    ("sc_stiffness_type", "scenario", _scenario_edit("stiffness = 50000.0", "stiffness = 'stiff'"), [],
     "environment.planes[0].stiffness: expected a number"),
    ("sc_plane_normal_zero", "scenario", _scenario_edit("normal = [0.0, 0.0, -1.0]", "normal = [0.0, 0.0, 0.0]"), [],
     "normal: must be a nonzero vector"),
    ("sc_tool_inside_plane", "scenario", _scenario_edit("point = [0.0, 0.0, 1.22]", "point = [0.0, 0.0, 1.0]"), [],
     "the tool starts inside this plane"),
    ("sc_unreachable", "scenario", _scenario_edit("position = [0.10, 0.04, 1.27]", "position = [0.10, 0.04, 3.0]"),
     [], "target: unreachable"),
    ("sc_initial_out_of_limits", "scenario", _scenario_edit("x = [0.0, 0.0, 0.85, 0.0, 0.5, 0.0]",
                                                            "x = [0.0, 0.0, 0.85, 0.0, 2.5, 0.0]"), [],
     "initial.x: q5 = 2.5 rad above limits.wrist[1] max 2"),
    ("sc_variant", "scenario", _scenario_edit('variant = "inverse"', 'variant = "pseudo"'), [], "cldk.variant"),
    ("sc_disturbance_window", "scenario", PUSH + "\n[[disturbances]]\nstart = 2.0\nend = 1.0\n", [],
     "disturbances[0]: start (2.0) must be before end"),
    ("sc_toml_syntax", "scenario", PUSH + "\n[target\n", [], "invalid TOML"),
    ("sc_output_every", "scenario", _scenario_edit("substeps = 4", "substeps = 4\noutput_every = 0"), [],
     "simulation.output_every"),
    ("sc_oscillation_frequency", "scenario", _scenario_edit("move_time = 1.5\n", "move_time = 1.5\n\n"
                                                            "[target.oscillation]\nfrequency = -1.0\n"), [],
     "target.oscillation.frequency: must be non-negative"),
    ("sc_oscillation_rotation", "scenario", _scenario_edit("move_time = 1.5\n", "move_time = 1.5\n\n"
                                                           "[target.oscillation]\nrotation = [2.0, 0.0, 0.0]\n"),
     [], "target.oscillation.rotation: amplitude must stay below pi/2"),
    ("sc_mujoco_oscillation", "scenario",
     _scenario_edit('plant = "approximate"', 'plant = "mujoco"').replace(
         "move_time = 1.5\n", "move_time = 1.5\n\n[target.oscillation]\nfrequency = 1.0\nposition = [0.01, 0.0, 0.0]\n", 1),
     [], 'target.oscillation: not supported with simulation.plant = "mujoco"'),
    ("sc_empty", "scenario", "", [], "empty file"),
    ("sc_binary", "scenario", b"\x00\x01\x02\xff", [], "not a UTF-8 text file"),
    # model files, through simulate
    ("model_nan", "model", SHIPPED_MODEL.read_text().replace("wrist_offset = 0.2", "wrist_offset = nan", 1), [],
     "geometry.wrist_offset: expected a finite number"),
    ("model_negative_mass", "model", SHIPPED_MODEL.read_text().replace("mass = 25.0", "mass = -25.0", 1), [],
     "bodies.platform.mass: mass must be non-negative"),
    ("model_triangle", "model", SHIPPED_MODEL.read_text().replace("inertia = [0.06, 0.06, 0.04,",
                                                                  "inertia = [0.01, 0.01, 0.04,", 1), [],
     "bodies.wrist1.inertia: violates the triangle inequality"),
    ("model_binary", "model", b"\x89PNG\r\n\x1a\n", [], "not a UTF-8 text file"),
    ("model_empty", "model", "", [], "empty file"),
]


# Cases that break more than one independent rule, and so give one line for each (none today:
# r = 5 m also makes all three legs too long, but the legs are judged only once r is within its
# limits, so x0_radial is one line).
LINES: dict[str, int] = {}


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "tricept.cli", *args], capture_output=True, text=True, cwd=cwd)


@pytest.mark.parametrize("case,kind,content,extra,phrase", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_refused_cleanly(tmp_path, case, kind, content, extra, phrase):
    bad = tmp_path / ("bad.csv" if kind in ("traj", "none") else "bad.toml")
    if content is not None:
        bad.write_bytes(content if isinstance(content, bytes) else content.encode())
    out = tmp_path / "result.csv"
    if kind in ("traj", "none"):
        args = ["cldk", "--trajectory", str(bad), "--variant", "inverse", "--out", str(out), *extra]
    elif kind == "scenario":
        args = ["simulate", str(bad), "--out", str(out), *extra]
    else:
        good = tmp_path / "push.toml"
        good.write_text(PUSH)
        args = ["simulate", str(good), "--model", str(bad), "--out", str(out), *extra]
    proc = _run(args, ROOT)
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == LINES.get(case, 1) and "Traceback" not in proc.stderr, proc.stderr
    assert all(line.startswith(f"tricept {args[0]}: error: ") for line in lines), lines
    assert phrase in lines[0], lines[0]
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".result")]


def test_the_table_is_large_enough():
    assert len(CASES) >= 40


@pytest.mark.parametrize("args", [["cldk", "--variant", "inverse", "--out", "x.csv"],
                                  ["cldk", "--trajectory", "t.csv", "--variant", "sideways", "--out", "x.csv"],
                                  ["simulate"], ["frobnicate"], ["cldk", "--trajectory", "t.csv", "--variant",
                                                                 "inverse", "--out", "x.csv", "--gain", "fast"]])
def test_bad_arguments_exit_2(tmp_path, args):
    proc = _run(args, tmp_path)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and "usage:" in proc.stderr
    assert list(tmp_path.iterdir()) == []


def test_good_runs_write_their_outputs(tmp_path):
    traj = tmp_path / "traj.csv"
    traj.write_text(GOOD_TRAJ)
    out = tmp_path / "cldk.csv"
    proc = _run(["cldk", "--trajectory", str(traj), "--variant", "transpose", "--out", str(out)], ROOT)
    assert proc.returncode == 0, proc.stderr
    header = out.read_text().splitlines()[0].split(",")
    assert header[:7] == ["t", "alpha", "beta", "r", "q4", "q5", "q6"]
    assert len(out.read_text().splitlines()) == len(TRAJ_LINES)

    sim = tmp_path / "push.csv"
    proc = _run(["simulate", "push", "--out", str(sim)], ROOT)
    assert proc.returncode == 0, proc.stderr
    header = sim.read_text().splitlines()[0].split(",")
    required = ("t,px,py,pz,qw,qx,qy,qz,fx,fy,fz,mux,muy,muz".split(",") + [f"tau{i}" for i in range(1, 7)])
    assert header[: len(required)] == required
    data = np.loadtxt(sim, delimiter=",", skiprows=1)
    assert data.shape == (3001, len(header)) and np.all(np.isfinite(data))

    plots = tmp_path / "plots"
    proc = _run(["plot", str(sim), "--out", str(plots)], ROOT)
    assert proc.returncode == 0, proc.stderr
    names = sorted(p.name for p in plots.iterdir())
    assert names == sorted(f"push_{k}.png" for k in ("position", "orientation_error", "contact_force",
                                                     "actuator_forces", "cldk_error"))
    assert all((plots / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for n in names)
