"""Acceptance: other solvers' files, written here by an independent writer, read and analysed as a researcher would.

The judges' scenario (a steady plane-Poiseuille channel from an SPH code): the wall surface lies half a
spacing beyond the first of 3-4 boundary rows (all of one kind, no ghost copies stored), water
(mu = 1e-3 Pa s, rho = 1000 kg m-3) under a tiny body force so that tau_w = rho a h = 1e-6 Pa, an
effective no-slip position shifted by delta (a fraction of a spacing) from the declared surface, and
small noise. The steady profile u = a/(2 nu) (y - delta)(H - delta - y) has du/dy = a (H - 2 y)/(2 nu)
whatever delta is, so the wall shear at the declared surface y = 0 is exactly rho a h: the 1 % bound
tests that the estimator neither pins u = 0 at the surface nor at the first wall row.

Files are written byte by byte here (legacy VTK: ``struct``/numpy big-endian; XML VTK through ``vtk``),
never with ``mpsshear.io.testing``, following each solver's writer:
- DualSPHysics PartVTK (JVtkLib): ``PartFluid_0000.vtk`` / ``PartBound_0000.vtk``, legacy VTK 3.0 BINARY
  (big-endian) POLYDATA with VERTICES, SCALARS Idp (unsigned_int), Rhop, Press, Type, Mk and VECTORS Vel;
  a 2D run lies in the x-z plane (y = 0); no time stored in the file.
- PySPH ``pysph dump_vtk``: ``<case>_<array>_<n>.vtu``, one file per particle array, scalars named by
  property (x y z u v w p rho m h tag gid pid) and the vector V.
- SPlisHSPlasH ParticleExporter_VTK: ``ParticleData_<fluid>_<frame>.vtk``, legacy VTK 4.1 BINARY
  UNSTRUCTURED_GRID, ``SCALARS id unsigned_int 1`` with ``LOOKUP_TABLE id_table``, a FIELD block.
- SPHinXsys BodyStatesRecordingToVtp: ``SPHBody_<Body>_<10-digit n>.vtp`` with SortedParticle_ID, Velocity,
  Density, Pressure, VolumetricMeasure, FieldData TimeValue.
- MPS-Basic ParticlesExporter: ``output_<n>.vtu`` ASCII, ``Particle Type`` (1 fluid, 2 wall, 3 dummy),
  FieldData Time (an MPS code: the wall surface at the first wall row's centres).
"""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import mpsshear
from mpsshear import io as mpsshear_io
from mpsshear.cli import main as cli_main

RHO, MU = 1000.0, 1.0e-3
NU = MU / RHO
H = 0.01           # channel height [m]
ROWS = 20          # fluid rows across the channel
DX = H / ROWS      # spacing [m]
TAU = 1.0e-6       # target wall shear stress [Pa]
ACCEL = TAU / (RHO * H / 2)  # body force [m s-2]: tau_w = rho a h
STEADY_TIME = 1.0e4  # [s]: H^2/(pi^2 nu) = 10 s, so the start-up series is nil here
TOL = 0.01         # the judges' bound on the per-wall mean


# ----------------------------------------------------------------------------------------------
# independent writers


_VTK_NAMES = {">f4": "float", ">f8": "double", ">u4": "unsigned_int", ">i4": "int", "u1": "unsigned_char"}


def _be(values, dtype: str) -> bytes:
    return np.ascontiguousarray(np.asarray(values).astype(np.dtype(dtype))).tobytes()


def write_legacy_polydata(path: Path, points, scalars=(), vectors=(), title="DualSPHysics output", *,
                          vertices=True, ascii=False) -> None:
    """Legacy VTK 3.0 POLYDATA, BINARY (big-endian) or ASCII: points (N, 3), VERTICES (optional), SCALARS
    then VECTORS given as (name, values, dtype)."""
    n = len(points)

    def block(values, dtype):
        if not ascii:
            return _be(values, dtype) + b"\n"
        rows = np.asarray(values).astype(np.dtype(dtype).newbyteorder("=")).reshape(n, -1)
        return ("\n".join(" ".join(f"{v:.9g}" for v in row) for row in rows) + "\n").encode()

    out = bytearray(f"# vtk DataFile Version 3.0\n{title}\n{'ASCII' if ascii else 'BINARY'}\nDATASET POLYDATA\n".encode())
    out += f"POINTS {n} float\n".encode() + block(points, ">f4")
    if vertices:
        out += f"VERTICES {n} {2 * n}\n".encode() + block(np.column_stack([np.ones(n), np.arange(n)]), ">i4")
    out += f"POINT_DATA {n}\n".encode()
    for name, values, dtype in scalars:
        out += f"SCALARS {name} {_VTK_NAMES[dtype]}\nLOOKUP_TABLE default\n".encode() + block(values, dtype)
    for name, values, dtype in vectors:
        out += f"VECTORS {name} {_VTK_NAMES[dtype]}\n".encode() + block(values, dtype)
    path.write_bytes(bytes(out))


def write_legacy_ugrid_fields(path: Path, points, ids, fields: dict) -> None:
    """Legacy VTK 4.1 BINARY UNSTRUCTURED_GRID of vertices, ``id`` with ``id_table``, a FIELD block."""
    n = len(points)
    out = bytearray(b"# vtk DataFile Version 4.1\nSPlisHSPlasH particle data\nBINARY\nDATASET UNSTRUCTURED_GRID\n")
    out += f"POINTS {n} float\n".encode() + _be(points, ">f4") + b"\n"
    out += f"CELLS {n} {2 * n}\n".encode() + _be(np.column_stack([np.ones(n), np.arange(n)]), ">i4") + b"\n"
    out += f"CELL_TYPES {n}\n".encode() + _be(np.ones(n), ">i4") + b"\n"
    out += f"POINT_DATA {n}\n".encode()
    out += b"SCALARS id unsigned_int 1\nLOOKUP_TABLE id_table\n" + _be(ids, ">u4") + b"\n"
    out += f"FIELD FieldData {len(fields)}\n".encode()
    for name, values in fields.items():
        values = np.asarray(values, float).reshape(n, -1)
        out += f"{name} {values.shape[1]} {n} float\n".encode() + _be(values, ">f4") + b"\n"
    path.write_bytes(bytes(out))


