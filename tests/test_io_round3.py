"""Issue 19 (items 1, 2, 3, 4, 6), each case as it was found first: a PySPH-like VTU claimed by the
SPlisHSPlasH table (type ignored, "no wall particles"); a correct plane flagged surface_offset with advice
that would make it wrong; a truncated first snapshot sinking a folder of 14; DualSPHysics 5.0/5.4 Run.out
times not read; the command line's warnings hidden by PYTHONWARNINGS=ignore."""

import json
import os
import re
import subprocess
import sys
import warnings

import numpy as np
import pytest
import xarray as xr

import mpsshear
from mpsshear import analytic, cli, synthetic
from mpsshear.datamodel import case_of
from mpsshear.errors import InputError
from mpsshear.estimators import status as st
from mpsshear.io import info as info_module
from mpsshear.io import list_snapshots, open_series, solvers
from mpsshear.io import testing as T
from mpsshear.io import wall_offset

from test_io_census import _dualsphysics_run

RESOLUTION = 20  # H / spacing
STRIP = 60  # spacings along x
SPACING = 0.2 / RESOLUTION
DT = 0.5  # [s] between snapshots of the start-up flow
TOL_FINAL = 0.02  # the "within 2 % of the exact" (measured -0.47 % on 14 snapshots)


def _pysph_like(folder, n=14, *, cut_first=None, times=None):
    """The issue's input: ``n`` snapshots of a start-up Poiseuille channel (glycerin, accel 0.5 m s-2,
    H = 0.2 m) as VTU with velocity, pressure, density, mass, smoothing_length, particle_volume,
    type (0 fluid / 1 wall), id; the wall rows start half a spacing inside the walls; a .pvd. With
    ``cut_first`` the first file keeps only that fraction of its bytes; ``times`` [s] replace the
    default ``DT, 2 DT, ... n DT``."""
    folder.mkdir(parents=True, exist_ok=True)
    entries = []
    for k, t in enumerate(DT * np.arange(1, n + 1) if times is None else times):
        ds = synthetic.poiseuille_channel(RESOLUTION, t=t, wall_style="sph", strip_length=STRIP * SPACING)
        zeros = np.zeros((ds.sizes["particle"], 1))
        kind = ds["kind"].values[0]
        path = T.write_sph_typed(folder, "channel", k, {
            "position": np.hstack([ds["position"].values[0], zeros]), "velocity": np.hstack([ds["velocity"].values[0], zeros]),
            "type": (kind != 0).astype(int), "density": np.full(len(kind), 1260.0), "spacing": SPACING})
        entries.append((t, path.name))
    T.write_pvd(folder / "channel.pvd", entries)
    if cut_first is not None:
        first = folder / entries[0][1]
        data = first.read_bytes()
        first.write_bytes(data[: int(len(data) * cut_first)])
    return folder


# ------------------------------------------------------------------------------- 1. the table by evidence
def test_pysph_like_vtu_is_typed_by_its_type_array_not_claimed_by_splishsplash(tmp_path):
    """Found: SPlisHSPlasH's table (all_of id, any_of velocity...) took the file, ignored `type`, made all
    particles fluid and analysis stopped with "no wall particles"."""
    folder = _pysph_like(tmp_path / "run", n=1)
    names = ["velocity", "pressure", "density", "mass", "smoothing_length", "particle_volume", "type", "id"]
    ranked = {c.name: c for c in solvers.rank_tables(names, "channel_0000.vtu")}
    assert ranked["splishsplash"].score == 0 and ranked["splishsplash"].why == "ignores the kind-like array 'type'"
    assert ranked["sph-typed"].score == 4 + 8 + 2  # required 'type', 8 arrays explained, its kind array
    ds = open_series(folder)
    assert ds.attrs["solver"] == "sph-typed"
    kind = ds["kind"].values[0]
    n_wall = 2 * 3 * STRIP  # three rows per wall
    assert int((kind == 1).sum()) == n_wall and int((kind == 0).sum()) == kind.size - n_wall


