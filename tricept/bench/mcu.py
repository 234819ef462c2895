"""Cortex-M4F as a target: ``tricept bench --target cortex-m4f`` and tests/bench/test_mcu.py.

The firmware (examples/cortex-m4f: startup, linker script, semihosting, the replay and the
function benchmark) is built with arm-none-eabi-gcc and the toolchain file
harness/cmake/cortex-m4f.cmake, in float and in double, and run under QEMU's mps2-an386
(Cortex-M4 with the single-precision FPU). What is measured:

* size: text/data/bss of every object of the generated code and of the core
  (arm-none-eabi-size), and what the replay firmware links of them (its link map);
* stack: the static frames of -fstack-usage, and high-water marks measured by stack painting in
  the firmware, for each generated function and for one control cycle (th_cldk_step +
  th_path_eval + th_ctrl_step, libm included); and the worst case of every public function
  (th_* of harness/include, the generated N_fn and N_fn_eval) from the call graph of
  -fcallgraph-info=su with the toolchain's libraries (tricept/bench/stack.py), which must be at
  least the measured marks;
* instructions: QEMU runs with ``-icount shift=6``, so its virtual clock advances exactly 64 ns
  per executed instruction; SysTick counts the 25 MHz processor clock of that virtual time, 1.6
  ticks per instruction. The firmware reads SysTick around each call, and around an empty
  reading and a block of exactly 1000 ``nop`` for calibration: instructions = (ticks - empty
  ticks) * 1000 / (nop ticks - empty ticks). Resolution: one tick, 0.625 instruction, per
  reading; the empty reading (the counter's call and return) is the same code each time;
* precision: the float objects must call no double soft-float helper and no double libm
  function (arm-none-eabi-nm -u); the replay's tau under QEMU are compared with a host build of
  the same source (double: to 1e-11; float: mostly bit-identical, 90 % within
  :data:`REPLAY_TOLERANCE`, see :func:`relative_error`), and float is compared with double.

The replay's records come from a host simulation of examples/cortex-m4f/replay.toml (the push
task, quicker; for another model the demo's push task placed for it, as quick):
:func:`record_replay` runs the closed loop of ``th_sim_run`` step by step through the harness
library (the same C for plant, sensors, CLDK, path and controller), records per cycle what the
sensors gave the controller (t, q, qdot, h), and checks that its tau are the simulation's.
"""

from __future__ import annotations

import ctypes as C
import hashlib
import math
import os
import re
import shutil
import struct
import subprocess
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from tricept.errors import RunError, TriceptError
from tricept.io.scenario import Scenario, load_scenario
from tricept.model import Model, load_model
from tricept.native.build import cache_root, harness_dir
from tricept.native.harness_lib import D6, CldkState, CtrlDiag, CtrlState, FrameMotion, Harness, as_ptr, load_harness
from tricept.native.sim_run import run_simulation, sim_config

INSTALL_HINT = "apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm"
TOOLS = ("arm-none-eabi-gcc", "arm-none-eabi-size", "arm-none-eabi-nm", "qemu-system-arm", "cmake", "cc")
REALS = ("float", "double")
ICOUNT_SHIFT = 6
SYSCLK_HZ = 25_000_000
# QEMU float against host float: relative_error below this for 90 % of the values (the rest differ
# by newlib's and glibc's last bits of sinf/cosf/atan2f, amplified by the control law; see
# examples/cortex-m4f/README.md, "Precision").
REPLAY_TOLERANCE = 1e-5
# relative_error's floor, per joint, as a fraction of that joint's largest |tau| over the run.
RELATIVE_FLOOR = 1e-2
N_CONFIG, N_FIELDS = 57, 19
FNBENCH_STATES = 4
QEMU_TIMEOUT_S = 300

# Double-precision code that must not appear in a float object: the soft-float helpers of the
# Arm run-time ABI and of libgcc, and libm's double functions.
DOUBLE_LIBM = {
    "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "exp", "exp2", "expm1", "log",
    "log2", "log10", "log1p", "pow", "sqrt", "cbrt", "hypot", "fabs", "floor", "ceil", "round", "lround", "trunc",
    "fmod", "remainder", "fma", "fmax", "fmin", "fdim", "copysign", "frexp", "ldexp", "modf", "sincos", "nearbyint",
    "rint", "lrint"}
# __aeabi_dadd, __aeabi_dcmpeq, __aeabi_d2f, __aeabi_f2d, __aeabi_i2d, ...; __adddf3, __extendsfdf2,
# __truncdfsf2, __fixdfsi, __floatsidf, ...
_DOUBLE_HELPER = re.compile(r"^__aeabi_(d[a-z0-9]+|[a-z0-9]+2d)$|^__[a-z]*df[a-z]*[0-9]?$")


class McuError(RunError):
    """A step of the Cortex-M4F build or run failed; the message names the command."""


# ------------------------------------------------------------------------------------------ paths and tools

def example_dir() -> Path:
    """examples/cortex-m4f of the source checkout (the firmware is not part of the wheel)."""
    here = Path(__file__).resolve().parent.parent.parent / "examples" / "cortex-m4f"
    if not (here / "CMakeLists.txt").is_file():
        raise McuError(f"the Cortex-M4F example is missing ({here}): --target cortex-m4f needs a source checkout")
    return here


def toolchain_file() -> Path:
    return harness_dir() / "cmake" / "cortex-m4f.cmake"


def missing_tools() -> list[str]:
    """The tools of :data:`TOOLS` that are not on PATH."""
    return [t for t in TOOLS if shutil.which(t) is None]


def _run(cmd: list, cwd: Path | None = None, timeout: float | None = None) -> subprocess.CompletedProcess:
    try:
        proc = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, timeout=timeout)
    except OSError as exc:
        raise McuError(f"cannot run {cmd[0]}: {exc.strerror or exc} ({INSTALL_HINT})") from None
    except subprocess.TimeoutExpired:
        raise McuError(f"{' '.join(map(str, cmd))}: no result within {timeout} s") from None
    if proc.returncode != 0:
        raise McuError(f"{' '.join(map(str, cmd))} exited with {proc.returncode}:\n{proc.stdout[-3000:]}\n"
                       f"{proc.stderr[-3000:]}")
    return proc


# ------------------------------------------------------------------------------------------ recording

@dataclass
class Replay:
    """The input of the replay firmware and what the host simulation made of it."""

    config: np.ndarray   # N_CONFIG values, the order of examples/cortex-m4f/replay.c
    records: np.ndarray  # (cycles, N_FIELDS): t, q (6), qdot (6), h (6)
    tau_sim: np.ndarray  # (cycles, 6): th_sim_run's tau
    tau_loop: np.ndarray  # (cycles, 6): the recording loop's tau (the same loop, step by step)


