"""Small symbolic solves that exploit structure, for short generated code.

``solve`` permutes A to block-triangular form (its structural zeros, e.g. a VKC Jacobian's),
then substitutes block by block with closed-form inverses of the 1×1, 2×2 and 3×3 diagonal
blocks. ``solve_spd`` is an unrolled LDLᵀ for the symmetric positive definite systems of eqs. 8
and 19. Both return the same values as ``casadi.solve`` up to rounding. ``hadamard_ratio``
measures how near singular such a system is, from the same LDLᵀ; ``column_ratio`` the same
for a square matrix, from the determinants of ``solve``'s blocks.
"""

from __future__ import annotations

import casadi as ca


def _cofactors(a: ca.SX) -> ca.SX:
    """The cofactor matrix of a 3×3 block."""
    cof = ca.SX.zeros(3, 3)
    for i in range(3):
        for j in range(3):
            r = [k for k in range(3) if k != i]
            c = [k for k in range(3) if k != j]
            minor = a[r[0], c[0]] * a[r[1], c[1]] - a[r[0], c[1]] * a[r[1], c[0]]
            cof[i, j] = minor if (i + j) % 2 == 0 else -minor
    return cof


def _minors4(a: ca.SX) -> tuple[list[ca.SX], list[ca.SX]]:
    """The 2×2 minors of a 4×4 block's top two rows (s) and bottom two rows (c), columns
    (0,1), (0,2), (0,3), (1,2), (1,3), (2,3)."""
    pairs = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
    s = [a[0, i] * a[1, j] - a[0, j] * a[1, i] for i, j in pairs]
    c = [a[2, i] * a[3, j] - a[2, j] * a[3, i] for i, j in pairs]
    return s, c


def _adjugate4(a: ca.SX) -> ca.SX:
    """adj(a) of a 4×4 block from its 2×2 minors (Laplace expansion along two rows)."""
    s, c = _minors4(a)
    adj = ca.SX.zeros(4, 4)
    for r, (x, y, z, cs) in enumerate([(1, 2, 3, (5, 4, 3)), (0, 2, 3, (5, 2, 1)),
                                      (0, 1, 3, (4, 2, 0)), (0, 1, 2, (3, 1, 0))]):  # fmt: skip
        sign = 1 if r % 2 == 0 else -1
        m0, m1, m2 = cs
        # column r of a removed: rows 0/1 pair with c's minors, rows 2/3 with s's
        adj[r, 0] = sign * (a[1, x] * c[m0] - a[1, y] * c[m1] + a[1, z] * c[m2])
        adj[r, 1] = -sign * (a[0, x] * c[m0] - a[0, y] * c[m1] + a[0, z] * c[m2])
        adj[r, 2] = sign * (a[3, x] * s[m0] - a[3, y] * s[m1] + a[3, z] * s[m2])
        adj[r, 3] = -sign * (a[2, x] * s[m0] - a[2, y] * s[m1] + a[2, z] * s[m2])
    return adj


def _det_small(a: ca.SX) -> ca.SX:
    """det of a 1×1 … 4×4 block, as :func:`_inverse_small` computes it."""
    n = a.shape[0]
    if n == 1:
        return a[0, 0]
    if n == 2:
        return a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    if n == 4:
        s, c = _minors4(a)
        return s[0] * c[5] - s[1] * c[4] + s[2] * c[3] + s[3] * c[2] - s[4] * c[1] + s[5] * c[0]
    cof = _cofactors(a)
    return a[0, 0] * cof[0, 0] + a[0, 1] * cof[0, 1] + a[0, 2] * cof[0, 2]


def _adjugate(a: ca.SX) -> ca.SX:
    """adj(a) of a 2×2 … 4×4 block."""
    n = a.shape[0]
    if n == 2:
        return ca.vertcat(ca.horzcat(a[1, 1], -a[0, 1]), ca.horzcat(-a[1, 0], a[0, 0]))
    if n == 4:
        return _adjugate4(a)
    return _cofactors(a).T


def _inverse_small(a: ca.SX) -> ca.SX:
    """Closed-form inverse (adjugate / determinant) of a 1×1 … 4×4 block."""
    if a.shape[0] == 1:
        return 1.0 / a
    return _adjugate(a) / _det_small(a)


def _solve_block(a: ca.SX, b: ca.SX) -> ca.SX:
    n = a.shape[0]
    if n > 4:
        return ca.solve(a, b)
    if b.shape[1] >= n:  # the inverse once, then multiplied: n² divisions
        return ca.mtimes(_inverse_small(a), b)
    # fewer right-hand sides than rows: adj(a) b / det(a), n divisions per column
    if n == 1:
        return b / a[0, 0]
    return ca.mtimes(_adjugate(a), b) / _det_small(a)


def _block_form(
    a: ca.SX,
) -> tuple[ca.SX, list[int], list[int], list[tuple[int, int, int, int]]] | None:
    """``a`` permuted to block-triangular form: (P a Q, rowperm, colperm, the diagonal blocks'
    row and column ranges); None if a block is not square (structurally rank-deficient)."""
    a = ca.sparsify(a)
    nb, rowperm, colperm, rowblock, colblock, _, _ = a.sparsity().btf()
    blocks = [(rowblock[k], rowblock[k + 1], colblock[k], colblock[k + 1]) for k in range(nb)]
    if any(r1 - r0 != c1 - c0 for r0, r1, c0, c1 in blocks):
        return None
    return a[rowperm, colperm], list(rowperm), list(colperm), blocks


