"""The wall surface estimated from wall particles: normals (PCA, oriented to the fluid), local quadrics,
osculating circles (2D) and cylinders (3D), curvature."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from mpsshear.geometry.base import coordinate_frame as tangent_basis
from mpsshear.geometry.base import unit as _unit
from mpsshear.geometry.rows import _rowdot_rows, group_sums
from mpsshear.neighbors import (Box, PairList, _frame, _tree_coordinates, displacements, near_mask, pairs_within,
                                take_rows)

__all__ = ["estimate_normals", "refine_normals", "osculating_cylinder", "osculating_surfaces", "axis_tangents",
           "local_curvature", "ORIENT_NEIGHBORS", "RESIDUAL_SCALE", "SPHERICAL_RATIO"]


#: fluid particles whose mean displacement orients an estimated normal (nearest first)
ORIENT_NEIGHBORS = 16


def estimate_normals(wall_position: np.ndarray, fluid_position: np.ndarray, radius: float, *,
                     box: Box | None = None, orient_radius: float | None = None, pairs: PairList | None = None):
    """Normals (N, d) at wall particles from PCA of the wall neighbourhood, oriented toward the fluid.

    The normal is the covariance eigenvector of least variance over the wall particles within
    ``radius`` [m]; its sign is that of the mean displacement to the fluid within ``orient_radius``
    (default ``2 radius``). Returns ``(normal, quality, oriented)``: ``quality`` (N,) = smallest /
    middle covariance eigenvalue (0 on a flat wall, near 1 at corners and in clutter) and
    ``oriented`` (N,) bool, False where no fluid was near enough to fix the sign. The sign is that
    of the summed displacement to the :data:`ORIENT_NEIGHBORS` nearest fluid particles within
    ``orient_radius`` (bounded memory at any particle count). ``pairs``: the wall particles' pairs within
    ``radius`` when the caller has searched already (:func:`~mpsshear.neighbors.pairs_among`).
    """
    n, dim = wall_position.shape
    if pairs is None:
        pairs = pairs_within(wall_position, wall_position, radius, box=box)
    evals, normal, cov = _pca_lines(pairs.query, pairs.displacement, n)
    quality = evals[:, 0] / np.where(evals[:, 1] > 0, evals[:, 1], np.inf)
    quality = np.where(evals[:, 1] > 0, quality, 1.0)
    # the sign from the ORIENT_NEIGHBORS nearest fluid particles in reach (a k-nearest query in chunks:
    # memory O(N k); a fixed-radius search of 12 spacings made 1e8-1e9 pairs at 1e5-1e6 particles)
    toward = _toward_fluid(fluid_position, wall_position, ORIENT_NEIGHBORS, orient_radius or 2 * radius,
                           min(radius, ORIENT_FIRST * radius), box)
    dot = np.einsum("ij,ij->i", toward, normal)
    if not dot.all():  # no fluid in reach: the sign is LAPACK's, as it always was there
        none = np.flatnonzero(dot == 0)
        normal[none] = np.linalg.eigh(cov[none])[1][:, :, 0]
    oriented = np.abs(dot) > 0
    normal = normal * np.where(dot < 0, -1.0, 1.0)[:, None]
    return _unit(normal), quality, oriented


#: the fluid band first searched for the orienting neighbours, as a fraction of the PCA radius (4.1 spacings
#: at 4.8): the ORIENT_NEIGHBORS nearest fluid particles of a wall particle lie within about 2.6 spacings of it
#: (fluid rows from one spacing out); the few with fewer there (deeper SPH rows) are searched again. Measured on
#: the a/l0 = 20 MPS sphere and the a/l0 = 10 SPH one: 24 / 19 ms at 0.7, 22 / 13 ms at 0.85, 28 / 14 ms at 1
ORIENT_FIRST = 0.85


def _toward_fluid(fluid_position: np.ndarray, wall_position: np.ndarray, k: int, reach: float, first: float,
                  box: Box | None) -> np.ndarray:
    """Summed displacement (N, d) [m] from each wall point (N, d) to its ``k`` nearest fluid particles (F, d)
    within ``reach`` [m]. Searched first among the fluid within ``first`` [m] of the wall points (a tree over
    that band, not the whole reach): a point with ``k`` neighbours there has its ``k`` nearest there; the
    points with fewer are searched again over the whole reach."""
    first = min(float(first), float(reach))
    band = np.flatnonzero(near_mask(fluid_position, wall_position, first, box=box, refine=2)) \
        if len(fluid_position) and len(wall_position) else np.zeros(0, dtype=np.intp)
    toward, short = _summed_nearest(take_rows(fluid_position, band), wall_position, k, first, box)
    if len(short) and first < reach:
        few = take_rows(wall_position, short)
        wide = np.flatnonzero(near_mask(fluid_position, few, reach, box=box, refine=2))  # (a band around those)
        toward[short] = _summed_nearest(take_rows(fluid_position, wide), few, k, reach, box)[0]
    return toward


def _summed_nearest(points: np.ndarray, queries: np.ndarray, k: int, radius: float, box: Box | None,
                    chunk: int = 100_000):
    """Summed displacement (M, d) [m] from each query (M, d) to its ``k`` nearest ``points`` (N, d) within
    ``radius`` [m] (minimum image; summed nearest first, as ``nearest_k``'s displacements summed over their
    axis 1), and the queries (indices) with fewer than ``k`` there. Memory O(chunk k)."""
    m, dim = queries.shape
    toward = np.zeros((m, dim))
    if not len(points) or not m:
        return toward, np.arange(m)
    k_eff = min(k, len(points))
    origin, span = _frame(points, queries)
    p_tree, size = _tree_coordinates(points, box, origin, span)
    q_tree, _ = _tree_coordinates(queries, box, origin, span)
    # (leaves of 32: a tenth less CPU for the 16 nearest than the default 16, the same neighbours)
    tree = cKDTree(p_tree, leafsize=32, boxsize=size, balanced_tree=False, compact_nodes=False)
    short = []
    for start in range(0, m, chunk):  # a loop over chunks of queries, not particles
        stop = min(start + chunk, m)
        dist, idx = tree.query(q_tree[start:stop], k=k_eff, distance_upper_bound=radius)
        dist, idx = dist.reshape(stop - start, k_eff), idx.reshape(stop - start, k_eff)
        hit = np.isfinite(dist)
        short.append(start + np.flatnonzero(hit.sum(axis=1) < k))
        idx = np.where(hit, idx, 0)
        d, _ = displacements(points, queries, idx.ravel(), np.repeat(np.arange(start, stop), k_eff), box=box)
        for c in range(dim):  # a loop over axes; the neighbours summed in order, nearest first
            col = np.where(hit, d[:, c].reshape(stop - start, k_eff), 0.0)
            acc = toward[start:stop, c]
            for j in range(k_eff):
                acc += col[:, j]
    return toward, np.concatenate(short)


def _pca_lines(query: np.ndarray, disp: np.ndarray, n: int):
    """Covariance eigen-decomposition per query point of the displacements (P, d) of its pairs:
    ``(evals (n, d) ascending, smallest (n, d) the unit eigenvector of the smallest, cov (n, d, d))``
    (:func:`_smallest_eigen`: the eigenvector's sign is arbitrary, the callers orient it)."""
    dim = disp.shape[1]
    count = np.maximum(np.bincount(query, minlength=n), 1)
    upper = [(a, b) for a in range(dim) for b in range(a, dim)]
    block = np.empty((dim + len(upper), len(query)))
    for a in range(dim):
        block[a] = disp[:, a]
    for i, (a, b) in enumerate(upper):
        np.multiply(disp[:, a], disp[:, b], out=block[dim + i])
    sums = group_sums(query, block, n) / count[:, None]
    mean = sums[:, :dim]
    cov = np.empty((n, dim, dim))
    for i, (a, b) in enumerate(upper):
        cov[:, a, b] = cov[:, b, a] = sums[:, dim + i] - mean[:, a] * mean[:, b]
    evals, smallest = _smallest_eigen(cov)
    return evals, smallest, cov


#: a 3x3 covariance takes the closed-form eigenvalues where its two smallest are at least this fraction of its
#: spread apart (the eigenvector then as accurate as LAPACK's, whose error also grows as 1 / gap); LAPACK elsewhere
CLOSED_FORM_GAP = 0.01


def _smallest_eigen(cov: np.ndarray):
    """Eigenvalues (n, d) ascending and the unit eigenvector (n, d) of the smallest of symmetric (n, d, d)
    matrices. 3x3: the trigonometric closed form (Smith 1961) and the cross product of two rows of
    ``cov - lambda_0 I`` (a fifth of LAPACK's per-matrix time at 5e3 matrices), LAPACK (``eigh``) where the
    smallest two are closer than :data:`CLOSED_FORM_GAP` of the spread (corners, lines, isotropic clutter).
    The sign of the eigenvector is arbitrary in either."""
    n, dim = cov.shape[:2]
    if dim != 3 or n == 0:
        evals, evecs = np.linalg.eigh(cov)
        return evals, evecs[:, :, 0]
    a00, a11, a22 = cov[:, 0, 0], cov[:, 1, 1], cov[:, 2, 2]
    a01, a02, a12 = cov[:, 0, 1], cov[:, 0, 2], cov[:, 1, 2]
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p = np.sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12)) / 6.0)
    det = b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) + a02 * (a01 * a12 - b11 * a02)
    with np.errstate(divide="ignore", invalid="ignore"):
        phi = np.arccos(np.clip(det / (2.0 * p ** 3), -1.0, 1.0)) / 3.0
    top = q + 2.0 * p * np.cos(phi)
    low = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    evals = np.stack([low, 3.0 * q - low - top, top], axis=1)
    rows = [np.stack([a00 - low, a01, a02], axis=1), np.stack([a01, a11 - low, a12], axis=1),
            np.stack([a02, a12, a22 - low], axis=1)]
    best = np.zeros((n, 3))
    size = np.zeros(n)
    for i, j in ((0, 1), (0, 2), (1, 2)):  # the longest of the three cross products
        c = np.cross(rows[i], rows[j])
        length = np.einsum("ij,ij->i", c, c)
        better = length > size
        best[better], size[better] = c[better], length[better]
    with np.errstate(divide="ignore", invalid="ignore"):
        vec = best / np.sqrt(size)[:, None]
        good = (p > 0) & (evals[:, 1] - evals[:, 0] > CLOSED_FORM_GAP * (top - low)) & (size > 0) & \
            np.isfinite(vec).all(axis=1)
    exact = np.flatnonzero(~good)
    if len(exact):
        e, v = np.linalg.eigh(cov[exact])
        evals[exact], vec[exact] = e, v[:, :, 0]
    return evals, vec


