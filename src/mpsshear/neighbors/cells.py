"""Fixed-radius pairs by a cell grid (open boxes): the points sorted by cell, each query reads rows of cells.

The points are binned into cubic cells of side ``radius / CELLS_PER_RADIUS`` and sorted by cell (axis 0
fastest), so that a row of cells along axis 0 is one contiguous run of the sorted points. For each query
the rows of cells that may hold a point within ``radius`` (the exact gap from the query to each row, on
the other axes, and the run of cells along axis 0 within reach) are read, and the candidates are tested
on their displacements ``point - query`` (the numbers of :func:`mpsshear.neighbors.pairs.displacements`)
and their lengths ``< radius``. Queries are taken in blocks of about :data:`CANDIDATES_PER_BLOCK` candidates
so that the candidate arrays stay in cache. Pairs come out grouped by query.

On the a/l0 = 20 sphere of benchmarks/bench_bodies.py (the gather's search: 54,398 near-wall fluid
particles, 5,027 wall points, 4.6 spacings, 785,653 pairs; CPU best of 9): 0.033 s against 0.046 s for
the two cKDTrees, sparse distance matrix, counting sort and displacements it replaces there.
"""

from __future__ import annotations

import numpy as np

from mpsshear.neighbors.box import column_max, column_min

__all__ = ["cell_pairs", "cell_grid_size"]

#: the most cells per search radius along each axis (3: about 2.1 candidates per pair in 3D, measured
#: best of 2-4); fewer where the points are sparse (see :func:`mpsshear.neighbors.pairs._use_cells`)
CELLS_PER_RADIUS = 3
#: candidates per block of queries (the candidate arrays of a block stay in cache; measured best at
#: 256 queries a block on the a/l0 = 20 sphere, ~8e4 candidates)
CANDIDATES_PER_BLOCK = 80_000
#: (query, row) entries per block of the rows' reach (12,544 = 256 queries x 49 rows in 3D)
ROWS_PER_BLOCK = 12_544
#: relative margin on the reach of the rows read (rounding never drops a cell within reach)
_MARGIN = 1e-9
#: relative margin of the squared-length prefilter; the exact test is on the length itself
_PREFILTER = 1e-12


