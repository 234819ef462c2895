"""Provenance of result files: a ``NAME.meta.json`` sidecar beside each CSV the toolchain writes.

The sidecar names the model (name and SHA-256 of its file), the tricept and CasADi versions and
the command line, so that a result can be traced to what made it, and a later command can warn
when it is given a file made for another model.
"""

from __future__ import annotations

import datetime
import json
import math
import os
import platform
import shutil
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import numpy as np

from tricept.io.csvio import write_text
from tricept.model import Model
from tricept.version import __version__


def json_safe(value):
    """``value`` for json.dumps as strict JSON: NaN and infinity become None (null), numpy
    scalars plain numbers, tuples lists; dicts and lists recursively."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def sidecar_path(csv: Path) -> Path:
    csv = Path(csv)
    return csv.with_name(csv.stem + ".meta.json")


def _casadi_version() -> str:
    try:
        return metadata.version("casadi")
    except metadata.PackageNotFoundError:
        return "unknown"


def cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine() -> dict:
    """The machine a figure was measured on, as the docs print it beside the figure."""
    cc = shutil.which("cc")
    version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()[0] if cc else None
    return {"cpu": cpu_name(), "cores": os.cpu_count(), "python": platform.python_version(), "cc": version}


def measured_stamp() -> dict:
    """``{"date", "machine"}`` for a JSON file of measurements (benchmarks, studies): the UTC date
    and the machine, which ``tricept docs`` prints beside every figure it renders from the file."""
    return {"date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"), "machine": machine()}


def metadata_for(model: Model, command: list[str] | None = None, **extra) -> dict:
    return {"model": model.name, "model_sha256": model.sha256, "tricept": __version__, "casadi": _casadi_version(),
            "command": ["tricept", *sys.argv[1:]] if command is None else list(command), **extra}


def write_sidecar(csv: Path, model: Model, command: list[str] | None = None, **extra) -> Path:
    """Write ``csv``'s sidecar atomically; returns its path."""
    text = json.dumps(metadata_for(model, command, **extra), indent=2, sort_keys=True) + "\n"
    return write_text(sidecar_path(csv), text)


def read_sidecar(csv: Path) -> dict | None:
    """The sidecar of ``csv``, or None if it has none (or an unreadable one)."""
    try:
        data = json.loads(sidecar_path(csv).read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def model_mismatch(csv: Path, model: Model, given: str) -> str | None:
    """A warning if ``csv``'s sidecar names another model than ``model`` (``given`` says how the
    model was chosen, e.g. "--model robot.toml" or "the shipped model"), else None."""
    meta = read_sidecar(csv)
    if meta is None or meta.get("model_sha256") in (None, model.sha256):
        return None
    return (f"{csv} was made with model '{meta.get('model')}' (sha256 {str(meta.get('model_sha256'))[:12]}), "
            f"not with {given} '{model.name}' (sha256 {model.sha256[:12]}); pass --model with the file that made it")
