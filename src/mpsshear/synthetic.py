"""Synthetic particle scenes: layouts sampled with exact velocity fields, as data-model Datasets.

Every function returns a one-snapshot Dataset built by :func:`mpsshear.datamodel.snapshot_dataset`
(dims ``time``, ``particle``, ``axis``; ``position`` [m], ``velocity`` [m/s], ``kind``) with the
normalised case dict attached as ``attrs['case']``. Velocities come from :mod:`mpsshear.analytic`
(the one place for exact solutions); walls move rigidly as the case declares.

Layouts (``layout=``):

- ``"lattice"``: a square lattice of spacing ``l0`` (``"rings"`` for annuli: concentric rings with
  near-uniform arc spacing);
- ``"jittered"``: the lattice with every fluid particle moved by a uniform random offset of at most
  ``jitter * l0`` per axis (``jitter`` also applies to ``"lattice"``);
- ``"relaxed"``: random fluid positions relaxed by a few vectorised repulsion iterations (a
  disordered but even layout, like a particle method's after a while).

Walls (``wall_style=``):

- ``"mps"``: one wall row on the surface (kind ``wall``) and two dummy rows behind it (kind
  ``dummy``); the first fluid row is one spacing from the surface. Dataset attr
  ``wall_surface_offset_spacings = 0``.
- ``"sph"``: the surface half a spacing beyond the first of three wall rows, every row of kind
  ``wall``; the first fluid row is half a spacing from the surface. Dataset attr
  ``wall_surface_offset_spacings = 0.5``.

``slip_shift`` [m] moves the effective no-slip position of the sampled flow that far beyond each
declared wall (as a solver's effective wall can sit off its declared surface); the case keeps the
declared geometry.

Defaults are the paper's glycerin (rho = 1260 kg/m^3, mu = 1.412 Pa s), channel H = 0.2 m and
annulus R1 = 0.05 m, R2 = 0.125 m.
"""

from __future__ import annotations

import copy

import numpy as np
import xarray as xr
from scipy.spatial import cKDTree

from mpsshear import analytic
from mpsshear.datamodel import DUMMY, FLUID, WALL, snapshot_dataset
from mpsshear.errors import InputError

__all__ = [
    "poiseuille_channel",
    "couette_channel",
    "stokes_first_plate",
    "taylor_couette_annulus",
    "pipe_flow",
    "channel_layout",
    "annulus_layout",
    "transform_scene",
    "GLYCERIN",
]

#: the paper's fluid: density [kg/m^3], dynamic viscosity [Pa s]
GLYCERIN = {"density": 1260.0, "viscosity": 1.412}

LAYOUTS = ("lattice", "jittered", "relaxed", "rings")
WALL_STYLES = {"mps": 0.0, "sph": 0.5}  # style -> surface offset beyond the first wall row, in spacings


# ----------------------------------------------------------------------------------------------
# Layouts


def _check(layout: str, wall_style: str, jitter: float) -> None:
    if layout not in LAYOUTS:
        raise InputError(f"synthetic layout {layout!r} is unknown: use one of {', '.join(LAYOUTS)}")
    if wall_style not in WALL_STYLES:
        raise InputError(f"synthetic wall_style {wall_style!r} is unknown: use one of {', '.join(WALL_STYLES)}")
    if not 0.0 <= jitter < 0.5:
        raise InputError(f"synthetic jitter {jitter!r} must be in [0, 0.5) spacings")


def _relax(points: np.ndarray, spacing: float, box: np.ndarray, lo: np.ndarray, hi: np.ndarray,
           periodic: np.ndarray, iterations: int = 30, rng=None) -> np.ndarray:
    """Push random points (N, d) apart until they are roughly ``spacing`` apart (vectorised pairs).

    ``box`` (d,) [m] is the period on axes where ``periodic`` is True; ``lo``/``hi`` clamp the
    other axes. Each iteration moves both particles of every pair closer than ``spacing`` apart by
    part of the overlap.
    """
    x = points.copy()
    d = x.shape[1]
    # cKDTree needs a box on every axis: the non-periodic ones get one far larger than the data
    tree_box = np.where(periodic, box, 4.0 * (hi - lo) + 10.0 * spacing)
    for _ in range(iterations):
        shifted = np.where(periodic, np.mod(x - lo, box), x - lo + 0.5 * tree_box)
        shifted = np.where(periodic, shifted, np.clip(shifted, 0.0, tree_box * (1 - 1e-12)))
        tree = cKDTree(shifted, boxsize=tree_box)
        pairs = tree.query_pairs(spacing, output_type="ndarray")
        if len(pairs) == 0:
            break
        i, j = pairs[:, 0], pairs[:, 1]
        disp = x[j] - x[i]
        disp = np.where(periodic, disp - box * np.round(disp / np.where(periodic, box, 1.0)), disp)
        r = np.linalg.norm(disp, axis=1)
        r = np.maximum(r, 1e-9 * spacing)
        push = (0.25 * (spacing - r) / r)[:, None] * disp
        move = np.zeros_like(x)
        for k in range(d):
            move[:, k] = np.bincount(j, push[:, k], len(x)) - np.bincount(i, push[:, k], len(x))
        x = x + move
        x = np.where(periodic, lo + np.mod(x - lo, box), np.clip(x, lo, hi))
    return x


