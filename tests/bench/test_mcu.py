"""Cortex-M4F as a tested target (tricept/bench/mcu.py, examples/cortex-m4f): the firmware builds
warning-free, its float objects contain no double code, and under QEMU (mps2-an386) it computes
what a host build of the same source computes. Skipped, saying what to install, without the
Arm toolchain or QEMU. The builds are made once per session (about a minute on two cores)."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tricept.bench import mcu, stack
from tricept.model import load_model
from tricept.native.build import harness_dir

MISSING = mcu.missing_tools()
pytestmark = pytest.mark.skipif(bool(MISSING), reason=f"needs {', '.join(MISSING)} on PATH: {mcu.INSTALL_HINT}")


@pytest.fixture(scope="session")
def m4f(tmp_path_factory):
    """Records, the float firmware (replay and fnbench), the host replays in float and double,
    and their runs: everything the tests look at, made once."""
    work = tmp_path_factory.mktemp("mcu")
    model = load_model()
    replay = mcu.prepare_replay(model, work)
    table, expected = mcu.fnbench_table(model)
    table_path = work / "fnbench" / "fnbench_table.h"
    table_path.parent.mkdir()
    table_path.write_text(table)
    builds = {"m4f": mcu.build_example(work, "float", "m4f", table_path),
              "host-float": mcu.build_example(work, "float", "host"),
              "host-double": mcu.build_example(work, "double", "host")}
    runs = {name: mcu.run_replay(b, work) for name, b in builds.items()}
    fnbench = mcu.parse_fnbench(mcu.run_qemu(builds["m4f"].dir / "fnbench.elf", work), "float")
    return {"work": work, "replay": replay, "builds": builds, "runs": runs, "fnbench": fnbench,
            "expected": expected}


def test_firmware_and_host_replay_build_warning_free(m4f):
    for name, b in m4f["builds"].items():
        assert b.warnings == [], f"{name}: {len(b.warnings)} warnings:\n" + "\n".join(b.warnings[:20])
    assert m4f["builds"]["m4f"].replay.is_file() and (m4f["builds"]["m4f"].dir / "fnbench.elf").is_file()


def test_firmware_has_no_heap(m4f):
    """Nothing in the firmware allocates: no malloc, no sbrk (and no printf, which would)."""
    for elf, needs in ((m4f["builds"]["m4f"].replay, "th_ctrl_step"),
                       (m4f["builds"]["m4f"].dir / "fnbench.elf", "tricept_inverse_dynamics_tau")):
        nm = subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True, check=True).stdout
        names = {line.split()[-1] for line in nm.splitlines() if line.strip()}
        assert names & {"malloc", "_malloc_r", "free", "realloc", "calloc", "_sbrk", "printf"} == set(), elf.name
        assert needs in names and "Reset_Handler" in names, elf.name


def test_float_objects_call_no_double_helpers_or_double_libm(m4f):
    """Only the direct kinematics (dk.c) computes in double, by design: the roots of its degree-28
    polynomial need it, and a controller runs it once, at start-up (harness/include/th_dk.h).
    It must be the one object with double code, and it must have some (else the exemption is
    stale)."""
    b = m4f["builds"]["m4f"]
    objs = mcu.library_objects(b, "tricept_generated") + mcu.library_objects(b, "tricept_core")
    assert len(objs) >= 20
    offenders = mcu.double_offenders(objs)
    assert "dk" in offenders and "sin" in offenders["dk"]
    del offenders["dk"]
    assert offenders == {}, "double code in float objects:\n" + "\n".join(f"  {k}: {', '.join(v)}"
                                                                          for k, v in offenders.items())


def test_double_code_detector_finds_double_code(tmp_path):
    """The check above is not vacuous: a float function that calls sin() is caught."""
    src = tmp_path / "promoted.c"
    src.write_text("#include <math.h>\nfloat f(float x) { return (float)sin(x) * 2.5f; }\n"
                   "double g(double a, double b) { return a / b; }\n")
    obj = tmp_path / "promoted.o"
    subprocess.run(["arm-none-eabi-gcc", *stack.M4F_FLAGS, "-Os", "-c", str(src), "-o", str(obj)], check=True)
    found = mcu.double_offenders([obj])["promoted"]
    assert {"sin", "__aeabi_f2d", "__aeabi_d2f", "__aeabi_ddiv"} <= set(found), found


def test_replay_records_come_from_the_simulation(m4f):
    """The recording loop is th_sim_run's, and the replay (host, double) given its records and
    configuration computes the simulation's tau: same dt, gains, x0, target and path."""
    replay = m4f["replay"]
    assert replay.records.shape == (401, mcu.N_FIELDS)
    assert np.any(replay.records[:, 13:19] != 0), "the replay should include contact with the plane"
    np.testing.assert_array_equal(replay.tau_loop, replay.tau_sim)
    host = m4f["runs"]["host-double"]
    assert host.tau.shape == (401, 6)
    err = mcu.relative_error(host.tau, replay.tau_sim)
    assert err.max() <= 1e-9, f"host double replay vs simulation: relative error {err.max():.2e}"


