"""Wall pressure, pressure / viscous / total force, torques and coefficients on exact Stokes flows past
bodies (PHYSICS.md section 7), on layouts like a solver's (body_flows.py: MPS wall rows, jittered fluid)."""

import numpy as np
import pytest

import mpsshear
from mpsshear import synthetic
from mpsshear.datamodel import case_of
from mpsshear.case import load_case
from mpsshear.errors import CaseError
from mpsshear.estimators import status as st

from body_flows import MU, RHO, cylinder_flow, sphere_flow


def _theta(res):
    pos = res["position"].values[0]
    return np.arctan2(pos[:, 1], pos[:, 0])


@pytest.fixture(scope="module")
def strain():
    ds, exact = cylinder_flow("strain", per_radius=20, jitter=0.15)
    return ds, exact, mpsshear.wall_shear(ds)


@pytest.fixture(scope="module")
def shear():
    ds, exact = cylinder_flow("shear", per_radius=20, jitter=0.15)
    return ds, exact, mpsshear.wall_shear(ds)


def test_wall_pressure_follows_the_exact_cylinder_pressure(strain):
    _, exact, res = strain
    p = res["wall_pressure"].values[0]
    assert (res["pressure_status"].values == st.OK).all()
    err = np.abs(p - exact["p"](_theta(res))) / (4 * MU)  # max |p| = 4 mu E a^2 / a^2
    # the cubic fit's truncation at reach 5.4 l0 = 0.27 a scales as (0.27)^4 ~ 0.5 %: 1 % median, 2 % max
    assert np.median(err) < 0.01 and err.max() < 0.02
    assert res["wall_pressure"].attrs["units"] == "Pa"


def test_pressure_force_and_torque_of_symmetric_flows_vanish(strain, shear):
    for _, exact, res in (strain, shear):
        out = mpsshear.drag(res)
        p_scale = float(np.nansum(np.abs(res["wall_pressure"].values[0]) * res["surface_element"].values[0]))
        # exact: zero by symmetry; the discrete sum keeps the pressure error's odd modes only
        assert np.abs(out["pressure_force"].values).max() < 0.01 * p_scale
        # on a circle about its centre n is radial: (x - c) x n = 0 for every element
        assert abs(out["pressure_torque"].item()) < 1e-12 * p_scale
        assert out["pressure_coverage"].item() == 1.0
        np.testing.assert_allclose(out["total_force"].values, out["viscous_force"].values + out["pressure_force"].values)
        np.testing.assert_array_equal(out["drag_force"].values, out["viscous_force"].values)


def test_shear_torque_is_the_viscous_one(shear):
    _, exact, res = shear
    out = mpsshear.drag(res)
    assert out["torque_centre_source"].item() == "cylinder centre"
    # -2 pi mu gamma a^2; the shear fit's own accuracy on this coarse layout is checked elsewhere (test_bodies_fit): within 10 % here
    assert out["total_torque"].item() == pytest.approx(exact["torque"], rel=0.10)
    assert out["total_torque"].item() == pytest.approx(out["viscous_torque"].item(), abs=1e-12 * abs(exact["torque"]))


def test_background_pressure_gives_no_force_on_a_closed_body():
    ds, _ = cylinder_flow("strain", per_radius=20, jitter=0.15)
    q = 0.5 * RHO * (1.0 * 1.0) ** 2  # dynamic pressure of the strain's wall speed E a
    ds_bg, _ = cylinder_flow("strain", per_radius=20, jitter=0.15, background=10 * q)
    res, res_bg = mpsshear.wall_shear(ds), mpsshear.wall_shear(ds_bg)
    # the fit has a constant column: the wall values shift by the constant, to round-off
    shift = res_bg["wall_pressure"].values - res["wall_pressure"].values
    assert np.abs(shift - 10 * q).max() < 1e-9 * 10 * q
    out, out_bg = mpsshear.drag(res), mpsshear.drag(res_bg)
    assert out_bg["surface_closure"].item() < 1e-12  # a full ring: sum n dS = 0 to round-off
    assert out_bg["pressure_reference"].item() == pytest.approx(out["pressure_reference"].item() + 10 * q, rel=1e-12)
    scale = 10 * q * 2 * np.pi  # the background's |p| dS
    assert np.abs(out_bg["pressure_force"].values - out["pressure_force"].values).max() < 1e-12 * scale


