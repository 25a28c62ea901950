"""The protocol every wall surface kind implements (plane, cylinder, sphere, mesh).

Conventions (docs/ARCHITECTURE.md): normals are unit vectors pointing INTO the fluid; in 2D the
tangent is ``t = (n_y, -n_x)``; in 3D the tangent plane has the basis ``(t1, t2)`` with
``t2 = n x t1``. Positions are (N, d) [m].

A surface answers, for points (N, d): the signed distance (positive in the fluid) and the unit
normal at each point's foot (:meth:`Surface.signed_distance`), the foot point (:meth:`Surface.foot`),
the tangent frame at a foot normal (:meth:`Surface.frame`), the principal curvatures
(:meth:`Surface.curvatures`), sample points with surface elements (:meth:`Surface.sample_points`),
and a check of its wall particles (:meth:`Surface.check_particles`). The scene and the estimators ask
a surface these and never test which kind it is. A new kind is one module with a subclass and one
line in :mod:`mpsshear.geometry.kinds`.

``surface["key"]`` reads and writes the attribute ``key`` (``surface["kind"]``, ``surface["side"]``):
the dict form these surfaces had before they were classes, kept for callers that index them.
"""

from __future__ import annotations

import numpy as np

__all__ = ["Surface", "RoundSurface", "unit", "coordinate_frame", "continued_frame", "sphere_foot_components",
           "rowdot_table", "along_table"]


def unit(v: np.ndarray) -> np.ndarray:
    """Rows (or a vector) of ``v`` scaled to unit length (zero rows stay zero)."""
    v = np.asarray(v, dtype=float)
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(norm > 0, norm, 1.0)


def coordinate_frame(normal: np.ndarray) -> np.ndarray:
    """Tangent bases (N, d-1, d) at unit normals (N, d): 2D ``t = (n_y, -n_x)``; 3D ``t1`` the
    coordinate axis least aligned with ``n`` made orthogonal to it, ``t2 = n x t1``."""
    normal = np.asarray(normal, dtype=float)
    if normal.shape[1] == 2:
        return np.stack([normal[:, 1], -normal[:, 0]], axis=1)[:, None, :]
    ref = np.eye(3)[np.argmin(np.abs(normal), axis=1)]
    t1 = unit(ref - np.einsum("ij,ij->i", ref, normal)[:, None] * normal)
    t2 = np.cross(normal, t1)
    return np.stack([t1, t2], axis=1)


