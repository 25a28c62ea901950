"""Wall meshes: reading, orientation, area-uniform sample points, exact distances (pyvista/VTK).

A wall named by ``"surface": {"mesh": PATH}`` (VTK/VTP/STL/OBJ, anything :func:`pyvista.read`
reads) is a triangle mesh in 3D, a line mesh in 2D (a 3D triangle mesh in a 2D case is sliced at
z = 0, as solvers export their 2D rigid bodies as extruded solids). Per frame: a ``{frame}`` in
the path is replaced by the snapshot's file number, and a path named like a solver's per-frame
file (``rb_data_0_12.vtk``: a stem ending in ``_<digits>``) is swapped for the sibling with the
snapshot's number when that file exists.

- Normals: the faces' own (pyvista cell normals; segment normals in 2D), made consistent over
  each connected piece and turned into the fluid (the side where the fluid within 3 spacings of
  the piece's samples lies); a one-sided wall per piece.
- Sample points: 3D, every triangle of area A is cut into ``m^2`` similar triangles with
  ``m = max(1, round(sqrt(A) / h))`` (h the spacing), one sample at each one's centroid with
  weight ``A / m^2``; 2D, every polyline of length L into ``max(1, round(L / h))`` equal arcs,
  each with an osculating circle (through the polyline an arc of 2 h either side; none where the
  polyline is straight or turns by more than 45 degrees), so that a curved line mesh gets the
  estimators' curved fit, as a declared cylinder does.
  The weights sum to the mesh's area (length) exactly. A 3D mesh finer than h (over 10 % more
  samples than area / h^2) has its samples merged by cubic cells whose side is tuned to leave
  about area / h^2 of them (the count moves in steps with the side: measured 4-9 % below on
  narrow periodic cylinders 6 h deep): each cell's area-weighted centroid projected onto the
  mesh, with the normal there and the cell's summed area as weight.
- Distances: :class:`vtk.vtkDistancePolyDataFilter` (signed, with the direction to the closest
  point) against the oriented triangles; a 2D line mesh is extruded along z into a ribbon, whose
  distance from points at z = 0 is the distance to the lines. Positive in the fluid. The foot
  normal of a point is along the direction to its closest point (the gradient of the distance).
  Measured once per fluid particle of a wall's scene; a pair whose fluid particle's closest point
  lies on another face across a corner (foot normal over 45 degrees from the sample's: a tank's
  concave corner) measures to the sample's own tangent plane instead.
- Curvature: 2D line meshes get osculating circles (the curved fit, as declared cylinders); 3D
  meshes get osculating spheres and cylinders fitted to their own vertices around each sample, over
  a patch of 3.5 spacings (at least 2.5 mean edges) (:mod:`mpsshear.geometry.mesh_curvature`: the
  quadric's principal curvatures say sphere-like, cylinder-like or neither, as for estimated walls;
  the sphere and cylinder fits are exact for vertices on one). They reach the estimators in the form
  of the estimated walls' (``SurfaceSamples.sphere_*``, ``circle_*`` with the axis and the (swirl,
  axial) frame), so the fits treat them alike: the mean-curvature coupling of a sphere, the cylinder
  variables. Kept where the samples' normals turn within the search radius (flat parts as before, bit
  for bit); an edge, corner or saddle fits neither and keeps the soft ``no_curvature``. Measured
  (benchmarks/measure_mesh_sphere.py, Stokes sphere a/l0 = 10, seeds 0-2, default method, viscous
  drag): pv.Sphere 200 x 200 -12.25 % -> +0.12 %, 40 x 40 -12.32 % -> +0.22 % (declared sphere
  +0.14 %); faceted Taylor-Couette cylinders at resolution 10: the plain quadratic's 6 % / 3 %
  truncation gone (within 1.2 sag / h of the exact shear). Facets sagging more than 0.2 spacings below
  the fitted surface (:meth:`MeshSurface.facet_sag`) make the mesh too coarse for its curvature: those
  samples are flagged ``surface_offset`` with one warning (12 x 12 at a/l0 = 10, sag 0.34 h: -3.5 %).
"""