def _jitter(points: np.ndarray, jitter: float, spacing: float, rng) -> np.ndarray:
    if jitter <= 0:
        return points
    return points + rng.uniform(-jitter, jitter, size=points.shape) * spacing


def channel_layout(spacing: float, length: float, y_walls, *, fluid_top: bool = True, layout="lattice",
                   jitter=0.0, wall_style="mps", seed=0):
    """Particles of a periodic strip along x between walls (2D).

    ``y_walls`` lists the wall surfaces' y [m] (one or two, bottom first); with ``fluid_top=False``
    and one wall the fluid above it ends at ``y_walls[1]`` as a free surface. Returns
    ``(position (N, 2) [m], kind (N,), body (N,) int)`` with body the index into ``y_walls`` for wall
    and dummy particles and -1 for fluid.
    """
    _check(layout, wall_style, jitter)
    rng = np.random.default_rng(seed)
    nx = max(int(round(length / spacing)), 1)
    xs = (np.arange(nx) + 0.5) * spacing
    offset = WALL_STYLES[wall_style] * spacing
    y_lo = y_walls[0]
    y_hi = y_walls[1]
    # fluid rows: MPS from one spacing off each wall, SPH from half a spacing
    first = spacing - offset  # 1 l0 (mps) or 0.5 l0 (sph)
    n_rows = int(np.floor((y_hi - y_lo - 2 * first) / spacing + 1e-9)) + 1 if fluid_top else \
        int(np.floor((y_hi - y_lo - first) / spacing + 1e-9)) + 1
    ys = y_lo + first + spacing * np.arange(max(n_rows, 0))
    fx, fy = np.meshgrid(xs, ys, indexing="xy")
    fluid = np.column_stack([fx.ravel(), fy.ravel()])
    if layout == "relaxed":
        lo = np.array([0.0, y_lo + 0.6 * first])
        hi = np.array([length, (y_hi - 0.6 * first) if fluid_top else y_hi])
        start = rng.uniform(lo, hi, size=fluid.shape)
        fluid = _relax(start, spacing, np.array([nx * spacing, 1.0]), lo, hi, np.array([True, False]), rng=rng)
    else:
        fluid = _jitter(fluid, jitter, spacing, rng)
    fluid[:, 0] = np.mod(fluid[:, 0], nx * spacing)
    parts, kinds, bodies = [fluid], [np.full(len(fluid), FLUID)], [np.full(len(fluid), -1)]
    walls = [(0, y_lo, -1.0)] + ([(1, y_hi, +1.0)] if fluid_top else [])
    for body, y_surface, outward in walls:
        for row in range(3):
            y = y_surface + outward * (offset + row * spacing)
            parts.append(np.column_stack([xs, np.full(nx, y)]))
            kind = WALL if (row == 0 or wall_style == "sph") else DUMMY
            kinds.append(np.full(nx, kind))
            bodies.append(np.full(nx, body))
    return np.concatenate(parts), np.concatenate(kinds).astype(np.int8), np.concatenate(bodies)


def _strip(height, resolution, strip_length, **layout):
    """(spacing, periodic length, positions, kinds, bodies) of a periodic strip between walls at y = 0 and H.

    The length defaults to 16 spacings and is rounded to whole columns, as the layout is."""
    spacing = height / float(resolution)
    length = strip_length if strip_length is not None else 16 * spacing
    pos, kind, body = channel_layout(spacing, length, [0.0, height], **layout)
    return spacing, max(int(round(length / spacing)), 1) * spacing, pos, kind, body


