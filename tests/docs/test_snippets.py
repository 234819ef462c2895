"""Every snippet runs (issue 28, point 1): each fenced code block of README.md, ARCHITECTURE.md,
examples/**/README.md and docs/*.md (not docs/spec.md, a copy of an external contract) is run,
compiled or parsed here, one test per block, named by its file and the line of its opening
fence (``docs/harness.md:200``).

Markers: an HTML comment on the line right before the fence (ARCHITECTURE.md, "Docs
conventions", says the same). An unmarked block is checked in full.

``<!-- snippet: excerpt -->``
    a fragment that is not meant to run; what a fragment allows is still checked: Python is
    compiled (skipped if it is not syntactically whole), TOML is parsed, shell gets ``bash -n``
    and its ``tricept`` lines are parsed. C is not compiled: prefer ``c-body``.
``<!-- snippet: c-body(PARAMS) -->``
    C statements: compiled as the body of ``void snippet(PARAMS)`` after ``#include <stdio.h>``
    and ``#include "th.h"``, in both precisions, not run. PARAMS declares what the fragment takes
    from its surroundings (``th_ctrl_state ctrl, int n_b``). The unused-variable and
    unused-parameter warnings are off for it (the rest of its function would use them).
``<!-- snippet: synopsis -->``
    shell usage lines (``[--model FILE]``, ``inverse|transpose``; an indented line continues
    the one above): every ``tricept`` line names a command that exists and only options that
    command has. Nothing is run.

The rules, by language:

python
    run as a script by a fresh interpreter (``sys.executable``, 300 s timeout, its output
    kept), the working directory a fresh temporary folder that holds ``my_robot.toml``, a copy of
    the shipped model (the name the docs give the reader's own file). No path into the checkout
    is given: a snippet reaches the shipped model by ``tricept.load_model()``. The harness it
    builds goes to the session's cache (tests/conftest.py).
c
    compiled with the harness's strict flags, ``-std=c99 -pedantic -Wall -Wextra -Werror -O2``,
    against harness/include and generated_c/, in double and in float (``-Dcasadi_real=float`` and
    ``-Wdouble-promotion -Wfloat-conversion``, as harness/CMakeLists.txt builds TRICEPT_REAL=float).
    A block with ``main`` is linked against the harness and the generated code of the same
    precision (one static library per precision and session) and run: exit status 0 in 60 s.
sh, bash, shell, console (its ``$ `` lines)
    ``bash -n``, then each command (continuation lines joined, split at ``&&``, ``||``, ``;``,
    ``|``), none of them run, except cheap ``tricept`` commands:

    - ``tricept ARGS``, ``./run tricept ARGS``, ``./run demo ARGS``: ARGS parsed by the real
      parser (``tricept.cli.build_parser``), so a command or option that does not exist fails;
      run in the temporary folder (60 s) when the command is cheap: ``--help``, ``--version``,
      ``dk``, ``params``;
    - ``./run test ARGS``: the paths among ARGS exist;
    - ``python -m MODULE``: the module is found; ``python -c CODE``: CODE compiles;
      ``python SCRIPT ARGS``: SCRIPT exists and names each ``--option`` of ARGS;
    - ``cmake -S DIR ... -DTRICEPT_NAME=...``: DIR/CMakeLists.txt names ``TRICEPT_NAME``;
    - any word (or the value after its ``=``) that starts with a folder of the checkout
      (``harness/``, ``tests/``, ``$PWD/generated_c``, ...) exists, a glob matches a file, unless
      it is an output (the word after ``--out``, ``-B``, ``--prefix``, ``>``, ...).
toml
    parsed (tomllib); its top-level tables tell what it is: a model file is loaded with
    ``tricept.model.load_model``, a scenario with ``tricept.io.scenario.load_scenario`` when it
    has every required table, else merged over the shipped ``push`` scenario (a model fragment:
    over the shipped model) and validated as the loaders do, so a fragment's keys and values are
    checked as a file using it would be.
cmake
    not configured (that needs an installed package: tests/codegen/test_c_package.py builds
    examples/consumer); ``find_package(tricept X.Y`` asks for this checkout's version and every
    ``tricept::NAME`` is a target that harness/CMakeLists.txt exports.
text, output, console-output, none
    not code. Any other language fails until it has a rule here.

Every block, of any language: no absolute path into this checkout.
"""