from __future__ import annotations

import re
from functools import lru_cache
from pathlib import Path

import numpy as np

from mpsshear.errors import InputError
from mpsshear.geometry.base import Surface, continued_frame
from mpsshear.geometry.mesh_curvature import sample_curvature
from mpsshear.geometry.samples import SurfaceSamples
from mpsshear.neighbors import Box, near_mask, pairs_within

__all__ = ["read_wall_mesh", "mesh_surface", "MeshSurface", "frame_mesh", "ORIENT_BAND", "OTHER_FACE_COS"]

#: [spacings] the fluid within this distance of a piece's samples decides which side is wet
ORIENT_BAND = 3.0
#: a 3D mesh with this fraction more samples than area / h^2 (faces finer than the spacing) gets them merged
CLUSTER_EXCESS = 0.1
#: a fluid particle whose foot normal is more than 45 degrees from a sample's normal has its closest point
#: on another face (across a corner): that pair measures to the sample's own tangent plane instead
OTHER_FACE_COS = float(np.cos(np.radians(45.0)))
#: samples per connected piece that vote on its orientation
ORIENT_SAMPLES = 256
_FRAME = re.compile(r"^(.*_)(\d+)$")


def _frame_number(frame_file: str | None) -> int | None:
    if not frame_file:
        return None
    m = re.search(r"(\d+)$", Path(frame_file).stem)
    return int(m.group(1)) if m else None


def frame_mesh(path: str, frame_file: str | None) -> str:
    """The mesh file of the snapshot ``frame_file`` (see the module doc for the per-frame rules)."""
    number = _frame_number(frame_file)
    if "{frame}" in path:
        if number is None:
            raise InputError(f"wall mesh {path}: '{{frame}}' needs the snapshot's file number, but "
                             f"{frame_file or 'the snapshot'} has none; name the mesh file directly")
        return path.replace("{frame}", str(number))
    p = Path(path)
    m = _FRAME.match(p.stem)
    if m and number is not None:
        sibling = p.with_name(f"{m.group(1)}{number}{p.suffix}")
        if sibling.is_file():
            return str(sibling)
    return path


@lru_cache(maxsize=16)
def _read(path: str, mtime: float, dimension: int):
    import pyvista as pv

    try:
        mesh = pv.read(path)
    except Exception as error:  # noqa: BLE001 - any reader failure is the user's file
        raise InputError(f"{path}: the wall mesh cannot be read ({type(error).__name__}: {error}); give a "
                         "VTK/VTP/STL/OBJ surface") from None
    surf = mesh.extract_surface() if not isinstance(mesh, pv.PolyData) else mesh
    if dimension == 3:
        tri = surf.triangulate()
        faces = tri.faces.reshape(-1, 4) if tri.n_cells and tri.faces.size else np.zeros((0, 4), int)
        faces = faces[faces[:, 0] == 3][:, 1:]
        if not len(faces):
            raise InputError(f"{path}: the wall mesh has no triangles or polygons; a 3D wall needs a surface mesh")
        return np.asarray(tri.points, dtype=float), faces
    lines = surf
    if not surf.n_lines and surf.n_cells:
        lines = surf.slice(normal="z", origin=(0.0, 0.0, 0.0))  # an extruded 2D body: its section
    if not lines.n_lines:
        raise InputError(f"{path}: the wall mesh has no lines (nor a surface crossing z = 0); a 2D wall needs a "
                         "line mesh in the x-y plane")
    lines = lines.strip(join=True)  # consistent direction along each polyline
    cells = lines.lines
    segs, piece, k, c = [], [], 0, 0
    while k < len(cells):  # a loop over polylines (a handful), not particles
        n = int(cells[k])
        ids = cells[k + 1:k + 1 + n]
        segs.append(np.column_stack([ids[:-1], ids[1:]]))
        piece.append(np.full(n - 1, c))
        k += n + 1
        c += 1
    points = np.asarray(lines.points, dtype=float)[:, :2]
    segs, piece = np.concatenate(segs), np.concatenate(piece)
    length = np.linalg.norm(points[segs[:, 1]] - points[segs[:, 0]], axis=1)
    keep = length > 1e-12 * max(float(np.ptp(points, axis=0).max()), 1e-300)  # repeated vertices: no segment
    return points, (segs[keep], piece[keep])


