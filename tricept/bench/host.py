"""``tricept bench``: speed and size of the generated code, against Pinocchio, in one run.

Everything timed is native: the generated C and Pinocchio's C++ (header-only, so both are
compiled here with the same flags) run on the same pool of input states. Timings are medians
of several >= 0.2 s batches; only ratios measured in one run are meaningful on a noisy machine.
No timing is ever asserted in tests.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from tricept.bench.common import (CFLAGS, CXXFLAGS, PINOCCHIO_DEFINES, BenchError, _cmeel_prefix, _parse,  # noqa: F401
                                  _parse_pairs, _run, _run_clean)
from tricept.bench.exact import run_exact_anchor
from tricept.codegen.config import CodegenConfig
from tricept.codegen.generate import generate
from tricept.codegen.table import build_function, function_specs
from tricept.codegen.tree import write_tree
from tricept.derive.regressor import base_parameters
from tricept.io.provenance import machine, measured_stamp
from tricept.model import Model, load_model, pose
from tricept.model.sampling import random_configurations
from tricept.native.build import harness_dir
from tricept.native.harness_lib import TH_MAX_BASE_PARAMS

# The Pinocchio-on-CasADi generator (harness/bench/pincg_generate.cpp) is a one-off tool per model:
# its speed does not matter, only the C it writes, which is compiled with CFLAGS.
PINCG_GENERATOR_FLAGS = ["-std=c++17", "-O1", "-DNDEBUG"]
# The peer's outputs must match ours to this, relative to the largest entry of each output.
PINCG_TOLERANCE = 1e-10
POOL = 256
# The benchmark's own C is held to the harness's standard: any warning fails the run.
WARNINGS = ["-Wall", "-Wextra", "-pedantic"]
HARNESS_CORE = ("status.c", "th_model.c", "dk.c", "cldk.c", "path.c", "controller.c", "ctrl_fused.c", "ctrl_separate.c")  # harness/src

_OPS = {
    "add": ("OP_ADD", "OP_SUB", "OP_NEG"),
    "mul": ("OP_MUL", "OP_SQ", "OP_TWICE"),
    "div": ("OP_DIV", "OP_INV"),
    "sqrt": ("OP_SQRT",),
    "trig": ("OP_SIN", "OP_COS", "OP_TAN", "OP_ASIN", "OP_ACOS", "OP_ATAN", "OP_ATAN2"),
}
_NOT_FLOPS = ("OP_CONST", "OP_INPUT", "OP_OUTPUT", "OP_PARAMETER")


@dataclass
class FunctionFigures:
    name: str
    ns: float | None = None
    instructions: int = 0
    flops: dict = field(default_factory=dict)
    work: dict = field(default_factory=dict)
    object_bytes: int = 0


def op_counts(f: ca.Function) -> dict[str, int]:
    """Floating-point operations of an SX Function by kind; "other" is comparisons, if_else, ..."""
    by_code = {getattr(ca, name): kind for kind, names in _OPS.items() for name in names if hasattr(ca, name)}
    skip = {getattr(ca, n) for n in _NOT_FLOPS if hasattr(ca, n)}
    counts = {k: 0 for k in (*_OPS, "other")}
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        if op in skip:
            continue
        counts[by_code.get(op, "other")] += 1
    return counts


MIN_POOL_RCOND = 1e-2  # 100 times the CLDK's default min_rcond


def _states(model: Model, functions: dict[str, ca.Function]) -> np.ndarray:
    rng = np.random.default_rng(42)
    # A margin inside the limits: the harness states are set 1 mm off these configurations.
    # And off the parallel singular set: the CLDK refuses a state whose J_p^-1 has a reciprocal
    # condition below its min_rcond (1e-4); a wide-stroke model's limits reach close to it.
    xs = random_configurations(model, 4 * POOL, rng, min_abs_sin_q5=0.1, margin=0.02)
    xs = np.array([x for x in xs if pose.rcond(pose.jac_p_inv(model.geometry, x[:3])) >= MIN_POOL_RCOND][:POOL])
    if len(xs) < POOL:
        raise BenchError(f"{model.name}: fewer than {POOL} of {4 * POOL} random states have a J_p^-1 reciprocal "
                         f"condition of at least {MIN_POOL_RCOND}")
    base = base_parameters(model).values
    rows = []
    for x in xs:
        p, r = (np.array(v) for v in functions["fk"](x))
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        a = rng.normal(size=(3, 3))
        pi_b = np.zeros(TH_MAX_BASE_PARAMS)
        pi_b[:len(base)] = base * rng.uniform(0.9, 1.1, len(base))
        rows.append(np.concatenate([x, rng.uniform(-1, 1, 6), rng.uniform(-5, 5, 6), p.ravel(),
                                    r.ravel(order="F"), quat, (a @ a.T + np.eye(3)).ravel(order="F"),
                                    rng.uniform(-100, 100, 6), pi_b]))
    return np.array(rows)


def _pinocchio_params(model: Model) -> str:
    lines = [" ".join(repr(v) for v in model.gravity), repr(model.geometry.wrist_offset)]
    for name in ("gimbal", "sleeve", "platform"):
        b = model.body(name)
        lines.append(" ".join(repr(v) for v in (b.mass, *b.com, *b.inertia)))
    for b in model.geometry.platform_joints:
        lines.append(" ".join(repr(v) for v in (model.legs.piston_mass, *b, 0, 0, 0, 0, 0, 0)))
    for name in ("wrist1", "wrist2", "wrist3"):
        b = model.body(name)
        lines.append(" ".join(repr(v) for v in (b.mass, *b.com, *b.inertia)))
    return "\n".join(lines) + "\n"


# tricept bench --quick: short batches and few repeats, to check that everything builds, agrees and
# runs (the tests use it); its figures are noise, not for reading.
QUICK_DEFINES = ["-DBENCH_MIN_BATCH_S=0.002", "-DBENCH_REPEATS=3", "-DBENCH_PAIR_BATCH_S=0.002", "-DBENCH_PAIR_ROUNDS=3"]


def run_bench(model_path: str | None, work: Path, with_pinocchio: bool = True, progress=print,
              quick: bool = False) -> dict:
    model = load_model(model_path)
    try:
        work.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BenchError(f"--work {work}: cannot create the build folder: {exc.strerror or exc}") from None
    bench_dir, include_dir = harness_dir() / "bench", harness_dir() / "include"
    t0 = time.perf_counter()
    functions = {spec.suffix: build_function(model, spec) for spec in function_specs(model=model)}
    t_derive = time.perf_counter() - t0
    t0 = time.perf_counter()
    code = generate(model, functions=functions)
    files = code.files
    built = [(spec, functions[spec.suffix]) for spec in function_specs(model=model)]
    gen_dir = work / f"{model.name}_generated_c"
    write_tree(files, gen_dir)
    t_generate = time.perf_counter() - t0
    progress(f"[bench] derived in {t_derive:.2f} s, generated in {t_generate:.2f} s; compiling (-O3 -march=native)")

    obj_dir = work / "obj"
    obj_dir.mkdir(exist_ok=True)
    t0 = time.perf_counter()
    sources = sorted(gen_dir.glob("*.c"))
    # Both cores, as a user's build would: one compiler per source.
    procs = [subprocess.Popen(["cc", *CFLAGS, "-c", str(s), "-o", str(obj_dir / (s.stem + ".o"))],
                              stderr=subprocess.PIPE) for s in sources]
    for p, s in zip(procs, sources):
        if p.wait() != 0:
            raise BenchError(f"compiling {s} failed: {p.stderr.read().decode()[-2000:]}")
    t_compile = time.perf_counter() - t0

    # The timed subjects (generated code, harness core, bench_subjects.c) are compiled once and
    # linked into both programs, so that the paired ratios time exactly the same machine code.
    harness_src = bench_dir.parent / "src"
    includes = [f"-I{work}", f"-I{gen_dir}", f"-I{bench_dir}", f"-I{include_dir}", f"-I{harness_src}"]
    subjects = [obj_dir / (src.stem + ".o") for src in sources]
    subject_dir = work / "subjects"
    subject_dir.mkdir(exist_ok=True)
    for src in [bench_dir / "bench_subjects.c", *(harness_src / f for f in HARNESS_CORE)]:
        obj = subject_dir / (src.stem + ".o")
        _run_clean(["cc", *CFLAGS, *WARNINGS, *includes, "-c", str(src), "-o", str(obj)])
        subjects.append(obj)
    exe = work / "bench_generated"
    timing = QUICK_DEFINES if quick else []
    _run_clean(["cc", *CFLAGS, *WARNINGS, *timing, *includes, str(bench_dir / "bench_generated.c"), *map(str, subjects),
                "-lm",
                "-o", str(exe)])

    fns = {spec.suffix: f for spec, f in built}
    states_file = work / "states.txt"
    np.savetxt(states_file, _states(model, fns), fmt="%.17g")
    progress("[bench] timing the generated functions")
    timings, own_pairs = _parse_pairs(_run([str(exe), str(states_file)]).stdout)

    figures = []
    header = files[f"{model.name}.h"]
    for spec, f in built:
        up = f.name().upper()
        work_sizes = {k: int(_macro(header, f"{up}_SZ_{k.upper()}")) for k in ("arg", "res", "iw", "w")}
        size_out = _run(["size", "--format=berkeley", str(obj_dir / f"{f.name()}.o")]).stdout.splitlines()[1]
        figures.append(FunctionFigures(f.name(), timings.get(spec.suffix), f.n_instructions(), op_counts(f),
                                       work_sizes, int(size_out.split()[0])))

    result = {
        "model": model.name, "model_sha256": model.sha256, "casadi": ca.__version__,
        "machine": machine(),
        "flags": CFLAGS, "wall_s": {"derive": t_derive, "generate": t_generate, "compile": t_compile,
                                    "total": t_derive + t_generate + t_compile},
        "functions": [asdict(f) for f in figures], "pinocchio": {}, "pairs": [], "ratios": {},
    }
    result["pincg"], result["exact_anchor"] = {}, {}
    result["pairs"] = list(own_pairs)
    if with_pinocchio:
        result["pinocchio"], pin_pairs = _bench_pinocchio(model, work, states_file, subjects, progress)
        result["pairs"] += pin_pairs
        result["pincg"], peer_pairs = _bench_pincg(model, work, states_file, subjects, includes, fns, progress)
        result["pairs"] += peer_pairs
        if model.legs.exact is not None:
            def reference(x, xdot, gamma):
                return np.array(fns["exact_forward_dynamics"](x, xdot, gamma)).ravel()
            alone, anchor_pairs, accuracy = run_exact_anchor(model, work, states_file, subjects, progress, reference)
            result["exact_anchor"] = {"ns": alone, **accuracy}
            result["pairs"] += anchor_pairs
    result["harness"] = {k: timings[k] for k in ("cldk_step_inverse", "cldk_step_transpose", "control_cycle",
                                                 "dk_all")}
    # Each ratio and its quartiles over the rounds of its pair (a reciprocal's swapped), for the
    # pairs that ran.
    by_pair = {(p["ours"], p["pinocchio"]): p for p in result["pairs"]}
    result["ratio_quartiles"] = {}
    for name, pair, reciprocal in RATIO_PAIRS:
        if pair in by_pair:
            p = by_pair[pair]
            result["ratios"][name] = 1.0 / p["ratio"] if reciprocal else p["ratio"]
            result["ratio_quartiles"][name] = ([1.0 / p["ratio_q3"], 1.0 / p["ratio_q1"]] if reciprocal
                                               else [p["ratio_q1"], p["ratio_q3"]])
    result["workspace"] = _bench_workspace(model, quick, progress)
    return result


# The ratios the bench reports: (name, the pair (ours, peer) it comes from, whether it is the
# reciprocal of the pair's peer / ours), in the order the report lists them.
RATIO_PAIRS = (
    ("pinocchio_rnea / inverse_dynamics", ("inverse_dynamics", "pinocchio_rnea"), False),
    ("pinocchio_crba / mass_matrix", ("mass_matrix", "pinocchio_crba"), False),
    ("pinocchio_gravity / gravity", ("gravity", "pinocchio_gravity"), False),
    ("control_cycle / pinocchio_rnea", ("control_cycle", "pinocchio_rnea"), True),
    ("inverse_dynamics_param / inverse_dynamics", ("inverse_dynamics", "inverse_dynamics_param"), False),
    ("inverse_dynamics_param / exact_inverse_dynamics", ("exact_inverse_dynamics", "inverse_dynamics_param"), False),
    ("exact_inverse_dynamics / inverse_dynamics", ("inverse_dynamics", "exact_inverse_dynamics"), False),
    ("pinocchio_constrained_fd / exact_forward_dynamics", ("exact_forward_dynamics", "pinocchio_constrained_fd"),
     False),
    ("pincg_rnea / inverse_dynamics", ("inverse_dynamics", "pincg_rnea"), False),
    ("pincg_crba / mass_matrix", ("mass_matrix", "pincg_crba"), False),
)


def _bench_workspace(model: Model, quick: bool, progress) -> dict:
    """tricept workspace's per-pose evaluation (th_workspace_eval in the harness library), poses
    per second of thread CPU time: tricept.analysis.workspace.bench_throughput."""
    from tricept.analysis.workspace import bench_throughput

    progress("[bench] timing the workspace sweep's batched evaluation")
    return bench_throughput(model, repeats=3 if quick else 7, poses_per_repeat=20_000 if quick else 400_000)


def _macro(header: str, name: str) -> str:
    for line in header.splitlines():
        if line.startswith(f"#define {name} "):
            return line.split()[2]
    raise KeyError(name)


def _bench_pinocchio(model: Model, work: Path, states_file: Path, subjects: list[Path], progress) -> tuple[dict, list]:
    """Pinocchio's figures alone, and the interleaved pairs with the generated code."""
    prefix = _cmeel_prefix()
    if prefix is None or shutil.which("c++") is None:
        progress("[bench] Pinocchio headers not found (pip install pin cmeel-eigen): skipping the comparison")
        return {}, []
    bench_dir = harness_dir() / "bench"
    src = bench_dir / "bench_pinocchio.cpp"
    sources = (src.name, "bench_timing.h", "bench_subjects.h", "bench_pinocchio_chain.hpp")
    key = hashlib.sha256("".join((bench_dir / f).read_text() for f in sources).encode()
                         + " ".join(CXXFLAGS + PINOCCHIO_DEFINES + [str(prefix)]).encode()).hexdigest()[:16]
    # Pinocchio's templates take about a minute to compile: the object is shared by every model.
    obj = work.parent / f"bench_pinocchio-{key}.o"
    if not obj.exists():
        progress("[bench] compiling the Pinocchio benchmark (once; about a minute)")
        tmp = obj.with_suffix(".o.tmp")
        _run(["c++", *CXXFLAGS, *PINOCCHIO_DEFINES, f"-I{bench_dir}", f"-I{prefix / 'include'}",
              f"-I{prefix / 'include' / 'eigen3'}", "-c", str(src), "-o", str(tmp)])
        tmp.replace(obj)
    exe = work / "bench_pinocchio"
    _run(["c++", *CXXFLAGS, str(obj), *map(str, subjects), "-o", str(exe), f"-L{prefix / 'lib'}",
          "-lpinocchio_default", f"-Wl,-rpath,{prefix / 'lib'}", "-lm"])
    params = work / "pinocchio_params.txt"
    params.write_text(_pinocchio_params(model))
    progress("[bench] timing Pinocchio, alone and interleaved with the generated code")
    return _parse_pairs(_run([str(exe), str(params), str(states_file)]).stdout)