def replay_scenario_path() -> Path:
    return example_dir() / "replay.toml"


def _rot_to_quat(r: np.ndarray) -> np.ndarray:
    """th_rot_to_quat (harness/src/th_math.h), operation for operation, for a column-major r."""
    m00, m11, m22 = r[0], r[4], r[8]
    tr = m00 + m11 + m22
    if tr >= m00 and tr >= m11 and tr >= m22:
        s = 2 * math.sqrt(1 + tr)
        q = [0.25 * s, (r[5] - r[7]) / s, (r[6] - r[2]) / s, (r[1] - r[3]) / s]
    elif m00 >= m11 and m00 >= m22:
        s = 2 * math.sqrt(1 + m00 - m11 - m22)
        q = [(r[5] - r[7]) / s, 0.25 * s, (r[3] + r[1]) / s, (r[6] + r[2]) / s]
    elif m11 >= m22:
        s = 2 * math.sqrt(1 + m11 - m00 - m22)
        q = [(r[6] - r[2]) / s, (r[3] + r[1]) / s, 0.25 * s, (r[7] + r[5]) / s]
    else:
        s = 2 * math.sqrt(1 + m22 - m00 - m11)
        q = [(r[1] - r[3]) / s, (r[6] + r[2]) / s, (r[7] + r[5]) / s, 0.25 * s]
    if q[0] < 0:
        q = [-v for v in q]
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return np.array([v / n for v in q])


class _Loop:
    """th_sim_run's closed loop (harness/src/sim.c), one call at a time through the library."""

    def __init__(self, h: Harness):
        self.h, lib, name = h, h.lib, h.model.name
        p = C.POINTER(C.c_double)
        self.gen = {}
        for fn, n_args in (("ik", 2), ("jac_p_inv", 2), ("fk", 3), ("jac_e", 2)):
            f = getattr(lib, f"{name}_{fn}_eval")
            f.argtypes, f.restype = [p] * n_args, C.c_int
            self.gen[fn] = f
        lib.th_contact_wrench.argtypes = [C.c_void_p, p, p, C.c_double, p]
        lib.th_plant_accel.argtypes = [C.c_int, p, p, p, p, p]
        lib.th_contact_wrench.restype = lib.th_plant_accel.restype = C.c_int

    def call(self, fn: str, *arrays: np.ndarray) -> None:
        if self.gen[fn](*map(as_ptr, arrays)) != 0:
            raise McuError(f"the generated {fn} reported failure while recording")

    def check(self, status: int, what: str) -> None:
        self.h.check(status, what)

    def tool_contact(self, env, x, xdot, t):
        p_e, r_e, j = np.zeros(3), np.zeros(9), np.zeros(36)
        self.call("fk", x, p_e, r_e)
        self.call("jac_e", x, j)
        pdot = np.zeros(3)
        for i in range(3):
            acc = 0.0
            for k in range(6):
                acc += j[i + 6 * k] * xdot[k]
            pdot[i] = acc
        hw = np.zeros(6)
        self.check(self.h.lib.th_contact_wrench(C.byref(env), as_ptr(p_e), as_ptr(pdot), t, as_ptr(hw)), "contact")
        return p_e, r_e, hw

    def deriv(self, env, x, xdot, tau, t):
        _, _, hw = self.tool_contact(env, x, xdot, t)
        xddot = np.zeros(6)
        self.check(self.h.lib.th_plant_accel(0, as_ptr(x), as_ptr(xdot), as_ptr(tau), as_ptr(hw), as_ptr(xddot)),
                   "plant")
        return xdot.copy(), xddot

    def rk4(self, env, x, xdot, tau, t, hs):
        k1 = self.deriv(env, x, xdot, tau, t)
        k2 = self.deriv(env, x + 0.5 * hs * k1[0], xdot + 0.5 * hs * k1[1], tau, t + 0.5 * hs)
        k3 = self.deriv(env, x + 0.5 * hs * k2[0], xdot + 0.5 * hs * k2[1], tau, t + 0.5 * hs)
        k4 = self.deriv(env, x + hs * k3[0], xdot + hs * k3[1], tau, t + hs)
        x = x + hs / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        xdot = xdot + hs / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        return x, xdot


def record_replay(h: Harness, sc: Scenario) -> Replay:
    """Runs ``sc``'s closed loop as th_sim_run does, recording what the controller was given."""
    if any(sc.oscillation_position) or any(sc.oscillation_rotation):
        raise McuError("the replay evaluates th_path_eval only: a scenario with [target.oscillation] "
                       "cannot be replayed")
    cfg = sim_config(h, sc)
    loop, lib = _Loop(h), h.lib
    cycles = int(math.floor(cfg.duration / cfg.dt + 0.5))
    x, xdot = np.array(cfg.x0[:], dtype=float), np.zeros(6)
    p0, r0 = np.zeros(3), np.zeros(9)
    loop.call("fk", x, p0, r0)
    quat0 = _rot_to_quat(r0)
    target_p, target_quat = np.array(cfg.target_p[:]), np.array(cfg.target_quat[:])
    cldk, ctrl, desired, diag = CldkState(), CtrlState(), FrameMotion(), CtrlDiag()
    h.check(lib.th_cldk_init(C.byref(cldk), C.byref(cfg.cldk), as_ptr(x)), "cldk init")
    h.check(lib.th_path_eval(as_ptr(p0), as_ptr(quat0), as_ptr(target_p), as_ptr(target_quat), cfg.move_time, 0.0,
                             C.byref(desired)), "path")
    h.check(lib.th_ctrl_init(C.byref(ctrl), C.byref(cfg.ctrl), C.byref(desired)), "controller init")
    records, taus = [], []
    leg_offsets = np.array(h.model.calibration.leg_length_offsets)
    for k in range(cycles + 1):
        t = k * cfg.dt
        q_p, jinv = np.zeros(3), np.zeros(9)
        loop.call("ik", x, q_p)
        q_p -= leg_offsets  # the sensors' readings: th_cldk_step adds the calibration offsets back
        loop.call("jac_p_inv", x, jinv)
        qdot_p = np.array([jinv[i] * xdot[0] + jinv[i + 3] * xdot[1] + jinv[i + 6] * xdot[2] for i in range(3)])
        _, _, hw = loop.tool_contact(cfg.env, x, xdot, t)
        records.append(np.concatenate([[t], q_p, x[3:], qdot_p, xdot[3:], hw]))
        x_hat, xdot_hat, tau = D6(), D6(), D6()
        h.check(lib.th_cldk_step(C.byref(cldk), as_ptr(q_p), as_ptr(qdot_p), x_hat, xdot_hat), f"cldk at cycle {k}")
        x_hat[3:] = x[3:]
        xdot_hat[3:] = xdot[3:]
        h.check(lib.th_path_eval(as_ptr(p0), as_ptr(quat0), as_ptr(target_p), as_ptr(target_quat), cfg.move_time, t,
                                 C.byref(desired)), f"path at cycle {k}")
        h.check(lib.th_ctrl_step(C.byref(ctrl), x_hat, xdot_hat, as_ptr(hw), C.byref(desired), tau, C.byref(diag)),
                f"controller at cycle {k}")
        taus.append(np.array(tau[:]))
        if k < cycles:
            hs = cfg.dt / cfg.substeps
            for sub in range(cfg.substeps):
                x, xdot = loop.rk4(cfg.env, x, xdot, np.array(tau[:]), t + sub * hs, hs)
    columns, out = run_simulation(h, sc)
    tau_sim = out[:, [columns.index(f"tau{i}") for i in range(1, 7)]]
    tau_loop = np.array(taus)
    config = np.concatenate([
        [cfg.dt, cfg.move_time], p0, quat0, target_p, target_quat, np.array(cfg.x0[:3]),
        [cfg.cldk.variant, cfg.cldk.integrator, cfg.cldk.gain, cfg.cldk.min_rcond, cfg.cldk.check_limits],
        *[np.array(getattr(cfg.ctrl, f)[:]) for f in ("kp_position", "kd_position", "kp_orientation", "kd_orientation",
                                                    "mass", "damping", "stiffness", "rot_mass", "rot_damping",
                                                    "rot_stiffness")],
        [cfg.ctrl.min_rcond, cfg.ctrl.singular_policy, cfg.ctrl.damping_factor]])
    assert config.shape == (N_CONFIG,)
    replay = Replay(config, np.array(records), tau_sim, tau_loop)
    err = relative_error(tau_loop, tau_sim).max()
    if not err <= 1e-9:
        raise McuError(f"the recording loop does not reproduce th_sim_run (relative error {err:.2g}): "
                       "harness/src/sim.c and tricept/bench/mcu.py's _Loop have drifted apart")
    return replay


