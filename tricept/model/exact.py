"""Exact arithmetic on the model file's numbers, so that no emitted digit depends on the machine.

A model file's number is a decimal string; the constants the generated code carries (regrouped
inertial parameters, lumped masses, shifted inertias, base parameters) are sums of products of
those numbers. Computed in binary floating point through numpy, their last digits depend on the
summation order that BLAS picks for the CPU, and on cancellation (0.6388 came out as
0.6388 - 5e-13). Here they are computed in exact rationals from the decimal strings and rounded
once (``float(Fraction)`` is correctly rounded), so every literal is the correctly rounded value
of its exact expression, on any machine.

:class:`ModelNumber` is a float that remembers its decimal string: the model file's loader makes
every number one (``tomllib``'s ``parse_float``), and everything that only needs the float uses
it as one. Numbers that did not come from a file (a model built in Python) are taken at their
shortest decimal representation (``repr``), which is what a file holding them would say.

Arrays of exact values are numpy arrays of ``dtype=object`` holding :class:`fractions.Fraction`
(or Python ints): numpy's object loops do the arithmetic in Python, never in BLAS. Mixing one
with a float array turns every entry into a float, so builders use :func:`exact_array`,
:func:`exact_eye` and integer zeros, never ``np.eye`` or float literals.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np


class ModelNumber(float):
    """A float read from a decimal string, with the string's exact value in ``exact``."""

    __slots__ = ("exact",)
    exact: Fraction

    def __new__(cls, text: str) -> "ModelNumber | float":
        try:
            value = Fraction(text.replace("_", ""))
        except (ValueError, ZeroDivisionError):
            return float(text)  # inf and nan: refused by the validator, never exact
        out = super().__new__(cls, value)  # float(Fraction): correctly rounded
        out.exact = value
        return out

    def __reduce__(self):
        return (_from_fraction, (self.exact.numerator, self.exact.denominator))


def _from_fraction(numerator: int, denominator: int) -> ModelNumber:
    out = float.__new__(ModelNumber, Fraction(numerator, denominator))
    out.exact = Fraction(numerator, denominator)
    return out


def exact(value: Any) -> Fraction:
    """The exact rational value of a model number (module notes)."""
    if isinstance(value, Fraction):
        return value
    ex = getattr(value, "exact", None)
    if isinstance(ex, Fraction):
        return ex
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return Fraction(int(value))
    return Fraction(repr(float(value)))


def exact_array(values: Any) -> np.ndarray:
    """Nested sequences of model numbers as an object array of their exact values."""
    arr = np.asarray(values, dtype=object)
    out = np.empty(arr.shape, dtype=object)
    for idx in np.ndindex(arr.shape):
        out[idx] = exact(arr[idx])
    return out


def exact_eye(n: int = 3) -> np.ndarray:
    """The identity as an exact (object, integer) array."""
    out = np.zeros((n, n), dtype=object)
    for i in range(n):
        out[i, i] = 1
    return out


def exact_zeros(shape: Any) -> np.ndarray:
    """Exact zeros (Python ints in an object array)."""
    out = np.empty(shape, dtype=object)
    out.fill(0)
    return out


def rounded(values: Any) -> Any:
    """Exact values (a Fraction or an object array of them) rounded once to float (arrays to
    float64 arrays); floats and CasADi expressions pass through."""
    if isinstance(values, np.ndarray):
        return values.astype(float) if values.dtype == object else values
    if isinstance(values, (Fraction, int)) and not isinstance(values, bool):
        return float(values)
    return values
