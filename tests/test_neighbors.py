"""Neighbour search: pairs against brute force, periodic minimum image, the near-wall prefilter."""

import numpy as np
import pytest

from mpsshear.neighbors import make_box, minimum_image, near_mask, nearest_distance, pairs_within


def _brute(points, queries, radius, length=None):
    disp = points[None] - queries[:, None]
    if length is not None:
        disp[..., 0] -= length * np.round(disp[..., 0] / length)
    return np.linalg.norm(disp, axis=-1) < radius


@pytest.mark.parametrize("periodic", [False, True])
def test_pairs_match_brute_force(periodic):
    rng = np.random.default_rng(3)
    points = rng.uniform(0, 1, (1500, 2))
    queries = rng.uniform(0, 1, (200, 2))
    box = make_box({"x": [0.0, 1.0]} if periodic else {}, 2)
    pairs = pairs_within(points, queries, 0.06, box=box)
    truth = _brute(points, queries, 0.06, 1.0 if periodic else None)
    assert len(pairs.index) == truth.sum()
    assert truth[pairs.query, pairs.index].all()
    assert np.all(np.diff(pairs.query) >= 0)
    np.testing.assert_array_equal(pairs.counts(), truth.sum(axis=1))
    # displacements are minimum images and agree with the distances
    np.testing.assert_allclose(np.linalg.norm(pairs.displacement, axis=1), pairs.distance, rtol=1e-12)
    assert np.abs(pairs.displacement).max() < 0.06


def test_per_query_radius_trims_pairs():
    rng = np.random.default_rng(4)
    points = rng.uniform(0, 1, (800, 3))
    queries = rng.uniform(0, 1, (50, 3))
    radius = np.linspace(0.05, 0.15, 50)
    pairs = pairs_within(points, queries, radius)
    truth = np.linalg.norm(points[None] - queries[:, None], axis=-1) < radius[:, None]
    np.testing.assert_array_equal(pairs.counts(), truth.sum(axis=1))


def test_periodic_box_wraps_coordinates_outside_the_box():
    box = make_box({"x": [-1.0, 1.0]}, 2)
    points = np.array([[0.99, 0.0], [5.0 - 0.02, 0.0]])  # the second is 0.98 after wrapping
    pairs = pairs_within(points, np.array([[-0.99, 0.0]]), 0.05, box=box)
    assert sorted(pairs.index.tolist()) == [0, 1]
    np.testing.assert_allclose(np.sort(pairs.distance), [0.02, 0.03], atol=1e-12)
    np.testing.assert_allclose(minimum_image(np.array([[1.9, 0.3]]), box), [[-0.1, 0.3]], atol=1e-12)


def test_near_mask_is_a_superset_and_selective():
    rng = np.random.default_rng(5)
    points = rng.uniform(0, 1, (5000, 2))
    anchors = np.column_stack([np.linspace(0, 1, 40, endpoint=False), np.full(40, 0.02)])
    box = make_box({"x": [0.0, 1.0]}, 2)
    mask = near_mask(points, anchors, 0.1, box=box)
    truth = _brute(points, anchors, 0.1, 1.0).any(axis=0)
    assert not (truth & ~mask).any()  # no near point is dropped
    assert mask.sum() < 0.4 * len(points)  # and most far points are


def test_nearest_distance_of_a_lattice():
    g = np.stack(np.meshgrid(np.arange(30), np.arange(20)), -1).reshape(-1, 2) * 0.01
    assert nearest_distance(g) == pytest.approx(0.01, rel=1e-12)


def test_near_mask_with_points_outside_the_periodic_box():
    rng = np.random.default_rng(6)
    points = rng.uniform(0, 1, (3000, 2))
    anchors = np.array([[0.01, 0.5], [0.99, 0.2]])
    box = make_box({"x": [0.0, 1.0]}, 2)
    inside = near_mask(points, anchors, 0.05, box=box)
    shifted = near_mask(points + [3.0, 0.0], anchors - [2.0, 0.0], 0.05, box=box)
    np.testing.assert_array_equal(inside, shifted)
    truth = _brute(points, anchors, 0.05, 1.0).any(axis=0)
    assert not (truth & ~inside).any() and inside.sum() < 0.1 * len(points)


