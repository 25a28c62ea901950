"""3D exact steady fields: the default method within 1e-6 relative per wall particle, the shear
direction within 1e-4 rad, status ok; curved walls that nothing corrects are flagged no_curvature.
Where the default (``compatible``) cannot close its wall momentum balance (an azimuth not declared
invariant, a tangent along no periodic axis, and no pressure field) it gives quadratic's number, flagged
``balance_unknown``."""

import json

import numpy as np
import pytest

import mpsshear
from mpsshear import analytic, synthetic
from mpsshear.datamodel import case_of
from mpsshear.errors import CaseError
from mpsshear.estimators import noise
from mpsshear.estimators import status as st

REL = 1e-6
ANGLE = 1e-4  # rad


def _check(res, expected, status=st.OK):
    """Every wall particle: ``status``, |tau - expected| / |expected| < REL, angle(tau, expected) < ANGLE."""
    tau = res["wall_shear_stress"].values[0]
    assert (res["status"].values[0] == status).all()
    mag = np.linalg.norm(expected, axis=1)
    assert np.all(np.linalg.norm(tau - expected, axis=1) / mag < REL)
    cos = np.einsum("ij,ij->i", tau, expected) / (np.linalg.norm(tau, axis=1) * mag)
    assert np.all(np.arccos(np.clip(cos, -1.0, 1.0)) < ANGLE)


def _from_2d(res, case):
    """The 3D stress vectors of a z-extruded 2D flow: tau_2D (signed along t = (n_y, -n_x)) times t."""
    n = res["normal"].values[0]
    t = np.column_stack([n[:, 1], -n[:, 0], np.zeros(len(n))])
    tau = np.array([analytic.wall_shear_stress(case, b, np.inf) for b in res["body"].values[0]])
    return tau[:, None] * t


@pytest.mark.parametrize("axis", ["z", "x"])
@pytest.mark.parametrize("layout", ["rings", "jittered"])
def test_hagen_poiseuille_pipe(axis, layout):
    ds = synthetic.pipe_flow(10, axis=axis, layout=layout, jitter=0.2 if layout == "jittered" else 0.0)
    res = mpsshear.wall_shear(ds)
    fluid = case_of(ds)["fluid"]
    e = np.zeros(3)
    e["xyz".index(axis)] = 1.0
    tau = fluid["density"] * 0.5 * 0.1 / 2  # rho g R / 2 along the axis
    assert res.sizes["wall"] == 6 * 63
    _check(res, np.tile(tau * e, (res.sizes["wall"], 1)), st.BALANCE_UNKNOWN)


def test_channel_at_an_angle():
    ds = synthetic.poiseuille_channel(10, dimension=3)
    case = case_of(ds)
    angle = np.radians(30.0)
    rot = np.array([[np.cos(angle), -np.sin(angle), 0.0], [np.sin(angle), np.cos(angle), 0.0], [0.0, 0.0, 1.0]])
    tilted = synthetic.transform_scene(ds, rotation=rot, translation=[0.3, -0.1, 0.0])
    res = mpsshear.wall_shear(tilted)
    expected = _from_2d(mpsshear.wall_shear(ds), case) @ rot.T
    assert res.sizes["wall"] == 2 * 16 * 6
    _check(res, expected, st.BALANCE_UNKNOWN)  # the tilted tangent lies along no periodic axis


@pytest.mark.parametrize("declare_motion", [True, False])
def test_taylor_couette_motion_declared_and_fitted(declare_motion):
    """The inner cylinder spans the periodic z: its rotation about z is fitted (it was 0: 42 % off, ok)."""
    ds = synthetic.taylor_couette_annulus(20, dimension=3, declare_motion=declare_motion)
    res = mpsshear.wall_shear(ds)
    _check(res, _from_2d(res, case_of(ds)))


def test_3d_cylinder_without_axis_is_an_error():
    ds = synthetic.pipe_flow(5)
    case = case_of(ds)
    del case["walls"][0]["surface"]["cylinder"]["axis"]
    with pytest.raises(CaseError, match=r"walls\[0\]\.surface\.cylinder\.axis' is missing; a 3D cylinder needs its "
                                        r"axis direction"):
        mpsshear.wall_shear(ds, case=case)


@pytest.mark.parametrize("axis", ["z", "x"])
def test_undeclared_pipe_gets_an_osculating_cylinder(axis):
    """Nothing declared: the wall's osculating cylinder (axis from the quadric, radius from the exact circle
    fit across it) makes the estimate exact, as a declared cylinder (it was 28 % off with no flag)."""
    ds = synthetic.pipe_flow(10, axis=axis, depth_layers=8)
    case = case_of(ds)
    case["walls"][0]["surface"] = None
    res = mpsshear.wall_shear(ds, case=case)
    e = np.zeros(3)
    e["xyz".index(axis)] = 1.0
    _check(res, np.tile(case["fluid"]["density"] * 0.5 * 0.1 / 2 * e, (res.sizes["wall"], 1)), st.BALANCE_UNKNOWN)


