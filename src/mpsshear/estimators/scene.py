"""One snapshot prepared for the estimators: walls, bodies, normals, facing rows, motion, samples.

:func:`build_scene` turns the arrays of one snapshot and the case into a :class:`Scene` (facing
wall particles with their surface points, normals, tangents, body, rigid motion and surface
element). :func:`gather` then collects, for a set of wall particles and a search radius, the fluid
samples every estimator fits: normal distance ``d`` to the wall surface, tangential coordinates
``s`` and the tangential velocity ``u`` relative to the wall's rigid motion, all as flat pair arrays.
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
from mpsshear.io import wall_offset as wall_offset_convention
from mpsshear.neighbors import Box, finite_rows, near_mask, pairs_within, take_rows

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
#: [degrees] a declared plane whose facing wall particles lie along a plane this much tilted from it is refused
PLANE_ANGLE_DEGREES = 2.0
#: [spacings] a declared surface from which the median facing wall particle (of those within the off_surface
#: band) lies this much farther or nearer than the solver's wall offset is refused: a whole row off (the
#: surface one spacing off, dummy rows taken as the wall). Measured |median - expected| <= 4e-5 spacings on
#: every layout the tests use (MPS rows on the surface, SPH rows half a spacing inside, the real JAX-SPH and
#: PySPH data); above a half spacing, so that a surface at the particle centres with offset 0.5 (or the
#: reverse) is not refused on float noise
ROW_OFFSET_SPACINGS = 0.75
#: [spacings] below that refusal, a median offset beyond this flags every point of the wall surface_offset
#: (soft) with one warning line: half a spacing off gave -7.9 % (Poiseuille), +2.1 % (JAX-SPH planes at
#: the row centres), -4 % (Taylor-Couette inner radius); the honest offsets are <= 4e-5 spacings (above)
SURFACE_OFFSET_SPACINGS = 0.1
#: an estimated 3D wall whose facing row curves by more than this over the search radius (largest
#: principal curvature x radius) is flagged no_curvature: 3D estimated walls get no curvature correction
NO_CURVATURE_MIN = 0.01
#: :func:`no_slip_test`: the free intercept of a quadratic fit is this many standard errors from zero...
NO_SLIP_T = 8.0
#: ... and at least this fraction of the RMS relative velocity of the samples: the data contradict a
#: method that forces zero relative velocity at the declared surface (``linear``)
NO_SLIP_REL = 0.1
#: [spacings] the quadratic of :func:`no_slip_test` fits at least this far (three normal layers)
NO_SLIP_RADIUS = 3.6
#: a declared wall motion whose RMS difference from its wall particles' velocities exceeds this fraction of the
#: wall speed is refused. Measured 0 on the reference solver's Taylor-Couette run (rotating inner wall, its
#: velocities stored with the positions) and on every synthetic layout (exact rigid motion); PySPH and JAX-SPH
#: write their walls at rest (not compared). 1 %: a spin or speed 1 % off is about as far off in the stress
MOTION_MISMATCH = 0.01
#: [spacings] fit radii accepted by :func:`check_radius`
RADIUS_BOUNDS = (1.0, 30.0)
#: the periodic-box check (:func:`check_periodic`), in spacings: particles may lie this far outside the box
#: (the committed solver files and the synthetic layouts all lie inside it); the period may exceed their
#: extent by this much (the reference solver's lattice: exactly 1; PySPH 0.63, JAX-SPH 0.55-0.98, the
#: synthetic layouts 0.1-1); the median distance across the seam (:func:`_seam_distance`) must lie in this
#: band (1.0 in every committed solver file and synthetic layout with walls; the fluid alone of the
#: synthetic jittered layouts, jitter up to 0.49, and relaxed ones 0.74-1.08)
PERIOD_OUTSIDE_SPACINGS = 0.25
PERIOD_GAP_SPACINGS = 1.5
PERIOD_SEAM_SPACINGS = (0.6, 1.35)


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
    #: rows are also ``bad`` (no estimator fits them); :func:`apply_scene_flags` writes them into a result
    flag: np.ndarray | None = None
    #: body indices of declared walls with no wall particle on their surface but fluid within reach of
    #: it: not estimated here (the surface sample points of mpsshear.surfaces estimate there)
    geometry_walls: list = field(default_factory=list)
    #: (M,) bool: estimated 3D walls that curve (:data:`NO_CURVATURE_MIN`) but get no curvature correction
    curvature_uncorrected: np.ndarray | None = None
    #: (M, 3) axis of the osculating cylinder of an estimated curved 3D wall (NaN elsewhere), or None
    circle_axis: np.ndarray | None = None
    #: (M,) bool: facing particles of a declared wall whose row lies more than :data:`SURFACE_OFFSET_SPACINGS`
    #: off the surface (soft ``surface_offset``), or None
    surface_offset: np.ndarray | None = None

    @property
    def n_walls(self) -> int:
        return len(self.particle)


# ----------------------------------------------------------------------------------------------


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
    for i in declared:
        s = surfaces[i]
        if s["kind"] == "cylinder" and len(fluid_pos):
            s["side"] = geometry.cylinder_side(s, fluid_pos, 4 * spacing)
    body = np.full(len(solid_pos), -1, dtype=np.intp)
    if declared:
        # the nearest declared surface (the first on ties, as argmin), one surface at a time
        best = np.abs(geometry.signed_distance(surfaces[declared[0]], solid_pos, normals=False)[0])
        nearest = np.zeros(len(solid_pos), dtype=np.intp)
        for k, i in enumerate(declared[1:], start=1):
            dist = np.abs(geometry.signed_distance(surfaces[i], solid_pos, normals=False)[0])
            better = dist < best
            nearest[better] = k
            np.minimum(best, dist, out=best)
        close = best <= 4.0 * spacing if undeclared else np.ones(len(solid_pos), bool)
        body[close] = np.asarray(declared)[nearest[close]]
    rest = np.flatnonzero(body < 0)
    if len(rest):
        labels = _components(solid_pos[rest], spacing, box)
        n_comp = labels.max() + 1
        if undeclared and n_comp == len(undeclared):
            body[rest] = np.asarray(undeclared)[labels]
        elif not case_walls:
            names = [{"name": f"wall{k}"} for k in range(n_comp)]
            case_walls.extend(names)
            surfaces.extend([None] * n_comp)
            body[rest] = labels
        elif len(undeclared) == 1:
            body[rest] = undeclared[0]
        else:
            raise EstimatorError(
                f"{source}: the wall particles without a declared surface form {n_comp} separate walls but the "
                f"case lists {len(undeclared)} walls without one: declare each wall's surface in case walls[*].surface")
    return body, surfaces


def _may_rotate(surface: dict | None, position: np.ndarray, box: Box):
    """Which rotation a wall's fitted motion may include: ``(rotation, axis)``. None for planes; for
    a wall that spans one periodic axis (in 3D) only the rotation about that axis (the coordinate
    along it, meaningless across the period, does not enter ``omega x r``); none for a wall spanning
    a periodic axis in 2D or two of them (rotating those is meaningless, and fitting one to non-rigid
    wall velocities would bias the slopes); else a free rotation."""
    if surface is not None and surface["kind"] == "plane":
        return False, None
    spans = [k for k in np.flatnonzero(box.periodic) if np.ptp(position[:, k]) > 0.8 * box.length[k]]
    if not spans:
        return True, None
    if position.shape[1] == 3 and len(spans) == 1:
        return True, np.eye(3)[spans[0]]
    return False, None


def check_radius(radius: float, spacing: float, source: str = "wall_shear") -> None:
    """Refuse a fit radius [m] outside :data:`RADIUS_BOUNDS` spacings: below one spacing it cannot reach
    the fluid rows a fit needs (every particle would be no_fluid or too_few), above 30 it averages
    over the flow rather than measuring its gradient at the wall."""
    lo, hi = RADIUS_BOUNDS
    if not (np.isfinite(radius) and lo * spacing <= radius <= hi * spacing):
        raise EstimatorError(f"{source}: fit radius {radius:.6g} m is {radius / spacing:.3g} spacings (spacing "
                             f"{spacing:.6g} m): use {lo:g} to {hi:g} spacings (--radius / radius_spacings), or "
                             "correct the spacing")


def check_periodic(positions: list, box: Box, spacing: float, source: str) -> None:
    """Refuse a periodic box that does not fit the particles (``positions``: (N, d) arrays, finite, [m]).

    Refused: a particle outside ``[lo, hi]`` by more than :data:`PERIOD_OUTSIDE_SPACINGS` spacings (a
    shifted box), a period longer than the particles' extent by more than :data:`PERIOD_GAP_SPACINGS`
    spacings (a gap that periodicity would close), and a period whose seam the particles do not cross
    as they cross the rest of the box: the median distance of the low end's particles to the nearest of
    the high end's periodic images outside :data:`PERIOD_SEAM_SPACINGS` spacings (the two ends meet, or
    a gap is left). A period 6 % long moved the drag by 6 %, and half the real period kept the mean and
    halved the drag, silently."""
    positions = [p for p in positions if len(p)]
    if not positions:
        return
    for k in np.flatnonzero(box.periodic):
        name = "xyz"[k]
        lo, length = float(box.lower[k]), float(box.length[k])
        low, high = min(float(p[:, k].min()) for p in positions), max(float(p[:, k].max()) for p in positions)
        where = f"{source}: case periodic.{name} = [{lo:.6g}, {lo + length:.6g}]"
        tidy = 1e-6 * spacing  # (the bounds to a millionth of a spacing: no 3.5e-18 for 0)
        start, stop = (round(v / tidy) * tidy for v in (low - 0.5 * spacing, high + 0.5 * spacing))
        implied = (f"set periodic.{name} (--periodic {name}=LO:HI) to the period of the data, about "
                   f"[{start:.6g}, {stop:.6g}] (their extent + one spacing "
                   f"{spacing:.6g} m), or remove it if the flow is not periodic along {name}")
        tol = PERIOD_OUTSIDE_SPACINGS * spacing
        if low < lo - tol or high > lo + length + tol:
            raise EstimatorError(f"{where} but the particles span {name} = {low:.6g} to {high:.6g}: {implied}")
        gap = length - (high - low)
        if gap > PERIOD_GAP_SPACINGS * spacing:
            raise EstimatorError(f"{where} is longer than the particles' extent along {name} ({high - low:.6g} m) by "
                                 f"{gap / spacing:.3g} spacings: {implied}")
        seam = _seam_distance(positions, k, (low, high), length, spacing)
        short, long = PERIOD_SEAM_SPACINGS
        if not short * spacing <= seam <= long * spacing:
            raise EstimatorError(f"{where} is too {'short' if seam < short * spacing else 'long'}: across its seam "
                                 f"the particles of the two ends are {seam / spacing:.3g} spacings apart (median), "
                                 f"not about one: {implied}")


def _seam_distance(positions: list, k: int, ends: tuple, length: float, spacing: float) -> float:
    """The median distance [m] from the particles (``positions``: (N, d) arrays [m]) within half a
    ``spacing`` of the low end along axis ``k`` (its first row) to the nearest of those within 1.5
    spacings of the high end, moved down by the period ``length`` [m] (their periodic image across the
    seam); ``ends`` = (low, high) [m] the particles' extremes along ``k``."""
    from scipy.spatial import cKDTree

    low, high = ends  # (on a thin extrusion the two ends' sets share particles: each meets its own image)
    a = np.concatenate([p[p[:, k] <= low + 0.5 * spacing] for p in positions])
    b = np.concatenate([p[p[:, k] >= high - 1.5 * spacing] for p in positions]).astype(float)
    b[:, k] -= length
    dist, _ = cKDTree(b).query(a, k=1)
    return float(np.median(dist))