def refine_normals(position: np.ndarray, normal: np.ndarray, radius: float, *, box: Box | None = None,
                   pairs: PairList | None = None, fit: dict | None = None):
    """Normals (N, d) re-estimated from the facing row itself, with a quality that ignores deeper rows.

    ``position`` (N, d) [m] are the wall particles that face the fluid (one row of a multi-row wall,
    a curve in 2D, a surface in 3D) and ``normal`` (N, d) their first, rough normals into the fluid.
    The new normal is the least-variance covariance eigenvector of the facing particles within
    ``radius`` [m] whose rough normals do not oppose the particle's own (``n_i . n_j > 0``: the two
    faces of a thin plate stay apart), signed like the rough normal. A straight row gives an exact
    normal even where its neighbourhood is one-sided (an open wall end). Returns ``(normal,
    quality)``: ``quality`` (N,) = smallest / middle eigenvalue (0 on a flat row, near 1 at a corner;
    1 where fewer than two neighbours span the row). ``pairs``: the facing particles' pairs within
    ``radius``, when searched already; ``fit``: a dict that receives the local quadric fit (its pairs and
    coefficients, for :func:`osculating_surfaces` to reuse where its pairs and normals are the same).
    """
    position = np.asarray(position, dtype=float)
    n, dim = position.shape
    if pairs is None:
        pairs = pairs_within(position, position, radius, box=box)
    agree = _rowdot_rows(np.take(normal, pairs.index, axis=0), normal, pairs.query) > 0.0
    q, disp = _kept_pairs(pairs, agree)
    evals, out, cov = _pca_lines(q, disp, n)
    spans = evals[:, 1] > (1e-6 * radius) ** 2  # at least two neighbours apart along the row
    quality = np.where(spans, evals[:, 0] / np.where(spans, evals[:, 1], 1.0), 1.0)
    dot = np.einsum("ij,ij->i", out, normal)
    if not dot.all():  # across the rough normal: the sign is LAPACK's, as it always was there
        across = np.flatnonzero(dot == 0)
        out[across] = np.linalg.eigh(cov[across])[1][:, :, 0]
    sign = np.where(np.einsum("ij,ij->i", out, normal) < 0, -1.0, 1.0)
    out = _unit(out * sign[:, None])
    coef, resid = _quadric_fit(q, disp, out, n)
    if fit is not None:
        fit.update(query=q, displacement=disp, normal=out, coef=coef)
    return out, np.maximum(quality, (resid / (RESIDUAL_SCALE * radius)) ** 2)


