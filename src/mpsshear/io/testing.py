"""Write particle files in each solver's documented layout, for tests and examples.

These writers follow what the solvers' own exporters write (checked against their sources, see
``data_schemas/solvers/*.toml`` ``reference``): field names, endianness (legacy VTK binary is
big-endian), ASCII or base64 XML, one file per particle set. They are small and exact, not fast.
Positions are (N, 3) [m], velocities (N, 3) [m/s]; 2D data get z = 0 (or y = 0 for DualSPHysics).
"""

from __future__ import annotations

import base64
import struct
from pathlib import Path
from typing import Mapping

import numpy as np

_LEGACY_TYPES = {
    np.dtype("float32"): "float", np.dtype("float64"): "double", np.dtype("int32"): "int",
    np.dtype("uint32"): "unsigned_int", np.dtype("uint8"): "unsigned_char", np.dtype("int64"): "vtktypeint64",
    np.dtype("int16"): "short", np.dtype("uint16"): "unsigned_short",
}
_XML_TYPES = {
    np.dtype("float32"): "Float32", np.dtype("float64"): "Float64", np.dtype("int32"): "Int32",
    np.dtype("uint32"): "UInt32", np.dtype("uint8"): "UInt8", np.dtype("int64"): "Int64",
}


def _block(values: np.ndarray, binary: bool) -> bytes:
    values = np.asarray(values)
    if binary:
        return values.astype(values.dtype.newbyteorder(">")).tobytes() + b"\n"
    flat = values.reshape(values.shape[0], -1) if values.ndim else values.reshape(1, 1)
    return ("\n".join(" ".join(repr(v.item()) for v in row) for row in flat) + "\n").encode()


def write_legacy_vtk(
    path,
    points: np.ndarray,
    arrays: Mapping[str, np.ndarray],
    *,
    dataset: str = "POLYDATA",
    binary: bool = True,
    style: Mapping[str, str] | None = None,
    field_data: Mapping[str, float] | None = None,
    version: str = "3.0",
    title: str = "mpsshear test data",
    lookup_table: str = "default",
) -> Path:
    """A legacy VTK file: POLYDATA (VERTICES) or UNSTRUCTURED_GRID (CELLS + CELL_TYPES 1).

    ``style`` maps an array name to ``"SCALARS"``, ``"VECTORS"`` or ``"FIELD"`` (default:
    VECTORS for 3 components, SCALARS otherwise); FIELD arrays go in one ``FIELD FieldData``
    block. ``field_data`` adds dataset-level values (e.g. ``{"TIME": 0.5}``) before POINTS.
    """
    path = Path(path)
    points = np.asarray(points, dtype=np.float32)
    n = points.shape[0]
    style = dict(style or {})
    out = [f"# vtk DataFile Version {version}\n{title}\n{'BINARY' if binary else 'ASCII'}\nDATASET {dataset}\n".encode()]
    if field_data:
        out.append(f"FIELD FieldData {len(field_data)}\n".encode())
        for name, value in field_data.items():
            out.append(f"{name} 1 1 double\n".encode() + _block(np.array([float(value)]), binary))
    out.append(f"POINTS {n} float\n".encode() + _block(points, binary))
    if dataset == "POLYDATA":
        cells = np.column_stack([np.ones(n, np.int32), np.arange(n, dtype=np.int32)])
        out.append(f"VERTICES {n} {2 * n}\n".encode() + _block(cells, binary))
    else:
        cells = np.column_stack([np.ones(n, np.int32), np.arange(n, dtype=np.int32)])
        out.append(f"CELLS {n} {2 * n}\n".encode() + _block(cells, binary))
        out.append(f"CELL_TYPES {n}\n".encode() + _block(np.ones(n, np.int32), binary))
    out.append(f"POINT_DATA {n}\n".encode())
    fields = []
    for name, value in arrays.items():
        value = np.asarray(value)
        kind = style.get(name) or ("VECTORS" if value.ndim == 2 and value.shape[1] == 3 else "SCALARS")
        vtype = _LEGACY_TYPES[value.dtype]
        if kind == "FIELD":
            fields.append((name, value, vtype))
        elif kind == "VECTORS":
            out.append(f"VECTORS {name} {vtype}\n".encode() + _block(value, binary))
        else:
            comps = 1 if value.ndim == 1 else value.shape[1]
            out.append(f"SCALARS {name} {vtype} {comps}\nLOOKUP_TABLE {lookup_table}\n".encode() + _block(value, binary))
    if fields:
        out.append(f"FIELD FieldData {len(fields)}\n".encode())
        for name, value, vtype in fields:
            comps = 1 if value.ndim == 1 else value.shape[1]
            out.append(f"{name} {comps} {n} {vtype}\n".encode() + _block(value, binary))
    path.write_bytes(b"".join(out))
    return path


