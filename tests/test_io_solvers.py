"""Other solvers' layouts, written in each solver's documented conventions, read back: solver
recognised, kinds from the kind array or the file name, velocity, time source, 2D plane."""

import numpy as np
import pytest

from mpsshear.errors import InputError
from mpsshear.io import list_snapshots, load_tables, open_series, open_snapshot
from mpsshear.io import testing as T
from mpsshear.io.solvers import score

RNG = np.random.default_rng(42)


def _set(n, *, flat_axis=2):
    pos = RNG.random((n, 3))
    vel = RNG.normal(size=(n, 3))
    pos[:, flat_axis] = 0.0
    vel[:, flat_axis] = 0.0
    return pos, vel


def test_dualsphysics_two_files_per_step_2d_in_xz(tmp_path):
    fluid, bound = _set(8, flat_axis=1), _set(5, flat_axis=1)
    for number in (0, 1, 10, 2):
        T.write_dualsphysics(tmp_path, number, {
            "Fluid": dict(position=fluid[0], velocity=fluid[1], type=np.full(8, 3), idp=np.arange(8), rhop=np.full(8, 1000.0), press=np.zeros(8)),
            "Bound": dict(position=bound[0], velocity=bound[1] * 0, type=np.r_[0, 0, 1, 1, 2], idp=np.arange(8, 13), rhop=np.full(5, 1000.0), press=np.zeros(5)),
        })
    ds = open_series(tmp_path)
    assert ds.attrs["solver"] == "dualsphysics" and ds.attrs["source_format"] == "vtk-legacy"
    assert ds.attrs["dimension"] == 2 and ds.attrs["file_axes"] == "x z"
    assert ds.attrs["wall_surface_offset_spacings"] == 0.5
    np.testing.assert_array_equal(ds["time"].values, [0, 1, 2, 10])
    order = np.argsort(ds["particle_id"].values[0])  # parts are merged in file-name order
    np.testing.assert_array_equal(ds["particle_id"].values[0][order], np.arange(13))
    np.testing.assert_allclose(ds["position"].values[0][order][:8], fluid[0][:, [0, 2]], atol=1e-7)  # file z -> y
    np.testing.assert_allclose(ds["velocity"].values[0][order][:8], fluid[1][:, [0, 2]], atol=1e-6)
    np.testing.assert_array_equal(ds["kind"].values[0][order], [0] * 8 + [1] * 5)  # Type 3 fluid; 0, 1, 2 walls
    assert "density" in ds and "pressure" in ds


def test_dualsphysics_kind_from_file_name_when_no_type(tmp_path):
    fluid, bound = _set(6, flat_axis=1), _set(4, flat_axis=1)
    T.write_dualsphysics(tmp_path, 3, {
        "Fluid": dict(position=fluid[0], velocity=fluid[1], type=None, idp=np.arange(6), rhop=np.ones(6), press=np.zeros(6)),
        "Bound": dict(position=bound[0], velocity=bound[1], type=None, idp=np.arange(6, 10), rhop=np.ones(4), press=np.zeros(4)),
    }, with_type=False)
    ds = open_series(tmp_path)
    order = np.argsort(ds["particle_id"].values[0])
    np.testing.assert_array_equal(ds["kind"].values[0][order], [0] * 6 + [1] * 4)
    assert "Type" not in ds


def test_pysph_particle_arrays_in_file_names(tmp_path):
    fluid, wall = _set(7), _set(3)
    for number in (0, 50, 100):
        T.write_pysph(tmp_path, "couette", number, {
            "fluid": dict(position=fluid[0], velocity=fluid[1], rho=np.full(7, 1000.0), p=np.zeros(7)),
            "channel": dict(position=wall[0], velocity=wall[1], rho=np.full(3, 1000.0), p=np.zeros(3)),
        })
    ds = open_series(tmp_path)
    assert ds.attrs["solver"] == "pysph" and ds.attrs["dimension"] == 2
    np.testing.assert_array_equal(ds["time"].values, [0, 50, 100])
    kinds = ds["kind"].values[0]
    fluid_rows = kinds == 0
    assert fluid_rows.sum() == 7 and (kinds == 1).sum() == 3  # 'channel' is a boundary array
    np.testing.assert_allclose(np.sort(ds["velocity"].values[0][fluid_rows][:, 0]), np.sort(fluid[1][:, 0]))
    assert "x" not in ds and "density" in ds and "particle_id" in ds


