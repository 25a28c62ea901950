"""Bad input: each case raises our exception with one sentence (file, field, fix), or is kept
and reported; from the CLI, exit status 2 and one line without a traceback."""

import json

import numpy as np
import pytest

from mpsshear import cli
from mpsshear.errors import InputError
from mpsshear.io import iter_snapshots, open_series, open_snapshot
from mpsshear.io.testing import channel_particles, write_legacy_vtk, write_xml_vtk
from reference_solver.writer import SeriesWriter

CASE = {"dimension": 2}


def _series(folder, n=3, dim=2):
    writer = SeriesWriter(folder, name="s", case={"dimension": dim})
    for i in range(n):
        p = channel_particles(20, 6, 4, dim=dim, seed=i)
        writer.write(0.1 * i, p["position"], {k: p[k] for k in ("velocity", "kind", "pressure")})
    return sorted(folder.glob("s_*.vtu"))


def _one_line(message: str) -> bool:
    return "\n" not in message and message.count("; ") >= 1


def test_missing_path(tmp_path):
    with pytest.raises(InputError, match=r"nope: no such file or folder; check the path") as info:
        open_series(tmp_path / "nope")
    assert _one_line(str(info.value))


def test_empty_folder(tmp_path):
    (tmp_path / "notes.txt").write_text("not a snapshot")
    with pytest.raises(InputError, match=r"the folder holds no snapshot files \(.vtk, .vtp, .vtu, .pvd\)"):
        open_series(tmp_path)


@pytest.mark.parametrize("content", [b"", b"hello, this is not VTK at all\n", bytes(range(256)) * 8])
@pytest.mark.parametrize("ext", ["vtu", "vtp", "vtk"])
def test_garbage_or_empty_file(tmp_path, ext, content):
    path = tmp_path / f"bad_1.{ext}"
    path.write_bytes(content)
    with pytest.raises(InputError) as info:
        open_snapshot(path)
    message = str(info.value)
    assert message.startswith(str(path)) and _one_line(message)
    assert "re-export" in message


def test_truncated_files_become_our_error_not_sys_exit(tmp_path):
    """meshio calls sys.exit on a truncated VTU; the reader turns that into InputError."""
    paths = _series(tmp_path, n=1)
    data = paths[0].read_bytes()
    paths[0].write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError, match=r"s_0000\.vtu: the file does not end with </VTKFile>, so it was cut short; re-export it$"):
        open_snapshot(paths[0])
    p = channel_particles(seed=1)
    legacy = write_legacy_vtk(tmp_path / "t_1.vtk", np.c_[p["position"], np.zeros(len(p["kind"]))],
                              {"velocity": np.zeros((len(p["kind"]), 3), np.float32), "kind": p["kind"]})
    legacy.write_bytes(legacy.read_bytes()[:400])
    with pytest.raises(InputError, match=r"t_1\.vtk: the file is truncated inside POINTS \(168 float values declared, "
                       r"314 of 672 bytes present\); re-export it$"):
        open_snapshot(legacy)


def test_one_damaged_file_among_many_is_skipped_and_listed(tmp_path):
    paths = _series(tmp_path, n=4)
    paths[2].write_bytes(paths[2].read_bytes()[:300])
    with pytest.warns(UserWarning, match=r"snapshot skipped: .*s_0002\.vtu"):
        ds = open_series(tmp_path)
    assert ds.sizes["time"] == 3
    np.testing.assert_allclose(ds["time"].values, [0.0, 0.1, 0.3])
    assert len(ds.attrs["skipped"]) == 1 and ds.attrs["skipped"][0].startswith(str(paths[2]) + ": ")
    with pytest.warns(UserWarning):
        seen = [d.attrs["skipped"] for d in iter_snapshots(tmp_path)]
    assert [len(s) for s in seen] == [0, 0, 1]


def test_all_damaged_is_an_error(tmp_path):
    for path in _series(tmp_path, n=2):
        path.write_text("garbage")
    with pytest.warns(UserWarning), pytest.raises(InputError, match=r"none of the 2 snapshots can be read; the first fails with: .*s_0000\.vtu"):
        open_series(tmp_path)


def test_no_velocity_array(tmp_path):
    p = channel_particles(seed=0)
    path = write_xml_vtk(tmp_path / "a_1.vtu", np.c_[p["position"], np.zeros(len(p["kind"]))], {"kind": p["kind"], "pressure": p["pressure"]})
    with pytest.raises(InputError, match=r"a_1\.vtu: no velocity array \(looked for 'velocity'; arrays found: kind\(1\), pressure\(1\)\); export the velocity vector"):
        open_snapshot(path, schema="mpsshear-reference")


