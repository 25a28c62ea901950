"""The paper's study: matrix, plan, a tiny study end to end (resumed), tables and orders."""

import json

import numpy as np
import pandas as pd
import pytest

from mpsshear import study
from mpsshear.cli import main as cli_main


def test_full_matrix_is_the_papers():
    cases = study.matrix("full")
    pois = [c for c in cases if c.flow == "poiseuille"]
    tc = [c for c in cases if c.flow == "taylor_couette"]
    assert len(pois) == 3 * 7 and len(tc) == 3 * 4
    assert sorted({c.resolution for c in pois}) == [20, 40, 100]
    assert sorted({c.value for c in pois}) == [0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0]
    assert sorted({c.resolution for c in tc}) == [15, 37.5, 40]
    assert sorted({c.value for c in tc}) == [5.0, 10.0, 20.0, 50.0]
    assert len({c.case_id for c in cases}) == len(cases)
    quick = study.matrix("quick")
    assert {c.resolution for c in quick} == {20, 15} and len(quick) < len(cases) / 5


def test_paper_reported_errors():
    case = lambda a: study.StudyCase("poiseuille", 100.0, "accel", a, 2.0, 0.1)  # noqa: E731
    assert study.paper_reported_error(case(10.0)) == (0.128, "12.8 %")
    assert study.paper_reported_error(case(0.5)) == (0.05, "< 5 %")
    assert study.paper_reported_error(study.StudyCase("poiseuille", 40.0, "accel", 0.5, 2.0, 0.1)) == (None, "")


def test_case_size_counts_the_solver_layout():
    # resolution 20 channel: 7 columns x (19 fluid + 2 wall + 4 dummy rows)
    particles, steps = study.case_size(study.StudyCase("poiseuille", 20.0, "accel", 0.1, 1.0, 0.1))
    assert particles == 7 * 25
    nu = 1.412 / 1260
    assert steps == pytest.approx(1.0 / (0.2 * 0.01**2 / nu), rel=0.02)  # diffusion-limited at low speed


def test_cost_model_fits_overhead_and_per_particle_cost():
    c0, c1 = 2e-3, 1e-5
    records = [{"steps": s, "particles": n, "solver_seconds": s * (c0 + c1 * n)}
               for s, n in ((1000, 175), (5000, 2200), (300, 15000))]
    fit = study.cost_model(records)
    assert fit == pytest.approx((c0, c1), rel=1e-6)
    assert study.cost_model([]) == (study.DEFAULT_STEP_COST, study.DEFAULT_COST_PER_PARTICLE_STEP)


def test_observed_order_is_the_log_log_slope():
    res = np.array([10.0, 20.0, 40.0])
    table = pd.DataFrame({"case": "poiseuille", "parameter": "accel=1", "wall": "bottom", "resolution": res,
                          "quadratic_error": 0.3 * res**-2.0, "paper_error": [0.5, np.nan, 0.5]})
    orders = study.observed_orders(table, ["quadratic", "paper"]).set_index("method")
    assert orders.loc["quadratic", "observed_order"] == pytest.approx(2.0, rel=1e-9)
    assert orders.loc["paper", "observed_order"] == pytest.approx(0.0, abs=1e-9)


TINY = [study.StudyCase("poiseuille", 10.0, "accel", 0.5, 0.3, 0.1),
        study.StudyCase("poiseuille", 20.0, "accel", 0.5, 0.3, 0.1)]


def test_tiny_study_end_to_end_and_resumed(tmp_path, monkeypatch, capsys):
    out, work = tmp_path / "out", tmp_path / "work"
    table = study.run_study(out=out, work=work, methods=("paper", "quadratic"), cases=TINY)
    printed = capsys.readouterr().out
    assert "2 cases (0 done)" in printed and "poiseuille_r10_accel0p5" in printed
    assert len(table) == 4  # two cases x two walls
    assert set(table["wall"]) == {"bottom", "top"}
    assert np.isfinite(table["analytic_Pa"]).all() and np.allclose(table["time"], 0.3)
    # the error columns are what the record says, recomputed here from the estimate
    np.testing.assert_allclose(table["quadratic_error"],
                               np.abs(table["quadratic_Pa"] - table["analytic_Pa"]) / np.abs(table["analytic_Pa"]))
    assert (table["solver_s"] > 0).all()
    for name in ("study_table.csv", "study_table.md", "convergence.csv", "convergence.png", "speed_vs_error.png",
                 "fig07_poiseuille_error.png", "study.md"):
        assert (out / name).stat().st_size > 100, name
    orders = pd.read_csv(out / "convergence.csv")
    assert np.isfinite(orders[orders["method"] == "quadratic"]["observed_order"]).all()

    def no_solver(*args, **kwargs):
        raise AssertionError("a finished case was run again")

    monkeypatch.setattr("reference_solver.run_scene", no_solver)
    again = study.run_study(out=out, work=work, methods=("paper", "quadratic"), cases=TINY)
    assert "2 cases (2 done)" in capsys.readouterr().out
    pd.testing.assert_frame_equal(again, table)
    # tables of what is finished, the rest listed and not run
    more = TINY + [study.StudyCase("poiseuille", 30.0, "accel", 0.5, 0.3, 0.1)]
    partial = study.run_study(out=out, work=work, methods=("paper", "quadratic"), cases=more, run=False)
    pd.testing.assert_frame_equal(partial, table)
    assert "Not yet run: 1 of 3 cases** (poiseuille_r30_accel0p5)" in (out / "study.md").read_text()


