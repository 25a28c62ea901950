"""The one neighbour search: fixed-radius pairs with cKDTree, in periodic boxes, as CSR-like arrays.

External data holds no ghost copies, so periodicity lives here: coordinates on periodic axes are
wrapped into ``[0, L)`` for cKDTree's ``boxsize``, non-periodic axes get a box far larger than the
data, and every displacement returned is the minimum image.

A :class:`PairList` is the whole answer of a query: for query point ``i`` its neighbours are
``index[offset[i]:offset[i + 1]]`` (point indices, sorted by query) with displacements
``displacement[offset[i]:offset[i + 1]]`` (point - query, minimum image, [m]) and distances.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.spatial import cKDTree

from mpsshear.datamodel import FLUID, case_of
from mpsshear.errors import EstimatorError

try:  # the C counting sort behind coo_matrix.tocsr (skips its index checks); the public path otherwise
    from scipy.sparse._sparsetools import coo_tocsr as _coo_tocsr
except ImportError:  # pragma: no cover
    _coo_tocsr = None

__all__ = ["PairList", "Box", "make_box", "pairs_within", "near_mask", "nearest_distance", "minimum_image",
           "finite_rows", "column_min", "column_max", "take_rows",
           "displacements", "fluid_spacing", "nearest_k", "check_spacing", "spacing_mismatch", "SPACING_RATIO"]

#: the band of fluid_spacing / declared spacing accepted by :func:`check_spacing`: measured 1.000 on the
#: reference solver (t = 0 and t = 2 s), PySPH and JAX-SPH, 1.006-1.023 on SPlisHSPlasH (t = 1-2 s), 0.64-1.0
#: on the synthetic layouts (jitter up to 0.49 spacings: 0.64; relaxed 0.95); a spacing declared as half
#: the real one (SPH codes' particle radius) gives 2, twice the real one 0.5
SPACING_RATIO = (0.6, 1.5)
#: below this many fluid particles :func:`check_spacing` does not judge (a median over a few hand-placed
#: particles, as in the tests' sparse scenes, says little about the spacing)
SPACING_MIN_FLUID = 100
#: above 4 times this many fluid particles :func:`check_spacing` measures in windows holding about this many
SPACING_SAMPLE = 20_000


def finite_rows(a: np.ndarray) -> np.ndarray:
    """(N,) bool: rows of an (N, d) array with every entry finite (column by column: reductions
    along the short axis of a C-ordered (N, d) array are several times slower)."""
    a = np.asarray(a)
    out = np.isfinite(a[:, 0])
    for k in range(1, a.shape[1]):
        out &= np.isfinite(a[:, k])
    return out


def column_min(a: np.ndarray) -> np.ndarray:
    """(d,) minimum of each column of an (N, d) array (see :func:`finite_rows`)."""
    return np.array([a[:, k].min() for k in range(a.shape[1])])


def column_max(a: np.ndarray) -> np.ndarray:
    """(d,) maximum of each column of an (N, d) array."""
    return np.array([a[:, k].max() for k in range(a.shape[1])])


@dataclass(frozen=True)
class Box:
    """A periodic box: ``lower`` (d,) [m] and ``length`` (d,) [m], ``length`` = inf on open axes."""

    lower: np.ndarray
    length: np.ndarray

    @property
    def periodic(self) -> np.ndarray:
        return np.isfinite(self.length)


def make_box(periodic: dict | None, dimension: int) -> Box:
    """A :class:`Box` from a case's ``periodic`` entry, e.g. ``{"x": [0.0, 0.5]}``."""
    lower = np.zeros(dimension)
    length = np.full(dimension, np.inf)
    for name, bounds in (periodic or {}).items():
        k = "xyz".index(name)
        if k < dimension:
            lower[k], length[k] = float(bounds[0]), float(bounds[1]) - float(bounds[0])
    return Box(lower, length)


def minimum_image(disp: np.ndarray, box: Box | None) -> np.ndarray:
    """Displacements (..., d) [m] wrapped to the nearest periodic image."""
    if box is None or not box.periodic.any():
        return disp
    per = box.periodic
    out = np.array(disp, dtype=float, copy=True)
    length = box.length[per]
    out[..., per] -= length * np.round(out[..., per] / length)
    return out