def test_splishsplash_fluid_file(tmp_path):
    pos, vel = _set(9)
    path = T.write_splishsplash(tmp_path, "Fluid", 12, dict(position=pos, velocity=vel, density=np.full(9, 998.0)))
    with pytest.raises(InputError, match=r"ParticleData_Fluid_12\.vtk: no wall particles \(kinds found: \{'fluid': 9\}\)"):
        open_snapshot(path)
    wall = _set(4)
    T.write_splishsplash(tmp_path, "Boundary", 12, dict(position=wall[0], velocity=wall[1], density=np.full(4, 998.0)))
    ds = open_series(tmp_path)
    assert ds.attrs["solver"] == "splishsplash"
    assert int((ds["kind"] == 0).sum()) == 9 and int((ds["kind"] == 1).sum()) == 4
    np.testing.assert_allclose(ds["density"].values[0], 998.0)


def test_fluid_only_file_read_when_every_wall_is_geometry(tmp_path):
    """Real SPlisHSPlasH output has no wall particles: fine when the case gives every wall as a
    plane/cylinder/mesh (estimated at surface sample points); refused when one wall is not."""
    pos, vel = _set(9)
    path = T.write_splishsplash(tmp_path, "Fluid", 12, dict(position=pos, velocity=vel, density=np.full(9, 998.0)))
    plane = {"plane": {"point": [0.0, 0.0], "normal": [0.0, 1.0]}}
    geometric = {"dimension": 2, "walls": [{"name": "bottom", "surface": plane},
                                           {"name": "disc", "surface": {"cylinder": {"center": [0.5, 0.5], "radius": 0.1}}},
                                           {"name": "box", "surface": {"mesh": str(tmp_path / "box.vtk")}}]}
    ds = open_snapshot(path, case=geometric)
    assert int((ds["kind"] == 0).sum()) == 9 and int((ds["kind"] == 1).sum()) == 0
    message = r"ParticleData_Fluid_12\.vtk: no wall particles \(kinds found: \{'fluid': 9\}\); include the wall files"
    for walls in ([], [{"name": "bottom", "surface": plane}, {"name": "top"}],
                  [{"name": "bottom", "surface": plane}, {"name": "top", "surface": None}]):
        with pytest.raises(InputError, match=message):
            open_snapshot(path, case={"dimension": 2, "walls": walls})


def test_sphinxsys_bodies_and_time_value(tmp_path):
    water, wall = _set(10), _set(6)
    for seq, t in ((0, 0.0), (200, 0.4), (100, 0.2)):
        T.write_sphinxsys(tmp_path, "WaterBody", seq, dict(position=water[0], velocity=water[1], density=np.ones(10), pressure=np.zeros(10)), time=t)
        T.write_sphinxsys(tmp_path, "WallBoundary", seq, dict(position=wall[0], velocity=wall[1] * 0, density=np.ones(6), pressure=np.zeros(6)), time=t)
    ds = open_series(tmp_path)
    assert ds.attrs["solver"] == "sphinxsys" and ds.attrs["source_format"] == "vtp"
    assert ds.attrs["time_source"] == "file"
    np.testing.assert_allclose(ds["time"].values, [0.0, 0.2, 0.4])
    assert int((ds["kind"].values[0] == 0).sum()) == 10 and int((ds["kind"].values[0] == 1).sum()) == 6


def test_mps_basic_types_and_time(tmp_path):
    pos, vel = _set(8)
    types = np.array([1, 1, 1, 1, 2, 2, 3, 0])
    for i in range(2):
        T.write_mps_basic(tmp_path, i, dict(position=pos, velocity=vel, type=types, pressure=np.arange(8.0), number_density=np.ones(8)), time=0.01 * i)
    ds = open_series(tmp_path)
    assert ds.attrs["solver"] == "mps-basic" and ds.attrs["wall_surface_offset_spacings"] == 0.0
    np.testing.assert_allclose(ds["time"].values, [0.0, 0.01])
    np.testing.assert_array_equal(ds["kind"].values[0], [0, 0, 0, 0, 1, 1, 2, 3])  # ghost -> other
    np.testing.assert_array_equal(ds["pressure"].values[1], np.arange(8.0))


