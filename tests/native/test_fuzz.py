"""Fuzzing in CI: the libFuzzer targets of harness/fuzz (clang, with AddressSanitizer and
UndefinedBehaviorSanitizer, every object instrumented) each run a bounded campaign from the
corpus kept in the repository (tests/native/fuzz_corpus/TARGET, copied, so the run adds to a copy).

Each target checks, on every input: no crash, no undefined behaviour, no bad access; a status
that is one of the documented ones; TH_OK only with finite outputs (and state); on an error the
state byte-for-byte unchanged and the outputs untouched (docs/reliability.md, "Fuzzing"). A
mutant of th_dk_all that writes ``*n`` on an error shows that a broken property is caught.

Skipped, saying so, without clang (apt-get install clang). The longer campaign is documented in
docs/reliability.md.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
FUZZ = ROOT / "harness" / "fuzz"
CORPUS = Path(__file__).resolve().parent / "fuzz_corpus"
TARGETS = ("dk", "cldk", "ctrl", "workspace", "base_params")
SECONDS = 6  # per target: 30 s of fuzzing in all
CLANG = shutil.which("clang")

pytestmark = pytest.mark.skipif(CLANG is None, reason="needs clang with libFuzzer (apt-get install clang)")


@pytest.fixture(scope="module")
def build(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fuzz-build")
    env = {**os.environ, "CC": CLANG}
    for cmd in (["cmake", "-S", str(ROOT / "harness"), "-B", str(out), "-DTRICEPT_FUZZ=ON",
                 "-DCMAKE_BUILD_TYPE=RelWithDebInfo", f"-DTRICEPT_GENERATED_DIR={ROOT / 'generated_c'}"],
                ["cmake", "--build", str(out), "--parallel", str(os.cpu_count() or 2)]):
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return out


def _campaign(exe: Path, corpus: Path, seconds: int) -> subprocess.CompletedProcess:
    return subprocess.run([str(exe), f"-max_total_time={seconds}", "-rss_limit_mb=2048", "-print_final_stats=1",
                           "-seed=1", "-timeout=10", str(corpus)], capture_output=True, text=True,
                          timeout=seconds * 5 + 60, cwd=corpus.parent)


@pytest.mark.parametrize("target", TARGETS)
def test_a_bounded_campaign_finds_nothing(build, target, tmp_path):
    seeds = CORPUS / target
    assert len(list(seeds.iterdir())) >= 5, f"the repository's corpus of {target} is missing"
    corpus = tmp_path / "corpus"
    shutil.copytree(seeds, corpus)
    proc = _campaign(build / f"fuzz_{target}", corpus, SECONDS)
    assert proc.returncode == 0, proc.stderr[-4000:]
    runs = int(re.search(r"stat::number_of_executed_units:\s+(\d+)", proc.stderr).group(1))
    print(f"fuzz_{target}: {runs} inputs in {SECONDS} s, corpus {len(list(seeds.iterdir()))} -> "
          f"{len(list(corpus.iterdir()))}")
    assert runs > 1000


def test_a_broken_property_is_caught(build, tmp_path):
    """fuzz_dk against a th_dk_all that sets *n = 0 on its errors: the fuzzer must report it."""
    mutant = tmp_path / "mutant.c"
    mutant.write_text("#undef th_dk_all /* the real one, under its own name here */\n"
                      '#include "th_dk.h"\n'
                      "th_status mutant_dk_all(const double q[3], double x[][3], int w[], int c, int* n) {\n"
                      "  th_status st = th_dk_all(q, x, w, c, n);\n"
                      "  if (st != TH_OK && n != 0) *n = 0;\n"
                      "  return st;\n}\n")
    exe = tmp_path / "fuzz_dk_mutant"
    libs = [build / f"libtricept_{n}.a" for n in ("sim", "core", "generated")]
    cmd = [CLANG, "-std=c99", "-g", "-fsanitize=fuzzer,address,undefined", f"-I{ROOT / 'harness' / 'include'}",
           f"-I{ROOT / 'harness' / 'src'}", f"-I{ROOT / 'generated_c'}", "-Dcasadi_real=double",
           "-Dth_dk_all=mutant_dk_all", str(FUZZ / "fuzz_dk.c"), str(mutant), *map(str, libs),
           "-lm", "-o", str(exe)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-3000:]
    corpus = tmp_path / "corpus"
    shutil.copytree(CORPUS / "dk", corpus)
    proc = _campaign(exe, corpus, 30)
    assert proc.returncode != 0 and "fuzz property violated: *n written on error" in proc.stderr, proc.stderr[-2000:]
