"""MISRA C:2012 form of CasADi's generated C: the last pass over each function's code.

CasADi writes C that a compiler takes without a warning but that breaks required MISRA C:2012
rules: ``0`` for a null pointer (11.9), pointers and reals as conditions (``if (sz_arg)``,
``arg[0]? ...``: 14.4, 10.1), Boolean and int results stored in reals (``a3=(a1<=a2);``,
``a3=(!a1);``, ``a3=(a1?a2:0);``: 10.3, 10.1), bodies without braces (15.6), ``1*sizeof(T)``
and ``0*sizeof(T)`` (2.2, 10.4), a ``switch`` with only a ``default`` (16.6), helpers with
external linkage and no declaration (8.4) and a macro name reserved to the implementation
(``_CASADI_NAMESPACE_CONCAT``: 21.1). This pass rewrites each of those constructs into an
equivalent compliant one: the same values bit for bit and the same machine code in the bodies
(a comparison of reals selects ``1.0`` or ``0.0`` as C's conversion of its int result would;
``x ? y : 0`` is ``(x != 0.0) ? y : 0.0`` by C's definition of a real's truth; a cast or a brace
costs nothing). It runs after the other passes (codegen/trig.py, codegen/fma.py,
codegen/scalar.py), on the file they leave: literals are already ``TRICEPT_R(...)``.

The rewrite is exact rather than broad. Every line of a function body (``casadi_fN``) must
have one of the shapes CasADi's SX code generator and the earlier passes write (an assignment
of an operand, an arithmetic or comparison of two, a math call, an input read, an output
write, a declaration, the helper calls of codegen/trig.py); any other line raises, naming the
line, instead of being emitted unchecked. The interface functions around the bodies (the
``*_work``, ``*_name_in``, ... of CasADi's standard interface) are matched by anchored patterns
with the number of matches checked, so a CasADi whose output changes shape fails loudly here.
"""

from __future__ import annotations

import re

# Literals as codegen/scalar.py leaves them, and the operands of CasADi's statements.
R0 = "TRICEPT_R(0.0)"
R1 = "TRICEPT_R(1.0)"
_LITERAL = r"TRICEPT_R\((?:\d+\.\d*|\.\d+|\d+)(?:e[+-]?\d+)?\)"
_OPERAND = rf"-?(?:a\d+|{_LITERAL})"
_MATH_CALL = re.compile(rf"^(?:TRICEPT_[A-Z0-9]+|casadi_sq|casadi_fabs)\({_OPERAND}(?:,{_OPERAND})*\)$")
_FMA = re.compile(rf"^TRICEPT_FMA\({_OPERAND},{_OPERAND},{_OPERAND}\)$")
_KEEP = [
    re.compile(rf"^{_OPERAND}$"),  # copy or constant
    re.compile(rf"^\({_OPERAND}[-+*/]{_OPERAND}\)$"),  # arithmetic
    re.compile(rf"^\(-{_OPERAND}\)$"),  # negation
    re.compile(r"^tricept_[sc]\d+\[\d+\]$"),  # a result of codegen/trig.py's helper
    _MATH_CALL,
    _FMA,
]
_COMPARE = re.compile(rf"^\(({_OPERAND})(<|<=|>|>=|==|!=)({_OPERAND})\)$")
_NOT = re.compile(rf"^\(!({_OPERAND})\)$")
_LOGIC = re.compile(rf"^\(({_OPERAND})(&&|\|\|)({_OPERAND})\)$")
_IF_ELSE_ZERO = re.compile(rf"^\(({_OPERAND})\?({_OPERAND}):0\)$")
_INPUT = re.compile(r"^arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0$")

_ASSIGN = re.compile(r"^  (a\d+|tricept_x\d+\[\d+\])=(.*);$")
_OUTPUT = re.compile(rf"^  if \(res\[(\d+)\]!=0\) res\[\1\]\[(\d+)\]=({_OPERAND});$")
_UNUSED = "  (void)arg; (void)res; (void)iw; (void)w; (void)mem;"
_DECLARATION = re.compile(r"^  casadi_real (?:a\d+|tricept_[xsc]\d+\[\d+\])(?:, (?:a\d+|tricept_[xsc]\d+\[\d+\]))*;$")
_ZERO = re.compile(r"^  static const casadi_real tricept_zero\[(\d+)\] = \{0\};$")
_SINCOS = re.compile(r"^  (casadi_sincos_in)\((?:arg\[(\d+)\] \? arg\[\2\]\+(\d+) : tricept_zero|(tricept_x\d+)), "
                     r"(\d+), (\d+), (tricept_s\d+), (tricept_c\d+)\);$")
_BODY = re.compile(r"^static int casadi_f\d+\(const casadi_real\*\* arg, casadi_real\*\* res, casadi_int\* iw, "
                   r"casadi_real\* w, int mem\) \{$")


class MisraError(RuntimeError):
    """CasADi's code has a construct this pass has no compliant form for."""


