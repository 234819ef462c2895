"""The Python API: a model file in, its symbolic functions and generated C out.

>>> import tricept
>>> robot = tricept.load_model()                 # the shipped model; or load_model("my.toml")
>>> B = robot.function("mass_matrix")            # a casadi.Function, SX and MX callable
>>> B(robot.home).shape
(6, 6)

:class:`Robot` is the validated :class:`tricept.model.Model` (same fields: ``name``,
``geometry``, ``limits``, ``bodies``, ``home``, ...) plus the table of its generated functions.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING

from tricept.model import Model
from tricept.model import load_model as _load_model_file

if TYPE_CHECKING:
    import casadi as ca
    import numpy as np

    from tricept.codegen.config import CodegenConfig
    from tricept.codegen.generate import GeneratedCode
    from tricept.derive.regressor import BaseParameters
    from tricept.ident.excite import Excitation
    from tricept.io.scenario import Scenario
    from tricept.io.table import Table
    from tricept.mujoco.render import RenderResult
    from tricept.native.dk import DkResult


@dataclass(frozen=True, eq=False)
class Robot(Model):
    """A model with its functions. Each function is derived on first use and then kept."""

    # Not an init field: dataclasses.replace(robot, geometry=...) must not carry over functions
    # derived for the old geometry.
    _functions: dict[str, ca.Function] = field(init=False, repr=False, compare=False)
    _harness: list = field(init=False, repr=False, compare=False)
    # The model file it was read from (None: made in Python); not carried over by replace().
    _path: list = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_functions", {})
        object.__setattr__(self, "_harness", [])
        object.__setattr__(self, "_path", [])

    @classmethod
    def from_model(cls, model: Model, path: str | Path | None = None) -> "Robot":
        robot = cls(**{f.name: getattr(model, f.name) for f in fields(Model)})
        robot._path.append(path)
        return robot

    def function_names(self) -> tuple[str, ...]:
        """The names accepted by :meth:`function`: every row of the spec's table (section 5) and
        the fused extensions, without the model prefix."""
        from tricept.codegen.table import function_specs

        return tuple(s.suffix for s in function_specs(model=self))

    def function(self, name: str) -> ca.Function:
        """The ``casadi.Function`` ``{model.name}_{name}``, e.g. ``function("mass_matrix")``.

        Its inputs and outputs are named and shaped as the spec's table says (``f.name_in()``,
        ``f.size_in(i)``). It is an SX Function: call it with numbers (returns ``casadi.DM``),
        with ``casadi.SX`` to expand it into an expression, or with ``casadi.MX`` (e.g. inside
        ``casadi.Opti``) to embed it as one node. Raises
        :class:`tricept.errors.UnknownFunctionError` for a name not in the table.
        """
        from tricept.codegen.table import build_function, function_spec

        if name not in self._functions:
            self._functions[name] = build_function(self, function_spec(name))
        return self._functions[name]

    def standard_parameters(self) -> tuple[tuple[str, ...], "np.ndarray"]:
        """(names, values) of the standard inertial parameters ``pi``: ``gamma = Y pi`` with
        ``function("regressor")`` (derive/parameters.py has the order and the units)."""
        from tricept.derive import parameters

        return parameters.standard_names(self), parameters.standard_values(self)

    def base_parameters(self) -> "BaseParameters":
        """The base parameters ``pi_b = K pi`` (``.names``, ``.values``, ``.matrix`` K,
        ``.definitions``): ``gamma = Y_b pi_b`` with ``function("base_regressor")`` and the input of
        the ``*_param`` functions (docs/identification.md)."""
        from tricept.derive.regressor import base_parameters

        return base_parameters(self)

    def direct_kinematics(self, q_p) -> "DkResult":
        """Every real solution ``x_p = (alpha, beta, r)`` for leg lengths ``q_p`` (m), those within
        the limits first (:class:`tricept.native.dk.DkResult`), by the C harness's ``th_dk_all``. The first
        call builds the harness for this model (cached by content, like ``--model`` on the command
        line); docs/direct_kinematics.md has the method."""
        from tricept.native.dk import solve

        return solve(self.harness(), q_p)

    def mjcf(self, planes=()) -> str:
        """The robot as a MuJoCo model: the MJCF text that ``tricept export mjcf`` writes (the
        closed chain, docs/mujoco.md), deterministic byte for byte. ``planes``: environment planes
        (:class:`tricept.io.scenario.Plane`, e.g. ``tricept.load_scenario("push", robot).planes``).
        Needs only numpy; ``mujoco.MjModel.from_xml_string(robot.mjcf())`` loads it, and
        ``tricept.mujoco.mjcf.qpos_qvel(robot, x, xdot)`` gives the MuJoCo state of a configuration."""
        from tricept.mujoco.mjcf import mjcf_xml

        return mjcf_xml(self, planes)

    def render(self, result_csv: str | Path, out: str | Path, **options) -> "RenderResult":
        """Pictures of this robot moving through a ``simulate`` or ``cldk`` result, as ``tricept
        render`` draws them: ``out`` is a .png (one frame), .gif or .mp4, written atomically.
        ``options``: ``fps`` (30), ``size`` ("640x480" or (W, H)), ``camera`` ("free", "front",
        "side", "top", "iso" or (azimuth, elevation) in degrees), ``time_s`` (a .png's time),
        ``renderer`` ("auto", "mujoco", "matplotlib"), ``scenario`` or ``planes`` (the contact
        planes; default: from the result's sidecar), ``progress`` (True). Returns what was written
        (:class:`tricept.mujoco.render.RenderResult`: frames, size, renderer, time per frame,
        bytes); docs/mujoco.md, "Rendering"."""
        from tricept.mujoco.render import render_result

        return render_result(self, result_csv, out, **options)

    @property
    def path(self) -> Path | None:
        """The model file this robot was read from (the shipped model's file for
        ``load_model()``; None for a model made in Python)."""
        if self._path and self._path[0] is not None:
            return Path(self._path[0])
        return self._path[1] if len(self._path) > 1 else None

    def harness(self, progress=None):
        """The C harness built for this model (:class:`tricept.native.harness_lib.Harness`), as
        the command line builds it: looked up by content, built (and derived) only on a cache
        miss; kept for the next call."""
        from tricept.native.harness_lib import load_harness

        if not self._harness:
            # As a plain Model: the build cache is keyed by the model's repr, the command line's too.
            model = Model(**{f.name: getattr(self, f.name) for f in fields(Model)})
            self._harness.append(load_harness(model, progress or _quiet))
        return self._harness[0]

    def simulate(self, scenario: "str | Path | Scenario", progress=None) -> "Table":
        """``tricept simulate``: the closed-loop simulation of ``scenario`` (a shipped name such as
        ``"push"`` or ``"free"``, a TOML path, or a :func:`tricept.load_scenario` result) with the
        impedance controller; the plant is the scenario's (``simulation.plant``: approximate, exact
        or mujoco). Returns the result :class:`tricept.io.table.Table` (the columns of the CSV the
        command writes; ``info["duration"]``); ``to_csv`` writes the CSV and its sidecar."""
        from tricept.io.scenario import Scenario, load_scenario
        from tricept.io.table import Table
        from tricept.native.harness_lib import SimStats
        from tricept.native.sim_run import elastic_saturation, run_simulation, saturation_warning

        sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario, self)
        harness = self.harness(progress)
        sidecar, info = {"scenario": sc.source}, {"duration": sc.duration}
        if sc.plant == "mujoco":
            from tricept.mujoco.plant import run_mujoco_simulation

            columns, rows = run_mujoco_simulation(harness, self, sc)
        else:
            stats = SimStats()
            columns, rows = run_simulation(harness, sc, stats)
            # the quaternion stiffness' saturation over every cycle (docs/impedance.md)
            sidecar["elastic_saturation"] = elastic_saturation(stats)
            info["saturation_warning"] = saturation_warning(stats)
        return Table(tuple(columns), rows, self, sidecar, info)

    def cldk(self, trajectory: str | Path, variant: str, gain: float | None = None, x0=None,
             integrator: str = "euler", progress=None) -> "Table":
        """``tricept cldk``: the closed-loop direct kinematics along the joint trajectory CSV
        ``trajectory`` (t,q1..q6,qd1..qd6, readings, uniform step). ``variant`` "inverse" or
        "transpose"; ``gain`` K in 1/s (None: the harness's default, as ``--gain`` left out);
        ``x0`` the initial estimate (6 numbers or the ``--x0`` text; None: from the first row's leg
        lengths); ``integrator`` "euler" or "heun". Returns the result
        :class:`tricept.io.table.Table` (``info["dt"]``, ``info["variant"]``)."""
        from tricept.errors import InputError
        from tricept.io.table import Table
        from tricept.io.trajectory import load_trajectory
        from tricept.native.cldk_run import (INTEGRATORS, OUTPUT_HEADER, VARIANTS, check_gain, parse_x0, run_cldk,
                                             start_from_legs)

        for option, value, allowed in (("variant", variant, VARIANTS), ("integrator", integrator, INTEGRATORS)):
            if value not in allowed:
                raise InputError(f"--{option} {value!r}: expected one of {', '.join(allowed)}")
        traj, dt = load_trajectory(Path(trajectory), self)
        if x0 is not None and not isinstance(x0, str):
            x0 = ",".join(repr(float(v)) for v in x0)
        x0 = parse_x0(x0, self)
        check_gain(gain, dt, variant, self, x0)  # before any build: a bad argument is one line
        harness = self.harness(progress)
        if x0 is None:
            x0 = start_from_legs(harness, traj[0], variant, dt)
            check_gain(gain, dt, variant, self, x0)
        out = run_cldk(harness, traj, dt, variant, x0, gain, integrator)
        return Table(tuple(OUTPUT_HEADER), out, self, {"trajectory": str(trajectory)}, {"dt": dt, "variant": variant})

    def calibration_poses(self, n: int | None = None, seed: int = 0, target_offset=(0.0, 0.0, 0.0),
                          progress=None) -> "Table":
        """``tricept calibration-poses``: the joint readings of ``n`` measurement poses (None:
        ``tricept.ident.calibration_poses.DEFAULT_POSES``) chosen for kinematic calibration, the
        candidates drawn with ``seed``; ``target_offset`` (m, end-effector frame). Returns the
        :class:`tricept.io.table.Table` of the POSES.csv (pose,q1..q6,alpha,beta,r);
        ``info["poses"]`` is the :class:`tricept.ident.calibration_poses.PoseSet`."""
        from tricept.errors import InputError
        from tricept.ident.calibration_poses import DEFAULT_POSES, HEADER, choose_poses
        from tricept.io.table import Table

        n = DEFAULT_POSES if n is None else n
        if n < 1:
            raise InputError(f"--n {n}: must be a positive number of poses")
        target = tuple(float(v) for v in target_offset)
        poses = choose_poses(self, n, seed, target, progress or _quiet)
        ident = poses.identifiability
        meta = {"n": len(poses.x), "seed": seed, "target_offset": list(target), "candidates": poses.candidates,
                "identifiable": list(ident.kept_names), "kept_nominal": ident.describe_dropped(),
                "observability": poses.indices, "o1_random_sets_median": poses.o1_random_median}
        return Table(tuple(HEADER), poses.rows(), self, {"poses": meta}, {"poses": poses})

    def workspace(self, out: str | Path, **options) -> dict:
        """``tricept workspace`` on this robot: :func:`tricept.workspace` (same options)."""
        return workspace(out, self, **options)

    def dk_map(self, out: str | Path, n: int | None = None, progress=None) -> dict:
        """``tricept dk-map`` on this robot: :func:`tricept.dk_map`."""
        return dk_map(out, self, n, progress)

    def exact_study(self, out: str | Path, states: int | None = None, progress=None) -> dict:
        """``tricept exact-study`` on this robot: :func:`tricept.exact_study`."""
        return exact_study(out, self, states, progress)

    def generate(self, config: CodegenConfig | None = None) -> GeneratedCode:
        """The generated C of this model (in memory; ``tricept.codegen.tree.write_tree`` writes
        it), reusing the functions already derived."""
        from tricept.codegen.generate import generate

        code = generate(self, config, self._functions)
        self._functions.update(code.functions)
        return code


def load_model(path: str | Path | None = None) -> Robot:
    """Read and validate a model file (``None``: the shipped model) and return it as a
    :class:`Robot`. Raises :class:`tricept.errors.ModelError` listing every problem of the file."""
    robot = Robot.from_model(_load_model_file(path), path)
    if path is None:
        from tricept.model import SHIPPED_MODEL

        robot._path.append(SHIPPED_MODEL)  # what .path reports; the layers below still get None
    return robot


def _quiet(message: str) -> None:
    """The default progress: nothing (the command line prints ``[tricept] ...`` lines)."""


def as_robot(model: "str | Path | Model | None") -> Robot:
    """A model file's path (None: the shipped model), a :class:`tricept.Model` or a
    :class:`Robot`, as a :class:`Robot`."""
    if isinstance(model, Robot):
        return model
    if isinstance(model, Model):
        return Robot.from_model(model)
    return load_model(model)


@contextmanager
def _model_file(model: "str | Path | Model | None"):
    """The path of a model file for the layers below that read one (None: the shipped model): the
    file a robot was read from, or, for a model made in Python, a temporary file of its content."""
    if model is None or isinstance(model, (str, Path)):
        yield model
        return
    if isinstance(model, Robot) and model._path:
        yield model._path[0]
        return
    import tempfile

    from tricept.ident.identify import model_toml

    def leg(which: str) -> tuple:
        mass, ex = getattr(model.legs, f"{which}_mass"), model.legs.exact
        return (mass,) if ex is None else (mass, getattr(ex, f"{which}_com"), getattr(ex, f"{which}_inertia"))

    with tempfile.TemporaryDirectory(prefix="tricept-model-") as tmp:
        path = Path(tmp) / f"{model.name}.toml"
        path.write_text(model_toml(model, model.bodies, leg("piston"), leg("cylinder"),
                                   [f"model '{model.name}', written for a tricept call"]), encoding="utf-8")
        yield path


def excite(model: "str | Path | Model | None" = None, progress=None, **options) -> "Excitation":
    """``tricept excite``: an excitation trajectory for identification, a Fourier series optimised
    for the condition number of the base regressor. ``model``: a path (None: the shipped model), a
    Model or a Robot; ``options``: the fields of :class:`tricept.ident.excite.ExciteOptions`
    (``harmonics``, ``period``, ``periods``, ``dt``, ``samples``, ``max_leg_rate``,
    ``max_joint_rate``, ``margin_length``, ``margin_angle``, ``seed``), None or left out: its
    default. Returns the :class:`tricept.ident.excite.Excitation`: ``.trajectory()`` and ``.full()``
    are the two CSVs as tables, ``.to_csv(path)`` writes both with their sidecars."""
    from tricept.ident.excite import ExciteOptions, optimise

    opts = ExciteOptions(**{k: v for k, v in options.items() if v is not None})
    return optimise(as_robot(model), opts, progress or _quiet)


def identify(data: str | Path, out: str | Path, model: "str | Path | Model | None" = None,
             cutoff: float | None = None, plots: str | Path | None = None, progress=None):
    """``tricept identify``: identify the inertial parameters from the log ``data`` (t,q1..q6,
    tau1..tau6) and write the identified model file ``out`` with its sidecar (and PNG plots into
    ``plots``). ``model``: the nominal model (path, None: the shipped one, or a Model); ``cutoff``:
    Hz (None: ``tricept.ident.identify.DEFAULT_CUTOFF``). Returns the
    :class:`tricept.ident.identify.Result` (``format_summary`` is the command's table)."""
    from tricept.ident.identify import DEFAULT_CUTOFF, run_identify

    cutoff = DEFAULT_CUTOFF if cutoff is None else cutoff
    with _model_file(model) as path:
        return run_identify(Path(data), path, Path(out), cutoff, Path(plots) if plots else None, progress or _quiet)


def calibrate(measurements: str | Path, out: str | Path, model: "str | Path | Model | None" = None,
              sigma: float | None = None, sigma_rotation: float | None = None, loss: str = "huber",
              plots: str | Path | None = None, progress=None):
    """``tricept calibrate``: kinematic calibration from the measured target positions
    ``measurements``; writes the calibrated model file ``out`` with its sidecar (and PNG plots into
    ``plots``). ``sigma`` (m; None: the file's column, or estimated), ``sigma_rotation`` (rad; None:
    ``tricept.ident.calibrate.DEFAULT_SIGMA_ROTATION``), ``loss`` "huber" or "squares". Returns the
    :class:`tricept.ident.calibrate.Result`."""
    from tricept.errors import InputError
    from tricept.ident.calibrate import DEFAULT_SIGMA_ROTATION, run_calibrate

    if loss not in ("huber", "squares"):
        raise InputError(f"--loss {loss!r}: expected huber or squares")
    rotation = DEFAULT_SIGMA_ROTATION if sigma_rotation is None else sigma_rotation
    with _model_file(model) as path:
        return run_calibrate(Path(measurements), path, Path(out), sigma, rotation, robust=loss == "huber",
                             plots=Path(plots) if plots else None, progress=progress or _quiet)


def benchmark(model: "str | Path | Model | None" = None, work: str | Path = "build/bench", target: str = "host",
          pinocchio: bool = True, quick: bool = False, progress=None) -> dict:
    """``tricept bench``: time the generated code. ``target`` "host" (against Pinocchio unless
    ``pinocchio`` is False; ``quick``: a smoke run), "cortex-m4f" (cross-compiled, under qemu) or
    "commands" (warm ``tricept`` commands in fresh processes; ``quick``: 3 repeats). Builds in
    ``work``. Returns every figure (the ``--json`` object)."""
    from tricept.errors import InputError

    progress = progress or _quiet
    with _model_file(model) as path:
        if target == "cortex-m4f":
            from tricept.bench.mcu import run_mcu_bench

            return run_mcu_bench(path, Path(work) / "cortex-m4f", progress=progress)
        if target == "commands":
            from tricept.bench.commands import run_command_bench

            return run_command_bench(path, repeats=3 if quick else 7, progress=progress)
        if target == "host":
            from tricept.bench.host import run_bench

            return run_bench(path, Path(work), with_pinocchio=pinocchio, progress=progress, quick=quick)
    raise InputError(f"--target {target!r}: expected host, cortex-m4f or commands")


def equation_docs() -> dict[str, str]:
    """``tricept docs``: the symbolic equations of the shipped model rendered (sympy) as Markdown,
    ``{file name: text}``, the files the command writes into docs/."""
    from tricept.codegen.docs import render_docs
    from tricept.derive.structure import gravity_dependencies, mass_matrix_dependencies

    model = _load_model_file(None)
    return render_docs(model.name, mass_matrix_dependencies(model), gravity_dependencies(model))


def run_demo(out: str | Path = "out", model: "str | Path | Model | None" = None) -> int:
    """``tricept demo`` (named so beside the module ``tricept.demo``): the main job end to end (derive, generate, build, CLDK, simulate, plot)
    into the folder ``out``, written only when every step succeeded; returns the exit status (0)."""
    from tricept import demo

    with _model_file(model) as path:
        return demo.run_demo(path, Path(out))


def _folder(out: str | Path) -> Path:
    from tricept.errors import InputError

    path = Path(out)
    if path.exists() and not path.is_dir():
        raise InputError(f"--out {out}: exists and is not a folder")
    return path


def workspace(out: str | Path, model: "str | Path | Model | None" = None, quick: bool = False,
              resolution: int | None = None, wrist_resolution: int | None = None, map_resolution: int | None = None,
              dk_resolution: int | None = None, progress_bar: bool = True, progress=None) -> dict:
    """``tricept workspace``: the workspace study of ``model`` (a path, None: the shipped model, a
    Model or a Robot) into the folder ``out`` (PNG plots, CSV files with sidecars, workspace.json).
    Each resolution left None is the default (with ``quick``, the small one) of
    :class:`tricept.analysis.workspace.WorkspaceOptions`; ``progress_bar`` draws one on stderr.
    Returns the summary written to workspace.json."""
    from tricept.analysis.workspace import options_from, run_workspace

    out = _folder(out)
    options = options_from(quick, resolution=resolution, wrist_resolution=wrist_resolution,
                           map_resolution=map_resolution, dk_resolution=dk_resolution, progress_bar=progress_bar)
    with _model_file(model) as path:
        return run_workspace(path, out, options, progress or _quiet)


def dk_map(out: str | Path, model: "str | Path | Model | None" = None, n: int | None = None, progress=None) -> dict:
    """``tricept dk-map``: the map of the number of direct-kinematics solutions over a slice of the
    workspace into the folder ``out`` (PNG plots, dk_map.json), ``n`` grid points per axis (None:
    the default of :func:`tricept.analysis.dk_map.run_dk_map`). Returns the dk_map.json summary."""
    from tricept.analysis.dk_map import run_dk_map
    from tricept.errors import InputError

    out = _folder(out)
    if n is not None and n < 3:
        raise InputError(f"--n {n}: must be at least 3")
    with _model_file(model) as path:
        return run_dk_map(path, out, *(() if n is None else (n,)), progress or _quiet)


def exact_study(out: str | Path, model: "str | Path | Model | None" = None, states: int | None = None,
                progress=None) -> dict:
    """``tricept exact-study``: the approximate against the exact dynamic model, open and closed
    loop, into the folder ``out`` (PNG plots, exact_study.json, tables.md); ``states`` random states
    of the open-loop comparison (None: the default of
    :func:`tricept.analysis.exact_study.run_exact_study`). Returns the exact_study.json summary."""
    from tricept.analysis.exact_study import run_exact_study
    from tricept.errors import InputError

    out = _folder(out)
    if states is not None and states < 1:
        raise InputError(f"--states {states}: must be at least 1")
    with _model_file(model) as path:
        return run_exact_study(path, out, *(() if states is None else (states,)), progress or _quiet)


def plot(result_csv: str | Path, out: str | Path) -> list[Path]:
    """``tricept plot``: PNG plots of a ``simulate`` or ``cldk`` result CSV into the folder ``out``
    (recognised by its columns); returns the paths written."""
    from tricept.analysis.plot import plot_result

    return plot_result(Path(result_csv), _folder(out))