def _casadi_dev() -> tuple[Path, Path] | None:
    """(include dir, lib dir) of the casadi wheel's C++ headers and libcasadi, or None."""
    root = Path(ca.__file__).parent
    if (root / "include" / "casadi" / "casadi.hpp").is_file() and any(root.glob("libcasadi.so*")):
        return root / "include", root
    return None


def _pincg_generator(work: Path, prefix: Path, casadi_dev: tuple[Path, Path], progress) -> Path:
    """The compiled Pinocchio-on-CasADi generator, built once and shared by every model."""
    bench_dir = harness_dir() / "bench"
    sources = ("pincg_generate.cpp", "bench_pinocchio_chain.hpp")
    include, lib = casadi_dev
    flags = [*PINCG_GENERATOR_FLAGS, *PINOCCHIO_DEFINES]
    key = hashlib.sha256("".join((bench_dir / f).read_text() for f in sources).encode()
                         + " ".join(flags + [str(prefix), str(include), ca.__version__]).encode()).hexdigest()[:16]
    exe = work.parent / f"pincg_generate-{key}"
    if not exe.exists():
        progress("[bench] compiling the Pinocchio-on-CasADi generator (once; about two minutes)")
        tmp = exe.with_name(exe.name + ".tmp")
        _run(["c++", *flags, f"-I{bench_dir}", f"-I{prefix / 'include'}", f"-I{prefix / 'include' / 'eigen3'}",
              f"-I{include}", str(bench_dir / sources[0]), "-o", str(tmp), f"-L{lib}", "-lcasadi",
              f"-Wl,-rpath,{lib}"])
        tmp.replace(exe)
    return exe


