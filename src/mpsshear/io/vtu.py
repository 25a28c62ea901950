"""XML UnstructuredGrid files (``.vtu``): meshio first, VTK's XML reader where meshio fails.

meshio reads the common layouts fast (the benchmark's reference); it gives up (with
``sys.exit``) on files some MPS codes write with a default ``xmlns='VTK'`` namespace, and on
damaged files. Those go to ``vtkXMLUnstructuredGridReader``, whose failure is our InputError.
"""

from __future__ import annotations

from mpsshear.errors import InputError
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


def is_mesh(path: str) -> bool:
    """True for a well-formed XML VTK file whose points carry no arrays (a mesh, not particles)."""
    return _scan.xml_is_mesh(path)


def array_components(path: str) -> dict[str, int]:
    """``{point array name: components}`` from the XML headers (no array decoded)."""
    return _scan.xml_point_arrays(path)


def _meshio(path: str) -> RawSnapshot:
    # meshio's format reader itself: it raises ReadError where meshio.read would print and sys.exit
    from meshio import vtu as meshio_vtu

    return from_meshio(meshio_vtu.read(path), path, NAME)


def read(path: str) -> RawSnapshot:
    """Read one ``.vtu`` file: points, point arrays and FieldData."""
    require_nonempty(path)
    _scan.require_consistent_appended(path)
    _scan.require_consistent_inline(path)
    from meshio._exceptions import CorruptionError

    try:
        raw = _meshio(path)
        _scan.check_declared(raw)
        return raw
    except InputError:
        raise
    except CorruptionError as error:  # a definite size mismatch: VTK would read past it silently
        reason = str(error).strip().splitlines()[0] if str(error).strip() else "corrupt"
        raise InputError(f"{path}: the file is damaged ({reason}); re-export it") from None
    except (SystemExit, Exception):  # meshio calls sys.exit on some damaged files, or lacks a layout
        pass
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader

    from mpsshear.io._vtk import read_with

    raw = read_with(vtkXMLUnstructuredGridReader(), path, NAME, "a VTU file")
    _scan.check_declared(raw)
    return raw
