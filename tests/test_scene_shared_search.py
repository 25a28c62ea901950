"""The scene's shortcuts give the numbers of the plain ways (issue 18, speed of build_scene).

One search among an estimated wall's particles cut to smaller radii and subsets (``pairs_among``), the
closed-form 3x3 eigenpairs, the k-nearest sums of the orientation, the facing candidates, the 3D surface
elements from a k-nearest query, the spherical Voronoi areas, the spacing windows' core trees: each
against the plain computation it replaces. Exact where only the order of a search changes nothing;
within a few ulps times a condition number where sums are taken in another order.
"""

import numpy as np
import pytest
from scipy.spatial import SphericalVoronoi, cKDTree

from mpsshear import geometry
from mpsshear.geometry import estimated, rows
from mpsshear.geometry.sphere import sphere_points
from mpsshear.neighbors import make_box, nearest_k, pairs_among, pairs_self, pairs_within
from mpsshear.neighbors import spacing as spacing_mod

EPS = np.finfo(float).eps


def _sorted_pairs(pairs):
    order = np.lexsort((pairs.index, pairs.query))
    return (pairs.query[order], pairs.index[order], np.asarray(pairs.displacement)[order], pairs.distance[order])


@pytest.mark.parametrize("periodic", [False, True])
def test_pairs_among_a_wider_search_are_a_search_of_the_subset(periodic):
    rng = np.random.default_rng(7)
    pts = rng.uniform(0, 1, (900, 3))
    box = make_box({"x": [0.0, 1.0]} if periodic else {}, 3)
    wide = pairs_within(pts, pts, 0.12, box=box)
    sub = np.sort(rng.choice(900, 500, replace=False))
    got = pairs_among(wide, sub, 900, 0.08)
    want = pairs_within(pts[sub], pts[sub], 0.08, box=box)
    for a, b in zip(_sorted_pairs(got), _sorted_pairs(want)):
        np.testing.assert_array_equal(a, b)  # the same pairs, displacements and distances, to the bit
    np.testing.assert_array_equal(got.offset, want.offset)
    # points moved off the searched ones by up to 0.01: the wider search (0.12 >= 0.08 + 2 * 0.01) covers them
    moved = pts[sub] + rng.uniform(-0.01, 0.01, (500, 3)) / np.sqrt(3)
    got = pairs_among(wide, sub, 900, 0.08, points=moved, box=box)
    want = pairs_within(moved, moved, 0.08, box=box)
    for a, b in zip(_sorted_pairs(got), _sorted_pairs(want)):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("periodic", [False, True])
def test_pairs_self_are_pairs_within_of_the_points_with_themselves(periodic):
    rng = np.random.default_rng(8)
    pts = rng.uniform(0, 1, (1200, 3))
    pts[7] = pts[3]  # a coincident pair: both orders, at distance 0
    box = make_box({"x": [0.0, 1.0], "z": [0.0, 1.0]} if periodic else {}, 3)
    got, want = pairs_self(pts, 0.1, box=box), pairs_within(pts, pts, 0.1, box=box)
    for a, b in zip(_sorted_pairs(got), _sorted_pairs(want)):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(got.offset, want.offset)
    assert np.all(np.diff(got.query) >= 0)


def test_closed_form_eigenpairs_match_lapack():
    rng = np.random.default_rng(0)
    a = rng.standard_normal((4000, 3, 3))
    cov = a @ a.transpose(0, 2, 1)
    cov[:1000, 2, :] *= 1e-4  # flat neighbourhoods: the smallest eigenvalue near 0
    cov[:1000, :, 2] *= 1e-4
    degenerate = np.concatenate([np.tile(np.eye(3), (5, 1, 1)), np.tile(np.diag([0.0, 0.0, 1.0]), (5, 1, 1)),
                                 np.zeros((5, 3, 3)), np.tile(np.diag([1.0, 1.0 + 1e-9, 2.0]), (5, 1, 1))])
    cov = np.concatenate([cov, degenerate])
    evals, vec = estimated._smallest_eigen(cov)
    ref_vals, ref_vecs = np.linalg.eigh(cov)
    scale = np.abs(ref_vals).max(axis=1)  # ||A||: a backward-stable method errs by a few eps ||A||
    assert np.all(np.abs(evals - ref_vals) <= 50 * EPS * scale[:, None] + 1e-300)
    np.testing.assert_allclose(np.linalg.norm(vec, axis=1), 1.0, atol=10 * EPS)
    resid = np.linalg.norm(np.einsum("nij,nj->ni", cov, vec) - evals[:, :1] * vec, axis=1)
    assert np.all(resid <= 100 * EPS * scale + 1e-300)
    # the eigenvector is as determined as the gap allows: error ~ eps ||A|| / gap, as LAPACK's own
    gap = ref_vals[:, 1] - ref_vals[:, 0]
    sep = gap > 1e-3 * scale
    cos = np.abs(np.einsum("ni,ni->n", vec[sep], ref_vecs[sep, :, 0]))
    assert np.all(1.0 - cos <= (200 * EPS * scale[sep] / gap[sep]) ** 2 + 10 * EPS)


