"""A declared cylinder wall: ``{"cylinder": {"center": [..], "radius": R, "axis": [..] (3D, any direction)}}``."""

from __future__ import annotations

import numpy as np

from mpsshear.errors import CaseError
from mpsshear.geometry.base import RoundSurface, unit
from mpsshear.geometry.samples import SurfaceSamples, cell_centres, fluid_range

__all__ = ["Cylinder", "perpendicular_basis"]


def perpendicular_basis(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (3,) completing ``axis`` to a right-handed orthonormal basis."""
    ref = np.eye(3)[int(np.argmin(np.abs(axis)))]
    e1 = ref - (ref @ axis) * axis
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(axis, e1)


class Cylinder(RoundSurface):
    """A circle of ``radius`` [m] about ``center`` (d,) [m] (2D), a circular cylinder about the line
    through ``center`` along unit ``axis`` (3,) (3D). ``side`` is +1 when the fluid is outside (an inner
    cylinder), -1 inside; found from the fluid particles (:meth:`orient`)."""

    kind = "cylinder"

    def __init__(self, center: np.ndarray, radius: float, axis: np.ndarray | None = None, side: float = 1.0):
        self.center = np.asarray(center, dtype=float)
        self.radius = float(radius)
        self.axis = None if axis is None else unit(np.asarray(axis, dtype=float))
        self.side = float(side)

    @classmethod
    def parse(cls, spec: dict, dimension: int, wall_name: str = "?") -> "Cylinder":
        """From the case's ``surface.cylinder`` entry; a 3D cylinder needs its ``axis``."""
        center = np.zeros(dimension)
        given = np.asarray(spec["center"], dtype=float)[:dimension]
        center[: len(given)] = given
        radius = float(spec["radius"])
        if not radius > 0:
            raise CaseError(f"case walls[{wall_name}].surface.cylinder.radius must be positive")
        axis = None
        if dimension == 3:
            if spec.get("axis") is None:
                raise CaseError(f"case walls[{wall_name}].surface.cylinder has no 'axis': a 3D cylinder needs its "
                                "axis direction, e.g. \"axis\": [0, 0, 1]")
            axis = np.asarray(spec["axis"], dtype=float)
            if axis.shape != (3,) or not np.all(np.isfinite(axis)) or not np.linalg.norm(axis) > 0:
                raise CaseError(f"case walls[{wall_name}].surface.cylinder.axis {spec['axis']!r} is not a non-zero "
                                "3-vector: give the axis direction, e.g. [0, 0, 1]")
        return cls(center, radius, axis)

    @property
    def dimension(self) -> int:
        return len(self.center)

    def _radial(self, x: np.ndarray):
        rel = np.asarray(x, dtype=float) - self.center
        if self.axis is not None:
            rel = rel - (rel @ self.axis)[:, None] * self.axis
        rho = np.linalg.norm(rel, axis=1)
        return rel, rho

    def frame(self, normal: np.ndarray) -> np.ndarray:
        """3D: ``t1 = axis x n`` (the swirl direction: neighbouring foot points share an orientation),
        ``t2 = n x t1`` (along the axis); 2D ``t = (n_y, -n_x)``."""
        normal = np.asarray(normal, dtype=float)
        if self.axis is None:
            return super().frame(normal)
        t1 = unit(np.cross(self.axis, normal))
        return np.stack([t1, np.cross(normal, t1)], axis=1)

    def curvatures(self, x: np.ndarray) -> np.ndarray:
        """2D ``side / R``; 3D ``(side / R, 0)`` (across the axis, along it)."""
        x = np.asarray(x, dtype=float)
        out = np.zeros((len(x), x.shape[1] - 1))
        out[:, 0] = self.side / self.radius
        return out

    @property
    def fit_circle(self) -> tuple[float, float]:
        return self.radius, self.side

    def sample_points(self, spacing: float, box, near_fluid: np.ndarray, extent=None) -> SurfaceSamples:
        """Samples by arc length, ``round(2 pi R / h)`` equal arcs; 3D the axial range from the periodic
        box when the axis is a periodic coordinate axis, else from ``near_fluid`` (F, d) [m]."""
        c, radius, side = self.center, self.radius, self.side
        dim = len(c)
        theta, arc = cell_centres(0.0, 2.0 * np.pi * radius, spacing)
        theta = theta / radius
        if dim == 2:
            e_r = np.column_stack([np.cos(theta), np.sin(theta)])
            return SurfaceSamples(c + radius * e_r, side * e_r, np.full(len(theta), arc))
        axis = self.axis
        j = int(np.argmax(np.abs(axis)))
        if box.periodic[j] and abs(abs(axis[j]) - 1.0) < 1e-12:
            lo, hi = sorted(((box.lower[j] - c[j]) * axis[j], (box.lower[j] + box.length[j] - c[j]) * axis[j]))
        else:
            lo, hi = fluid_range((near_fluid - c) @ axis, spacing)
        z, height = cell_centres(lo, hi, spacing)
        e1, e2 = perpendicular_basis(axis)
        tt, zz = np.meshgrid(theta, z, indexing="ij")
        e_r = np.cos(tt.ravel())[:, None] * e1 + np.sin(tt.ravel())[:, None] * e2
        pts = c + radius * e_r + zz.ravel()[:, None] * axis
        return SurfaceSamples(pts, side * e_r, np.full(len(pts), arc * height))

    def surface_elements(self, point: np.ndarray, element: np.ndarray) -> np.ndarray:
        """2D: chords between foot points -> arcs of the circle; 3D unchanged."""
        if self.axis is not None:
            return element
        two_r = 2.0 * self.radius
        return two_r * np.arcsin(np.clip(element / two_r, 0.0, 1.0))