def continued_frame(tangents: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Tangent bases (P, d-1, d) at foot normals (P, d), continued from nearby bases ``tangents``
    (P, d-1, d) (a wall point's): 2D ``(n_y, -n_x)``; 3D that ``t1`` made orthogonal to the foot
    normal, ``t2 = n x t1`` (so a sample's velocity components are along the same directions as its
    wall point's, whichever coordinate axis that basis was built from)."""
    if normal.shape[1] == 2:
        return np.stack([normal[:, 1], -normal[:, 0]], axis=1)[:, None, :]
    t1 = tangents[:, 0] - np.einsum("pd,pd->p", tangents[:, 0], normal)[:, None] * normal
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    return np.stack([t1, np.cross(normal, t1)], axis=1)


#: pairs per block of :func:`sphere_foot_components` (its scratch columns stay in cache)
FOOT_BLOCK = 16384

#: pairs per block of :func:`rowdot_table` (the gathered table columns stay in cache)
ROW_BLOCK = 16384


def rowdot_table(v: np.ndarray, table: np.ndarray, row: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Row-wise dot products (P,) of vectors v (P, d) with ``table[row]`` ((M, d) table, (P,) rows), column
    by column in blocks of :data:`ROW_BLOCK` pairs (the table's columns gathered into one scratch column in
    cache, no (P, d) or (P,) gathers; the same sums in the same order). ``out`` (P,): written into."""
    n = len(row)
    out = np.empty(n) if out is None else out
    cols = [np.ascontiguousarray(table[:, c]) for c in range(v.shape[1])]
    scratch = np.empty(min(ROW_BLOCK, n))
    for lo in range(0, n, ROW_BLOCK):  # a loop over blocks of pairs
        hi = min(lo + ROW_BLOCK, n)
        at, o, tmp = row[lo:hi], out[lo:hi], scratch[: hi - lo]
        np.multiply(v[lo:hi, 0], np.take(cols[0], at, out=tmp), out=o)
        for c in range(1, v.shape[1]):
            tmp = np.take(cols[c], at, out=tmp)
            tmp *= v[lo:hi, c]
            o += tmp
    return out


def along_table(tangents: np.ndarray, v: np.ndarray, row: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Components (P, k) of v (P, d) along the tangent bases ``tangents[row]`` ((M, k, d) table), by
    :func:`rowdot_table`; ``out`` (P, k): written into."""
    k = tangents.shape[1]
    out = np.empty((k, len(row))).T if out is None else out
    for a in range(k):
        rowdot_table(v, tangents[:, a], row, out=out[:, a])
    return out


def sphere_foot_components(x: np.ndarray, wall: np.ndarray, centre: np.ndarray, radius, side, tangent: np.ndarray,
                           velocity: np.ndarray, out: tuple | None = None, offset: np.ndarray | None = None,
                           velocity_rows: np.ndarray | None = None, along: tuple | None = None):
    """The true distance and the velocity components of samples around spheres, in blocks of pairs.

    ``x`` (P, 3) [m] the samples (Fortran order best; read only); ``wall`` (P,) each sample's row in the
    per-wall tables: ``centre`` (M, 3) [m] (or one (3,)), ``radius`` (M,) [m] and ``side`` (M,) (+1 fluid
    outside, -1 inside; or scalars), ``tangent`` (M, 3) the first (unit) tangent of each wall point;
    ``velocity`` (P, 3) [m/s] relative to the wall. Returns ``d = side (|rel| - radius)`` (P,) [m],
    ``rel = x - centre``, and ``u`` (P, 2) [m/s], the velocity along :func:`continued_frame` at the foot
    normal ``n = side rel / |rel|`` (``t1 = t0 - (t0 . n) n`` normalised, ``t2 = n x t1``), without forming
    the frames: with ``a = t0 . rel``, ``|t1| = sqrt(1 - a^2 / |rel|^2)``,

        u1 = (t0 . v - a (rel . v) / |rel|^2) / |t1|,    u2 = side (rel . (t0 x v)) / (|rel| |t1|)

    (the same numbers as forming the frames, to round-off). ``out``: ``(d, u)`` arrays to write into.
    ``offset`` (P, 3) [m]: the samples are ``x[wall] + offset`` (``x`` then the per-wall table (M, 3) of
    the points they are offset from), formed block by block (the same bits as forming them first).
    ``velocity_rows`` (P,): the samples' velocities are ``velocity[velocity_rows]`` (``velocity`` then a
    table (F, 3), Fortran order best), gathered block by block.
    ``along`` ``(s, tangent2)`` (with ``offset``): also the offsets' components ``s`` (P, 2) [m] along the wall
    points' tangents ``(tangent, tangent2[wall])`` ((M, 3) tables), written into ``s`` in the same pass (the
    same sums in the same order as :func:`along_table`).
    Blocks of :data:`FOOT_BLOCK` pairs: the per-wall gathers and every pass stay in a few scratch columns
    in cache. A sample at a centre (``rel = 0``) gets ``t1 = t0``."""
    n_pairs = len(x) if offset is None else len(offset)
    d, u = (np.empty(n_pairs), np.empty((2, n_pairs)).T) if out is None else out
    centre = np.asarray(centre, dtype=float)
    tables = {"c": [np.ascontiguousarray(centre[:, c]) for c in range(3)] if centre.ndim == 2 else None,
              "t": [np.ascontiguousarray(tangent[:, c]) for c in range(3)],
              "radius": np.asarray(radius, dtype=float) if np.ndim(radius) else None,
              "side": np.asarray(side, dtype=float) if np.ndim(side) else None}
    if tables["side"] is not None and bool(np.all(tables["side"] == 1.0)):
        tables["side"], side = None, 1.0  # every side +1 (fluid outside): the products by it are the identity
    flip = tables["side"] is not None or side != 1.0
    scratch = np.empty((16, min(FOOT_BLOCK, n_pairs)))
    v_cols = None if velocity_rows is None else [velocity[:, c] for c in range(3)]
    s_out, t2_cols = (None, None) if along is None else (along[0], [np.ascontiguousarray(along[1][:, c])
                                                                   for c in range(3)])
    for lo in range(0, n_pairs, FOOT_BLOCK):  # a loop over blocks of pairs
        hi = min(lo + FOOT_BLOCK, n_pairs)
        rows = [row[: hi - lo] for row in scratch]
        r2, a, rv, tv, w, tmp, tmp2 = rows[:7]
        rel, t = rows[7:10], rows[10:13]
        at = wall[lo:hi]
        for c in range(3):  # rel = x - centre, t = the wall point's tangent, gathered per block
            if offset is None:
                x_c = x[lo:hi, c]
            else:  # x = point[wall] + offset, as the caller would form it
                x_c = np.take(x[:, c], at, out=tmp2)
                x_c += offset[lo:hi, c]
            if tables["c"] is None:
                np.subtract(x_c, centre[c], out=rel[c])
            else:
                np.subtract(x_c, np.take(tables["c"][c], at, out=tmp), out=rel[c])
            np.take(tables["t"][c], at, out=t[c])
        if s_out is not None:  # s = (t0 . offset, t1 . offset), t0 already gathered
            for k in range(2):
                o = s_out[lo:hi, k]
                for c in range(3):
                    t_c = t[c] if k == 0 else np.take(t2_cols[c], at, out=tmp)
                    if c == 0:
                        np.multiply(offset[lo:hi, 0], t_c, out=o)
                    else:
                        o += np.multiply(t_c, offset[lo:hi, c], out=tmp2)
        if v_cols is None:
            v = [velocity[lo:hi, c] for c in range(3)]
        else:
            v = [np.take(v_cols[c], velocity_rows[lo:hi], out=rows[13 + c]) for c in range(3)]

        def dot(p, q, res):  # p . q, column by column
            np.multiply(p[0], q[0], out=res)
            for c in (1, 2):
                res += np.multiply(p[c], q[c], out=tmp)

        dot(rel, rel, r2)
        dot(t, rel, a)
        dot(rel, v, rv)
        dot(t, v, tv)
        w[:] = 0.0
        for c, (i, j) in enumerate(((1, 2), (2, 0), (0, 1))):  # rel . (t0 x v): (t0 x v)_c = t_i v_j - t_j v_i
            np.multiply(t[i], v[j], out=tmp)
            tmp -= np.multiply(t[j], v[i], out=tmp2)
            tmp *= rel[c]
            w += tmp
        r = d[lo:hi]
        np.sqrt(r2, out=r)
        r_safe = r
        if not (r2 > 0).all():  # a sample at the centre: rel = 0, so a = rel . v = w = 0 and t1 = t0
            r2[r2 <= 0] = 1.0
            r_safe = np.sqrt(r2)
        norm = tmp2  # |t1| = sqrt(1 - a^2 / r^2)
        np.multiply(a, a, out=norm)
        norm /= r2
        np.subtract(1.0, norm, out=norm)
        np.sqrt(norm, out=norm)
        u0, u1 = u[lo:hi, 0], u[lo:hi, 1]
        np.multiply(a, rv, out=tmp)
        tmp /= r2
        np.subtract(tv, tmp, out=u0)
        u0 /= norm
        np.multiply(r_safe, norm, out=tmp)
        np.divide(w, tmp, out=u1)
        side_b = side if tables["side"] is None else np.take(tables["side"], at, out=tmp)
        if flip:
            u1 *= side_b
        r -= radius if tables["radius"] is None else np.take(tables["radius"], at, out=tmp2)
        if flip:
            r *= side_b  # (side = +-1: exact)
    return d, u


class Surface:
    """Base of the surface kinds. Subclasses set :attr:`kind` and implement :meth:`signed_distance`
    (and :meth:`sample_points` where walls of that kind can be given as geometry only)."""

    #: the case key of the kind (``{"plane": {...}}``)
    kind = ""
    #: the distance is ``(x - point) . normal`` with one normal (a plane): no per-sample geometry needed
    flat = False
    #: the surface curves (every sample needs its own distance and frame; a particle-centred fit ignoring
    #: curvature is flagged no_curvature there)
    curved = False
    #: a wall of this kind may rotate (a plane's rotation is not fitted from its particles)
    may_rotate = True

    # -- dict-style access (the form of older callers) -----------------------------------------
    def __getitem__(self, key: str):
        if key == "kind":
            return self.kind
        try:
            return getattr(self, key)
        except AttributeError:
            raise KeyError(key) from None

    def __setitem__(self, key: str, value) -> None:
        setattr(self, key, value)

    def __contains__(self, key: str) -> bool:
        return key == "kind" or hasattr(self, key)

    def get(self, key: str, default=None):
        return self[key] if key in self else default

    # -- the protocol -------------------------------------------------------------------------
    @property
    def dimension(self) -> int:
        raise NotImplementedError

    def signed_distance(self, x: np.ndarray, *, normals: bool = True, box=None):
        """Signed distance (N,) [m] of points (N, d) (positive in the fluid) and the unit normal (N, d)
        into the fluid at each point's foot (None with ``normals=False`` where not formed)."""
        raise NotImplementedError

    def foot(self, x: np.ndarray, *, box=None) -> np.ndarray:
        """Foot points (N, d) [m] on the surface of points (N, d): ``x - d n``."""
        d, n = self.signed_distance(x, box=box)
        return np.asarray(x, dtype=float) - d[:, None] * n

    def frame(self, normal: np.ndarray) -> np.ndarray:
        """Tangent bases (N, d-1, d) at foot normals (N, d) (:func:`coordinate_frame` unless the kind has
        a natural one)."""
        return coordinate_frame(normal)

    def curvatures(self, x: np.ndarray) -> np.ndarray:
        """Principal curvatures (N, d-1) [1/m] at the feet of points (N, d), positive where the wall is
        convex toward the fluid (the fluid outside a cylinder or sphere); 0 on a plane."""
        x = np.asarray(x, dtype=float)
        return np.zeros((len(x), x.shape[1] - 1))

    def facet_sag(self, x: np.ndarray) -> np.ndarray:
        """How far (N,) [m] the surface's facets lie below the smooth surface they stand for, near points
        (N, d) (a triangle mesh of a curved wall); 0 on exact surfaces."""
        return np.zeros(len(np.asarray(x)))

    @property
    def fit_circle(self) -> tuple[float, float] | None:
        """``(radius [m], side)`` where the fits may use the cylinder variables (steady flow across a
        circular cross-section: ``r^2 tau`` constant), else None."""
        return None

    def orient(self, fluid_position: np.ndarray, band: float) -> None:
        """Fix the fluid side from the fluid particles (F, d) within ``band`` [m] (no-op by default)."""

    def sample_points(self, spacing: float, box, near_fluid: np.ndarray, extent=None):
        """Sample points on the surface (:class:`mpsshear.geometry.samples.SurfaceSamples`) at the
        particle ``spacing`` [m], over the part reached by ``near_fluid`` (F, d) [m]; ``extent`` a plane's."""
        raise NotImplementedError(f"a {self.kind} wall cannot be given as geometry only")

    def fluid_candidates(self, fluid_position: np.ndarray, search_radius: float, box) -> np.ndarray | None:
        """Indices of the fluid (F, d) whose distances a geometry wall measures (None: all)."""
        return None

    def remember_fluid(self, fluid_particle: np.ndarray, distance: np.ndarray, normal: np.ndarray) -> None:
        """Keep the distances (F,) [m] and foot normals (F, d) of a scene's fluid particles (F,) where the
        kind's distances are costly (a mesh); no-op by default."""

    def sample_geometry(self, x: np.ndarray, fluid: np.ndarray, offset: np.ndarray, normal: np.ndarray,
                        tangents: np.ndarray):
        """Per fluid sample: its true signed distance (P,) [m] and the tangent frame (P, d-1, d) at its
        own foot point. ``x`` (P, d) [m] the samples, ``fluid`` (P,) their index in the scene's fluid,
        ``offset`` (P, d) [m] from their wall point, ``normal`` (P, d) and ``tangents`` (P, d-1, d) the
        wall point's."""
        d, n = self.signed_distance(x)
        return d, self.frame(n)

    def sample_components(self, x: np.ndarray | None, fluid: np.ndarray, wall: np.ndarray, point: np.ndarray,
                          normal: np.ndarray, tangents: np.ndarray, velocity: np.ndarray, *,
                          offset: np.ndarray | None = None, out: tuple | None = None,
                          velocity_rows: np.ndarray | None = None, along: np.ndarray | None = None):
        """Per fluid sample: its true signed distance (P,) [m] and its velocity components (P, d-1) [m/s]
        along the frame at its own foot point (:meth:`sample_geometry`'s frame). ``x`` (P, d) [m] the
        samples, ``fluid`` (P,) their index in the scene's fluid, ``wall`` (P,) their wall point's row in
        the per-wall tables ``point`` (M, d) [m], ``normal`` (M, d), ``tangents`` (M, d-1, d); ``velocity``
        (P, d) [m/s] relative to the wall's motion. A kind may answer without forming the frames.
        ``x`` None: the samples are ``point[wall] + offset`` (``offset`` (P, d) [m]; a kind may read them
        without forming them). ``out``: ``(d, u)`` arrays a kind may write into (the caller reads the
        arrays returned). ``velocity_rows`` (P,): the velocities are ``velocity[velocity_rows]`` (``velocity``
        a table (F, d)), for a kind to gather as it reads them. ``along`` (P, d-1) (with ``offset``): written
        with the offsets' components along the wall points' tangents (:func:`along_table`; a kind may form
        them in its own pass, the same numbers)."""
        if along is not None:
            along_table(tangents, offset, wall, out=along)
        if x is None:
            x = np.take(point, wall, axis=0) + offset
        if velocity_rows is not None:
            velocity = np.take(velocity, velocity_rows, axis=0)
        w_point = np.take(point, wall, axis=0)
        d, t = self.sample_geometry(x, fluid, x - w_point, np.take(normal, wall, axis=0),
                                    np.take(tangents, wall, axis=0))
        u = np.empty((t.shape[1], len(d))).T
        for k in range(t.shape[1]):  # a loop over tangents, then axes: row-wise dots column by column
            col = u[:, k]
            np.multiply(t[:, k, 0], velocity[:, 0], out=col)
            for c in range(1, velocity.shape[1]):
                col += t[:, k, c] * velocity[:, c]
        return d, u

    def check_particles(self, points: np.ndarray, where: str) -> None:
        """Refuse (EstimatorError with ``where`` and the fix) a surface its facing wall particles
        ``points`` (N, d) [m] contradict beyond the distance checks every kind gets (no-op by default)."""

    def shift_hint(self, shift: float) -> str:
        """How to move the declared surface by ``shift`` [m] along its normal into the fluid."""
        return "correct the surface"

    def surface_elements(self, point: np.ndarray, element: np.ndarray) -> np.ndarray:
        """Surface elements (N,) [m or m^2] of foot points ``point`` (N, d) on this surface, from the
        neighbour-distance ones ``element`` (N,) of :func:`mpsshear.geometry.rows.surface_elements`
        (2D circles: chords -> arcs; a sphere: its Voronoi cells); unchanged by default."""
        return element


class RoundSurface(Surface):
    """A surface at the distance ``radius`` [m] from a centre set (a cylinder's axis, a sphere's centre):
    subclasses give :meth:`_radial`; ``side`` is +1 when the fluid is outside, -1 inside (:meth:`orient`)."""

    curved = True
    radius: float
    side: float = 1.0

    def _radial(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Offsets (N, d) [m] of points (N, d) from their nearest centre point, and their lengths (N,)."""
        raise NotImplementedError

    def fluid_side(self, fluid_position: np.ndarray, band: float) -> float:
        """+1 if the fluid (F, d) within ``band`` [m] of the surface lies outside it, else -1."""
        _, rho = self._radial(fluid_position)
        near = np.abs(rho - self.radius) < band
        gap = rho[near] - self.radius if near.any() else rho - self.radius
        return 1.0 if np.median(gap) >= 0 else -1.0

    def orient(self, fluid_position: np.ndarray, band: float) -> None:
        self.side = self.fluid_side(fluid_position, band) if len(fluid_position) else 1.0

    def signed_distance(self, x: np.ndarray, *, normals: bool = True, box=None):
        """Exact: ``side (rho - radius)`` with ``rho`` the distance from the centre set; the normal the unit
        offset from it (times ``side``)."""
        rel, rho = self._radial(x)
        e_r = rel / np.where(rho > 0, rho, 1.0)[:, None]
        return self.side * (rho - self.radius), self.side * e_r

    def shift_hint(self, shift: float) -> str:
        return f"set the {self.kind} radius to {self.radius + self.side * shift:.6g} m"
