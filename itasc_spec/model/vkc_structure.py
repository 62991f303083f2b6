"""A VKC whose Jacobian is rank deficient for every χ (structurally singular).

Such a chain can never work: J_f = −J_vkc is singular whatever the coordinates, so the loop
closure cannot follow o2 along some direction and eq. 8 has no A. It is a property of the
primitives alone (two translations along the same axis with no rotation between that turns it,
rotations about too few independent axes to span SO(3), ...), so it is reported as such, a
located error naming the primitive, instead of blaming the configuration or the warm start.
The rank of J_vkc is generic: its value at random coordinates (any, with probability one), here
the largest of a few.

The model stage runs :func:`vkc_defects` once per :class:`~itasc_spec.model.Model` before its
start-up closure (so ``inspect``, ``simulate``, ``Model.default_inputs``, ``Model.closed_chi``
and every backend's emit stop with the same error); ``check`` and ``compile`` report it with
the other findings (``vkc-structural``).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from itasc_spec.errors import SpecError
from itasc_spec.model.vkc import vkc_pose_and_jacobian
from itasc_spec.spec.schema import PrimitiveType, Spec, TaskSpec

SAMPLES = 3  # random χ at which the rank is taken
RANK_TOL = 1e-8  # singular values below RANK_TOL·σ_max count as zero
HINT = (
    "six primitives that span SE(3): translations along three independent axes and rotations "
    "about three independent axes (e.g. trans_x, trans_y, trans_z, rot_z, rot_y, rot_x)"
)


@dataclass(frozen=True)
class VkcDefect:
    """The VKC of ``spec.tasks[task]`` is singular for every χ."""

    task: int  # index in spec.tasks
    rank: int  # generic rank of J_vkc (< 6)
    primitive: int  # index of the primitive to point at (the first dependent one)
    reason: str  # why, in the primitives' terms

    def key(self) -> str:
        return f"tasks[{self.task}].vkc[{self.primitive}]"

    def message(self, spec: Spec) -> str:
        return (
            f"the VKC of task '{spec.tasks[self.task].name}' is singular for every χ (J_vkc has "
            f"rank {self.rank} < 6 whatever the coordinates): {self.reason}; no warm start or "
            "configuration can make it regular"
        )

    def error(self, spec: Spec) -> SpecError:
        return SpecError(spec.where(self.key()), self.key(), self.message(spec), HINT)


def _and_list(items: Sequence[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


@functools.lru_cache(maxsize=64)
def _jacobian(prims: tuple[PrimitiveType, ...]) -> ca.Function:
    chi = ca.SX.sym("chi", len(prims))
    return ca.Function("j_vkc", [chi], [vkc_pose_and_jacobian(prims, chi)[1]])


def _rank(mat: np.ndarray) -> int:
    s = np.linalg.svd(mat, compute_uv=False)
    return int(np.sum(s > RANK_TOL * max(float(s[0]), 1e-300)))


@functools.lru_cache(maxsize=64)
def generic_rank(prims: tuple[PrimitiveType, ...]) -> tuple[int, np.ndarray]:
    """The rank of J_vkc at almost every χ, and J_vkc at one χ where it has that rank."""
    rng = np.random.default_rng(0)
    f = _jacobian(prims)
    best: tuple[int, np.ndarray] = (-1, np.zeros((6, len(prims))))
    for _ in range(SAMPLES):
        jac = np.asarray(f(rng.uniform(-np.pi, np.pi, len(prims))))
        rank = _rank(jac)
        if rank > best[0]:
            best = (rank, jac)
    return best


def _dependencies(jac: np.ndarray) -> list[tuple[int, list[int]]]:
    """Each primitive whose column of J_vkc is a combination of earlier ones, with those."""
    kept: list[int] = []
    out: list[tuple[int, list[int]]] = []
    for j in range(jac.shape[1]):
        if _rank(jac[:, [*kept, j]]) > len(kept):
            kept.append(j)
            continue
        coef = np.linalg.lstsq(jac[:, kept], jac[:, j], rcond=None)[0]
        big = float(np.abs(coef).max(initial=0.0))
        out.append((j, [k for k, c in zip(kept, coef, strict=True) if abs(c) > 1e-6 * big]))
    return out


def _describe(task: TaskSpec, j: int, earlier: list[int]) -> str:
    prims = task.vkc
    label = [f"{p.type.value} {p.coord}" for p in prims]
    rot = prims[j].type.is_rotation
    if len(earlier) == 1 and prims[earlier[0]].type.is_rotation == rot:
        e = earlier[0]
        if rot:
            return f"{label[j]} turns o2 about the same axis as {label[e]}"
        between = [label[k] for k in range(e + 1, j) if prims[k].type.is_rotation]
        why = (
            f"{_and_list(between)} between them do{'es' if len(between) == 1 else ''} not turn it"
            if between
            else "no rotation between them"
        )
        return f"{label[j]} translates o2 along the same axis as {label[e]} ({why})"
    if not earlier:
        return f"{label[j]} does not move o2"
    return f"{label[j]} moves o2 the way {_and_list([label[k] for k in earlier])} already do"


def _reason(task: TaskSpec, jac: np.ndarray) -> tuple[str, int]:
    """Why, in the primitives' terms, and the index of the primitive to point at."""
    prims = task.vkc
    deps = _dependencies(jac)
    parts = [_describe(task, j, earlier) for j, earlier in deps]
    rotations = [j for j, p in enumerate(prims) if p.type.is_rotation]
    angular = _rank(jac[3:6, :]) if rotations else 0
    if angular < 3:
        labels = [f"{prims[j].type.value} {prims[j].coord}" for j in rotations]
        names = _and_list(labels or ["none"])
        parts.insert(
            0,
            f"its rotations ({names}) turn o2 about {angular} independent "
            f"ax{'is' if angular == 1 else 'es'} only, so they cannot span SO(3)",
        )
    return "; ".join(parts), deps[0][0] if deps else len(prims) - 1


def vkc_defects(spec: Spec) -> list[VkcDefect]:
    """Every task whose VKC is singular for every χ, in task order."""
    out = []
    for ti, task in enumerate(spec.tasks):
        if not task.vkc:
            continue  # a joint-space task has no loop to close
        rank, jac = generic_rank(tuple(p.type for p in task.vkc))
        if rank >= 6:
            continue
        reason, j = _reason(task, jac)
        out.append(VkcDefect(ti, rank, j, reason))
    return out