def test_polymps_namespace_and_types(tmp_path):
    pos, vel = _set(8)
    T.write_polymps(tmp_path, 4, dict(position=pos, velocity=vel, type=np.array([0, 0, 0, 0, 0, 1, 1, 2]), pressure=np.ones(8)))
    ds = open_series(tmp_path)
    assert ds.attrs["solver"] == "polymps" and ds.attrs["time_source"] == "file_number"
    np.testing.assert_array_equal(ds["kind"].values[0], [0, 0, 0, 0, 0, 1, 1, 2])
    np.testing.assert_allclose(ds["velocity"].values[0], vel[:, :2], atol=1e-6)


def test_unknown_layout_lists_arrays_and_names_the_fix(tmp_path):
    pos, vel = _set(5)
    path = T.write_xml_vtk(tmp_path / "mystery_1.vtu", pos, {"U": vel, "phase": np.zeros(5, np.int32)})
    with pytest.raises(InputError, match=r"mystery_1\.vtu: no known solver layout fits the arrays found \('U'\(3\), "
                       r"'phase'\(1\), components in brackets\); give your own alias table with --schema PATH\.toml "
                       r"\(format of data_schemas/solvers/\*\.toml\), a known one \(--schema dualsphysics\|jax-sph\|"):
        open_snapshot(path)
    case = {"dimension": 2, "kinds": {"field": "phase", "fluid": [0], "wall": [1]}}
    T.write_xml_vtk(tmp_path / "mystery_1.vtu", pos, {"U": vel, "phase": np.r_[0, 0, 0, 1, 1].astype(np.int32)})
    ds = open_snapshot(path, case=case)  # the case's kinds are the fix
    assert ds.attrs["solver"] == "generic"
    np.testing.assert_array_equal(ds["kind"].values[0], [0, 0, 0, 1, 1])


def test_ambiguous_layout_takes_one_says_so_and_schema_overrides(tmp_path):
    """Issue 19.1: a tie between two tables was an error; now the first by name is taken, with one warning
    naming both and --schema (the scores: 4 per required array, 1 per array explained)."""
    pos, vel = _set(5)
    # arrays of both PolyMPS (Velocity, pressure: 2 required + 2 explained = 10) and SPHinXsys
    # (SortedParticle_ID required + 6 explained = 10)
    arrays = {"Velocity": vel, "pressure": np.zeros(5), "SortedParticle_ID": np.arange(5, dtype=np.int32),
              "Density": np.ones(5), "NormalDirection": vel, "VolumetricMeasure": np.ones(5),
              "OriginalID": np.arange(5, dtype=np.int32)}
    tables = load_tables()
    names = list(arrays)
    assert score(tables["polymps"], names, "x.vtu") == score(tables["sphinxsys"], names, "x.vtu") == 10
    path = T.write_xml_vtk(tmp_path / "x_1.vtu", pos, arrays)
    with pytest.warns(UserWarning) as said:
        refs = list_snapshots(path)
    assert refs[0].schema == "polymps"
    assert [str(w.message) for w in said] == [
        f"{path}: the layout fits polymps and sphinxsys equally (score 10; arrays found: 'Velocity'(3), 'pressure'(1), "
        "'SortedParticle_ID'(1), 'Density'(1), 'NormalDirection'(3), 'VolumetricMeasure'(1), 'OriginalID'(1)); "
        "read as polymps; choose with --schema polymps|sphinxsys"]
    with pytest.raises(InputError, match="schema='nope' is not a known solver table; use one of dualsphysics, generic"):
        list_snapshots(path, schema="nope")
    assert list_snapshots(path, schema="sphinxsys")[0].schema == "sphinxsys"


def test_every_table_names_its_solver_and_velocity():
    tables = load_tables()
    expected = {"mpsshear-reference", "dualsphysics", "pysph", "splishsplash", "sphinxsys", "mps-basic", "polymps", "generic"}
    assert expected <= set(tables)
    for name, table in tables.items():
        assert table["fields"]["velocity"], name
        assert 0.0 <= table["wall_surface_offset_spacings"] <= 1.0
