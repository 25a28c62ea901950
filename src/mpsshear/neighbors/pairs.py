"""Fixed-radius and k-nearest neighbour queries with cKDTree, in periodic boxes, as CSR-like arrays.

A :class:`PairList` is the whole answer of a query: for query point ``i`` its neighbours are
``index[offset[i]:offset[i + 1]]`` (point indices, sorted by query) with displacements
``displacement[offset[i]:offset[i + 1]]`` (point - query, minimum image, [m]) and distances.

Within :func:`reuse_searches` a search of the same points, queries and box as an earlier one, at a
radius within its reach, is that search's subset (a scene's normals, refinement, osculating surfaces
and surface elements ask the wall particles for their neighbours at 3.0-4.8 spacings: one search).
"""

from __future__ import annotations

import contextlib
import contextvars
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.spatial import cKDTree

from mpsshear.neighbors.box import Box, _frame, _tree_coordinates, column_max, column_min, finite_rows, take_rows
from mpsshear.neighbors.cells import CELLS_PER_RADIUS, cell_grid_size, cell_pairs

try:  # the C counting sort behind coo_matrix.tocsr (skips its index checks); the public path otherwise
    from scipy.sparse._sparsetools import coo_tocsr as _coo_tocsr
except ImportError:  # pragma: no cover
    _coo_tocsr = None


@dataclass(frozen=True)
class PairList:
    """Fixed-radius neighbours of ``n_queries`` query points among a point set, CSR-like.

    ``query`` (P,) and ``index`` (P,) int: the query and point of each pair, sorted by query (the
    order of points within one query is unspecified);
    ``offset`` (n_queries + 1,); ``displacement`` (P, d) [m] = point - query (minimum image);
    ``distance`` (P,) [m].
    """

    query: np.ndarray
    index: np.ndarray
    offset: np.ndarray
    displacement: np.ndarray
    distance: np.ndarray

    @property
    def n_queries(self) -> int:
        return len(self.offset) - 1

    def counts(self) -> np.ndarray:
        """Neighbours per query point, (n_queries,) int."""
        return np.diff(self.offset)

    def subset(self, mask: np.ndarray) -> "PairList":
        """The pairs where ``mask`` (P,) bool is True, offsets recomputed."""
        q = self.query[mask]
        offset = np.concatenate([[0], np.cumsum(np.bincount(q, minlength=self.n_queries))])
        return PairList(q, self.index[mask], offset, self.displacement[mask], self.distance[mask])


def _sort_by_query(qi: np.ndarray, pj: np.ndarray, n_queries: int, n_points: int | None = None):
    """``(qi, pj, offset)`` with the pairs grouped by query, stable: a counting sort (the CSR
    conversion of scipy.sparse, O(P); its C routine directly when available, else through coo_matrix).
    ``n_points``: more than the largest point index (default: found from ``pj``)."""
    qi = np.ascontiguousarray(qi, dtype=np.int64)
    pj = np.ascontiguousarray(pj, dtype=np.int64)
    if n_points is None:
        n_points = int(pj.max()) + 1 if len(pj) else 1
    n_points = max(int(n_points), 1)
    if _coo_tocsr is not None:
        offset = np.empty(n_queries + 1, dtype=np.int64)
        sorted_pj = np.empty(len(pj), dtype=np.int64)
        # the data are the column indices themselves: one output array serves as both (the same values)
        _coo_tocsr(n_queries, n_points, len(pj), qi, pj, pj, offset, sorted_pj, sorted_pj)
    else:
        coo = coo_matrix((pj, (qi, pj)), shape=(n_queries, n_points))
        coo.has_canonical_format = True  # no duplicate pairs: keep the order within a row, no re-sorting
        csr = coo.tocsr()
        offset, sorted_pj = csr.indptr, csr.data
    offset = offset.astype(np.intp, copy=False)
    qi = np.repeat(np.arange(n_queries, dtype=np.intp), np.diff(offset))
    return qi, sorted_pj.astype(np.intp, copy=False), offset


