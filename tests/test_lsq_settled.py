"""The pressure fit's solve without the full inverse (issue 18 speed): ``inverse_columns`` and the shifted-Cholesky
proof that a block's fits are below the condition limit (:func:`mpsshear.estimators.lsq._settled_solve`)."""

import numpy as np
import pytest

from mpsshear.estimators import lsq

EPS = np.finfo(float).eps
LIMIT = 500.0


def _spd(rng, eigenvalues):
    """A symmetric positive definite matrix with these eigenvalues (p,) and random eigenvectors."""
    q, _ = np.linalg.qr(rng.standard_normal((len(eigenvalues), len(eigenvalues))))
    return (q * eigenvalues) @ q.T


def test_settled_only_where_every_condition_is_below_the_limit():
    """The proof settles a block whose members are all below the limit (each with the smallest eigenvalue 0.1 %
    above the shift ``|A|_F / limit^2``), and the solve is A's own (relative ``50 p cond eps``); one member whose
    design condition is 0.1 % above the limit (its normal matrix's 0.2 %) sends the whole block the long way."""
    rng = np.random.default_rng(5)
    p = 6
    good = []
    for _ in range(4):
        ev = np.r_[rng.uniform(0.5, 1.0, p - 1), 1.0]
        # the smallest eigenvalue just above the shift: lambda_min = 1.001 |A|_F / L^2 (|A|_F from the others)
        ev[0] = 1.001 * np.sqrt(np.sum(ev[1:] ** 2)) / LIMIT ** 2
        good.append(_spd(rng, ev))
    A = np.array(good)
    R = rng.standard_normal((len(A), p, 2))
    read = np.array([0, 2])
    got = lsq._settled_solve(A, R, read, 1e-13, LIMIT)
    assert got is not None
    cond = np.linalg.cond(A)
    assert np.all(np.sqrt(cond) < LIMIT)
    coef, inv_cols = got
    for i in range(len(A)):
        tol = 50 * p * cond[i] * EPS
        want = np.linalg.solve(A[i], R[i])
        np.testing.assert_allclose(coef[i], want, rtol=0, atol=tol * np.abs(want).max())
        inv = np.linalg.inv(A[i])[:, read]
        np.testing.assert_allclose(inv_cols[i], inv, rtol=0, atol=tol * np.abs(inv).max())
    over = _spd(rng, np.r_[1.0 / (1.001 * LIMIT) ** 2, np.ones(p - 1)])
    assert np.sqrt(np.linalg.cond(over)) > LIMIT
    assert lsq._settled_solve(np.concatenate([A, over[None]]), np.concatenate([R, R[:1]]), read, 1e-13, LIMIT) is None
    singular = _spd(rng, np.r_[0.0, np.ones(p - 1)])
    assert lsq._settled_solve(np.concatenate([A, singular[None]]), np.concatenate([R, R[:1]]), read, 1e-13, LIMIT) is None
    nan = A[:1].copy()
    nan[0, 1, 1] = np.nan
    assert lsq._settled_solve(nan, R[:1], read, 1e-13, LIMIT) is None


def _mixed_groups(rng, n_groups, p):
    """Groups whose design conditions spread from 3 to 3e4 around :data:`LIMIT` (a column scaled down; none within
    2 % of it), one empty, one with fewer rows than columns, one singular; shuffled; rhs (P, 2) column-major."""
    counts = rng.integers(3 * p, 6 * p, n_groups)
    counts[4], counts[7] = 0, p - 2
    group = np.repeat(np.arange(n_groups), counts)
    design = rng.standard_normal((len(group), p))
    design[:, 0] = 1.0
    scale = np.geomspace(1.0, 1e-4, n_groups)
    design[:, -1] *= scale[group]
    design[group == 9, 2] = design[group == 9, 1]  # singular
    for g in range(n_groups):
        sel = group == g
        if counts[g] >= p and g != 9:
            c = np.linalg.cond(design[sel])
            if abs(c / LIMIT - 1.0) < 0.02:  # keep clear of the limit: the flag is then a fact, not round-off
                design[sel, -1] *= 2.0
    order = rng.permutation(len(group))
    rhs = np.asfortranarray(rng.standard_normal((len(group), 2))[order])
    return group[order], design[order], rhs, counts


