"""`analyze` outputs and corners: ParaView files, region, --out problems and the folder lock,
quiet, exit statuses, reference walls from the declared walls, the default output folder."""

import json
import os
import shutil
import subprocess
import sys
import warnings

import numpy as np
import pandas as pd
import pytest

import mpsshear
from mpsshear import synthetic
from mpsshear.analysis.outputs import default_out
from mpsshear.analysis.reference import place_reference
from mpsshear.analysis.tables import signed_magnitude
from mpsshear.cli import main as cli_main
from mpsshear.errors import CaseError, InputError
from mpsshear.report import atomic

from test_analyze import CASE_FLAGS, poiseuille_snapshots, write_series


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return write_series(tmp_path_factory.mktemp("outs") / "run", poiseuille_snapshots(times=(2.0, 4.0)))


def quiet_analyze(*args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return mpsshear.analyze(*args, **kwargs)


def _cli(argv, capsys):
    code = cli_main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


# ---------------------------------------------------------------------------------------------- ParaView

def _read_pvd(path):
    import pyvista as pv

    reader = pv.get_reader(str(path))
    meshes = []
    for t in reader.time_values:
        reader.set_active_time_value(t)
        meshes.append(reader.read()[0])
    return reader.time_values, meshes


@pytest.mark.parametrize("dimension", [2, 3])
def test_pvd_and_vtp_read_back_equal_shear_nc(tmp_path, dimension):
    if dimension == 2:
        run = write_series(tmp_path / "run", poiseuille_snapshots(times=(2.0, 4.0)))
    else:
        run = write_series(tmp_path / "run", [synthetic.poiseuille_channel(8, t=t, dimension=3, depth_layers=2)
                                              for t in (4.0, 8.0)])
    quiet_analyze(run, out=tmp_path / "out", figures=False)
    nc = atomic.read_netcdf(tmp_path / "out" / "shear.nc")
    times, meshes = _read_pvd(tmp_path / "out" / "shear.pvd")
    np.testing.assert_array_equal(times, nc["time"].values)
    for i, mesh in enumerate(meshes):
        snap = nc.isel(time=i)
        real = snap["wall_body"].values.astype(str) != ""
        names = list(mesh.field_data["body_names"])
        assert [names[k] for k in mesh["body_id"]] == snap["wall_body"].values[real].tolist()
        np.testing.assert_array_equal(mesh.points[:, :dimension], snap["position"].values[real])
        for name in ("wall_shear_stress", "shear_rate", "status", "std_error", "surface_element", "particle"):
            np.testing.assert_array_equal(mesh[name], snap[name].values[real], err_msg=name)
        np.testing.assert_array_equal(mesh["normal"][:, :dimension], snap["normal"].values[real])
        tau = snap["wall_shear_stress"].values[real]
        magnitude = np.abs(tau) if dimension == 2 else np.linalg.norm(tau, axis=-1)
        np.testing.assert_array_equal(mesh["wall_shear_stress_magnitude"], magnitude)
        assert mesh["wall_shear_stress"].shape == ((len(tau),) if dimension == 2 else (len(tau), 3))
    assert "shear.pvd" in atomic.read_marker(tmp_path / "out")["files"]


# ---------------------------------------------------------------------------------------------- region

def test_region_restricts_summary_errors_and_drag_not_shear_nc(run_dir, tmp_path):
    whole = quiet_analyze(run_dir, out=tmp_path / "all", figures=False)
    part = quiet_analyze(run_dir, out=tmp_path / "part", figures=False, region={"x": (0.04, 0.1)})
    assert part.sizes["wall"] == whole.sizes["wall"]  # per-particle results cover every wall
    x = part["position"].values[..., 0]
    inside = (x >= 0.04) & (x <= 0.1)
    summary = pd.read_csv(tmp_path / "part" / "summary.csv")
    bottom = summary[summary["body"] == "bottom"].iloc[0]
    is_bottom = part["wall_body"].values[0] == "bottom"
    assert bottom["n_wall"] == (inside[0] & is_bottom).sum() == 6  # x = 0.045 ... 0.095
    tau = part["wall_shear_stress"].values[0]
    assert bottom["wall_shear_stress_mean"] == pytest.approx(tau[inside[0] & is_bottom].mean(), rel=1e-9)  # CSV: 10 digits
    element = part["surface_element"].values[0]
    assert bottom["drag_force_x"] == pytest.approx((tau * element)[inside[0] & is_bottom].sum(), rel=1e-9)
    assert bottom["region_fraction"] == pytest.approx(6 / 16)
    errors = pd.read_csv(tmp_path / "part" / "errors.csv")
    drag = errors[(errors["quantity"] == "drag_force_x") & (errors["body"] == "bottom")]
    # the analytic drag is that of the 6/16 of the wall inside the region: the same error as the stress's
    stress = errors[(errors["quantity"] == "wall_shear_stress") & (errors["body"] == "bottom")]
    np.testing.assert_allclose(drag["relative_error"].values, stress["relative_error"].values, rtol=1e-6)
    assert json.loads(atomic.read_netcdf(tmp_path / "part" / "shear.nc").attrs["region"]) == {"x": [0.04, 0.1]}
    assert "region: x=0.04:0.1" in (tmp_path / "part" / "report.md").read_text()
    _, meshes = _read_pvd(tmp_path / "part" / "shear.pvd")
    np.testing.assert_array_equal(meshes[0]["in_region"], inside[0][part["wall_body"].values[0] != ""])


def test_region_errors_are_one_line_exit_2(run_dir, tmp_path, capsys):
    code, _, err = _cli(["analyze", str(run_dir), "--out", str(tmp_path / "o"), "--region", "x=4"], capsys)
    assert code == 2 and err == ("mpsshear analyze: error: --region 'x=4': expected AXIS=LO:HI[,AXIS=LO:HI] with "
                                 "AXIS x, y or z and LO < HI in m, e.g. x=4:7.5,y=0:1\n")
    code, _, err = _cli(["analyze", str(run_dir), "--out", str(tmp_path / "o"), "--region", "x=4:7.5"], capsys)
    assert code == 2 and err.startswith("mpsshear analyze: error: region x=4:7.5 contains no wall point "
                                        "(the wall points span x 0.005..0.155, y 0..0.2)")
    assert err.count("\n") == 1
    with pytest.raises(InputError, match="axis 'z' is not an axis of the data"):
        quiet_analyze(run_dir, write=False, region={"z": (0, 1)})


# ---------------------------------------------------------------------------------------------- --out and the lock

def test_out_problems_are_one_line_exit_2(run_dir, tmp_path, capsys):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    cases = {
        str(a_file): f"mpsshear analyze: error: --out {a_file}: is a file, not a folder; give a folder (new, or one "
                     "of an earlier analysis)\n",
        str(a_file / "sub"): f"mpsshear analyze: error: --out {a_file / 'sub'}: {a_file} is a file, so no folder can "
                             "be made under it; give another --out\n",
        "": "mpsshear analyze: error: --out '': give an output folder (or leave --out out for "
            "./mpsshear-out/<name of PATH>)\n",
    }
    for out, message in cases.items():
        code, _, err = _cli(["analyze", str(run_dir), "--out", out, "--quiet"], capsys)
        assert (code, err) == (2, message)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes everywhere")
def test_unwritable_out_is_one_line_exit_2(run_dir, tmp_path, capsys):
    locked = tmp_path / "ro"
    locked.mkdir(mode=0o500)
    code, _, err = _cli(["analyze", str(run_dir), "--out", str(locked / "x"), "--quiet"], capsys)
    assert code == 2 and err == (f"mpsshear analyze: error: --out {locked / 'x'}: {locked} is not writable by this "
                                 "user; give another --out\n")


def test_a_second_analysis_into_a_held_folder_refuses(run_dir, tmp_path):
    out = tmp_path / "busy"
    with atomic.folder_lock(out):  # this process holds the folder, as a running analysis does
        second = subprocess.run([sys.executable, "-m", "mpsshear.cli", "analyze", str(run_dir), "--out", str(out),
                                 "--quiet", "--no-figures"], capture_output=True, text=True, timeout=300)
    assert second.returncode == 2
    assert second.stderr == (f"mpsshear analyze: error: {out}: another mpsshear run (process {os.getpid()}) is "
                             "writing into this folder; wait for it to finish or give another --out\n")
    assert not (out / "shear.nc").exists()
    quiet_analyze(run_dir, out=out, figures=False)  # released: the next run goes ahead
    assert atomic.read_marker(out) is not None
    assert not (out / atomic.LOCK).exists()  # the lock file goes with the run that held it


def test_the_lock_file_names_its_holder_and_goes_with_it(tmp_path):
    out = tmp_path / "new"
    with atomic.folder_lock(out):
        assert (out / atomic.LOCK).read_text() == str(os.getpid())
    assert not out.exists()  # made by this run and left empty: removed
    kept = tmp_path / "kept"
    kept.mkdir()
    with atomic.folder_lock(kept):
        pass
    assert kept.is_dir() and not any(kept.iterdir())


def test_jobs_must_be_a_positive_count(run_dir, capsys):
    with pytest.raises(SystemExit) as stop:
        cli_main(["analyze", str(run_dir), "--jobs", "0", "--quiet"])
    assert stop.value.code == 2 and capsys.readouterr().err.splitlines()[-1] == ("mpsshear analyze: error: argument --jobs: '0': give a whole "
                                                  "number of workers, 1 or more")


def test_default_out_folders_of_a_file_and_a_folder_differ_and_a_replacement_is_said(tmp_path, monkeypatch):
    assert default_out(tmp_path / "run.pvd") == default_out(tmp_path / "x" / "run.pvd")
    assert default_out(tmp_path / "run.pvd").name == "run.pvd" and default_out(tmp_path / "run").name == "run"
    first = write_series(tmp_path / "a" / "run", poiseuille_snapshots(times=(2.0,)))
    second = write_series(tmp_path / "b" / "run", poiseuille_snapshots(times=(4.0,)))
    monkeypatch.chdir(tmp_path)
    quiet_analyze(first, figures=False)
    with pytest.warns(UserWarning, match=f"mpsshear-out/run: replacing the analysis of {first.resolve()} "):
        mpsshear.analyze(second, figures=False)


# ---------------------------------------------------------------------------------------------- exit statuses, quiet

def test_internal_error_is_one_line_exit_2(run_dir, monkeypatch, capsys):
    def broken(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr("mpsshear.analysis.command.analyze", broken)
    monkeypatch.delenv("MPSSHEAR_DEBUG", raising=False)
    code, _, err = _cli(["analyze", str(run_dir)], capsys)
    assert (code, err) == (2, "mpsshear analyze: internal error: RuntimeError: boom (set MPSSHEAR_DEBUG=1 for the "
                              "traceback)\n")
    monkeypatch.setenv("MPSSHEAR_DEBUG", "1")
    with pytest.raises(RuntimeError, match="boom"):
        cli_main(["analyze", str(run_dir)])


def test_quiet_counts_the_per_snapshot_warnings_in_one_line(run_dir, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(run_dir, run)
    victim = sorted(run.glob("*.vtu"))[0]
    victim.write_bytes(victim.read_bytes()[:300])
    out = tmp_path / "out"
    # the command line's messages are stderr lines (issue 19.6: whatever the warnings filter), not warnings
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        code, stdout, err = _cli(["analyze", str(run), "--out", str(out), "--quiet", "--no-figures"], capsys)
    assert (code, stdout) == (0, "") and not said
    assert err.splitlines() == [
        "mpsshear: warning: 1 snapshot(s) skipped and 0 distinct per-snapshot warning(s), silenced by --quiet: they "
        "are listed in report.md (and the result's attrs)"]
    assert victim.name in (out / "report.md").read_text()
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        code, _, err = _cli(["analyze", str(run), "--out", str(out), "--no-figures"], capsys)
    assert code == 0 and err.splitlines()[0].startswith(f"mpsshear: warning: skipped snapshot {victim}")


def test_a_cause_in_every_snapshot_is_one_error_line_not_a_warning_per_snapshot(run_dir, tmp_path, capsys):
    """A kind array named by the case but in no file: every snapshot is skipped for the same reason;
    the user gets the one-line error (the first reason, how many more), exit 2, and no warning per
    snapshot before it."""
    n = len(sorted(run_dir.glob("*.vtu")))
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        code, _, err = _cli(["analyze", str(run_dir), "--out", str(tmp_path / "o"), "--no-figures",
                             "--kinds", "type:fluid=0,wall=1"], capsys)
    assert code == 2 and not [w for w in said if "skipped snapshot" in str(w.message)]
    assert len(err.splitlines()) == 1
    assert err.startswith(f"mpsshear analyze: error: {run_dir}: no snapshot could be analysed (")
    assert "the kind array 'type'" in err and f"; {n - 1} more skipped); check the files or the case" in err


def test_a_wrong_spacing_is_refused_when_the_first_snapshot_is_damaged(run_dir, tmp_path, capsys):
    """The declared spacing is checked on every snapshot read: with the first one damaged (skipped),
    half the spacing is still one error line naming the spacing (before the periodic box it sizes), exit 2."""
    run = tmp_path / "run"
    shutil.copytree(run_dir, run)
    victim = sorted(run.glob("*.vtu"))[0]
    victim.write_bytes(victim.read_bytes()[:300])
    spacing = json.loads((run / "case.json").read_text())["spacing"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        code, _, err = _cli(["analyze", str(run), "--out", str(tmp_path / "o"), "--no-figures",
                             "--spacing", str(spacing / 2)], capsys)
    second = sorted(run.glob("*.vtu"))[1]
    assert code == 2 and len(err.splitlines()) == 1, err
    assert err.startswith(f"mpsshear analyze: error: {second}: case spacing {spacing / 2:g} m but the fluid particles'")


def _bad_series(folder, cause):
    """Three snapshots whose case is wrong the same way in every one (``cause``)."""
    if cause == "3D files, 2D case":
        snaps = [synthetic.poiseuille_channel(10, t=t, dimension=3, depth_layers=3) for t in (1.0, 2.0, 3.0)]
    else:
        snaps = poiseuille_snapshots(times=(1.0, 2.0, 3.0))
    write_series(folder, snaps)
    case = json.loads((folder / "case.json").read_text())
    if cause == "missing kind array":
        case["kinds"] = {"field": "type", "fluid": [0], "wall": [1]}
    elif cause == "3D files, 2D case":
        case["dimension"] = 2
        case["periodic"].pop("z")
        for wall in case["walls"]:
            plane = wall["surface"]["plane"]
            plane["point"], plane["normal"] = plane["point"][:2], plane["normal"][:2]
    else:
        case["viscosty"] = 1.0
    (folder / "case.json").write_text(json.dumps(case))
    return folder


@pytest.mark.parametrize("cause, why", [
    ("missing kind array", "the kind array 'type' named by the case/--kinds is missing"),
    ("3D files, 2D case", "the case says dimension 2 but the particles spread along x, y and z"),
])
def test_a_case_error_in_every_snapshot_is_one_stderr_line(tmp_path, cause, why):
    """As the user sees it (a real process's stderr), serially and on 2 dask workers: the one error line
    (the first snapshot's reason, how many more), no warning per snapshot before it."""
    run = _bad_series(tmp_path / "run", cause)
    for jobs in ([], ["--jobs", "2"]):
        proc = subprocess.run([sys.executable, "-m", "mpsshear.cli", "analyze", str(run), "--out", str(tmp_path / "o"),
                               "--no-figures", *jobs], capture_output=True, text=True, timeout=300)
        lines = proc.stderr.splitlines()
        assert proc.returncode == 2 and len(lines) == 1, (jobs, proc.stderr)
        assert lines[0].startswith(f"mpsshear analyze: error: {run}: no snapshot could be analysed ({run / 'flow_0000.vtu'}: ")
        assert why in lines[0] and lines[0].endswith("; 2 more skipped); check the files or the case")


def test_an_unknown_case_key_is_warned_once_not_per_snapshot(tmp_path):
    """It was warned three times: on loading the file, on listing the snapshots, and once more counted
    over the snapshots ("case: ... (in 3 snapshots)"); now once, naming the file, and listed in the report."""
    run = _bad_series(tmp_path / "run", "unknown key")
    said = f"{run / 'case.json'}: unknown top-level key(s) ['viscosty'] kept but not used; check their spelling"
    for extra in ([], ["--jobs", "2", "--viscosity", "1.412"], ["--quiet"]):
        proc = subprocess.run([sys.executable, "-m", "mpsshear.cli", "analyze", str(run), "--out", str(tmp_path / "o"),
                               "--no-figures", *extra], capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
        assert proc.stderr.splitlines() == [f"mpsshear: warning: {said}"], (extra, proc.stderr)
        assert (tmp_path / "o" / "report.md").read_text().count("viscosty") == 1
    info = subprocess.run([sys.executable, "-m", "mpsshear.cli", "info", str(run), "--viscosity", "2"],
                          capture_output=True, text=True, timeout=300)
    assert info.returncode == 0 and info.stderr.splitlines() == [f"mpsshear: warning: {said}"]


# ---------------------------------------------------------------------------------------------- numbers

def test_no_relative_error_where_the_analytic_value_is_zero_at_the_flows_scale():
    from mpsshear.analysis.tables import error_table

    # Couette start-up at t = 1e-4 s: the bottom wall's analytic stress is round-off (~1e-15 Pa; 1e13 % before)
    ds = [synthetic.couette_channel(10, speed=0.1, t=t) for t in (1e-4, 1.0)]
    results = [mpsshear.wall_shear(d) for d in ds]
    from mpsshear.analysis.combine import combine, merge_totals
    result = combine(results)
    result = merge_totals(result, mpsshear.drag(result))
    table = error_table(result, json.loads(result.attrs["case"]))
    early = table[(table["time"] == 1e-4) & (table["body"] == "bottom")]
    assert (early["analytic"].abs() < 1e-12).all() and early["relative_error"].isna().all()
    late = table[(table["time"] == 1.0) & (table["quantity"] == "wall_shear_stress")]
    assert late["relative_error"].notna().all()


def test_signed_magnitude_in_3d():
    normal = np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    tau = np.array([[2.0, 0.0, 0.0], [2.0, 0.0, 0.0], [3.0, 4.0, 0.0], [0.0, 0.0, -5.0]])
    # channel bottom +, top - (the 2D convention); z-normal wall and a pipe's axial shear: the magnitude
    np.testing.assert_array_equal(signed_magnitude(tau, normal), [2.0, -2.0, 5.0, 5.0])


def test_reference_walls_default_to_the_declared_walls_and_a_disagreement_is_an_error():
    walls = [{"name": "bottom", "surface": {"plane": {"point": [0.0, -0.1], "normal": [0.0, 1.0]}}},
             {"name": "top", "surface": {"plane": {"point": [0.0, 0.1], "normal": [0.0, -1.0]}}}]
    case = {"spacing": 0.01, "walls": walls, "reference": {"flow": "poiseuille", "accel": 0.5, "y0": 0.0}}
    placed = place_reference(case, {"flow": "poiseuille", "accel": 0.5})
    assert placed["reference"]["y0"] == -0.1 and placed["reference"]["height"] == pytest.approx(0.2)
    with pytest.raises(CaseError) as info:
        place_reference(case, {"flow": "poiseuille", "accel": 0.5, "y0": 0.0})
    assert str(info.value) == ("reference poiseuille: y0 = 0.0 disagrees with the declared walls (bottom at y = -0.1, "
                               "top at y = 0.1, which give y0 = -0.1); give y0=-0.1 or leave y0 out to take it from "
                               "the walls")


def test_centred_channel_compared_with_its_own_walls(tmp_path, capsys):
    snaps = poiseuille_snapshots(times=(4.0,))
    for ds in snaps:
        ds["position"].values[..., 1] -= 0.1  # the channel centred at y = 0
    run = write_series(tmp_path / "run", snaps, with_case=False)
    flags = [f for f in CASE_FLAGS]
    flags[flags.index("bottom:point=0,0:normal=0,1")] = "bottom:point=0,-0.1:normal=0,1"
    flags[flags.index("top:point=0,0.2:normal=0,-1")] = "top:point=0,0.1:normal=0,-1"
    flags[flags.index("poiseuille:accel=0.5,height=0.2")] = "poiseuille:accel=0.5"
    code, _, err = _cli(["analyze", str(run), "--out", str(tmp_path / "o"), "--no-figures", "--quiet", *flags], capsys)
    assert code == 0, err
    errors = pd.read_csv(tmp_path / "o" / "errors.csv")
    assert (errors["relative_error"] < 0.05).all()
    flags[flags.index("poiseuille:accel=0.5")] = "poiseuille:accel=0.5,height=0.2,y0=0"
    code, _, err = _cli(["analyze", str(run), "--out", str(tmp_path / "o"), "--no-figures", "--quiet", *flags], capsys)
    assert code == 2 and err.startswith("mpsshear analyze: error: reference poiseuille: y0 = 0.0 disagrees with the "
                                        "declared walls (bottom at y = -0.1, top at y = 0.1")


def test_help_shows_every_case_flag_grammar():
    from mpsshear import cli

    text = cli.build_parser("analyze")._subparsers._group_actions[0].choices["analyze"].format_help()
    for piece in ("wall=1,2", "poiseuille:accel=A,height=H[,y0=Y0]", "couette:speed=U,height=H[,y0=Y0]",
                  "stokes_first:speed=U[,y0=Y0]", "taylor_couette:omega=W,inner_radius=R1,outer_radius=R2[,center=X,Y]",
                  "--periodic x=0:0.4", "bottom:point=0,0:normal=0,1", "--region", "--wall-mesh NAME:PATH",
                  "--body-force GX,GY[,GZ]"):
        assert piece in text, piece


def test_centred_channel_with_walls_found_from_the_particles(tmp_path, capsys):
    snaps = poiseuille_snapshots(times=(4.0,))
    for ds in snaps:
        ds["position"].values[..., 1] -= 0.1
    run = write_series(tmp_path / "run", snaps, with_case=False)
    flags = [f for f in CASE_FLAGS if f not in ("--wall-plane", "bottom:point=0,0:normal=0,1",
                                                "top:point=0,0.2:normal=0,-1")]
    flags[flags.index("poiseuille:accel=0.5,height=0.2")] = "poiseuille:accel=0.5,height=0.2"  # y0 not stated
    code, _, err = _cli(["analyze", str(run), "--out", str(tmp_path / "o"), "--no-figures", "--quiet", *flags], capsys)
    assert code == 0, err
    errors = pd.read_csv(tmp_path / "o" / "errors.csv")
    assert sorted(set(errors["body"])) == ["wall0", "wall1"]
    assert (errors["relative_error"] < 0.05).all()  # 201 % when y0 defaulted to 0
    flags[flags.index("poiseuille:accel=0.5,height=0.2")] = "poiseuille:accel=0.5,height=0.2,y0=0"
    code, _, err = _cli(["analyze", str(run), "--out", str(tmp_path / "o"), "--no-figures", "--quiet", *flags], capsys)
    assert code == 2 and err.startswith("mpsshear analyze: error: reference poiseuille: y0 = 0.0 disagrees with the "
                                        "walls found from the particles (wall")


def test_3d_summary_of_z_normal_walls_is_the_magnitude_not_nan():
    from mpsshear.analysis.combine import merge_totals
    from mpsshear.analysis.tables import summary_table

    res = mpsshear.wall_shear(synthetic.poiseuille_channel(8, t=4.0, dimension=3, depth_layers=2))
    for name in ("normal", "tangent", "position", "wall_shear_stress", "shear_rate"):
        res[name].values = res[name].values[..., [0, 2, 1]]  # the same channel with its walls normal to z
    summary = summary_table(merge_totals(res, mpsshear.drag(res))).set_index("body")
    for body in ("bottom", "top"):
        row = summary.loc[body]
        assert row["wall_shear_stress_mean"] > 0
        assert row["wall_shear_stress_mean"] == pytest.approx(row["wall_shear_stress_magnitude_mean"], rel=1e-12)


def test_rows_of_surface_sample_points_particle_minus_1_go_through_every_output(run_dir, tmp_path):
    import time

    from mpsshear import io
    from mpsshear.analysis import outputs

    result = quiet_analyze(run_dir, write=False)
    result["particle"].values[:] = -1  # as the rows of sample points on a geometry wall come
    case = json.loads(result.attrs["case"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        outputs.write_outputs(tmp_path / "out", result, case, refs=io.list_snapshots(run_dir), figures=True,
                              profile_times=None, facts={"path": str(run_dir), "skipped": [],
                                                         "started": time.perf_counter()})
    summary = pd.read_csv(tmp_path / "out" / "summary.csv")
    assert (summary["n_wall"] == 16).all()
    _, meshes = _read_pvd(tmp_path / "out" / "shear.pvd")
    assert all((mesh["particle"] == -1).all() and mesh.n_points == 32 for mesh in meshes)
    assert {"particle_map.png", "shear_along_wall.png"} <= set(atomic.read_marker(tmp_path / "out")["files"])


def test_a_wall_given_only_as_a_plane_goes_through_analyze_end_to_end(tmp_path):
    """Couette: the bottom wall keeps its particles, the top one is only its declared plane (sample points)."""
    from mpsshear import analytic
    from mpsshear.datamodel import FLUID

    snaps = []
    for t in (0.5, 1.0):
        ds = synthetic.couette_channel(20, speed=0.1, t=t)
        kind = ds["kind"].isel(time=0).values
        y = ds["position"].isel(time=0).values[:, 1]
        snaps.append(ds.isel(particle=np.flatnonzero((kind == FLUID) | (y < 0.1))))
    run = write_series(tmp_path / "run", snaps)
    result = quiet_analyze(run, out=tmp_path / "out")
    top = result["wall_body"].values[0] == "top"
    assert top.sum() == 16 and (result["particle"].values[0][top] == -1).all()
    errors = pd.read_csv(tmp_path / "out" / "errors.csv")
    case = json.loads(result.attrs["case"])
    tau = errors[(errors["quantity"] == "wall_shear_stress") & (errors["body"] == "top")]
    assert len(tau) == 2
    for i, row in enumerate(tau.sort_values("time").itertuples()):
        assert row.analytic == pytest.approx(analytic.wall_shear_stress(case, "top", row.time), rel=1e-9)
        assert row.estimate == pytest.approx(result["wall_shear_stress"].values[i][top].mean(), rel=1e-9)
        # the start-up layer at the moving wall is steep at resolution 20 (12 % at t = 0.5 s, 7 % at 1 s as
        # measured): a loose bound on the estimator; the exact check above is the pipeline's
        assert row.relative_error < 0.15
    _, meshes = _read_pvd(tmp_path / "out" / "shear.pvd")
    assert all((mesh["particle"] == -1).sum() == 16 for mesh in meshes)
    assert {"particle_map.png", "shear_along_wall.png"} <= set(atomic.read_marker(tmp_path / "out")["files"])
