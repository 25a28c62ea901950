"""Wall geometry: declared surfaces (one module per kind), the surface estimated from wall particles,
facing rows and surface elements, rigid motion.

Layout (docs/ARCHITECTURE.md, the geometry layer; it imports only errors, datamodel and neighbors):

- :mod:`~mpsshear.geometry.base`: the :class:`Surface` protocol every kind implements (signed distance,
  foot point, tangent frame, principal curvatures, sample points, a check against wall particles);
- :mod:`~mpsshear.geometry.plane`, :mod:`~mpsshear.geometry.cylinder`, :mod:`~mpsshear.geometry.sphere`,
  :mod:`~mpsshear.geometry.mesh`: the kinds; :mod:`~mpsshear.geometry.kinds`: their registry and
  :func:`parse_surface`;
- :mod:`~mpsshear.geometry.estimated`: normals and curvature estimated from wall particles;
- :mod:`~mpsshear.geometry.rows`: which wall particles face the fluid, their surface elements;
- :mod:`~mpsshear.geometry.samples`: sample points on a surface (walls given as geometry);
- :mod:`~mpsshear.geometry.motion`: rigid wall motion.

Conventions: normals are unit vectors pointing INTO the fluid; in 2D the tangent is ``t = (n_y, -n_x)``;
in 3D the tangent plane has the basis ``(t1, t2)`` with ``t2 = n x t1``. Positions are (N, d) [m],
velocities (N, d) [m/s]. The functions below are the package's plain-function face.
"""

from __future__ import annotations

import numpy as np

from mpsshear.geometry.base import Surface, coordinate_frame, continued_frame, sphere_foot_components
from mpsshear.geometry.base import unit as _unit
from mpsshear.geometry.estimated import (axis_tangents, estimate_normals, local_curvature, osculating_cylinder,
                                         osculating_surfaces,
                                         refine_normals)
from mpsshear.geometry.kinds import KINDS, assign_bodies, parse_surface
from mpsshear.geometry.motion import fit_rigid_motion, parse_motion, rigid_gradient, rigid_velocity
from mpsshear.geometry.rows import DENSITY_REACH, density_elements, facing_mask, surface_elements

__all__ = [
    "Surface", "KINDS", "parse_surface", "cylinder_side", "signed_distance", "tangent_basis", "continued_frame", "sphere_foot_components",
    "assign_bodies", "estimate_normals", "refine_normals", "facing_mask", "surface_elements", "local_curvature",
    "osculating_cylinder", "osculating_surfaces", "axis_tangents", "rigid_velocity", "rigid_gradient",
    "fit_rigid_motion", "parse_motion",
    "density_elements",
]


def signed_distance(surface: Surface, x: np.ndarray, *, normals: bool = True):
    """Signed distance (N,) [m] of points (N, d) to a surface (positive in the fluid) and the unit
    normal (N, d) at each point's foot (:meth:`Surface.signed_distance`)."""
    return surface.signed_distance(x, normals=normals)


def tangent_basis(normal: np.ndarray, surface: Surface | None = None) -> np.ndarray:
    """Tangent bases (N, d-1, d) at unit normals (N, d): the surface's frame (:meth:`Surface.frame`),
    else :func:`~mpsshear.geometry.base.coordinate_frame`."""
    return coordinate_frame(normal) if surface is None else surface.frame(normal)


def cylinder_side(surface, fluid_position: np.ndarray, band: float) -> float:
    """+1 if the fluid (F, d) within ``band`` [m] of a cylinder lies outside it, else -1."""
    return surface.fluid_side(fluid_position, band)
