"""Emission: turn built CasADi Functions into the C tree for one model.

CasADi's CodeGenerator writes the function bodies; jinja2 templates (StrictUndefined) write
everything around them. Rendering is pure and deterministic: the same model and CasADi version
give the same bytes. Nothing here derives: the Functions arrive built.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import casadi as ca
import jinja2

from tricept.codegen.casadi_layout import one_layout
from tricept.codegen.config import CodegenConfig
from tricept.codegen.fma import fuse_multiply_add
from tricept.codegen.misra import misra_form
from tricept.codegen.scalar import MATH, math_macro, scalar_generic
from tricept.codegen.trig import share_trig
from tricept.codegen.table import FunctionSpec
from tricept.model import Model, pose
from tricept.version import __version__


def toolchain_version() -> str:
    return __version__


_ENV = jinja2.Environment(
    loader=jinja2.PackageLoader("tricept.codegen", "templates"),
    undefined=jinja2.StrictUndefined,
    trim_blocks=True,
    lstrip_blocks=True,
    keep_trailing_newline=True,
    autoescape=False,
)
_ENV.filters["math_macro"] = math_macro

# CasADi's fixed interface passes iw, w and mem to every function whether it uses them or not;
# the casts keep -Wall -Wextra -Werror builds clean without a compiler-specific pragma.
_STATIC_FN = re.compile(
    r"^(static int casadi_f\d+\(const casadi_real\*\* arg, casadi_real\*\* res, "
    r"casadi_int\* iw, casadi_real\* w, int mem\) \{\n)",
    re.MULTILINE,
)
_RELEASE_FN = re.compile(r"^(CASADI_SYMBOL_EXPORT void \w+_release\(int mem\) \{\n)", re.MULTILINE)


def _silence_unused(body: str, name: str) -> str:
    body, n_static = _STATIC_FN.subn(r"\1  (void)arg; (void)res; (void)iw; (void)w; (void)mem;\n", body)
    body, n_release = _RELEASE_FN.subn(r"\1  (void)mem;\n", body)
    if n_static < 1 or n_release != 1:
        # A CasADi whose output no longer has the expected shape must fail loudly, not warn.
        raise RuntimeError(f"{name}: unexpected CasADi code layout ({n_static} bodies, {n_release} release)")
    return body


# As codegen/misra.py leaves CasADi's ``if (sz_w) *sz_w = 3;``.
_WORK_SIZE = re.compile(r"if \(sz_(arg|res|iw|w)!=NULL\) \{ \*sz_\1 = (\d+); \}")


def _work_sizes(body: str, name: str) -> dict[str, int]:
    """The work sizes the generated C reports (``NAME_work``), which can differ from the
    in-process Function's: generated code keeps scalars in locals instead of ``w``."""
    start = body.index(f"int {name}_work(")
    sizes = dict(_WORK_SIZE.findall(body[start:body.index("\n}", start)]))
    if sorted(sizes) != ["arg", "iw", "res", "w"]:
        raise RuntimeError(f"{name}: cannot read the work sizes from CasADi's code")
    return {f"sz_{k}": int(v) for k, v in sizes.items()}


def _function_body(function: ca.Function, config: CodegenConfig) -> str:
    cg = ca.CodeGenerator(function.name(), {"with_header": False, "casadi_real": config.scalar,
                                            "casadi_int": config.integer})
    cg.add(function)
    body = one_layout(cg.dump().rstrip() + "\n", function.name(), ca.__version__)  # codegen/casadi_layout.py
    body = _silence_unused(body, function.name())
    body = share_trig(body)  # codegen/trig.py: sin and cos of the inputs together
    if config.fma:
        body = fuse_multiply_add(body)[0]
    body = scalar_generic(body, function.name())
    return misra_form(body, function.name())  # codegen/misra.py: MISRA C:2012, last


def _c_float(value: float) -> str:
    """A literal of type casadi_real (the header's TRICEPT_R), shortest round-trip digits."""
    text = repr(float(value))
    return f"TRICEPT_R({text if any(c in text for c in '.en') else text + '.0'})"


