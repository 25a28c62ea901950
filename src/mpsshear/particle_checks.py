"""Particles the data cannot hold, checked before any scene is built: plain functions over arrays.

- :func:`coincident`: particles at one position (within :data:`COINCIDENT_SPACINGS`). Exact copies (same
  kind and velocity: every wall particle written twice doubled the drag) are merged, i.e. the copies get
  kind ``other`` and are ignored, with a warning; coincident particles that differ are refused.
- :func:`position_resolution`: the coordinate resolution [spacings] of positions stored as float32 (at
  1e4 m from the origin float32 resolves 1e-3 m, 0.06 spacings of a 0.016 m lattice: +5.5 / -10.4 %).
- :func:`check_declared_planes`: declared planes along a periodic axis, which cut the fluid (a 3D channel's
  planes written in 2D form, the point on the seam), are refused with the fix (a plane with fluid on both
  sides near it is refused by the scene, estimators/scene.py).
- :func:`check_kinds`: kind codes that look swapped (the wall rows read as fluid) are refused first.

Wall particles off every declared surface (a stray block) are the scene's: flagged off_surface, named in
one warning, never projected (their feet no longer share the wall row's elements, estimators/scene.py).
Imports the data model, the errors, the neighbour search and the geometry (below the estimators).

Speed (issue 18): with ``reach`` (as ``wall_shear`` calls it) the coincident search reads the solid
particles and the fluid within the scene's reach of them (and of declared walls without particles) only,
its cells sorted by one int64 key: ``screen`` 0.076 / 0.097 s of CPU before, 0.028 / 0.036 s after on the
a/l0 = 20 sphere of benchmarks/bench_bodies.py (undeclared / declared; cProfile, before and after run one
after the other), and in a 3.77x larger box 0.33 s before, 0.05 s after.
"""

from __future__ import annotations

import warnings

import numpy as np

from mpsshear import geometry
from mpsshear.datamodel import AXES, DUMMY, FLUID, OTHER, WALL
from mpsshear.errors import EstimatorError
from mpsshear.neighbors import Box, column_max, column_min, finite_rows, near_mask, take_rows

__all__ = ["screen", "coincident", "near_walls", "check_kinds", "position_resolution", "resolution_verdict", "check_declared_planes",
           "COINCIDENT_SPACINGS", "RESOLUTION_WARN_SPACINGS", "RESOLUTION_FAIL_SPACINGS"]

#: [spacings] two particles closer than this are at one position: no particle method keeps particles this
#: close (the jittered synthetic layouts, jitter up to 0.49 spacings, keep >= 0.02; relaxed ones >= 0.5)
COINCIDENT_SPACINGS = 1e-3
#: [spacings] positions stored with a coarser resolution than this are warned about, and beyond
#: :data:`RESOLUTION_FAIL_SPACINGS` every estimate of the snapshot is flagged bad_input (NaN). Measured on the
#: exact Poiseuille channel (20 spacings; lattice and jittered 0.2) moved away from the origin and stored as
#: float32 (benchmarks/measure_position_resolution.py), worst wall-mean error of compatible / quadratic:
#: 0.08 / 0.14 % at 0.0008 spacings, 0.33 / 0.56 % at 0.0031, 1.6 / 2.6 % at 0.0122, 10.4 / 17.5 % at 0.098
#: (float32 at 1e4 m): about 110 / 180 % per spacing of resolution, so 1 % is reached near 0.009 / 0.0055
#: spacings; the warning starts where the error can reach 0.1 %
RESOLUTION_WARN_SPACINGS = 0.0005
RESOLUTION_FAIL_SPACINGS = 0.005


#: [spacings] wall particles farther than this (plus the solver's wall offset) from every declared surface are
#: off it (the scene's off_surface band, estimators.scene.OFF_SURFACE_SPACINGS; the kinds check reads it)
OFF_SPACINGS = 1.5
#: the declared surface kinds with an exact distance (a mesh's walls are sampled, its solid particles set aside)
ANALYTIC = set(geometry.KINDS) - {"mesh"}


