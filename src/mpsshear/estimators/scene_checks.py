"""The scene's checks of the case against the particles: fit radius, periodic box, plane orientation,
declared surfaces (off the particles, tilted, a row off), declared motion. Each refuses with one line
naming the case key and the fix, or warns once."""

from __future__ import annotations

import warnings

import numpy as np

from mpsshear import geometry
from mpsshear.errors import EstimatorError
from mpsshear.neighbors import Box, finite_rows, take_rows

__all__ = ["check_radius", "check_periodic", "orient_planes", "check_declared", "check_row_offset", "check_motion",
           "warn_off_surface", "may_rotate", "RADIUS_BOUNDS"]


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


#: fluid particles (at most about) whose sides of a declared plane decide its orientation
ORIENT_SAMPLE = 50_000


def may_rotate(surface, position: np.ndarray, box: Box):
    """Which rotation a wall's fitted motion may include: ``(rotation, axis)``. None for planes; for
    a wall that spans one periodic axis (in 3D) only the rotation about that axis (the coordinate
    along it, meaningless across the period, does not enter ``omega x r``); none for a wall spanning
    a periodic axis in 2D or two of them (rotating those is meaningless, and fitting one to non-rigid
    wall velocities would bias the slopes); else a free rotation."""
    if surface is not None and not surface.may_rotate:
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


def orient_planes(walls_cfg: list[dict], surfaces: list, fluid_pos: np.ndarray, solid_pos: np.ndarray,
                   solid_body: np.ndarray, reach: float, spacing: float, source: str, said: set | None = None) -> None:
    """Make every declared plane's normal point into the fluid within ``reach`` [m] of it (and within
    ``reach`` of the bounding box of the wall's own solid particles, when it has any: a finite wall
    around whose end the fluid flows): flipped with a warning when that fluid lies entirely on the
    other side, refused when it lies on both. The flip's warning names the case, not the snapshot, and is
    given once per wall in ``said`` (the wall_shear call's set of warnings given)."""
    if not len(fluid_pos):
        return
    for i, surface in enumerate(surfaces):
        if surface is None or not surface.flat:  # (a flat surface has two sides: the case picks one)
            continue
        # counts on a strided sample of about ORIENT_SAMPLE fluid particles (a large snapshot's sides are
        # clear from it); on every particle where the sample has few near the wall
        front, back = _plane_sides(surface, fluid_pos[::max(1, len(fluid_pos) // ORIENT_SAMPLE)], solid_pos,
                                   solid_body == i, reach, spacing)
        if front + back < 500 and len(fluid_pos) > ORIENT_SAMPLE:
            front, back = _plane_sides(surface, fluid_pos, solid_pos, solid_body == i, reach, spacing)
        name = walls_cfg[i].get("name", f"wall{i}")
        where = f"{source}: case walls[{name}].surface.plane.normal {np.round(surface.normal, 6).tolist()}"
        if back == 0:
            continue
        if front == 0:
            surface.normal = -surface.normal
            message = (f"case walls[{name}].surface.plane.normal {np.round(-surface.normal, 6).tolist()} points "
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


def _plane_sides(surface, fluid_pos: np.ndarray, solid_pos: np.ndarray, mine: np.ndarray, reach: float,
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


def warn_off_surface(bodies, w_body, w_dist, w_pos, off, band, source) -> None:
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


def check_declared(bodies, w_body, w_pos, off, fluid_pos, reach, spacing, source) -> list:
    """Every declared wall against the particles: its facing wall particles checked by the surface
    itself (:meth:`~mpsshear.geometry.Surface.check_particles`: a plane's must not lie along a plane
    tilted by more than :data:`mpsshear.geometry.plane.PLANE_ANGLE_DEGREES`); a wall with none on its surface is refused when no fluid is within ``reach`` [m] of the surface
    either, and otherwise returned (body index) for the surface sample points, with a warning."""
    geometry_walls = []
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
        body.surface.check_particles(w_pos[on], where)
    return geometry_walls


def check_row_offset(bodies, w_body, w_dist, off, spacing, wall_offset, source) -> np.ndarray:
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
        shift = measured + wall_offset
        if abs(shift) <= SURFACE_OFFSET_SPACINGS * spacing:
            continue
        where = f"{source}: case walls[{body.name}].surface"
        side = "in front of" if measured > 0 else "behind"
        expected = "on it (the solver's wall offset is 0)" if wall_offset == 0 else \
            f"{wall_offset:.3g} m behind it (the solver's wall offset, {wall_offset / spacing:.3g} spacings)"
        lies = f"its facing wall row lies {abs(measured):.3g} m ({abs(measured) / spacing:.3g} spacings) {side} it"
        if abs(shift) <= ROW_OFFSET_SPACINGS * spacing:
            soft |= (w_body == b) & ~off
            # named by the case, not the snapshot: the same line from every snapshot is said once
            warnings.warn(f"case walls[{body.name}].surface: {lies}, expected {expected}: its estimates are "
                          f"biased, flagged surface_offset; {body.surface.shift_hint(shift)}", stacklevel=4)
            continue
        raise EstimatorError(f"{where}: {lies}, expected {expected}: {body.surface.shift_hint(shift)}, or check "
                             "the kinds (--kinds, the case's 'kinds': dummy rows taken as the wall?)")
    return soft


def _fmt(value) -> str:
    """A scalar or vector for a message, 4 significant digits."""
    value = np.asarray(value, dtype=float)
    return f"{float(value):.4g}" if value.ndim == 0 else "[" + ", ".join(f"{v:.4g}" for v in value) + "]"


def check_motion(bodies, solid_body, solid_pos, solid_vel, is_wall, box, source) -> None:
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
        rotation, axis = may_rotate(body.surface, pos, box)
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