def write_xml(path: Path, points, arrays: dict, field: dict | None = None, ascii: bool = False) -> None:
    """VTU or VTP (by suffix) of vertex cells through vtk's own XML writers."""
    import vtk
    from vtk.util import numpy_support as ns

    n = len(points)
    pts = vtk.vtkPoints()
    pts.SetData(ns.numpy_to_vtk(np.ascontiguousarray(points, dtype=np.float64), deep=True))
    cells = vtk.vtkCellArray()
    cells.ImportLegacyFormat(ns.numpy_to_vtkIdTypeArray(
        np.column_stack([np.ones(n, np.int64), np.arange(n, dtype=np.int64)]).ravel(), deep=True))
    if path.suffix == ".vtu":
        data, writer = vtk.vtkUnstructuredGrid(), vtk.vtkXMLUnstructuredGridWriter()
        data.SetPoints(pts)
        data.SetCells(vtk.VTK_VERTEX, cells)
    else:
        data, writer = vtk.vtkPolyData(), vtk.vtkXMLPolyDataWriter()
        data.SetPoints(pts)
        data.SetVerts(cells)
    for name, values in arrays.items():
        arr = ns.numpy_to_vtk(np.ascontiguousarray(values), deep=True)
        arr.SetName(name)
        data.GetPointData().AddArray(arr)
    for name, values in (field or {}).items():
        arr = ns.numpy_to_vtk(np.atleast_1d(np.asarray(values, float)), deep=True)
        arr.SetName(name)
        data.GetFieldData().AddArray(arr)
    writer.SetFileName(str(path))
    writer.SetInputData(data)
    if ascii:
        writer.SetDataModeToAscii()
    assert writer.Write() == 1


# ----------------------------------------------------------------------------------------------
# the channel, as an SPH (or MPS) code leaves it


def channel(*, nx=30, wall_rows=4, delta=0.0, noise=0.001, noise_kind="additive", jitter=0.0,
            ghost="zero", seed=0, mps=False) -> dict:
    """Steady Poiseuille channel between surfaces y = 0 and y = H.

    SPH layout: fluid rows at (k + 1/2) dx, wall rows at -(k + 1/2) dx and H + (k + 1/2) dx. MPS
    layout (``mps``): wall rows at -k dx and H + k dx (surface at the first row's centres), fluid at k dx.
    ``delta`` [m] shifts the no-slip position into the fluid; ``noise`` is a fraction of the centre-line
    speed (additive) or of the local speed (multiplicative); ``jitter`` a fraction of dx; ``ghost``
    "zero" stores zero wall velocity, "extrapolated" the profile continued into the wall.
    Positions (N, 2) [m], velocities (N, 2) [m s-1]; L [m] the strip length.
    """
    rng = np.random.default_rng(seed)
    xs = (np.arange(nx) + 0.5) * DX
    y_fluid = (np.arange(ROWS) + 0.5) * DX if not mps else np.arange(1, ROWS) * DX
    fpos = np.column_stack([np.repeat(xs, len(y_fluid)), np.tile(y_fluid, nx)])
    if jitter:
        fpos = fpos + rng.uniform(-jitter, jitter, fpos.shape) * DX
        fpos[:, 0] %= nx * DX
    rows = (np.arange(wall_rows) + (0.0 if mps else 0.5)) * DX
    y_wall = np.concatenate([-rows, H + rows])
    wpos = np.column_stack([np.repeat(xs, len(y_wall)), np.tile(y_wall, nx)])

    def profile(y):
        return ACCEL / (2 * NU) * (y - delta) * (H - delta - y)

    umax = profile(H / 2)
    fvel = np.zeros_like(fpos)
    fvel[:, 0] = profile(fpos[:, 1])
    if noise_kind == "additive":
        fvel += noise * umax * rng.standard_normal(fvel.shape)
    else:
        fvel[:, 0] *= 1 + noise * rng.standard_normal(len(fvel))
        fvel[:, 1] = noise * np.abs(fvel[:, 0]) * rng.standard_normal(len(fvel))
    wvel = np.zeros_like(wpos)
    if ghost == "extrapolated":
        wvel[:, 0] = profile(wpos[:, 1])
    return {"fpos": fpos, "fvel": fvel, "wpos": wpos, "wvel": wvel, "L": nx * DX, "nx": nx, "rows": wall_rows}


def _xyz(a2, plane="xy"):
    zero = np.zeros(len(a2))
    return np.column_stack([a2[:, 0], zero, a2[:, 1]] if plane == "xz" else [a2[:, 0], a2[:, 1], zero])


def dualsphysics(folder: Path, c: dict, n: int = 0, *, with_type=True, density="Rhop", type_dtype="u1",
                 **style) -> None:
    """PartFluid/PartBound pair; ``density`` "Rhop" (v5.0) or "Rho" (v5.2 on); ``style`` to the writer."""
    folder.mkdir(parents=True, exist_ok=True)
    for name, pos, vel, code in (("PartFluid", c["fpos"], c["fvel"], 3), ("PartBound", c["wpos"], c["wvel"], 0)):
        m = len(pos)
        scalars = [("Idp", np.arange(m) + (len(c["wpos"]) if code == 3 else 0), ">u4"),
                   (density, np.full(m, RHO), ">f4"), ("Press", np.zeros(m), ">f4")]
        if with_type:
            scalars += [("Type", np.full(m, code), type_dtype), ("Mk", np.full(m, 1 if code == 3 else 0), "u1")]
        write_legacy_polydata(folder / f"{name}_{n:04d}.vtk", _xyz(pos, "xz"), scalars,
                              [("Vel", _xyz(vel, "xz"), ">f4")], **style)


