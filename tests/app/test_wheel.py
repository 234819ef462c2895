"""The package installs self-contained from a wheel.

Builds the wheel of the checkout (from a copy of its tracked and untracked-but-not-ignored files,
so that neither .venv, build/ nor out/ take part and the checkout is not written to), checks what
the wheel holds, installs it with its dependencies into a fresh venv outside the checkout, and
runs ``tricept demo`` and ``tricept simulate push`` from there with the checkout nowhere on the
path. Needs the package index (or a pip cache holding the dependencies), cc and cmake.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]

BUILD_TIMEOUT = 900
VENV_TIMEOUT = 300
INSTALL_TIMEOUT = 1800
RUN_TIMEOUT = 1800

# Signs of a deprecated or incomplete packaging configuration in pip's and setuptools' output.
# Recent setuptools reports its deprecations as BuildBackendWarning (older ones as
# SetuptoolsDeprecationWarning); pip prefixes its own with "DEPRECATION:".
WARNING_SIGNS = [
    "SetuptoolsDeprecationWarning",
    "DeprecationWarning",
    "BuildBackendWarning",
    "is deprecated",
    "DEPRECATION:",
    "is absent from the `packages` configuration",
]

# Source folder -> the package folder it installs as (see [tool.setuptools.package-dir]).
PACKAGE_DIRS = {"tricept": "tricept", "derive": "tricept/derive", "codegen": "tricept/codegen",
                "harness": "tricept/harness"}

TIMES: dict[str, float] = {}


def _clean_env(**extra: str) -> dict[str, str]:
    """os.environ without anything that could put the checkout (or its venv) on sys.path."""
    env = {k: v for k, v in os.environ.items()
           if k not in {"PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP", "PYTHONUSERBASE", "PYTHONEXECUTABLE",
                        "PYTHONSAFEPATH", "VIRTUAL_ENV", "__PYVENV_LAUNCHER__", "CONDA_PREFIX"}}
    checkout_bin = str(ROOT / ".venv" / "bin")
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep)
                                  if p and Path(p).resolve() != Path(checkout_bin).resolve())
    env["PYTHONNOUSERSITE"] = "1"
    env.update(extra)
    return env


def _run(cmd: list, step: str, timeout: float, cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    cmd = [str(c) for c in cmd]
    start = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f"{step}: `{' '.join(cmd)}` timed out after {timeout} s\n"
                    f"--- stdout ---\n{exc.stdout}\n--- stderr ---\n{exc.stderr}")
    TIMES[step] = TIMES.get(step, 0.0) + time.perf_counter() - start
    assert proc.returncode == 0, (f"{step}: `{' '.join(cmd)}` exited {proc.returncode} (cwd {cwd})\n"
                                  f"--- stdout ---\n{proc.stdout}\n--- stderr ---\n{proc.stderr}")
    return proc


def _warnings_in(output: str) -> list[str]:
    return [line for line in output.splitlines() if any(sign in line for sign in WARNING_SIGNS)]


def _inside(path: str | Path, folder: Path) -> bool:
    return Path(path).resolve().is_relative_to(folder.resolve())


def _assert_no_checkout_paths(paths: list[Path]) -> None:
    needle = str(ROOT).encode()
    files = [f for p in paths for f in ([p] if p.is_file() else p.rglob("*")) if f.is_file()]
    hits = [str(f) for f in files if needle in f.read_bytes()]
    assert not hits, f"files that mention the checkout {ROOT}:\n" + "\n".join(hits)


@pytest.fixture(scope="module", autouse=True)
def _report_times(request):
    yield
    reporter = request.config.pluginmanager.get_plugin("terminalreporter")
    capture = request.config.pluginmanager.get_plugin("capturemanager")
    if reporter is not None and capture is not None and TIMES:
        with capture.global_and_fixture_disabled():
            reporter.write_line("")
            reporter.write_line("test_wheel step times: " + ", ".join(f"{k} {v:.1f} s" for k, v in TIMES.items()))


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("wheel")
    assert not _inside(path, ROOT), f"the work folder {path} must be outside the checkout {ROOT}"
    return path


@pytest.fixture(scope="module")
def source_copy(work) -> Path:
    """The checkout's tracked files and its untracked files that git does not ignore, as they
    are in the working tree (uncommitted changes included)."""
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                            capture_output=True, text=True, timeout=60)
    assert listed.returncode == 0, f"git ls-files failed:\n{listed.stderr}"
    dest = work / "src"
    for name in filter(None, listed.stdout.split("\0")):
        src = ROOT / name
        if not src.is_file():  # deleted in the working tree but still in the index
            continue
        target = dest / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, target)
    assert (dest / "pyproject.toml").is_file()
    return dest


@pytest.fixture(scope="module")
def built(work, source_copy) -> tuple[Path, str]:
    """(the wheel, pip's build output)."""
    dist = work / "dist"
    proc = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-w", dist, source_copy, "-v"],
                "wheel build", BUILD_TIMEOUT, work, _clean_env())
    wheels = sorted(dist.glob("tricept-*.whl"))
    assert len(wheels) == 1, f"expected one wheel in {dist}, found {wheels}\n{proc.stdout}\n{proc.stderr}"
    return wheels[0], proc.stdout + proc.stderr


