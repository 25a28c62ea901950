"""One pressure fit serves the wall pressure and the balance's tangential pressure gradient, and in 3D it
needs no search beyond the one the shear fit and the resolution indicator share (issue 18, speed)."""

from __future__ import annotations

import json
import warnings

import numpy as np

import mpsshear
from mpsshear import synthetic
from mpsshear.datamodel import case_of
from mpsshear.estimators import gather as gather_mod
from mpsshear.estimators import wall_pressure

from body_flows import sphere_flow

EPS = np.finfo(float).eps


def _counting(monkeypatch, module, name):
    """Replace ``module.name`` by a wrapper recording each call's second argument and its result."""
    calls = []
    orig = getattr(module, name)

    def wrapped(*args, **kwargs):
        out = orig(*args, **kwargs)
        calls.append((args[1], out))
        return out

    monkeypatch.setattr(module, name, wrapped)
    return calls


def test_linear_pressure_gives_the_wall_value_and_gradient_from_one_fit(monkeypatch):
    """A linear pressure p = p0 + G x + H y on an open channel (no periodic axis, body force 0): the cubic
    reproduces it, so the wall pressure is p at the surface point and the balance's tangential gradient is G
    along the bottom wall's tangent (+x), both to the round-off of the normal equations (8 eps (cond^2 + 256)
    of p0, cond the fits' largest condition number; the gradient's over its share of p across the reach);
    the fit runs once for both."""
    ds = synthetic.poiseuille_channel(20, t=1.0, strip_length=0.8, layout="jittered", jitter=0.1, seed=4)
    case = case_of(ds)
    case["body_force"] = [0.0, 0.0]
    case["periodic"] = {}
    ds.attrs["case"] = json.dumps(case)
    x, y = ds["position"].values[0][:, 0], ds["position"].values[0][:, 1]
    p0, G, H = 1e4, -630.0, 120.0
    ds["pressure"] = (("time", "particle"), (p0 + G * x + H * y)[None])
    fits = _counting(monkeypatch, wall_pressure, "batched_lstsq")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = mpsshear.wall_shear(ds)
    assert len(fits) == 1
    cond = float(np.nanmax(fits[0][1].condition[np.isfinite(fits[0][1].condition)]))
    tol = 8 * EPS * (cond ** 2 + 256)
    pos = res["position"].values[0]
    bottom = (pos[:, 1] < 0.1) & (res["pressure_status"].values[0] == 0)
    assert bottom.sum() >= 60
    p = res["wall_pressure"].values[0][bottom]
    want = p0 + G * pos[bottom, 0] + H * pos[bottom, 1]
    assert np.abs(p - want).max() <= tol * p0
    g = res["balance_pressure_gradient"].values[0][bottom]
    reach = wall_pressure.PRESSURE_REACH[2] * wall_pressure.MIN_RADIUS_SPACINGS * case["spacing"]  # the default's
    assert np.abs(g / G - 1).max() <= tol * p0 / (abs(G) * reach)


def test_3d_shear_indicator_and_pressure_fits_share_one_search(monkeypatch):
    """On a declared Stokes sphere the shear fit (3.6 spacings), the resolution indicator (4.6) and the
    pressure fit (the cubic's 4.6) are served by one search at 4.6 spacings; only the balance check (1.5 and
    2 radii, a strided sample) searches apart, and the pressure is fitted once."""
    ds, _ = sphere_flow(per_radius=6, layers=7, declare=True)
    case = dict(case_of(ds), body_force=[0.0, 0.0, 0.0])  # known: the default fits compatible with the balance
    l0 = case["spacing"]
    searches = _counting(monkeypatch, gather_mod, "_gather")
    fits = _counting(monkeypatch, wall_pressure, "batched_lstsq")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = mpsshear.wall_shear(ds, case=case)
    assert json.loads(res.attrs["balance_sources"])["sphere"]["pressure_gradient"] == "pressure field fit"
    assert sorted(round(float(np.max(r)) / l0, 6) for r, _ in searches) == [4.6, 5.4, 7.2]
    assert len(fits) == 1
    assert np.isfinite(res["wall_pressure"].values).all()
