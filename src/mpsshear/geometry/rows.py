"""Wall-particle rows: which wall particles face the fluid, and the surface element each stands for."""

from __future__ import annotations

import numpy as np

from mpsshear.neighbors import Box, displacements, pairs_within

__all__ = ["facing_mask", "surface_elements"]


def facing_mask(position: np.ndarray, normal: np.ndarray, solid_position: np.ndarray, spacing: float, *,
                box: Box | None = None) -> np.ndarray:
    """(N,) bool: wall particles with no solid particle right in front of them (the row facing the fluid).

    A particle is a deeper row when some solid (wall or dummy) particle lies within 1.6 ``spacing``,
    more than half a spacing along its normal and less than 0.75 spacing off the normal line.
    """
    # Every point of that region lies within 0.93 spacing of position + 1.05 spacing normal: search
    # there with 0.95 spacing (about a fifth of the pairs of a 1.6-spacing search), then test the
    # candidates with the displacements from the particle itself (the same numbers as a direct search)
    position = np.asarray(position, dtype=float)
    solid_position = np.asarray(solid_position, dtype=float)
    centre = np.empty(position.shape)
    for c in range(position.shape[1]):  # a loop over axes
        centre[:, c] = position[:, c] + (1.05 * spacing) * normal[:, c]
    cand = pairs_within(solid_position, centre, 0.95 * spacing, box=box)
    disp, dist = displacements(solid_position, position, cand.index, cand.query, box=box)
    along = _rowdot_rows(disp, normal, cand.query)
    across = np.sqrt(np.maximum(dist**2 - along**2, 0.0))
    shadow = (dist < 1.6 * spacing) & (along > 0.5 * spacing) & (across < 0.75 * spacing)
    return np.bincount(cand.query[shadow], minlength=len(position)) == 0


def _rowdot_rows(v: np.ndarray, table: np.ndarray, row: np.ndarray) -> np.ndarray:
    """Row-wise dot products (P,) of v (P, d) with ``table[row]`` ((N, d) table), column by column
    (no (P, d) gather of the table)."""
    out = v[:, 0] * np.take(table[:, 0], row)
    for c in range(1, v.shape[1]):
        out += v[:, c] * np.take(table[:, c], row)
    return out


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
                     box: Box | None = None) -> np.ndarray:
    """Wall length (2D, [m]) or area (3D, [m^2]) each surface point stands for, (N,).

    2D: half the distance to the nearest same-body point on each side along the tangent (the one
    side's distance at an open end). 3D: the squared mean distance to the four nearest same-body
    points. Falls back to ``spacing`` (``spacing^2``) for an isolated point.
    """
    n, dim = point.shape
    out = np.full(n, spacing ** (dim - 1), dtype=float)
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
            pairs = pairs_within(pts, pts, 3.0 * spacing, box=box)
            keep = pairs.index != pairs.query
            q, dist = pairs.query[keep], pairs.distance[keep]
            order = np.lexsort((dist, q))
            q, dist = q[order], dist[order]
            start = np.concatenate([[0], np.cumsum(np.bincount(q, minlength=len(idx)))])
            rank = np.arange(len(q)) - start[q]
            near = rank < k - 1
            cnt = np.bincount(q[near], minlength=len(idx))
            mean = np.bincount(q[near], dist[near], len(idx)) / np.maximum(cnt, 1)
            elem = np.where(cnt > 0, mean**2, spacing**2)
        out[idx] = elem
    return out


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
