"""Building the C harness against one model's generated code with CMake.

The harness sources travel with the package: ``tricept/harness`` in an installed wheel, the
top-level ``harness/`` folder in a source checkout. Builds are cached by content (see
:func:`build_key`): the generated files, the harness sources, the compiler and the flags, so
that a changed derivation, template, CasADi, harness or compiler rebuilds, and nothing else does.

A command that starts from a model file (``tricept dk``, ``simulate``, ``cldk``) does not derive
to find its build: :func:`ensure_built_for_model` looks it up by :func:`source_key` (the parsed
model, the sources of ``tricept.derive``, ``tricept.codegen`` and the harness, the CasADi and
tricept versions, the compiler and the flags) in an index beside the builds, and derives only on
a miss. Each build keeps its rendered tree's content hash (``tree.sha256``), checked against the
tree on disk on every hit, so that a stale or altered build is rebuilt, never used.
"""

from __future__ import annotations

import fcntl
import hashlib
import importlib.util
import json
import os
import shutil
import subprocess
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

from tricept.errors import RunError
from tricept.model import Model
from tricept.version import __version__

if TYPE_CHECKING:  # imported where used: a warm command never loads CasADi or the derivations
    from tricept.codegen.generate import GeneratedCode

HARNESS_SUFFIXES = (".c", ".h", ".in", ".txt", ".cpp")
# What the generated tree is made from: the derivations, the emitter and its templates.
GENERATOR_PACKAGES = ("tricept.derive", "tricept.codegen")
GENERATOR_SUFFIXES = (".py", ".j2")
TREE_HASH_FILE = "tree.sha256"


class BuildError(RunError):
    """CMake or the compiler failed, or is missing; the message carries their output."""


def harness_dir() -> Path:
    """The folder of the harness's CMakeLists.txt: inside the installed package, or beside it in
    a source checkout."""
    here = Path(__file__).resolve().parent.parent  # the tricept package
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


def _files_hash(root: Path, suffixes: tuple[str, ...]) -> str:
    """SHA-256 of the relative path and bytes of every file under ``root`` whose suffix is one
    of ``suffixes``, in sorted path order (``__pycache__`` left out)."""
    h = hashlib.sha256()
    for path in sorted(root.rglob("*")):
        if path.is_file() and path.suffix in suffixes and "__pycache__" not in path.parts:
            h.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def harness_sources_hash() -> str:
    return _files_hash(harness_dir(), HARNESS_SUFFIXES)


def generator_sources_hash() -> str:
    """SHA-256 of the sources of ``tricept.derive`` and ``tricept.codegen`` (Python files and
    templates), found without importing them."""
    h = hashlib.sha256()
    for package, folder in generator_source_dirs().items():
        h.update(package.encode() + b"\0" + _files_hash(folder, GENERATOR_SUFFIXES).encode() + b"\0")
    return h.hexdigest()


def generator_source_dirs() -> dict[str, Path]:
    """The folders of ``tricept.derive`` and ``tricept.codegen`` (``derive/`` and ``codegen/`` in a
    source checkout), found without importing them."""
    out = {}
    for package in GENERATOR_PACKAGES:
        spec = importlib.util.find_spec(package)
        if spec is None or not spec.submodule_search_locations:
            raise BuildError(f"the package {package} is missing: reinstall tricept")
        out[package] = Path(list(spec.submodule_search_locations)[0])
    return out


@lru_cache(maxsize=None)
def casadi_version() -> str:
    """The installed CasADi's version, from its package metadata (CasADi itself is not imported):
    the name of the ``casadi-VERSION.dist-info`` folder beside the package, else
    ``importlib.metadata`` (slower to import)."""
    spec = importlib.util.find_spec("casadi")
    if spec is None or not spec.submodule_search_locations:
        raise BuildError("CasADi is not installed (pip install casadi)")
    site = Path(list(spec.submodule_search_locations)[0]).parent
    found = sorted(site.glob("casadi-*.dist-info"))
    if len(found) == 1:
        return found[0].name[len("casadi-"):-len(".dist-info")]
    from importlib.metadata import version

    return version("casadi")


def tree_hash(folder: Path) -> str:
    """The content hash of a generated tree on disk, as :meth:`GeneratedCode.content_hash`
    computes it from the rendered files (every file's name and bytes, sorted by name)."""
    h = hashlib.sha256()
    for path in sorted(Path(folder).iterdir(), key=lambda p: p.name):
        if path.is_file():
            h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


@lru_cache(maxsize=None)
def _tool_identity(tool: str) -> str:
    """The tool's resolved path and its ``--version`` output. The output is kept in the cache
    under the executable's path, size, modification time and inode, so a warm command does not
    run the tool (a replaced or upgraded executable changes that stat, and runs it again)."""
    path = shutil.which(tool)
    if path is None:
        raise BuildError(f"'{tool}' not found on PATH (apt-get install build-essential cmake)")
    real = os.path.realpath(path)
    st = os.stat(real)
    stamp = hashlib.sha256(f"{tool}\0{real}\0{st.st_size}\0{st.st_mtime_ns}\0{st.st_ino}".encode()).hexdigest()
    kept = cache_root() / "toolchain" / f"{stamp[:32]}.txt"
    try:
        return kept.read_text()
    except OSError:
        pass
    identity = f"{real}\n{_run([tool, '--version'])}"
    try:
        kept.parent.mkdir(parents=True, exist_ok=True)
        tmp = kept.with_name(f".{kept.name}.{os.getpid()}.tmp")
        tmp.write_text(identity)
        os.replace(tmp, kept)
    except OSError:
        pass  # an unwritable cache only costs the tool's run next time
    return identity