def _say(message: str | None, said: set | None) -> None:
    if message and (said is None or message not in said):
        warnings.warn(message, stacklevel=4)
        if said is not None:
            said.add(message)


def screen(position: np.ndarray, velocity: np.ndarray, kind: np.ndarray, case: dict, *, spacing: float, box: Box,
           wall_offset: float = 0.0, source: str = "snapshot", said: set | None = None,
           reach: float | None = None) -> tuple[np.ndarray, bool]:
    """Every check of this module on one snapshot, before its scene is built.

    ``position``/``velocity`` (N, d) [m, m/s], ``kind`` (N,) data-model codes, ``case`` the normalised
    case, ``spacing`` and ``wall_offset`` [m], ``said`` the warnings already given (each is said once).
    ``reach`` [m]: the fluid farther than this from every wall and dummy particle and every declared
    surface enters no fit (the scene's search radius), so the coincident-particle search reads only the
    solid particles and the fluid within it (:func:`near_walls`; None: every particle). Returns
    ``(kind, coarse)``: ``kind`` with merged copies set to ``other`` (ignored by the scene), and whether the
    stored positions are too coarse for any fit (:data:`RESOLUTION_FAIL_SPACINGS`: the caller flags every
    estimate bad_input). Raises :class:`EstimatorError` for coincident particles that differ and for declared
    planes cutting the fluid.
    """
    walls = list(case.get("walls") or [])
    dim = position.shape[1]
    surfaces = [geometry.parse_surface(w.get("surface"), dim, w.get("name", "?"))
                if set(w.get("surface") or {}) & ANALYTIC else None for w in walls]
    finite = finite_rows(position)
    mesh = any(w.get("surface") and not set(w["surface"]) & ANALYTIC for w in walls)
    within = None if reach is None or mesh else near_walls(position, kind, finite, [x for x in surfaces if x is not None],
                                                          reach, box, OFF_SPACINGS * spacing + abs(wall_offset))
    kind, message = coincident(position, velocity, kind, spacing, source=source, within=within)
    _say(message, said)
    coarse, message = resolution_verdict(position_resolution(position, spacing), position, source=source)
    _say(message.replace(f"{source}: ", "", 1) if message else None, said)  # the same for every snapshot
    declared = [x for x in surfaces if x is not None]
    if not declared:  # (the checks below read declared surfaces only: no gathers of every particle for none)
        return kind, coarse
    fluid = position[finite & (kind == FLUID)]
    solid_idx = np.flatnonzero(finite & ((kind == WALL) | (kind == DUMMY)))
    check_declared_planes(walls, surfaces, fluid, position[solid_idx], box, source=source)
    if declared:
        check_kinds(declared, fluid, position[finite & (kind == WALL)], OFF_SPACINGS * spacing + abs(wall_offset),
                    source=source)
    return kind, coarse


def near_walls(position: np.ndarray, kind: np.ndarray, finite: np.ndarray, surfaces: list, reach: float,
               box: Box, band: float = 0.0) -> np.ndarray:
    """Indices (ascending) of the particles a wall result can read: every finite wall and dummy particle,
    and the finite fluid within ``reach`` [m] of one of them (a cell-grid superset,
    :func:`mpsshear.neighbors.near_mask`) or of a declared analytic surface of ``surfaces`` with no solid
    particle within ``band`` [m] of it (a wall given as geometry: its surface sample points read the fluid
    near it). ``position`` (N, d) [m], ``kind`` (N,), ``finite`` (N,) bool."""
    solid = np.flatnonzero(finite & ((kind == WALL) | (kind == DUMMY)))
    fluid = np.flatnonzero(finite & (kind == FLUID))
    fluid_pos = take_rows(position, fluid)
    solid_pos = take_rows(position, solid)
    keep = near_mask(fluid_pos, solid_pos, reach, box=box) if len(solid) else np.zeros(len(fluid), bool)
    for surface in surfaces:
        if len(solid) and np.any(np.abs(geometry.signed_distance(surface, solid_pos, normals=False)[0]) <= band):
            continue  # (a wall of particles: the fluid its fits read lies within reach of them)
        keep |= np.abs(geometry.signed_distance(surface, fluid_pos, normals=False)[0]) <= reach
    chosen = np.zeros(len(position), bool)  # (a mask, not union1d: no sort or hash of the indices)
    chosen[solid] = True
    chosen[fluid[keep]] = True
    return np.flatnonzero(chosen)


