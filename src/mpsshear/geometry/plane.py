"""A declared plane wall: ``{"plane": {"point": [..], "normal": [..] (into the fluid), "extent": ..}}``."""

from __future__ import annotations

import numpy as np

from mpsshear.errors import CaseError, EstimatorError
from mpsshear.geometry.base import Surface, unit
from mpsshear.geometry.samples import SurfaceSamples, cell_centres, fluid_range

__all__ = ["Plane", "PLANE_ANGLE_DEGREES"]

#: [degrees] a declared plane whose facing wall particles lie along a plane this much tilted from it is refused
PLANE_ANGLE_DEGREES = 2.0


class Plane(Surface):
    """A plane through ``point`` (d,) [m] with unit ``normal`` (d,) into the fluid."""

    kind = "plane"
    flat = True
    may_rotate = False

    def __init__(self, point: np.ndarray, normal: np.ndarray):
        self.point = np.asarray(point, dtype=float)
        self.normal = unit(np.asarray(normal, dtype=float))

    @classmethod
    def parse(cls, spec: dict, dimension: int, wall_name: str = "?") -> "Plane":
        """From the case's ``surface.plane`` entry (coordinates beyond ``dimension`` dropped)."""
        point = np.zeros(dimension)
        given = np.asarray(spec["point"], dtype=float)[:dimension]
        point[: len(given)] = given
        normal = np.zeros(dimension)
        given = np.asarray(spec["normal"], dtype=float)[:dimension]
        normal[: len(given)] = given
        if not np.linalg.norm(normal) > 0:
            raise CaseError(f"case walls[{wall_name}].surface.plane.normal is zero: give the normal into the fluid")
        return cls(point, normal)

    @property
    def dimension(self) -> int:
        return len(self.point)

    def signed_distance(self, x: np.ndarray, *, normals: bool = True, box=None):
        x = np.asarray(x, dtype=float)
        n, p = self.normal, self.point
        dist = (x[:, 0] - p[0]) * n[0]
        for c in range(1, x.shape[1]):  # column by column: (N, d) row operations are slow
            dist += (x[:, c] - p[c]) * n[c]
        return dist, (np.broadcast_to(n, x.shape).copy() if normals else None)

    def sample_points(self, spacing: float, box, near_fluid: np.ndarray, extent=None) -> SurfaceSamples:
        """Samples on the plane: parametrised by the coordinate axes other than the one its normal is most
        aligned with; on each the range is the periodic box's, else ``extent`` (``[[lo, hi], ...]``: one
        interval per in-plane axis, or one per axis, the normal's ignored), else the bounding box (+- h/2) of
        ``near_fluid`` (F, d) [m]; a regular grid of cell centres close to ``spacing`` apart along the
        plane, each cell's exact area its weight."""
        n, p = self.normal, self.point
        dim = len(n)
        k = int(np.argmax(np.abs(n)))
        axes = [j for j in range(dim) if j != k]
        if extent is not None:
            extent = [list(map(float, e)) for e in extent]
            if len(extent) == dim:
                extent = [extent[j] for j in axes]
            if len(extent) != dim - 1:
                raise EstimatorError(f"a plane's extent has {len(extent)} intervals: give one per in-plane axis "
                                     f"({dim - 1}) or one per axis ({dim})")
        grids, widths = [], []
        for a, j in enumerate(axes):
            if box.periodic[j]:
                lo, hi = box.lower[j], box.lower[j] + box.length[j]
            elif extent is not None:
                lo, hi = extent[a]
            else:
                lo, hi = fluid_range(near_fluid[:, j], spacing)
            stretch = np.hypot(1.0, n[j] / n[k])  # length along the plane per unit of coordinate j
            centres, width = cell_centres(lo, hi, spacing / stretch)
            grids.append(centres)
            widths.append(width)
        mesh = np.meshgrid(*grids, indexing="ij")
        pts = np.empty((mesh[0].size, dim))
        height = np.full(mesh[0].size, p[k])
        for a, j in enumerate(axes):
            pts[:, j] = mesh[a].ravel()
            height -= n[j] / n[k] * (pts[:, j] - p[j])
        pts[:, k] = height
        element = np.full(len(pts), float(np.prod(widths)) / abs(n[k]))
        return SurfaceSamples(pts, np.broadcast_to(n, pts.shape).copy(), element)

    def check_particles(self, points: np.ndarray, where: str) -> None:
        """Refused when the facing wall particles ``points`` (N, d) lie along a plane tilted from this one
        by more than :data:`PLANE_ANGLE_DEGREES` (not judged below 2 d particles or where they do not lie
        along one plane: a short wall, clutter)."""
        dim = points.shape[1]
        if len(points) < 2 * dim:
            return
        pts = points - points.mean(axis=0)
        evals, evecs = np.linalg.eigh(pts.T @ pts / len(points))
        if not evals[0] < 0.01 * evals[1]:
            return
        cos = abs(float(evecs[:, 0] @ self.normal))
        angle = np.degrees(np.arccos(min(cos, 1.0)))
        if angle > PLANE_ANGLE_DEGREES:
            fitted = np.round(evecs[:, 0] * np.sign(evecs[:, 0] @ self.normal), 4).tolist()
            raise EstimatorError(f"{where}.plane.normal {np.round(self.normal, 4).tolist()} disagrees with "
                                 f"its wall particles, which lie along a plane of normal {fitted} ({angle:.3g} degrees "
                                 "apart): correct the declared normal")

    def shift_hint(self, shift: float) -> str:
        return f"move the plane's point to {np.round(self.point + shift * self.normal, 6).tolist()}"
