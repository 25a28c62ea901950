"""The cell-grid search (neighbors/cells.py) against the trees and brute force: the same pairs, displacements
and distances to the bit, grouped by query, on scattered sets, lattices with points on cell faces, queries
outside the points' extent, per-query radii and 2D/3D; the trees where a grid would not pay."""

import numpy as np
import pytest

from mpsshear.neighbors import make_box, pairs_within
from mpsshear.neighbors import cells as cells_module
from mpsshear.neighbors import pairs as pairs_module


def _tree(monkeypatch, *args, **kwargs):
    with monkeypatch.context() as m:
        m.setattr(pairs_module, "_use_cells", lambda *a: None)
        return pairs_within(*args, **kwargs)


def _as_dict(pl):
    return {(int(q), int(i)): (tuple(d), float(r))
            for q, i, d, r in zip(pl.query, pl.index, np.asarray(pl.displacement), pl.distance)}


def _layouts():
    rng = np.random.default_rng(11)
    scattered = rng.uniform(-1, 2, (6000, 3)), rng.uniform(-1.3, 2.3, (400, 3)), 0.3
    h = 0.05  # a lattice whose planes fall on cell faces (radius 3 h: cells of side h)
    g = np.arange(0, 1 + 1e-12, h)
    lattice = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    lat_q = lattice[rng.choice(len(lattice), 300, replace=False)] + rng.choice([0.0, h / 2], (300, 3))
    flat2d = rng.uniform(0, 1, (5000, 2)), rng.uniform(-0.1, 1.1, (500, 2)), 0.04
    per_query = rng.uniform(0, 1, (4000, 3)), rng.uniform(0, 1, (300, 3)), rng.uniform(0.05, 0.15, 300)
    return {"scattered": scattered, "lattice": (lattice, lat_q, 3 * h), "2d": flat2d, "per_query": per_query}


@pytest.mark.parametrize("m", [1, 2, 3])
@pytest.mark.parametrize("name", ["scattered", "lattice", "2d", "per_query"])
def test_cells_give_the_trees_pairs_to_the_bit(name, m, monkeypatch):
    points, queries, radius = _layouts()[name]
    assert pairs_module._use_cells(points, queries, float(np.max(radius)), None)[0] == 3
    with monkeypatch.context() as mp:
        mp.setattr(pairs_module, "_use_cells", lambda p, q, r, b, m=m: (m, *cells_module.cell_grid_size(p, r, m)))
        cells = pairs_within(points, queries, radius)
    tree = _tree(monkeypatch, points, queries, radius)
    assert np.all(np.diff(cells.query) >= 0)
    np.testing.assert_array_equal(cells.offset, tree.offset)
    assert cells.displacement.strides[0] == 8  # contiguous columns
    assert _as_dict(cells) == _as_dict(tree)
    # and brute force: exactly the pairs closer than the radius
    r = np.broadcast_to(np.asarray(radius, float), (len(queries),))
    truth = np.linalg.norm(points[None] - queries[:, None], axis=-1) < r[:, None]
    np.testing.assert_array_equal(cells.counts(), truth.sum(axis=1))
    assert truth[cells.query, cells.index].all()


def test_trees_where_a_grid_would_not_pay():
    rng = np.random.default_rng(12)
    pts = rng.uniform(0, 1, (3000, 3))
    q = rng.uniform(0, 1, (500, 3))
    assert pairs_module._use_cells(pts, q, 0.15, None)[0] == 3
    assert pairs_module._use_cells(pts, q, 0.05, None)[0] == 1  # sparse at this radius: the coarsest grid
    assert not pairs_module._use_cells(pts, q, 0.02, None)  # sparser: the trees
    assert not pairs_module._use_cells(pts, q, 0.15, make_box({"x": [0.0, 1.0]}, 3))  # periodic: trees
    assert not pairs_module._use_cells(pts[:100], q[:100], 0.15, None)  # small: trees
    far = np.concatenate([pts, pts[:10] + 1e4])  # two clusters far apart: a grid of 1e15 cells
    assert not pairs_module._use_cells(far, q, 0.15, None)
    bad = q.copy()
    bad[3, 1] = np.inf
    assert not pairs_module._use_cells(pts, bad, 0.15, None)


@pytest.mark.parametrize("per_block", [7, 300, 10**9])
def test_blocks_of_any_size_and_queries_out_of_reach(per_block, monkeypatch):
    """Blocks smaller than one query's candidates, a few queries, one block: the same pairs; queries far from
    every point (off the grid) and a radius with no pair give none."""
    from mpsshear.neighbors import cells

    rng = np.random.default_rng(13)
    pts = rng.uniform(0, 1, (3000, 3))
    queries = np.concatenate([rng.uniform(0, 1, (400, 3)), rng.uniform(5, 6, (20, 3))])
    monkeypatch.setattr(cells, "CANDIDATES_PER_BLOCK", per_block)
    monkeypatch.setattr(cells, "ROWS_PER_BLOCK", per_block)
    got = pairs_within(pts, queries, 0.15)
    assert _as_dict(got) == _as_dict(_tree(monkeypatch, pts, queries, 0.15))
    assert got.counts()[400:].sum() == 0
    lower, ncell = cells.cell_grid_size(pts, 0.15, 3)
    q, i, d, r = cells.cell_pairs(pts, queries[400:], 0.15, lower, ncell, 3)
    assert len(q) == len(i) == len(r) == d.shape[0] == 0 and d.shape[1] == 3
