"""The documentation's measured numbers, rendered from the JSON that measured them.

Budgets, instruction counts, ratios and accuracies in README.md, docs/ and examples/ are not
typed in: ``tricept docs`` renders them from the JSON files ``tricept bench``, the Cortex-M4F
bench and the studies write (each stamped with the date and the machine), and
``tricept docs --check`` fails when a document and its source disagree. Two markers, both HTML
comments, so that the Markdown reads normally:

- a block, filled by a named renderer (``RENDERERS``) from files relative to the repository::

      <!-- measured: m4f-budget docs/bench/m4f-tricept.json docs/bench/m4f-asym.json -->
      ...rendered Markdown...
      <!-- /measured -->

- an inline value, a path into one JSON file and a Python format spec::

      <!-- m: docs/bench/tricept.json | ratios.control_cycle / pinocchio_rnea | .2f -->0.66<!-- /m -->

  FORMAT ``len`` renders how many elements a list (or keys an object) has. An optional
  fourth field ``*N`` or ``/N`` changes the unit (instructions / 168 = us at 168 MHz).
  Path segments are separated by dots; a segment selects a key of an object (a key with dots
  in it is the shortest run of segments that names one), an index of a list, or
  ``field=value``, the element of a list whose ``field`` is ``value``. ``@measured``
  as the path renders the file's date and machine.

Everything between a marker and its end is the renderer's: edit the JSON (by measuring again),
never the rendered text.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Callable

from tricept.errors import InputError

_BLOCK = re.compile(r"(<!-- measured: (?P<args>[^>]*?) -->\n)(?P<body>.*?)(<!-- /measured -->)", re.DOTALL)
_INLINE = re.compile(r"(<!-- m: (?P<args>[^>]*?) -->)(?P<body>.*?)(<!-- /m -->)", re.DOTALL)
# The documents that may hold markers, relative to the repository.
DOCUMENTS = ("README.md", "ARCHITECTURE.md", "docs/*.md", "examples/*/README.md")


class Sources:
    """The JSON files of one rendering, each read once, relative to ``root``."""

    def __init__(self, root: Path):
        self.root = Path(root)
        self._cache: dict[str, dict] = {}

    def __call__(self, name: str) -> dict:
        if name not in self._cache:
            path = self.root / name
            try:
                self._cache[name] = json.loads(path.read_text(encoding="utf-8"))
            except FileNotFoundError:
                raise InputError(f"{path}: the measurement a document renders from is missing") from None
        return self._cache[name]


def lookup(data, path: str):
    """The value at dotted ``path`` in ``data`` (see the module docstring)."""
    value = data
    segs = path.split(".")
    while segs:
        seg = segs.pop(0).strip()
        if isinstance(value, list) and "=" in seg:
            # field=value; a value with dots in it (psi_deg=1.0) is the shortest run of
            # segments that one element matches.
            for n in range(len(segs) + 1):
                field, want = ".".join([seg, *segs[:n]]).split("=", 1)
                match = [v for v in value if isinstance(v, dict) and str(v.get(field.strip())) == want.strip()]
                if len(match) == 1:
                    value, segs = match[0], segs[n:]
                    break
            else:
                raise KeyError(f"{seg!r}: no single element matches")
        elif isinstance(value, list):
            value = value[int(seg)]
        elif isinstance(value, dict):
            # A key with dots in it ("wrench noise 0.5 N"): the shortest run of segments
            # that names a key of the object.
            for n in range(len(segs) + 1):
                joined = ".".join([seg, *segs[:n]]).strip()
                if joined in value:
                    value, segs = value[joined], segs[n:]
                    break
            else:
                raise KeyError(f"{seg!r} not found")
        else:
            raise KeyError(f"{seg!r} not found")
    return value


def provenance(data: dict) -> str:
    """Date and machine of one measurement, as the documents print them."""
    m = data.get("machine")
    if not data.get("date") or not isinstance(m, dict):
        raise KeyError("the file records no date and machine (measure again: the benches stamp them)")
    return f"{data['date']}, {m['cpu']}, {m['cores']} cores"


def _inline(args: str, sources: Sources) -> str:
    parts = [p.strip() for p in args.split("|")]
    if len(parts) not in (2, 3, 4):
        raise ValueError("expected `FILE | PATH | FORMAT [| *N or /N]` or `FILE | @measured`")
    data = sources(parts[0])
    if parts[1] == "@measured":
        return provenance(data)
    value = lookup(data, parts[1])
    if len(parts) == 4:
        op, factor = parts[3][:1], float(parts[3][1:])
        if op not in "*/":
            raise ValueError(f"{parts[3]!r}: a unit change is *N or /N")
        value = value * factor if op == "*" else value / factor
    spec = parts[2] if len(parts) >= 3 else ""
    if spec == "len":  # how many: of a list or an object's keys
        return str(len(value))
    return format(value, spec)


# Named block renderers: (Sources, *arguments) -> Markdown, defined at the end of the module.
Renderer = Callable[..., str]
RENDERERS: dict[str, Renderer] = {}


def renderer(name: str):
    def register(fn: Renderer) -> Renderer:
        RENDERERS[name] = fn
        return fn
    return register


def render_text(text: str, sources: Sources, where: str = "") -> str:
    """``text`` with every marker's content rendered anew. A marker that cannot be rendered
    raises InputError naming the document, the line and the reason."""

    def line_of(pos: int) -> str:
        return f"{where}:{text.count(chr(10), 0, pos) + 1}"

    def block(m: re.Match) -> str:
        name, *args = m.group("args").split()
        if name not in RENDERERS:
            raise InputError(f"{line_of(m.start())}: unknown renderer {name!r} (known: {', '.join(sorted(RENDERERS))})")
        try:
            body = RENDERERS[name](sources, *args).rstrip("\n") + "\n"
        except (KeyError, IndexError, TypeError, ValueError) as exc:
            raise InputError(f"{line_of(m.start())}: renderer {name} {' '.join(args)}: {exc}") from None
        return m.group(1) + body + m.group(4)

    def inline(m: re.Match) -> str:
        try:
            return m.group(1) + _inline(m.group("args"), sources) + m.group(4)
        except (KeyError, IndexError, TypeError, ValueError) as exc:
            raise InputError(f"{line_of(m.start())}: {m.group('args').strip()}: {exc}") from None

    return _INLINE.sub(inline, _BLOCK.sub(block, text))


def documents(root: Path) -> list[Path]:
    root = Path(root)
    return sorted({p for pattern in DOCUMENTS for p in root.glob(pattern) if p.name != "spec.md"})


def render_documents(root: Path) -> dict[Path, tuple[str, str]]:
    """``{document: (on disk, rendered)}`` for every document that holds a marker."""
    sources = Sources(root)
    out = {}
    for path in documents(root):
        text = path.read_text(encoding="utf-8")
        if "<!-- measured:" in text or "<!-- m:" in text:
            out[path] = (text, render_text(text, sources, str(path.relative_to(root))))
    return out


def _kib(n: float) -> str:
    return f"{n / 1024:.1f} KB"


def _int(n: float) -> str:
    return f"{round(n):,}"


def _range(values) -> str:
    lo, hi = min(values), max(values)
    return _int(lo) if round(lo) == round(hi) else f"{_int(lo)}-{_int(hi)}"


@renderer("bench-host")
def _bench_host(sources: Sources, path: str) -> str:
    """`tricept bench`'s tables (tricept.bench.host.format_markdown) of one JSON file."""
    from tricept.bench.host import format_markdown

    data = sources(path)
    return f"Measured {provenance(data)} (`{path}`).\n\n" + format_markdown(data)


