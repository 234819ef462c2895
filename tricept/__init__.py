"""Tricept-class hybrid robots: symbolic kinematics and dynamics exported as C.

The Python API (docs/python.md)::

    import tricept
    robot = tricept.load_model("my_robot.toml")   # validated; every problem of the file reported
    B = robot.function("mass_matrix")              # casadi.Function of the spec's table
    code = robot.generate(tricept.CodegenConfig(scalar="float"))

The names below are imported on first use, so ``import tricept`` stays light and the layers
below the API (model, derive, codegen) never import the API.
"""

from tricept.version import __version__

_EXPORTS = {
    "load_model": "tricept.api",
    "Robot": "tricept.api",
    "Model": "tricept.model",
    "CodegenConfig": "tricept.codegen.config",
    "GeneratedCode": "tricept.codegen.generate",
    "generate": "tricept.codegen.generate",
    "write_tree": "tricept.codegen.tree",
    "load_scenario": "tricept.io.scenario",
    "Table": "tricept.io.table",
    "workspace": "tricept.api",
    "dk_map": "tricept.api",
    "exact_study": "tricept.api",
    "plot": "tricept.api",
    "excite": "tricept.api",
    "identify": "tricept.api",
    "calibrate": "tricept.api",
    "benchmark": "tricept.api",
    "equation_docs": "tricept.api",
    "run_demo": "tricept.api",
    "TriceptError": "tricept.errors",
    "InputError": "tricept.errors",
    "ModelError": "tricept.errors",
    "RunError": "tricept.errors",
    "UnknownFunctionError": "tricept.errors",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str):
    if name in _EXPORTS:
        import importlib

        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'tricept' has no attribute '{name}'")


def __dir__() -> list[str]:
    return sorted(__all__)
