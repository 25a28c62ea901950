"""`mpsshear analyze` end to end on synthetic snapshot series written to disk, and its bad input."""

import json
import shutil
import warnings

import numpy as np
import pandas as pd
import pytest

from mpsshear import analytic, synthetic
from mpsshear import analyze
from mpsshear.cli import main as cli_main
from mpsshear.datamodel import case_of
from mpsshear.errors import CaseError, InputError
from mpsshear.report import atomic

POISEUILLE_TIMES = (2.0, 4.0, 8.0)


def write_series(folder, snapshots, *, name="flow", with_case=True):
    """Write data-model snapshots as a VTU + PVD series (the reference solver's writer)."""
    from reference_solver.writer import SeriesWriter

    case = case_of(snapshots[0])
    writer = SeriesWriter(folder, name=name, case=case)
    for ds in snapshots:
        snap = ds.isel(time=0)
        writer.write(float(ds["time"].values[0]), snap["position"].values,
                     {"velocity": snap["velocity"].values, "kind": snap["kind"].values.astype(np.int32)})
    if not with_case:
        (folder / "case.json").unlink()
    return folder


def poiseuille_snapshots(times=POISEUILLE_TIMES, resolution=20, accel=0.5):
    return [synthetic.poiseuille_channel(resolution, accel=accel, t=t) for t in times]


@pytest.fixture(scope="module")
def poiseuille_dir(tmp_path_factory):
    return write_series(tmp_path_factory.mktemp("pois") / "run", poiseuille_snapshots())


