"""Curvature of a 3D triangle mesh at its sample points: osculating spheres and cylinders fitted to
the mesh's own vertices (the curvature :mod:`mpsshear.geometry.mesh` hands to the estimators in the
form the estimated walls use, :func:`mpsshear.geometry.estimated.osculating_surfaces`).

Around each sample (point on the mesh, unit normal into the fluid) the vertices within the patch
radius whose vertex normals do not oppose the sample's are fitted three ways, in the sample's frame
(z along its normal, s along its tangents):

- the quadric ``z = a + b.s + s^T C s``: the principal curvatures ``-2 eig(C)`` and directions, which
  say what the patch is (the rules of the estimated walls: sphere-like where both curvatures share a
  sign and the smaller is at least :data:`~mpsshear.geometry.estimated.SPHERICAL_RATIO` of the larger,
  cylinder-like where the smaller is below a tenth of the larger);
- the sphere ``z = a + b.s + k (|s|^2 + z^2) / 2``, and across the least-curved direction ``e`` (the
  axis) the cylinder ``z = a + b s_e + c s_axis + k (s_e^2 + z^2) / 2``: linear in their parameters, and
  exact (zero residual) for vertices on any sphere (cylinder) near the sample, whatever the sample's
  offset from it (a sample on a flat face lies inside the true surface by up to the facets' sag) or
  the tilt of its face's normal. The radius is ``sqrt(1 + |b|^2 - 2 a k) / |k|``, the centre ``-b / k``
  along the tangents and ``1 / k`` along the normal: the curvature is positive where the wall is convex
  toward the fluid (``k < 0``).

A fit is taken only where it explains the patch: its RMS residual at most :data:`RESIDUAL_FRACTION` of
the patch radius and every face of the patch within :data:`FACE_ANGLE` degrees of the fitted surface's
normal. A box's edges and corners are neither: the vertices across an edge have normals at right angles to
the sample's and stay out of its patch, which is then flat (the no_curvature flag of
:mod:`mpsshear.estimators.geometry_walls` stays there, where the samples' normals turn). The sag of the facets
(the deepest face centroid of the patch below the fitted surface) is returned too: where it is a large
fraction of the particle spacing the mesh is too coarse for its curvature (:mod:`mpsshear.geometry.mesh`).
"""

from __future__ import annotations

import numpy as np

from mpsshear.geometry.base import coordinate_frame
from mpsshear.geometry.base import unit as _unit
from mpsshear.geometry.estimated import SPHERICAL_RATIO, _quadric_fit, axis_tangents, grouped_normal_equations
from mpsshear.geometry.rows import _rowdot_rows
from mpsshear.neighbors import Box, pairs_within

__all__ = ["mesh_osculating", "sample_curvature", "RESIDUAL_FRACTION", "FACE_ANGLE", "PATCH_SPACINGS", "PATCH_EDGES"]

#: a sphere or cylinder fit whose RMS residual exceeds this fraction of the patch radius is not the mesh's
#: surface there (vertices on a sphere or cylinder fit to round-off; a linearly subdivided mesh, whose new
#: vertices lie on the chords, to about 1e-3)
RESIDUAL_FRACTION = 0.01
#: [degrees] every face of a patch must lie within this of the fitted surface's normal at its centroid
#: (a smooth mesh's faces turn by half an edge times the curvature: 4.5 degrees on a 40 x 40 sphere)
FACE_ANGLE = 15.0
#: [spacings] the patch radius: about the fit radius, and at least PATCH_EDGES mesh edges
PATCH_SPACINGS = 3.5
#: [mean edge lengths] the least patch radius (a mesh coarser than the spacing needs a wider patch)
PATCH_EDGES = 2.5