def displacements(points: np.ndarray, queries: np.ndarray, index: np.ndarray, query: np.ndarray, *,
                  box: Box | None = None, offset: np.ndarray | None = None):
    """Displacements ``points[index] - queries[query]`` (P, d) [m] (minimum image, Fortran order:
    contiguous columns) and their lengths (P,) [m], column by column: the numbers of
    :func:`pairs_within`, for pairs found otherwise. ``offset`` (n_queries + 1,): the pairs are
    grouped by query as in a :class:`PairList` (the query coordinates are then repeated, not gathered)."""
    dim = points.shape[1]
    disp = np.empty((dim, len(query))).T
    scratch = np.empty(len(query))
    per = np.zeros(dim, bool) if box is None else box.periodic
    counts = None if offset is None else np.diff(offset)
    for c in range(dim):  # a loop over axes
        col = disp[:, c]
        at_query = np.take(queries[:, c], query) if counts is None else np.repeat(queries[:, c], counts)
        np.subtract(np.take(points[:, c], index), at_query, out=col)
        if per[c]:  # minimum image, as minimum_image(): col -= length * round(col / length)
            length = box.length[c]
            np.divide(col, length, out=scratch)
            np.round(scratch, out=scratch)
            scratch *= length
            col -= scratch
    dist = np.multiply(disp[:, 0], disp[:, 0])
    for c in range(1, dim):
        dist += np.multiply(disp[:, c], disp[:, c], out=scratch)
    np.sqrt(dist, out=dist)
    return disp, dist


#: the cell grid searches (:func:`_use_cells`) only where points x queries reach this (small searches: trees)
CELL_MIN_WORK = 1_000_000
#: and only on grids of at most this many cells per point (clustered or far-apart sets: trees)
CELL_GRID_PER_POINT = 8

#: the searches kept by :func:`reuse_searches` (None outside it): a list of :class:`_Kept`, newest last
_KEPT: contextvars.ContextVar = contextvars.ContextVar("mpsshear_kept_searches", default=None)
#: at most this many searches are kept at once (the oldest goes first)
KEPT_SEARCHES = 4


@dataclass(frozen=True)
class _Kept:
    """A search kept for reuse: copies of its points (N, d) and queries (M, d) [m] (the same object
    for a search of a set against itself), its box, the radius [m] within which it holds every pair
    and its answer."""

    points: np.ndarray
    queries: np.ndarray
    box: Box | None
    reach: float
    pairs: PairList


@contextlib.contextmanager
def reuse_searches():
    """Within the block, :func:`pairs_within` keeps its answers (the last :data:`KEPT_SEARCHES`) and
    serves a later search of equal points, queries and box (compared by value) at a radius within a
    kept one's from it: the pairs closer than the radius asked, each pair's numbers to the bit of a
    fresh search's (the same displacements and the same test ``distance < radius``); only the order of
    the pairs within one query may differ. The kept answers are let go at the end of the block."""
    token = _KEPT.set([])
    try:
        yield
    finally:
        _KEPT.reset(token)


def _same_box(a: Box | None, b: Box | None) -> bool:
    if a is None or b is None:
        return a is b
    return np.array_equal(a.lower, b.lower) and np.array_equal(a.length, b.length)


def _served(kept: list, points: np.ndarray, queries: np.ndarray, radius: np.ndarray, r_max: float,
            box: Box | None) -> PairList | None:
    """The answer of a search from a kept one that covers it (see :func:`reuse_searches`), else None."""
    for k in reversed(kept):
        if r_max > k.reach or k.points.shape != points.shape or k.queries.shape != queries.shape:
            continue
        if not (_same_box(k.box, box) and np.array_equal(k.points, points)
                and (k.queries is k.points and queries is points or np.array_equal(k.queries, queries))):
            continue
        p = k.pairs
        keep = np.flatnonzero(p.distance < (np.take(radius, p.query) if radius.ndim else radius))
        qi = np.take(p.query, keep)
        offset = np.concatenate([[0], np.cumsum(np.bincount(qi, minlength=p.n_queries))]).astype(np.intp)
        return PairList(qi, np.take(p.index, keep), offset, take_rows(p.displacement, keep),
                        np.take(p.distance, keep))
    return None


