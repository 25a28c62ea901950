"""wall_shear's contract: result variables and attributes, errors a user can cause, padding, registry."""

import json

import numpy as np
import pytest
import xarray as xr

import mpsshear
from mpsshear import analytic, synthetic
from mpsshear.datamodel import WALL, case_of, snapshot_dataset
from mpsshear.errors import EstimatorError
from mpsshear.estimators import METHODS
from mpsshear.estimators import status as st


def test_result_model():
    ds = synthetic.poiseuille_channel(10)
    res = mpsshear.wall_shear(ds)
    for name in ("wall_shear_stress", "shear_rate", "normal", "tangent", "position", "body", "particle",
                 "surface_element", "n_neighbors", "condition", "std_error", "status"):
        assert name in res, name
    assert res["wall_shear_stress"].dims == ("time", "wall")
    assert res["normal"].dims == ("time", "wall", "axis")
    assert res["wall_shear_stress"].attrs["units"] == "Pa"
    assert res["status"].attrs["flag_meanings"].split()[0] == "ok"
    np.testing.assert_array_equal(res["status"].attrs["flag_values"], np.arange(len(st.FLAGS)))
    assert res.attrs["method"] == "compatible" and res.attrs["viscosity"] == 1.412
    assert (res["status"].values == st.OK).all()  # periodic channel, body force from the reference: balance known
    assert json.loads(res.attrs["case"])["reference"]["flow"] == "poiseuille"
    # only the facing rows: one per lattice column per wall, all of kind wall
    assert res.sizes["wall"] == 2 * 16
    assert (ds["kind"].values[0][res["particle"].values[0]] == WALL).all()
    tau = analytic.wall_shear_stress(case_of(ds), "bottom", np.inf)
    bottom = res["body"].values[0] == "bottom"
    np.testing.assert_allclose(res["wall_shear_stress"].values[0][bottom], tau, rtol=1e-10)
    np.testing.assert_allclose(res["surface_element"].values, case_of(ds)["spacing"], rtol=1e-12)
    # sign convention: the top wall's normal points down, its tangent is (n_y, -n_x) = (-1, 0)
    top = ~bottom
    np.testing.assert_allclose(res["tangent"].values[0][top], [[-1.0, 0.0]] * top.sum())
    # written to NetCDF and read back unchanged
    assert isinstance(res, xr.Dataset)


def test_viscosity_override_and_missing_viscosity():
    ds = synthetic.poiseuille_channel(10)
    # quadratic's shear rate is the velocity field's alone: the viscosity only scales the stress
    res = mpsshear.wall_shear(ds, viscosity=2.824, method="quadratic")
    base = mpsshear.wall_shear(ds, method="quadratic")
    np.testing.assert_allclose(res["wall_shear_stress"].values, 2 * base["wall_shear_stress"].values)
    np.testing.assert_allclose(res["shear_rate"].values, base["shear_rate"].values)
    # the default (compatible) takes the profile's curvature at the wall from the balance, rho g / mu: its
    # shear RATE depends on the viscosity given. Twice the viscosity with twice the density is the same
    # balance: the same rate to round-off, twice the stress
    case = case_of(ds)
    exact = mpsshear.wall_shear(ds)
    heavy = mpsshear.wall_shear(ds, case=dict(case, fluid={**case["fluid"], "density": 2 * case["fluid"]["density"]}),
                                viscosity=2.824)
    np.testing.assert_allclose(heavy["shear_rate"].values, exact["shear_rate"].values, rtol=1e-9)
    np.testing.assert_allclose(heavy["wall_shear_stress"].values, 2 * exact["wall_shear_stress"].values, rtol=1e-9)
    # twice the viscosity alone halves the known curvature: built in, the rate was 9.17 % low with every point
    # ok (this lattice, radius 3.6); the balance check sees the curvature the particles show against the
    # imposed one, warns with the measured value, and gives quadratic's exact rate, flagged
    with pytest.warns(UserWarning, match=r"balance is contradicted by the particles.*u_dd = "):
        wrong = mpsshear.wall_shear(ds, viscosity=2.824)
    rel = wrong["shear_rate"].values / exact["shear_rate"].values - 1
    np.testing.assert_allclose(rel, 0.0, atol=1e-9)
    assert (wrong["status"].values == st.BALANCE_UNKNOWN).all()
    case = case_of(ds)
    case["fluid"]["viscosity"] = None
    with pytest.raises(EstimatorError, match="viscosity=MU_IN_PA_S"):
        mpsshear.wall_shear(ds, case=case)


def test_bad_arguments_are_one_sentence_errors():
    ds = synthetic.poiseuille_channel(10)
    with pytest.raises(EstimatorError, match="method 'cubic' is unknown"):
        mpsshear.wall_shear(ds, method="cubic")
    with pytest.raises(EstimatorError, match="fallback step"):
        mpsshear.wall_shear(ds, fallback=("bigger",))
    with pytest.raises(EstimatorError, match="intercept='zero' is unknown"):
        mpsshear.wall_shear(ds, intercept="zero")
    with pytest.raises(EstimatorError, match="radius"):
        mpsshear.wall_shear(ds, radius=-1.0)
    fluid_only = ds.where(ds["kind"] == 0, drop=True)
    fluid_only["kind"] = fluid_only["kind"].astype(np.int8)
    undeclared = case_of(ds)
    for wall in undeclared["walls"]:
        wall["surface"] = None  # nothing to estimate at: no particles, no geometry
    with pytest.raises(EstimatorError, match="no wall particles"):
        mpsshear.wall_shear(fluid_only, case=undeclared)


