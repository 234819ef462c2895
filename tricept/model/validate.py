"""Validation helpers for TOML inputs (bottom layer).

Each failure names the dotted key and the problem. A file is checked as a whole: a
:class:`Problems` collects every problem of every key, so that a file with several mistakes is
reported in one go, one line each, and an unknown key names the closest known one.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from pathlib import Path
from typing import Any, Callable, TypeVar

from tricept.errors import InputError
from tricept.model.exact import ModelNumber

T = TypeVar("T")
# How a missing required key is reported; a missing table reads ``[key]: missing table``.
MISSING_KEY = "missing required key"
MISSING_TABLE = "missing table"


class ValidationError(ValueError):
    """One or more ``key: problem`` lines; the loader that catches it prefixes the file name."""

    def __init__(self, *problems: str):
        self.problems = list(problems)
        super().__init__("\n".join(problems))


def fail(key: str, problem: str) -> ValidationError:
    return ValidationError(f"{key}: {problem}")


class Problems:
    """Collects the problems of one input so that all of them are reported together."""

    def __init__(self) -> None:
        self.lines: list[str] = []

    def take(self, parse: Callable[..., T], *args: Any) -> T | None:
        """``parse(*args)``, or None after recording its ValidationError."""
        try:
            return parse(*args)
        except ValidationError as exc:
            self.lines.extend(exc.problems)
            return None

    def add(self, key: str, problem: str) -> None:
        self.lines.append(f"{key}: {problem}")

    def check(self) -> None:
        """Raise one ValidationError carrying every problem recorded, if any."""
        if self.lines:
            raise ValidationError(*self.lines)


def number(value: Any, key: str) -> float:
    # bool is an int subclass in Python; a TOML `true` is never a quantity.
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise fail(key, f"expected a number, got {type(value).__name__} {value!r}"[:200])
    out = value if isinstance(value, float) else float(value)  # a ModelNumber keeps its decimal value
    if not math.isfinite(out):
        raise fail(key, f"expected a finite number, got {value!r}")
    return out


def positive(value: Any, key: str) -> float:
    out = number(value, key)
    if not out > 0:
        raise fail(key, f"must be positive, got {out}")
    return out


def non_negative(value: Any, key: str) -> float:
    out = number(value, key)
    if out < 0:
        raise fail(key, f"must be non-negative, got {out}")
    return out


def whole(value: Any, key: str, lo: int, hi: int | None = None) -> int:
    """A TOML integer in [lo, hi] (hi None: no upper bound)."""
    ok = not isinstance(value, bool) and isinstance(value, int) and value >= lo and (hi is None or value <= hi)
    if not ok:
        span = f"from {lo} to {hi}" if hi is not None else f">= {lo}"
        raise fail(key, f"expected a whole number {span}, got {value!r}"[:200])
    return value


def items(value: Any, key: str, n: int, parse: Callable[..., T], what: str, *args: Any) -> tuple[T, ...]:
    """A list of ``n`` entries, each parsed by ``parse(entry, "key[i]", *args)``; every bad entry
    is reported. ``what`` describes the entries for the message ("numbers", "points [x, y, z]")."""
    if not isinstance(value, list) or len(value) != n:
        got = f"{len(value)} entries" if isinstance(value, list) else type(value).__name__
        raise fail(key, f"expected a list of {n} {what}, got {got}")
    problems = Problems()
    out = [problems.take(parse, v, f"{key}[{i}]", *args) for i, v in enumerate(value)]
    problems.check()
    return tuple(out)  # type: ignore[arg-type]


def vector(value: Any, key: str, n: int) -> tuple[float, ...]:
    return items(value, key, n, number, "numbers")


def positive_vector(value: Any, key: str, n: int) -> tuple[float, ...]:
    out = vector(value, key, n)
    problems = Problems()
    for i, v in enumerate(out):
        if not v > 0:
            problems.add(f"{key}[{i}]", f"must be positive, got {v}")
    problems.check()
    return out


def interval(value: Any, key: str) -> tuple[float, float]:
    lo, hi = vector(value, key, 2)
    if not lo < hi:
        raise fail(key, f"limits reversed or empty: [{lo}, {hi}] (need lower < upper)")
    return (lo, hi)


def choice(value: Any, key: str, options: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in options:
        hint = closest_hint(value, options) if isinstance(value, str) else ""
        raise fail(key, f"must be one of {', '.join(repr(o) for o in options)}, got {value!r}{hint}"[:240])
    return value


def closest_hint(name: str, known) -> str:
    """" (did you mean 'x'?)" for the closest of ``known`` to ``name``, or "" if none is close."""
    match = difflib.get_close_matches(name, sorted(known), n=1, cutoff=0.6)
    return f" (did you mean '{match[0]}'?)" if match else ""


def table(data: Any, key: str, required: set[str], optional: set[str] = frozenset()) -> dict:
    """``data`` if it is a table with every required key and no unknown one.

    Every missing and unknown key is reported; an unknown key names the closest known one, and a
    misspelt required key is reported once, as the misspelling, not as the correct key missing.
    """
    if not isinstance(data, dict):
        kind = "float" if isinstance(data, float) else type(data).__name__  # not the parser's ModelNumber
        raise fail(key or "<file>", f"expected a table, got {kind}")
    prefix = f"{key}." if key else ""
    known = required | optional
    missing = set(required - data.keys())
    lines = []
    for name in sorted(data.keys() - known):
        match = difflib.get_close_matches(name, sorted(known), n=1, cutoff=0.6)
        if match and match[0] in missing:
            missing.discard(match[0])
            lines.append(f"{prefix}{name}: unknown key; did you mean '{match[0]}' (required, missing)?")
        elif match:
            lines.append(f"{prefix}{name}: unknown key (did you mean '{match[0]}'?)")
        else:
            lines.append(f"{prefix}{name}: unknown key (known keys: {', '.join(sorted(known))})"[:240])
    lines[:0] = [f"{prefix}{name}: {MISSING_KEY}" for name in sorted(missing)]
    if lines:
        raise ValidationError(*lines)
    return data


class Section:
    """A TOML table under validation. Missing and unknown keys are reported once, when it is
    opened; each field is then parsed on its own, so that one bad value does not hide the next.
    A field that is absent or bad reads as None (or ``default`` if absent).

    A missing required key that is a table (named in ``tables``, or opened with
    :meth:`section`) is reported as ``[key]: missing table``, the way the file would write it."""

    def __init__(self, problems: Problems, data: Any, key: str, required: set[str],
                 optional: set[str] = frozenset(), report: bool = True, tables: set[str] = frozenset()):
        self.problems, self.key = problems, key
        self.data = data if isinstance(data, dict) else {}
        self._missing: dict[str, int] = {}  # missing required key -> the index of its line in problems
        if report:
            start = len(problems.lines)
            problems.take(table, data, key, required, optional)
            for index in range(start, len(problems.lines)):
                name, _, problem = problems.lines[index].rpartition(": ")
                if problem == MISSING_KEY:
                    self._missing[name[len(key) + 1:] if key else name] = index
        for name in tables:
            self.missing_table(name)

    def missing_table(self, name: str) -> None:
        """Report the required key ``name``, if it is missing, as a missing table."""
        if name in self._missing:
            self.problems.lines[self._missing[name]] = f"[{self.dotted(name)}]: {MISSING_TABLE}"

    def dotted(self, name: str) -> str:
        return f"{self.key}.{name}" if self.key else name

    def has(self, name: str) -> bool:
        return name in self.data

    def get(self, name: str, parse: Callable[..., T], *args: Any, default: Any = None) -> T | None:
        if name not in self.data:
            return default
        return self.problems.take(parse, self.data[name], self.dotted(name), *args)

    def section(self, name: str, required: set[str], optional: set[str] = frozenset()) -> "Section":
        """The sub-table ``name``; an absent one is empty and silent (its absence, if it is
        required, was reported with this table)."""
        present = name in self.data
        self.missing_table(name)
        return Section(self.problems, self.data.get(name, {}), self.dotted(name), required, optional, report=present)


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
        return raw, tomllib.loads(decode_utf8(raw, path, error), parse_float=ModelNumber)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: invalid TOML: {exc}") from None


def file_problems(path: Path, exc: ValidationError, error: type[InputError] = InputError) -> InputError:
    """``error`` with every problem of ``exc`` prefixed by the file's path."""
    return error(*(f"{path}: {line}" for line in exc.problems))