def test_pair_grouping_without_the_c_routine_is_the_same(monkeypatch):
    import mpsshear.neighbors.pairs as nb  # where pairs_within reads it

    rng = np.random.default_rng(7)
    points = rng.uniform(0, 1, (2000, 2))
    queries = rng.uniform(0, 1, (300, 2))
    box = make_box({"x": [0.0, 1.0]}, 2)
    fast = pairs_within(points, queries, 0.05, box=box)
    monkeypatch.setattr(nb, "_coo_tocsr", None)
    slow = pairs_within(points, queries, 0.05, box=box)
    for name in ("query", "index", "offset", "displacement", "distance"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name))
    assert np.all(np.diff(fast.query) >= 0) and fast.offset[-1] == len(fast.index) > 0


def test_facing_rows_and_elements_match_a_direct_search():
    """facing_mask searches a shifted, smaller ball; surface_elements a smaller radius first: both
    must decide exactly as the direct 1.6-spacing (3-spacing) searches do, on jittered rows."""
    from mpsshear import geometry

    rng = np.random.default_rng(8)
    l0 = 0.01
    x = np.arange(200) * l0
    rows = [np.column_stack([x + 0.3 * l0 * rng.uniform(-1, 1, 200), np.full(200, -k * l0)
                             + 0.3 * l0 * rng.uniform(-1, 1, 200)]) for k in range(3)]
    solid = np.concatenate(rows)
    walls = rows[0][::3][:50]  # a sparser row: some points miss a neighbour within 1.6 spacings
    normal = np.tile([0.0, 1.0], (len(walls), 1))
    box = make_box({"x": [0.0, 2.0]}, 2)
    pairs = pairs_within(solid, solid, 1.6 * l0, box=box)
    along = pairs.displacement @ np.array([0.0, 1.0])
    across = np.sqrt(np.maximum(pairs.distance**2 - along**2, 0.0))
    shadow = (along > 0.5 * l0) & (across < 0.75 * l0)
    direct = np.bincount(pairs.query[shadow], minlength=len(solid)) == 0
    got = geometry.facing_mask(solid, np.tile([0.0, 1.0], (len(solid), 1)), solid, l0, box=box)
    np.testing.assert_array_equal(got, direct)
    assert 0 < got.sum() < len(solid)
    tangents = geometry.tangent_basis(normal)
    elem = geometry.surface_elements(walls, tangents, np.zeros(len(walls), int), l0, box=box)
    p = pairs_within(walls, walls, 3.0 * l0, box=box)
    keep = p.index != p.query
    s = p.displacement[:, 0]
    plus = np.full(len(walls), np.inf)
    minus = np.full(len(walls), np.inf)
    np.minimum.at(plus, p.query[keep & (s > 0)], p.distance[keep & (s > 0)])
    np.minimum.at(minus, p.query[keep & (s < 0)], p.distance[keep & (s < 0)])
    both = np.isfinite(plus) & np.isfinite(minus)
    one = np.where(np.isfinite(plus), plus, minus)
    want = np.where(both, 0.5 * (plus + minus), np.where(np.isfinite(one), one, l0))
    np.testing.assert_array_equal(elem, want)
    assert np.ptp(elem) > 0.2 * l0  # the layout is irregular enough to exercise both stages


@pytest.mark.parametrize("periodic", [False, True])
def test_near_mask_refined_is_a_tighter_superset(periodic):
    rng = np.random.default_rng(9)
    points = rng.uniform(0, 1, (6000, 2))
    anchors = rng.uniform(0, 1, (6, 2))
    box = make_box({"x": [0.0, 1.0]} if periodic else {}, 2)
    truth = _brute(points, anchors, 0.08, 1.0 if periodic else None).any(axis=0)
    coarse = near_mask(points, anchors, 0.08, box=box)
    fine = near_mask(points, anchors, 0.08, box=box, refine=2)
    assert not (truth & ~fine).any()  # no near point is dropped
    assert not (fine & ~coarse).any() and fine.sum() < 0.8 * coarse.sum()  # and fewer far ones kept
