"""Periodic boxes and the array helpers of the neighbour search.

External data holds no ghost copies, so periodicity lives here: coordinates on periodic axes are
wrapped into ``[0, L)`` for cKDTree's ``boxsize``, non-periodic axes get a box far larger than the
data (:func:`_tree_coordinates`), and every displacement is the minimum image (:func:`minimum_image`).
Arrays are (N, d) [m] and read column by column (see :func:`finite_rows`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def finite_rows(a: np.ndarray) -> np.ndarray:
    """(N,) bool: rows of an (N, d) array with every entry finite (column by column: reductions
    along the short axis of a C-ordered (N, d) array are several times slower)."""
    a = np.asarray(a)
    out = np.isfinite(a[:, 0])
    for k in range(1, a.shape[1]):
        out &= np.isfinite(a[:, k])
    return out


def column_min(a: np.ndarray) -> np.ndarray:
    """(d,) minimum of each column of an (N, d) array (see :func:`finite_rows`)."""
    return np.array([a[:, k].min() for k in range(a.shape[1])])


def column_max(a: np.ndarray) -> np.ndarray:
    """(d,) maximum of each column of an (N, d) array."""
    return np.array([a[:, k].max() for k in range(a.shape[1])])


def take_rows(a: np.ndarray, index: np.ndarray) -> np.ndarray:
    """Rows ``a[index]`` (n, d) of an (N, d) array (``index`` int, or a bool mask of length N), in
    the memory order of ``a``: ``np.take`` along axis 0 for C order, column by column (into a
    Fortran-ordered result) where the columns are contiguous (Fortran order, or columns of a wider
    buffer); fancy row indexing ``a[index]`` of short rows is an order of magnitude slower."""
    a = np.asarray(a)
    index = np.asarray(index)
    if index.dtype == bool:
        index = np.flatnonzero(index)
    if a.ndim != 2 or a.strides[0] != a.itemsize or a.flags.c_contiguous:
        return np.take(a, index, axis=0)
    out = np.empty((a.shape[1], len(index)), dtype=a.dtype)
    for c in range(a.shape[1]):  # a loop over axes
        out[c] = a[:, c][index]
    return out.T


@dataclass(frozen=True)
class Box:
    """A periodic box: ``lower`` (d,) [m] and ``length`` (d,) [m], ``length`` = inf on open axes."""

    lower: np.ndarray
    length: np.ndarray

    @property
    def periodic(self) -> np.ndarray:
        return np.isfinite(self.length)


def make_box(periodic: dict | None, dimension: int) -> Box:
    """A :class:`Box` from a case's ``periodic`` entry, e.g. ``{"x": [0.0, 0.5]}``."""
    lower = np.zeros(dimension)
    length = np.full(dimension, np.inf)
    for name, bounds in (periodic or {}).items():
        k = "xyz".index(name)
        if k < dimension:
            lower[k], length[k] = float(bounds[0]), float(bounds[1]) - float(bounds[0])
    return Box(lower, length)


def minimum_image(disp: np.ndarray, box: Box | None) -> np.ndarray:
    """Displacements (..., d) [m] wrapped to the nearest periodic image."""
    if box is None or not box.periodic.any():
        return disp
    per = box.periodic
    out = np.array(disp, dtype=float, copy=True)
    length = box.length[per]
    out[..., per] -= length * np.round(out[..., per] / length)
    return out


def _tree_coordinates(points: np.ndarray, box: Box | None, origin: np.ndarray, span: np.ndarray):
    """Coordinates in [0, boxsize) and the boxsize for cKDTree (None without periodic axes)."""
    if box is None or not box.periodic.any():
        return points, None
    per = box.periodic
    size = np.where(per, box.length, 3.0 * span + 1.0)
    points = np.asarray(points, dtype=float)
    shifted = np.empty(points.shape)
    scratch = np.empty(len(points))
    for k in range(points.shape[1]):  # a loop over axes: column by column, no (N, d) temporaries
        col = shifted[:, k]
        if per[k]:
            np.subtract(points[:, k], box.lower[k], out=scratch)
            np.mod(scratch, box.length[k], out=scratch)
        else:
            np.subtract(points[:, k], origin[k], out=scratch)
            scratch += span[k]
        col[:] = scratch
        # mod can return L itself by rounding; cKDTree requires [0, L)
        over = col >= size[k]
        if over.any():
            col[over] = 0.0
    return shifted, size


def _frame(points: np.ndarray, queries: np.ndarray):
    if not len(points) and not len(queries):
        return np.zeros(points.shape[1]), np.ones(points.shape[1]) + 1e-9
    parts = [a for a in (points, queries) if len(a)]
    origin = np.min([column_min(a) for a in parts], axis=0)
    span = np.max([column_max(a) for a in parts], axis=0) - origin
    return origin, span + 1e-9