def test_orientation_sums_are_those_of_nearest_k():
    rng = np.random.default_rng(1)
    fluid = rng.uniform([0, 0, 0.001], [1, 1, 0.3], (20000, 3))
    wall = np.c_[rng.uniform(0, 1, (400, 2)), np.zeros(400)]
    box = make_box({"x": [0.0, 1.0]}, 3)
    # first band 0.02 holds fewer than 16 fluid particles of most wall points: they are searched again
    got = estimated._toward_fluid(fluid, wall, 16, 0.2, 0.02, box)
    _, disp, found = nearest_k(fluid, wall, 16, 0.2, box=box)
    assert found.all()
    np.testing.assert_array_equal(got, disp.sum(axis=1))
    got = estimated._toward_fluid(fluid, wall, 16, 0.2, 0.15, box)  # (every one found in the first band)
    np.testing.assert_array_equal(got, disp.sum(axis=1))


def test_facing_candidates_cover_a_crowded_front():
    rng = np.random.default_rng(2)
    s = 0.01
    wall = np.c_[np.arange(20) * s, np.zeros(20)]
    normal = np.tile([0.0, 1.0], (20, 1))
    # a clump of 12 solids in front of particle 5 (more than the k-nearest query returns), one row behind all
    clump = wall[5] + [0.0, 1.05 * s] + rng.uniform(-0.3 * s, 0.3 * s, (12, 2))
    solid = np.concatenate([wall, wall - [0.0, s], clump])
    got = geometry.facing_mask(wall, normal, solid, s)
    disp = solid[None] - wall[:, None]
    dist = np.linalg.norm(disp, axis=-1)
    along = disp[..., 1]
    across = np.abs(disp[..., 0])
    shadow = (dist < 1.6 * s) & (along > 0.5 * s) & (across < 0.75 * s)
    np.testing.assert_array_equal(got, ~shadow.any(axis=1))
    assert not got[5]
    # the clump's centre holds more candidates than the k-nearest query returns: the search by radius ran
    assert np.sum(np.linalg.norm(solid - (wall[5] + [0.0, 1.05 * s]), axis=1) < 0.95 * s) > rows.FACING_CANDIDATES


def test_3d_surface_elements_are_the_squared_mean_of_the_four_nearest():
    rng = np.random.default_rng(3)
    s = 0.01
    g = np.arange(15) * s
    pts = np.c_[np.repeat(g, 15), np.tile(g, 15), np.zeros(225)] + rng.uniform(-0.2 * s, 0.2 * s, (225, 3))
    pts = np.concatenate([pts, [[1.0, 1.0, 1.0]]])  # an isolated point: spacing^2
    box = make_box({"x": [-0.5 * s, 14.5 * s]}, 3)
    tangents = np.tile(np.eye(3)[:2], (len(pts), 1, 1))
    got = geometry.surface_elements(pts, tangents, np.zeros(len(pts), int), s, box=box)
    d = pts[None] - pts[:, None]
    d[..., 0] -= 15 * s * np.round(d[..., 0] / (15 * s))
    dist = np.linalg.norm(d, axis=-1)
    np.fill_diagonal(dist, np.inf)
    near = np.sort(dist, axis=1)[:, :4]
    want = np.array([np.mean(r[r < 3 * s]) ** 2 if np.any(r < 3 * s) else s ** 2 for r in near])
    np.testing.assert_allclose(got, want, rtol=4 * EPS)  # (the same distances; a sum of four in another order)
    assert got[-1] == s ** 2


