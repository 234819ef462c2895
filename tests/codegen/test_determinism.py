"""The generated tree is the same bytes whatever the machine (issue 23, point 1).

Each case derives and renders a model in a fresh interpreter whose environment picks another
OpenBLAS kernel, other BLAS and OpenMP thread counts, another hash seed or fewer numpy SIMD
paths, or reads the same model written another way (numbers as ``1.20`` or ``12e-1``, tables
and keys in another order, other comments), and compares the rendered files byte for byte with
the reference rendering. Only kernels that this CPU can run are used (at least three on any
x86-64 with AVX2; fewer elsewhere, which the test says).
"""

from __future__ import annotations

import json
import os
import platform
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "tricept" / "models" / "tricept.toml"
ASYMMETRIC = ROOT / "tests" / "models" / "asymmetric.toml"

# Renders the default configuration of a model and prints each file's SHA-256: the comparison
# is of bytes, and the digests keep the pipe small.
_RENDER = """
import hashlib, json, sys
from tricept.codegen.generate import generate
from tricept.model import load_model
files = generate(load_model(sys.argv[1])).files
print(json.dumps({n: hashlib.sha256(t.encode()).hexdigest() for n, t in sorted(files.items())}))
"""

_BLAS_ENV = ("OPENBLAS_CORETYPE", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
             "NPY_DISABLE_CPU_FEATURES", "PYTHONHASHSEED")


def _cpu_flags() -> set[str]:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return set()
    match = re.search(r"^flags\s*:(.*)$", text, re.M)
    return set(match.group(1).split()) if match else set()


def _kernels() -> list[str]:
    """OpenBLAS x86-64 kernels this CPU can run, oldest first."""
    if platform.machine() not in ("x86_64", "AMD64"):
        return []
    flags = _cpu_flags()
    out = ["Prescott", "Nehalem"]
    if "avx" in flags:
        out.append("Sandybridge")
    if {"avx2", "fma"} <= flags:
        out += ["Haswell", "Zen"]
    if {"avx512f", "avx512bw", "avx512vl"} <= flags:
        out.append("SkylakeX")
    return out


def _render(model: Path, **env: str) -> dict[str, str]:
    full = {k: v for k, v in os.environ.items() if k not in _BLAS_ENV}
    full.update(env)
    run = subprocess.run([sys.executable, "-c", _RENDER, str(model)], capture_output=True, text=True, env=full,
                         cwd=ROOT, timeout=600)
    assert run.returncode == 0, f"render under {env} failed:\n{run.stderr[-3000:]}"
    return json.loads(run.stdout.strip().splitlines()[-1])


def _differences(reference: dict[str, str], other: dict[str, str]) -> list[str]:
    names = sorted(set(reference) | set(other))
    return [n for n in names if reference.get(n) != other.get(n)]


def _variants() -> list[dict[str, str]]:
    kernels = _kernels()
    # Spread the other knobs over the kernels so that each run changes several at once.
    knobs = [
        {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "PYTHONHASHSEED": "1"},
        {"OPENBLAS_NUM_THREADS": "2", "OMP_NUM_THREADS": "2", "PYTHONHASHSEED": "4242"},
        {"OPENBLAS_NUM_THREADS": "3", "PYTHONHASHSEED": "random",
         "NPY_DISABLE_CPU_FEATURES": "AVX512F AVX512CD AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR"},
    ]
    out = []
    # The oldest, the AMD one (where the issue was seen) and the newest this CPU runs.
    chosen = kernels if len(kernels) <= 3 else [kernels[0], "Zen" if "Zen" in kernels else kernels[-2], kernels[-1]]
    for i, kernel in enumerate(chosen):
        out.append({"OPENBLAS_CORETYPE": kernel, **knobs[i % len(knobs)]})
    return out