def _kept_pairs(pairs: PairList, keep: np.ndarray):
    """``(query, displacement)`` of the pairs where ``keep`` (P,) is True (the arrays themselves when every one is)."""
    if keep.all():
        return pairs.query, pairs.displacement
    return pairs.query[keep], take_rows(pairs.displacement, keep)


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal arrays (the same object, or equal element by element)."""
    return a is b or np.array_equal(a, b)


#: a facing row whose RMS offset from its local quadric (arc) exceeds this fraction of the PCA radius,
#: times sqrt(0.15) (scene.POOR_NORMAL_QUALITY), is no smooth curve: a corner or clutter
RESIDUAL_SCALE = 0.05


def osculating_cylinder(position: np.ndarray, normal: np.ndarray, body: np.ndarray, radius: float, *,
                        box: Box | None = None):
    """The cylinder that osculates a 3D facing wall row at each of its points (N, 3) [m]: the first four
    entries of :func:`osculating_surfaces`, ``(curvature, axis, largest, cylindrical)``."""
    out = osculating_surfaces(position, normal, body, radius, box=box)
    return out["curvature"], out["axis"], out["largest"], out["cylindrical"]


#: a 3D wall row is sphere-like where its two principal curvatures share their sign and the smaller is at
#: least this fraction of the larger (a cylinder's is 0; a sphere's 1)
SPHERICAL_RATIO = 0.5


def osculating_surfaces(position: np.ndarray, normal: np.ndarray, body: np.ndarray, radius: float, *,
                        box: Box | None = None, pairs: PairList | None = None, fit: dict | None = None) -> dict:
    """The cylinder and the sphere that osculate a 3D facing wall row at each of its points (N, 3) [m].

    Over the same-``body`` (N,) points within ``radius`` [m] whose normals (N, 3) do not oppose the
    point's own, the least-squares quadric ``z = a + b.s + s^T C s`` (z along the normal, s along
    the tangents) gives the principal curvatures and directions: the cylinder's axis is the direction of
    least curvature magnitude; in the plane across it the points lie on a circle through the point,
    centred on its normal line, fitted exactly as in 2D (:func:`local_curvature`): ``c (s^2 + z^2) = -2 z``.
    The osculating sphere is the same fit with ``s^2`` the whole tangential offset (exact for points on a
    sphere through the point centred on its normal line). Returns a dict of (N,) arrays: ``curvature``
    [1/m] of the cylinder (> 0 where the wall is convex toward the fluid), ``axis`` (N, 3), ``largest``
    [1/m] the quadric's largest principal curvature magnitude (0 on a flat row), ``cylindrical`` (bool:
    the least curvature below a tenth of the largest), ``sphere_curvature`` [1/m] and ``spherical``
    (bool: both principal curvatures of one sign, the smaller at least :data:`SPHERICAL_RATIO` of the
    larger). ``pairs``: the points' pairs within ``radius``, when searched already; ``fit``: the quadric fit
    of :func:`refine_normals`, reused where its pairs and normals are these (the same numbers).
    """
    position = np.asarray(position, dtype=float)
    n = len(position)
    if pairs is None:
        pairs = pairs_within(position, position, radius, box=box)
    agree = _rowdot_rows(np.take(normal, pairs.index, axis=0), normal, pairs.query) > 0.0
    if n and not np.all(body == body[0]):  # (one body: every pair is within it)
        agree &= np.take(body, pairs.index) == np.take(body, pairs.query)
    q, disp = _kept_pairs(pairs, agree)
    if fit and len(fit["query"]) == len(q) and np.array_equal(fit["normal"], normal) and \
            _same(fit["query"], q) and _same(fit["displacement"], disp):
        coef = fit["coef"]
    else:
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
    rr3 = np.einsum("pd,pd->p", disp, disp)  # the whole offset: s1^2 + s2^2 + z^2
    sums = group_sums(q, np.stack([rr * rr, z * rr, rr3 * rr3, z * rr3]), n)
    den, den3 = sums[:, 0], sums[:, 2]
    curvature = np.zeros(n)
    np.divide(-2.0 * sums[:, 1], den, out=curvature, where=den > 0)
    sphere = np.zeros(n)
    np.divide(-2.0 * sums[:, 3], den3, out=sphere, where=den3 > 0)
    same_sign = evals[:, 0] * evals[:, 1] > 0
    return {"curvature": curvature, "axis": axis, "largest": largest, "cylindrical": small <= 0.1 * 0.5 * largest,
            "sphere_curvature": sphere, "spherical": same_sign & (small >= SPHERICAL_RATIO * 0.5 * largest)}


def axis_tangents(axis: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Tangent bases (N, 2, 3) of a cylinder of axes (N, 3) at unit normals (N, 3): ``t1 = axis x n``
    (the swirl direction), ``t2 = n x t1`` (along the axis), as :func:`tangent_basis` on a cylinder."""
    t1 = _unit(np.cross(axis, normal))
    return np.stack([t1, np.cross(normal, t1)], axis=1)


