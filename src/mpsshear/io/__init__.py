"""Readers for particle snapshots: our reference solver's and other solvers' files.

Public API (ARCHITECTURE.md "Reading API")::

    list_snapshots(path, *, case=None, schema=None) -> list[SnapshotRef]   # cheap, no array read
    read_snapshot(ref) -> Dataset                                           # one time step
    iter_snapshots(path, *, case=None, schema=None)                         # lazily, one at a time
    open_series(path, *, case=None, schema=None) -> Dataset                 # all, padded
    open_snapshot(path) -> Dataset                                          # one file

Formats (one module each, registered explicitly in :mod:`mpsshear.io.registry`): ``vtu``,
``vtp``, ``legacy_vtk``, and ``pvd`` collections. Solver conventions are data
(``data_schemas/solvers/*.toml``) applied by :mod:`mpsshear.io.solvers`.
"""

from mpsshear.io.series import (
    SnapshotRef,
    iter_snapshots,
    list_snapshots,
    open_series,
    open_snapshot,
    read_snapshot,
)
from mpsshear.io.solvers import load_tables

__all__ = [
    "SnapshotRef",
    "iter_snapshots",
    "list_snapshots",
    "load_tables",
    "open_series",
    "open_snapshot",
    "read_snapshot",
]
