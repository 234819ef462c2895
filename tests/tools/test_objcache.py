"""The suite's object cache (tests/tools/objcache.sh): a hit needs the same preprocessed text,
flags and compiler wherever the files are, writes the dependency file and replays the
diagnostics; anything else compiles."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from tests.conftest import OBJECT_CACHE

SOURCE = '#include "h.h"\nint f(int x) { int unused; return x * SCALE; }\n'


def _tree(root: Path, scale: str = "3") -> Path:
    root.mkdir(parents=True)
    (root / "h.h").write_text(f"#define SCALE {scale}\n")
    (root / "f.c").write_text(SOURCE)
    return root


def _compile(root: Path, cache: Path, *flags: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "TRICEPT_OBJECT_CACHE": str(cache)}
    cmd = [str(OBJECT_CACHE), "cc", "-Wall", *flags, f"-I{root}", "-MD", "-MT", "f.o", "-MF", str(root / "f.o.d"),
           "-c", str(root / "f.c"), "-o", str(root / "f.o")]
    return subprocess.run(cmd, capture_output=True, text=True, env=env)


def _entries(cache: Path) -> int:
    return len(list(cache.glob("*/*.o")))


def test_a_copy_elsewhere_hits_and_gets_its_dependency_file_and_warnings(tmp_path):
    cache = tmp_path / "cache"
    first = _compile(_tree(tmp_path / "a"), cache, "-O2")
    assert first.returncode == 0 and "unused" in first.stderr
    assert _entries(cache) == 1
    second = _compile(_tree(tmp_path / "b"), cache, "-O2")
    assert second.returncode == 0 and _entries(cache) == 1
    assert second.stderr == first.stderr  # the stored diagnostics, naming the first copy's path
    assert (tmp_path / "b" / "f.o").read_bytes() == (tmp_path / "a" / "f.o").read_bytes()
    deps = (tmp_path / "b" / "f.o.d").read_text()
    assert str(tmp_path / "b" / "h.h") in deps and str(tmp_path / "a") not in deps


@pytest.mark.parametrize("change", ["flag", "header"])
def test_a_different_flag_or_header_content_misses(tmp_path, change):
    cache = tmp_path / "cache"
    assert _compile(_tree(tmp_path / "a"), cache, "-O2").returncode == 0
    other = _tree(tmp_path / "b", scale="3" if change == "flag" else "5")
    assert _compile(other, cache, "-O1" if change == "flag" else "-O2").returncode == 0
    assert _entries(cache) == 2
    assert (other / "f.o").read_bytes() != (tmp_path / "a" / "f.o").read_bytes()


def test_a_failed_compile_is_reported_and_not_stored(tmp_path):
    cache = tmp_path / "cache"
    root = _tree(tmp_path / "a")
    out = _compile(root, cache, "-O2", "-Werror")
    assert out.returncode != 0 and "unused" in out.stderr and _entries(cache) == 0
    (root / "f.c").write_text("int f(int x) { return x + ; }\n")
    out = _compile(root, cache, "-O2")
    assert out.returncode != 0 and "error" in out.stderr and _entries(cache) == 0
    assert (cache / "log").read_text().split() == ["miss", "miss"]  # both looked up, neither stored


def test_an_unoptimised_compile_is_not_looked_up(tmp_path):
    cache = tmp_path / "cache"
    for flags in ((), ("-O0",), ("-O2", "-O0")):
        assert _compile(_tree(tmp_path / f"a{len(flags)}"), cache, *flags).returncode == 0
    assert _entries(cache) == 0 and not (cache / "log").exists()


def test_without_a_cache_folder_it_is_the_compiler(tmp_path):
    root = _tree(tmp_path / "a")
    env = {k: v for k, v in os.environ.items() if k != "TRICEPT_OBJECT_CACHE"}
    out = subprocess.run([str(OBJECT_CACHE), "cc", "-c", str(root / "f.c"), "-o", str(root / "f.o")],
                         capture_output=True, text=True, env=env)
    assert out.returncode == 0 and (root / "f.o").exists()
    assert not list(tmp_path.rglob("*.objcache*"))
