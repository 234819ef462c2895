"""Building the C harness against one model's generated code with CMake.

Builds are cached under ``build_root/<model name>-<model hash>-<flavour>``, so switching models
or flavours never mixes objects, and an unchanged model is not rebuilt.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

from tricept.model import Model

HARNESS_DIR = Path(__file__).resolve().parent.parent / "harness"


class BuildError(RuntimeError):
    """CMake or the compiler failed; the message carries their output."""


def _run(cmd: list[str], cwd: Path | None = None) -> str:
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(f"{' '.join(cmd)} failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
    return proc.stdout + proc.stderr


def build_harness(model: Model, generated_dir: Path, build_root: Path, sanitize: bool = False,
                  build_type: str = "Release") -> Path:
    """Configure and build the harness for ``model``; returns the build folder."""
    if shutil.which("cmake") is None:
        raise BuildError("cmake not found on PATH")
    flavour = ("asan" if sanitize else build_type.lower())
    build = Path(build_root) / f"{model.name}-{model.sha256[:12]}-{flavour}"
    _run([
        "cmake", "-S", str(HARNESS_DIR), "-B", str(build),
        f"-DTRICEPT_GENERATED_DIR={Path(generated_dir).resolve()}",
        f"-DTRICEPT_MODEL_NAME={model.name}",
        f"-DCMAKE_BUILD_TYPE={build_type}",
        f"-DTRICEPT_SANITIZE={'ON' if sanitize else 'OFF'}",
    ])
    _run(["cmake", "--build", str(build), "--parallel", str(os.cpu_count() or 2)])
    return build


def run_ctest(build: Path) -> str:
    return _run(["ctest", "--test-dir", str(build), "--output-on-failure"])