def pairs_within(points: np.ndarray, queries: np.ndarray, radius, *, box: Box | None = None) -> PairList:
    """All (query, point) pairs closer than ``radius`` [m] (a scalar or (n_queries,) per query).

    ``points`` (N, d) and ``queries`` (M, d) [m]. Open boxes with enough work: a cell grid
    (:mod:`mpsshear.neighbors.cells`, :func:`_use_cells`); else one cKDTree per side and a sparse
    distance matrix (C loops), or for a set among itself (``queries is points``) one tree and its
    unordered pairs. With a per-query radius the search uses the largest and the pairs are then
    trimmed. The pair arrays are built column by column (``displacement`` has contiguous columns)
    and grouped by query. Within :func:`reuse_searches`, a search covered by a kept one is its subset.
    """
    self_search = queries is points
    points = np.asarray(points, dtype=float)
    queries = points if self_search else np.asarray(queries, dtype=float)
    dim = points.shape[1] if points.ndim == 2 else queries.shape[1]
    radius = np.asarray(radius, dtype=float)
    r_max = float(radius.max()) if radius.size else 0.0
    if len(points) == 0 or len(queries) == 0 or r_max <= 0:
        empty = np.zeros(0, dtype=np.intp)
        return PairList(empty, empty, np.zeros(len(queries) + 1, dtype=np.intp), np.zeros((0, dim)), np.zeros(0))
    kept = _KEPT.get()
    if kept is not None:
        served = _served(kept, points, queries, radius, r_max, box)
        if served is not None:
            return served
    pairs = _search(points, queries, radius, r_max, box, self_search=self_search)
    if kept is not None:
        copy = points.copy()
        # (a per-query radius: every query's pairs are whole up to the smallest)
        reach = float(radius.min()) if radius.ndim else r_max
        kept.append(_Kept(copy, copy if self_search else queries.copy(), box, reach, pairs))
        del kept[:-KEPT_SEARCHES]
    return pairs


def _search(points: np.ndarray, queries: np.ndarray, radius: np.ndarray, r_max: float, box: Box | None, *,
            self_search: bool = False) -> PairList:
    """:func:`pairs_within` of non-empty point sets at a positive largest radius ``r_max`` [m];
    ``self_search``: ``queries`` is ``points`` (one tree, each unordered pair found once)."""
    grid = None if self_search else _use_cells(points, queries, r_max, box)
    if grid:
        m, lower, ncell = grid
        qi, pj, disp, dist = cell_pairs(points, queries, r_max, lower, ncell, m)
        return _trimmed(qi, pj, disp, dist, radius, len(queries))
    origin, span = _frame(points, queries)
    p_tree, size = _tree_coordinates(points, box, origin, span)
    # sliding-midpoint trees without node shrinking: the same pairs, a 2-3x faster build (measured)
    tp = cKDTree(p_tree, boxsize=size, balanced_tree=False, compact_nodes=False)
    if self_search:
        # the pairs i < j, both ways, and each point with itself: the pairs of the sparse distance matrix
        # of the tree with itself in another order, in about 0.6 of its time (measured, 5k wall points)
        ij = tp.query_pairs(r_max, output_type="ndarray")
        own = np.arange(len(points), dtype=ij.dtype)
        qi, pj, offset = _sort_by_query(np.concatenate([ij[:, 0], ij[:, 1], own]),
                                        np.concatenate([ij[:, 1], ij[:, 0], own]), len(queries), len(points))
        del ij
    else:
        q_tree, _ = _tree_coordinates(queries, box, origin, span)
        tq = cKDTree(q_tree, boxsize=size, balanced_tree=False, compact_nodes=False)
        coo = tq.sparse_distance_matrix(tp, r_max, output_type="ndarray")
        qi, pj, offset = _sort_by_query(coo["i"], coo["j"], len(queries), len(points))
        del coo
    disp, dist = displacements(points, queries, pj, qi, box=box, offset=offset)
    return _trimmed(qi, pj, disp, dist, radius, len(queries), offset)


def _trimmed(qi: np.ndarray, pj: np.ndarray, disp: np.ndarray, dist: np.ndarray, radius: np.ndarray, n_queries: int,
             offset: np.ndarray | None = None) -> PairList:
    """The :class:`PairList` of pairs grouped by query, those closer than ``radius`` (scalar or per query)."""
    keep = dist < (np.take(radius, qi) if radius.ndim else radius)
    if not keep.all():
        qi, pj, disp, dist = qi[keep], pj[keep], take_rows(disp, keep), dist[keep]
        offset = None
    if offset is None:
        offset = np.concatenate([[0], np.cumsum(np.bincount(qi, minlength=n_queries))]).astype(np.intp)
    return PairList(qi, pj, offset, disp, dist)


