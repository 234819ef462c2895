"""Command line (spec section 6): ``tricept generate | docs | cldk | simulate | plot | demo | bench``.

Exit status: 0 success, 1 a check found differences or a run failed (singular Jacobian, build
error: the one line says which), 2 bad input (the one-line message names
the file and the key), nothing written in that case.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tricept import __version__
from tricept.errors import InputError

EXIT_OK, EXIT_DIFF, EXIT_BAD_INPUT = 0, 1, 2


class UsageError(Exception):
    """A bad argument or input: reported as one line, exit status 2."""


def _cmd_generate(args: argparse.Namespace) -> int:
    from codegen.tree import TreeError, check_tree, write_tree
    from tricept.pipeline import render_model_file

    model, files = render_model_file(args.model)
    out = Path(args.out)
    if args.check:
        problems = check_tree(files, out)
        if problems:
            print(f"tricept generate --check: {out} differs from a fresh derivation of model "
                  f"'{model.name}' ({len(problems)} file(s)):", file=sys.stderr)
            for p in problems:
                print("  " + p, file=sys.stderr)
            print("Run `tricept generate` to update it.", file=sys.stderr)
            return EXIT_DIFF
        print(f"{out}: up to date with model '{model.name}' ({len(files)} files)")
        return EXIT_OK
    try:
        write_tree(files, out)
    except TreeError as exc:
        raise UsageError(str(exc)) from None
    print(f"{out}: wrote {len(files)} files for model '{model.name}' (sha256 {model.sha256[:12]})")
    return EXIT_OK


def _cmd_docs(args: argparse.Namespace) -> int:
    from codegen.docs import render_docs
    from codegen.tree import check_tree
    from derive.structure import gravity_dependencies, mass_matrix_dependencies
    from tricept.model import load_model

    model = load_model(None)
    files = render_docs(model.name, mass_matrix_dependencies(model), gravity_dependencies(model))
    out = Path(args.out)
    if args.check:
        problems = [p for p in check_tree(files, out) if "not produced" not in p]
        for p in problems:
            print("  " + p, file=sys.stderr)
        return EXIT_DIFF if problems else EXIT_OK
    out.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (out / name).write_text(text, encoding="utf-8")
    print(f"{out}: wrote {', '.join(files)}")
    return EXIT_OK


def _progress(message: str) -> None:
    print(f"[tricept] {message}", file=sys.stderr, flush=True)


def _cmd_demo(args: argparse.Namespace) -> int:
    from tricept.demo import run_demo

    return run_demo(args.model, Path(args.out))


def _cmd_cldk(args: argparse.Namespace) -> int:
    from tricept.cldk_run import OUTPUT_HEADER, parse_x0, run_cldk
    from tricept.csvio import write_csv
    from tricept.harness_lib import load_harness
    from tricept.model import load_model
    from tricept.trajectory import load_trajectory

    model = load_model(args.model)
    traj, dt = load_trajectory(Path(args.trajectory), model)
    x0 = parse_x0(args.x0, model)
    if args.gain is not None and not args.gain > 0:
        raise UsageError(f"--gain: must be positive, got {args.gain}")
    harness = load_harness(model, _progress)
    out = run_cldk(harness, traj, dt, args.variant, x0, args.gain, args.integrator)
    write_csv(Path(args.out), OUTPUT_HEADER, out)
    err = abs(out[:, 7:10]).max(axis=1)
    print(f"{args.out}: {len(out)} rows, dt {dt:.6g} s, variant {args.variant}; leg error max {err.max():.3g} m, "
          f"final {err[-1]:.3g} m")
    return EXIT_OK


def _cmd_simulate(args: argparse.Namespace) -> int:
    from tricept.csvio import write_csv
    from tricept.harness_lib import load_harness
    from tricept.model import load_model
    from tricept.scenario import load_scenario
    from tricept.sim_run import run_simulation

    model = load_model(args.model)
    scenario = load_scenario(args.scenario, model)
    harness = load_harness(model, _progress)
    columns, rows = run_simulation(harness, scenario)
    write_csv(Path(args.out), columns, rows)
    c = {n: rows[:, i] for i, n in enumerate(columns)}
    force = (c["fx"] ** 2 + c["fy"] ** 2 + c["fz"] ** 2) ** 0.5
    print(f"{args.out}: {len(rows)} rows over {scenario.duration} s; contact force peak {force.max():.4g} N, "
          f"final {force[-1]:.4g} N")
    return EXIT_OK


def _cmd_plot(args: argparse.Namespace) -> int:
    from tricept.plot import plot_result

    paths = plot_result(Path(args.result), Path(args.out))
    print("\n".join(str(p) for p in paths))
    return EXIT_OK


def _cmd_bench(args: argparse.Namespace) -> int:
    from tricept.bench import format_markdown, format_table, run_bench, write_json

    result = run_bench(args.model, Path(args.work), with_pinocchio=not args.no_pinocchio,
                       progress=lambda m: print(m, file=sys.stderr, flush=True))
    print(format_table(result))
    if args.json:
        write_json(result, Path(args.json))
    if args.markdown:
        Path(args.markdown).write_text(format_markdown(result))
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tricept", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"tricept {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    gen = sub.add_parser("generate", help="derive the model and write (or --check) its generated C")
    gen.add_argument("--model", metavar="FILE", help="model TOML (default: the shipped model)")
    gen.add_argument("--out", metavar="DIR", default="generated_c", help="output folder (default: generated_c)")
    gen.add_argument("--check", action="store_true", help="exit 1 with a diff summary if DIR is stale")
    gen.set_defaults(func=_cmd_generate)

    docs = sub.add_parser("docs", help="render the symbolic equations (sympy) as Markdown into docs/")
    docs.add_argument("--out", metavar="DIR", default="docs")
    docs.add_argument("--check", action="store_true", help="exit 1 if the rendered docs are stale")
    docs.set_defaults(func=_cmd_docs)
    bench = sub.add_parser("bench", help="time the generated code against Pinocchio (native, same flags)")
    bench.add_argument("--model", metavar="FILE", help="model TOML (default: the shipped model)")
    bench.add_argument("--json", metavar="FILE", help="also write every figure as JSON")
    bench.add_argument("--markdown", metavar="FILE", help="also write the tables as Markdown")
    bench.add_argument("--work", metavar="DIR", default="build/bench", help="build folder (default: build/bench)")
    bench.add_argument("--no-pinocchio", action="store_true", help="skip the Pinocchio comparison")
    bench.set_defaults(func=_cmd_bench)

    cldk = sub.add_parser("cldk", help="closed-loop direct kinematics along a joint trajectory CSV")
    cldk.add_argument("--trajectory", metavar="CSV", required=True,
                      help="header t,q1..q6,qd1..qd6, uniform time step")
    cldk.add_argument("--variant", choices=("inverse", "transpose"), required=True)
    cldk.add_argument("--out", metavar="CSV", required=True)
    cldk.add_argument("--model", metavar="FILE", help="model TOML (default: the shipped model)")
    cldk.add_argument("--x0", metavar="ALPHA,BETA,R,Q4,Q5,Q6", help="initial estimate (default: the home pose)")
    cldk.add_argument("--gain", type=float, metavar="K", help="CLDK gain, 1/s (default: stable at the time step)")
    cldk.add_argument("--integrator", choices=("euler", "heun"), default="euler")
    cldk.set_defaults(func=_cmd_cldk)

    simulate = sub.add_parser("simulate", help="closed-loop simulation of a scenario with the impedance controller")
    simulate.add_argument("scenario", metavar="SCENARIO", help="scenario TOML, or a shipped one: push, free")
    simulate.add_argument("--model", metavar="FILE", help="model TOML (default: the shipped model)")
    simulate.add_argument("--out", metavar="CSV", required=True)
    simulate.set_defaults(func=_cmd_simulate)

    plot = sub.add_parser("plot", help="PNG plots of a simulate or cldk result CSV")
    plot.add_argument("result", metavar="RESULT.csv")
    plot.add_argument("--out", metavar="DIR", required=True)
    plot.set_defaults(func=_cmd_plot)

    demo = sub.add_parser("demo", help="the main job end to end: derive, generate, build, CLDK, simulate, plot")
    demo.add_argument("--model", metavar="FILE", help="model TOML (default: the shipped model)")
    demo.add_argument("--out", metavar="DIR", default="out", help="output folder (default: out)")
    demo.set_defaults(func=_cmd_demo)
    return parser


def main(argv: list[str] | None = None) -> int:
    from tricept.build import BuildError
    from tricept.harness_lib import HarnessError

    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (InputError, UsageError) as exc:
        print(f"tricept {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except HarnessError as exc:
        print(f"tricept {args.command}: failed: {exc}", file=sys.stderr)
        return EXIT_DIFF
    except BuildError as exc:
        print(f"tricept {args.command}: build failed: {exc}", file=sys.stderr)
        return EXIT_DIFF


if __name__ == "__main__":
    sys.exit(main())
