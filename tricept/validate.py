"""Validation helpers for TOML inputs: each failure names the dotted key and the problem."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

from tricept.errors import InputError


class ValidationError(ValueError):
    """``key: problem``; the loader that catches it prefixes the file name."""


def fail(key: str, problem: str) -> ValidationError:
    return ValidationError(f"{key}: {problem}")


def number(value: Any, key: str) -> float:
    # bool is an int subclass in Python; a TOML `true` is never a quantity.
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise fail(key, f"expected a number, got {type(value).__name__} {value!r}"[:200])
    out = float(value)
    if not math.isfinite(out):
        raise fail(key, f"expected a finite number, got {value!r}")
    return out


def positive(value: Any, key: str) -> float:
    out = number(value, key)
    if not out > 0:
        raise fail(key, f"must be positive, got {out}")
    return out


def vector(value: Any, key: str, n: int) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) != n:
        got = f"{len(value)} entries" if isinstance(value, list) else type(value).__name__
        raise fail(key, f"expected a list of {n} numbers, got {got}")
    return tuple(number(v, f"{key}[{i}]") for i, v in enumerate(value))


def positive_vector(value: Any, key: str, n: int) -> tuple[float, ...]:
    out = vector(value, key, n)
    for i, v in enumerate(out):
        if not v > 0:
            raise fail(f"{key}[{i}]", f"must be positive, got {v}")
    return out


def interval(value: Any, key: str) -> tuple[float, float]:
    lo, hi = vector(value, key, 2)
    if not lo < hi:
        raise fail(key, f"limits reversed or empty: [{lo}, {hi}] (need lower < upper)")
    return (lo, hi)


def table(data: Any, key: str, required: set[str], optional: set[str] = frozenset()) -> dict:
    if not isinstance(data, dict):
        raise fail(key or "<file>", f"expected a table, got {type(data).__name__}")
    prefix = f"{key}." if key else ""
    missing = sorted(required - data.keys())
    if missing:
        raise fail(prefix + missing[0], "missing required key")
    unknown = sorted(data.keys() - required - optional)
    if unknown:
        raise fail(prefix + unknown[0], "unknown key")
    return data


def choice(value: Any, key: str, options: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in options:
        raise fail(key, f"must be one of {', '.join(repr(o) for o in options)}, got {value!r}"[:200])
    return value


def read_input_bytes(path: Path, what: str, error: type[InputError] = InputError) -> bytes:
    """The bytes of an input file that must not be empty; ``error`` names the file."""
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise error(f"{path}: cannot read {what}: {exc.strerror or exc}") from None
    if not raw.strip():
        raise error(f"{path}: empty file")
    return raw


def decode_utf8(raw: bytes, path: Path, error: type[InputError] = InputError) -> str:
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise error(f"{path}: not a UTF-8 text file") from None


def read_toml(path: Path, what: str, error: type[InputError] = InputError) -> tuple[bytes, dict]:
    """(raw bytes, parsed document) of a TOML file; ``error`` names the file and what is wrong."""
    raw = read_input_bytes(path, what, error)
    try:
        return raw, tomllib.loads(decode_utf8(raw, path, error))
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: invalid TOML: {exc}") from None