def test_plan_lists_the_cases_and_runs_nothing(tmp_path, capsys):
    code = cli_main(["study", "paper", "--full", "--plan", "--work", str(tmp_path)])
    printed = capsys.readouterr().out
    assert code == 0
    assert printed.count("poiseuille_r100_accel") == 7 and printed.count("taylor_couette_r37p5_omega") == 4
    assert "predicted time" in printed
    assert not any(tmp_path.iterdir())


@pytest.mark.slow
def test_quick_study_from_the_command_line(tmp_path):
    code = cli_main(["study", "paper", "--quick", "--quiet", "--out", str(tmp_path / "out"),
                     "--work", str(tmp_path / "work")])
    assert code == 0
    table = pd.read_csv(tmp_path / "out" / "study_table.csv")
    assert len(table) == 2 * len(study.matrix("quick"))
    # ours is better than the paper's on every case of the quick matrix
    assert (table["quadratic_error"] < table["paper_error"]).all()
    # measured (2026-12-15): Poiseuille res 20 7.0-7.1 %; Taylor-Couette res 15 inner 0.9-3.0 %, outer
    # 12.8 % (at t = 0.5 s the diffusion front is just reaching the outer wall: a thin layer, see README)
    poiseuille = table["case"] == "poiseuille"
    outer = table["wall"] == "outer"
    assert (table.loc[poiseuille, "quadratic_error"] < 0.09).all()
    assert (table.loc[~poiseuille & ~outer, "quadratic_error"] < 0.05).all()
    assert (table.loc[~poiseuille & outer, "quadratic_error"] < 0.15).all()
    record = json.loads(next((tmp_path / "work").glob("*/record.json")).read_text())
    assert record["complete"] and set(record["methods"]) >= {"paper", "quadratic"}


def test_cases_on_two_dask_workers_give_the_serial_table(tmp_path):
    timing = ["solver_s", "paper_s_per_snapshot", "quadratic_s_per_snapshot"]
    serial = study.run_study(out=tmp_path / "a", work=tmp_path / "wa", methods=("paper", "quadratic"), cases=TINY,
                             quiet=True)
    parallel = study.run_study(out=tmp_path / "b", work=tmp_path / "wb", methods=("paper", "quadratic"), cases=TINY,
                               quiet=True, jobs=2)
    pd.testing.assert_frame_equal(parallel.drop(columns=timing), serial.drop(columns=timing))
    assert all((tmp_path / "wb" / c.case_id / "record.json").is_file() for c in TINY)


def test_a_refused_resume_starts_the_run_again(tmp_path, monkeypatch):
    import reference_solver

    calls = []
    real = reference_solver.run_scene

    def picky(*args, resume=False, **kwargs):
        calls.append(resume)
        if resume:
            raise reference_solver.SolverError("cannot resume: settings changed")
        return real(*args, resume=resume, **kwargs)

    from dataclasses import asdict

    case = TINY[0]
    (tmp_path / case.case_id / "run").mkdir(parents=True)  # an interrupted run of this code left its folder
    (tmp_path / case.case_id / "solver.json").write_text(json.dumps(
        {"case": asdict(case), "code": study.code_fingerprints()["solver"], "complete": False}))
    monkeypatch.setattr("reference_solver.run_scene", picky)
    record = study.run_case(case, tmp_path, ("quadratic",), quiet=True)
    assert calls == [True, False]
    assert record["solver_error"] is None
    assert record["methods"]["quadratic"]["bodies"]["bottom"]["time_last"] == pytest.approx(case.t_end)


def test_records_of_other_code_are_redone_and_marked_stale(tmp_path, monkeypatch):
    out, work = tmp_path / "out", tmp_path / "work"
    case = TINY[0]
    study.run_study(out=out, work=work, methods=("quadratic",), cases=[case], quiet=True)
    assert study.read_record(work, case) is not None
    monkeypatch.setattr(study, "code_fingerprints", lambda: {"solver": "changed", "analysis": "changed"})
    assert study.read_record(work, case) is None
    assert study.read_record(work, case, any_code=True) is not None
    study.run_study(out=out, work=work, methods=("quadratic",), cases=[case], quiet=True, run=False)
    assert "1 of 1 cases were computed with earlier solver or analysis code" in (out / "study.md").read_text()