def annulus_layout(spacing: float, inner_radius: float, outer_radius: float, *, layout="rings", jitter=0.0,
                   wall_style="mps", seed=0):
    """Particles of an annulus centred at the origin (2D): concentric rings of near-uniform arc spacing.

    Returns ``(position (N, 2) [m], kind (N,), body (N,))`` with body 0 = inner wall, 1 = outer wall,
    -1 = fluid.
    """
    _check("rings" if layout == "lattice" else layout, wall_style, jitter)
    rng = np.random.default_rng(seed)
    offset = WALL_STYLES[wall_style] * spacing
    first = spacing - offset

    def ring(r, shift):
        n = max(int(round(2 * np.pi * r / spacing)), 3)
        theta = (np.arange(n) + 0.5 * shift) * 2 * np.pi / n
        return np.column_stack([r * np.cos(theta), r * np.sin(theta)])

    radii = inner_radius + first + spacing * np.arange(int(np.floor((outer_radius - inner_radius - first
                                                                        - 0.5 * spacing) / spacing + 1e-9)) + 1)
    radii = radii[radii <= outer_radius - min(first, 0.5 * spacing) + 1e-12 * outer_radius]
    fluid = np.concatenate([ring(r, k % 2) for k, r in enumerate(radii)]) if len(radii) else np.zeros((0, 2))
    if layout == "relaxed":
        n = len(fluid)
        r = np.sqrt(rng.uniform((inner_radius + 0.6 * first) ** 2, (outer_radius - 0.6 * first) ** 2, n))
        th = rng.uniform(0, 2 * np.pi, n)
        start = np.column_stack([r * np.cos(th), r * np.sin(th)])
        big = np.array([4 * outer_radius, 4 * outer_radius])
        x = _relax(start, spacing, big, -big / 2, big / 2, np.array([False, False]), iterations=30, rng=rng)
        rr = np.hypot(x[:, 0], x[:, 1])
        rc = np.clip(rr, inner_radius + 0.6 * first, outer_radius - 0.6 * first)
        fluid = x * (rc / rr)[:, None]
    else:
        fluid = _jitter(fluid, jitter, spacing, rng)
    parts, kinds, bodies = [fluid], [np.full(len(fluid), FLUID)], [np.full(len(fluid), -1)]
    for body, (radius, outward) in enumerate([(inner_radius, -1.0), (outer_radius, 1.0)]):
        for row in range(3):
            pts = ring(radius + outward * (offset + row * spacing), row % 2)
            parts.append(pts)
            kinds.append(np.full(len(pts), WALL if (row == 0 or wall_style == "sph") else DUMMY))
            bodies.append(np.full(len(pts), body))
    return np.concatenate(parts), np.concatenate(kinds).astype(np.int8), np.concatenate(bodies)


# ----------------------------------------------------------------------------------------------
# Case dicts and sampling


def _case(dimension, fluid, spacing, periodic, walls, reference) -> dict:
    """A case dict in the normalised shape of docs/ARCHITECTURE.md."""
    return {
        "schema": "mpsshear-case/1",
        "dimension": dimension,
        "fluid": {"density": float(fluid["density"]), "viscosity": float(fluid["viscosity"])},
        "spacing": float(spacing),
        "periodic": periodic,
        "kinds": None,
        "walls": walls,
        "reference": reference,
    }


def _plane(y, normal_y, declare):
    return {"plane": {"point": [0.0, float(y)], "normal": [0.0, float(normal_y)]}} if declare else None


def _extrude(position, velocity, kind, spacing, depth_layers):
    """Repeat a 2D scene along z in ``depth_layers`` layers ``spacing`` apart (periodic z)."""
    n = len(position)
    z = (np.arange(depth_layers) + 0.5) * spacing
    pos = np.concatenate([np.column_stack([position, np.full(n, zk)]) for zk in z])
    vel = np.concatenate([np.column_stack([velocity, np.zeros(n)])] * depth_layers)
    return pos, vel, np.tile(kind, depth_layers)