def write_records(path: Path, replay: Replay, real: str) -> Path:
    """The records file of examples/cortex-m4f/replay.c in ``real`` (float or double)."""
    dtype = np.dtype("<f4" if real == "float" else "<f8")
    head = b"TRREPLAY" + struct.pack("<5I", 1, dtype.itemsize, N_CONFIG, len(replay.records), N_FIELDS)
    path.write_bytes(head + replay.config.astype(dtype).tobytes() + replay.records.astype(dtype).tobytes())
    return path


def relative_error(a: np.ndarray, b: np.ndarray, floor: float = RELATIVE_FLOOR) -> np.ndarray:
    """|a - b| / max(|b|, s_j), per joint j, with s_j = ``floor`` * max over the run of |b_j|:
    a torque that passes through zero is compared with 1 % of its joint's range, not with 0."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = np.maximum(floor * np.abs(b).max(axis=0), np.finfo(float).tiny)
    return np.abs(a - b) / np.maximum(np.abs(b), scale)


def error_stats(a: np.ndarray, b: np.ndarray) -> dict[str, float]:
    """relative_error(a, b) over every cycle and joint: median, 90th percentile, max, and the
    fraction of values that are bit-identical."""
    e = relative_error(a, b)
    return {"median": float(np.median(e)), "p90": float(np.percentile(e, 90)), "max": float(e.max()),
            "identical": float(np.mean(np.asarray(a) == np.asarray(b)))}


# ------------------------------------------------------------------------------------------ building

@dataclass
class Build:
    dir: Path
    real: str
    target: str    # "m4f" or "host"
    warnings: list[str]

    @property
    def replay(self) -> Path:
        return self.dir / ("replay.elf" if self.target == "m4f" else "replay")


def build_flags(build_dir: Path) -> str:
    """The C flags a Release build in ``build_dir`` compiles with, from its CMakeCache.txt: the
    toolchain's target flags and the configuration's (harness/cmake/cortex-m4f-flags.cmake)."""
    cache = dict(re.findall(r"^(CMAKE_C_FLAGS(?:_RELEASE)?):STRING=(.*)$",
                            (Path(build_dir) / "CMakeCache.txt").read_text(), re.MULTILINE))
    flags = f"{cache.get('CMAKE_C_FLAGS', '')} {cache.get('CMAKE_C_FLAGS_RELEASE', '')}".split()
    return " ".join(f for f in flags if f != "-DNDEBUG")


def optimisation_flags(flags: str) -> str:
    """The optimisation part of :func:`build_flags` (``-O2 -fno-math-errno``), for a table's caption."""
    return " ".join(f for f in flags.split() if f.startswith("-O") or f.startswith("-fno-"))


def build_example(work: Path, real: str, target: str = "m4f", fnbench_table: Path | None = None,
                  jobs: int | None = None, generated: tuple[Path, str] | None = None,
                  targets: tuple[str, ...] = ()) -> Build:
    """Configures and builds examples/cortex-m4f into ``work/<target>-<real>`` (an existing
    build is brought up to date) against the committed generated_c/, or ``generated`` =
    (folder, model name); only ``targets`` (CMake targets) if given. For the Cortex-M4F the
    core and the generated code also get their call graphs (.ci files beside the objects,
    harness/cmake/callgraph-info.cmake). Warnings do not fail the build; they are returned."""
    build = Path(work) / f"{target}-{real}"
    if target == "m4f":
        # CMake reads a toolchain's per-configuration flags (cortex-m4f-flags.cmake) once, into the
        # cache: a build folder per version of those files, so that changed flags are never
        # measured under the old ones.
        stamp = hashlib.sha256(b"".join(f.read_bytes() for f in sorted((harness_dir() / "cmake").glob("cortex-m4f*.cmake"))))
        build = Path(work) / f"{target}-{real}-{stamp.hexdigest()[:8]}"
    flags = [f"-DTRICEPT_REAL={real}", "-DTRICEPT_WERROR=OFF"]
    if generated is not None:
        flags += [f"-DTRICEPT_GENERATED_DIR={Path(generated[0]).resolve()}"]
    if target == "m4f":
        flags += [f"-DCMAKE_TOOLCHAIN_FILE={toolchain_file()}", "-DCMAKE_BUILD_TYPE=Release",
                  f"-DCMAKE_PROJECT_tricept_INCLUDE={harness_dir() / 'cmake' / 'callgraph-info.cmake'}"]
    else:
        # The host build only computes reference numbers: -O0 compiles in a quarter of the time
        # and, without -ffast-math or contraction (-std=c99), rounds exactly as -O3 does.
        flags += ["-DTRICEPT_M4F_HOST=ON", "-DCMAKE_BUILD_TYPE=Debug", "-DCMAKE_C_FLAGS_DEBUG=-O0"]
    if fnbench_table is not None:
        flags.append(f"-DTRICEPT_M4F_FNBENCH_TABLE={Path(fnbench_table).resolve()}")
    log = _run(["cmake", "-S", example_dir(), "-B", build, *flags]).stderr
    proc = _run(["cmake", "--build", build, "--parallel", str(jobs or os.cpu_count() or 2),
                 *([] if not targets else ["--target", *targets])])
    text = log + proc.stdout + proc.stderr
    warnings = [line for line in text.splitlines() if "warning" in line.lower() and "Memory region" not in line]
    return Build(build, real, target, warnings)


