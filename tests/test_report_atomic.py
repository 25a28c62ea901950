"""Atomic writers, the run folder (clean re-runs, interrupted runs), netCDF-safe attrs, progress."""

import json
import os

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from mpsshear import progress
from mpsshear.report import atomic


def test_atomic_write_leaves_no_temp_and_keeps_old_file_on_error(tmp_path):
    target = tmp_path / "a.txt"
    atomic.write_text(target, "first")
    with pytest.raises(RuntimeError):
        with atomic.atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("boom")
    assert target.read_text() == "first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]


def test_run_folder_commit_replaces_previous_run_and_removes_its_stale_files(tmp_path):
    out = tmp_path / "out"
    with atomic.RunFolder(out) as run:
        atomic.write_text(run.path("a.txt"), "1")
        atomic.write_text(run.path("old.txt"), "1")
        run.commit({"run": 1})
    assert atomic.read_marker(out)["files"] == ["a.txt", "old.txt"]
    (out / "user-notes.txt").write_text("mine")  # not ours: must survive
    with atomic.RunFolder(out) as run:
        atomic.write_text(run.path("a.txt"), "2")
        atomic.write_text(run.path("sub/b.txt"), "2")
        run.commit({"run": 2})
    marker = atomic.read_marker(out)
    assert marker["run"] == 2 and marker["files"] == ["a.txt", "sub/b.txt"]
    assert (out / "a.txt").read_text() == "2"
    assert not (out / "old.txt").exists()
    assert (out / "user-notes.txt").read_text() == "mine"
    assert not list(out.glob(".staging-*"))


def test_interrupted_run_leaves_previous_outputs_untouched(tmp_path):
    out = tmp_path / "out"
    with atomic.RunFolder(out) as run:
        atomic.write_text(run.path("a.txt"), "good")
        run.commit()
    with pytest.raises(KeyboardInterrupt):
        with atomic.RunFolder(out) as run:
            atomic.write_text(run.path("a.txt"), "new but unfinished")
            raise KeyboardInterrupt
    assert (out / "a.txt").read_text() == "good"
    assert atomic.read_marker(out)["files"] == ["a.txt"]
    assert sorted(p.name for p in out.iterdir()) == ["a.txt", atomic.MARKER]


def test_marker_of_an_incomplete_folder_is_none(tmp_path):
    assert atomic.read_marker(tmp_path) is None
    (tmp_path / atomic.MARKER).write_text(json.dumps({"complete": True, "files": ["missing.csv"]}))
    assert atomic.read_marker(tmp_path) is None


def test_stale_staging_of_a_dead_process_is_cleaned(tmp_path):
    stale = tmp_path / ".staging-999999999"
    stale.mkdir()
    (stale / "x").write_text("x")
    atomic.clean_stale_staging(tmp_path, alive=lambda pid: False)
    assert not stale.exists()


def test_netcdf_round_trip_with_awkward_attrs(tmp_path):
    ds = xr.Dataset({"tau": (("time", "wall"), np.arange(6.0).reshape(2, 3), {"units": "Pa", "ok": True})},
                    coords={"time": [0.0, 1.0]})
    ds["body"] = (("time", "wall"), np.array([["a", "b", ""], ["a", "b", "c"]]))
    ds.attrs.update(case={"fluid": {"viscosity": 1.0}}, skipped=["f.vtu: damaged"], nothing=None, radius=0.1,
                    values=[1, 2, 3])
    atomic.write_netcdf(tmp_path / "r.nc", ds)
    assert (tmp_path / "r.nc").read_bytes()[:4] == b"\x89HDF"  # NetCDF-4 (HDF5), through h5netcdf
    back = atomic.read_netcdf(tmp_path / "r.nc")
    np.testing.assert_array_equal(back["tau"].values, ds["tau"].values)
    assert back["body"].values.tolist() == [["a", "b", ""], ["a", "b", "c"]]
    assert json.loads(back.attrs["case"]) == {"fluid": {"viscosity": 1.0}}
    assert json.loads(back.attrs["skipped"]) == ["f.vtu: damaged"]
    assert "nothing" not in back.attrs and back.attrs["radius"] == 0.1
    assert back["tau"].attrs["ok"] == 1
    np.testing.assert_array_equal(back.attrs["values"], [1, 2, 3])


def test_csv_round_trip_keeps_full_precision(tmp_path):
    frame = pd.DataFrame({"time": [0.1, 0.2], "x": [1 / 3, 2e-9]})
    atomic.write_csv(tmp_path / "t.csv", frame)
    back = pd.read_csv(tmp_path / "t.csv")
    np.testing.assert_allclose(back["x"], frame["x"], rtol=1e-9)


def test_progress_is_quiet_when_asked_or_not_a_terminal(monkeypatch):
    monkeypatch.setattr(progress, "_QUIET", False)
    assert list(progress.progress(range(3))) == [0, 1, 2]
    assert progress.enabled() is False  # pytest captures stderr: not a terminal

    class Tty:
        def isatty(self):
            return True

        def write(self, s):
            pass

        def flush(self):
            pass

    monkeypatch.setattr("sys.stderr", Tty())
    monkeypatch.delenv("MPSSHEAR_QUIET", raising=False)
    assert progress.enabled() is True
    assert progress.set_quiet(True) is False
    assert progress.enabled() is False
    assert progress.set_quiet(False) is True
    monkeypatch.setenv("MPSSHEAR_QUIET", "1")
    assert progress.enabled() is False
    assert list(progress.progress(range(2), quiet=True)) == [0, 1]