def _finish(position, velocity, kind, t, case, wall_style, extra_attrs=None, dimension=2, depth_layers=None):
    spacing = case["spacing"]
    if dimension == 3:
        layers = depth_layers or 6
        position, velocity, kind = _extrude(position, velocity, kind, spacing, layers)
        case = copy.deepcopy(case)
        case["dimension"] = 3
        case["periodic"] = {**case["periodic"], "z": [0.0, layers * spacing]}
        for wall in case["walls"]:
            surface = wall.get("surface") or {}
            if "plane" in surface:
                surface["plane"]["point"] = list(surface["plane"]["point"]) + [0.0]
                surface["plane"]["normal"] = list(surface["plane"]["normal"]) + [0.0]
            if "cylinder" in surface:
                surface["cylinder"]["center"] = list(surface["cylinder"]["center"]) + [0.0]
                surface["cylinder"]["axis"] = [0.0, 0.0, 1.0]
            motion = wall.get("motion")
            if motion:
                motion["velocity"] = list(motion.get("velocity", [0.0, 0.0])) + [0.0]
                motion["angular_velocity"] = [0.0, 0.0, float(motion.get("angular_velocity", 0.0))]
                motion["center"] = list(motion.get("center", [0.0, 0.0])) + [0.0]
    attrs = {
        "source_format": "synthetic",
        "solver": "mpsshear-synthetic",
        "time_source": "file",
        "skipped": [],
        "files": [],
        "wall_surface_offset_spacings": WALL_STYLES[wall_style],
    }
    attrs.update(extra_attrs or {})
    # a steady scene carries time = inf, so analytic.*(case, ..., ds.time) gives the steady reference
    return snapshot_dataset(position, velocity, kind, float(t), attrs=attrs, case=case)


def _steady_time(t):
    return np.inf if t is None else float(t)


def poiseuille_channel(resolution: float = 20, *, accel: float = 0.5, t: float = np.inf, height: float = 0.2,
                       layout: str = "lattice", jitter: float = 0.0, strip_length: float | None = None,
                       seed: int = 0, wall_style: str = "mps", slip_shift: float = 0.0,
                       declare_surfaces: bool = True, fluid: dict | None = None, dimension: int = 2,
                       depth_layers: int | None = None) -> xr.Dataset:
    """Plane Poiseuille flow (body force ``accel`` [m/s^2] along x) in a periodic strip, walls at y = 0, H.

    ``resolution`` = H / l0; ``strip_length`` [m] defaults to 16 l0; ``t`` [s] is the time since the
    start from rest (``np.inf``: steady, and the Dataset's time is then inf). ``dimension=3`` extrudes the
    strip along z (``depth_layers`` layers, periodic).
    """
    fluid = fluid or GLYCERIN
    spacing, length, pos, kind, body = _strip(height, resolution, strip_length, layout=layout, jitter=jitter,
                                        wall_style=wall_style, seed=seed)
    reference = {"flow": "poiseuille", "accel": float(accel), "height": float(height), "y0": 0.0, "start": 0.0}
    walls = [{"name": "bottom", "surface": _plane(0.0, 1.0, declare_surfaces), "motion": None},
             {"name": "top", "surface": _plane(height, -1.0, declare_surfaces), "motion": None}]
    case = _case(2, fluid, spacing, {"x": [0.0, float(length)]}, walls, reference)
    sampled = copy.deepcopy(case)
    sampled["reference"].update(y0=-slip_shift, height=height + 2 * slip_shift)
    vel = np.where((kind == FLUID)[:, None], analytic.velocity(sampled, pos, _steady_time(t)), 0.0)
    return _finish(pos, vel, kind, t, case, wall_style, dimension=dimension, depth_layers=depth_layers)


def couette_channel(resolution: float = 20, *, speed: float = 0.1, t: float = np.inf, height: float = 0.2,
                    layout: str = "lattice", jitter: float = 0.0, strip_length: float | None = None,
                    seed: int = 0, wall_style: str = "mps", declare_surfaces: bool = True,
                    declare_motion: bool = True, fluid: dict | None = None, dimension: int = 2,
                    depth_layers: int | None = None) -> xr.Dataset:
    """Plane Couette flow: bottom wall fixed at y = 0, top wall at y = H moving at ``speed`` [m/s] along x."""
    fluid = fluid or GLYCERIN
    spacing, length, pos, kind, body = _strip(height, resolution, strip_length, layout=layout, jitter=jitter,
                                        wall_style=wall_style, seed=seed)
    reference = {"flow": "couette", "speed": float(speed), "height": float(height), "y0": 0.0, "start": 0.0}
    walls = [{"name": "bottom", "surface": _plane(0.0, 1.0, declare_surfaces),
              "motion": {"velocity": [0.0, 0.0], "angular_velocity": 0.0, "center": [0.0, 0.0]}
              if declare_motion else None},
             {"name": "top", "surface": _plane(height, -1.0, declare_surfaces),
              "motion": {"velocity": [float(speed), 0.0], "angular_velocity": 0.0, "center": [0.0, 0.0]}
              if declare_motion else None}]
    case = _case(2, fluid, spacing, {"x": [0.0, float(length)]}, walls, reference)
    vel = analytic.velocity(case, pos, _steady_time(t))
    vel[kind != FLUID] = 0.0
    vel[(kind != FLUID) & (body == 1), 0] = speed
    return _finish(pos, vel, kind, t, case, wall_style, dimension=dimension, depth_layers=depth_layers)


