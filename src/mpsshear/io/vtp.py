"""XML PolyData files (``.vtp``, e.g. SPHinXsys): VTK's XML reader (meshio reads no ``.vtp``)."""

from __future__ import annotations

from mpsshear.io import _scan
from mpsshear.io.raw import RawSnapshot, require_nonempty

NAME = "vtp"
EXTENSIONS = (".vtp",)


def sniff(path: str) -> bool:
    """True for a file that starts like an XML VTK PolyData."""
    with open(path, "rb") as fh:
        head = fh.read(512)
    return head.lstrip().startswith(b"<") and b"PolyData" in head


def array_names(path: str) -> list[str]:
    return _scan.xml_point_array_names(path)


def is_mesh(path: str) -> bool:
    """True for a well-formed XML VTK file whose points carry no arrays (a mesh, not particles)."""
    return _scan.xml_is_mesh(path)


def array_components(path: str) -> dict[str, int]:
    """``{point array name: components}`` from the XML headers (no array decoded)."""
    return _scan.xml_point_arrays(path)


def read(path: str) -> RawSnapshot:
    """Read one ``.vtp`` file: points, point arrays and FieldData."""
    require_nonempty(path)
    _scan.require_consistent_appended(path)
    _scan.require_consistent_inline(path)
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

    from mpsshear.io._vtk import read_with

    raw = read_with(vtkXMLPolyDataReader(), path, NAME, "a VTP file")
    _scan.check_declared(raw)
    return raw
