"""A declared sphere wall (3D only): ``{"sphere": {"center": [x, y, z], "radius": a}}``.

The fluid side (outside a body, inside a spherical tank) is found from the fluid particles. Every
fluid sample is measured by its true distance ``side (|x - c| - a)`` and its velocity taken along the
tangent frame at its own foot point, continued from its wall point's frame (so the components of
every sample are along the same directions as its wall point's). Sample points (walls given as
geometry): equal areas, antipodal pairs, so that the sum of ``n dS`` over the whole sphere is zero to
round-off.
"""

from __future__ import annotations

import numpy as np

from mpsshear.errors import CaseError
from mpsshear.geometry.base import RoundSurface, along_table, continued_frame, sphere_foot_components
from mpsshear.geometry.rows import spherical_cell_areas
from mpsshear.geometry.samples import SurfaceSamples

__all__ = ["Sphere", "sphere_points"]

#: the golden angle [rad]: successive sample azimuths (a Fibonacci lattice, near-uniform spacing)
GOLDEN_ANGLE = float(np.pi * (3.0 - np.sqrt(5.0)))


def sphere_points(n_half: int) -> np.ndarray:
    """Unit vectors (2 n_half, 3) of equal area 4 pi / (2 n_half) each: a Fibonacci lattice on the upper
    hemisphere, its heights at the centres of equal-area bands (uniform in z, Archimedes), and the
    antipode of each point (rows n_half.. are the negated rows ..n_half)."""
    k = np.arange(n_half)
    z = (k + 0.5) / n_half
    rho = np.sqrt(np.maximum(1.0 - z * z, 0.0))
    phi = GOLDEN_ANGLE * k
    upper = np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])
    return np.concatenate([upper, -upper])


class Sphere(RoundSurface):
    """A sphere of ``radius`` [m] about ``center`` (3,) [m]; ``side`` +1 when the fluid is outside."""

    kind = "sphere"

    def __init__(self, center: np.ndarray, radius: float, side: float = 1.0):
        self.center = np.asarray(center, dtype=float)
        self.radius = float(radius)
        self.side = float(side)

    @classmethod
    def parse(cls, spec: dict, dimension: int, wall_name: str = "?") -> "Sphere":
        """From the case's ``surface.sphere`` entry; 3D only."""
        if dimension != 3:
            raise CaseError(f"case walls[{wall_name}].surface.sphere is 3D only (the case is {dimension}D): declare "
                            "a cylinder in 2D")
        center = np.asarray(spec["center"], dtype=float)
        if center.shape != (3,) or not np.all(np.isfinite(center)):
            raise CaseError(f"case walls[{wall_name}].surface.sphere.center {spec['center']!r} is not a 3-vector: "
                            "give [x, y, z] in m")
        radius = float(spec["radius"])
        if not radius > 0:
            raise CaseError(f"case walls[{wall_name}].surface.sphere.radius must be positive")
        return cls(center, radius)

    @property
    def dimension(self) -> int:
        return 3

    def _radial(self, x: np.ndarray):
        rel = np.asarray(x, dtype=float) - self.center
        return rel, np.linalg.norm(rel, axis=1)

    def curvatures(self, x: np.ndarray) -> np.ndarray:
        """``(side / a, side / a)``: both principal curvatures."""
        return np.full((len(np.asarray(x)), 2), self.side / self.radius)

    def sample_geometry(self, x, fluid, offset, normal, tangents):
        """The sample's true distance, and the frame at its foot continued from its wall point's."""
        d, n = self.signed_distance(x)
        return d, continued_frame(tangents, n)

    def sample_components(self, x, fluid, wall, point, normal, tangents, velocity, *, offset=None, out=None,
                          velocity_rows=None, along=None):
        """:meth:`sample_geometry`'s distance and the velocity along its frames, block by block
        (:func:`~mpsshear.geometry.base.sphere_foot_components`: no (P, 2, 3) frames; with ``x`` None the
        samples ``point[wall] + offset`` are formed there, and the velocities ``velocity[velocity_rows]``
        gathered there, block by block; written into ``out``; ``along``: the offsets' tangential components
        written in the same pass)."""
        if x is None:
            return sphere_foot_components(point, wall, self.center, self.radius, self.side, tangents[:, 0], velocity,
                                          out=out, offset=offset, velocity_rows=velocity_rows,
                                          along=None if along is None else (along, tangents[:, 1]))
        if along is not None:
            along_table(tangents, offset, wall, out=along)
        return sphere_foot_components(x, wall, self.center, self.radius, self.side, tangents[:, 0], velocity, out=out,
                                      velocity_rows=velocity_rows)

    def sample_points(self, spacing: float, box, near_fluid: np.ndarray, extent=None) -> SurfaceSamples:
        """``2 round(2 pi a^2 / h^2)`` points of equal area (:func:`sphere_points`): their areas sum to
        ``4 pi a^2`` and their ``n dS`` to zero (antipodal pairs)."""
        n_half = max(1, int(round(2.0 * np.pi * self.radius ** 2 / spacing ** 2)))
        e_r = sphere_points(n_half)
        area = 4.0 * np.pi * self.radius ** 2 / len(e_r)
        return SurfaceSamples(self.center + self.radius * e_r, self.side * e_r, np.full(len(e_r), area))

    def surface_elements(self, point: np.ndarray, element: np.ndarray) -> np.ndarray:
        """The areas [m^2] of the spherical Voronoi cells of the foot points (N, 3): they tile the sphere,
        so over a fully covered sphere they sum to ``4 pi a^2`` (the neighbour-distance ``element`` (N,)
        summed 2.9-3.3 % high on the lattice layouts of benchmarks/measure_sphere_geometry.py). Where a
        cell is more than twice or less than half the neighbour-distance element (the edge of a partly
        covered sphere, where a cell reaches into the uncovered part), that element is kept."""
        if len(point) < 4:
            return element
        rel = np.asarray(point, dtype=float) - self.center
        rel /= np.linalg.norm(rel, axis=1, keepdims=True)
        try:
            area = spherical_cell_areas(rel) * self.radius ** 2  # (SphericalVoronoi's cells, without its sorting)
        except (ValueError, RuntimeError):  # duplicate or degenerate points (qhull): keep the plain elements
            return element
        ok = (area > 0.5 * element) & (area < 2.0 * element)
        return np.where(ok, area, element)
