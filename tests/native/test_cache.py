"""The harness build cache is keyed on content: the rendered generated files, the harness
sources, the compiler and the flags. A changed derivation rebuilds; nothing else does."""

from __future__ import annotations

import ctypes
import shutil

import numpy as np
import pytest

from tricept.codegen.generate import generate
from tricept.derive import kinematics
from tricept.model import load_model, pose
from tricept.native import build
from tricept.native.harness_lib import load_harness


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("TRICEPT_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _ensure(generated) -> tuple[object, list[str]]:
    said: list[str] = []
    path = build.ensure_built(generated, said.append)
    return path, said


def _leg_lengths(lib, x_p) -> np.ndarray:
    arg_x = (ctypes.c_double * 3)(*x_p)
    out = (ctypes.c_double * 3)()
    arg = (ctypes.POINTER(ctypes.c_double) * 1)(arg_x)
    res = (ctypes.POINTER(ctypes.c_double) * 1)(out)
    w = (ctypes.c_double * 4096)()
    iw = (ctypes.c_longlong * 64)()
    assert lib.tricept_ik(arg, res, iw, w, 0) == 0
    return np.array(out[:])


def test_a_changed_derivation_rebuilds_and_an_unchanged_one_does_not(cache, monkeypatch):
    model = load_model()
    code = generate(model)
    first, said = _ensure(code)
    assert said and "building the harness" in said[0]
    again, said = _ensure(generate(model))
    assert again == first and said == []  # same content: served from the cache

    # A derivation that changes: every leg 1 mm longer. Same model file, same hash, same
    # version; only the generated code differs, and that alone must rebuild.
    original = kinematics.leg_lengths
    monkeypatch.setattr(kinematics, "leg_lengths", lambda m, x_p: original(m, x_p) + 1e-3)
    changed = generate(model)
    assert changed.model.sha256 == code.model.sha256 and changed.content_hash() != code.content_hash()
    rebuilt, said = _ensure(changed)
    assert rebuilt != first and said and "building the harness" in said[0]
    x_p = np.array(model.home[:3])
    old = _leg_lengths(ctypes.CDLL(str(first / "libtricept_harness.so")), x_p)
    new = _leg_lengths(ctypes.CDLL(str(rebuilt / "libtricept_harness.so")), x_p)
    assert np.allclose(new - old, 1e-3, atol=1e-12)
    assert (first / "libtricept_harness.so").exists()  # the other build is kept, not overwritten


def test_compiler_flags_are_part_of_the_key(cache, monkeypatch):
    code = generate(load_model())
    key = build.build_key(code)
    monkeypatch.setenv("CFLAGS", "-O1")
    assert build.build_key(code) != key
    monkeypatch.delenv("CFLAGS")
    assert build.build_key(code) == key
    assert build.build_key(code, build_type="Debug") != key


@pytest.fixture
def seeded(tmp_path, monkeypatch):
    """A fresh cache (as ``cache``) that already holds a complete build of the shipped model's
    code: a copy of the session cache's entry (built once for the session's other tests), so
    that a test that throws the build away does not first have to make it."""
    from tricept.native.build import file_lock

    code = generate(load_model())
    root = build.ensure_built(code).parent.parent  # in the session's cache
    with file_lock(root.with_name(root.name + ".lock")):
        shutil.copytree(root, tmp_path / "cache" / root.name, symlinks=True)
    monkeypatch.setenv("TRICEPT_CACHE", str(tmp_path / "cache"))
    return code


def test_an_interrupted_build_is_redone(seeded):
    code = seeded
    path, _ = _ensure(code)
    (path.parent.parent / "complete").unlink()  # as if the process had died mid-build
    (path / "libtricept_harness.so").unlink()
    again, said = _ensure(code)
    assert again == path and said and (again / "libtricept_harness.so").exists()
    harness = load_harness(code)
    assert harness.model.name == "tricept"


# --------------------------------------------------------------------------- warm commands
# A command that starts from a model file finds its build by build.source_key, without deriving.


def _no_derivation(monkeypatch) -> None:
    """Make every way into the derivation raise: generating, building a table function."""
    import tricept.codegen.generate as gen
    import tricept.codegen.table as table

    def refuse(*args, **kwargs):
        raise AssertionError("derived on a warm cache")

    monkeypatch.setattr(gen, "generate", refuse)
    monkeypatch.setattr(table, "build_function", refuse)


@pytest.fixture
def warm(seeded):
    """A fresh cache holding the shipped model's build and its index entry (one cold
    ensure_built_for_model, which derives once and reuses the seeded build)."""
    model = load_model()
    build.ensure_built_for_model(model)
    return model


def test_an_unchanged_model_is_served_without_deriving(warm, monkeypatch, capsys):
    from tricept.cli import main
    from tricept.native.dk import solve

    first = build.ensure_built_for_model(warm)
    _no_derivation(monkeypatch)
    assert build.ensure_built_for_model(load_model()) == first
    harness = load_harness(load_model())
    q_p = pose.leg_lengths(warm.geometry, warm.home[:3])
    assert solve(harness, q_p).within_limits
    assert main(["dk", ",".join(f"{v:.12g}" for v in q_p)]) == 0
    assert "within the limits" in capsys.readouterr().out
    # The library's own compiled functions stand in for the derived ones.
    jac = np.array(harness.functions["jac_e"](np.array(warm.home)))
    assert jac.shape == (6, 6) and np.all(np.isfinite(jac))
    assert "jac_e" in set(harness.functions) and len(harness.functions) > 10


def test_the_key_changes_with_the_model_the_sources_casadi_and_the_flags(warm, tmp_path, monkeypatch):
    import dataclasses

    key = build.source_key(warm)
    assert build.source_key(load_model()) == key  # the same file parses to the same key
    moved = dataclasses.replace(warm, gravity=(0.0, 0.0, -9.80))
    assert build.source_key(moved) != key
    assert build.cached_build(moved) is None

    # A changed source file of the derivations, the emitter or the harness.
    for package, folder in build.generator_source_dirs().items():
        copy = tmp_path / package
        shutil.copytree(folder, copy, ignore=shutil.ignore_patterns("__pycache__"))
        dirs = {**build.generator_source_dirs(), package: copy}
        monkeypatch.setattr(build, "generator_source_dirs", lambda dirs=dirs: dirs)
        assert build.source_key(warm) == key  # an identical copy: same content, same key
        victim = sorted(copy.glob("*.py"))[-1]
        victim.write_text(victim.read_text() + "\n# changed\n")
        assert build.source_key(warm) != key
        assert build.cached_build(warm) is None
        monkeypatch.undo()
        monkeypatch.setenv("TRICEPT_CACHE", str(tmp_path / "cache"))
    copy = tmp_path / "harness"
    shutil.copytree(build.harness_dir(), copy)
    monkeypatch.setattr(build, "harness_dir", lambda: copy)
    assert build.source_key(warm) == key
    (copy / "src" / "status.c").write_text((copy / "src" / "status.c").read_text() + "\n/* changed */\n")
    assert build.source_key(warm) != key
    monkeypatch.undo()
    monkeypatch.setenv("TRICEPT_CACHE", str(tmp_path / "cache"))

    monkeypatch.setattr(build, "casadi_version", lambda: "0.0.0")
    assert build.source_key(warm) != key
    monkeypatch.setattr(build, "__version__", "0.0.0")
    assert build.source_key(warm) != key


def test_flags_miss_and_the_miss_derives(warm, monkeypatch):
    assert build.cached_build(warm) is not None
    monkeypatch.setenv("CFLAGS", "-O1")
    assert build.cached_build(warm) is None
    _no_derivation(monkeypatch)
    with pytest.raises(AssertionError, match="derived on a warm cache"):
        build.ensure_built_for_model(warm)  # a miss derives (here: refused)
    monkeypatch.delenv("CFLAGS")
    assert build.cached_build(warm) is not None
    assert build.source_key(warm, build_type="Debug") != build.source_key(warm)


def test_a_build_whose_tree_changed_is_stale(warm):
    path = build.cached_build(warm)
    root = path.parent.parent
    assert (root / build.TREE_HASH_FILE).read_text().strip() == build.tree_hash(root / "generated_c")
    header = root / "generated_c" / "tricept.h"
    header.write_text(header.read_text() + "\n/* edited */\n")
    assert build.cached_build(warm) is None  # detected without deriving
    assert build.cached_build(warm, full=True) is None


WARM_DK = """
import sys
from tricept.cli import main
assert main(["dk", sys.argv[1]]) == 0
heavy = sorted(m for m in sys.modules if m.split(".")[0] in ("casadi", "sympy", "jinja2")
               or m.startswith(("tricept.derive", "tricept.codegen")))
print("HEAVY:" + ",".join(heavy))
"""


def test_a_warm_command_imports_neither_casadi_nor_the_derivations(warm):
    """In a fresh interpreter, `tricept dk` on a warm cache loads none of CasADi, sympy, jinja2,
    tricept.derive or tricept.codegen: its cost is the interpreter, numpy and the C."""
    import subprocess
    import sys

    q_p = ",".join(f"{v:.12g}" for v in pose.leg_lengths(warm.geometry, warm.home[:3]))
    proc = subprocess.run([sys.executable, "-c", WARM_DK, q_p], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "building the harness" not in proc.stderr, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "HEAVY:", proc.stdout