def _nearest_distance(surfaces: list[dict], points: np.ndarray) -> np.ndarray:
    """(N,) [m] unsigned distance of ``points`` (N, d) to the nearest of the parsed ``surfaces``."""
    dist = np.full(len(points), np.inf)
    for surface in surfaces:
        np.minimum(dist, np.abs(geometry.signed_distance(surface, points, normals=False)[0]), out=dist)
    return dist


def check_kinds(surfaces: list[dict], fluid: np.ndarray, wall: np.ndarray, band: float, *, source: str = "snapshot") -> None:
    """Refuse kind codes that look swapped: most wall-kind particles ``wall`` (W, d) [m] farther than
    ``band`` [m] from every declared surface while most fluid-kind ones ``fluid`` (F, d) lie within it (the
    wall rows read as fluid, the fluid as wall). Said first: the motion and surface checks after it would
    blame the walls' motion or position for it."""
    if len(fluid) < 2 or len(wall) < 2:
        return
    wall_far = float(np.mean(_nearest_distance(surfaces, wall) > band))
    fluid_near = float(np.mean(_nearest_distance(surfaces, fluid) <= band))
    if wall_far > 0.5 and fluid_near > 0.5:
        raise EstimatorError(f"{source}: the kind codes look swapped: {wall_far:.0%} of the wall-kind particles lie "
                             f"farther than {band:.3g} m from every declared wall surface, and {fluid_near:.0%} of the "
                             "fluid-kind ones within it: check the kind codes (--kinds or the case's 'kinds': fluid, "
                             "wall and dummy)")