def solve(a: ca.SX, b: ca.SX) -> ca.SX:
    """x with a x = b, using the block-triangular structure of ``a``'s structural nonzeros."""
    form = _block_form(a)
    if form is None:
        return ca.solve(a, b)  # structurally rank-deficient blocks: no shortcut
    p, rowperm, colperm, blocks = form
    nb = len(blocks)
    pb = b[rowperm, :]
    upper = all(
        p[r0:r1, :c0].nnz() == 0 for r0, r1, c0, _ in blocks
    )  # zeros left of each diagonal block: block upper triangular
    order = range(nb - 1, -1, -1) if upper else range(nb)
    xs: dict[int, ca.SX] = {}
    for k in order:
        r0, r1, c0, c1 = blocks[k]
        rhs = pb[r0:r1, :]
        for j, xj in xs.items():
            cj0, cj1 = blocks[j][2], blocks[j][3]
            coupling = p[r0:r1, cj0:cj1]
            if coupling.nnz():
                rhs = rhs - ca.mtimes(coupling, xj)
        xs[k] = _solve_block(p[r0:r1, c0:c1], rhs)
    x_perm = ca.vertcat(*[xs[k] for k in range(nb)])
    x = ca.SX.zeros(b.shape[0], b.shape[1])
    x[colperm, :] = x_perm
    return x


def ldl(a: ca.SX) -> tuple[list[list[ca.SX]], list[ca.SX]]:
    """The unrolled LDLᵀ of a symmetric ``a`` (its lower triangle is read): unit lower
    triangular L (as rows) and the pivots D."""
    n = a.shape[0]
    low = [[ca.SX(0.0)] * n for _ in range(n)]
    diag: list[ca.SX] = [ca.SX(0.0)] * n
    for j in range(n):
        dj = a[j, j] - sum((low[j][k] ** 2 * diag[k] for k in range(j)), ca.SX(0.0))
        diag[j] = dj
        for i in range(j + 1, n):
            s = a[i, j] - sum((low[i][k] * low[j][k] * diag[k] for k in range(j)), ca.SX(0.0))
            low[i][j] = s / dj
    return low, diag


def ldl_solve(low: list[list[ca.SX]], diag: list[ca.SX], b: ca.SX) -> ca.SX:
    """x with L D Lᵀ x = b, from the factors of :func:`ldl`."""
    n = len(diag)
    cols = []
    for c in range(b.shape[1]):
        z: list[ca.SX] = []
        for i in range(n):  # L z = b
            z.append(b[i, c] - sum((low[i][k] * z[k] for k in range(i)), ca.SX(0.0)))
        x: list[ca.SX] = [ca.SX(0.0)] * n
        for i in range(n - 1, -1, -1):  # D Lᵀ x = z
            x[i] = z[i] / diag[i] - sum((low[k][i] * x[k] for k in range(i + 1, n)), ca.SX(0.0))
        cols.append(ca.vertcat(*x))
    return ca.horzcat(*cols)


def solve_spd(a: ca.SX, b: ca.SX) -> ca.SX:
    """x with a x = b for symmetric positive definite ``a``, by an unrolled LDLᵀ."""
    return ldl_solve(*ldl(a), b)


def hadamard_ratio(gram: ca.SX) -> ca.SX:
    """sqrt(det G / Π G_ii) of a symmetric positive semi-definite G, by its LDLᵀ: 1 for
    orthogonal rows (or columns) of the factor G was made of, 0 (or NaN) when G is singular,
    since each factor max(d_j, 0) / G_jj is in [0, 1]."""
    _, diag = ldl(gram)
    ratio = ca.SX(1)
    for j, dj in enumerate(diag):
        ratio = ratio * (ca.fmax(dj, 0) / gram[j, j])
    return ca.sqrt(ratio)


def determinant_magnitude(a: ca.SX) -> ca.SX:
    """|det a| from the diagonal blocks of its block-triangular form, each block's determinant
    as :func:`solve` computes it (so a Function that also solves with ``a`` shares them)."""
    form = _block_form(a)
    if form is None:
        return ca.fabs(ca.det(a))
    p, _, _, blocks = form
    det = ca.SX(1)
    for r0, r1, c0, c1 in blocks:
        block = p[r0:r1, c0:c1]
        det = det * (_det_small(block) if r1 - r0 <= 4 else ca.det(block))
    return ca.fabs(det)


def column_ratio(a: ca.SX) -> ca.SX:
    """|det A| / Π ‖A_:,i‖ of a square A (its Hadamard ratio): 1 for orthogonal columns, 0 (or
    NaN, for a zero column) when A is singular; in [0, 1] by Hadamard's inequality. The same
    value as :func:`hadamard_ratio` of AᵀA, from A's own block-triangular form."""
    norms = ca.SX(1)
    for i in range(a.shape[1]):
        norms = norms * ca.sumsqr(a[:, i])
    return determinant_magnitude(a) / ca.sqrt(norms)