def qemu_command(elf: Path, console: Path) -> list[str]:
    """QEMU for a firmware: semihosting on (files relative to the working directory), its console
    into the file ``console``, the instruction-exact virtual clock of -icount."""
    return ["qemu-system-arm", "-M", "mps2-an386", "-nographic", "-monitor", "none", "-serial", "none",
            "-chardev", f"file,id=semihosting,path={console}",
            "-semihosting-config", "enable=on,target=native,chardev=semihosting",
            "-icount", f"shift={ICOUNT_SHIFT},align=off,sleep=off", "-kernel", str(elf)]


def run_qemu(elf: Path, cwd: Path) -> str:
    """Runs a firmware to its semihosting exit; its console output (exit status 0 required)."""
    console = Path(cwd) / f"{Path(elf).stem}.console.txt"
    console.unlink(missing_ok=True)
    try:
        _run(qemu_command(elf, console.resolve()), cwd=cwd, timeout=QEMU_TIMEOUT_S)
    except McuError as exc:
        tail = console.read_text()[-2000:] if console.is_file() else ""
        raise McuError(f"{exc}\nfirmware console:\n{tail}") from None
    return console.read_text()


# ------------------------------------------------------------------------------------------ parsing

def _value(bits: str, real: str) -> float:
    raw = int(bits, 16)
    return struct.unpack("<f", raw.to_bytes(4, "little"))[0] if real == "float" else \
        struct.unpack("<d", raw.to_bytes(8, "little"))[0]


@dataclass
class Calibration:
    empty_ticks: int
    nop_ticks: int

    @property
    def instructions_per_tick(self) -> float:
        return 1000.0 / (self.nop_ticks - self.empty_ticks)

    def instructions(self, ticks) -> np.ndarray:
        return (np.asarray(ticks, dtype=float) - self.empty_ticks) * self.instructions_per_tick


def _calibration(lines: list[str]) -> Calibration:
    for line in lines:
        if line.startswith("calib "):
            _, empty, nops = line.split()
            cal = Calibration(int(empty), int(nops))
            expected = SYSCLK_HZ * (2 ** ICOUNT_SHIFT) * 1e-9
            if abs(1 / cal.instructions_per_tick - expected) > 0.01 * expected:
                raise McuError(f"SysTick counts {1 / cal.instructions_per_tick:.3f} ticks per instruction under "
                               f"-icount shift={ICOUNT_SHIFT}, expected {expected:.3f}: the counting method is broken")
            return cal
    raise McuError("the firmware printed no calibration line")


@dataclass
class ReplayRun:
    real: str
    tau: np.ndarray                 # (cycles, 6)
    ticks: np.ndarray | None = None  # (cycles, 4): cldk, path (with assembling x), ctrl, empty
    stack: np.ndarray | None = None  # (cycles,) bytes below the caller's stack pointer
    calibration: Calibration | None = None

    def instructions(self) -> dict[str, np.ndarray]:
        """Per cycle: cldk, path, ctrl and the whole cycle (each reading's overhead, the cycle's
        empty reading, removed)."""
        ipt = self.calibration.instructions_per_tick
        parts = {name: (self.ticks[:, i] - self.ticks[:, 3]) * ipt for i, name in enumerate(("cldk", "path", "ctrl"))}
        parts["cycle"] = parts["cldk"] + parts["path"] + parts["ctrl"]
        return parts


def parse_replay(stdout: str, real: str, measured: bool) -> ReplayRun:
    lines = stdout.splitlines()
    errors = [line for line in lines if line.startswith(("error", "input", "fault", "unexpected"))]
    if errors:
        raise McuError(f"the replay ({real}) failed: {errors[0]}")
    rows = [line.split() for line in lines if line.startswith("cycle ")]
    if not rows or not any(line.startswith("done ") for line in lines):
        raise McuError(f"the replay ({real}) printed no complete result:\n{stdout[-2000:]}")
    tau = np.array([[_value(b, real) for b in r[2:8]] for r in rows])
    run = ReplayRun(real, tau)
    if measured:
        run.ticks = np.array([[int(v) for v in r[8:12]] for r in rows])
        run.stack = np.array([int(r[12]) for r in rows])
        run.calibration = _calibration(lines)
    return run


def run_replay(build: Build, records_dir: Path) -> ReplayRun:
    """The replay of ``build`` on the records in ``records_dir`` (written by write_records)."""
    records = records_dir / f"replay_records_{build.real}.bin"
    if build.target == "m4f":
        return parse_replay(run_qemu(build.replay, records_dir), build.real, measured=True)
    return parse_replay(_run([build.replay, records], timeout=QEMU_TIMEOUT_S).stdout, build.real, measured=False)


# ------------------------------------------------------------------------------------------ objects

def library_objects(build: Build, library: str) -> list[Path]:
    found = sorted((build.dir / "harness" / "CMakeFiles" / f"{library}.dir").rglob("*.obj"))
    if not found:
        raise McuError(f"no objects of {library} in {build.dir}")
    return found


def _stem(obj: Path) -> str:
    return obj.name.split(".")[0]


def object_sizes(objs: list[Path]) -> dict[str, dict[str, int]]:
    out = {}
    for line in _run(["arm-none-eabi-size", "--format=berkeley", *objs]).stdout.splitlines()[1:]:
        text, data, bss, _dec, _hex, name = line.split(None, 5)
        out[_stem(Path(name))] = {"text": int(text), "data": int(data), "bss": int(bss)}
    return out


