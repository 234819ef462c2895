"""The C harness builds warning-free against each model's generated code and its ctest passes."""

from __future__ import annotations

import pytest

from tests.conftest import HOME_ON_LIMITS, ODD_LIMITS, WIDE_STROKE, render_model
from tricept.codegen.tree import write_tree
from tricept.model import load_model
from tricept.native.build import build_harness, run_ctest


def test_harness_builds_and_ctest_passes(compiled, harness_build):
    build = harness_build(compiled)
    out = run_ctest(build)
    assert "100% tests passed" in out, out


@pytest.mark.parametrize("path", [ODD_LIMITS, WIDE_STROKE, HOME_ON_LIMITS],
                         ids=["odd_limits", "wide_stroke", "home_on_limits"])
def test_ctest_passes_for_a_model_without_the_shipped_habits(tmp_path, path):
    """The C tests hold for any valid model: odd_limits has a 2 cm radial stroke, a q5 range
    without the wrist singularity and a home pose on the other wrist branch (so the checks
    that need sin q5 = 0 say they were skipped); wide_stroke has leg strokes that no tilt of the
    home pose leaves; home_on_limits has its home on four limits, where a task that starts at
    home without room fails at its first tracking error."""
    model = load_model(path)
    write_tree(render_model(model), tmp_path / "gen")
    out = run_ctest(build_harness(model, tmp_path / "gen", tmp_path / "build"), verbose=True)
    assert "100% tests passed" in out, out
    if path == ODD_LIMITS:
        assert "wrist_singularity: skipped" in out and "singular-J_e checks skipped" in out, out


HEAP_FUNCTIONS = {"malloc", "calloc", "realloc", "free", "aligned_alloc", "posix_memalign", "strdup", "alloca"}


def _sections(archive) -> dict[str, dict[str, int]]:
    """{object: {section name: size}} of a static library, from readelf."""
    import subprocess

    out = subprocess.run(["readelf", "-S", "-W", str(archive)], capture_output=True, text=True, check=True).stdout
    objects: dict[str, dict[str, int]] = {}
    current = None
    for line in out.splitlines():
        if line.startswith("File: "):
            current = line.split("(")[-1].rstrip(")")
            objects[current] = {}
        elif current and line.strip().startswith("[") and not line.strip().startswith("[Nr]"):
            fields = line.split("]", 1)[1].split()
            if len(fields) >= 5:
                objects[current][fields[0]] = int(fields[4], 16)
    return objects


def test_core_has_no_heap_and_no_mutable_globals(compiled_shipped, harness_build):
    """The core (CLDK, controller, path, model bindings) calls no allocator and has no writable
    static data: every piece of state lives in structs the caller owns."""
    import subprocess

    build = harness_build(compiled_shipped)
    archive = build / "libtricept_core.a"
    undefined = subprocess.run(["nm", "-u", str(archive)], capture_output=True, text=True, check=True).stdout.split()
    assert not HEAP_FUNCTIONS & set(undefined), HEAP_FUNCTIONS & set(undefined)
    objects = _sections(archive)
    assert {"cldk.c.o", "controller.c.o", "path.c.o", "th_model.c.o", "status.c.o"} <= set(objects)
    for obj, sections in objects.items():
        for name in (".data", ".bss"):
            assert sections.get(name, 0) == 0, f"{obj} has {sections[name]} bytes of {name}"
