"""Worst-case stack of the public C functions on the Cortex-M4F, from the call graph.

GCC's ``-fcallgraph-info=su`` (with ``-fstack-usage``) writes beside every object a ``.ci`` file in
VCG format: a node per function it compiled, with its frame in bytes and the frame's qualifier
(``static``; ``dynamic``: alloca or a variable-length array; ``dynamic,bounded``: such a frame
with a known bound), a node without a frame for every function it only calls (libm, libgcc's
soft-float helpers, another object's functions), the placeholder ``__indirect_call`` for a call
through a pointer, and an edge caller -> callee per call (the soft-float and memset/memcpy calls
the compiler itself emits included).

The toolchain's own libraries (newlib's libm and libc_nano, libgcc) come without ``.su`` or ``.ci``
files: their frames are read from their machine code (``arm-none-eabi-objdump -dr`` of the
multilib the firmware links, :func:`library_functions`): every push, vpush, ``sub sp, #n`` and
pre-decrementing store to sp of a function is added up (more than any one path takes when a
function saves registers on two paths), and its calls are the relocations of its ``bl`` and
tail-call ``b.w`` (a function that runs into the next one counts it as a callee). A function
found nowhere is listed as unknown and counted with :data:`UNKNOWN_BOUND` bytes.

:func:`analyze` is the pure part: from those functions to, per root, the maximum over call
paths of the sum of frames (a memoised depth-first search), the deepest path, and what makes a
bound unsound or unbounded: recursion (a cycle: no bound), dynamic frames (no bound) and
bounded-dynamic ones (their bound is used), unknown callees, indirect calls (no bound).
"""

from __future__ import annotations

import re
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

# Bytes assumed for a callee whose code is nowhere to be found (neither in a .ci file nor in the
# toolchain's libraries). Reported by name wherever it is used.
UNKNOWN_BOUND = 256
INDIRECT = "__indirect_call"
M4F_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16")


@dataclass(frozen=True)
class Function:
    """One function of the call graph. ``frame`` None: no stack information (a declaration)."""

    name: str
    frame: int | None = None
    qualifier: str = "static"       # static, dynamic, "dynamic,bounded", library (from machine code)
    callees: tuple[str, ...] = ()
    origin: str = ""                # object, or library(member)
    display: str = ""               # the function's name without its file (static functions)

    @property
    def label(self) -> str:
        return self.display or self.name


@dataclass
class Bound:
    """The worst case of one function: ``bytes`` None when there is none (recursion, a dynamic
    frame, an indirect call)."""

    function: str
    bytes: int | None
    path: list[str]                             # the deepest path, root first (to the culprit if unbounded)
    frames: list[int] = field(default_factory=list)  # the frames along path
    recursion: list[list[str]] = field(default_factory=list)
    dynamic: list[str] = field(default_factory=list)
    bounded_dynamic: list[str] = field(default_factory=list)
    unknown: list[str] = field(default_factory=list)
    indirect: list[str] = field(default_factory=list)  # functions on some path that call through a pointer

    @property
    def flags(self) -> list[str]:
        out = []
        if self.recursion:
            out.append("recursion: " + "; ".join(" -> ".join(c) for c in self.recursion))
        if self.dynamic:
            out.append("dynamic frame: " + ", ".join(self.dynamic))
        if self.bounded_dynamic:
            out.append("bounded dynamic frame: " + ", ".join(self.bounded_dynamic))
        if self.indirect:
            out.append("indirect call in: " + ", ".join(self.indirect))
        if self.unknown:
            out.append(f"unknown (assumed {UNKNOWN_BOUND} B each): " + ", ".join(self.unknown))
        return out

    def to_json(self) -> dict:
        return {"bytes": self.bytes, "path": self.path, "frames": self.frames, "recursion": self.recursion,
                "dynamic": self.dynamic, "bounded_dynamic": self.bounded_dynamic, "unknown": self.unknown,
                "indirect": self.indirect}