def test_open_wall_keeps_the_absolute_pressure():
    ds = synthetic.poiseuille_channel(20)
    n = ds.sizes["particle"]
    ds["pressure"] = (("time", "particle"), np.full((1, n), 100.0), {"units": "Pa"})
    out = mpsshear.drag(mpsshear.wall_shear(ds))
    lo, hi = case_of(ds)["periodic"]["x"]
    length = hi - lo  # the strip's periodic length
    for wall, sign in (("bottom", -1.0), ("top", 1.0)):
        sel = out.sel(body=wall)
        assert sel["surface_closure"].item() == pytest.approx(1.0)
        assert sel["pressure_reference"].item() == 0.0
        # -p n dS: the bottom wall (n = +y) is pushed down by 100 Pa over its length
        np.testing.assert_allclose(sel["pressure_force"].values[0], [0.0, sign * 100.0 * length], atol=1e-9)


def test_no_pressure_field_gives_viscous_force_and_says_pressure_is_missing(shear):
    ds, _, _ = shear
    res = mpsshear.wall_shear(ds.drop_vars("pressure"))
    assert (res["pressure_status"].values == st.NO_PRESSURE).all()
    assert np.isnan(res["wall_pressure"].values).all()
    out = mpsshear.drag(res)
    assert np.isfinite(out["viscous_force"].values).all()
    assert np.isnan(out["pressure_force"].values).all() and np.isnan(out["total_force"].values).all()
    assert out["pressure_force"].attrs["missing"] == "pressure force unknown: the snapshots have no pressure field"
    assert out["pressure_missing"].item() == "the snapshots have no pressure field"


def test_every_method_gets_a_wall_pressure(strain):
    ds, exact, _ = strain
    for method in ("quadratic", "linear", "lsq2d", "wall_force"):
        res = mpsshear.wall_shear(ds, method=method)
        p = res["wall_pressure"].values[0]
        assert np.median(np.abs(p - exact["p"](_theta(res)))) < 0.01 * 4 * MU, method


def test_coefficients_from_the_case(shear):
    ds, _, res = shear
    case = load_case({**case_of(ds), "coefficients": {"velocity": 2.0, "length": 0.5,
                                                                         "moment_centre": [1.0, 0.0]}})
    out = mpsshear.drag(res, case)
    q = 0.5 * RHO * 2.0**2
    for suffix, part in (("", "total"), ("_viscous", "viscous"), ("_pressure", "pressure")):
        force = out[f"{part}_force"].values[0, 0]
        assert out[f"drag_coefficient{suffix}"].item() == pytest.approx(force[0] / (q * 0.5), rel=1e-12)
        assert out[f"lift_coefficient{suffix}"].item() == pytest.approx(force[1] / (q * 0.5), rel=1e-12)
        # about (1, 0) instead of the centre: M + (c - m) x F with c - m = (-1, 0)
        moment = out[f"{part}_torque"].item() - force[1]
        assert out[f"moment_coefficient{suffix}"].item() == pytest.approx(moment / (q * 0.5 * 0.5), rel=1e-12)
    assert out["drag_coefficient"].item() == pytest.approx(
        out["drag_coefficient_viscous"].item() + out["drag_coefficient_pressure"].item(), rel=1e-12)


def test_coefficient_case_errors():
    base = {"dimension": 2, "fluid": {"density": 1000.0, "viscosity": 1e-3}}
    with pytest.raises(CaseError, match="'coefficients.length' is missing"):
        load_case({**base, "coefficients": {"velocity": 1.0}})
    with pytest.raises(CaseError, match="not perpendicular"):
        load_case({**base, "coefficients": {"velocity": 1.0, "length": 1.0, "lift_direction": [1.0, 1.0]}})
    with pytest.raises(CaseError, match="'coefficients.area' is missing"):
        load_case({**base, "dimension": 3, "coefficients": {"velocity": 1.0, "length": 1.0}})
    case = load_case({**base, "coefficients": {"velocity": 1.0, "length": 1.0, "drag_direction": [2.0, 0.0]}})
    assert case["coefficients"]["drag_direction"] == [1.0, 0.0] and case["coefficients"]["density"] == 1000.0