def _tree_coordinates(points: np.ndarray, box: Box | None, origin: np.ndarray, span: np.ndarray):
    """Coordinates in [0, boxsize) and the boxsize for cKDTree (None without periodic axes)."""
    if box is None or not box.periodic.any():
        return points, None
    per = box.periodic
    size = np.where(per, box.length, 3.0 * span + 1.0)
    points = np.asarray(points, dtype=float)
    shifted = np.empty(points.shape)
    scratch = np.empty(len(points))
    for k in range(points.shape[1]):  # a loop over axes: column by column, no (N, d) temporaries
        col = shifted[:, k]
        if per[k]:
            np.subtract(points[:, k], box.lower[k], out=scratch)
            np.mod(scratch, box.length[k], out=scratch)
        else:
            np.subtract(points[:, k], origin[k], out=scratch)
            scratch += span[k]
        col[:] = scratch
        # mod can return L itself by rounding; cKDTree requires [0, L)
        over = col >= size[k]
        if over.any():
            col[over] = 0.0
    return shifted, size


def _frame(points: np.ndarray, queries: np.ndarray):
    if not len(points) and not len(queries):
        return np.zeros(points.shape[1]), np.ones(points.shape[1]) + 1e-9
    parts = [a for a in (points, queries) if len(a)]
    origin = np.min([column_min(a) for a in parts], axis=0)
    span = np.max([column_max(a) for a in parts], axis=0) - origin
    return origin, span + 1e-9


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


def take_rows(a: np.ndarray, index: np.ndarray) -> np.ndarray:
    """Rows ``a[index]`` (n, d) of an (N, d) array (``index`` int, or a bool mask of length N), in
    the memory order of ``a``: ``np.take`` along axis 0 for C order, column by column for Fortran
    order (fancy row indexing ``a[index]`` of short rows is an order of magnitude slower)."""
    a = np.asarray(a)
    index = np.asarray(index)
    if index.dtype == bool:
        index = np.flatnonzero(index)
    if a.ndim != 2 or not a.flags.f_contiguous or a.flags.c_contiguous:
        return np.take(a, index, axis=0)
    out = np.empty((a.shape[1], len(index)), dtype=a.dtype)
    for c in range(a.shape[1]):  # a loop over axes
        out[c] = a[:, c][index]
    return out.T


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
    The pair arrays are built column by column (``displacement`` is Fortran-ordered: contiguous
    columns) and grouped by query with a counting sort.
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
    keep = dist < (np.take(radius, qi) if radius.ndim else radius)
    if not keep.all():
        qi, pj, disp, dist = qi[keep], pj[keep], take_rows(disp, keep), dist[keep]
        offset = np.concatenate([[0], np.cumsum(np.bincount(qi, minlength=len(queries)))]).astype(np.intp)
    return PairList(qi, pj, offset, disp, dist)