from __future__ import annotations

import contextlib
import functools
import glob
import hashlib
import importlib.util
import io
import os
import re
import shlex
import shutil
import subprocess
import sys
import tomllib
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.conftest import ROOT, STRICT_CFLAGS, compiler_command, made_once

# ---------------------------------------------------------------------------------------------
# The blocks

EXCLUDED = {"docs/spec.md"}  # a copy of an external contract: not edited, not tested


def doc_files() -> list[Path]:
    files = [ROOT / "README.md", ROOT / "ARCHITECTURE.md", *sorted((ROOT / "examples").rglob("README.md")),
             *sorted((ROOT / "docs").glob("*.md"))]
    return [f for f in files if f.relative_to(ROOT).as_posix() not in EXCLUDED]


FENCE = re.compile(r"^(?P<indent>[ \t]*)(?P<fence>`{3,}|~{3,})[ \t]*(?P<info>[^`\s]*)")
MARKER = re.compile(r"^\s*<!--\s*snippet:\s*(?P<kind>[a-z-]+)\s*(?:\((?P<args>.*)\))?\s*-->\s*$")
ANY_MARKER = re.compile(r"^\s*<!--\s*snippet\b")  # a marker is a line of its own
MARKERS = {"excerpt", "c-body", "synopsis"}

PYTHON = {"python", "py", "python3"}
C = {"c"}
SHELL = {"sh", "bash", "shell", "console"}
TOML = {"toml"}
CMAKE = {"cmake"}
NOT_CODE = {"", "text", "txt", "output", "console-output", "none", "plain"}


@dataclass(frozen=True)
class Block:
    path: str   # relative to the checkout
    line: int   # of the opening fence, 1-based
    lang: str
    text: str   # the block's lines, the fence's indentation removed
    marker: str | None = None
    args: str | None = None

    @property
    def id(self) -> str:
        return f"{self.path}:{self.line}"


def extract(path: Path) -> list[Block]:
    """The fenced blocks of a Markdown file with their language, line and marker."""
    rel = path.relative_to(ROOT).as_posix()
    lines = path.read_text(encoding="utf-8").splitlines()
    blocks, i = [], 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        fence, indent = m["fence"], len(m["indent"])
        body, j = [], i + 1
        while j < len(lines) and not re.fullmatch(rf"[ \t]*{re.escape(fence[0])}{{{len(fence)},}}[ \t]*", lines[j]):
            line = lines[j]
            strip = len(line) - len(line.lstrip(" \t"))
            body.append(line[min(indent, strip):])
            j += 1
        marker = MARKER.match(lines[i - 1]) if i > 0 else None
        blocks.append(Block(rel, i + 1, m["info"].lower(), "\n".join(body) + "\n",
                            marker["kind"] if marker else None, marker["args"] if marker else None))
        i = j + 1
    return blocks


ALL_BLOCKS = [b for f in doc_files() for b in extract(f)]
CODE_BLOCKS = [b for b in ALL_BLOCKS if b.lang not in NOT_CODE]


def test_the_docs_have_blocks_of_every_kind():
    langs = {b.lang for b in CODE_BLOCKS}
    assert {"python", "c", "sh", "toml"} <= langs, langs


