"""The batched fit's blocks of BLAS products give each group's own least-squares solution (issue 18 speed)."""

import numpy as np
import pytest

from mpsshear.estimators import lsq

EPS = np.finfo(float).eps


def _samples(rng, counts, rows, *, shuffled, weighted):
    """Groups (P,) of ``counts`` samples each, their rows ``rows(P)`` (P, q) drawn from ``rng``, a 2-column
    right-hand side, weights (or None); shuffled out of group order or not."""
    group = np.repeat(np.arange(len(counts)), counts)
    x = rows(len(group))
    rhs = rng.standard_normal((len(group), 2))
    weight = rng.uniform(0.0, 1.0, len(group)) if weighted else None
    if shuffled:
        order = rng.permutation(len(group))
        group, x, rhs = group[order], x[order], rhs[order]
        weight = None if weight is None else weight[order]
    return group, x, rhs, weight


def _groups(rng, n_groups, p, *, shuffled, weighted):
    counts = rng.integers(p + 2, 4 * p, n_groups)
    counts[3] = 0  # an empty group

    def rows(n):
        design = rng.standard_normal((n, p))
        design[:, 0] = 1.0
        return design

    group, design, rhs, weight = _samples(rng, counts, rows, shuffled=shuffled, weighted=weighted)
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
    fit = lsq.batched_lstsq(group, design, rhs, n_groups, weight=weight)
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
    fit = lsq.batched_lstsq(group, design, rhs, 3)
    X, U = design[20:40], rhs[20:40]
    want = np.linalg.lstsq(X, U, rcond=None)[0]
    np.testing.assert_allclose(fit.coef[1], want, rtol=0, atol=1e-10 * np.abs(want).max())
    assert fit.condition[1] > 1e6
    for g in (0, 2):
        X, U = design[20 * g:20 * g + 20], rhs[20 * g:20 * g + 20]
        want = np.linalg.lstsq(X, U, rcond=None)[0]
        np.testing.assert_allclose(fit.coef[g], want, rtol=0, atol=1e-12 * np.abs(want).max())


def _fits_agree(fit, ref, cond_a):
    """Two fits of the same groups agree to the normal equations' round-off (relative ``50 p cond(A) eps``
    per group, ``cond_a`` (n_groups,) the normal matrix's condition)."""
    p = fit.coef.shape[1]
    for g in range(len(cond_a)):
        tol = 50 * p * cond_a[g] * EPS
        np.testing.assert_allclose(fit.coef[g], ref.coef[g], rtol=0, atol=tol * np.abs(ref.coef[g]).max())
        np.testing.assert_allclose(fit.rss[g], ref.rss[g], rtol=tol, atol=tol * np.abs(ref.rss[g]).max())
        np.testing.assert_allclose(fit.cov_shape[g], ref.cov_shape[g], rtol=0, atol=tol * np.abs(ref.cov_shape[g]).max())
    np.testing.assert_array_equal(fit.count, ref.count)


@pytest.mark.parametrize("shuffled", [False, True])
@pytest.mark.parametrize("weighted", [False, True])
@pytest.mark.parametrize("block_bytes", [lsq.BLOCK_BYTES, 3000])
def test_block_basis_is_the_explicit_design(monkeypatch, shuffled, weighted, block_bytes):
    """The 3D pressure cubic formed block by block from the coordinates (d, s_1, s_2) gives every group the
    fit of the explicit (P, 20) design (:func:`wall_pressure.basis_cubic_surface`) to round-off, padded or not,
    sorted or not, weighted or not."""
    from mpsshear.estimators import wall_pressure as wp

    monkeypatch.setattr(lsq, "BLOCK_BYTES", block_bytes)
    rng = np.random.default_rng(11)
    n_groups = 12
    counts = rng.integers(25, 60, n_groups)
    counts[5] = 0
    group, coords, rhs, weight = _samples(rng, counts, lambda n: rng.uniform(-1.0, 1.0, (n, 3)), shuffled=shuffled,
                                          weighted=weighted)
    design = wp.basis_cubic_surface(coords[:, 0], coords[:, 1:])
    assert design.shape[1] == wp.CUBIC_BLOCKS[3].columns == 20
    ref = lsq.batched_lstsq(group, design, rhs, n_groups, weight=weight)
    fit = lsq.batched_lstsq(group, list(coords.T), rhs, n_groups, weight=weight, basis=wp.CUBIC_BLOCKS[3])
    cond_a = np.array([np.linalg.cond(design[group == g].T @ design[group == g]) if counts[g] else 1.0
                       for g in range(n_groups)])
    _fits_agree(fit, ref, cond_a)
    np.testing.assert_allclose(fit.condition[counts > 0], ref.condition[counts > 0], rtol=50 * 20 * cond_a.max() * EPS)
    assert not np.isfinite(fit.condition[5]) and fit.count[5] == 0


