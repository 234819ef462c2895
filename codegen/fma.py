"""Fused multiply-add in CasADi's generated C: a peephole pass over its straight-line bodies.

CasADi emits one operation per statement (``a3=(a1*a2); a4=(a4+a3);``), so a C compiler in ISO
mode (``-std=c99``: no contraction across statements) computes every product and sum with two
roundings. This pass rewrites each product whose only use is one add or subtract into one ``TRICEPT_FMA(x, y, z)``, which the template maps to C99's ``fma`` where
the target has a fast one (``FP_FAST_FMA``) and to ``((x) * (y) + (z))`` elsewhere. An ``fma``
rounds once, so the result is as accurate or more; it is not bit-identical to the unfused code.

The pass only touches statements of the form ``aN=(aX*aY);`` (also ``casadi_sq(aX)`` and literal
factors) and ``aM=(aN+aZ);``, ``(aZ+aN)``, ``(aN-aZ)``, ``(aZ-aN)``; a product is fused only if
its value is read nowhere else before it is overwritten and neither factor is overwritten in
between. Everything else is left as CasADi wrote it.
"""

from __future__ import annotations

import re

MACRO = "TRICEPT_FMA"

_VAR = r"a\d+"
_OPERAND = rf"(?:{_VAR}|-?\d+(?:\.\d*)?(?:e[+-]?\d+)?|-?\d*\.\d+(?:e[+-]?\d+)?)"
_ASSIGN = re.compile(rf"^  ({_VAR})=(.*);$")
_MUL = re.compile(rf"^\(({_OPERAND})\*({_OPERAND})\)$")
_SQ = re.compile(rf"^casadi_sq\(({_VAR})\)$")
_ADD = re.compile(rf"^\(({_OPERAND})([+-])({_OPERAND})\)$")
_READS = re.compile(rf"\b{_VAR}\b")
_IS_VAR = re.compile(rf"^{_VAR}$")


def _product(expr: str) -> tuple[str, str] | None:
    m = _MUL.match(expr)
    if m:
        return m.group(1), m.group(2)
    m = _SQ.match(expr)
    return (m.group(1), m.group(1)) if m else None


def _neg(operand: str) -> str:
    return operand[1:] if operand.startswith("-") else f"-{operand}"


def _fused(product: tuple[str, str], var: str, expr: str) -> str | None:
    """``expr`` with the product ``var = x * y`` folded in, or None if ``expr`` is not
    ``var +- z`` / ``z +- var`` with ``z`` distinct from ``var``."""
    m = _ADD.match(expr)
    if not m:
        return None
    left, op, right = m.groups()
    x, y = product
    if left == var and right != var:
        return f"{MACRO}({x},{y},{right if op == '+' else _neg(right)})"
    if right == var and left != var:
        return f"{MACRO}({x if op == '+' else _neg(x)},{y},{left})"
    return None


def fuse_multiply_add(code: str) -> tuple[str, int]:
    """``code`` with its fusable multiply-add pairs fused, and how many were fused.

    Works on the whole generated file: only lines of the assignment shape above are
    candidates, any other line counts as a read of every variable it names, and a line
    starting with ``}`` ends a function body, past which nothing is looked at.
    """
    lines = code.split("\n")
    ends = [line.startswith("}") for line in lines]
    parsed = [_ASSIGN.match(line) for line in lines]
    # For each line: the variable it writes (assignments only) and the variables it reads.
    writes = [m.group(1) if m else None for m in parsed]
    reads = [set(_READS.findall(m.group(2) if m else line)) for m, line in zip(parsed, lines)]
    dead = set()
    fused = 0
    for i, m in enumerate(parsed):
        if not m:
            continue
        product = _product(m.group(2))
        if product is None:
            continue
        var = m.group(1)
        factors = {f for f in product if _IS_VAR.match(f)}
        # aN=(aN*aY) is fine too: with the product's line gone, aN still holds the factor at j.
        j = i + 1
        while (j < len(lines) and not ends[j] and var not in reads[j] and writes[j] not in factors
               and writes[j] != var):
            j += 1
        if j == len(lines) or ends[j] or var not in reads[j] or not parsed[j]:
            continue
        # j reads var (and may also overwrite a factor or var itself, after reading them).
        new = _fused(product, var, parsed[j].group(2))
        if new is None or not _dead_after(var, j, ends, reads, writes):
            continue
        target = parsed[j].group(1)
        lines[j] = f"  {target}={new};"
        reads[j] = set(_READS.findall(new))
        parsed[j] = _ASSIGN.match(lines[j])
        dead.add(i)
        fused += 1
    kept = [line for k, line in enumerate(lines) if k not in dead]
    return "\n".join(_prune_declarations(kept)), fused


_DECLARATION = re.compile(rf"^  casadi_real ({_VAR}(?:, {_VAR})*);$")


def _prune_declarations(lines: list[str]) -> list[str]:
    """Drop from each body's ``casadi_real a0, a1, ...;`` lines the variables that fusion left
    unused (their only write was a fused product), so ``-Wunused-variable`` stays quiet."""
    out: list[str] = []
    k = 0
    while k < len(lines):
        if not _DECLARATION.match(lines[k]):
            out.append(lines[k])
            k += 1
            continue
        first = k
        while k < len(lines) and _DECLARATION.match(lines[k]):
            k += 1
        end = k
        while end < len(lines) and not lines[end].startswith("}"):
            end += 1
        used = set().union(*(_READS.findall(line) for line in lines[k:end]))
        for line in lines[first:k]:
            names = [n for n in line.strip().removeprefix("casadi_real ").rstrip(";").split(", ") if n in used]
            if names:
                out.append(f"  casadi_real {', '.join(names)};")
    return out


def _dead_after(var: str, j: int, ends: list[bool], reads: list[set], writes: list) -> bool:
    """True if ``var``'s value is not read after line ``j`` before being overwritten or the
    function ending."""
    if writes[j] == var:
        return True
    for k in range(j + 1, len(ends)):
        if ends[k] or writes[k] == var and var not in reads[k]:
            return True
        if var in reads[k]:
            return False
    return True
