"""Walls as geometry: estimates at surface sample points where a wall has no particles.

Many solvers write fluid particles only (boundary integrals, volume maps, ghost meshes): their
walls exist as geometry, not as particles. For every declared wall (``plane``, ``cylinder``)
that has no wall particles in a snapshot, and for every wall named by a mesh
(``"surface": {"mesh": PATH}``, :mod:`mpsshear.geometry.mesh`), this module places *surface
sample points* on the wall at the particle spacing ``h`` and estimates there, with the same
estimators and the same result shape as wall particles (``particle`` = -1 for a sample,
``surface_element`` = the area [m^2] (3D) or length [m] (2D) the sample stands for).

Where the samples go (the part of the wall the fluid reaches):

each surface kind places its own (:meth:`mpsshear.geometry.Surface.sample_points`): a plane a grid of
cells over the periodic box, its ``extent`` or the fluid's bounding box; a cylinder equal arcs (and
the axial range as a plane's); a sphere near-equal areas; a mesh area-uniform points on its triangles
or segments (:mod:`mpsshear.geometry.mesh`).

A sample is kept only when some fluid particle on the fluid side lies within the fit radius
(exactly, a k-d tree query), so a partially filled channel gets its wetted part. The weights of
the kept samples sum to the wetted area (length) exactly for planes and cylinders.

Each geometry wall becomes its own :class:`~mpsshear.estimators.scene.Scene` whose fluid is the
fluid on its side (signed distance above -h/2: particles slightly behind the wall stay in and
are flagged ``behind_wall``), so a thin plate's two faces never see each other's fluid. Motion:
the declared one; none declared: fitted from the wall's own particles (a meshed wall's, set aside for its
samples, within 4 spacings of the mesh), and without those at rest, with one warning.
"""

from __future__ import annotations

import dataclasses
import json
import warnings
from pathlib import Path

import numpy as np

from mpsshear import geometry
from mpsshear.datamodel import DUMMY, FLUID, OTHER, WALL
from mpsshear.errors import EstimatorError
from mpsshear.estimators import status as st
from mpsshear.estimators.scene import Body, Scene
from mpsshear.estimators.scene_checks import may_rotate
from mpsshear.geometry import mesh as wall_mesh
from mpsshear.geometry.samples import SurfaceSamples, reached
from mpsshear.neighbors import Box, finite_rows, near_mask, pairs_within, take_rows

__all__ = ["surface_scene", "estimate_snapshot", "concat_results", "BEHIND_TOLERANCE", "NO_CURVATURE_MIN"]

#: [spacings] fluid this far behind a geometry wall still enters its fits (flagged behind_wall)
BEHIND_TOLERANCE = 0.5
#: [spacings] solid particles this close to a wall mesh belong to it (set aside: the mesh is sampled)
MESH_PARTICLE_BAND = 4.0
#: a 3D mesh sample whose normals turn by more than this over the search radius is flagged no_curvature
#: (the threshold of the estimated 3D walls')
NO_CURVATURE_MIN = 0.01
#: [spacings] a curved 3D mesh whose facets lie deeper than this below its fitted surface is too coarse for
#: its curvature (Stokes sphere a/l0 = 10, viscous drag: sag 0.03 / 0.12 spacings +0.2 / -0.3 %, 0.34 -3.6 %,
#: 0.76 -26 %; benchmarks/measure_mesh_sphere.py)
COARSE_SAG = 0.2
#: per-wall arrays of a Scene, concatenated by :func:`concat_results`
_WALL_FIELDS = ("particle", "wall_position", "wall_velocity", "point", "normal", "tangents", "element",
                "normal_quality", "normal_estimated", "bad", "circle_center", "circle_radius", "circle_side")
#: methods that need wall particles (not surface samples)
_PARTICLE_METHODS = ("wall_force",)


# ----------------------------------------------------------------------------------------------
# Scenes of sample points


