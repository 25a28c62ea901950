"""Issue 19 item 7's small items in analysis/: the summary table is made once per analysis and
handed on (to errors.csv, the figures and report.md); ``--jobs`` below 1 is refused on the command
line with one line naming the option (exit 2), for ``analyze`` and ``study`` alike."""

import warnings

import pandas as pd
import pytest

import mpsshear
from mpsshear.analysis import outputs, plots, tables
from mpsshear.cli import main as cli_main

from test_analyze import poiseuille_snapshots, write_series


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return write_series(tmp_path_factory.mktemp("once") / "run", poiseuille_snapshots(times=(2.0, 4.0)))


def test_the_summary_table_is_made_once_per_analysis_and_is_what_summary_csv_holds(run_dir, tmp_path, monkeypatch):
    made, real = [], tables.summary_table

    def counted(result):
        made.append(real(result))
        return made[-1]

    for module in (outputs, plots, tables):  # every module of the analysis that names it
        monkeypatch.setattr(module, "summary_table", counted)
    out = tmp_path / "out"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mpsshear.analyze(run_dir, out=out, method="quadratic", figures=True)
    assert len(made) == 1  # summary.csv, errors.csv, the figures and report.md from one table
    written = pd.read_csv(out / "summary.csv")
    assert list(written.columns) == list(made[0].columns) and len(written) == len(made[0]) == 2 * 2  # 2 times x 2 walls
    assert (out / "errors.csv").is_file() and (out / "shear_vs_time.png").is_file()


@pytest.mark.parametrize("value", ["0", "-1", "1.5", "two"])
@pytest.mark.parametrize("command", ["analyze", "study"])
def test_jobs_below_one_or_not_whole_is_refused_in_one_line(command, value, tmp_path, capsys):
    argv = ["analyze", str(tmp_path)] if command == "analyze" else ["study", "paper", "--plan"]
    with pytest.raises(SystemExit) as stop:
        cli_main([*argv, "--jobs", value, "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert stop.value.code == 2
    assert err[-1] == f"mpsshear {command}: error: argument --jobs: {value!r}: give a whole number of workers, 1 or more"
