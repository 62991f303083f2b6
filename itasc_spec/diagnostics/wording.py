"""Wording of findings: numbers, lists of names, linear combinations of outputs."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def fmt(x: float) -> str:
    return f"{0.0 if abs(x) < 5e-5 else x:.4g}"


def and_list(items: Sequence[str], last: str = "and") -> str:
    if len(items) <= 1:
        return "".join(items)
    return ", ".join(items[:-1]) + f" {last} " + items[-1]


def combination(coef: np.ndarray, labels: Sequence[str]) -> str:
    """E.g. 'pose.z − height.z2' for the coefficients (1, −1), scaled to a first term of +1."""
    coef = coef / coef[np.argmax(np.abs(coef) > 1e-3)]
    text = ""
    for c, label in zip(coef, labels, strict=True):
        if abs(c) <= 1e-3:
            continue
        size = "" if abs(abs(c) - 1.0) < 5e-3 else f"{abs(c):.2g}·"
        sign = ("−" if c < 0 else "+") if text else ("−" if c < 0 else "")
        text += f" {sign} {size}{label}" if text else f"{sign}{size}{label}"
    return text