def pysph(folder: Path, c: dict, n: int = 0, *, case="poiseuille", vector=True) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for array, pos, vel in (("fluid", c["fpos"], c["fvel"]), ("channel", c["wpos"], c["wvel"])):
        m = len(pos)
        props = {"x": pos[:, 0], "y": pos[:, 1], "z": np.zeros(m), "u": vel[:, 0], "v": vel[:, 1], "w": np.zeros(m),
                 "p": np.zeros(m), "rho": np.full(m, RHO), "m": np.full(m, RHO * DX * DX), "h": np.full(m, 1.2 * DX),
                 "tag": np.zeros(m, np.int32), "gid": np.arange(m, dtype=np.uint32), "pid": np.zeros(m, np.int32),
                 **({"V": _xyz(vel)} if vector else {})}
        write_xml(folder / f"{case}_{array}_{n}.vtu", _xyz(pos), props)


def splishsplash(folder: Path, c: dict, frame: int = 1) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for model, pos, vel in (("Fluid", c["fpos"], c["fvel"]), ("Boundary", c["wpos"], c["wvel"])):
        m = len(pos)
        write_legacy_ugrid_fields(folder / f"ParticleData_{model}_{frame}.vtk", _xyz(pos), np.arange(m),
                                  {"velocity": _xyz(vel), "density": np.full(m, RHO), "pressure": np.zeros(m)})


def sphinxsys(folder: Path, c: dict, n: int = 0, *, time=None) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for body, pos, vel in (("WaterBody", c["fpos"], c["fvel"]), ("WallBoundary", c["wpos"], c["wvel"])):
        m = len(pos)
        write_xml(folder / f"SPHBody_{body}_{n:010d}.vtp", _xyz(pos),
                  {"SortedParticle_ID": np.arange(m, dtype=np.int32), "OriginalID": np.arange(m, dtype=np.int32),
                   "Velocity": _xyz(vel), "Density": np.full(m, RHO), "Pressure": np.zeros(m),
                   "VolumetricMeasure": np.full(m, DX * DX)},
                  field=None if time is None else {"TimeValue": time})


def mps_basic(folder: Path, c: dict, n: int = 0, *, time=STEADY_TIME) -> None:
    """MPS layout expected (``channel(mps=True)``): the rows at y = 0 and y = H are walls, the rest dummies."""
    folder.mkdir(parents=True, exist_ok=True)
    pos, vel = np.vstack([c["fpos"], c["wpos"]]), np.vstack([c["fvel"], c["wvel"]])
    wy = c["wpos"][:, 1]
    first = np.isclose(wy, 0.0, atol=1e-3 * DX) | np.isclose(wy, H, atol=1e-3 * DX)
    ptype = np.concatenate([np.ones(len(c["fpos"])), np.where(first, 2, 3)]).astype(np.int32)
    zeros = np.zeros(len(pos))
    write_xml(folder / f"output_{n}.vtu", _xyz(pos),
              {"Particle Type": ptype, "Velocity": _xyz(vel), "Pressure": zeros, "Number Density": zeros},
              field={"Time": time}, ascii=True)


WRITERS = {"dualsphysics": dualsphysics, "pysph": pysph, "splishsplash": splishsplash, "sphinxsys": sphinxsys}
#: solvers whose first boundary row lies on the wall surface (Akinci boundary particles); the
#: others' surface is half a spacing beyond their first boundary row
ON_SURFACE = {"splishsplash"}


def case_dict(c: dict, *, periodic=True, walls=True, spacing=True, reference=True) -> dict:
    """The case.json a researcher writes by hand for this channel."""
    case = {"schema": "mpsshear-case/1", "dimension": 2, "fluid": {"density": RHO, "viscosity": MU}}
    if spacing:
        case["spacing"] = DX
    if periodic:
        case["periodic"] = {"x": [0.0, c["L"]]}
    if walls:
        case["walls"] = [{"name": "bottom", "surface": {"plane": {"point": [0.0, 0.0], "normal": [0.0, 1.0]}}},
                         {"name": "top", "surface": {"plane": {"point": [0.0, H], "normal": [0.0, -1.0]}}}]
    if reference:
        case["reference"] = {"flow": "poiseuille", "accel": ACCEL, "height": H}
    return case


def per_wall(result) -> dict:
    """Per wall: mean shear stress [Pa] over the last snapshot, count, mean surface y [m], statuses."""
    last = result.isel(time=-1)
    body = last["body"].values
    out = {}
    for name in np.unique(body[body != ""]):
        m = body == name
        out[str(name)] = {"tau": float(np.nanmean(last["wall_shear_stress"].values[m])), "n": int(m.sum()),
                          "y": float(np.mean(last["position"].values[m, 1])),
                          "status": np.unique(last["status"].values[m]).tolist(),
                          "particle": last["particle"].values[m]}
    return out


def by_side(walls: dict) -> tuple[dict, dict]:
    """(bottom, top) entries of per_wall, by surface position, whatever their names."""
    ordered = sorted(walls.values(), key=lambda w: w["y"])
    assert len(ordered) == 2, f"expected two walls, found {sorted(walls)}"
    return ordered[0], ordered[1]