@pytest.mark.parametrize("block_bytes", [lsq.BLOCK_BYTES, 2000])
def test_inverse_columns_are_the_full_fits_columns(monkeypatch, block_bytes):
    """With ``inverse_columns`` every group's coefficients, residual sums, noise variance and the read columns'
    standard errors and covariance columns are the full fit's (relative ``50 p cond(A) eps``), the unread columns
    NaN, and ``condition <= limit`` decides as the exact condition does; where the proof settled the condition is
    the limit itself. In one block (the default budget: one member above the limit sends it the long way) and in
    many (2000 bytes: most blocks settled)."""
    monkeypatch.setattr(lsq, "BLOCK_BYTES", block_bytes)
    rng = np.random.default_rng(17)
    n_groups, p = 24, 5
    group, design, rhs, counts = _mixed_groups(rng, n_groups, p)
    read = np.array([0, 2, 3])
    ref = lsq.batched_lstsq(group, design, rhs, n_groups, condition_limit=LIMIT)
    fit = lsq.batched_lstsq(group, design, rhs, n_groups, condition_limit=LIMIT,
                            inverse_columns=read)
    exact = np.full(n_groups, np.inf)
    for g in range(n_groups):
        if counts[g] >= p:
            exact[g] = np.linalg.cond(design[group == g])
    below = exact <= LIMIT
    assert 5 <= below.sum() <= n_groups - 5  # the limit splits the groups
    np.testing.assert_array_equal(fit.condition <= LIMIT, below)
    with np.errstate(invalid="ignore"):  # inf - inf where both are singular
        same = np.abs(fit.condition - ref.condition) <= 1e-9 * ref.condition
    assert np.all((fit.condition == LIMIT) | same
                  | ~np.isfinite(ref.condition))
    if block_bytes == 2000:
        assert np.sum(fit.condition == LIMIT) >= 3  # some blocks settled
    unread = np.setdiff1d(np.arange(p), read)
    assert np.isnan(fit.cov_shape[:, :, unread]).all() and np.isnan(fit.std_error[:, unread]).all()
    np.testing.assert_array_equal(fit.count, ref.count)
    for g in np.flatnonzero(below):
        tol = 50 * p * exact[g] ** 2 * EPS
        np.testing.assert_allclose(fit.coef[g], ref.coef[g], rtol=0, atol=tol * np.abs(ref.coef[g]).max())
        np.testing.assert_allclose(fit.rss[g], ref.rss[g], rtol=tol)
        np.testing.assert_allclose(fit.sigma2[g], ref.sigma2[g], rtol=tol)
        np.testing.assert_allclose(fit.std_error[g][read], ref.std_error[g][read], rtol=tol)
        cov = ref.cov_shape[g][:, read]
        np.testing.assert_allclose(fit.cov_shape[g][:, read], cov, rtol=0, atol=tol * np.abs(cov).max())


def test_gathered_zeroes_padded_lanes_and_reads_column_major():
    """A block's gathered rows are the same from row- and column-major values, exact zeros at the padded lanes
    even where the sample gathered there is NaN."""
    rng = np.random.default_rng(2)
    values = rng.standard_normal((10, 3))
    values[0] = np.nan
    pos = np.array([[3, 4, 0], [7, 0, 0]])
    pads = np.array([[False, False, True], [False, True, True]])
    c = lsq._gathered(np.ascontiguousarray(values), pos, pads)
    f = lsq._gathered(np.asfortranarray(values), pos, pads)
    np.testing.assert_array_equal(c, f)
    assert c.shape == (2, 3, 3) and np.all(c[pads] == 0.0)
    np.testing.assert_array_equal(c[~pads], values[pos[~pads]])
