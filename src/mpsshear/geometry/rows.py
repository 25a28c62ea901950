"""Wall-particle rows: which wall particles face the fluid, and the surface element each stands for."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from mpsshear.neighbors import Box, _frame, _tree_coordinates, displacements, pairs_within, take_rows

__all__ = ["facing_mask", "surface_elements", "density_elements", "group_sums", "spherical_cell_areas"]


def facing_mask(position: np.ndarray, normal: np.ndarray, solid_position: np.ndarray, spacing: float, *,
                box: Box | None = None, searched: dict | None = None, rows: np.ndarray | None = None) -> np.ndarray:
    """(N,) bool: wall particles with no solid particle right in front of them (the row facing the fluid).

    A particle is a deeper row when some solid (wall or dummy) particle lies within 1.6 ``spacing``,
    more than half a spacing along its normal and less than 0.75 spacing off the normal line.
    ``searched``: a dict that receives this call's candidate search; given again with ``rows`` (ascending
    indices of the earlier call's particles that these ``position`` are), the particles whose search
    centre moved less than :data:`FACING_SLACK` spacings (normals refined) take their candidates from it
    (every solid in the region around the new centre was within the old centre's search: the same answer).
    """
    # Every point of that region lies within 0.93 spacing of position + 1.05 spacing normal: search
    # there with 0.95 spacing (about a fifth of the pairs of a 1.6-spacing search), then test the
    # candidates with the displacements from the particle itself (the same numbers as a direct search)
    position = np.asarray(position, dtype=float)
    solid_position = np.asarray(solid_position, dtype=float)
    centre = np.empty(position.shape)
    for c in range(position.shape[1]):  # a loop over axes
        centre[:, c] = position[:, c] + (1.05 * spacing) * normal[:, c]
    if searched and rows is not None:
        query, index = _reused_candidates(searched, np.asarray(rows, dtype=np.intp), centre, solid_position,
                                          spacing, box)
    else:
        query, index = _candidates(solid_position, centre, 0.95 * spacing, box)
        if searched is not None:
            searched.update(centre=centre, query=query, index=index)
    disp, dist = displacements(solid_position, position, index, query, box=box)
    along = _rowdot_rows(disp, normal, query)
    across = np.sqrt(np.maximum(dist**2 - along**2, 0.0))
    shadow = (dist < 1.6 * spacing) & (along > 0.5 * spacing) & (across < 0.75 * spacing)
    return np.bincount(query[shadow], minlength=len(position)) == 0


#: [spacings] a search centre of :func:`facing_mask` moved by less than this keeps its candidates: the region
#: lies within sqrt(0.55^2 + 0.75^2) = 0.93005 spacings of the centre, the search reached 0.95
FACING_SLACK = 0.019


def _reused_candidates(searched: dict, rows: np.ndarray, centre: np.ndarray, solid_position: np.ndarray,
                       spacing: float, box) -> tuple[np.ndarray, np.ndarray]:
    """``(query, index)`` as :func:`_candidates` for the centres (M, d) of the earlier call's particles
    ``rows`` (M,): the earlier candidates where the centre moved less than :data:`FACING_SLACK` spacings
    (the same particle: the plain difference), a new search for the others."""
    old = searched["centre"]
    moved = np.zeros(len(rows))
    for c in range(centre.shape[1]):  # a loop over axes
        moved += (centre[:, c] - np.take(old[:, c], rows)) ** 2
    stay = moved < (FACING_SLACK * spacing) ** 2
    local = np.full(len(old), -1, dtype=np.intp)
    local[rows[stay]] = np.flatnonzero(stay)
    mapped = np.take(local, searched["query"])
    pick = mapped >= 0
    query, index = mapped[pick], searched["index"][pick]
    fresh = np.flatnonzero(~stay)
    if len(fresh):
        q, i = _candidates(solid_position, take_rows(centre, fresh), 0.95 * spacing, box)
        query, index = np.concatenate([query, fresh[q]]), np.concatenate([index, i])
    return query, index


#: solid particles a k-nearest query returns per centre of :func:`facing_mask` (a lattice holds at most 4
#: within 0.95 spacings; a centre with this many is searched again by radius)
FACING_CANDIDATES = 8


def _candidates(points: np.ndarray, centre: np.ndarray, radius: float, box) -> tuple[np.ndarray, np.ndarray]:
    """``(query, index)``: every point of ``points`` (N, d) within ``radius`` [m] of each ``centre`` (M, d)
    [m] (a superset at the boundary), unordered: the :data:`FACING_CANDIDATES` nearest by a k-nearest query
    (a third of a radius search's time on a sphere's 5e3 wall points), the centres that found that many
    searched again by radius."""
    m = len(centre)
    if not len(points) or not m:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    k = min(FACING_CANDIDATES, len(points))
    origin, span = _frame(points, centre)
    p_tree, size = _tree_coordinates(points, box, origin, span)
    c_tree, _ = _tree_coordinates(centre, box, origin, span)
    dist, idx = cKDTree(p_tree, boxsize=size, balanced_tree=False, compact_nodes=False).query(
        c_tree, k=k, distance_upper_bound=radius)
    hit = np.isfinite(dist.reshape(m, k))
    full = np.flatnonzero(hit[:, -1]) if k == FACING_CANDIDATES else np.zeros(0, dtype=np.intp)
    hit[full] = False
    query, col = np.nonzero(hit)
    index = idx.reshape(m, k)[query, col]
    if len(full):
        again = pairs_within(points, take_rows(centre, full), radius, box=box)
        query, index = np.concatenate([query, full[again.query]]), np.concatenate([index, again.index])
    return query, index


def _rowdot_rows(v: np.ndarray, table: np.ndarray, row: np.ndarray) -> np.ndarray:
    """Row-wise dot products (P,) of v (P, d) with ``table[row]`` ((N, d) table), column by column
    (no (P, d) gather of the table)."""
    out = v[:, 0] * np.take(table[:, 0], row)
    for c in range(1, v.shape[1]):
        out += v[:, c] * np.take(table[:, c], row)
    return out


def group_sums(query: np.ndarray, block: np.ndarray, n: int) -> np.ndarray:
    """Sums (n, k) per group of the rows of ``block`` (k, P): ``out[g, i] = sum of block[i, p] over query[p] == g``,
    ``query`` (P,) ints in 0 .. n - 1. Where ``query`` is sorted (a pair list's), one ``np.add.reduceat`` over
    the contiguous rows (pairwise sums: 2.4x faster than one bincount per row, measured at 2.6e5 pairs x 9);
    else one bincount per row."""
    k, size = block.shape
    if size and np.any(query[1:] < query[:-1]):
        return np.stack([np.bincount(query, block[i], n) for i in range(k)], axis=1)
    out = np.zeros((k, n))
    if size:
        counts = np.bincount(query, minlength=n)
        has = counts > 0
        out[:, has] = np.add.reduceat(block, (np.cumsum(counts) - counts)[has], axis=1)
    return out.T


def _group_min(group: np.ndarray, values: np.ndarray, n: int) -> np.ndarray:
    """Minimum (n,) of ``values`` (P,) per ``group`` (P,) sorted ascending; inf for empty groups."""
    out = np.full(n, np.inf)
    if len(group):
        counts = np.bincount(group, minlength=n)
        start = np.cumsum(counts) - counts
        has = counts > 0
        out[has] = np.minimum.reduceat(values, start[has])
    return out


def surface_elements(point: np.ndarray, tangents: np.ndarray, body: np.ndarray, spacing: float, *,
                     box: Box | None = None, pairs=None) -> np.ndarray:
    """Wall length (2D, [m]) or area (3D, [m^2]) each surface point stands for, (N,).

    2D: half the distance to the nearest same-body point on each side along the tangent (the one
    side's distance at an open end). 3D: the squared mean distance to the four nearest same-body
    points. Falls back to ``spacing`` (``spacing^2``) for an isolated point. ``pairs`` (3D): the points'
    pairs within at least 3 spacings, same ``body`` only, when searched already (a
    :class:`~mpsshear.neighbors.PairList` numbered as ``point``): the same nearest distances, no tree.
    """
    n, dim = point.shape
    out = np.full(n, spacing ** (dim - 1), dtype=float)
    if dim == 3 and pairs is not None:
        return _nearest_mean_squared_pairs(pairs, n, 4, 3.0 * spacing, spacing)
    for b in np.unique(body):
        idx = np.flatnonzero(body == b)
        if len(idx) < 2:
            continue
        pts = point[idx]
        k = min(len(idx), 7 if dim == 2 else 5)
        if dim == 2:
            # nearest on each side within 3 spacings: first within 1.6 (where a side has a point
            # that close, its nearest is the same), then within 3 for the points still missing a side
            tan = tangents[idx, 0]
            plus, minus = _side_minima(pts, tan, 1.6 * spacing, box)
            again = np.flatnonzero(~(np.isfinite(plus) & np.isfinite(minus)))
            if len(again):
                plus[again], minus[again] = _side_minima(pts, tan, 3.0 * spacing, box, again)
            both = np.isfinite(plus) & np.isfinite(minus)
            one = np.where(np.isfinite(plus), plus, minus)
            elem = np.where(both, 0.5 * (plus + minus), np.where(np.isfinite(one), one, spacing))
        else:
            elem = _nearest_mean_squared(pts, k - 1, 3.0 * spacing, spacing, box)
        out[idx] = elem
    return out


def _nearest_mean_squared(pts: np.ndarray, k: int, radius: float, spacing: float, box) -> np.ndarray:
    """Squared mean distance (n,) [m^2] from each point of ``pts`` (n, d) to its ``k`` nearest other points
    within ``radius`` [m] (``spacing^2`` where none): a k-nearest query, the distances then measured as
    :func:`~mpsshear.neighbors.pairs_within` measures them and summed nearest first."""
    n = len(pts)
    origin, span = _frame(pts, pts[:0])
    coords, size = _tree_coordinates(pts, box, origin, span)
    tree = cKDTree(coords, boxsize=size, balanced_tree=False, compact_nodes=False)
    found, idx = tree.query(coords, k=min(k + 1, n), distance_upper_bound=radius)
    found, idx = found.reshape(n, -1), idx.reshape(n, -1)
    own = np.arange(n)[:, None]
    other = np.isfinite(found) & (idx != own)
    # the k first other points of each row (the point itself is among the k + 1, or k + 1 others are)
    other &= np.cumsum(other, axis=1) <= k
    q, j = np.nonzero(other)  # row-major: by point, nearest first
    _, dist = displacements(pts, pts, idx[q, j], q, box=box)
    inside = dist < radius
    q, dist = q[inside], dist[inside]
    cnt = np.bincount(q, minlength=n)
    mean = np.bincount(q, dist, n) / np.maximum(cnt, 1)
    return np.where(cnt > 0, mean ** 2, spacing ** 2)


def _nearest_mean_squared_pairs(pairs, n: int, k: int, radius: float, spacing: float) -> np.ndarray:
    """:func:`_nearest_mean_squared` of ``n`` points from their pairs (sorted by query, same group only):
    the ``k`` smallest distances to other points within ``radius`` [m] of each, summed nearest first (the
    same numbers: the pairs' distances are measured as the k-nearest query's are; on ties the same values)."""
    other = (pairs.index != pairs.query) & (pairs.distance < radius)
    q, dist = pairs.query[other], pairs.distance[other]
    counts = np.bincount(q, minlength=n)
    width = int(counts.max()) if len(q) else 0
    table = np.full((n, max(width, 1)), np.inf)
    table[q, np.arange(len(q)) - (np.cumsum(counts) - counts)[q]] = dist
    if table.shape[1] > k:
        table = np.partition(table, k - 1, axis=1)[:, :k]
    table.sort(axis=1)
    total = np.zeros(n)
    found = np.isfinite(table)
    for j in range(table.shape[1]):  # nearest first, as bincount sums a k-nearest query's rows
        total += np.where(found[:, j], table[:, j], 0.0)
    cnt = found.sum(axis=1)
    return np.where(cnt > 0, (total / np.maximum(cnt, 1)) ** 2, spacing ** 2)


def _side_minima(pts: np.ndarray, tangent: np.ndarray, radius: float, box, subset=None):
    """Distance (n,) [m] to the nearest other point within ``radius`` on the + and - side along
    ``tangent`` (n, d) of each point of ``pts`` (n, d) (or of ``pts[subset]``); inf where none."""
    rows = np.arange(len(pts)) if subset is None else np.asarray(subset)
    pairs = pairs_within(pts, pts[rows], radius, box=box)
    own = rows[pairs.query]
    keep = pairs.index != own
    q, dist = pairs.query[keep], pairs.distance[keep]  # sorted by query
    s = _rowdot_rows(pairs.displacement, tangent, own)[keep]
    pos, neg = s > 0, s < 0
    return _group_min(q[pos], dist[pos], len(rows)), _group_min(q[neg], dist[neg], len(rows))


#: [spacings] the Gaussian's width and reach of :func:`density_elements` (its lattice sums match its integral
#: to 1e-4 on square and hexagonal rows; the area per point of a Fibonacci sphere to 5e-5 at a/l0 = 5-20)
DENSITY_SIGMA = 1.0
DENSITY_REACH = 4.0
#: a point whose kernel-weighted mean tangential offset exceeds this fraction of the width is at an edge of
#: its row (a partly covered wall, a wall's open end): its density is lopsided there, the element not taken
DENSITY_EDGE = 0.2


def density_elements(point: np.ndarray, normal: np.ndarray, body: np.ndarray, spacing: float, *,
                     axis: np.ndarray | None = None, radius: np.ndarray | None = None,
                     box: Box | None = None, pairs=None) -> tuple[np.ndarray, np.ndarray]:
    """Areas (N,) [m^2] of the points (N, 3) [m] of a curved 3D wall row from its own density: the integral
    of a Gaussian of width ``DENSITY_SIGMA`` spacings over the surface divided by its sum over the
    same-``body`` points within ``DENSITY_REACH`` spacings (the point itself included).

    Unbiased on quasi-uniform rows, where the squared mean distance to the nearest points of
    :func:`surface_elements` is not (hexagonal-like rows: 2.8-4.6 % too large on Fibonacci spheres). The
    distance is the chord on a sphere-like row (the area of a spherical cap is pi chord^2: the plane's
    integral holds exactly) and, where ``axis`` (N, 3) and ``radius`` (N,) [m] give an osculating cylinder
    (NaN elsewhere), the arc across the axis combined with the offset along it (a cylinder is developable:
    exact). Returns ``(area, interior)``: ``interior`` (N,) bool False at an edge of the row
    (:data:`DENSITY_EDGE`) and everywhere when a periodic box is shorter than twice the reach (its minimum
    images would miss neighbours). ``pairs``: the points' pairs within ``DENSITY_REACH`` spacings, when
    searched already (:func:`~mpsshear.neighbors.pairs_among`)."""
    point = np.asarray(point, dtype=float)
    n = len(point)
    sigma, reach = DENSITY_SIGMA * spacing, DENSITY_REACH * spacing
    if box is not None and np.any(box.periodic & (box.length < 2.0 * reach)) or n == 0:
        return np.full(n, spacing ** 2), np.zeros(n, bool)
    if pairs is None:
        pairs = pairs_within(point, point, reach, box=box)
    if n and np.all(body == body[0]):  # one body: every pair
        q, disp = pairs.query, np.asarray(pairs.displacement)
    else:
        same = np.take(body, pairs.index) == np.take(body, pairs.query)
        q = pairs.query[same]
        disp = take_rows(pairs.displacement, same)
    d2 = np.einsum("pd,pd->p", disp, disp)
    if axis is not None and radius is not None:
        cyl = np.isfinite(np.take(radius, q))
        if cyl.any():
            r_c = np.take(radius, q[cyl])
            along = _rowdot_rows(disp[cyl], axis, q[cyl])
            chord = np.sqrt(np.maximum(d2[cyl] - along ** 2, 0.0))
            arc = 2.0 * r_c * np.arcsin(np.clip(chord / (2.0 * r_c), 0.0, 1.0))
            d2[cyl] = arc ** 2 + along ** 2
    w = np.exp(-0.5 * d2 / sigma ** 2)
    # the weighted mean offset along the tangent plane: ~0 inside a row, about the width at its edge
    z = _rowdot_rows(disp, normal, q)
    sums = group_sums(q, np.stack([w] + [w * (disp[:, k] - z * np.take(normal[:, k], q)) for k in range(3)]), n)
    total, mean = sums[:, 0], sums[:, 1:]
    interior = np.linalg.norm(mean, axis=1) <= DENSITY_EDGE * sigma * total
    norm = 2.0 * np.pi * sigma ** 2 * (1.0 - np.exp(-0.5 * (reach / sigma) ** 2))
    return norm / np.maximum(total, 1e-300), interior


def spherical_cell_areas(unit: np.ndarray, threshold: float = 1e-6) -> np.ndarray:
    """Areas (N,) of the spherical Voronoi cells of points (N, 3) on the unit sphere, as
    ``scipy.spatial.SphericalVoronoi(unit).calculate_areas()`` (the same cells, summed in another order;
    its refusals too: a ``ValueError`` for points of rank below 3 or two closer than ``threshold``).

    The Voronoi vertices are the outward unit normals of the convex hull's facets (qhull); each hull edge
    ``(i, j)`` between facets ``f``, ``g`` is the Voronoi edge from ``c_f`` to ``c_g``, which bounds the
    cells of ``i`` and ``j``: each cell is the fan of spherical triangles ``(p_i, c_f, c_g)`` over its
    edges (solid angles by Van Oosterom and Strackee), with no sorting of each cell's vertices (scipy's
    per-cell loop: a third of the time at 5e3 points)."""
    from scipy.spatial import ConvexHull

    unit = np.asarray(unit, dtype=float)
    n = len(unit)
    if np.linalg.matrix_rank(unit - unit[0], tol=threshold) < 3:
        raise ValueError("Rank of input points must be at least 3")
    if cKDTree(unit, balanced_tree=False, compact_nodes=False).query_pairs(threshold):
        raise ValueError("Duplicate generators present.")
    hull = ConvexHull(unit)
    centre = hull.equations[:, :3]
    facets, across = hull.simplices, hull.neighbors
    area = np.zeros(n)
    for k in range(3):  # the edge opposite vertex k of every facet, once (from the facet of smaller index)
        f = np.flatnonzero(np.arange(len(facets)) < across[:, k])
        g = across[f, k]
        c_f, c_g = centre[f], centre[g]
        fg = np.einsum("ij,ij->i", c_f, c_g)
        cross = np.cross(c_f, c_g)
        for v in (facets[f, (k + 1) % 3], facets[f, (k + 2) % 3]):
            p = unit[v]
            det = np.einsum("ij,ij->i", p, cross)
            den = 1.0 + np.einsum("ij,ij->i", p, c_f) + fg + np.einsum("ij,ij->i", c_g, p)
            area += np.bincount(v, np.abs(2.0 * np.arctan2(det, den)), n)
    return area
