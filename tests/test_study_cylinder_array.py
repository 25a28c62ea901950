"""The study's cylinder-array row (issue 20 item 3), quick: a/l0 = 5, Stokes, the default estimator.

The row's figures are recomputed independently here: the solver's superficial velocity from the
snapshot files, the forces from ``mpsshear.analyze`` (the pipeline a user runs) on the same run,
against the FEM reference read again. Bounds against the FEM: U within 6 % (the issue's 3 % at
a/l0 = 10, the solver's layout error first order in l0); the total force within 15 % of the balance
(the default's own error on the exact FEM field at this layout is -10.2 %,
docs/cylinder_array.md, plus the solver's U error).
"""

import json
import math

import numpy as np
import pytest

pytest.importorskip("skfem")

from mpsshear import analyze  # noqa: E402
from mpsshear.io import list_snapshots, read_snapshot  # noqa: E402
from mpsshear.references.cylinder_array import reference  # noqa: E402
from mpsshear.study.cylinder_array import cylinder_cases, cylinder_markdown, cylinder_table, fem_params  # noqa: E402


def test_quick_cylinder_row_recomputed_and_within_bounds(tmp_path):
    (case,) = cylinder_cases("quick")
    table = cylinder_table("quick", ["compatible"], work=tmp_path)
    assert len(table) == 1 and not table["refused"].iloc[0]
    row = table.iloc[0]
    run = tmp_path / case.case_id
    case_dict = json.loads((run / "case.json").read_text())
    ref = reference(**fem_params(case_dict, case.reynolds, case.n_theta, case.n_radial))
    snaps = list_snapshots(run)
    last = snaps[len(snaps) * 2 // 3:]
    a = case_dict["walls"][0]["surface"]["cylinder"]["radius"]
    L = case_dict["periodic"]["x"][1] - case_dict["periodic"]["x"][0]
    speeds = []
    for snap in last:
        ds = read_snapshot(snap)
        ux = ds["velocity"].values[0, :, 0][ds["kind"].values[0] == 0]
        speeds.append(ux.mean() * (1 - math.pi * a * a / (L * L)))
    assert row["u_error"] == pytest.approx(np.mean(speeds) / ref.superficial_velocity - 1, abs=1e-12)
    res = analyze(run, write=False, quiet=True)
    k = len(snaps) - len(last)
    for col, var, fem in (("viscous_error", "viscous_force", ref.force_viscous[0]),
                          ("pressure_error", "pressure_force", ref.force_pressure[0]),
                          ("total_error", "total_force", ref.force_total[0])):
        mean = float(res[var].values[k:, 0, 0].mean())
        assert row[col] == pytest.approx(mean / fem - 1, abs=1e-9), col
    total = float(res["total_force"].values[k:, 0, 0].mean())
    assert row["balance_error"] == pytest.approx(total / ref.balance - 1, abs=1e-9)
    assert abs(row["u_error"]) <= 0.06
    assert abs(row["balance_error"]) <= 0.15
    assert 0 <= row["tau_error"] < 1 and row["seconds"] > 0
    md = cylinder_markdown(table)
    assert "cylinder_array_r5_re0.1" in md and f"{100 * row['viscous_error']:+.1f}" in md
