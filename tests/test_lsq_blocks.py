"""The batched fit's blocks of BLAS products give each group's own least-squares solution (issue 18 speed)."""

import numpy as np
import pytest

from mpsshear.estimators import lsq

EPS = np.finfo(float).eps


def _groups(rng, n_groups, p, *, shuffled, weighted):
    counts = rng.integers(p + 2, 4 * p, n_groups)
    counts[3] = 0  # an empty group
    group = np.repeat(np.arange(n_groups), counts)
    design = rng.standard_normal((len(group), p))
    design[:, 0] = 1.0
    rhs = rng.standard_normal((len(group), 2))
    weight = rng.uniform(0.0, 1.0, len(group)) if weighted else None
    if shuffled:
        order = rng.permutation(len(group))
        group, design, rhs = group[order], design[order], rhs[order]
        weight = None if weight is None else weight[order]
    return group, np.asfortranarray(design), rhs, weight


def _reference(group, design, rhs, weight, g):
    """Group ``g``'s weighted normal equations solved on their own (the plain per-group sums)."""
    sel = group == g
    X, U = design[sel], rhs[sel]
    w = np.ones(len(X)) if weight is None else weight[sel]
    A = X.T @ (w[:, None] * X)
    B = X.T @ ((w * w)[:, None] * X)
    coef = np.linalg.solve(A, X.T @ (w[:, None] * U))
    rss = (w[:, None] * (U - X @ coef) ** 2).sum(axis=0)
    return A, B, coef, rss


@pytest.mark.parametrize("shuffled", [False, True])
@pytest.mark.parametrize("weighted", [False, True])
@pytest.mark.parametrize("block_bytes", [lsq.BLOCK_BYTES, 3000])
def test_blocks_give_each_groups_own_solution(monkeypatch, shuffled, weighted, block_bytes):
    """Coefficients, residual sums, covariance and condition of every group agree with the group solved
    alone to round-off: relative ``50 p cond(A) eps`` (the normal equations' perturbation bound), whether
    the pairs come sorted by group or not and whether a block holds every group (the default budget) or
    a few (3000 bytes: many blocks, groups padded to their block's largest count)."""
    monkeypatch.setattr(lsq, "BLOCK_BYTES", block_bytes)
    rng = np.random.default_rng(7)
    n_groups, p = 30, 6
    group, design, rhs, weight = _groups(rng, n_groups, p, shuffled=shuffled, weighted=weighted)
    fit = lsq.batched_lstsq(group, design, rhs, n_groups, weight=weight, ones_column=True)
    assert fit.count[3] == 0 and not np.isfinite(fit.condition[3])
    for g in range(n_groups):
        if g == 3:
            continue
        A, B, coef, rss = _reference(group, design, rhs, weight, g)
        cond = np.linalg.cond(A)
        tol = 50 * p * cond * EPS
        np.testing.assert_allclose(fit.coef[g], coef, rtol=0, atol=tol * np.abs(coef).max())
        np.testing.assert_allclose(fit.rss[g], rss, rtol=tol)
        A_inv = np.linalg.inv(A)
        np.testing.assert_allclose(fit.cov_shape[g], A_inv @ B @ A_inv, rtol=0,
                                   atol=tol * np.abs(A_inv @ B @ A_inv).max())
        np.testing.assert_allclose(fit.condition[g], np.sqrt(cond), rtol=tol)


def test_singular_groups_get_the_minimum_norm_solution():
    """A group whose design repeats a column (rank p - 1) gets the minimum-norm least-squares solution
    (the eigenvalue cut), with an infinite or huge condition; the well-posed groups beside it are solved
    as before (the plain inverse)."""
    rng = np.random.default_rng(3)
    p = 4
    group = np.repeat(np.arange(3), 20)
    design = rng.standard_normal((60, p))
    design[:, 0] = 1.0
    design[20:40, 3] = design[20:40, 2]  # group 1 singular
    rhs = rng.standard_normal((60, 1))
    fit = lsq.batched_lstsq(group, design, rhs, 3, ones_column=True)
    X, U = design[20:40], rhs[20:40]
    want = np.linalg.lstsq(X, U, rcond=None)[0]
    np.testing.assert_allclose(fit.coef[1], want, rtol=0, atol=1e-10 * np.abs(want).max())
    assert fit.condition[1] > 1e6
    for g in (0, 2):
        X, U = design[20 * g:20 * g + 20], rhs[20 * g:20 * g + 20]
        want = np.linalg.lstsq(X, U, rcond=None)[0]
        np.testing.assert_allclose(fit.coef[g], want, rtol=0, atol=1e-12 * np.abs(want).max())
