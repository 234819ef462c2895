"""The C package: one switch makes everything single precision, `cmake --install` gives what a
consumer needs (headers, static libraries, a CMake package and a pkg-config file), and the
example consumer in examples/consumer builds against an installed prefix and runs."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from tricept.native.build import build_harness, run_ctest

ROOT = Path(__file__).resolve().parents[2]
CONSUMER = ROOT / "examples" / "consumer"


def _run(cmd, **kw) -> str:
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    assert proc.returncode == 0, f"{' '.join(map(str, cmd))}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc.stdout + proc.stderr


def test_float_build_is_warning_free_and_its_ctest_passes(compiled, tmp_path):
    """TRICEPT_REAL=float compiles the generated code, the core, the simulation, the apps and
    the C tests with -Wdouble-promotion -Wfloat-conversion -Werror (any double that slips in
    fails the build), and the C tests pass with their float tolerances."""
    build = build_harness(compiled.model, compiled.tree, tmp_path, real="float")
    cache = (build / "CMakeCache.txt").read_text()
    assert "TRICEPT_REAL:STRING=float" in cache and "TRICEPT_WERROR:BOOL=ON" in cache
    out = run_ctest(build, verbose=True)
    assert "100% tests passed" in out, out
    assert "float): all checks passed" in out, out


def _install(compiled, harness_build, tmp_path, real: str, core_only: bool) -> Path:
    build = harness_build(compiled, real=real, core_only=core_only)
    prefix = tmp_path / f"prefix-{real}"
    _run(["cmake", "--install", build, "--prefix", prefix])
    return prefix


@pytest.mark.parametrize("real,core_only", [("double", False), ("float", True)], ids=["double", "float-core-only"])
def test_installed_package_serves_cmake_and_pkg_config_consumers(compiled, harness_build, tmp_path, real, core_only):
    prefix = _install(compiled, harness_build, tmp_path, real, core_only)
    name = compiled.model.name
    headers = {p.name for p in (prefix / "include" / "tricept").iterdir()}
    assert {"th_status.h", "th_cldk.h", "th_path.h", "th_ctrl.h", f"{name}.h", "tricept-model.h"} <= headers
    assert ("th_sim.h" in headers) is (not core_only)
    libs = {p.name for p in (prefix / "lib").glob("*.a")}
    assert {"libtricept_core.a", "libtricept_generated.a"} <= libs
    assert ("libtricept_sim.a" in libs) is (not core_only)

    # CMake: find_package(tricept CONFIG) from the prefix, nothing else on the include path.
    build = tmp_path / "consumer"
    configure = _run(["cmake", "-S", CONSUMER, "-B", build, f"-DCMAKE_PREFIX_PATH={prefix}",
                      "-DCMAKE_C_FLAGS=-Wdouble-promotion -Wfloat-conversion"])
    assert f"model {name}, {real}" in configure, configure
    _run(["cmake", "--build", build])
    out = _run([build / "consumer"])
    assert out.startswith(f"model {name}, {real}: tau ="), out

    # pkg-config, from a copy of the prefix elsewhere: the .pc file is relocatable.
    if shutil.which("pkg-config") is None:
        pytest.skip("pkg-config not installed (apt-get install pkg-config): the CMake consumer passed")
    moved = tmp_path / "moved"
    shutil.copytree(prefix, moved)
    env = dict(os.environ, PKG_CONFIG_PATH=str(moved / "lib" / "pkgconfig"))
    flags = _run(["pkg-config", "--cflags", "--libs", "tricept"], env=env).split()
    assert f"-Dcasadi_real={real}" in flags
    exe = tmp_path / "consumer_pc"
    _run(["cc", "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", CONSUMER / "main.c", *flags, "-o", exe])
    assert _run([exe]).startswith(f"model {name}, {real}: tau =")