@dataclass
class _Node:
    bytes: int | None
    path: list[str]
    frames: list[int]
    recursion: frozenset
    dynamic: frozenset
    bounded_dynamic: frozenset
    unknown: frozenset
    indirect: frozenset


def analyze(functions: dict[str, Function], roots: list[str], unknown_bound: int = UNKNOWN_BOUND) -> dict[str, Bound]:
    """Per root, the maximum over its call paths of the sum of the frames (memoised DFS).

    A function missing from ``functions``, or present without a frame, is unknown and counts
    ``unknown_bound`` bytes. A cycle (recursion), a dynamic frame or an indirect call
    (:data:`INDIRECT` among the callees) leaves the root without a bound (``bytes`` None); the
    path then leads to it. A bounded-dynamic frame counts its bound."""
    memo: dict[str, _Node] = {}
    on_stack: list[str] = []
    empty: frozenset = frozenset()

    def label(name: str) -> str:
        f = functions.get(name)
        return f.label if f else name

    def visit(name: str) -> _Node:
        if name in memo:
            return memo[name]
        if name in on_stack:
            cycle = tuple(label(n) for n in on_stack[on_stack.index(name):] + [name])
            return _Node(None, [label(name)], [], frozenset([cycle]), empty, empty, empty, empty)
        f = functions.get(name)
        if name == INDIRECT:
            node = _Node(None, ["(indirect call)"], [], empty, empty, empty, empty, empty)
            memo[name] = node
            return node
        if f is None or f.frame is None:
            node = _Node(unknown_bound, [label(name)], [unknown_bound], empty, empty, empty,
                         frozenset([label(name)]), empty)
            memo[name] = node
            return node
        on_stack.append(name)
        children = [visit(c) for c in dict.fromkeys(f.callees)]  # each callee once, in order
        on_stack.pop()
        dynamic = f.qualifier == "dynamic"
        node = _Node(
            None if dynamic else f.frame, [f.label], [f.frame],
            frozenset().union(*(c.recursion for c in children)),
            frozenset().union(*(c.dynamic for c in children), [f.label] if dynamic else []),
            frozenset().union(*(c.bounded_dynamic for c in children),
                              [f.label] if f.qualifier == "dynamic,bounded" else []),
            frozenset().union(*(c.unknown for c in children)),
            frozenset().union(*(c.indirect for c in children), [f.label] if INDIRECT in f.callees else []))
        unbounded = [c for c in children if c.bytes is None]
        if dynamic:
            pass
        elif unbounded:
            node.bytes = None
            node.path += unbounded[0].path
            node.frames += unbounded[0].frames
        elif children:
            deepest = max(children, key=lambda c: c.bytes)  # the first of equals: deterministic
            node.bytes = f.frame + deepest.bytes
            node.path += deepest.path
            node.frames += deepest.frames
        memo[name] = node
        return node

    out = {}
    for root in roots:
        n = visit(root)
        out[root] = Bound(label(root), n.bytes, n.path, n.frames, sorted(list(c) for c in n.recursion),
                          sorted(n.dynamic), sorted(n.bounded_dynamic), sorted(n.unknown), sorted(n.indirect))
    return out


# ------------------------------------------------------------------------------------------ parsing

_NODE = re.compile(r'node: \{ title: "(?P<title>[^"]*)" label: "(?P<label>[^"]*)"')
_EDGE = re.compile(r'edge: \{ sourcename: "(?P<src>[^"]*)" targetname: "(?P<dst>[^"]*)"')
_FRAME = re.compile(r"(\d+) bytes \(([a-z,]+)\)")