def test_stokes_sphere_pressure_force_and_background():
    """The 3D Stokes sphere declared as a sphere, a/l0 = 10 (issue 18's target): pressure drag within 3 %
    of 2 pi mu a U (measured -2.3 %), unchanged by a background pressure of 10 x 1/2 rho U^2."""
    ds, exact = sphere_flow(per_radius=10, layers=7, declare=True)
    res = mpsshear.wall_shear(ds)
    res_bg = res.copy(deep=True)  # the fit's shift by a constant is exact (the 2D test): add it to the wall values
    res_bg["wall_pressure"] += 10 * 0.5 * RHO
    out, out_bg = mpsshear.drag(res), mpsshear.drag(res_bg)
    f = out["pressure_force"].values[0, 0]
    assert f[0] == pytest.approx(exact["pressure"], rel=0.03)
    assert np.abs(f[1:]).max() < 0.01 * exact["pressure"]
    assert out["surface_closure"].item() < 1e-6  # the sphere's Voronoi elements close
    np.testing.assert_allclose(out_bg["pressure_force"].values, out["pressure_force"].values, rtol=0,
                               atol=1e-9 * exact["pressure"])
    np.testing.assert_allclose(out_bg["total_force"].values, out["total_force"].values, rtol=0,
                               atol=1e-9 * exact["total"])
    assert out["total_torque"].dims == ("time", "body", "xyz")
    assert out["torque_centre_source"].item() == "sphere centre"
    # p = -(3/2) mu U x / a^2 on the surface: the pressure torque about the centre vanishes (n radial)
    assert np.abs(out["pressure_torque"].values).max() < 1e-9 * exact["pressure"]


def test_wall_force_on_sph_wall_rows_is_flagged_not_trusted():
    """Issue 18 item 8: on walls whose rows start half a spacing inside the surface the MPS interaction
    sum reads half the stress (exactly -50 % on plane Couette); it was flagged ok."""
    from mpsshear import analytic

    exact = analytic.wall_shear_rate(case_of(synthetic.couette_channel(20)), "bottom", np.inf)
    mps = mpsshear.wall_shear(synthetic.couette_channel(20, wall_style="mps"), method="wall_force")
    assert (mps["status"].values == st.OK).all()
    bottom = mps["body"].values[0] == "bottom"
    assert np.mean(mps["shear_rate"].values[0][bottom]) == pytest.approx(exact, rel=0.03)  # measured -2.2 %
    with pytest.warns(UserWarning, match=r"0\.5 spacings inside their wall surface .* assumption_violated"):
        sph = mpsshear.wall_shear(synthetic.couette_channel(20, wall_style="sph"), method="wall_force")
    assert (sph["status"].values == st.ASSUMPTION_VIOLATED).all()
    assert np.isnan(sph["shear_rate"].values).all()
    assert np.isnan(mpsshear.drag(sph)["viscous_force"].values).all()  # never a trusted half


def test_analyze_reports_forces_coefficients_and_body_figures(tmp_path):
    import warnings

    import pandas as pd
    import xarray as xr

    from mpsshear import analyze
    from reference_solver.writer import SeriesWriter

    ds, _ = cylinder_flow("shear", per_radius=10, layers=7, jitter=0.15)
    case = {**case_of(ds), "coefficients": {"velocity": 1.0, "length": 2.0}}
    writer = SeriesWriter(tmp_path / "run", name="cyl", case=case)
    snap = ds.isel(time=0)
    for t in (1.0, 2.0):
        writer.write(t, snap["position"].values, {"velocity": snap["velocity"].values,
                                                  "kind": snap["kind"].values.astype(np.int32),
                                                  "pressure": snap["pressure"].values})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        analyze(tmp_path / "run", out=tmp_path / "out", figures=True)
    summary = pd.read_csv(tmp_path / "out" / "summary.csv")
    q = 0.5 * RHO * 1.0**2
    np.testing.assert_allclose(summary["drag_coefficient"], summary["total_force_x"] / (q * 2.0), rtol=1e-9)
    np.testing.assert_allclose(summary["total_force_y"], summary["viscous_force_y"] + summary["pressure_force_y"],
                               rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(summary["drag_force_x"], summary["viscous_force_x"], rtol=1e-12)
    report = (tmp_path / "out" / "report.md").read_text()
    assert "## Forces per body (last snapshot)" in report and "VISCOUS force" in report
    for name in ("surface_cylinder.png", "force_vs_time.png"):
        assert (tmp_path / "out" / name).stat().st_size > 10_000 and f"({name})" in report
    with xr.open_dataset(tmp_path / "out" / "shear.nc") as nc:
        assert "wall_pressure" in nc and "total_force" in nc and "moment_coefficient_pressure" in nc
        assert int(nc["pressure_status"].max()) == st.OK