def surface_scene(body: Body, samples: SurfaceSamples, fluid_position: np.ndarray, fluid_velocity: np.ndarray,
                  fluid_particle: np.ndarray, *, spacing: float, box: Box, search_radius: float,
                  neighbors) -> Scene:
    """A :class:`Scene` whose "wall particles" are the samples of one body (``particle`` = -1).

    ``fluid_*``: the fluid on the body's side (F, d) [m], [m/s], (F,) indices into the snapshot;
    only the fluid within ``search_radius`` [m] of a sample is kept.
    """
    dim = samples.point.shape[1]
    k = len(samples.point)
    keep = np.flatnonzero(near_mask(fluid_position, samples.point, search_radius, box=box)) if k else \
        np.zeros(0, dtype=np.intp)
    tangents = geometry.tangent_basis(samples.normal, body.surface) if k else np.zeros((0, dim - 1, dim))
    if samples.tangents is not None:  # (a mesh's osculating cylinders: the swirl and axial tangents)
        tangents = samples.tangents
    wall_velocity = np.array(geometry.rigid_velocity(body.motion, samples.point, box), dtype=float)
    empty = np.zeros((0, dim))
    return Scene(dim, spacing, box, [body], np.full(k, -1, dtype=np.int64), samples.point, wall_velocity,
                 samples.point, samples.normal, tangents, np.zeros(k, dtype=np.intp), samples.element,
                 np.zeros(k), np.zeros(k, bool), np.zeros(k, bool), samples.circle_center, samples.circle_radius,
                 samples.circle_side,
                 take_rows(fluid_position, keep), take_rows(fluid_velocity, keep), fluid_particle[keep],
                 empty, empty, np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp), neighbors,
                 circle_axis=samples.circle_axis, sphere_center=samples.sphere_center,
                 sphere_radius=samples.sphere_radius, sphere_side=samples.sphere_side)


def concat_results(parts: list[tuple[Scene, dict]]) -> tuple[Scene, dict]:
    """One (scene, estimate) from several: the per-wall arrays concatenated, body indices offset.

    The merged scene carries the first part's fluid and solid arrays (it is for the result table,
    not for another search)."""
    if len(parts) == 1:
        return parts[0]
    first = parts[0][0]
    bodies, body = [], []
    for scene, _ in parts:
        body.append(np.where(scene.body >= 0, scene.body + len(bodies), -1))
        bodies.extend(scene.bodies)
    fields = {name: np.concatenate([getattr(s, name) for s, _ in parts]) for name in _WALL_FIELDS}
    # optional per-wall fields (None where a part has none): concatenated, the missing parts filled with
    # their neutral value (0 / False / NaN)
    for f in dataclasses.fields(Scene):
        values = [getattr(s, f.name) for s, _ in parts]
        if f.name in _WALL_FIELDS or f.default is not None or all(v is None for v in values):
            continue
        like = next(v for v in values if v is not None)
        fill = np.nan if like.dtype.kind == "f" else 0
        fields[f.name] = np.concatenate([v if v is not None else np.full((s.n_walls,) + like.shape[1:], fill, like.dtype)
                                         for v, (s, _) in zip(values, parts)])
    merged = Scene(first.dimension, first.spacing, first.box, bodies, body=np.concatenate(body),
                   fluid_position=first.fluid_position, fluid_velocity=first.fluid_velocity,
                   fluid_particle=first.fluid_particle, solid_position=first.solid_position,
                   solid_velocity=first.solid_velocity, solid_body=first.solid_body,
                   solid_particle=first.solid_particle, neighbors=first.neighbors, **fields)
    return merged, _concat_outputs([out for _, out in parts], [s.n_walls for s, _ in parts])