def test_generated_tree_is_the_same_bytes_under_other_blas_kernels_threads_and_hash_seeds(capsys):
    variants = _variants()
    if len(variants) < 3:
        pytest.skip(f"this CPU runs only {len(variants)} OpenBLAS kernels ({platform.machine()}); the test needs 3")
    reference = _render(SHIPPED, OPENBLAS_CORETYPE=variants[0]["OPENBLAS_CORETYPE"], PYTHONHASHSEED="0")
    failures = {}
    for env in variants:
        diff = _differences(reference, _render(SHIPPED, **env))
        if diff:
            failures[json.dumps(env)] = diff
    with capsys.disabled():
        print(f"\n[determinism] {len(variants)} environments compared: "
              + "; ".join(" ".join(f"{k}={v}" for k, v in env.items()) for env in variants))
    assert not failures, f"generated files differ from the reference rendering: {failures}"


def _reformatted(text: str) -> str:
    """The same model written another way: every decimal number with a trailing zero or in
    exponent form, the top-level tables in reverse order, keys within tables reversed, comments
    dropped. A TOML writer of our own: the model file's subset (tables, arrays of numbers,
    strings) is all it needs."""
    import tomllib

    data = tomllib.loads(text)

    def number(v, k: int) -> str:
        if isinstance(v, bool) or isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, int):
            return f"{v}.0" if k % 2 else f"{v}e0"
        s = repr(v)
        if "e" in s or "E" in s:
            mant, exp = s.lower().split("e")
            return f"{mant}{'0' if '.' in mant else '.0'}e{exp}" if k % 2 else f"{mant}E{exp}"
        # 1.2 -> 1.20 or 12e-1 (the same decimal value)
        if k % 2:
            return s + "0"
        intpart, frac = s.split(".")
        digits = (intpart.lstrip("-") + frac).lstrip("0") or "0"
        sign = "-" if s.startswith("-") else ""
        return f"{sign}{digits}e{-len(frac)}"

    counter = [0]

    def value(v) -> str:
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        counter[0] += 1
        return number(v, counter[0])

    lines = []

    def table(prefix: str, d: dict) -> None:
        scalars = [(k, v) for k, v in d.items() if not isinstance(v, dict)]
        tables = [(k, v) for k, v in d.items() if isinstance(v, dict)]
        if prefix and scalars:
            lines.append(f"\n[{prefix}]")
        for k, v in reversed(scalars):
            lines.append(f"{k} = {value(v)}")
        for k, v in reversed(tables):
            table(f"{prefix}.{k}" if prefix else k, v)

    table("", data)
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("model", [SHIPPED, ASYMMETRIC], ids=["shipped", "asymmetric"])
def test_generated_tree_does_not_depend_on_how_the_model_file_writes_its_numbers(model, tmp_path):
    text = model.read_text()
    other = _reformatted(text)
    assert other != text and "e-" in other and "0," in other
    path = tmp_path / model.name
    path.write_text(other)
    import tomllib

    assert tomllib.loads(other) == tomllib.loads(text)  # the same document, written another way
    assert _differences(_render(model), _render(path)) == []


@pytest.mark.parametrize("path", [SHIPPED, *sorted((ROOT / "tests" / "models").glob("*.toml"))],
                         ids=lambda p: p.stem)
def test_floating_point_decisions_of_the_base_parameters_are_far_from_their_thresholds(path):
    """Which candidates are base parameters is decided in floating point on sampled regressor
    columns: each decision must clear its threshold by four orders of magnitude, so no BLAS
    kernel's rounding can flip it."""
    from tricept.derive import regressor
    from tricept.model import load_model

    m = regressor.base_parameters(load_model(path)).margins
    assert m["dropped_norm_max"] <= 1e-4 * regressor.ZERO_TOLERANCE, m
    assert m["seen_norm_min"] >= 1e4 * regressor.ZERO_TOLERANCE, m
    assert m["kept_residual_min"] >= 1e4 * regressor.KEEP_TOLERANCE, m
    assert m["dependent_residual_max"] <= 1e-4 * regressor.KEEP_TOLERANCE, m