def _expression(rhs: str, where: str) -> str:
    """The compliant form of the right-hand side of a body's assignment."""
    if any(p.match(rhs) for p in _KEEP):
        return rhs
    m = _COMPARE.match(rhs)
    if m:  # an int 0 or 1 in C; the same 0.0 or 1.0 selected
        return f"(({m.group(1)}{m.group(2)}{m.group(3)}) ? {R1} : {R0})"
    m = _NOT.match(rhs)
    if m:  # !x is x == 0 for a real
        return f"(({m.group(1)}=={R0}) ? {R1} : {R0})"
    m = _LOGIC.match(rhs)
    if m:
        return f"((({m.group(1)}!={R0}) {m.group(2)} ({m.group(3)}!={R0})) ? {R1} : {R0})"
    m = _IF_ELSE_ZERO.match(rhs)
    if m:
        return f"(({m.group(1)}!={R0}) ? {m.group(2)} : {R0})"
    m = _INPUT.match(rhs)
    if m:
        return f"(arg[{m.group(1)}]!=NULL) ? arg[{m.group(1)}][{m.group(2)}] : {R0}"
    if rhs == "0":  # a padding lane of codegen/trig.py's copies
        return R0
    raise MisraError(f"{where}: CasADi's expression {rhs!r} has no MISRA C:2012 form in codegen/misra.py")


def _statement(line: str, where: str) -> str:
    if line in (_UNUSED, "  return 0;") or _DECLARATION.match(line):
        return line
    m = _ASSIGN.match(line)
    if m:
        return f"  {m.group(1)}={_expression(m.group(2), where)};"
    m = _OUTPUT.match(line)
    if m:
        return f"  if (res[{m.group(1)}]!=NULL) {{ res[{m.group(1)}][{m.group(2)}]={m.group(3)}; }}"
    m = _ZERO.match(line)
    if m:  # every element written: rule 9.3 allows only {0} as a partial initializer
        return f"  static const casadi_real tricept_zero[{m.group(1)}] = {{{', '.join([R0] * int(m.group(1)))}}};"
    m = _SINCOS.match(line)
    if m:
        fn, k, offset, copy, n, used, s, c = m.groups()
        if copy is None:
            source = f"arg[{k}]" if offset == "0" else f"&arg[{k}][{offset}]"
            copy = f"(arg[{k}]!=NULL) ? {source} : tricept_zero"
        return f"  {fn}({copy}, {n}, {used}U, {s}, {c});"
    raise MisraError(f"{where}: CasADi's line {line.strip()!r} has no MISRA C:2012 form in codegen/misra.py")


def _bodies(lines: list[str], name: str) -> list[str]:
    out = []
    k = 0
    n_bodies = 0
    while k < len(lines):
        out.append(lines[k])
        if _BODY.match(lines[k]):
            n_bodies += 1
            k += 1
            while not lines[k].startswith("}"):
                out.append(_statement(lines[k], f"{name}, line {k + 1}"))
                k += 1
            continue
        k += 1
    if n_bodies < 1:
        raise MisraError(f"{name}: no casadi_fN body in CasADi's code")
    return out


def _exact(code: str, old: str, new: str, name: str, count: int | None = 1) -> str:
    """``code`` with ``old`` replaced by ``new``; ``old`` must occur ``count`` times (any if None)."""
    found = code.count(old)
    if count is not None and found != count:
        raise MisraError(f"{name}: expected {count} of {old!r} in CasADi's code, found {found}")
    return code.replace(old, new)


# The internal helpers CasADi may define (``#define casadi_X CASADI_PREFIX(X)``): each one's
# definition as CasADi writes it (after codegen/scalar.py) and its compliant form, with internal
# linkage (rule 8.4: no external definition without a visible declaration). casadi_fabs drops
# CasADi's branch for compilers before C99, which the header (long long, fma) excludes anyway.
_HELPERS = {
    "sq": ("casadi_real casadi_sq(casadi_real x) { return x*x;}\n",
           "static casadi_real casadi_sq(casadi_real x) { return x*x;}\n"),
    "fabs": ("casadi_real casadi_fabs(casadi_real x) {\n/* Pre-c99 compatibility */\n#if __STDC_VERSION__ < 199901L\n"
             "  return x>0 ? x : -x;\n#else\n  return TRICEPT_FABS(x);\n#endif\n}\n",
             "static casadi_real casadi_fabs(casadi_real x) { return TRICEPT_FABS(x); }\n"),
}
_PREFIXED = re.compile(r"^#define casadi_(\w+) CASADI_PREFIX\(\1\)$", re.MULTILINE)
_INTERNAL = re.compile(r"^(?:f|s)\d+$")