def near_mask(points: np.ndarray, anchors: np.ndarray, radius: float, *, box: Box | None = None,
              refine: int = 1) -> np.ndarray:
    """(N,) bool: which ``points`` may lie within ``radius`` [m] of some anchor (a cheap superset).

    Bins the anchors into cells of size ``radius / refine`` and keeps the points whose cell is
    within ``refine`` cells (on every axis) of an anchor's: no tree over all points. The superset
    reaches at most ``radius (1 + 1 / refine)`` per axis; ``refine=2`` keeps fewer far points at
    (5/3)^d times the anchor keys. Used to send only the fluid near walls into the neighbour search.
    """
    points = np.asarray(points, dtype=float)
    anchors = np.asarray(anchors, dtype=float)
    if len(points) == 0 or len(anchors) == 0:
        return np.zeros(len(points), dtype=bool)
    dim = points.shape[1]
    periodic = np.zeros(dim, bool) if box is None else box.periodic
    pmin, pmax = column_min(points), column_max(points)
    origin = np.minimum(pmin, column_min(anchors))
    refine = max(int(refine), 1)
    # finer cells get a relative margin of 1e-9, so that rounding never narrows the reach below radius
    cell = np.full(dim, float(radius) if refine == 1 else float(radius) * (1.0 + 1e-9) / refine)
    ncell = np.zeros(dim, dtype=np.int64)
    if periodic.any():
        length = box.length[periodic]
        origin[periodic] = box.lower[periodic]
        counts = np.maximum(np.floor(length / cell[periodic]), 1).astype(np.int64)
        cell[periodic] = length / counts  # whole cells per period, each at least `radius / refine` wide
        ncell[periodic] = counts

    # the anchors' cells, one axis at a time (dilated by `refine` cells below)
    ac = []
    for k in range(dim):  # a loop over axes
        c = np.floor((anchors[:, k] - origin[k]) / cell[k]).astype(np.int64)
        ac.append(np.mod(c, max(ncell[k], 1)) if periodic[k] else c + refine)  # + refine: open axes stay >= 0
    size = np.array([ncell[k] if periodic[k] else max(int(np.floor((pmax[k] - origin[k]) / cell[k])) + refine,
                                                      int(ac[k].max())) + 1 + refine for k in range(dim)],
                    dtype=np.int64)
    strides = np.cumprod(np.concatenate([[1], size[:-1]]))
    total = int(np.prod(size.astype(float)))
    n_keys = len(anchors) * (2 * refine + 1) ** dim
    pkey = _point_keys(points, origin, cell, ncell, periodic, strides, refine, box, pmin, pmax)
    if total <= 4 * n_keys:  # a grid no larger than the anchors' keys: dilate the anchors' cells in it
        return _dilated_grid(ac, size, strides, periodic, refine)[pkey]
    keys = _anchor_keys(ac, size, strides, periodic, refine)
    if total <= 50_000_000:  # a dense occupancy grid: O(N) lookups, no sorting
        occupied = np.zeros(total, dtype=bool)
        occupied[keys] = True
        return occupied[pkey]
    return np.isin(pkey, np.unique(keys))


def _point_keys(points, origin, cell, ncell, periodic, strides, refine, box, pmin, pmax) -> np.ndarray:
    """Flat cell keys (N,) int64 of the points of :func:`near_mask`, one axis at a time in two (N,)
    buffers (the hot part: N points, no (N, d) temporaries)."""
    n, dim = points.shape
    pkey = np.zeros(n, dtype=np.int64)
    scaled = np.empty(n)
    ck = np.empty(n, dtype=np.int64)
    for k in range(dim):  # a loop over axes
        np.subtract(points[:, k], origin[k], out=scaled)
        np.multiply(scaled, 1.0 / cell[k], out=scaled)
        np.copyto(ck, scaled, casting="unsafe")  # truncation, as astype: coordinates >= origin here
        if periodic[k]:
            if pmin[k] < origin[k] or pmax[k] >= origin[k] + box.length[k]:
                ck[:] = np.mod(np.floor((points[:, k] - origin[k]) / cell[k]).astype(np.int64), ncell[k])
            else:
                np.minimum(ck, ncell[k] - 1, out=ck)
        else:
            ck += refine
        if strides[k] != 1:
            ck *= strides[k]
        pkey += ck
    return pkey


def _anchor_keys(ac: list, size: np.ndarray, strides: np.ndarray, periodic: np.ndarray, refine: int) -> np.ndarray:
    """Flat keys (M (2 refine + 1)^d,) of the anchors' cells ``ac`` (d arrays (M,)) dilated by ``refine``
    cells on every side (wrapped on periodic axes)."""
    dim = len(ac)
    steps = list(range(-refine, refine + 1))
    offsets = np.stack(np.meshgrid(*[steps] * dim, indexing="ij"), -1).reshape(-1, dim)
    keys = np.zeros((len(ac[0]), len(offsets)), dtype=np.int64)
    for k in range(dim):
        dk = ac[k][:, None] + offsets[None, :, k]
        if periodic[k]:
            dk = np.mod(dk, max(size[k], 1))
        keys += dk * strides[k]
    return keys.ravel()