def test_undeclared_taylor_couette_in_3d():
    ds = synthetic.taylor_couette_annulus(20, dimension=3, depth_layers=8, declare_surfaces=False, declare_motion=False)
    res = mpsshear.wall_shear(ds)
    _check(res, _from_2d(res, case_of(ds)), st.BALANCE_UNKNOWN)


def test_undeclared_curved_wall_in_a_short_period_is_flagged_poor_normal():
    """A period shorter than twice the normal estimation's reach (6 spacings < 7): the searches see one image,
    the curved row's normals tilt (1.5 % on this pipe): flagged, with a warning."""
    ds = synthetic.pipe_flow(10, depth_layers=6)
    case = case_of(ds)
    case["walls"][0]["surface"] = None
    with pytest.warns(UserWarning, match=r"periodic\.z = 0\.06 m is shorter than twice the reach of the normal "
                                         r"estimation \(0\.07 m\): the normals of 378 wall particles on curved walls"):
        res = mpsshear.wall_shear(ds, case=case)
    assert (res["status"].values[0] == st.POOR_NORMAL).all()


def test_undeclared_sphere_like_wall_gets_osculating_spheres():
    """A wall curved both ways (a sphere) without a declared surface: every point gets an osculating sphere
    (issue 18 item 2; it was fitted flat with a soft no_curvature), and is measured as the declared sphere
    is: with the along-wall terms this field needs (u = 1e-3 (r - a) e_x varies along the wall), ``lsq2d``
    is within 3 % of the exact shear rate at the median point (1.5 % measured), estimated and declared
    alike to 0.2 % of the scale."""
    radius, n = 0.1, 4000  # a Fibonacci sphere, points about 5.6 mm apart
    l0 = np.sqrt(4 * np.pi * radius**2 / n)
    k = np.arange(n) + 0.5
    phi, theta = np.arccos(1 - 2 * k / n), np.pi * (1 + 5**0.5) * k
    wall = radius * np.column_stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)])
    fluid = np.random.default_rng(0).uniform(-0.2, 0.2, (30000, 3))
    fluid = fluid[np.linalg.norm(fluid, axis=1) > radius + l0]
    pos = np.concatenate([fluid, wall])
    kind = np.concatenate([np.zeros(len(fluid), np.int8), np.ones(len(wall), np.int8)])
    vel = np.zeros_like(pos)
    vel[: len(fluid), 0] = 1e-3 * (np.linalg.norm(fluid, axis=1) - radius)
    from mpsshear.datamodel import snapshot_dataset
    case = {"dimension": 3, "fluid": {"density": 1000.0, "viscosity": 1e-3}, "spacing": l0, "walls": []}
    ds = snapshot_dataset(pos, vel, kind, 0.0, case=case)
    errors = []
    for walls in ([], [{"name": "wall0", "surface": {"sphere": {"center": [0, 0, 0], "radius": radius}}}]):
        res = mpsshear.wall_shear(ds, case={**case, "walls": walls}, method="lsq2d")
        status = res["status"].values[0]
        if not walls:
            assert json.loads(res.attrs["wall_curvature"]) == {"wall0": {
                "flat": 0, "osculating_cylinder": 0, "osculating_sphere": n, "unestimated": 0}}
            assert not (status == st.NO_CURVATURE).any()
        unit = res["position"].values[0] / radius
        exact = 1e-3 * (np.array([1.0, 0.0, 0.0]) - unit[:, :1] * unit)
        ok = status < st.FAILED
        assert ok.mean() > 0.99
        errors.append(np.median(np.linalg.norm(res["shear_rate"].values[0] - exact, axis=1)[ok]) / 1e-3)
    assert max(errors) < 0.03 and abs(errors[0] - errors[1]) < 0.002


def test_paper_on_a_cylinder_is_flagged_no_curvature(monkeypatch):
    """paper's particle-centred fit takes no account of the wall's curvature (pipe rings: 24 % at 3.1 spacings,
    -300 % at 2.1): flagged, the number kept as the soft flag says. Its residuals (the curvature it
    ignores: standard errors 13-30 % of the slope) also make it the more serious ``noise_dominated`` on
    these rings."""
    ds = synthetic.pipe_flow(10)
    res = mpsshear.wall_shear(ds, method="paper")
    assert np.isin(res["status"].values[0], [st.NO_CURVATURE, st.NOISE_DOMINATED]).all()
    monkeypatch.setattr(noise, "THRESHOLD", np.inf)
    res = mpsshear.wall_shear(ds, method="paper")
    assert (res["status"].values[0] == st.NO_CURVATURE).all()
    flat = synthetic.poiseuille_channel(20, dimension=3, layout="jittered", jitter=0.2)
    assert not (mpsshear.wall_shear(flat, method="paper")["status"].values[0] == st.NO_CURVATURE).any()