def stokes_first_plate(resolution: float = 40, *, speed: float = 0.1, t: float = 1.0, height: float = 0.2,
                       layout: str = "lattice", jitter: float = 0.0, strip_length: float | None = None,
                       seed: int = 0, wall_style: str = "mps", declare_surfaces: bool = True,
                       fluid: dict | None = None) -> xr.Dataset:
    """Stokes' first problem: plate y = 0 started at ``speed`` [m/s]; fluid up to y = ``height`` (free surface).

    ``resolution`` = height / l0. The boundary layer is ~ 2 sqrt(nu t) thick: thin at small ``t`` [s].
    """
    fluid = fluid or GLYCERIN
    spacing, length, pos, kind, body = _strip(height, resolution, strip_length, fluid_top=False, layout=layout,
                                        jitter=jitter, wall_style=wall_style, seed=seed)
    reference = {"flow": "stokes_first", "speed": float(speed), "y0": 0.0, "start": 0.0}
    walls = [{"name": "plate", "surface": _plane(0.0, 1.0, declare_surfaces),
              "motion": {"velocity": [float(speed), 0.0], "angular_velocity": 0.0, "center": [0.0, 0.0]}}]
    case = _case(2, fluid, spacing, {"x": [0.0, float(length)]}, walls, reference)
    vel = analytic.velocity(case, pos, float(t))
    vel[kind != FLUID] = [speed, 0.0]
    return _finish(pos, vel, kind, t, case, wall_style)


def taylor_couette_annulus(resolution: float = 15, *, omega: float = 5.0, t: float = np.inf,
                           inner_radius: float = 0.05, outer_radius: float = 0.125, layout: str = "rings",
                           jitter: float = 0.0, seed: int = 0, wall_style: str = "mps",
                           declare_surfaces: bool = True, declare_motion: bool = True,
                           fluid: dict | None = None, dimension: int = 2,
                           depth_layers: int | None = None) -> xr.Dataset:
    """Taylor-Couette flow: inner cylinder (``inner_radius`` [m]) rotating at ``omega`` [rad/s], outer fixed.

    ``resolution`` = (R2 - R1) / l0 (non-integer values such as 37.5 are fine). Walls are named
    ``inner`` and ``outer``; ``declare_motion=False`` leaves their motion to be fitted from the wall
    particles. ``dimension=3`` extrudes along z (cylinder axis z, periodic).
    """
    fluid = fluid or GLYCERIN
    spacing = (outer_radius - inner_radius) / float(resolution)
    pos, kind, body = annulus_layout(spacing, inner_radius, outer_radius, layout=layout, jitter=jitter,
                                     wall_style=wall_style, seed=seed)
    reference = {"flow": "taylor_couette", "omega": float(omega), "inner_radius": float(inner_radius),
                 "outer_radius": float(outer_radius), "center": [0.0, 0.0], "start": 0.0}

    def cylinder(radius):
        return {"cylinder": {"center": [0.0, 0.0], "radius": float(radius)}} if declare_surfaces else None

    walls = [{"name": "inner", "surface": cylinder(inner_radius),
              "motion": {"velocity": [0.0, 0.0], "angular_velocity": float(omega), "center": [0.0, 0.0]}
              if declare_motion else None},
             {"name": "outer", "surface": cylinder(outer_radius),
              "motion": {"velocity": [0.0, 0.0], "angular_velocity": 0.0, "center": [0.0, 0.0]}
              if declare_motion else None}]
    case = _case(2, fluid, spacing, {}, walls, reference)
    vel = analytic.velocity(case, pos, _steady_time(t))
    inner = (kind != FLUID) & (body == 0)
    vel[kind != FLUID] = 0.0
    vel[inner] = omega * np.column_stack([-pos[inner, 1], pos[inner, 0]])
    return _finish(pos, vel, kind, t, case, wall_style, dimension=dimension, depth_layers=depth_layers)