def _xml_array(name: str, value: np.ndarray, encoding: str, quote: str) -> str:
    value = np.asarray(value)
    comps = 1 if value.ndim == 1 else value.shape[1]
    q = quote
    head = f"<DataArray type={q}{_XML_TYPES[value.dtype]}{q} Name={q}{name}{q} NumberOfComponents={q}{comps}{q} format={q}{encoding}{q}>"
    if encoding == "ascii":
        body = " ".join(repr(v.item()) for v in value.reshape(-1))
    else:
        raw = np.ascontiguousarray(value, dtype=value.dtype.newbyteorder("<")).tobytes()
        body = base64.b64encode(struct.pack("<I", len(raw)) + raw).decode()
    return f"{head}\n{body}\n</DataArray>\n"


def write_xml_vtk(
    path,
    points: np.ndarray,
    arrays: Mapping[str, np.ndarray],
    *,
    grid: str = "UnstructuredGrid",
    encoding: str = "ascii",
    field_data: Mapping[str, float] | None = None,
    points_name: str = "Points",
    xmlns: str | None = None,
    quote: str = '"',
    piece_name: str | None = None,
) -> Path:
    """An XML VTK file: ``UnstructuredGrid`` (.vtu, vertex cells) or ``PolyData`` (.vtp, Verts).

    ``encoding`` is ``"ascii"`` or ``"binary"`` (inline base64, UInt32 header). ``xmlns`` adds
    a default namespace (as some MPS codes write); ``quote`` picks ``'`` or ``"`` attributes.
    """
    path = Path(path)
    q = quote
    n = np.asarray(points).shape[0]
    ns = f" xmlns={q}{xmlns}{q}" if xmlns else ""
    text = [f"<?xml version={q}1.0{q}?>\n<VTKFile type={q}{grid}{q} version={q}0.1{q} byte_order={q}LittleEndian{q}{ns}>\n<{grid}>\n"]
    if field_data:
        text.append("<FieldData>\n")
        for name, value in field_data.items():
            text.append(
                f"<DataArray type={q}Float64{q} Name={q}{name}{q} NumberOfTuples={q}1{q} format={q}ascii{q}>\n{float(value)!r}\n</DataArray>\n"
            )
        text.append("</FieldData>\n")
    name_attr = f" Name={q}{piece_name}{q}" if piece_name else ""
    count = "NumberOfVerts" if grid == "PolyData" else "NumberOfCells"
    text.append(f"<Piece{name_attr} NumberOfPoints={q}{n}{q} {count}={q}{n}{q}>\n<Points>\n")
    text.append(_xml_array(points_name, np.asarray(points), encoding, q) + "</Points>\n<PointData>\n")
    text += [_xml_array(name, value, encoding, q) for name, value in arrays.items()]
    text.append("</PointData>\n")
    cells = "Verts" if grid == "PolyData" else "Cells"
    text.append(f"<{cells}>\n")
    text.append(_xml_array("connectivity", np.arange(n, dtype=np.int32), encoding, q))
    text.append(_xml_array("offsets", np.arange(1, n + 1, dtype=np.int32), encoding, q))
    if grid != "PolyData":
        text.append(_xml_array("types", np.ones(n, dtype=np.uint8), encoding, q))
    text.append(f"</{cells}>\n</Piece>\n</{grid}>\n</VTKFile>\n")
    path.write_text("".join(text))
    return path


# --------------------------------------------------------------------------- solvers' layouts
def write_dualsphysics(folder, number: int, parts: Mapping[str, dict], *, with_type: bool = True) -> list[Path]:
    """DualSPHysics PartVTK files ``Part<Name>_<number:04d>.vtk`` (legacy, big-endian, POLYDATA).

    ``parts`` maps a part name (``"Fluid"``, ``"Bound"``) to ``{"position", "velocity", "type",
    "idp", "rhop", "press"}``; arrays are written as Idp unsigned_int, Vel float, Rhop, Press float
    and Type unsigned_char (0 fixed, 1 moving, 2 floating, 3 fluid).
    """
    out = []
    for name, p in parts.items():
        arrays = {
            "Idp": np.asarray(p["idp"], np.uint32),
            "Vel": np.asarray(p["velocity"], np.float32),
            "Rhop": np.asarray(p["rhop"], np.float32),
            "Press": np.asarray(p["press"], np.float32),
        }
        if with_type:
            arrays["Type"] = np.asarray(p["type"], np.uint8)
        out.append(write_legacy_vtk(Path(folder) / f"Part{name}_{number:04d}.vtk", p["position"], arrays,
                                    title="DualSPHysics PartVTK"))
    return out