def _concat_outputs(outs: list[dict], counts: list[int]) -> dict:
    """The estimates of several scenes (``counts`` wall points each) as one.

    Per-wall arrays (the keys every part has) are concatenated; a method's per-wall ``variables``
    (name -> (values (M,) or (M, k), attrs)) too, NaN where a part lacks one; per-body dicts
    (``auto_report``: body name -> report) are merged; ``attrs`` are merged, and an attribute holding a
    JSON object per body (``balance_sources``) has its objects merged (the parts' bodies differ)."""
    arrays = set.intersection(*[{k for k, v in o.items() if isinstance(v, np.ndarray)} for o in outs])
    out = {key: np.concatenate([o[key] for o in outs]) for key in arrays}
    names = dict.fromkeys(name for o in outs for name in o.get("variables", {}))
    if names:
        variables = {}
        for name in names:
            have = [o["variables"][name] for o in outs if name in o.get("variables", {})]
            like, attrs = np.asarray(have[0][0]), have[0][1]
            variables[name] = (np.concatenate([
                np.asarray(o["variables"][name][0]) if name in o.get("variables", {})
                else np.full((m,) + like.shape[1:], np.nan) for o, m in zip(outs, counts)]), attrs)
        out["variables"] = variables
    for key in dict.fromkeys(k for o in outs for k, v in o.items() if isinstance(v, dict) and k != "variables"):
        if key == "attrs":
            continue
        out[key] = {name: value for o in outs for name, value in (o.get(key) or {}).items()}
    if any("attrs" in o for o in outs):
        attrs = {}
        for o in outs:
            for name, value in (o.get("attrs") or {}).items():
                before = attrs.get(name)
                if isinstance(value, str) and isinstance(before, str) and value.startswith("{") and before.startswith("{"):
                    value = json.dumps({**json.loads(before), **json.loads(value)})
                attrs[name] = value
        out["attrs"] = attrs
    return out


# ----------------------------------------------------------------------------------------------
# The estimator hook


def _warn_once(said: set | None, message: str) -> None:
    if said is None or message not in said:
        warnings.warn(message, stacklevel=3)
        if said is not None:
            said.add(message)


def _motion(cfg: dict, dim: int, said: set | None, fitted: dict | None = None) -> dict:
    """The wall's declared motion, else ``fitted`` (from its own wall particles), else at rest (warned)."""
    motion = geometry.parse_motion(cfg.get("motion"), dim)
    if motion is None and fitted is not None:
        return fitted
    if motion is None:
        _warn_once(said, f"wall {cfg.get('name')!r} has no declared motion and no wall particles to fit it from: "
                         "taken at rest (declare walls[*].motion if it moves)")
        motion = geometry.parse_motion({}, dim)
    return motion


def _geometry_wall(cfg: dict, surface: dict, fluid_pos, fluid_vel, fluid_idx, *, spacing, box, radius,
                   search_radius, neighbors, said, fitted: dict | None = None) -> Scene:
    """The scene of sample points of one declared wall (any kind: plane, cylinder, sphere, mesh)."""
    dim = fluid_pos.shape[1]
    surface.orient(fluid_pos, 4 * spacing)
    # the fluid whose distances are measured (a mesh: near its samples, VTK distances are costly)
    near = surface.fluid_candidates(fluid_pos, search_radius, box)
    dist, foot = surface.signed_distance(fluid_pos if near is None else take_rows(fluid_pos, near),
                                         normals=near is not None, box=box)
    ok = np.flatnonzero(dist > -BEHIND_TOLERANCE * spacing)
    side, dist = (ok if near is None else near[ok]), dist[ok]
    foot = None if near is None else take_rows(foot, ok)
    wet = (dist > 0) & (dist <= radius)
    wet_pos = take_rows(fluid_pos, side[wet])
    if not len(wet_pos):  # no fluid within reach: no extent to take from it, and no sample reached anyway
        samples = SurfaceSamples(np.zeros((0, dim)), np.zeros((0, dim)), np.zeros(0))
    else:
        samples = surface.sample_points(spacing, box, wet_pos, ((cfg.get("surface") or {}).get("plane") or {})
                                        .get("extent"))
    samples = samples.take(np.flatnonzero(reached(samples.point, wet_pos, radius, box)))
    if not len(samples.point):
        _warn_once(said, f"wall {cfg.get('name')!r}: no fluid within the fit radius of its surface: no sample "
                         "points, nothing estimated there (check its position and normal)")
    body = Body(cfg.get("name", "wall"), surface, _motion(cfg, dim, said, fitted),
                fitted is not None and cfg.get("motion") is None)
    side_pos, side_vel = take_rows(fluid_pos, side), take_rows(fluid_vel, side)
    scene = surface_scene(body, samples, side_pos, side_vel, fluid_idx[side], spacing=spacing, box=box,
                          search_radius=search_radius, neighbors=neighbors)
    if foot is not None:
        # the distance and foot normal of every fluid particle of the scene (once per particle), read by
        # the estimators' samples by fluid index (Surface.sample_geometry, from estimators/gather.py)
        at = np.searchsorted(fluid_idx[side], scene.fluid_particle)  # both ascending
        surface.remember_fluid(scene.fluid_particle, dist[at], take_rows(foot, at))
    return scene