def stack_usage(objs: list[Path]) -> dict[str, dict[str, int]]:
    """-fstack-usage frames: object -> {function: bytes} (dynamic frames marked by a negative size)."""
    out = {}
    for obj in objs:
        su = obj.with_suffix(".su")
        frames = {}
        if su.is_file():
            for line in su.read_text().splitlines():
                where, size, kind = line.rsplit("\t", 2)
                # "file:line:col:name" with GCC's clone suffixes (.constprop, .isra) dropped
                name = where.rsplit(":", 1)[-1].split(".")[0]
                frames[name] = int(size) if kind.startswith("static") else -int(size)
        out[_stem(obj)] = frames
    return out


def symbol_sizes(obj: Path) -> dict[str, int]:
    """Bytes of each code symbol of an object (arm-none-eabi-nm -S), clone suffixes dropped."""
    out: dict[str, int] = {}
    for line in _run(["arm-none-eabi-nm", "-S", "--defined-only", obj]).stdout.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[2] in "tT":
            name = parts[3].split(".")[0]
            out[name] = out.get(name, 0) + int(parts[1], 16)
    return out


def double_offenders(objs: list[Path]) -> dict[str, list[str]]:
    """Per object, the undefined symbols that are double-precision helpers or double libm."""
    out = {}
    for obj in objs:
        undefined = [line.split()[-1] for line in _run(["arm-none-eabi-nm", "-u", obj]).stdout.splitlines()
                     if line.strip()]
        bad = sorted(s for s in undefined if s in DOUBLE_LIBM or _DOUBLE_HELPER.match(s))
        if bad:
            out[_stem(obj)] = bad
    return out


def linked_sizes(map_file: Path) -> dict[str, int]:
    """Bytes of code and read-only data that a firmware's link map takes from each archive
    (libtricept_core.a, libtricept_generated.a, libm.a, libc*.a, libgcc.a; objects: 'own')."""
    totals: dict[str, int] = {}
    text = map_file.read_text()
    start = text.find("Linker script and memory map")
    pattern = re.compile(r"^ (\.text\S*|\.rodata\S*)\s*\n?\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S+)", re.M)
    for m in pattern.finditer(text, start):
        size, origin = int(m.group(3), 16), m.group(4)
        lib = re.search(r"(lib[^/()]+\.a)\(", origin)
        key = lib.group(1) if lib else "own"
        totals[key] = totals.get(key, 0) + size
    return totals


def stack_bounds(build: Build, library: dict | None = None) -> dict:
    """The worst-case stack of every public function of ``build`` (an m4f build): the th_* of
    harness/include that the core defines and each generated N_fn and N_fn_eval, from the
    objects' call graphs and the toolchain's libraries (tricept/bench/stack.py).
    {function: stack.Bound}."""
    from tricept.bench import stack

    if library is None:
        library = stack.library_functions(stack.toolchain_libraries())
    try:
        return stack.stack_bounds(library_objects(build, "tricept_core"), library_objects(build, "tricept_generated"),
                                  harness_dir() / "include", library)
    except FileNotFoundError as exc:
        raise McuError(f"{exc}: build with -DCMAKE_PROJECT_tricept_INCLUDE=harness/cmake/callgraph-info.cmake") from None


def check_bounds(bounds: dict, measured: dict[str, int]) -> list[str]:
    """What contradicts the analysis: a public function without a finite bound, or a measured
    high-water mark above its static bound (measured: {function: bytes})."""
    bad = [f"{name}: no bound ({'; '.join(b.flags)})" for name, b in bounds.items() if b.bytes is None]
    for name, value in measured.items():
        bound = bounds[name].bytes if name in bounds else None
        if bound is not None and value > bound:
            bad.append(f"{name}: measured {value} B above the static bound {bound} B")
    return bad


# The functions of one control cycle of the replay firmware, measured together (cycle_stack_max).
CYCLE_FUNCTIONS = ("th_cldk_step", "th_path_eval", "th_ctrl_step")


# ------------------------------------------------------------------------------------------ per-function benchmark

def _inputs(model: Model, functions: dict, rng: np.random.Generator) -> dict[str, np.ndarray]:
    from tricept.model.sampling import function_inputs, random_configurations

    x = random_configurations(model, 1, rng, min_abs_sin_q5=0.1, margin=0.02)[0]
    from tricept.derive.regressor import base_parameters

    return function_inputs(x, functions["fk"], functions["ik"], rng, base_parameters(model).values)


def fnbench_table(model: Model, n_states: int = FNBENCH_STATES) -> tuple[str, dict]:
    """The C table of examples/cortex-m4f/fnbench.c for ``model``, and the CasADi outputs it
    should reproduce: {function: [(inputs, outputs) per state]}."""
    from tricept.codegen.table import build_function, function_specs

    specs = function_specs(model=model)
    functions = {s.suffix: build_function(model, s) for s in specs}
    rng = np.random.default_rng(11)
    states = [_inputs(model, functions, rng) for _ in range(n_states)]
    up = model.name.upper()
    max_ports = max(max(len(s.inputs), len(s.outputs)) for s in specs)
    max_out = max(sum(p.rows * p.cols for p in s.outputs) for s in specs)
    lines = [f"/* Written by tricept/bench/mcu.py for model '{model.name}': the generated functions and input states. */",
             "#ifndef FNBENCH_TABLE_H", "#define FNBENCH_TABLE_H", "", f'#include "{model.name}.h"',
             '#include "th_status.h"', "",
             f"#define FNBENCH_N_FUNCTIONS {len(specs)}", f"#define FNBENCH_N_STATES {n_states}",
             f"#define FNBENCH_MAX_OUT {max_out}", f"#define FNBENCH_SZ_ARG {up}_SZ_ARG_MAX",
             f"#define FNBENCH_SZ_RES {up}_SZ_RES_MAX", f"#define FNBENCH_SZ_IW {up}_SZ_IW_MAX",
             f"#define FNBENCH_SZ_W {up}_SZ_W_MAX", "",
             "typedef struct {", "  const char* name;",
             "  int (*fn)(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);",
             f"  int n_in, n_out, nnz_in[{max_ports}], nnz_out[{max_ports}], total_in;", "  const casadi_real* inputs;",
             "} fnbench_entry;", ""]
    expected = {}
    entries = []
    for s in specs:
        values, cases = [], []
        for st in states:
            ins = [np.asarray(st[p.name], dtype=float).ravel() for p in s.inputs]
            for p, v in zip(s.inputs, ins):
                if v.size != p.rows * p.cols:
                    raise McuError(f"fnbench: no input state for {s.suffix}'s {p.name}")
            outs = functions[s.suffix](*[v.reshape((p.rows, p.cols), order="F") for p, v in zip(s.inputs, ins)])
            outs = outs if isinstance(outs, (list, tuple)) else [outs]
            cases.append((ins, [np.array(o).ravel(order="F") for o in outs]))
            values += [v for arr in ins for v in arr]
        expected[s.suffix] = cases
        lines.append(f"static const casadi_real fnbench_in_{s.suffix}[] = {{")
        for i in range(0, len(values), 4):
            lines.append("    " + ", ".join(f"TH_R({v:.17e})" for v in values[i:i + 4]) + ",")
        lines.append("};")
        nnz_in = [p.rows * p.cols for p in s.inputs]
        nnz_out = [p.rows * p.cols for p in s.outputs]
        entries.append(f'    {{"{s.suffix}", {model.name}_{s.suffix}, {len(s.inputs)}, {len(s.outputs)}, '
                       f'{{{", ".join(map(str, nnz_in))}}}, {{{", ".join(map(str, nnz_out))}}}, {sum(nnz_in)}, '
                       f"fnbench_in_{s.suffix}}},")
    lines += ["", "static const fnbench_entry fnbench_entries[FNBENCH_N_FUNCTIONS] = {", *entries, "};", "",
              "#endif", ""]
    return "\n".join(lines), expected