def write_pysph(folder, case: str, number: int, parts: Mapping[str, dict]) -> list[Path]:
    """PySPH ``dump_vtk`` files ``<case>_<array>_<number>.vtu``: scalars by property, vector V."""
    out = []
    for name, p in parts.items():
        pos, vel = np.asarray(p["position"], float), np.asarray(p["velocity"], float)
        n = pos.shape[0]
        arrays = {
            "x": pos[:, 0], "y": pos[:, 1], "z": pos[:, 2], "u": vel[:, 0], "v": vel[:, 1], "w": vel[:, 2],
            "rho": np.asarray(p["rho"], float), "p": np.asarray(p["p"], float), "m": np.full(n, 1.0),
            "h": np.full(n, 0.013), "tag": np.zeros(n, np.int32), "gid": np.arange(n, dtype=np.uint32),
            "pid": np.zeros(n, np.int32), "V": vel,
        }
        out.append(write_xml_vtk(Path(folder) / f"{case}_{name}_{number}.vtu", pos, arrays, encoding="binary",
                                 points_name="points"))
    return out


def write_splishsplash(folder, fluid: str, frame: int, p: dict) -> Path:
    """SPlisHSPlasH ``ParticleData_<fluid>_<frame>.vtk``: legacy 4.1, big-endian, UNSTRUCTURED_GRID,
    ``SCALARS id unsigned_int`` with ``LOOKUP_TABLE id_table`` and a FIELD block (velocity, density)."""
    n = np.asarray(p["position"]).shape[0]
    arrays = {
        "id": np.asarray(p.get("id", np.arange(n)), np.uint32),
        "velocity": np.asarray(p["velocity"], np.float32),
        "density": np.asarray(p["density"], np.float32),
    }
    return write_legacy_vtk(Path(folder) / f"ParticleData_{fluid}_{frame}.vtk", p["position"], arrays,
                            dataset="UNSTRUCTURED_GRID", version="4.1", title="SPlisHSPlasH particle data",
                            style={"velocity": "FIELD", "density": "FIELD"}, lookup_table="id_table")


def write_sphinxsys(folder, body: str, sequence: int, p: dict, *, time: float | None) -> Path:
    """SPHinXsys ``<Body>_<sequence:010d>.vtp`` (ascii VTP, FieldData TimeValue, Position points)."""
    n = np.asarray(p["position"]).shape[0]
    arrays = {
        "SortedParticle_ID": np.arange(n, dtype=np.int32),
        "OriginalID": np.asarray(p.get("id", np.arange(n)), np.int32),
        "Density": np.asarray(p["density"], np.float32),
        "Pressure": np.asarray(p["pressure"], np.float32),
        "Velocity": np.asarray(p["velocity"], np.float32),
    }
    return write_xml_vtk(Path(folder) / f"{body}_{sequence:010d}.vtp", np.asarray(p["position"], np.float32), arrays,
                         grid="PolyData", field_data=None if time is None else {"TimeValue": time},
                         points_name="Position", piece_name=body)


def write_mps_basic(folder, number: int, p: dict, *, time: float) -> Path:
    """MPS-Basic ``output_<number:04d>.vtu`` (ascii, single quotes, FieldData Time, Particle Type
    0 ghost / 1 fluid / 2 wall / 3 dummy, Velocity, Pressure, Number Density)."""
    arrays = {
        "Particle Type": np.asarray(p["type"], np.int32),
        "Velocity": np.asarray(p["velocity"], float),
        "Pressure": np.asarray(p["pressure"], float),
        "Number Density": np.asarray(p["number_density"], float),
    }
    return write_xml_vtk(Path(folder) / f"output_{number:04d}.vtu", np.asarray(p["position"], float), arrays,
                         field_data={"Time": time}, points_name="position", quote="'")


