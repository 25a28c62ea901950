"""XML UnstructuredGrid files (``.vtu``): meshio first, VTK's XML reader where meshio fails.

meshio reads the common layouts fast (the benchmark's reference); it gives up (with
``sys.exit``) on files some MPS codes write with a default ``xmlns='VTK'`` namespace, and on
damaged files. Those go to ``vtkXMLUnstructuredGridReader``, whose failure is our InputError.
"""

from __future__ import annotations

from mpsshear.io import _scan
from mpsshear.io.raw import RawSnapshot, from_meshio, require_nonempty

NAME = "vtu"
EXTENSIONS = (".vtu",)


def sniff(path: str) -> bool:
    """True for a file that starts like an XML VTK UnstructuredGrid."""
    with open(path, "rb") as fh:
        head = fh.read(512)
    return head.lstrip().startswith(b"<") and b"UnstructuredGrid" in head


def array_names(path: str) -> list[str]:
    return _scan.xml_point_array_names(path)


def _meshio(path: str) -> RawSnapshot:
    # meshio's format reader itself: it raises ReadError where meshio.read would print and sys.exit
    from meshio import vtu as meshio_vtu

    return from_meshio(meshio_vtu.read(path), path, NAME)


def read(path: str) -> RawSnapshot:
    """Read one ``.vtu`` file: points, point arrays and FieldData."""
    require_nonempty(path)
    try:
        return _meshio(path)
    except (SystemExit, Exception):  # meshio calls sys.exit on some damaged files
        pass
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader

    from mpsshear.io._vtk import read_with

    return read_with(vtkXMLUnstructuredGridReader(), path, NAME, "a VTU file")
