"""The study's cylinder-array figures (issue 20 item 3): each is drawn from the rows and profiles
alone, and holds their numbers.

A synthetic table (known errors at a/l0 = 5, 10, 20, two regimes, a refused row) checks what each
figure draws; the quick row (a/l0 = 5, Stokes, two methods) checks that the profiles written beside
the table reproduce the table's own tau_w and C_p L2 errors (the same numbers, recomputed from the
drawn points and the FEM line to round-off), and that ``mpsshear study --tables-only``'s path
(the CSVs read back) writes the same figures.
"""

import math

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("skfem")

from mpsshear.report import cylinder_figures as cf  # noqa: E402
from mpsshear.study.cylinder_array import (COLUMNS, PROFILE_COLUMNS, cylinder_markdown, cylinder_table,  # noqa: E402
                                           profiles_frame)
from mpsshear.study.figures import write_cylinder_figures  # noqa: E402
from mpsshear.study.runs import cylinder_outputs  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"


def synthetic_table() -> pd.DataFrame:
    rows = []
    for asked, reached in (("0.1", (0.0999, 0.0999, 0.1)), ("10", (9.35, 9.35, 9.37))):
        for k, res in enumerate((5, 10, 20)):
            for j, method in enumerate(("compatible", "linear")):
                sign = -1 if (k + j) % 2 else 1
                err = sign * 0.2 / res ** (1 + j)
                rows.append({"case": f"cylinder_array_r{res}_re{asked}", "resolution": res, "reynolds": reached[k],
                             "method": method, "particles": 100 * res, "solver_seconds": 1.0, "u_error": 0.01,
                             "viscous_error": err, "pressure_error": 2 * err, "total_error": 1.5 * err,
                             "balance_error": 1.5 * err + 1e-4, "cd_error": err, "tau_error": abs(err) / 2,
                             "cp_error": 0.1, "seconds": 0.01 * res * (1 + j), "refused": ""})
    rows.append({**rows[0], "method": "paper", "refused": "no wall points", "viscous_error": math.nan})
    return pd.DataFrame(rows, columns=list(COLUMNS))


def test_regime_from_the_case_id_groups_reached_reynolds_numbers():
    assert cf.regime("cylinder_array_r10_re10", 9.35) == "10"
    assert cf.regime("cylinder_array_r20_re0.1", 0.1000104) == "0.1"
    assert cf.regime("custom", 9.37) == "9.4"
    assert cf.regime_title("0.1") == "Stokes (Re 0.1)" and cf.regime_title("10") == "Re 10"


def test_force_and_speed_figures_draw_the_table_rows():
    table = synthetic_table()
    _, drawn = cf.force_resolution_figure(table, ["compatible", "linear", "paper"])
    assert {k[0] for k in drawn} == {"0.1", "10"}  # 9.35 and 9.37 on one line
    assert not any(k[2] == "paper" for k in drawn)  # refused: not drawn
    for (key, col, method), (res, err) in drawn.items():
        rows = table[(table["method"] == method) & table["case"].str.endswith(f"_re{key}")].sort_values("resolution")
        np.testing.assert_array_equal(res, [5, 10, 20])
        np.testing.assert_allclose(err, 100 * np.abs(rows[col].to_numpy()), rtol=1e-15)
    assert len(drawn) == 2 * 3 * 2
    _, drawn = cf.speed_error_figure(table, ["compatible", "linear"])
    assert len(drawn) == 2 * 2 * 2
    for (key, col, method), (err, sec, res) in drawn.items():
        rows = table[(table["method"] == method) & table["case"].str.endswith(f"_re{key}")].sort_values("resolution")
        np.testing.assert_allclose(err, 100 * np.abs(rows[col].to_numpy()), rtol=1e-15)
        np.testing.assert_allclose(sec, rows["seconds"].to_numpy(), rtol=1e-15)
        np.testing.assert_array_equal(res, rows["resolution"].to_numpy())


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    work = tmp_path_factory.mktemp("cyl")
    collected = []
    table = cylinder_table("quick", ["compatible", "linear"], work=work, profiles=collected)
    return table, profiles_frame(collected)


