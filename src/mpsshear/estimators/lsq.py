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


def batched_lstsq(group: np.ndarray, design: np.ndarray, rhs: np.ndarray, n_groups: int, *,
                  weight: np.ndarray | None = None, rcond: float = 1e-13) -> Fit:
    """Solve ``min sum_j w_j |phi_j . c - u_j|^2`` for every group at once.

    ``group`` (P,) int in [0, n_groups); ``design`` (P, p); ``rhs`` (P, k); ``weight`` (P,) >= 0
    (default 1). ``rcond`` cuts normal-matrix eigenvalues below ``rcond * largest`` (a minimum-norm
    solution where the fit is singular: the caller flags it by ``condition``).
    """
    design = np.asarray(design, dtype=float)
    rhs = np.asarray(rhs, dtype=float)
    if rhs.ndim == 1:
        rhs = rhs[:, None]
    n_pairs, p = design.shape
    k = rhs.shape[1]
    w = np.ones(n_pairs) if weight is None else np.asarray(weight, dtype=float)
    design = np.ascontiguousarray(design.T)  # (p, P): contiguous columns for the passes below
    rhs = np.ascontiguousarray(rhs.T)  # (k, P)
    A = np.empty((n_groups, p, p))
    B = np.empty((n_groups, p, p))
    for a in range(p):
        for b in range(a, p):
            prod = design[a] * design[b]
            A[:, a, b] = A[:, b, a] = np.bincount(group, w * prod, n_groups)
            B[:, a, b] = B[:, b, a] = np.bincount(group, w * w * prod, n_groups)
    R = np.empty((n_groups, p, k))
    for a in range(p):
        wa = w * design[a]
        for c in range(k):
            R[:, a, c] = np.bincount(group, wa * rhs[c], n_groups)
    count = np.bincount(group, (w > 0).astype(float), n_groups)
    wsum = np.bincount(group, w, n_groups)

    evals, evecs = np.linalg.eigh(A)
    top = evals[:, -1:]
    keep = evals > rcond * np.where(top > 0, top, 1.0)
    inv = np.where(keep, 1.0 / np.where(keep, evals, 1.0), 0.0)
    A_inv = np.einsum("mij,mj,mkj->mik", evecs, inv, evecs)
    coef = A_inv @ R

    rss = np.empty((n_groups, k))
    for c in range(k):
        resid = rhs[c].copy()
        for a in range(p):
            resid -= design[a] * coef[:, a, c][group]
        rss[:, c] = np.bincount(group, w * resid**2, n_groups)
    cov_shape = np.einsum("mij,mjk,mkl->mil", A_inv, B, A_inv)
    trace = np.einsum("mij,mji->m", A_inv, B)
    dof = wsum - trace
    with np.errstate(divide="ignore", invalid="ignore"):
        sigma2 = np.where(dof[:, None] > 1e-12 * np.maximum(wsum[:, None], 1e-300), rss / dof[:, None], np.nan)
        var = np.einsum("mii->mi", cov_shape)[:, :, None] * sigma2[:, None, :]
        std = np.sqrt(np.maximum(var, 0.0))
        lo = evals[:, 0]
        condition = np.where((lo > 0) & (top[:, 0] > 0), np.sqrt(top[:, 0] / np.where(lo > 0, lo, 1.0)), np.inf)
    return Fit(coef, std, condition, count.astype(np.int64), rss, cov_shape, sigma2)
