"""Names in a spec: they become C identifiers and CasADi Function names."""

from __future__ import annotations

import re

from itasc_spec.errors import SpecError
from itasc_spec.spec.reader import as_str
from itasc_spec.spec.yaml_source import Node

C_KEYWORDS = frozenset({
    "auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else",
    "enum", "extern", "float", "for", "goto", "if", "inline", "int", "long", "register",
    "restrict", "return", "short", "signed", "sizeof", "static", "struct", "switch",
    "typedef", "union", "unsigned", "void", "volatile", "while", "_Bool", "_Complex",
    "_Imaginary",
})  # fmt: skip
CASADI_RESERVED = frozenset({"null", "jac", "hess"})

_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
IDENT_VALID = "a C identifier: letters, digits, '_', not starting with a digit"
# CasADi's rule for Function names (letters, digits, no '__'), and no trailing '_' so that
# suffixes such as NAME_analysis stay valid
_NAME = re.compile(r"^[A-Za-z](?:_?[A-Za-z0-9])*$")
NAME_VALID = (
    "letters, digits and single '_', starting with a letter, not ending in '_' "
    "(not null, jac, hess or a C keyword)"
)


def identifier(node: Node, key: str) -> str:
    """A C identifier (object, task and coordinate names)."""
    value = as_str(node, key, IDENT_VALID)
    if not _IDENT.match(value):
        raise SpecError(node.loc, key, f"'{value}' is not an identifier", IDENT_VALID)
    return value


def function_name(node: Node) -> str:
    """The spec's name names the CasADi Functions (NAME, NAME_analysis) and the C prefix."""
    value = as_str(node, "name", NAME_VALID)
    if not _NAME.match(value) or value in CASADI_RESERVED or value in C_KEYWORDS:
        raise SpecError(node.loc, "name", f"'{value}' is not a valid Function name", NAME_VALID)
    return value