def test_the_profiles_hold_the_tables_surface_errors(quick):
    table, profiles = quick
    assert list(profiles.columns) == list(PROFILE_COLUMNS)
    key = cf.regime(table["case"].iloc[0], table["reynolds"].iloc[0])
    _, drawn = cf.theta_figure(profiles, key, ["compatible", "linear"])
    res = float(table["resolution"].iloc[0])
    th_f, tau_f = drawn[(res, "tau_w", "fem")]
    _, cp_f = drawn[(res, "C_p", "fem")]
    assert np.all(np.diff(th_f) >= 0) and len(th_f) > 100
    q = float(profiles["q"].iloc[0])
    p_f = cp_f * q  # the FEM's wall pressure, mean removed
    for method in ("compatible", "linear"):
        row = table[table["method"] == method].iloc[0]
        th, tau = drawn[(res, "tau_w", method)]
        thp, cp = drawn[(res, "C_p", method)]
        # the table's L2 errors again, from the drawn points and the drawn FEM line
        tau_ref = np.interp(th, th_f, tau_f, period=360.0)
        l2 = math.sqrt(np.mean((tau - tau_ref) ** 2)) / np.abs(tau_f).max()
        assert l2 == pytest.approx(row["tau_error"], rel=1e-9, abs=1e-12)
        pf = np.interp(thp, th_f, p_f, period=360.0)
        l2p = math.sqrt(np.mean((cp * q - (pf - pf.mean())) ** 2)) / np.abs(p_f).max()
        assert l2p == pytest.approx(row["cp_error"], rel=1e-9, abs=1e-12)


def test_figures_from_the_tables_alone_and_read_back(quick, tmp_path):
    table, profiles = quick
    made = write_cylinder_figures(tmp_path / "a", table, profiles, ["compatible", "linear"], "compatible")
    names = [name for name, _ in made]
    assert names == ["cylinder_array_force_error.png", "cylinder_array_speed_error.png", "cylinder_array_theta_re0.1.png"]
    for name in names:
        assert (tmp_path / "a" / name).read_bytes()[:8] == PNG
    # --tables-only: the CSVs written by a run, read back, give the same rows and figures
    out = tmp_path / "b"
    out.mkdir()
    table.to_csv(out / "cylinder_array_table.csv", index=False)
    profiles.to_csv(out / "cylinder_array_profiles.csv", index=False)
    rows, figs = cylinder_outputs("quick", ["compatible", "linear"], out, False, tmp_path / "work")
    assert [n for n, _ in figs] == names
    pd.testing.assert_frame_equal(rows[list(COLUMNS[:-1])], table[list(COLUMNS[:-1])], check_dtype=False)
    md = cylinder_markdown(rows, figs)
    assert all(f"]({name})" in md for name in names)


def test_splice_replaces_only_the_cylinder_section():
    from mpsshear.study.cylinder_array import HEADING, splice_section

    new = f"\n{HEADING}\n\nnew rows\n"
    text = f"# study\n\ntext\n\n{HEADING}\n\nold rows\n\n## next\n\nkeep\n"
    assert splice_section(text, new) == f"# study\n\ntext\n\n{HEADING}\n\nnew rows\n\n## next\n\nkeep\n"
    assert splice_section(f"# study\n\ntext\n\n{HEADING}\n\nold\n", new) == f"# study\n\ntext\n\n{HEADING}\n\nnew rows\n"
    assert splice_section("# study\n", new) == f"# study\n\n{HEADING}\n\nnew rows\n"


def test_study_cylinder_only_tables_only_rewrites_its_section(quick, tmp_path, capsys):
    from mpsshear.cli import main
    from mpsshear.study.cylinder_array import HEADING

    table, profiles = quick
    out = tmp_path / "out"
    # nothing to read: one line naming the folder and the fix, exit 2
    assert main(["study", "paper", "--cylinder-only", "--tables-only", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no cylinder_array_table.csv" in err[0] and "without --tables-only" in err[0]
    out.mkdir()
    table.to_csv(out / "cylinder_array_table.csv", index=False)
    profiles.to_csv(out / "cylinder_array_profiles.csv", index=False)
    (out / "study.md").write_text(f"# study\n\nkept\n\n{HEADING}\n\nstale rows\n")
    assert main(["study", "paper", "--cylinder-only", "--tables-only", "--out", str(out), "--quiet"]) == 0
    md = (out / "study.md").read_text()
    assert md.startswith("# study\n\nkept\n\n" + HEADING) and "stale rows" not in md
    assert md.count(HEADING) == 1 and "](cylinder_array_force_error.png)" in md
    assert f"{100 * table['viscous_error'].iloc[0]:+.1f}" in md
    assert (out / "cylinder_array_theta_re0.1.png").read_bytes()[:8] == PNG
