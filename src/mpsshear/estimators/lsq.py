"""Batched weighted least squares over many small groups (one group per wall particle).

Every pair (wall particle m, fluid neighbour j) contributes one row ``phi_j`` (p,) of a design
matrix, a weight ``w_j`` and a right-hand side ``u_j`` (k,). Per group the normal matrix
``A = sum w phi phi^T``, ``B = sum w^2 phi phi^T`` and ``R = sum w phi u^T`` are batched BLAS products
over blocks of groups of similar size, each group's rows padded to its block's largest count (copies of
its own first row at weight 0) so that a block is one stacked matrix product; blocks hold at most about
:data:`BLOCK_BYTES`, so memory stays linear in the groups whatever the pair count (issue 18: on the a/l0 = 20
sphere's 20-column pressure fit, 7.9e5 pairs, about twice as fast as the p(p+1)/2 group sums it replaced,
the same numbers to round-off: ``tests/test_lsq_blocks.py``). Each block is then solved at once: the
eigenvalues give the condition, the plain inverse where no eigenvalue is cut (every well-posed fit) and a
pseudo-inverse from the eigendecomposition that cuts eigenvalues below ``rcond * max`` elsewhere; the
residuals are formed sample by sample from the same padded rows.

Callers pass a design built from non-dimensional coordinates (distances divided by the search
radius), so the condition numbers are scale free: they do not change with units or magnitudes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix


@dataclass(frozen=True)
class Fit:
    """Solutions of M small least-squares problems.

    ``coef`` (M, p, k); ``std_error`` (M, p, k) from the residuals (homoscedastic noise, sandwich
    covariance ``s^2 A^-1 B A^-1``); ``condition`` (M,) 2-norm condition number of the weighted,
    scaled design matrix (``sqrt`` of the normal matrix's eigenvalue ratio, inf when singular);
    ``count`` (M,) rows used; ``rss`` (M, k) weighted residual sum of squares.
    """

    coef: np.ndarray
    std_error: np.ndarray
    condition: np.ndarray
    count: np.ndarray
    rss: np.ndarray
    cov_shape: np.ndarray  # (M, p, p): A^-1 B A^-1, the covariance per unit noise variance
    sigma2: np.ndarray  # (M, k): noise variance estimated from the residuals
    normal_inv: np.ndarray | None = None  # (M, p, p): A^-1 (the coefficients are A^-1 R)

    def contrast(self, c: np.ndarray):
        """Value (M, k) and standard error (M, k) of the linear combination ``c (M, p) . coef``."""
        value = np.einsum("mp,mpk->mk", c, self.coef)
        var = np.einsum("mp,mpq,mq->m", c, self.cov_shape, c)[:, None] * self.sigma2
        return value, np.sqrt(np.maximum(var, 0.0))


class _GroupSums:
    """Per-group sums (n_groups,) over the pairs of ``group`` (P,) (the weighted fits' counts and weight
    sums).

    The sums add in pair order from 0, as ``np.bincount`` does, so they depend only on the values
    summed. Where the pairs are sorted by group (as the estimators give them) they are the product
    of a CSR matrix of ones (n_groups, P) with the values: the same additions in the same order
    (``1.0 * v`` is exact), in a loop twice as fast as bincount's."""

    def __init__(self, group: np.ndarray, n_groups: int):
        self.group = np.asarray(group, dtype=np.intp)
        self.n = n_groups
        counts = np.bincount(self.group, minlength=n_groups)
        p = len(self.group)
        self._ones = None
        if 0 < p < np.iinfo(np.int32).max and bool(np.all(self.group[1:] >= self.group[:-1])):
            offset = np.zeros(n_groups + 1, dtype=np.int32)
            np.cumsum(counts, out=offset[1:])
            self._ones = csr_matrix((np.ones(p), np.arange(p, dtype=np.int32), offset), shape=(n_groups, p))

    def of(self, values: np.ndarray) -> np.ndarray:
        """Sums of ``values`` (P,)."""
        if self._ones is not None:
            return self._ones @ np.asarray(values, dtype=float)
        return np.bincount(self.group, values, self.n)


#: bytes of one padded block of the design (groups x their largest count x columns): memory stays linear in the
#: groups, whatever the pair count, and a block fits the caches of a BLAS product well enough
BLOCK_BYTES = 32 * 2**20


def _group_order(group: np.ndarray, n_groups: int, counts: np.ndarray):
    """Pair positions grouped (P,) (None where the pairs are already sorted by group) and each group's
    first position in that order (n_groups,)."""
    start = np.zeros(n_groups, dtype=np.intp)
    np.cumsum(counts[:-1], out=start[1:])
    if len(group) < 2 or bool(np.all(group[1:] >= group[:-1])):
        return None, start
    return np.argsort(group, kind="stable"), start


def _blocks(counts: np.ndarray, p: int, k: int):
    """Groups (non-empty) in blocks of similar counts, sorted by count: ``(groups (n,), width)`` with ``width``
    the block's largest count, each block's padded design at most about :data:`BLOCK_BYTES`."""
    order = np.argsort(counts, kind="stable")
    order = order[counts[order] > 0]
    c = counts[order]
    rows = max(BLOCK_BYTES // (8 * (2 * p + 2 * k + 2)), 1)  # padded rows a block: design, weighted copy, rhs, residual
    i = 0
    while i < len(order):
        width = int(c[i])
        # the largest j with (j - i) * c[j - 1] <= rows (c sorted ascending), at least one group
        n = max(int(np.searchsorted(c[i:] * np.arange(1, len(c) - i + 1), rows, side="right")), 1)
        j = min(i + n, len(order))
        width = int(c[j - 1])
        yield order[i:j], width
        i = j


def _pseudo_inverse(A: np.ndarray, rcond: float) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (n, p) ascending of the symmetric ``A`` (n, p, p) and its pseudo-inverse (n, p, p) cutting
    eigenvalues below ``rcond`` times the largest. Where none is cut (every well-posed fit) the inverse is
    the plain one (LU), which is the same matrix to round-off and 5x faster than the eigendecomposition;
    the eigenvectors are formed only for the others."""
    evals = np.linalg.eigvalsh(A)
    top = evals[:, -1:]
    keep = evals > rcond * np.where(top > 0, top, 1.0)
    full = keep.all(axis=1)
    A_inv = np.empty_like(A)
    if full.any():
        try:
            A_inv[full] = np.linalg.inv(A[full])
        except np.linalg.LinAlgError:  # singular to LU though not to the eigenvalues: every one the long way
            full[:] = False
    rest = np.flatnonzero(~full)
    if len(rest):
        vals, vecs = np.linalg.eigh(A[rest])
        cut = vals > rcond * np.where(vals[:, -1:] > 0, vals[:, -1:], 1.0)
        inv = np.where(cut, 1.0 / np.where(cut, vals, 1.0), 0.0)
        A_inv[rest] = (vecs * inv[:, None, :]) @ np.ascontiguousarray(vecs.transpose(0, 2, 1))
    return evals, A_inv


def _solve_blocks(design: np.ndarray, rhs: np.ndarray, w: np.ndarray | None, counts: np.ndarray, n_groups: int,
                  perm, start: np.ndarray, rcond: float):
    """Per group: ``A = sum w phi phi^T`` and ``B = sum w^2 phi phi^T`` (n_groups, p, p), their eigenvalues,
    the pseudo-inverse of A, the coefficients ``A^-1 sum w phi u^T`` (n_groups, p, k) and the weighted
    residual sums (n_groups, k), block by block: each block's groups padded to its largest count with
    copies of the group's own first row at weight 0 (so a non-finite value stays in its own group), the
    sums batched BLAS products, the residuals formed sample by sample from the same padded rows (not from
    the sums: no cancellation)."""
    p, k = design.shape[1], rhs.shape[1]
    A = np.zeros((n_groups, p, p))
    B = A if w is None else np.zeros((n_groups, p, p))
    evals = np.zeros((n_groups, p))
    A_inv = np.zeros((n_groups, p, p))
    coef = np.zeros((n_groups, p, k))
    rss = np.zeros((n_groups, k))
    for groups, width in _blocks(counts, p, k):
        lane = np.arange(width)
        valid = lane[None, :] < counts[groups][:, None]  # (n, width)
        pos = start[groups][:, None] + np.where(valid, lane[None, :], 0)
        if perm is not None:
            pos = np.take(perm, pos)
        X = np.take(design, pos, axis=0)  # (n, width, p)
        U = np.take(rhs, pos, axis=0)  # (n, width, k)
        wp = valid.astype(float) if w is None else np.where(valid, np.take(w, pos), 0.0)
        Xw = X * wp[:, :, None]
        Xt = Xw.transpose(0, 2, 1)
        if w is not None:
            B[groups] = (Xw * wp[:, :, None]).transpose(0, 2, 1) @ X
        A_b = Xt @ X
        A[groups] = A_b
        evals[groups], inv_b = _pseudo_inverse(A_b, rcond)
        A_inv[groups] = inv_b
        coef_b = inv_b @ (Xt @ U)
        coef[groups] = coef_b
        resid = U - X @ coef_b
        resid *= resid
        rss[groups] = np.einsum("nw,nwk->nk", wp, resid)
    return A, B, evals, A_inv, coef, rss


def batched_lstsq(group: np.ndarray, design: np.ndarray, rhs: np.ndarray, n_groups: int, *,
                  weight: np.ndarray | None = None, rcond: float = 1e-13, ones_column: bool = False) -> Fit:
    """Solve ``min sum_j w_j |phi_j . c - u_j|^2`` for every group at once.

    ``group`` (P,) int in [0, n_groups); ``design`` (P, p) (row-major avoids a copy); ``rhs``
    (P, k); ``weight`` (P,) >= 0 (default 1). ``rcond`` cuts normal-matrix eigenvalues below
    ``rcond * largest`` (a minimum-norm solution where the fit is singular: the caller flags it by
    ``condition``). ``ones_column``: the caller's promise that column 0 of ``design`` is all ones (an
    intercept); the block products form its sums as any other column's, so it changes nothing now.
    """
    design = np.asarray(design, dtype=float)
    rhs = np.asarray(rhs, dtype=float)
    if rhs.ndim == 1:
        rhs = rhs[:, None]
    w = None if weight is None else np.asarray(weight, dtype=float)
    # row-major: the blocks gather whole rows (a row gather from a column-major array is 20x slower)
    design = np.ascontiguousarray(design)
    rhs = np.ascontiguousarray(rhs)
    group = np.asarray(group, dtype=np.intp)
    counts = np.bincount(group, minlength=n_groups)
    if w is None:
        count = counts
        wsum = count.astype(float)
    else:
        sums = _GroupSums(group, n_groups)
        count = sums.of((w > 0).astype(float))
        wsum = sums.of(w)
    perm, start = _group_order(group, n_groups, counts)
    A, B, evals, A_inv, coef, rss = _solve_blocks(design, rhs, w, counts, n_groups, perm, start, rcond)
    top = evals[:, -1:]
    AB = A_inv @ B
    cov_shape = AB @ A_inv
    trace = np.trace(AB, axis1=1, axis2=2)
    dof = wsum - trace
    with np.errstate(divide="ignore", invalid="ignore"):
        sigma2 = np.where(dof[:, None] > 1e-12 * np.maximum(wsum[:, None], 1e-300), rss / dof[:, None], np.nan)
        var = np.diagonal(cov_shape, axis1=1, axis2=2)[:, :, None] * sigma2[:, None, :]
        std = np.sqrt(np.maximum(var, 0.0))
        lo = evals[:, 0]
        condition = np.where((lo > 0) & (top[:, 0] > 0), np.sqrt(top[:, 0] / np.where(lo > 0, lo, 1.0)), np.inf)
    return Fit(coef, std, condition, count.astype(np.int64), rss, cov_shape, sigma2, A_inv)
