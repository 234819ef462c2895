"""Every command of the command line is a Python call (docs/python.md): each call returns the
numbers and columns of the CSV the command writes, and ``to_csv`` writes the command's bytes,
sidecar included. The commands are run in this process (``tricept.cli.main``) with ``sys.argv``
set as a shell would, so that both sidecars record the same command line."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

import tricept
from tricept.cli import main
from tricept.io.csvio import read_numeric_csv, write_csv
from tricept.io.scenario import SHIPPED_SCENARIOS
from tricept.io.table import Table
from tricept.io.trajectory import HEADER, demo_motion, joint_trajectory

SHORT_FREE = (SHIPPED_SCENARIOS / "free.toml").read_text().replace("duration = 3.0 ", "duration = 0.2 ")
SHORT_PUSH = (SHIPPED_SCENARIOS / "push.toml").read_text()


def cli(monkeypatch, *args) -> list[str]:
    """Run ``tricept ARGS`` in this process; its sidecar's command is ``["tricept", *args]``."""
    argv = [str(a) for a in args]
    monkeypatch.setattr(sys, "argv", ["tricept", *argv])
    assert main(argv) == 0
    return ["tricept", *argv]


def same_files(a: Path, b: Path) -> None:
    assert a.read_bytes() == b.read_bytes(), f"{a} and {b} differ"
    sa, sb = (p.with_name(p.stem + ".meta.json") for p in (a, b))
    assert sa.exists() == sb.exists()
    if sa.exists():
        assert sa.read_bytes() == sb.read_bytes(), f"{sa} and {sb} differ"


def same_table(table: Table, csv: Path) -> None:
    columns, data = read_numeric_csv(csv)
    assert table.columns == tuple(columns)
    assert table.data.shape == data.shape
    assert np.array_equal(table.data, data)  # %.17g round-trips exactly


@pytest.fixture(scope="module")
def robot():
    return tricept.load_model()