def test_a_kind_like_array_no_table_reads_is_named_in_the_error(tmp_path):
    pos = np.column_stack([np.arange(5.0), np.zeros(5), np.zeros(5)])
    path = T.write_xml_vtk(tmp_path / "p_1.vtu", pos, {"velocity": pos, "id": np.arange(5, dtype=np.int32),
                                                       "ptype": np.zeros(5, np.int32)})
    with pytest.raises(InputError) as error:
        list_snapshots(path)
    assert str(error.value) == (
        f"{path}: the array 'ptype' looks like the particle kinds, but no known solver table reads it (arrays found: "
        "'velocity'(3), 'id'(1), 'ptype'(1)); name its codes with --kinds ptype:fluid=C,wall=C (or the case's "
        "'kinds'), or give your own alias table with --schema PATH.toml")


def test_info_prints_the_winner_and_why(tmp_path, capsys):
    folder = _pysph_like(tmp_path / "run", n=1)
    assert cli.main(["info", str(folder)]) == 0
    out = capsys.readouterr().out
    assert ("chosen:     sph-typed (score 14: explains 8 of 8 arrays; required 'type' present; kind array 'type'); "
            "out, as they ignore the kind-like array 'type': pysph, splishsplash") in out.splitlines()


def test_done_when_only_viscosity_and_density_both_walls_from_type_within_2_percent(tmp_path):
    """At the end of the issue's 14 snapshots (t = 7 s; earlier, the start-up layer is a few spacings thick)."""
    t_final = 14 * DT
    folder = _pysph_like(tmp_path / "run", times=[t_final - DT, t_final])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = mpsshear.analyze(folder, case_overrides={"fluid": {"viscosity": 1.412, "density": 1260.0}}, write=False)
    exact = abs(analytic.wall_shear_stress(case_of(synthetic.poiseuille_channel(RESOLUTION)), "bottom", t_final))
    final = res.sel(time=t_final)
    bodies = final["wall_body"].values
    assert sorted(set(bodies)) == ["wall0", "wall1"]
    for body in ("wall0", "wall1"):
        tau = np.abs(final["wall_shear_stress"].values[bodies == body])
        assert len(tau) == STRIP  # the facing row of each wall
        assert abs(tau.mean() / exact - 1) < TOL_FINAL, (body, tau.mean(), exact)
    assert (final["status"].values < st.FAILED).all()


# ------------------------------------------------------------------------------- 2. the row offset measured
def test_judge_both_conventions_flag_between_refuse_a_row_off():
    s = 0.01
    assert wall_offset.judge(-0.5 * s, s, 0.5).verdict == "ok"
    assert wall_offset.judge(-0.5 * s, s, 0.0).verdict == "other_convention"
    assert wall_offset.judge(0.0, s, 0.5).verdict == "other_convention"
    assert wall_offset.judge(-0.09 * s, s, 0.0).verdict == "ok"
    flagged = wall_offset.judge(-0.3 * s, s, 0.0)
    assert flagged.verdict == "flag" and flagged.shift == pytest.approx(-0.3 * s)
    assert wall_offset.judge(-0.25 * s, s, 0.5).verdict == "flag"
    assert wall_offset.judge(-0.8 * s, s, 0.0).verdict == "refuse"  # dummy rows taken as the wall
    assert wall_offset.judge(0.5 * s, s, 0.5).verdict == "refuse"  # a plane one spacing off


def _case_json(folder, *, bottom_y=0.0, top_y=0.2):
    case = {"schema": "mpsshear-case/1", "dimension": 2, "fluid": {"density": 1260.0, "viscosity": 1.412},
            "periodic": {"x": [0.0, STRIP * SPACING]}, "kinds": {"field": "type", "fluid": [0], "wall": [1]},
            "walls": [{"name": "bottom", "surface": {"plane": {"point": [0.0, bottom_y], "normal": [0.0, 1.0]}}},
                      {"name": "top", "surface": {"plane": {"point": [0.0, top_y], "normal": [0.0, -1.0]}}}],
            "body_force": [0.5, 0.0], "reference": {"flow": "poiseuille", "accel": 0.5, "height": 0.2}}
    (folder / "case.json").write_text(json.dumps(case))


