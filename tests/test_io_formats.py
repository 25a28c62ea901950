"""Round trips through every file format: VTU, VTP, legacy VTK (POLYDATA / UNSTRUCTURED_GRID,
ASCII / big-endian BINARY, SCALARS / VECTORS / FIELD), PVD collections, numbered folders."""

import numpy as np
import pytest

from mpsshear.io import list_snapshots, open_series, open_snapshot
from mpsshear.io.testing import write_legacy_vtk, write_xml_vtk

N_FLUID, N_WALL = 12, 5


def _particles(seed=0, dim=3):
    rng = np.random.default_rng(seed)
    n = N_FLUID + N_WALL
    pos = rng.random((n, 3)).astype(np.float32)
    vel = rng.normal(size=(n, 3)).astype(np.float32)
    if dim == 2:
        pos[:, 2] = 0.0
        vel[:, 2] = 0.0
    kind = np.r_[np.zeros(N_FLUID), np.ones(N_WALL)].astype(np.int32)
    return pos, vel, kind, rng.normal(size=n).astype(np.float32)


def _check(ds, pos, vel, kind, p, dim=3):
    np.testing.assert_allclose(ds["position"].values[0], pos[:, :dim], rtol=0, atol=1e-7)
    np.testing.assert_allclose(ds["velocity"].values[0], vel[:, :dim], rtol=0, atol=1e-6)
    np.testing.assert_array_equal(ds["kind"].values[0], kind)
    np.testing.assert_allclose(ds["pressure"].values[0], p, rtol=1e-6)
    assert ds.attrs["dimension"] == dim
    assert list(ds["axis"].values) == ["x", "y", "z"][:dim]
    assert ds["kind"].attrs["flag_meanings"] == "fluid wall dummy other"
    assert ds["velocity"].attrs["units"] == "m s-1"


@pytest.mark.parametrize("encoding", ["ascii", "binary"])
@pytest.mark.parametrize("grid,ext", [("UnstructuredGrid", "vtu"), ("PolyData", "vtp")])
def test_xml_round_trip(tmp_path, grid, ext, encoding):
    pos, vel, kind, p = _particles()
    path = write_xml_vtk(tmp_path / f"snap_0003.{ext}", pos, {"velocity": vel, "kind": kind, "pressure": p},
                         grid=grid, encoding=encoding, field_data={"TimeValue": 2.5})
    ds = open_snapshot(path)
    _check(ds, pos, vel, kind, p)
    assert ds.attrs["source_format"] == ext
    assert float(ds["time"][0]) == 2.5 and ds.attrs["time_source"] == "file"


@pytest.mark.parametrize("binary", [False, True])
@pytest.mark.parametrize("dataset", ["POLYDATA", "UNSTRUCTURED_GRID"])
@pytest.mark.parametrize("style", ["SCALARS", "FIELD"])
def test_legacy_round_trip(tmp_path, dataset, binary, style):
    pos, vel, kind, p = _particles(dim=2)
    styles = {"velocity": "FIELD" if style == "FIELD" else "VECTORS", "kind": style, "pressure": style}
    path = write_legacy_vtk(tmp_path / "snap_7.vtk", pos, {"velocity": vel, "kind": kind, "pressure": p},
                            dataset=dataset, binary=binary, style=styles, field_data={"TIME": 0.25})
    if binary:
        assert b"\n" + pos.astype(">f4").tobytes()[:8] in path.read_bytes()  # really big-endian
    ds = open_snapshot(path)
    _check(ds, pos, vel, kind, p, dim=2)
    assert ds.attrs["source_format"] == "vtk-legacy"
    assert float(ds["time"][0]) == 0.25 and ds.attrs["time_source"] == "file"


def test_folder_is_ordered_by_number_not_lexically(tmp_path):
    for number in (10, 9, 1, 100):
        pos, vel, kind, p = _particles(seed=number)
        write_xml_vtk(tmp_path / f"run_{number}.vtu", pos, {"velocity": vel, "kind": kind, "pressure": p})
    refs = list_snapshots(tmp_path)
    assert [r.number for r in refs] == [1, 9, 10, 100]
    ds = open_series(tmp_path)
    assert ds.attrs["time_source"] == "file_number"
    np.testing.assert_array_equal(ds["time"].values, [1.0, 9.0, 10.0, 100.0])
    np.testing.assert_allclose(ds["position"].values[2], _particles(seed=10)[0], atol=1e-7)


