"""Command line: ``tricept generate | docs | demo | bench`` (spec section 6).

Exit status: 0 success, 1 a check found differences, 2 bad input (the one-line message names
the file and the key), nothing written in that case.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tricept import __version__
from tricept.model import ModelError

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


def _cmd_demo(args: argparse.Namespace) -> int:
    from tricept.build import BuildError
    from tricept.demo import run_demo

    try:
        return run_demo(args.model, Path(args.out))
    except BuildError as exc:
        print(f"tricept demo: build failed: {exc}", file=sys.stderr)
        return EXIT_DIFF


def _cmd_bench(args: argparse.Namespace) -> int:
    from tricept.bench import format_table, run_bench, write_json

    result = run_bench(args.model, Path(args.work), with_pinocchio=not args.no_pinocchio,
                       progress=lambda m: print(m, file=sys.stderr, flush=True))
    print(format_table(result))
    if args.json:
        write_json(result, Path(args.json))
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
    bench.add_argument("--work", metavar="DIR", default="build/bench", help="build folder (default: build/bench)")
    bench.add_argument("--no-pinocchio", action="store_true", help="skip the Pinocchio comparison")
    bench.set_defaults(func=_cmd_bench)

    demo = sub.add_parser("demo", help="the main job end to end: derive, generate, build, run")
    demo.add_argument("--model", metavar="FILE", help="model TOML (default: the shipped model)")
    demo.add_argument("--out", metavar="DIR", default="out", help="output folder (default: out)")
    demo.set_defaults(func=_cmd_demo)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ModelError, UsageError) as exc:
        print(f"tricept {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