def _orient_planes(walls_cfg: list[dict], surfaces: list, fluid_pos: np.ndarray, solid_pos: np.ndarray,
                   solid_body: np.ndarray, reach: float, spacing: float, source: str, said: set | None = None) -> None:
    """Make every declared plane's normal point into the fluid within ``reach`` [m] of it (and within
    ``reach`` of the bounding box of the wall's own solid particles, when it has any: a finite wall
    around whose end the fluid flows): flipped with a warning when that fluid lies entirely on the
    other side, refused when it lies on both. The flip's warning names the case, not the snapshot, and is
    given once per wall in ``said`` (the wall_shear call's set of warnings given)."""
    if not len(fluid_pos):
        return
    for i, surface in enumerate(surfaces):
        if surface is None or surface["kind"] != "plane":
            continue
        # counts on a strided sample of about ORIENT_SAMPLE fluid particles (a large snapshot's sides are
        # clear from it); on every particle where the sample has few near the wall
        front, back = _plane_sides(surface, fluid_pos[::max(1, len(fluid_pos) // ORIENT_SAMPLE)], solid_pos,
                                   solid_body == i, reach, spacing)
        if front + back < 500 and len(fluid_pos) > ORIENT_SAMPLE:
            front, back = _plane_sides(surface, fluid_pos, solid_pos, solid_body == i, reach, spacing)
        name = walls_cfg[i].get("name", f"wall{i}")
        where = f"{source}: case walls[{name}].surface.plane.normal {np.round(surface['normal'], 6).tolist()}"
        if back == 0:
            continue
        if front == 0:
            surface["normal"] = -surface["normal"]
            message = (f"case walls[{name}].surface.plane.normal {np.round(-surface['normal'], 6).tolist()} points "
                       f"away from the fluid (the fluid within {reach:.3g} m of it lies behind it): flipped; give "
                       "the normal into the fluid")
            if said is None or message not in said:
                warnings.warn(message, stacklevel=4)
                if said is not None:
                    said.add(message)
        elif min(front, back) > 0.05 * (front + back):
            raise EstimatorError(f"{where}: the fluid within {reach:.3g} m of the plane lies on both sides ({front} in "
                                 f"front, {back} behind): declare the plane where the fluid is on one side, with the "
                                 "normal into it")


#: fluid particles (at most about) whose sides of a declared plane decide its orientation
ORIENT_SAMPLE = 50_000


def _plane_sides(surface: dict, fluid_pos: np.ndarray, solid_pos: np.ndarray, mine: np.ndarray, reach: float,
                 spacing: float) -> tuple[int, int]:
    """Fluid particles more than a spacing in front of / behind a plane, within ``reach`` [m] of it
    and of the bounding box of the wall's solid particles ``mine`` (S,) bool (when it has any)."""
    dist, _ = geometry.signed_distance(surface, fluid_pos, normals=False)
    near = np.flatnonzero(np.abs(dist) <= reach)
    mine = np.flatnonzero(mine)
    if len(mine):
        inside = np.ones(len(near), bool)
        for k in range(fluid_pos.shape[1]):  # a loop over axes
            col, f = np.take(solid_pos[:, k], mine), np.take(fluid_pos[:, k], near)
            inside &= (f >= col.min() - reach) & (f <= col.max() + reach)
        near = near[inside]
    dist = np.take(dist, near)
    return int(np.count_nonzero(dist > spacing)), int(np.count_nonzero(dist < -spacing))


def _warn_off_surface(bodies, w_body, w_dist, w_pos, off, band, source) -> None:
    """One warning line per wall whose facing particles lie off its declared surface: how many, how
    far and where."""
    for b in np.unique(w_body[off]):
        mine = off & (w_body == b)
        pts = w_pos[mine]
        lo, hi = np.abs(w_dist[mine]).min(), np.abs(w_dist[mine]).max()
        box_lo = np.round(pts.min(axis=0), 4).tolist()
        box_hi = np.round(pts.max(axis=0), 4).tolist()
        warnings.warn(f"{source}: {int(mine.sum())} wall particles lie {lo:.3g} to {hi:.3g} m from the declared "
                      f"surface of wall '{bodies[b].name}', beyond {band:.3g} m (between {box_lo} and {box_hi}): "
                      "flagged off_surface, not projected; declare their wall or correct the surface", stacklevel=4)


def _check_declared(bodies, w_body, w_pos, off, fluid_pos, reach, spacing, source) -> list:
    """Every declared wall against the particles: its facing wall particles on a plane must lie along
    it (refused when they lie along a plane tilted by more than :data:`PLANE_ANGLE_DEGREES`); a
    wall with none on its surface is refused when no fluid is within ``reach`` [m] of the surface
    either, and otherwise returned (body index) for the surface sample points, with a warning."""
    geometry_walls = []
    dim = w_pos.shape[1]
    for b, body in enumerate(bodies):
        if body.surface is None:
            continue
        on = np.flatnonzero((w_body == b) & ~off)
        where = f"{source}: case walls[{body.name}].surface"
        if len(on) == 0:
            near = np.abs(geometry.signed_distance(body.surface, fluid_pos, normals=False)[0]) <= reach \
                if len(fluid_pos) else np.zeros(0, bool)
            if not near.any():
                gap = np.abs(geometry.signed_distance(body.surface, np.concatenate([fluid_pos, w_pos]),
                                                      normals=False)[0]).min() if len(fluid_pos) + len(w_pos) else np.inf
                raise EstimatorError(f"{where}: no wall particle and no fluid within {reach:.3g} m of it (the nearest "
                                     f"particle is {gap:.3g} m away): correct its position or remove the wall")
            geometry_walls.append(b)
            warnings.warn(f"{where}: no wall particles on it, {int(near.sum())} fluid particles near it: not estimated "
                          "from wall particles (surface sample points)", stacklevel=4)
            continue
        if body.surface["kind"] != "plane" or len(on) < 2 * dim:
            continue
        pts = w_pos[on] - w_pos[on].mean(axis=0)
        evals, evecs = np.linalg.eigh(pts.T @ pts / len(on))
        if not evals[0] < 0.01 * evals[1]:
            continue  # the particles do not lie along one plane (a short wall, clutter): nothing to compare
        cos = abs(float(evecs[:, 0] @ body.surface["normal"]))
        angle = np.degrees(np.arccos(min(cos, 1.0)))
        if angle > PLANE_ANGLE_DEGREES:
            fitted = np.round(evecs[:, 0] * np.sign(evecs[:, 0] @ body.surface["normal"]), 4).tolist()
            raise EstimatorError(f"{where}.plane.normal {np.round(body.surface['normal'], 4).tolist()} disagrees with "
                                 f"its wall particles, which lie along a plane of normal {fitted} ({angle:.3g} degrees "
                                 "apart): correct the declared normal")
    return geometry_walls


def _surface_fix(surface: dict, shift: float) -> str:
    """How to move a declared surface by ``shift`` [m] along its normal into the fluid."""
    if surface["kind"] == "plane":
        return f"move the plane's point to {np.round(surface['point'] + shift * surface['normal'], 6).tolist()}"
    if surface["kind"] == "cylinder":
        return f"set the cylinder radius to {surface['radius'] + surface.get('side', 1.0) * shift:.6g} m"
    return "correct the surface"


def _say_other_convention(body, verdict, table_offset: float) -> None:
    """One line per wall (named by the case: said once) when the declared surface sits where the other
    wall-row convention puts it, not the table's: used as declared, nothing flagged."""
    warnings.warn(f"case walls[{body.name}].surface: its facing wall row lies {round(verdict.offset, 3) + 0.0:g} spacings behind it: "
                  f"{wall_offset_convention.describe_convention(verdict.convention)}, not the solver table's "
                  f"{table_offset:g}; the surface is used as declared", stacklevel=5)


def _check_row_offset(bodies, w_body, w_dist, off, spacing, wall_offset, source) -> np.ndarray:
    """A declared surface whose facing wall row lies a systematic distance off it: the median signed
    distance [m] of its facing wall particles within the off_surface band, against the expected
    ``-wall_offset`` (particle centres that far behind the surface). Refused beyond
    :data:`ROW_OFFSET_SPACINGS`; beyond :data:`SURFACE_OFFSET_SPACINGS` one warning line per wall and the
    returned (M,) bool mask of its facing particles (flagged ``surface_offset``)."""
    soft = np.zeros(len(w_body), bool)
    for b, body in enumerate(bodies):
        on = (w_body == b) & ~off & np.isfinite(w_dist)
        if body.surface is None or not on.any():
            continue
        measured = float(np.median(w_dist[on]))
        verdict = wall_offset_convention.judge(measured, spacing, wall_offset / spacing)
        shift = verdict.shift
        if verdict.verdict == "other_convention":  # measured, not assumed: both conventions are used as such
            _say_other_convention(body, verdict, wall_offset / spacing)
            continue
        if verdict.verdict == "ok":
            continue
        where = f"{source}: case walls[{body.name}].surface"
        side = "in front of" if measured > 0 else "behind"
        expected = "on it (the solver's wall offset is 0)" if wall_offset == 0 else \
            f"{wall_offset:.3g} m behind it (the solver's wall offset, {wall_offset / spacing:.3g} spacings)"
        lies = f"its facing wall row lies {abs(measured):.3g} m ({abs(measured) / spacing:.3g} spacings) {side} it"
        if verdict.verdict == "flag":
            soft |= (w_body == b) & ~off
            # named by the case, not the snapshot: the same line from every snapshot is said once
            warnings.warn(f"case walls[{body.name}].surface: {lies}, expected {expected}: its estimates are "
                          f"biased, flagged surface_offset; {_surface_fix(body.surface, shift)}", stacklevel=4)
            continue
        raise EstimatorError(f"{where}: {lies}, expected {expected}: {_surface_fix(body.surface, shift)}, or check "
                             "the kinds (--kinds, the case's 'kinds': dummy rows taken as the wall?)")
    return soft


def _fmt(value) -> str:
    """A scalar or vector for a message, 4 significant digits."""
    value = np.asarray(value, dtype=float)
    return f"{float(value):.4g}" if value.ndim == 0 else "[" + ", ".join(f"{v:.4g}" for v in value) + "]"


def _check_motion(bodies, solid_body, solid_pos, solid_vel, is_wall, box, source) -> None:
    """Refuse a declared wall motion its wall particles contradict: the RMS difference [m/s] between the wall-kind
    particles' velocities and the declared rigid motion at their centres beyond :data:`MOTION_MISMATCH` of the
    wall speed scale (the larger RMS of the two). The message names the key that differs from the particles'
    own rigid fit. Particles all at rest in the file are not compared: solvers that write no wall velocity
    (PySPH, JAX-SPH) leave the declared motion to the case, as before."""
    for b, body in enumerate(bodies):
        mine = np.flatnonzero((solid_body == b) & is_wall)
        if body.motion_fitted or not len(mine):
            continue
        pos, vel = take_rows(solid_pos, mine), take_rows(solid_vel, mine)
        good = finite_rows(pos) & finite_rows(vel)
        pos, vel = pos[good], vel[good]
        if not len(vel) or not np.any(vel):
            continue
        declared = geometry.rigid_velocity(body.motion, pos, box)
        mismatch = float(np.sqrt(np.mean(np.sum((vel - declared) ** 2, axis=1))))
        scale = max(np.sqrt(np.mean(np.sum(declared ** 2, axis=1))), np.sqrt(np.mean(np.sum(vel ** 2, axis=1))))
        if mismatch <= MOTION_MISMATCH * scale:
            continue
        rotation, axis = _may_rotate(body.surface, pos, box)
        fit = geometry.fit_rigid_motion(pos, vel, rotation=rotation, axis=axis)
        fit_spin = fit["angular_velocity"]
        spin = body.motion["angular_velocity"]
        key = f"walls[{body.name}].motion"
        if np.linalg.norm(np.subtract(fit_spin, spin)) > MOTION_MISMATCH * max(np.linalg.norm(fit_spin), np.linalg.norm(spin)):
            what = (f"{key}.angular_velocity = {_fmt(spin)} rad/s, but its {len(vel)} wall particles rotate at "
                    f"{_fmt(fit_spin)} rad/s")
        else:
            at_centre = geometry.rigid_velocity(fit, body.motion["center"][None, :], box)[0]
            what = (f"{key}.velocity = {_fmt(body.motion['velocity'])} m/s, but its {len(vel)} wall particles move at "
                    f"{_fmt(at_centre)} m/s")
        raise EstimatorError(f"{source}: case {what} (RMS velocity difference {mismatch:.3g} m/s, {mismatch / scale:.0%} "
                             f"of the wall speed): correct {key}, or remove it to fit the motion from the particles")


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
    _orient_planes(walls_cfg, surfaces, fluid_pos_all, solid_pos, solid_body, search_radius, spacing, source, said)

    bodies = []
    for b, cfg in enumerate(walls_cfg):
        motion = geometry.parse_motion(cfg.get("motion"), dim)
        fitted = motion is None
        if fitted:
            mine = np.flatnonzero(solid_body == b)
            if len(mine):  # row gathers (bool-mask row indexing is an order of magnitude slower)
                pos_b = take_rows(solid_pos, mine)
                rotation, axis = _may_rotate(surfaces[b], pos_b, box)
                motion = geometry.fit_rigid_motion(pos_b, take_rows(solid_vel, mine), rotation=rotation, axis=axis)
            else:
                motion = geometry.parse_motion({}, dim)
        bodies.append(Body(cfg.get("name", f"wall{b}"), surfaces[b], motion, fitted))

    is_wall = kind[solid_idx] == WALL
    _check_motion(bodies, solid_body, solid_pos, solid_vel, is_wall, box, source)
    wall_rows = np.flatnonzero(is_wall)
    w_pos, w_body, w_part = take_rows(solid_pos, wall_rows), solid_body[wall_rows], solid_idx[wall_rows]
    normal = np.zeros_like(w_pos)
    quality = np.zeros(len(w_pos))
    estimated = np.zeros(len(w_pos), bool)
    point = w_pos.copy()
    w_dist = np.full(len(w_pos), np.nan)  # signed distance to the declared surface (NaN: estimated)
    for b, body in enumerate(bodies):
        mine = np.flatnonzero(w_body == b)
        if not len(mine):
            continue
        if body.surface is not None:
            dist, n = geometry.signed_distance(body.surface, w_pos[mine])
            w_dist[mine] = dist
            normal[mine] = n
            point[mine] = w_pos[mine] - dist[:, None] * n
        else:
            # rough normals (refined below from the facing row alone): PCA over the body's wall-kind
            # particles (MPS: the one wall row; SPH: all rows, which tilts them at open ends)
            solid_mine = (solid_body == b) & is_wall
            pca_radius = ROUGH_PCA_SPACINGS * spacing
            n_all, q_all, _ = geometry.estimate_normals(take_rows(solid_pos, solid_mine), fluid_pos_all, pca_radius,
                                                        box=box, orient_radius=2.5 * pca_radius)
            # rows of the solid subset that are wall particles, in the order of `mine`
            lookup = np.full(len(solid_pos), -1)
            lookup[np.flatnonzero(solid_mine)] = np.arange(solid_mine.sum())
            rows = lookup[np.flatnonzero(is_wall)[mine]]
            normal[mine] = n_all[rows]
            quality[mine] = q_all[rows]
            estimated[mine] = True
            point[mine] = w_pos[mine] + wall_offset * normal[mine]

    facing = geometry.facing_mask(w_pos, normal, solid_pos, spacing, box=box)
    if estimated.any():
        # the rough normals above see every row of a multi-row wall (poor quality, tilted at open ends):
        # estimate again from the facing row alone, then keep the particles still facing with those
        for b, body in enumerate(bodies):
            rows = np.flatnonzero(facing & estimated & (w_body == b))
            if len(rows):
                normal[rows], quality[rows] = geometry.refine_normals(
                    take_rows(w_pos, rows), take_rows(normal, rows), FACING_PCA_RADIUS * spacing, box=box)
                point[rows] = w_pos[rows] + wall_offset * normal[rows]
        again = np.flatnonzero(facing & estimated)
        facing[again] = geometry.facing_mask(take_rows(w_pos, again), take_rows(normal, again), solid_pos,
                                             spacing, box=box)
    sel = np.flatnonzero(facing)
    w_body, w_part, quality, estimated, w_dist = (a[sel] for a in (w_body, w_part, quality, estimated, w_dist))
    w_pos, normal, point = (take_rows(a, sel) for a in (w_pos, normal, point))
    tangents = np.zeros((len(sel), dim - 1, dim))
    for b, body in enumerate(bodies):
        mine = w_body == b
        if mine.any():
            tangents[mine] = geometry.tangent_basis(normal[mine], body.surface)
    element = geometry.surface_elements(point, tangents, w_body, spacing, box=box)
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
        if body.surface is not None and body.surface["kind"] == "cylinder" and dim == 2:
            mine = w_body == b  # chords between foot points -> arcs of the circle
            two_r = 2.0 * body.surface["radius"]
            element[mine] = two_r * np.arcsin(np.clip(element[mine] / two_r, 0.0, 1.0))
    uncorrected = np.zeros(len(sel), bool)
    circle_axis = None
    if dim == 3 and estimated.any():
        # estimated curved 3D walls: an osculating cylinder where the row is one (d to it, the tangents
        # turning with it, the swirl fitted curvature-aware); no_curvature where it curves otherwise
        est = np.flatnonzero(estimated)
        curv, axis, largest, cylindrical = geometry.osculating_cylinder(
            take_rows(w_pos, est), take_rows(normal, est), w_body[est], FACING_PCA_RADIUS * spacing, box=box)
        curving = largest * search_radius > NO_CURVATURE_MIN
        fits = curving & cylindrical & (quality[est] <= POOR_NORMAL_QUALITY) & (np.abs(curv) * search_radius > 1e-6)
        uncorrected[est[curving & ~fits]] = True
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
    w_vel = take_rows(velocity, w_part)
    bad = ~finite_rows(w_vel)
    flag = np.zeros(len(sel), np.int8)
    band = OFF_SURFACE_SPACINGS * spacing + abs(wall_offset)
    off = np.abs(w_dist) > band  # NaN (estimated walls) compares False
    geometry_walls = _check_declared(bodies, w_body, w_pos, off, fluid_pos_all, search_radius, spacing, source)
    surface_offset = _check_row_offset(bodies, w_body, w_dist, off, spacing, wall_offset, source)  # after tilt
    if off.any():
        flag[off] = st.OFF_SURFACE
        _warn_off_surface(bodies, w_body, w_dist, w_pos, off, band, source)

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
        circle_center = np.concatenate([circle_center, nan])
        circle_radius = np.concatenate([circle_radius, np.full(len(bad_walls), np.nan)])
        circle_side = np.concatenate([circle_side, np.ones(len(bad_walls))])
    return Scene(dim, spacing, box, bodies, w_part, w_pos, w_vel, point, normal, tangents, w_body, element,
                 quality, estimated, bad, circle_center, circle_radius, circle_side,
                 fluid_pos, fluid_vel, fluid_idx,
                 solid_pos, solid_vel, solid_body, solid_idx, neighbors, flag, geometry_walls, uncorrected, circle_axis,
                 surface_offset)


def no_slip_test(scene: Scene, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Whether the data allow zero relative velocity at the declared wall surface, per wall particle.

    Fits ``u = a + b d + c d^2`` (free intercept, plain wall distance ``d``) to the samples within
    ``max(radius, NO_SLIP_RADIUS spacings)`` [m] of each wall particle's surface point (the fit needs
    three normal layers) and returns ``(t (M,), rel (M,))``: ``|a| / se(a)`` and ``|a|`` over the RMS
    relative velocity of the samples (vector norms in 3D); NaN where the fit is rank deficient or
    has no samples. Measured (synthetic, resolution 20-40; velocity noise 1 % of the peak): an effective
    no-slip point 0.57 spacing beyond the declared surface gives rel 0.25-0.31 and t 1e13-1e14 (noisy:
    t 14-23); fields that satisfy no-slip give t < 4.4 with noise and, without noise, rel < 1e-12,
    except where the quadratic does not describe the profile (a start-up boundary layer a few
    spacings thick: t 1e12, rel 0.054; Taylor-Couette rings: rel 0.01) -- hence both thresholds.
    """
    from mpsshear.estimators.lsq import batched_lstsq  # (lsq imports nothing of the scene)

    m = scene.n_walls
    r = max(float(radius), NO_SLIP_RADIUS * scene.spacing)
    samples = gather(scene, r, tangential=False)
    g, x, u = samples.wall, samples.d / r, samples.u
    design = np.empty((3, len(x))).T
    design[:, 0], design[:, 1], design[:, 2] = 1.0, x, x * x
    fit = batched_lstsq(g, design, u, m, ones_column=True)
    c = np.zeros((m, 3))
    c[:, 0] = 1.0
    a, se = fit.contrast(c)
    a_norm, se_norm = np.linalg.norm(a, axis=1), np.linalg.norm(se, axis=1)
    u_rms = np.sqrt(np.bincount(g, np.sum(u * u, axis=1), m) / np.maximum(fit.count, 1))
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(se_norm > 0, a_norm / se_norm, np.where(a_norm > 0, np.inf, 0.0))
        rel = np.where(u_rms > 0, a_norm / u_rms, 0.0)
    usable = (fit.count >= 4) & (fit.condition <= 1e4)
    return np.where(usable, t, np.nan), np.where(usable, rel, np.nan)


def flag_no_slip(scene: Scene, out: dict, radius: float) -> dict:
    """``assumption_violated`` (NaN) where :func:`no_slip_test` says the relative velocity at the
    declared surface is not zero: ``t > NO_SLIP_T`` and ``rel > NO_SLIP_REL``. For methods that force
    it to zero (``linear``); a one-line warning gives the count."""
    t, rel = no_slip_test(scene, radius)
    hit = (t > NO_SLIP_T) & (rel > NO_SLIP_REL) & (np.asarray(out["status"]) < st.FAILED)
    if hit.any():
        out["status"] = np.where(hit, st.ASSUMPTION_VIOLATED, out["status"]).astype(np.int8)
        for key in ("shear_rate", "std_error"):
            out[key] = np.array(out[key], dtype=float, copy=True)
            out[key][hit] = np.nan
        warnings.warn(f"{int(hit.sum())} of {scene.n_walls} wall particles: the velocity at the declared wall "
                      f"surface is not the wall's (a free intercept {np.nanmedian(rel[hit]):.2g} of the velocity "
                      f"scale, {np.nanmedian(t[hit]):.3g} standard errors from zero): flagged assumption_violated; "
                      "use the default method (free intercept)", stacklevel=3)
    return out


def curved_walls(scene: Scene) -> np.ndarray:
    """(M,) bool: wall particles on a curved wall (a declared cylinder, an estimated row with an
    osculating circle, an estimated 3D wall that curves)."""
    out = np.isfinite(scene.circle_radius)
    for b, body in enumerate(scene.bodies):
        if body.surface is not None and body.surface["kind"] == "cylinder":
            out |= scene.body == b
    if scene.curvature_uncorrected is not None:
        out |= scene.curvature_uncorrected
    return out


def apply_scene_flags(scene: Scene, out: dict, *, curvature_aware: bool = True) -> dict:
    """Write the scene's own flags into an estimator's per-wall output (``status`` (M,),
    ``shear_rate``/``std_error`` (M, d-1)): the hard ones of ``scene.flag`` (off_surface, bad_input;
    NaN there), the soft ``surface_offset`` of :func:`_check_row_offset` and the soft ``no_curvature`` where the wall curves and nothing corrects for it (an
    estimated 3D wall; every curved wall when the method is not ``curvature_aware``, as ``paper``'s
    particle-centred fit)."""
    status = np.asarray(out["status"])
    if scene.surface_offset is not None and scene.surface_offset.any():
        soft = scene.surface_offset & (status < st.FAILED)
        out["status"] = status = np.where(soft, np.maximum(status, st.SURFACE_OFFSET), status).astype(np.int8)
    blind = curved_walls(scene) if not curvature_aware else scene.curvature_uncorrected
    if blind is not None and blind.any():
        soft = blind & (status < st.FAILED)
        out["status"] = status = np.where(soft, np.maximum(status, st.NO_CURVATURE), status).astype(np.int8)
    if scene.flag is None or not scene.flag.any():
        return out
    mine = scene.flag > 0
    out["status"] = np.where(mine, scene.flag, out["status"]).astype(np.int8)
    for key in ("shear_rate", "std_error"):
        out[key] = np.array(out[key], dtype=float, copy=True)
        out[key][mine] = np.nan
    return out


# ----------------------------------------------------------------------------------------------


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
        if spec.surface is None or spec.surface["kind"] == "plane":
            simple_body[b] = True
            velocity[b] = spec.motion["velocity"]
            if spec.surface is not None:
                plane_body[b] = True
                plane_point[b] = spec.surface["point"]
    body = np.where(scene.body >= 0, scene.body, n_b - 1)
    plane = plane_body[body]
    simple = simple_body[body] & (plane | ~np.isfinite(scene.circle_radius))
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
    centres = take_rows(scene.point if centre == "surface" else scene.wall_position, walls_ok)
    r = np.asarray(radius, dtype=float)
    r = r[ok] if r.ndim else r
    if r.ndim and len(r) and bool(np.all(r == r[0])):
        r = r[0]  # one radius (the first pass): no per-pair trimming in the search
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
    per-sample geometry of their body: rigid motion with rotation, declared cylinders (and planes
    of rotating bodies), osculating circles of estimated curved walls."""
    wall_r = wall[rest]
    x = take_rows(scene.point, wall_r) + take_rows(disp, rest)
    vel_r = take_rows(vel, rest)
    body = np.take(scene.body, wall_r)
    for b, spec in enumerate(scene.bodies):
        sub = np.flatnonzero(body == b)
        if not len(sub):
            continue
        mine = rest[sub]
        x_m = x[sub]
        rel = vel_r[sub] - geometry.rigid_velocity(spec.motion, x_m)
        wall_m = wall_r[sub]
        if spec.surface is not None and "fluid_distance" in spec.surface:
            # --- surfaces hook (mpsshear.surfaces_mesh): a wall mesh's VTK distances and foot normals,
            # measured once per fluid particle of the scene
            from mpsshear.surfaces_mesh import pair_geometry

            d[mine], t_j = pair_geometry(spec.surface, fluid[mine], x_m - scene.point[wall_m], scene.normal[wall_m],
                                         scene.tangents[wall_m])
            circ = np.flatnonzero(np.isfinite(scene.circle_radius[wall_m]))  # a curved 2D mesh's osculating circles
            rho[mine[circ]] = scene.circle_radius[wall_m[circ]] + scene.circle_side[wall_m[circ]] * d[mine[circ]]
        elif spec.surface is not None:
            d[mine], n_j = geometry.signed_distance(spec.surface, x_m)
            t_j = geometry.tangent_basis(n_j, spec.surface)
            if spec.surface["kind"] == "cylinder":
                rho[mine] = spec.surface["radius"] + spec.surface["side"] * d[mine]
        else:
            t_j = scene.tangents[wall_m]
            circ = np.flatnonzero(np.isfinite(scene.circle_radius[wall_m]))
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
                t_j[circ] = geometry.tangent_basis(n_j) if scene.dimension == 2 else geometry.axis_tangents(a_c, n_j)
                rho[mine[circ]] = rho_c
        u[mine] = _along(t_j, rel)