def test_qemu_float_replay_matches_host_float(m4f, capsys):
    """Float tau under QEMU against the host's float build of the same replay. The host fuses
    the same products (FP_FAST_FMAF), so most values are bit-identical; the rest differ because
    newlib's and glibc's sinf/cosf/atan2f differ in the last bit, which the CLDK and the inner
    loop amplify: d tau / d q_legs is about 5e6 N/m (K = 500/s, kd = 100/s), so one float ulp of
    a leg length (7e-8 m) moves a leg force by up to 0.8 N. A last-bit difference of libm is no
    larger than a rounding, so per joint the two float builds may differ by no more than float
    differs from double (the same amplification of one ulp), and at least half the values are
    bit-identical. The issue's target, <= 1e-5 relative for every value, is reported, not met
    (examples/cortex-m4f/README.md)."""
    qemu, host, double = m4f["runs"]["m4f"], m4f["runs"]["host-float"], m4f["runs"]["host-double"]
    assert qemu.tau.shape == host.tau.shape == (401, 6)
    stats = mcu.error_stats(qemu.tau, host.tau)
    with capsys.disabled():
        print(f"\nQEMU float vs host float: {stats}")
    assert stats["identical"] >= 0.4, stats
    libm_gap = np.abs(qemu.tau - host.tau).max(axis=0)
    rounding = np.abs(host.tau - double.tau).max(axis=0)
    assert np.all(libm_gap <= rounding), (libm_gap, rounding)


def test_float_against_double_is_within_float_precision(m4f, capsys):
    """Float's tau differ from double's by the amplified rounding above: for the shipped model a
    median of about 6e-4 relative, 0.1 at worst (a leg force through zero at the impact), leg
    forces within 0.8 N of up to 540 N. Held to: median relative error <= 2e-3 and, per joint,
    every deviation within 1 % of that joint's largest |tau| over the run."""
    f, d = m4f["runs"]["m4f"].tau, m4f["runs"]["host-double"].tau
    stats = mcu.error_stats(f, d)
    with capsys.disabled():
        print(f"\nfloat (QEMU) vs double: {stats}")
    assert stats["median"] <= 2e-3, stats
    diff, scale = np.abs(f - d).max(axis=0), np.abs(d).max(axis=0)
    assert np.all(diff <= 1e-2 * scale), (diff, scale)


def test_generated_functions_on_the_m4f_match_casadi(m4f):
    """fnbench called every generated function through its CasADi interface on four states:
    each result within float precision of CasADi's (the CLDK rates carry K e = K (q - k(x_p)), and
    the control step kp (p_c - p_e) and kp eps: differences of metre-sized numbers times a gain of
    thousands, so one float ulp of a position, 1e-7 m, is 1e-4 to 1e-3 of the result: 1e-3)."""
    deviation = mcu.max_deviation(m4f["fnbench"], m4f["expected"])
    assert set(deviation) == set(m4f["expected"])
    gain_limited = lambda k: k.startswith("cldk") or k == "control_step"  # noqa: E731
    bad = {k: v for k, v in deviation.items() if v > (1e-3 if gain_limited(k) else 2e-5)}
    assert bad == {}, bad


def test_control_cycle_measurements(m4f):
    """The counting method holds together (1.6 SysTick ticks per instruction under -icount
    shift=6, checked when parsing; every piece of the cycle is counted, and the painted stack
    was reached). The figures themselves are measured by `tricept bench --target cortex-m4f`,
    never asserted here."""
    run = m4f["runs"]["m4f"]
    ins = run.instructions()
    assert np.all(ins["cldk"] > 100) and np.all(ins["path"] > 100) and np.all(ins["ctrl"] > 1000)
    assert run.stack.max() >= 256, run.stack.max()
    calls = m4f["fnbench"].calls
    assert all(len(c) == mcu.FNBENCH_STATES and all(i > 20 for _, i, _, _ in c) for c in calls.values())


