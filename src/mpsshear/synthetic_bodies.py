"""Synthetic bodies in exact Stokes flows (PHYSICS.md section 7) as data-model Datasets.

A 2D cylinder or a 3D sphere of radius ``a`` [m] at the origin, in a square (cube) box of side
``2 a + 2 margin`` of fluid (no outer walls: the estimators only look near the body). The fluid is a
square (cubic) lattice of spacing ``l0 = a / resolution``, sites at half-integer multiples of ``l0``, each
moved by a seeded uniform offset of at most ``jitter * l0`` per axis; then every fluid particle closer
to the surface than half the nominal first-row distance is removed. Wall rows follow the surface:
2D rings with arc spacing about ``l0`` (every other ring turned half a spacing), 3D Fibonacci spheres
with ``round(4 pi r^2 / l0^2)`` points (:func:`fibonacci_sphere`). Wall styles as in
:mod:`mpsshear.synthetic`:

- ``"mps"``: the wall row on the surface (kind ``wall``), two ``dummy`` rows at ``a - l0``, ``a - 2 l0``;
  first fluid one spacing out (fluid kept from ``0.5 l0``);
- ``"sph"``: three ``wall`` rows at ``a - 0.5 l0 - k l0``; first fluid half a spacing out (kept from
  ``0.25 l0``); Dataset attr ``wall_surface_offset_spacings = 0.5``.

Fields from :mod:`mpsshear.analytic`: the exact velocity on the fluid, zero on the wall and dummy
particles; with ``pressure=True`` a ``pressure`` array [Pa], the exact (gauge) pressure plus
``background_pressure``, on the solid particles the exact value at their foot point on the surface.
The case declares the body as wall ``body``: ``{"cylinder": {"center": [0, 0], "radius": a}}`` (2D),
``{"sphere": {"center": [0, 0, 0], "radius": a}}`` (3D, a surface kind the case schema gains with the
geometry package), or no surface with ``declare_surface=False``; its motion is left undeclared (the
wall particles are at rest); ``body_force`` is declared zero (the exact flows have none). Dataset attr ``body_flow`` (JSON) holds the flow and its parameters for
:func:`mpsshear.analytic_bodies.body_flow_traction`; the time is ``inf`` (steady).
"""

from __future__ import annotations

import json

import numpy as np
import xarray as xr

from mpsshear import analytic_bodies as exact
from mpsshear.datamodel import DUMMY, FLUID, WALL, snapshot_dataset
from mpsshear.errors import InputError
from mpsshear.synthetic import GLYCERIN, WALL_STYLES, _case, _jitter

__all__ = ["cylinder_in_strain", "cylinder_in_shear", "sphere_in_stream", "body_layout", "fibonacci_sphere",
           "BODY_SCENES"]

#: default margin of fluid around the body [spacings]: wider than every estimator's stencil (auto radius
#: up to 2.25 x 3.1 spacings, the resolution check at 4.6)
MARGIN_SPACINGS = 8.0
#: the body's radius [m] by default, and the flows' default strengths
RADIUS = 0.05
STRAIN_RATE = 1.0   # E [1/s]
SHEAR_RATE = 1.0    # gamma [1/s]
STREAM_SPEED = 0.01  # U [m/s]


def fibonacci_sphere(n: int, radius: float, center=None) -> np.ndarray:
    """``n`` quasi-uniform points (n, 3) [m] on a sphere (the golden-angle spiral, equal-area bands in z)."""
    k = np.arange(n) + 0.5
    zc = 1.0 - 2.0 * k / n
    rho = np.sqrt(np.maximum(0.0, 1.0 - zc * zc))
    phi = np.pi * (3.0 - np.sqrt(5.0)) * k
    pts = radius * np.column_stack([rho * np.cos(phi), rho * np.sin(phi), zc])
    return pts if center is None else pts + np.asarray(center, dtype=float)