@pytest.fixture(scope="module")
def venv(work, built) -> tuple[Path, str]:
    """(a fresh venv with the wheel and its dependencies installed, pip's install output)."""
    wheel, _ = built
    path = work / "venv"
    env = _clean_env()
    _run([sys.executable, "-m", "venv", path], "venv create", VENV_TIMEOUT, work, env)
    # pip byte-compiles every module up front (most of its 26 CPU seconds here), and that pays: with
    # PYTHONDONTWRITEBYTECODE set (as on these machines) nothing else ever would, and each run below
    # would compile numpy, CasADi and matplotlib again from source.
    proc = _run([path / "bin" / "python", "-m", "pip", "install", wheel], "install", INSTALL_TIMEOUT, work, env)
    return path, proc.stdout + proc.stderr


@pytest.fixture(scope="module")
def venv_env(work, venv) -> dict[str, str]:
    path, _ = venv
    return _clean_env(PATH=os.pathsep.join([str(path / "bin"), _clean_env()["PATH"]]), VIRTUAL_ENV=str(path),
                      TRICEPT_CACHE=str(work / "tricept-cache"), MPLCONFIGDIR=str(work / "mplconfig"))


@pytest.fixture(scope="module")
def run_dir(work) -> Path:
    path = work / "run"
    path.mkdir()
    return path


def test_build_output_has_no_warnings(built):
    _, output = built
    found = _warnings_in(output)
    assert not found, "the wheel build warned:\n" + "\n".join(found) + f"\n--- full output ---\n{output}"


def test_wheel_contents(built, source_copy):
    wheel, output = built
    version = re.fullmatch(r"tricept-(.+)-py3-none-any\.whl", wheel.name)
    assert version, f"unexpected wheel name {wheel.name}"
    version = version.group(1)
    source_version = re.search(r"""__version__\s*=\s*["']([^"']+)["']""",
                               (source_copy / "tricept" / "version.py").read_text())
    assert source_version and source_version.group(1) == version, (wheel.name, source_version)

    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
    listing = "\n".join(sorted(names))
    dist_info = f"tricept-{version}.dist-info/"

    stray = sorted(n for n in names if not n.startswith(("tricept/", dist_info)))
    assert not stray, f"files outside tricept/ and {dist_info}:\n" + "\n".join(stray)

    # Every file of the harness tree (sources, headers, CMake files, tests, apps, benchmarks) ships.
    harness_files = sorted(p.relative_to(source_copy).as_posix() for p in (source_copy / "harness").rglob("*")
                           if p.is_file())
    missing = [f for f in harness_files if f"tricept/{f}" not in names]
    assert not missing, f"harness files missing from {wheel.name}: {missing}"
    for required in ["tricept/harness/CMakeLists.txt", "tricept/harness/include/th.h",
                     "tricept/harness/cmake/tricept-config.cmake.in", "tricept/harness/apps/sim_check.c",
                     "tricept/codegen/templates/tricept_model.h.j2",
                     "tricept/derive/kinematics.py", "tricept/models/tricept.toml", "tricept/scenarios/push.toml",
                     "tricept/__init__.py", "tricept/cli.py", "tricept/native/build.py", "tricept/codegen/__init__.py",
                     "tricept/derive/__init__.py", f"{dist_info}METADATA", f"{dist_info}entry_points.txt"]:
        assert required in names, f"{required} is missing from {wheel.name}:\n{listing}"
    for pattern, folder in [(r"tricept/harness/src/[^/]+\.c", "harness/src"),
                            (r"tricept/harness/tests/[^/]+\.c", "harness/tests"),
                            (r"tricept/codegen/templates/[^/]+\.j2", "codegen/templates")]:
        assert any(re.fullmatch(pattern, n) for n in names), f"no {pattern} in {wheel.name}:\n{listing}"

    # Every file of the four source folders ships, at its package path.
    missing = []
    for folder, package in PACKAGE_DIRS.items():
        for src in sorted((source_copy / folder).rglob("*")):
            if src.is_file() and "__pycache__" not in src.parts:
                shipped = f"{package}/{src.relative_to(source_copy / folder).as_posix()}"
                if shipped not in names:
                    missing.append(f"{folder}/{src.relative_to(source_copy / folder).as_posix()} -> {shipped}")
    assert not missing, "source files the wheel lacks:\n" + "\n".join(missing) + f"\n--- wheel ---\n{listing}"

    with zipfile.ZipFile(wheel) as zf:
        entry_points = zf.read(f"{dist_info}entry_points.txt").decode()
        top_level = zf.read(f"{dist_info}top_level.txt").decode() if f"{dist_info}top_level.txt" in names else ""
    assert re.search(r"^tricept\s*=\s*tricept\.cli:main\s*$", entry_points, re.M), entry_points
    if top_level:
        assert top_level.split() == ["tricept"], f"top_level.txt:\n{top_level}"