def test_pvd_times_and_parts(tmp_path):
    (tmp_path / "data").mkdir()
    for i in range(3):
        pos, vel, kind, p = _particles(seed=i)
        write_xml_vtk(tmp_path / "data" / f"fluid_{i}.vtu", pos[:N_FLUID], {"velocity": vel[:N_FLUID], "kind": kind[:N_FLUID], "pressure": p[:N_FLUID]})
        write_xml_vtk(tmp_path / "data" / f"wall_{i}.vtu", pos[N_FLUID:], {"velocity": vel[N_FLUID:], "kind": kind[N_FLUID:], "pressure": p[N_FLUID:]})
    entries = "".join(
        f'<DataSet timestep="{t}" part="{k}" file="data/{name}_{i}.vtu"/>\n'
        for i, t in enumerate([0.0, 0.05, 0.1]) for k, name in enumerate(["fluid", "wall"])
    )
    pvd = tmp_path / "series.pvd"
    pvd.write_text(f'<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n<Collection>\n{entries}</Collection>\n</VTKFile>\n')
    ds = open_series(pvd)
    assert ds.attrs["time_source"] == "pvd"
    np.testing.assert_array_equal(ds["time"].values, [0.0, 0.05, 0.1])
    assert ds.sizes["particle"] == N_FLUID + N_WALL
    assert int((ds["kind"].values[1] == 1).sum()) == N_WALL
    assert ds.attrs["files"][0].endswith("fluid_0.vtu + " + str((tmp_path / "data" / "wall_0.vtu").resolve()))


def test_vtu_with_default_namespace_falls_back_to_vtk_reader(tmp_path):
    """meshio calls sys.exit on xmlns='VTK' (written by some MPS codes); VTK's reader takes over."""
    pos, vel, kind, p = _particles()
    path = write_xml_vtk(tmp_path / "a_1.vtu", pos, {"velocity": vel, "kind": kind, "pressure": p}, xmlns="VTK", quote="'")
    _check(open_snapshot(path), pos, vel, kind, p)


def test_snapshot_refs_are_picklable_and_self_contained(tmp_path):
    import pickle

    from mpsshear.io import read_snapshot

    for i in range(2):
        pos, vel, kind, p = _particles(seed=i)
        write_xml_vtk(tmp_path / f"r_{i}.vtu", pos, {"velocity": vel, "kind": kind, "pressure": p})
    refs = list_snapshots(tmp_path, case={"dimension": 3})
    clone = pickle.loads(pickle.dumps(refs[1]))
    assert clone == refs[1] and clone.case == {**clone.case, "dimension": 3}
    a, b = read_snapshot(refs[1]), read_snapshot(clone)
    np.testing.assert_array_equal(a["position"].values, b["position"].values)
    assert a.attrs == b.attrs


def test_big_endian_arrays_become_native(tmp_path):
    pos, vel, kind, p = _particles()
    path = write_legacy_vtk(tmp_path / "be_1.vtk", pos, {"velocity": vel, "kind": kind, "pressure": p},
                            dataset="UNSTRUCTURED_GRID", binary=True)
    ds = open_snapshot(path)
    assert all(var.dtype.isnative for var in ds.data_vars.values())
    np.testing.assert_allclose(ds["pressure"].values[0], p, rtol=1e-6)


@pytest.mark.parametrize("ext", ["vtu", "vtp"])
def test_files_written_by_vtk_itself(tmp_path, ext):
    """VTK's own XML writers (appended raw, zlib), as SPHinXsys with VTK and ParaView write them."""
    import pyvista as pv

    pos, vel, kind, p = _particles()
    n = len(kind)
    cells = np.column_stack([np.ones(n, np.int64), np.arange(n)]).ravel()
    if ext == "vtu":
        mesh = pv.UnstructuredGrid(cells, np.ones(n, np.uint8), pos.astype(float))
    else:
        mesh = pv.PolyData(pos.astype(float), verts=cells)
    mesh.point_data["velocity"] = vel
    mesh.point_data["kind"] = kind
    mesh.point_data["pressure"] = p
    mesh.field_data["TimeValue"] = np.array([0.75])
    from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter, vtkXMLUnstructuredGridWriter

    path = tmp_path / f"vtk_5.{ext}"
    writer = vtkXMLUnstructuredGridWriter() if ext == "vtu" else vtkXMLPolyDataWriter()
    writer.SetInputData(mesh)
    writer.SetFileName(str(path))
    writer.SetDataModeToAppended()
    writer.EncodeAppendedDataOff()  # raw bytes after <AppendedData encoding="raw">
    writer.Write()
    assert b'format="appended"' in path.read_bytes() and b'encoding="raw"' in path.read_bytes()
    ds = open_snapshot(path)
    _check(ds, pos, vel, kind, p)
    assert float(ds["time"][0]) == 0.75 and ds.attrs["time_source"] == "file"


@pytest.mark.skipif(not hasattr(__import__("os"), "geteuid") or __import__("os").geteuid() == 0,
                    reason="root reads files whatever their permissions")
def test_unreadable_file(tmp_path):
    pos, vel, kind, p = _particles()
    path = write_xml_vtk(tmp_path / "locked_1.vtu", pos, {"velocity": vel, "kind": kind, "pressure": p})
    path.chmod(0)
    with pytest.raises(Exception, match=r"locked_1\.vtu: .*(denied|damaged|unreadable)"):
        open_snapshot(path)