def pipe_flow(resolution: float = 10, *, accel: float = 0.5, radius: float = 0.1, axis: str = "z",
              layout: str = "rings", jitter: float = 0.0, seed: int = 0, wall_style: str = "mps",
              declare_surfaces: bool = True, fluid: dict | None = None, depth_layers: int = 6) -> xr.Dataset:
    """Steady Hagen-Poiseuille flow in a 3D pipe of ``radius`` R [m] along ``axis`` ("x", "y" or "z"),
    driven by a body force ``accel`` [m/s^2] along the axis, periodic over ``depth_layers`` spacings.

    ``resolution`` = R / l0. The cross-section is concentric rings (as :func:`annulus_layout`'s) down
    to the axis; the pipe wall is body ``pipe`` (rows outward, as ``wall_style``). The axial velocity
    is ``u = accel / (4 nu) (R^2 - r^2)``, so the wall shear stress is ``rho accel R / 2`` along the
    axis everywhere. The case has no reference flow (the analytic module has no pipe); compare with
    that expression.
    """
    fluid = fluid or GLYCERIN
    _check("rings" if layout == "lattice" else layout, wall_style, jitter)
    spacing = radius / float(resolution)
    rng = np.random.default_rng(seed)
    offset = WALL_STYLES[wall_style] * spacing

    def ring(r, shift):
        n = max(int(round(2 * np.pi * r / spacing)), 1)
        theta = (np.arange(n) + 0.5 * shift) * 2 * np.pi / n
        return np.column_stack([r * np.cos(theta), r * np.sin(theta)])

    radii = radius - (spacing - offset) - spacing * np.arange(int(np.ceil(resolution)) + 1)
    radii = radii[radii > 0.25 * spacing]
    fluid_xy = np.concatenate([ring(r, k % 2) for k, r in enumerate(radii)] + [np.zeros((1, 2))])
    fluid_xy = _jitter(fluid_xy, jitter, spacing, rng)
    parts, kinds = [fluid_xy], [np.full(len(fluid_xy), FLUID)]
    for row in range(3):
        pts = ring(radius + offset + row * spacing, row % 2)
        parts.append(pts)
        kinds.append(np.full(len(pts), WALL if (row == 0 or wall_style == "sph") else DUMMY))
    xy, kind = np.concatenate(parts), np.concatenate(kinds).astype(np.int8)
    k = "xyz".index(axis)
    across = [c for c in range(3) if c != k]
    along = (np.arange(depth_layers) + 0.5) * spacing
    n = len(xy)
    pos = np.zeros((n * depth_layers, 3))
    pos[:, across[0]] = np.tile(xy[:, 0], depth_layers)
    pos[:, across[1]] = np.tile(xy[:, 1], depth_layers)
    pos[:, k] = np.repeat(along, n)
    kind = np.tile(kind, depth_layers)
    nu = fluid["viscosity"] / fluid["density"]
    r2 = pos[:, across[0]] ** 2 + pos[:, across[1]] ** 2
    vel = np.zeros_like(pos)
    vel[:, k] = np.where(kind == FLUID, accel / (4 * nu) * (radius**2 - r2), 0.0)
    e = [0.0, 0.0, 0.0]
    e[k] = 1.0
    walls = [{"name": "pipe", "surface": {"cylinder": {"center": [0.0, 0.0, 0.0], "radius": float(radius), "axis": e}}
              if declare_surfaces else None, "motion": None}]
    case = _case(3, fluid, spacing, {axis: [0.0, depth_layers * spacing]}, walls, None)
    attrs = {"source_format": "synthetic", "solver": "mpsshear-synthetic", "time_source": "file", "skipped": [],
             "files": [], "wall_surface_offset_spacings": WALL_STYLES[wall_style], "pipe_accel": float(accel)}
    return snapshot_dataset(pos, vel, kind, np.inf, attrs=attrs, case=case)


# ----------------------------------------------------------------------------------------------
# Whole-scene transforms (for invariance checks)


