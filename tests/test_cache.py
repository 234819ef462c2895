"""The harness build cache is keyed on content: the rendered generated files, the harness
sources, the compiler and the flags. A changed derivation rebuilds; nothing else does."""

from __future__ import annotations

import ctypes
import shutil

import numpy as np
import pytest

from tricept import build
from tricept.codegen.generate import generate
from tricept.derive import kinematics
from tricept.harness_lib import load_harness
from tricept.model import load_model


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
    from tricept.build import file_lock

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