def test_markers_are_known_and_stand_right_before_a_fence():
    """A marker that is misspelt, on the wrong kind of block or not right before a fence would
    silently let a block run, or not run, as nobody meant."""
    problems = []
    by_place = {(b.path, b.line): b for b in ALL_BLOCKS}
    for f in doc_files():
        rel = f.relative_to(ROOT).as_posix()
        for n, line in enumerate(f.read_text(encoding="utf-8").splitlines(), start=1):
            if not ANY_MARKER.search(line):
                continue
            m = MARKER.match(line)
            block = by_place.get((rel, n + 1))
            if m is None or m["kind"] not in MARKERS:
                problems.append(f"{rel}:{n}: unknown snippet marker {line.strip()!r} (known: {sorted(MARKERS)})")
            elif block is None:
                problems.append(f"{rel}:{n}: snippet marker not on the line right before a fence")
            elif m["kind"] == "c-body" and block.lang not in C:
                problems.append(f"{rel}:{n}: c-body on a {block.lang or 'plain'} block")
            elif m["kind"] == "synopsis" and block.lang not in SHELL:
                problems.append(f"{rel}:{n}: synopsis on a {block.lang or 'plain'} block")
            elif m["kind"] != "c-body" and m["args"] is not None:
                problems.append(f"{rel}:{n}: {m['kind']} takes no arguments")
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("block", CODE_BLOCKS, ids=[b.id for b in CODE_BLOCKS])
def test_snippet(block: Block, tmp_path, request):
    assert str(ROOT) not in block.text, f"{block.id}: an absolute path into this checkout ({ROOT}): make it relative"
    if block.lang in PYTHON:
        check_python(block, tmp_path)
    elif block.lang in C:
        check_c(block, tmp_path, request)
    elif block.lang in SHELL:
        check_shell(block, tmp_path)
    elif block.lang in TOML:
        check_toml(block, tmp_path)
    elif block.lang in CMAKE:
        check_cmake(block)
    else:
        pytest.fail(f"{block.id}: no rule for ```{block.lang} blocks (tests/docs/test_snippets.py): add one, "
                    f"or use a language of {sorted(PYTHON | C | SHELL | TOML | CMAKE)} or text")


# ---------------------------------------------------------------------------------------------
# Python

SHIPPED_MODEL = ROOT / "tricept" / "models" / "tricept.toml"


def _workdir(tmp_path: Path) -> Path:
    work = tmp_path / "work"
    work.mkdir()
    shutil.copy(SHIPPED_MODEL, work / "my_robot.toml")
    return work


def check_python(block: Block, tmp_path: Path) -> None:
    try:
        code = compile(block.text, block.id, "exec")
    except SyntaxError as exc:
        if block.marker == "excerpt":
            pytest.skip(f"an excerpt that is not syntactically whole ({exc.msg}, line {exc.lineno})")
        pytest.fail(f"{block.id}: not valid Python: {exc}")
    del code
    if block.marker == "excerpt":
        return  # compiled: all an excerpt allows
    work = _workdir(tmp_path)
    script = work / "snippet.py"
    script.write_text(block.text, encoding="utf-8")
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, str(script)], cwd=work, env=env, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, \
        f"{block.id} exited with {proc.returncode}:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"


# ---------------------------------------------------------------------------------------------
# C

REALS = ("double", "float")
INCLUDES = ["-I", str(ROOT / "harness" / "include"), "-I", str(ROOT / "generated_c")]
C_BODY_RELAXED = ["-Wno-unused-parameter", "-Wno-unused-but-set-parameter", "-Wno-unused-variable",
                  "-Wno-unused-but-set-variable"]
HAS_MAIN = re.compile(r"\bint\s+main\s*\(")


def c_flags(real: str) -> list[str]:
    flags = [*STRICT_CFLAGS, "-O2", *INCLUDES]
    if real == "float":
        flags += ["-Dcasadi_real=float", "-Wdouble-promotion", "-Wfloat-conversion"]
    return flags


def _library_sources() -> list[Path]:
    return sorted((ROOT / "harness" / "src").glob("*.c")) + sorted((ROOT / "generated_c").glob("*.c"))


def _build_library(folder: Path, real: str) -> Path:
    """The harness and the generated code of one precision as one static library (unoptimised:
    the snippets only need it to link and run)."""
    flags = [*STRICT_CFLAGS, "-O0", *INCLUDES, "-I", str(ROOT / "harness" / "src")]
    if real == "float":
        flags += ["-Dcasadi_real=float", "-Wdouble-promotion", "-Wfloat-conversion"]
    sources = _library_sources()
    objects = [folder / f"{i:03d}_{s.stem}.o" for i, s in enumerate(sources)]

    def cc(pair):
        return subprocess.run([*compiler_command(), *flags, "-c", str(pair[0]), "-o", str(pair[1])],
                              capture_output=True, text=True)
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
        procs = list(pool.map(cc, zip(sources, objects)))
    for src, proc in zip(sources, procs):
        assert proc.returncode == 0, f"{src}:\n{proc.stderr}"
    lib = folder / f"libsnippets_{real}.a"
    subprocess.run(["ar", "rcs", str(lib), *map(str, objects)], check=True, capture_output=True)
    return lib