def _cycle_parts(build: dict) -> str:
    """Median instructions of the cycle's three calls."""
    return " / ".join(_int(build["cycle"][k]["median"]) for k in ("cldk", "path", "ctrl"))


def _cycle_stack(build: dict) -> str:
    return f"{_int(build['cycle_stack_max'])} B / {_int(build['cycle_stack_bound'])} B"


def _step_frames(build: dict) -> str:
    """``th_ctrl_step``'s frame and those of the two steps it dispatches to (ctrl_steps.h), which
    are never on the stack together."""
    frames = build["core"]["frames"]
    return (f"{_int(frames['controller']['th_ctrl_step'])} B + fused "
            f"{_int(frames['ctrl_fused']['th_ctrl_fused_step'])} B or separate "
            f"{_int(frames['ctrl_separate']['th_ctrl_separate_step'])} B")


def _m4f_rows(data: dict) -> list[tuple[str, str]]:
    f = data["builds"]["float"]
    c, link, tot, st = f["cycle"], f["linked"], f["totals"], f["state_bytes"]
    core, gen = link["libtricept_core.a"], link["libtricept_generated.a"]
    every = data["builds"]["float"]["linked_every_function"]["libtricept_generated.a"]
    return [
        ("flash a controller links (core + the generated functions it calls)",
         f"{_kib(core + gen)} ({core / 1024:.1f} + {gen / 1024:.1f})"),
        ("flash of every generated function linked (CasADi's metadata functions dropped by `--gc-sections`)",
         _kib(every)),
        ("text of every object, generated + core", _kib(tot["generated_text"] + tot["core_text"])),
        ("libm pulled in (`sinf`, `cosf`, `sqrtf`, `atan2f`, ...)", _kib(link["libm.a"])),
        ("RAM: data + bss of core and generated code", _int(tot["generated_data_bss"] + tot["core_data_bss"])),
        ("stack of one control cycle, measured (painted) / bound from the call graph", _cycle_stack(f)),
        ("frames of `th_ctrl_step` and its two steps (`-fstack-usage`)", _step_frames(f)),
        (f"instructions per control cycle (median of {data['cycles']})", _int(c["cycle"]["median"])),
        ("of which `th_cldk_step` / `th_path_eval` / `th_ctrl_step`", _cycle_parts(f)),
        ("caller's structures: `th_cldk_state` + `th_ctrl_state` + `th_ctrl_params` (Arm EABI)",
         f"{st['th_cldk_state']} + {st['th_ctrl_state']} + {st['th_ctrl_params']} B"),
        ("double precision (software): instructions per cycle, stack",
         f"{_int(data['builds']['double']['cycle']['cycle']['median'])}, "
         f"{_int(data['builds']['double']['cycle_stack_max'])} B"),
    ]