def _algebraic(query: np.ndarray, basis: list, z: np.ndarray, n: int):
    """Per-query least squares ``z = sum_j coef_j basis_j`` over the pairs (sorted by ``query``):
    coefficients (n, p) (NaN where fewer pairs than p + 1 or singular) and RMS residual (n,) [m]."""
    p = len(basis)
    gram, rhs = grouped_normal_equations(query, basis, z, n)
    count = np.bincount(query, minlength=n)
    scale = np.sqrt(np.maximum(np.einsum("ijj->ij", gram), 1e-300))
    g = gram / scale[:, :, None] / scale[:, None, :]
    ok = count > p
    coef = np.full((n, p), np.nan)
    if ok.any():
        cond = np.linalg.cond(g[ok])
        good = np.flatnonzero(ok)[cond < 1e10]
        if len(good):
            sol = np.linalg.solve(g[good], (rhs[good] / scale[good])[:, :, None])[:, :, 0]
            coef[good] = sol / scale[good]
    zz = np.bincount(query, z * z, n)
    fitted = np.einsum("ij,ij->i", np.nan_to_num(coef), rhs)
    resid = np.where(np.isfinite(coef[:, 0]), np.sqrt(np.maximum(zz - fitted, 0.0) / np.maximum(count, 1)), np.inf)
    return coef, resid


def _round(coef: np.ndarray, basis_dirs: list, point: np.ndarray, normal: np.ndarray):
    """Centre (n, 3) [m], radius (n,) [m] and curvature (n,) [1/m] of the fitted spheres (circles) with
    ``coef = [a, b_1 .., k]`` and the tangent directions ``basis_dirs`` (each (n, 3)) of the b's."""
    a, k = coef[:, 0], coef[:, -1]
    b = coef[:, 1:1 + len(basis_dirs)]
    with np.errstate(divide="ignore", invalid="ignore"):
        radius = np.sqrt(np.maximum(1.0 + np.sum(b * b, axis=1) - 2.0 * a * k, 0.0)) / np.abs(k)
        centre = point + normal / k[:, None]
        for j, t in enumerate(basis_dirs):
            centre -= (b[:, j] / k)[:, None] * t
    curvature = np.where(np.isfinite(radius) & (radius > 0), -np.sign(k) / radius, 0.0)
    return centre, radius, curvature


