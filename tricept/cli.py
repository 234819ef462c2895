"""Command line (spec section 6): ``tricept generate | docs | cldk | simulate | dk | dk-map | workspace | plot |
demo | bench | exact-study | params | excite | identify | export | render |
calibration-poses | calibrate``.

Exit status: 0 success; 1 ``--check`` found differences; 2 bad input (each line names the file
and the key, nothing is written); 3 a run that failed (each line says what failed, where and
when: the harness status, the time or row, and the joint, limit or quantity).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from tricept.errors import EXIT_BAD_INPUT, EXIT_DIFF, EXIT_OK, EXIT_RUN_FAILED, InputError, TriceptError
from tricept.version import __version__

SHIPPED = "the shipped model"


class UsageError(InputError):
    """A bad argument: reported as one line, exit status 2."""


def _output_folder(text: str) -> Path:
    """--out DIR: a folder, or a path that does not exist yet."""
    out = Path(text)
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {text}: exists and is not a folder")
    return out


def _progress(message: str) -> None:
    print(f"[tricept] {message}", file=sys.stderr, flush=True)


def _warn(command: str, message: str | None) -> None:
    if message:
        print(f"tricept {command}: warning: {message}", file=sys.stderr, flush=True)


def _model_given(args: argparse.Namespace) -> str:
    return f"--model {args.model}" if args.model else SHIPPED


def _codegen_config(args: argparse.Namespace):
    from tricept.codegen.config import CodegenConfig

    return CodegenConfig(scalar=args.scalar, fma=not args.no_fma)


def _cmd_generate(args: argparse.Namespace) -> int:
    from tricept.api import load_model
    from tricept.codegen.emit import header_name
    from tricept.codegen.tree import TreeError, check_versioned_tree, write_tree

    model = load_model(args.model)
    code = model.generate(_codegen_config(args))
    out = Path(args.out)
    if args.check:
        import casadi

        # A tree stamped with another CasADi version is compared apart from the stamp, and the
        # message says which versions (codegen/casadi_layout.py).
        problems, versions = check_versioned_tree(code.files, out, header_name(model), casadi.__version__)
        if versions:
            print(f"tricept generate --check: {versions}", file=sys.stderr)
        if problems:
            print(f"tricept generate --check: {out} differs from a fresh derivation of model "
                  f"'{model.name}' ({len(problems)} file(s)):", file=sys.stderr)
            for p in problems:
                print("  " + p, file=sys.stderr)
            print("Run `tricept generate` to update it.", file=sys.stderr)
            return EXIT_DIFF
        print(f"{out}: up to date with model '{model.name}' ({len(code.files)} files)")
        return EXIT_OK
    try:
        write_tree(code.files, out)
    except TreeError as exc:
        raise UsageError(f"--out {exc}") from None
    print(f"{out}: wrote {len(code.files)} files for model '{model.name}' (sha256 {model.sha256[:12]})")
    return EXIT_OK


def _cmd_docs(args: argparse.Namespace) -> int:
    from tricept.api import equation_docs
    from tricept.codegen.tree import check_tree
    from tricept.measured import stale_documents, write_documents

    files = equation_docs()
    out = Path(args.out)
    # The measured figures of the documents beside the docs folder (README.md, ARCHITECTURE.md,
    # docs/*.md, examples/*/README.md), rendered from their JSON: tricept/measured.py.
    root = out.resolve().parent
    if args.check:
        problems = [p for p in check_tree(files, out) if "not produced" not in p] + stale_documents(root)
        for p in problems:
            print("  " + p, file=sys.stderr)
        return EXIT_DIFF if problems else EXIT_OK
    out.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (out / name).write_text(text, encoding="utf-8")
    changed = write_documents(root)
    print(f"{out}: wrote {', '.join(files)}" + (f"; rendered the measured figures of "
                                                 f"{', '.join(str(p.relative_to(root)) for p in changed)}"
                                                 if changed else ""))
    return EXIT_OK


def _cmd_demo(args: argparse.Namespace) -> int:
    from tricept.api import run_demo

    return run_demo(Path(args.out), args.model)


def _cmd_cldk(args: argparse.Namespace) -> int:
    from tricept.api import load_model
    from tricept.io.csvio import check_output_path
    from tricept.io.provenance import model_mismatch

    check_output_path(Path(args.out))
    robot = load_model(args.model)
    # Before the trajectory is checked against the model: a trajectory made for another model
    # may well be refused, and this says why.
    _warn("cldk", model_mismatch(Path(args.trajectory), robot, _model_given(args)))
    result = robot.cldk(args.trajectory, args.variant, gain=args.gain, x0=args.x0, integrator=args.integrator,
                        progress=_progress)
    result.to_csv(Path(args.out))
    err = abs(result.data[:, 7:10]).max(axis=1)
    print(f"{args.out}: {len(result)} rows, dt {result.info['dt']:.6g} s, variant {args.variant}; leg error max "
          f"{err.max():.3g} m, final {err[-1]:.3g} m")
    return EXIT_OK


def _cmd_simulate(args: argparse.Namespace) -> int:
    from tricept.api import load_model
    from tricept.io.csvio import check_output_path

    check_output_path(Path(args.out))
    result = load_model(args.model).simulate(args.scenario, progress=_progress)
    result.to_csv(Path(args.out))
    _warn("simulate", result.info.get("saturation_warning"))
    force = (result.fx ** 2 + result.fy ** 2 + result.fz ** 2) ** 0.5
    print(f"{args.out}: {len(result)} rows over {result.info['duration']} s; contact force peak {force.max():.4g} N, "
          f"final {force[-1]:.4g} N")
    return EXIT_OK


def _cmd_dk(args: argparse.Namespace) -> int:
    import json

    from tricept.api import load_model
    from tricept.native.dk import format_table, parse_leg_lengths

    readings = parse_leg_lengths(args.legs)
    robot = load_model(args.model)
    q_p = robot.calibration.joints(readings)  # the arguments are readings (spec section 4)
    robot.harness(_progress)
    result = robot.direct_kinematics(q_p)
    if args.json:
        print(json.dumps(result.as_json()))
    else:
        print(format_table(result, robot.name, robot.limits.leg_length))
    return EXIT_OK


def _cmd_dk_map(args: argparse.Namespace) -> int:
    from tricept.api import dk_map

    out = _output_folder(args.out)
    if args.n < 3:
        raise UsageError(f"--n {args.n}: must be at least 3")
    result = dk_map(out, args.model, args.n, _progress)
    print(f"{out}: {', '.join(result.get('files', []))}")
    return EXIT_OK


def _cmd_workspace(args: argparse.Namespace) -> int:
    from tricept.api import workspace

    out = _output_folder(args.out)
    result = workspace(out, args.model, args.quick, resolution=args.resolution,
                       wrist_resolution=args.wrist_resolution, map_resolution=args.map_resolution,
                       dk_resolution=args.dk_resolution, progress_bar=not args.no_progress, progress=_progress)
    sw, dk = result["sweep"], result["direct_kinematics"]
    print(f"{out}: {', '.join(result['files'])}")
    print(f"{sw['poses']:,} poses, {sw['within_limits']:,} within every limit; tool point volume "
          f"{result['tool_point']['voxels']['volume_m3']:.3g} m^3 (voxels), wrist centre "
          f"{result['wrist_centre']['voxels']['volume_m3']:.3g} m^3; rcond J_p^-1 min "
          f"{result['rcond_jp']['min']:.3g}, rcond J_e median {result['rcond_je']['median']:.3g}; "
          f"{sw['poses_per_s']:.3g} poses/s (thread CPU time); direct kinematics {dk['solves']} solves, "
          f"{len(dk['failures'])} failed")
    return EXIT_OK


class _OneLineParser(argparse.ArgumentParser):
    """A bad argument is one line on stderr, with the usage in it, and exit status 2."""

    def error(self, message: str):
        usage = " ".join(self.format_usage().split())
        print(f"{self.prog}: error: {message} ({usage})", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)


def _cmd_plot(args: argparse.Namespace) -> int:
    from tricept.api import plot
    from tricept.io.provenance import model_mismatch

    if args.model:
        from tricept.api import load_model

        _warn("plot", model_mismatch(Path(args.result), load_model(args.model), _model_given(args)))
    paths = plot(Path(args.result), _output_folder(args.out))
    print("\n".join(str(p) for p in paths))
    return EXIT_OK


def _cmd_render(args: argparse.Namespace) -> int:
    from tricept.api import load_model
    from tricept.io.provenance import model_mismatch

    robot = load_model(args.model)
    _warn("render", model_mismatch(Path(args.result), robot, _model_given(args)))
    result = robot.render(args.result, args.out, fps=args.fps, size=args.size, camera=args.camera,
                          time_s=args.time, renderer=args.renderer, scenario=args.scenario,
                          progress=not args.no_progress)
    print(result.summary())
    return EXIT_OK


def _cmd_bench(args: argparse.Namespace) -> int:
    from tricept.api import benchmark
    from tricept.bench.host import write_json

    progress = lambda m: print(m, file=sys.stderr, flush=True)  # noqa: E731
    result = benchmark(args.model, Path(args.work), args.target, pinocchio=not args.no_pinocchio, quick=args.quick,
                       progress=progress)
    if args.target in ("cortex-m4f", "commands"):
        if args.target == "cortex-m4f":
            from tricept.bench.mcu import format_mcu_table

            table = format_mcu_table(result)
        else:
            from tricept.bench.commands import format_command_table

            table = format_command_table(result)
        print(table)
        if args.json:
            write_json(result, Path(args.json))
        if args.markdown:
            Path(args.markdown).write_text("```text\n" + table + "\n```\n")
        return EXIT_OK
    from tricept.bench.host import format_markdown, format_table

    print(format_table(result))
    if args.json:
        write_json(result, Path(args.json))
    if args.markdown:
        Path(args.markdown).write_text(format_markdown(result))
    return EXIT_OK


def _cmd_exact_study(args: argparse.Namespace) -> int:
    from tricept.api import exact_study

    out = _output_folder(args.out)
    if args.states < 1:
        raise UsageError(f"--states {args.states}: must be at least 1")
    result = exact_study(out, args.model, args.states, _progress)
    rel = result["states"]["relative"]
    push = result["closed_loop"]["push"]
    print(f"{out}: {', '.join(result['files'])}")
    print(f"relative difference approximate vs exact over {args.states} states: B median {rel['B']['median']:.3g} "
          f"max {rel['B']['max']:.3g}; g median {rel['g']['median']:.3g} max {rel['g']['max']:.3g}; "
          f"gamma median {rel['gamma']['median']:.3g} max {rel['gamma']['max']:.3g}")
    for ctl in ("approximate", "exact"):
        r = push[ctl]
        print(f"push on the exact plant, {ctl} controller: " + (
            f"failed: {r['error']}" if r["failed"] else
            f"steady force along the normal {r['steady_force']['mean_normal']:.6g} N vs {push['prediction']['force']:.6g} N predicted"))
    failed = [f"{case} ({ctl})" for case, runs in result["robustness"].items() for ctl in ("approximate", "exact")
              if runs[ctl]["failed"]]
    if failed:
        print(f"failed robustness runs: {', '.join(failed)} (see exact_study.json)")
    return EXIT_OK


def _cmd_params(args: argparse.Namespace) -> int:
    from tricept.api import load_model

    model = load_model(args.model)
    if args.standard:
        print(f"| # | standard parameter of {model.name} | value |\n| --- | --- | --- |")
        for i, (n, v) in enumerate(zip(*model.standard_parameters())):
            print(f"| {i} | `{n}` | {v:.10g} |")
        return EXIT_OK
    base = model.base_parameters()
    print(f"| # | base parameter of {model.name} | value | = combination of standard parameters |\n| --- | --- | --- | --- |")
    for i, (n, v, d) in enumerate(zip(base.names, base.values, base.definitions)):
        print(f"| {i} | `{n}` | {v:.10g} | `{d}` |")
    if base.dropped:
        print(f"\nnot seen by any motion (dropped): {', '.join(base.dropped)}")
    return EXIT_OK


def _cmd_excite(args: argparse.Namespace) -> int:
    import time

    from tricept.api import excite
    from tricept.ident.excite import full_path
    from tricept.io.csvio import check_output_path

    out = Path(args.out)
    check_output_path(out)
    check_output_path(full_path(out))
    names = ("harmonics", "period", "periods", "dt", "samples", "max_leg_rate", "max_joint_rate", "margin_length",
             "margin_angle", "seed")
    began = time.perf_counter()
    exc = excite(args.model, _progress, **{n: getattr(args, n) for n in names})
    exc.to_csv(out)
    o, st = exc.options, exc.stats
    print(f"{out}: {len(exc.times())} rows, {o.periods} period(s) of {o.period:g} s at dt {o.dt:g} s "
          f"(t,q,qd: the format of tricept cldk --trajectory); every column in {full_path(out)}")
    print(f"condition number (columns scaled to unit norm) {exc.condition:.4g}, random start (seed {o.seed}) "
          f"{exc.condition_start:.4g}; unscaled {exc.condition_unscaled:.4g}, start {exc.condition_unscaled_start:.4g}; "
          f"n_b {st['n_b']}, {o.samples} samples in the optimisation, {st['dense_samples']} for the numbers; "
          f"{time.perf_counter() - began:.1f} s")
    start = ",".join(f"{v:.9g}" for v in exc.x_start)
    print(f"bring the robot to x(0) = {start} at rest first (for tricept cldk: --x0={start})")
    return EXIT_OK


def _cmd_export(args: argparse.Namespace) -> int:
    from tricept.api import load_model
    from tricept.io.csvio import check_output_path, write_text
    from tricept.mujoco.mjcf import check_loads

    out = Path(args.out)
    check_output_path(out)
    model = load_model(args.model)
    planes = ()
    if args.scenario:
        from tricept.io.scenario import load_scenario

        planes = load_scenario(args.scenario, model).planes
    text = model.mjcf(planes)
    summary = check_loads(text)  # None without MuJoCo: the text is written unchecked
    write_text(out, text)
    note = summary or "not checked: MuJoCo is not installed (pip install mujoco)"
    planes_text = "1 plane" if len(planes) == 1 else f"{len(planes)} planes"
    print(f"{out}: MuJoCo model of '{model.name}' ({planes_text}); {note}")
    return EXIT_OK


def _cmd_identify(args: argparse.Namespace) -> int:
    from tricept.api import identify
    from tricept.ident.identify import format_summary

    result = identify(Path(args.data), Path(args.out), args.model, args.cutoff, args.plots, _progress)
    print(format_summary(result))
    return EXIT_OK

def _cmd_calibration_poses(args: argparse.Namespace) -> int:
    from tricept.api import load_model
    from tricept.io.csvio import check_output_path

    out = Path(args.out)
    check_output_path(out)
    target = _triple(args.target_offset, "--target-offset", "m")
    model = load_model(args.model)
    result = model.calibration_poses(args.n, args.seed, target, _progress)
    result.to_csv(out)
    poses = result.info["poses"]
    ident = poses.identifiability
    print(f"{out}: {len(poses.x)} poses (readings q1..q6) for the {len(ident.kept)} identifiable parameters of "
          f"'{model.name}'; observability O1 {poses.o1:.3g}, {poses.o1 / poses.o1_random_median:.2f} times the "
          f"median of random sets of {len(poses.x)} within the limits")
    return EXIT_OK


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from tricept.api import calibrate
    from tricept.ident.calibrate import format_summary

    result = calibrate(Path(args.measurements), Path(args.out), args.model, args.sigma, args.sigma_rotation,
                       args.loss, args.plots, _progress)
    print(format_summary(result))
    return EXIT_OK


def _triple(text: str, option: str, unit: str) -> tuple[float, float, float]:
    parts = [p.strip() for p in text.split(",")]
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise UsageError(f"{option} {text}: expected three comma-separated numbers ({unit})") from None
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise UsageError(f"{option} {text}: expected three finite comma-separated numbers ({unit})")
    return values  # type: ignore[return-value]


DEFAULT_POSES = 50  # tricept.ident.calibration_poses.DEFAULT_POSES (kept here so that --help imports nothing)
MODEL_HELP = "model TOML file (default: the shipped model, tricept/models/tricept.toml)"


def _sub(sub, name: str, help: str, examples: list[str], func) -> argparse.ArgumentParser:
    epilog = "examples:\n" + "\n".join(f"  {e}" for e in examples)
    parser = sub.add_parser(name, help=help, description=help[:1].upper() + help[1:] + ".", epilog=epilog,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.set_defaults(func=func)
    return parser


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tricept", description=__doc__.split("\n\n")[0],
        epilog="exit status: 0 ok, 1 --check found differences, 2 bad input (nothing written), "
               "3 a run failed. Docs: docs/spec.md (contract), docs/python.md (Python API).")
    parser.add_argument("--version", action="version", version=f"tricept {__version__}",
                        help="print the version and exit")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_OneLineParser)

    gen = _sub(sub, "generate", "derive the model and write (or --check) its generated C",
               ["tricept generate", "tricept generate --model my_robot.toml --out my_robot_c",
                "tricept generate --check", "tricept generate --model my_robot.toml --scalar float --out c_float"],
               _cmd_generate)
    gen.add_argument("--model", metavar="FILE", help=MODEL_HELP)
    gen.add_argument("--out", metavar="DIR", default="generated_c",
                     help="output folder, replaced whole; it may hold only generated files (default: generated_c)")
    gen.add_argument("--check", action="store_true", help="write nothing; exit 1 with a diff summary if DIR is stale")
    gen.add_argument("--scalar", choices=("double", "float"), default="double",
                     help="casadi_real, the C floating-point type (default: double)")
    gen.add_argument("--no-fma", action="store_true",
                     help="emit CasADi's bodies as written, without TRICEPT_FMA fused multiply-adds")

    docs = _sub(sub, "docs", "render the symbolic equations (sympy) as Markdown into docs/, and every document's "
                "measured figures from the JSON that measured them",
                ["tricept docs", "tricept docs --check"], _cmd_docs)
    docs.add_argument("--out", metavar="DIR", default="docs", help="output folder (default: docs)")
    docs.add_argument("--check", action="store_true", help="write nothing; exit 1 if the rendered docs are stale")

    bench = _sub(sub, "bench", "time the generated code against Pinocchio (native, same flags)",
                 ["tricept bench", "tricept bench --model tests/models/asymmetric.toml --json asym.json",
                  "tricept bench --no-pinocchio --markdown bench.md", "tricept bench --target cortex-m4f --json m4f.json",
                  "tricept bench --target commands"],
                 _cmd_bench)
    bench.add_argument("--model", metavar="FILE", help=MODEL_HELP)
    bench.add_argument("--json", metavar="FILE", help="also write every figure as JSON")
    bench.add_argument("--markdown", metavar="FILE", help="also write the tables as Markdown")
    bench.add_argument("--work", metavar="DIR", default="build/bench", help="build folder (default: build/bench)")
    bench.add_argument("--no-pinocchio", action="store_true", help="skip the Pinocchio comparison")
    bench.add_argument("--quick", action="store_true",
                       help="a smoke run: the generated code timed in 2 ms batches, 3 repeats (checks that "
                            "everything builds and runs; its timings are noise, not for reading)")
    bench.add_argument("--target", choices=("host", "cortex-m4f", "commands"), default="host",
                       help="host: time on this machine (default); cortex-m4f: cross-compile, run under qemu "
                            "(mps2-an386) and report text, data, stack and instructions per call, float and double; "
                            "commands: wall time of warm `tricept dk`, `simulate push` and `cldk` in fresh processes")

    cldk = _sub(sub, "cldk", "closed-loop direct kinematics along a joint trajectory CSV",
                ["tricept cldk --trajectory out/demo_trajectory.csv --variant inverse --out x.csv",
                 "tricept cldk --trajectory t.csv --variant transpose --gain 200 --out x.csv --model my_robot.toml",
                 "tricept cldk --trajectory t.csv --variant inverse --x0 0.05,0,0.9,0,0.5,0 --integrator heun "
                 "--out x.csv"], _cmd_cldk)
    cldk.add_argument("--trajectory", metavar="CSV", required=True,
                      help="joint trajectory with header t,q1..q6,qd1..qd6 (m, rad, m/s, rad/s), uniform time step")
    cldk.add_argument("--variant", choices=("inverse", "transpose"), required=True,
                      help="inverse: J_p (qdot + K e); transpose: (J_p^-1)^T K e, no inversion")
    cldk.add_argument("--out", metavar="CSV", required=True, help="result CSV (and its NAME.meta.json sidecar)")
    cldk.add_argument("--model", metavar="FILE", help=MODEL_HELP)
    cldk.add_argument("--x0", metavar="ALPHA,BETA,R,Q4,Q5,Q6",
                      help="initial estimate (default: from the first row's leg lengths, the direct-kinematics "
                           "solution within limits nearest the home pose)")
    cldk.add_argument("--gain", type=float, metavar="K",
                      help="CLDK gain K, 1/s; refused if unstable at the trajectory's time step "
                           "(default: inverse 0.5/dt; transpose 1/(dt lambda_max(J_p^-1 J_p^-T)), half its "
                           "stability bound, re-evaluated as the pose moves)")
    cldk.add_argument("--integrator", choices=("euler", "heun"), default="euler",
                      help="integration of the estimate (default: euler)")

    simulate = _sub(sub, "simulate", "closed-loop simulation of a scenario with the impedance controller",
                    ["tricept simulate push --out push.csv", "tricept simulate free --out free.csv",
                     "tricept simulate my_task.toml --model my_robot.toml --out task.csv"], _cmd_simulate)
    simulate.add_argument("scenario", metavar="SCENARIO",
                          help="scenario TOML (spec section 7), or a shipped one: push, free, moment, tilted")
    simulate.add_argument("--model", metavar="FILE", help=MODEL_HELP)
    simulate.add_argument("--out", metavar="CSV", required=True, help="result CSV (and its NAME.meta.json sidecar)")

    dk = _sub(sub, "dk", "every real direct-kinematics solution x_p = (alpha, beta, r) for three leg lengths",
              ["tricept dk 0.93,0.79,0.94", "tricept dk 0.93,0.79,0.94 --json",
               "tricept dk 1.0,1.05,0.98 --model my_robot.toml"], _cmd_dk)
    dk.add_argument("legs", metavar="Q1,Q2,Q3", help="leg length readings q1,q2,q3, m (the model's [calibration] offsets are added)")
    dk.add_argument("--model", metavar="FILE", help=MODEL_HELP)
    dk.add_argument("--json", action="store_true",
                    help='print {"solutions": [{"x_p": [alpha, beta, r], "within_limits": true}, ...]} '
                         "(within limits first; an unreachable triple gives an empty list)")

    dk_map = _sub(sub, "dk-map", "map the number of direct-kinematics solutions over a slice of the workspace",
                  ["tricept dk-map", "tricept dk-map --model my_robot.toml --out dk_mine --n 41"], _cmd_dk_map)
    dk_map.add_argument("--model", metavar="FILE", help=MODEL_HELP)
    dk_map.add_argument("--out", metavar="DIR", default="docs/direct_kinematics",
                        help="folder for the PNG plots and dk_map.json (default: docs/direct_kinematics)")
    dk_map.add_argument("--n", metavar="N", type=int, default=61, help="grid points per axis (default: 61)")

    ws = _sub(sub, "workspace", "map the reachable workspace, the singular sets, the conditioning, the manipulability "
              "and the number of direct-kinematics solutions",
              ["tricept workspace --out docs/workspace", "tricept workspace --model my_robot.toml --out ws --quick",
               "tricept workspace --out ws --resolution 41 --wrist-resolution 32 --dk-resolution 9"], _cmd_workspace)
    ws.add_argument("--model", metavar="FILE", help=MODEL_HELP)
    ws.add_argument("--out", metavar="DIR", required=True,
                    help="folder for the PNG plots, the CSV files (each with a NAME.meta.json sidecar) and "
                         "workspace.json")
    ws.add_argument("--resolution", metavar="N", type=int,
                    help="points per axis of the (alpha, beta, r) grid, 3..201 (default: 31; --quick: 9)")
    ws.add_argument("--wrist-resolution", metavar="N", type=int,
                    help="points per axis of the (q4, q5) grid within the wrist limits, 2..181 (default: 24; "
                         "--quick: 5)")
    ws.add_argument("--map-resolution", metavar="N", type=int,
                    help="points per axis of each map, 5..801 (default: 121; --quick: 25)")
    ws.add_argument("--dk-resolution", metavar="N", type=int,
                    help="points per axis of the direct-kinematics grid, 2..41 (default: 7; --quick: 3)")
    ws.add_argument("--quick", action="store_true", help="small grids, for a smoke test (any option given wins)")
    ws.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")

    plot = _sub(sub, "plot", "PNG plots of a simulate or cldk result CSV",
                ["tricept plot push.csv --out plots", "tricept plot x.csv --out plots --model my_robot.toml"],
                _cmd_plot)
    plot.add_argument("result", metavar="RESULT.csv", help="a CSV written by tricept simulate or tricept cldk")
    plot.add_argument("--out", metavar="DIR", required=True, help="folder for the PNG files")
    plot.add_argument("--model", metavar="FILE",
                      help="the model you expect the result to come from: warn if its sidecar names another")

    render = _sub(sub, "render", "pictures of the robot moving through a simulate or cldk result: .png, .gif or .mp4",
                  ["tricept render push.csv --out push.mp4", "tricept render push.csv --out push.gif --size 320x240 --fps 12",
                   "tricept render x.csv --out end.png --camera front --time 1.5",
                   "tricept render task.csv --model my_robot.toml --scenario my_task.toml --camera 30,-25 --out task.mp4"],
                  _cmd_render)
    render.add_argument("result", metavar="RESULT.csv",
                        help="a CSV written by tricept simulate or tricept cldk (columns t,alpha,beta,r,q4,q5,q6; "
                             "fx,fy,fz drawn as the contact force where present)")
    render.add_argument("--out", metavar="FILE", required=True,
                        help="FILE.png (one frame), FILE.gif or FILE.mp4 (H.264), written atomically")
    render.add_argument("--model", metavar="FILE", help=MODEL_HELP + "; warn if the result's sidecar names another")
    render.add_argument("--scenario", metavar="SCENARIO",
                        help="draw this scenario's contact planes (TOML, or a shipped one: push, free, moment, "
                             "tilted; default: the scenario or planes the result's sidecar records)")
    render.add_argument("--fps", metavar="N", type=float, default=30.0,
                        help="frames per second of the result's time, x interpolated linearly (default: 30)")
    render.add_argument("--size", metavar="WxH", default="640x480", help="picture size in pixels (default: 640x480)")
    render.add_argument("--camera", metavar="VIEW", default="free",
                        help="free (default: a three-quarter view framing the whole robot), front, side, top, iso, "
                             "or AZIMUTH,ELEVATION in degrees (MuJoCo's convention; elevation < 0 looks down)")
    render.add_argument("--time", metavar="T", type=float,
                        help="for a .png: the time of the frame, s (default: the last row's)")
    render.add_argument("--renderer", choices=("auto", "mujoco", "matplotlib"), default=None,
                        help="auto (default, or $TRICEPT_RENDERER): MuJoCo's offscreen renderer (EGL when headless), "
                             "else a matplotlib drawing; mujoco or matplotlib to insist on one")
    render.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")

    demo = _sub(sub, "demo", "the main job end to end: derive, generate, build, CLDK, simulate, plot",
                ["tricept demo", "tricept demo --model tests/models/asymmetric.toml --out out_asym"], _cmd_demo)
    demo.add_argument("--model", metavar="FILE", help=MODEL_HELP)
    demo.add_argument("--out", metavar="DIR", default="out",
                      help="output folder; written only when every step succeeded (default: out)")

    study = _sub(sub, "exact-study", "compare the approximate and the exact dynamic model, open and closed loop",
                 ["tricept exact-study", "tricept exact-study --states 500 --out /tmp/study",
                  "tricept exact-study --model my_robot.toml --out study_mine"], _cmd_exact_study)
    study.add_argument("--model", metavar="FILE", help=MODEL_HELP + "; it needs the exact leg keys (where the "
                       "shipped free and push scenarios do not fit, the demo's push task is placed for the model)")
    study.add_argument("--out", metavar="DIR", default="docs/exact_model",
                       help="folder for the PNG plots, exact_study.json and tables.md (default: docs/exact_model)")
    study.add_argument("--states", metavar="N", type=int, default=2000,
                       help="random states of the open-loop comparison (default: 2000)")

    params = _sub(sub, "params", "the model's inertial parameters: the base parameters pi_b (each a combination of "
                  "standard ones, the *_param functions' input) or the standard ones",
                  ["tricept params", "tricept params --model my_robot.toml --standard"], _cmd_params)
    params.add_argument("--model", metavar="FILE", help=MODEL_HELP)
    params.add_argument("--standard", action="store_true", help="list the standard parameters pi instead")

    excite = _sub(sub, "excite", "an excitation trajectory for identification: a Fourier series optimised for the "
                  "condition number of the base regressor", ["tricept excite --out excite.csv",
                  "tricept excite --model my_robot.toml --harmonics 4 --period 8 --periods 3 --out excite.csv",
                  "tricept excite --seed 3 --max-leg-rate 0.3 --max-joint-rate 1 --out slow.csv"], _cmd_excite)
    excite.add_argument("--model", metavar="FILE", help=MODEL_HELP)
    excite.add_argument("--out", metavar="TRAJ.csv", required=True,
                        help="trajectory t,q1..q6,qd1..qd6 (for tricept cldk --trajectory), TRAJ.full.csv with qdd, "
                             "x, xdot, xddot too, and a sidecar beside each (options, condition numbers, coefficients)")
    excite.add_argument("--harmonics", metavar="H", type=int, help="harmonics of the Fourier series (default: 5)")
    excite.add_argument("--period", metavar="T", type=float, help="period, s: the fundamental is 1/T (default: 10)")
    excite.add_argument("--periods", metavar="N", type=int, help="whole periods written (default: 1)")
    excite.add_argument("--dt", metavar="S", type=float, help="time step of the written trajectory, s (default: 0.01)")
    excite.add_argument("--samples", metavar="N", type=int,
                        help="time samples of the regressor in the optimisation (default: 60)")
    excite.add_argument("--seed", metavar="N", type=int, help="seed of the random start (default: 0)")
    excite.add_argument("--max-leg-rate", metavar="M_S", type=float, help="leg rate limit, m/s (default: 0.5)")
    excite.add_argument("--max-joint-rate", metavar="RAD_S", type=float,
                        help="wrist joint rate limit, rad/s (default: 2)")
    excite.add_argument("--margin-length", metavar="M", type=float,
                        help="margin inside the leg and radial length limits, m (default: 0.02)")
    excite.add_argument("--margin-angle", metavar="RAD", type=float,
                        help="margin inside the wrist limits, rad (default: 0.05)")

    export = _sub(sub, "export", "export the robot to another tool: mjcf, the closed chain as a MuJoCo model",
                  ["tricept export mjcf --out tricept.xml", "tricept export mjcf --model my_robot.toml --out mine.xml",
                   "tricept export mjcf --scenario push --out push.xml"], _cmd_export)
    export.add_argument("format", choices=("mjcf",),
                        help="mjcf: MuJoCo's XML (docs/mujoco.md; open it with python -m mujoco.viewer --mjcf=FILE.xml)")
    export.add_argument("--model", metavar="FILE", help=MODEL_HELP)
    export.add_argument("--out", metavar="FILE.xml", required=True, help="the MJCF file, written atomically")
    export.add_argument("--scenario", metavar="SCENARIO",
                        help="also export the environment planes of this scenario (TOML, or a shipped one: push, "
                             "free, moment, tilted)")

    ident = _sub(sub, "identify", "identify the inertial parameters from a log of joint positions and actuator forces",
                 ["tricept identify log.csv --out identified.toml",
                  "tricept identify log.csv --model my_robot.toml --out identified.toml --cutoff 4 --plots plots"],
                 _cmd_identify)
    ident.add_argument("data", metavar="DATA.csv",
                       help="log with the columns t,q1..q6,tau1..tau6 (s; leg lengths m, wrist angles rad; actuator "
                            "forces N, N m), uniform time step; other columns are ignored (docs/identification.md)")
    ident.add_argument("--model", metavar="FILE", help=MODEL_HELP + "; the nominal model: its geometry and limits are "
                       "the robot's, its bodies the start and the regulariser of the physically consistent step")
    ident.add_argument("--out", metavar="IDENTIFIED.toml", required=True,
                       help="the identified model file (and its IDENTIFIED.meta.json sidecar with every number)")
    ident.add_argument("--cutoff", metavar="HZ", type=float,
                       help="cutoff of the zero-phase Butterworth low-pass on x and tau, Hz (default: 5)")
    ident.add_argument("--plots", metavar="DIR", help="also write PNG plots (measured vs predicted forces, the "
                       "estimates with 2-sigma bars) into DIR")
    poses = _sub(sub, "calibration-poses", "joint readings of N measurement poses chosen for kinematic calibration",
                 ["tricept calibration-poses --out poses.csv",
                  "tricept calibration-poses --model my_robot.toml --n 40 --target-offset 0.03,0.04,0 --out poses.csv"],
                 _cmd_calibration_poses)
    poses.add_argument("--model", metavar="FILE", help=MODEL_HELP)
    poses.add_argument("--n", type=int, default=DEFAULT_POSES, help=f"number of poses (default: {DEFAULT_POSES})")
    poses.add_argument("--out", metavar="POSES.csv", required=True,
                       help="the poses: pose,q1..q6 (the readings to drive to),alpha,beta,r")
    poses.add_argument("--target-offset", metavar="X,Y,Z", default="0,0,0",
                       help="where the target will be, roughly, in the end-effector frame, m (default: 0,0,0)")
    poses.add_argument("--seed", type=int, default=0, help="seed of the candidate poses (default: 0)")
    cal = _sub(sub, "calibrate", "kinematic calibration: the geometry and joint offsets that explain measured "
               "target positions", ["tricept calibrate measurements.csv --out calibrated.toml",
                                    "tricept calibrate measurements.csv --model my_robot.toml --out calibrated.toml "
                                    "--plots plots"], _cmd_calibrate)
    cal.add_argument("measurements", metavar="MEASUREMENTS.csv",
                     help="q1..q6 (readings), mx,my,mz (m, instrument frame), optional mqw,mqx,mqy,mqz and sigma (m); "
                          "other columns are ignored (docs/calibration.md)")
    cal.add_argument("--model", metavar="FILE", help=MODEL_HELP + "; the nominal model")
    cal.add_argument("--out", metavar="CALIBRATED.toml", required=True,
                     help="the calibrated model file (and its CALIBRATED.meta.json sidecar)")
    cal.add_argument("--sigma", type=float, metavar="M",
                     help="standard deviation of a measured coordinate, m, where the file has no sigma column "
                          "(default: estimated from the residuals)")
    cal.add_argument("--sigma-rotation", type=float, metavar="RAD",
                     help="standard deviation of a measured orientation, rad (default: 1e-4)")
    cal.add_argument("--loss", choices=("huber", "squares"), default="huber",
                     help="huber (default: outliers down-weighted and reported) or squares")
    cal.add_argument("--plots", metavar="DIR", help="also write PNG plots (residuals per pose, parameter changes "
                     "with their sigma) into DIR")
    return parser


def _protect_negative_lists(argv: list[str]) -> list[str]:
    """``tricept dk -1,2,3``: argparse would take the list for an option; a leading space keeps
    it a value, so that the command can say what is wrong with it."""
    if "dk" not in argv:
        return argv
    at = argv.index("dk")
    return argv[:at + 1] + [" " + a if len(a) > 1 and a[0] == "-" and (a[1].isdigit() or a[1] in ".,") else a
                            for a in argv[at + 1:]]


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(_protect_negative_lists(sys.argv[1:] if argv is None else list(argv)))
    try:
        return args.func(args)
    except TriceptError as exc:
        word = "error" if exc.exit_code == EXIT_BAD_INPUT else "failed"
        for line in exc.lines():
            print(f"tricept {args.command}: {word}: {line}", file=sys.stderr)
        return exc.exit_code
    except OSError as exc:
        # Writing a result can still fail (disk full, permissions): one line, not a traceback.
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"tricept {args.command}: failed: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_RUN_FAILED
    except KeyboardInterrupt:
        print(f"tricept {args.command}: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        print(f"tricept {args.command}: failed: out of memory", file=sys.stderr)
        return EXIT_RUN_FAILED
    except Exception as exc:  # noqa: BLE001 - the last resort: a bug, reported in one line
        if os.environ.get("TRICEPT_TRACEBACK"):
            raise
        print(f"tricept {args.command}: failed: internal error {type(exc).__name__}: {exc} (a bug in tricept: "
              "rerun with TRICEPT_TRACEBACK=1 for the traceback and report it)", file=sys.stderr)
        return EXIT_RUN_FAILED


if __name__ == "__main__":
    sys.exit(main())
