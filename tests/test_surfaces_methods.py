"""Every fit method and ``radius="auto"`` on walls given as geometry (surface sample points), alone
and next to particle walls: the per-wall extras (``balance_*`` variables, ``balance_sources``,
``radius_auto``) are carried for the sample-point rows.

Bounds: test_compatible.py's for the exact start-up Poiseuille (0.5 % at resolution 20, t = 1 s;
measured with planes only: lattice 0.118 %, jittered 0.130 %, as with wall particles); exact steady
profiles to a round-off bound from each fit's condition number and float64 epsilon.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

import mpsshear
from mpsshear import analytic, synthetic
from mpsshear.datamodel import FLUID, case_of
from mpsshear.estimators import status as st
from mpsshear.estimators.auto_radius import FACTORS

EPS = np.finfo(float).eps


def planes_only(ds):
    """Fluid only: both channel walls exist only as their declared planes."""
    return ds.isel(particle=np.flatnonzero(ds["kind"].isel(time=0).values == FLUID))


def bottom_particles_top_plane(ds):
    """The bottom wall keeps its particles, the top one is only its plane."""
    kind = ds["kind"].isel(time=0).values
    y = ds["position"].isel(time=0).values[:, 1]
    return ds.isel(particle=np.flatnonzero((kind == FLUID) | (y < 0.1)))


def shear(ds, method, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # geometry walls without motion: at rest, said in a warning
        return mpsshear.wall_shear(ds, method=method, **kw)


def relative_errors(res, case, wall, t):
    sel = res["body"].values[0] == wall
    return res["shear_rate"].values[0][sel] / analytic.wall_shear_rate(case, wall, t) - 1.0, sel


@pytest.mark.parametrize("layout,jitter", [("lattice", 0.0), ("jittered", 0.2)])
@pytest.mark.parametrize("strip", [planes_only, bottom_particles_top_plane])
def test_compatible_on_geometry_walls_start_up_poiseuille(layout, jitter, strip):
    ds0 = synthetic.poiseuille_channel(20, t=1.0, layout=layout, jitter=jitter, seed=3)
    case = case_of(ds0)
    ds = strip(ds0)
    res = shear(ds, "compatible")
    quad = shear(ds, "quadratic")
    sources = json.loads(res.attrs["balance_sources"])
    assert set(sources) == {"bottom", "top"}
    for wall, tangent_force in (("bottom", 0.5), ("top", -0.5)):
        err, sel = relative_errors(res, case, wall, 1.0)
        q, _ = relative_errors(quad, case, wall, 1.0)
        assert sel.sum() == 16
        assert (res["status"].values[0][sel] == st.OK).all()
        assert np.abs(err).max() <= 0.005
        assert np.abs(err).max() < 0.1 * np.abs(q).max()
        # the balance terms of every row, sample points included: accel 0.5 along x, t = (n_y, -n_x)
        np.testing.assert_array_equal(res["balance_body_force"].values[0][sel], tangent_force)
        np.testing.assert_array_equal(res["balance_pressure_gradient"].values[0][sel], 0.0)
        np.testing.assert_array_equal(res["balance_wall_acceleration"].values[0][sel], 0.0)
        assert sources[wall]["pressure_gradient"].startswith("zero: periodic")
    assert (res["particle"].values[0][res["body"].values[0] == "top"] == -1).all()
    top_motion = "none declared and no wall particles: at rest"
    assert sources["top"]["wall_acceleration"] == top_motion
    assert sources["bottom"]["wall_acceleration"] == (top_motion if strip is planes_only
                                                      else "fitted motion, taken as constant")


@pytest.mark.parametrize("method", ["quadratic", "compatible", "weighted", "lsq2d", "paper", "linear"])
def test_every_method_with_auto_radius_on_geometry_walls(method):
    """Exact steady Poiseuille, jittered: the exact methods stay exact at the radius chosen."""
    ds0 = synthetic.poiseuille_channel(20, layout="jittered", jitter=0.2, seed=1)
    case = case_of(ds0)
    for strip in (planes_only, bottom_particles_top_plane):
        res = shear(strip(ds0), method, radius="auto")
        report = json.loads(res.attrs["radius_auto"])[0]
        assert set(report) == {"bottom", "top"}
        for wall in ("bottom", "top"):
            err, sel = relative_errors(res, case, wall, np.inf)
            assert sel.sum() == 16 and (res["status"].values[0][sel] == st.OK).all()
            if method == "linear":  # the first-order baseline: its own truncation error (measured 5.6 %)
                assert np.abs(err).max() <= 0.06
            elif method != "paper":  # (paper's centre is the wall particle: not exact at a sample point)
                cond = res["condition"].values[0][sel]
                assert (np.abs(err) <= 8 * EPS * (cond ** 2 + 64)).all()


def test_auto_radius_on_a_noisy_plane_only_channel_reports_per_wall():
    ds0 = synthetic.poiseuille_channel(20, t=1.0)
    case, l0 = case_of(ds0), case_of(ds0)["spacing"]
    ds = planes_only(ds0).copy(deep=True)
    v = ds["velocity"].values
    v += 0.01 * np.abs(v).max() * np.random.default_rng(0).standard_normal(v.shape)
    for method in ("quadratic", "compatible"):
        res = shear(ds, method, radius="auto")
        assert res.attrs["radius_mode"] == "auto"
        report = json.loads(res.attrs["radius_auto"])[0]
        assert set(report) == {"bottom", "top"}
        for wall, rep in report.items():
            err, sel = relative_errors(res, case, wall, 1.0)
            used = np.unique(np.round(res["radius"].values[0][sel] / l0, 6))
            assert used.tolist() == [rep["chosen_spacings"]]  # one radius per wall, the one reported
            base = rep["candidates_spacings"][0]
            assert base <= rep["chosen_spacings"] <= base * FACTORS[-1] + 1e-9
            assert len(rep["mse"]) == len(FACTORS) and np.all(np.isfinite(rep["mse"]))
            assert (res["status"].values[0][sel] < st.FAILED).all()
            if method == "compatible":
                # the wall mean's error: within 4 of its standard errors (the fits' own, over the n_eff
                # independent estimates of auto_radius; measured 2.8 here, the exact-field bias 0.12 %)
                r = rep["chosen_spacings"] * l0
                n_eff = max(1.0, sel.sum() * l0 / (2 * r))
                exact = analytic.wall_shear_rate(case, wall, 1.0)
                se = np.sqrt(np.mean(res["std_error"].values[0][sel] ** 2) / n_eff) / abs(exact)
                assert abs(np.mean(err)) <= 4 * se + 0.005
