"""Every independent error of a spec in one run.

The loader validates each part of a spec (a section, a task, an output, one key) inside
:meth:`Errors.attempt` or :meth:`Errors.guard`: a :class:`SpecError` there is recorded and
only that part is abandoned, so the parts that do not depend on it are still checked. Parts that
depend on a failed one (the outputs on the VKC's coordinates, the joint names on the URDF) skip
the checks that would be meaningless. At the end :meth:`Errors.raise_any` raises them all.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import ParamSpec, TypeVar

from itasc_spec.errors import SpecError, raise_errors

_P = ParamSpec("_P")
_T = TypeVar("_T")


class Skipped(SpecError):
    """A check that cannot be made because of an error already recorded (e.g. a key that is
    missing from a mapping with a misspelled key): abandons the part, adds no line."""


class Errors:
    """The errors found so far in one load."""

    def __init__(self) -> None:
        self.found: list[SpecError] = []

    def __len__(self) -> int:
        return len(self.found)

    def add(self, err: SpecError) -> None:
        if not isinstance(err, Skipped):
            self.found.append(err)

    def attempt(self, fn: Callable[_P, _T], *args: _P.args, **kwargs: _P.kwargs) -> _T | None:
        """``fn(*args, **kwargs)``, or None (and the error recorded) if it raised a SpecError."""
        try:
            return fn(*args, **kwargs)
        except SpecError as err:
            self.add(err)
            return None

    @contextmanager
    def guard(self) -> Iterator[None]:
        """Run a block; a SpecError in it is recorded and the rest of the block skipped."""
        try:
            yield
        except SpecError as err:
            self.add(err)

    def raise_any(self) -> None:
        raise_errors(self.found)
