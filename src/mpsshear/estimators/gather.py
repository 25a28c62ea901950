"""The fluid samples every estimator fits, gathered around wall points (:func:`gather`).

For a set of wall points and a search radius: the normal distance ``d`` of each fluid sample to the
wall surface, tangential coordinates ``s`` and the tangential velocity ``u`` relative to the wall's
rigid motion, all as flat pair arrays (:class:`Samples`). On a curved surface (a declared cylinder,
sphere or mesh, an estimated wall's osculating circle or cylinder) ``d`` is the sample's true distance
to the surface and ``u`` is along the tangent frame at the sample's own foot point (the surface
answers both: :meth:`mpsshear.geometry.Surface.sample_geometry`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mpsshear import geometry
from mpsshear.estimators.scene import Scene
from mpsshear.neighbors import finite_rows, near_mask, take_rows

__all__ = ["Samples", "gather"]


@dataclass
class Samples:
    """Fluid samples around a set of wall particles, as flat pair arrays (P pairs).

    ``wall`` (P,) index into the scene's wall particles; ``fluid`` (P,) index into the scene's fluid;
    ``d`` (P,) [m] normal distance to the wall surface (positive in the fluid); ``s`` (P, d-1) [m]
    tangential coordinates along the wall particle's tangents; ``u`` (P, d-1) [m/s] velocity
    relative to the wall's rigid motion, along the tangents at the sample's own foot point;
    ``distance`` (P,) [m] from the search centre; ``displacement`` (P, d) [m]; ``rho`` (P,) [m]
    the sample's distance from the axis of a declared cylinder wall (NaN on other walls).
    """

    wall: np.ndarray
    fluid: np.ndarray
    d: np.ndarray
    s: np.ndarray
    u: np.ndarray
    distance: np.ndarray
    displacement: np.ndarray
    rho: np.ndarray


def _rowdot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot products (P,) of (P, d) arrays, column by column (faster than einsum for small d)."""
    out = a[:, 0] * b[:, 0]
    for c in range(1, a.shape[1]):
        out += a[:, c] * b[:, c]
    return out