def _c_double(value: float) -> str:
    """A literal of type double in every build, shortest round-trip digits."""
    text = repr(float(value))
    return text if any(c in text for c in '.en') else text + '.0'


def model_constants(model: Model) -> list[tuple[str, str]]:
    """Model data the harness needs at compile time, as (MACRO suffix, C literal) pairs."""
    g, lim = model.geometry, model.limits
    out = [
        ("WRIST_OFFSET", _c_float(g.wrist_offset)),
        ("TOOL_OFFSET", _c_float(g.tool_offset)),
        ("LEG_LENGTH_MIN", _c_float(lim.leg_length[0])),
        ("LEG_LENGTH_MAX", _c_float(lim.leg_length[1])),
        ("RADIAL_LENGTH_MIN", _c_float(lim.radial_length[0])),
        ("RADIAL_LENGTH_MAX", _c_float(lim.radial_length[1])),
        # L of J_e's dimensionless form (derive/fused.py: task_scaled), for th_ctrl_task_length.
        ("TASK_LENGTH", _c_float(pose.task_length(model))),
    ]
    for i, (lo, hi) in enumerate(lim.wrist):
        out += [(f"Q{4 + i}_MIN", _c_float(lo)), (f"Q{4 + i}_MAX", _c_float(hi))]
    out.append(("GRAVITY_INIT", "{" + ", ".join(_c_float(v) for v in model.gravity) + "}"))
    out.append(("HOME_INIT", "{" + ", ".join(_c_float(v) for v in model.home) + "}"))
    # [calibration]'s joint zero offsets (zero without it): q = reading + offset (th_readings_to_joints).
    cal = model.calibration
    out.append(("LEG_OFFSETS_INIT", "{" + ", ".join(_c_float(v) for v in cal.leg_length_offsets) + "}"))
    out.append(("WRIST_OFFSETS_INIT", "{" + ", ".join(_c_float(v) for v in cal.wrist_angle_offsets) + "}"))
    # In double in every build: the direct kinematics' degree-28 polynomial needs it (th_dk.c).
    rows = lambda points: "{" + ", ".join("{" + ", ".join(_c_double(v) for v in p) + "}" for p in points) + "}"
    out.append(("BASE_JOINTS_DOUBLE_INIT", rows(g.base_joints)))
    out.append(("PLATFORM_JOINTS_DOUBLE_INIT", rows(g.platform_joints)))
    out.append(("LIMITS_DOUBLE_INIT", "{" + ", ".join(_c_double(v) for v in (*lim.leg_length, *lim.radial_length)) + "}"))
    out += passive_limit_constants(model)
    return out


# A cosine no swing has: the passive-limit cosine of a model without that limit, so a check
# ``cos >= LIMIT_COS`` always passes (a limit of pi, a swing up to pi, is no limit either).
NO_PASSIVE_LIMIT_COS = -2.0


def passive_limit_constants(model: Model) -> list[tuple[str, str]]:
    """``HAS_PASSIVE_LIMITS`` (0 or 1) and the cosines of ``limits.cardan`` and
    ``limits.spherical`` (``NO_PASSIVE_LIMIT_COS`` where absent), for comparison with
    N_passive_cosines. Each cosine is correctly rounded (mpmath, rounded once): no libm decides
    an emitted digit."""
    import mpmath

    lim = model.limits
    cosines = []
    for angle in (lim.cardan, lim.spherical):
        if angle is None or angle >= math.pi:
            cosines.append(NO_PASSIVE_LIMIT_COS)
        else:
            with mpmath.workdps(40):
                cosines.append(float(mpmath.cos(mpmath.mpf(angle))))
    has = int(any(c != NO_PASSIVE_LIMIT_COS for c in cosines))
    return [("HAS_PASSIVE_LIMITS", str(has)), ("CARDAN_LIMIT_COS", _c_float(cosines[0])),
            ("SPHERICAL_LIMIT_COS", _c_float(cosines[1]))]