def parse_ci(text: str, origin: str = "") -> dict[str, Function]:
    """The functions of one .ci file (GCC's VCG call graph). Static functions are titled
    file:name (unique across objects), global and external ones by their name; a function only
    called here has no frame."""
    nodes: dict[str, Function] = {}
    callees: dict[str, list[str]] = {}
    for m in _NODE.finditer(text):
        parts = m.group("label").split("\\n")
        frame = _FRAME.search(m.group("label"))
        title = m.group("title")
        nodes[title] = Function(title, int(frame.group(1)) if frame else None, frame.group(2) if frame else "",
                                (), origin if frame else "", parts[0] if ":" in title else "")
    for m in _EDGE.finditer(text):
        callees.setdefault(m.group("src"), []).append(m.group("dst"))
        nodes.setdefault(m.group("dst"), Function(m.group("dst")))
    return {t: Function(f.name, f.frame, f.qualifier, tuple(dict.fromkeys(callees.get(t, ()))), f.origin, f.display)
            for t, f in nodes.items()}


def merge(*graphs: dict[str, Function]) -> dict[str, Function]:
    """One graph of several: a function's definition (with a frame) wins over declarations."""
    out: dict[str, Function] = {}
    for g in graphs:
        for name, f in g.items():
            if name not in out or (out[name].frame is None and f.frame is not None):
                out[name] = f
    return out


_MEMBER = re.compile(r"^(\S+):\s+file format", re.M)
_HEADER = re.compile(r"^[0-9a-f]+ <(?P<name>[^>]+)>:$")
_INSN = re.compile(r"^\s*[0-9a-f]+:\s+(?:[0-9a-f]{4} ?){1,2}\s+(?P<op>[a-z][a-z0-9.]*)\s*(?P<args>.*)$")
_RELOC = re.compile(r"^\s*[0-9a-f]+: R_ARM_(?:THM_CALL|THM_JUMP24|THM_JUMP19|THM_PC22|CALL|JUMP24)\s+(?P<sym>\S+)")
_SYMTAB = re.compile(r"^[0-9a-f]{8} (?P<flags>.{7}) (?P<section>\S+)\s+[0-9a-f]{8} "
                     r"(?:\.hidden |\.protected |\.internal )?(?P<name>\S+)$")
_BRANCH = re.compile(r"^(bl|blx|cbz|cbnz|b(eq|ne|cs|cc|mi|pl|vs|vc|hi|ls|ge|lt|gt|le|al|hs|lo)?)(\.[nw])?$")
_REGLIST = re.compile(r"\{([^}]*)\}")
_IMM = re.compile(r"#(\d+)")


def _count_regs(reglist: str) -> tuple[int, int]:
    """(core registers, bytes of FP registers) of a {r4, r5, lr} or {d8-d15} list."""
    core, fp = 0, 0
    for item in reglist.split(","):
        item = item.strip()
        m = re.fullmatch(r"([rsd])(\d+)-[rsd](\d+)", item)
        if m:
            n = int(m.group(3)) - int(m.group(2)) + 1
            kind = m.group(1)
        elif item:
            n, kind = 1, item[0] if item[0] in "sd" and item[1:].isdigit() else "r"
        else:
            continue
        if kind == "d":
            fp += 8 * n
        elif kind == "s":
            fp += 4 * n
        else:
            core += n
    return core, fp


def sp_decrement(op: str, args: str) -> int | None:
    """Bytes by which one Thumb instruction lowers sp (0 if it does not); None for a decrement
    by a register (a dynamic frame)."""
    base = op.split(".")[0]
    a = args.replace(" ", "")
    if base == "push" or (base in ("stmdb", "stmfd") and a.startswith("sp!")):
        core, fp = _count_regs(_REGLIST.search(args).group(1))
        return 4 * core + fp
    if base == "vpush" or (base in ("vstmdb", "fstmdbd", "fstmdbs") and a.startswith("sp!")):
        core, fp = _count_regs(_REGLIST.search(args).group(1))
        return 4 * core + fp
    if base in ("sub", "subw") and (a.startswith("sp,sp,") or (a.startswith("sp,") and a.count(",") == 1)):
        m = _IMM.search(args)
        return int(m.group(1)) if m else None
    if base in ("str", "strd", "vstr") and "[sp,#-" in a and a.endswith("]!"):
        return int(re.search(r"\[sp,#-(\d+)\]!", a).group(1))
    return 0