def _curving_samples(scene: Scene, search_radius: float, box: Box) -> np.ndarray:
    """(M,) bool: the samples of a 3D mesh that curves within the search radius (|n_i - n_j| / |x_i - x_j|
    over samples closer than it, times the radius, above NO_CURVATURE_MIN)."""
    pairs = pairs_within(scene.point, scene.point, search_radius, box=box)
    other = np.flatnonzero(pairs.index != pairs.query)
    q, j = pairs.query[other], pairs.index[other]
    turn = np.linalg.norm(scene.normal[q] - scene.normal[j], axis=1) / np.asarray(pairs.distance)[other]
    curvature = np.zeros(scene.n_walls)
    np.maximum.at(curvature, q, turn)
    return curvature * search_radius > NO_CURVATURE_MIN


def _mesh_curvature(scene: Scene, curving: np.ndarray, said: set | None = None) -> None:
    """A 3D mesh's osculating spheres and cylinders (geometry.mesh_curvature) kept where it curves
    (``curving`` (M,), :func:`_curving_samples`; flat parts as a plane's); ``curvature_uncorrected`` where it
    curves and neither fits (an edge or corner, a saddle); ``surface_offset`` (soft) where its facets sag more
    than :data:`COARSE_SAG` spacings below the fitted surface (too coarse for its curvature: warned)."""
    flat = ~curving
    for name in ("sphere_radius", "circle_radius", "sphere_center", "circle_center", "circle_axis"):
        values = getattr(scene, name)
        if values is not None:
            values[flat] = np.nan
    if flat.any() and scene.circle_axis is not None:
        scene.tangents[flat] = geometry.tangent_basis(scene.normal[flat])
    fitted = np.isfinite(scene.circle_radius)
    if scene.sphere_radius is not None:
        fitted |= np.isfinite(scene.sphere_radius)
    sag = scene.bodies[0].surface.facet_sag(scene.point)
    coarse = fitted & (sag > COARSE_SAG * scene.spacing)
    if coarse.any():
        _warn_once(said, f"wall {scene.bodies[0].name!r}: the mesh is too coarse for its curvature: its facets lie up "
                         f"to {sag.max() / scene.spacing:.2g} spacings below the fitted surface at {int(coarse.sum())} "
                         f"sample points (above {COARSE_SAG:g}): their estimates are biased alike, flagged "
                         "surface_offset; refine the mesh")
        scene.surface_offset = coarse
    scene.curvature_uncorrected = curving & ~fitted


def _flag_uncorrected_curvature(scene: Scene, out: dict) -> dict:
    """``no_curvature`` (soft: the number is kept) on the curving samples of a 3D mesh
    (``scene.curvature_uncorrected``, :func:`_curving_samples`): the 3D fit has no curvature correction there."""
    status = np.asarray(out["status"])
    curving = scene.curvature_uncorrected & (status < st.FAILED)
    out["status"] = np.where(curving, np.maximum(status, st.NO_CURVATURE), status).astype(np.int8)
    return out


def _mesh_path(path: str, frame_file: str | None) -> str:
    """A relative mesh path resolved against the snapshot's folder."""
    p = Path(path)
    if not p.is_absolute() and frame_file:
        p = Path(frame_file).parent / p
    return str(p)


