"""The exact model's benchmark anchor: Pinocchio's constrained forward dynamics of the closed chain.

harness/bench/bench_pinocchio_exact.cpp builds the exact model (spec section 3b) as a Pinocchio
tree (the arm plus, per leg, Cardan RX-RY and the piston's PZ) closed by three CONTACT_3D
constraints at the spherical joints, and times ``pinocchio::constraintDynamics`` (mu = 0, one
exact KKT solve) alone and interleaved with the generated exact forward dynamics. This module
writes its parameter file, compiles it (once per source/flag hash, shared by every model, like
the approximate-model benchmark in tricept/bench/host.py), runs it, and checks its ``--dump`` output
against a reference forward dynamics passed in by the caller. It uses Pinocchio only through its
C++ headers: never its Python module.
"""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path
from typing import Callable

import numpy as np

from tricept.bench.common import CXXFLAGS, PINOCCHIO_DEFINES, BenchError, _cmeel_prefix, _parse_pairs, _run
from tricept.model import BODY_NAMES, Model
from tricept.native.build import harness_dir

SOURCE = "bench_pinocchio_exact.cpp"
SOURCES = (SOURCE, "bench_timing.h", "bench_subjects.h")
PARAMS_TAG = "tricept-exact-params-1"
# Pinocchio's constrained forward dynamics must match the reference to this, relative to the
# largest entry of each state's accelerations (or 1 if smaller).
EXACT_ANCHOR_TOLERANCE = 1e-10
X, XDOT, GAMMA = slice(0, 6), slice(6, 12), slice(43, 49)  # columns of a pool state

