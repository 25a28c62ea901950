"""Batched weighted least squares over many small groups (one group per wall particle).

Every pair (wall particle m, fluid neighbour j) contributes one row ``phi_j`` (p,) of a design
matrix, a weight ``w_j`` and a right-hand side ``u_j`` (k,). Per group the normal matrix
``A = sum w phi phi^T``, ``B = sum w^2 phi phi^T`` and ``R = sum w phi u^T`` are accumulated with
``np.bincount`` (p(p+1)/2 + p k passes over the pairs, no Python loop over groups), then all groups are
solved at once through a batched symmetric eigendecomposition (a pseudo-inverse that cuts
eigenvalues below ``rcond * max``).

Callers pass a design built from non-dimensional coordinates (distances divided by the search
radius), so the condition numbers are scale free: they do not change with units or magnitudes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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

    def contrast(self, c: np.ndarray):
        """Value (M, k) and standard error (M, k) of the linear combination ``c (M, p) . coef``."""
        value = np.einsum("mp,mpk->mk", c, self.coef)
        var = np.einsum("mp,mpq,mq->m", c, self.cov_shape, c)[:, None] * self.sigma2
        return value, np.sqrt(np.maximum(var, 0.0))


def _columns(a: np.ndarray) -> list[np.ndarray]:
    """The columns of a (P, n) array as contiguous (P,) arrays (views when it is Fortran-ordered)."""
    a = np.asarray(a, dtype=float)
    if a.ndim == 1:
        return [np.ascontiguousarray(a)]
    if not a.flags.f_contiguous:
        a = np.asfortranarray(a)
    return [a[:, c] for c in range(a.shape[1])]


def batched_lstsq(group: np.ndarray, design: np.ndarray, rhs: np.ndarray, n_groups: int, *,
                  weight: np.ndarray | None = None, rcond: float = 1e-13, ones_column: bool = False) -> Fit:
    """Solve ``min sum_j w_j |phi_j . c - u_j|^2`` for every group at once.

    ``group`` (P,) int in [0, n_groups); ``design`` (P, p) (Fortran order avoids a copy); ``rhs``
    (P, k); ``weight`` (P,) >= 0 (default 1). ``rcond`` cuts normal-matrix eigenvalues below
    ``rcond * largest`` (a minimum-norm solution where the fit is singular: the caller flags it by
    ``condition``). ``ones_column``: the caller promises that column 0 of ``design`` is all ones
    (an intercept), so its products are not formed (the sums are the same numbers).
    """
    cols = _columns(design)
    rhs_cols = _columns(rhs)
    p, k = len(cols), len(rhs_cols)
    group = np.asarray(group)
    w = None if weight is None else np.asarray(weight, dtype=float)
    w2 = None if w is None else w * w

    def product(a, b):
        """design[a] * design[b], skipping the exact ones of an intercept column."""
        if ones_column and a == 0:
            return cols[b] if b > 0 else None
        return cols[a] * cols[b]

    def wsum_of(values, weights):
        if values is None:
            return np.bincount(group, weights, n_groups) if weights is not None else \
                np.bincount(group, minlength=n_groups).astype(float)
        return np.bincount(group, values if weights is None else weights * values, n_groups)

    A = np.empty((n_groups, p, p))
    B = A if w is None else np.empty((n_groups, p, p))  # unweighted: w^2 = w = 1, B is A
    for a in range(p):
        for b in range(a, p):
            prod = product(a, b)
            A[:, a, b] = A[:, b, a] = wsum_of(prod, w)
            if w is not None:
                B[:, a, b] = B[:, b, a] = wsum_of(prod, w2)
    R = np.empty((n_groups, p, k))
    for a in range(p):
        wa = cols[a] if w is None else w * cols[a]
        for c in range(k):
            R[:, a, c] = np.bincount(group, rhs_cols[c] if (ones_column and a == 0 and w is None) else wa * rhs_cols[c],
                                     n_groups)
    if w is None:
        wsum = A[:, 0, 0].copy() if ones_column else np.bincount(group, minlength=n_groups).astype(float)
        count = wsum
    else:
        count = np.bincount(group, (w > 0).astype(float), n_groups)
        wsum = np.bincount(group, w, n_groups)

    evals, evecs = np.linalg.eigh(A)
    top = evals[:, -1:]
    keep = evals > rcond * np.where(top > 0, top, 1.0)
    inv = np.where(keep, 1.0 / np.where(keep, evals, 1.0), 0.0)
    A_inv = (evecs * inv[:, None, :]) @ evecs.transpose(0, 2, 1)
    coef = A_inv @ R

    rss = np.empty((n_groups, k))
    for c in range(k):
        resid = rhs_cols[c].copy()
        for a in range(p):
            fitted = np.take(coef[:, a, c], group)
            if not (ones_column and a == 0):  # times the exact ones of an intercept: the same numbers
                fitted *= cols[a]
            resid -= fitted
        rss[:, c] = np.bincount(group, resid * resid if w is None else w * resid**2, n_groups)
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
    return Fit(coef, std, condition, count.astype(np.int64), rss, cov_shape, sigma2)
