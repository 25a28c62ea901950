"""XML PolyData files (``.vtp``, e.g. SPHinXsys): VTK's XML reader (meshio reads no ``.vtp``)."""

from __future__ import annotations

from pathlib import Path

from mpsshear.errors import InputError
from mpsshear.io import _scan
from mpsshear.io.raw import RawSnapshot

NAME = "vtp"
EXTENSIONS = (".vtp",)


def sniff(path: str) -> bool:
    """True for a file that starts like an XML VTK PolyData."""
    with open(path, "rb") as fh:
        head = fh.read(512)
    return head.lstrip().startswith(b"<") and b"PolyData" in head


def array_names(path: str) -> list[str]:
    return _scan.xml_point_array_names(path)


def read(path: str) -> RawSnapshot:
    """Read one ``.vtp`` file: points, point arrays and FieldData."""
    if Path(path).stat().st_size == 0:
        raise InputError(f"{path}: the file is empty; re-export the snapshot")
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

    from mpsshear.io._vtk import read_with

    return read_with(vtkXMLPolyDataReader(), path, NAME, "a VTP file")