def check_channel(result, c: dict, tol=TOL, ds=None, y0=0.0) -> None:
    """Both walls found, one estimate per wall column, on the surfaces, within ``tol`` of rho a h."""
    bottom, top = by_side(per_wall(result))
    assert bottom["n"] == top["n"] == c["nx"]  # one estimate per wall column: only the row facing the fluid
    np.testing.assert_allclose([bottom["y"], top["y"]], [y0, y0 + H], atol=1e-3 * DX)  # on the surfaces
    if ds is not None:  # and those estimates sit on the first boundary row, not a deeper one
        y = ds["position"].values[-1, :, 1]
        first = 0.0 if ds.attrs["wall_surface_offset_spacings"] == 0 else 0.5 * DX
        np.testing.assert_allclose(y[bottom["particle"]], y0 - first, atol=1e-3 * DX)
        np.testing.assert_allclose(y[top["particle"]], y0 + H + first, atol=1e-3 * DX)
    assert bottom["tau"] == pytest.approx(TAU, rel=tol)
    assert top["tau"] == pytest.approx(-TAU, rel=tol)  # signed along t = (n_y, -n_x) = (-1, 0)


# ----------------------------------------------------------------------------------------------
# reading: every layout gives the right kinds, axes, arrays and times


@pytest.mark.parametrize("solver", sorted(WRITERS))
def test_each_solver_layout_is_recognised_with_kinds_and_coordinates(solver, tmp_path):
    c = channel(noise=0.0, mps=solver in ON_SURFACE)
    WRITERS[solver](tmp_path, c)
    ds = mpsshear.open_series(str(tmp_path))
    assert ds.attrs["solver"] == solver
    assert ds.attrs["wall_surface_offset_spacings"] == (0.0 if solver in ON_SURFACE else 0.5)
    assert int(ds.attrs["dimension"]) == 2 and list(ds["axis"].values) == ["x", "y"]
    kind = ds["kind"].values[0]
    counts = np.bincount(kind, minlength=4)
    assert counts.tolist() == [len(c["fpos"]), len(c["wpos"]), 0, 0]
    # positions and velocities as written (float32 in the legacy files): fluid rows in order of the file
    pos, vel = ds["position"].values[0], ds["velocity"].values[0]
    order = np.lexsort((c["fpos"][:, 1], c["fpos"][:, 0]))
    got = np.lexsort((pos[kind == 0, 1], pos[kind == 0, 0]))
    np.testing.assert_allclose(pos[kind == 0][got], c["fpos"][order], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(vel[kind == 0][got], c["fvel"][order], rtol=1e-6, atol=1e-15)


def test_dualsphysics_xz_run_maps_file_z_to_y(tmp_path):
    dualsphysics(tmp_path, channel(noise=0.0))
    ds = mpsshear.open_series(str(tmp_path))
    assert ds.attrs["file_axes"] == "x z"
    y = ds["position"].values[0, :, 1]
    assert y.min() == pytest.approx(-3.5 * DX, rel=1e-5) and y.max() == pytest.approx(H + 3.5 * DX, rel=1e-5)
    for name in ("particle_id", "density", "pressure"):
        assert name in ds


def test_pysph_velocity_from_components_alone(tmp_path):
    """``dump_vtk`` run with no vector asked for: only the scalars u, v, w."""
    c = channel(noise=0.001, seed=4)
    pysph(tmp_path, c, vector=False)
    ds = mpsshear.open_series(str(tmp_path))
    kind = ds["kind"].values[0]
    np.testing.assert_allclose(np.sort(ds["velocity"].values[0][kind == 0, 0]), np.sort(c["fvel"][:, 0]), rtol=1e-12)
    assert "x" not in ds and "y" not in ds  # the position scalars are dropped
    check_channel(mpsshear.wall_shear(ds, case=case_dict(c, walls=False)), c, ds=ds)


@pytest.mark.parametrize("variant", [{"ascii": True}, {"vertices": False, "density": "Rho", "type_dtype": ">i4"}],
                         ids=["ascii", "no-vertices-Rho-int-Type"])
def test_dualsphysics_writer_variants(tmp_path, variant):
    c = channel(delta=0.1 * DX, noise=0.001, seed=6)
    dualsphysics(tmp_path, c, **variant)
    ds = mpsshear.open_series(str(tmp_path), case=case_dict(c))
    assert ds.attrs["solver"] == "dualsphysics" and "density" in ds
    assert np.bincount(ds["kind"].values[0], minlength=4).tolist() == [len(c["fpos"]), len(c["wpos"]), 0, 0]
    check_channel(mpsshear.wall_shear(ds), c, ds=ds)


@pytest.mark.parametrize("names", [("Fluid", "Bound", True), ("PartFluid", "PartFixed", False), ("PartAll", None, True)],
                         ids=["Fluid+Bound", "PartFluid+PartFixed-no-Type", "PartAll"])
def test_dualsphysics_savevtk_names(tmp_path, names):
    """``PartVTK -savevtk <prefix>`` names the files after whatever prefix the user chose; one file may hold all."""
    fluid, bound, with_type = names
    c = channel(noise=0.0)
    if bound is None:
        pos, vel = np.vstack([c["fpos"], c["wpos"]]), np.vstack([c["fvel"], c["wvel"]])
        code = np.concatenate([np.full(len(c["fpos"]), 3), np.zeros(len(c["wpos"]))])
        write_legacy_polydata(tmp_path / f"{fluid}_0000.vtk", _xyz(pos, "xz"), [("Type", code, "u1")],
                              [("Vel", _xyz(vel, "xz"), ">f4")])
    else:
        for name, pos, vel, code in ((fluid, c["fpos"], c["fvel"], 3), (bound, c["wpos"], c["wvel"], 0)):
            scalars = [("Rhop", np.full(len(pos), RHO), ">f4")] + ([("Type", np.full(len(pos), code), "u1")]
                                                                    if with_type else [])
            write_legacy_polydata(tmp_path / f"{name}_0000.vtk", _xyz(pos, "xz"), scalars,
                                  [("Vel", _xyz(vel, "xz"), ">f4")])
    ds = mpsshear.open_series(str(tmp_path))
    assert ds.attrs["solver"] == "dualsphysics" and ds.attrs["file_axes"] == "x z"
    assert np.bincount(ds["kind"].values[0], minlength=4).tolist() == [len(c["fpos"]), len(c["wpos"]), 0, 0]


def test_dualsphysics_geometry_files_beside_the_particles_are_ignored(tmp_path):
    c = channel(noise=0.0)
    for n in range(2):
        dualsphysics(tmp_path, c, n)
    _geometry_files(tmp_path)
    with pytest.warns(UserWarning, match="CfgInit_Domain.vtk"):
        ds = mpsshear.open_series(str(tmp_path))
    assert ds.sizes["time"] == 2 and ds.sizes["particle"] == len(c["fpos"]) + len(c["wpos"])


def _geometry_files(folder: Path) -> None:
    """What DualSPHysics/GenCase leave in a case's _out folder: a domain box, the case geometry, a CSV."""
    box = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1]], float) * H
    body = (b"BINARY\nDATASET POLYDATA\nPOINTS 4 float\n" + _be(box, ">f4") + b"\nPOLYGONS 1 5\n"
            + _be([4, 0, 1, 2, 3], ">i4") + b"\n")
    (folder / "CfgInit_Domain.vtk").write_bytes(b"# vtk DataFile Version 3.0\nDomain\n" + body)
    (folder / "Poiseuille_Dp.vtk").write_bytes(b"# vtk DataFile Version 3.0\nGenCase\n" + body)
    (folder / "Run.csv").write_text("Part;TimeSim\n0;0\n")


