"""Shared fixtures: the two models, their generated trees compiled into shared libraries.

Work that several tests need is done once per test session, also when pytest-xdist runs the
session in several worker processes (``./run test`` does): the compiled trees, the harness
builds and the harness cache live in a folder that every worker of the session shares
(:func:`session_folder`), each made under a file lock by the first worker that needs it
(:func:`made_once`); the other workers wait for it and use it. A build that fails is not
recorded, so every test that needs it fails with the build's own message. Within a worker the
derivations and renderings of a model are kept (:func:`functions_of`, :func:`rendered`), and so
is its loaded harness (:func:`harness_of`).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import casadi as ca
import pytest

from tricept.codegen.config import CodegenConfig
from tricept.codegen.generate import generate
from tricept.codegen.table import build_named
from tricept.codegen.tree import write_tree
from tricept.model import Model, load_model
from tricept.native.build import file_lock

ROOT = Path(__file__).resolve().parent.parent
ASYMMETRIC = ROOT / "tests" / "models" / "asymmetric.toml"
WIDE_STROKE = ROOT / "tests" / "models" / "wide_stroke.toml"
ODD_LIMITS = ROOT / "tests" / "models" / "odd_limits.toml"
HOME_ON_LIMITS = ROOT / "tests" / "models" / "home_on_limits.toml"
STRICT_CFLAGS = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror"]


def render_model(model: Model, fma: bool = True) -> dict[str, str]:
    """The generated tree of ``model`` (the default configuration, FMA optional)."""
    return generate(model, CodegenConfig(fma=fma)).files


def _model_key(model: Model) -> str:
    """Equal models have equal keys (a Model holds dicts, so it is not hashable itself)."""
    return repr(model)


_FUNCTIONS: dict[str, dict] = {}
_RENDERED: dict[tuple[str, bool], dict[str, str]] = {}
_HARNESSES: dict[str, object] = {}


def functions_of(model: Model) -> dict:
    """``build_named(model)``, derived once per worker process: every function of the table, by
    suffix. Only for tests that do not patch a derivation."""
    key = _model_key(model)
    if key not in _FUNCTIONS:
        _FUNCTIONS[key] = build_named(model)
    return _FUNCTIONS[key]


def rendered(model: Model, fma: bool = True) -> dict[str, str]:
    """What :func:`render_model` returns (a fresh dict each call), rendered once per worker
    process from :func:`functions_of`. Only for tests that do not patch a derivation or a pass:
    a test of generation itself (determinism, --check) calls render_model."""
    key = (_model_key(model), fma)
    if key not in _RENDERED:
        _RENDERED[key] = generate(model, CodegenConfig(fma=fma), functions=functions_of(model)).files
    return dict(_RENDERED[key])


def harness_of(model: Model):
    """``tricept.native.harness_lib.load_harness(model)``, loaded once per worker process (the library
    has no mutable globals: tests/native/test_harness_build.py checks that). A test of loading itself
    calls load_harness."""
    from tricept.native.harness_lib import load_harness

    key = _model_key(model)
    if key not in _HARNESSES:
        _HARNESSES[key] = load_harness(model)
    return _HARNESSES[key]


def session_folder(tmp_path_factory) -> Path:
    """A folder of this test session that all its pytest-xdist workers share (their own base
    temporary folders are subfolders of the session's), removed with the session's."""
    base = tmp_path_factory.getbasetemp()
    root = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    folder = root / "shared"
    folder.mkdir(exist_ok=True)
    return folder


def made_once(tmp_path_factory, name: str, make: Callable[[Path], Path]) -> Path:
    """``make(folder)``'s result, made once per session in a fresh folder of
    :func:`session_folder` by whichever worker asks first (the others wait on a lock). If make
    fails, nothing is recorded and the next caller makes it again (and fails the same way)."""
    folder = session_folder(tmp_path_factory) / name
    done = folder.with_name(name + ".done")
    with file_lock(folder.with_name(name + ".lock")):
        if not done.exists():
            if folder.exists():
                shutil.rmtree(folder)
            folder.mkdir()
            result = make(folder)
            done.write_text(str(result))
    return Path(done.read_text())


def compile_shared(sources: list[Path], out: Path, extra: list[str] | None = None) -> Path:
    """A shared library of ``sources``, warning-free, one compiler per core (a user's build runs
    in parallel too), then linked."""
    flags = [*(extra or []), *STRICT_CFLAGS, "-O2", "-fPIC"]
    obj_dir = out.parent / f"{out.stem}.objects"
    obj_dir.mkdir(exist_ok=True)
    objects = [obj_dir / f"{s.stem}.o" for s in sources]
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
        procs = list(pool.map(lambda so: subprocess.run([*compiler_command(), *flags, "-c", str(so[0]), "-o", str(so[1])],
                                                        capture_output=True, text=True), zip(sources, objects)))
    for src, proc in zip(sources, procs):
        assert proc.returncode == 0, f"cc {' '.join(flags)} -c {src}\n{proc.stderr}"
        assert proc.stderr == "", f"compiler warnings in {src}:\n{proc.stderr}"
    cmd = ["cc", *flags, "-shared", *map(str, objects), "-lm", "-o", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stderr == "", f"{' '.join(cmd)}\n{proc.stderr}"
    return out


@dataclass
class Compiled:
    model: Model
    tree: Path
    library: Path
    functions: dict  # suffix -> in-process casadi Function

    def external(self, suffix: str) -> ca.Function:
        return ca.external(f"{self.model.name}_{suffix}", str(self.library))


def _compiled(model: Model, tree: Path, lib_dir: Path) -> Compiled:
    lib = compile_shared(sorted(tree.glob("*.c")), lib_dir / f"lib{model.name}.so")
    funcs = build_named(model)
    return Compiled(model, tree, lib, funcs)


def _compiled_once(tmp_path_factory, model: Model, tree: Path, name: str) -> Compiled:
    """:func:`_compiled`, with the library compiled once per session (shared by the workers)."""
    lib = made_once(tmp_path_factory, name,
                    lambda folder: compile_shared(sorted(tree.glob("*.c")), folder / f"lib{model.name}.so"))
    return Compiled(model, tree, lib, functions_of(model))


@pytest.fixture(scope="session", autouse=True)
def isolated_harness_cache(tmp_path_factory):
    """Harness builds of this test session go to a fresh cache (inherited by CLI subprocesses),
    one for all the session's workers (tricept.native.build.ensure_built locks each build)."""
    old = os.environ.get("TRICEPT_CACHE")
    cache = session_folder(tmp_path_factory) / "tricept_cache"
    cache.mkdir(exist_ok=True)
    os.environ["TRICEPT_CACHE"] = str(cache)
    yield
    if old is None:
        del os.environ["TRICEPT_CACHE"]
    else:
        os.environ["TRICEPT_CACHE"] = old


OBJECT_CACHE = ROOT / "tests" / "tools" / "objcache.sh"


_OWN_OBJECT_CACHE: list[Path] = []


def pytest_configure(config):
    """Every C compile of the session goes through one content-addressed object cache
    (tests/tools/objcache.sh): CMake builds through CMAKE_C_COMPILER_LAUNCHER, which CMake reads
    from the environment, and :func:`compile_shared` through :func:`compiler_command`. The suite
    builds the same generated C in many folders and variants; each distinct translation unit is
    compiled once. Set up here, in the controller before pytest-xdist starts its workers, which
    inherit the environment. TRICEPT_OBJECT_CACHE=DIR keeps a cache across runs (the edit loop);
    TRICEPT_OBJECT_CACHE=0 turns it off; a launcher the user set is kept."""
    if os.environ.get("PYTEST_XDIST_WORKER") or os.environ.get("TRICEPT_OBJECT_CACHE") == "0":
        return
    if not os.environ.get("TRICEPT_OBJECT_CACHE"):
        folder = Path(tempfile.mkdtemp(prefix="tricept-objects-"))
        _OWN_OBJECT_CACHE.append(folder)
        os.environ["TRICEPT_OBJECT_CACHE"] = str(folder)
    folder = Path(os.environ["TRICEPT_OBJECT_CACHE"])
    folder.mkdir(parents=True, exist_ok=True)
    # A copy outside the checkout: builds record their launcher, and an installed wheel's builds
    # must not name the checkout (tests/app/test_wheel.py).
    launcher = folder / OBJECT_CACHE.name
    shutil.copy2(OBJECT_CACHE, launcher)
    (folder / "log").unlink(missing_ok=True)  # this run's hits and misses only
    os.environ.setdefault("CMAKE_C_COMPILER_LAUNCHER", str(launcher))


def pytest_terminal_summary(terminalreporter):
    """How much the object cache saved (its log, one line per compile)."""
    cache = os.environ.get("TRICEPT_OBJECT_CACHE")
    log = Path(cache) / "log" if cache and cache != "0" else None
    if log and log.exists():
        lines = log.read_text().split()
        terminalreporter.write_line(f"object cache: {lines.count('hit')} of {len(lines)} compiles were hits")


def pytest_unconfigure(config):
    for folder in _OWN_OBJECT_CACHE:
        shutil.rmtree(folder, ignore_errors=True)


def compiler_command() -> list[str]:
    """``cc``, through the session's object cache when it is on (:func:`pytest_configure`)."""
    cache = os.environ.get("TRICEPT_OBJECT_CACHE")
    return [str(OBJECT_CACHE), "cc"] if cache and cache != "0" else ["cc"]


@pytest.fixture(scope="session")
def shipped_model() -> Model:
    return load_model()


@pytest.fixture(scope="session")
def asymmetric_model() -> Model:
    return load_model(ASYMMETRIC)


@pytest.fixture(scope="session", params=["shipped", "asymmetric"])
def model(request, shipped_model, asymmetric_model) -> Model:
    return shipped_model if request.param == "shipped" else asymmetric_model


@pytest.fixture(scope="session")
def compiled_shipped(shipped_model, tmp_path_factory) -> Compiled:
    """The committed generated_c/, compiled as a user would."""
    return _compiled_once(tmp_path_factory, shipped_model, ROOT / "generated_c", "lib_shipped")


@pytest.fixture(scope="session")
def compiled_asymmetric(asymmetric_model, tmp_path_factory) -> Compiled:
    tree = made_once(tmp_path_factory, "gen_asym",
                     lambda folder: write_tree(rendered(asymmetric_model), folder / "out") or folder / "out")
    return _compiled_once(tmp_path_factory, asymmetric_model, tree, "lib_asym")


@pytest.fixture(scope="session", params=["shipped", "asymmetric"])
def compiled(request, compiled_shipped, compiled_asymmetric) -> Compiled:
    return compiled_shipped if request.param == "shipped" else compiled_asymmetric


@pytest.fixture(scope="session")
def harness_build(tmp_path_factory):
    """``harness_build(compiled, **options)``: the CMake build of the harness for a compiled
    tree with ``tricept.native.build.build_harness``'s options, built once per session and shared by
    the tests that only read it (ctest, valgrind, nm, cmake --install).

    The default build (Release, double, everything) is the one that ``ensure_built`` makes of
    the same files with the same options: it is made in the session's harness cache, where the
    CLI runs of the tests find it (and it finds theirs)."""
    from tricept.codegen.generate import GeneratedCode
    from tricept.native.build import build_harness, ensure_built

    builds: dict = {}

    defaults = {"sanitize": False, "build_type": "Release", "real": "double", "core_only": False}

    def get(compiled: Compiled, **options) -> Path:
        options = {**defaults, **options}
        key = (str(compiled.tree), tuple(sorted(options.items())))
        if key not in builds:
            if options == defaults:
                files = {p.name: p.read_bytes().decode("utf-8") for p in sorted(compiled.tree.iterdir())
                         if p.is_file()}
                builds[key] = ensure_built(GeneratedCode(compiled.model, CodegenConfig(), files, {}), full=True)
            else:
                name = "harness-" + hashlib.sha256(repr(key).encode()).hexdigest()[:16]
                builds[key] = made_once(tmp_path_factory, name, lambda folder: build_harness(
                    compiled.model, compiled.tree, folder, **options))
        return builds[key]
    return get


# Test modules in order of how long they take (the longest first; summed durations of a run,
# measured with --durations=0), so that pytest-xdist's
# --dist loadfile (./run test), which hands whole modules to its workers in collection order,
# starts the long ones early and ends with short ones on both workers. Modules not named here
# follow in their usual order; without xdist the order only moves these modules to the front.
# The wheel's module first all the same: its fresh venv's install waits on the disk as much as on
# the CPU, so it starts while the other worker compiles.
LONGEST_FIRST = ["test_wheel.py", "test_fuzz.py", "test_demo_models.py", "test_c_package.py",
                 "test_memory_safety.py", "test_harness_build.py", "test_snippets.py", "test_trig.py",
                 "test_casadi_range.py", "test_api_commands.py", "test_demo_models_whole.py", "test_codegen.py",
                 "test_fma.py", "test_cache.py", "test_float.py", "test_mcu.py", "test_dynamics.py", "test_dk.py",
                 "test_bad_inputs.py", "test_determinism.py", "test_excite.py", "test_reliability.py",
                 "test_calibration.py", "test_demo.py", "test_cli.py", "test_identification_e2e.py",
                 "test_calibrate_e2e.py", "test_calibrate_inputs.py", "test_calibration_model.py"]


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: the rest keep their order


def push_forces(columns: dict, scenario) -> tuple[float, float]:
    """(measured, expected) final normal force of a push task against its one plane: the
    springs in series, ``K k_e d / (K + k_e)`` (``K`` the impedance stiffness along the normal,
    ``d`` how far the target lies behind the surface). ``columns`` are a simulation CSV's."""
    import numpy as np

    (plane,) = scenario.planes
    normal = np.array(plane.normal)
    force = -np.array([columns["fx"][-1], columns["fy"][-1], columns["fz"][-1]]) @ normal
    k = float(normal @ np.diag(scenario.impedance["stiffness"]) @ normal)
    depth = float(np.dot(np.array(plane.point) - np.array(scenario.target_position), normal))
    return float(force), k * plane.stiffness * depth / (k + plane.stiffness)
