"""The package is layered, and its folders say how: model (the model file, validation, exact
numbers, pose numerics, sampling, stability; with errors and version) < derive < codegen < io
(CSV, provenance, scenarios, trajectories, the demo's task placement) < native (the harness's build,
binding and runs) < analysis and mujoco (the MJCF export) < ident and bench < the application (cli,
demo, api). No module imports from a layer above its own, ident and bench do not import each other,
nor do analysis and mujoco, no import cycle exists (imports inside functions included), and loading
input files derives nothing."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT

# Package folder -> import prefix, as pyproject.toml's package-dir installs them.
PACKAGE_DIRS = {"tricept": "tricept", "derive": "tricept.derive", "codegen": "tricept.codegen"}
# Each layer's packages, lowest first; modules directly in tricept/ are the application, except
# these few that everything may use.
LAYERS = {"model": 0, "derive": 1, "codegen": 2, "io": 3, "native": 4, "analysis": 5, "mujoco": 5, "ident": 6,
          "bench": 6, "application": 7}
FOUNDATION = {"tricept", "tricept.version", "tricept.errors"}
# What the model layer may import from outside the package: the standard library and numpy.
BASE_THIRD_PARTY = {"numpy"}
HEAVY = {"casadi", "sympy", "jinja2", "matplotlib"}


def layer(module: str) -> str:
    """The layer of a module of the package: its subpackage's name, or "application"."""
    if module in FOUNDATION:
        return "model"
    parts = module.split(".")
    return parts[1] if len(parts) >= 2 and parts[1] in LAYERS else "application"


def modules() -> dict[str, Path]:
    out = {}
    for folder, prefix in PACKAGE_DIRS.items():
        root = ROOT / folder
        for path in sorted(root.rglob("*.py")):
            rel = path.relative_to(root).with_suffix("").parts
            if folder == "tricept" and rel[0] in ("derive", "codegen", "harness"):
                continue  # installed from the top-level folders
            if rel[-1] == "__init__":
                rel = rel[:-1]
            out[".".join((prefix, *rel))] = path
    return out


def _packages(known: set[str]) -> set[str]:
    return {name for name in known if any(other.startswith(name + ".") for other in known)} | {
        "tricept", "tricept.derive", "tricept.codegen"}


def imports_of(name: str, source: str, known: set[str]) -> set[str]:
    """Every module of the package that ``source`` (the module ``name``) imports, anywhere in its
    body (functions included), and every other top-level module it imports."""
    package = name if name in _packages(known) else name.rsplit(".", 1)[0]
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
    """``importer -> imported`` for every import of a higher layer (or of the other package of the
    same rank), and every heavy third-party import of the model layer."""
    known = set(mods)
    bad = []
    for name, source in mods.items():
        for imported in sorted(imports_of(name, source, known)):
            top = imported.split(".")[0]
            mine, theirs = layer(name), layer(imported)
            if top == "tricept":
                if LAYERS[theirs] > LAYERS[mine] or (LAYERS[theirs] == LAYERS[mine] and theirs != mine):
                    bad.append(f"{name} ({mine}) -> {imported} ({theirs})")
            elif mine == "model" and (top in HEAVY or (top not in sys.stdlib_module_names
                                                        and top not in BASE_THIRD_PARTY)):
                bad.append(f"{name} (model) -> {imported} (third party)")
    return bad


def import_cycles(mods: dict[str, str]) -> list[list[str]]:
    """The package's import cycles (strongly connected components of more than one module, or a
    module importing itself), each sorted; imports inside functions count."""
    known = set(mods)
    graph = {n: sorted(i for i in imports_of(n, s, known) if i in known) for n, s in mods.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    cycles = []

    def visit(v: str) -> None:  # Tarjan's algorithm
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph[v]:
                cycles.append(sorted(comp))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10 * len(graph) + 100))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(cycles)


def test_no_module_imports_from_a_higher_layer():
    mods = {name: path.read_text() for name, path in modules().items()}
    assert {"tricept.model", "tricept.model.loader", "tricept.derive.kinematics", "tricept.codegen.table",
            "tricept.io.scenario", "tricept.native.build", "tricept.analysis.workspace", "tricept.ident.identify",
            "tricept.bench.host", "tricept.cli"} <= set(mods)
    assert upward_imports(mods) == []


def test_no_import_cycle():
    assert import_cycles({name: path.read_text() for name, path in modules().items()}) == []


def test_only_the_application_stays_in_the_top_folder():
    top = sorted(p.stem for p in (ROOT / "tricept").glob("*.py"))
    assert top == ["__init__", "api", "cli", "demo", "errors", "measured", "version"]


def test_the_walker_catches_an_upward_import_and_a_cycle():
    """The checks above can fail: a model module importing the derivations, even inside a
    function, a derivation importing codegen, the model layer importing CasADi, ident importing
    bench and a cycle through a function-level import are caught."""
    mods = {
        "tricept.model.loader": "def f():\n    from tricept.derive import kinematics\n",
        "tricept.derive.kinematics": "from ..codegen import table\n",
        "tricept.codegen.table": "import tricept.cli\n",
        "tricept.model.pose": "import casadi as ca\n",
        "tricept.ident.excite": "from tricept.bench import host\n",
        "tricept.bench.host": "from tricept.io import scenario\n",
        "tricept.io.scenario": "def g():\n    from tricept.io import csvio\n",
        "tricept.io.csvio": "from tricept.io.scenario import x\n",
        "tricept.cli": "from tricept.codegen.table import x\nfrom tricept import model\n",
    }
    assert upward_imports(mods) == [
        "tricept.model.loader (model) -> tricept.derive.kinematics (derive)",
        "tricept.derive.kinematics (derive) -> tricept.codegen.table (codegen)",
        "tricept.codegen.table (codegen) -> tricept.cli (application)",
        "tricept.model.pose (model) -> casadi (third party)",
        "tricept.ident.excite (ident) -> tricept.bench.host (bench)",
    ]
    assert import_cycles(mods) == [["tricept.cli", "tricept.codegen.table"], ["tricept.io.csvio", "tricept.io.scenario"]]


LOADERS = """
import sys
from pathlib import Path
from tricept.model import load_model
from tricept.io.scenario import load_scenario
from tricept.io.trajectory import HEADER, demo_motion, joint_trajectory, load_trajectory
from tricept.io.csvio import write_csv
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


def test_architecture_names_every_subpackage_and_holds_the_recipes():
    text = (ROOT / "ARCHITECTURE.md").read_text(encoding="utf-8")
    packages = sorted(p.parent.name for p in (ROOT / "tricept").glob("*/__init__.py"))
    assert set(packages) >= {"model", "io", "native", "analysis", "ident", "bench"}
    missing = [p for p in packages if f"tricept/{p}/" not in text and p not in ("models", "scenarios")]
    assert not missing, f"ARCHITECTURE.md does not name {missing}"
    for recipe in ("Add a generated function", "Add a model-file key", "Add a CLI command",
                   "Add a harness API function"):
        assert recipe in text, recipe
    # The tests mirror the layers.
    assert {p for p in packages if p not in ("models", "scenarios")} <= {p.name for p in (ROOT / "tests").iterdir()}
