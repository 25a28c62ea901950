"""Neighbour pairs for the solver: one cKDTree query per build, periodic axes by ``boxsize``.

Positions are (N, d) arrays in metres. A periodic axis k has a box ``[lo_k, lo_k + L_k)``;
non-periodic axes get ``L_k = inf``. The pair list is a Verlet list: it is built with a cut-off
``r_cut = r_e + skin`` and stays valid while no particle has moved more than ``skin/2`` since
the build, so one tree query serves several operator evaluations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree


#: sliding-midpoint trees without node shrinking: the same pairs, a 20-30 % faster build and query
#: on particle lattices (measured at 2e3 to 1e5 points)
TREE_OPTIONS = {"balanced_tree": False, "compact_nodes": False}


@dataclass(frozen=True)
class Box:
    """Periodicity of the domain: ``lo`` (d,) [m] and ``length`` (d,) [m], ``inf`` where not periodic."""

    lo: np.ndarray
    length: np.ndarray

    @classmethod
    def make(cls, dimension: int, periodic: dict[int, tuple[float, float]] | None = None) -> "Box":
        lo = np.zeros(dimension)
        length = np.full(dimension, np.inf)
        for axis, (a, b) in (periodic or {}).items():
            lo[axis], length[axis] = a, b - a
        return cls(lo, length)

    @property
    def periodic(self) -> np.ndarray:
        """(d,) bool, True on periodic axes."""
        return np.isfinite(self.length)

    def wrap(self, x: np.ndarray) -> np.ndarray:
        """Positions (N, d) folded into the periodic box (non-periodic axes untouched)."""
        x = np.array(x, dtype=float, copy=True)
        for k in np.flatnonzero(self.periodic):
            x[:, k] = self.lo[k] + np.mod(x[:, k] - self.lo[k], self.length[k])
        return x

    def minimum_image(self, dx: np.ndarray) -> np.ndarray:
        """Separation vectors (M, d) folded to the nearest periodic image, in place and returned."""
        for k in np.flatnonzero(self.periodic):
            dx[:, k] -= self.length[k] * np.round(dx[:, k] / self.length[k])
        return dx


def _box_coordinates(points: np.ndarray, box: Box, pad: float) -> tuple[np.ndarray, np.ndarray]:
    """``points`` (N, d) [m] moved into ``[0, size)`` per axis, and ``size`` (d,) [m]: a periodic
    axis its box, a non-periodic one wider than the data by ``pad`` [m], so that cKDTree's
    ``boxsize`` sees no false image within ``pad``."""
    shifted = np.empty_like(points)
    size = np.empty(points.shape[1])
    for k in range(points.shape[1]):
        if box.periodic[k]:
            shifted[:, k] = np.mod(points[:, k] - box.lo[k], box.length[k])
            size[k] = box.length[k]
        else:
            low = points[:, k].min()
            shifted[:, k] = points[:, k] - low
            size[k] = shifted[:, k].max() + pad + 1e-12
    # mod can return exactly L for tiny negative inputs; cKDTree wants [0, L)
    np.minimum(shifted, np.nextafter(size, 0.0), out=shifted)
    return shifted, size


def nearest(points: np.ndarray, queries: np.ndarray, box: Box) -> np.ndarray:
    """Index (M,) into ``points`` (N, d) [m] of the nearest point to each of ``queries`` (M, d) [m]
    (minimum image on periodic axes)."""
    if not box.periodic.any():
        return cKDTree(points, **TREE_OPTIONS).query(queries)[1]
    both = np.concatenate([np.asarray(points, dtype=float), np.asarray(queries, dtype=float)])
    # a non-periodic axis padded by the data's whole extent: no image is nearer than the point itself
    shifted, size = _box_coordinates(both, box, pad=2.0 * float(np.ptp(both, axis=0).max()))
    tree = cKDTree(shifted[:len(points)], boxsize=size, **TREE_OPTIONS)
    return tree.query(shifted[len(points):])[1]


def query_pairs(points: np.ndarray, r_cut: float, box: Box) -> np.ndarray:
    """All unordered pairs closer than ``r_cut`` [m], as an (M, 2) int array with i < j.

    Periodic axes use cKDTree's ``boxsize``; non-periodic axes are shifted into a box wider
    than the data by ``2 r_cut`` so that no false image pair can appear.
    """
    points = np.asarray(points, dtype=float)
    if not box.periodic.any():
        return cKDTree(points, **TREE_OPTIONS).query_pairs(r_cut, output_type="ndarray")
    shifted, size = _box_coordinates(points, box, pad=2.0 * r_cut)
    return cKDTree(shifted, boxsize=size, **TREE_OPTIONS).query_pairs(r_cut, output_type="ndarray")


