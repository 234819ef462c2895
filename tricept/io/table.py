"""The result of a command that writes one CSV: its columns, its rows, and what its sidecar says.

A :class:`Table` is what the Python calls (``Robot.simulate``, ``Robot.cldk``,
``Robot.calibration_poses``, ...) return and what the command line writes: ``table.to_csv(path)``
writes the same bytes as the command (the CSV, full double precision, and its ``NAME.meta.json``
sidecar when the command writes one).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

import numpy as np

from tricept.io.csvio import write_csv
from tricept.io.provenance import write_sidecar
from tricept.model import Model


@dataclass(frozen=True, eq=False)
class Table:
    """``columns`` (the CSV header), ``data`` (rows x columns, float64, read-only); a column by
    ``table.column("alpha")``, ``table["alpha"]`` or ``table.alpha``. ``model`` and ``sidecar``
    (the extra keys of the ``NAME.meta.json`` sidecar) say what :meth:`to_csv` writes beside the
    CSV (no sidecar when ``model`` is None); ``info`` holds facts of the run that are not written
    (the time step, the variant, ...)."""

    columns: tuple[str, ...]
    data: np.ndarray
    model: Model | None = field(default=None, repr=False)
    sidecar: Mapping = field(default_factory=dict, repr=False)
    info: Mapping = field(default_factory=dict)

    def __post_init__(self) -> None:
        data = np.array(self.data, dtype=np.float64, copy=True)
        if data.ndim != 2 or data.shape[1] != len(self.columns):
            raise ValueError(f"Table: data of shape {data.shape} for {len(self.columns)} columns")
        data.flags.writeable = False
        object.__setattr__(self, "columns", tuple(self.columns))
        object.__setattr__(self, "data", data)
        object.__setattr__(self, "sidecar", MappingProxyType(dict(self.sidecar)))
        object.__setattr__(self, "info", MappingProxyType(dict(self.info)))

    def column(self, name: str) -> np.ndarray:
        """The column ``name`` (a read-only view); KeyError naming the columns there are."""
        try:
            return self.data[:, self.columns.index(name)]
        except ValueError:
            raise KeyError(f"no column {name!r}; the columns are {', '.join(self.columns)}") from None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.column(name)

    def __getattr__(self, name: str) -> np.ndarray:
        if name.startswith("_") or name not in self.__dict__.get("columns", ()):
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        return self.column(name)

    def __len__(self) -> int:
        return len(self.data)

    def as_dict(self) -> dict[str, np.ndarray]:
        """``{column: values}``."""
        return {n: self.data[:, i] for i, n in enumerate(self.columns)}

    def to_csv(self, path: str | Path, command: list[str] | None = None) -> Path:
        """Write the CSV ``path`` and, if the table has a model, its sidecar, atomically, exactly as
        the command line does; ``command`` is the sidecar's command line (default: this process's
        ``sys.argv``). Returns ``path``."""
        path = Path(path)
        write_csv(path, list(self.columns), self.data)
        if self.model is not None:
            write_sidecar(path, self.model, command, **self.sidecar)
        return path