@dataclass
class FnbenchRun:
    calibration: Calibration
    calls: dict  # function -> list of (state, instructions, stack bytes, outputs)


def parse_fnbench(stdout: str, real: str) -> FnbenchRun:
    lines = stdout.splitlines()
    bad = [line for line in lines if line.startswith(("fnerror", "fault", "unexpected"))]
    if bad or not any(line.startswith("done ") for line in lines):
        raise McuError(f"fnbench ({real}) failed: {(bad or [stdout[-2000:]])[0]}")
    cal = _calibration(lines)
    calls: dict = {}
    for line in lines:
        if line.startswith("fn "):
            _, name, state, ticks, empty, stack, *outs = line.split()
            ins = float(cal.instructions(int(ticks) - int(empty) + cal.empty_ticks))
            calls.setdefault(name, []).append((int(state), ins, int(stack), np.array([_value(o, real) for o in outs])))
    return FnbenchRun(cal, calls)


def max_deviation(run: FnbenchRun, expected: dict) -> dict[str, float]:
    """Per function, max |out - CasADi| / max(1, |CasADi|) over its states and outputs."""
    out = {}
    for name, cases in expected.items():
        worst = 0.0
        for (state, _ins, _stack, got), (_inp, want) in zip(run.calls[name], cases):
            w = np.concatenate(want)
            worst = max(worst, float(np.max(np.abs(got - w) / np.maximum(1.0, np.abs(w)))))
        out[name] = worst
    return out


# ------------------------------------------------------------------------------------------ the benchmark

def replay_scenario(model: Model) -> Scenario:
    """examples/cortex-m4f/replay.toml for the shipped model; for another, the demo's push task
    placed for it (tricept.io.placement.push_scenario) with replay.toml's duration and move time."""
    shipped = load_model()
    if model.sha256 == shipped.sha256:
        return load_scenario(replay_scenario_path(), model)
    from tricept.io.placement import push_scenario

    timing = load_scenario(replay_scenario_path(), shipped)
    return replace(push_scenario(model), duration=timing.duration, move_time=timing.move_time)


def prepare_replay(model: Model, work: Path, progress=lambda m: None) -> Replay:
    """Records the replay scenario and writes its records in float and double into ``work``."""
    scenario = replay_scenario(model)
    h = load_harness(model, progress)
    replay = record_replay(h, scenario)
    for real in REALS:
        write_records(work / f"replay_records_{real}.bin", replay, real)
    return replay


def run_mcu_bench(model_path: str | None, work: Path, progress=print) -> dict:
    """Everything of the module docstring, in float and in double: a JSON-ready dict."""
    missing = missing_tools()
    if missing:
        raise McuError(f"--target cortex-m4f needs {', '.join(missing)} on PATH ({INSTALL_HINT})")
    model = load_model(model_path)
    # One folder per model: builds of two models must not share objects.
    work = Path(work).resolve() / f"{model.name}-{model.sha256[:12]}"  # qemu runs in it: paths absolute
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    generated = None
    if model_path is not None:
        from tricept.codegen.generate import generate
        from tricept.codegen.tree import write_tree

        progress(f"[mcu] generating the C of model '{model.name}'")
        write_tree(generate(model).files, work / "generated_c")
        generated = (work / "generated_c", model.name)
    progress("[mcu] recording the replay from a host simulation (examples/cortex-m4f/replay.toml, or the demo's "
             "push task for another model)")
    replay = prepare_replay(model, work, progress)
    table, expected = fnbench_table(model)
    table_path = work / "fnbench" / "fnbench_table.h"
    table_path.parent.mkdir(exist_ok=True)
    table_path.write_text(table)
    result = {"model": model.name, "icount_shift": ICOUNT_SHIFT, "cycles": len(replay.records),
              "gcc": _run(["arm-none-eabi-gcc", "--version"]).stdout.splitlines()[0],
              "qemu": _run(["qemu-system-arm", "--version"]).stdout.splitlines()[0],
              "builds": {}}
    runs = {}
    from tricept.bench import stack

    library = stack.library_functions(stack.toolchain_libraries())
    result["stack_method"] = ("worst case over call paths of the sum of -fcallgraph-info=su frames; the toolchain's "
                              "libm, libc_nano and libgcc from their machine code; unknown callees "
                              f"{stack.UNKNOWN_BOUND} B each")
    for real in REALS:
        progress(f"[mcu] building the firmware ({real}) and the host replay ({real})")
        m4f = build_example(work, real, "m4f", table_path, generated=generated)
        result["flags"] = build_flags(m4f.dir)
        host = build_example(work, real, "host", generated=generated)
        progress(f"[mcu] running the replay and the function benchmark under QEMU ({real})")
        run = run_replay(m4f, work)
        runs[real] = run
        host_run = run_replay(host, work)
        fb = parse_fnbench(run_qemu(m4f.dir / "fnbench.elf", work), real)
        gen_objs, core_objs = library_objects(m4f, "tricept_generated"), library_objects(m4f, "tricept_core")
        sizes_gen, sizes_core = object_sizes(gen_objs), object_sizes(core_objs)
        frames = stack_usage(gen_objs + core_objs)
        bounds = stack_bounds(m4f, library)
        ins = run.instructions()
        deviation = max_deviation(fb, expected)
        functions = {}
        for name, calls in fb.calls.items():
            obj = f"{model.name}_{name}"
            own = frames.get(obj, {})
            symbols = symbol_sizes(next(o for o in gen_objs if _stem(o) == obj))
            functions[name] = {
                "instructions": [c[1] for c in calls], "stack_measured": max(c[2] for c in calls),
                # NAME -> NAME_f0, the chain fnbench calls (its callees in libm are not in .su files)
                "stack_static": sum(abs(own.get(k, 0)) for k in (obj, f"{obj}_f0")),
                # the worst case over its call paths, libm and libgcc included (tricept/bench/stack.py)
                "stack_bound": bounds[obj].bytes if obj in bounds else None,
                "size": sizes_gen.get(obj),
                # the evaluation itself (NAME, NAME_f0, NAME_eval), without CasADi's metadata functions
                "eval_text": sum(symbols.get(k, 0) for k in (obj, f"{obj}_f0", f"{obj}_eval")),
                "deviation_from_casadi": deviation[name]}
        result["builds"][real] = {
            "warnings": m4f.warnings + host.warnings,
            "functions": functions,
            "core": {"sizes": sizes_core, "frames": {k: v for k, v in frames.items() if k in sizes_core}},
            "totals": {"generated_text": sum(s["text"] for s in sizes_gen.values()),
                       "core_text": sum(s["text"] for s in sizes_core.values()),
                       "generated_data_bss": sum(s["data"] + s["bss"] for s in sizes_gen.values()),
                       "core_data_bss": sum(s["data"] + s["bss"] for s in sizes_core.values())},
            "linked": linked_sizes(m4f.dir / "replay.map"),
            # fnbench calls every generated function: what the whole model costs in flash
            "linked_every_function": linked_sizes(m4f.dir / "fnbench.map"),
            "cycle": {k: {"median": float(np.median(v)), "max": float(np.max(v)), "min": float(np.min(v))}
                      for k, v in ins.items()},
            "cycle_stack_max": int(run.stack.max()),
            "cycle_stack_bound": _max_bound(bounds, CYCLE_FUNCTIONS),
            "stack_bounds": {name: b.to_json() for name, b in bounds.items()},
            "stack_problems": check_bounds(bounds, {**{f"{model.name}_{n}": f["stack_measured"]
                                                       for n, f in functions.items()}}) +
                              ([] if _max_bound(bounds, CYCLE_FUNCTIONS) is None
                               or int(run.stack.max()) <= _max_bound(bounds, CYCLE_FUNCTIONS) else
                               [f"control cycle: measured {int(run.stack.max())} B above the static bound "
                                f"{_max_bound(bounds, CYCLE_FUNCTIONS)} B"]),
            "double_offenders": double_offenders(gen_objs + core_objs) if real == "float" else {},
            "state_bytes": state_sizes(real, work),
            "qemu_vs_host": error_stats(run.tau, host_run.tau),
            "calibration": {"empty_ticks": run.calibration.empty_ticks, "nop_ticks": run.calibration.nop_ticks,
                            "instructions_per_tick": run.calibration.instructions_per_tick},
        }
    result["float_vs_double"] = error_stats(runs["float"].tau, runs["double"].tau)
    result["double_vs_simulation"] = error_stats(runs["double"].tau, replay.tau_sim)
    result["wall_s"] = time.perf_counter() - t0
    return result


