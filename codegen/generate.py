"""The one way from a model to its generated C: :func:`generate`.

The command line, the demo, the benchmark and the Python API all call it. It builds the
table's functions (each one a derivation of ``tricept.derive``) and renders them; nothing is
written to disk here (``tricept.codegen.tree.write_tree`` does that).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import casadi as ca

from tricept.codegen.config import CodegenConfig
from tricept.codegen.emit import InertialParameters, header_name, render
from tricept.codegen.table import FunctionSpec, build_function, function_specs
from tricept.derive import parameters as params
from tricept.derive import regressor
from tricept.model import Model


@dataclass(frozen=True)
class GeneratedCode:
    """The rendered C tree of one model: ``files`` maps file names to text, the header first."""

    model: Model
    config: CodegenConfig
    files: dict[str, str]
    functions: dict[str, ca.Function] = field(repr=False)  # suffix -> the SX Function rendered

    @property
    def header(self) -> str:
        return header_name(self.model)

    def content_hash(self) -> str:
        """SHA-256 of every file's name and bytes: what a build of this code depends on."""
        h = hashlib.sha256()
        for name in sorted(self.files):
            h.update(name.encode() + b"\0" + self.files[name].encode() + b"\0")
        return h.hexdigest()


def generate(model: Model, config: CodegenConfig | None = None,
             functions: dict[str, ca.Function] | None = None) -> GeneratedCode:
    """Derive the functions of ``config.groups`` for ``model`` and render their C.

    ``functions`` may hold Functions already built for this model (by suffix): they are used
    as they are instead of being derived again.
    """
    config = config or CodegenConfig()
    known = dict(functions or {})
    built: list[tuple[FunctionSpec, ca.Function]] = []
    for spec in function_specs(tuple(config.groups), model):
        if spec.suffix not in known:
            known[spec.suffix] = build_function(model, spec)
        built.append((spec, known[spec.suffix]))
    files = render(model, built, config, inertial_parameters(model) if "dynamics" in config.groups else None)
    return GeneratedCode(model, config, files, {s.suffix: f for s, f in built})


def inertial_parameters(model: Model) -> InertialParameters:
    """The model's standard and base parameters, for the header."""
    base = regressor.base_parameters(model)
    return InertialParameters(params.standard_names(model), tuple(float(v) for v in params.standard_values(model)),
                              base.names, tuple(float(v) for v in base.values), base.definitions)