def _ring(r: float, spacing: float, shift: int) -> np.ndarray:
    n = max(int(round(2 * np.pi * r / spacing)), 3)
    theta = (np.arange(n) + 0.5 * shift) * 2 * np.pi / n
    return np.column_stack([r * np.cos(theta), r * np.sin(theta)])


def _shell(r: float, spacing: float, dimension: int, row: int) -> np.ndarray:
    if dimension == 2:
        return _ring(r, spacing, row % 2)
    return fibonacci_sphere(max(int(round(4 * np.pi * r * r / spacing**2)), 4), r)


def body_layout(radius: float, spacing: float, dimension: int, *, wall_style: str = "mps", jitter: float = 0.15,
                margin: float | None = None, seed: int = 0):
    """Particles of a body of ``radius`` [m] at the origin in a box of fluid (see the module doc).

    ``margin`` [m] is the fluid beyond the surface to the box edge (default :data:`MARGIN_SPACINGS`
    spacings). Returns ``(position (N, d) [m], kind (N,) int8, lattice (N, d) [m])``: ``lattice`` is each
    fluid particle's unjittered site (NaN for solid particles), for checks of the jitter.
    """
    if dimension not in (2, 3):
        raise InputError(f"synthetic body dimension {dimension!r} must be 2 or 3")
    if wall_style not in WALL_STYLES:
        raise InputError(f"synthetic wall_style {wall_style!r} is unknown: use one of {', '.join(WALL_STYLES)}")
    if not 0.0 <= jitter < 0.5:
        raise InputError(f"synthetic jitter {jitter!r} must be in [0, 0.5) spacings")
    if not radius > 3 * spacing:
        raise InputError(f"synthetic body radius {radius!r} m must exceed three spacings ({3 * spacing!r} m) "
                         "to hold its wall rows")
    rng = np.random.default_rng(seed)
    margin = MARGIN_SPACINGS * spacing if margin is None else float(margin)
    offset = WALL_STYLES[wall_style] * spacing
    first = spacing - offset
    half = int(np.ceil((radius + margin) / spacing))
    axis = (np.arange(-half, half) + 0.5) * spacing
    sites = np.stack(np.meshgrid(*([axis] * dimension), indexing="ij"), axis=-1).reshape(-1, dimension)
    # only sites that can end up as fluid (the jitter moves a site at most sqrt(d) * jitter * l0)
    near = np.linalg.norm(sites, axis=1) >= radius + 0.5 * first - np.sqrt(dimension) * jitter * spacing
    sites = sites[near]
    fluid = _jitter(sites, jitter, spacing, rng)
    keep = np.linalg.norm(fluid, axis=1) - radius >= 0.5 * first
    fluid, sites = fluid[keep], sites[keep]
    parts, kinds = [fluid], [np.full(len(fluid), FLUID)]
    for row in range(3):
        pts = _shell(radius - offset - row * spacing, spacing, dimension, row)
        parts.append(pts)
        kinds.append(np.full(len(pts), WALL if (row == 0 or wall_style == "sph") else DUMMY))
    position = np.concatenate(parts)
    lattice = np.full_like(position, np.nan)
    lattice[: len(sites)] = sites
    return position, np.concatenate(kinds).astype(np.int8), lattice