def _bench_pincg(model: Model, work: Path, states_file: Path, subjects: list[Path], includes: list[str],
                 functions: dict[str, ca.Function], progress) -> tuple[dict, list]:
    """The strongest peer: Pinocchio's RNEA and CRBA on casadi::SX, exported by CasADi's code
    generator with our options and compiled with our flags into one program with our functions
    (harness/bench/bench_peer.c). Its outputs are checked against ours on every pool state
    before anything is timed: a wrong peer fails the run."""
    prefix, casadi_dev = _cmeel_prefix(), _casadi_dev()
    with_casadi = prefix is not None and (prefix / "include" / "pinocchio" / "autodiff" / "casadi.hpp").is_file()
    if not with_casadi or casadi_dev is None or shutil.which("c++") is None:
        progress("[bench] Pinocchio's casadi support or CasADi's C++ headers not found (pip install pin casadi): "
                 "skipping the Pinocchio-on-CasADi comparison")
        return {}, []
    generator = _pincg_generator(work, prefix, casadi_dev, progress)
    params = work / "pinocchio_params.txt"
    params.write_text(_pinocchio_params(model))
    peer_dir = work / "pincg_c"
    peer_dir.mkdir(exist_ok=True)
    integer = CodegenConfig().integer
    instructions = _parse(_run([str(generator), str(params), str(peer_dir), integer]).stdout)
    objects = []
    for name in ("pincg_rnea", "pincg_crba"):
        obj = peer_dir / f"{name}.o"
        _run(["cc", *CFLAGS, "-c", str(peer_dir / f"{name}.c"), "-o", str(obj)])  # CasADi's C, as ours
        objects.append(obj)
    bench_dir = harness_dir() / "bench"
    exe = work / "bench_peer"
    _run_clean(["cc", *CFLAGS, *WARNINGS, *includes, f"-DBENCH_PEER_INT={integer}", str(bench_dir / "bench_peer.c"),
                *map(str, subjects), *map(str, objects), "-lm", "-o", str(exe)])
    errors = check_peer(_run([str(exe), str(states_file), "--dump"]).stdout, np.loadtxt(states_file), functions)
    progress(f"[bench] Pinocchio-on-CasADi peer agrees with ours (largest relative difference: RNEA "
             f"{errors['pincg_rnea']:.1e}, CRBA {errors['pincg_crba']:.1e}); timing it interleaved")
    alone, pairs = _parse_pairs(_run([str(exe), str(states_file)]).stdout)
    return {"ns": alone, "instructions": {k: int(v) for k, v in instructions.items()},
            "max_rel_error": errors}, pairs