@pytest.fixture(scope="session")
def snippet_libraries(tmp_path_factory):
    """``get(real)``: the static library of that precision, built once per session (shared by
    pytest-xdist workers), keyed by the sources' contents."""
    digest = hashlib.sha256(b"".join(p.read_bytes() for p in [*_library_sources(),
                                                               *sorted((ROOT / "harness").rglob("*.h")),
                                                               *sorted((ROOT / "generated_c").glob("*.h"))]))
    key = digest.hexdigest()[:16]
    return lambda real: made_once(tmp_path_factory, f"snippet-lib-{real}-{key}",
                                  lambda folder: _build_library(folder, real))


def c_source(block: Block) -> str:
    """The translation unit of a C block, ``#line`` pointing the compiler's messages at the doc."""
    where = f'#line {block.line + 1} "{ROOT / block.path}"\n'
    if block.marker == "c-body":
        params = (block.args or "").strip() or "void"
        return f'#include <stdio.h>\n#include "th.h"\n\nvoid snippet({params});\nvoid snippet({params}) {{\n' \
               f"{where}{block.text}}}\n"
    return where + block.text


def check_c(block: Block, tmp_path: Path, request) -> None:
    if block.marker == "excerpt":
        pytest.skip("a C excerpt is not compiled (mark it c-body to compile it as a function body)")
    src = tmp_path / "snippet.c"
    src.write_text(c_source(block), encoding="utf-8")
    main = block.marker != "c-body" and HAS_MAIN.search(block.text) is not None
    failures = []
    for real in REALS:
        flags = c_flags(real) + (C_BODY_RELAXED if block.marker == "c-body" else [])
        obj = tmp_path / f"snippet_{real}.o"
        proc = subprocess.run(["cc", *flags, "-c", str(src), "-o", str(obj)], capture_output=True, text=True)
        if proc.returncode != 0 or proc.stderr:
            failures.append(f"{real}: cc {' '.join(flags)}\n{proc.stderr}")
            continue
        if not main:
            continue
        lib = request.getfixturevalue("snippet_libraries")(real)
        exe = tmp_path / f"snippet_{real}"
        proc = subprocess.run(["cc", str(obj), str(lib), "-lm", "-o", str(exe)], capture_output=True, text=True)
        if proc.returncode != 0:
            failures.append(f"{real}: link\n{proc.stderr}")
            continue
        run = subprocess.run([str(exe)], cwd=tmp_path, capture_output=True, text=True, timeout=60)
        if run.returncode != 0:
            failures.append(f"{real}: exit status {run.returncode}\n{run.stdout[-2000:]}\n{run.stderr[-2000:]}")
    assert not failures, f"{block.id}:\n" + "\n".join(failures)


# ---------------------------------------------------------------------------------------------
# Shell

CHEAP_COMMANDS = {"--help", "-h", "--version", "dk", "params"}
REPO_DIRS = ("harness", "tests", "examples", "docs", "tricept", "generated_c", "codegen", "derive")
OUTPUT_OPTIONS = {"--out", "-B", "--work", "--json", "--markdown", "--plots", "--prefix", "-o", ">", ">>", "2>",
                  "--cppcheck-build-dir"}
OPERATORS = {"&&", "||", ";", "|", "&", ";;", "(", ")", "|&"}
KEYWORDS = {"do", "then", "else", "elif", "if", "while", "until", "!", "{", "}"}
PYTEST_VALUE_OPTIONS = {"-k", "-m", "-o", "-p", "-n", "--maxprocesses", "--dist", "--durations", "-c",
                        "--rootdir", "--basetemp"}