def _scene(flow: dict, dimension: int, resolution: float, radius: float, *, wall_style, jitter, margin, seed,
           declare_surface, pressure, background_pressure, fluid) -> xr.Dataset:
    fluid = fluid or GLYCERIN
    spacing = radius / float(resolution)
    pos, kind, _ = body_layout(radius, spacing, dimension, wall_style=wall_style, jitter=jitter,
                               margin=margin, seed=seed)
    flow = {**flow, "radius": float(radius), "center": [0.0] * dimension, "mu": float(fluid["viscosity"])}
    is_fluid = kind == FLUID
    vel = np.zeros_like(pos)
    vel[is_fluid] = exact.body_flow_field(flow, "velocity", pos[is_fluid])
    arrays = {}
    if pressure:
        p = np.empty(len(pos))
        p[is_fluid] = exact.body_flow_field(flow, "pressure", pos[is_fluid])
        foot, _ = exact.surface_points(pos[~is_fluid], radius=radius)
        p[~is_fluid] = exact.body_flow_field(flow, "pressure", foot)
        arrays["pressure"] = p + float(background_pressure)
    kind_name = "cylinder" if dimension == 2 else "sphere"
    surface = {kind_name: {"center": [0.0] * dimension, "radius": float(radius)}} if declare_surface else None
    case = _case(dimension, fluid, spacing, {}, [{"name": "body", "surface": surface, "motion": None}], None)
    case["body_force"] = [0.0] * dimension  # the exact flows have none: the wall momentum balance knows it
    attrs = {"source_format": "synthetic", "solver": "mpsshear-synthetic", "time_source": "file", "skipped": [],
             "files": [], "wall_surface_offset_spacings": WALL_STYLES[wall_style],
             "body_flow": json.dumps(flow), "background_pressure": float(background_pressure)}
    ds = snapshot_dataset(pos, vel, kind, np.inf, arrays=arrays, attrs=attrs, case=case)
    if pressure:
        ds["pressure"].attrs.update(units="Pa", long_name="pressure")
    return ds


def cylinder_in_strain(resolution: float = 10, *, strain_rate: float = STRAIN_RATE, radius: float = RADIUS,
                       wall_style: str = "mps", jitter: float = 0.15, margin: float | None = None, seed: int = 0,
                       declare_surface: bool = True, pressure: bool = True, background_pressure: float = 0.0,
                       fluid: dict | None = None) -> xr.Dataset:
    """2D cylinder of ``radius`` [m] (``resolution`` = a / l0) in the pure strain E (x, -y), E [1/s]."""
    return _scene({"flow": "cylinder_strain", "strain_rate": float(strain_rate)}, 2, resolution, radius,
                  wall_style=wall_style, jitter=jitter, margin=margin, seed=seed, declare_surface=declare_surface,
                  pressure=pressure, background_pressure=background_pressure, fluid=fluid)


def cylinder_in_shear(resolution: float = 10, *, shear_rate: float = SHEAR_RATE, radius: float = RADIUS,
                      wall_style: str = "mps", jitter: float = 0.15, margin: float | None = None, seed: int = 0,
                      declare_surface: bool = True, pressure: bool = True, background_pressure: float = 0.0,
                      fluid: dict | None = None) -> xr.Dataset:
    """2D cylinder of ``radius`` [m] (``resolution`` = a / l0) held still in the shear (gamma y, 0), gamma [1/s]."""
    return _scene({"flow": "cylinder_shear", "shear_rate": float(shear_rate)}, 2, resolution, radius,
                  wall_style=wall_style, jitter=jitter, margin=margin, seed=seed, declare_surface=declare_surface,
                  pressure=pressure, background_pressure=background_pressure, fluid=fluid)


def sphere_in_stream(resolution: float = 10, *, speed: float = STREAM_SPEED, radius: float = RADIUS,
                     wall_style: str = "mps", jitter: float = 0.15, margin: float | None = None, seed: int = 0,
                     declare_surface: bool = True, pressure: bool = True, background_pressure: float = 0.0,
                     fluid: dict | None = None) -> xr.Dataset:
    """3D sphere of ``radius`` [m] (``resolution`` = a / l0) at rest in a Stokes stream ``speed`` [m/s] along x.

    The a / l0 = 20 sphere with the default margin has 1.73e5 particles (5027 on its wall row)."""
    return _scene({"flow": "sphere_stokes", "stream": [float(speed), 0.0, 0.0]}, 3, resolution, radius,
                  wall_style=wall_style, jitter=jitter, margin=margin, seed=seed, declare_surface=declare_surface,
                  pressure=pressure, background_pressure=background_pressure, fluid=fluid)


#: flow name -> scene builder (the names of :data:`mpsshear.analytic_bodies.BODY_FLOWS`)
BODY_SCENES = {"cylinder_strain": cylinder_in_strain, "cylinder_shear": cylinder_in_shear,
               "sphere_stokes": sphere_in_stream}