def _dilated_grid(ac: list, size: np.ndarray, strides: np.ndarray, periodic: np.ndarray, refine: int) -> np.ndarray:
    """The occupancy (prod(size),) bool of the same cells as :func:`_anchor_keys`: the anchors' cells
    marked in a dense grid, then dilated by ``refine`` cells along one axis after the other (a box is
    separable; wrapped on periodic axes, while open axes have ``refine`` spare cells on each side)."""
    dim = len(ac)
    seeds = np.zeros(len(ac[0]), dtype=np.int64)
    for k in range(dim):
        seeds += ac[k] * strides[k]
    grid = np.zeros(int(np.prod(size.astype(float))), dtype=bool)
    grid[seeds] = True
    grid = grid.reshape(tuple(int(n) for n in size[::-1]))  # flat key = sum_k i_k strides[k]: axis 0 last
    for k in range(dim):
        axis = dim - 1 - k
        source = grid.copy()
        for step in range(1, refine + 1):
            if periodic[k]:
                grid |= np.roll(source, step, axis=axis)
                grid |= np.roll(source, -step, axis=axis)
            else:
                head = [slice(None)] * dim
                tail = [slice(None)] * dim
                head[axis], tail[axis] = slice(step, None), slice(None, -step)
                grid[tuple(head)] |= source[tuple(tail)]
                grid[tuple(tail)] |= source[tuple(head)]
    return grid.ravel()


def nearest_distance(points: np.ndarray, *, box: Box | None = None, sample: int = 20000, seed: int = 0) -> float:
    """Median distance [m] from a point to its nearest other point (on a sample of at most ``sample`` points)."""
    points = np.asarray(points, dtype=float)
    points = points[finite_rows(points)]
    if len(points) < 2:
        return float("nan")
    origin, span = _frame(points, points[:0])
    coords, size = _tree_coordinates(points, box, origin, span)
    tree = cKDTree(coords, boxsize=size)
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
    tree = cKDTree(p_tree, boxsize=size)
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


def fluid_spacing(data, box: Box | None = None) -> float:
    """The particle spacing l0 [m] as the median nearest-neighbour distance of the FLUID particles.

    ``data`` is a snapshot Dataset of the data model (its first snapshot's ``kind == fluid``
    particles; ``box`` from its case's ``periodic`` entry when not given) or an (N, d) array of fluid
    positions [m]. Wall rows are not used: a solver's boundary particles may be packed closer or
    wider than the fluid (SPlisHSPlasH's lie 1.75 particle radii apart), and a spacing from them
    sizes every fit radius wrongly. Raises :class:`~mpsshear.errors.EstimatorError` when fewer than
    two finite fluid particles exist or the distance is not positive.
    """
    points, box = _fluid_points(data, box)
    if box is not None and np.any(box.periodic) and len(points) > 1:
        _check_box_fits(points, box, nearest_distance(points))
    spacing = nearest_distance(points, box=box) if len(points) > 1 else float("nan")
    if not (np.isfinite(spacing) and spacing > 0):
        raise EstimatorError(f"the particle spacing cannot be found from the fluid particles ({len(points)} with "
                             "finite positions): set 'spacing' (m) in the case or pass --spacing")
    return spacing


def check_spacing(data, spacing: float, source: str = "case") -> float:
    """Refuse a declared particle ``spacing`` [m] that the fluid particles of ``data`` (as for
    :func:`fluid_spacing`) contradict (:func:`spacing_mismatch`). Returns the measured distance [m]."""
    measured, told = spacing_mismatch(data, spacing)
    if told:
        raise EstimatorError(f"{source} spacing {spacing:.6g} m but {told}")
    return measured


