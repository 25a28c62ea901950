"""One snapshot prepared for the estimators: walls, bodies, normals, facing rows, motion.

:func:`build_scene` turns the arrays of one snapshot and the case into a :class:`Scene` (facing
wall particles with their surface points, normals, tangents, body, rigid motion and surface
element): which wall particle belongs to which wall, which face the fluid, and the surface each
stands on (declared, or estimated from the particles). The checks of the case against the particles
are :mod:`mpsshear.estimators.scene_checks`; the fluid samples the fits read are gathered by
:func:`mpsshear.estimators.gather.gather`. Below every estimator's fit; above the geometry.

Speed (issue 18): the sign of the rough normals is read from the fluid within the PCA radius first
(:func:`mpsshear.geometry.estimate_normals`), and one wall without a declared surface takes the unassigned
solids without a connected-components search: ``build_scene`` 0.327 s of CPU before, 0.270 s after on the
undeclared a/l0 = 20 sphere of benchmarks/bench_bodies.py (declared: 0.174 s, 0.121 s; cProfile, before and
after run one after the other). Then the rough normals' self-join search among an estimated wall's particles
serves the refine, the osculating surfaces and the density elements too (:func:`_among`; a second search among
the facing row for SPH rows, :data:`RESEARCH_FRACTION`; the refine's quadric fit reused), with closed-form PCA
eigenpairs and k-nearest facing candidates and elements: 0.202 s -> 0.088 s undeclared, 0.069 s -> 0.032 s
declared (benchmarks/bench_scene.py, interleaved runs).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from mpsshear import geometry
from mpsshear.datamodel import DUMMY, FLUID, WALL
from mpsshear.errors import EstimatorError
from mpsshear.estimators import status as st
from mpsshear.estimators.scene_checks import (check_declared, check_motion, check_periodic, check_row_offset,
                                              may_rotate, orient_planes, warn_off_surface)
from mpsshear.neighbors import Box, finite_rows, near_mask, pairs_among_groups, pairs_self, pairs_within, take_rows


#: estimated normals with quality above this are flagged poor_normal (geometry.refine_normals: the facing
#: row's smallest/middle covariance eigenvalue, or its RMS offset from a local quadric over 0.05 PCA radii,
#: squared, whichever is larger)
POOR_NORMAL_QUALITY = 0.15


#: [spacings] neighbourhood of the PCA over the facing row of a wall without a declared surface (local
#: enough for curved walls, several neighbours each side, and no lattice distance: 3 and sqrt(10) are)
FACING_PCA_RADIUS = 3.5


#: [spacings] neighbourhood of the rough PCA normals of a wall without a declared surface (local enough for
#: curved walls, wide enough for several SPH rows, and no lattice distance: 5 is one, and rounding would
#: then decide which neighbours count, tilting normals)
ROUGH_PCA_SPACINGS = 4.8


#: an estimated 2D wall row gets an osculating circle only where its fitted curvature is this many
#: standard errors from zero (jittered straight rows stay straight)
CURVATURE_MIN_T = 4.0


#: [spacings] a facing wall particle farther than this (plus the solver's wall offset) from its declared
#: surface is off_surface: not projected onto it (a block of extra wall particles, the back face of a thin plate)
OFF_SURFACE_SPACINGS = 1.5


#: an estimated 3D wall whose facing row curves by more than this over the search radius (largest
#: principal curvature x radius) is flagged no_curvature: 3D estimated walls get no curvature correction
NO_CURVATURE_MIN = 0.01


@dataclass
class Body:
    """One wall: its name, declared surface (internal form or None) and rigid motion (arrays)."""

    name: str
    surface: dict | None
    motion: dict
    motion_fitted: bool


@dataclass
class Scene:
    """A snapshot ready for estimation. M = facing wall particles, F = fluid particles kept.

    ``particle`` (M,) index into the snapshot's particle dim; ``wall_position`` (M, d) [m] the
    particle centres; ``point`` (M, d) [m] where the wall surface is (the estimate's location);
    ``normal`` (M, d) into the fluid; ``tangents`` (M, d-1, d); ``body`` (M,) index into ``bodies``;
    ``element`` (M,) [m or m^2]; ``normal_quality`` (M,); ``wall_velocity`` (M, d) [m/s];
    ``fluid_position``/``fluid_velocity`` (F, d) the fluid near walls, ``fluid_particle`` (F,).
    ``solid_*``: every wall and dummy particle, with ``solid_body`` (S,).
    """

    dimension: int
    spacing: float
    box: Box
    bodies: list[Body]
    particle: np.ndarray
    wall_position: np.ndarray
    wall_velocity: np.ndarray
    point: np.ndarray
    normal: np.ndarray
    tangents: np.ndarray
    body: np.ndarray
    element: np.ndarray
    normal_quality: np.ndarray
    normal_estimated: np.ndarray
    bad: np.ndarray
    circle_center: np.ndarray  # (M, d) [m] osculating circle of an estimated curved wall (NaN: flat/declared)
    circle_radius: np.ndarray  # (M,) [m] its radius at the surface (NaN: flat or declared)
    circle_side: np.ndarray  # (M,) +1 fluid outside the circle, -1 inside
    fluid_position: np.ndarray
    fluid_velocity: np.ndarray
    fluid_particle: np.ndarray
    solid_position: np.ndarray
    solid_velocity: np.ndarray
    solid_body: np.ndarray
    solid_particle: np.ndarray
    neighbors: object = field(default=pairs_within)
    #: (M,) int8 hard status set by the scene itself (``off_surface``, ``bad_input``), 0 elsewhere; those
    #: rows are also ``bad`` (no estimator fits them); :func:`~mpsshear.estimators.scene_flags.apply_scene_flags` writes them into a result
    flag: np.ndarray | None = None
    #: body indices of declared walls with no wall particle on their surface but fluid within reach of
    #: it: not estimated here (the surface sample points of mpsshear.estimators.geometry_walls estimate there)
    geometry_walls: list = field(default_factory=list)
    #: (M,) bool: estimated 3D walls that curve (:data:`NO_CURVATURE_MIN`) but get no curvature correction
    curvature_uncorrected: np.ndarray | None = None
    #: (M, 3) axis of the osculating cylinder of an estimated curved 3D wall (NaN elsewhere), or None
    circle_axis: np.ndarray | None = None
    #: (M,) bool: facing particles of a declared wall whose row lies more than :data:`SURFACE_OFFSET_SPACINGS`
    #: off the surface (soft ``surface_offset``), or None
    surface_offset: np.ndarray | None = None
    #: (M, 3) [m], (M,) [m], (M,): the osculating sphere of an estimated sphere-like 3D wall (centre, radius
    #: at the surface, +1 fluid outside / -1 inside; NaN elsewhere), or None
    sphere_center: np.ndarray | None = None
    sphere_radius: np.ndarray | None = None
    sphere_side: np.ndarray | None = None
    #: the widest surface gather (:func:`mpsshear.estimators.gather.gather`), whose subsets serve every fit
    #: within its walls and reach; emptied once the snapshot's estimate is done
    samples_cache: dict = field(default_factory=dict)
    #: [m] the largest surface-centred radius the fits of this scene will ask for (0: unknown): the first
    #: gather searches that far, once, and the others take its subsets
    gather_reach: float = 0.0

    @property
    def n_walls(self) -> int:
        return len(self.particle)


def _components(position: np.ndarray, spacing: float, box: Box) -> np.ndarray:
    """Connected components (N,) of particles closer than 1.6 spacing (solid walls without surfaces)."""
    pairs = pairs_within(position, position, 1.6 * spacing, box=box)
    n = len(position)
    graph = coo_matrix((np.ones(len(pairs.query)), (pairs.query, pairs.index)), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    # number components by their first particle, so the order is reproducible
    first = np.full(labels.max() + 1, n)
    np.minimum.at(first, labels, np.arange(n))
    rank = np.argsort(np.argsort(first))
    return rank[labels]


def _assign(case_walls: list[dict], solid_pos: np.ndarray, fluid_pos: np.ndarray, spacing: float, box: Box,
            dimension: int, source: str):
    """Body index (S,) of every solid particle and the list of (name, parsed surface)."""
    surfaces = [geometry.parse_surface(w.get("surface"), dimension, w.get("name", "?")) for w in case_walls]
    declared = [i for i, s in enumerate(surfaces) if s is not None]
    undeclared = [i for i, s in enumerate(surfaces) if s is None]
    if len(fluid_pos):
        for i in declared:
            surfaces[i].orient(fluid_pos, 4 * spacing)
    body = np.full(len(solid_pos), -1, dtype=np.intp)
    if declared:
        # the nearest declared surface (the first on ties, as argmin), one surface at a time
        best = np.abs(surfaces[declared[0]].signed_distance(solid_pos, normals=False)[0])
        nearest = np.zeros(len(solid_pos), dtype=np.intp)
        for k, i in enumerate(declared[1:], start=1):
            dist = np.abs(surfaces[i].signed_distance(solid_pos, normals=False)[0])
            better = dist < best
            nearest[better] = k
            np.minimum(best, dist, out=best)
        close = best <= 4.0 * spacing if undeclared else np.ones(len(solid_pos), bool)
        body[close] = np.asarray(declared)[nearest[close]]
    rest = np.flatnonzero(body < 0)
    if len(rest) and len(undeclared) == 1:  # one wall without a surface takes them all, however they connect
        body[rest] = undeclared[0]
    elif len(rest):
        labels = _components(solid_pos[rest], spacing, box)
        n_comp = labels.max() + 1
        if undeclared and n_comp == len(undeclared):
            body[rest] = np.asarray(undeclared)[labels]
        elif not case_walls:
            names = [{"name": f"wall{k}"} for k in range(n_comp)]
            case_walls.extend(names)
            surfaces.extend([None] * n_comp)
            body[rest] = labels
        else:
            raise EstimatorError(
                f"{source}: the wall particles without a declared surface form {n_comp} separate walls but the "
                f"case lists {len(undeclared)} walls without one: declare each wall's surface in case walls[*].surface")
    return body, surfaces


def _later_radius(spacing: float, wall_offset: float, dim: int) -> float:
    """[m] the pairs among an estimated wall's facing particles that the refine, the osculating surfaces and
    (3D) the density elements of the surface points read; the surface points stand up to ``wall_offset`` off
    the particles (twice that between two points; a relative margin of 1e-9)."""
    if dim != 3:
        return FACING_PCA_RADIUS * spacing
    dense = geometry.DENSITY_REACH * spacing
    if wall_offset:
        dense = (dense + 2.0 * abs(wall_offset)) * (1.0 + 1e-9)
    return max(FACING_PCA_RADIUS * spacing, dense)


#: a wall whose facing particles are fewer than this fraction of its wall-kind ones (SPH rows) searches among
#: them afresh for the later neighbourhoods, rather than cutting them from the rough normals' search
RESEARCH_FRACTION = 0.6


def _among(shared: dict, rows: np.ndarray, radius: float, points: np.ndarray | None = None,
           box: Box | None = None, kept: dict | None = None):
    """The pairs among the wall rows ``rows`` (ascending) closer than ``radius`` [m], same body only, from
    each estimated body's one search (``shared``: body -> (its wall rows, their pairs)), numbered as
    ``rows``: what a search among ``rows`` would give, less the pairs across bodies (which every user of
    these pairs drops). ``points`` (len(rows), d): measure between these instead
    (:func:`~mpsshear.neighbors.pairs_among`). ``kept``: the last answer at each radius, given again for
    the same rows (the osculating surfaces ask for the refine's pairs)."""
    last = None if kept is None else kept.get(radius)
    if points is None and last is not None and np.array_equal(last[0], rows):
        return last[1]
    pairs = pairs_among_groups(list(shared.values()), rows, radius, points=points, box=box)
    if points is None and kept is not None:
        kept[radius] = (rows, pairs)
    return pairs


def build_scene(position: np.ndarray, velocity: np.ndarray, kind: np.ndarray, case: dict, *, spacing: float,
                box: Box, search_radius: float, wall_offset: float, source: str = "snapshot",
                neighbors=pairs_within, said: set | None = None) -> Scene:
    """Prepare one snapshot: ``position``/``velocity`` (N, d), ``kind`` (N,) data-model codes.

    ``search_radius`` [m] is the largest radius any later query uses (fluid farther than that from
    every wall is dropped before the neighbour search); ``wall_offset`` [m] moves the surface of
    walls without a declared surface from the particle centres toward the fluid; ``said``: the warnings
    already given by this wall_shear call (a flipped plane normal is said once).
    """
    dim = position.shape[1]
    finite = finite_rows(position)
    fluid_all = np.flatnonzero((kind == FLUID) & finite)
    solid_idx = np.flatnonzero(((kind == WALL) | (kind == DUMMY)) & finite)
    bad_walls = np.flatnonzero((kind == WALL) & ~finite)
    if len(solid_idx) == 0:
        raise EstimatorError(f"{source}: no wall particles (kind == wall) found: map the solver's wall type in the "
                             "case 'kinds' entry or the reader's alias table")
    walls_cfg = [dict(w) for w in (case.get("walls") or [])]
    solid_pos = take_rows(position, solid_idx)  # (column-wise gathers: fancy row indexing is slow)
    solid_vel = take_rows(velocity, solid_idx)
    fluid_pos_all = take_rows(position, fluid_all)
    check_periodic([fluid_pos_all, solid_pos], box, spacing, source)
    solid_body, surfaces = _assign(walls_cfg, solid_pos, fluid_pos_all, spacing, box, dim, source)
    orient_planes(walls_cfg, surfaces, fluid_pos_all, solid_pos, solid_body, search_radius, spacing, source, said)

    bodies = []
    for b, cfg in enumerate(walls_cfg):
        motion = geometry.parse_motion(cfg.get("motion"), dim)
        fitted = motion is None
        if fitted:
            mine = np.flatnonzero(solid_body == b)
            if len(mine):  # row gathers (bool-mask row indexing is an order of magnitude slower)
                pos_b = take_rows(solid_pos, mine)
                rotation, axis = may_rotate(surfaces[b], pos_b, box)
                motion = geometry.fit_rigid_motion(pos_b, take_rows(solid_vel, mine), rotation=rotation, axis=axis)
            else:
                motion = geometry.parse_motion({}, dim)
        bodies.append(Body(cfg.get("name", f"wall{b}"), surfaces[b], motion, fitted))

    is_wall = kind[solid_idx] == WALL
    check_motion(bodies, solid_body, solid_pos, solid_vel, is_wall, box, source)
    wall_rows = np.flatnonzero(is_wall)
    w_pos, w_body, w_part = take_rows(solid_pos, wall_rows), solid_body[wall_rows], solid_idx[wall_rows]
    normal = np.zeros_like(w_pos)
    quality = np.zeros(len(w_pos))
    estimated = np.zeros(len(w_pos), bool)
    point = w_pos.copy()
    w_dist = np.full(len(w_pos), np.nan)  # signed distance to the declared surface (NaN: estimated)
    shared = {}  # body -> (wall rows, the pairs among them: the rough normals', then _later_radius's)
    kept = {}  # radius -> (rows, pairs): _among's last answers
    for b, body in enumerate(bodies):
        mine = np.flatnonzero(w_body == b)
        if not len(mine):
            continue
        if body.surface is not None:
            dist, n = body.surface.signed_distance(w_pos[mine])
            w_dist[mine] = dist
            normal[mine] = n
            point[mine] = w_pos[mine] - dist[:, None] * n
        else:
            # rough normals (refined below from the facing row alone): PCA over the body's wall-kind
            # particles (MPS: the one wall row; SPH: all rows, which tilts them at open ends); their one
            # search serves every later neighbourhood among them (refine, osculating surfaces, densities)
            pca_radius = ROUGH_PCA_SPACINGS * spacing
            rough_pos, orient_radius = take_rows(w_pos, mine), 2.5 * pca_radius
            shared[b] = (mine, pairs_self(rough_pos, pca_radius, box=box))
            rough_pairs = shared[b][1]
            # the sign reads fluid within orient_radius only (estimate_normals: trees over the bands of fluid
            # near the wall, not over the whole snapshot)
            normal[mine], quality[mine], _ = geometry.estimate_normals(
                rough_pos, fluid_pos_all, pca_radius, box=box, orient_radius=orient_radius, pairs=rough_pairs)
            estimated[mine] = True
            point[mine] = w_pos[mine] + wall_offset * normal[mine]

    searched = {}  # the facing rows' candidate search, which the refined normals' test reuses
    facing = geometry.facing_mask(w_pos, normal, solid_pos, spacing, box=box, searched=searched)
    if estimated.any():
        # the rough normals above see every row of a multi-row wall (poor quality, tilted at open ends):
        # estimate again from the facing row alone, then keep the particles still facing with those
        later = _later_radius(spacing, wall_offset, dim)
        for b, (mine, pairs) in list(shared.items()):
            rows = mine[facing[mine]]
            if later > ROUGH_PCA_SPACINGS * spacing or len(rows) < RESEARCH_FRACTION * len(mine):
                shared[b] = (rows, pairs_self(take_rows(w_pos, rows), later, box=box))
        refined = np.flatnonzero(facing & estimated)
        fit = {}  # the refine's quadric fit, which the osculating surfaces reuse where their pairs are its
        normal[refined], quality[refined] = geometry.refine_normals(
            take_rows(w_pos, refined), take_rows(normal, refined), FACING_PCA_RADIUS * spacing, box=box,
            pairs=_among(shared, refined, FACING_PCA_RADIUS * spacing, kept=kept), fit=fit if dim == 3 else None)
        point[refined] = w_pos[refined] + wall_offset * normal[refined]
        if dim == 2:
            shared.clear()  # (its last use: the memory of the pairs back)
        again = np.flatnonzero(facing & estimated)
        facing[again] = geometry.facing_mask(take_rows(w_pos, again), take_rows(normal, again), solid_pos,
                                             spacing, box=box, searched=searched, rows=again)
        searched.clear()
    sel = np.flatnonzero(facing)
    w_body, w_part, quality, estimated, w_dist = (a[sel] for a in (w_body, w_part, quality, estimated, w_dist))
    w_pos, normal, point = (take_rows(a, sel) for a in (w_pos, normal, point))
    tangents = np.zeros((len(sel), dim - 1, dim))
    for b, body in enumerate(bodies):
        mine = w_body == b
        if mine.any():
            tangents[mine] = geometry.tangent_basis(normal[mine], body.surface)  # the surface's frame
    # wall particles off their declared surface (a stray block) are a group of their own: their feet on the
    # surface shared the elements of the wall's own row (top drag -7.1 % .. -12.5 % under a block)
    far = np.abs(w_dist) > OFF_SURFACE_SPACINGS * spacing + abs(wall_offset)  # NaN (estimated) is False
    # (an undeclared 3D scene's surface points are its particles: their 4 nearest from the refine's pairs)
    el_pairs = _among(shared, sel, FACING_PCA_RADIUS * spacing, kept=kept) \
        if dim == 3 and shared and estimated.all() and wall_offset == 0 else None
    element = geometry.surface_elements(point, tangents, np.where(far, -1 - w_body, w_body), spacing, box=box,
                                        pairs=el_pairs)
    # estimated curved walls (2D): an osculating circle through each wall particle's row, so that d is
    # the distance to the circle and the tangent turns with it, as on a declared cylinder
    circle_center = np.full((len(sel), dim), np.nan)
    circle_radius = np.full(len(sel), np.nan)
    circle_side = np.ones(len(sel))
    if dim == 2 and estimated.any():
        curv = geometry.local_curvature(w_pos, normal, tangents, np.where(estimated, w_body, -1), 3.1 * spacing,
                                        box=box, min_t=CURVATURE_MIN_T)
        curved = estimated & (np.abs(curv) * search_radius > 1e-6) & (quality <= POOR_NORMAL_QUALITY)  # no corners
        r_rows = 1.0 / np.abs(curv[curved])
        side = np.sign(curv[curved])
        circle_side[curved] = side
        circle_center[curved] = w_pos[curved] - (side * r_rows)[:, None] * normal[curved]
        circle_radius[curved] = r_rows + side * wall_offset
        two_r = 2.0 * circle_radius[curved]
        element[curved] = two_r * np.arcsin(np.clip(element[curved] / two_r, 0.0, 1.0))
    for b, body in enumerate(bodies):
        if body.surface is not None:
            mine = w_body == b  # (2D circles: chords between foot points -> arcs; a sphere's Voronoi cells)
            element[mine] = body.surface.surface_elements(point[mine], element[mine])
    uncorrected = np.zeros(len(sel), bool)
    circle_axis = None
    sphere_center = sphere_radius = sphere_side = None
    if dim == 3 and estimated.any():
        # estimated curved 3D walls: an osculating cylinder where the row is one (d to it, the tangents
        # turning with it, the swirl fitted curvature-aware), an osculating sphere where it is sphere-like
        # (d to it, the frame at each sample's foot); no_curvature where it curves otherwise (a saddle, a
        # corner, a poor normal)
        est = np.flatnonzero(estimated)
        osc_pairs = _among(shared, sel[est], FACING_PCA_RADIUS * spacing, kept=kept)
        osc = geometry.osculating_surfaces(take_rows(w_pos, est), take_rows(normal, est), w_body[est],
                                           FACING_PCA_RADIUS * spacing, box=box, pairs=osc_pairs, fit=fit)
        curv, axis, largest, cylindrical = osc["curvature"], osc["axis"], osc["largest"], osc["cylindrical"]
        curving = largest * search_radius > NO_CURVATURE_MIN
        fits = curving & cylindrical & (quality[est] <= POOR_NORMAL_QUALITY) & (np.abs(curv) * search_radius > 1e-6)
        k_sphere = osc["sphere_curvature"]
        round_ = curving & ~fits & osc["spherical"] & (quality[est] <= POOR_NORMAL_QUALITY) & \
            (np.abs(k_sphere) * search_radius > 1e-6)
        uncorrected[est[curving & ~fits & ~round_]] = True
        short = box.periodic & (box.length < 2.0 * FACING_PCA_RADIUS * spacing)
        if short.any() and curving.any():
            # the searches see one image of each particle: a neighbourhood longer than the period is
            # lopsided, which tilts the normals of a curved row (1.5 % on a pipe 6 spacings long)
            quality[est[curving]] = np.maximum(quality[est[curving]], 1.0)
            names = ", ".join(f"periodic.{'xyz'[k]} = {box.length[k]:.4g} m" for k in np.flatnonzero(short))
            warnings.warn(f"{source}: {names} is shorter than twice the reach of the normal estimation "
                          f"({2.0 * FACING_PCA_RADIUS * spacing:.4g} m): the normals of {int(curving.sum())} wall "
                          "particles on curved walls without a declared surface are approximate, flagged poor_normal; "
                          "declare the surfaces or give a longer period", stacklevel=3)
        rows = est[fits]
        if len(rows):
            r_rows = 1.0 / np.abs(curv[fits])
            side = np.sign(curv[fits])
            circle_axis = np.full((len(sel), dim), np.nan)
            circle_axis[rows] = axis[fits]
            circle_side[rows] = side
            circle_center[rows] = w_pos[rows] - (side * r_rows)[:, None] * normal[rows]
            circle_radius[rows] = r_rows + side * wall_offset
            tangents[rows] = geometry.axis_tangents(axis[fits], normal[rows])
        rows = est[round_]
        if len(rows):
            r_rows = 1.0 / np.abs(k_sphere[round_])
            side = np.sign(k_sphere[round_])
            sphere_center = np.full((len(sel), dim), np.nan)
            sphere_radius = np.full(len(sel), np.nan)
            sphere_side = np.ones(len(sel))
            sphere_side[rows] = side
            sphere_center[rows] = w_pos[rows] - (side * r_rows)[:, None] * normal[rows]
            sphere_radius[rows] = r_rows + side * wall_offset
        # their areas from the row's density (geometry.density_elements: the nearest-distance ones are ~3 %
        # large on quasi-uniform rows); flat rows, edges and outliers keep the nearest-distance areas
        curved = est[fits | round_]
        if len(curved):
            est_point = take_rows(point, est)
            moved = None if np.array_equal(est_point, take_rows(w_pos, est)) else est_point
            area, inner = geometry.density_elements(
                est_point, take_rows(normal, est), w_body[est], spacing, box=box,
                axis=None if circle_axis is None else take_rows(circle_axis, est), radius=circle_radius[est],
                pairs=_among(shared, sel[est], geometry.DENSITY_REACH * spacing, points=moved, box=box))
            take = (fits | round_) & inner & (area > 0.5 * element[est]) & (area < 2.0 * element[est])
            element[est[take]] = area[take]
        shared.clear()  # (their last use: the memory of the pairs back)
        kept.clear()
    w_vel = take_rows(velocity, w_part)
    bad = ~finite_rows(w_vel)
    flag = np.zeros(len(sel), np.int8)
    band = OFF_SURFACE_SPACINGS * spacing + abs(wall_offset)
    off = np.abs(w_dist) > band  # NaN (estimated walls) compares False
    geometry_walls = check_declared(bodies, w_body, w_pos, off, fluid_pos_all, search_radius, spacing, source)
    surface_offset = check_row_offset(bodies, w_body, w_dist, off, spacing, wall_offset, source)  # after tilt
    if off.any():
        flag[off] = st.OFF_SURFACE
        warn_off_surface(bodies, w_body, w_dist, w_pos, off, band, source)

    keep = near_mask(fluid_pos_all, point, search_radius, box=box) if len(point) else \
        np.zeros(len(fluid_all), bool)
    kept = np.flatnonzero(keep)
    fluid_idx = fluid_all[kept]
    fluid_pos = fluid_pos_all if len(kept) == len(fluid_all) else take_rows(fluid_pos_all, kept)
    fluid_vel = take_rows(velocity, fluid_idx)
    if len(fluid_idx) and not finite_rows(fluid_vel).any():
        warnings.warn(f"{source}: every fluid velocity near the walls is NaN or infinite ({len(fluid_idx)} "
                      "particles): all wall estimates flagged bad_input; check the velocity array of the file",
                      stacklevel=3)
        flag[~bad] = st.BAD_INPUT
    bad = bad | (flag > 0)
    if len(bad_walls):
        # padded or damaged wall particles: reported as bad_input rows
        w_part = np.concatenate([w_part, bad_walls])
        nan = np.full((len(bad_walls), dim), np.nan)
        w_pos, point, normal, w_vel = (np.concatenate([a, nan]) for a in (w_pos, point, normal, w_vel))
        tangents = np.concatenate([tangents, np.full((len(bad_walls), dim - 1, dim), np.nan)])
        w_body = np.concatenate([w_body, np.full(len(bad_walls), -1)])
        element = np.concatenate([element, np.full(len(bad_walls), np.nan)])
        quality = np.concatenate([quality, np.full(len(bad_walls), np.nan)])
        estimated = np.concatenate([estimated, np.zeros(len(bad_walls), bool)])
        bad = np.concatenate([bad, np.ones(len(bad_walls), bool)])
        flag = np.concatenate([flag, np.zeros(len(bad_walls), np.int8)])
        uncorrected = np.concatenate([uncorrected, np.zeros(len(bad_walls), bool)])
        surface_offset = np.concatenate([surface_offset, np.zeros(len(bad_walls), bool)])
        if circle_axis is not None:
            circle_axis = np.concatenate([circle_axis, nan])
        if sphere_radius is not None:
            sphere_center = np.concatenate([sphere_center, nan])
            sphere_radius = np.concatenate([sphere_radius, np.full(len(bad_walls), np.nan)])
            sphere_side = np.concatenate([sphere_side, np.ones(len(bad_walls))])
        circle_center = np.concatenate([circle_center, nan])
        circle_radius = np.concatenate([circle_radius, np.full(len(bad_walls), np.nan)])
        circle_side = np.concatenate([circle_side, np.ones(len(bad_walls))])
    return Scene(dim, spacing, box, bodies, w_part, w_pos, w_vel, point, normal, tangents, w_body, element,
                 quality, estimated, bad, circle_center, circle_radius, circle_side,
                 fluid_pos, fluid_vel, fluid_idx,
                 solid_pos, solid_vel, solid_body, solid_idx, neighbors, flag, geometry_walls, uncorrected, circle_axis,
                 surface_offset, sphere_center, sphere_radius, sphere_side)
