"""The reference solver's writer, read back through mpsshear.io: arrays, times, resume, atomicity."""

import json
import re

import numpy as np
import pytest

from mpsshear.datamodel import case_of
from mpsshear.io import list_snapshots, open_series, open_snapshot
from mpsshear.io.testing import channel_particles
from reference_solver.writer import SeriesWriter, write_case

CASE = {"schema": "mpsshear-case/1", "dimension": 2, "fluid": {"density": 1260.0, "viscosity": 1.412}, "spacing": 0.01}


def _write(folder, times, n_fluid=30):
    writer = SeriesWriter(folder, name="poiseuille", case=CASE)
    sets = []
    for i, t in enumerate(times):
        p = channel_particles(n_fluid + i, seed=i)
        writer.write(t, p["position"], {k: p[k] for k in ("velocity", "kind", "pressure", "particle_id")})
        sets.append(p)
    return writer, sets


def test_round_trip_arrays_and_time_from_file(tmp_path):
    times = [0.0, 0.125, 1.0 / 3.0]
    _, sets = _write(tmp_path, times)
    ds = open_series(tmp_path)
    assert ds.attrs["solver"] == "mpsshear-reference"
    assert ds.attrs["time_source"] == "file"
    np.testing.assert_array_equal(ds["time"].values, times)  # repr() in FieldData: exact round trip
    for i, p in enumerate(sets):
        n = p["position"].shape[0]
        np.testing.assert_array_equal(ds["position"].values[i, :n], p["position"])
        np.testing.assert_array_equal(ds["velocity"].values[i, :n], p["velocity"])
        np.testing.assert_array_equal(ds["kind"].values[i, :n], p["kind"])
        np.testing.assert_array_equal(ds["pressure"].values[i, :n], p["pressure"])
        assert np.all(ds["kind"].values[i, n:] == 3)  # padding is kind 'other'
        assert np.all(np.isnan(ds["position"].values[i, n:]))
    assert case_of(ds)["fluid"]["viscosity"] == 1.412  # case.json beside the files is picked up


def test_time_reaches_reader_from_pvd_without_fielddata(tmp_path):
    times = [0.5, 0.75]
    writer, _ = _write(tmp_path, times)
    for path in tmp_path.glob("*.vtu"):  # strip the inserted FieldData: only the .pvd knows the time
        text = path.read_text()
        path.write_text(re.sub(r"<FieldData>.*?</FieldData>", "", text, flags=re.S))
    ds = open_series(tmp_path / "poiseuille.pvd")
    assert ds.attrs["time_source"] == "pvd"
    np.testing.assert_array_equal(ds["time"].values, times)
    refs = list_snapshots(tmp_path)  # a folder with a .pvd uses it
    assert [r.time for r in refs] == times
    assert writer.last() == (0.75, tmp_path / "poiseuille_0001.vtu")


def test_resume_continues_numbering_and_pvd(tmp_path):
    _write(tmp_path, [0.0, 0.1])
    writer = SeriesWriter(tmp_path, name="poiseuille", case=CASE, resume=True)
    assert writer.last()[0] == 0.1
    p = channel_particles(seed=5)
    path = writer.write(0.2, p["position"], {"velocity": p["velocity"], "kind": p["kind"]})
    assert path.name == "poiseuille_0002.vtu"
    assert [r.time for r in list_snapshots(tmp_path)] == [0.0, 0.1, 0.2]


def test_files_are_complete_and_no_temporaries_left(tmp_path):
    _write(tmp_path, [0.0, 0.1])
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["case.json", "poiseuille.pvd", "poiseuille_0000.vtu", "poiseuille_0001.vtu"]
    assert json.loads((tmp_path / "case.json").read_text()) == CASE
    ds = open_snapshot(tmp_path / "poiseuille_0001.vtu")
    assert ds.attrs["time_source"] == "file" and float(ds["time"][0]) == 0.1
    assert write_case(tmp_path / "sub", {"dimension": 3}).read_text().strip() == '{\n  "dimension": 3\n}'


def test_writer_rejects_bad_shapes(tmp_path):
    writer = SeriesWriter(tmp_path, name="x", case=CASE)
    with pytest.raises(ValueError, match=r"\(N, 2\) or \(N, 3\)"):
        writer.write(0.0, np.zeros((4, 4)), {})
    with pytest.raises(ValueError, match="'velocity' has 3 rows for 4 particles"):
        writer.write(0.0, np.zeros((4, 2)), {"velocity": np.zeros((3, 2))})