def spacing_mismatch(data, spacing: float) -> tuple[float, str | None]:
    """(the fluid's median nearest-neighbour distance [m], what is wrong or None): a declared ``spacing``
    [m] contradicts the fluid of ``data`` when their ratio lies outside :data:`SPACING_RATIO` (not judged,
    NaN, below :data:`SPACING_MIN_FLUID` fluid particles). Measured without the periodic box (the seam's
    few particles do not move the median, and a wrong box, refused by its own check, would overlap them).
    Above 4 :data:`SPACING_SAMPLE` fluid particles the distance is measured in four windows around random
    fluid particles (0.1-0.16 s against 0.36-0.78 s for the whole query at 1e6)."""
    points, _ = _fluid_points(data, Box(np.zeros(1), np.full(1, np.inf)))
    if len(points) < SPACING_MIN_FLUID:
        return float("nan"), None
    measured = _windowed_spacing(points) if len(points) > 4 * SPACING_SAMPLE else nearest_distance(points)
    lo, hi = SPACING_RATIO
    if np.isfinite(measured) and not lo * spacing <= measured <= hi * spacing:
        return measured, (f"the fluid particles' median nearest-neighbour distance is {measured:.3g} m: set spacing "
                          "to the particle spacing (SPH codes' particle radius is half of it)")
    return measured, None


def _windowed_spacing(points: np.ndarray, windows: int = 4, seed: int = 0) -> float:
    """The median nearest-neighbour distance [m] of ``points`` (N, d) [m], measured in ``windows`` boxes
    around random points, each sized to hold about :data:`SPACING_SAMPLE` points at the mean density
    of the bounding box; the distances of the inner half of each window (whose nearest neighbours lie
    inside it) are pooled. The whole query (:func:`nearest_distance`) when the windows hold too few."""
    n, dim = points.shape
    extent = column_max(points) - column_min(points)
    extent = np.where(extent > 0, extent, 1.0)
    half = 0.5 * extent * (SPACING_SAMPLE / n) ** (1.0 / dim)
    rng = np.random.default_rng(seed)
    found = []
    first = np.ascontiguousarray(points[:, 0])  # one contiguous copy of the column every window scans
    for centre in rng.choice(n, windows, replace=False):  # a loop over the few windows, not particles
        # one column over every point (O(N), a small constant), the others over the survivors only
        inside = np.flatnonzero(np.abs(first - first[centre]) <= half[0])
        for k in range(1, dim):  # a loop over axes
            inside = inside[np.abs(np.take(points[:, k], inside) - points[centre, k]) <= half[k]]
        local = take_rows(points, inside) - points[centre]
        inner = (np.abs(local) <= 0.5 * half).all(axis=1)
        if inner.sum() < 2 or len(local) < 100:
            continue
        dist, _ = cKDTree(local).query(local[inner], k=2)
        found.append(dist[:, 1])
    if sum(len(f) for f in found) < 100:
        return nearest_distance(points)
    return float(np.median(np.concatenate(found)))


def _fluid_points(data, box: Box | None):
    """The finite fluid positions (N, d) [m] of ``data`` and its box (see :func:`fluid_spacing`)."""
    if hasattr(data, "data_vars"):
        if box is None:
            case = case_of(data) or {}
            box = make_box(case.get("periodic"), int(data.sizes["axis"]))
        kind = np.asarray(data["kind"].isel(time=0).values)
        points = take_rows(np.asarray(data["position"].isel(time=0).values), np.flatnonzero(kind == FLUID))
    else:
        points = np.asarray(data, dtype=float)
    return (points[finite_rows(points)] if len(points) else points), box


def _check_box_fits(points: np.ndarray, box: Box, spacing: float) -> None:
    """Refuse a periodic axis shorter than the fluid's extent (``points`` (N, d) [m], ``spacing`` the
    non-periodic median nearest distance [m]): wrapped, the particles would overlap and the spacing
    come out near zero, blamed on no axis."""
    for k in np.flatnonzero(box.periodic):
        lo, hi = float(box.lower[k]), float(box.lower[k] + box.length[k])
        low, high = float(points[:, k].min()), float(points[:, k].max())
        if low < lo - spacing or high > hi + spacing:
            name = "xyz"[k]
            raise EstimatorError(f"case periodic.{name} = [{lo:.6g}, {hi:.6g}] but the fluid particles span {name} = "
                                 f"{low:.6g} to {high:.6g}: set periodic.{name} (--periodic {name}=LO:HI) to the "
                                 "period of the data, or remove it if the flow is not periodic along "
                                 f"{name}")
