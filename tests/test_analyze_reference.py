"""``analyze``'s comparison with the reference flow: times that are file numbers (steady state),
walls found from the particles (matched by position), and the reader's warnings given once."""

import shutil
import warnings

import numpy as np
import pandas as pd
import pytest

from mpsshear import analytic, synthetic
from mpsshear import analyze
from mpsshear.analysis.tables import STEADY_NOTE, error_table
from mpsshear.cli import main as cli_main
from mpsshear.report import markdown

from test_analyze import CASE_FLAGS, write_series

TOL = 0.05  # resolution 20 lattice channel: the estimator is well within 5 %


def steady_snapshots(times):
    """Steady Poiseuille snapshots stamped with small times, as a solver's file numbers would be."""
    return [synthetic.poiseuille_channel(20, accel=0.5, t=np.inf).assign_coords(time=[float(t)]) for t in times]


@pytest.fixture(scope="module")
def steady_result(tmp_path_factory):
    run = write_series(tmp_path_factory.mktemp("steady") / "run", steady_snapshots((1.0, 2.0)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return analyze(run, write=False)


def test_file_number_times_are_compared_with_the_steady_state(steady_result):
    import json

    case = json.loads(steady_result.attrs["case"])
    assert steady_result.attrs["time_source"] == "file"
    startup = error_table(steady_result, case)  # physical times: the start-up solution, far off here
    tau = startup[startup["quantity"] == "wall_shear_stress"]
    assert (tau["relative_error"] > 0.5).all() and np.isfinite(tau["analytic_time"]).all()
    assert startup.attrs["notes"] == []
    for source in ("file_number", "none"):
        result = steady_result.copy()
        result.attrs["time_source"] = source
        table = error_table(result, case)
        tau = table[table["quantity"] == "wall_shear_stress"]
        assert len(tau) == 4 and (tau["relative_error"] < TOL).all()
        np.testing.assert_allclose(sorted(tau["time"].unique()), [1.0, 2.0])  # the numbers stay as times
        assert np.isinf(table["analytic_time"]).all()
        for body in ("bottom", "top"):
            exact = analytic.wall_shear_stress(case, body, np.inf)
            np.testing.assert_allclose(tau.loc[tau["body"] == body, "analytic"], exact, rtol=1e-12)
        assert table.attrs["notes"] == [STEADY_NOTE]
    text = markdown.analysis_report(facts={"path": "run"}, result=result,
                                    summary=pd.DataFrame({"time": [1.0], "n_flagged": [0], "n_failed": [0]}),
                                    errors=table, figures=[], notes=[], case=case)
    assert STEADY_NOTE in text and "steady-state solution" in text


def test_analyze_warns_once_and_reports_steady_comparison(tmp_path, monkeypatch):
    """A reader that gives file numbers as times (as for DualSPHysics PartVTK files without a .pvd)."""
    import mpsshear.io

    read = mpsshear.io.read_snapshot

    def numbered(ref, **kw):
        ds = read(ref, **kw)
        ds.attrs["time_source"] = "file_number"
        return ds

    monkeypatch.setattr(mpsshear.io, "read_snapshot", numbered)
    run = write_series(tmp_path / "run", steady_snapshots((0.0, 1.0)))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        analyze(run, out=tmp_path / "out", figures=True)
    messages = [str(w.message) for w in caught]
    assert messages.count(STEADY_NOTE) == 1
    errors = pd.read_csv(tmp_path / "out" / "errors.csv")
    tau = errors[errors["quantity"] == "wall_shear_stress"]
    assert len(tau) == 4 and (tau["relative_error"] < TOL).all()  # t = 0 compared with the steady state, not rest
    assert STEADY_NOTE in (tmp_path / "out" / "report.md").read_text()


def test_walls_found_from_the_particles_are_matched_by_position(tmp_path, capsys):
    run = write_series(tmp_path / "run", [synthetic.poiseuille_channel(20, accel=0.5, t=8.0)], with_case=False)
    flags = [f for i, f in enumerate(CASE_FLAGS) if "--wall-plane" not in CASE_FLAGS[max(i - 1, 0):i + 1]]
    assert "--wall-plane" not in flags and "--reference" in flags
    out = tmp_path / "out"
    assert cli_main(["analyze", str(run), "--out", str(out), "--quiet", *flags]) == 0, capsys.readouterr().err
    errors = pd.read_csv(out / "errors.csv")
    tau = errors[errors["quantity"] == "wall_shear_stress"]
    assert len(tau) == 2 and not set(tau["body"]) & {"bottom", "top"}
    assert (tau["relative_error"] < TOL).all()
    case = {"fluid": {"viscosity": 1.412, "density": 1260.0}, "reference": {"flow": "poiseuille", "accel": 0.5, "height": 0.2}}
    assert sorted(tau["analytic"]) == pytest.approx(sorted(
        analytic.wall_shear_stress({**case, "walls": []}, "x", 8.0, near=p) for p in ([0, 0], [0, 0.2])), rel=1e-8)  # csv: 10 digits
    drag = errors[errors["quantity"] == "drag_force_x"]
    assert len(drag) == 2 and (drag["relative_error"] < TOL).all()
    assert "not compared" not in (out / "report.md").read_text()


def test_a_declared_wall_that_cannot_be_matched_is_said_not_skipped(steady_result):
    import json

    case = json.loads(steady_result.attrs["case"])
    for wall in case["walls"]:
        if wall["name"] == "top":
            wall["name"], wall["surface"] = "lid", None
    result = steady_result.copy()
    result["wall_body"] = result["wall_body"].where(result["wall_body"] != "top", "lid")
    table = error_table(result, case)
    assert set(table["body"]) == {"bottom"}
    notes = table.attrs["notes"]
    assert len(notes) == 1 and "'lid'" in notes[0] and "not compared" in notes[0]


def test_reader_warnings_are_given_once(tmp_path, capsys):
    """On the command line they are messages on stderr (issue 19.6: whatever the warnings filter), not warnings."""
    run = write_series(tmp_path / "run", [synthetic.poiseuille_channel(20, accel=0.5, t=8.0)], with_case=False)
    (run / "flow.pvd").unlink()
    first = sorted(run.glob("*.vtu"))[0]
    shutil.copy(first, run / "geometry.vtu")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert cli_main(["analyze", str(run), "--out", str(tmp_path / "out"), "--quiet", "--no-figures",
                         *CASE_FLAGS]) == 0
    assert not [w for w in caught if "without a snapshot number" in str(w.message)]
    ignored = [line for line in capsys.readouterr().err.splitlines() if "without a snapshot number" in line]
    assert len(ignored) == 1 and "geometry.vtu" in ignored[0] and ignored[0].startswith("mpsshear: warning: ")
