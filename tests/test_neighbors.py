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
