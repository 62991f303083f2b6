"""Physical units of signal elements: products of powers of N, m, rad and s.

A :class:`Unit` is named as Modelica writes it (``N.m/rad``, ``m/(N.m)``, ``1/s``) and read
back from that name (:meth:`Unit.parse`), so that the manifest can carry each element's unit
as text; :attr:`Unit.base_units` gives the SI exponents (an FMU's ``<BaseUnit>``).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

_BASE = {"N": {"kg": 1, "m": 1, "s": -2}, "m": {"m": 1}, "rad": {"rad": 1}, "s": {"s": 1}}
_ORDER = ("N", "m", "rad", "s")
_FACTOR = re.compile(r"^(N|m|rad|s)(-?\d+)?$")


def _powers(p: dict[str, int]) -> tuple[tuple[str, int], ...]:
    return tuple((a, p[a]) for a in _ORDER if p.get(a, 0))


@dataclass(frozen=True)
class Unit:
    """A product of powers of N, m, rad and s; its name as Modelica writes it (``N.m/rad``)."""

    powers: tuple[tuple[str, int], ...]

    @staticmethod
    def of(num: Sequence[str] = (), den: Sequence[str] = ()) -> Unit:
        p: dict[str, int] = {}
        for a in num:
            p[a] = p.get(a, 0) + 1
        for a in den:
            p[a] = p.get(a, 0) - 1
        return Unit(_powers(p))

    @staticmethod
    def parse(name: str) -> Unit:
        """The unit named ``name`` (as :attr:`name` writes it); ValueError if it is not one."""
        top, _, bottom = name.partition("/")
        if bottom.startswith("(") and bottom.endswith(")"):
            bottom = bottom[1:-1]
        p: dict[str, int] = {}
        for part, sign in ((top, 1), (bottom, -1)):
            if part in ("", "1"):
                continue
            for factor in part.split("."):
                m = _FACTOR.match(factor)
                if m is None:
                    raise ValueError(f"'{name}' is not a unit of N, m, rad and s")
                p[m.group(1)] = p.get(m.group(1), 0) + sign * int(m.group(2) or 1)
        unit = Unit(_powers(p))
        if unit.name != name:
            raise ValueError(f"'{name}' is not written as units are named (is: {unit.name})")
        return unit

    def __truediv__(self, other: Unit) -> Unit:
        p = dict(self.powers)
        for a, e in other.powers:
            p[a] = p.get(a, 0) - e
        return Unit(_powers(p))

    @property
    def name(self) -> str:
        def part(items: list[tuple[str, int]]) -> str:
            return ".".join(a if e == 1 else f"{a}{e}" for a, e in items)

        num = [(a, e) for a, e in self.powers if e > 0]
        den = [(a, -e) for a, e in self.powers if e < 0]
        top = part(num) or "1"
        if not den:
            return top
        bottom = part(den)
        return f"{top}/({bottom})" if len(den) > 1 else f"{top}/{bottom}"

    @property
    def base_units(self) -> dict[str, int]:
        """SI exponents for ``<BaseUnit>`` (rad is a base unit in FMI)."""
        out: dict[str, int] = {}
        for a, e in self.powers:
            for b, k in _BASE[a].items():
                out[b] = out.get(b, 0) + e * k
        return {k: v for k, v in sorted(out.items()) if v}


ONE = Unit.of()
PER_S = Unit.of(den=("s",))
SECOND = Unit.of(("s",))
NEWTON, N_M = Unit.of(("N",)), Unit.of(("N", "m"))
METRE, RADIAN = Unit.of(("m",)), Unit.of(("rad",))
