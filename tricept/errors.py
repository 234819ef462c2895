"""The one exception hierarchy of the toolchain (bottom layer: imports nothing).

Every failure that can be foreseen raises a :class:`TriceptError`. The command line catches it,
prints each line of its message as one line on stderr and exits with its ``exit_code``:

======  =====================================================================
0       success
1       ``--check`` found differences (not an exception: the command returns it)
2       bad input: a file, key or argument is refused (:class:`InputError`); nothing is written
3       a run that failed (:class:`RunError`): a harness status, a build, a benchmark
======  =====================================================================
"""

from __future__ import annotations

EXIT_OK, EXIT_DIFF, EXIT_BAD_INPUT, EXIT_RUN_FAILED = 0, 1, 2, 3


class TriceptError(Exception):
    """Base of every error the toolchain raises on purpose."""

    exit_code = EXIT_RUN_FAILED

    def lines(self) -> list[str]:
        """The message, one problem per line."""
        return str(self).splitlines() or [type(self).__name__]


class InputError(TriceptError, ValueError):
    """A bad file or argument. Each problem names the file, the row or key, and what is wrong."""

    exit_code = EXIT_BAD_INPUT

    def __init__(self, *problems: str):
        self.problems = [p for p in problems if p] or ["bad input"]
        super().__init__("\n".join(self.problems))

    def __str__(self) -> str:
        return "\n".join(self.problems)


class ModelError(InputError):
    """A model file that breaks the contract (spec section 4)."""


class UnknownFunctionError(InputError, KeyError):
    """A function name that is not in the table of generated functions."""


class RunError(TriceptError):
    """A run that started and failed: the message says what, where and when."""

    exit_code = EXIT_RUN_FAILED


class OutputError(RunError):
    """A result could not be written (disk full, permissions); the message names the file."""