def test_spherical_cell_areas_are_scipys():
    rng = np.random.default_rng(4)
    for unit in (sphere_points(400), rng.standard_normal((700, 3))):
        unit = unit / np.linalg.norm(unit, axis=1, keepdims=True)
        for pts in (unit, unit[unit[:, 2] > 0.2]):  # the whole sphere and a cap
            want = SphericalVoronoi(pts, radius=1.0, center=np.zeros(3)).calculate_areas()
            got = rows.spherical_cell_areas(pts)
            # sums of solid angles in another order; near-cocircular generators make short Voronoi edges
            # whose triangles both codes measure to ~1e-12 of a cell (measured 1.4e-12 at 5e3 points)
            np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10 * want.max())
            assert abs(got.sum() - 4 * np.pi) <= 1e-12 * 4 * np.pi
    with pytest.raises(ValueError, match="Duplicate"):
        rows.spherical_cell_areas(np.concatenate([unit, unit[:1]]))
    with pytest.raises(ValueError, match="Rank"):
        rows.spherical_cell_areas(np.array([[1.0, 0, 0], [0, 1.0, 0], [-1.0, 0, 0], [0, -1.0, 0]]))


def test_spacing_windows_core_tree_gives_the_windows_nearest_distances():
    rng = np.random.default_rng(5)
    for local in (rng.uniform(-1, 1, (6000, 3)), np.concatenate([rng.uniform(-1, 1, (300, 3)),
                                                                 rng.uniform(-0.05, 0.05, (300, 3))])):
        half = np.ones(3)
        inner = spacing_mod._within(local, 0.5 * half)
        got = spacing_mod._inner_nearest(local, inner, 0.5 * half, 0.7 * half)
        want = cKDTree(local).query(local[inner], k=2)[0][:, 1]
        np.testing.assert_array_equal(got, want)


def test_refine_and_osculating_from_shared_pairs_match_their_own_search():
    # an undeclared sphere's facing row, a/l0 = 8: the shared search's subsets against fresh searches
    a, s = 8.0, 1.0
    e = sphere_points(int(round(2 * np.pi * a ** 2)))
    rng = np.random.default_rng(6)
    pos = a * e + rng.uniform(-0.05, 0.05, e.shape)
    rough = e + rng.uniform(-0.05, 0.05, e.shape)
    wide = pairs_within(pos, pos, 4.8 * s)
    every = np.arange(len(pos))
    fit = {}
    n1, q1 = geometry.refine_normals(pos, rough, 3.5 * s, pairs=pairs_among(wide, every, len(pos), 3.5 * s), fit=fit)
    n2, q2 = geometry.refine_normals(pos, rough, 3.5 * s)
    np.testing.assert_allclose(n1, n2, rtol=0, atol=100 * EPS)
    np.testing.assert_allclose(q1, q2, rtol=1e-10, atol=1e-14)
    body = np.zeros(len(pos), int)
    o1 = geometry.osculating_surfaces(pos, n1, body, 3.5 * s, pairs=pairs_among(wide, every, len(pos), 3.5 * s),
                                      fit=fit)
    o2 = geometry.osculating_surfaces(pos, n1, body, 3.5 * s)
    assert abs(np.median(o1["sphere_curvature"]) * a - 1.0) < 0.02  # (the jitter scatters each point's)
    for key in ("curvature", "largest", "sphere_curvature"):
        np.testing.assert_allclose(o1[key], o2[key], rtol=1e-10, atol=1e-12 / a)
    for key in ("cylindrical", "spherical"):
        np.testing.assert_array_equal(o1[key], o2[key])


def test_shared_pairs_of_two_bodies_are_a_search_of_the_rows_without_the_pairs_across():
    from mpsshear.estimators.scene import _among

    rng = np.random.default_rng(9)
    pts = rng.uniform(0, 1, (1000, 3))
    body = rng.integers(0, 2, 1000)  # two walls whose rows interleave in the particle order
    shared = {}
    for b in (0, 1):
        mine = np.flatnonzero(body == b)
        shared[b] = (mine, pairs_self(pts[mine], 0.15))
    rows_ = np.sort(rng.choice(1000, 600, replace=False))
    kept = {}
    got = _among(shared, rows_, 0.1, kept=kept)
    full = pairs_within(pts[rows_], pts[rows_], 0.1)
    same = body[rows_][full.query] == body[rows_][full.index]
    for a, b in zip(_sorted_pairs(got), _sorted_pairs(full.subset(same))):
        np.testing.assert_array_equal(a, b)
    assert np.all(np.diff(got.query) >= 0)
    assert _among(shared, rows_.copy(), 0.1, kept=kept) is got  # the same rows again: the kept answer