def mesh_osculating(point: np.ndarray, normal: np.ndarray, vertices: np.ndarray, vertex_normal: np.ndarray,
                    centroid: np.ndarray, face_normal: np.ndarray, radius: float, *, box: Box | None = None) -> dict:
    """Osculating spheres and cylinders of a 3D mesh at its samples (see the module doc).

    ``point`` (K, 3) [m] samples on the mesh, ``normal`` (K, 3) their unit normals into the fluid;
    ``vertices`` (V, 3) [m] and ``vertex_normal`` (V, 3) the mesh's (oriented like the samples);
    ``centroid`` (T, 3) [m] and ``face_normal`` (T, 3) its faces'; ``radius`` [m] the patch radius.
    Returns a dict of per-sample arrays: ``principal`` (K, 2) [1/m] the principal curvatures (positive
    convex toward the fluid; larger magnitude first: the fitted sphere's or cylinder's where one fits, else
    the quadric's), ``largest`` (K,) [1/m] its largest
    magnitude, ``axis`` (K, 3) its least-curved direction; ``sphere`` (K,) bool with ``sphere_center``
    (K, 3), ``sphere_radius`` (K,), ``sphere_side`` (K,) (+1 fluid outside); ``cylinder`` (K,) bool with
    ``circle_center``, ``circle_radius``, ``circle_side`` and ``tangents`` (K, 2, 3) (swirl, axial) there
    (the coordinate frame elsewhere); ``sag`` (K,) [m] the deepest face centroid of the patch below the
    fitted surface (0 where none fits). NaN (radii, centres) where no sphere or cylinder fits.
    """
    point = np.asarray(point, dtype=float)
    k_n = len(point)
    pairs = pairs_within(vertices, point, radius, box=box)
    agree = _rowdot_rows(np.take(vertex_normal, pairs.index, axis=0), normal, pairs.query) > 0.0
    q, disp = pairs.query[agree], np.asarray(pairs.displacement)[agree]
    coef, _ = _quadric_fit(q, disp, normal, k_n)
    sym = np.empty((k_n, 2, 2))
    sym[:, 0, 0], sym[:, 1, 1] = coef[:, 3], coef[:, 5]
    sym[:, 0, 1] = sym[:, 1, 0] = 0.5 * coef[:, 4]
    evals, evecs = np.linalg.eigh(sym)
    order = np.argsort(-np.abs(evals), axis=1)  # larger magnitude first
    lam = np.take_along_axis(evals, order, axis=1)
    principal = -2.0 * lam
    large, small = np.abs(lam[:, 0]), np.abs(lam[:, 1])
    v = np.take_along_axis(evecs, order[:, None, 1:2], axis=2)[:, :, 0]  # the least-curved direction
    frame = coordinate_frame(normal)
    axis = _unit(v[:, :1] * frame[:, 0] + v[:, 1:] * frame[:, 1])
    across = _unit(np.cross(axis, normal))
    bends = 2.0 * large * radius > 1e-6  # (a flat patch's quadric is round-off)
    spherical = bends & (lam[:, 0] * lam[:, 1] > 0) & (small >= SPHERICAL_RATIO * large)
    cylindrical = bends & (small <= 0.1 * large)

    z = _rowdot_rows(disp, normal, q)
    s1, s2 = _rowdot_rows(disp, frame[:, 0], q), _rowdot_rows(disp, frame[:, 1], q)
    ones = np.ones_like(z)
    c_sph, r_sph = _algebraic(q, [ones, s1, s2, 0.5 * (s1 * s1 + s2 * s2 + z * z)], z, k_n)
    sph_c, sph_r, sph_k = _round(c_sph, [frame[:, 0], frame[:, 1]], point, normal)
    se, sa = _rowdot_rows(disp, across, q), _rowdot_rows(disp, axis, q)
    c_cyl, r_cyl = _algebraic(q, [ones, se, sa, 0.5 * (se * se + z * z)], z, k_n)
    cyl_c, cyl_r, cyl_k = _round(c_cyl[:, [0, 1, 3]], [across], point, normal)

    sphere = spherical & (r_sph <= RESIDUAL_FRACTION * radius) & np.isfinite(sph_r)
    cylinder = cylindrical & ~sphere & (r_cyl <= RESIDUAL_FRACTION * radius) & np.isfinite(cyl_r)
    # the faces of the patch: within FACE_ANGLE of the fitted surface's normal, and their sag below it
    fp = pairs_within(centroid, point, radius, box=box)
    f_ok = _rowdot_rows(np.take(face_normal, fp.index, axis=0), normal, fp.query) > 0.0
    fq, fx = fp.query[f_ok], np.asarray(fp.displacement)[f_ok] + np.take(point, fp.query[f_ok], axis=0)
    fn = np.take(face_normal, fp.index[f_ok], axis=0)
    sag = np.zeros(k_n)
    cos_min = np.cos(np.radians(FACE_ANGLE))
    for use, centre, rad, kappa, ax in ((sphere, sph_c, sph_r, sph_k, None), (cylinder, cyl_c, cyl_r, cyl_k, axis)):
        sel = np.take(use, fq)
        if not sel.any():
            continue
        pq = fq[sel]
        rel = fx[sel] - np.take(centre, pq, axis=0)
        if ax is not None:
            a_q = np.take(ax, pq, axis=0)
            rel -= np.einsum("pd,pd->p", rel, a_q)[:, None] * a_q
        dist = np.linalg.norm(rel, axis=1)
        side = np.sign(np.take(kappa, pq))
        n_fit = side[:, None] * rel / np.maximum(dist, 1e-300)[:, None]
        bent = np.bincount(pq, np.einsum("pd,pd->p", n_fit, fn[sel]) < cos_min, k_n) > 0
        depth = side * (np.take(rad, pq) - dist)  # > 0: the centroid lies behind the fitted surface
        deepest = np.zeros(k_n)
        np.maximum.at(deepest, pq, depth)
        use &= ~bent
        sag = np.where(use, deepest, sag)

    # the fitted sphere's (cylinder's) curvatures where one fits: the quadric's carry its truncation (3 % high
    # over a patch of 0.35 radii)
    principal[sphere] = sph_k[sphere, None]
    principal[cylinder] = np.column_stack([cyl_k[cylinder], np.zeros(int(cylinder.sum()))])
    nan3 = np.full((k_n, 3), np.nan)
    tangents = frame.copy()
    if cylinder.any():
        tangents[cylinder] = axis_tangents(axis[cylinder], normal[cylinder])
    return {"principal": principal, "largest": 2.0 * large, "axis": axis, "sphere": sphere,
            "sphere_center": np.where(sphere[:, None], sph_c, nan3), "sphere_radius": np.where(sphere, sph_r, np.nan),
            "sphere_side": np.where(sphere, np.sign(sph_k), 1.0), "cylinder": cylinder,
            "circle_center": np.where(cylinder[:, None], cyl_c, nan3), "circle_radius": np.where(cylinder, cyl_r, np.nan),
            "circle_side": np.where(cylinder, np.sign(cyl_k), 1.0), "circle_axis": np.where(cylinder[:, None], axis, nan3),
            "tangents": tangents, "sag": sag}