def _frame(code: str, name: str) -> str:
    # Rule 21.1: a name beginning with an underscore and a capital is reserved.
    code = _exact(code, "_CASADI_NAMESPACE_CONCAT(NS, ID)", "CASADI_NAMESPACE_CONCAT_(NS, ID)", name, 2)
    names = _PREFIXED.findall(code)
    for helper in names:
        if _INTERNAL.match(helper):
            continue
        if helper not in _HELPERS:
            raise MisraError(f"{name}: CasADi's helper casadi_{helper} has no MISRA C:2012 form in codegen/misra.py")
        code = _exact(code, *_HELPERS[helper], name)
    if "static void casadi_sincos_in(" in code:
        # codegen/trig.py's helper: prefixed like CasADi's own internal names (rule 5.9: one
        # internal name per translation unit); float.h is included by the header (rule 20.1).
        last = list(_PREFIXED.finditer(code))[-1]
        code = code[:last.end()] + "\n#define casadi_sincos_in CASADI_PREFIX(sincos_in)" + code[last.end():]
        code = _exact(code, "\n#include <float.h>\n", "\n", name)
    return code


_WORK = re.compile(r"^(CASADI_SYMBOL_EXPORT int \w+_work(?:_bytes)?\(casadi_int \*sz_arg, casadi_int\* sz_res, "
                   r"casadi_int \*sz_iw, casadi_int \*sz_w\) \{\n)((?:  if \(sz_\w+\) \*sz_\w+ = [^;\n]+;\n){4})"
                   r"(  return 0;\n\})$", re.MULTILINE)
_WORK_LINE = re.compile(r"^  if \((sz_arg|sz_res|sz_iw|sz_w)\) \*\1 = (?:(\d+)|(\d+)\*sizeof\(([\w *]+)\));$")


def _work_value(count: str | None, factor: str | None, type_: str | None) -> str:
    if count is not None:
        return count
    if factor == "0":
        return "0"
    size = f"(casadi_int)sizeof({type_})"  # size_t converted as CasADi's assignment converts it
    return size if factor == "1" else f"({size})*{factor}"


def _work(m: re.Match) -> str:
    lines = []
    for line in m.group(2).rstrip("\n").split("\n"):
        w = _WORK_LINE.match(line)
        if not w:
            raise MisraError(f"unexpected work-size line {line!r} in CasADi's code")
        lines.append(f"  if ({w.group(1)}!=NULL) {{ *{w.group(1)} = {_work_value(*w.groups()[1:])}; }}\n")
    return m.group(1) + "".join(lines) + m.group(3)


_SWITCH = re.compile(r"^(CASADI_SYMBOL_EXPORT (const char\*|const casadi_int\*|casadi_real) \w+_"
                     r"(name_in|name_out|sparsity_in|sparsity_out|default_in)\(casadi_int i\) \{\n)"
                     r"  switch \(i\) \{\n((?:    case \d+: return [^;\n]+;\n)*)    default: return 0;\n  \}\n\}$",
                     re.MULTILINE)
_CASE = re.compile(r"^    case (\d+): return ([^;\n]+);$")


def _switch(m: re.Match) -> str:
    """One exit (rule 15.5), a break for every clause and never a switch of only a default
    (16.6); NULL for the null pointer (11.9)."""
    head, type_, kind, cases = m.groups()
    if kind == "default_in":
        if cases:
            raise MisraError("CasADi's code gives an input a nonzero default, which codegen/misra.py does not handle")
        return f"{head}  (void)i;\n  return {R0};\n}}"
    if not cases:
        return f"{head}  (void)i;\n  return NULL;\n}}"
    clauses = "".join(f"    case {c.group(1)}: r = {c.group(2)}; break;\n"
                      for c in map(_CASE.match, cases.rstrip("\n").split("\n")))
    return f"{head}  {type_} r;\n  switch (i) {{\n{clauses}    default: r = NULL; break;\n  }}\n  return r;\n}}"


# What must be gone afterwards, whatever the route: a last guard against a construct that a
# change of CasADi's output slipped past the patterns above.
_FORBIDDEN = [
    (re.compile(r"!=0\)"), "0 as a null pointer"),
    (re.compile(r"\? *arg\[\d+\]\[\d+\] : 0;"), "an input read with an int 0"),
    (re.compile(r"return 0;\n  \}\n\}"), "a switch returning 0 as a pointer"),
    (re.compile(r"^  if \(\w+\) ", re.MULTILINE), "a pointer as a condition"),
    (re.compile(r"^(?:casadi_real|casadi_int|int|void) casadi_\w+\(", re.MULTILINE), "a helper with external linkage"),
]


def misra_form(code: str, name: str) -> str:
    """``code`` (one file of CasADi's generated C after the other passes) in MISRA C:2012 form."""
    code = _frame(code, name)
    code, n_work = _WORK.subn(_work, code)
    code, n_switch = _SWITCH.subn(_switch, code)
    if n_work != 2 or n_switch != 5:
        raise MisraError(f"{name}: unexpected CasADi code layout ({n_work} work functions, {n_switch} switches)")
    code = "\n".join(_bodies(code.split("\n"), name))
    for pattern, what in _FORBIDDEN:
        m = pattern.search(code)
        if m:
            raise MisraError(f"{name}: {what} left in the code after codegen/misra.py: {m.group(0)!r}")
    return code
