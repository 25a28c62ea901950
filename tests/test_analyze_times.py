"""``analyze``'s snapshot times: ``--times FILE`` (the reading flags ``info`` has), the steady-state
note naming it, and duplicate times skipped as :func:`mpsshear.io.iter_snapshots` does."""

import warnings

import pandas as pd

from mpsshear import analyze
from mpsshear.analysis.tables import STEADY_NOTE
from mpsshear.cli import main as cli_main

from test_analyze import write_series
from test_analyze_reference import steady_snapshots


def _run_without_pvd(folder, times):
    run = write_series(folder, steady_snapshots(times))
    for pvd in run.glob("*.pvd"):
        pvd.unlink()
    return run


def test_times_file_gives_the_times_in_summary_and_report(tmp_path, capsys):
    run = _run_without_pvd(tmp_path / "run", (1.0, 2.0))
    times = tmp_path / "t.csv"
    times.write_text("0.25\n0.75\n")
    out = tmp_path / "out"
    assert cli_main(["analyze", str(run), "--out", str(out), "--times", str(times), "--no-figures"]) == 0, \
        capsys.readouterr().err
    summary = pd.read_csv(out / "summary.csv")
    assert sorted(summary["time"].unique()) == [0.25, 0.75]
    assert summary.groupby("time").size().tolist() == [2, 2]  # both walls at each time
    report = (out / "report.md").read_text()
    assert "- snapshots analysed: 2, times 0.25 s to 0.75 s" in report
    assert "## Last snapshot (t = 0.75 s)" in report


def test_steady_note_names_the_times_flag():
    assert STEADY_NOTE == ("times come from file numbers: compared with the steady state; give a .pvd or the times "
                           "(--times FILE) for start-up comparisons")


def test_duplicate_file_times_give_one_row_and_a_skip(tmp_path):
    """Two files stamped with the same time (no .pvd): the later one is skipped with io's reason."""
    run = _run_without_pvd(tmp_path / "run", (1.0, 1.0))
    files = sorted(str(p.resolve()) for p in run.glob("*.vtu"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = analyze(run, out=tmp_path / "out", figures=False)
    reason = f"{files[1]}: the same time 1 as {files[0]} (a duplicate time step); remove one of them"
    assert result.sizes["time"] == 1 and float(result["time"].values[0]) == 1.0
    assert f"skipped snapshot {reason}" in [str(w.message) for w in caught]
    summary = pd.read_csv(tmp_path / "out" / "summary.csv")
    assert summary["time"].tolist() == [1.0, 1.0]  # one row per wall, one time
    assert reason in (tmp_path / "out" / "report.md").read_text()