@renderer("m4f-budget")
def _m4f_budget(sources: Sources, *paths: str) -> str:
    """The Cortex-M4F budget of one or more models, float unless marked, side by side."""
    from tricept.bench.mcu import optimisation_flags

    data = [sources(p) for p in paths]
    rows = [_m4f_rows(d) for d in data]
    gcc, qemu = data[0]["gcc"], data[0]["qemu"]
    gcc = f"{gcc.split()[0]} {gcc.split(')')[-1].split()[0]}" if ")" in gcc else gcc
    qemu = f"QEMU {qemu.split()[3]}" if qemu.startswith("QEMU emulator version") else qemu
    lines = [f"Measured by `tricept bench --target cortex-m4f` ({gcc}, `{optimisation_flags(data[0]['flags'])}`, float; "
             "instructions counted under "
             f"{qemu} `-icount`) on "
             + "; ".join(f"`{d['model']}` {provenance(d)}" for d in data) + ".", "",
             "| what | " + " | ".join(f"`{d['model']}`" for d in data) + " |",
             "| --- |" + " ---: |" * len(data)]
    for i, (label, _) in enumerate(rows[0]):
        lines.append(f"| {label} | " + " | ".join(r[i][1] for r in rows) + " |")
    return "\n".join(lines)


@renderer("m4f-functions")
def _m4f_functions(sources: Sources, path: str) -> str:
    """Per generated function on the Cortex-M4F: instructions, text and stack, float and double."""
    data = sources(path)
    fl, db = data["builds"]["float"]["functions"], data["builds"]["double"]["functions"]
    lines = [f"Model `{data['model']}`, measured {provenance(data)} (`{path}`). Float unless marked; instructions "
             "over the benchmark's states; object text and the evaluation's text alone (NAME, NAME_f0, NAME_eval); "
             "stack: static `-fstack-usage` of NAME + NAME_f0, the painted high-water mark, and the bound over "
             "the call graph.", "",
             "| function | instructions | object text | eval text | stack su | stack measured | stack bound "
             "| double: instructions |", "| --- |" + " ---: |" * 7]
    for name, f in fl.items():
        bound = "-" if f.get("stack_bound") is None else _int(f["stack_bound"])
        lines.append(f"| {name} | {_range(f['instructions'])} | {_int(f['size']['text'])} | {_int(f['eval_text'])} | "
                     f"{_int(f['stack_static'])} | {_int(f['stack_measured'])} | {bound} | "
                     f"{_range(db[name]['instructions'])} |")
    lines += ["", "| | float | double (software) |", "| --- | ---: | ---: |"]
    b = data["builds"]
    for label, get in (
            (f"control cycle, instructions (median of {data['cycles']})", lambda r: _int(r["cycle"]["cycle"]["median"])),
            ("of which th_cldk_step / th_path_eval / th_ctrl_step", _cycle_parts),
            ("control cycle, stack high-water / bound", _cycle_stack),
            ("frames of th_ctrl_step and its two steps (-fstack-usage)", _step_frames),
            ("text, all generated objects / core objects",
             lambda r: f"{_int(r['totals']['generated_text'])} / {_int(r['totals']['core_text'])} B"),
            ("linked into the replay: core + generated / libm",
             lambda r: f"{_int(r['linked']['libtricept_core.a'])} + {_int(r['linked']['libtricept_generated.a'])} / "
                       f"{_int(r['linked']['libm.a'])} B"),
            ("data + bss of the core and the generated code",
             lambda r: _int(r["totals"]["generated_data_bss"] + r["totals"]["core_data_bss"])),
            ("tau on the target against the host build (relative, max)", lambda r: f"{r['qemu_vs_host']['max']:.1e}")):
        lines.append(f"| {label} | {get(b['float'])} | {get(b['double'])} |")
    lines.append(f"| float against double, tau (relative: median, max) | {data['float_vs_double']['median']:.1e}, "
                 f"{data['float_vs_double']['max']:.1e} | |")
    return "\n".join(lines)