def read_wall_mesh(path: str, dimension: int):
    """3D: ``(points (V, 3), triangles (T, 3))``; 2D: ``(points (V, 2), (segments (S, 2), polyline (S,)))``."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{path}: wall mesh not found; give the mesh path in walls[*].surface.mesh (relative to "
                         "the case file or the data folder) or --wall-mesh NAME:PATH")
    return _read(str(p), p.stat().st_mtime, int(dimension))


def _pieces_3d(faces: np.ndarray, n_points: int) -> np.ndarray:
    """Connected piece (T,) of every triangle (triangles sharing a vertex)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    t = len(faces)
    rows = np.repeat(np.arange(t), 3)
    graph = coo_matrix((np.ones(3 * t), (rows, faces.ravel())), shape=(t, n_points)).tocsr()
    _, labels = connected_components(graph @ graph.T, directed=False)
    return labels


def _consistent(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Triangles reordered to one orientation over each connected piece (vtkPolyDataNormals)."""
    import pyvista as pv

    cells = np.column_stack([np.full(len(faces), 3), faces]).ravel()
    pd = pv.PolyData(points, cells).compute_normals(cell_normals=True, point_normals=False, consistent_normals=True,
                                                    auto_orient_normals=False, split_vertices=False,
                                                    non_manifold_traversal=True)
    return np.array(pd.faces.reshape(-1, 4)[:, 1:])


def _subdivide(points: np.ndarray, faces: np.ndarray, spacing: float):
    """Centroids (K, 3), face (K,), weight (K,) of the m x m subdivision of every triangle."""
    a, b, c = (points[faces[:, j]] for j in range(3))
    cross = np.cross(b - a, c - a)
    area = 0.5 * np.linalg.norm(cross, axis=1)
    m = np.maximum(1, np.rint(np.sqrt(area) / spacing)).astype(int)
    out_p, out_f, out_w = [], [], []
    for mm in np.unique(m):  # a loop over subdivision levels, each vectorised over its triangles
        sel = np.flatnonzero(m == mm)
        i, j = np.meshgrid(np.arange(mm), np.arange(mm), indexing="ij")
        up = (i + j <= mm - 1)
        down = (i + j <= mm - 2)
        bary = np.concatenate([np.column_stack([i[up] + 1 / 3, j[up] + 1 / 3]),
                               np.column_stack([i[down] + 2 / 3, j[down] + 2 / 3])]) / mm  # (mm^2, 2)
        pts = (a[sel, None, :] + bary[None, :, 0, None] * (b - a)[sel, None, :]
               + bary[None, :, 1, None] * (c - a)[sel, None, :])
        out_p.append(pts.reshape(-1, 3))
        out_f.append(np.repeat(sel, len(bary)))
        out_w.append(np.repeat(area[sel] / mm**2, len(bary)))
    return np.concatenate(out_p), np.concatenate(out_f), np.concatenate(out_w), cross / np.maximum(2 * area, 1e-300)[:, None]


def _orient_signs(sample_point, sample_normal, sample_piece, n_pieces, fluid_pos, spacing, box):
    """+1 or -1 per piece: the sign that turns its normals toward the fluid near its samples (at most
    about ORIENT_SAMPLES samples of each piece vote, each with the fluid within ORIENT_BAND spacings)."""
    count = np.bincount(sample_piece, minlength=n_pieces)
    order = np.argsort(sample_piece, kind="stable")
    rank = np.empty(len(order), dtype=np.int64)
    rank[order] = np.arange(len(order)) - np.repeat(np.cumsum(count) - count, count)
    vote = np.flatnonzero(rank % np.maximum(1, count // ORIENT_SAMPLES)[sample_piece] == 0)
    points, normals, piece = sample_point[vote], sample_normal[vote], sample_piece[vote]
    band = ORIENT_BAND * spacing
    near = fluid_pos[near_mask(fluid_pos, points, band, box=box)]
    pairs = pairs_within(near, points, band, box=box)
    q = pairs.query
    side = np.einsum("pd,pd->p", np.asarray(pairs.displacement), normals[q])
    score = np.bincount(piece[q], weights=np.sign(side), minlength=n_pieces)
    return np.where(score < 0, -1.0, 1.0)


def mesh_surface(path: str, dimension: int, fluid_pos: np.ndarray, spacing: float, *, box: Box) -> "MeshSurface":
    """A wall mesh as a :class:`MeshSurface`: oriented into the fluid, with its sample points
    (``samples``, a :class:`~mpsshear.geometry.samples.SurfaceSamples`) and the VTK triangles
    (``polydata``) its distances are measured against."""
    import pyvista as pv

    points, cells = read_wall_mesh(path, dimension)
    if dimension == 3:
        faces = _consistent(points, cells)
        pts, face, weight, unit = _subdivide(points, faces, spacing)
        piece = _pieces_3d(faces, len(points))
        sign = _orient_signs(pts, unit[face], piece[face], piece.max() + 1, fluid_pos, spacing, box)
        flip = sign[piece] < 0
        faces[flip] = faces[flip][:, ::-1]
        unit[flip] *= -1.0
        normal = unit[face]
        circle = {}
        poly = pv.PolyData(points, np.column_stack([np.full(len(faces), 3), faces]).ravel())
    else:
        segs, piece = cells
        a, b = points[segs[:, 0]], points[segs[:, 1]]
        length = np.linalg.norm(b - a, axis=1)
        e = (b - a) / np.maximum(length, 1e-300)[:, None]
        unit = np.column_stack([e[:, 1], -e[:, 0]])  # the ribbon's face normal (e x z)
        parts = [_polyline_samples(a, b, length, unit, np.flatnonzero(piece == p), spacing)
                 for p in range(piece.max() + 1)]  # a loop over polylines (a handful)
        pts, seg, weight, center, rad = (np.concatenate(c) for c in zip(*parts))
        sign = _orient_signs(pts, unit[seg], piece[seg], piece.max() + 1, fluid_pos, spacing, box)
        flip = sign[piece] < 0
        segs = np.where(flip[:, None], segs[:, ::-1], segs)
        unit[flip] *= -1.0
        normal = unit[seg]
        # +1 where the normal points away from the circle's centre (the fluid outside it)
        circle = dict(circle_center=center, circle_radius=rad,
                      circle_side=np.where(np.einsum("kd,kd->k", pts - center, normal) >= 0, 1.0, -1.0))
        poly = _ribbon(points, segs)
        unit = np.column_stack([np.concatenate([unit, unit]), np.zeros(2 * len(unit))])  # per ribbon triangle
    surface = MeshSurface(str(path), dimension, poly, unit)
    target = weight.sum() / spacing ** (dimension - 1)
    if dimension == 3 and len(pts) > (1.0 + CLUSTER_EXCESS) * target:
        pts, normal, weight = _cluster(surface, pts, weight, spacing, target)
    if dimension == 3:
        circle = sample_curvature(points, faces, unit, pts, normal, spacing, box=box)
    surface.samples = SurfaceSamples(pts[:, :dimension].copy(), normal[:, :dimension].copy(), weight, **circle)
    return surface


def _cluster(surface: dict, pts: np.ndarray, weight: np.ndarray, spacing: float, target: float):
    """Samples of a mesh finer than the spacing merged by cubic cells (side tuned, a few tries, so
    that about ``target`` = area / h^2 remain): each cell's area-weighted centroid projected onto the
    mesh (VTK), with the normal there and the cell's summed area. Returns (points, normals, weights)."""
    lo = pts.min(axis=0)

    def cells(side):
        _, label = np.unique(np.floor((pts - lo) / side).astype(np.int64), axis=0, return_inverse=True)
        label = label.ravel()
        return int(label.max()) + 1, label

    # the count jumps with the side (whole cells across a narrow wall): a secant guess, then a scan
    # of sides around it, keeping the closest count
    side = spacing
    best = None
    for _ in range(3):
        count, label = cells(side)
        best = min(best or (count, label, side), (count, label, side), key=lambda c: abs(c[0] / target - 1))
        side *= np.sqrt(count / target)
    guess = best[2]
    for f in np.linspace(0.85, 1.15, 13):
        if abs(best[0] / target - 1) <= 0.01:
            break
        count, label = cells(guess * f)
        if abs(count / target - 1) < abs(best[0] / target - 1):
            best = (count, label, guess * f)
    count, label, _ = best
    w = np.bincount(label, weights=weight, minlength=count)
    centre = np.column_stack([np.bincount(label, weights=weight * pts[:, k], minlength=count) for k in range(3)]) / w[:, None]
    dist, normal = surface.signed_distance(centre)
    return centre - dist[:, None] * normal, normal, w


def _polyline_samples(a, b, length, unit, idx, spacing):
    """Samples of one polyline (its segments ``idx`` in order): ``round(L / h)`` equal arcs of its
    total length L; each sample's segment, weight, and osculating circle (centre, radius; NaN where
    flat or at a corner), the circle through the polyline's points an arc of 2 h either side."""
    cum = np.concatenate([[0.0], np.cumsum(length[idx])])
    total = cum[-1]
    closed = bool(np.allclose(a[idx[0]], b[idx[-1]], rtol=0.0, atol=1e-9 * max(total, 1e-300)))
    n = max(1, int(round(total / spacing)))
    s = (np.arange(n) + 0.5) * total / n

    def at(arc):
        arc = np.mod(arc, total) if closed else np.clip(arc, 0.0, total)
        k = np.clip(np.searchsorted(cum, arc, side="right") - 1, 0, len(idx) - 1)
        frac = (arc - cum[k]) / np.maximum(length[idx[k]], 1e-300)
        return a[idx[k]] + frac[:, None] * (b[idx[k]] - a[idx[k]]), idx[k]

    p0, seg = at(s)
    # the circle through three mesh vertices (on the true wall for an inscribed polygon): the one nearest
    # the sample and those nearest an arc of 2 h either side (at least one vertex apart)
    verts = np.concatenate([a[idx[:1]], b[idx]])
    nv = len(verts) - 1 if closed else len(verts)

    def vertex(arc):  # nearest vertex number to an arc length (unwrapped around a closed polyline)
        turns = np.floor(arc / total) if closed else 0.0
        at_arc = np.mod(arc, total) if closed else arc
        return np.rint(np.interp(at_arc, cum, np.arange(len(cum))) + turns * nv).astype(int)

    reach = 2.0 * spacing
    k0 = vertex(s)
    km = np.minimum(vertex(s - reach), k0 - 1)
    kp = np.maximum(vertex(s + reach), k0 + 1)
    if closed:
        km, kp, k0 = np.mod(km, nv), np.mod(kp, nv), np.mod(k0, nv)
        ends = (np.mod(kp - km, nv) < 2) | (km == kp)
    else:
        ends = (km < 0) | (kp > nv - 1) | (s - reach < 0) | (s + reach > total)
        km, kp = np.clip(km, 0, nv - 1), np.clip(kp, 0, nv - 1)
    pm, pv0, pp = verts[km], verts[k0], verts[kp]
    seg_m = idx[np.clip(km, 0, len(idx) - 1)]
    seg_p = idx[np.clip(kp - 1, 0, len(idx) - 1)]
    # circumcircle of (pm, p0, pp)
    q = pv0  # circumcircle of (pm, q, pp), in coordinates relative to q (no cancellation)
    u, w = pm - q, pp - q
    d = 2.0 * (u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0])
    uu, ww = np.sum(u * u, axis=1), np.sum(w * w, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        cx = (w[:, 1] * uu - u[:, 1] * ww) / d
        cy = (u[:, 0] * ww - w[:, 0] * uu) / d
    center = q + np.column_stack([cx, cy])
    rad = np.hypot(cx, cy)
    turn = np.einsum("kd,kd->k", unit[seg_m], unit[seg_p])  # cos of the turn across the three points
    flat = ~np.isfinite(rad) | (rad > 1e6 * spacing) | (turn < np.cos(np.radians(45.0))) | ends
    center[flat] = np.nan
    rad[flat] = np.nan
    return p0, seg, np.full(n, total / n), center, rad


def _ribbon(points2: np.ndarray, segs: np.ndarray):
    """The 2D segments (S, 2) extruded along z far beyond the mesh's size: a triangle strip per
    segment whose face normal is (e_y, -e_x, 0) for a segment along e."""
    import pyvista as pv

    span = float(np.ptp(points2, axis=0).max()) + 1.0
    z = 100.0 * span
    v = len(points2)
    lo = np.column_stack([points2, np.full(v, -z)])
    hi = np.column_stack([points2, np.full(v, z)])
    a, b = segs[:, 0], segs[:, 1]
    tri = np.concatenate([np.column_stack([a, b, b + v]), np.column_stack([a, b + v, a + v])])
    return pv.PolyData(np.concatenate([lo, hi]), np.column_stack([np.full(len(tri), 3), tri]).ravel())


def _wrap(x: np.ndarray, box: Box | None) -> np.ndarray:
    if box is None or not box.periodic.any():
        return x
    x = np.array(x, dtype=float, copy=True)
    for k in np.flatnonzero(box.periodic):
        x[:, k] = box.lower[k] + np.mod(x[:, k] - box.lower[k], box.length[k])
    return x


class MeshSurface(Surface):
    """A wall mesh (see the module doc): ``path``, ``dimension``, the oriented VTK ``polydata`` (a 2D line
    mesh as its ribbon), ``cell_normal`` (per cell, into the fluid), ``samples`` (its sample points) and,
    once a scene is built on it, the VTK distance and foot normal of every fluid particle of that scene
    (``fluid_distance`` (F,), ``fluid_normal`` (F, d), by the scene's fluid index)."""

    kind = "mesh"

    def __init__(self, path: str, dimension: int, polydata, cell_normal: np.ndarray):
        self.path = path
        self._dimension = dimension
        self.polydata = polydata
        self.cell_normal = cell_normal
        self.samples: SurfaceSamples | None = None
        self.fluid_distance: np.ndarray | None = None
        self.fluid_normal: np.ndarray | None = None

    @property
    def dimension(self) -> int:
        return self._dimension

    def signed_distance(self, x: np.ndarray, *, normals: bool = True, box: Box | None = None):
        """Signed distance (N,) [m] of points (N, d) to the oriented mesh (positive in the fluid), by VTK,
        and the unit normal (N, d) at each point's closest point (None with ``normals=False``); periodic
        axes wrapped into the box first (the mesh spans the box)."""
        import pyvista as pv
        import vtk

        dim = self._dimension
        x = _wrap(np.asarray(x, dtype=float), box)
        if not len(x):
            return np.zeros(0), (np.zeros((0, dim)) if normals else None)
        x3 = x if dim == 3 else np.column_stack([x, np.zeros(len(x))])
        filt = vtk.vtkDistancePolyDataFilter()
        filt.SetInputData(0, pv.PolyData(x3))
        filt.SetInputData(1, self.polydata)
        filt.SignedDistanceOn()
        filt.ComputeSecondDistanceOff()
        if normals:
            filt.ComputeDirectionOn()
        filt.Update()
        out = pv.wrap(filt.GetOutput())
        dist = np.asarray(out.point_data["Distance"], dtype=float).copy()
        if not normals:
            return dist, None
        # the direction points from x to its closest point: into the fluid is its opposite where d > 0
        n = -np.sign(dist)[:, None] * np.asarray(out.point_data["Direction"], dtype=float)[:, :dim]
        on = np.flatnonzero(np.abs(dist) <= 1e-12 * max(1.0, float(np.abs(x3).max())))
        if len(on):  # on the surface the direction is undefined: the closest face's normal
            n[on] = self.cell_normal[np.atleast_1d(self.polydata.find_closest_cell(x3[on]))][:, :dim]
        return dist, n / np.linalg.norm(n, axis=1, keepdims=True)

    def curvatures(self, x: np.ndarray) -> np.ndarray:
        """Principal curvatures (N, d-1) [1/m] at the points (N, d): those fitted at the nearest sample
        (3D: :mod:`mpsshear.geometry.mesh_curvature`; 2D: its osculating circle's), 0 where flat."""
        from scipy.spatial import cKDTree

        x = np.asarray(x, dtype=float)
        smp = self.samples
        if smp is None or not len(smp.point) or not len(x):
            return np.zeros((len(x), self._dimension - 1))
        _, near = cKDTree(smp.point).query(x)
        if smp.principal is not None:
            return np.nan_to_num(smp.principal[near])
        k = np.where(np.isfinite(smp.circle_radius), smp.circle_side / smp.circle_radius, 0.0)
        return k[near][:, None]

    def facet_sag(self, x: np.ndarray) -> np.ndarray:
        """The sag [m] of the facets at the sample nearest each point (N, d): the deepest face centroid of its
        patch below the fitted sphere or cylinder (3D; 0 where none fits, and in 2D)."""
        from scipy.spatial import cKDTree

        x = np.asarray(x, dtype=float)
        smp = self.samples
        if smp is None or smp.sag is None or not len(smp.point) or not len(x):
            return np.zeros(len(x))
        return smp.sag[cKDTree(smp.point).query(x)[1]]

    def sample_points(self, spacing: float, box, near_fluid: np.ndarray, extent=None) -> SurfaceSamples:
        """The mesh's own samples (area-uniform, made when it was read)."""
        return self.samples

    def fluid_candidates(self, fluid_position: np.ndarray, search_radius: float, box) -> np.ndarray:
        """The fluid within ``search_radius`` [m] of a sample (VTK distances are costly)."""
        return np.flatnonzero(near_mask(fluid_position, self.samples.point, search_radius, box=box))

    def remember_fluid(self, fluid_particle: np.ndarray, distance: np.ndarray, normal: np.ndarray) -> None:
        self.fluid_distance, self.fluid_normal = distance, normal

    def sample_geometry(self, x, fluid, offset, normal, tangents):
        """The fluid particle's VTK distance and foot normal (:meth:`remember_fluid`, by ``fluid`` index),
        except where that foot lies on another face across a corner (foot normal more than 45 degrees from
        the sample's ``normal``): there the distance to the sample's own tangent plane, ``offset . normal``,
        and the sample's ``tangents``. Elsewhere the frame continues the sample's (:func:`continued_frame`)."""
        d = np.take(self.fluid_distance, fluid)
        foot = np.take(self.fluid_normal, fluid, axis=0)
        other = np.flatnonzero(np.einsum("pd,pd->p", foot, normal) < OTHER_FACE_COS)
        if len(other):
            d[other] = np.einsum("pd,pd->p", offset[other], normal[other])
            foot[other] = normal[other]
        t = continued_frame(tangents, foot)
        if len(other) and foot.shape[1] == 3:
            t[other] = tangents[other]
        return d, t