def _falls_through(op: str, args: str) -> bool:
    a = args.replace(" ", "")
    if op in ("b", "b.n", "b.w", "udf", "bx"):
        return False
    if op.startswith("pop") and "pc" in a:
        return False
    if op.startswith(("ldmia", "ldm")) and a.startswith("sp!") and "pc" in a:
        return False
    if op.startswith("ldr") and a.startswith("pc,"):
        return False
    return True


def parse_objdump(text: str, library: str = "") -> dict[str, Function]:
    """The functions of ``arm-none-eabi-objdump -t -dr`` of an archive or object: each function's
    frame (the sum of every decrement of sp in its code; qualifier ``library``, ``dynamic`` if sp
    is lowered by a register) and its calls. Local symbols are keyed member:name."""
    out: dict[str, Function] = {}
    for chunk in re.split(r"(?m)^(?=\S+:\s+file format)", text):
        m = _MEMBER.search(chunk)
        if not m:
            continue
        member = m.group(1)
        local: set[str] = set()
        for line in chunk.splitlines():
            s = _SYMTAB.match(line)
            if s and s.group("flags")[0] == "l" and "F" in s.group("flags"):
                local.add(s.group("name"))
        key = (lambda n: f"{library}({member}):{n}" if n in local else n)
        order: list[tuple[str, list]] = []
        current = None
        for line in chunk.splitlines():
            h = _HEADER.match(line)
            if h:
                current = [h.group("name"), 0, False, [], True, ""]  # name, frame, dynamic, calls, falls, last op
                order.append((h.group("name"), current))
                continue
            if current is None:
                continue
            r = _RELOC.match(line)
            if r:
                # a call or tail call (a section symbol stays unresolved: unknown, and named)
                current[3].append(key(r.group("sym").split("+")[0]))
                continue
            i = _INSN.match(line)
            if not i:
                continue
            op, args = i.group("op"), i.group("args").split(";")[0].split("@")[0].strip()
            current[5] = op
            d = sp_decrement(op, args)
            if d is None:
                current[2] = True
            else:
                current[1] += d
            if op in ("blx", "bx") and re.match(r"^(r\d+|ip|sl|fp)$", args) or (op == "blx" and args == "lr"):
                current[3].append(INDIRECT)  # a call or tail call through a register (bx lr returns)
            t = re.search(r"<([^>+]+)(\+0x[0-9a-f]+)?>$", args)
            if t and _BRANCH.match(op) and t.group(1) != current[0]:
                # a call, a tail call or a branch into another function of the member, resolved
                # without a relocation: the other function's frame counts (all of it)
                current[3].append(key(t.group(1)))
            if op != "nop":  # the padding after a return does not run into the next function
                current[4] = _falls_through(op, args)
        for idx, (name, (_, frame, dynamic, calls, falls, _op)) in enumerate(order):
            if falls and idx + 1 < len(order):
                calls.append(key(order[idx + 1][0]))
            k = key(name)
            if k not in out:
                out[k] = Function(k, frame, "dynamic" if dynamic else "library",
                                  tuple(dict.fromkeys(c for c in calls if c != k)), f"{library}({member})", name)
    return out


def toolchain_libraries(gcc: str = "arm-none-eabi-gcc", flags=M4F_FLAGS) -> list[Path]:
    """libm.a and libc_nano.a (newlib) and libgcc.a of the multilib ``flags`` select, in the
    firmware's link order."""
    libs = []
    for arg in ("-print-file-name=libm.a", "-print-file-name=libc_nano.a", "-print-libgcc-file-name"):
        p = Path(subprocess.run([gcc, *flags, "--specs=nano.specs", arg], capture_output=True, text=True,
                                check=True).stdout.strip())
        if p.is_file():
            libs.append(p.resolve())
    return libs


