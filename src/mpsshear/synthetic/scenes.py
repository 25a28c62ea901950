"""The synthetic flows: plane Poiseuille, plane Couette, Stokes' first problem, Taylor-Couette and
Hagen-Poiseuille pipe flow, sampled with the exact fields of :mod:`mpsshear.analytic` on the layouts
of :mod:`mpsshear.synthetic.layouts` (see :mod:`mpsshear.synthetic` for the options)."""

from __future__ import annotations

import copy

import numpy as np
import xarray as xr

from mpsshear import analytic
from mpsshear.datamodel import DUMMY, FLUID, WALL, snapshot_dataset
from mpsshear.synthetic.cases import GLYCERIN, _case, _finish, _plane, _steady_time
from mpsshear.synthetic.lattice import WALL_STYLES, _check, _jitter
from mpsshear.synthetic.layouts import _strip, annulus_layout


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