@pytest.fixture(scope="module")
def trajectory(robot, tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("traj") / "traj.csv"
    t, x, xdot = demo_motion(robot, 0.2, 1e-3)
    write_csv(path, HEADER, joint_trajectory(robot, t, x, xdot))
    return path


def test_table_columns_and_attributes():
    t = Table(("t", "alpha"), np.array([[0.0, 1.0], [0.1, 2.0]]))
    assert np.array_equal(t.alpha, [1.0, 2.0]) and np.array_equal(t["t"], t.column("t")) and len(t) == 2
    assert set(t.as_dict()) == {"t", "alpha"}
    with pytest.raises(KeyError, match="the columns are t, alpha"):
        t.column("beta")
    with pytest.raises(AttributeError):
        t.beta  # noqa: B018
    with pytest.raises(ValueError):
        t.data[0, 0] = 3.0  # read-only
    with pytest.raises(ValueError, match="3 columns"):
        Table(("a", "b", "c"), np.zeros((2, 2)))


@pytest.mark.parametrize("scenario", ["file", "loaded"])
def test_simulate_is_the_command(robot, tmp_path, monkeypatch, scenario):
    path = tmp_path / "short.toml"
    path.write_text(SHORT_FREE)
    command = cli(monkeypatch, "simulate", path, "--out", tmp_path / "cli.csv")
    given = path if scenario == "file" else tricept.load_scenario(path, robot)
    result = robot.simulate(given)
    same_table(result, tmp_path / "cli.csv")
    assert result.info["duration"] == 0.2 and result.alpha.shape == (len(result),)
    result.to_csv(tmp_path / "api.csv", command)
    same_files(tmp_path / "cli.csv", tmp_path / "api.csv")


def test_simulate_a_shipped_scenario_by_name(robot, tmp_path, monkeypatch):
    command = cli(monkeypatch, "simulate", "push", "--out", tmp_path / "cli.csv")
    result = robot.simulate("push")
    assert {"fx", "fy", "fz"} <= set(result.columns)
    result.to_csv(tmp_path / "api.csv", command)
    same_files(tmp_path / "cli.csv", tmp_path / "api.csv")


@pytest.mark.parametrize("variant, extra, kwargs", [
    ("inverse", [], {}),
    ("transpose", ["--gain", "200", "--integrator", "heun"], {"gain": 200.0, "integrator": "heun"}),
])
def test_cldk_is_the_command(robot, trajectory, tmp_path, monkeypatch, variant, extra, kwargs):
    command = cli(monkeypatch, "cldk", "--trajectory", trajectory, "--variant", variant, "--out", tmp_path / "cli.csv",
                  *extra)
    result = robot.cldk(trajectory, variant, **kwargs)
    same_table(result, tmp_path / "cli.csv")
    assert result.info == {"dt": pytest.approx(1e-3), "variant": variant}
    result.to_csv(tmp_path / "api.csv", command)
    same_files(tmp_path / "cli.csv", tmp_path / "api.csv")


def test_cldk_x0_as_numbers_or_text(robot, trajectory, tmp_path, monkeypatch):
    x0 = [0.0, 0.0, 0.85, 0.0, 0.5, 0.0]
    cli(monkeypatch, "cldk", "--trajectory", trajectory, "--variant", "inverse", "--x0", "0,0,0.85,0,0.5,0",
        "--out", tmp_path / "cli.csv")
    same_table(robot.cldk(trajectory, "inverse", x0=x0), tmp_path / "cli.csv")
    same_table(robot.cldk(trajectory, "inverse", x0="0,0,0.85,0,0.5,0"), tmp_path / "cli.csv")


def test_bad_arguments_raise_the_commands_errors(robot, trajectory):
    with pytest.raises(tricept.InputError, match="--gain: must be positive"):
        robot.cldk(trajectory, "inverse", gain=-1.0)
    with pytest.raises(tricept.InputError, match="--variant 'both'"):
        robot.cldk(trajectory, "both")
    with pytest.raises(tricept.InputError, match="--x0"):
        robot.cldk(trajectory, "inverse", x0=[0, 0, 0.85])
    with pytest.raises(tricept.InputError):
        robot.simulate("no_such_scenario")
    with pytest.raises(tricept.InputError, match="--n 0"):
        robot.calibration_poses(0)
    with pytest.raises(tricept.InputError, match="--resolution 1"):
        robot.workspace("unused", resolution=1)
    with pytest.raises(tricept.InputError, match="--n 2: must be at least 3"):
        robot.dk_map("unused", n=2)
    with pytest.raises(tricept.InputError, match="--states 0"):
        tricept.exact_study("unused", states=0)
    with pytest.raises(tricept.InputError, match="--loss"):
        tricept.calibrate("m.csv", "c.toml", loss="cubic")


def test_calibration_poses_is_the_command(robot, tmp_path, monkeypatch):
    command = cli(monkeypatch, "calibration-poses", "--n", 12, "--seed", 2, "--target-offset", "0.03,0.04,0",
                  "--out", tmp_path / "cli.csv")
    result = robot.calibration_poses(12, seed=2, target_offset=(0.03, 0.04, 0.0))
    same_table(result, tmp_path / "cli.csv")
    assert result.columns[:2] == ("pose", "q1") and len(result) == 12
    result.to_csv(tmp_path / "api.csv", command)
    same_files(tmp_path / "cli.csv", tmp_path / "api.csv")


def test_excite_is_the_command(robot, tmp_path, monkeypatch):
    options = {"harmonics": 2, "period": 2.0, "dt": 0.05, "samples": 20}
    command = cli(monkeypatch, "excite", "--harmonics", 2, "--period", 2, "--dt", 0.05, "--samples", 20,
                  "--out", tmp_path / "cli.csv")
    exc = tricept.excite(robot, **options)
    same_table(exc.trajectory(), tmp_path / "cli.csv")
    same_table(exc.full(), tmp_path / "cli.full.csv")
    exc.to_csv(tmp_path / "api.csv", command)
    assert (tmp_path / "api.csv").read_bytes() == (tmp_path / "cli.csv").read_bytes()
    assert (tmp_path / "api.full.csv").read_bytes() == (tmp_path / "cli.full.csv").read_bytes()
    for name in ("", ".full"):
        a, b = (json.loads((tmp_path / f"{w}{name}.meta.json").read_text()) for w in ("api", "cli"))
        for d in (a, b):
            d["excite"].pop("stats")  # wall times of the optimisation differ from run to run
            d.pop("full", None)
        assert a == b, name


def test_params_and_export_are_the_robots(robot, tmp_path, monkeypatch, capsys):
    cli(monkeypatch, "export", "mjcf", "--scenario", "push", "--out", tmp_path / "cli.xml")
    planes = tricept.load_scenario("push", robot).planes
    assert (tmp_path / "cli.xml").read_text() == robot.mjcf(planes)
    capsys.readouterr()
    cli(monkeypatch, "params", "--standard")
    lines = capsys.readouterr().out.splitlines()[2:]
    names, values = robot.standard_parameters()
    assert [line.split("`")[1] for line in lines] == list(names)
    assert [float(line.split("|")[3]) for line in lines] == pytest.approx(list(values), rel=1e-9, abs=0)


def test_dk_is_the_robots(robot, monkeypatch, capsys):
    cli(monkeypatch, "dk", "0.93,0.79,0.94", "--json")
    printed = json.loads(capsys.readouterr().out)
    assert robot.direct_kinematics(robot.calibration.joints([0.93, 0.79, 0.94])).as_json() == printed


def test_plot_is_the_command(robot, trajectory, tmp_path, monkeypatch, capsys):
    robot.cldk(trajectory, "inverse").to_csv(tmp_path / "x.csv")
    paths = tricept.plot(tmp_path / "x.csv", tmp_path / "api")
    cli(monkeypatch, "plot", tmp_path / "x.csv", "--out", tmp_path / "cli")
    assert sorted(p.name for p in paths) == sorted(p.name for p in (tmp_path / "cli").iterdir())


def test_workspace_is_the_command(tmp_path, monkeypatch):
    small = ["--resolution", 3, "--wrist-resolution", 2, "--map-resolution", 5, "--dk-resolution", 2]
    cli(monkeypatch, "workspace", "--out", tmp_path / "cli", "--no-progress", *small)
    summary = tricept.workspace(tmp_path / "api", resolution=3, wrist_resolution=2, map_resolution=5,
                                dk_resolution=2, progress_bar=False)
    written = json.loads((tmp_path / "cli" / "workspace.json").read_text())
    for key in ("files", "tool_point", "wrist_centre", "rcond_jp", "rcond_je"):
        assert json.loads(json.dumps(summary[key])) == written[key], key
    assert summary["sweep"]["poses"] == written["sweep"]["poses"]
    for name in summary["files"]:
        if name.endswith(".csv"):  # the direct kinematics' last digits may differ from run to run
            (ca, a), (cb, b) = (read_numeric_csv(tmp_path / w / name) for w in ("api", "cli"))
            keep = [i for i, c in enumerate(ca) if not c.endswith("_us")]  # times of a solve
            assert ca == cb and np.allclose(a[:, keep], b[:, keep], rtol=1e-9, atol=1e-12, equal_nan=True), name


def test_a_model_made_in_python_is_written_for_the_layers_that_read_a_file(robot):
    from dataclasses import replace

    from tricept.api import _model_file

    moved = replace(robot, home=robot.home)
    assert moved.path is None
    with _model_file(moved) as path:
        assert tricept.load_model(path).sha256 == robot.sha256
        assert tricept.load_model(path).path == Path(path)


def test_every_command_has_a_call():
    """The commands of ``tricept --help`` and the calls that do their work (docs/python.md)."""
    from tricept.cli import build_parser

    calls = {"generate": "Robot.generate", "docs": "equation_docs", "bench": "benchmark", "cldk": "Robot.cldk",
             "simulate": "Robot.simulate", "dk": "Robot.direct_kinematics", "dk-map": "dk_map",
             "workspace": "workspace", "plot": "plot", "render": "Robot.render", "demo": "run_demo",
             "exact-study": "exact_study", "params": "Robot.base_parameters", "excite": "excite",
             "export": "Robot.mjcf", "identify": "identify", "calibration-poses": "Robot.calibration_poses",
             "calibrate": "calibrate"}
    parser = build_parser()
    commands = set(next(a for a in parser._actions if hasattr(a, "choices") and a.choices).choices)
    assert commands == set(calls)
    doc = (Path(__file__).parents[2] / "docs" / "python.md").read_text()
    for name in calls.values():
        obj = tricept
        for part in name.split("."):
            obj = getattr(obj, part)
        assert callable(obj), name
        assert f"`{name.replace('Robot.', 'Robot.') if name.startswith('Robot.') else 'tricept.' + name}(" in doc, name


def test_the_command_lines_defaults_are_the_calls():
    """The CLI keeps its defaults as literals (so that --help imports nothing heavy); they must be
    the ones the calls below it use."""
    import inspect

    from tricept.analysis.dk_map import run_dk_map
    from tricept.analysis.exact_study import run_exact_study
    from tricept.cli import build_parser
    from tricept.ident.calibration_poses import DEFAULT_POSES
    from tricept.mujoco import render

    parser = build_parser()

    def defaults(*argv):
        return parser.parse_args(list(argv))

    def default_of(fn, name):
        return inspect.signature(fn).parameters[name].default

    assert defaults("dk-map").n == default_of(run_dk_map, "n")
    assert defaults("exact-study").states == default_of(run_exact_study, "n_states")
    assert defaults("calibration-poses", "--out", "p.csv").n == DEFAULT_POSES
    assert defaults("cldk", "--trajectory", "t.csv", "--variant", "inverse", "--out", "x.csv").integrator == \
        default_of(tricept.Robot.cldk, "integrator")
    r = defaults("render", "x.csv", "--out", "x.png")
    assert r.fps == default_of(render.render_result, "fps")
    assert r.camera == default_of(render.render_result, "camera")
    assert tuple(int(v) for v in r.size.split("x")) == tuple(default_of(render.render_result, "size"))
