"""`mpsshear demo`: solver runs, analyses and the top report (shortened cases in the default suite)."""

import pandas as pd
import pytest

from mpsshear import demo
from mpsshear.cli import main as cli_main
from mpsshear.report import atomic

SHORT = {
    "poiseuille": ("poiseuille", 10, {"accel": 0.5}, 0.3, 0.1),
    "taylor_couette": ("taylor_couette", 6, {"omega": 5.0}, 0.04, 0.02),
}


def test_demo_runs_both_cases_and_prints_the_report(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(demo, "DEMO_CASES", SHORT)
    monkeypatch.setenv("MPSSHEAR_PYVISTA", "0")  # the render is tested elsewhere; keep this test short
    out = tmp_path / "demo"
    assert cli_main(["demo", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.strip().splitlines()[-1] == f"report: {out / 'report.md'}"
    report = (out / "report.md").read_text()
    for name in SHORT:
        assert f"({name}/report.md)" in report
        assert atomic.read_marker(out / name) is not None
        errors = pd.read_csv(out / name / "errors.csv")
        assert set(errors["quantity"]) >= {"wall_shear_stress"}
        assert (out / name / "shear_vs_time.png").is_file()
    times = pd.read_csv(out / "poiseuille" / "summary.csv")["time"].unique()
    assert times.max() == pytest.approx(0.3)
    # a re-run replaces the outputs cleanly
    assert cli_main(["demo", "--out", str(out), "--quiet"]) == 0
    assert capsys.readouterr().out.strip() == f"report: {out / 'report.md'}"


@pytest.mark.slow
def test_full_demo(tmp_path):
    report = demo.run_demo(tmp_path / "demo", verbose=False)
    text = report.read_text()
    assert "poiseuille/report.md" in text and "taylor_couette/report.md" in text
    for name in ("poiseuille", "taylor_couette"):
        errors = pd.read_csv(tmp_path / "demo" / name / "errors.csv")
        last = errors[(errors["quantity"] == "wall_shear_stress") & (errors["time"] == errors["time"].max())]
        assert (last["relative_error"] < 0.2).all()  # resolution 20 / 15 runs: the right magnitude, sign and wall


def test_demo_cylinder_case_is_compared_with_the_fem_reference(tmp_path, monkeypatch):
    monkeypatch.setattr(demo, "DEMO_CASES", {"cylinder_array": ("cylinder_array", 5, {}, 0.02, 0.01)})
    monkeypatch.setattr(demo, "DEMO_FEM_MESH", (32, 8))
    monkeypatch.setenv("MPSSHEAR_PYVISTA", "0")
    monkeypatch.setenv("MPSSHEAR_CACHE", str(tmp_path / "cache"))
    report = demo.run_demo(tmp_path / "demo", verbose=False).read_text()
    assert "(cylinder_array/report.md)" in report
    assert "![cylinder_array: wall shear stress along the cylinder](cylinder_array/shear_along_wall.png)" in report
    assert (tmp_path / "demo" / "cylinder_array" / "shear_along_wall.png").is_file()
    rows = {line.split("|")[1].strip(): line.split("|")[2:4] for line in report.splitlines() if line.startswith("| ") and "[" in line}
    solver_u, fem_u = (float(v) for v in rows["superficial velocity [m/s]"])
    # the run stops at t = 0.02 s, 0.14 of the start-up's time constant: far from the steady speed
    assert 0 < solver_u < 0.5 * fem_u
    assert list((tmp_path / "cache" / "references").glob("cylinder_array-*.npz"))
