"""Run one VTK reader quietly and turn its output into a :class:`RawSnapshot`.

VTK reports trouble through its output window and logger instead of raising; here both are
redirected for the duration of one read, and any error message becomes an :class:`InputError`.
Only the VTK modules needed are imported (not the whole ``vtk`` package).
"""

from __future__ import annotations

from contextlib import contextmanager

import numpy as np

from mpsshear.errors import InputError
from mpsshear.io.raw import RawSnapshot


@contextmanager
def _captured_vtk_messages():
    """Collect VTK error/warning text in a list instead of printing it."""
    from vtkmodules.vtkCommonCore import vtkLogger, vtkOutputWindow, vtkStringOutputWindow

    window = vtkStringOutputWindow()
    previous = vtkOutputWindow.GetInstance()
    cutoff = vtkLogger.GetCurrentVerbosityCutoff()
    vtkOutputWindow.SetInstance(window)
    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)
    messages: list[str] = []
    try:
        yield messages
    finally:
        text = window.GetOutput() or ""
        messages.append(text.decode(errors="replace") if isinstance(text, bytes) else text)
        vtkOutputWindow.SetInstance(previous)
        vtkLogger.SetStderrVerbosity(cutoff)


def _first_error(text: str) -> str:
    """The first VTK error line, stripped of its source-file prefix."""
    for line in text.splitlines():
        line = line.strip()
        if line and not line.startswith(("ERROR:", "Warning:", "WARNING:")) and "):" in line:
            return line.split("):", 1)[1].strip()
    return text.strip().splitlines()[0] if text.strip() else "unreadable"


def _arrays(data) -> dict[str, np.ndarray]:
    from vtkmodules.util.numpy_support import vtk_to_numpy

    out = {}
    for i in range(data.GetNumberOfArrays()):
        array = data.GetAbstractArray(i)
        if array is None or not hasattr(array, "GetNumberOfComponents") or data.GetArray(i) is None:
            continue  # string arrays and the like: not particle data
        name = array.GetName() or f"array_{i}"
        values = vtk_to_numpy(data.GetArray(i))
        out[name] = values
    return out


def read_with(reader, path: str, fmt: str, what: str) -> RawSnapshot:
    """Run ``reader`` (a configured VTK reader) on ``path``; ``fmt`` names the format, ``what`` describes it."""
    from vtkmodules.util.numpy_support import vtk_to_numpy

    if fmt != "vtk-legacy":
        from mpsshear.io._scan import xml_ends_complete

        if not xml_ends_complete(path):
            raise InputError(f"{path}: the file does not end with </VTKFile>, so it was cut short; re-export it")
    reader.SetFileName(path)
    with _captured_vtk_messages() as messages:
        reader.Update()
    text = messages[0] if messages else ""
    output = reader.GetOutput()
    if "ERROR" in text or output is None:
        raise InputError(f"{path}: the file is damaged or not {what} ({_first_error(text)}); re-export it")
    if fmt != "vtk-legacy":
        from mpsshear.io._scan import bad_base64_array

        bad = bad_base64_array(path)
        if bad:
            raise InputError(f"{path}: the base64 data of {bad} holds bytes that are not base64, so the file is damaged; re-export it")
    if not hasattr(output, "GetPoints"):
        raise InputError(
            f"{path}: the file holds a {type(output).__name__}, not particles; export the particles as points"
        )
    pts = output.GetPoints()
    points = np.zeros((0, 3)) if pts is None else vtk_to_numpy(pts.GetData()).reshape(-1, 3)
    if fmt != "vtk-legacy":
        from mpsshear.io._scan import bad_ascii_count

        bad = bad_ascii_count(path, points.shape[0])
        if bad:
            raise InputError(f"{path}: array {bad}, so the file is damaged; re-export it")
    return RawSnapshot(
        path=path,
        format=fmt,
        points=points,
        arrays=_arrays(output.GetPointData()),
        field_data=_arrays(output.GetFieldData()),
    )
