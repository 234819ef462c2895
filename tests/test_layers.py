"""The package is layered: base (model, validation, exact numbers, errors, sampling, numeric pose) < derive <
codegen < application. No module imports from a layer above its own, and loading input
files derives nothing."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT

# Package folder -> import prefix, as pyproject.toml's package-dir installs them.
PACKAGE_DIRS = {"tricept": "tricept", "derive": "tricept.derive", "codegen": "tricept.codegen"}
BASE = {"tricept", "tricept.version", "tricept.errors", "tricept.validate", "tricept.exact", "tricept.model", "tricept.pose",
        "tricept.sampling", "tricept.stability"}
RANKS = {"base": 0, "derive": 1, "codegen": 2, "application": 3}
# What the base layer may import from outside the package: the standard library and numpy.
BASE_THIRD_PARTY = {"numpy"}
HEAVY = {"casadi", "sympy", "jinja2", "matplotlib"}


def layer(module: str) -> str:
    if module in BASE:
        return "base"
    if module == "tricept.derive" or module.startswith("tricept.derive."):
        return "derive"
    if module == "tricept.codegen" or module.startswith("tricept.codegen."):
        return "codegen"
    return "application"


def modules() -> dict[str, Path]:
    out = {}
    for folder, prefix in PACKAGE_DIRS.items():
        for path in sorted((ROOT / folder).glob("*.py")):
            out[prefix if path.stem == "__init__" else f"{prefix}.{path.stem}"] = path
    return out


def imports_of(name: str, source: str, known: set[str]) -> set[str]:
    """Every module that ``source`` (the module ``name``) imports, anywhere in its body."""
    package = name if name in ("tricept", "tricept.derive", "tricept.codegen") else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1] + ([node.module] if node.module else []))
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                found.add(sub if sub in known else base)
    return found


def upward_imports(mods: dict[str, str]) -> list[str]:
    """``importer -> imported`` for every import of a higher layer, and every heavy third-party
    import of the base layer."""
    known = set(mods)
    bad = []
    for name, source in mods.items():
        for imported in sorted(imports_of(name, source, known)):
            top = imported.split(".")[0]
            if top == "tricept":
                if RANKS[layer(imported)] > RANKS[layer(name)]:
                    bad.append(f"{name} ({layer(name)}) -> {imported} ({layer(imported)})")
            elif layer(name) == "base" and (top in HEAVY or (top not in sys.stdlib_module_names
                                                               and top not in BASE_THIRD_PARTY)):
                bad.append(f"{name} (base) -> {imported} (third party)")
    return bad


def test_no_module_imports_from_a_higher_layer():
    mods = {name: path.read_text() for name, path in modules().items()}
    assert {"tricept.model", "tricept.derive.kinematics", "tricept.codegen.table", "tricept.cli"} <= set(mods)
    assert upward_imports(mods) == []


def test_the_walker_catches_an_upward_import():
    """The check above can fail: a base module importing the derivations, even inside a
    function, a derivation importing codegen, and the base layer importing CasADi are caught."""
    mods = {
        "tricept.model": "def f():\n    from tricept.derive import kinematics\n",
        "tricept.derive.kinematics": "from ..codegen import table\n",
        "tricept.codegen.table": "import tricept.cli\n",
        "tricept.pose": "import casadi as ca\n",
        "tricept.cli": "from tricept.codegen.table import x\nfrom tricept import model\n",
    }
    assert upward_imports(mods) == [
        "tricept.model (base) -> tricept.derive.kinematics (derive)",
        "tricept.derive.kinematics (derive) -> tricept.codegen.table (codegen)",
        "tricept.codegen.table (codegen) -> tricept.cli (application)",
        "tricept.pose (base) -> casadi (third party)",
    ]


LOADERS = """
import sys
from pathlib import Path
from tricept.model import load_model
from tricept.scenario import load_scenario
from tricept.trajectory import HEADER, demo_motion, joint_trajectory, load_trajectory
from tricept.csvio import write_csv
model = load_model(sys.argv[1])
load_scenario(sys.argv[2], model)
t, x, xdot = demo_motion(model, 0.05, 1e-3)
path = Path(sys.argv[3])
write_csv(path, HEADER, joint_trajectory(model, t, x, xdot))
load_trajectory(path, model)
heavy = sorted(m for m in sys.modules if m.split(".")[0] in ("casadi", "sympy", "jinja2")
               or m.startswith(("tricept.derive", "tricept.codegen")))
print(",".join(heavy))
"""


@pytest.mark.parametrize("scenario", ["push", "free"])
def test_loading_models_scenarios_and_trajectories_derives_nothing(tmp_path, scenario):
    """In a fresh interpreter, reading a model, a scenario and a trajectory (and making the demo
    trajectory) never imports CasADi, sympy or the symbolic layers."""
    proc = subprocess.run([sys.executable, "-c", LOADERS, str(ROOT / "tricept/models/tricept.toml"), scenario,
                           str(tmp_path / "traj.csv")], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "", f"loaders imported: {proc.stdout.strip()}"


def test_import_tricept_is_light_and_exposes_the_api():
    code = ("import sys, tricept; assert 'casadi' not in sys.modules, 'import tricept loaded casadi'; "
            "print(sorted(n for n in dir(tricept) if not n.startswith('_')))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    names = set(ast.literal_eval(proc.stdout.strip()))
    assert {"load_model", "Robot", "CodegenConfig", "generate", "TriceptError", "InputError"} <= names