def check_peer(dump: str, states: np.ndarray, functions: dict[str, ca.Function],
               tolerance: float = PINCG_TOLERANCE) -> dict[str, float]:
    """The largest difference between the peer's outputs (``bench_peer --dump``) and ours, relative
    to the largest entry of each output, per peer function; raises BenchError naming the state and
    the entry where it exceeds ``tolerance`` or where the dump is incomplete."""
    rows: dict[str, list[np.ndarray]] = {"rnea": [], "crba": []}
    for line in dump.splitlines():
        name, *values = line.split()
        if name in rows:
            rows[name].append(np.array(values, float))
    if any(len(v) != len(states) for v in rows.values()):
        raise BenchError(f"bench_peer --dump: expected {len(states)} states, got "
                         f"{', '.join(f'{k} {len(v)}' for k, v in rows.items())}")
    worst = {}
    for name, ours, n_in in (("rnea", "inverse_dynamics", 3), ("crba", "mass_matrix", 1)):
        errors = []
        for i, (state, peer) in enumerate(zip(states, rows[name])):
            args = [state[k * 6:(k + 1) * 6] for k in range(n_in)]
            ref = np.array(functions[ours](*args)).ravel(order="F")
            if peer.shape != ref.shape or not np.all(np.isfinite(peer)):
                raise BenchError(f"pincg_{name} at pool state {i}: {peer.size} values, expected {ref.size} finite ones")
            err = np.abs(peer - ref) / max(1.0, float(np.max(np.abs(ref))))
            k = int(np.argmax(err))
            if err[k] > tolerance:
                raise BenchError(f"pincg_{name} disagrees with {ours} at pool state {i}, entry {k}: "
                                 f"{peer[k]!r} against {ref[k]!r} (relative {err[k]:.2e} > {tolerance:.0e}): "
                                 "the peer is wrong, its ratios would mean nothing")
            errors.append(err[k])
        worst[f"pincg_{name}"] = float(max(errors))
    return worst