def _use_cells(points: np.ndarray, queries: np.ndarray, r_max: float, box: Box | None) -> tuple | None:
    """``(cells per radius, lower corner, cells per axis)`` of the cell grid (:mod:`mpsshear.neighbors.cells`)
    that searches, or None for the trees: no periodic axis, finite coordinates, points x queries at least
    :data:`CELL_MIN_WORK`, and the most cells per radius (3, 2, 1) whose grid has at most
    :data:`CELL_GRID_PER_POINT` cells per point (sparse points, a search radius below their spacing: fewer;
    clustered or far-apart sets: trees). Measured on the a/l0 = 20 sphere: the gather's search 0.032 s at 3
    against 0.046 s (trees); the facing-row search (13,635 solids, 0.95 spacing, no pair) 0.0035 s at 1
    against 0.006 s."""
    if box is not None and box.periodic.any():
        return None
    if len(points) * len(queries) < CELL_MIN_WORK:
        return None
    lower, upper = column_min(points), column_max(points)
    if not (np.isfinite(lower).all() and np.isfinite(upper).all()
            and np.isfinite(column_min(queries)).all() and np.isfinite(column_max(queries)).all()):
        return None
    for m in range(CELLS_PER_RADIUS, 0, -1):
        _, ncell = cell_grid_size(points, r_max, m, bounds=(lower, upper))
        if float(np.prod(ncell)) <= CELL_GRID_PER_POINT * len(points) + 1000:
            return m, lower, ncell
    return None


def nearest_distance(points: np.ndarray, *, box: Box | None = None, sample: int = 20000, seed: int = 0) -> float:
    """Median distance [m] from a point to its nearest other point (on a sample of at most ``sample`` points)."""
    points = np.asarray(points, dtype=float)
    points = points[finite_rows(points)]
    if len(points) < 2:
        return float("nan")
    origin, span = _frame(points, points[:0])
    coords, size = _tree_coordinates(points, box, origin, span)
    tree = cKDTree(coords, boxsize=size, balanced_tree=False, compact_nodes=False)  # (the same distances)
    if len(points) > sample:
        pick = np.random.default_rng(seed).choice(len(points), sample, replace=False)
        coords = coords[pick]
    dist, _ = tree.query(coords, k=2)
    return float(np.median(dist[:, 1]))


def nearest_k(points: np.ndarray, queries: np.ndarray, k: int, radius: float, *, box: Box | None = None,
              chunk: int = 200_000):
    """The ``k`` nearest points within ``radius`` [m] of each query: ``(index (M, k), displacement
    (M, k, d) [m], found (M, k) bool)``; rows padded where fewer than ``k`` are in reach (index 0,
    displacement 0, found False). Memory is O(M k): queries go to the tree in chunks of ``chunk``.
    ``points`` (N, d), ``queries`` (M, d) [m]; displacements are point - query, minimum image.
    """
    points = np.asarray(points, dtype=float)
    queries = np.asarray(queries, dtype=float)
    m, dim = len(queries), queries.shape[1]
    index = np.zeros((m, k), dtype=np.intp)
    found = np.zeros((m, k), bool)
    disp = np.zeros((m, k, dim))
    if not len(points) or not m:
        return index, disp, found
    k_eff = min(k, len(points))
    origin, span = _frame(points, queries)
    p_tree, size = _tree_coordinates(points, box, origin, span)
    q_tree, _ = _tree_coordinates(queries, box, origin, span)
    # a sliding-midpoint tree without node shrinking, as pairs_within's: the same k nearest, about 0.4 of the
    # build time (58k near-wall fluid particles: 0.005 s against 0.012 s); only the order among exactly
    # equidistant points may differ
    tree = cKDTree(p_tree, boxsize=size, balanced_tree=False, compact_nodes=False)
    for start in range(0, m, chunk):  # a loop over chunks of queries, not particles
        stop = min(start + chunk, m)
        dist, idx = tree.query(q_tree[start:stop], k=k_eff, distance_upper_bound=radius)
        dist, idx = dist.reshape(stop - start, k_eff), idx.reshape(stop - start, k_eff)
        hit = np.isfinite(dist)
        idx = np.where(hit, idx, 0)
        index[start:stop, :k_eff] = idx
        found[start:stop, :k_eff] = hit
        rows = np.repeat(np.arange(start, stop), k_eff)
        d, _ = displacements(points, queries, idx.ravel(), rows, box=box)
        disp[start:stop, :k_eff] = np.where(hit[:, :, None], d.reshape(stop - start, k_eff, dim), 0.0)
    return index, disp, found
