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

from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING

import casadi as ca

from tricept.codegen.config import CodegenConfig
from tricept.codegen.generate import GeneratedCode, generate
from tricept.codegen.table import build_function, function_spec, function_specs
from tricept.model import Model
from tricept.model import load_model as _load_model_file

if TYPE_CHECKING:
    import numpy as np

    from tricept.derive.regressor import BaseParameters
    from tricept.mujoco.render import RenderResult
    from tricept.native.dk import DkResult


@dataclass(frozen=True, eq=False)
class Robot(Model):
    """A model with its functions. Each function is derived on first use and then kept."""

    # Not an init field: dataclasses.replace(robot, geometry=...) must not carry over functions
    # derived for the old geometry.
    _functions: dict[str, ca.Function] = field(init=False, repr=False, compare=False)
    _harness: list = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_functions", {})
        object.__setattr__(self, "_harness", [])

    @classmethod
    def from_model(cls, model: Model) -> "Robot":
        return cls(**{f.name: getattr(model, f.name) for f in fields(Model)})

    def function_names(self) -> tuple[str, ...]:
        """The names accepted by :meth:`function`: every row of the spec's table (section 5) and
        the fused extensions, without the model prefix."""
        return tuple(s.suffix for s in function_specs(model=self))

    def function(self, name: str) -> ca.Function:
        """The ``casadi.Function`` ``{model.name}_{name}``, e.g. ``function("mass_matrix")``.

        Its inputs and outputs are named and shaped as the spec's table says (``f.name_in()``,
        ``f.size_in(i)``). It is an SX Function: call it with numbers (returns ``casadi.DM``),
        with ``casadi.SX`` to expand it into an expression, or with ``casadi.MX`` (e.g. inside
        ``casadi.Opti``) to embed it as one node. Raises
        :class:`tricept.errors.UnknownFunctionError` for a name not in the table.
        """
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
        from tricept.native.harness_lib import load_harness

        if not self._harness:
            self._harness.append(load_harness(self.generate()))
        return solve(self._harness[0], q_p)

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

    def generate(self, config: CodegenConfig | None = None) -> GeneratedCode:
        """The generated C of this model (in memory; ``tricept.codegen.tree.write_tree`` writes
        it), reusing the functions already derived."""
        code = generate(self, config, self._functions)
        self._functions.update(code.functions)
        return code


def load_model(path: str | Path | None = None) -> Robot:
    """Read and validate a model file (``None``: the shipped model) and return it as a
    :class:`Robot`. Raises :class:`tricept.errors.ModelError` listing every problem of the file."""
    return Robot.from_model(_load_model_file(path))