def test_dualsphysics_without_type_array_takes_kinds_from_file_names(tmp_path):
    c = channel(noise=0.0)
    dualsphysics(tmp_path, c, with_type=False)
    ds = mpsshear.open_series(str(tmp_path))
    assert np.bincount(ds["kind"].values[0], minlength=4).tolist() == [len(c["fpos"]), len(c["wpos"]), 0, 0]


def test_series_times_from_files_and_from_numbers(tmp_path):
    c = channel(noise=0.0)
    for n, t in enumerate((0.5, 1.0, 1.5)):
        sphinxsys(tmp_path / "sphinx", c, n, time=t)
        dualsphysics(tmp_path / "dsph", c, n)
    sph = mpsshear.open_series(str(tmp_path / "sphinx"))
    np.testing.assert_allclose(sph["time"].values, [0.5, 1.0, 1.5])
    assert sph.attrs["time_source"] == "file"
    dsph = mpsshear.open_series(str(tmp_path / "dsph"))  # PartVTK stores no time: the file number stands in
    np.testing.assert_allclose(dsph["time"].values, [0.0, 1.0, 2.0])
    assert dsph.attrs["time_source"] == "file_number"


def test_pysph_iteration_numbers_sort_as_numbers(tmp_path):
    """PySPH numbers files by iteration without padding: 1000 must come after 200."""
    c = channel(noise=0.0)
    numbers = (0, 100, 200, 1000, 5000)
    for n in numbers:
        pysph(tmp_path, {**c, "fvel": c["fvel"] * (1 + n / 1000)}, n)
    ds = mpsshear.open_series(str(tmp_path))
    np.testing.assert_allclose(ds["time"].values, numbers)
    fluid = ds["kind"].values[0] == 0
    scale = ds["velocity"].values[:, fluid, 0].max(axis=1) / c["fvel"][:, 0].max()
    np.testing.assert_allclose(scale, [1 + n / 1000 for n in numbers], rtol=1e-12)


def _console() -> list[str]:
    """The ``mpsshear`` console script beside this interpreter (else the same entry point through -c)."""
    exe = Path(sys.executable).with_name("mpsshear")
    return [str(exe)] if exe.exists() else [sys.executable, "-c", "import sys; from mpsshear.cli import main; "
                                                                  "sys.exit(main())"]