def _commands_of(block: Block) -> str:
    """The block's shell text: a console block's ``$ `` lines only."""
    if block.lang != "console":
        return block.text
    return "\n".join(line[2:] for line in block.text.splitlines() if line.startswith("$ ")) + "\n"


def shell_segments(text: str) -> list[list[str]]:
    """Each simple command of a shell text as its words: continuation lines joined, comments
    dropped, split at the control operators, redirections and variable assignments removed,
    ``for``/``do`` and the like stripped."""
    segments = []
    for line in text.replace("\\\n", " ").splitlines():
        lex = shlex.shlex(line, posix=True, punctuation_chars=True)
        lex.whitespace_split = True
        lex.commenters = "#"
        words: list[str] = []
        tokens = list(lex)
        k = 0
        while k < len(tokens):
            tok = tokens[k]
            if tok in OPERATORS:
                segments.append(words)
                words = []
            elif set(tok) <= set("<>&"):
                if words and words[-1].isdigit():
                    words.pop()
                words.append(tok if tok != ">&" else ">")  # the redirection and its target stay (outputs)
                if k + 1 < len(tokens):
                    words.append(tokens[k + 1])
                k += 1
            else:
                words.append(tok)
            k += 1
        segments.append(words)
    out = []
    for words in segments:
        while words and (words[0] in KEYWORDS or re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*=.*", words[0])):
            words = words[1:]
        if words and words[0] == "for":
            continue  # for NAME in WORDS: the loop's words are not a command
        if words and words[0] not in {"done", "fi", "esac"}:
            out.append(words)
    return out


@functools.cache
def _parser():
    """The command line's parser (parse_args leaves it as it was: one serves every check)."""
    from tricept.cli import build_parser

    return build_parser()


def _subcommands(parser) -> dict:
    import argparse

    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return sub.choices


def parse_tricept(argv: list[str]) -> str | None:
    """None if ``tricept ARGV`` parses, else argparse's message."""
    from tricept.cli import _protect_negative_lists

    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            _parser().parse_args(_protect_negative_lists(list(argv)))
    except SystemExit as exc:
        if exc.code not in (0, None):
            return err.getvalue().strip() or f"exit status {exc.code}"
    return None


def check_synopsis_line(words: list[str]) -> list[str]:
    """A usage line: the command exists and each --option is one of its options."""
    words = [w.strip("[]") for w in words]
    words = [w for w in words if w and w not in {"...", "|"}]
    commands = _subcommands(_parser())
    if not words or words[0].startswith("-"):
        top = {s for a in _parser()._actions for s in a.option_strings}
        return [f"tricept {w}: no such option" for w in words if w.startswith("-") and w.split("=")[0] not in top]
    command = words[0]
    if command not in commands:
        return [f"tricept {command}: no such command (commands: {', '.join(commands)})"]
    options = {s for a in commands[command]._actions for s in a.option_strings}
    given = [part.split("=")[0] for w in words[1:] for part in w.split("|") if part.startswith("--")]
    return [f"tricept {command} {option}: no such option (options: {', '.join(sorted(options))})"
            for option in given if option not in options]


def _tricept_argv(words: list[str]) -> list[str] | None:
    """The tricept arguments of a command (``tricept X``, ``./run tricept X``, ``./run demo X``),
    else None."""
    if Path(words[0]).name == "tricept":
        return words[1:]
    if words[0] == "./run" and len(words) > 1 and words[1] in {"tricept", "demo"}:
        return words[2:] if words[1] == "tricept" else ["demo", *words[2:]]
    return None


def _repo_path_problems(words: list[str]) -> list[str]:
    problems = []
    for k, word in enumerate(words):
        if k > 0 and words[k - 1] in OUTPUT_OPTIONS:
            continue
        for value in {word, word.split("=", 1)[-1]}:
            value = value.removeprefix("$PWD/")
            if "$" in value or not (value in REPO_DIRS or value.split("/")[0] in REPO_DIRS and "/" in value):
                continue
            if glob.has_magic(value):
                if not glob.glob(str(ROOT / value)):
                    problems.append(f"{value}: matches no file of the checkout")
            elif not (ROOT / value.split("::")[0]).exists():
                problems.append(f"{value}: no such file or folder in the checkout")
    return problems


def _python_problems(words: list[str]) -> list[str]:
    args = words[1:]
    if not args:
        return []
    if args[0] == "-m" and len(args) > 1:
        return [] if importlib.util.find_spec(args[1]) is not None else [f"python -m {args[1]}: no such module"]
    if args[0] == "-c" and len(args) > 1:
        try:
            compile(args[1], "<python -c>", "exec")
        except SyntaxError as exc:
            return [f"python -c: {exc}"]
        return []
    script = ROOT / args[0]
    if not script.is_file():
        return [f"python {args[0]}: no such script in the checkout"]
    source = script.read_text(encoding="utf-8")
    return [f"python {args[0]} {a}: the script does not name {a}" for a in args[1:]
            if a.startswith("--") and f'"{a.split("=")[0]}"' not in source and f"'{a.split('=')[0]}'" not in source]


def _cmake_problems(words: list[str]) -> list[str]:
    if "-S" not in words:
        return []
    source = words[words.index("-S") + 1].removeprefix("$PWD/")
    lists = ROOT / source / "CMakeLists.txt"
    if not lists.is_file():
        return [f"cmake -S {source}: no CMakeLists.txt there"]
    text = lists.read_text(encoding="utf-8")
    return [f"cmake -S {source} {w.split('=')[0]}: {source}/CMakeLists.txt has no {w[2:].split('=')[0]}"
            for w in words if w.startswith("-DTRICEPT_") and w[2:].split("=")[0] not in text]


def _pytest_problems(args: list[str]) -> list[str]:
    problems, skip = [], False
    for a in args:
        if skip:
            skip = False
        elif a in PYTEST_VALUE_OPTIONS:
            skip = True
        elif not a.startswith("-") and not (ROOT / a.split("::")[0]).exists():
            problems.append(f"./run test {a}: no such test path")
    return problems


def check_shell(block: Block, tmp_path: Path) -> None:
    text = _commands_of(block)
    syntax = subprocess.run(["bash", "-n"], input=text, capture_output=True, text=True)
    assert syntax.returncode == 0, f"{block.id}: bash -n:\n{syntax.stderr}"
    problems: list[str] = []
    if block.marker == "synopsis":
        joined = re.sub(r"\n[ \t]+", " ", text.replace("\\\n", " "))
        for line in joined.splitlines():
            words = shlex.split(line, comments=True)
            if words and (argv := _tricept_argv(words)) is not None:
                problems += check_synopsis_line(argv)
        assert not problems, f"{block.id}:\n" + "\n".join(problems)
        return
    to_run = []
    for words in shell_segments(text):
        problems += _repo_path_problems(words)
        argv = _tricept_argv(words)
        name = Path(words[0]).name
        if argv is not None:
            message = parse_tricept(argv)
            if message:
                problems.append(f"tricept {' '.join(argv)}: {message}")
            elif argv and argv[0] in CHEAP_COMMANDS and block.marker != "excerpt":
                to_run.append(argv)
        elif words[0] == "./run":
            if len(words) > 1 and words[1] == "test":
                problems += _pytest_problems(words[2:])
            else:
                problems.append(f"./run {' '.join(words[1:])}: ./run knows demo, test and tricept")
        elif re.fullmatch(r"python3?(\.\d+)?", name):
            problems += _python_problems(words)
        elif name == "cmake":
            problems += _cmake_problems(words)
    assert not problems, f"{block.id}:\n" + "\n".join(problems)
    if to_run:
        work = _workdir(tmp_path)
        for argv in to_run:
            proc = subprocess.run([sys.executable, "-m", "tricept.cli", *argv], cwd=work, capture_output=True,
                                  text=True, timeout=60)
            assert proc.returncode == 0, \
                f"{block.id}: tricept {' '.join(argv)}:\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}"


# ---------------------------------------------------------------------------------------------
# TOML

MODEL_TABLES = {"name", "gravity", "geometry", "limits", "bodies", "legs", "home", "calibration"}
MODEL_REQUIRED = {"name", "gravity", "geometry", "limits", "bodies", "legs"}
SCENARIO_TABLES = {"simulation", "target", "controller", "impedance", "initial", "environment", "disturbances",
                   "cldk", "sensors", "faults", "supervisor"}
SCENARIO_REQUIRED = {"simulation", "target", "controller", "impedance"}


def _merged(base: dict, over: dict) -> dict:
    out = dict(base)
    for key, value in over.items():
        out[key] = _merged(base[key], value) if isinstance(value, dict) and isinstance(base.get(key), dict) else value
    return out


def check_toml(block: Block, tmp_path: Path) -> None:
    from tricept.model.validate import ModelNumber, ValidationError, read_toml

    try:
        data = tomllib.loads(block.text, parse_float=ModelNumber)
    except tomllib.TOMLDecodeError as exc:
        pytest.fail(f"{block.id}: invalid TOML: {exc}")
    if block.marker == "excerpt" or not data:
        return
    keys = set(data)
    path = tmp_path / "snippet.toml"
    path.write_text(block.text, encoding="utf-8")
    if keys <= SCENARIO_TABLES:
        from tricept.io.scenario import SHIPPED_SCENARIOS, load_scenario, parse_scenario
        from tricept.model import load_model

        model = load_model()
        if SCENARIO_REQUIRED <= keys:
            load_scenario(path, model)
            return
        _, push = read_toml(SHIPPED_SCENARIOS / "push.toml", "scenario")
        try:
            parse_scenario(_merged(push, data), model)
        except ValidationError as exc:
            pytest.fail(f"{block.id}, merged over the push scenario:\n" + "\n".join(exc.problems))
    elif keys <= MODEL_TABLES:
        from tricept.model import load_model
        from tricept.model.loader import parse_model

        if MODEL_REQUIRED <= keys:
            load_model(path)
            return
        _, shipped = read_toml(SHIPPED_MODEL, "model file")
        try:
            parse_model(_merged(shipped, data))
        except ValidationError as exc:
            pytest.fail(f"{block.id}, merged over the shipped model:\n" + "\n".join(exc.problems))


# ---------------------------------------------------------------------------------------------
# CMake


def check_cmake(block: Block) -> None:
    from tricept.version import __version__

    lists = (ROOT / "harness" / "CMakeLists.txt").read_text(encoding="utf-8")
    exported = set(re.findall(r"EXPORT_NAME\s+(\w+)", lists))
    problems = []
    for version in re.findall(r"find_package\(\s*tricept\s+([0-9][0-9.]*)", block.text):
        if version.split(".")[:2] != __version__.split(".")[:2]:
            problems.append(f"find_package(tricept {version}): this checkout builds {__version__} (SameMinorVersion)")
    for target in re.findall(r"tricept::(\w+)", block.text):
        if target not in exported:
            problems.append(f"tricept::{target}: not exported (harness/CMakeLists.txt exports {sorted(exported)})")
    assert not problems, f"{block.id}:\n" + "\n".join(problems)


def test_rules_parse_shell_as_meant():
    """The shell splitting that the checks stand on."""
    assert shell_segments("cd /tmp && a b \\\n  c | d; e 2> f.txt  # g\n") == [
        ["cd", "/tmp"], ["a", "b", "c"], ["d"], ["e", ">", "f.txt"]]
    assert shell_segments("CC=clang cmake -S x\nfor t in a b; do\n  x $t\ndone\n") == [
        ["cmake", "-S", "x"], ["x", "$t"]]
    assert parse_tricept(["dk", "1,2,3", "--json"]) is None
    assert parse_tricept(["dk", "1,2,3", "--jsn"]) is not None
    assert parse_tricept(["no-such-command"]) is not None
    assert check_synopsis_line(["cldk", "--trajectory", "T.csv", "--variant", "inverse|transpose",
                                "[--model", "FILE]"]) == []
    assert check_synopsis_line(["cldk", "[--modle", "FILE]"])
    assert _repo_path_problems(["cmake", "-S", "harness", "-DX=$PWD/generated_c", "--out", "docs/nothing"]) == []
    assert _repo_path_problems(["ls", "harness/no_such_file.c", "tests/*.nothing"])