def test_condition_limit_is_exact_where_it_decides():
    """With ``condition_limit`` the condition is exact above the limit and an upper bound within sqrt(p) of
    the exact value below it (the Frobenius bound), so ``condition <= limit`` decides as the exact value does;
    the solutions are the exact-condition fit's to round-off, and a singular group still gets the
    minimum-norm solution."""
    rng = np.random.default_rng(5)
    p, n_groups, rows = 4, 40, 30
    group = np.repeat(np.arange(n_groups), rows)
    design = rng.standard_normal((len(group), p))
    design[:, 0] = 1.0
    # column 3 nearly a copy of column 2 by a factor spanning the limit: design conditions about 1 to 1e5
    eps = np.repeat(np.logspace(0, -5, n_groups), rows)
    design[:, 3] = design[:, 2] + eps * design[:, 3]
    design[-rows:, 3] = design[-rows:, 2]  # the last group singular
    rhs = rng.standard_normal((len(group), 1))
    limit = 500.0
    exact = lsq.batched_lstsq(group, design, rhs, n_groups)
    fit = lsq.batched_lstsq(group, design, rhs, n_groups, condition_limit=limit)
    np.testing.assert_array_equal(fit.condition <= limit, exact.condition <= limit)
    assert 0 < np.sum(exact.condition <= limit) < n_groups - 1  # the limit falls inside the range
    above = exact.condition > limit
    np.testing.assert_array_equal(fit.condition[above], exact.condition[above])
    below = ~above
    tol = 1e-10
    assert np.all(fit.condition[below] >= exact.condition[below] * (1 - tol))
    assert np.all(fit.condition[below] <= np.sqrt(p) * exact.condition[below] * (1 + tol))
    cond_a = np.minimum(exact.condition, 1e6) ** 2
    _fits_agree(fit, exact, cond_a)
    X, U = design[-rows:], rhs[-rows:]
    want = np.linalg.lstsq(X, U, rcond=None)[0]
    np.testing.assert_allclose(fit.coef[-1], want, rtol=0, atol=1e-10 * np.abs(want).max())


def _scene_of(ds):
    """The scene the resolution indicator sees in ``wall_shear(ds)`` (the default method)."""
    import warnings

    import mpsshear
    from mpsshear.estimators import resolution

    seen = []
    with pytest.MonkeyPatch.context() as mp:
        original = resolution.indicator
        mp.setattr(resolution, "indicator", lambda scene: (seen.append(scene), original(scene))[1])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            mpsshear.wall_shear(ds)
    return seen[0]


@pytest.mark.parametrize("make", ["sphere", "annulus"])
def test_fit_once_block_basis_is_the_explicit_design(monkeypatch, make):
    """``fit_once`` with the cubic formed block by block (the resolution indicator's fit) gives what the
    explicit design gives, on a declared sphere (plane variables) and in a Taylor-Couette annulus (the
    cylinder variables): coefficients, their errors and the slopes to round-off (relative ``50 p cond eps``
    with cond the design's condition squared; the errors on the scale of their values), the same counts and
    statuses, the condition to the same."""
    from body_flows import sphere_flow

    from mpsshear import synthetic
    from mpsshear.estimators import profile, resolution

    ds = sphere_flow(per_radius=6, layers=7, declare=True)[0] if make == "sphere" else synthetic.taylor_couette_annulus(15)
    scene = _scene_of(ds)
    walls = np.flatnonzero(~scene.bad)
    radius = np.full(len(walls), resolution.RADIUS * scene.spacing)
    fast = profile.fit_once(scene, resolution.SPEC, walls, radius)
    monkeypatch.setattr(profile, "BLOCKS", {})
    plain = profile.fit_once(scene, resolution.SPEC, walls, radius)
    np.testing.assert_array_equal(fast["status"], plain["status"])
    np.testing.assert_array_equal(fast["n_neighbors"], plain["n_neighbors"])
    ok = plain["status"] < 10
    assert ok.sum() >= len(walls) // 2  # most fits compared (the rest fail alike: statuses equal)
    tol = 50 * 4 * np.nanmax(plain["condition"][ok]) ** 2 * EPS
    np.testing.assert_allclose(fast["condition"][ok], plain["condition"][ok], rtol=tol)
    # the errors against their values' scale: on the exact annulus they are round-off themselves
    for key, scale in (("coefficients", "coefficients"), ("coefficient_std", "coefficients"),
                       ("shear_rate", "shear_rate"), ("std_error", "shear_rate")):
        np.testing.assert_allclose(fast[key][ok], plain[key][ok], rtol=0, atol=tol * np.nanmax(np.abs(plain[scale][ok])))


