"""What to generate and how: one typed configuration for every caller (CLI, demo, bench, API)."""

from __future__ import annotations

from dataclasses import dataclass, field

from tricept.errors import InputError

SCALARS = ("double", "float")
INTEGERS = ("long long int", "long int", "int")
# Kept here, not imported from the table, so that a configuration can be made and checked
# without importing CasADi; tests check that the two agree.
GROUPS = ("kinematics", "dynamics", "control")


@dataclass(frozen=True)
class CodegenConfig:
    """Options of the generated C.

    scalar:  ``casadi_real``, the floating-point type of every input, output and work array
             ("double" or "float"). A build can still override it with ``-Dcasadi_real=...``.
    integer: ``casadi_int``, the type of the work-size and sparsity integers.
    fma:     write each product that feeds a single add as ``TRICEPT_FMA(x, y, z)``, which is
             C99's fused multiply-add where the target has a fast one and the plain expression
             otherwise (see codegen/fma.py).
    groups:  which rows of the function table to generate: "kinematics" and "dynamics" (the
             spec's tables) and "control" (the fused passes of the control cycle). The C harness
             needs all three.
    """

    scalar: str = "double"
    integer: str = "long long int"
    fma: bool = True
    groups: frozenset[str] = field(default_factory=lambda: frozenset(GROUPS))

    def __post_init__(self) -> None:
        problems = []
        if self.scalar not in SCALARS:
            problems.append(f"CodegenConfig.scalar: must be one of {', '.join(SCALARS)}, got {self.scalar!r}")
        if self.integer not in INTEGERS:
            problems.append(f"CodegenConfig.integer: must be one of {', '.join(INTEGERS)}, got {self.integer!r}")
        unknown = sorted(set(self.groups) - set(GROUPS))
        if unknown or not self.groups:
            problems.append(f"CodegenConfig.groups: must be a non-empty subset of {', '.join(GROUPS)}, "
                            f"got {sorted(self.groups)}")
        if problems:
            raise InputError(*problems)
        object.__setattr__(self, "groups", frozenset(self.groups))

    @property
    def complete(self) -> bool:
        """True if every group is generated (what the C harness needs)."""
        return self.groups == frozenset(GROUPS)
