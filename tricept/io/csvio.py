"""Reading and writing the toolchain's CSV files."""

from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, TextIO

import numpy as np

from tricept.errors import InputError, OutputError
from tricept.model.validate import decode_utf8, read_input_bytes


def check_output_path(path: Path, option: str = "--out") -> None:
    """Refuse, before any work, an output path that cannot be written: an existing folder, or
    one whose nearest existing parent is not a writable folder."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{option} {path}: is a folder, expected a file name")
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"{option} {path}: cannot write there ({parent} is not a writable folder)")


def current_umask() -> int:
    """The process's umask (it can only be read by setting it: set and restored at once)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def user_file_mode() -> int:
    """The mode a file the toolchain writes gets, 0o666 less the user's umask, as ``open`` would
    give it: atomic writes go through ``tempfile.mkstemp``, whose files are 0600."""
    return 0o666 & ~current_umask()


def write_atomically(path: Path, fill: Callable[[TextIO], None]) -> Path:
    """Write ``path`` atomically: ``fill`` writes a temporary file in the same folder, which is
    renamed into place when complete, with the user's umask (:func:`user_file_mode`); on any
    failure nothing is left behind. An OSError becomes an OutputError naming the file."""
    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
        with os.fdopen(fd, "w", newline="\n") as fh:
            os.fchmod(fh.fileno(), user_file_mode())
            fill(fh)
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
    return path


def write_text(path: Path, text: str) -> Path:
    """``text`` written to ``path`` by :func:`write_atomically`."""
    return write_atomically(path, lambda fh: fh.write(text))


def write_csv(path: Path, header: list[str], rows: np.ndarray) -> None:
    """A CSV file of ``header`` and ``rows`` (full double precision), by :func:`write_atomically`."""
    def fill(fh: TextIO) -> None:
        fh.write(",".join(header) + "\n")
        np.savetxt(fh, rows, delimiter=",", fmt="%.17g")

    write_atomically(path, fill)


def read_numeric_csv(path: Path, header: list[str] | None = None) -> tuple[list[str], np.ndarray]:
    """Parse a numeric CSV with a header line; errors name the row (1-based, header = 1) and column."""
    table = read_csv_columns(path, header=header)
    return table.names, table.data


@dataclass(frozen=True)
class CsvTable:
    """What :func:`read_csv_columns` read: the header's names, the chosen columns' numbers (rows x
    columns), each data row's line number (header = 1) and the SHA-256 of the file's bytes."""

    names: list[str]
    data: np.ndarray
    rows: np.ndarray
    sha256: str


def read_csv_columns(path: Path, columns: tuple[str, ...] | None = None, header: list[str] | None = None,
                     what: str = "CSV file") -> CsvTable:
    """Parse a CSV with a header line: every column as numbers, or only ``columns`` (in that
    order; the others may hold anything and are ignored). Errors name the row (1-based,
    header = 1) and column."""
    path = Path(path)
    raw = read_input_bytes(path, what)
    if b"\x00" in raw:
        raise InputError(f"{path}: not a text file (binary data)")
    lines = decode_utf8(raw, path).splitlines()
    names = [n.strip() for n in lines[0].split(",")]
    if header is not None and names != header:
        raise InputError(f"{path}: header must be '{','.join(header)}', got '{lines[0].strip()[:120]}'")
    if columns is not None:
        for name in columns:
            if names.count(name) > 1:
                raise InputError(f"{path}: row 1: column {name} appears more than once")
        missing = [n for n in columns if n not in names]
        if missing:
            raise InputError(f"{path}: row 1: missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)} "
                             f"(needed: {','.join(columns)}; other columns are ignored)")
    chosen = list(columns) if columns is not None else names
    where = [names.index(n) for n in chosen] if columns is not None else list(range(len(names)))
    rows, numbers = [], []
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        fields = line.split(",")
        if len(fields) != len(names):
            raise InputError(f"{path}: row {number}: {len(fields)} fields, the header has {len(names)}")
        row = []
        for name, k in zip(chosen, where):
            text = fields[k].strip()
            try:
                v = float(text)
            except ValueError:
                raise InputError(f"{path}: row {number}, column {name}: not a number: {text[:40]!r}") from None
            if not np.isfinite(v):
                raise InputError(f"{path}: row {number}, column {name}: not a finite number ({text[:40]})")
            row.append(v)
        rows.append(number)
        numbers.append(row)
    if not numbers:
        raise InputError(f"{path}: no data rows after the header")
    return CsvTable(names, np.array(numbers, dtype=float), np.array(rows), hashlib.sha256(raw).hexdigest())
