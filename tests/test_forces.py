"""Drag and torque per body against the exact totals of mpsshear.analytic."""

import numpy as np
import pytest

import mpsshear
from mpsshear import analytic, synthetic
from mpsshear.datamodel import case_of
from mpsshear.errors import EstimatorError
from mpsshear.estimators import status as st


def test_taylor_couette_torque_on_both_cylinders():
    ds = synthetic.taylor_couette_annulus(20, omega=10.0)
    out = mpsshear.drag(mpsshear.wall_shear(ds))
    case = case_of(ds)
    for wall in ("inner", "outer"):
        exact = analytic.torque_per_length(case, wall, np.inf)
        assert out["torque"].sel(body=wall).item() == pytest.approx(exact, rel=1e-6)
        # a full ring feels no net force
        assert np.abs(out["drag_force"].sel(body=wall).values).max() < 1e-9 * abs(exact) / 0.05
    assert out["torque"].attrs["units"] == "N"
    np.testing.assert_array_equal(out["torque_centre"].sel(body="inner").values, case_of(ds)["walls"][0]["surface"]["cylinder"]["center"][:2])


def test_channel_drag_per_unit_depth():
    ds = synthetic.couette_channel(20, speed=0.4, strip_length=0.3)
    out = mpsshear.drag(mpsshear.wall_shear(ds))
    case = case_of(ds)
    for wall in ("bottom", "top"):
        exact = analytic.drag_per_length(case, wall, np.inf)
        np.testing.assert_allclose(out["drag_force"].sel(body=wall).values[0], exact, rtol=1e-9)
        assert out["coverage"].sel(body=wall).item() == 1.0
        # issue 19 item 7: a channel wall's torque is taken about its own plane point, not the file's origin:
        # the shear force lies along the wall, so its moment about a point of the wall is zero
        plane = next(w for w in case["walls"] if w["name"] == wall)["surface"]["plane"]
        assert out["torque_centre"].sel(body=wall).values.tolist() == plane["point"]
        assert out["torque_centre_source"].sel(body=wall).item() == "plane point"
        assert abs(out["torque"].sel(body=wall).item()) < 1e-9 * abs(exact[0]) * 0.3


def test_failed_particles_are_left_out_and_counted():
    ds = synthetic.poiseuille_channel(20)
    res = mpsshear.wall_shear(ds)
    res["status"].values[0, :4] = st.RANK_DEFICIENT
    out = mpsshear.drag(res)
    assert out["n_failed"].sel(body="bottom").item() == 4
    assert out["coverage"].sel(body="bottom").item() == pytest.approx(12 / 16)


def test_3d_torque_about_the_cylinder_axis():
    layers = 3
    ds = synthetic.taylor_couette_annulus(10, omega=10.0, dimension=3, depth_layers=layers)
    out = mpsshear.drag(mpsshear.wall_shear(ds))
    case = case_of(ds)
    depth = layers * case["spacing"]
    exact = analytic.torque_per_length(case, "inner", np.inf) * depth
    # 3D surface elements come from neighbour distances on the wall: within a few per cent
    assert out["torque"].sel(body="inner").item() == pytest.approx(exact, rel=0.03)
    assert out["torque"].attrs["units"] == "N m"


def test_drag_needs_a_result():
    with pytest.raises(EstimatorError, match="wall_shear"):
        mpsshear.drag(synthetic.poiseuille_channel(10))


def test_a_wall_without_any_trusted_estimate_has_no_drag_not_zero():
    ds = synthetic.poiseuille_channel(20)
    res = mpsshear.wall_shear(ds)
    bottom = res["body"].values == "bottom"
    res["status"].values[bottom] = st.RANK_DEFICIENT
    out = mpsshear.drag(res)
    assert np.isnan(out["drag_force"].sel(body="bottom").values).all()
    assert np.isnan(out["torque"].sel(body="bottom").item())
    assert np.isfinite(out["drag_force"].sel(body="top").values).all()


def test_region_as_dict_or_mask_restricts_the_sums():
    ds = synthetic.couette_channel(20, speed=0.4, strip_length=0.3)
    res = mpsshear.wall_shear(ds)
    whole = mpsshear.drag(res)
    x = res["position"].values[..., 0]
    by_dict = mpsshear.drag(res, region={"x": (0.0, 0.15)})
    by_mask = mpsshear.drag(res, region=x <= 0.15)
    xr_ = pytest.importorskip("xarray")
    xr_.testing.assert_identical(by_dict, by_mask)
    for wall in ("bottom", "top"):
        fraction = by_dict["region_fraction"].sel(body=wall).item()
        assert fraction == pytest.approx(0.5)
        np.testing.assert_allclose(by_dict["drag_force"].sel(body=wall).values,
                                   fraction * whole["drag_force"].sel(body=wall).values, rtol=1e-9)