ForwardDynamics = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def _numbers(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def pinocchio_exact_params(model: Model) -> str:
    """The PARAMS_FILE text of bench_pinocchio_exact.cpp (its header documents the format)."""
    exact = model.legs.exact
    if exact is None:
        raise BenchError(f"{model.name}: the model file has no exact-model leg keys ([legs] cardan_axes, ...)")
    geo = model.geometry
    lines = [PARAMS_TAG, _numbers(model.gravity), _numbers([geo.wrist_offset])]
    for name in BODY_NAMES:
        b = model.body(name)
        lines.append(_numbers((b.mass, *b.com, *b.inertia)))
    for a, b, c in zip(geo.base_joints, geo.platform_joints, exact.cardan_axes):
        lines.append(_numbers((*a, *b, *c)))
    lines.append(_numbers((model.legs.cylinder_mass, exact.cylinder_com, *exact.cylinder_inertia)))
    lines.append(_numbers((model.legs.piston_mass, exact.piston_com, *exact.piston_inertia)))
    return "\n".join(lines) + "\n"


def _compile(work: Path, prefix: Path, with_ours: bool, progress) -> Path:
    """The benchmark's object, compiled once per source, flag and Pinocchio-prefix hash."""
    bench_dir = harness_dir() / "bench"
    flags = [*CXXFLAGS, *PINOCCHIO_DEFINES, *([] if with_ours else ["-DBENCH_NO_OURS"])]
    key = hashlib.sha256("".join((bench_dir / f).read_text() for f in SOURCES).encode()
                         + " ".join(flags + [str(prefix)]).encode()).hexdigest()[:16]
    obj = work.parent / f"bench_pinocchio_exact-{key}.o"
    if not obj.exists():
        progress("[bench] compiling the Pinocchio exact-model benchmark (once; a few minutes)")
        tmp = obj.with_suffix(".o.tmp")
        _run(["c++", *flags, f"-I{bench_dir}", f"-I{prefix / 'include'}", f"-I{prefix / 'include' / 'eigen3'}",
              "-c", str(bench_dir / SOURCE), "-o", str(tmp)])
        tmp.replace(obj)
    return obj


def check_exact_dump(dump: str, states: np.ndarray, reference: ForwardDynamics | None,
                     tolerance: float = EXACT_ANCHOR_TOLERANCE) -> float | None:
    """The largest difference between ``bench_pinocchio_exact --dump`` and ``reference(x, xdot, gamma)``
    over the pool, relative to the largest entry of each reference acceleration (or 1); raises
    BenchError naming the state and the entry where it exceeds ``tolerance`` or where the dump is
    incomplete. Without a reference only completeness and finiteness are checked (returns None)."""
    rows = [np.array(line.split()[1:], float) for line in dump.splitlines() if line.startswith("cfd ")]
    if len(rows) != len(states):
        raise BenchError(f"bench_pinocchio_exact --dump: expected {len(states)} states, got {len(rows)}")
    worst = 0.0
    for i, (state, got) in enumerate(zip(states, rows)):
        if got.shape != (6,) or not np.all(np.isfinite(got)):
            raise BenchError(f"pinocchio_constrained_fd at pool state {i}: {got.size} values, expected 6 finite ones")
        if reference is None:
            continue
        want = np.asarray(reference(state[X], state[XDOT], state[GAMMA]), float).ravel()
        err = np.abs(got - want) / max(1.0, float(np.max(np.abs(want))))
        k = int(np.argmax(err))
        if not err[k] <= tolerance:
            raise BenchError(f"pinocchio_constrained_fd disagrees with the reference at pool state {i}, entry {k}: "
                             f"{got[k]!r} against {want[k]!r} (relative {err[k]:.2e} > {tolerance:.0e}): "
                             "the anchor is wrong, its ratio would mean nothing")
        worst = max(worst, float(err[k]))
    return worst if reference is not None else None


def run_exact_anchor(model: Model, work: Path, states_file: Path, subjects: list[Path], progress,
                     reference: ForwardDynamics | None = None, with_ours: bool = True,
                     tolerance: float = EXACT_ANCHOR_TOLERANCE) -> tuple[dict, list, dict]:
    """(figures alone, interleaved pairs, accuracy) of Pinocchio's constrained forward dynamics.

    ``subjects`` are the objects that define bench_subjects.h (with bench_exact_forward_dynamics
    for the pair); ``reference(x, xdot, gamma) -> xddot`` is what the anchor's accelerations are
    checked against on every pool state before anything is timed (``accuracy["max_rel_error"]``;
    None without a reference). ``with_ours=False`` builds it with -DBENCH_NO_OURS: Pinocchio
    alone, no subjects, no pair. Empty results if Pinocchio's headers or a C++ compiler are missing.
    """
    prefix = _cmeel_prefix()
    if prefix is None or shutil.which("c++") is None:
        progress("[bench] Pinocchio headers not found (pip install pin cmeel-eigen): skipping the exact-model anchor")
        return {}, [], {}
    obj = _compile(work, prefix, with_ours, progress)
    exe = work / "bench_pinocchio_exact"
    linked = [str(obj), *(map(str, subjects) if with_ours else ())]
    _run(["c++", *CXXFLAGS, *linked, "-o", str(exe), f"-L{prefix / 'lib'}", "-lpinocchio_default",
          f"-Wl,-rpath,{prefix / 'lib'}", "-lm"])
    params = work / "pinocchio_exact_params.txt"
    params.write_text(pinocchio_exact_params(model))
    states = np.loadtxt(states_file, ndmin=2)
    error = check_exact_dump(_run([str(exe), str(params), str(states_file), "--dump"]).stdout, states, reference,
                             tolerance)
    if error is not None:
        progress(f"[bench] Pinocchio's constrained forward dynamics agrees with the reference (largest relative "
                 f"difference {error:.1e}); timing it")
    else:
        progress("[bench] timing Pinocchio's constrained forward dynamics (not checked: no reference given)")
    alone, pairs = _parse_pairs(_run([str(exe), str(params), str(states_file)]).stdout)
    return alone, pairs, {"max_rel_error": error, "states": int(len(states))}
