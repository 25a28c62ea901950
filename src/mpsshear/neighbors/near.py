"""Which points may lie near a set of anchors: a cell-grid superset, no tree over all points; and the
pairs of one search among a subset of its points (:func:`pairs_among`: one search serves several radii)."""

from __future__ import annotations

import numpy as np

from mpsshear.neighbors.box import Box, column_max, column_min, take_rows
from mpsshear.neighbors.pairs import PairList, _trimmed, displacements


def pairs_among(pairs: PairList, rows: np.ndarray, n: int, radius: float, *, points: np.ndarray | None = None,
                box: Box | None = None) -> PairList:
    """The pairs of a search among ``n`` points (``pairs``, :func:`~mpsshear.neighbors.pairs_within` of the
    points with themselves) whose two ends are both in ``rows`` (ascending, unique) and closer than ``radius``
    [m], renumbered ``0 .. len(rows) - 1`` in the order of ``rows``: the same pairs, displacements and
    distances as a search among ``points[rows]`` at ``radius`` (the order within one query may differ).

    ``points`` (len(rows), d) [m]: measure the distances between these instead (points moved from the
    searched ones, such as surface points off the particle centres; the search's radius must exceed
    ``radius`` by twice the largest move). Sorted by query, as a :class:`PairList`."""
    rows = np.asarray(rows, dtype=np.intp)
    m = len(rows)
    if m == n:  # every point (rows = 0 .. n - 1): no renumbering
        q, j = pairs.query, pairs.index
        pick = None
    else:
        local = np.full(n, -1, dtype=np.intp)
        local[rows] = np.arange(m)
        q, j = np.take(local, pairs.query), np.take(local, pairs.index)
        pick = (q >= 0) & (j >= 0)
    if points is None:
        close = pairs.distance < radius
        pick = close if pick is None else pick & close
    if pick is not None:
        pick = np.flatnonzero(pick)
        q, j = q[pick], j[pick]
    offset = np.concatenate([[0], np.cumsum(np.bincount(q, minlength=m))]).astype(np.intp)
    if points is None:
        disp = pairs.displacement if pick is None else take_rows(pairs.displacement, pick)
        return PairList(q, j, offset, disp, pairs.distance if pick is None else pairs.distance[pick])
    disp, dist = displacements(points, points, j, q, box=box, offset=offset)
    return _trimmed(q, j, disp, dist, np.asarray(radius, dtype=float), m, offset)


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


def pairs_among_groups(groups: list, rows: np.ndarray, radius: float, *, points: np.ndarray | None = None,
                       box: Box | None = None) -> PairList:
    """:func:`pairs_among` over several searches: ``groups`` a list of ``(members, pairs)``, each the point
    indices (ascending) of one group and the pairs of a search among them (numbered as ``members``); returns
    the pairs among ``rows`` (ascending indices into the same point set) closer than ``radius`` [m] whose two
    ends are in one group, numbered as ``rows`` and sorted by query (the pairs across groups never appear:
    each group searched alone). ``points`` (len(rows), d): measure between these instead."""
    parts = []
    for members, pairs in groups:
        if not len(members):
            continue
        at = np.searchsorted(members, rows)
        hit = np.flatnonzero(members[np.minimum(at, len(members) - 1)] == rows)
        if not len(hit):
            continue
        sub = pairs_among(pairs, at[hit], len(members), radius, box=box,
                          points=None if points is None else take_rows(points, hit))
        if len(hit) == len(rows):
            return sub
        parts.append((hit, sub))
    if not parts:
        dim = points.shape[1] if points is not None else next((p.displacement.shape[1] for _, p in groups), 3)
        empty = np.zeros(0, dtype=np.intp)
        return PairList(empty, empty, np.zeros(len(rows) + 1, dtype=np.intp), np.zeros((0, dim)), np.zeros(0))
    q = np.concatenate([hit[sub.query] for hit, sub in parts])
    order = np.argsort(q, kind="stable")
    q = q[order]
    index = np.concatenate([hit[sub.index] for hit, sub in parts])[order]
    disp = np.concatenate([sub.displacement for _, sub in parts])[order]
    dist = np.concatenate([sub.distance for _, sub in parts])[order]
    offset = np.concatenate([[0], np.cumsum(np.bincount(q, minlength=len(rows)))]).astype(np.intp)
    return PairList(q, index, offset, disp, dist)