@renderer("table")
def _table(sources: Sources, path: str, index: str) -> str:
    """Table number ``index`` (from 1) of a Markdown file a study wrote (its ``tables.md``),
    whole: the study renders its own tables from its numbers; this keeps the page equal to them."""
    text = (sources.root / path).read_text(encoding="utf-8")
    tables, current = [], []
    for line in text.splitlines():
        if line.startswith("|"):
            current.append(line)
        elif current:
            tables.append(current)
            current = []
    if current:
        tables.append(current)
    i = int(index)
    if not 1 <= i <= len(tables):
        raise ValueError(f"{path} has {len(tables)} tables, not {i}")
    return "\n".join(tables[i - 1])


def stale_documents(root: Path) -> list[str]:
    """One line per document whose measured figures differ from their JSON (``docs --check``)."""
    problems = []
    for path, (on_disk, rendered) in render_documents(root).items():
        if on_disk != rendered:
            changed = sum(1 for a, b in zip(on_disk.splitlines(), rendered.splitlines()) if a != b)
            problems.append(f"{path.relative_to(root)}: measured figures differ from their JSON "
                            f"({max(changed, 1)} line(s)); run `tricept docs`")
    return problems


def write_documents(root: Path) -> list[Path]:
    """Render every document's measured figures in place; the documents that changed."""
    changed = []
    for path, (on_disk, rendered) in render_documents(root).items():
        if on_disk != rendered:
            path.write_text(rendered, encoding="utf-8")
            changed.append(path)
    return changed


@renderer("m4f-stack")
def _m4f_stack(sources: Sources, path: str) -> str:
    """The worst-case stack of every public function, float and double, and the float build's
    deepest path with each frame (tricept/bench/stack.py): the core's ``th_*``, then each
    generated ``N_fn`` with its typed ``N_fn_eval``."""
    from tricept.bench.mcu import optimisation_flags

    data = sources(path)
    fl, db = (data["builds"][real]["stack_bounds"] for real in ("float", "double"))
    prefix = f"{data['model']}_"

    def size(bounds: dict, name: str) -> str:
        b = bounds.get(name)
        return "-" if b is None else ("unbounded" if b["bytes"] is None else _int(b["bytes"]))

    def deepest(name: str) -> str:
        b = fl[name]
        return " > ".join(f"{p} {f}" for p, f in zip(b["path"], b["frames"]))

    lines = [f"Worst case per call, {data['gcc'].split()[0]} `{optimisation_flags(data['flags'])}`, model `{data['model']}`, "
             "bytes; measured "
             f"{provenance(data)} (`{path}`):", "",
             "| function | float | double | deepest path, float: each frame in bytes |", "| --- | ---: | ---: | --- |"]
    core = sorted(n for n in fl if not n.startswith(prefix))
    lines += [f"| `{n}` | {size(fl, n)} | {size(db, n)} | {deepest(n)} |" for n in core]
    lines += ["", "| generated `N_fn` / `N_fn_eval` | float | double | deepest path of `N_fn_eval`, float |",
              "| --- | ---: | ---: | --- |"]
    generated = sorted(n for n in fl if n.startswith(prefix) and not n.endswith("_eval"))
    lines += [f"| `{n[len(prefix):]}` | {size(fl, n)} / {size(fl, n + '_eval')} | {size(db, n)} / "
              f"{size(db, n + '_eval')} | {deepest(n + '_eval') if n + '_eval' in fl else deepest(n)} |"
              for n in generated]
    return "\n".join(lines)