def toolchain_identity() -> str:
    """What CMake will compile with: the C compiler ($CC or cc) and its version, CMake's version,
    and the flags the environment adds ($CFLAGS, $LDFLAGS)."""
    cc = os.environ.get("CC", "cc")
    return "\n".join([_tool_identity(cc), _tool_identity("cmake"),
                      f"CFLAGS={os.environ.get('CFLAGS', '')}", f"LDFLAGS={os.environ.get('LDFLAGS', '')}"])


def cmake_flags(model: Model, build_type: str, sanitize: bool) -> list[str]:
    return [f"-DCMAKE_BUILD_TYPE={build_type}",
            f"-DTRICEPT_SANITIZE={'ON' if sanitize else 'OFF'}"]


def source_key(model: Model, build_type: str = "Release", sanitize: bool = False) -> str:
    """SHA-256 of everything the generated tree and its harness build depend on, computed without
    deriving: the parsed model (its full ``repr``, which holds every value and the hash that is
    stamped into the code, so a file that parses to the same model and stamp hits), the sources
    of ``tricept.derive``, ``tricept.codegen`` and the harness, the CasADi and tricept versions,
    the compiler and the flags."""
    h = hashlib.sha256()
    for part in (repr(model), generator_sources_hash(), harness_sources_hash(), f"casadi {casadi_version()}",
                 f"tricept {__version__}", toolchain_identity(), " ".join(cmake_flags(model, build_type, sanitize))):
        h.update(part.encode() + b"\0")
    return h.hexdigest()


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
    from tricept.codegen.tree import write_tree

    model = generated.model
    root = cache_root() / f"{model.name}-{build_key(generated)[:20]}"
    done = root / "complete"
    build = _build_folder(root, model)
    all_done = root / "complete-all"
    content = generated.content_hash()
    with file_lock(root.with_name(root.name + ".lock")):
        if done.exists() and _stored_tree_hash(root) != content:
            progress(f"the cached harness build in {root} is stale (its generated tree changed): rebuilding")
            done.unlink()
        if not done.exists():
            progress(f"building the harness for model '{model.name}' (cached in {root})")
            if root.exists():
                shutil.rmtree(root)
            write_tree(generated.files, root / "generated_c")
            build_harness(model, root / "generated_c", root / "build", target=None if full else "tricept_harness")
            (root / TREE_HASH_FILE).write_text(content + "\n")
            done.write_text("built\n")
            if full:
                all_done.write_text("built\n")
        elif full and not all_done.exists():
            progress(f"building the harness's C tests for model '{model.name}' (cached in {root})")
            _build(build)
            all_done.write_text("built\n")
    return build


def _build_folder(root: Path, model: Model) -> Path:
    return root / "build" / f"{model.name}-{model.sha256[:12]}-release"


def _stored_tree_hash(root: Path) -> str | None:
    """The content hash kept with the build in ``root``, if it is still the hash of the tree on
    disk (None: missing, or the tree was changed after the build)."""
    try:
        stored = (root / TREE_HASH_FILE).read_text().strip()
        return stored if tree_hash(root / "generated_c") == stored else None
    except OSError:
        return None


def _index_entry(model: Model, key: str) -> Path:
    return cache_root() / "index" / f"{model.name}-{key[:32]}.json"


def cached_build(model: Model, full: bool = False) -> Path | None:
    """The build folder that :func:`ensure_built_for_model` would return for ``model``, if the
    cache already holds it complete and not stale, found without deriving; None otherwise."""
    entry = _index_entry(model, source_key(model))
    try:
        record = json.loads(entry.read_text())
        root = cache_root() / str(record["build"])
        tree = str(record["tree_sha256"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if not (root / ("complete-all" if full else "complete")).exists() or _stored_tree_hash(root) != tree:
        return None
    return _build_folder(root, model)


def ensure_built_for_model(model: Model, progress=lambda message: None, full: bool = False) -> Path:
    """:func:`ensure_built` for the model's default generated code (every group, double), without
    deriving when the cache holds a build for the same :func:`source_key`. On a miss the model is
    derived and built, and the index records the build and its tree's content hash."""
    build = cached_build(model, full)
    if build is not None:
        return build
    from tricept.codegen.generate import generate

    generated = generate(model)
    build = ensure_built(generated, progress, full)
    entry = _index_entry(model, source_key(model))
    entry.parent.mkdir(parents=True, exist_ok=True)
    tmp = entry.with_name(f".{entry.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps({"build": build.parent.parent.name, "tree_sha256": generated.content_hash()}) + "\n")
    os.replace(tmp, entry)
    return build
