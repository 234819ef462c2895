"""The C harness builds warning-free against each model's generated code and its ctest passes."""

from __future__ import annotations

from tricept.build import build_harness, run_ctest


def test_harness_builds_and_ctest_passes(compiled, tmp_path_factory):
    build = build_harness(compiled.model, compiled.tree, tmp_path_factory.mktemp("harness"))
    out = run_ctest(build)
    assert "100% tests passed" in out, out
