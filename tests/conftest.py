"""Shared fixtures: the two models, their generated trees compiled into shared libraries."""

from __future__ import annotations

import os
import subprocess
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import pytest

from tricept.codegen.table import build_named
from tricept.codegen.tree import write_tree
from tricept.codegen.config import CodegenConfig
from tricept.codegen.generate import generate
from tricept.model import Model, load_model

ROOT = Path(__file__).resolve().parent.parent
ASYMMETRIC = ROOT / "tests" / "models" / "asymmetric.toml"
WIDE_STROKE = ROOT / "tests" / "models" / "wide_stroke.toml"
ODD_LIMITS = ROOT / "tests" / "models" / "odd_limits.toml"
STRICT_CFLAGS = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror"]


def render_model(model: Model, fma: bool = True) -> dict[str, str]:
    """The generated tree of ``model`` (the default configuration, FMA optional)."""
    return generate(model, CodegenConfig(fma=fma)).files


def compile_shared(sources: list[Path], out: Path, extra: list[str] | None = None) -> Path:
    """A shared library of ``sources``, warning-free, one compiler per core (a user's build runs
    in parallel too), then linked."""
    flags = [*(extra or []), *STRICT_CFLAGS, "-O2", "-fPIC"]
    obj_dir = out.parent / f"{out.stem}.objects"
    obj_dir.mkdir(exist_ok=True)
    objects = [obj_dir / f"{s.stem}.o" for s in sources]
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
        procs = list(pool.map(lambda so: subprocess.run(["cc", *flags, "-c", str(so[0]), "-o", str(so[1])],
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


@pytest.fixture(scope="session", autouse=True)
def isolated_harness_cache(tmp_path_factory):
    """Harness builds of this test session go to a fresh cache (inherited by CLI subprocesses)."""
    old = os.environ.get("TRICEPT_CACHE")
    os.environ["TRICEPT_CACHE"] = str(tmp_path_factory.mktemp("tricept_cache"))
    yield
    if old is None:
        del os.environ["TRICEPT_CACHE"]
    else:
        os.environ["TRICEPT_CACHE"] = old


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
    return _compiled(shipped_model, ROOT / "generated_c", tmp_path_factory.mktemp("lib_shipped"))


@pytest.fixture(scope="session")
def compiled_asymmetric(asymmetric_model, tmp_path_factory) -> Compiled:
    tree = tmp_path_factory.mktemp("gen_asym") / "out"
    write_tree(render_model(asymmetric_model), tree)
    return _compiled(asymmetric_model, tree, tmp_path_factory.mktemp("lib_asym"))


@pytest.fixture(scope="session", params=["shipped", "asymmetric"])
def compiled(request, compiled_shipped, compiled_asymmetric) -> Compiled:
    return compiled_shipped if request.param == "shipped" else compiled_asymmetric


@pytest.fixture(scope="session")
def harness_build(tmp_path_factory):
    """``harness_build(compiled, **options)``: the CMake build of the harness for a compiled
    tree with ``tricept.build.build_harness``'s options, built once per session and shared by
    the tests that only read it (ctest, valgrind, nm, cmake --install)."""
    from tricept.build import build_harness

    builds: dict = {}

    defaults = {"sanitize": False, "build_type": "Release", "real": "double", "core_only": False}

    def get(compiled: Compiled, **options) -> Path:
        options = {**defaults, **options}
        key = (str(compiled.tree), tuple(sorted(options.items())))
        if key not in builds:
            builds[key] = build_harness(compiled.model, compiled.tree, tmp_path_factory.mktemp("harness"), **options)
        return builds[key]
    return get
