"""The fluid samples every estimator fits, gathered around wall points (:func:`gather`).

For a set of wall points and a search radius: the normal distance ``d`` of each fluid sample to the
wall surface, tangential coordinates ``s`` and the tangential velocity ``u`` relative to the wall's
rigid motion, all as flat pair arrays (:class:`Samples`). On a curved surface (a declared cylinder,
sphere or mesh, an estimated wall's osculating circle or cylinder) ``d`` is the sample's true distance
to the surface and ``u`` is along the tangent frame at the sample's own foot point (the surface
answers both: :meth:`mpsshear.geometry.Surface.sample_components`).

One search per scene (issue 18, speed): the first surface gather searches at ``scene.gather_reach``, the
largest radius the fits ask for of every wall point, and every later request is a subset of it by
distance masks; before, each fit searched and formed the per-sample frames afresh (on the undeclared
a/l0 = 20 sphere of benchmarks/bench_bodies.py, 5,027 wall points: three searches, 3.6, 4.6 and 5.4
spacings, 2.5e6 pairs; now one, 1.37e6). The frames of declared and osculating spheres are formed column
by column in place (:func:`mpsshear.geometry.sphere_foot_components`). cProfile CPU seconds of ``gather``
in one default ``wall_shear`` there, the code before and after run one after the other (2 cores at load
3.7): undeclared 1.085 before, 0.301 after; declared 1.364 before, 0.318 after (the bare cKDTree search of
bench_bodies.py: 0.09-0.11 s).

Then (h/gather, 2026-12-25): the
sphere's frames are never formed (:func:`mpsshear.geometry.sphere_foot_components` reads the samples'
offsets, the velocity rows of a body at rest and the per-wall tables block by block in cache and writes into
this gather's ``d``, ``u``); the positions ``point_i + disp`` are formed only for rotating bodies and
osculating circles, the pairs' velocities only where a body moves or a pair is flat; the per-wall dot
products (``s``, flat ``d`` and ``u``) run in blocks (:func:`mpsshear.geometry.base.rowdot_table`); ``rho`` is one read-only
NaN where no wall has an axis; and the wall rows of all walls in order are the pairs' query rows. The
first gather of the a/l0 = 20 sphere alone (CPU, best of 7): 0.127-0.14 s before, 0.072-0.075 s after;
inside ``wall_shear`` (fresh pages of its pair arrays included) about 0.07-0.08 s
(benchmarks/bench_bodies.py's docstring has the whole part's before/after).

Then (h/gather2, 2026-12-25): where one body's surface or osculating spheres read the offsets, ``s`` is formed
in that pass (``along=``), and one body's walls are known from the walls, not per pair: the same bits, gather
inside the undeclared default 0.88-0.90 of before (benchmarks/gather_side_by_side.py).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from mpsshear import geometry
from mpsshear.geometry.base import along_table, rowdot_table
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
    the sample's distance from the axis of a declared cylinder wall or an osculating circle (NaN on
    other walls; a read-only broadcast NaN where no wall of the gather has one).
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

    Surface-centred samples come from one search per scene: the first is made at the largest radius
    any consumer will ask for (``scene.gather_reach`` [m], set by the caller; else the radius asked)
    with ``s``, kept, and every later request within its walls and reach is its subset (the pairs closer
    than the radius asked, in the same order: grouped by wall, the same samples as a fresh search,
    each pair's numbers to the bit; only the order of the pairs within one wall may differ from a fresh
    search's). A request beyond it is searched afresh (and kept when it covers as many walls).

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
    if centre != "surface":
        return _gather(scene, r, walls_ok, centre, tangential)
    arrays = _read_arrays(scene)
    kept = scene.samples_cache.get("surface")
    if kept is not None and all(a is b for a, b in zip(kept[3], arrays)):
        served = _served(kept, scene.n_walls, walls_ok, r, tangential)
        if served is not None:
            return served
    r_max = float(np.max(r)) if np.size(r) else 0.0
    reach = max(r_max, float(getattr(scene, "gather_reach", 0.0) or 0.0))
    wide = (walls_ok, reach, _gather(scene, reach, walls_ok, "surface", True), arrays)
    if kept is None or len(walls_ok) >= len(kept[0]) or not all(a is b for a, b in zip(kept[3], arrays)):
        scene.samples_cache["surface"] = wide
    return _served(wide, scene.n_walls, walls_ok, r, tangential)


def _read_arrays(scene: Scene) -> tuple:
    """The scene's arrays a gather reads: a kept search serves only while they are the same objects (a
    caller that replaces the fluid velocities, say, gets a fresh search)."""
    return (scene.fluid_position, scene.fluid_velocity, scene.point, scene.normal, scene.tangents, scene.body,
            scene.bad, scene.circle_radius, scene.sphere_radius)


def _served(kept: tuple, n_walls: int, walls_ok: np.ndarray, r, tangential: bool) -> Samples | None:
    """The samples of a request (good walls ``walls_ok``, radius ``r`` scalar or per wall [m]) from a kept
    search ``(walls, reach, samples, arrays)``, or None where it does not cover the request (a wall it lacks, walls
    in another order, a radius beyond its reach)."""
    k_walls, reach, samples, _ = kept
    same = len(walls_ok) == len(k_walls) and np.array_equal(walls_ok, k_walls)
    if not same:
        if len(walls_ok) > len(k_walls):
            return None
        pos = np.full(n_walls, -1)
        pos[k_walls] = np.arange(len(k_walls))
        at = np.take(pos, walls_ok)
        if (at < 0).any() or (np.diff(at) <= 0).any():
            return None
    if np.size(r) and float(np.max(r)) > reach:
        return None
    if same and np.ndim(r) == 0 and float(r) == reach:
        return samples if tangential else replace(samples, s=None)
    if not len(walls_ok):  # no wall asked for: no pass over the kept pairs
        keep = np.zeros(0, dtype=np.intp)
    elif same and np.ndim(r) == 0:
        keep = samples.distance < float(r)
    else:  # per wall: the radius asked, -inf for walls not asked for
        limit = np.full(n_walls, -np.inf)
        limit[walls_ok] = r
        keep = samples.distance < np.take(limit, samples.wall)
    idx = np.flatnonzero(keep)
    rho = samples.rho
    rho = np.broadcast_to(np.nan, (len(idx),)) if rho.ndim and rho.strides == (0,) else np.take(rho, idx)
    return Samples(np.take(samples.wall, idx), np.take(samples.fluid, idx), np.take(samples.d, idx),
                   take_rows(samples.s, idx) if tangential else None, take_rows(samples.u, idx),
                   np.take(samples.distance, idx), take_rows(samples.displacement, idx), rho)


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
    identity = len(walls_ok) == scene.n_walls and bool(np.all(walls_ok == np.arange(scene.n_walls)))
    wall = np.asarray(pairs.query) if identity else np.take(walls_ok, pairs.query)
    fluid = np.asarray(pairs.index) if all_fluid else np.take(near, pairs.index)
    disp = np.asarray(pairs.displacement)
    dist = np.asarray(pairs.distance)
    rows = np.asarray(pairs.index)  # the pairs' rows in near_vel: their velocities are gathered where needed
    if not finite_vel.all():
        keep = np.flatnonzero(np.take(finite_vel, rows))
        wall, fluid, disp, rows, dist = wall[keep], fluid[keep], take_rows(disp, keep), rows[keep], dist[keep]
    if centre == "particle":
        s = along_table(scene.tangents, disp, wall) if tangential else None
        vel = take_rows(near_vel, rows)
        d = rowdot_table(disp, scene.normal, wall)
        u = along_table(scene.tangents, _relative(vel, scene.wall_velocity, wall), wall)
        return Samples(wall, fluid, d, s, u, dist, disp, np.full(len(d), np.nan))
    # rho: NaN but at declared cylinders and osculating circles (elsewhere one read-only NaN, no (P,) array)
    rho = np.full(len(dist), np.nan) if _has_rho(scene, walls_ok) else np.broadcast_to(np.nan, (len(dist),))
    simple_w, velocity_w, plane_w, plane_point_w = _flat_translation(scene)
    # d: the exact distance (x - p) . n to a declared plane (x = point_i + disp), else disp . n_i
    # (whether every pair is on a plane, or every pair simple, is decided on the wall particles)
    all_planes = bool(plane_w[walls_ok].all())
    plane = None if all_planes else np.take(plane_w, wall)
    # (every pair curved: the per-sample geometry gives every d, no pass along the wall normals)
    d = None if all_planes else (rowdot_table(disp, scene.normal, wall) if simple_w[walls_ok].any()
                                 else np.empty(len(dist)))
    if all_planes or plane.any():
        idx = None if all_planes else np.flatnonzero(plane)
        wp = wall if all_planes else np.take(wall, idx)
        dp = _plane_distance(scene, plane_point_w, walls_ok[plane_w[walls_ok]], wp,
                             disp if all_planes else take_rows(disp, idx))
        if all_planes:
            d = dp
        else:
            d[idx] = dp
    if not simple_w[walls_ok].any():  # every pair curved (a body's one curved wall): no flat pass at all
        u = np.empty((scene.dimension - 1, len(dist))).T
        # s in the surface's own pass where it reads the offsets (a sphere's), else along the tangents here
        s = np.empty((scene.dimension - 1, len(dist))).T if tangential else None
        if not _curved_samples(scene, None, wall, disp, near_vel, d, u, rho, fluid, vel_rows=rows, along=s,
                               walls=walls_ok) and s is not None:
            along_table(scene.tangents, disp, wall, out=s)
        return Samples(wall, fluid, d, s, u, dist, disp, rho)
    s = along_table(scene.tangents, disp, wall) if tangential else None
    vel = take_rows(near_vel, rows)
    simple = None if simple_w[walls_ok].all() else np.take(simple_w, wall)
    fast = None if simple is None else np.flatnonzero(simple)
    # planes and flat estimated walls of translating bodies: t_j = t_i, V_wall constant per body
    wf = wall if fast is None else wall[fast]
    vf = vel if fast is None else take_rows(vel, fast)
    uf = along_table(scene.tangents, _relative(vf, velocity_w, wf), wf)
    if fast is None:
        u = uf
    else:
        u = np.empty((scene.dimension - 1, len(dist))).T
        u[fast] = uf
    if simple is not None:
        rest = np.flatnonzero(~simple)
        _curved_samples(scene, rest, wall, disp, vel, d, u, rho, fluid)
    return Samples(wall, fluid, d, s, u, dist, disp, rho)


def _relative(velocity: np.ndarray, table: np.ndarray, wall: np.ndarray) -> np.ndarray:
    """The samples' ``velocity`` (P, d) [m/s] less the velocity ``table`` (M, d) of their wall points ``wall``
    (P,), column by column (each a gather of one column of the table)."""
    rel = np.empty_like(velocity)
    for c in range(velocity.shape[1]):  # a loop over axes
        rel[:, c] = velocity[:, c] - np.take(table[:, c], wall)
    return rel


def _has_rho(scene: Scene, walls_ok: np.ndarray) -> bool:
    """Whether any of the wall points ``walls_ok`` has a distance from an axis (:attr:`Samples.rho`): a
    declared surface with a fitted circle (a cylinder), or an osculating circle or cylinder."""
    if np.isfinite(scene.circle_radius[walls_ok]).any():
        return True
    bodies = np.unique(scene.body[walls_ok])
    return any(0 <= b < len(scene.bodies) and scene.bodies[b].surface is not None
               and scene.bodies[b].surface.fit_circle is not None for b in bodies)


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


def _at_walls(table: np.ndarray, wall: np.ndarray, disp: np.ndarray) -> np.ndarray:
    """``table[wall] + disp`` (P, d), Fortran order, column by column (the samples' positions [m] from
    their wall points' surface points)."""
    out = np.empty((disp.shape[1], len(wall))).T
    for c in range(disp.shape[1]):
        np.add(np.take(table[:, c], wall), disp[:, c], out=out[:, c])
    return out


def _relative_velocity(motion: dict, x: np.ndarray, vel: np.ndarray) -> np.ndarray:
    """Velocities ``vel`` (P, d) [m/s] relative to the rigid ``motion`` at ``x`` (P, d) [m]: ``vel`` itself for a
    body at rest (the same numbers: v - 0 = v), column by column for a translation."""
    if np.any(motion["angular_velocity"]):
        return vel - geometry.rigid_velocity(motion, x)
    speed = np.asarray(motion["velocity"], dtype=float)
    if not np.any(speed):
        return vel
    out = np.empty((vel.shape[1], len(vel))).T
    for c in range(vel.shape[1]):
        np.subtract(vel[:, c], speed[c], out=out[:, c])
    return out


def _curved_samples(scene: Scene, rest: np.ndarray | None, wall: np.ndarray, disp: np.ndarray, vel: np.ndarray,
                    d: np.ndarray, u: np.ndarray, rho: np.ndarray, fluid: np.ndarray | None = None, *,
                    vel_rows: np.ndarray | None = None, along: np.ndarray | None = None,
                    walls: np.ndarray | None = None) -> bool:
    """Fill ``d``, ``u``, ``rho`` at the samples ``rest`` (indices into the pair arrays; None: every pair,
    without copies) from the per-sample geometry of their body: rigid motion with rotation, declared
    curved surfaces (and planes of rotating bodies) through
    :meth:`~mpsshear.geometry.Surface.sample_components`, osculating circles, cylinders and spheres of
    estimated curved walls. The samples' positions ``point_i + disp`` are formed only where a body needs
    them whole (rotation, circles); a surface and the osculating spheres get the offsets, and one body's
    surface writes into ``d``, ``u`` directly. ``vel_rows`` (P,): ``vel`` is a table (F, d) [m/s] and the
    pairs' velocities its rows ``vel[vel_rows]``, gathered only where a body moves or its kind asks (a
    sphere reads them block by block). ``along`` (P, d-1), with ``rest`` None: the offsets' tangential
    components ``s`` are written into it where the samples' own pass forms them (one body whose surface,
    or whose osculating spheres, read the offsets); returns whether it did. ``walls`` (with ``rest``
    None): the distinct wall points of the pairs, so that one body's samples are known from its walls
    (no per-pair body lookups)."""
    if vel_rows is not None and rest is not None:
        vel, vel_rows = take_rows(vel, vel_rows), None
    if rest is None:
        wall_r, disp_r, vel_r = wall, disp, vel
    else:
        wall_r, disp_r, vel_r = wall[rest], take_rows(disp, rest), take_rows(vel, rest)
    n_rest = len(wall_r)
    one = -1  # the one body of every pair, known from the walls
    if rest is None and walls is not None and len(walls):
        body_w = scene.body[walls]
        one = int(body_w[0]) if (body_w == body_w[0]).all() else -1
    body = np.take(scene.body, wall_r) if one < 0 else None
    filled = False
    for b, spec in enumerate(scene.bodies):
        if one >= 0 and b != one:
            continue
        sub = np.flatnonzero(body == b) if one < 0 else None
        if sub is not None and not len(sub):
            continue
        whole = sub is None or len(sub) == n_rest  # one body: its samples are all of them, no copies
        mine = (slice(None) if rest is None else rest) if whole else (sub if rest is None else rest[sub])
        disp_m = disp_r if whole else take_rows(disp_r, sub)
        wall_m = wall_r if whole else wall_r[sub]
        rotating = bool(np.any(spec.motion["angular_velocity"]))
        x_m = _at_walls(scene.point, wall_m, disp_m) if rotating else None
        rows_m = None if vel_rows is None else (vel_rows if whole else vel_rows[sub])
        if rows_m is not None and (rotating or np.any(spec.motion["velocity"])):
            rel, rows_m = _relative_velocity(spec.motion, x_m, take_rows(vel_r, rows_m)), None
        elif rows_m is not None:  # a body at rest: the velocities themselves, still as rows of the table
            rel = vel_r
        else:
            rel = _relative_velocity(spec.motion, x_m, vel_r if whole else take_rows(vel_r, sub))
        if spec.surface is not None:
            # the surface answers: the sample's true distance and its velocity along the frame at its own foot
            into = (d, u) if whole and rest is None else None
            s_m = along if whole and rest is None else None
            d_m, u_m = spec.surface.sample_components(x_m, fluid[mine], wall_m, scene.point, scene.normal,
                                                      scene.tangents, rel, offset=disp_m, out=into,
                                                      velocity_rows=rows_m, along=s_m)
            filled |= s_m is not None
            if d_m is not d:
                d[mine] = d_m
            if u_m is not u:
                u[mine] = u_m
            circle = spec.surface.fit_circle
            if circle is not None:
                rho[mine] = circle[0] + circle[1] * d_m
            else:  # a curved 2D mesh's osculating circles (NaN elsewhere)
                circ = np.flatnonzero(np.isfinite(scene.circle_radius[wall_m]))
                if len(circ):
                    at = np.arange(len(d))[mine][circ]
                    rho[at] = scene.circle_radius[wall_m[circ]] + scene.circle_side[wall_m[circ]] * d_m[circ]
            continue
        whole_all = whole and rest is None
        filled |= _estimated_samples(scene, mine, wall_m, x_m, disp_m, rel, d, u, rho, rel_rows=rows_m,
                                     along=along if whole_all else None, walls=walls if whole_all else None)
    return filled


def _estimated_samples(scene: Scene, mine, wall_m: np.ndarray, x_m: np.ndarray | None, disp_m: np.ndarray,
                       rel: np.ndarray, d: np.ndarray, u: np.ndarray, rho: np.ndarray, *,
                       rel_rows: np.ndarray | None = None, along: np.ndarray | None = None,
                       walls: np.ndarray | None = None) -> bool:
    """:func:`_curved_samples` on an estimated wall: the samples ``mine`` (pair indices, or a slice of all
    of them) of wall points ``wall_m``, at ``x_m`` (P, d) [m] (or None: not formed), ``point[wall_m] +
    disp_m``, with velocities ``rel`` (P, d) [m/s] relative to the wall's motion. Osculating circles and
    cylinders, osculating spheres (the frame at the foot continued from the wall point's,
    :func:`mpsshear.geometry.base.sphere_foot_components`, block by block from the offsets), and the wall
    point's own frame elsewhere; the per-wall tables are read by column gathers. ``rel_rows`` (P,): ``rel``
    is a table (F, d) and the samples' velocities its rows. ``along``, ``walls``: as :func:`_curved_samples`'s
    (``walls`` the distinct walls of ``wall_m``: the kinds decided on them); returns whether ``along`` was
    written."""
    on = wall_m if walls is None else walls  # the kinds of the walls are decided on these
    circ_on = np.isfinite(scene.circle_radius[on])
    ball_on = np.isfinite(scene.sphere_radius[on]) if scene.sphere_radius is not None else np.zeros(len(on), bool)
    if isinstance(mine, slice) and not circ_on.any() and ball_on.all():
        # every sample on an osculating sphere: no index arrays, no copies, s in the same pass
        _ball_samples(scene, wall_m, disp_m, rel, d, u, rel_rows, along=along)
        return along is not None
    circ_w = circ_on if walls is None else np.isfinite(scene.circle_radius[wall_m])
    ball_w = ball_on if walls is None else (np.isfinite(scene.sphere_radius[wall_m]) if scene.sphere_radius
                                            is not None else np.zeros(len(wall_m), bool))
    if isinstance(mine, slice):
        mine = np.arange(len(d))[mine]
    if rel_rows is not None:
        rel = take_rows(rel, rel_rows)
    plain = np.flatnonzero(~circ_w & ~ball_w)
    if len(plain):  # (points on a curved wall without a fitted circle or sphere: their own frame)
        u[mine[plain]] = along_table(scene.tangents, take_rows(rel, plain), wall_m[plain])
    circ = np.flatnonzero(circ_w)
    if len(circ):  # estimated curved wall: distance to its osculating circle
        w_c = wall_m[circ]
        x_c = take_rows(x_m, circ) if x_m is not None else _at_walls(scene.point, w_c, take_rows(disp_m, circ))
        rel_c = x_c - scene.circle_center[w_c]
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
        d_b = np.empty(len(ball))
        u_b = np.empty((2, len(ball))).T
        _ball_samples(scene, wall_m if whole else wall_m[ball], disp_m if whole else take_rows(disp_m, ball),
                      rel if whole else take_rows(rel, ball), d_b, u_b)
        d[mine[ball]] = d_b
        u[mine[ball]] = u_b
    return False


def _ball_samples(scene: Scene, w_s: np.ndarray, disp_s: np.ndarray, rel: np.ndarray, d: np.ndarray,
                  u: np.ndarray, rel_rows: np.ndarray | None = None, along: np.ndarray | None = None) -> None:
    """``d`` (P,) and ``u`` (P, 2) of samples at ``point[w_s] + disp_s`` ((P, 3) [m] offsets from their wall
    points' surface points; velocities ``rel`` (P, 3) relative to the wall) whose wall points ``w_s`` (P,)
    have osculating spheres: the distance to the sphere and the velocity along the frame at the foot
    continued from the wall point's, written in place (:func:`mpsshear.geometry.sphere_foot_components`
    forms the samples and reads the per-wall tables block by block; ``rel_rows``: ``rel`` is a table whose
    rows these are; ``along`` (P, 2): the offsets' components along the wall points' tangents, same pass)."""
    geometry.sphere_foot_components(scene.point, w_s, scene.sphere_center, scene.sphere_radius, scene.sphere_side,
                                    scene.tangents[:, 0], rel, out=(d, u), offset=disp_s, velocity_rows=rel_rows,
                                    along=None if along is None else (along, scene.tangents[:, 1]))