def format_table(result: dict) -> str:
    lines = [f"tricept bench: model '{result['model']}', CasADi {result['casadi']}, {result['machine']['cpu']}",
             f"  flags: {' '.join(result['flags'])}", "",
             f"  {'function':<30} {'ns/call':>9} {'instr':>6} {'add':>5} {'mul':>5} {'div':>4} {'sqrt':>4} "
             f"{'trig':>4} {'other':>5} {'w':>4} {'iw':>3} {'obj B':>7}"]
    for f in result["functions"]:
        o = f["flops"]
        ns = f"{f['ns']:.1f}" if f["ns"] is not None else "-"
        lines.append(f"  {f['name']:<30} {ns:>9} {f['instructions']:>6} {o['add']:>5} {o['mul']:>5} {o['div']:>4} "
                     f"{o['sqrt']:>4} {o['trig']:>4} {o['other']:>5} {f['work']['w']:>4} {f['work']['iw']:>3} "
                     f"{f['object_bytes']:>7}")
    lines += ["", "  harness (core compiled with the same flags):"]
    lines += [f"  {k:<30} {v:>9.1f}" for k, v in result["harness"].items()]
    if result["pinocchio"]:
        lines += ["", "  Pinocchio (same flags, same states):"]
        lines += [f"  {k:<30} {v:>9.1f}" for k, v in result["pinocchio"].items()]
    if result.get("pincg"):
        lines += ["", "  Pinocchio on casadi::SX, exported by CasADi's code generator (same flags, same binary):"]
        lines += [f"  {k:<30} {v:>9.1f}  ({result['pincg']['instructions'][k]} instructions, agrees with ours to "
                  f"{result['pincg']['max_rel_error'][k]:.1e})" for k, v in result["pincg"]["ns"].items()]
    if result["pairs"]:
        lines += ["", "  interleaved pairs (alternating batches, median of per-round ratios):"]
        lines += [f"  {p['ours']:<18} {p['ours_ns']:>7.1f} ns  vs {p['pinocchio']:<18} {p['pinocchio_ns']:>7.1f} ns"
                  f"  {p['ratio']:>6.2f}x (quartiles {p['ratio_q1']:.2f}-{p['ratio_q3']:.2f})" for p in result["pairs"]]
    if result["ratios"]:
        spread = result.get("ratio_quartiles", {})
        lines += ["", "  ratios (pinocchio / ours: higher is faster; control_cycle / rnea: lower is faster):"]
        lines += [f"  {k:<40} {v:>6.2f}x" + (f" (quartiles {spread[k][0]:.2f}-{spread[k][1]:.2f})" if k in spread else "")
                  for k, v in result["ratios"].items()]
    if result.get("workspace"):
        wsb = result["workspace"]
        lines += ["", f"  workspace sweep (th_workspace_eval, thread CPU time): {wsb['poses_per_s_median']:.3g} poses/s "
                      f"median of {wsb['repeats']} x {wsb['poses_per_repeat']} poses (min {wsb['poses_per_s_min']:.3g}, "
                      f"max {wsb['poses_per_s_max']:.3g})"]
    w = result["wall_s"]
    lines += ["", f"  wall time: derive {w['derive']:.2f} s, generate {w['generate']:.2f} s, "
                  f"compile {w['compile']:.2f} s, total {w['total']:.2f} s"]
    return "\n".join(lines)


