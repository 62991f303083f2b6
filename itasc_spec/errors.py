"""The project's errors, under one root :class:`ItascError`.

- :class:`SpecError`: a problem with user input (a spec, a scenario, a command-line value),
  reported as ``file:line:col: key: what is wrong; valid: ...`` (the CLI exits with status 2);
- :class:`GeneratorError`: the generator met something it cannot emit (a kernel outside the
  embedded rules, a value that has no C literal): a bug or a limit of this code, not of the spec;
- :class:`BuildFailure`: a backend's tool chain (the C compiler, the archiver) failed;
- :class:`ControllerError`: a generated controller, or the folder it was loaded from, refused a
  call or failed; :class:`ParameterError` is the refusal of a value (also a ``ValueError``).

Each backend's own errors (``BuildError``, ``KernelError``, ``PartitionError``, ``FmuError``)
derive from one of these, so ``except ItascError`` catches everything raised on purpose.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

MAX_REPORTED = 20  # errors printed for one run; the rest are counted


@dataclass(frozen=True)
class Location:
    """Where something was written: file, 1-based line and column."""

    file: str
    line: int = 0
    col: int = 0

    def __str__(self) -> str:
        if self.line <= 0:
            return self.file
        return f"{self.file}:{self.line}:{self.col}"


class ItascError(Exception):
    """The root of every error this project raises on purpose."""

    def one_line(self) -> str:
        """The message on one line (every line break kind folded into a space)."""
        return " ".join(str(self).splitlines())


class SpecError(ItascError):
    """A problem with a spec, reported as ``file:line:col: key: what is wrong; valid: ...``."""

    def __init__(self, where: Location, key: str, message: str, valid: str = "") -> None:
        self.where = where
        self.key = key
        self.message = message
        self.valid = valid
        super().__init__(self.one_line())

    def one_line(self) -> str:
        text = f"{self.where}: {self.key}: {self.message}"
        if self.valid:
            text += f"; valid: {self.valid}"
        return " ".join(text.splitlines())  # every line break kind, so the error stays one line

    def lines(self, cap: int = MAX_REPORTED) -> list[str]:
        """What to print: one line per error (here, one)."""
        return [self.one_line()]


class SpecErrors(SpecError):
    """Several independent problems found in one run, in file order.

    ``where``, ``key``, ``message`` and ``valid`` are the first one's; ``errors`` holds all.
    """

    def __init__(self, errors: Iterable[SpecError]) -> None:
        self.errors: tuple[SpecError, ...] = tuple(errors)
        first = self.errors[0]
        super().__init__(first.where, first.key, first.message, first.valid)

    def lines(self, cap: int = MAX_REPORTED) -> list[str]:
        shown = [e.one_line() for e in self.errors[:cap]]
        if len(self.errors) > cap:
            rest = len(self.errors) - cap
            shown.append(
                f"{self.errors[cap].where.file}: {rest} more error(s) not shown "
                f"(at most {cap} are reported per run); fix these and run again"
            )
        return shown

    def __str__(self) -> str:
        return "\n".join(self.lines())


def _file_order(err: SpecError) -> tuple[bool, int, int]:
    """Located errors by line and column; unlocated ones (a whole file, the command line) last."""
    return (err.where.line <= 0, err.where.line, err.where.col)


def raise_errors(errors: Iterable[SpecError]) -> None:
    """Raise nothing, the one error, or :class:`SpecErrors` of all of them in file order."""
    unique: dict[str, SpecError] = {}
    for err in errors:
        for one in err.errors if isinstance(err, SpecErrors) else (err,):
            unique.setdefault(one.one_line(), one)
    ordered = sorted(unique.values(), key=_file_order)
    if len(ordered) == 1:
        raise ordered[0]
    if ordered:
        raise SpecErrors(ordered)


class GeneratorError(ItascError):
    """The generator cannot emit what it was given (our limit or bug, not the user's input)."""


class BuildFailure(ItascError):
    """A backend's tool chain (the C compiler, the archiver) failed on generated code."""


class ControllerError(ItascError):
    """A generated controller (or the folder it is loaded from) refused a call or failed."""


class ArtifactError(ControllerError, ValueError):
    """A generated folder this version cannot use: another backend's, another spec's, or built
    by another version of the generator."""


class ParameterError(ControllerError, ValueError):
    """A value a controller refuses: out of its valid range, non-finite, or of the wrong size."""


class ClosureError(ControllerError, ValueError):
    """The loop does not close at a joint configuration (eq. 1 has no solution near the guess)."""