def transform_scene(ds: xr.Dataset, *, rotation=None, translation=None, length_scale: float = 1.0,
                    velocity_scale: float = 1.0, mass_scale: float = 1.0) -> xr.Dataset:
    """The same scene rotated (d, d), translated (d,) [m] and rescaled, with its case transformed.

    Positions become ``length_scale * R x + translation``, velocities ``velocity_scale * R v``;
    density scales by ``mass_scale / length_scale^3`` and viscosity by
    ``mass_scale / (length_scale * time_scale)`` with ``time_scale = length_scale / velocity_scale``.
    Periodic axes survive only when the rotation maps them onto themselves; the reference flow is
    dropped (it is defined in the untransformed frame) unless the transform is a pure rescaling.
    """
    case = json_case(ds)
    dim = ds.sizes["axis"]
    rot = np.eye(dim) if rotation is None else np.asarray(rotation, dtype=float)
    shift = np.zeros(dim) if translation is None else np.asarray(translation, dtype=float)
    time_scale = length_scale / velocity_scale
    out = ds.copy()
    pos = np.einsum("ij,tpj->tpi", rot, ds["position"].values) * length_scale + shift
    vel = np.einsum("ij,tpj->tpi", rot, ds["velocity"].values) * velocity_scale
    out["position"] = (ds["position"].dims, pos, ds["position"].attrs)
    out["velocity"] = (ds["velocity"].dims, vel, ds["velocity"].attrs)
    out = out.assign_coords(time=ds["time"].values * time_scale)
    out["time"].attrs.update(ds["time"].attrs)
    if case is not None:
        case = copy.deepcopy(case)
        case["spacing"] = case["spacing"] * length_scale if case.get("spacing") else case.get("spacing")
        fl = case["fluid"]
        if fl.get("density") is not None:
            fl["density"] = fl["density"] * mass_scale / length_scale**3
        if fl.get("viscosity") is not None:
            fl["viscosity"] = fl["viscosity"] * mass_scale / (length_scale * time_scale)
        axes = "xyz"[:dim]
        periodic = {}
        for name, (lo, hi) in (case.get("periodic") or {}).items():
            k = axes.index(name)
            e = np.zeros(dim)
            e[k] = 1.0
            if np.allclose(np.abs(rot @ e), e):
                periodic[name] = sorted([lo * length_scale + shift[k], hi * length_scale + shift[k]])
        case["periodic"] = periodic

        def point(p):
            return list(rot @ np.asarray(p, float) * length_scale + shift)

        for wall in case["walls"]:
            surface = wall.get("surface") or {}
            if "plane" in surface:
                surface["plane"] = {"point": point(surface["plane"]["point"]),
                                    "normal": list(rot @ np.asarray(surface["plane"]["normal"], float))}
            if "cylinder" in surface:
                cyl = surface["cylinder"]
                cyl["center"] = point(cyl["center"])
                cyl["radius"] = cyl["radius"] * length_scale
                if "axis" in cyl:
                    cyl["axis"] = list(rot @ np.asarray(cyl["axis"], float))
            motion = wall.get("motion")
            if motion:
                motion["velocity"] = list(rot @ np.asarray(motion.get("velocity", np.zeros(dim)), float)
                                          * velocity_scale)
                spin = np.asarray(motion.get("angular_velocity", 0.0), float)
                if spin.ndim:
                    spin = rot @ spin * np.linalg.det(rot)
                else:
                    spin = spin * np.linalg.det(rot)
                motion["angular_velocity"] = (spin / time_scale).tolist()
                motion["center"] = point(motion.get("center", np.zeros(dim)))
        pure_scale = rotation is None and translation is None
        if not pure_scale:
            case["reference"] = None
        elif case.get("reference"):
            ref = case["reference"]
            for key in ("height", "y0", "inner_radius", "outer_radius"):
                if key in ref:
                    ref[key] = ref[key] * length_scale
            if "center" in ref:
                ref["center"] = [c * length_scale for c in ref["center"]]
            for key in ("speed",):
                if key in ref:
                    ref[key] = ref[key] * velocity_scale
            if "accel" in ref:
                ref["accel"] = ref["accel"] * length_scale / time_scale**2
            if "omega" in ref:
                ref["omega"] = ref["omega"] / time_scale
            ref["start"] = ref.get("start", 0.0) * time_scale
        import json

        out.attrs["case"] = json.dumps(case)
    return out


def json_case(ds: xr.Dataset) -> dict | None:
    """The case dict attached to a Dataset (a thin alias of :func:`mpsshear.datamodel.case_of`)."""
    from mpsshear.datamodel import case_of

    return case_of(ds)
