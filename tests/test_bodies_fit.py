"""The default on 2D bodies (issue 18 item 3): along-wall terms in the arc length at the surface.

Issue 18's targets, on its layouts (:mod:`mpsshear.synthetic_bodies`: MPS wall row on the surface,
two dummy rows inside, fluid from one spacing out jittered by 0.15 spacing, a / l0 = 20, surface
declared, exact pressure): per-point error / max|tau| median <= 1.5 %, max <= 5 %, >= 95 % of the
wall points ok, integral of |tau| and torque within 1 %. Before (the plane profile in the normal only):
strain median 3.4 %, max 28.6 %; shear median 2.7 %, max 11.5 %, torque +1.3 %. Measured now
(benchmarks/measure_bodies.py, docs/bodies.md): strain 0.43 / 0.7 %, 98 % ok, -0.63 %, torque 0;
shear 0.28 / 0.4 %, 100 % ok, -0.41 %, +0.02 %. The bounds are the issue's.
"""

from __future__ import annotations

import numpy as np
import pytest

import mpsshear
from mpsshear import synthetic_bodies
from mpsshear.study.bodies import measure
from mpsshear.estimators import status as st


@pytest.mark.parametrize("make", [synthetic_bodies.cylinder_in_strain, synthetic_bodies.cylinder_in_shear])
def test_cylinder_flows_meet_issue_18_targets(make):
    ds = make(20)
    m = measure(ds, "compatible")
    assert m["median"] <= 0.015 and m["max"] <= 0.05, m
    assert m["ok"] >= 0.95, m
    assert abs(m["abs_integral"]) <= 0.01, m
    if np.isfinite(m["torque"]):
        assert abs(m["torque"]) <= 0.01, m


def test_channels_keep_the_plain_profile(monkeypatch):
    """Periodic channels and Taylor-Couette annuli (periodic tangents) are not given the along-wall
    terms: their numbers are bit-for-bit those of the plane profile; a cylinder body is."""
    from mpsshear import synthetic
    from mpsshear.estimators import compatible

    scenes = [synthetic.poiseuille_channel(20, t=1.0, layout="jittered", jitter=0.2, seed=3),
              synthetic.taylor_couette_annulus(15, t=0.5), synthetic_bodies.cylinder_in_shear(10)]
    now = [mpsshear.wall_shear(ds)["shear_rate"].values for ds in scenes]
    with monkeypatch.context() as m:
        m.setattr(compatible, "_varies_along", lambda scene, periodic: np.zeros(scene.n_walls, bool))
        plain = [mpsshear.wall_shear(ds)["shear_rate"].values for ds in scenes]
    np.testing.assert_array_equal(now[0], plain[0])
    np.testing.assert_array_equal(now[1], plain[1])
    assert np.abs(now[2] - plain[2]).max() > 1e-3 * np.abs(plain[2]).max()
    # a body without pressure: the balance is unknown, quadratic, said once per wall, points not flagged
    ds = synthetic_bodies.cylinder_in_shear(10, pressure=False)
    res = mpsshear.wall_shear(ds)
    assert "unknown" in res.attrs["balance_sources"]
    assert not (res["status"].values == st.BALANCE_UNKNOWN).any()


def test_a_body_in_a_fully_periodic_box_keeps_the_along_wall_terms():
    """Issue 20: the cylinder array declares its box periodic in x and y. Every tangent then has no
    component on a non-periodic axis, and the cylinder was taken as periodic along its azimuth (no
    tangential pressure gradient, no along-wall terms: on the reference solver's a/l0 = 5 run the
    viscous force was -24 %, -15 % with the fix). The same exact flow with such a box declared around it
    (the body several stencils from the box's edges, so no wrapped neighbour reaches it) must give the numbers it gives
    without the box, to round-off, and meet issue 18's targets."""
    import json

    ds = synthetic_bodies.cylinder_in_strain(20)
    plain = mpsshear.wall_shear(ds)["wall_shear_stress"].values
    case = json.loads(ds.attrs["case"])
    x = ds["position"].values[0]
    half = 0.5 * float(case["spacing"])  # the period of a lattice: its extent plus one spacing
    lo, hi = x.min(axis=0) - half, x.max(axis=0) + half
    case["periodic"] = {"x": [float(lo[0]), float(hi[0])], "y": [float(lo[1]), float(hi[1])]}
    boxed = ds.copy()
    boxed.attrs["case"] = json.dumps(case)
    now = mpsshear.wall_shear(boxed)["wall_shear_stress"].values
    ok = np.isfinite(plain)
    np.testing.assert_array_equal(np.isfinite(now), ok)
    assert np.abs(now[ok] - plain[ok]).max() <= 1e-9 * np.abs(plain[ok]).max()
    m = measure(boxed, "compatible")
    assert m["median"] <= 0.015 and m["max"] <= 0.05, m


def test_a_curved_wall_in_a_box_periodic_across_it_is_not_invariant_along_its_tangents():
    """The same rule for every round body: in a box periodic on every axis, a sphere's tangents and a 3D
    cylinder's azimuth are no directions of invariance (the box test alone would call them so: their tangents
    have no component on a non-periodic axis); the cylinder's axial tangent follows the box; a Taylor-Couette
    case keeps the azimuth invariant."""
    from types import SimpleNamespace

    from mpsshear.estimators.compatible import _periodic_tangent
    from mpsshear.geometry import parse_surface

    box = {"x": [-2.0, 2.0], "y": [-2.0, 2.0], "z": [0.0, 1.0]}
    ez, ey = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])
    tangents = np.array([[ey, ez], [ey, ez]])  # (M = 2, k = 2, d = 3): at the points (+-1, 0, 0)
    for kind, surface, expect in [
            ("sphere", {"sphere": {"center": [0, 0, 0], "radius": 1.0}}, [[False, False]] * 2),
            ("cylinder", {"cylinder": {"center": [0, 0, 0], "radius": 1.0, "axis": [0, 0, 1]}}, [[False, True]] * 2)]:
        scene = SimpleNamespace(tangents=tangents, dimension=3, body=np.array([0, 0]),
                                bodies=[SimpleNamespace(surface=parse_surface(surface, 3))])
        got = _periodic_tangent(scene, {"periodic": box, "reference": None})
        assert got.tolist() == expect, kind
    tc = _periodic_tangent(scene, {"periodic": box, "reference": {"flow": "taylor_couette"}})
    assert tc.tolist() == [[True, True]] * 2