def _thinned(x: np.ndarray, rows: np.ndarray, spacing: float) -> np.ndarray:
    """The ``rows`` of points ``x`` (N, 3) [m], one per cubic cell of side half the ``spacing`` [m] (a mesh
    finer than that: the curvature fits need a few points per spacing, not every vertex)."""
    _, first = np.unique(np.floor(x[rows] / (0.5 * spacing)).astype(np.int64), axis=0, return_index=True)
    return rows[np.sort(first)]


def sample_curvature(points: np.ndarray, faces: np.ndarray, face_unit: np.ndarray, pts: np.ndarray,
                     normal: np.ndarray, spacing: float, *, box: Box | None = None) -> dict:
    """The osculating spheres and cylinders of an oriented 3D mesh (vertices (V, 3), triangles (T, 3),
    unit face normals (T, 3) into the fluid) at its samples (K, 3) with normals (K, 3), as the keyword
    arguments of :class:`~mpsshear.geometry.samples.SurfaceSamples` (:func:`mesh_osculating`,
    over a patch of ``PATCH_SPACINGS`` spacings or ``PATCH_EDGES`` mean edges, whichever is wider)."""
    a, b, c = (points[faces[:, j]] for j in range(3))
    area2 = np.linalg.norm(np.cross(b - a, c - a), axis=1)
    vnormal = np.zeros_like(points)
    for j in range(3):  # a loop over the triangles' corners: area-weighted vertex normals
        np.add.at(vnormal, faces[:, j], face_unit * area2[:, None])
    vnormal /= np.maximum(np.linalg.norm(vnormal, axis=1, keepdims=True), 1e-300)
    edge = np.mean(np.concatenate([np.linalg.norm(b - a, axis=1), np.linalg.norm(c - b, axis=1),
                                   np.linalg.norm(a - c, axis=1)]))
    patch = max(PATCH_SPACINGS * spacing, PATCH_EDGES * float(edge))
    used = _thinned(points, np.unique(faces), spacing)  # (vertices no triangle uses carry no surface)
    centroid = (a + b + c) / 3.0
    faces_used = _thinned(centroid, np.arange(len(faces)), spacing)
    osc = mesh_osculating(pts, normal, points[used], vnormal[used], centroid[faces_used], face_unit[faces_used],
                             patch, box=box)
    return {key: osc[key] for key in ("circle_center", "circle_radius", "circle_side", "circle_axis", "sphere_center",
                                      "sphere_radius", "sphere_side", "tangents", "principal", "sag")}