def test_velocity_magnitude_only(tmp_path):
    p = channel_particles(seed=0)
    n = len(p["kind"])
    path = write_xml_vtk(tmp_path / "output00001.vtu", np.c_[p["position"], np.zeros(n)],
                         {"ParticleType": p["kind"], "Velocity": np.linalg.norm(p["velocity"], axis=1), "pressure": p["pressure"]})
    with pytest.raises(InputError, match=r"the velocity array 'Velocity' has 1 component \(a magnitude, not a vector\)"):
        open_snapshot(path)


@pytest.mark.parametrize("missing,kind_values", [("fluid", [1, 2]), ("wall", [0, 2])])
def test_no_fluid_or_no_wall(tmp_path, missing, kind_values):
    p = channel_particles(seed=0)
    kind = np.resize(np.array(kind_values, np.int32), len(p["kind"]))
    path = write_xml_vtk(tmp_path / "b_1.vtu", np.c_[p["position"], np.zeros(len(kind))], {"velocity": np.c_[p["velocity"], np.zeros(len(kind))], "kind": kind})
    with pytest.raises(InputError, match=rf"b_1\.vtu: no {missing} particles \(kinds found: .*\); include the {missing} files"):
        open_snapshot(path)


def test_zero_particles(tmp_path):
    path = write_xml_vtk(tmp_path / "c_1.vtu", np.zeros((0, 3)), {"velocity": np.zeros((0, 3)), "kind": np.zeros(0, np.int32)})
    with pytest.raises(InputError, match=r"c_1\.vtu: the snapshot holds 0 particles; check the export"):
        open_snapshot(path)


def test_nan_and_inf_are_kept_counted_and_reported(tmp_path, capsys, monkeypatch):
    p = channel_particles(seed=3)
    n = len(p["kind"])
    vel = np.c_[p["velocity"], np.zeros(n)]
    vel[0, 0], vel[1, 1], vel[2, 0] = np.nan, np.inf, -np.inf
    pressure = p["pressure"].copy()
    pressure[5] = np.nan
    path = write_xml_vtk(tmp_path / "d_1.vtu", np.c_[p["position"], np.zeros(n)], {"velocity": vel, "kind": p["kind"], "pressure": pressure})
    with pytest.warns(UserWarning, match=r"NaN/inf values kept: \{'velocity': 3, 'pressure': 1\}"):
        ds = open_snapshot(path)
    assert json.loads(ds.attrs["nonfinite_counts"]) == {"velocity": 3, "pressure": 1}
    assert np.isnan(ds["velocity"].values[0, 0, 0]) and np.isposinf(ds["velocity"].values[0, 1, 1])
    monkeypatch.setattr(cli, "SUBCOMMANDS", {"info": cli.SUBCOMMANDS["info"]})
    assert cli.main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "non-finite: velocity: 1 NaN, 2 inf; pressure: 1 NaN" in out


def test_2d_and_3d_mixed_in_one_series(tmp_path):
    for i, dim in enumerate((2, 2, 3)):
        p = channel_particles(seed=i, dim=dim)
        n = len(p["kind"])
        pos = np.c_[p["position"], np.zeros(n)] if dim == 2 else p["position"]
        vel = np.c_[p["velocity"], np.zeros(n)] if dim == 2 else p["velocity"]
        write_xml_vtk(tmp_path / f"m_{i}.vtu", pos, {"velocity": vel, "kind": p["kind"]})
    with pytest.raises(InputError, match=r"m_2\.vtu: the snapshot is 3D but .*m_0\.vtu is 2D; keep one dimension per series"):
        open_series(tmp_path)


def test_cli_reports_one_line_and_exit_status_2(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cli, "SUBCOMMANDS", {"info": cli.SUBCOMMANDS["info"]})
    assert cli.main(["info", str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("mpsshear info: error: ") and "no such file or folder; check the path" in err
    (tmp_path / "bad_1.vtu").write_text("garbage")
    assert cli.main(["info", str(tmp_path / "bad_1.vtu")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "damaged" in err


def test_cli_info_describes_a_series(tmp_path, capsys, monkeypatch):
    _series(tmp_path, n=3)
    monkeypatch.setattr(cli, "SUBCOMMANDS", {"info": cli.SUBCOMMANDS["info"]})
    assert cli.main(["info", str(tmp_path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    text = "\n".join(lines)
    assert "format:     vtu" in text and "solver:     mpsshear-reference" in text
    assert "snapshots:  3 of 3 listed" in text and "time:       0 .. 0.2 s (from file)" in text
    assert "particles:  30 per snapshot: fluid 20, wall 6, dummy 4, other 0" in text
    assert "velocity (30, 2) float64" in text and "non-finite: none" in text
