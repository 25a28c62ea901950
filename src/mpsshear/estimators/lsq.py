"""Batched weighted least squares over many small groups (one group per wall particle).

Every pair (wall particle m, fluid neighbour j) contributes one row ``phi_j`` (p,) of a design
matrix, a weight ``w_j`` and a right-hand side ``u_j`` (k,). Per group the normal matrix
``A = sum w phi phi^T``, ``B = sum w^2 phi phi^T`` and ``R = sum w phi u^T`` are batched BLAS products
over blocks of groups of similar size, each group's rows padded to its block's largest count (lanes set to
zero in the block: zero rows at zero weight, so an unweighted block needs no weight pass, and the inputs are
gathered as they are, no padded copy) so that a block is one stacked matrix product; blocks hold at most
about :data:`BLOCK_BYTES`, so memory stays linear in the groups whatever the pair count and a block stays
in cache between its products. The design is either given whole (P, p) or formed block by block from the per-sample coordinates
(:class:`BlockBasis`: the pressure fit's 20-column cubic is never formed as a (P, 20) array). Each block
is then solved at once: the plain inverse where no eigenvalue is cut (every well-posed fit) and a
pseudo-inverse from the eigendecomposition that cuts eigenvalues below ``rcond * max`` elsewhere; the
condition from the eigenvalues, or, where the caller reads it only against a limit
(``condition_limit``), from the Frobenius bound where that settles it. Where the caller also reads only some
columns of the inverse (``inverse_columns``: the pressure fit's value and gradient), a block whose every fit a
shifted Cholesky factorisation proves below the limit takes one LU solve for the coefficients and those columns
instead (:func:`_settled_solve`). The residuals are formed sample by sample from the same padded rows.
Issue 18, on the a/l0 = 20 sphere's pressure fit (7.9e5 pairs, 20 columns): 0.26 s CPU before (whole
design, 32 MB blocks, eigenvalues everywhere), 0.10 s after, the same numbers to round-off
(``tests/test_lsq_blocks.py``); then (h/lsq2: ``inverse_columns``, no padded copies, residual rows) about 0.88 of that
(``tests/test_lsq_settled.py``; benchmarks/bench_bodies.py).

Callers pass a design built from non-dimensional coordinates (distances divided by the search
radius), so the condition numbers are scale free: they do not change with units or magnitudes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.sparse import csr_matrix


@dataclass(frozen=True)
class Fit:
    """Solutions of M small least-squares problems.

    ``coef`` (M, p, k); ``std_error`` (M, p, k) from the residuals (homoscedastic noise, sandwich
    covariance ``s^2 A^-1 B A^-1``); ``condition`` (M,) 2-norm condition number of the weighted,
    scaled design matrix (``sqrt`` of the normal matrix's eigenvalue ratio, inf when singular) — exact,
    except where the fit was asked with a ``condition_limit`` L and the value is at most L: there it may
    be the upper bound ``sqrt(|A|_F |A^-1|_F)``, between the exact value and ``sqrt(p)`` times it (so
    ``condition <= L`` decides as the exact value would; above L it is exact), or, asked with
    ``inverse_columns`` too, L itself where the shifted Cholesky proved it below (:func:`_settled_solve`);
    ``count`` (M,) rows used; ``rss`` (M, k) weighted residual sum of squares. Fitted with ``inverse_columns``
    (c,), ``std_error``, ``cov_shape`` and ``normal_inv`` hold those columns only (NaN in the others).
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


#: bytes of one padded block (groups x their largest count x columns): memory stays linear in the groups, whatever
#: the pair count, and a block stays in the caches between its products (measured, issue 18: 0.5-8 MB within 10 %, 2 MB the best)
BLOCK_BYTES = 2 * 2**20


@dataclass(frozen=True)
class BlockBasis:
    """A design formed block by block from per-sample coordinates, never as a whole (P, p) array.

    ``columns`` p; ``fill(variables, ones, out)`` writes the p columns into ``out`` (p, *S) from the
    coordinates ``variables`` (q arrays of shape S) and ``ones`` (S,) (the constant column: 1 at a sample,
    0 at a padded lane, where every coordinate is 0 too, so every column of a polynomial basis is 0 there)."""

    columns: int
    fill: Callable


def _group_order(group: np.ndarray, n_groups: int, counts: np.ndarray):
    """Pair positions grouped (P,) (None where the pairs are already sorted by group) and each group's
    first position in that order (n_groups,)."""
    start = np.zeros(n_groups, dtype=np.intp)
    np.cumsum(counts[:-1], out=start[1:])
    if len(group) < 2 or bool(np.all(group[1:] >= group[:-1])):
        return None, start
    return np.argsort(group, kind="stable"), start


def _blocks(counts: np.ndarray, row_bytes: int):
    """Groups (non-empty) in blocks of similar counts, sorted by count: ``(groups (n,), width)`` with ``width``
    the block's largest count, each block at most about :data:`BLOCK_BYTES` at ``row_bytes`` a padded row."""
    order = np.argsort(counts, kind="stable")
    order = order[counts[order] > 0]
    c = counts[order]
    rows = max(BLOCK_BYTES // row_bytes, 1)
    i = 0
    while i < len(order):
        # the largest j with (j - i) * c[j - 1] <= rows (c sorted ascending), at least one group
        n = max(int(np.searchsorted(c[i:] * np.arange(1, len(c) - i + 1), rows, side="right")), 1)
        j = min(i + n, len(order))
        yield order[i:j], int(c[j - 1])
        i = j


def _pseudo_inverse(A: np.ndarray, rcond: float, limit: float | None):
    """The pseudo-inverse (n, p, p) of the symmetric ``A`` (n, p, p), cutting eigenvalues below ``rcond`` times
    the largest, and the condition number ``sqrt(cond2(A))`` (n,) of the design whose normal matrix it is.

    Where none is cut (every well-posed fit) the inverse is the plain one (LU): the same matrix to round-off,
    5x faster than the eigendecomposition; the eigenvectors are formed only for the others. ``limit``
    (None: every condition exact): where the Frobenius bound ``cond2(A) <= |A|_F |A^-1|_F <= p cond2(A)``
    settles that the condition is at most ``limit`` and no eigenvalue is cut, the eigenvalues are not
    computed and the condition returned is ``sqrt`` of that bound (an upper bound, at most ``sqrt(p)`` times
    the exact value); everywhere else it is exact."""
    n = A.shape[0]
    A_inv = np.empty_like(A)
    condition = np.empty(n)
    todo = np.arange(n)
    if limit is not None and n:
        try:
            inv = np.linalg.inv(A)
        except np.linalg.LinAlgError:  # some block member singular to LU: every one the long way
            inv = None
        if inv is not None:
            with np.errstate(over="ignore", invalid="ignore"):
                bound = np.sqrt(np.einsum("nij,nij->n", A, A) * np.einsum("nij,nij->n", inv, inv))
            settled = np.isfinite(bound) & (bound <= min(float(limit) ** 2, 0.5 / rcond))
            if settled.all():  # the common case: no copy
                return inv, np.sqrt(bound)
            A_inv[settled] = inv[settled]
            condition[settled] = np.sqrt(bound[settled])
            todo = np.flatnonzero(~settled)
            if not len(todo):
                return A_inv, condition
            A = A[todo]
    evals = np.linalg.eigvalsh(A)
    top = evals[:, -1:]
    keep = evals > rcond * np.where(top > 0, top, 1.0)
    full = keep.all(axis=1)
    sub = np.empty_like(A)
    if full.any():
        try:
            sub[full] = np.linalg.inv(A[full])
        except np.linalg.LinAlgError:  # singular to LU though not to the eigenvalues: every one the long way
            full[:] = False
    rest = np.flatnonzero(~full)
    if len(rest):
        vals, vecs = np.linalg.eigh(A[rest])
        cut = vals > rcond * np.where(vals[:, -1:] > 0, vals[:, -1:], 1.0)
        inv = np.where(cut, 1.0 / np.where(cut, vals, 1.0), 0.0)
        sub[rest] = (vecs * inv[:, None, :]) @ np.ascontiguousarray(vecs.transpose(0, 2, 1))
    A_inv[todo] = sub
    lo, hi = evals[:, 0], top[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        condition[todo] = np.where((lo > 0) & (hi > 0), np.sqrt(hi / np.where(lo > 0, lo, 1.0)), np.inf)
    return A_inv, condition


def _settled_solve(A: np.ndarray, R: np.ndarray, read: np.ndarray, rcond: float, limit: float):
    """Where every member of a block is provably well-posed: the coefficients ``A^-1 R`` (n, p, k) and the columns
    ``read`` (c,) of ``A^-1`` (n, p, c) from one LU solve, without the full inverse; else None (the caller takes
    :func:`_pseudo_inverse`'s path).

    The proof is a Cholesky factorisation of ``A - t I`` with ``t = |A|_F / min(limit^2, 0.5 / rcond)``: it succeeds
    only where the smallest eigenvalue exceeds t, so (``|A|_F`` bounding the largest) ``cond2(A) < min(limit^2,
    0.5 / rcond)``: the condition is below ``limit`` and no eigenvalue is cut. It settles more fits than the
    Frobenius bound of :func:`_pseudo_inverse` (``1 / lambda_min <= |A^-1|_F``) at a fifth of the inverse's cost;
    round-off moves t by about ``p eps |A|``, 1e-9 of it."""
    n, p = A.shape[0], A.shape[1]
    with np.errstate(over="ignore", invalid="ignore"):
        shift = np.sqrt(np.einsum("nij,nij->n", A, A)) / min(float(limit) ** 2, 0.5 / rcond)
    if not np.isfinite(shift).all():  # a non-finite entry (the factorisation need not fail on a NaN)
        return None
    shifted = A.copy()
    shifted.reshape(n, p * p)[:, :: p + 1] -= shift[:, None]
    try:
        np.linalg.cholesky(shifted)
    except np.linalg.LinAlgError:  # some member not settled (or not finite): the whole block the long way
        return None
    k = R.shape[2]
    rhs = np.zeros((n, p, k + len(read)))
    rhs[:, :, :k] = R
    rhs[:, read, k + np.arange(len(read))] = 1.0
    x = np.linalg.solve(A, rhs)
    return x[:, :, :k], x[:, :, k:]


def _gathered(values: np.ndarray, pos: np.ndarray, pads: np.ndarray | None) -> np.ndarray:
    """The rows ``pos`` (n, width) of ``values`` (P, ...) as (n, width, ...), zero at the padded lanes ``pads``
    (n, width) bool (None: none): exact zeros whatever the sample gathered there (a NaN too). Column-major
    ``values`` (P, k) are gathered column by column, (k, n, width) returned transposed: no row-major copy."""
    if values.ndim == 2 and not values.flags.c_contiguous and values.flags.f_contiguous:
        out = np.take(values.T, pos, axis=1)
        if pads is not None:
            out[:, pads] = 0.0
        return out.transpose(1, 2, 0)
    out = np.take(values, pos, axis=0)
    if pads is not None:
        out[pads] = 0.0
    return out


class _Parts:
    """One fit's per-group arrays, filled block by block: weighted, ``A`` and ``B`` (n_groups, p, p), unweighted
    (B = A) ``trace`` (n_groups,) of ``A^+ A`` instead; ``condition`` (n_groups,), ``A_inv`` (n_groups, p, p),
    ``coef`` (n_groups, p, k), ``rss`` (n_groups, k). ``read`` (c,) or None: unweighted with a condition limit,
    only these columns of ``A_inv`` are formed where :func:`_settled_solve` proves the fit well-posed (the others
    NaN everywhere in the :class:`Fit`)."""

    def __init__(self, n_groups: int, p: int, k: int, weighted: bool, read=None):
        self.weighted = weighted
        self.read = None if read is None or weighted else np.asarray(read, dtype=np.intp)
        self.A = np.zeros((n_groups, p, p)) if weighted else None
        self.B = np.zeros((n_groups, p, p)) if weighted else None
        self.trace = None if weighted else np.zeros(n_groups)
        self.condition = np.full(n_groups, np.inf)
        self.A_inv = np.zeros((n_groups, p, p))
        self.coef = np.zeros((n_groups, p, k))
        self.rss = np.zeros((n_groups, k))

    def solve(self, groups, A_b, R_b, X, U, wp, rcond: float, limit: float | None) -> None:
        """Solve a block's ``groups`` (n,) from their ``A_b`` (n, p, p) and ``R_b`` (n, p, k), the residuals
        sample by sample from the padded rows ``X`` (n, width, p), ``U`` (n, width, k) at weights ``wp``
        (n, width; None: 1, the padded lanes being zero rows)."""
        coef_b = self.coefficients(groups, A_b, R_b, rcond, limit)
        if wp is None:  # (n, k, width): each residual row contiguous, summed along it (the sum faster than a product)
            resid = np.swapaxes(U, 1, 2) - np.swapaxes(coef_b, 1, 2) @ X.transpose(0, 2, 1)
            resid *= resid
            self.rss[groups] = resid.sum(axis=2)
        else:  # 0 at the padded lanes (zero rows, zero rhs)
            resid = U - X @ coef_b
            resid *= resid
            self.rss[groups] = np.einsum("nw,nwk->nk", wp, resid)

    def coefficients(self, groups, A_b, R_b, rcond: float, limit: float | None) -> np.ndarray:
        """A block's coefficients (n, p, k) (kept), its inverse's columns, condition and trace (or ``A``)."""
        settled = None if self.read is None or limit is None else _settled_solve(A_b, R_b, self.read, rcond, limit)
        if settled is not None:  # every member below the limit, full rank: trace(A^-1 A) = p
            coef_b, inv_cols = settled
            self.condition[groups] = limit
            self.A_inv[groups[:, None], :, self.read[None, :]] = inv_cols.transpose(0, 2, 1)
            self.trace[groups] = A_b.shape[1]
            self.coef[groups] = coef_b
            return coef_b
        inv_b, self.condition[groups] = _pseudo_inverse(A_b, rcond, limit)
        self.A_inv[groups] = inv_b
        if self.weighted:
            self.A[groups] = A_b
        else:  # trace(A^+ A): the rank (the covariance's degrees of freedom)
            self.trace[groups] = np.einsum("nij,nji->n", inv_b, A_b)
        coef_b = inv_b @ R_b
        self.coef[groups] = coef_b
        return coef_b

    def fit(self, count: np.ndarray, wsum: np.ndarray) -> Fit:
        """The :class:`Fit` of these sums, ``count`` (n_groups,) rows and ``wsum`` (n_groups,) weights a group."""
        if self.read is not None:  # the same columns everywhere: the others are not formed where settled
            self.A_inv[:, :, np.setdiff1d(np.arange(self.A_inv.shape[2]), self.read)] = np.nan
        if not self.weighted:  # B = A: A^+ A A^+ = A^+ (the pseudo-inverse's own identity)
            cov_shape = self.A_inv
            trace = self.trace
        else:
            AB = self.A_inv @ self.B
            cov_shape = AB @ self.A_inv
            trace = np.trace(AB, axis1=1, axis2=2)
        dof = wsum - trace
        with np.errstate(divide="ignore", invalid="ignore"):
            sigma2 = np.where(dof[:, None] > 1e-12 * np.maximum(wsum[:, None], 1e-300), self.rss / dof[:, None], np.nan)
            var = np.diagonal(cov_shape, axis1=1, axis2=2)[:, :, None] * sigma2[:, None, :]
            std = np.sqrt(np.maximum(var, 0.0))
        return Fit(self.coef, std, self.condition, count.astype(np.int64), self.rss, cov_shape, sigma2, self.A_inv)


def _solve_blocks(source, basis: BlockBasis | None, rhs: np.ndarray, w: np.ndarray | None, counts: np.ndarray,
                  n_groups: int, perm, start: np.ndarray, rcond: float, limit: float | None, also=None, read=None):
    """Per group: ``A = sum w phi phi^T`` and ``B = sum w^2 phi phi^T`` (n_groups, p, p), the pseudo-inverse of A,
    the condition (see :func:`_pseudo_inverse`), the coefficients ``A^-1 sum w phi u^T`` (n_groups, p, k) and the
    weighted residual sums (n_groups, k), block by block (a :class:`_Parts`; with ``also``, unweighted, a second).

    ``source``: the design (P, p) row-major or, with ``basis``, the q coordinates (P,); ``rhs`` (P, k), ``w`` (P,);
    ``also``: ``(columns (p2,), rhs2 (P, k2), limit2)``, the fit of rhs2 on those columns of the design alone (its
    normal matrix A's sub-matrix). Each block's groups are padded to its largest count with lanes gathered from
    sample 0 and then set to zero (:func:`_gathered`, no padded copy of the inputs): zero rows at zero weight,
    which add nothing to any sum and leave a non-finite value in its own group. The sums are batched BLAS
    products, the residuals formed sample by sample from the same padded rows (not from the sums: no
    cancellation)."""
    p = basis.columns if basis is not None else source.shape[1]
    k = rhs.shape[1]
    main = _Parts(n_groups, p, k, w is not None, read)
    sub = None if also is None else _Parts(n_groups, len(also[0]), also[1].shape[1], False)
    c = None if also is None else np.asarray(also[0])
    row_bytes = 8 * (p * (1 if w is None else 2) + 2 * k + 2)  # a padded row: design (and its weighted copy), rhs, residual
    for groups, width in _blocks(counts, row_bytes):
        lane = np.arange(width)
        valid = lane[None, :] < counts[groups][:, None]  # (n, width)
        pos = np.where(valid, start[groups][:, None] + lane[None, :], 0)
        if perm is not None:
            pos = np.take(perm, pos)
        pads = None if bool(valid[:, -1].all()) else ~valid  # (every group of the block full: no padded lane)
        if basis is None:
            X = _gathered(source, pos, pads)  # (n, width, p)
            Xt = X.transpose(0, 2, 1)
        else:
            cols = np.empty((p,) + pos.shape)  # (p, n, width): each column one contiguous pass
            basis.fill([_gathered(v, pos, pads) for v in source], valid.astype(float), cols)
            Xt = cols.transpose(1, 0, 2)  # (n, p, width), a BLAS operand as it stands (leading dimension n width)
            X = cols.transpose(1, 2, 0)
        U = _gathered(rhs, pos, pads)  # (n, width, k)
        wp = None
        if w is None:
            A_b = Xt @ X  # the same buffer twice: a symmetric rank-k update
            R_b = Xt @ U
        else:
            wp = _gathered(w, pos, pads)
            Xwt = Xt * wp[:, None, :]
            A_b = Xwt @ X
            main.B[groups] = (Xwt * wp[:, None, :]) @ X
            R_b = Xwt @ U
        main.solve(groups, A_b, R_b, X, U, wp, rcond, limit)
        if sub is not None:
            X2 = np.take(X, c, axis=2) if basis is None else cols[c].transpose(1, 2, 0)
            U2 = _gathered(also[1], pos, pads)
            sub.solve(groups, A_b[:, c[:, None], c[None, :]], X2.transpose(0, 2, 1) @ U2, X2, U2, None, rcond, also[2])
    return main, sub


def batched_lstsq(group: np.ndarray, design, rhs: np.ndarray, n_groups: int, *,
                  weight: np.ndarray | None = None, rcond: float = 1e-13,
                  basis: BlockBasis | None = None, condition_limit: float | None = None, also=None,
                  inverse_columns=None):
    """Solve ``min sum_j w_j |phi_j . c - u_j|^2`` for every group at once.

    ``group`` (P,) int in [0, n_groups); ``design`` (P, p), or with ``basis`` the q per-sample coordinates it
    is formed from (a sequence of q arrays (P,)), block by block (:class:`BlockBasis`); ``rhs`` (P, k);
    ``weight`` (P,) >= 0 (default 1). ``rcond`` cuts normal-matrix eigenvalues below ``rcond * largest``
    (a minimum-norm solution where the fit is singular: the caller flags it by ``condition``).
    ``condition_limit``: the caller reads ``condition`` only against this limit, so where it is provably
    below the limit it may be an upper bound (see :func:`_pseudo_inverse` and :class:`Fit`); None: exact.

    ``also`` (unweighted only): ``(columns (p2,), rhs2 (P, k2), limit2)``, a second fit over the same samples,
    of ``rhs2`` against the design's ``columns`` alone (``limit2`` its ``condition_limit``), formed from the same
    blocks; then the result is the pair ``(Fit, Fit)``. The second is the fit of that sub-design on its own,
    to round-off.

    ``inverse_columns`` (c,) (unweighted with a ``condition_limit`` only; None: all): the caller reads ``A^-1``
    (``normal_inv``, ``cov_shape``, ``std_error``, :meth:`Fit.contrast`) in these columns only; the others are NaN.
    Where a block's fits are all provably below the limit (:func:`_settled_solve`) the coefficients and those
    columns come from one LU solve instead of the inverse, and ``condition`` is the limit itself.
    """
    rhs = np.asarray(rhs, dtype=float)
    if rhs.ndim == 1:
        rhs = rhs[:, None]
    group = np.asarray(group, dtype=np.intp)
    if basis is None:
        source = np.ascontiguousarray(design, dtype=float)  # row-major: the blocks gather whole rows
    else:
        source = [np.asarray(v, dtype=float) for v in design]
    w = None
    if weight is not None:
        if also is not None:
            raise ValueError("batched_lstsq: `also` (a second fit on a column subset) is for unweighted fits only")
        w = np.asarray(weight, dtype=float)
    counts = np.bincount(group, minlength=n_groups)
    if w is None:
        count = counts
        wsum = count.astype(float)
    else:
        sums = _GroupSums(group, n_groups)
        count = sums.of((w > 0).astype(float))
        wsum = sums.of(w)
    perm, start = _group_order(group, n_groups, counts)
    second = None
    if also is not None:
        rhs2 = np.asarray(also[1], dtype=float)
        second = (np.asarray(also[0], dtype=np.intp), rhs2[:, None] if rhs2.ndim == 1 else rhs2, also[2])
    main, sub = _solve_blocks(source, basis, rhs, w, counts, n_groups, perm, start, rcond, condition_limit,
                              second, inverse_columns)
    fit = main.fit(count, wsum)
    return fit if sub is None else (fit, sub.fit(count, wsum))
