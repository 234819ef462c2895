"""What the benchmarks share: the flags everything timed is compiled with, Pinocchio's compile
definitions, running a tool with its failure as a BenchError, and reading a benchmark program's
"<name> <ns>" and "pair ..." lines. Its own module so that the host bench and the exact-model
anchor both use it without importing each other.
"""

from __future__ import annotations

import subprocess
import sysconfig
from pathlib import Path

from tricept.errors import RunError

# One set of flags for everything timed, ours and the peers', so that the comparisons run in one
# binary with one code generation policy (-ffp-contract=fast: contraction across statements).
CFLAGS = ["-O3", "-march=native", "-ffp-contract=fast", "-std=c99", "-DNDEBUG"]
CXXFLAGS = ["-O3", "-march=native", "-ffp-contract=fast", "-std=c++17", "-DNDEBUG"]
# Pinocchio's exported compile definitions (its CMake config), without template instantiation
# so that its algorithms are compiled here, with our flags, like the generated code.
PINOCCHIO_DEFINES = ["-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
                     "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12"]
class BenchError(RunError):
    """A benchmark step (compiler, benchmark program) failed; the message names the command."""


def _run(cmd: list[str], **kw) -> subprocess.CompletedProcess:
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, **kw)
    except OSError as exc:
        raise BenchError(f"cannot run {cmd[0]}: {exc.strerror or exc}") from None
    if proc.returncode != 0:
        raise BenchError(f"{' '.join(map(str, cmd))} exited with {proc.returncode}: {proc.stderr.strip()[-3000:]}")
    return proc


def _run_clean(cmd: list[str]) -> subprocess.CompletedProcess:
    proc = _run(cmd)
    if proc.stderr.strip():
        raise BenchError(f"{' '.join(map(str, cmd))}: warnings\n{proc.stderr[-3000:]}")
    return proc


def _cmeel_prefix() -> Path | None:
    prefix = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix"
    return prefix if (prefix / "include" / "pinocchio").is_dir() else None


def _parse_pairs(stdout: str) -> tuple[dict[str, float], list[dict]]:
    """A benchmark's "<name> <ns>" lines, and its "pair <ours> <peer> <ratio> <ours ns> <peer ns> <ratio q1>
    <ratio q3>" lines (harness/bench/bench_timing.h: the ratio's median and quartiles over the rounds)."""
    alone, pairs = {}, []
    for line in stdout.splitlines():
        if line.startswith("pair "):
            _, ours, peer, ratio, ours_ns, peer_ns, q1, q3 = line.split()
            pairs.append({"ours": ours, "pinocchio": peer, "ratio": float(ratio), "ours_ns": float(ours_ns),
                          "pinocchio_ns": float(peer_ns), "ratio_q1": float(q1), "ratio_q3": float(q3)})
        elif line.strip():
            name, ns = line.split()
            alone[name] = float(ns)
    return alone, pairs


def _parse(stdout: str) -> dict[str, float]:
    return {k: float(v) for k, v in (line.split() for line in stdout.splitlines() if line.strip())}
