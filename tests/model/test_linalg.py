"""The structured symbolic solves against NumPy: block-triangular forms with closed-form blocks."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from itasc_spec.model.linalg import _inverse_small, determinant_magnitude, solve


def _structured(pattern: np.ndarray) -> ca.SX:
    a = ca.SX(*pattern.shape)
    for i, j in zip(*np.nonzero(pattern), strict=True):
        a[int(i), int(j)] = ca.SX.sym(f"a{i}{j}")
    return a


# block upper triangular after a permutation: diagonal blocks of 4+1+1, 3+2+1, 2+2+2 and 6 (dense)
PATTERNS = {
    "4-1-1": [[1, 1, 1, 1, 1, 1], [1, 1, 1, 1, 1, 0], [0, 1, 1, 1, 1, 1], [1, 1, 1, 1, 0, 1],
              [0, 0, 0, 0, 1, 1], [0, 0, 0, 0, 0, 1]],
    "3-2-1": [[1, 1, 1, 1, 0, 1], [1, 1, 1, 0, 1, 1], [1, 1, 1, 1, 1, 1], [0, 0, 0, 1, 1, 1],
              [0, 0, 0, 1, 1, 0], [0, 0, 0, 0, 0, 1]],
    "2-2-2": [[1, 1, 0, 1, 1, 1], [1, 1, 1, 0, 0, 1], [0, 0, 1, 1, 1, 0], [0, 0, 1, 1, 0, 1],
              [0, 0, 0, 0, 1, 1], [0, 0, 0, 0, 1, 1]],
    "dense": [[1] * 6] * 6,
}  # fmt: skip


@pytest.mark.parametrize("name", list(PATTERNS))
@pytest.mark.parametrize("columns", [1, 6, 7])
def test_solve_and_determinant_match_numpy(name: str, columns: int) -> None:
    pattern = np.array(PATTERNS[name])
    rng = np.random.default_rng(columns)
    perm_r, perm_c = rng.permutation(6), rng.permutation(6)
    a = _structured(pattern[perm_r][:, perm_c])
    b = ca.SX.sym("b", 6, columns)
    syms = ca.symvar(a)
    f = ca.Function("f", [ca.vertcat(*syms), b], [solve(a, b), determinant_magnitude(a)])
    dense = ca.Function("d", [ca.vertcat(*syms)], [ca.densify(a)])
    for _ in range(20):
        x = rng.normal(size=len(syms))
        rhs = rng.normal(size=(6, columns))
        got, det = f(x, rhs)
        an = np.array(dense(x))
        want = np.linalg.solve(an, rhs)
        scale = np.linalg.cond(an) * np.abs(want).max()
        assert np.abs(np.array(got) - want).max() <= 1e-14 * scale
        assert abs(float(det) - abs(np.linalg.det(an))) <= 1e-14 * scale / np.abs(want).max() * abs(
            np.linalg.det(an)
        )


def test_four_by_four_inverse_is_as_accurate_as_lapack() -> None:
    a = ca.SX.sym("a", 4, 4)
    f = ca.Function("f", [a], [_inverse_small(a)])
    rng = np.random.default_rng(4)
    for _ in range(500):
        m = rng.normal(size=(4, 4)) * rng.uniform(1e-3, 1e3, 4)  # columns of different scales
        want = np.linalg.inv(m)
        err = np.linalg.norm(np.array(f(m)) - want) / np.linalg.norm(want)
        assert err <= 1e-14 * np.linalg.cond(m)
