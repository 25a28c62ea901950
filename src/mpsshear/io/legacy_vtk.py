"""Legacy VTK files (``.vtk``): UNSTRUCTURED_GRID through meshio, POLYDATA through VTK.

Covers ASCII and big-endian BINARY, arrays as SCALARS, VECTORS or FIELD (DualSPHysics PartVTK
and SPlisHSPlasH write these). meshio reads no POLYDATA; VTK's generic legacy reader is asked
to read *all* scalars, vectors and fields (by default it keeps only the first of each).
"""

from __future__ import annotations

from mpsshear.errors import InputError
from mpsshear.io import _legacy_layout, _scan
from mpsshear.io.raw import RawSnapshot, from_meshio, require_nonempty

NAME = "vtk-legacy"
EXTENSIONS = (".vtk",)


def sniff(path: str) -> bool:
    """True for a file whose first line is the legacy ``# vtk DataFile`` header."""
    with open(path, "rb") as fh:
        return fh.read(14) == b"# vtk DataFile"


def array_names(path: str) -> list[str]:
    return list(array_components(path)) or _scan.legacy_array_names(path)


def is_mesh(path: str) -> bool:
    """True for a well-formed legacy VTK file with POINTS and no point arrays (a mesh, not particles)."""
    if not sniff(path):
        return False
    layout = _legacy_layout.walk(path)
    return layout.complete and layout.n_points is not None and not layout.point_arrays


def array_components(path: str) -> dict[str, int]:
    """``{point array name: components}`` from the section headers (the walk of :mod:`._legacy_layout`)."""
    return _legacy_layout.walk(path).point_arrays


def _meshio(path: str) -> RawSnapshot:
    # meshio's format reader itself: it raises ReadError where meshio.read would print and sys.exit
    from meshio import vtk as meshio_vtk

    return from_meshio(meshio_vtk.read(path), path, NAME)


def _vtk(path: str) -> RawSnapshot:
    from vtkmodules.vtkIOLegacy import vtkGenericDataObjectReader

    from mpsshear.io._vtk import read_with

    reader = vtkGenericDataObjectReader()
    for switch in ("ReadAllScalarsOn", "ReadAllVectorsOn", "ReadAllNormalsOn", "ReadAllTensorsOn",
                   "ReadAllFieldsOn", "ReadAllColorScalarsOn", "ReadAllTCoordsOn"):
        getattr(reader, switch)()
    return read_with(reader, path, NAME, "a legacy VTK file")


def _require_declared(raw: RawSnapshot, declared) -> None:
    """Every point array the file declares must have been read (a cut file loses its last ones)."""
    for name in declared:
        if name not in raw.arrays:
            raise InputError(
                f"{raw.path}: array {name!r} is declared in the file but could not be read (the file is "
                "truncated or damaged there); re-export it"
            )


def read(path: str) -> RawSnapshot:
    """Read one legacy ``.vtk`` file: points, point arrays and dataset FIELD data."""
    require_nonempty(path)
    encoding, dataset = _scan.legacy_header(path)
    if not encoding:
        raise InputError(f"{path}: no '# vtk DataFile' header, so this is not a legacy VTK file; re-export it")
    if encoding not in ("ASCII", "BINARY"):
        raise InputError(f"{path}: line 3 must be ASCII or BINARY, found {encoding!r}; re-export the file")
    with open(path, "rb") as fh:
        head = fh.read(4096)
    layout = _legacy_layout.walk(path)  # VTK reads an array cut by the end of the file as garbage
    declared = list(layout.point_arrays)
    if layout.n_points is None and layout.complete:
        raise InputError(f"{path}: the file has no POINTS section (cut short, or not a particle file); re-export it")
    dataset_field = 0 <= head.find(b"\nFIELD") < head.find(b"\nPOINTS")  # meshio drops dataset FIELD data
    if dataset == "UNSTRUCTURED_GRID" and not dataset_field:
        try:
            raw = _meshio(path)
        except (SystemExit, Exception):
            raw = _vtk(path)
    else:
        raw = _vtk(path)
    _require_declared(raw, declared)
    return raw
