"""Building the C harness against one model's generated code with CMake.

The harness sources travel with the package: ``tricept/harness`` in an installed wheel, the
top-level ``harness/`` folder in a source checkout. Builds are cached by content (see
:func:`build_key`): the generated files, the harness sources, the compiler and the flags, so
that a changed derivation, template, CasADi, harness or compiler rebuilds, and nothing else does.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
import subprocess
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path

from tricept.codegen.generate import GeneratedCode
from tricept.codegen.tree import write_tree
from tricept.errors import RunError
from tricept.model import Model

HARNESS_SUFFIXES = (".c", ".h", ".in", ".txt", ".cpp")


class BuildError(RunError):
    """CMake or the compiler failed, or is missing; the message carries their output."""


def harness_dir() -> Path:
    """The folder of the harness's CMakeLists.txt: inside the installed package, or beside it in
    a source checkout."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "harness", here.parent / "harness"):
        if (candidate / "CMakeLists.txt").is_file():
            return candidate
    raise BuildError(f"the C harness sources are missing (looked in {here / 'harness'} and {here.parent / 'harness'}):"
                     " reinstall tricept")


def _run(cmd: list[str], cwd: Path | None = None) -> str:
    try:
        proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    except OSError as exc:
        raise BuildError(f"cannot run {cmd[0]}: {exc.strerror or exc}") from None
    if proc.returncode != 0:
        raise BuildError(f"{' '.join(cmd)} failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
    return proc.stdout + proc.stderr


def harness_sources_hash() -> str:
    h = hashlib.sha256()
    root = harness_dir()
    for path in sorted(root.rglob("*")):
        if path.is_file() and path.suffix in HARNESS_SUFFIXES:
            h.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


@lru_cache(maxsize=None)
def _tool_identity(tool: str) -> str:
    path = shutil.which(tool)
    if path is None:
        raise BuildError(f"'{tool}' not found on PATH (apt-get install build-essential cmake)")
    return f"{os.path.realpath(path)}\n{_run([tool, '--version'])}"


def toolchain_identity() -> str:
    """What CMake will compile with: the C compiler ($CC or cc) and its version, CMake's version,
    and the flags the environment adds ($CFLAGS, $LDFLAGS)."""
    cc = os.environ.get("CC", "cc")
    return "\n".join([_tool_identity(cc), _tool_identity("cmake"),
                      f"CFLAGS={os.environ.get('CFLAGS', '')}", f"LDFLAGS={os.environ.get('LDFLAGS', '')}"])


def cmake_flags(model: Model, build_type: str, sanitize: bool) -> list[str]:
    return [f"-DCMAKE_BUILD_TYPE={build_type}",
            f"-DTRICEPT_SANITIZE={'ON' if sanitize else 'OFF'}"]


def build_key(generated: GeneratedCode, build_type: str = "Release", sanitize: bool = False) -> str:
    """SHA-256 of everything a harness build depends on: the rendered generated files, the
    harness sources, the compiler and the flags."""
    h = hashlib.sha256()
    for part in (generated.content_hash(), harness_sources_hash(), toolchain_identity(),
                 " ".join(cmake_flags(generated.model, build_type, sanitize))):
        h.update(part.encode() + b"\0")
    return h.hexdigest()


def build_harness(model: Model, generated_dir: Path, build_root: Path, sanitize: bool = False,
                  build_type: str = "Release", real: str = "double", core_only: bool = False,
                  target: str | None = None) -> Path:
    """Configure and build the harness for ``model`` from the generated C in ``generated_dir``
    into a folder of ``build_root``; returns that folder. ``real`` is the scalar type
    (CMake's TRICEPT_REAL), ``core_only`` builds only the core and the generated code, ``target``
    one CMake target only (e.g. ``tricept_harness``, the shared library; None: everything)."""
    flavour = "-".join(["asan" if sanitize else build_type.lower()] + ([real] if real != "double" else [])
                       + (["core"] if core_only else []))
    build = Path(build_root) / f"{model.name}-{model.sha256[:12]}-{flavour}"
    _run(["cmake", "-S", str(harness_dir()), "-B", str(build),
          f"-DTRICEPT_GENERATED_DIR={Path(generated_dir).resolve()}", *cmake_flags(model, build_type, sanitize),
          f"-DTRICEPT_REAL={real}", f"-DTRICEPT_CORE_ONLY={'ON' if core_only else 'OFF'}"])
    _build(build, target)
    return build


def _build(build: Path, target: str | None = None) -> None:
    _run(["cmake", "--build", str(build), "--parallel", str(os.cpu_count() or 2)]
         + (["--target", target] if target else []))


def run_ctest(build: Path, verbose: bool = False) -> str:
    """Run the harness's C tests (building first whatever of them a partial build left out);
    ``verbose`` keeps every test's own output."""
    _build(build)
    return _run(["ctest", "--test-dir", str(build), "--verbose" if verbose else "--output-on-failure"])


def cache_root() -> Path:
    """Where built harnesses are kept: $TRICEPT_CACHE, else ~/.cache/tricept."""
    env = os.environ.get("TRICEPT_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "tricept"


@contextmanager
def file_lock(path: Path):
    """An exclusive lock on the file ``path`` (made with its folder) while the block runs: the
    cache's builds, and the test session's shared ones, are made by one process at a time."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def ensure_built(generated: GeneratedCode, progress=lambda message: None, full: bool = False) -> Path:
    """The CMake build folder of the harness for ``generated``, built on first use and cached
    under :func:`cache_root` by :func:`build_key`. A build that was interrupted is redone. By
    default only the shared library that the command line loads is built (the static libraries,
    the C tests and the apps take twice as long again); ``full`` builds everything, for
    :func:`run_ctest`."""
    config = generated.config
    if not config.complete or config.scalar != "double":
        raise BuildError(f"the harness is built from double-precision code with every group of functions; this code "
                         f"is {config.scalar} with {', '.join(sorted(config.groups))}")
    model = generated.model
    root = cache_root() / f"{model.name}-{build_key(generated)[:20]}"
    done = root / "complete"
    build = root / "build" / f"{model.name}-{model.sha256[:12]}-release"
    all_done = root / "complete-all"
    with file_lock(root.with_name(root.name + ".lock")):
        if not done.exists():
            progress(f"building the harness for model '{model.name}' (cached in {root})")
            if root.exists():
                shutil.rmtree(root)
            write_tree(generated.files, root / "generated_c")
            build_harness(model, root / "generated_c", root / "build", target=None if full else "tricept_harness")
            done.write_text("built\n")
            if full:
                all_done.write_text("built\n")
        elif full and not all_done.exists():
            progress(f"building the harness's C tests for model '{model.name}' (cached in {root})")
            _build(build)
            all_done.write_text("built\n")
    return build
