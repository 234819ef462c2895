"""Shared denominators as one reciprocal: ``a/d, b/d, c/d`` become ``r = 1/d; a*r, b*r, c*r``.

A closed-form inverse divides every entry of an adjugate by the same determinant, a
normalisation every component by the same norm: the control step has 57 divisions by 21
distinct values. A division costs what a dozen multiplications do on a desktop core (and 14
cycles against 1 on a Cortex-M4F), and CasADi keeps each one as written. This rewrite of a
function's expression graph divides once per denominator that two or more divisions share and
multiplies by the reciprocal; a denominator used once keeps its division.

Rounding: ``a*(1/d)`` rounds twice where ``a/d`` rounds once (at most about 1.5 units in the
last place instead of 0.5); the result is the same function to that accuracy, not bit for bit.
"""

from __future__ import annotations

from collections import Counter

import casadi as ca

SX = ca.SX


def _writers(function: ca.Function) -> tuple[list[tuple[int, ...]], Counter]:
    """Per instruction, the instructions that wrote its operands (CasADi reuses work slots, so a
    value is named by the instruction that computed it); and how many divisions each value is
    the denominator of."""
    last: dict[int, int] = {}
    operands: list[tuple[int, ...]] = []
    shared: Counter = Counter()
    for k in range(function.n_instructions()):
        op = function.instruction_id(k)
        if op in (ca.OP_INPUT, ca.OP_CONST):
            operands.append(())
        else:
            operands.append(tuple(last[i] for i in function.instruction_input(k)))
        if op == ca.OP_DIV:
            shared[operands[k][1]] += 1
        if op != ca.OP_OUTPUT:
            last[function.instruction_output(k)[0]] = k
    return operands, shared


def shared_reciprocals(function: ca.Function) -> ca.Function:
    """``function`` (an SX Function of dense inputs) with each denominator shared by two or more
    divisions turned into one reciprocal and multiplications; ``function`` itself when none is."""
    operands, shared = _writers(function)
    if not any(n >= 2 for n in shared.values()):
        return function
    # CasADi folds x * (1/d) back into x/d as it builds; the graph is rebuilt with that (and every
    # other on-the-fly simplification) off, so it is the original one, operation for operation,
    # but for the reciprocals.
    simplifying = ca.GlobalOptions.getSimplificationOnTheFly()
    ca.GlobalOptions.setSimplificationOnTheFly(False)
    try:
        return _rebuilt(function, operands, shared)
    finally:
        ca.GlobalOptions.setSimplificationOnTheFly(simplifying)


def _rebuilt(function: ca.Function, operands: list[tuple[int, ...]], shared: Counter) -> ca.Function:
    syms = [SX.sym(function.name_in(i), function.sparsity_in(i)) for i in range(function.n_in())]
    outs = [SX.zeros(function.sparsity_out(i)) for i in range(function.n_out())]
    value: dict[int, SX] = {}
    reciprocal: dict[int, SX] = {}
    for k in range(function.n_instructions()):
        op = function.instruction_id(k)
        args = [value[w] for w in operands[k]]
        if op == ca.OP_INPUT:
            i, nz = function.instruction_input(k)
            value[k] = syms[i].nz[nz]
        elif op == ca.OP_CONST:
            value[k] = SX(function.instruction_constant(k))
        elif op == ca.OP_OUTPUT:
            i, nz = function.instruction_output(k)
            outs[i].nz[nz] = args[0]
        elif op == ca.OP_DIV and shared[operands[k][1]] >= 2:
            w = operands[k][1]
            if w not in reciprocal:
                reciprocal[w] = 1 / args[1]
            value[k] = args[0] * reciprocal[w]
        elif len(args) == 1:
            value[k] = SX.unary(op, args[0])
        elif len(args) == 2:
            value[k] = SX.binary(op, args[0], args[1])
        else:
            raise NotImplementedError(f"{function.name()}: CasADi operation {op} with {len(args)} operands")
    return ca.Function(function.name(), syms, ca.cse(outs), function.name_in(), function.name_out())
