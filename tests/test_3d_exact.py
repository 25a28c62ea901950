"""3D exact steady fields: the default method within 1e-6 relative per wall particle, the shear
direction within 1e-4 rad, status ok; curved walls that nothing corrects are flagged no_curvature."""

import numpy as np
import pytest

import mpsshear
from mpsshear import analytic, synthetic
from mpsshear.datamodel import case_of
from mpsshear.errors import CaseError
from mpsshear.estimators import status as st

REL = 1e-6
ANGLE = 1e-4  # rad


def _check(res, expected):
    """Every wall particle: ok, |tau - expected| / |expected| < REL, angle(tau, expected) < ANGLE."""
    tau = res["wall_shear_stress"].values[0]
    assert (res["status"].values[0] == st.OK).all()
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
    _check(res, np.tile(tau * e, (res.sizes["wall"], 1)))


def test_channel_at_an_angle():
    ds = synthetic.poiseuille_channel(10, dimension=3)
    case = case_of(ds)
    angle = np.radians(30.0)
    rot = np.array([[np.cos(angle), -np.sin(angle), 0.0], [np.sin(angle), np.cos(angle), 0.0], [0.0, 0.0, 1.0]])
    tilted = synthetic.transform_scene(ds, rotation=rot, translation=[0.3, -0.1, 0.0])
    res = mpsshear.wall_shear(tilted)
    expected = _from_2d(mpsshear.wall_shear(ds), case) @ rot.T
    assert res.sizes["wall"] == 2 * 16 * 6
    _check(res, expected)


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


def test_undeclared_curved_walls_in_3d_are_flagged_no_curvature():
    ds = synthetic.pipe_flow(10)
    case = case_of(ds)
    case["walls"][0]["surface"] = None
    res = mpsshear.wall_shear(ds, case=case)
    assert (res["status"].values[0] == st.NO_CURVATURE).all()
    flat = synthetic.poiseuille_channel(10, dimension=3, declare_surfaces=False)
    assert (mpsshear.wall_shear(flat)["status"].values[0] == st.OK).all()


def test_paper_on_a_cylinder_is_flagged_no_curvature():
    """paper's particle-centred fit takes no account of the wall's curvature (pipe rings: 24 % at 3.1 spacings,
    -300 % at 2.1): flagged, the number kept as the soft flag says."""
    ds = synthetic.pipe_flow(10)
    res = mpsshear.wall_shear(ds, method="paper")
    assert (res["status"].values[0] == st.NO_CURVATURE).all()
    flat = synthetic.poiseuille_channel(20, dimension=3, layout="jittered", jitter=0.2)
    assert not (mpsshear.wall_shear(flat, method="paper")["status"].values[0] == st.NO_CURVATURE).any()