def test_install_output_has_no_warnings(venv):
    path, output = venv
    found = _warnings_in(output)
    assert not found, "installing the wheel warned:\n" + "\n".join(found) + f"\n--- full output ---\n{output}"
    assert (path / "bin" / "tricept").is_file(), f"no console script in {path / 'bin'}\n{output}"


def test_installed_package_is_used(venv, venv_env, run_dir):
    path, _ = venv
    proc = _run([path / "bin" / "python", "-c",
                 "import json, sys, tricept, tricept.native.build, tricept.derive, tricept.codegen\n"
                 "print(json.dumps({'tricept': tricept.__file__, 'harness': str(tricept.native.build.harness_dir()),"
                 " 'derive': tricept.derive.__file__, 'codegen': tricept.codegen.__file__, 'path': sys.path}))"],
                "import check", 300, run_dir, venv_env)
    info = json.loads(proc.stdout.strip().splitlines()[-1])
    for key in ("tricept", "harness", "derive", "codegen"):
        assert _inside(info[key], path), f"{key} comes from {info[key]}, not the venv {path}\n{proc.stdout}"
        assert not _inside(info[key], ROOT), f"{key} comes from the checkout: {info[key]}\n{proc.stdout}"
    leaks = [p for p in info["path"] if p and _inside(p, ROOT)]
    assert not leaks, f"the checkout is on sys.path: {leaks}"
    assert (Path(info["harness"]) / "CMakeLists.txt").is_file()

    # The top-level source folders must not be importable on their own.
    proc = _run([path / "bin" / "python", "-c",
                 "import importlib.util as u; print([n for n in ('derive', 'codegen', 'harness') if u.find_spec(n)])"],
                "import check", 300, run_dir, venv_env)
    assert proc.stdout.strip() == "[]", f"top-level packages are installed: {proc.stdout}"


def test_demo(venv, venv_env, run_dir, work, source_copy):
    path, _ = venv
    out = run_dir / "OUT"
    proc = _run([path / "bin" / "tricept", "demo", "--out", out], "demo", RUN_TIMEOUT, run_dir, venv_env)
    report = f"--- stdout ---\n{proc.stdout}\n--- stderr ---\n{proc.stderr}"
    for name in ["push.csv", "cldk_inverse.csv", "generated_c/tricept.h"]:
        assert (out / name).is_file(), f"tricept demo did not write {out / name}\n{report}"
    pngs = sorted((out / "plots").glob("*.png"))
    assert pngs, f"tricept demo wrote no plots in {out / 'plots'}\n{report}"
    assert all(p.stat().st_size > 0 for p in pngs), pngs

    # The installed package generates the same C as the checkout's committed tree.
    committed = source_copy / "generated_c"
    made = {p.relative_to(out / "generated_c").as_posix(): p.read_bytes()
            for p in (out / "generated_c").rglob("*") if p.is_file()}
    expected = {p.relative_to(committed).as_posix(): p.read_bytes() for p in committed.rglob("*") if p.is_file()}
    differ = sorted(n for n in made.keys() | expected.keys() if made.get(n) != expected.get(n))
    assert not differ, f"OUT/generated_c differs from the checkout's generated_c in: {differ}"

    # Nothing the run wrote refers to the checkout.
    _assert_no_checkout_paths([out, work / "tricept-cache"])

    # The harness was configured from the installed package's CMakeLists.txt, not the checkout's.
    caches = sorted((work / "tricept-cache").rglob("CMakeCache.txt"))
    assert caches, f"no CMake build under {work / 'tricept-cache'}\n{report}"
    for cache in caches:
        home = re.search(r"^CMAKE_HOME_DIRECTORY:INTERNAL=(.*)$", cache.read_text(), re.M)
        assert home and _inside(home.group(1), path), f"{cache}: harness source {home and home.group(1)}"


def test_simulate(venv, venv_env, run_dir):
    path, _ = venv
    proc = _run([path / "bin" / "tricept", "simulate", "push", "--out", "push.csv"], "simulate", RUN_TIMEOUT,
                run_dir, venv_env)
    report = f"--- stdout ---\n{proc.stdout}\n--- stderr ---\n{proc.stderr}"
    csv, meta = run_dir / "push.csv", run_dir / "push.meta.json"
    assert csv.is_file() and csv.stat().st_size > 0, f"no {csv}\n{report}"
    assert meta.is_file(), f"no {meta}\n{report}"
    data = json.loads(meta.read_text())
    assert _inside(data["scenario"], path), f"the scenario came from {data['scenario']}, not the venv\n{data}"
    assert len(csv.read_text().splitlines()) > 2, csv.read_text()[:2000]
    _assert_no_checkout_paths([csv, meta])