@pytest.fixture(scope="module")
def poiseuille_analysis(poiseuille_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("pois-out") / "analysis"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = analyze(poiseuille_dir, out=out, figures=True)
    return result, out


def test_outputs_are_written_and_marked_complete(poiseuille_analysis):
    result, out = poiseuille_analysis
    marker = atomic.read_marker(out)
    assert marker is not None and marker["snapshots"] == len(POISEUILLE_TIMES)
    for name in ("shear.nc", "summary.csv", "errors.csv", "report.md", "shear_vs_time.png",
                 "velocity_profile.png", "shear_along_wall.png", "particle_map.png"):
        assert name in marker["files"], name
        assert (out / name).stat().st_size > 100, name
    report = (out / "report.md").read_text()
    for name in marker["files"]:
        if name.endswith(".png"):
            assert f"]({name})" in report
    assert not list(out.glob(".staging-*")) and not list(out.glob("*.tmp-*"))


def test_report_says_the_balance_once_per_wall_and_summary_counts_trusted(poiseuille_analysis):
    """Issue 19 item 5: which fit the default used is one line per wall in report.md (not a flag on every
    point); summary.csv has n_ok and n_trusted_in_drag = n_wall - n_failed (the estimates drag sums)."""
    result, out = poiseuille_analysis
    report = (out / "report.md").read_text()
    section = report.split("## Wall momentum balance", 1)[1].split("\n## ", 1)[0]
    lines = [line for line in section.splitlines() if line.startswith("- ")]
    assert [line.split("`")[1] for line in lines] == ["bottom", "top"]
    assert all("compatible" in line and "zero: periodic along the tangent" in line for line in lines)
    summary = pd.read_csv(out / "summary.csv")
    assert list(summary.columns[:5]) == ["time", "body", "n_wall", "n_ok", "n_trusted_in_drag"]
    np.testing.assert_array_equal(summary["n_trusted_in_drag"], summary["n_wall"] - summary["n_failed"])


def test_shear_nc_round_trips_with_cf_attributes(poiseuille_analysis):
    result, out = poiseuille_analysis
    back = atomic.read_netcdf(out / "shear.nc")
    assert back.attrs["Conventions"] == "CF-1.8"
    assert back["time"].attrs["units"] == "s"
    assert back["wall_shear_stress"].attrs["units"] == "Pa"
    np.testing.assert_allclose(back["time"].values, POISEUILLE_TIMES)
    np.testing.assert_array_equal(back["wall_shear_stress"].values, result["wall_shear_stress"].values)
    np.testing.assert_array_equal(back["status"].values, result["status"].values)
    assert json.loads(back.attrs["case"])["reference"]["flow"] == "poiseuille"


def test_summary_counts_and_stress_against_the_start_up_solution(poiseuille_analysis):
    result, out = poiseuille_analysis
    summary = pd.read_csv(out / "summary.csv")
    case = json.loads(result.attrs["case"])
    n_columns = round(case["periodic"]["x"][1] / case["spacing"])
    assert sorted(set(summary["body"])) == ["bottom", "top"]
    assert len(summary) == 2 * len(POISEUILLE_TIMES)
    assert (summary["n_wall"] == n_columns).all()
    assert (summary["n_flagged"] == 0).all()
    for row in summary.itertuples():
        exact = analytic.wall_shear_stress(case, row.body, row.time)
        # exact start-up field on a lattice, resolution 20, t >= 2 s: the default estimator is within
        # 5 % (the start-up profile is not yet a parabola near the wall; the bound is loose on purpose,
        # this checks the pipeline: units, signs, which particles are averaged)
        assert abs(row.wall_shear_stress_mean - exact) <= 0.05 * abs(exact)
        assert row.wall_shear_stress_min <= row.wall_shear_stress_mean <= row.wall_shear_stress_max
    # drag on a plane wall: stress times the wall length, along its tangent (bottom: +x)
    bottom = summary[summary["body"] == "bottom"].sort_values("time")
    length = case["periodic"]["x"][1] - case["periodic"]["x"][0]
    np.testing.assert_allclose(bottom["drag_force_x"], bottom["wall_shear_stress_mean"] * length, rtol=0.02)


def test_errors_csv_compares_at_each_snapshot_time(poiseuille_analysis):
    result, out = poiseuille_analysis
    errors = pd.read_csv(out / "errors.csv")
    case = json.loads(result.attrs["case"])
    tau = errors[errors["quantity"] == "wall_shear_stress"]
    assert len(tau) == 2 * len(POISEUILLE_TIMES)
    for row in tau.itertuples():
        assert row.analytic == pytest.approx(analytic.wall_shear_stress(case, row.body, row.time), rel=1e-9)
        assert row.relative_error == pytest.approx(abs(row.estimate - row.analytic) / abs(row.analytic), rel=1e-5)
        assert row.relative_error < 0.05
    # the start-up value, not the steady one: at t = 2 s the stress is far below steady
    steady = analytic.wall_shear_stress(case, "bottom", np.inf)
    early = tau[(tau["body"] == "bottom") & (tau["time"] == POISEUILLE_TIMES[0])]["analytic"].iloc[0]
    assert early < 0.6 * steady
    assert set(errors["quantity"]) == {"wall_shear_stress", "drag_force_x"}


def test_figures_are_real_images(poiseuille_analysis):
    from matplotlib import image

    _, out = poiseuille_analysis
    for name in ("shear_vs_time.png", "velocity_profile.png", "particle_map.png"):
        pixels = image.imread(out / name)
        assert pixels.shape[0] > 200 and pixels.shape[1] > 300
        assert pixels[..., :3].std() > 0.05  # not a blank canvas


def test_rerun_overwrites_cleanly(poiseuille_dir, tmp_path):
    out = tmp_path / "a"
    analyze(poiseuille_dir, out=out, figures=False)
    first = atomic.read_marker(out)
    (out / "extra-from-an-old-version.png").write_text("x")
    marker = json.loads((out / atomic.MARKER).read_text())
    marker["files"].append("extra-from-an-old-version.png")
    (out / atomic.MARKER).write_text(json.dumps(marker))
    analyze(poiseuille_dir, out=out, figures=False, method="paper")
    second = atomic.read_marker(out)
    assert second["method"] == "paper" and first["method"] != "paper"
    assert not (out / "extra-from-an-old-version.png").exists()
    assert atomic.read_netcdf(out / "shear.nc").attrs["method"] == "paper"


def test_interrupted_run_leaves_previous_outputs(poiseuille_dir, tmp_path, monkeypatch):
    out = tmp_path / "b"
    analyze(poiseuille_dir, out=out, figures=False)
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("mpsshear.report.markdown.analysis_report", interrupted)
    with pytest.raises(KeyboardInterrupt):
        analyze(poiseuille_dir, out=out, figures=False, method="paper")
    after = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == before


def test_damaged_snapshot_is_reported_and_skipped(poiseuille_dir, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(poiseuille_dir, run)
    victim = sorted(run.glob("*.vtu"))[1]
    victim.write_bytes(victim.read_bytes()[:300])
    with pytest.warns(UserWarning, match="skipped snapshot"):
        result = analyze(run, out=tmp_path / "out", figures=False)
    assert result.sizes["time"] == 2
    skipped = json.loads(result.attrs["skipped"])
    assert len(skipped) == 1 and victim.name in skipped[0]
    assert victim.name in (tmp_path / "out" / "report.md").read_text()
    np.testing.assert_allclose(result["time"].values, [POISEUILLE_TIMES[0], POISEUILLE_TIMES[2]])


def test_folder_without_snapshots_is_an_input_error(tmp_path):
    (tmp_path / "notes.txt").write_text("nothing here")
    with pytest.raises(InputError) as info:
        analyze(tmp_path, out=tmp_path / "out")
    assert str(tmp_path) in str(info.value) and "snapshot" in str(info.value)
    assert not (tmp_path / "out").exists()


def test_snapshots_without_case_or_flags_say_what_is_missing(tmp_path):
    run = write_series(tmp_path / "run", poiseuille_snapshots(times=(0.5,)), with_case=False)
    with pytest.raises(CaseError) as info:
        analyze(run, out=tmp_path / "out")
    message = str(info.value)
    assert "fluid.viscosity" in message and "--viscosity" in message and "--case" in message
    assert "\n" not in message


CASE_FLAGS = ["--viscosity", "1.412", "--density", "1260", "--spacing", "0.01", "--periodic", "x=0:0.16",
              "--wall-plane", "bottom:point=0,0:normal=0,1", "--wall-plane", "top:point=0,0.2:normal=0,-1",
              "--kinds", "kind:fluid=0,wall=1,dummy=2", "--reference", "poiseuille:accel=0.5,height=0.2"]


def test_cli_with_case_flags_on_data_without_case_file(tmp_path, capsys):
    run = write_series(tmp_path / "run", poiseuille_snapshots(times=(4.0, 8.0)), with_case=False)
    out = tmp_path / "out"
    code = cli_main(["analyze", str(run), "--out", str(out), "--profile-times", "4", *CASE_FLAGS])
    assert code == 0, capsys.readouterr().err
    assert f"report: {out / 'report.md'}" in capsys.readouterr().out
    errors = pd.read_csv(out / "errors.csv")
    tau = errors[errors["quantity"] == "wall_shear_stress"]
    assert len(tau) == 4 and (tau["relative_error"] < 0.05).all()
    assert (out / "velocity_profile.png").is_file()


def test_report_promises_no_analytic_curve_without_a_reference(tmp_path, capsys):
    """A case with no reference flow (a cylinder array, real data) draws no analytic curve, and the
    report's captions do not say it does; with the reference they do."""
    run = write_series(tmp_path / "run", poiseuille_snapshots(times=(4.0, 8.0)), with_case=False)
    flags = CASE_FLAGS[: CASE_FLAGS.index("--reference")]
    for name, extra in (("plain", []), ("ref", CASE_FLAGS[CASE_FLAGS.index("--reference"):])):
        out = tmp_path / name
        assert cli_main(["analyze", str(run), "--out", str(out), *flags, *extra]) == 0, capsys.readouterr().err
        report = (out / "report.md").read_text()
        said = "analytic start-up curve" in report and "against the analytic one" in report
        assert said == bool(extra), (name, report)


def test_profile_times_pick_the_nearest_snapshots():
    from mpsshear.analysis.plots import _times_for_profiles

    times = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 8.0])
    assert _times_for_profiles(times, chosen=[4.2, 7.9, 8.0]) == [4, 5]
    assert _times_for_profiles(times, count=3) == [2, 3, 5]
    assert _times_for_profiles(times[:2], count=4) == [0, 1]


