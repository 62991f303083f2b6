"""The project's error type: every problem with user input is a :class:`SpecError`."""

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


class SpecError(Exception):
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


class BuildFailure(RuntimeError):
    """A backend's tool chain (the C compiler, the archiver) failed on generated code."""
