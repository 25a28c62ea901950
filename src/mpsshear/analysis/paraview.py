"""The wall results for ParaView: ``shear.pvd`` and one ``shear/shear_NNNN.vtp`` per snapshot.

Each VTP holds the wall points of one snapshot (wall particles, or surface sample points whose
``particle`` is -1) as vertices, with the point arrays ``wall_shear_stress`` [Pa] (signed along the
tangent in 2D, the vector in 3D), ``wall_shear_stress_magnitude`` [Pa], ``shear_rate`` [s-1] (the
same shape as the stress), ``normal`` and ``tangent`` (3-vectors, z = 0 in 2D), ``status``,
``std_error`` [s-1], ``surface_element`` [m or m2], ``particle`` and ``body_id`` (the index into the
field array ``body_names``), and with a region ``in_region`` (1 inside, 0 outside); the field array
``time`` holds the snapshot time. 2D points get z = 0.
Values are the float64 values of ``shear.nc``, bit for bit. Every file is written atomically.
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
import xarray as xr

from mpsshear.analysis.combine import WALL_BODY
from mpsshear.region import region_mask, region_of

#: the result variables written per point, as they are
POINT_ARRAYS = ("wall_shear_stress", "shear_rate", "normal", "tangent", "status", "std_error", "surface_element",
                "particle")


def _xyz(values: np.ndarray) -> np.ndarray:
    """(n, 2) -> (n, 3) with z = 0; (n, 3) unchanged; scalars unchanged."""
    if values.ndim == 2 and values.shape[1] == 2:
        return np.column_stack([values, np.zeros(len(values))])
    return values


def snapshot_polydata(result: xr.Dataset, i: int, names: list[str]):
    """The pyvista PolyData of the wall points of time index ``i`` (padding rows left out); ``names``:
    the sorted body names."""
    import pyvista as pv

    snap = result.isel(time=i)
    body = snap[WALL_BODY].values.astype(str)
    real = (body != "") & (body != "nan")
    mesh = pv.PolyData(_xyz(snap["position"].values[real].astype(float)))
    for name in POINT_ARRAYS:
        if name in snap:
            mesh.point_data[name] = _xyz(snap[name].values[real])
    tau = snap["wall_shear_stress"].values[real]
    mesh.point_data["wall_shear_stress_magnitude"] = np.abs(tau) if tau.ndim == 1 else np.linalg.norm(tau, axis=-1)
    mesh.point_data["body_id"] = np.searchsorted(names, body[real]).astype(np.int32)  # ``names`` is sorted
    region = region_of(result.attrs)
    if region:
        mesh.point_data["in_region"] = region_mask(snap["position"].values[real], snap["axis"].values,
                                                   region).astype(np.uint8)
    mesh.field_data["body_names"] = np.array(names)
    mesh.field_data["time"] = np.array([float(snap["time"].values)])
    return mesh


def _write_vtp(path: Path, mesh) -> None:
    """Write ``mesh`` to ``path`` atomically. VTK makes the file's text in memory and Python writes it, so a
    full disk is an OSError of one line (VTK writing the file itself printed about 20 error lines, and with
    mpsshear.analysis imported aborted the process: free(): invalid pointer)."""
    from vtkmodules.vtkCommonCore import vtkOutputWindow, vtkStringOutputWindow
    from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter

    from mpsshear.report import atomic

    writer = vtkXMLPolyDataWriter()
    writer.SetInputData(mesh)
    writer.SetDataModeToBinary()  # base64 inline: the file is text
    writer.WriteToOutputStringOn()
    window, previous = vtkStringOutputWindow(), vtkOutputWindow.GetInstance()
    vtkOutputWindow.SetInstance(window)
    try:
        written = writer.Write()
    finally:
        vtkOutputWindow.SetInstance(previous)
    text = writer.GetOutputString()
    if not written or not text:
        said = (window.GetOutput() or "").strip().splitlines()
        raise OSError(f"VTK could not make {path} ({said[-1] if said else 'no reason given'})")
    atomic.write_text(path, text)


def write_paraview(run, result: xr.Dataset) -> list[str]:
    """Write ``shear.pvd`` and its VTPs into the run folder ``run``; the relative file names written."""
    from mpsshear.report import atomic

    body = result[WALL_BODY].values.astype(str)
    names = sorted(set(body.ravel().tolist()) - {"", "nan"})
    entries, files = [], []
    for i, t in enumerate(result["time"].values):
        name = f"shear/shear_{i:04d}.vtp"
        _write_vtp(run.path(name), snapshot_polydata(result, i, names))
        entries.append(f'    <DataSet timestep={quoteattr(repr(float(t)))} group="" part="0" file={quoteattr(name)}/>')
        files.append(name)
    pvd = "\n".join(['<?xml version="1.0"?>', '<VTKFile type="Collection" version="0.1">', "  <Collection>",
                     *entries, "  </Collection>", "</VTKFile>", ""])
    atomic.write_text(run.path("shear.pvd"), pvd)
    return ["shear.pvd", *files]