# The structures a controller keeps (or fills) per robot, whose sizes the budget reports.
STATE_TYPES = ("th_cldk_state", "th_ctrl_state", "th_ctrl_params", "th_ctrl_diag")


def state_sizes(real: str, work: Path) -> dict[str, int]:
    """``sizeof`` of each of ``STATE_TYPES`` on the Cortex-M4F (Arm EABI) in precision ``real``,
    read from the symbol sizes of an object that defines one of each."""
    from tricept.bench.stack import M4F_FLAGS

    src = Path(work) / f"state_sizes_{real}.c"
    src.write_text('#include "th_cldk.h"\n#include "th_ctrl.h"\n'
                   + "".join(f"{t} tricept_sizeof_{t};\n" for t in STATE_TYPES))
    obj = src.with_suffix(".o")
    _run(["arm-none-eabi-gcc", *M4F_FLAGS, "-std=c99",
          f"-Dcasadi_real={real}", "-fno-common", "-I", str(harness_dir() / "include"), "-c", str(src), "-o", str(obj)])
    sizes = {}
    for line in _run(["arm-none-eabi-nm", "-S", str(obj)]).stdout.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[3].startswith("tricept_sizeof_"):
            sizes[parts[3][len("tricept_sizeof_"):]] = int(parts[1], 16)
    if sorted(sizes) != sorted(STATE_TYPES):
        raise McuError(f"cannot read the sizes of {', '.join(STATE_TYPES)} from {obj}")
    return sizes


def _max_bound(bounds: dict, names) -> int | None:
    values = [bounds[n].bytes for n in names if n in bounds]
    return None if not values or any(v is None for v in values) else max(values)


def format_stack_table(result: dict) -> list[str]:
    """The worst-case stack of every public function, float and double, and its deepest path
    (the float build's; libm, libgcc and libc frames included)."""
    b = {real: result["builds"][real]["stack_bounds"] for real in REALS}
    names = list(dict.fromkeys([*b["float"], *b["double"]]))
    lines = ["", "  worst-case stack of the public functions (call graph of -fcallgraph-info=su, the toolchain's "
             "libraries from their machine code):",
             f"  {'function':<38} {'float':>6} {'double':>6}  deepest path (float)"]

    def cell(real, name):
        v = b[real].get(name)
        return "-" if v is None else ("unbnd" if v["bytes"] is None else str(v["bytes"]))

    for name in names:
        f = b["float"].get(name) or b["double"][name]
        lines.append(f"  {name:<38} {cell('float', name):>6} {cell('double', name):>6}  "
                     + " > ".join(f"{p} {fr}" for p, fr in zip(f["path"], f["frames"])))
    flagged = {(real, name): v for real in REALS for name, v in b[real].items()
               if v["recursion"] or v["dynamic"] or v["bounded_dynamic"] or v["unknown"] or v["indirect"]}
    notes = sorted({f"{name}: " + ", ".join(k + " " + ", ".join(map(str, v[k])) for k in
                                           ("recursion", "dynamic", "bounded_dynamic", "indirect", "unknown") if v[k])
                    for (real, name), v in flagged.items()})
    lines.append("  flags: " + ("none (no recursion, no dynamic frame, no indirect call, every callee's frame known)"
                                if not notes else ""))
    lines += [f"    {n}" for n in notes]
    for real in REALS:
        r = result["builds"][real]
        held = sum(1 for f in r["functions"].values()
                   if f["stack_bound"] is not None and f["stack_measured"] <= f["stack_bound"])
        lines.append(f"  {real}: control cycle measured {r['cycle_stack_max']} B <= bound {r['cycle_stack_bound']} B "
                     f"(max of {', '.join(CYCLE_FUNCTIONS)}); generated functions: measured <= bound for "
                     f"{held} of {len(r['functions'])}")
        lines += [f"  {real}: PROBLEM {p}" for p in r["stack_problems"]]
    return lines


