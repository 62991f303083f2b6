"""Mode overrides from the command line: ``--mode OUTPUT=MODE``, e.g. ``--mode h=force``.

:func:`mode_overrides` turns the option's values into the mapping that
:func:`itasc_spec.load` and :func:`itasc_spec.spec.load_spec` take (``{"h": "force"}``); the
loader checks that each names an output of the spec and that the mode is valid.
"""

from __future__ import annotations

from collections.abc import Sequence

from itasc_spec.errors import Location, SpecError

EXAMPLES = "e.g. h=force, cyl.theta=impedance:0.8, joint:lwr_joint_1=position"


def mode_overrides(values: Sequence[str] | None) -> dict[str, str]:
    """``["h=force", "theta=impedance:0.5"]`` → ``{"h": "force", "theta": "impedance:0.5"}``;
    a SpecError at ``<command line>`` for an item that is not ``OUTPUT=MODE``."""
    out: dict[str, str] = {}
    for item in values or ():
        name, sep, mode = item.partition("=")
        if not sep or not name or not mode:
            raise SpecError(
                Location("<command line>"), f"--mode {item}", "expected OUTPUT=MODE", EXAMPLES
            )
        out[name] = mode
    return out
