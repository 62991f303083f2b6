"""Numbers shared by the checks: conditioning, rank, groups coupled by a null space."""

from __future__ import annotations

import numpy as np

A_RANK = 1e-8  # singular values below A_RANK·σ_max count as zero (A, J_r)


def ratio(mat: np.ndarray) -> float:
    """σ_min/σ_max of a square or tall/wide matrix (0 if not finite or all zero)."""
    if mat.size == 0 or not np.all(np.isfinite(mat)):
        return 0.0
    s = np.linalg.svd(mat, compute_uv=False)
    return float(s[-1] / s[0]) if s[0] > 0 else 0.0


def groups(projector: np.ndarray, tol: float) -> list[list[int]]:
    """Connected groups of indices that a null-space projector P couples (|P_ij| > tol)."""
    m = projector.shape[0]
    involved = [i for i in range(m) if projector[i, i] > tol]
    groups: list[list[int]] = []
    seen: set[int] = set()
    for i in involved:
        if i in seen:
            continue
        group, stack = [], [i]
        seen.add(i)
        while stack:
            k = stack.pop()
            group.append(k)
            for j in involved:
                if j not in seen and abs(projector[k, j]) > tol:
                    seen.add(j)
                    stack.append(j)
        groups.append(sorted(group))
    return groups