def estimate_snapshot(position: np.ndarray, velocity: np.ndarray, kind: np.ndarray, case: dict, *, build, estimate,
                      method: str, spacing: float, box: Box, radius: float, search_radius: float, neighbors,
                      said: set | None = None, frame_file: str | None = None) -> tuple[Scene, dict]:
    """(scene, estimate) of one snapshot: wall particles as today, sample points for geometry walls.

    ``build(position, velocity, kind, case) -> Scene`` and ``estimate(scene) -> dict`` are the
    estimator's own (:func:`~mpsshear.estimators.scene.build_scene`, the method's ``estimate``);
    ``radius`` [m] the fit radius (which fluid "reaches" a sample), ``search_radius`` [m] the
    largest search; ``said`` collects the warnings already given (one per call of wall_shear);
    ``frame_file`` the snapshot's file (mesh paths, per-frame meshes).
    """
    walls = list(case.get("walls") or [])
    is_mesh = [bool(w.get("surface")) and "mesh" in w["surface"] for w in walls]
    declared = [bool(w.get("surface")) and not m for w, m in zip(walls, is_mesh)]
    if not any(is_mesh) and not any(declared):
        scene = build(position, velocity, kind, case)
        return scene, estimate(scene)
    dim = position.shape[1]
    finite = finite_rows(position)
    fluid_idx = np.flatnonzero((kind == FLUID) & finite)
    fluid_pos, fluid_vel = take_rows(position, fluid_idx), take_rows(velocity, fluid_idx)
    meshes, fitted = {}, {}
    if any(is_mesh):
        for i in np.flatnonzero(is_mesh):
            path = wall_mesh.frame_mesh(_mesh_path(walls[i]["surface"]["mesh"], frame_file), frame_file)
            meshes[i] = wall_mesh.mesh_surface(path, dim, fluid_pos, spacing, box=box)
    solid = ((kind == WALL) | (kind == DUMMY)) & finite
    if meshes and solid.any():
        # wall particles of a meshed wall are the mesh's (it is sampled): set aside from the particle walls
        idx = np.flatnonzero(solid)
        nearest = np.full(len(idx), np.inf)
        owner = np.full(len(idx), -1)  # the nearest mesh within the band, -1 for none
        for i, surface in meshes.items():
            d, _ = surface.signed_distance(take_rows(position, idx), box=box, normals=False)
            closer = (np.abs(d) <= MESH_PARTICLE_BAND * spacing) & (np.abs(d) < nearest)
            owner[closer], nearest[closer] = i, np.abs(d[closer])
        own = owner >= 0
        for i in meshes:  # a meshed wall without a declared motion: fitted from its own particles
            mine = idx[owner == i]
            if walls[i].get("motion") is None and len(mine):
                pos_i = take_rows(position, mine)
                rotation, axis = may_rotate(meshes[i], pos_i, box)
                fitted[i] = geometry.fit_rigid_motion(pos_i, take_rows(velocity, mine), rotation=rotation, axis=axis)
        if own.any():
            kind = kind.copy()
            kind[idx[own]] = OTHER
            solid[idx[own]] = False
    particle_case = {**case, "walls": [w for w, m in zip(walls, is_mesh) if not m]}
    parts = []
    geometric = []
    if solid.any():
        scene = build(position, velocity, kind, particle_case)
        # the scene names its declared walls that have no wall particles but fluid within reach
        names = [b.name for b in scene.bodies]
        index = {w["name"]: i for i, w in enumerate(walls)}
        geometric = [index[names[b]] for b in scene.geometry_walls if names[b] in index]
        parts.append((scene, estimate(scene)))
    else:
        geometric = [i for i in range(len(walls)) if declared[i]]
    geometric += list(meshes)
    if not geometric:
        return parts[0]
    if method in _PARTICLE_METHODS:
        names = ", ".join(repr(walls[i]["name"]) for i in geometric)
        raise EstimatorError(f"method {method!r} sums wall-particle interactions, but wall(s) {names} have no wall "
                             "particles (given as geometry): use method 'quadratic'")
    for i in sorted(geometric):
        surface = meshes[i] if i in meshes else geometry.parse_surface(walls[i]["surface"], dim, walls[i]["name"])
        scene = _geometry_wall(walls[i], surface, fluid_pos, fluid_vel, fluid_idx, spacing=spacing, box=box,
                               radius=radius, search_radius=search_radius, neighbors=neighbors, said=said,
                               fitted=fitted.get(i))
        if i in meshes and dim == 3:  # known before the fit: `compatible` falls back to quadratic there
            _mesh_curvature(scene, _curving_samples(scene, search_radius, box), said)
        out = estimate(scene)
        if i in meshes and dim == 3:
            out = _flag_uncorrected_curvature(scene, out)
        parts.append((scene, out))
    return concat_results(parts)