def write_polymps(folder, number: int, p: dict) -> Path:
    """PolyMPS ``output<number:05d>.vtu`` (ascii, ``xmlns='VTK'``, Velocity 3 components, pressure,
    BC, ParticleType 0 fluid / 1 wall / 2 dummy)."""
    n = np.asarray(p["position"]).shape[0]
    arrays = {
        "Velocity": np.asarray(p["velocity"], np.float32),
        "pressure": np.asarray(p["pressure"], np.float32),
        "BC": np.zeros(n, np.int32),
        "ParticleType": np.asarray(p["type"], np.int32),
    }
    return write_xml_vtk(Path(folder) / f"output{number:05d}.vtu", np.asarray(p["position"], np.float32), arrays,
                         points_name="Position", xmlns="VTK", quote="'")


def channel_particles(n_fluid: int = 40, n_wall: int = 10, n_dummy: int = 6, *, dim: int = 2, seed: int = 0) -> dict:
    """A small random particle set: ``position`` (N, dim) [m], ``velocity`` (N, dim) [m/s],
    ``kind`` (N,) 0 fluid / 1 wall / 2 dummy, ``pressure`` (N,) [Pa], ``particle_id`` (N,)."""
    rng = np.random.default_rng(seed)
    n = n_fluid + n_wall + n_dummy
    return {
        "position": rng.random((n, dim)),
        "velocity": rng.normal(size=(n, dim)),
        "kind": np.repeat([0, 1, 2], [n_fluid, n_wall, n_dummy]).astype(np.int32),
        "pressure": rng.normal(size=n) * 100.0,
        "particle_id": np.arange(n, dtype=np.int32),
    }


def write_xml_appended(path, points: np.ndarray, arrays: Mapping[str, np.ndarray], *, grid: str = "UnstructuredGrid",
                       encode: bool = False) -> Path:
    """An XML VTK file written by VTK itself in appended mode (raw bytes, or base64 with ``encode``),
    uncompressed: ``UnstructuredGrid`` (.vtu, vertex cells) or ``PolyData`` (.vtp, verts)."""
    import pyvista as pv

    points = np.asarray(points, dtype=np.float64)
    n = points.shape[0]
    cells = np.column_stack([np.ones(n, np.int64), np.arange(n)]).ravel()
    if grid == "PolyData":
        mesh = pv.PolyData(points, verts=cells)
        from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter as Writer
    else:
        mesh = pv.UnstructuredGrid(cells, np.ones(n, np.uint8), points)
        from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridWriter as Writer
    for name, value in arrays.items():
        mesh.point_data[name] = np.asarray(value)
    writer = Writer()
    writer.SetFileName(str(path))
    writer.SetInputData(mesh)
    writer.SetDataModeToAppended()
    writer.SetEncodeAppendedData(bool(encode))
    writer.SetCompressorTypeToNone()
    writer.Write()
    return Path(path)


def write_jax_sph(folder, step: int, p: dict, *, digits: int = 4) -> Path:
    """JAX-SPH ``traj_<step>.vtk`` as ``jax_sph/io_state.py`` writes it: ``pyvista.PolyData(r)`` with
    every state array as point data (2D vectors padded with a zero z), saved by pyvista (legacy VTK
    5.1 binary). ``p``: ``position`` (N, 2|3), ``velocity`` (N, 2|3) [m/s] for ``u`` (and ``v``, the
    transport velocity), ``tag`` (N,) int (0 fluid, 1 solid wall, 2 moving wall), ``rho``, ``p``."""
    import pyvista as pv

    r = np.asarray(p["position"], float)
    n, dim = r.shape
    pad = (lambda a: np.hstack([a, np.zeros((n, 1))])) if dim == 2 else (lambda a: a)
    mesh = pv.PolyData(pad(r))
    state = {"tag": np.asarray(p["tag"], np.int32), "u": np.asarray(p["velocity"], np.float32),
             "v": np.asarray(p.get("transport_velocity", p["velocity"]), np.float32),
             "rho": np.asarray(p.get("rho", np.ones(n)), np.float32), "p": np.asarray(p.get("p", np.zeros(n)), np.float32),
             "mass": np.full(n, 1.0, np.float32), "eta": np.full(n, 0.01, np.float32)}
    for name, value in state.items():
        mesh[name] = pad(value) if value.ndim == 2 else value
    path = Path(folder) / f"traj_{step:0{digits}d}.vtk"
    mesh.save(str(path))
    return path