def write_json(result: dict, path: Path) -> None:
    """The figures as JSON, stamped with the UTC date and the machine (``tricept docs`` renders
    the documentation's numbers from these files: tricept/measured.py)."""
    stamped = {**measured_stamp(), **result}
    path.write_text(json.dumps(stamped, indent=2, sort_keys=True) + "\n")


DK_TARGET_US = 100.0  # issue 13: th_dk_all on this machine

TARGETS = (
    ("pinocchio_rnea / inverse_dynamics", ">=", 6.0),
    ("pinocchio_crba / mass_matrix", ">=", 3.0),
    ("control_cycle / pinocchio_rnea", "<=", 0.5),
    ("pincg_rnea / inverse_dynamics", ">=", 2.0),
    ("pincg_crba / mass_matrix", ">=", 2.0),
    ("exact_inverse_dynamics / inverse_dynamics", "<=", 2.0),
    ("pinocchio_constrained_fd / exact_forward_dynamics", ">=", 10.0),
)


def format_markdown(result: dict) -> str:
    """The figures as Markdown tables, for docs/performance.md."""
    lines = [f"Model `{result['model']}` (sha256 {result['model_sha256'][:12]}), CasADi {result['casadi']}, "
             f"{result['machine']['cpu']}, {result['machine']['cores']} cores, `{' '.join(result['flags'])}`.", "",
             "| function | ns/call | instructions | add | mul | div | sqrt | trig | other | w | object bytes |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for f in result["functions"]:
        o = f["flops"]
        lines.append(f"| `{f['name']}` | {f['ns']:.1f} | {f['instructions']} | {o['add']} | {o['mul']} | {o['div']} | "
                     f"{o['sqrt']} | {o['trig']} | {o['other']} | {f['work']['w']} | {f['object_bytes']} |")
    lines += ["", "| harness | ns |", "| --- | ---: |"]
    lines += [f"| {k} | {v:.1f} |" for k, v in result["harness"].items()]
    if result["pinocchio"]:
        lines += ["", "| Pinocchio | ns |", "| --- | ---: |"]
        lines += [f"| {k} | {v:.1f} |" for k, v in result["pinocchio"].items()]
    if result.get("pincg"):
        peer = result["pincg"]
        lines += ["", "| Pinocchio on casadi::SX, CasADi codegen | ns | instructions | largest relative difference "
                      "to ours |", "| --- | ---: | ---: | ---: |"]
        lines += [f"| {k} | {v:.1f} | {peer['instructions'][k]} | {peer['max_rel_error'][k]:.1e} |"
                  for k, v in peer["ns"].items()]
    if result["pairs"]:
        lines += ["", "| pair (interleaved) | ours ns | peer ns | peer / ours | quartiles |",
                  "| --- | ---: | ---: | ---: | ---: |"]
        lines += [f"| {p['ours']} vs {p['pinocchio']} | {p['ours_ns']:.1f} | {p['pinocchio_ns']:.1f} | "
                  f"{p['ratio']:.2f} | {p['ratio_q1']:.2f}-{p['ratio_q3']:.2f} |" for p in result["pairs"]]
        spread = result.get("ratio_quartiles", {})
        lines += ["", "| ratio (from the pairs) | measured | quartiles | target |", "| --- | ---: | ---: | --- |"]
        for name, op, bar in TARGETS:
            if name in result["ratios"]:
                q = f"{spread[name][0]:.2f}-{spread[name][1]:.2f}" if name in spread else "-"
                lines.append(f"| {name} | {result['ratios'][name]:.2f} | {q} | {op} {bar} |")
    if result.get("workspace"):
        wsb = result["workspace"]
        lines += ["", f"Workspace sweep (`th_workspace_eval`, thread CPU time, median of {wsb['repeats']} x "
                      f"{wsb['poses_per_repeat']} poses): {wsb['poses_per_s_median']:.3g} poses/s (min "
                      f"{wsb['poses_per_s_min']:.3g}, max {wsb['poses_per_s_max']:.3g}; target >= 1e6)."]
    cldk = result["harness"]["cldk_step_transpose"]
    dk = result["harness"]["dk_all"]
    w = result["wall_s"]
    lines += ["", f"Every direct-kinematics solution (th_dk_all, the pool's leg lengths): {dk / 1e3:.1f} us "
                  f"(target <= {DK_TARGET_US:g} us)."]
    lines += ["", f"CLDK step, transpose variant: {cldk:.1f} ns (target < 100 ns). Derive {w['derive']:.2f} s, "
                  f"generate {w['generate']:.2f} s, compile {w['compile']:.2f} s: {w['total']:.2f} s in all "
                  "(target < 30 s)."]
    return "\n".join(lines) + "\n"