def cell_grid_size(points: np.ndarray, radius: float, m: int = CELLS_PER_RADIUS,
                   bounds: tuple | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The grid's lower corner (d,) [m] and its cells per axis (d,) (floats) for ``points`` (N, d) [m] at
    ``radius`` [m], ``m`` cells per radius (the caller refuses grids far larger than the points);
    ``bounds``: the points' column minima and maxima (d,), when known."""
    lower, upper = bounds if bounds is not None else (column_min(points), column_max(points))
    with np.errstate(over="ignore", invalid="ignore"):
        span = np.floor((upper - lower) / (radius / m)) + 1
    return lower, span


def cell_pairs(points: np.ndarray, queries: np.ndarray, radius: float, lower: np.ndarray, ncell: np.ndarray,
               m: int = CELLS_PER_RADIUS):
    """``(query, index, displacement, distance)`` of all pairs with ``|points[index] - queries[query]|
    < radius`` [m], grouped by query (within a query by cell); ``points`` (N, d), ``queries`` (M, d)
    [m], no periodic axis; ``lower``, ``ncell`` from :func:`cell_grid_size` at ``m`` cells per radius
    (ncell as floats there: int here). ``displacement`` (P, d) [m] has contiguous columns (views of a
    buffer sized for every candidate, as the other outputs: the pages past the pairs are never touched),
    ``point - query`` column by column, and ``distance`` (P,) [m] its length summed axis by axis: the
    same bits as :func:`mpsshear.neighbors.pairs.displacements`."""
    n, dim = points.shape
    ncell = np.asarray(ncell).astype(np.int64)
    cell = radius / m
    stride = np.cumprod(np.concatenate([[1], ncell[:-1]])).astype(np.int64)
    key = np.zeros(n, dtype=np.int64)
    for c in range(dim):  # a loop over axes
        k = np.floor((points[:, c] - lower[c]) / cell).astype(np.int64)
        np.clip(k, 0, ncell[c] - 1, out=k)
        key += k * stride[c]
    order = np.argsort(key, kind="stable")
    start = np.zeros(int(np.prod(ncell)) + 1, dtype=np.int64)
    np.cumsum(np.bincount(key, minlength=len(start) - 1), out=start[1:])
    cols = [np.take(points[:, c], order) for c in range(dim)]
    q_cols = [np.ascontiguousarray(queries[:, c], dtype=float) for c in range(dim)]
    n_rows = (2 * m + 1) ** (dim - 1)
    first, length = np.empty((len(queries), n_rows), dtype=np.int64), np.empty((len(queries), n_rows), dtype=np.int64)
    step = max(ROWS_PER_BLOCK // n_rows, 1)
    for a in range(0, len(queries), step):  # blocks of queries: the (block, rows) arrays stay in cache
        b = min(a + step, len(queries))
        first[a:b], length[a:b] = _rows(queries[a:b], lower, cell, ncell, stride, start, m)
    r2 = radius * radius * (1.0 + _PREFILTER)
    # the outputs, sized for every candidate (pages past the pairs are never touched), and one set of
    # scratch columns for the largest block: no allocation per block
    per_query = length.sum(axis=1)
    n_cand = int(per_query.sum())
    # blocks of consecutive queries of about CANDIDATES_PER_BLOCK candidates (at least one query each)
    cum = np.cumsum(per_query)
    bounds = np.unique(np.concatenate([[0], np.searchsorted(cum, np.arange(CANDIDATES_PER_BLOCK, n_cand,
                                                                             CANDIDATES_PER_BLOCK), "right"),
                                       [len(queries)]]))
    block_cand = np.diff(np.concatenate([[0], cum[bounds[1:] - 1]])) if len(queries) else np.zeros(0, np.int64)
    width = int(block_cand.max()) if len(block_cand) else 0
    query, index, dist = np.empty(n_cand, dtype=np.intp), np.empty(n_cand, dtype=np.intp), np.empty(n_cand)
    disp = np.empty((dim, n_cand))
    cand_s, qi_s = np.empty(width, dtype=np.intp), np.empty(width, dtype=np.intp)
    diff_s, q_s, d2_s, keep_s = [np.empty((dim, width)), np.empty(width), np.empty(width), np.empty(width, bool)]
    pos = 0
    for blk, (a, b) in enumerate(zip(bounds[:-1], bounds[1:])):  # a loop over blocks of queries
        ln = length[a:b].ravel()
        nz = np.flatnonzero(ln)
        total = int(block_cand[blk])
        if not total:
            continue
        ln, run_first, run_query = ln[nz], first[a:b].ravel()[nz], nz // n_rows + a
        run_start = np.cumsum(ln) - ln
        # the candidates: runs of sorted points, as cumulative sums of steps (1 within a run, a jump at its start)
        cand, qi = cand_s[:total], qi_s[:total]
        cand.fill(1)
        cand[run_start] = np.diff(run_first, prepend=0) - np.concatenate([[0], ln[:-1] - 1])
        np.cumsum(cand, out=cand)
        qi.fill(0)
        qi[run_start] = np.diff(run_query, prepend=0)
        np.cumsum(qi, out=qi)
        diff, q_c, d2, keep = diff_s[:, :total], q_s[:total], d2_s[:total], keep_s[:total]
        for c in range(dim):  # point - query, as displacements() forms it
            np.take(cols[c], cand, out=diff[c])
            np.subtract(diff[c], np.take(q_cols[c], qi, out=q_c), out=diff[c])
        np.multiply(diff[0], diff[0], out=d2)
        for c in range(1, dim):
            d2 += np.multiply(diff[c], diff[c], out=q_c)
        np.less(d2, r2, out=keep)
        k = int(np.count_nonzero(keep))
        if not k:
            continue
        end = pos + k
        np.compress(keep, qi, out=query[pos:end])
        np.compress(keep, cand, out=index[pos:end])
        np.compress(keep, d2, out=dist[pos:end])
        for c in range(dim):
            np.compress(keep, diff[c], out=disp[c, pos:end])
        np.sqrt(dist[pos:end], out=dist[pos:end])
        inside = dist[pos:end] < radius
        if not inside.all():  # (the squared-length margin let a pair at the radius itself through)
            k = int(np.count_nonzero(inside))
            for arr in (query, index, dist, *disp):
                arr[pos:pos + k] = arr[pos:end][inside]
            end = pos + k
        pos = end
    index = index[:pos]
    np.take(order, index, out=index, mode="clip")  # in place (elementwise: each entry read before it is written)
    return query[:pos], index, disp[:, :pos].T, dist[:pos]


def _rows(queries: np.ndarray, lower: np.ndarray, cell: float, ncell: np.ndarray, stride: np.ndarray,
          start: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Per query (M,) and row of cells (R = (2m + 1)^(d-1) offsets on axes 1..d-1): the first sorted point
    (M, R) and the number of sorted points (M, R) of the run of cells along axis 0 that may hold a point
    within ``m`` cells of the query (0 for rows out of reach or off the grid)."""
    dim = queries.shape[1]
    offsets = np.arange(-m, m + 1)
    grid = np.meshgrid(*[offsets] * (dim - 1), indexing="ij")
    row_offset = [g.ravel()[None, :] for g in grid]  # (1, R) per axis 1..d-1
    n_rows = row_offset[0].shape[1] if dim > 1 else 1
    gap2 = np.zeros((len(queries), n_rows))
    valid = np.ones((len(queries), n_rows), bool)
    row_key = np.zeros((len(queries), n_rows), dtype=np.int64)
    frac = []
    for c in range(dim):  # a loop over axes: the query's cell and its place within it, in cells
        scaled = (queries[:, c] - lower[c]) / cell
        qc = np.floor(scaled)
        frac.append((qc.astype(np.int64), scaled - qc))
    for c in range(1, dim):
        o = row_offset[c - 1]
        qc, f = frac[c][0][:, None], frac[c][1][:, None]
        gap = np.maximum(np.maximum(o - f, f - (o + 1)), 0.0)  # from the query to the row's cells, in cells
        gap2 += gap * gap
        at = qc + o
        valid &= (at >= 0) & (at < ncell[c])
        row_key += np.clip(at, 0, ncell[c] - 1) * stride[c]
    reach = m * (1.0 + _MARGIN)
    left = reach * reach - gap2
    valid &= left > 0
    half = np.sqrt(np.maximum(left, 0.0))  # how far along axis 0 the row is within reach, in cells
    qc0, f0 = frac[0][0][:, None], frac[0][1][:, None]
    lo = np.maximum(np.floor(f0 - half).astype(np.int64) + qc0, 0)
    hi = np.minimum(np.ceil(f0 + half).astype(np.int64) - 1 + qc0, ncell[0] - 1)
    valid &= hi >= lo
    first = np.take(start, np.where(valid, row_key + lo, 0))
    length = np.where(valid, np.take(start, np.where(valid, row_key + hi + 1, 0)) - first, 0)
    return first, length
