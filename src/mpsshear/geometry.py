"""Wall geometry: declared surfaces, signed distances, estimated normals, facing rows, rigid motion.

Conventions (docs/ARCHITECTURE.md): normals are unit vectors pointing INTO the fluid; in 2D the
tangent is ``t = (n_y, -n_x)``; in 3D the tangent plane has the basis ``(t1, t2)`` with
``t2 = n x t1``. Positions are (N, d) [m], velocities (N, d) [m/s].

A declared surface (from the case's ``walls[*].surface``) is a small dict::

    {"kind": "plane", "point": (d,), "normal": (d,)}
    {"kind": "cylinder", "center": (d,), "radius": R, "axis": (3,) or None, "side": +1 | -1}

``side`` is +1 when the fluid is outside the cylinder (an inner cylinder), -1 when inside; it is
found from the fluid particles (:func:`cylinder_side`).
"""

from __future__ import annotations

import numpy as np

from mpsshear.errors import CaseError
from mpsshear.neighbors import Box, displacements, finite_rows, minimum_image, nearest_k, pairs_within

__all__ = [
    "parse_surface",
    "cylinder_side",
    "signed_distance",
    "tangent_basis",
    "assign_bodies",
    "estimate_normals",
    "refine_normals",
    "facing_mask",
    "surface_elements",
    "local_curvature",
    "osculating_cylinder",
    "axis_tangents",
    "rigid_velocity",
    "rigid_gradient",
    "fit_rigid_motion",
    "parse_motion",
]


# ----------------------------------------------------------------------------------------------
# Declared surfaces


