"""Fixed-radius and k-nearest neighbour queries with cKDTree, in periodic boxes, as CSR-like arrays.

A :class:`PairList` is the whole answer of a query: for query point ``i`` its neighbours are
``index[offset[i]:offset[i + 1]]`` (point indices, sorted by query) with displacements
``displacement[offset[i]:offset[i + 1]]`` (point - query, minimum image, [m]) and distances.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.spatial import cKDTree

from mpsshear.neighbors.box import Box, _frame, _tree_coordinates, finite_rows, take_rows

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


def pairs_within(points: np.ndarray, queries: np.ndarray, radius, *, box: Box | None = None) -> PairList:
    """All (query, point) pairs closer than ``radius`` [m] (a scalar or (n_queries,) per query).

    ``points`` (N, d) and ``queries`` (M, d) [m]. One cKDTree per side and a sparse distance matrix
    (C loops); with a per-query radius the search uses the largest and the pairs are then trimmed.
    The pair arrays are built column by column (``displacement`` has contiguous columns) and grouped
    by query with a counting sort. (A set among itself: :func:`pairs_self`.)
    """
    points = np.asarray(points, dtype=float)
    queries = np.asarray(queries, dtype=float)
    dim = points.shape[1] if points.ndim == 2 else queries.shape[1]
    radius = np.asarray(radius, dtype=float)
    r_max = float(radius.max()) if radius.size else 0.0
    if len(points) == 0 or len(queries) == 0 or r_max <= 0:
        empty = np.zeros(0, dtype=np.intp)
        return PairList(empty, empty, np.zeros(len(queries) + 1, dtype=np.intp), np.zeros((0, dim)), np.zeros(0))
    origin, span = _frame(points, queries)
    p_tree, size = _tree_coordinates(points, box, origin, span)
    q_tree, _ = _tree_coordinates(queries, box, origin, span)
    # sliding-midpoint trees without node shrinking: the same pairs, a 2-3x faster build (measured)
    tp = cKDTree(p_tree, boxsize=size, balanced_tree=False, compact_nodes=False)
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


def pairs_self(points: np.ndarray, radius: float, *, box: Box | None = None) -> PairList:
    """The pairs of ``pairs_within(points, points, radius)`` (each point with itself too), from one tree and
    each pair found once (``query_pairs``, then both orders: half a two-tree search's time at 5e3 wall points
    and 3.6e5 pairs). ``points`` (N, d) [m]; the same pairs, displacements and distances, in another order
    within each query."""
    points = np.asarray(points, dtype=float)
    n, dim = points.shape
    if n == 0 or not radius > 0:
        empty = np.zeros(0, dtype=np.intp)
        return PairList(empty, empty, np.zeros(n + 1, dtype=np.intp), np.zeros((0, dim)), np.zeros(0))
    origin, span = _frame(points, points[:0])
    coords, size = _tree_coordinates(points, box, origin, span)
    found = cKDTree(coords, boxsize=size, balanced_tree=False, compact_nodes=False).query_pairs(
        float(radius), output_type="ndarray")
    own = np.arange(n)
    qi, pj, offset = _sort_by_query(np.concatenate([found[:, 0], found[:, 1], own]),
                                    np.concatenate([found[:, 1], found[:, 0], own]), n, n)
    disp, dist = displacements(points, points, pj, qi, box=box, offset=offset)
    return _trimmed(qi, pj, disp, dist, np.asarray(radius, dtype=float), n, offset)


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