def test_indicator_from_the_pressure_fit_is_its_own_fit():
    """On a declared 3D sphere the pressure fit's samples are the resolution indicator's (4.6 spacings, one
    search), so the indicator's cubic comes from the pressure fit's blocks (its columns 1, d, d^2, d^3 and the
    velocities as a second fit): the coefficients and their errors are those the indicator's own fit gives,
    to round-off (relative ``50 p cond^2 eps``), with the same statuses, and so is the indicator."""
    import warnings

    from body_flows import sphere_flow

    import mpsshear
    from mpsshear.datamodel import case_of
    from mpsshear.estimators import resolution

    ds, _ = sphere_flow(per_radius=6, layers=7, declare=True)
    case = dict(case_of(ds), body_force=[0.0, 0.0, 0.0])  # known: the default fits the pressure (compatible)
    seen = []
    original = resolution.indicator

    def spy(scene):
        walls = np.flatnonzero(~scene.bad)
        kept = scene.samples_cache.get(resolution.KEPT)
        shared, shared_ratio = resolution._cubic_fit(scene, walls), original(scene)
        scene.samples_cache.pop(resolution.KEPT, None)
        own, own_ratio = resolution._cubic_fit(scene, walls), original(scene)
        seen.append((kept is not None, shared, own, shared_ratio, own_ratio))
        return own_ratio

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(resolution, "indicator", spy)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            mpsshear.wall_shear(ds, case=case)
    assert len(seen) == 1
    kept, shared, own, shared_ratio, own_ratio = seen[0]
    assert kept  # the pressure fit gave the indicator's fit
    np.testing.assert_array_equal(shared["status"], own["status"])
    ok = own["status"] < 10
    assert ok.sum() >= 100
    tol = 50 * 4 * resolution.SPEC.max_condition ** 2 * EPS
    for key in ("coefficients", "coefficient_std"):
        np.testing.assert_allclose(shared[key][ok], own[key][ok], rtol=0,
                                   atol=tol * np.abs(own["coefficients"][ok]).max())
    np.testing.assert_array_equal(shared_ratio > resolution.THRESHOLD, own_ratio > resolution.THRESHOLD)
    np.testing.assert_allclose(shared_ratio, own_ratio, rtol=tol, atol=tol)


@pytest.mark.parametrize("block_bytes", [lsq.BLOCK_BYTES, 3000])
def test_also_is_the_sub_designs_own_fit(monkeypatch, block_bytes):
    """``also``: the second fit, of other right-hand sides on a column subset, is the fit of that sub-design
    on its own (explicit array) to round-off, whole design or block basis; weighted fits refuse it."""
    from mpsshear.estimators import wall_pressure as wp

    monkeypatch.setattr(lsq, "BLOCK_BYTES", block_bytes)
    rng = np.random.default_rng(13)
    n_groups = 10
    counts = rng.integers(25, 60, n_groups)
    group = rng.permutation(np.repeat(np.arange(n_groups), counts))
    coords = rng.uniform(-1.0, 1.0, (len(group), 3))
    rhs, rhs2 = rng.standard_normal((len(group), 1)), rng.standard_normal((len(group), 2))
    design = wp.basis_cubic_surface(coords[:, 0], coords[:, 1:])
    cols = wp.D_COLUMNS[3]
    sub = np.ascontiguousarray(design[:, cols])
    np.testing.assert_array_equal(sub[:, 3], coords[:, 0] ** 2 * coords[:, 0])  # 1, d, d^2, d^3
    want = lsq.batched_lstsq(group, sub, rhs2, n_groups)
    cond_a = np.array([np.linalg.cond(sub[group == g].T @ sub[group == g]) for g in range(n_groups)])
    for fit_args in ((design, {}), (list(coords.T), {"basis": wp.CUBIC_BLOCKS[3]})):
        main, second = lsq.batched_lstsq(group, fit_args[0], rhs, n_groups, also=(cols, rhs2, None), **fit_args[1])
        _fits_agree(second, want, cond_a)
        np.testing.assert_allclose(second.condition, want.condition, rtol=50 * 4 * cond_a.max() * EPS)
        alone = lsq.batched_lstsq(group, fit_args[0], rhs, n_groups, **fit_args[1])
        np.testing.assert_array_equal(main.coef, alone.coef)
    with pytest.raises(ValueError, match="unweighted"):
        lsq.batched_lstsq(group, design, rhs, n_groups, weight=np.ones(len(group)), also=(cols, rhs2, None))