TARGETS_M4F = (("text generated + core, float, all objects (bytes)", 40 * 1024),
               ("text generated + core, float, linked, every function (bytes)", 40 * 1024),
               ("stack of one control cycle, float, measured (bytes)", 2048),
               ("instructions per control cycle, float (median)", 15000),
               ("worst-case stack of th_dk_all, float and double (bytes)", 4096))


def _stats(e: dict) -> str:
    return (f"median {e['median']:.1e}, p90 {e['p90']:.1e}, max {e['max']:.1e}, "
            f"{100 * e['identical']:.0f} % bit-identical")


def format_mcu_table(result: dict) -> str:
    lines = [f"tricept bench --target cortex-m4f: model '{result['model']}', {result['gcc']}, {result['qemu']}",
             f"  flags: {result['flags']}",
             f"  instructions: QEMU -icount shift={result['icount_shift']} and SysTick (calibrated on 1000 nop); "
             f"{result['cycles']} replayed control cycles"]
    for real in REALS:
        b = result["builds"][real]
        lines += ["", f"  {real}:",
                  f"  {'function':<21} {'instr':>6} {'..max':>6} {'text':>6} {'eval':>6} {'data':>4} {'bss':>3} "
                  f"{'stk su':>6} {'stk hw':>6} {'stk wc':>6} {'vs CasADi':>9}"]
        for name, f in b["functions"].items():
            s = f["size"] or {"text": 0, "data": 0, "bss": 0}
            lines.append(f"  {name:<21} {min(f['instructions']):>6.0f} {max(f['instructions']):>6.0f} {s['text']:>6} "
                         f"{f['eval_text']:>6} {s['data']:>4} {s['bss']:>3} {f['stack_static']:>6} "
                         f"{f['stack_measured']:>6} {str(f['stack_bound']):>6} {f['deviation_from_casadi']:>9.1e}")
        lines.append(f"  {'core object':<21} {'text':>6} {'data':>6} {'bss':>6}  largest frame (-fstack-usage)")
        for obj, s in b["core"]["sizes"].items():
            frames = b["core"]["frames"].get(obj, {})
            big = max(frames.items(), key=lambda kv: abs(kv[1]), default=("-", 0))
            lines.append(f"  {obj:<21} {s['text']:>6} {s['data']:>6} {s['bss']:>6}  {abs(big[1])} B {big[0]}")
        t = b["totals"]
        lines.append(f"  text of all objects: generated {t['generated_text']} B + core {t['core_text']} B = "
                     f"{t['generated_text'] + t['core_text']} B; "
                     f"data+bss {t['generated_data_bss'] + t['core_data_bss']} B")
        lines.append("  linked into the replay firmware (code + rodata): "
                     + ", ".join(f"{k} {v} B" for k, v in sorted(b["linked"].items())))
        lines.append("  linked into fnbench (every generated function; CasADi's metadata functions dropped): "
                     + ", ".join(f"{k} {v} B" for k, v in sorted(b["linked_every_function"].items())))
        c = b["cycle"]
        lines.append(f"  control cycle: {c['cycle']['median']:.0f} instructions median ({c['cycle']['min']:.0f}.."
                     f"{c['cycle']['max']:.0f}): th_cldk_step {c['cldk']['median']:.0f}, th_path_eval "
                     f"{c['path']['median']:.0f}, th_ctrl_step {c['ctrl']['median']:.0f}; stack high-water "
                     f"{b['cycle_stack_max']} B")
        lines.append(f"  tau, QEMU vs host {real}: {_stats(b['qemu_vs_host'])}")
        if real == "float":
            off = b["double_offenders"]
            lines.append("  double code in float objects: " + ("none" if not off else
                         "; ".join(f"{k}: {', '.join(v)}" for k, v in off.items())))
        if b["warnings"]:
            lines.append(f"  {len(b['warnings'])} compiler warnings, first: {b['warnings'][0].strip()}")
    lines += ["", f"  tau, float vs double (QEMU): {_stats(result['float_vs_double'])}",
              f"  tau, double replay vs the simulation: {_stats(result['double_vs_simulation'])}",
              f"  relative error: |a - b| / max(|b|, {RELATIVE_FLOOR:g} * max over the run of |b| of that joint)"]
    lines += format_stack_table(result)
    f = result["builds"]["float"]
    measured = (f["totals"]["generated_text"] + f["totals"]["core_text"],
                f["linked_every_function"].get("libtricept_generated.a", 0) + f["linked"].get("libtricept_core.a", 0),
                f["cycle_stack_max"], f["cycle"]["cycle"]["median"],
                max(result["builds"][r]["stack_bounds"].get("th_dk_all", {}).get("bytes") or math.inf for r in REALS))
    lines += ["", "  targets:"]
    lines += [f"  {name:<54} {value:>8.0f}  {'<=' if value <= bar else '> '} {bar}"
              for (name, bar), value in zip(TARGETS_M4F, measured)]
    lines.append(f"  wall time {result['wall_s']:.1f} s")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """``python -m tricept.bench.mcu [--work DIR] [--json FILE]``: the benchmark, until ``tricept
    bench --target cortex-m4f`` calls it; ``python -m tricept.bench.mcu records DIR``: only the
    replay's records and fnbench's table, for building and running the example by hand."""
    import argparse
    import json

    ap = argparse.ArgumentParser(prog="python -m tricept.bench.mcu")
    ap.add_argument("what", nargs="?", choices=["bench", "records"], default="bench")
    ap.add_argument("dir", nargs="?", type=Path, help="records: the folder to write into")
    ap.add_argument("--model", default=None)
    ap.add_argument("--work", type=Path, default=None, help="build folder (default: $TRICEPT_CACHE/mcu-bench)")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    try:
        if args.what == "records":
            out = args.dir or Path(".")
            out.mkdir(parents=True, exist_ok=True)
            model = load_model(args.model)
            prepare_replay(model, out, print)
            (out / "fnbench_table.h").write_text(fnbench_table(model)[0])
            print(f"wrote {out}/replay_records_float.bin, replay_records_double.bin and fnbench_table.h")
            return 0
        result = run_mcu_bench(args.model, args.work or cache_root() / "mcu-bench", print)
    except TriceptError as exc:
        for line in exc.lines():
            print(f"error: {line}")
        return exc.exit_code
    print(format_mcu_table(result))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