def test_cli_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    code = cli_main(["analyze", str(tmp_path / "missing"), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.count("\n") == 0 and "no such file or folder" in err


def test_3d_series_keeps_the_sign_convention_and_compares_per_unit_depth(tmp_path):
    snaps = [synthetic.poiseuille_channel(10, accel=0.5, t=t, dimension=3, depth_layers=3) for t in (4.0, 8.0)]
    run = write_series(tmp_path / "run", snaps)
    result = analyze(run, out=tmp_path / "out", figures=False)
    assert result.attrs["dimension"] == 3 and result["wall_shear_stress"].ndim == 3
    errors = pd.read_csv(tmp_path / "out" / "errors.csv")
    case = json.loads(result.attrs["case"])
    tau = errors[errors["quantity"] == "wall_shear_stress"].set_index(["time", "body"])
    drag = errors[errors["quantity"] == "drag_force_x"].set_index(["time", "body"])
    for t in (4.0, 8.0):
        # signed along the in-plane tangent: bottom positive, top negative, as in 2D
        assert tau.loc[(t, "bottom"), "estimate"] > 0 > tau.loc[(t, "top"), "estimate"]
        assert tau.loc[(t, "bottom"), "relative_error"] < 0.1  # resolution 10: coarse
        # 3D force [N] over the periodic depth is the 2D force per unit depth: stress x wall length
        length = case["periodic"]["x"][1] - case["periodic"]["x"][0]
        assert drag.loc[(t, "bottom"), "estimate"] == pytest.approx(tau.loc[(t, "bottom"), "estimate"] * length, rel=1e-6)
    summary = pd.read_csv(tmp_path / "out" / "summary.csv")
    np.testing.assert_allclose(summary["wall_shear_stress_magnitude_mean"], summary["wall_shear_stress_mean"].abs(),
                               rtol=1e-6)


def test_package_level_analyze_is_a_plain_function(poiseuille_dir):
    import inspect

    import mpsshear
    import mpsshear.analysis  # noqa: F401 - importing the package that holds it changes nothing

    assert inspect.isfunction(mpsshear.analyze) and mpsshear.analyze is mpsshear.analysis.analyze
    first = mpsshear.analyze(poiseuille_dir, write=False)
    second = mpsshear.analyze(poiseuille_dir, write=False)
    np.testing.assert_array_equal(first["wall_shear_stress"].values, second["wall_shear_stress"].values)
    assert first.sizes["time"] == len(POISEUILLE_TIMES)