def grouped_normal_equations(query: np.ndarray, basis: list, z: np.ndarray, n: int):
    """The normal equations of ``z = sum_j c_j basis_j`` per group: ``query`` (K,) the group of each pair
    (0..n-1), ``basis`` p arrays (K,), ``z`` (K,); returns ``gram`` (n, p, p) and ``rhs`` (n, p) (group
    sums by bincount; p is at most 6 here, so the p (p + 1) / 2 sums are cheap)."""
    p = len(basis)
    upper = [(a, b) for a in range(p) for b in range(a, p)]
    block = np.empty((p + len(upper), len(query)))
    for a in range(p):
        np.multiply(basis[a], z, out=block[a])
    for i, (a, b) in enumerate(upper):
        np.multiply(basis[a], basis[b], out=block[p + i])
    sums = group_sums(query, block, n)
    gram = np.empty((n, p, p))
    for i, (a, b) in enumerate(upper):
        gram[:, a, b] = gram[:, b, a] = sums[:, p + i]
    return gram, np.ascontiguousarray(sums[:, :p])


def _quadric_fit(query: np.ndarray, disp: np.ndarray, normal: np.ndarray, n: int):
    """Coefficients (n, p) of the least-squares quadric ``z = a + b.s + s^T C s`` (z along the normal (n, d),
    s along the tangents) through each point's neighbours (displacements (P, d), sorted by ``query``;
    2D ``[a, b, c]``, 3D ``[a, b1, b2, c11, c12, c22]``) and its RMS residual (n,) [m]: 0 on a straight row,
    a circle's arc to fourth order, a sphere or cylinder patch."""
    dim = disp.shape[1]
    tang = tangent_basis(normal)
    z = _rowdot_rows(disp, normal, query)
    s = [_rowdot_rows(disp, tang[:, k], query) for k in range(dim - 1)]
    if dim == 2:
        basis = [None, s[0], s[0] * s[0]]
        alias = {(1, 1): 2}  # gram entries that are sums of a basis function itself (the same numbers)
    else:
        basis = [None, s[0], s[1], s[0] * s[0], s[0] * s[1], s[1] * s[1]]
        alias = {(1, 1): 3, (1, 2): 4, (2, 2): 5}
    p = len(basis)
    # one block of group sums: z, z b_a, b_a, the products b_a b_b not already a basis function, z^2
    # (b_0 = 1 never formed: its products are the others themselves)
    products = [(a, b) for a in range(1, p) for b in range(a, p) if (a, b) not in alias]
    block = np.empty((2 * p + len(products), len(query)))
    block[0] = z
    for a in range(1, p):
        np.multiply(basis[a], z, out=block[a])
        block[p - 1 + a] = basis[a]
    for i, (a, b) in enumerate(products):
        np.multiply(basis[a], basis[b], out=block[2 * p - 1 + i])
    np.multiply(z, z, out=block[-1])
    sums = group_sums(query, block, n)
    counts = np.bincount(query, minlength=n)
    rhs = np.ascontiguousarray(sums[:, :p])
    gram = np.empty((n, p, p))
    gram[:, 0, 0] = counts
    for a in range(1, p):
        gram[:, 0, a] = gram[:, a, 0] = sums[:, p - 1 + a]
    for (a, b), c in alias.items():
        gram[:, a, b] = gram[:, b, a] = sums[:, p - 1 + c]
    for i, (a, b) in enumerate(products):
        gram[:, a, b] = gram[:, b, a] = sums[:, 2 * p - 1 + i]
    count, zz = np.maximum(counts, 1), sums[:, -1]
    ridge = 1e-12 * np.trace(gram, axis1=1, axis2=2)[:, None, None] * np.eye(p) + 1e-300 * np.eye(p)
    coef = np.linalg.solve(gram + ridge, rhs[:, :, None])[:, :, 0]
    fitted = np.einsum("ij,ij->i", coef, rhs)
    return coef, np.sqrt(np.maximum(zz - fitted, 0.0) / count)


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