def write_rigid_body_mesh(folder, body: int, frame: int) -> Path:
    """SPlisHSPlasH ``rb_data_<body>_<frame>.vtk`` (RigidBodyExporter_VTK.cpp): a legacy VTK 4.2
    UNSTRUCTURED_GRID of triangles (a unit square, two triangles), no point data."""
    points = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
    cells = np.array([[3, 0, 1, 2], [3, 0, 2, 3]], np.int32)
    out = [b"# vtk DataFile Version 4.2\nSPlisHSPlasH rigid body data\nBINARY\nDATASET UNSTRUCTURED_GRID\n",
           b"POINTS 4 float\n" + _block(points, True), b"CELLS 2 8\n" + _block(cells, True),
           b"CELL_TYPES 2\n" + _block(np.array([5, 5], np.int32), True)]
    path = Path(folder) / f"rb_data_{body}_{frame}.vtk"
    path.write_bytes(b"".join(out))
    return path


def write_sph_typed(folder, name: str, number: int, p: dict) -> Path:
    """One VTU as a user's own SPH export writes it (a PySPH script through meshio/pyvista, base64):
    ``<name>_<number:04d>.vtu`` with point arrays ``velocity`` (N, 3) [m/s], ``pressure`` [Pa],
    ``density`` [kg/m3], ``mass`` [kg], ``smoothing_length`` [m], ``particle_volume`` [m2 or m3],
    ``type`` (int32: 0 fluid, 1 wall) and ``id``. ``p``: ``position`` (N, 3), ``velocity`` (N, 3),
    ``type`` (N,), optional ``pressure``, ``density``, ``spacing`` [m] (h = 1.3 spacings)."""
    pos = np.asarray(p["position"], float)
    n = pos.shape[0]
    spacing = float(p.get("spacing", 0.01))
    density = np.asarray(p.get("density", np.full(n, 1000.0)), float)
    volume = np.full(n, spacing ** 2)
    arrays = {
        "velocity": np.asarray(p["velocity"], float),
        "pressure": np.asarray(p.get("pressure", np.zeros(n)), float),
        "density": density,
        "mass": density * volume,
        "smoothing_length": np.full(n, 1.3 * spacing),
        "particle_volume": volume,
        "type": np.asarray(p["type"], np.int32),
        "id": np.arange(n, dtype=np.int64),
    }
    return write_xml_vtk(Path(folder) / f"{name}_{number:04d}.vtu", pos, arrays, encoding="binary")


def write_pvd(path, entries) -> Path:
    """A ParaView collection: ``entries`` is ``[(time [s], file name relative to the .pvd), ...]``."""
    rows = "".join(f'    <DataSet timestep="{float(t)!r}" group="" part="0" file="{f}"/>\n' for t, f in entries)
    text = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
            f"  <Collection>\n{rows}  </Collection>\n</VTKFile>\n")
    path = Path(path)
    path.write_text(text)
    return path


def run_out_5_0(rows) -> str:
    """DualSPHysics 5.0 ``Run.out`` text: the PART table of ``rows`` ``[(part, time [s], steps), ...]``
    as v5.0 writes it (``Part_0001      0.020003          1768     1768     213.50  16-12-2026 14:32:37``)."""
    lines = [f"Part_0000        {1768:d} particles successfully stored", "",
             "PART       PartTime      TotalSteps    Steps    Time/Sec   Finish time",
             "=========  ============  ============  =======  =========  ===================",]
    total = 0
    for part, time, steps in rows:
        total += steps
        lines.append(f"Part_{part:04d}  {time:12.6f}  {total:12d}  {steps:7d}  {213.5:9.2f}  16-12-2026 14:32:37")
    return "\n".join(lines) + "\n"


def run_out_5_4(rows, particles: int = 1550, cells: int = 12345) -> str:
    """DualSPHysics 5.4 ``Run.out`` text: v5.0's table with ``Particles`` and ``Cells`` columns, counts
    written with thousands separators (``1,550``)."""
    lines = [f"Part_0000      {particles:,} particles successfully stored", "",
             "PART       PartTime     Particles       Cells    TotalSteps    Steps    Time/Sec   Finish time",
             "=========  ===========  ===========  ==========  ============  =======  =========  ===================",]
    total = 0
    for part, time, steps in rows:
        total += steps
        lines.append(f"Part_{part:04d}  {time:11.6f}  {particles:>11,}  {cells:>10,}  {total:>12,}  {steps:>7,}  "
                     f"{213.5:9.2f}  16-12-2026 14:32:37")
    return "\n".join(lines) + "\n"
