"""Sample points on a wall surface (walls given as geometry, without wall particles)."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from scipy.spatial import cKDTree

from mpsshear.errors import EstimatorError
from mpsshear.neighbors import Box, _frame, _tree_coordinates, take_rows

__all__ = ["SurfaceSamples", "reached", "fluid_range", "cell_centres"]


@dataclass
class SurfaceSamples:
    """Sample points on one wall: ``point`` (K, d) [m] on the surface, ``normal`` (K, d) unit into
    the fluid, ``element`` (K,) [m^2 in 3D, m in 2D] the area (length) each stands for."""

    point: np.ndarray
    normal: np.ndarray
    element: np.ndarray
    circle_center: np.ndarray | None = None  # (K, d) [m] osculating circle of a curved 2D mesh (NaN: flat)
    circle_radius: np.ndarray | None = None  # (K,) [m]
    circle_side: np.ndarray | None = None  # (K,) +1 fluid outside the circle, -1 inside
    # the curvature of a 3D mesh at its samples (geometry.mesh_curvature; None: flat or none fitted):
    circle_axis: np.ndarray | None = None  # (K, 3) axis of the osculating cylinder (NaN where none)
    sphere_center: np.ndarray | None = None  # (K, 3) [m] osculating sphere (NaN where none)
    sphere_radius: np.ndarray | None = None  # (K,) [m]
    sphere_side: np.ndarray | None = None  # (K,) +1 fluid outside the sphere, -1 inside
    tangents: np.ndarray | None = None  # (K, d-1, d) the samples' frames (a cylinder's: swirl, axial)
    principal: np.ndarray | None = None  # (K, d-1) [1/m] principal curvatures (positive convex toward the fluid)
    sag: np.ndarray | None = None  # (K,) [m] the facets' depth below the fitted surface (0: flat or none fitted)

    def __post_init__(self):
        k, dim = self.point.shape
        if self.circle_radius is None:
            self.circle_center = np.full((k, dim), np.nan)
            self.circle_radius = np.full(k, np.nan)
            self.circle_side = np.ones(k)

    def take(self, keep: np.ndarray) -> "SurfaceSamples":
        """The samples ``keep`` (indices or a mask), every per-sample array with them."""
        def one(a):
            return None if a is None else take_rows(a, keep) if a.ndim == 2 else a[keep]
        return SurfaceSamples(**{f.name: one(getattr(self, f.name)) for f in fields(self)})


def fluid_range(coord: np.ndarray, spacing: float) -> tuple[float, float]:
    """[lo, hi] [m] of fluid coordinates, each particle standing for +- h/2."""
    if not len(coord):
        raise EstimatorError("no fluid near a geometry wall: its extent cannot be found from the fluid; give the "
                             "plane an 'extent' in the case")
    return float(coord.min()) - 0.5 * spacing, float(coord.max()) + 0.5 * spacing


def cell_centres(lo: float, hi: float, step: float) -> tuple[np.ndarray, float]:
    """Centres of ``max(1, round((hi - lo) / step))`` equal cells of [lo, hi] and their width."""
    n = max(1, int(round((hi - lo) / step)))
    width = (hi - lo) / n
    return lo + (np.arange(n) + 0.5) * width, width


def reached(samples: np.ndarray, fluid: np.ndarray, radius: float, box: Box) -> np.ndarray:
    """(K,) bool: whether some ``fluid`` point (F, d) lies within ``radius`` [m] of each sample (K, d)
    (exact: the nearest fluid point by a k-d tree, minimum image on periodic axes)."""
    if not len(fluid) or not len(samples):
        return np.zeros(len(samples), bool)
    origin, span = _frame(fluid, samples)
    fc, size = _tree_coordinates(fluid, box, origin, span)
    sc, _ = _tree_coordinates(samples, box, origin, span)
    dist, _ = cKDTree(fc, boxsize=size).query(sc, k=1, distance_upper_bound=radius)
    return np.isfinite(dist)
