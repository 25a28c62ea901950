"""The format-neutral result of reading one particle file, before any solver convention applies.

Every format reader (``vtu``, ``vtp``, ``legacy_vtk``) returns a :class:`RawSnapshot`; the solver
layer (:mod:`mpsshear.io.solvers`) turns it into the data model. Keeping this step free of
conventions is what lets one alias table serve several file formats.
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mpsshear.errors import InputError


def _native(value) -> np.ndarray:
    value = np.asarray(value)
    return value.astype(value.dtype.newbyteorder("=")) if not value.dtype.isnative else value


@dataclass
class RawSnapshot:
    """Arrays of one file exactly as stored.

    ``points``: (N, 3) float [file length unit, m for every solver supported];
    ``arrays``: per-point arrays by their name in the file, each (N,) or (N, k);
    ``field_data``: dataset-level arrays (``TimeValue``...), each a 1-D array;
    ``format``: the reader's name (``"vtu"``, ``"vtp"``, ``"vtk-legacy"``); ``path``: the file.
    """

    path: str
    format: str
    points: np.ndarray
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    field_data: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self):
        # one-component arrays come as (N, 1) from some readers: store them as (N,);
        # big-endian arrays (legacy VTK read by meshio) become native, as numpy code expects
        self.points = _native(self.points)
        if self.points.ndim != 2 or self.points.shape[1] != 3:
            raise InputError(f"{self.path}: the point coordinates have shape {self.points.shape}, not (N, 3); re-export the file")
        n = self.points.shape[0]
        for name, value in list(self.arrays.items()):
            value = _native(value)
            if value.ndim == 0 or value.shape[0] != n:
                count = value.shape[0] if value.ndim else 1
                raise InputError(
                    f"{self.path}: array {name!r} has {count} values for {n} points; the file is truncated "
                    "or inconsistent, re-export it"
                )
            self.arrays[name] = value[:, 0] if value.ndim == 2 and value.shape[1] == 1 else value

    @property
    def n_points(self) -> int:
        return int(self.points.shape[0])

    def describe_arrays(self) -> str:
        """``name(components)`` for every array, for error messages."""
        if not self.arrays:
            return "none"
        return ", ".join(
            f"{name}({1 if a.ndim == 1 else a.shape[1]})" for name, a in self.arrays.items()
        )


def require_readable(path) -> None:
    """Raise InputError naming the real reason when ``path`` is not a regular file that can be read
    (a folder, a FIFO/socket/device, no permission); opening a FIFO would block, so it is never opened."""
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise InputError(f"{path}: no such file; check the path") from None
    except OSError as error:
        raise InputError(f"{path}: cannot be opened ({error.strerror}); check the path and permissions") from None
    if stat.S_ISDIR(info.st_mode):
        raise InputError(f"{path}: is a folder, not a snapshot file; give a file, or open the folder as a series")
    if not stat.S_ISREG(info.st_mode):
        raise InputError(f"{path}: is not a regular file (a FIFO, socket or device); copy the snapshot into a file")
    try:
        with open(path, "rb"):
            pass
    except OSError as error:
        raise InputError(f"{path}: cannot be read ({error.strerror}); check the file's permissions") from None


def require_nonempty(path: str) -> None:
    """Raise InputError for a file that cannot be read or has zero bytes (every reader's first check)."""
    require_readable(path)
    if Path(path).stat().st_size == 0:
        raise InputError(f"{path}: the file is empty; re-export the snapshot")


def from_meshio(mesh, path: str, format: str) -> RawSnapshot:
    """A RawSnapshot from a ``meshio.Mesh`` (points, point data and field data as stored)."""
    return RawSnapshot(
        path=path,
        format=format,
        points=np.asarray(mesh.points),
        arrays={k: np.asarray(v) for k, v in mesh.point_data.items()},
        field_data={k: np.atleast_1d(np.asarray(v)) for k, v in mesh.field_data.items()},
    )