def test_info_on_the_console(tmp_path):
    c = channel(noise=0.0)
    dualsphysics(tmp_path, c)
    run = subprocess.run([*_console(), "info", str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    text = run.stdout
    assert "dualsphysics" in text and "0.5 spacings" in text
    assert f"fluid {len(c['fpos'])}, wall {len(c['wpos'])}, dummy 0" in text
    assert "x z" in text


# ----------------------------------------------------------------------------------------------
# accuracy: the default estimator within 1 % on the judges' channel


@pytest.mark.parametrize("ghost", ["zero", "extrapolated"])
@pytest.mark.parametrize("delta", [0.0, 0.1, 0.25])
@pytest.mark.parametrize("layout", ["lattice", "jittered"])
def test_dualsphysics_channel_default_estimator_within_one_percent(tmp_path, ghost, delta, layout):
    c = channel(delta=delta * DX, ghost=ghost, jitter=0.1 if layout == "jittered" else 0.0, noise=0.001,
                seed=int(10 * delta) + (ghost == "zero"))
    dualsphysics(tmp_path, c)
    ds = mpsshear.open_series(str(tmp_path), case=case_dict(c))
    result = mpsshear.wall_shear(ds)
    check_channel(result, c, ds=ds)
    assert per_wall(result)["bottom"]["status"] == [0]
    totals = mpsshear.drag(result)
    force = totals["drag_force"].isel(time=-1)
    np.testing.assert_array_equal(totals["coverage"].values, 1.0)
    np.testing.assert_array_equal(totals["n_failed"].values, 0)
    for body in ("bottom", "top"):  # both walls are dragged downstream by tau_w L
        assert float(force.sel(body=body, axis="x")) == pytest.approx(TAU * c["L"], rel=TOL)
        assert abs(float(force.sel(body=body, axis="y"))) < 1e-3 * TAU * c["L"]


@pytest.mark.parametrize("rows", [3, 4])
def test_undeclared_walls_use_the_half_spacing_offset(tmp_path, rows):
    """No walls in the case: both found from the particles, surfaces half a spacing beyond the first row."""
    c = channel(delta=0.1 * DX, wall_rows=rows, noise=0.001, seed=rows)
    dualsphysics(tmp_path, c)
    ds = mpsshear.open_series(str(tmp_path), case=case_dict(c, walls=False))
    check_channel(mpsshear.wall_shear(ds), c, ds=ds)


def test_channel_away_from_the_origin(tmp_path):
    """A DualSPHysics domain rarely starts at 0: walls at z = 0.7 and 0.71, x from 1.3 (float32 in the file)."""
    x0, y0 = 1.3, 0.7
    c = channel(delta=0.1 * DX, noise=0.001, seed=8)
    c["fpos"], c["wpos"] = c["fpos"] + [x0, y0], c["wpos"] + [x0, y0]
    dualsphysics(tmp_path, c)
    case = case_dict(c)
    case["periodic"] = {"x": [x0, x0 + c["L"]]}
    for wall, y in zip(case["walls"], (y0, y0 + H)):
        wall["surface"]["plane"]["point"] = [x0, y]
    for declared in (case, {**case, "walls": []}):
        ds = mpsshear.open_series(str(tmp_path), case=declared)
        check_channel(mpsshear.wall_shear(ds), c, ds=ds, y0=y0)


def test_series_with_a_changing_particle_count(tmp_path):
    """DualSPHysics drops particles that leave the domain: the series is padded, the walls stay whole."""
    c = channel(delta=0.1 * DX, noise=0.001, seed=9)
    dualsphysics(tmp_path, c, 0)
    dualsphysics(tmp_path, {**c, "fpos": c["fpos"][5:], "fvel": c["fvel"][5:]}, 1)
    ds = mpsshear.open_series(str(tmp_path), case=case_dict(c))
    assert np.bincount(ds["kind"].values[1], minlength=4).tolist() == [len(c["fpos"]) - 5, len(c["wpos"]), 0, 5]
    result = mpsshear.wall_shear(ds)
    for it in range(2):
        check_channel(result.isel(time=[it]), c)


def test_multiplicative_one_percent_noise_on_a_jittered_strip(tmp_path):
    c = channel(delta=0.25 * DX, jitter=0.1, noise=0.01, noise_kind="multiplicative", ghost="extrapolated", seed=3)
    dualsphysics(tmp_path, c)
    check_channel(mpsshear.wall_shear(mpsshear.open_series(str(tmp_path), case=case_dict(c))), c)


@pytest.mark.parametrize("walls", [True, False])
def test_long_open_channel(tmp_path, walls):
    c = channel(nx=120, delta=0.1 * DX, noise=0.001, seed=7)
    dualsphysics(tmp_path, c)
    check_channel(mpsshear.wall_shear(mpsshear.open_series(str(tmp_path), case=case_dict(c, periodic=False,
                                                                                         walls=walls))), c)


@pytest.mark.parametrize("solver", sorted(WRITERS))
def test_every_sph_layout_within_one_percent_without_declared_walls(solver, tmp_path):
    c = channel(delta=0.25 * DX, ghost="extrapolated", noise=0.001, seed=11, mps=solver in ON_SURFACE)
    WRITERS[solver](tmp_path, c)
    ds = mpsshear.open_series(str(tmp_path), case=case_dict(c, walls=False, spacing=False))
    check_channel(mpsshear.wall_shear(ds), c, ds=ds)


def test_mps_basic_layout_surface_at_the_wall_row(tmp_path):
    c = channel(mps=True, noise=0.001, seed=5)
    mps_basic(tmp_path, c)
    ds = mpsshear.open_series(str(tmp_path), case=case_dict(c))
    assert ds.attrs["solver"] == "mps-basic" and ds.attrs["wall_surface_offset_spacings"] == 0.0
    assert np.bincount(ds["kind"].values[0], minlength=4).tolist() == [len(c["fpos"]), 2 * c["nx"],
                                                                       len(c["wpos"]) - 2 * c["nx"], 0]
    np.testing.assert_allclose(ds["time"].values, [STEADY_TIME])
    check_channel(mpsshear.wall_shear(ds), c, ds=ds)


# ----------------------------------------------------------------------------------------------
# known shortfalls (each an xfail that must start passing once fixed)


def test_flat_multirow_wall_without_declared_surface_is_status_ok(tmp_path):
    c = channel(noise=0.0)
    dualsphysics(tmp_path, c)
    result = mpsshear.wall_shear(mpsshear.open_series(str(tmp_path), case=case_dict(c, walls=False)))
    assert {s for w in per_wall(result).values() for s in w["status"]} == {0}


def test_open_channel_wall_ends_keep_their_normal(tmp_path):
    c = channel(nx=40, noise=0.0)
    dualsphysics(tmp_path, c)
    result = mpsshear.wall_shear(mpsshear.open_series(str(tmp_path), case=case_dict(c, periodic=False, walls=False)))
    last = result.isel(time=-1)
    assert np.abs(last["normal"].values[:, 0]).max() < np.sin(np.radians(2.0))
    np.testing.assert_allclose(np.abs(last["wall_shear_stress"].values), TAU, rtol=TOL)


# ----------------------------------------------------------------------------------------------
# the command line, as the --help says


def _flags(c: dict, *, walls=True, reference=True) -> list[str]:
    flags = ["--viscosity", repr(MU), "--density", repr(RHO), "--periodic", f"x=0:{c['L']!r}"]
    if walls:
        flags += ["--wall-plane", "bottom:point=0,0:normal=0,1", "--wall-plane", f"top:point=0,{H!r}:normal=0,-1"]
    if reference:
        flags += ["--reference", f"poiseuille:accel={ACCEL!r},height={H!r}"]
    return flags


def _analyze(path, out, *extra) -> tuple[int, str]:
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        code = cli_main(["analyze", str(path), "--out", str(out), "--no-figures", "--quiet", *extra])
    return code, err.getvalue()


def _tau_errors(out: Path) -> pd.DataFrame:
    table = pd.read_csv(out / "errors.csv")
    return table[table["quantity"] == "wall_shear_stress"]


def test_analyze_with_a_hand_written_case_json(tmp_path):
    c = channel(delta=0.1 * DX, noise=0.001, seed=21)
    for n in range(2):
        sphinxsys(tmp_path / "run", c, n, time=STEADY_TIME + n)
    (tmp_path / "run" / "case.json").write_text(json.dumps(case_dict(c)))
    code, err = _analyze(tmp_path / "run", tmp_path / "out")
    assert code == 0, err
    tau = _tau_errors(tmp_path / "out")
    assert sorted(tau["body"].unique()) == ["bottom", "top"]
    np.testing.assert_allclose(sorted(tau["time"].unique()), [STEADY_TIME, STEADY_TIME + 1])
    np.testing.assert_allclose(tau["analytic"].abs(), TAU, rtol=1e-6)
    assert (tau["relative_error"] < TOL).all()
    drag = pd.read_csv(tmp_path / "out" / "errors.csv").query("quantity == 'drag_force_x'")
    np.testing.assert_allclose(drag["analytic"], TAU * c["L"], rtol=1e-6)
    assert (drag["relative_error"] < TOL).all()
    summary = pd.read_csv(tmp_path / "out" / "summary.csv")
    assert (summary["n_wall"] == c["nx"]).all() and (summary["n_failed"] == 0).all()


def test_analyze_with_flags_only_on_files_that_carry_times(tmp_path):
    c = channel(delta=0.25 * DX, ghost="extrapolated", noise=0.001, seed=22)
    mps_basic(tmp_path / "run", channel(mps=True, noise=0.001, seed=22))
    code, err = _analyze(tmp_path / "run", tmp_path / "out", *_flags(c))
    assert code == 0, err
    tau = _tau_errors(tmp_path / "out")
    assert len(tau) == 2 and (tau["relative_error"] < TOL).all()


def test_analyze_flags_with_a_start_before_the_data_on_dualsphysics(tmp_path):
    """The workaround today for files without times: a reference start far in the past."""
    c = channel(delta=0.1 * DX, noise=0.001, seed=23)
    for n in range(2):
        dualsphysics(tmp_path / "run", c, n)
    flags = _flags(c)
    flags[-1] += ",start=-1e9"
    code, err = _analyze(tmp_path / "run", tmp_path / "out", *flags)
    assert code == 0, err
    tau = _tau_errors(tmp_path / "out")
    assert len(tau) == 4 and (tau["relative_error"] < TOL).all()


def test_analyze_steady_dualsphysics_output_with_the_flags_of_the_help(tmp_path):
    c = channel(delta=0.1 * DX, noise=0.001, seed=24)
    for n in range(3):
        dualsphysics(tmp_path / "run", c, n)
    code, err = _analyze(tmp_path / "run", tmp_path / "out", *_flags(c))
    assert code == 0, err
    tau = _tau_errors(tmp_path / "out")
    assert len(tau) == 6 and (tau["relative_error"] < TOL).all()


def test_analyze_reference_without_wall_flags_compares_the_walls_found(tmp_path):
    c = channel(delta=0.1 * DX, noise=0.001, seed=25)
    sphinxsys(tmp_path / "run", c, 0, time=STEADY_TIME)
    code, err = _analyze(tmp_path / "run", tmp_path / "out", *_flags(c, walls=False))
    assert code == 0, err
    tau = _tau_errors(tmp_path / "out")
    assert len(tau) == 2 and (tau["relative_error"] < TOL).all()


def test_analyze_without_viscosity_is_one_line(tmp_path):
    dualsphysics(tmp_path / "run", channel(noise=0.0))
    code, err = _analyze(tmp_path / "run", tmp_path / "out", "--density", "1000")
    assert code == 2
    assert err.strip().count("\n") == 0 and "viscosity" in err and "--viscosity" in err
    assert not (tmp_path / "out").exists()


def test_missing_and_empty_paths_are_one_line(tmp_path, capsys):
    assert cli_main(["info", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "no such file or folder" in err
    (tmp_path / "empty").mkdir()
    assert cli_main(["analyze", str(tmp_path / "empty"), "--out", str(tmp_path / "out"), "--viscosity", "1e-3"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "no snapshot files" in err
    assert not (tmp_path / "out").exists()


def test_fluid_without_boundary_files_is_one_line(tmp_path, capsys):
    c = channel(noise=0.0)
    dualsphysics(tmp_path / "run", c)
    (tmp_path / "run" / "PartBound_0000.vtk").unlink()
    code, err = _analyze(tmp_path / "run", tmp_path / "out", *_flags(c, walls=False, reference=False))
    assert code != 0
    assert err.strip().count("\n") == 0 and err.strip()
    assert "wall" in err.lower()


# ----------------------------------------------------------------------------------------------
# noise honesty and a 3D run


def test_reported_standard_error_matches_the_scatter_under_one_percent_noise(tmp_path):
    """Additive noise of 1 % of the centre-line speed: the per-particle scatter is ~5 % of the shear rate
    (so the 30-column strip's wall mean scatters ~2 % from seed to seed: no local fit can hold 1 % there);
    the std_error each estimate reports must say so."""
    c = channel(nx=120, noise=0.01, seed=300)
    dualsphysics(tmp_path, c)
    last = mpsshear.wall_shear(mpsshear.open_series(str(tmp_path), case=case_dict(c))).isel(time=-1)
    true = TAU / MU
    scatter = float(np.std(np.abs(last["shear_rate"].values) - true))
    reported = float(np.median(last["std_error"].values))
    assert 0.02 * true < scatter < 0.1 * true
    assert reported == pytest.approx(scatter, rel=0.3)
    bottom, top = by_side(per_wall(last.expand_dims("time")))
    assert bottom["tau"] == pytest.approx(TAU, rel=3 * TOL) and top["tau"] == pytest.approx(-TAU, rel=3 * TOL)


def test_dualsphysics_3d_channel(tmp_path):
    """A 3D DualSPHysics run: walls normal to file z, periodic in x and y, the flow along x."""
    nx, ny = 12, 6
    xs, ys = (np.arange(nx) + 0.5) * DX, (np.arange(ny) + 0.5) * DX
    rows = (np.arange(4) + 0.5) * DX

    def grid(z):
        return np.stack(np.meshgrid(xs, ys, z, indexing="ij"), axis=-1).reshape(-1, 3)

    fpos, wpos = grid((np.arange(ROWS) + 0.5) * DX), grid(np.concatenate([-rows, H + rows]))
    fvel = np.zeros_like(fpos)
    fvel[:, 0] = ACCEL / (2 * NU) * (fpos[:, 2] - 0.1 * DX) * (H - 0.1 * DX - fpos[:, 2])
    for name, pos, vel, code in (("PartFluid", fpos, fvel, 3), ("PartBound", wpos, np.zeros_like(wpos), 0)):
        m = len(pos)
        write_legacy_polydata(tmp_path / f"{name}_0000.vtk", pos, [("Idp", np.arange(m), ">u4"),
                              ("Rhop", np.full(m, RHO), ">f4"), ("Type", np.full(m, code), "u1")], [("Vel", vel, ">f4")])
    case = {"schema": "mpsshear-case/1", "dimension": 3, "fluid": {"density": RHO, "viscosity": MU}, "spacing": DX,
            "periodic": {"x": [0.0, nx * DX], "y": [0.0, ny * DX]}}
    ds = mpsshear.open_series(str(tmp_path), case=case)
    assert ds.attrs["file_axes"] == "x y z" and int(ds.attrs["dimension"]) == 3
    last = mpsshear.wall_shear(ds).isel(time=-1)
    body = last["body"].values
    heights = []
    for name in np.unique(body):
        m = body == name
        assert m.sum() == nx * ny
        heights.append(float(np.mean(last["position"].values[m, 2])))
        np.testing.assert_allclose(np.mean(last["wall_shear_stress"].values[m], axis=0), [TAU, 0, 0], rtol=TOL,
                                   atol=1e-3 * TAU)
    np.testing.assert_allclose(sorted(heights), [0.0, H], atol=1e-3 * DX)


def test_console_warning_about_ignored_files_is_one_line(tmp_path):
    c = channel(noise=0.0)
    dualsphysics(tmp_path / "run", c)
    _geometry_files(tmp_path / "run")
    run = subprocess.run([*_console(), "analyze", str(tmp_path / "run"), "--out", str(tmp_path / "out"), "--no-figures",
                          "--quiet", *_flags(c, walls=False, reference=False)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "CfgInit_Domain.vtk" in lines[0] and ".py:" not in lines[0]


REAL = Path(__file__).parent / "data" / "external"


@pytest.mark.skipif(not (REAL / "jax-sph").is_dir(), reason="real JAX-SPH output not in this checkout")
def test_real_jax_sph_output_is_read_as_jax_sph():
    """traj_*.vtk as jax-sph wrote them (legacy 5.1 binary, u 3-vector, integer tag)."""
    refs = mpsshear_io.list_snapshots(REAL / "jax-sph")
    ds = mpsshear_io.read_snapshot(refs[0], check=False)
    assert ds.attrs["solver"] == "jax-sph" and ds.attrs["dimension"] == 2
    assert ds.attrs["wall_surface_offset_spacings"] == 0.5
    kind = ds["kind"].values[0]
    np.testing.assert_array_equal(kind, np.where(ds["tag"].values[0] == 0, 0, 1))
    assert np.count_nonzero(kind == 0) > 0 and np.count_nonzero(kind == 1) > 0


@pytest.mark.skipif(not (REAL / "splishsplash").is_dir(), reason="real SPlisHSPlasH output not in this checkout")
def test_real_splishsplash_output_sets_the_rigid_body_mesh_aside():
    folder = next(p.parent for p in sorted((REAL / "splishsplash").rglob("ParticleData_*.vtk")))
    with pytest.warns(UserWarning, match=r"set aside, not read as snapshots: rb_data_0_\*\.vtk"):
        refs = mpsshear_io.list_snapshots(folder)
    assert refs.set_aside and all(Path(a.path).name.startswith("rb_data_") for a in refs.set_aside)
    assert all(Path(f).name.startswith("ParticleData_Fluid_") for r in refs for f in r.files)
    ds = mpsshear_io.read_snapshot(refs[0], check=False)
    assert ds.attrs["solver"] == "splishsplash" and ds.attrs["wall_surface_offset_spacings"] == 0.0
    assert set(np.unique(ds["kind"].values)) == {0} and ds.attrs["time_source"] == "file_number"