def library_functions(libs: list[Path], objdump: str = "arm-none-eabi-objdump") -> dict[str, Function]:
    """Every function of the libraries from their machine code (the first definition wins, as
    in the link). Also global aliases at the same address (__adddf3 = __aeabi_dadd)."""
    out: dict[str, Function] = {}
    for lib in libs:
        text = subprocess.run([objdump, "-t", "-dr", str(lib)], capture_output=True, text=True, check=True).stdout
        funcs = parse_objdump(text, lib.name)
        # aliases: global function symbols of a member at the address of a parsed one
        for chunk in re.split(r"(?m)^(?=\S+:\s+file format)", text):
            m = _MEMBER.search(chunk)
            if not m:
                continue
            by_addr: dict[tuple[str, str], list[str]] = {}
            for line in chunk.splitlines():
                s = _SYMTAB.match(line)
                if s and "F" in s.group("flags") and s.group("flags")[0] != "l":
                    by_addr.setdefault((s.group("section"), line[:8]), []).append(s.group("name"))
            for names in by_addr.values():
                known = [n for n in names if n in funcs]
                for n in names:
                    if n not in funcs and known:
                        f = funcs[known[0]]
                        funcs[n] = Function(n, 0, f.qualifier, (known[0],), f.origin, n)
        for k, f in funcs.items():
            out.setdefault(k, f)
    return out


def public_functions(include_dir: Path, exclude: tuple[str, ...] = ()) -> list[str]:
    """The th_* functions declared in the public headers (but those named in exclude)."""
    names: list[str] = []
    for h in sorted(Path(include_dir).glob("th*.h")):
        if h.name in exclude:
            continue
        for m in re.finditer(r"^\s*th_status\s+(th_\w+)\s*\(|^[A-Za-z_][\w \*]*?\b(th_\w+)\s*\(", h.read_text(), re.M):
            n = m.group(1) or m.group(2)
            if n not in names:
                names.append(n)
    return names


def object_graph(objs: list[Path]) -> dict[str, Function]:
    """The merged .ci graphs of the objects (each obj's .ci beside it: x.c.obj -> x.c.ci)."""
    graphs = []
    for obj in objs:
        ci = obj.with_suffix(".ci")
        if not ci.is_file():
            raise FileNotFoundError(f"{ci}: no call graph (compile with -fcallgraph-info=su)")
        graphs.append(parse_ci(ci.read_text(), obj.name.split(".")[0]))
    return merge(*graphs)


def complete_graph(graph: dict[str, Function], library: dict[str, Function]) -> dict[str, Function]:
    """The graph with the library functions its functions reach (and theirs) added."""
    out = dict(graph)
    todo = [c for f in graph.values() for c in f.callees]
    while todo:
        name = todo.pop()
        have = out.get(name)
        if have is not None and have.frame is not None:
            continue
        if name in library:
            out[name] = library[name]
            todo.extend(library[name].callees)
    return out


def stack_bounds(core_objs: list[Path], gen_objs: list[Path], include_dir: Path,
                 library: dict[str, Function]) -> dict[str, Bound]:
    """Bounds of every public function: the th_* of include_dir that the core objects define,
    and each generated object's N_fn (CasADi's entry) and N_fn_eval."""
    graph = complete_graph(object_graph(core_objs + gen_objs), library)
    core = {n for n, f in object_graph(core_objs).items() if f.frame is not None}
    roots = [n for n in public_functions(include_dir) if n in core]
    for obj in gen_objs:
        stem = obj.name.split(".")[0]
        roots += [n for n in (stem, f"{stem}_eval") if n in graph and graph[n].frame is not None]
    return analyze(graph, roots)