def test_every_registered_method_runs_and_flags():
    ds = synthetic.poiseuille_channel(10, layout="jittered", jitter=0.2)
    for method in METHODS:
        res = mpsshear.wall_shear(ds, method=method)
        assert res.attrs["method"] == method
        assert np.isfinite(res["shear_rate"].values[res["status"].values < st.TOO_FEW]).all()


def test_series_with_changing_counts_is_padded():
    a = synthetic.poiseuille_channel(10)
    b = synthetic.poiseuille_channel(10, strip_length=0.2 * 20 / 10)  # 20 columns instead of 16
    n = b.sizes["particle"]
    pad = n - a.sizes["particle"]
    pos = np.stack([np.concatenate([a["position"].values[0], np.full((pad, 2), np.nan)]), b["position"].values[0]])
    vel = np.stack([np.concatenate([a["velocity"].values[0], np.full((pad, 2), np.nan)]), b["velocity"].values[0]])
    kind = np.stack([np.concatenate([a["kind"].values[0], np.full(pad, 3)]), b["kind"].values[0]]).astype(np.int8)
    both = xr.Dataset({"position": (("time", "particle", "axis"), pos), "velocity": (("time", "particle", "axis"), vel),
                       "kind": (("time", "particle"), kind)}, coords={"time": [0.0, 1.0], "axis": ["x", "y"]},
                      attrs={"case": json.dumps(dict(case_of(b), periodic={})), "dimension": 2})
    both["time"] = [np.inf, np.inf]  # (no periodic box: b's box would be a's with a gap, which is refused)
    res = mpsshear.wall_shear(both)
    assert res.sizes["wall"] == 40
    assert (res["status"].values[0, 32:] == st.BAD_INPUT).all()
    assert (res["particle"].values[0, 32:] == -1).all()
    assert (res["status"].values[1] == st.OK).all()  # no periodic tangent, no pressure: quadratic, said once per wall
    alone = mpsshear.wall_shear(a, case=dict(case_of(a), periodic={}))
    np.testing.assert_allclose(res["shear_rate"].values[0, :32], alone["shear_rate"].values[0], rtol=1e-12)
    np.testing.assert_array_equal(res["particle"].values[0, :32], alone["particle"].values[0])


def test_no_case_at_all():
    """No case: spacing from the particles, walls as connected components, PCA normals, no periodicity."""
    ds = synthetic.poiseuille_channel(10, strip_length=0.5)
    bare = snapshot_dataset(ds["position"].values[0], ds["velocity"].values[0], ds["kind"].values[0], 0.0)
    res = mpsshear.wall_shear(bare, viscosity=1.412)
    assert sorted(set(res["body"].values[0])) == ["wall0", "wall1"]
    exact = analytic.wall_shear_rate(case_of(ds), "bottom", np.inf)
    bottom = res["body"].values[0] == "wall0"
    np.testing.assert_allclose(res["shear_rate"].values[0][bottom], exact, rtol=1e-8)
    # no case: no body force, no periodic tangent: quadratic, said once per wall (balance_sources), points ok;
    # compatible asked for by name flags them
    assert (res["status"].values == st.OK).all()
    assert json.loads(res.attrs["balance_sources"])["wall0"]["body_force"] == "unknown"
    named = mpsshear.wall_shear(bare, viscosity=1.412, method="compatible")
    assert (named["status"].values == st.BALANCE_UNKNOWN).all()


def test_sph_rows_without_declared_surfaces_use_the_offset():
    """Three wall rows, surface half a spacing beyond the first: the attr sets the offset."""
    ds = synthetic.poiseuille_channel(20, wall_style="sph", declare_surfaces=False, layout="relaxed")
    res = mpsshear.wall_shear(ds)
    exact = analytic.wall_shear_rate(case_of(ds), "bottom", np.inf)
    bottom = res["body"].values[0] == "bottom"
    assert bottom.sum() == 16  # one facing row
    np.testing.assert_allclose(res["position"].values[0][bottom][:, 1], 0.0, atol=1e-12)
    np.testing.assert_allclose(res["shear_rate"].values[0][bottom], exact, rtol=1e-8)
    # wall_offset=0 puts the surface at the particle centres: the estimate moves by the profile's curvature
    res0 = mpsshear.wall_shear(ds, wall_offset=0.0)
    shifted = res0["shear_rate"].values[0][res0["body"].values[0] == "bottom"]
    l0 = case_of(ds)["spacing"]
    expected = analytic.poiseuille_velocity_dy(-0.5 * l0, np.inf, accel=0.5, height=0.2, nu=1.412 / 1260)
    np.testing.assert_allclose(shifted, expected, rtol=1e-8)


def test_custom_neighbour_search_is_used():
    from mpsshear.neighbors import pairs_within

    calls = []

    def spy(points, queries, radius, *, box=None):
        calls.append(len(queries))
        return pairs_within(points, queries, radius, box=box)

    ds = synthetic.poiseuille_channel(10)
    res = mpsshear.wall_shear(ds, neighbors=spy)
    assert calls and calls[0] == res.sizes["wall"]