@pytest.mark.parametrize("schema", [None, "splishsplash"])
def test_with_its_case_no_surface_offset_and_no_advice_to_move_a_correct_plane(tmp_path, schema):
    """Found (the SPlisHSPlasH table, offset 0 assumed): every wall point surface_offset, n_ok 0, advice
    "move the plane's point to [0.0, -0.005]". The half-spacing rows are a convention: used as such."""
    folder = _pysph_like(tmp_path / "run", times=[14 * DT])
    _case_json(folder)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = mpsshear.analyze(folder, schema=schema, write=False)
    said = [str(w.message) for w in caught]
    assert not [m for m in said if "move the plane" in m or "surface_offset" in m], said
    ok = float(np.mean(res["status"].values == st.OK))
    assert ok >= 0.9, ok
    exact = abs(analytic.wall_shear_stress(case_of(synthetic.poiseuille_channel(RESOLUTION)), "bottom", 14 * DT))
    assert abs(np.abs(res["wall_shear_stress"].values).mean() / exact - 1) < TOL_FINAL


@pytest.mark.parametrize("wall_style, shift", [("mps", 0.3), ("mps", -0.3), ("sph", 0.25), ("sph", -0.2)])
def test_the_advice_applied_gives_the_exact_answer(wall_style, shift):
    """A plane off both conventions is flagged with a move; made, the estimate is the exact steady
    Poiseuille wall shear (the quadratic is exact; the advised point is rounded to 1e-6 m, which moves
    tau by at most 1e-6 m x |d tau/dy| / tau = 1e-6 x 10 m-1: 1e-5 relative)."""
    ds = synthetic.poiseuille_channel(10, wall_style=wall_style)
    case = case_of(ds)
    case["walls"][0]["surface"]["plane"]["point"][1] += shift * case["spacing"]
    moved = ds.copy()
    moved.attrs = dict(ds.attrs, case=json.dumps(case))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = mpsshear.wall_shear(moved)
    advice = [str(w.message) for w in caught if "flagged surface_offset" in str(w.message)]
    assert len(advice) == 1, [str(w.message) for w in caught]
    body = res["body"].values[0]
    assert (res["status"].values[0][body == "bottom"] == st.SURFACE_OFFSET).all()
    point = json.loads(re.search(r"move the plane's point to (\[[^\]]*\])", advice[0]).group(1))
    case["walls"][0]["surface"]["plane"]["point"] = point
    fixed = ds.copy()
    fixed.attrs = dict(ds.attrs, case=json.dumps(case))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        again = mpsshear.wall_shear(fixed)
    assert not [w for w in caught if "surface_offset" in str(w.message)]
    bottom = again["body"].values[0] == "bottom"
    assert (again["status"].values[0][bottom] != st.SURFACE_OFFSET).all()
    exact = analytic.wall_shear_stress(case_of(ds), "bottom", np.inf)
    np.testing.assert_allclose(again["wall_shear_stress"].values[0][bottom], exact, rtol=1e-5)