def coincident(position: np.ndarray, velocity: np.ndarray, kind: np.ndarray, spacing: float, *,
               source: str = "snapshot", within: np.ndarray | None = None) -> tuple[np.ndarray, str | None]:
    """Merge exact copies and refuse other coincident particles of one snapshot.

    ``position``/``velocity`` (N, d) [m, m/s], ``kind`` (N,) data-model codes, ``spacing`` [m]; ``within``
    (ascending indices) the particles to check (default every one: :func:`near_walls` gives those a wall
    result can read; a copy far from every wall changes none). Returns ``(kind, message)``: ``kind`` with
    every later copy of a particle set to ``other`` (the input array when there is none), and the one-line
    warning to give (None when nothing was merged). Two particles in one cell of
    :data:`COINCIDENT_SPACINGS` whose kinds or velocities differ raise an :class:`EstimatorError`: the data
    cannot say which one is right.
    """
    rows = None  # (the positions of `used`, when gathered already)
    if within is None:
        used = np.flatnonzero(finite_rows(position) & np.isin(kind, (FLUID, WALL, DUMMY)))
    else:
        rows = take_rows(position, within)
        ok = finite_rows(rows) & np.isin(np.take(kind, within), (FLUID, WALL, DUMMY))
        used = within if ok.all() else within[ok]  # (near_walls' are all finite fluid, wall or dummy)
        rows = rows if ok.all() else None
    if len(used) < 2:
        return kind, None
    # cells of COINCIDENT_SPACINGS, sorted: particles in one cell are neighbours in the order (a sort costs
    # a fifth of a k-d tree's build at 6e5 particles; a pair split by a cell face, at most one in 1e3, is missed)
    keys = np.floor((take_rows(position, used) if rows is None else rows) / (COINCIDENT_SPACINGS * spacing)
                    ).astype(np.int64)
    flat = _flat_cells(keys)
    if flat is None:  # (cell ranges too wide for one int64 key: the axes sorted one after the other)
        order = np.lexsort(keys.T[::-1])
        keys = keys[order]
        same_cell = np.flatnonzero(np.all(keys[1:] == keys[:-1], axis=1))
    else:  # the same order as the lexsort of the axes (one key, lexicographic; stable), a third of its time
        if not np.any(np.diff(np.sort(flat)) == 0):  # no two in one cell (the usual answer): a plain sort says so
            return kind, None
        order = np.argsort(flat, kind="stable")
        flat = flat[order]
        same_cell = np.flatnonzero(flat[1:] == flat[:-1])
    if not len(same_cell):
        return kind, None
    i, j = used[order[same_cell]], used[order[same_cell + 1]]
    vel_i, vel_j = velocity[i], velocity[j]
    scale = float(np.nanmax(np.abs(velocity[used]))) if np.isfinite(velocity[used]).any() else 0.0
    same_vel = np.all((np.abs(vel_i - vel_j) <= 1e-9 * max(scale, 1e-300)) | (np.isnan(vel_i) & np.isnan(vel_j)), axis=1)
    same = (kind[i] == kind[j]) & same_vel
    if not same.all():
        k = int(np.flatnonzero(~same)[0])
        a, b = int(i[k]), int(j[k])
        where = ", ".join(f"{v:.6g}" for v in position[a])
        raise EstimatorError(
            f"{source}: {int((~same).sum())} pairs of particles lie at one position (within {COINCIDENT_SPACINGS:g} "
            f"spacings) with different kinds or velocities, the first particles {a} and {b} at ({where}) m: the data "
            "cannot hold both; remove the duplicates from the file (a part written twice, or two solvers' outputs merged)")
    later = np.unique(np.maximum(i, j))
    merged = kind.copy()
    merged[later] = OTHER
    counts = {name: int(np.count_nonzero(kind[later] == code)) for name, code in (("fluid", FLUID), ("wall", WALL),
                                                                                   ("dummy", DUMMY))}
    what = ", ".join(f"{n} {name}" for name, n in counts.items() if n)
    message = (f"{source}: {len(later)} particles ({what}) are exact copies of others (same position, kind and "
               "velocity): merged, each counted once; the file holds them twice (check how it was written)")
    return merged, message


def _flat_cells(keys: np.ndarray) -> np.ndarray | None:
    """One int64 key (N,) per row of cell indices ``keys`` (N, d), ordered as the rows lexicographically
    (axis 0 first), or None when the cells' ranges overflow it."""
    low = column_min(keys)  # (column by column: reductions along the short axis are several times slower)
    span = column_max(keys) - low + 1
    if float(np.prod(span.astype(float))) >= 2.0 ** 62:
        return None
    flat = np.zeros(len(keys), dtype=np.int64)
    for k in range(keys.shape[1]):  # a loop over axes: (((k0 s1) + k1) s2 + k2)
        flat *= span[k]
        flat += keys[:, k] - low[k]
    return flat