def _along(t: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Components (P, k) of vectors v (P, d) along tangent bases t (P, k, d)."""
    return np.stack([_rowdot(t[:, k], v) for k in range(t.shape[1])], axis=1)


def _rowdot_table(v: np.ndarray, table: np.ndarray, row: np.ndarray) -> np.ndarray:
    """Row-wise dot products (P,) of vectors v (P, d) with ``table[row]`` ((M, d) table, (P,) rows),
    column by column without the (P, d) gather of the table."""
    out = v[:, 0] * np.take(table[:, 0], row)
    for c in range(1, v.shape[1]):
        out += v[:, c] * np.take(table[:, c], row)
    return out


def _along_table(tangents: np.ndarray, v: np.ndarray, row: np.ndarray) -> np.ndarray:
    """Components (P, k) of v (P, d) along the tangent bases ``tangents[row]`` ((M, k, d) table)."""
    k = tangents.shape[1]
    out = np.empty((k, len(row))).T
    for a in range(k):
        out[:, a] = _rowdot_table(v, tangents[:, a], row)
    return out


def _flat_translation(scene: Scene):
    """Per wall particle (M,): whether its samples need no per-sample geometry (a declared plane or
    an estimated wall without an osculating circle, on a body that does not rotate) (M,) bool; the
    body's translation velocity (M, d) [m/s] (NaN rows elsewhere); whether it lies on a declared
    plane of a non-rotating body (M,) bool, and that plane's point (M, d) [m] (its normal is the
    wall particle's normal)."""
    dim = scene.dimension
    n_b = len(scene.bodies) + 1  # the last entry: walls without a body (bad rows)
    simple_body = np.zeros(n_b, bool)
    plane_body = np.zeros(n_b, bool)
    velocity = np.full((n_b, dim), np.nan)
    plane_point = np.zeros((n_b, dim))
    for b, spec in enumerate(scene.bodies):
        if np.any(spec.motion["angular_velocity"]):
            continue
        if spec.surface is None or spec.surface.flat:
            simple_body[b] = True
            velocity[b] = spec.motion["velocity"]
            if spec.surface is not None:
                plane_body[b] = True
                plane_point[b] = spec.surface.point
    body = np.where(scene.body >= 0, scene.body, n_b - 1)
    plane = plane_body[body]
    flat = ~np.isfinite(scene.circle_radius)
    if scene.sphere_radius is not None:
        flat &= ~np.isfinite(scene.sphere_radius)
    simple = simple_body[body] & (plane | flat)
    return simple, np.take(velocity, body, axis=0), plane, np.take(plane_point, body, axis=0)


def gather(scene: Scene, radius, walls: np.ndarray | None = None, *, centre: str = "surface",
           tangential: bool = True) -> Samples:
    """Samples within ``radius`` [m] (scalar or per wall) of the given wall particles (default all).

    ``centre="surface"`` searches around the surface point and measures d to the declared surface
    (exact, curvature aware) or along the wall normal from the surface point, with velocities
    relative to the wall's rigid motion evaluated at each sample; ``centre="particle"`` is the
    source paper's choice: search around the wall particle, d along its normal from its centre,
    velocity relative to the wall particle's own velocity. ``tangential=False`` skips ``s`` (then
    None) for fits that do not use it.

    The pair arrays are built column by column from per-wall tables (no (P, d) fancy gathers);
    only samples of rotating bodies, cylinders and osculating circles go through the per-sample
    geometry of their body.
    """
    walls = np.arange(scene.n_walls) if walls is None else np.asarray(walls)
    ok = ~scene.bad[walls]
    walls_ok = walls[ok]
    r = np.asarray(radius, dtype=float)
    r = r[ok] if r.ndim else r
    if r.ndim and len(r) and bool(np.all(r == r[0])):
        r = r[0]  # one radius (the first pass): no per-pair trimming in the search
    # the pressure fits of the balance and of the wall pressure ask for the same samples (1.5 radii, with
    # s): the last such gather of the scene is kept and handed out again (callers only read Samples)
    key = None
    if centre == "surface" and tangential and np.ndim(r) == 0:
        key = (float(r), walls_ok.tobytes())
        kept = scene.samples_cache.get("tangential")
        if kept is not None and kept[0] == key:
            return kept[1]
    samples = _gather(scene, r, walls_ok, centre, tangential)
    if key is not None:
        scene.samples_cache["tangential"] = (key, samples)
    return samples


def _gather(scene: Scene, r, walls_ok: np.ndarray, centre: str, tangential: bool) -> Samples:
    """:func:`gather` of the good wall points ``walls_ok`` at radius ``r`` (scalar or per wall)."""
    centres = take_rows(scene.point if centre == "surface" else scene.wall_position, walls_ok)
    # only the fluid within reach of these centres enters the search (finer cells than the scene's cut)
    r_max = float(np.max(r)) if np.size(r) else 0.0
    near = np.flatnonzero(near_mask(scene.fluid_position, centres, r_max, box=scene.box, refine=2)) \
        if len(centres) and r_max > 0 else np.zeros(0, dtype=np.intp)
    all_fluid = len(near) == len(scene.fluid_position)
    points = scene.fluid_position if all_fluid else take_rows(scene.fluid_position, near)
    # velocities of the searched fluid, Fortran-ordered: the pairs' velocities are column gathers from it
    near_vel = np.asfortranarray(scene.fluid_velocity if all_fluid else take_rows(scene.fluid_velocity, near))
    finite_vel = finite_rows(near_vel)
    pairs = scene.neighbors(points, centres, r, box=scene.box)
    wall = np.take(walls_ok, pairs.query)
    fluid = np.asarray(pairs.index) if all_fluid else np.take(near, pairs.index)
    disp = np.asarray(pairs.displacement)
    dist = np.asarray(pairs.distance)
    vel = take_rows(near_vel, pairs.index)
    if not finite_vel.all():
        keep = np.flatnonzero(np.take(finite_vel, pairs.index))
        wall, fluid, disp, vel, dist = wall[keep], fluid[keep], take_rows(disp, keep), take_rows(vel, keep), dist[keep]
    s = _along_table(scene.tangents, disp, wall) if tangential else None
    if centre == "particle":
        d = _rowdot_table(disp, scene.normal, wall)
        rel = np.empty_like(vel)
        for c in range(vel.shape[1]):
            rel[:, c] = vel[:, c] - np.take(scene.wall_velocity[:, c], wall)
        u = _along_table(scene.tangents, rel, wall)
        return Samples(wall, fluid, d, s, u, dist, disp, np.full(len(d), np.nan))
    rho = np.full(len(dist), np.nan)
    simple_w, velocity_w, plane_w, plane_point_w = _flat_translation(scene)
    # d: the exact distance (x - p) . n to a declared plane (x = point_i + disp), else disp . n_i
    # (whether every pair is on a plane, or every pair simple, is decided on the wall particles)
    all_planes = bool(plane_w[walls_ok].all())
    plane = None if all_planes else np.take(plane_w, wall)
    d = None if all_planes else _rowdot_table(disp, scene.normal, wall)
    if all_planes or plane.any():
        idx = None if all_planes else np.flatnonzero(plane)
        wp = wall if all_planes else np.take(wall, idx)
        dp = _plane_distance(scene, plane_point_w, walls_ok[plane_w[walls_ok]], wp,
                             disp if all_planes else take_rows(disp, idx))
        if all_planes:
            d = dp
        else:
            d[idx] = dp
    simple = None if simple_w[walls_ok].all() else np.take(simple_w, wall)
    fast = None if simple is None else np.flatnonzero(simple)
    # planes and flat estimated walls of translating bodies: t_j = t_i, V_wall constant per body
    wf = wall if fast is None else wall[fast]
    vf = vel if fast is None else take_rows(vel, fast)
    rel = np.empty_like(vf)
    for c in range(vf.shape[1]):
        rel[:, c] = vf[:, c] - np.take(velocity_w[:, c], wf)
    uf = _along_table(scene.tangents, rel, wf)
    if fast is None:
        u = uf
    else:
        u = np.empty((scene.dimension - 1, len(dist))).T
        u[fast] = uf
    if simple is not None:
        rest = np.flatnonzero(~simple)
        _curved_samples(scene, rest, wall, disp, vel, d, u, rho, fluid)
    return Samples(wall, fluid, d, s, u, dist, disp, rho)


def _plane_distance(scene: Scene, plane_point_w: np.ndarray, plane_walls: np.ndarray, wall: np.ndarray,
                    disp: np.ndarray) -> np.ndarray:
    """Distances (P,) [m] ``(point_i + disp - p) . n_i`` of samples to the declared planes of their wall
    particles ``wall`` (P,), summed axis by axis from zero. Axes on which the normal of every wall
    particle in ``plane_walls`` is exactly 0 are skipped: their terms are signed zeros, which leave
    the sum unchanged (0 + (+-0) = +0)."""
    dp = np.zeros(len(wall))
    for c in range(scene.dimension):
        if not np.any(scene.normal[plane_walls, c]):
            continue
        x_c = np.take(scene.point[:, c], wall)
        x_c += disp[:, c]
        x_c -= np.take(plane_point_w[:, c], wall)
        x_c *= np.take(scene.normal[:, c], wall)
        dp += x_c
    return dp


def _curved_samples(scene: Scene, rest: np.ndarray, wall: np.ndarray, disp: np.ndarray, vel: np.ndarray,
                    d: np.ndarray, u: np.ndarray, rho: np.ndarray, fluid: np.ndarray | None = None) -> None:
    """Fill ``d``, ``u``, ``rho`` at the samples ``rest`` (indices into the pair arrays) from the
    per-sample geometry of their body: rigid motion with rotation, declared curved surfaces (and planes
    of rotating bodies) through :meth:`~mpsshear.geometry.Surface.sample_geometry`, osculating circles
    and cylinders of estimated curved walls."""
    wall_r = wall[rest]
    x = take_rows(scene.point, wall_r) + take_rows(disp, rest)
    vel_r = take_rows(vel, rest)
    body = np.take(scene.body, wall_r)
    for b, spec in enumerate(scene.bodies):
        sub = np.flatnonzero(body == b)
        if not len(sub):
            continue
        whole = len(sub) == len(rest)  # one body: its samples are all of them, no copies
        mine = rest if whole else rest[sub]
        x_m = x if whole else x[sub]
        rel = (vel_r if whole else vel_r[sub]) - geometry.rigid_velocity(spec.motion, x_m)
        wall_m = wall_r if whole else wall_r[sub]
        if spec.surface is not None:
            # the surface answers: the sample's true distance and the frame at its own foot point
            d[mine], t_j = spec.surface.sample_geometry(x_m, fluid[mine], x_m - scene.point[wall_m], scene.normal[wall_m],
                                                        scene.tangents[wall_m])
            circle = spec.surface.fit_circle
            if circle is not None:
                rho[mine] = circle[0] + circle[1] * d[mine]
            else:  # a curved 2D mesh's osculating circles (NaN elsewhere)
                circ = np.flatnonzero(np.isfinite(scene.circle_radius[wall_m]))
                rho[mine[circ]] = scene.circle_radius[wall_m[circ]] + scene.circle_side[wall_m[circ]] * d[mine[circ]]
            u[mine] = _along(t_j, rel)
            continue
        _estimated_samples(scene, mine, wall_m, x_m, rel, d, u, rho)


def _estimated_samples(scene: Scene, mine: np.ndarray, wall_m: np.ndarray, x_m: np.ndarray, rel: np.ndarray,
                       d: np.ndarray, u: np.ndarray, rho: np.ndarray) -> None:
    """:func:`_curved_samples` on an estimated wall: the samples ``mine`` (pair indices) of wall points
    ``wall_m``, at ``x_m`` (P, d) [m] with velocities ``rel`` (P, d) [m/s] relative to the wall's motion.
    Osculating circles and cylinders, osculating spheres (the frame at the foot continued from the wall
    point's, :func:`mpsshear.geometry.continued_frame`, formed column by column), and the wall point's
    own frame elsewhere; the per-wall tables are read by column gathers, not (P, d-1, d) row gathers."""
    circ_w = np.isfinite(scene.circle_radius[wall_m])
    ball_w = np.isfinite(scene.sphere_radius[wall_m]) if scene.sphere_radius is not None \
        else np.zeros(len(wall_m), bool)
    plain = np.flatnonzero(~circ_w & ~ball_w)
    if len(plain):  # (points on a curved wall without a fitted circle or sphere: their own frame)
        u[mine[plain]] = _along_table(scene.tangents, take_rows(rel, plain), wall_m[plain])
    circ = np.flatnonzero(circ_w)
    if len(circ):  # estimated curved wall: distance to its osculating circle
        w_c = wall_m[circ]
        rel_c = x_m[circ] - scene.circle_center[w_c]
        if scene.dimension == 3:  # an osculating cylinder: the offset across its axis
            a_c = scene.circle_axis[w_c]
            rel_c -= _rowdot(rel_c, a_c)[:, None] * a_c
        rho_c = np.linalg.norm(rel_c, axis=1)
        side = scene.circle_side[w_c]
        d[mine[circ]] = side * (rho_c - scene.circle_radius[w_c])
        n_j = side[:, None] * rel_c / np.where(rho_c > 0, rho_c, 1.0)[:, None]
        t_j = geometry.tangent_basis(n_j) if scene.dimension == 2 else geometry.axis_tangents(a_c, n_j)
        u[mine[circ]] = _along(t_j, rel[circ])
        rho[mine[circ]] = rho_c
    ball = np.flatnonzero(ball_w)
    if len(ball):  # estimated sphere-like 3D wall: distance to its osculating sphere, frame at the foot
        whole = len(ball) == len(wall_m)
        w_s = wall_m if whole else wall_m[ball]
        rel_s = (x_m if whole else take_rows(x_m, ball)) - take_rows(scene.sphere_center, w_s)
        r_s = np.linalg.norm(rel_s, axis=1)
        side = np.take(scene.sphere_side, w_s)
        d[mine[ball]] = side * (r_s - np.take(scene.sphere_radius, w_s))
        n_s = side[:, None] * rel_s / np.where(r_s > 0, r_s, 1.0)[:, None]
        # continued_frame's t1 = t - (t . n) n normalised, t2 = n x t1, and the components along them
        t1 = take_rows(scene.tangents[:, 0], w_s)
        t1 -= np.einsum("pd,pd->p", t1, n_s)[:, None] * n_s
        t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
        rel_b = rel if whole else take_rows(rel, ball)
        u[mine[ball], 0] = _rowdot(t1, rel_b)
        u[mine[ball], 1] = _rowdot(np.cross(n_s, t1), rel_b)