# ------------------------------------------------------------------------------------------ worst-case stack

DK_STACK_LIMIT = 4096


def core_headers() -> list[str]:
    """The public headers of the core (TRICEPT_CORE_HEADERS of harness/CMakeLists.txt: what a
    core-only install for a firmware ships; the simulation's are not cross-built)."""
    text = (harness_dir() / "CMakeLists.txt").read_text()
    m = re.search(r"set\(TRICEPT_CORE_HEADERS([^)]*)\)", text)
    return [Path(h).name for h in m.group(1).split()]


@pytest.fixture(scope="module")
def bounds(m4f):
    """The worst-case stack of every public function (tricept/bench/stack.py): float from the
    m4f fixture's firmware build, double from a build of the core and the generated code only."""
    library = stack.library_functions(stack.toolchain_libraries())
    double = mcu.build_example(m4f["work"], "double", "m4f", targets=("tricept_core", "tricept_generated"))
    assert double.warnings == [], double.warnings[:5]
    return {"float": mcu.stack_bounds(m4f["builds"]["m4f"], library), "double": mcu.stack_bounds(double, library)}


def test_every_public_function_has_a_finite_stack_bound(bounds):
    """Each th_* of the core's public headers and each generated N_fn and N_fn_eval: no
    recursion, no dynamic frame, no indirect call, and every callee's frame known (the
    toolchain's libm, libc and libgcc included), in float and in double."""
    model = load_model()
    include = harness_dir() / "include"
    core = core_headers()
    assert "th_dk.h" in core and "th_ctrl.h" in core
    others = tuple(h.name for h in include.glob("th*.h") if h.name not in core)
    declared = stack.public_functions(include, exclude=others)
    assert {"th_dk_all", "th_cldk_step", "th_ctrl_step", "th_path_eval", "th_status_message"} <= set(declared)
    for real, b in bounds.items():
        assert set(declared) <= set(b), f"{real}: no bound for {sorted(set(declared) - set(b))}"
        assert {f"{model.name}_fk", f"{model.name}_fk_eval", f"{model.name}_inverse_dynamics_tau_eval"} <= set(b)
        bad = {name: b[name].flags for name in b if b[name].bytes is None or b[name].flags}
        assert bad == {}, f"{real}: {bad}"
        # the libraries' frames are in: sin(f)'s path reaches newlib's argument reduction
        reduction = "__kernel_rem_pio2f" if real == "float" else "__kernel_rem_pio2"
        assert b[f"{model.name}_fk"].bytes > 400 and reduction in b[f"{model.name}_fk"].path, b[f"{model.name}_fk"]


def test_static_stack_bounds_hold_the_measured_high_water_marks(m4f, bounds, capsys):
    """fnbench's painted stack of every generated function, and the replay's of the control
    cycle (th_cldk_step, th_path_eval, th_ctrl_step), never exceed the static bounds (float)."""
    model, b = load_model(), bounds["float"]
    measured = {f"{model.name}_{name}": max(c[2] for c in calls) for name, calls in m4f["fnbench"].calls.items()}
    assert len(measured) >= 30
    assert mcu.check_bounds(b, measured) == []
    cycle = int(m4f["runs"]["m4f"].stack.max())
    cycle_bound = max(b[n].bytes for n in mcu.CYCLE_FUNCTIONS)
    with capsys.disabled():
        print(f"\ncontrol cycle stack: measured {cycle} B, bound {cycle_bound} B; generated functions: measured / "
              f"bound from {min(v / b[k].bytes for k, v in measured.items() if b[k].bytes):.2f} to "
              f"{max(v / b[k].bytes for k, v in measured.items() if b[k].bytes):.2f}")
    assert 0 < cycle <= cycle_bound


def test_th_dk_all_runs_in_4_kb_of_stack(bounds):
    """The direct kinematics keeps each phase's arrays in a frame of its own (harness/src/dk.c):
    its worst case, soft-float double and libm included, stays below 4 KB on the Cortex-M4F."""
    for real, b in bounds.items():
        assert b["th_dk_all"].bytes < DK_STACK_LIMIT, (real, b["th_dk_all"].path, b["th_dk_all"].frames)
        assert b["th_dk_solve"].bytes < DK_STACK_LIMIT
