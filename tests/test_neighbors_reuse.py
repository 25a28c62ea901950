"""reuse_searches: a search covered by a kept one is its subset, each pair's numbers to the bit of a fresh search."""

import numpy as np
import pytest

from mpsshear.neighbors import make_box, pairs_within, reuse_searches
from mpsshear.neighbors import pairs as pairs_module


def _by_pair(pl):
    """The pairs of a PairList as a dict (query, index) -> (displacement row, distance)."""
    return {(int(q), int(i)): (tuple(d), float(r))
            for q, i, d, r in zip(pl.query, pl.index, np.asarray(pl.displacement), pl.distance)}


def _assert_same(served, fresh):
    assert np.all(np.diff(served.query) >= 0)
    np.testing.assert_array_equal(served.offset, fresh.offset)
    assert _by_pair(served) == _by_pair(fresh)  # the same pairs, displacements and distances to the bit


@pytest.mark.parametrize("periodic", [False, True])
def test_a_smaller_search_of_the_same_points_is_served_from_the_kept_one(periodic, monkeypatch):
    rng = np.random.default_rng(7)
    pts = rng.uniform(0, 1, (900, 3))
    box = make_box({"x": [0.0, 1.0]} if periodic else {}, 3)
    fresh = {r: pairs_within(pts, pts, r, box=box) for r in (0.12, 0.08)}
    per_query = rng.uniform(0.05, 0.1, len(pts))
    fresh_pq = pairs_within(pts, pts, per_query, box=box)
    searched = []
    real = pairs_module._search
    monkeypatch.setattr(pairs_module, "_search", lambda *a, **k: searched.append(a[3]) or real(*a, **k))
    with reuse_searches():
        wide = pairs_within(pts, pts, 0.12, box=box)
        narrow = pairs_within(pts, pts.copy(), 0.08, box=box)  # equal values, another array: served
        pq = pairs_within(pts, pts, per_query, box=box)
        again = pairs_within(pts, pts, 0.12, box=box)
    assert searched == [0.12]
    _assert_same(wide, fresh[0.12])
    _assert_same(narrow, fresh[0.08])
    _assert_same(pq, fresh_pq)
    _assert_same(again, fresh[0.12])
    assert again.displacement is not wide.displacement  # a served answer is the caller's own copy


def test_other_points_a_wider_radius_or_another_box_search_afresh(monkeypatch):
    rng = np.random.default_rng(8)
    pts = rng.uniform(0, 1, (400, 2))
    moved = pts.copy()
    moved[5, 0] += 1e-12  # one coordinate differs: not the same search
    searched = []
    real = pairs_module._search
    monkeypatch.setattr(pairs_module, "_search", lambda *a, **k: searched.append(a[3]) or real(*a, **k))
    with reuse_searches():
        pairs_within(pts, pts, 0.1)
        pairs_within(moved, moved, 0.05)
        pairs_within(pts, pts, 0.15)
        pairs_within(pts, pts, 0.1, box=make_box({"y": [0.0, 1.0]}, 2))
        pairs_within(pts, pts[:100], 0.05)
    pairs_within(pts, pts, 0.05)  # outside the block: nothing kept
    assert searched == [0.1, 0.05, 0.15, 0.1, 0.05, 0.05]
    assert pairs_module._KEPT.get() is None


def test_a_per_query_search_serves_only_within_its_smallest_radius(monkeypatch):
    rng = np.random.default_rng(9)
    pts = rng.uniform(0, 1, (500, 3))
    radius = np.linspace(0.06, 0.12, len(pts))
    searched = []
    real = pairs_module._search
    monkeypatch.setattr(pairs_module, "_search", lambda *a, **k: searched.append(a[3]) or real(*a, **k))
    with reuse_searches():
        pairs_within(pts, pts, radius)
        served = pairs_within(pts, pts, 0.06)
        pairs_within(pts, pts, 0.07)
    assert searched == [0.12, 0.07]
    _assert_same(served, pairs_within(pts, pts, 0.06))


@pytest.mark.parametrize("periodic", [False, True])
def test_a_search_of_a_set_among_itself_is_the_two_set_search(periodic):
    """One tree and each unordered pair once (query_pairs), both ways and each point with itself: the
    same pairs, displacements and distances as the search of two equal sets (a copy as the queries)."""
    rng = np.random.default_rng(10)
    pts = rng.uniform(0, 1, (700, 3))
    pts[7] = pts[3]  # a duplicate point: a pair at distance 0 both ways
    box = make_box({"x": [0.0, 1.0], "z": [0.0, 1.0]} if periodic else {}, 3)
    for radius in (0.1, rng.uniform(0.05, 0.12, len(pts))):
        _assert_same(pairs_within(pts, pts, radius, box=box), pairs_within(pts, pts.copy(), radius, box=box))
    got = pairs_within(pts, pts, 0.1, box=box)
    assert {(3, 7), (7, 3), (3, 3)} <= set(zip(got.query.tolist(), got.index.tolist()))
