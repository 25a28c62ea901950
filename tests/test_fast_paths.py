"""The faster paths of the neighbour search and the batched fit give the numbers of the plain ones."""

import numpy as np
import pytest

from mpsshear.estimators.lsq import _GroupSums
from mpsshear.neighbors import _anchor_keys, _dilated_grid, displacements, make_box, pairs_within


@pytest.mark.parametrize("periodic", [(False, False), (True, False), (True, True)])
@pytest.mark.parametrize("refine", [1, 2, 3])
def test_dilated_grid_marks_the_cells_of_the_anchor_keys(periodic, refine):
    rng = np.random.default_rng(refine)
    size = np.array([7, 5], dtype=np.int64) if periodic[1] else np.array([7, 5 + 2 * refine], dtype=np.int64)
    # open axes keep `refine` spare cells on each side, as near_mask builds them
    ac = [rng.integers(0, size[k], 12) if periodic[k] else rng.integers(refine, size[k] - refine, 12)
          for k in range(2)]
    strides = np.cumprod(np.concatenate([[1], size[:-1]]))
    per = np.array(periodic)
    occupied = np.zeros(int(np.prod(size)), dtype=bool)
    occupied[_anchor_keys(ac, size, strides, per, refine)] = True
    grid = _dilated_grid(ac, size, strides, per, refine)
    assert grid.sum() > 12  # dilated
    np.testing.assert_array_equal(grid, occupied)


def test_displacements_of_grouped_pairs_repeat_the_same_numbers():
    rng = np.random.default_rng(0)
    points, queries = rng.random((400, 2)), rng.random((50, 2))
    box = make_box({"x": [0.0, 1.0]}, 2)
    pairs = pairs_within(points, queries, 0.2, box=box)
    plain = displacements(points, queries, pairs.index, pairs.query, box=box)
    grouped = displacements(points, queries, pairs.index, pairs.query, box=box, offset=pairs.offset)
    for a, b in zip(plain, grouped):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(grouped[0], pairs.displacement)


@pytest.mark.parametrize("order", ["sorted", "shuffled"])
def test_group_sums_add_as_bincount_bit_for_bit(order):
    rng = np.random.default_rng(1)
    group = np.repeat(np.arange(40), rng.integers(0, 9, 40))
    if order == "shuffled":
        group = rng.permutation(group)
    values = rng.standard_normal(len(group)) * 10.0 ** rng.integers(-200, 200, len(group))
    values[:3] = [-0.0, np.inf, 1e300]
    sums = _GroupSums(group, 40).of(values)
    plain = np.bincount(group, values, 40)
    np.testing.assert_array_equal(sums, plain)
    np.testing.assert_array_equal(np.signbit(sums), np.signbit(plain))