def _unit(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(norm > 0, norm, 1.0)


def parse_surface(surface: dict | None, dimension: int, wall_name: str = "?") -> dict | None:
    """The declared surface of one wall in the internal form (see module doc), or None."""
    if not surface:
        return None
    if "plane" in surface:
        plane = surface["plane"]
        point = np.zeros(dimension)
        given = np.asarray(plane["point"], dtype=float)[:dimension]
        point[: len(given)] = given
        normal = np.zeros(dimension)
        given = np.asarray(plane["normal"], dtype=float)[:dimension]
        normal[: len(given)] = given
        if not np.linalg.norm(normal) > 0:
            raise CaseError(f"case walls[{wall_name}].surface.plane.normal is zero: give the normal into the fluid")
        return {"kind": "plane", "point": point, "normal": _unit(normal)}
    if "cylinder" in surface:
        cyl = surface["cylinder"]
        center = np.zeros(dimension)
        given = np.asarray(cyl["center"], dtype=float)[:dimension]
        center[: len(given)] = given
        radius = float(cyl["radius"])
        if not radius > 0:
            raise CaseError(f"case walls[{wall_name}].surface.cylinder.radius must be positive")
        axis = None
        if dimension == 3:
            if cyl.get("axis") is None:
                raise CaseError(f"case walls[{wall_name}].surface.cylinder has no 'axis': a 3D cylinder needs its "
                                "axis direction, e.g. \"axis\": [0, 0, 1]")
            axis = np.asarray(cyl["axis"], dtype=float)
            if axis.shape != (3,) or not np.all(np.isfinite(axis)) or not np.linalg.norm(axis) > 0:
                raise CaseError(f"case walls[{wall_name}].surface.cylinder.axis {cyl['axis']!r} is not a non-zero "
                                "3-vector: give the axis direction, e.g. [0, 0, 1]")
            axis = _unit(axis)
        return {"kind": "cylinder", "center": center, "radius": radius, "axis": axis, "side": 1.0}
    raise CaseError(f"case walls[{wall_name}].surface has no 'plane' or 'cylinder' entry: declare one or drop it")


def _radial(surface: dict, x: np.ndarray):
    rel = np.asarray(x, dtype=float) - surface["center"]
    axis = surface.get("axis")
    if axis is not None:
        rel = rel - (rel @ axis)[:, None] * axis
    rho = np.linalg.norm(rel, axis=1)
    return rel, rho


def cylinder_side(surface: dict, fluid_position: np.ndarray, band: float) -> float:
    """+1 if the fluid within ``band`` [m] of the cylinder lies outside it, else -1."""
    _, rho = _radial(surface, fluid_position)
    near = np.abs(rho - surface["radius"]) < band
    gap = rho[near] - surface["radius"] if near.any() else rho - surface["radius"]
    return 1.0 if np.median(gap) >= 0 else -1.0


def signed_distance(surface: dict, x: np.ndarray, *, normals: bool = True):
    """Signed distance (N,) [m] of points (N, d) to a surface (positive in the fluid) and the unit
    normal (N, d) at each point's foot on the surface (exact, curvature-aware for cylinders);
    ``normals=False`` returns None for the normals of a plane (not formed)."""
    x = np.asarray(x, dtype=float)
    if surface["kind"] == "plane":
        n, p = surface["normal"], surface["point"]
        dist = (x[:, 0] - p[0]) * n[0]
        for c in range(1, x.shape[1]):  # column by column: (N, d) row operations are slow
            dist += (x[:, c] - p[c]) * n[c]
        return dist, (np.broadcast_to(n, x.shape).copy() if normals else None)
    rel, rho = _radial(surface, x)
    side = surface.get("side", 1.0)
    e_r = rel / np.where(rho > 0, rho, 1.0)[:, None]
    return side * (rho - surface["radius"]), side * e_r


def tangent_basis(normal: np.ndarray, surface: dict | None = None) -> np.ndarray:
    """Tangent basis (N, d-1, d) at unit normals (N, d): 2D ``t = (n_y, -n_x)``; 3D ``(t1, n x t1)``.

    In 3D ``t1`` is ``axis x n`` on a cylinder (so neighbouring foot points share an orientation), or
    else the coordinate axis least aligned with ``n``, made orthogonal to it.
    """
    normal = np.asarray(normal, dtype=float)
    if normal.shape[1] == 2:
        return np.stack([normal[:, 1], -normal[:, 0]], axis=1)[:, None, :]
    if surface is not None and surface["kind"] == "cylinder" and surface.get("axis") is not None:
        t1 = _unit(np.cross(surface["axis"], normal))
    else:
        ref = np.eye(3)[np.argmin(np.abs(normal), axis=1)]
        t1 = _unit(ref - np.einsum("ij,ij->i", ref, normal)[:, None] * normal)
    t2 = np.cross(normal, t1)
    return np.stack([t1, t2], axis=1)


def assign_bodies(position: np.ndarray, surfaces: list[dict]) -> np.ndarray:
    """Index (N,) of the nearest declared surface for each point (|signed distance| smallest)."""
    dist = np.stack([np.abs(signed_distance(s, position)[0]) for s in surfaces], axis=1)
    return np.argmin(dist, axis=1)


# ----------------------------------------------------------------------------------------------
# Estimated normals, facing rows, surface elements


#: fluid particles whose mean displacement orients an estimated normal (nearest first)
ORIENT_NEIGHBORS = 16


def estimate_normals(wall_position: np.ndarray, fluid_position: np.ndarray, radius: float, *,
                     box: Box | None = None, orient_radius: float | None = None):
    """Normals (N, d) at wall particles from PCA of the wall neighbourhood, oriented toward the fluid.

    The normal is the covariance eigenvector of least variance over the wall particles within
    ``radius`` [m]; its sign is that of the mean displacement to the fluid within ``orient_radius``
    (default ``2 radius``). Returns ``(normal, quality, oriented)``: ``quality`` (N,) = smallest /
    middle covariance eigenvalue (0 on a flat wall, near 1 at corners and in clutter) and
    ``oriented`` (N,) bool, False where no fluid was near enough to fix the sign. The sign is that
    of the summed displacement to the :data:`ORIENT_NEIGHBORS` nearest fluid particles within
    ``orient_radius`` (bounded memory at any particle count).
    """
    n, dim = wall_position.shape
    pairs = pairs_within(wall_position, wall_position, radius, box=box)
    q, disp = pairs.query, pairs.displacement
    count = np.maximum(np.bincount(q, minlength=n), 1)
    mean = np.stack([np.bincount(q, disp[:, k], n) for k in range(dim)], axis=1) / count[:, None]
    cov = np.zeros((n, dim, dim))
    for a in range(dim):
        for b in range(a, dim):
            cov[:, a, b] = cov[:, b, a] = np.bincount(q, disp[:, a] * disp[:, b], n) / count - mean[:, a] * mean[:, b]
    evals, evecs = np.linalg.eigh(cov)
    normal = evecs[:, :, 0]
    quality = evals[:, 0] / np.where(evals[:, 1] > 0, evals[:, 1], np.inf)
    quality = np.where(evals[:, 1] > 0, quality, 1.0)
    # the sign from the ORIENT_NEIGHBORS nearest fluid particles in reach (a k-nearest query in chunks:
    # memory O(N k); a fixed-radius search of 12 spacings made 1e8-1e9 pairs at 1e5-1e6 particles)
    _, fdisp, ffound = nearest_k(fluid_position, wall_position, ORIENT_NEIGHBORS, orient_radius or 2 * radius,
                                 box=box)
    toward = fdisp.sum(axis=1)
    dot = np.einsum("ij,ij->i", toward, normal)
    oriented = np.abs(dot) > 0
    normal = normal * np.where(dot < 0, -1.0, 1.0)[:, None]
    return _unit(normal), quality, oriented


def _pca_lines(query: np.ndarray, disp: np.ndarray, n: int):
    """Covariance eigen-decomposition per query point of the displacements (P, d) of its pairs:
    ``(evals (n, d) ascending, evecs (n, d, d) columns)``."""
    dim = disp.shape[1]
    count = np.maximum(np.bincount(query, minlength=n), 1)
    mean = np.stack([np.bincount(query, disp[:, k], n) for k in range(dim)], axis=1) / count[:, None]
    cov = np.zeros((n, dim, dim))
    for a in range(dim):
        for b in range(a, dim):
            cov[:, a, b] = cov[:, b, a] = (np.bincount(query, disp[:, a] * disp[:, b], n) / count
                                           - mean[:, a] * mean[:, b])
    return np.linalg.eigh(cov)


def refine_normals(position: np.ndarray, normal: np.ndarray, radius: float, *, box: Box | None = None):
    """Normals (N, d) re-estimated from the facing row itself, with a quality that ignores deeper rows.

    ``position`` (N, d) [m] are the wall particles that face the fluid (one row of a multi-row wall,
    a curve in 2D, a surface in 3D) and ``normal`` (N, d) their first, rough normals into the fluid.
    The new normal is the least-variance covariance eigenvector of the facing particles within
    ``radius`` [m] whose rough normals do not oppose the particle's own (``n_i . n_j > 0``: the two
    faces of a thin plate stay apart), signed like the rough normal. A straight row gives an exact
    normal even where its neighbourhood is one-sided (an open wall end). Returns ``(normal,
    quality)``: ``quality`` (N,) = smallest / middle eigenvalue (0 on a flat row, near 1 at a corner;
    1 where fewer than two neighbours span the row).
    """
    position = np.asarray(position, dtype=float)
    n, dim = position.shape
    pairs = pairs_within(position, position, radius, box=box)
    agree = _rowdot_rows(np.take(normal, pairs.index, axis=0), normal, pairs.query) > 0.0
    q = pairs.query[agree]
    evals, evecs = _pca_lines(q, pairs.displacement[agree], n)
    out = evecs[:, :, 0]
    spans = evals[:, 1] > (1e-6 * radius) ** 2  # at least two neighbours apart along the row
    quality = np.where(spans, evals[:, 0] / np.where(spans, evals[:, 1], 1.0), 1.0)
    sign = np.where(np.einsum("ij,ij->i", out, normal) < 0, -1.0, 1.0)
    out = _unit(out * sign[:, None])
    resid = _quadric_residual(q, pairs.displacement[agree], out, n)
    return out, np.maximum(quality, (resid / (RESIDUAL_SCALE * radius)) ** 2)


#: a facing row whose RMS offset from its local quadric (arc) exceeds this fraction of the PCA radius,
#: times sqrt(0.15) (scene.POOR_NORMAL_QUALITY), is no smooth curve: a corner or clutter
RESIDUAL_SCALE = 0.05


def _quadric_residual(query: np.ndarray, disp: np.ndarray, normal: np.ndarray, n: int) -> np.ndarray:
    """RMS residual (n,) [m] of the least-squares quadric ``z = a + b.s + s^T C s`` (z along the
    normal, s along the tangents) through each point's neighbours (displacements (P, d), sorted by
    ``query``): 0 on a straight row, a circle's arc to fourth order, a sphere or cylinder patch."""
    return _quadric_fit(query, disp, normal, n)[1]


def osculating_cylinder(position: np.ndarray, normal: np.ndarray, body: np.ndarray, radius: float, *,
                        box: Box | None = None):
    """The cylinder that osculates a 3D facing wall row at each of its points (N, 3) [m].

    Over the same-``body`` (N,) points within ``radius`` [m] whose normals (N, 3) do not oppose the
    point's own, the least-squares quadric ``z = a + b.s + s^T C s`` (z along the normal, s along
    the tangents) gives the principal directions: the axis is the direction of least curvature
    magnitude. In the plane across it the points lie on a circle through the point, centred on its
    normal line, fitted exactly as in 2D (:func:`local_curvature`): ``c (s^2 + z^2) = -2 z``.
    Returns ``(curvature (N,) [1/m], axis (N, 3), largest (N,) [1/m], cylindrical (N,) bool)``:
    ``curvature`` > 0 where the wall is convex toward the fluid; ``largest`` the quadric's largest
    principal curvature magnitude (0 on a flat row); ``cylindrical`` where the least curvature is
    below a tenth of the largest (a sphere or saddle is not a cylinder).
    """
    position = np.asarray(position, dtype=float)
    n = len(position)
    pairs = pairs_within(position, position, radius, box=box)
    agree = (_rowdot_rows(np.take(normal, pairs.index, axis=0), normal, pairs.query) > 0.0) & \
        (np.take(body, pairs.index) == np.take(body, pairs.query))
    q, disp = pairs.query[agree], pairs.displacement[agree]
    coef, _ = _quadric_fit(q, disp, normal, n)
    sym = np.empty((n, 2, 2))
    sym[:, 0, 0], sym[:, 1, 1] = coef[:, 3], coef[:, 5]
    sym[:, 0, 1] = sym[:, 1, 0] = 0.5 * coef[:, 4]
    evals, evecs = np.linalg.eigh(sym)
    order = np.argsort(np.abs(evals), axis=1)
    small = np.take_along_axis(np.abs(evals), order[:, :1], axis=1)[:, 0]
    largest = 2.0 * np.take_along_axis(np.abs(evals), order[:, 1:], axis=1)[:, 0]
    v = np.take_along_axis(evecs, order[:, None, :1], axis=2)[:, :, 0]  # (n, 2): the least-curved direction
    tang = tangent_basis(normal)
    axis = _unit(v[:, :1] * tang[:, 0] + v[:, 1:] * tang[:, 1])
    across = _unit(np.cross(axis, normal))
    z = _rowdot_rows(disp, normal, q)
    s = _rowdot_rows(disp, across, q)
    rr = s * s + z * z
    den = np.bincount(q, rr * rr, n)
    curvature = np.zeros(n)
    np.divide(-2.0 * np.bincount(q, z * rr, n), den, out=curvature, where=den > 0)
    return curvature, axis, largest, small <= 0.1 * 0.5 * largest


def axis_tangents(axis: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Tangent bases (N, 2, 3) of a cylinder of axes (N, 3) at unit normals (N, 3): ``t1 = axis x n``
    (the swirl direction), ``t2 = n x t1`` (along the axis), as :func:`tangent_basis` on a cylinder."""
    t1 = _unit(np.cross(axis, normal))
    return np.stack([t1, np.cross(normal, t1)], axis=1)


def _quadric_fit(query: np.ndarray, disp: np.ndarray, normal: np.ndarray, n: int):
    """Coefficients (n, p) of the quadric of :func:`_quadric_residual` (2D ``[a, b, c]``, 3D
    ``[a, b1, b2, c11, c12, c22]``) and its RMS residual (n,) [m]."""
    dim = disp.shape[1]
    tang = tangent_basis(normal)
    z = _rowdot_rows(disp, normal, query)
    s = [_rowdot_rows(disp, tang[:, k], query) for k in range(dim - 1)]
    if dim == 2:
        basis = [np.ones_like(z), s[0], s[0] ** 2]
    else:
        basis = [np.ones_like(z), s[0], s[1], s[0] ** 2, s[0] * s[1], s[1] ** 2]
    p = len(basis)
    gram = np.empty((n, p, p))
    rhs = np.empty((n, p))
    for a in range(p):
        rhs[:, a] = np.bincount(query, basis[a] * z, n)
        for b in range(a, p):
            gram[:, a, b] = gram[:, b, a] = np.bincount(query, basis[a] * basis[b], n)
    count = np.maximum(np.bincount(query, minlength=n), 1)
    zz = np.bincount(query, z * z, n)
    ridge = 1e-12 * np.trace(gram, axis1=1, axis2=2)[:, None, None] * np.eye(p) + 1e-300 * np.eye(p)
    coef = np.linalg.solve(gram + ridge, rhs[:, :, None])[:, :, 0]
    fitted = np.einsum("ij,ij->i", coef, rhs)
    return coef, np.sqrt(np.maximum(zz - fitted, 0.0) / count)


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


def local_curvature(point: np.ndarray, normal: np.ndarray, tangents: np.ndarray, body: np.ndarray,
                    radius: float, *, box: Box | None = None, min_t: float | None = None) -> np.ndarray:
    """Signed curvature (N,) [1/m] of a 2D wall row at each of its points, from its neighbours.

    Fits the circle through the point, centred on its normal line, ``c (s^2 + z^2) = -2 z`` (z along
    the normal into the fluid, s along the tangent; exact for points on a circle), over the same-body
    points within ``radius`` [m]: ``c > 0`` where the wall is convex toward the fluid (the fluid
    outside a cylinder), ``c < 0`` where concave, 0 on a straight row. Zero in 3D and where a point
    has no neighbours. ``min_t``: also zero where the fitted curvature is not that many standard
    errors from 0 (a straight row whose particles are jittered: the fit's residual explains ``c``).
    """
    n, dim = point.shape
    out = np.zeros(n)
    if dim != 2 or n < 3:
        return out
    pairs = pairs_within(point, point, radius, box=box)
    keep = (pairs.index != pairs.query) & (body[pairs.index] == body[pairs.query])
    q = pairs.query[keep]
    z = _rowdot_rows(pairs.displacement, normal, pairs.query)[keep]
    s = _rowdot_rows(pairs.displacement, tangents[:, 0], pairs.query)[keep]
    rr = s * s + z * z
    den = np.bincount(q, rr * rr, n)
    num = np.bincount(q, z * rr, n)
    np.divide(-2.0 * num, den, out=out, where=den > 0)
    if min_t is not None:
        out[~(np.abs(_parabola_t(q, s / radius, z / radius, n)) > min_t)] = 0.0  # (t is scale-free)
    return out


def _parabola_t(query: np.ndarray, s: np.ndarray, z: np.ndarray, n: int) -> np.ndarray:
    """t statistic (n,) of the curvature term k of ``z = a + b s + k s^2`` fitted to each point's
    neighbours (offsets ``s``, ``z`` (P,) along its tangent and normal, of order 1: scaled by the
    search radius; sorted by ``query``) and the point itself. The offset ``a`` is free, so a particle jittered off a straight row does not
    read as curvature; 0 where fewer than four points."""
    basis = [np.ones_like(s), s, s * s]
    gram = np.empty((n, 3, 3))
    rhs = np.empty((n, 3))
    for i in range(3):
        rhs[:, i] = np.bincount(query, basis[i] * z, n)
        for j in range(i, 3):
            gram[:, i, j] = gram[:, j, i] = np.bincount(query, basis[i] * basis[j], n)
    gram[:, 0, 0] += 1.0  # the point itself: s = z = 0
    dof = np.bincount(query, minlength=n) + 1 - 3
    ok = (dof > 0) & (np.linalg.det(gram) > 1e-12 * np.einsum("ijj->i", gram) ** 3)
    t = np.zeros(n)
    if ok.any():
        inv = np.linalg.inv(gram[ok])
        coef = np.einsum("ijk,ik->ij", inv, rhs[ok])
        sq = np.maximum(np.bincount(query, z * z, n)[ok] - np.einsum("ij,ij->i", coef, rhs[ok]), 0.0)
        stderr = np.sqrt(sq / dof[ok] * inv[:, 2, 2])
        t[ok] = np.divide(coef[:, 2], stderr, out=np.full(ok.sum(), np.inf), where=stderr > 0)
    return t


# ----------------------------------------------------------------------------------------------
# Rigid-body wall motion


def parse_motion(motion: dict | None, dimension: int) -> dict | None:
    """A case's ``walls[*].motion`` as arrays: velocity (d,), angular_velocity (scalar 2D, (3,) 3D), center (d,)."""
    if motion is None:
        return None
    vel = np.zeros(dimension)
    given = np.asarray(motion.get("velocity", np.zeros(dimension)), dtype=float)[:dimension]
    vel[: len(given)] = given
    spin = np.asarray(motion.get("angular_velocity", 0.0), dtype=float)
    if dimension == 2:
        spin = float(spin.ravel()[-1]) if spin.size else 0.0
    else:
        spin = np.array([0.0, 0.0, float(spin)]) if spin.ndim == 0 else spin.reshape(3)
    center = np.zeros(dimension)
    given = np.asarray(motion.get("center", np.zeros(dimension)), dtype=float)[:dimension]
    center[: len(given)] = given
    return {"velocity": vel, "angular_velocity": spin, "center": center}


def rigid_velocity(motion: dict, x: np.ndarray, box: Box | None = None) -> np.ndarray:
    """Velocity (N, d) [m/s] of the rigid motion ``V + omega x (x - c)`` at points (N, d)."""
    spin = motion["angular_velocity"]
    if not np.any(spin):
        return np.broadcast_to(motion["velocity"], np.shape(x))  # a translation (often at rest)
    rel = minimum_image(np.asarray(x, dtype=float) - motion["center"], box)
    if rel.shape[1] == 2:
        return motion["velocity"] + float(spin) * np.column_stack([-rel[:, 1], rel[:, 0]])
    return motion["velocity"] + np.cross(spin, rel)


def rigid_gradient(motion: dict, dimension: int) -> np.ndarray:
    """Gradient (d, d) [1/s] of the rigid velocity field (the spin tensor)."""
    spin = motion["angular_velocity"]
    if dimension == 2:
        w = float(spin)
        return np.array([[0.0, -w], [w, 0.0]])
    wx, wy, wz = spin
    return np.array([[0.0, -wz, wy], [wz, 0.0, -wx], [-wy, wx, 0.0]])


def fit_rigid_motion(position: np.ndarray, velocity: np.ndarray, *, rotation: bool = True,
                     axis: np.ndarray | None = None) -> dict:
    """Least-squares rigid motion (translation + rotation about the centroid) of wall particles.

    ``position``/``velocity`` (N, d); non-finite rows are ignored. ``rotation=False`` fits a
    translation only (a wall spanning a periodic box cannot rotate, and a rotation fitted to
    non-rigid wall velocities, such as mirrored ghost values, would bias every slope). Returns the
    motion dict of :func:`parse_motion` plus ``residual`` [m/s], the RMS misfit. A fitted rotation
    is dropped (translation only) unless it leaves a residual below 10 % of the velocity spread.
    ``axis`` (3,) (3D): the rotation is about that direction only (a cylinder spanning a periodic
    box along its axis: the coordinate along the axis, meaningless across the period, does not enter).
    """
    good = finite_rows(position) & finite_rows(velocity)
    dim = position.shape[1]
    if not good.any():
        return {"velocity": np.zeros(dim), "angular_velocity": 0.0 if dim == 2 else np.zeros(3),
                "center": np.zeros(dim), "residual": float("nan")}
    if not rotation:
        # a translation: column by column, no (N, d) temporaries
        keep = np.flatnonzero(good)
        c = np.array([np.take(position[:, k], keep).mean() for k in range(dim)])
        vel = np.empty(dim)
        sq = np.zeros(len(keep))
        for k in range(dim):
            v_k = np.take(velocity[:, k], keep)
            vel[k] = v_k.mean()
            sq += (v_k - vel[k]) ** 2
        return {"velocity": vel, "angular_velocity": 0.0 if dim == 2 else np.zeros(3), "center": c,
                "residual": float(np.sqrt(np.mean(sq)))}
    x, v = position[good], velocity[good]
    c = x.mean(axis=0)
    vel = v.mean(axis=0)
    r, dv = x - c, v - vel
    if not rotation:
        spin = 0.0 if dim == 2 else np.zeros(3)
    elif axis is not None and dim == 3:
        a = _unit(np.asarray(axis, dtype=float))
        arm = np.cross(a, r)  # d(velocity)/d(omega) for a spin omega about a
        denom = float(np.sum(arm * arm))
        spin = a * (float(np.sum(arm * dv)) / denom if denom > 0 else 0.0)
    elif dim == 2:
        denom = float(np.sum(r * r))
        spin = float(np.sum(r[:, 0] * dv[:, 1] - r[:, 1] * dv[:, 0]) / denom) if denom > 0 else 0.0
    else:
        inertia = np.sum(r * r) * np.eye(3) - r.T @ r
        spin = np.linalg.lstsq(inertia, np.cross(r, dv).sum(axis=0), rcond=1e-10)[0]
    motion = {"velocity": vel, "angular_velocity": spin, "center": c}
    resid = v - rigid_velocity(motion, x)
    motion["residual"] = float(np.sqrt(np.mean(np.sum(resid**2, axis=1))))
    if rotation and np.any(spin):
        # keep the rotation only if it explains the velocities (rigid to 10 % of the spread); a
        # rotation fitted to non-rigid wall velocities (mirrored ghost values) would bias the slopes
        spread = float(np.sqrt(np.mean(np.sum(dv**2, axis=1))))
        if not motion["residual"] <= 0.1 * spread:
            return fit_rigid_motion(position, velocity, rotation=False)
    return motion
