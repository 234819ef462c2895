"""The C unit tests and closed-loop simulations under AddressSanitizer + UndefinedBehaviorSanitizer
and under valgrind memcheck, with zero reports. Each tool is first shown to catch a planted bug
on this machine, so a silent pass means something."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from tricept.native.build import build_harness, run_ctest

PROGRAMS = ["test_generated", "test_math", "test_cldk", "test_controller", "test_contract", "sim_check"]
SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer", "-g"]
PLANTED = {
    # A heap read one past the end through a pointer: only AddressSanitizer can see it.
    "AddressSanitizer": """
#include <stdio.h>
#include <stdlib.h>
int main(int argc, char** argv) {
  double* a = malloc(4 * sizeof *a);
  int i;
  double s = 0;
  (void)argv;
  for (i = 0; i < 4; ++i) a[i] = i;
  for (i = 0; i < 4 + argc; ++i) s += *(a + i);
  printf("%g\\n", s);
  free(a);
  return 0;
}
""",
    # Signed overflow: undefined behaviour that UndefinedBehaviorSanitizer reports.
    "runtime error: signed integer overflow": """
#include <limits.h>
#include <stdio.h>
int main(int argc, char** argv) {
  int x = INT_MAX - 1 + argc;
  (void)argv;
  x += 1;
  printf("%d\\n", x);
  return 0;
}
""",
}


def _require(tool: str) -> str:
    path = shutil.which(tool)
    if path is None:
        pytest.fail(f"{tool} not found on PATH: install it (Debian: apt-get install {tool})")
    return path


@pytest.mark.parametrize("report", list(PLANTED), ids=["asan", "ubsan"])
def test_sanitizers_catch_a_planted_bug(tmp_path, report):
    src = tmp_path / "planted.c"
    src.write_text(PLANTED[report])
    exe = tmp_path / "planted"
    # Each sanitizer on its own: with both, UBSan's object-size check also catches the heap read.
    only = "-fsanitize=address" if report == "AddressSanitizer" else "-fsanitize=undefined"
    subprocess.run(["cc", "-std=c99", "-O1", only, "-fno-sanitize-recover=all", "-g", str(src), "-o", str(exe)],
                   check=True)
    proc = subprocess.run([str(exe)], capture_output=True, text=True)
    assert proc.returncode != 0 and report in proc.stderr, proc.stderr


def test_ctest_under_asan_and_ubsan(compiled, tmp_path_factory):
    build = build_harness(compiled.model, compiled.tree, tmp_path_factory.mktemp("asan"), sanitize=True,
                          build_type="Debug")
    out = run_ctest(build)
    assert "100% tests passed" in out
    for name in PROGRAMS:
        assert (build / name).exists()


def test_valgrind_catches_an_uninitialised_read(tmp_path):
    valgrind = _require("valgrind")
    src = tmp_path / "uninit.c"
    src.write_text("#include <stdio.h>\nint main(void) { double a[2]; a[0] = 1; "
                   "if (a[1] > 0) puts(\"pos\"); return 0; }\n")
    exe = tmp_path / "uninit"
    subprocess.run(["cc", "-std=c99", "-O0", "-g", str(src), "-o", str(exe)], check=True)
    proc = subprocess.run([valgrind, "-q", "--error-exitcode=99", str(exe)], capture_output=True, text=True)
    assert proc.returncode == 99


def test_valgrind_memcheck_reports_nothing(compiled, harness_build):
    valgrind = _require("valgrind")
    build = harness_build(compiled)
    for name in PROGRAMS:
        proc = subprocess.run([valgrind, "-q", "--error-exitcode=99", "--leak-check=full",
                               "--errors-for-leak-kinds=all", str(Path(build) / name)],
                              capture_output=True, text=True)
        assert proc.returncode == 0, f"{name}: valgrind reported\n{proc.stderr[-3000:]}"