# ------------------------------------------------------------------------------- 3. each file judged alone
@pytest.mark.parametrize("cut", [0.1, 0.5])
def test_a_truncated_first_snapshot_is_named_and_skipped_the_13_others_analysed(tmp_path, cut, capsys):
    """Found (cut inside the points): the folder's one stream was judged by its first file, a "mesh",
    and all 14 set aside; analyze said "no snapshots found", info an IndexError in io/series.py.
    Cut inside the point data: the first file's partial names fitted no table and stopped the listing."""
    folder = _pysph_like(tmp_path / "run", cut_first=cut)
    first = folder / "channel_0000.vtu"
    assert cli.main(["info", str(folder)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "snapshots:  13 of 14 listed, 1 skipped (13 good)" in out
    assert f"skipped:    {first}: the file does not end with </VTKFile>, so it was cut short; re-export it" in out
    if cut == 0.5:
        return  # the analysis below is the same for both cuts
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = mpsshear.analyze(folder, case_overrides={"fluid": {"viscosity": 1.412, "density": 1260.0}},
                               write=False, quiet=True)
    assert res.sizes["time"] == 13
    np.testing.assert_allclose(res["time"].values, DT * np.arange(2, 15))
    assert json.loads(res.attrs["skipped"]) == [
        f"{first}: the file does not end with </VTKFile>, so it was cut short; re-export it"]


def test_a_folder_of_meshes_only_is_one_line_not_an_index_error(tmp_path):
    for frame in range(2):
        T.write_rigid_body_mesh(tmp_path, 0, frame)
    with pytest.raises(InputError) as error, pytest.warns(UserWarning, match="set aside"):
        list(mpsshear.io.iter_snapshots(tmp_path))
    assert str(error.value).startswith(f"{tmp_path}: no snapshots to read (set aside: rb_data_0_0.vtk (no point data")


# ------------------------------------------------------------------------------- 4. DualSPHysics Run.out
RUN_OUT_5_0 = """\
Part_0000        30 particles successfully stored

PART       PartTime      TotalSteps    Steps    Time/Sec   Finish time
=========  ============  ============  =======  =========  ===================
Part_0001      0.020003          1768     1768     213.50  16-12-2026 14:32:37
Part_0002      0.040001          3540     1772     213.50  16-12-2026 14:32:39
"""


def test_run_out_5_0_rows_give_the_times(tmp_path):
    """Found: rows ``Part_0001 ...`` were not read (only ``00001 ...``): times 0, 1, 2 from the file numbers."""
    particles = _dualsphysics_run(tmp_path / "Case_out")
    (tmp_path / "Case_out" / "Run.out").write_text(RUN_OUT_5_0)
    ds = open_series(particles)
    assert ds.attrs["time_source"] == "run_log"
    np.testing.assert_array_equal(ds["time"].values, [0.0, 0.020003, 0.040001])


def test_run_out_5_4_rows_with_particles_cells_and_thousands_separators(tmp_path):
    particles = _dualsphysics_run(tmp_path / "Case_out")
    text = T.run_out_5_4([(1, 0.020003, 1768), (2, 0.040001, 1772)], particles=1550, cells=12345)
    assert "Part_0001     0.020003        1,550      12,345         1,768    1,768" in text
    (tmp_path / "Case_out" / "Run.out").write_text(text)
    ds = open_series(particles)
    assert ds.attrs["time_source"] == "run_log"
    np.testing.assert_array_equal(ds["time"].values, [0.0, 0.020003, 0.040001])
    (tmp_path / "Case_out" / "Run.out").write_text(T.run_out_5_0([(1, 0.020003, 1768), (2, 0.040001, 1772)]))
    np.testing.assert_array_equal(open_series(particles)["time"].values, [0.0, 0.020003, 0.040001])


# ------------------------------------------------------------------------------- 6. messages, not warnings
def _folder_with_a_mesh(tmp_path):
    folder = _pysph_like(tmp_path / "run", n=1)
    (folder / "channel.pvd").unlink()
    T.write_rigid_body_mesh(folder, 0, 0)  # set aside: a message to the user
    return folder


def test_info_says_its_messages_on_stderr_whatever_the_warnings_filter(tmp_path, capsys):
    folder = _folder_with_a_mesh(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert cli.main(["info", str(folder)]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err == [f"mpsshear: warning: {folder}: set aside, not read as snapshots: rb_data_0_*.vtk "
                   "(1 file: no point data (a mesh or other output, not particles))"]


def test_pythonwarnings_ignore_in_the_environment_keeps_the_command_line_messages(tmp_path):
    """Found: with PYTHONWARNINGS=ignore (batch scripts) the console lost them (report.md kept them)."""
    folder = _folder_with_a_mesh(tmp_path)
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    run = subprocess.run([sys.executable, "-m", "mpsshear.cli", "info", str(folder)], capture_output=True, text=True,
                         timeout=120, env=env)
    assert run.returncode == 0, run.stderr
    assert run.stderr.splitlines() == [f"mpsshear: warning: {folder}: set aside, not read as snapshots: rb_data_0_*.vtk "
                                       "(1 file: no point data (a mesh or other output, not particles))"]


def test_the_api_still_warns(tmp_path):
    folder = _folder_with_a_mesh(tmp_path)
    with pytest.warns(UserWarning, match="set aside, not read as snapshots: rb_data_0_"):
        info_module.describe(folder)