def position_resolution(position: np.ndarray, spacing: float) -> float:
    """The resolution [spacings] of the stored coordinates: where every finite coordinate of ``position``
    (N, d) [m] is a float32 value, float32's step at the largest magnitude on any axis; else float64's.
    A float32 file read into float64 keeps float32 values, so this sees how it was stored."""
    pts = np.asarray(position)
    finite = finite_rows(pts)
    if not finite.all():
        pts = pts[finite]
    if not len(pts) or not spacing > 0:
        return 0.0
    top = np.array([max(pts[:, k].max(), -pts[:, k].min()) for k in range(pts.shape[1])])  # max |x| per axis
    # float64 values off float32's grid in a strided sample settle it without the whole array's round trip
    sample = pts[:: max(1, len(pts) // 4096)]
    single = pts.dtype == np.float32 or (np.array_equal(sample.astype(np.float32).astype(pts.dtype), sample)
                                         and np.array_equal(pts.astype(np.float32).astype(pts.dtype), pts))
    step = np.spacing(top.astype(np.float32)).astype(float) if single else np.spacing(top.astype(float))
    return float(step.max()) / float(spacing)


def resolution_verdict(resolution: float, position: np.ndarray, *, source: str = "snapshot") -> tuple[bool, str | None]:
    """``(too_coarse, message)`` for a :func:`position_resolution` of ``resolution`` spacings: above
    :data:`RESOLUTION_FAIL_SPACINGS` every estimate is to be flagged bad_input; above
    :data:`RESOLUTION_WARN_SPACINGS` a warning line naming the resolution and the fix."""
    if not resolution > RESOLUTION_WARN_SPACINGS:
        return False, None
    pts = np.asarray(position)
    pts = pts[finite_rows(pts)]
    top = float(np.max(np.abs(pts))) if len(pts) else 0.0
    fail = resolution > RESOLUTION_FAIL_SPACINGS
    verdict = (f"above {RESOLUTION_FAIL_SPACINGS:g} spacings, too coarse for a fit (1 % or more off): every estimate flagged bad_input (NaN)" if fail else
               f"estimates may be off by 0.1 to 1 % (above {RESOLUTION_FAIL_SPACINGS:g} spacings they are not trusted)")
    return fail, (f"{source}: positions are stored as float32 up to {top:.3g} m from the origin, which resolves "
                  f"{resolution:.3g} spacings: {verdict}; write the positions as float64 or relative to a "
                  "nearby origin")


def check_declared_planes(walls: list[dict], planes: list, fluid_position: np.ndarray, solid_position: np.ndarray,
                          box: Box, *, source: str = "snapshot") -> None:
    """Refuse a declared plane whose normal lies along a periodic axis, with the fix (one line): the period
    repeats across it, so it cuts the fluid (a 3D channel's planes written in 2D form, the point on the seam:
    1e-13 Pa and 9,600 wall particles dropped without a word). ``planes`` (one per case wall): the parsed
    surface or None; ``fluid_position`` (F, d), ``solid_position`` (S, d) [m]; ``box`` the periodic box. The
    message gives the planes the wall particles lie on, when they form layers across the one open axis.
    """
    if not len(fluid_position):
        return
    fluid = fluid_position[finite_rows(fluid_position)]
    for i, surface in enumerate(planes):
        if surface is None or surface.get("kind") != "plane":
            continue
        name = walls[i].get("name", f"wall{i}")
        normal, point = np.asarray(surface["normal"], float), np.asarray(surface["point"], float)
        where = f"{source}: case walls[{name}].surface.plane (normal {_vec(normal)}, point {_vec(point)})"
        k = int(np.argmax(np.abs(normal)))  # a normal tilted toward a periodic axis: the scene's tilt check
        if box.periodic[k]:  # a plane with fluid on both sides near it is the scene's to refuse too
            raise EstimatorError(f"{where}: its normal lies along the periodic axis {AXES[k]} (a wall cannot "
                                 f"cross its own period); {_plane_fix(solid_position, fluid, box)}")


def _vec(v) -> str:
    return "[" + ", ".join(f"{x + 0.0:.6g}" for x in np.asarray(v, float)) + "]"  # + 0.0: no "-0"


def _plane_fix(solid: np.ndarray, fluid: np.ndarray, box: Box) -> str:
    """The fix to suggest: the planes the solid particles lie on, when they form flat layers across the
    non-periodic axis (a channel's walls), else the general advice."""
    solid = solid[finite_rows(solid)] if len(solid) else solid
    free = [k for k in range(fluid.shape[1]) if not box.periodic[k]]
    if len(solid) and len(free) == 1:
        k = free[0]
        lo, hi = float(fluid[:, k].min()), float(fluid[:, k].max())
        below, above = solid[solid[:, k] < lo, k], solid[solid[:, k] > hi, k]
        if len(below) and len(above):
            normal = np.eye(fluid.shape[1])[k]
            low_wall, high_wall = float(below.max()), float(above.min())
            return (f"the wall particles lie along {AXES[k]} = {low_wall:.6g} and {AXES[k]} = {high_wall:.6g} m: give "
                    f"those planes, normals {_vec(normal)} and {_vec(-normal)} into the fluid")
    return "declare the plane along the wall particles, with the normal into the fluid"
