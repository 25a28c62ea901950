"""The study's body-flow rows (mpsshear.study.bodies): each figure recomputed here from the estimate and
the exact flow by an independent route, and the exact references against closed forms."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import mpsshear
from mpsshear import analytic, synthetic_bodies as sb
from mpsshear.estimators import status as st
from mpsshear.study import bodies
from mpsshear.study.runs import _body_rows

MU = sb.GLYCERIN["viscosity"]
A = sb.RADIUS


def test_exact_abs_integrals_match_closed_forms():
    """Closed forms: strain 16 mu E a; shear mu gamma a (4 sqrt 3 + 2 pi / 3); sphere (3/2) pi^2 mu U a.
    The midpoint ring of 4096 points has an O(h^2) error at the kinks of |tau| (h = 2 pi / 4096: ~2e-6),
    the 4e4-point Fibonacci sphere O(1/N) (~3e-5): tolerances 1e-5 and 1e-4."""
    strain = {"flow": "cylinder_strain", "strain_rate": 2.0, "radius": A, "center": [0.1, 0.0], "mu": MU}
    shear = {"flow": "cylinder_shear", "shear_rate": 2.0, "radius": A, "center": [0.0, 0.0], "mu": MU}
    sphere = {"flow": "sphere_stokes", "stream": [0.0, 0.02, 0.0], "radius": A, "center": [0.0, 0.0, 0.0], "mu": MU}
    assert bodies.exact_abs_integral(strain) == pytest.approx(16 * MU * 2.0 * A, rel=1e-5)
    assert bodies.exact_abs_integral(shear) == pytest.approx(MU * 2.0 * A * (4 * np.sqrt(3) + 2 * np.pi / 3), rel=1e-5)
    assert bodies.exact_abs_integral(sphere) == pytest.approx(1.5 * np.pi**2 * MU * 0.02 * A, rel=1e-4)


@pytest.mark.parametrize("case", [bodies.BodyCase("cylinder_shear", "mps", 5, True),
                                  bodies.BodyCase("cylinder_strain", "sph", 5, False)])
def test_body_rows_are_the_errors_against_the_exact_flow(case):
    """Rows of body_table equal the errors recomputed from wall_shear's result here (1e-9: the same
    numbers summed in another order), with the exact torque -2 pi mu gamma a^2 (shear) or 0 (strain)."""
    table = bodies.body_table("custom", ("quadratic", "lsq2d"), cases=[case])
    assert list(table["method"]) == ["quadratic", "lsq2d"] and (table["refused"] == "").all()
    ds = case.dataset()
    rate = 1.0
    if case.flow == "cylinder_shear":
        exact_fn, kw, torque_exact = analytic.cylinder_shear_wall_traction, {"shear_rate": rate}, -2 * np.pi * MU * A**2
        abs_exact = MU * rate * A * (4 * np.sqrt(3) + 2 * np.pi / 3)
    else:
        exact_fn, kw, torque_exact = analytic.cylinder_strain_wall_traction, {"strain_rate": rate}, 0.0
        abs_exact = 16 * MU * rate * A
    for row in table.itertuples(index=False):
        res = mpsshear.wall_shear(ds, method=row.method)
        pos, tan = res["position"].values[0], res["tangent"].values[0]
        tau, status = res["wall_shear_stress"].values[0], res["status"].values[0]
        trac = exact_fn(pos, radius=A, mu=MU, **kw)
        want = trac[:, 0] * tan[:, 0] + trac[:, 1] * tan[:, 1]
        good = (status < st.FAILED) & np.isfinite(tau)
        # the scale is the largest exact magnitude on the wall points (tangential traction: |want|)
        err = np.abs(tau - want)[good] / np.abs(want).max()
        assert row.median_error == pytest.approx(np.median(err), rel=1e-9)
        assert row.max_error == pytest.approx(err.max(), rel=1e-9)
        assert row.ok_fraction == pytest.approx(np.mean(status == 0), abs=0)
        el = res["surface_element"].values[0]
        assert row.abs_integral_error == pytest.approx(np.abs(tau[good]) @ el[good] / abs_exact - 1, abs=1e-5)
        torque = np.sum(((pos[:, 0] * tan[:, 1] - pos[:, 1] * tan[:, 0]) * tau * el)[good])
        assert row.force == pytest.approx(torque, rel=1e-9)
        assert row.force_exact == pytest.approx(torque_exact, rel=1e-12, abs=0)
        assert row.force_error == pytest.approx((torque - torque_exact) / (2 * np.pi * MU * rate * A**2), rel=1e-9)
        assert row.seconds > 0 and row.particles == ds.sizes["particle"]


def test_quick_rows_written_and_read_back(tmp_path):
    """The quick study's body rows: both cylinders and the sphere, the sphere's exact viscous drag
    4 pi mu a U; run=False reads the table written before; custom studies have none."""
    said = []
    rows = _body_rows("quick", ("quadratic",), tmp_path, True, said.append)
    assert [c.case_id for c in bodies.body_cases("quick")] == list(rows["case"])
    sphere = rows[rows["flow"] == "sphere_stokes"].iloc[0]
    assert sphere["force_exact"] == pytest.approx(4 * np.pi * MU * A * sb.STREAM_SPEED, rel=1e-12)
    assert sphere["force_error"] == pytest.approx(sphere["force"] / sphere["force_exact"] - 1, rel=1e-12)
    again = _body_rows("quick", ("quadratic",), tmp_path, False, said.append)
    pd.testing.assert_frame_equal(again, rows, check_dtype=False, rtol=1e-9)
    assert _body_rows("custom", ("quadratic",), tmp_path / "x", True, said.append) is None
    text = bodies.bodies_markdown(rows)
    assert text.count("\n| ") == 1 + len(rows) and "cylinder_shear_mps_r10_declared | quadratic" in text
