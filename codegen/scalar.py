"""Scalar-generic C: CasADi's bodies rewritten so that one source serves double and float.

CasADi writes its constants as double literals (``2.``, ``1.4999999999999999e-01``) and calls
double libm (``sin``, ``sqrt``, ``fmax``) whatever ``casadi_real`` is. Compiled with
``-Dcasadi_real=float`` that code promotes every product with a constant to double and calls
double functions, which a single-precision FPU (Cortex-M4F) runs in software. This pass wraps
every floating literal in ``TRICEPT_R(...)`` and routes every math call through
``TRICEPT_<NAME>``; the generated header defines both from ``casadi_real``: ``x##f`` and
``sinf`` for float, the literal itself and ``sin`` for double (so the double build compiles to
exactly CasADi's code).

The rewrite is textual but narrow: only statement lines of CasADi's bodies are touched (two
spaces of indentation, not comments or preprocessor lines), and a call to a function that is
not in :data:`MATH` fails loudly instead of being left double.
"""

from __future__ import annotations

import re

LITERAL_MACRO = "TRICEPT_R"

# libm functions CasADi's SX code generator may call, by the name of their double version.
# Each has a float version with the suffix f in C99.
MATH: tuple[str, ...] = (
    "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh", "acosh",
    "atanh", "exp", "log", "log10", "pow", "sqrt", "fabs", "fmax", "fmin", "floor", "ceil", "fmod",
    "erf", "copysign", "hypot", "log1p", "expm1",
)


def math_macro(name: str) -> str:
    return f"TRICEPT_{name.upper()}"


_NUMBER = r"(?:\d+\.\d*|\.\d+)(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+"
_LITERAL = re.compile(rf"(?<![\w.])({_NUMBER})(?![\w.])")
_CALL = re.compile(r"(?<![\w.])([a-z][a-z0-9_]*)\(")
# Calls that are not libm: CasADi's own helpers (casadi_sq, casadi_fmax, ...) and C keywords
# that look like calls.
_NOT_MATH = re.compile(r"^(casadi_\w+|if|for|while|return|sizeof|switch)$")


def _statement(line: str) -> bool:
    stripped = line.lstrip()
    return line.startswith("  ") and not stripped.startswith(("/*", "*", "#"))


def _rewrite_line(line: str, name: str) -> str:
    def call(m: re.Match) -> str:
        fn = m.group(1)
        if fn in MATH:
            return f"{math_macro(fn)}("
        if _NOT_MATH.match(fn):
            return m.group(0)
        raise RuntimeError(f"{name}: CasADi's code calls {fn}(), which has no float mapping in codegen/scalar.py")

    line = _CALL.sub(call, line)
    return _LITERAL.sub(rf"{LITERAL_MACRO}(\1)", line)


def scalar_generic(code: str, name: str) -> str:
    """``code`` with its statements' literals and math calls made scalar-generic."""
    return "\n".join(_rewrite_line(line, name) if _statement(line) else line for line in code.split("\n"))