@dataclass(frozen=True)
class InertialParameters:
    """What the header says of the model's inertial parameters (derived by the caller): the
    standard ones' names and values, the base ones' names, values and definitions."""

    names: tuple[str, ...]
    values: tuple[float, ...]
    base_names: tuple[str, ...]
    base_values: tuple[float, ...]
    base_definitions: tuple[str, ...]

    def constants(self) -> list[tuple[str, str]]:
        return [("N_PARAMS", str(len(self.values))), ("N_BASE_PARAMS", str(len(self.base_values))),
                ("PARAMS_INIT", "{" + ", ".join(_c_float(v) for v in self.values) + "}"),
                ("BASE_PARAMS_INIT", "{" + ", ".join(_c_float(v) for v in self.base_values) + "}")]


@dataclass(frozen=True)
class _FunctionView:
    name: str
    NAME: str
    suffix: str
    doc: str
    inputs: tuple
    outputs: tuple
    sz_arg: int
    sz_res: int
    sz_iw: int
    sz_w: int

    @property
    def signature(self) -> str:
        """The typed entry point's parameters: each port a dense column-major array."""
        ins = [f"const casadi_real {p.name}[{p.rows * p.cols}]" for p in self.inputs]
        outs = [f"casadi_real {p.name}[{p.rows * p.cols}]" for p in self.outputs]
        return ", ".join(ins + outs)

    # Array sizes of the typed entry point: C has no zero-length arrays.
    @property
    def n_arg(self) -> int:
        return max(1, self.sz_arg, len(self.inputs))

    @property
    def n_res(self) -> int:
        return max(1, self.sz_res, len(self.outputs))

    @property
    def n_iw(self) -> int:
        return max(1, self.sz_iw)

    @property
    def n_w(self) -> int:
        return max(1, self.sz_w)


BINDING_HEADER = "tricept-model.h"


def header_name(model: Model) -> str:
    return f"{model.name}.h"


def render(model: Model, built: list[tuple[FunctionSpec, ca.Function]],
           config: CodegenConfig | None = None, parameters: InertialParameters | None = None) -> dict[str, str]:
    """Render the whole tree: ``{file name: text}``, the header first.

    ``config.fma`` fuses each product that feeds a single add into ``TRICEPT_FMA``
    (codegen.fma); without it the bodies are CasADi's as written, which the fused code with
    ``TRICEPT_NO_FMA`` defined reproduces bit for bit. Every body is then made scalar-generic
    (codegen.scalar): the header maps its literals and math calls to ``casadi_real``; and last
    put in MISRA C:2012 form (codegen.misra, docs/misra.md), which changes no value.
    """
    config = config or CodegenConfig()
    common = {
        "toolchain_version": toolchain_version(),
        "casadi_version": ca.__version__,
        "model_name": model.name,
        "model_sha256": model.sha256,
        "scalar": config.scalar,
        "integer": config.integer,
    }
    bodies = [_function_body(f, config) for _, f in built]
    views = [
        _FunctionView(f.name(), f.name().upper(), spec.suffix, spec.doc, spec.inputs, spec.outputs,
                      **_work_sizes(body, f.name()))
        for (spec, f), body in zip(built, bodies)
    ]
    maxima = {k: max([1] + [getattr(v, k) for v in views]) for k in ("sz_arg", "sz_res", "sz_iw", "sz_w")}
    maxima["nnz_out"] = max(p.rows * p.cols for v in views for p in v.outputs)
    header = header_name(model)
    files = {
        header: _ENV.get_template("header.h.j2").render(
            filename=header, guard=f"{model.name.upper()}_GENERATED_H", NAME=model.name.upper(),
            constants=model_constants(model), functions=views, max=maxima, math=MATH,
            parameters=parameters, parameter_constants=parameters.constants() if parameters else [],
            has_exact=int(any(spec.needs_exact for spec, _ in built)), **common,
        )
    }
    # A hyphen keeps the binding's name out of the model names' space ([a-z][a-z0-9_]*).
    files[BINDING_HEADER] = _ENV.get_template("tricept_model.h.j2").render(
        filename=BINDING_HEADER, header=header, NAME=model.name.upper(), **common)
    for view, body in zip(views, bodies):
        filename = f"{view.name}.c"
        files[filename] = _ENV.get_template("source.c.j2").render(
            filename=filename, header=header, function=view, body=body, **common,
        )
    return files
